"""The paper's case: lagrange, newton (and the others in their own files) agree, and the
invariants hold over the whole descent."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from crosscheck.backends import REGISTRY, BackendError, Capability, get_backend
from crosscheck.scenario import load_scenario
from crosscheck.tolerances import AGREEMENT, EXTENSION_AGREEMENT

from .conftest import MODELS


@pytest.fixture(scope="module")
def newton_paper(paper):
    """newton at its own tolerance (rtol = atol = 1e-11).  Tighter, its error estimate sits on
    round-off: at 1e-12 it took 530,113 steps instead of 8,314 and ended 16 times farther
    from lagrange (1.3e-9 m against 8.4e-11 m)."""
    return get_backend("newton").run(paper)


def _differences(a, b):
    a, b = a.on_grid(), b.on_grid()  # row by row: the output grid (no event rows)
    n = min(len(a), len(b)) - 1  # the last rows are the two stops, at slightly other times
    assert np.allclose(a.t[:n], b.t[:n], rtol=0, atol=1e-9)
    pos = np.hypot(a["x_b"][:n] - b["x_b"][:n], a["y_b"][:n] - b["y_b"][:n])
    ten = np.abs(a["tension"][:n] - b["tension"][:n]) / np.max(b["tension"])
    return float(pos.max()), float(ten.max())


PAPER_BACKENDS = sorted(b for b in REGISTRY if b != "lagrange")


@pytest.mark.parametrize("backend", PAPER_BACKENDS)
def test_every_backend_agrees_with_lagrange_on_the_paper_case(
    backend, paper, lagrange_paper, newton_paper
):
    """The declared agreement (crosscheck.tolerances.AGREEMENT), over the whole descent."""
    tol = AGREEMENT[backend]
    tr = newton_paper if backend == "newton" else get_backend(backend).run(paper)
    pos, ten = _differences(tr, lagrange_paper)
    assert pos < tol["position_m"]
    if Capability.RISER_TENSION in REGISTRY[backend].capabilities:
        assert ten < tol["tension_rel_peak"]
    else:
        assert np.isnan(tr["tension"]).all()
    assert tr.t[-1] == pytest.approx(lagrange_paper.t[-1], abs=5e-3)


def test_agreement_covers_the_registry():
    assert set(AGREEMENT) == set(REGISTRY)
    for table in EXTENSION_AGREEMENT.values():
        assert set(table) <= set(REGISTRY)


EXTENSION_CASES = [(case, b) for case, table in EXTENSION_AGREEMENT.items() for b in table]


@functools.cache
def _extension_run(case: str, backend: str, **settings):
    return get_backend(backend).run(load_scenario(MODELS / f"{case}.toml"), **settings)


@pytest.mark.parametrize(("case", "backend"), EXTENSION_CASES)
def test_agreement_on_the_extended_paper_cases(case, backend):
    """MODEL.md §10 on the paper's case: every declared backend against lagrange, over the
    whole descent, and at the snatch and opening peaks (the backends' fine series)."""
    tol = EXTENSION_AGREEMENT[case][backend]
    ref = _extension_run(case, "lagrange", rtol=1e-12, atol=1e-12)
    tr = _extension_run(case, backend)
    tr, ref = tr.on_grid(), ref.on_grid()  # row by row: the output grid (no event rows)
    n = min(len(tr), len(ref)) - 1
    assert np.allclose(tr.t[:n], ref.t[:n], rtol=0, atol=1e-9)
    pos = np.hypot(tr["x_b"][:n] - ref["x_b"][:n], tr["y_b"][:n] - ref["y_b"][:n])
    assert pos.max() < tol["position_m"]
    if "tension_rel_peak" in tol:
        peak = np.max(ref["tension"])
        assert (
            np.max(np.abs(tr["tension"][:n] - ref["tension"][:n])) / peak < tol["tension_rel_peak"]
        )
    if "riser_length_m" in tol:
        assert (
            np.max(np.abs(tr["riser_length"][:n] - ref["riser_length"][:n])) < tol["riser_length_m"]
        )
    if "load_rel_peak" in tol:
        peak = ref.meta["events"]["peak_tension"]["tension"]
        for event in ("snatch_load", "opening_load"):
            if event in ref.meta["events"]:
                a, b = tr.meta["events"][event], ref.meta["events"][event]
                assert abs(a["tension"] - b["tension"]) / peak < tol["load_rel_peak"], event
                assert abs(a["t"] - b["t"]) < 1e-3, event


@pytest.mark.parametrize("case", sorted(EXTENSION_AGREEMENT))
@pytest.mark.parametrize("backend", ["lagrange", "newton"])
def test_energy_balance_closes_on_the_extended_cases(case, backend):
    """With the inflation's sink, the riser's strain and damping, the wind (Jacobi function)."""
    tr = _extension_run(case, backend)
    assert tr.meta["invariants"]["energy_residual_relative"] < 1e-7


def test_point_mass_tracks_the_trajectory_only(paper, lagrange_paper):
    pm = get_backend("point-mass").run(paper)
    n = min(len(pm), len(lagrange_paper)) - 1
    pos = np.hypot(
        pm["x_b"][:n] - lagrange_paper["x_b"][:n], pm["y_b"][:n] - lagrange_paper["y_b"][:n]
    ).max()
    assert pos < AGREEMENT["point-mass"]["position_m"]
    assert np.isnan(pm["tension"]).all() and np.isnan(pm["phi_b"]).all()
    # its own energy balance (½ m v² + m g y against the drag's work, integrated exactly)
    assert pm.meta["invariants"]["energy_residual_relative"] < 1e-10
    assert pm["work"][-1] < 0


def test_lagrange_transverse_riser_force_vanishes(lagrange_paper):
    inv = lagrange_paper.meta["invariants"]
    assert inv["transverse_force_relative"] < 1e-6
    tension = lagrange_paper["tension"]
    assert np.all(np.abs(lagrange_paper["transverse_force"]) < 1e-6 * np.abs(tension).max())


def test_newton_riser_drift_stays_below_1e_6_m(newton_paper, paper):
    assert newton_paper.meta["invariants"]["riser_drift_max_m"] < 1e-6
    # without stabilization and with a loose tolerance the drift grows: the check can fail
    settings = {"rtol": 1e-3, "atol": 1e-3, "baumgarte_omega": 0.0}
    with pytest.raises(BackendError, match="drifts"):  # by default a failure
        get_backend("newton").run(paper, **settings)
    loose = get_backend("newton").run(paper, **settings, max_drift=1.0, max_energy_residual=1.0)
    assert loose.meta["invariants"]["riser_drift_max_m"] > 1e-6
    # a drift past 1e-6 m is reported as a warning, a small one is not
    assert any("drift" in w for w in loose.meta["warnings"])
    assert not any("drift" in w for w in newton_paper.meta["warnings"])


@pytest.mark.parametrize("which", ["lagrange", "newton"])
def test_energy_balance_closes(which, lagrange_paper, newton_paper):
    tr = {"lagrange": lagrange_paper, "newton": newton_paper}[which]
    inv = tr.meta["invariants"]
    # E − E0 − W, including the apparent mass's kinetic energy and the frozen-density work
    assert inv["energy_residual_relative"] < 1e-6
    assert abs(tr["work"][-1]) > 0.5 * abs(tr["energy"][0] - tr["energy"][-1])


def test_energy_balance_detects_a_missing_apparent_mass_energy(lagrange_paper, paper):
    """Leave the apparent mass's kinetic energy out of E and the balance no longer closes."""
    from crosscheck.invariants import energy_balance, relative_energy_residual
    from crosscheck.physics import params as P

    # from the samples, as for a backend that does not integrate the work itself
    balance = ("energy", "work", "energy_residual")
    columns = {c: lagrange_paper[c] for c in lagrange_paper.data.columns if c not in balance}
    p = P.pack(paper)
    good = relative_energy_residual(energy_balance(columns, p))
    p[[P.K11, P.K22, P.K66]] = 0.0
    wrong = relative_energy_residual(energy_balance(columns, p))
    assert good < 1e-6 and wrong > 100 * good


def test_read_only_columns_give_the_same_balance_and_no_second_compilation(lagrange_paper, paper):
    """pandas gives read-only columns (copy-on-write): the balance is the same, and the
    compiled function keeps its one signature (a read-only array would be a second type)."""
    from crosscheck.invariants import _energy_and_power, energy_balance
    from crosscheck.physics import params as P

    balance = ("energy", "work", "energy_residual")
    columns = {
        c: np.array(lagrange_paper[c]) for c in lagrange_paper.data.columns if c not in balance
    }
    p = P.pack(paper)
    writeable = energy_balance(columns, p)
    for values in columns.values():
        values.flags.writeable = False
    read_only = energy_balance(columns, p)
    for key, values in writeable.items():
        assert np.array_equal(values, read_only[key]), key
    assert len(_energy_and_power.signatures) == 1, _energy_and_power.signatures


def test_stop_is_exact_and_samples_on_the_grid(lagrange_paper, newton_paper, paper):
    for tr in (lagrange_paper.on_grid(), newton_paper.on_grid()):
        assert tr["y_b"][-1] == pytest.approx(paper.simulation.stop_altitude, abs=1e-9)
        k = np.round((tr.t[:-1] - tr.t[0]) / paper.simulation.output_step)
        assert np.allclose(tr.t[:-1], tr.t[0] + k * paper.simulation.output_step, atol=1e-12)
        assert np.all(np.diff(k) == 1)
        assert np.all(tr["y_b"][:-1] > paper.simulation.stop_altitude)
