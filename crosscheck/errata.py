"""Symbolic errata check of the paper's kinetic energy and equations of motion.

The equations of motion of Zhu & Liu (2009), eq. 12, ``A q̈ = B q̇² + C + Q``, are derived here
with sympy from the kinetic energy of docs/model.md §2 and compared entry by entry with the
printed kinetic energy (eqs. 5 and 11) and the printed A, B, C, typed in *as transcribed*
(errors included) from ``seed/000_abf2903cb675324e.txt``.

Conventions of the records (:class:`ErratumRecord`):

- rows and columns are 1-based, as in the paper; column k of B multiplies q̇k²; C has column 1;
- a kinetic energy T is compared through its Hessian ∂²T/∂q̇i∂q̇j (matrix "T", upper
  triangle with diagonal, over the velocities present; indices are those of q) plus one
  *remainder* record, ``row = column = None``, for the part of T that is not a quadratic
  form in the velocities (zero when T is printed right);
- kind of a disagreement: "sign" (printed = derived with the sign of one or more additive
  terms flipped, including printed = −derived), "misplaced" (printed = the derived entry of
  another position of the same matrix; the note says which), else "typo".
"""

from __future__ import annotations

import argparse
import itertools
import json
import textwrap
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import sympy as sp
from sympy.polys.polyerrors import PolynomialError

from ._numba_cache import derived_file, load_derived, store_derived

Q_NAMES = ("x_p", "y_p", "phi_p", "phi_c", "phi_b")
PARAM_NAMES = ("m_p", "m_b", "a11", "a22", "a66", "J_p", "J_b", "l_p", "l_c", "l_b")
_MAX_SIGN_TERMS = 10  # largest term list searched for sign flips (2**10 subsets)


@dataclass(frozen=True)
class DerivedEquations:
    """Kinetic energy and eq. 12 derived from docs/model.md §2 (A q̈ = B q̇² + C + Q)."""

    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    params: Mapping[str, sp.Symbol]
    T: sp.Expr
    T_p: sp.Expr
    A: sp.ImmutableMatrix
    B: sp.ImmutableMatrix
    C: sp.ImmutableMatrix


@dataclass(frozen=True)
class ErratumRecord:
    """One printed entry compared with its derived counterpart."""

    equation: str
    matrix: str
    row: int | None
    column: int | None
    printed: str
    derived: str
    kind: str | None
    status: str
    note: str = ""

    @property
    def label(self) -> str:
        """Short name such as ``B(3,5)``, ``C(1)`` or ``T(rest)`` for the remainder."""
        if self.row is None:
            return f"{self.matrix}(rest)"
        if self.matrix == "C":
            return f"C({self.row})"
        return f"{self.matrix}({self.row},{self.column})"


def _symbols() -> tuple[tuple[sp.Symbol, ...], tuple[sp.Symbol, ...], dict[str, sp.Symbol]]:
    q = tuple(sp.Symbol(n, real=True) for n in Q_NAMES)
    qd = tuple(sp.Symbol("d" + n, real=True) for n in Q_NAMES)
    return q, qd, {n: sp.Symbol(n, real=True) for n in PARAM_NAMES}


def _tidy(expr: sp.Expr) -> sp.Expr:
    return sp.factor(sp.trigsimp(sp.expand(expr)))


