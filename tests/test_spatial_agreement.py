"""The spatial formulations against newton in three dimensions (MODEL.md §11, issue 28):
position, tension, riser length, the total angles of attack and the projectile's spin over
the whole descent of each spatial scenario, within
:data:`crosscheck.tolerances.SPATIAL_AGREEMENT`."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from crosscheck.backends import REGISTRY, Capability, get_backend
from crosscheck.backends.base import required_capabilities
from crosscheck.scenario import load_scenario
from crosscheck.tolerances import SPATIAL_AGREEMENT

from .conftest import MODELS

SPATIAL_BACKENDS = sorted(
    n for n, c in REGISTRY.items() if Capability.SPATIAL in c.capabilities and n != "newton"
)
CASES = [(case, b) for case, table in SPATIAL_AGREEMENT.items() for b in table]


@functools.cache
def _run(case: str, backend: str):
    return get_backend(backend).run(load_scenario(MODELS / f"{case}.toml")).on_grid()


def spatial_differences(tr, ref) -> dict[str, float]:
    """The metrics of SPATIAL_AGREEMENT between two spatial runs on their common grid (the
    stop rows apart)."""
    n = min(len(tr), len(ref)) - 1
    assert n > 10 and np.allclose(tr.t[:n], ref.t[:n], rtol=0, atol=1e-9)
    d = np.stack([tr[c][:n] - ref[c][:n] for c in ("x_b", "y_b", "z_b")])
    out = {"position_m": float(np.max(np.linalg.norm(d, axis=0)))}
    if not np.isnan(ref["tension"]).all() and not np.isnan(tr["tension"]).all():
        peak = np.max(np.abs(ref["tension"]))
        out["tension_rel_peak"] = float(
            np.max(np.abs(tr["tension"][:n] - ref["tension"][:n])) / peak
        )
        out["riser_length_m"] = float(
            np.max(np.abs(tr["riser_length"][:n] - ref["riser_length"][:n]))
        )
    if not np.isnan(tr["alpha_b"]).all():
        out["alpha_rad"] = max(
            float(np.nanmax(np.abs(tr[f"alpha_{b}"][:n] - ref[f"alpha_{b}"][:n]))) for b in "pb"
        )
        spin = [sum(t[f"omega_{a}_b"][:n] * t[f"e{a}_b"][:n] for a in "xyz") for t in (tr, ref)]
        out["spin_rel"] = float(np.max(np.abs(spin[0] - spin[1])) / np.max(np.abs(spin[1])))
    return out


def test_every_spatial_backend_makes_a_claim_on_every_spatial_scenario():
    for case, table in SPATIAL_AGREEMENT.items():
        need = required_capabilities(load_scenario(MODELS / f"{case}.toml"))
        able = {b for b in SPATIAL_BACKENDS if need in REGISTRY[b].capabilities}
        assert set(table) == able, case


@pytest.mark.parametrize(("case", "backend"), CASES)
def test_each_spatial_backend_agrees_with_newton(case, backend):
    tol = SPATIAL_AGREEMENT[case][backend]
    got = spatial_differences(_run(case, backend), _run(case, "newton"))
    for metric, limit in tol.items():
        assert got[metric] <= limit, (metric, got[metric], limit)
