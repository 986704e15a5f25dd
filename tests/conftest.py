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

#: the test files that take longest, longest first (seconds on 2 cores, measured with
#: --durations): the workers take files in this order, then the rest in collection order, so
#: that no long file starts last while the other worker has nothing left (pyproject.toml
#: turns off xdist's own order, by the number of tests).  The order changes no result.
LONGEST_FIRST = (
    "test_agreement.py",  # 31
    "test_extensions.py",  # 29
    "test_report.py",  # 29
    "test_regression.py",  # 25
    "test_report_extensions.py",  # 25
    "test_montecarlo.py",  # 19
    "test_sweep.py",  # 18
    "test_reliability.py",  # 12
    "test_symbolic.py",  # 8
    "test_pymunk.py",  # 7
)


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: in-file order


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