@lru_cache(maxsize=1)
def derive_equations() -> DerivedEquations:
    """Derive T, T_p and A, B, C of eq. 12 from the kinetic energy of docs/model.md §2.

    Lagrange: d/dt(∂T/∂q̇) − ∂T/∂q = Q, written as A q̈ = RHS + Q with
    RHS = ∂T/∂q − Σj ∂²T/∂q̇∂qj q̇j; B[i,k] is the coefficient of q̇k² in RHS_i and C_i the rest.
    """
    q, qd, p = _symbols()
    xd, yd, ppd, _, pbd = qd
    _, _, pp, pc, pb = q

    def e(phi: sp.Expr) -> sp.Matrix:
        return sp.Matrix([sp.cos(phi), -sp.sin(phi)])

    def n(phi: sp.Expr) -> sp.Matrix:
        return sp.Matrix([sp.sin(phi), sp.cos(phi)])

    vp = sp.Matrix([xd, yd])
    t_p = (
        p["m_p"] * vp.dot(vp)
        + p["a11"] * vp.dot(e(pp)) ** 2
        + p["a22"] * vp.dot(n(pp)) ** 2
        + (p["J_p"] + p["a66"]) * ppd**2
    ) / 2
    rb = sp.Matrix(q[:2]) + p["l_p"] * e(pp) + p["l_c"] * e(pc) + p["l_b"] * e(pb)
    vb = rb.jacobian(q) * sp.Matrix(qd)
    T = sp.expand(t_p + (p["m_b"] * vb.dot(vb) + p["J_b"] * pbd**2) / 2)

    A = sp.hessian(T, qd)
    mom = [sp.diff(T, v) for v in qd]
    rhs = [
        sp.expand(sp.diff(T, qi) - sum(sp.diff(pi, qj) * vj for qj, vj in zip(q, qd, strict=True)))
        for qi, pi in zip(q, mom, strict=True)
    ]
    B = sp.Matrix(5, 5, lambda i, k: sp.diff(rhs[i], qd[k], 2) / 2)
    C = sp.Matrix([rhs[i] - sum(B[i, k] * qd[k] ** 2 for k in range(5)) for i in range(5)])
    tidy = [sp.ImmutableMatrix(M.applyfunc(_tidy)) for M in (A, B, C)]
    return DerivedEquations(q, qd, dict(p), T, sp.expand(t_p), *tidy)


def printed_equations() -> dict[str, sp.Expr | sp.Matrix]:
    """The paper's T (eqs. 5, 11) and A, B, C (eq. 12), typed exactly as transcribed."""
    (x, y, pp, pc, pb), (xd, yd, ppd, pcd, pbd), s = _symbols()
    mp, mb, a11, a22, a66, Jp, Jb, lp, lc, lb = (s[k] for k in PARAM_NAMES)
    sin, cos, half = sp.sin, sp.cos, sp.Rational(1, 2)
    T5 = (
        half * mp * (xd**2 + yd**2)
        + half
        * a11
        * (xd**2 * cos(pp) ** 2 - 2 * xd * yd * cos(pp) * sin(pp) + yd**2 + sin(pp) ** 2)
        + half
        * a22
        * (xd**2 * sin(pp) ** 2 - 2 * xd * yd * cos(pp) * sin(pp) + yd**2 * cos(pp) ** 2)
        + half * (Jp + a66) * ppd**2
    )
    T11 = (
        half * (mp + mb) * (xd**2 + yd**2)
        + half
        * a11
        * (xd**2 * cos(pp) ** 2 - 2 * xd * yd * cos(pp) * sin(pp) + yd**2 * sin(pp) ** 2)
        + half
        * a22
        * (xd**2 * sin(pp) ** 2 - 2 * xd * yd * cos(pp) * sin(pp) + yd**2 * cos(pp) ** 2)
        + half * ((Jp + a66) * ppd**2 + Jb * pbd**2)
        + half * mb * (ppd**2 * lp**2 + pcd**2 * lc**2 + pbd**2 * lb**2)
        + mb
        * (
            ppd * pcd * lp * lc * cos(pp - pc)
            + ppd * pbd * lp * lb * cos(pp - pb)
            + pcd * pbd * lc * lb * cos(pc - pb)
        )
        - mb
        * (
            ppd * lp * (xd * sin(pp) + yd * cos(pp))
            + pcd * lc * (xd * sin(pc) + yd * cos(pc))
            + pbd * lb * (xd * sin(pb) + yd * cos(pb))
        )
    )
    A_cols = [
        [
            mp + mb + a11 * cos(pp) ** 2 + a22 * sin(pp) ** 2,
            (a22 - a11) * cos(pp) * sin(pp),
            -mb * lp * sin(pp),
            -mb * lc * sin(pc),
            -mb * lb * sin(pb),
        ],
        [
            (a22 - a11) * cos(pp) * sin(pp),
            mp + mb + a11 * sin(pp) ** 2 + a22 * cos(pp) ** 2,
            -mb * lp * cos(pp),
            -mb * lc * cos(pc),
            -mb * lb * cos(pb),
        ],
        [
            -mb * lp * sin(pp),
            -mb * lp * cos(pp),
            Jp + a66 + mb * lp**2,
            mb * lp * lc * cos(pp - pc),
            mb * lp * lb * cos(pp - pb),
        ],
        [
            -mb * lc * sin(pc),
            -mb * lc * cos(pc),
            mb * lp * lc * cos(pp - pc),
            mb * lc**2,
            mb * lc * lb * cos(pc - pb),
        ],
        [
            -mb * lb * sin(pb),
            -mb * lb * cos(pb),
            mb * lp * lb * cos(pp - pb),
            mb * lc * lb * cos(pc - pb),
            Jb + mb * lb**2,
        ],
    ]
    B_cols = [
        [0, 0, (a11 - a22) * sin(pp) * cos(pp), 0, 0],
        [0, 0, (a22 - a11) * sin(pp) * cos(pp), 0, 0],
        [
            mb * lp * cos(pp),
            -mb * lp * sin(pp),
            0,
            mb * lp * lc * sin(pp - pc),
            mb * lp * lb * sin(pp - pb),
        ],
        [
            mb * lc * cos(pc),
            -mb * lc * sin(pc),
            -mb * lp * lc * sin(pp - pc),
            0,
            mb * lc * lb * sin(pc - pb),
        ],
        [
            mb * lb * cos(pb),
            -mb * lb * sin(pb),
            -mb * lc * lb * sin(pc - pb),
            -mb * lp * lb * sin(pp - pb),
            0,
        ],
    ]
    C = [
        (a22 - a11) * ppd * (xd * sin(2 * pp) + yd * cos(2 * pp)),
        (a22 - a11) * ppd * (xd * cos(2 * pp) - yd * sin(2 * pp)),
        (a22 - a11) * xd * yd * cos(2 * pp),
        0,
        0,
    ]
    return {
        "T5": T5,
        "T11": T11,
        "A": sp.Matrix(A_cols).T,
        "B": sp.Matrix(B_cols).T,
        "C": sp.Matrix(C),
    }


