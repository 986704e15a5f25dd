"""Shared fixtures: scenarios and cached reference runs (session scope, compiled once)."""

from __future__ import annotations

from pathlib import Path

import pytest

from crosscheck.backends import get_backend
from crosscheck.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
PAPER = MODELS / "zhu_liu_2009.toml"
VERIFICATION = MODELS / "verification"


@pytest.fixture(scope="session")
def paper():
    return load_scenario(PAPER)


@pytest.fixture(scope="session")
def paper_short():
    """The paper's case, stopped at 1300 m (≈ 2.5 s of descent, through the transient)."""
    return load_scenario(PAPER, ["simulation.stop_altitude=1300"])


@pytest.fixture(scope="session")
def lagrange_paper(paper):
    return get_backend("lagrange").run(paper, rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="session")
def lagrange_paper_short(paper_short):
    return get_backend("lagrange").run(paper_short, rtol=1e-12, atol=1e-12)
