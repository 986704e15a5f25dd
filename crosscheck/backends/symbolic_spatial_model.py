"""The ``symbolic`` backend's spatial model: Kane's equations by ``sympy.physics.mechanics``.

MODEL.md §11.1, §11.2, §11.6.  ``KanesMethod`` builds the system from its parts, in
minimal coordinates, independently of ``newton``'s Newton–Euler equations:

- the inertial frame N (x downrange, y up, z = x × y);
- q (rigid riser, 11): B's CM position (x_b, y_b, z_b, world axes); B's attitude as
  body-fixed angles (a_b, b_b, c_b) from the line of fire's frame F (F.x = h(ψ) the line of
  fire, F.y = N.y, F.z = F.x × F.y): the rotation about F.z by a_b, then about the new y by
  b_b, then about the new x (the body's axis) by c_b, so that e_b = (cos b cos a,
  cos b sin a, −sin b) in F's axes; the riser's direction ê by the same first two angles
  (a_c, b_c); P's attitude (a_p, b_p, c_p) as B's.  The elastic riser adds its length d
  (12).  In the plane (ψ = 0) a = −φ, b = c = 0: the frames are §1's exactly.  The
  sequence is singular where cos b = 0 (an axis along ±F.z, horizontal and square to the
  line of fire), far from a descent's axes; the backend refuses to come within
  90° − :data:`MAX_TILT_DEG` of it.  Measured from the line of fire, the angles rotate
  with the scenario's azimuth (MODEL.md §11.7's covariance);
- the generalized speeds u: B's CM velocity (world components), B's angular velocity in B's
  axes (ω_b·e_b, the spin, is u[3]), the riser angles' rates, P's angular velocity in P's
  axes, and ḋ; the kinematic differential equations q̇ = K(q)·u are sympy's;
- the points B_cm, A = B_cm − lb·e_b, C = A − ℓ·ê (ℓ = lc, or d) and P_cm = C − lp·e_p;
- the rigid bodies B and P, inertia dyadics diag(I_ax, J, J) in their own axes;
- the loads as symbols: a force (F_p, F_b, world components) at each CM with the weight, a
  torque (M_p, M_b, world components) on each body frame, and for the elastic riser the pull
  +T·ê at C and −T·ê at A.

Kane's method gives M(q)·u̇ = f(q, u, loads).  Besides it this module prints the partial
velocities of P's CM, V_p = ∂v_p/∂u (3 × n), and the rest of its acceleration a_p0 (u̇ = 0),
with which the backend adds the entrained air's inertia at run time (see
:mod:`.symbolic_spatial`).  Derived once per installation and configuration (rigid or
elastic riser) and cached beside the compiled kernels as the planar derivation is
(:func:`crosscheck._numba_cache.derived_file`); printed as Python and compiled by numba.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._numba_cache import derived_file, load_derived, store_derived
from .symbolic_model import _compiled

N_CONSTANTS = 11  # (mp, Jp, Iax_p, mb, Jb, Iax_b, lp, lc, lb, g, ψ)
N_LOADS = 13  # F_p (3), M_p (3), F_b (3), M_b (3), T
N_KINEMATICS = 33  # R_b (9, row by row), R_p (9), ê (3), r_p (3), v_p (3), ω_b (3), ω_p (3)
#: the tilt |b| of an axis (B's, the riser's, P's) out of the vertical plane of the line of
#: fire, beyond which the run stops: at |b| = 90° the angles are singular (the axis along
#: ±F.z); up to 80° the kinematic equations amplify round-off by at most 1/cos 80° = 5.8
MAX_TILT_DEG = 80.0
#: the tilt angles' places in q: B's, the riser's, P's
TILT_INDEX = (4, 7, 9)
TILT_NAMES = ("the projectile's axis", "the riser", "the parachute's axis")


@dataclass(frozen=True)
class SpatialEquations:
    """Kane's equations of one configuration, as numba-compiled functions printed from
    sympy's expressions; ``n`` coordinates and as many speeds; ``c`` is the tuple
    (mp, Jp, Iax_p, mb, Jb, Iax_b, lp, lc, lb, g, ψ), SI units, ψ the line of fire's
    azimuth (rad).  Each writes into ``out``:

    - ``kinematics(q, u, c, out)``: :data:`N_KINEMATICS` numbers, R_b and R_p (body → world,
      row by row), ê, r_p, v_p, ω_b and ω_p (world axes);
    - ``qdot(q, u, c, out)``: q̇ (n), the kinematic differential equations;
    - ``mass_forcing(q, u, loads, c, out)``: M row by row, then f (n² + n), M·u̇ = f, with
      ``loads`` the :data:`N_LOADS` numbers (F_p, M_p, F_b, M_b, T), weights left out;
    - ``parachute_partials(q, u, c, out)``: V_p (3 × n, row by row) and a_p0 (3): P's CM
      acceleration is V_p·u̇ + a_p0;
    - ``derivative(t, y, p, c)``: the integration's right-hand side ((q̇, u̇, Ẇ), whether
      u̇ is finite) with the shared physics' loads (:mod:`.symbolic_spatial`).
    """

    n: int
    elastic: bool
    kinematics: Callable[..., None]
    qdot: Callable[..., None]
    mass_forcing: Callable[..., None]
    parachute_partials: Callable[..., None]
    derivative: Callable[..., tuple]
    derive_time: float
    compile_time: float
    from_cache: bool = False


@functools.cache
def spatial_equations(elastic: bool = False) -> SpatialEquations:
    """The spatial equations of one configuration, compiled; derived once per installation
    (the cache of :func:`crosscheck.backends.symbolic_model.equations`), cached per process."""
    import sympy as sp

    started = time.perf_counter()
    path = _cache_file(elastic, sp.__version__)
    derived = _load(path)
    from_cache = derived is not None
    if derived is None:
        derived = _derive(elastic)
        store_derived(path, derived)
    loaded = time.perf_counter()
    module = _compiled(path.with_suffix(".py"), _source(derived, elastic))
    n = len(derived["args"]["q"])
    x = np.zeros(n)
    c = (1.0,) * N_CONSTANTS
    module.kinematics(x, x, c, np.empty(N_KINEMATICS))  # compiled (or loaded) here
    module.qdot(x, x, c, np.empty(n))
    module.mass_forcing(x, x, (0.0,) * N_LOADS, c, np.empty(n * (n + 1)))
    module.parachute_partials(x, x, c, np.empty(3 * n + 3))
    return SpatialEquations(
        n=n,
        elastic=elastic,
        kinematics=module.kinematics,
        qdot=module.qdot,
        mass_forcing=module.mass_forcing,
        parachute_partials=module.parachute_partials,
        derivative=module.derivative,
        derive_time=0.0 if from_cache else loaded - started,
        compile_time=time.perf_counter() - loaded,
        from_cache=from_cache,
    )


def derived_path(elastic: bool) -> Path:
    """Where the derivation of one configuration is kept (tests look for it)."""
    import sympy as sp

    return _cache_file(elastic, sp.__version__)


_HEADER = '''"""sympy's Kane equations for crosscheck's ``symbolic`` backend, spatial ({config}),
printed by crosscheck.backends.symbolic_spatial_model.  Generated: do not edit (any edit of
crosscheck generates it again, in a fresh directory)."""

import math

import numpy as np
from numba import njit

from crosscheck.backends.symbolic_spatial import _derivative3, _loads3

N = {n}
'''

_DERIVATIVE = '''

@njit(cache=CACHE)
def derivative(t, y, p, c):
    """((q̇, u̇, Ẇ), whether u̇ is finite) at (t, y): the loads from the shared physics."""
    q = y[:N]
    u = y[N : 2 * N]
    kin = np.empty({n_kin})
    kinematics(q, u, c, kin)
    qd = np.empty(N)
    qdot(q, u, c, qd)
    partials = np.empty(3 * N + 3)
    parachute_partials(q, u, c, partials)
    loads, m_a, i_a, f_p, m_p, f_b, m_b, tension = _loads3(t, y, kin, p)
    mf = np.empty(N * N + N)
    mass_forcing(q, u, loads, c, mf)
    return _derivative3(t, y, kin, qd, partials, mf, m_a, i_a, f_p, m_p, f_b, m_b, tension, p)
'''

_FUNCTIONS = (
    ("kinematics", ("q", "u", "c"), "R_b, R_p (row by row), ê, r_p, v_p, ω_b, ω_p into out"),
    ("qdot", ("q", "u", "c"), "q̇ into out"),
    ("mass_forcing", ("q", "u", "loads", "c"), "M row by row, then f, into out"),
    ("parachute_partials", ("q", "u", "c"), "V_p row by row, then a_p0, into out"),
)


def _source(derived: dict, elastic: bool) -> str:
    """The Python source of one configuration's module (see the planar ``_source``)."""
    import sympy as sp
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({"fully_qualified_modules": True, "standard": "python3"})
    args = derived["args"]
    n = len(args["q"])
    config = "elastic riser" if elastic else "rigid riser"
    text = [_HEADER.format(config=config, n=n)]
    for name, names, doc in _FUNCTIONS:
        common, results = sp.cse(derived[name])
        lines = ["", "", "@njit(cache=CACHE)", f"def {name}({', '.join(names)}, out):"]
        lines.append(f'    """{doc}"""')
        used = set().union(*(e.free_symbols for e in results), *(e.free_symbols for _, e in common))
        for a in names:
            lines += [
                f"    {printer.doprint(s)} = {a}[{i}]" for i, s in enumerate(args[a]) if s in used
            ]
        lines += [f"    {printer.doprint(s)} = {printer.doprint(e)}" for s, e in common]
        lines += [f"    out[{i}] = {printer.doprint(e)}" for i, e in enumerate(results)]
        text.append("\n".join(lines) + "\n")
    text.append(_DERIVATIVE.format(n_kin=N_KINEMATICS))
    return "".join(text)