def canonical(expr: sp.Expr) -> sp.Expr:
    """Canonical form of a polynomial in sines and cosines: trig expanded to single angles,
    sin² reduced by sin² + cos² = 1 (non-polynomial parts are left as they are)."""
    e = sp.expand(sp.expand_trig(sp.sympify(expr)))
    back: dict[sp.Symbol, sp.Expr] = {}
    for arg in sorted({f.args[0] for f in e.atoms(sp.sin, sp.cos)}, key=sp.default_sort_key):
        s, c = sp.Dummy("s"), sp.Dummy("c")
        e = e.xreplace({sp.sin(arg): s, sp.cos(arg): c})
        back.update({s: sp.sin(arg), c: sp.cos(arg)})
        try:
            e = sp.rem(e, s**2 + c**2 - 1, s)
        except PolynomialError:
            pass
    return sp.expand(e.xreplace(back))


def _same(a: sp.Expr, b: sp.Expr) -> bool:
    return canonical(a - b) == 0


def _equal(a: sp.Expr, b: sp.Expr) -> bool:
    return _same(a, b) or sp.simplify(a - b) == 0


def _sign_flip(printed: sp.Expr, derived: sp.Expr) -> tuple[str, sp.Expr] | None:
    """("printed" or "derived", sum of its additive terms whose sign, flipped, turns it into
    the other expression), or None."""
    P, D = sp.sympify(printed), sp.sympify(derived)
    for own, target in ((P, (P - D) / 2), (D, (D - P) / 2)):
        target = canonical(target)
        for terms in {sp.Add.make_args(own), sp.Add.make_args(sp.expand(own))}:
            if len(terms) > _MAX_SIGN_TERMS:
                continue
            canon = [canonical(t) for t in terms]
            for r in range(1, len(terms) + 1):
                for idx in itertools.combinations(range(len(terms)), r):
                    if sp.expand(sum(canon[i] for i in idx) - target) == 0:
                        return (
                            "printed" if own is P else "derived",
                            sp.Add(*(terms[i] for i in idx)),
                        )
    return None


