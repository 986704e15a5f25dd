"""The table a user post-processes holds the design loads (issue 30 item 1).

Every run's table has the instants that matter as rows of their own, named in its ``event``
column, and is written finely over the opening window: the largest tension of the CSV is the
reported snatch load, and its longest riser the reported one.  A backend that cannot give a
state between its samples says so in the JSON's ``output`` record; every backend here does
(the fixed-step engines resume their own kept states, :class:`~crosscheck.backends.stepping.
Checkpoints`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
OPENING = ROOT / "models" / "zhu_liu_2009_opening.toml"


@pytest.fixture(scope="module")
def opening():
    from crosscheck.scenario import load_scenario

    return load_scenario(OPENING)


def _tension_backends():
    from crosscheck.backends import REGISTRY, Capability

    return [
        name
        for name, cls in REGISTRY.items()
        if Capability.RISER_TENSION in cls.capabilities
        and Capability.ELASTIC_RISER in cls.capabilities
        and Capability.INFLATION in cls.capabilities
    ]


@pytest.fixture(scope="module")
def opening_runs(opening, tmp_path_factory):
    """Each backend's run of the opening scenario, written as CSV and JSON and read back."""
    from crosscheck.backends import REGISTRY
    from crosscheck.trajectory import Trajectory

    out = tmp_path_factory.mktemp("opening")
    runs = {}
    for name in _tension_backends():
        tr = REGISTRY[name]().run(opening)
        tr.to_csv(out / f"{name}.csv")
        tr.to_json(out / f"{name}.json")
        runs[name] = (tr, Trajectory.from_csv(out / f"{name}.csv"))
    return runs


@pytest.mark.parametrize("name", _tension_backends())
def test_the_csv_holds_the_snatch_load_and_the_longest_riser(opening, opening_runs, name):
    tr, back = opening_runs[name]
    output = back.meta["output"]
    snatch = back.events["snatch_load"]["tension"]
    data = back.data
    # every backend, the fixed-step engines too, gives its state between its samples
    assert "events_without_rows" not in output, output.get("events_without_rows")
    assert output["grid"] == "resolved" and output["rows_time"] >= 0.0
    # the reported load is the table's largest tension, to the digits printed (and exactly)
    assert f"{data['tension'].max():.1f}" == f"{snatch:.1f}"
    assert data["tension"].max() == pytest.approx(snatch, rel=1e-15)
    assert back.events["peak_tension"]["tension"] == pytest.approx(data["tension"].max(), 1e-15)
    longest = back.events["longest_riser"]
    assert data["riser_length"].max() == pytest.approx(longest["riser_length"], rel=1e-15)
    # the rows that name the events sit at the events' times
    named = data[data["event"].fillna("") != ""]
    for event in ("snatch_load", "opening_load", "design_altitude", "end_of_fill"):
        row = named[named["event"].str.split(";").apply(lambda names, e=event: e in names)]
        assert len(row) == 1, event
        if event in back.events:
            assert float(row["t"].iloc[0]) == back.events[event]["t"]
    assert (data["event"].fillna("") == "").sum() > 0.9 * len(data)  # ordinary rows: empty
    # the table resolves the snatch: 20 rows per half-period over the opening window
    from crosscheck.physics.deployment import prepare
    from crosscheck.physics.riser import axial_mode

    _, p = prepare(opening)
    step = output["resolved_step"]
    assert step <= axial_mode(p).half_period / 20 * (1 + 1e-12)
    t = data["t"].to_numpy(float)
    lo, hi = output["resolved_window"]
    inside = np.diff(t[(t >= lo) & (t <= hi)])
    assert inside.max() <= step * (1 + 1e-9)
    assert np.all(np.diff(t) > 0)  # the times increase strictly (a left limit is one ulp before)


@pytest.mark.parametrize("name", ["lagrange", "exudyn", "pymunk"])
def test_a_uniform_grid_on_request_keeps_the_event_rows(opening, name):
    """``simulation.output_grid = "uniform"``: output_step everywhere, the events' rows kept
    (an adaptive backend's and two fixed-step engines', one of them with its tension
    interpolated between its steps)."""
    from crosscheck.backends import REGISTRY

    tr = REGISTRY[name]().run(opening.replace(**{"simulation.output_grid": "uniform"}))
    output = tr.meta["output"]
    assert output["grid"] == "uniform" and "resolved_step" not in output
    t = tr.data["t"].to_numpy(float)
    ordinary = t[tr.data["event"] == ""]
    assert np.allclose(np.diff(ordinary[:-1]), opening.simulation.output_step, rtol=1e-9)
    assert tr.data["tension"].max() == tr.events["snatch_load"]["tension"]


def test_a_bad_output_grid_is_one_clear_error(opening):
    from crosscheck.errors import ScenarioError

    with pytest.raises(ScenarioError, match="simulation.output_grid.*resolved, uniform"):
        opening.replace(**{"simulation.output_grid": "fine"})


def test_the_comparison_takes_one_row_per_time():
    """A repeated time (a right-continuous event's row beside a sample) compares as the row
    after; the grid stays the reference's."""
    import pandas as pd

    from crosscheck.compare import compare_frames, distinct_times

    t = np.linspace(0.0, 1.0, 11)
    ref = pd.DataFrame({"t": t, "x_b": t, "y_b": 2 * t})
    other = pd.DataFrame(
        {
            "t": np.insert(t, 5, t[5]),
            "x_b": np.insert(t, 5, 99.0),
            "y_b": np.insert(2 * t, 5, 99.0),
            "event": [""] * 5 + ["riser_slack"] + [""] * 6,
        }
    )
    assert len(distinct_times(other)) == 11
    assert distinct_times(other)["x_b"].iloc[5] == t[5]  # the row after: the last one
    result = compare_frames(other, ref, channels=["x_b", "y_b"])
    assert result.channels["x_b"].max_abs == 0.0


@pytest.mark.parametrize("name", ["lagrange", "exudyn", "exudyn-tree", "mujoco", "pymunk"])
def test_a_short_runs_csv_keeps_every_rows_time(tmp_path, name):
    """The resolved rows outnumber the output samples of a short descent: the CSV still
    writes only the output grid's times with its decimals, so that the end of the filling and
    its left limit, one ulp apart, read back as two increasing times; the left limit's row
    holds the rigid riser's opening load (t_d + t_f is still the filling's in floating point:
    on a fixed-step engine the run's end there, not the next segment's start)."""
    from crosscheck.backends import REGISTRY
    from crosscheck.scenario import load_scenario

    scenario = load_scenario(
        ROOT / "models" / "zhu_liu_2009_inflation.toml", ["simulation.stop_altitude=1300"]
    )
    tr = REGISTRY[name]().run(scenario)
    assert np.median(np.diff(tr.t)) < scenario.simulation.output_step  # mostly resolved rows
    back = pd.read_csv(tr.to_csv(tmp_path / f"{name}.csv"), float_precision="round_trip")
    assert np.array_equal(back["t"].to_numpy(float), tr.t)
    assert np.all(np.diff(back["t"]) > 0)
    names = back["event"].fillna("")
    left = back[names.str.contains("end_of_fill_left_limit")]
    right = back[names.str.split(";").apply(lambda n: "end_of_fill" in n)]
    assert float(left["t"].iloc[0]) < float(right["t"].iloc[0])
    assert "opening_load" in left["event"].iloc[0]  # the rigid riser's: the left limit
    assert float(left["tension"].iloc[0]) == back["tension"].max()
