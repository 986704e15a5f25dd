"""A spatial run's table (MODEL.md §11.5) from a backend's raw channels.

The raw-solution contract of a spatial backend (``_solve`` when ``scenario.simulation.spatial``,
``start`` a :class:`~crosscheck.physics.spatial_deployment.SpatialDeploymentState`), sampled
on the output grid:

- ``t`` (n,); ``r_p``, ``v_p``, ``r_b``, ``v_b`` (n, 3) in world axes;
- ``q_p``, ``q_b`` (n, 4): unit quaternions (w, x, y, z), body → world
  (:mod:`crosscheck.physics.frames`); ``omega_p``, ``omega_b`` (n, 3) in world axes;
- ``tension``, ``riser_length`` (d = |A − C|) and ``riser_rate`` (n,) for a backend with a
  riser (d and ḋ are computed from the bodies' states where the backend leaves them out);
- optionally ``energy`` and ``work`` (n,), J: a balance of the backend's own (``point-mass``),
  or ``work`` alone, the integrated :func:`~crosscheck.physics.spatial_energy.power3`;
- extras (``quaternion_drift``, ...), kept as columns after the §11.5 ones.

A backend without attitude (``point-mass``) gives ``t``, ``r_b``, ``v_b`` (and ``r_p``,
``v_p`` where it places P); the attitude columns are then NaN.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import BackendError
from ..physics import params as P
from ..physics.spatial_geometry import body_channels, winds3
from ..trajectory import SPATIAL_COLUMNS

VECTORS = ("r_p", "v_p", "r_b", "v_b", "omega_p", "omega_b")
QUATERNIONS = ("q_p", "q_b")
_XYZ = {"r": ("x", "y", "z"), "v": ("vx", "vy", "vz")}


def _floats(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


def spatial_columns(
    channels: dict[str, Any], p: np.ndarray, scenario, riser: bool, drift: bool
) -> dict[str, np.ndarray]:
    """The §11.5 columns, in order, then the extras, from a spatial backend's raw channels.

    ``riser``: the backend has a riser (``RISER_TENSION``): its ``riser_length`` and
    ``riser_rate`` default to the bodies' |A − C| and its rate.  ``drift``: its riser length
    is not exact (``CONSTRAINT_DRIFT``): a rigid riser's ``riser_drift`` = d − lc is added,
    as in the plane.
    """
    ch = dict(channels)
    t = _floats(ch.pop("t"))
    n = len(t)
    nan = np.full(n, np.nan)
    vec = {k: _floats(ch.pop(k)) for k in VECTORS if k in ch}
    quat = {k: _floats(ch.pop(k)) for k in QUATERNIONS if k in ch}
    out: dict[str, np.ndarray] = {"t": t}
    for key, arr in vec.items():
        kind, body = key.split("_")
        if kind == "omega":
            names = tuple(f"omega_{a}_{body}" for a in "xyz")
        else:
            names = tuple(f"{c}_{body}" for c in _XYZ[kind])
        for i, name in enumerate(names):
            out[name] = arr[:, i]
    for body in ("p", "b"):
        if f"v_{body}" in vec:
            out[f"v_{body}"] = np.linalg.norm(vec[f"v_{body}"], axis=1)  # inertial, as §7
    if len(quat) == 2 and all(k in vec for k in VECTORS):
        axes, angles, geometry = body_channels(
            t,
            vec["r_p"],
            vec["v_p"],
            quat["q_p"],
            vec["omega_p"],
            vec["r_b"],
            vec["v_b"],
            quat["q_b"],
            vec["omega_b"],
            p,
        )
        for j, body in enumerate(("p", "c", "b")):
            for k, a in enumerate("xyz"):
                out[f"e{a}_{body}"] = axes[:, 3 * j + k]
        for j, name in enumerate(("phi_p", "phi_c", "phi_b", "alpha_p", "alpha_b")):
            out[name] = angles[:, j]
        if riser:
            out["riser_length"] = _floats(ch.pop("riser_length", geometry[:, 0]))
            out["riser_rate"] = _floats(ch.pop("riser_rate", geometry[:, 1]))
    for key, value in ch.items():
        out[key] = _floats(value) if np.asarray(value).dtype.kind in "fiub" else value
    table = {c: out.pop(c, nan.copy()) for c in SPATIAL_COLUMNS}
    table.update(out)
    if scenario.wind is not None:  # the wind at P's CM, as the planar wind_x, wind_y
        r = np.column_stack((table["x_p"], table["y_p"], table["z_p"]))
        if np.isfinite(r).all():
            w = winds3(t, _floats(r), p)
            table.update(wind_x=w[:, 0], wind_y=w[:, 1], wind_z=w[:, 2])
    if drift and "riser_drift" not in table and not scenario.riser.elastic:
        table["riser_drift"] = table["riser_length"] - p[P.LC]
    return table


def deployment_record(start) -> dict[str, Any]:
    """The ``deployment`` event of a spatial run: B's CM, its speed and airspeed, the flight
    path's elevation above the horizontal (deg) and its azimuth (deg, h(ψ))."""
    v = np.asarray(start.v_b, dtype=float)
    return {
        "t": start.time,
        "x_b": float(start.r_b[0]),
        "y_b": float(start.r_b[1]),
        "z_b": float(start.r_b[2]),
        "v_b": float(np.linalg.norm(v)),
        "airspeed": start.airspeed,
        "flight_path_angle_deg": math.degrees(math.atan2(v[1], math.hypot(v[0], v[2]))),
        "azimuth_deg": math.degrees(math.atan2(v[2], v[0])),
    }


# ------------------------------------------------------------- a spatial run's own failures
def check_quaternion_drift(name: str, t: np.ndarray, drift: np.ndarray, limit: float) -> float:
    """The largest | |q| − 1 | of a maximal-coordinate run's samples (MODEL.md §11.1); a
    :class:`BackendError` in one line when it exceeds ``limit`` (``max_quaternion_drift``)."""
    worst = float(np.max(drift))
    if not worst <= limit:
        i = int(np.argmax(drift))
        raise BackendError(
            f"{name}: a quaternion's norm drifts by {worst:.3g} (at t = {t[i]:.6g} s) > "
            f"max_quaternion_drift {limit:g}: tighten solver.{name}"
        )
    return worst


def backwards_flight_error(name: str, t: float) -> BackendError:
    """The one-line error of a body flying backwards along its axis at ``t`` (α_t = π,
    MODEL.md §11.3), for the backend ``name`` to raise."""
    return BackendError(
        f"{name}: a body flies backwards along its axis at t = {t:.6g} s (total angle of "
        "attack 180°, where the normal force has no direction)"
    )
