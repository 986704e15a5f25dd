"""The result type's events and invariants: read through typed, read-only views of ``meta``
(which stays what the JSON record holds), and read so in the report, the regression checks,
the command line and the comparison."""

from __future__ import annotations

import ast
import re

import numpy as np
import pandas as pd
import pytest

from crosscheck.trajectory import COLUMNS, Trajectory
from tests.conftest import ROOT

#: the modules that read a run's events and invariants through the views only
VIEW_READERS = (
    "crosscheck/cli.py",
    "crosscheck/compare.py",
    *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "crosscheck" / "report").glob("*.py")),
    *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "crosscheck" / "regression").glob("*.py")),
)


def _trajectory(meta):
    return Trajectory(data=pd.DataFrame({c: np.zeros(3) for c in COLUMNS}), meta=meta)


def test_events_and_invariants_are_read_only_views_of_the_record():
    events = {"stop": {"t": 3.0, "x_b": 1.0}, "deployment": {"t": 0.0, "x_b": 0.0}}
    tr = _trajectory({"events": events, "invariants": {"riser_drift_max_m": 1e-9}})
    assert dict(tr.events) == events and tr.events["stop"]["t"] == 3.0
    assert dict(tr.invariants) == {"riser_drift_max_m": 1e-9}
    with pytest.raises(TypeError):
        tr.events["stop"] = {}  # type: ignore[index]
    with pytest.raises(TypeError):
        tr.invariants["x"] = 1.0  # type: ignore[index]
    assert tr.meta["events"] is events  # the record is what the JSON holds, untouched


def test_a_table_without_its_record_has_no_events(tmp_path):
    tr = _trajectory({})
    assert dict(tr.events) == {} and dict(tr.invariants) == {}
    tr.to_csv(tmp_path / "x.csv")
    assert dict(Trajectory.from_csv(tmp_path / "x.csv").events) == {}


@pytest.mark.parametrize("path", VIEW_READERS)
def test_the_converted_readers_do_not_index_meta_for_events_or_invariants(path):
    text = (ROOT / path).read_text(encoding="utf-8")
    ast.parse(text)  # a module, not a stale name
    found = re.findall(r"""meta(?:\[|\.get\()\s*["'](?:events|invariants)["']""", text)
    # build.py writes the record's invariants into the report's JSON: that is the record
    allowed = 1 if path.endswith("report/build.py") else 0
    assert len(found) <= allowed, f"{path}: {found}"


# ----------------------------------------------------------------------------- columns, no pandas
def _columns(n=5, seed=0):
    rng = np.random.default_rng(seed)
    cols = {c: rng.normal(size=n) * 10.0 ** rng.integers(-8, 8) for c in COLUMNS}
    cols["t"] = 61.0 + 0.01 * np.arange(n)
    cols["tension"][1] = np.nan  # a backend without a tension writes empty fields
    cols["tension"][2] = -0.0
    cols["energy"] = np.full(n, np.inf)
    return cols


def test_a_trajectory_of_columns_writes_the_csv_pandas_writes(tmp_path):
    """The CSV written from the columns (no pandas) is, byte for byte, what pandas writes with
    ``float_format="%.17g"`` and the output grid's times, and reads back to the same floats."""
    from crosscheck.trajectory import time_strings

    cols = _columns()
    t = Trajectory(cols, {"backend": "x"})
    path = t.to_csv(tmp_path / "x.csv")
    frame = pd.DataFrame(cols)
    frame["t"] = time_strings(frame["t"].to_numpy())
    assert path.read_text() == frame.to_csv(index=False, float_format="%.17g")
    back = Trajectory.from_csv(path)
    for c in t.columns:
        np.testing.assert_array_equal(back[c], t[c])


def test_a_trajectory_of_columns_and_of_a_frame_are_the_same(tmp_path):
    import pickle

    cols = _columns(seed=1)
    a, b = Trajectory(cols, {"backend": "a"}), Trajectory(pd.DataFrame(cols), {"backend": "a"})
    assert a.columns == b.columns == [*COLUMNS, "energy"] and a.extras == ["energy"]
    assert len(a) == len(b) == 5
    for c in a.columns:
        np.testing.assert_array_equal(a[c], b[c])
    pd.testing.assert_frame_equal(a.data, b.data)
    c = pickle.loads(pickle.dumps(a))  # to and from the report's worker processes
    assert c.meta == a.meta and c.columns == a.columns
    with pytest.raises(AttributeError):
        a.meta = {}
    with pytest.raises(Exception, match="lacks columns: tension"):
        Trajectory({k: v for k, v in cols.items() if k != "tension"})


def test_a_run_imports_no_pandas():
    """``crosscheck run`` builds its table from columns and writes the CSV itself: pandas
    (0.4 s of a process that computes for 0.1 s) is not imported."""
    import subprocess
    import sys

    code = (
        "import sys, tempfile\n"
        "from crosscheck.cli import main\n"
        f"main(['run', {str(ROOT / 'models' / 'zhu_liu_2009.toml')!r}, "
        "'--out', tempfile.mkdtemp()])\n"
        "print('pandas' in sys.modules, file=sys.stderr)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert done.stderr.strip().splitlines()[-1] == "False", done.stderr


def test_the_output_grid_has_one_row_per_grid_time():
    """An event row a few ns after a grid time (the riser taut 2e-8 s after deployment) is
    not kept beside that grid time's own row: one row per grid time, and the stop."""
    t = np.array([61.0, 61.0 + 2e-8, 61.005, 61.01, 61.02, 61.025])
    cols = {c: np.arange(len(t), dtype=float) for c in COLUMNS}
    cols["t"] = t
    grid = Trajectory(cols, {"output": {"output_step": 0.01}}).on_grid()
    np.testing.assert_array_equal(grid.t, [61.0, 61.01, 61.02, 61.025])
    np.testing.assert_array_equal(grid["x_b"], [0.0, 3.0, 4.0, 5.0])