def classify_entry(
    printed: sp.Expr, derived: sp.Expr, others: Mapping[str, sp.Expr] | None = None
) -> tuple[str | None, str]:
    """Classify a printed entry against its derived value: (kind, note).

    kind is None (agreement), "sign", "misplaced" (printed equals the derived value of another
    position, given in ``others`` as label -> derived expression) or "typo".
    """
    printed, derived = sp.sympify(printed), sp.sympify(derived)
    if _equal(printed, derived):
        return None, ""
    matches = [
        lbl
        for lbl, d in (others or {}).items()
        if canonical(d) != 0 and canonical(printed) != 0 and _same(printed, d)
    ]
    also = f"; equals derived {', '.join(matches)}" if matches else ""
    flipped = _sign_flip(printed, derived)
    if flipped is not None:
        if _same(printed, -derived):
            return "sign", "printed = -derived" + also
        return "sign", f"wrong sign of the {flipped[0]} term(s) {sp.sstr(flipped[1])}" + also
    if matches:
        return "misplaced", f"equals derived {', '.join(matches)}"
    return "typo", ""


def _record(
    eq: str,
    mat: str,
    row: int | None,
    col: int | None,
    printed: sp.Expr,
    derived: sp.Expr,
    others: Mapping[str, sp.Expr],
) -> ErratumRecord:
    kind, note = classify_entry(printed, derived, others)
    return ErratumRecord(
        eq,
        mat,
        row,
        col,
        sp.sstr(printed),
        sp.sstr(derived),
        kind,
        "verified" if kind is None else "disagrees",
        note,
    )


def _split_quadratic(T: sp.Expr, qd: Sequence[sp.Symbol]) -> tuple[sp.Expr, sp.Expr]:
    """(quadratic form in the velocities, remainder) of T."""
    poly = sp.Poly(sp.expand(T), *qd)
    quad = sum(
        (
            c * sp.Mul(*(v**k for v, k in zip(qd, m, strict=True)))
            for m, c in poly.terms()
            if sum(m) == 2
        ),
        sp.S.Zero,
    )
    return quad, sp.expand(sp.expand(T) - quad)


def _compare_T(
    eq: str, printed: sp.Expr, derived: sp.Expr, qd: Sequence[sp.Symbol]
) -> list[ErratumRecord]:
    (pq, prest), (dq, drest) = _split_quadratic(printed, qd), _split_quadratic(derived, qd)
    present = [i for i, v in enumerate(qd) if v in printed.free_symbols | derived.free_symbols]
    pairs = [(i, j) for i in present for j in present if i <= j]

    def hess(e: sp.Expr, i: int, j: int) -> sp.Expr:
        return sp.diff(e, qd[i], qd[j])

    dh = {(i, j): _tidy(hess(dq, i, j)) for i, j in pairs}
    recs = []
    for i, j in pairs:
        others = {f"T({a + 1},{b + 1})": d for (a, b), d in dh.items() if (a, b) != (i, j)}
        recs.append(_record(eq, "T", i + 1, j + 1, hess(pq, i, j), dh[i, j], others))
    recs.append(_record(eq, "T", None, None, prest, _tidy(drest), {}))
    return recs


def _compare_matrix(name: str, printed: sp.Matrix, derived: sp.Matrix) -> list[ErratumRecord]:
    def label(i: int, j: int) -> str:
        return f"C({i + 1})" if name == "C" else f"{name}({i + 1},{j + 1})"

    cells = [(i, j) for i in range(printed.rows) for j in range(printed.cols)]
    return [
        _record(
            "12",
            name,
            i + 1,
            j + 1,
            printed[i, j],
            derived[i, j],
            {label(a, b): derived[a, b] for a, b in cells if (a, b) != (i, j)},
        )
        for i, j in cells
    ]


def compare_all() -> tuple[ErratumRecord, ...]:
    """Derive the equations and compare every printed entry with them (a few seconds of
    sympy; :func:`check_errata` keeps the result)."""
    d, p = derive_equations(), printed_equations()
    return tuple(
        _compare_T("5", p["T5"], d.T_p, d.qd)
        + _compare_T("11", p["T11"], d.T, d.qd)
        + [r for m in "ABC" for r in _compare_matrix(m, p[m], getattr(d, m))]
    )