def _cache_file(elastic: bool, sympy_version: str) -> Path:
    return derived_file(f"symbolic-spatial-{'elastic' if elastic else 'rigid'}", sympy_version)


_KEYS = {"args", "kinematics", "qdot", "mass_forcing", "parachute_partials"}


def _load(path: Path) -> dict | None:
    derived = load_derived(path)
    return derived if isinstance(derived, dict) and set(derived) == _KEYS else None


def _derive(elastic: bool) -> dict:
    """Kane's equations of one configuration in plain symbols, and those symbols."""
    import sympy as sp
    from sympy.physics.mechanics import (
        KanesMethod,
        Point,
        ReferenceFrame,
        RigidBody,
        dynamicsymbols,
        inertia,
    )

    names = "x_b y_b z_b a_b b_b c_b a_c b_c a_p b_p c_p" + (" d" if elastic else "")
    q = dynamicsymbols(names)
    u = dynamicsymbols(" ".join(f"u{i}" for i in range(len(q))))
    n = len(q)
    t = dynamicsymbols._t
    consts = sp.symbols("m_p J_p Iax_p m_b J_b Iax_b l_p l_c l_b g", positive=True)
    psi = sp.Symbol("psi", real=True)
    consts = (*consts, psi)
    mp, jp, iap, mb, jb, iab, lp, lc, lb, g, _ = consts
    loads = sp.symbols("F_px F_py F_pz M_px M_py M_pz F_bx F_by F_bz M_bx M_by M_bz T", real=True)

    frame_n = ReferenceFrame("N")
    # the angles are measured from the line of fire's frame F: F.x = h(ψ), F.y = N.y
    frame_f = frame_n.orientnew("F", "Axis", (-psi, frame_n.y))
    frame_b = frame_f.orientnew("B", "Body", (q[3], q[4], q[5]), "ZYX")
    frame_c = frame_f.orientnew("C", "Body", (q[6], q[7], 0), "ZYX")
    frame_p = frame_f.orientnew("P", "Body", (q[8], q[9], q[10]), "ZYX")
    # the kinematic differential equations: u are B's and P's angular velocities in their
    # own axes, the other speeds the coordinates' rates
    kd = [q[i].diff(t) - u[i] for i in (0, 1, 2, 6, 7)]
    for frame, first in ((frame_b, 3), (frame_p, 8)):
        w = frame.ang_vel_in(frame_n)
        kd += [w.dot(axis) - u[first + k] for k, axis in enumerate((frame.x, frame.y, frame.z))]
    if elastic:
        kd.append(q[11].diff(t) - u[11])
    qdot_of_u = sp.solve(kd, [s.diff(t) for s in q], dict=True)[0]
    qdot_of_u = {k: sp.simplify(v) for k, v in qdot_of_u.items()}
    frame_b.set_ang_vel(frame_n, u[3] * frame_b.x + u[4] * frame_b.y + u[5] * frame_b.z)
    frame_p.set_ang_vel(frame_n, u[8] * frame_p.x + u[9] * frame_p.y + u[10] * frame_p.z)
    frame_c.set_ang_vel(frame_n, frame_c.ang_vel_in(frame_n).subs(qdot_of_u))

    origin = Point("O")
    origin.set_vel(frame_n, 0)
    b_cm = origin.locatenew("B_cm", q[0] * frame_n.x + q[1] * frame_n.y + q[2] * frame_n.z)
    b_cm.set_vel(frame_n, u[0] * frame_n.x + u[1] * frame_n.y + u[2] * frame_n.z)
    attachment = b_cm.locatenew("A", -lb * frame_b.x)
    attachment.v2pt_theory(b_cm, frame_n, frame_b)
    length = q[11] if elastic else lc
    confluence = attachment.locatenew("C", -length * frame_c.x)
    v_c = attachment.vel(frame_n) - (length * frame_c.x).dt(frame_n).subs(qdot_of_u)
    confluence.set_vel(frame_n, v_c)
    p_cm = confluence.locatenew("P_cm", -lp * frame_p.x)
    p_cm.v2pt_theory(confluence, frame_n, frame_p)

    body_b = RigidBody("B", b_cm, frame_b, mb, (inertia(frame_b, iab, jb, jb), b_cm))
    body_p = RigidBody("P", p_cm, frame_p, mp, (inertia(frame_p, iap, jp, jp), p_cm))
    fp, mzp, fb, mzb = loads[0:3], loads[3:6], loads[6:9], loads[9:12]

    def world(v):
        return v[0] * frame_n.x + v[1] * frame_n.y + v[2] * frame_n.z

    forcelist = [
        (p_cm, world(fp) - mp * g * frame_n.y),
        (b_cm, world(fb) - mb * g * frame_n.y),
        (frame_p, world(mzp)),
        (frame_b, world(mzb)),
    ]
    if elastic:
        # the riser pulls P at C along ê and B at A the other way (MODEL.md §10.2, §11.1)
        forcelist += [(confluence, loads[12] * frame_c.x), (attachment, -loads[12] * frame_c.x)]
    kane = KanesMethod(frame_n, q_ind=q, u_ind=u, kd_eqs=kd)
    kane.kanes_equations([body_b, body_p], forcelist)
    eom = list(kane.mass_matrix) + list(kane.forcing)

    def components(v):
        return [v.dot(frame_n.x), v.dot(frame_n.y), v.dot(frame_n.z)]

    def rows(frame):
        dcm = frame_n.dcm(frame)  # world components of the frame's axes: R (body → world)
        return list(dcm)

    r_p = p_cm.pos_from(origin)
    v_p = components(p_cm.vel(frame_n))
    kin = (
        rows(frame_b)
        + rows(frame_p)
        + components(frame_c.x)
        + components(r_p)
        + v_p
        + components(frame_b.ang_vel_in(frame_n))
        + components(frame_p.ang_vel_in(frame_n))
    )
    v_p_matrix = sp.Matrix(v_p)
    partial = v_p_matrix.jacobian(u)
    qd = sp.Matrix([qdot_of_u[s.diff(t)] for s in q])
    a_p0 = v_p_matrix.jacobian(q) * qd
    qs = sp.symbols(f"q0:{n}", real=True)
    us = sp.symbols(f"u0:{n}", real=True)
    plain = {s.diff(t): sp.Symbol(f"qd{i}") for i, s in enumerate(q)}
    plain.update(zip(u, us, strict=True))
    plain.update(zip(q, qs, strict=True))
    allowed = set(qs) | set(us) | set(consts) | set(loads)

    def plain_terms(exprs):
        out = [sp.sympify(e).xreplace(plain) for e in exprs]
        for e in out:
            left = e.free_symbols - allowed
            if left or e.atoms(sp.Derivative, sp.core.function.AppliedUndef):
                raise RuntimeError(f"symbolic: an unsubstituted term is left: {left or e}")
        return out

    return {
        "args": {"q": qs, "u": us, "c": consts, "loads": loads},
        "kinematics": plain_terms(kin),
        "qdot": plain_terms(list(qd)),
        "mass_forcing": plain_terms(eom),
        "parachute_partials": plain_terms(list(partial) + list(a_p0)),
    }
