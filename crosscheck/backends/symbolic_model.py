"""The ``symbolic`` backend's model: equations of motion derived by ``sympy.physics.mechanics``.

An independent check of the hand derivation behind ``lagrange`` (MODEL.md §2, §10): nothing
here comes from ``lagrange.py``, ``errata.py`` or the shared Kirchhoff terms.  sympy builds
the system from its parts,

- the inertial frame N and q = (xp, yp, φp, φc, φb), or (…, d) for the elastic riser; each
  body frame is N rotated by −φ about N.z, because the angles are clockwise, so its x axis is
  e(φ) and its y axis n(φ);
- the points P_cm, C = P_cm + lp·e(φp), A = C + ℓ·e(φc) with ℓ = lc (rigid) or the
  coordinate d (elastic, MODEL.md §10.2), B_cm = A + lb·e(φb) (eq. 20), their velocities the
  time derivatives of their positions in N;
- the rigid bodies P (mp, Jp) and B (mb, Jb), and the parachute's apparent mass as the
  kinetic energy of the relative flow, T_a = ½a11(u·e)² + ½a22(u·n)² + ½a66·φ̇p² with
  u = v_p − w(yp, t) (MODEL.md §2, §10.3).  a11, a22, a66 are functions of time
  (``Function('a11')(t)``: the inflation, §10.1) and the wind components functions of
  (yp, t), so that Lagrange's equations produce the ∂M/∂t, ∂w/∂y and ∂w/∂t terms themselves;
- the loads as symbols: forces (Fpx, Fpy) at P_cm and (Fbx, Fby) at B_cm plus the weights
  mp·g and mb·g, counter-clockwise torques Mp, Mb on the two frames, and for the elastic riser
  the tension T as the pair +T·e(φc) at C and −T·e(φc) at A (so that virtual work gives the
  generalized force −T on d),

and ``LagrangesMethod`` forms M(q, t)·q̈ = f(q, q̇, t, loads).  After the derivation the time
functions and their derivatives become plain symbols, filled at run time with numbers from
the shared physics (the coefficient values and rates, the wind and its gradients, the loads,
the riser law): the physics is shared, the mechanics is sympy's.
"""

from __future__ import annotations

import functools
import time
import types
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._numba_cache import derived_file, load_derived, store_derived

N_CONSTANTS = 8  # (mp, Jp, mb, Jb, lp, lc, lb, g)


@dataclass(frozen=True)
class SymbolicEquations:
    """The equations of one configuration (rigid or elastic riser, still air or wind), as
    numba-compiled functions printed from sympy's expressions; ``n`` coordinates; ``c`` is the
    tuple (mp, Jp, mb, Jb, lp, lc, lb, g), SI units.  Each writes its numbers into ``out``.

    - ``kinematics(q, dq, c, out)``: (xb, yb, vxb, vyb), B's CM position (m) and velocity (m/s).
    - ``mass_forcing(q, dq, loads, am, w, c, out)``: n² + n numbers, M row by row, then f,
      with M·q̈ = f.  ``loads`` is (Fpx, Fpy, Mp, Fbx, Fby, Mb, T): the external loads
      without weights (N, N m, moments counter-clockwise) and the riser tension (N, > 0
      pulling; not used by the rigid riser); ``am`` is (a11, a22, a66, ȧ11, ȧ22, ȧ66) (kg,
      kg m², /s); ``w`` is (w_x, w_y, ∂w_x/∂y, ∂w_x/∂t, ∂w_y/∂y, ∂w_y/∂t) at P's CM (m/s, 1/s,
      m/s²; not used in still air).
    - ``acceleration_b(q, dq, ddq, c, out)``: (ax, ay), B's CM acceleration, m/s².
    - ``derivative(t, y, p, c)``: the right-hand side of the integration, ((q̇, q̈, Ẇ), whether
      q̈ is finite), with the loads from the shared physics (see
      :mod:`crosscheck.backends.symbolic`).

    ``q``, ``dq``, ``ddq`` and ``out`` are float arrays, the others tuples of floats.
    ``derive_time``, ``compile_time``: seconds spent deriving (0 when ``from_cache``: the
    expressions were derived by an earlier process) and turning the expressions into
    compiled functions (printing them, and numba's compiling or loading them from its cache),
    once per process and configuration.
    """

    n: int
    elastic: bool
    wind: bool
    kinematics: Callable[..., None]
    mass_forcing: Callable[..., None]
    acceleration_b: Callable[..., None]
    derivative: Callable[..., tuple]
    derive_time: float
    compile_time: float
    from_cache: bool = False


