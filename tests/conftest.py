"""Shared fixtures: scenarios and cached reference runs (session scope, compiled once).

crosscheck is imported inside the fixtures: pytest-xdist's controller loads this file before
it starts the workers, and it needs none of crosscheck (0.65 s of imports on one core while
the other waits)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
PAPER = MODELS / "zhu_liu_2009.toml"
VERIFICATION = MODELS / "verification"

#: every test file, longest first (seconds on 2 cores, measured with --durations): the
#: workers take whole files in this order, so that the last files to start are the shortest
#: and neither worker waits long for the other at the end (pyproject.toml turns off xdist's
#: own order, by the number of tests); test_architecture checks that it names every file.  The
#: order changes no result.
LONGEST_FIRST = (
    "test_reliability3.py",  # 220 with -n 0 on a loaded machine: real processes, kill -9
    "test_agreement.py",  # 30
    "test_examples.py",  # 60 on a loaded machine: the four examples, quick, with processes
    "test_docs.py",  # ≈ 40: two Sphinx builds (the examples run in test_examples.py)
    "test_usability.py",  # ≈ 30, estimated: two reports and two fresh processes
    "test_extensions.py",  # 28
    "test_report.py",  # 26
    "test_report_extensions.py",  # 24
    "test_regression.py",  # 23
    "test_spatial_checks.py",  # 20 with point-mass alone; more as newton and symbolic join
    "test_spatial_agreement.py",  # ≈ 25 with exudyn: the two crosswind files in full, newton too
    "test_montecarlo.py",  # 17
    "test_sweep.py",  # 16
    "test_sweep_review.py",  # 8
    "test_dispersion.py",  # 48 on a loaded machine: point-mass and newton, crosswind to 1300 m
    "test_reliability.py",  # 10
    "test_plugin.py",  # 12 with -n 0: a user's suite run in-process by pytester, 12 times
    "test_project_files.py",  # < 0.1
    "test_symbolic.py",  # 8
    "test_symbolic_spatial.py",  # 34 with -n 0, cached kernels: 3 embeddings, newton twice
    "test_pymunk.py",  # 7
    "test_cli.py",  # 6
    "test_event_rows.py",  # ≈ 6: every backend on the opening scenario once
    "test_integrate.py",  # 5
    "test_calibrate.py",  # 5
    "test_verification.py",  # 5
    "test_exudyn.py",  # 4
    "test_exudyn_tree_spatial.py",  # ≈ 15, estimated: the short crosswind descents, a tumble
    "test_exudyn_spatial.py",  # ≈ 4, estimated: five short spatial runs and newton twice
    "test_loads_events.py",  # 3
    "test_stepping.py",  # 3
    "test_spatial_physics.py",  # 3
    "test_newton_spatial.py",  # ≈ 60, estimated: three runs without numba
    "test_spatial_scenario.py",  # 1
    "test_errata.py",  # 4
    "test_startup.py",  # 3
    "test_architecture.py",  # 1.5
    "test_layers.py",  # 0.5
    "test_result_type.py",  # 0.2
    "test_derivation.py",  # 1.1
    "test_scenario.py",  # 0.8
    "test_mujoco_spatial.py",  # 20: short 3-D runs, mutants against newton
    "test_mujoco.py",  # 0.5
    "test_compare.py",  # < 0.1
    "test_physics.py",  # < 0.1
    "test_formulas.py",  # < 0.1
)


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: in-file order


@pytest.fixture(scope="session")
def paper():
    from crosscheck.scenario import load_scenario

    return load_scenario(PAPER)


@pytest.fixture(scope="session")
def paper_short():
    """The paper's case, stopped at 1300 m (≈ 2.5 s of descent, through the transient)."""
    from crosscheck.scenario import load_scenario

    return load_scenario(PAPER, ["simulation.stop_altitude=1300"])


@pytest.fixture(scope="session")
def lagrange_paper(paper):
    from crosscheck.backends import get_backend

    return get_backend("lagrange").run(paper, rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="session")
def lagrange_paper_short(paper_short):
    from crosscheck.backends import get_backend

    return get_backend("lagrange").run(paper_short, rtol=1e-12, atol=1e-12)
