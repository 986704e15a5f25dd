"""The examples of examples/ (the documentation's gallery), each run on its small setting.

Every ``examples/plot_*.py`` is run with ``CROSSCHECK_EXAMPLES_QUICK=1`` and the Agg backend
through :func:`runpy.run_path`, as sphinx-gallery runs it, and its result is checked, not
only that it ran: the names it leaves (its tables, its figure) are read back.
"""

from __future__ import annotations

import ast
import runpy
import tempfile
from pathlib import Path

import numpy as np
import pytest

from .conftest import ROOT

EXAMPLES = ROOT / "examples"
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("plot_*.py"))


@pytest.fixture
def run_example(monkeypatch, tmp_path):
    """Run one example on its small setting; its globals, with its figures still open.  Its
    temporary directories are made in ``tmp_path`` (pytest removes them in time)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.setenv("CROSSCHECK_EXAMPLES_QUICK", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.delenv("PYTEST_ADDOPTS", raising=False)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    plt.close("all")

    def run(name: str) -> dict:
        return runpy.run_path(str(EXAMPLES / name), run_name="__main__")

    yield run
    plt.close("all")


def _figure():
    import matplotlib.pyplot as plt

    numbers = plt.get_fignums()
    assert numbers, "the example leaves no figure"
    return plt.figure(numbers[-1])


def test_every_example_is_a_gallery_script_and_checked_here():
    """sphinx-gallery's format: a docstring whose first line is a title underlined with
    '=', and a gallery header; every example has its test below."""
    assert (EXAMPLES / "GALLERY_HEADER.rst").read_text().splitlines()[1].startswith("===")
    for name in SCRIPTS:
        doc = ast.get_docstring(ast.parse((EXAMPLES / name).read_text()), clean=False)
        assert doc is not None, name
        title, rule = doc.strip("\n").splitlines()[:2]
        assert rule == "=" * len(rule) and len(rule) >= len(title), name
        assert "CROSSCHECK_EXAMPLES_QUICK=1" in doc, f"{name}: the quick setting is documented"
    tested = {n.removeprefix("test_") + ".py" for n in globals() if n.startswith("test_plot_")}
    assert tested == set(SCRIPTS)


def test_plot_compare_backends(run_example):
    from crosscheck.tolerances import AGREEMENT

    ns = run_example("plot_compare_backends.py")
    tier = AGREEMENT["newton"]
    assert ns["reference"].backend == "lagrange" and ns["other"].backend == "newton"
    assert ns["reference"]["y_b"][-1] == pytest.approx(1300.0, abs=1e-6)  # the quick stop
    table = ns["table"]
    assert {"position", "v_b", "tension"} <= set(table.index)
    assert table.loc["position", "max_abs"] == ns["position"] < tier["position_m"]
    assert 0 <= ns["tension"] < tier["tension_rel_peak"]
    axes = _figure().axes
    assert [len(ax.lines) for ax in axes] == [2, 2, 1]
    # the plotted difference is the table's position difference
    assert np.max(axes[2].lines[0].get_ydata()) == pytest.approx(ns["position"], rel=1e-6)


def test_plot_sensitivity_oat(run_example):
    ns = run_example("plot_sensitivity_oat.py")
    results, indices, swing = ns["results"], ns["indices"], ns["swing"]
    params = ["parachute.reference_area", "parachute.tangential_coefficient", "riser.length"]
    assert ns["parameters"] == params
    assert len(results) == 1 + 2 * len(params) and (results["status"] == "ok").all()
    assert set(indices["parameter"]) == set(params)
    assert set(indices["metric"]) == {"peak_tension", "descent_range"}
    assert list(swing.index) == sorted(params)
    # the swing is the high end's value minus the low end's, as results.csv holds them
    nominal = results.iloc[0]
    for p in params:
        low, high = (results[(results[p] != nominal[p])].sort_values(p)["peak_tension"]).to_list()
        assert swing.loc[p, "peak_tension"] == pytest.approx(high - low, rel=1e-12)
    # a larger drag area pulls harder; a longer riser changes the load far less
    area = swing.loc["parachute.reference_area", "peak_tension"]
    assert area > 0 and abs(swing.loc["riser.length", "peak_tension"]) < 1e-3 * area
    assert len(_figure().axes) == 2
    assert ns["out"].parent == Path(tempfile.gettempdir())  # written into a temporary directory


def test_plot_montecarlo_design_load(run_example):
    ns = run_example("plot_montecarlo_design_load.py")
    row, draws = ns["row"], ns["draws"]
    assert ns["PERCENTILE"] == 90 and row.name == "p90"
    assert 20 <= len(draws) <= 60 and int(row["n"]) == len(draws)
    loads = draws["opening_load"].to_numpy()
    # the percentile lies within the sample, inside its own finite interval
    assert loads.min() <= row["lower"] <= row["estimate"] <= row["upper"] <= loads.max()
    assert row["estimate"] == pytest.approx(np.percentile(loads, 90), rel=0.02)
    met = row["half_width"] <= 0.02 * row["estimate"]
    assert met or len(draws) == 60  # --until stops before --samples only once it is met
    ax1, _, ax2 = _figure().axes  # the scatter, its colour bar, the histogram
    assert len(ax1.collections[0].get_offsets()) == len(draws)


def test_plot_pytest_reference_curve(run_example):
    ns = run_example("plot_pytest_reference_curve.py")
    # first use fails (and writes), then it passes, a 1 % larger area fails, the update
    # rewrites (and fails once more, as it says)
    assert (ns["first"], ns["second"], ns["changed"], ns["updated"]) == (1, 0, 1, 1)
    reference = ns["reference"]
    assert list(reference.columns) == ["t", "x_b", "y_b", "v_b", "tension"]
    assert reference["t"].iloc[0] == pytest.approx(61.0)
    assert reference["y_b"].iloc[-1] == pytest.approx(1400.0, abs=1e-6)
    assert ns["suite"].parent == Path(tempfile.gettempdir())
