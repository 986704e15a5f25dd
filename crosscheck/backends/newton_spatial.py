"""``newton`` in three dimensions (MODEL.md §11.6): the run of the compiled Newton–Euler
kernel (:mod:`.newton_spatial_kernel`) from a spatial deployment state, and its raw channels.

The integration, the events and the taut/slack switching are those of the planar ``newton``
(DOP853 compiled, :func:`crosscheck.integrate.solve`): stop altitude and design altitude,
the elastic riser's taut/slack switches located and restarted at, its bodies closing on
each other.  The raw channels are the spatial contract's (``t``, ``r_p``, ``v_p``, ``q_p``,
``omega_p``, ``r_b``, ``v_b``, ``q_b``, ``omega_b``, ``tension``, ``riser_length``,
``riser_rate``, ``work``) plus ``quaternion_drift``: the largest | |q| − 1 | of the two bodies
at each sample, which the run limits to ``max_quaternion_drift`` as the riser's length
drift is limited to ``max_drift``.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import BackendError
from ..integrate import precompile, solve
from ..physics import params as P
from ..physics.riser import closing_on_each_other
from ..physics.switching import configurator
from . import newton_spatial_kernel as K
from .base import RawSolution, opening_series, rows_from_runs, solution_to_raw, switch_events
from .spatial_columns import backwards_flight_error, check_quaternion_drift


def spatial_setup(start, p: np.ndarray, settings) -> tuple[np.ndarray, np.ndarray]:
    """The initial state (27) and the parameters with the Baumgarte and quaternion gains."""
    omega = settings.baumgarte_omega
    pp = np.concatenate(
        (p, [2.0 * settings.baumgarte_zeta * omega, omega**2, settings.quaternion_gain])
    )
    y0 = np.concatenate(
        (
            start.r_p,
            start.v_p,
            start.q_p,
            start.omega_p,
            start.r_b,
            start.v_b,
            start.q_b,
            start.omega_b,
            [0.0],
        )
    ).astype(float)
    return y0, pp


def spatial_prepare_kernel(start, p: np.ndarray, settings) -> None:
    """Load (or compile) the kernel and the tension's sampler, outside the run's wall time."""
    y0, pp = spatial_setup(start, p, settings)
    precompile(K.KERNEL, y0, start.time, pp, K.EVENT_KINDS)
    K.tensions(np.array([start.time]), y0[None, :], pp)
    K.riser_of_samples(y0[None, :], pp)
    K.backwards_at(np.array([start.time]), y0[None, :], pp)


def _norms(quaternions: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(quaternions * quaternions, axis=1))


def spatial_channels(sol, pp: np.ndarray) -> dict[str, np.ndarray]:
    """The raw channels of an integrator ``Solution`` (the quaternions normalised)."""
    ys = sol.y
    n_p, n_b = _norms(ys[:, K.Q_P : K.Q_P + 4]), _norms(ys[:, K.Q_B : K.Q_B + 4])
    d, d_dot = K.riser_of_samples(ys, pp)
    return {
        "t": sol.t,
        "r_p": ys[:, K.R_P : K.R_P + 3],
        "v_p": ys[:, K.V_P : K.V_P + 3],
        "q_p": ys[:, K.Q_P : K.Q_P + 4] / n_p[:, None],
        "omega_p": ys[:, K.W_P : K.W_P + 3],
        "r_b": ys[:, K.R_B : K.R_B + 3],
        "v_b": ys[:, K.V_B : K.V_B + 3],
        "q_b": ys[:, K.Q_B : K.Q_B + 4] / n_b[:, None],
        "omega_b": ys[:, K.W_B : K.W_B + 3],
        "tension": K.tensions(sol.t, ys, pp),
        "riser_length": d,
        "riser_rate": d_dot,
        "work": ys[:, K.WORK],
        "quaternion_drift": np.maximum(np.abs(n_p - 1.0), np.abs(n_b - 1.0)),
    }


def solve_spatial(name: str, scenario, start, p: np.ndarray, settings) -> RawSolution:
    """Integrate the spatial descent from ``start`` (a
    :class:`~crosscheck.physics.spatial_deployment.SpatialDeploymentState`) with the packed
    parameters ``p`` until the stop altitude or ``max_time``.

    Raises :class:`BackendError` (one line) when the integration fails, the bodies close on
    each other, a quaternion's norm drifts beyond ``settings.max_quaternion_drift``, or a
    sample has a body flying backwards along its axis (α_t = π).
    """
    y0, pp = spatial_setup(start, p, settings)
    sim = scenario.simulation
    riser_mode = configurator(K.riser_of, K.RISER_EVENT)

    def configure(params, t, y, cause):
        if cause == K.APPROACH_EVENT:
            d, _ = K.riser_of(y, params)
            if closing_on_each_other(d, params):
                raise BackendError(
                    f"the riser's length fell below 1e-3 of its unstretched length at "
                    f"t = {t:.6g} s: the bodies close on each other"
                )
        return riser_mode(params, t, y, cause)

    def run(t_end, dt_out):
        return solve(
            K.KERNEL,
            y0,
            start.time,
            t_end,
            dt_out,
            pp,
            kinds=K.EVENT_KINDS,
            rtol=settings.rtol,
            atol=settings.atol,
            max_step=settings.max_step,
            breakpoints=P.time_breakpoints(p),
            configure=configure,
        )

    sol = run(start.time + sim.max_time, sim.output_step)
    raw = solution_to_raw(name, sol, closing_event=K.CLOSING_EVENT)
    raw.fine = opening_series(
        run,
        lambda tt, yy, pv: K.tensions(tt, yy, np.concatenate((pv, pp[P.N_PARAMS :]))),
        start.time,
        p,
        sim.max_time,
    )
    if p[P.ELASTIC] != 0.0:
        raw.events["riser_switches"] = switch_events(sol, p, K.RISER_EVENT)

    def channels_of(s):
        return spatial_channels(s, pp)

    raw.channels.update(channels_of(sol))
    raw.stats["quaternion_drift_max"] = check_quaternion_drift(
        name, sol.t, raw.channels["quaternion_drift"], settings.max_quaternion_drift
    )
    backwards = K.backwards_at(sol.t, sol.y, pp)
    if backwards >= 0:
        raise backwards_flight_error(name, sol.t[backwards])
    raw.rows_at = rows_from_runs(run, channels_of)
    if "design_altitude" in raw.events:
        v = sol.event_y[1][K.V_B : K.V_B + 3]
        raw.events["design_altitude"]["v_b"] = math.sqrt(float(v @ v))
    return raw