@functools.cache
def equations(elastic: bool = False, wind: bool = False) -> SymbolicEquations:
    """The equations of motion of one configuration, compiled.

    Derived once per installation and configuration: sympy's expressions are kept beside
    the compiled kernels (:func:`crosscheck._numba_cache.cache_directory`, whose name carries
    a digest of the package's source, so any edit derives them again) and later processes
    load them.  They are printed as Python (after sympy's common-subexpression elimination)
    into a module beside them, whose functions numba compiles and caches; cached per
    process too.
    """
    import sympy as sp

    started = time.perf_counter()
    path = _cache_file(elastic, wind, sp.__version__)
    derived = _load(path)
    from_cache = derived is not None
    if derived is None:
        derived = _derive(elastic, wind)
        store_derived(path, derived)
    loaded = time.perf_counter()
    module = _compiled(path.with_suffix(".py"), _source(derived, elastic, wind))
    n = len(derived["args"]["q"])
    x = np.zeros(n)
    c = (1.0,) * N_CONSTANTS
    module.kinematics(x, x, c, np.empty(4))  # compiled (or loaded) here, off any clock
    module.mass_forcing(x, x, (0.0,) * 7, (0.0,) * 6, (0.0,) * 6, c, np.empty(n * (n + 1)))
    module.acceleration_b(x, x, x, c, np.empty(2))
    return SymbolicEquations(
        n=n,
        elastic=elastic,
        wind=wind,
        kinematics=module.kinematics,
        mass_forcing=module.mass_forcing,
        acceleration_b=module.acceleration_b,
        derivative=module.derivative,
        derive_time=0.0 if from_cache else loaded - started,
        compile_time=time.perf_counter() - loaded,
        from_cache=from_cache,
    )


_HEADER = '''"""sympy's equations of motion for crosscheck's ``symbolic`` backend ({config}),
printed by crosscheck.backends.symbolic_model.  Generated: do not edit (any edit of crosscheck
generates it again, in a fresh directory)."""

import math

import numpy as np
from numba import njit

from crosscheck.backends.symbolic import _derivative, _flow, _projectile
from crosscheck.physics import params as P

N = {n}
'''

_DERIVATIVE = '''

@njit(cache=CACHE)
def derivative(t, y, p, c):
    """((q̇, q̈, Ẇ), whether q̈ is finite) at (t, y): the loads from the shared physics."""
    # n and the switches as run-time values, as Python passes them: the shared functions are
    # then compiled once for every configuration (a constant would be a type of its own)
    n = y.size // 2
    windy = p[P.WIND_PROFILE] != P.NO_WIND
    elastic = p[P.ELASTIC] != 0.0
    q = y[:N]
    u = y[N : 2 * N]
    loads_p, am, w = _flow(t, q[1], u[0], u[1], q[2], p, windy)
    kin = np.empty(4)
    kinematics(q, u, c, kin)
    d, d_dot = {riser}
    loads_b, tension = _projectile(t, kin[1], kin[2], kin[3], q[4], d, d_dot, p, elastic)
    mf = np.empty(N * N + N)
    mass_forcing(q, u, loads_p + loads_b + (tension,), am, w, c, mf)
    return _derivative(t, y, mf, n, loads_p, loads_b, kin[2], kin[3], tension, d, d_dot, p)
'''

#: the compiled functions: (name, the argument arrays and tuples before ``out``, what it is)
_FUNCTIONS = (
    ("kinematics", ("q", "u", "c"), "(xb, yb, vxb, vyb) into out"),
    ("mass_forcing", ("q", "u", "loads", "am", "w", "c"), "M row by row, then f, into out"),
    ("acceleration_b", ("q", "u", "ddq", "c"), "(ax, ay) into out"),
)


def _source(derived: dict, elastic: bool, wind: bool) -> str:
    """The Python source of one configuration's module: sympy's common subexpressions, then
    each result written into ``out``; ``derivative`` calls them with the shared loads."""
    import sympy as sp
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({"fully_qualified_modules": True, "standard": "python3"})
    args = derived["args"]
    n = len(args["q"])
    config = f"{'elastic' if elastic else 'rigid'} riser, {'wind' if wind else 'still air'}"
    text = [_HEADER.format(config=config, n=n)]
    for name, names, doc in _FUNCTIONS:
        common, results = sp.cse(derived[name])
        lines = ["", "", "@njit(cache=CACHE)", f"def {name}({', '.join(names)}, out):"]
        lines.append(f'    """{doc}"""')
        for a in names:
            lines += [f"    {printer.doprint(s)} = {a}[{i}]" for i, s in enumerate(args[a])]
        lines += [f"    {printer.doprint(s)} = {printer.doprint(e)}" for s, e in common]
        lines += [f"    out[{i}] = {printer.doprint(e)}" for i, e in enumerate(results)]
        text.append("\n".join(lines) + "\n")
    riser = "q[5], u[5]" if elastic else "c[5], 0.0"
    text.append(_DERIVATIVE.format(riser=riser))
    return "".join(text)