def _cache_file():
    return derived_file("errata", sp.__version__)


@lru_cache(maxsize=1)
def _check_errata() -> tuple[ErratumRecord, ...]:
    path = _cache_file()
    records = load_derived(path)
    if (
        isinstance(records, tuple)
        and records
        and all(isinstance(r, ErratumRecord) for r in records)
    ):
        return records
    records = compare_all()
    store_derived(path, records)
    return records


def check_errata() -> list[ErratumRecord]:
    """Compare every printed entry of eqs. 5, 11 (T) and 12 (A, B, C) with the derivation.

    The records are computed once per installation (:func:`compare_all`) and kept beside the
    compiled kernels, in the directory named by the digest of the package's source, so any
    edit computes them again; later processes load them.  Cached per process too.
    """
    return list(_check_errata())


def disagreements_as_json(records: Iterable[ErratumRecord]) -> list[dict]:
    """The disagreeing records as plain dicts with the keys equation, matrix, row, column,
    label, printed, derived, kind, note (row and column are 1-based; None for a T remainder;
    the note says which sign is flipped or where a misplaced entry belongs)."""
    keys = ("equation", "matrix", "row", "column", "label", "printed", "derived", "kind", "note")
    return [{k: getattr(r, k) for k in keys} for r in records if r.status == "disagrees"]


def verified_as_json(records: Iterable[ErratumRecord]) -> list[dict]:
    """The printed entries that agree with the derivation: equation, matrix, row, column,
    label (the same conventions as :func:`disagreements_as_json`)."""
    keys = ("equation", "matrix", "row", "column", "label")
    return [{k: getattr(r, k) for k in keys} for r in records if r.status == "verified"]


def errata_as_json(records: Iterable[ErratumRecord]) -> dict:
    """The whole check as one JSON document (``crosscheck errata --format json``).

    Keys: ``checked`` (printed entries compared), ``disagreements`` and ``verified`` (the
    lists of :func:`disagreements_as_json` and :func:`verified_as_json`) and ``conventions``
    (what T(i,j) and T(rest) stand for).
    """
    records = list(records)
    return {
        "checked": len(records),
        "conventions": (
            "eqs. 5, 11 and 12 as transcribed, compared with the derivation from the kinetic "
            "energy T; T(i,j) = d2T/dq'i dq'j; T(rest) = the part of T that is not quadratic "
            "in q'; B(i,k) multiplies q'k^2; rows and columns are 1-based"
        ),
        "disagreements": disagreements_as_json(records),
        "verified": verified_as_json(records),
    }


def format_table(records: Iterable[ErratumRecord]) -> str:
    """A text table of every disagreement, then the verified entries per equation."""
    records = list(records)
    bad = [r for r in records if r.status == "disagrees"]
    lines = [
        f"Errata of eqs. 5, 11, 12 as transcribed, against the derivation from T "
        f"(docs/model.md §2): {len(bad)} of {len(records)} printed entries disagree.",
        "T(i,j) = d2T/dq'i dq'j; T(rest) = the part of T that is not quadratic in q'.",
        "",
        f"{'eq.':<4} {'entry':<8} {'kind':<10} printed / derived",
        "-" * 78,
    ]
    for r in bad:
        lines.append(f"{r.equation:<4} {r.label:<8} {r.kind:<10} printed: {r.printed}")
        lines.append(f"{'':<24} derived: {r.derived}")
        if r.note:
            lines.append(f"{'':<24} note:    {r.note}")
    lines.append("")
    for eq in ("5", "11", "12"):
        ok = " ".join(r.label for r in records if r.equation == eq and r.status == "verified")
        lines += textwrap.wrap(
            f"verified (eq. {eq}): {ok or '-'}", width=100, subsequent_indent="    "
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the errata table (``--format table``) or the whole check as JSON."""
    parser = argparse.ArgumentParser(prog="crosscheck errata", description=main.__doc__)
    parser.add_argument("--format", choices=("table", "json"), default="table")
    args = parser.parse_args(argv)
    records = check_errata()
    if args.format == "json":
        print(json.dumps(errata_as_json(records), indent=2, ensure_ascii=False))
    else:
        print(format_table(records))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
