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
