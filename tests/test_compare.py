"""The comparison metrics against hand computations."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from crosscheck.compare import ComparisonError, compare_frames


def _frame(t, **cols):
    return pd.DataFrame({"t": t, **cols})


def test_metrics_by_hand():
    t = np.linspace(0, 1, 101)
    r = np.sin(t)
    a = r + 0.01 * t
    c = compare_frames(_frame(t, v_b=a), _frame(t, v_b=r), channels=["v_b"])
    m = c.channels["v_b"]
    d = 0.01 * t
    assert m.max_abs == pytest.approx(0.01) and m.t_worst == pytest.approx(1.0)
    assert m.rms == pytest.approx(np.sqrt(np.mean(d * d)))
    assert m.nrms == pytest.approx(m.rms / (r.max() - r.min()))
    assert m.theil == pytest.approx(m.rms / (np.sqrt(np.mean(a * a)) + np.sqrt(np.mean(r * r))))


def test_identical_curves_score_zero_and_position_is_a_distance():
    t = np.linspace(0, 2, 50)
    f = _frame(t, x_b=3 * t, y_b=-t, v_b=np.ones_like(t))
    g = _frame(t, x_b=3 * t + 0.3, y_b=-t + 0.4, v_b=np.ones_like(t))
    c = compare_frames(f, f)
    assert all(m.max_abs == 0 and m.theil == 0 for m in c.channels.values())
    assert compare_frames(g, f).channels["position"].max_abs == pytest.approx(0.5)


def test_other_sampling_is_interpolated_onto_the_overlap():
    t_ref = np.linspace(0, 10, 1001)
    t_dig = np.linspace(2, 8, 30)  # a digitised figure: 30 points over part of the span
    c = compare_frames(_frame(t_dig, v_b=2 * t_dig), _frame(t_ref, v_b=2 * t_ref), channels=["v_b"])
    assert c.t_start == pytest.approx(2) and c.t_end == pytest.approx(8)
    assert c.channels["v_b"].max_abs < 1e-12


def test_short_overlap_is_an_error_not_a_pass():
    t = np.linspace(0, 1, 100)
    with pytest.raises(ComparisonError, match="overlap"):
        compare_frames(_frame(t + 5, v_b=t), _frame(t, v_b=t))
    with pytest.raises(ComparisonError, match="covers"):
        compare_frames(_frame(t * 0.2, v_b=t), _frame(t, v_b=t), min_fraction=0.5)
    with pytest.raises(ComparisonError, match="tension"):
        compare_frames(_frame(t, v_b=t), _frame(t, v_b=t), channels=["tension"])