def _compiled(path: Path, source: str):
    """The module of ``source``, written to ``path`` (unless it holds ``source`` already, so
    that numba's cache, which checks the file's time stamp, stays valid) and imported, its
    functions cached by numba; where ``path`` cannot be written, the module is built in
    memory and its functions compiled in every process."""
    import importlib.util
    import sys

    from ..outputs import atomic_write_text

    name = f"crosscheck_generated_{path.stem.replace('-', '_').replace('.', '_')}"
    try:
        if not path.is_file() or path.read_text(encoding="utf-8") != source:
            atomic_write_text(path, source)
    except OSError:
        module = types.ModuleType(name)
        module.CACHE = False
        exec(compile(source, f"<{name}>", "exec"), module.__dict__)  # noqa: S102
        return module
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    module.CACHE = True
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _cache_file(elastic: bool, wind: bool, sympy_version: str) -> Path:
    name = f"symbolic-{'elastic' if elastic else 'rigid'}-{'wind' if wind else 'still'}"
    return derived_file(name, sympy_version)


def _load(path: Path) -> dict | None:
    """The derived expressions stored at ``path``; None when absent or unreadable (then they
    are derived again)."""
    derived = load_derived(path)
    return derived if isinstance(derived, dict) and set(derived) == _KEYS else None


_KEYS = {"args", "kinematics", "mass_forcing", "acceleration_b"}


def _derive(elastic: bool, wind: bool) -> dict:
    """Derive one configuration with ``LagrangesMethod``: the expressions of B's kinematics,
    of M and f, and of B's acceleration, in plain symbols, and those symbols (``args``)."""
    import sympy as sp
    from sympy.physics.mechanics import (
        LagrangesMethod,
        Lagrangian,
        Point,
        ReferenceFrame,
        RigidBody,
        dynamicsymbols,
        inertia,
    )

    t = dynamicsymbols._t
    q = dynamicsymbols("x_p y_p phi_p phi_c phi_b" + (" d" if elastic else ""))
    n_q = len(q)
    dq = [s.diff(t) for s in q]
    ddq = [s.diff(t) for s in dq]
    consts = sp.symbols("m_p J_p m_b J_b l_p l_c l_b g", positive=True)
    mp, jp, mb, jb, lp, lc, lb, g = consts
    loads = sp.symbols("F_px F_py M_p F_bx F_by M_b T", real=True)
    fpx, fpy, mzp, fbx, fby, mzb, tension = loads
    # the apparent mass follows the canopy's area: functions of time (MODEL.md §10.1)
    am_funcs = [sp.Function(name)(t) for name in ("a11", "a22", "a66")]
    a11, a22, a66 = am_funcs
    am = sp.symbols("a11 a22 a66 a11_t a22_t a66_t", real=True)

    frame_n = ReferenceFrame("N")
    frame_p = frame_n.orientnew("P", "Axis", (-q[2], frame_n.z))
    frame_c = frame_n.orientnew("C", "Axis", (-q[3], frame_n.z))
    frame_b = frame_n.orientnew("B", "Axis", (-q[4], frame_n.z))
    origin = Point("O")
    origin.set_vel(frame_n, 0)
    p_cm = origin.locatenew("P_cm", q[0] * frame_n.x + q[1] * frame_n.y)
    confluence = p_cm.locatenew("C", lp * frame_p.x)
    attachment = confluence.locatenew("A", (q[5] if elastic else lc) * frame_c.x)
    b_cm = attachment.locatenew("B_cm", lb * frame_b.x)
    for point in (p_cm, confluence, attachment, b_cm):
        point.set_vel(frame_n, point.pos_from(origin).dt(frame_n))
    body_p = RigidBody("P", p_cm, frame_p, mp, (inertia(frame_p, 0, 0, jp), p_cm))
    body_b = RigidBody("B", b_cm, frame_b, mb, (inertia(frame_b, 0, 0, jb), b_cm))

    # the entrained air's kinetic energy is that of the relative flow (MODEL.md §10.3)
    wind_funcs = [sp.Function(name)(q[1], t) for name in ("w_x", "w_y")] if wind else []
    w_vec = wind_funcs[0] * frame_n.x + wind_funcs[1] * frame_n.y if wind else 0 * frame_n.x
    u = p_cm.vel(frame_n) - w_vec
    apparent = (a11 * u.dot(frame_p.x) ** 2 + a22 * u.dot(frame_p.y) ** 2 + a66 * dq[2] ** 2) / 2
    forcelist = [
        (p_cm, fpx * frame_n.x + (fpy - mp * g) * frame_n.y),
        (b_cm, fbx * frame_n.x + (fby - mb * g) * frame_n.y),
        (frame_p, mzp * frame_n.z),
        (frame_b, mzb * frame_n.z),
    ]
    if elastic:
        # the riser pulls P at C along e(φc) and B at A the other way (MODEL.md §10.2)
        forcelist += [(confluence, tension * frame_c.x), (attachment, -tension * frame_c.x)]
    lagrangian = Lagrangian(frame_n, body_p, body_b) + apparent
    lm = LagrangesMethod(lagrangian, q, forcelist=forcelist, frame=frame_n)
    lm.form_lagranges_equations()
    r_b, v_b, a_b = b_cm.pos_from(origin), b_cm.vel(frame_n), b_cm.acc(frame_n)
    kin = [r_b.dot(frame_n.x), r_b.dot(frame_n.y), v_b.dot(frame_n.x), v_b.dot(frame_n.y)]
    eom = list(lm.mass_matrix) + list(lm.forcing)
    acc = [a_b.dot(frame_n.x), a_b.dot(frame_n.y)]

    xs = sp.symbols(f"q0:{n_q}", real=True)
    us = sp.symbols(f"u0:{n_q}", real=True)
    ws = sp.symbols(f"w0:{n_q}", real=True)
    wind_syms = sp.symbols("w_x w_y w_x_y w_x_t w_y_y w_y_t", real=True)
    plain = dict(zip(ddq, ws, strict=True))
    plain.update(zip(dq, us, strict=True))
    plain.update(zip(q, xs, strict=True))
    plain.update({f.diff(t): s for f, s in zip(am_funcs, am[3:], strict=True)})
    plain.update(zip(am_funcs, am[:3], strict=True))
    if wind:
        plain.update(_wind_partials(eom, wind_funcs, q[1], t, wind_syms))
        plain.update(zip(wind_funcs, wind_syms[:2], strict=True))
    allowed = set(xs) | set(us) | set(ws) | set(consts) | set(loads) | set(am) | set(wind_syms)

    def plain_terms(exprs):
        # xreplace matches top down: a derivative is replaced before the function inside it
        out = [e.xreplace(plain) for e in exprs]
        for e in out:
            left = e.free_symbols - allowed
            if left or e.atoms(sp.Derivative, sp.Subs, sp.core.function.AppliedUndef):
                raise RuntimeError(f"symbolic: an unsubstituted term is left: {left or e}")
        return out

    return {
        "args": {
            "q": xs, "u": us, "ddq": ws, "c": consts, "loads": loads, "am": am, "w": wind_syms,
        },
        "kinematics": plain_terms(kin),
        "mass_forcing": plain_terms(eom),
        "acceleration_b": plain_terms(acc),
    }  # fmt: skip


def _wind_partials(exprs, wind_funcs, y_p, t, symbols) -> dict:
    """The wind's partial derivatives in the derived expressions, mapped to plain symbols.

    sympy writes ∂w/∂yp as ``Derivative(w(yp(t), t), yp(t))`` and ∂w/∂t as
    ``Subs(Derivative(w(yp(t), ξ), ξ), ξ, t)``; ``symbols`` is (w_x, w_y, ∂w_x/∂y,
    ∂w_x/∂t, ∂w_y/∂y, ∂w_y/∂t).  Any other derivative of the wind is an error: the
    equations of motion hold first derivatives only.
    """
    import sympy as sp

    index = {wind_funcs[0].func: 2, wind_funcs[1].func: 4}
    out = {}
    inner = set()  # the derivatives inside the Subs: replaced with them
    for e in exprs:
        for s in e.atoms(sp.Subs):
            der = s.expr
            if not (isinstance(der, sp.Derivative) and der.expr.func in index):
                continue
            xi = der.variables[0]
            if der.variable_count != ((xi, 1),) or der.expr.args.index(xi) != 1 or s.point != (t,):
                raise RuntimeError(f"symbolic: unexpected wind derivative {s}")
            out[s] = symbols[index[der.expr.func] + 1]
            inner.add(der)
    for e in exprs:
        for d in e.atoms(sp.Derivative):
            if d.expr.func not in index or d in inner:
                continue
            if d.variable_count != ((y_p, 1),):
                raise RuntimeError(f"symbolic: unexpected wind derivative {d}")
            out[d] = symbols[index[d.expr.func]]
    return out
