"""Tests of the symbolic errata check of the paper's eqs. 5, 11 and 12."""

from __future__ import annotations

import functools
import json
import random

import sympy as sp
from sympy.physics.mechanics import LagrangesMethod, dynamicsymbols, msubs

from crosscheck import errata
from crosscheck.errata import (
    PARAM_NAMES,
    canonical,
    check_errata,
    classify_entry,
    compare_all,
    derive_equations,
    disagreements_as_json,
    format_table,
    printed_equations,
)

JSON_KEYS = {
    "equation",
    "matrix",
    "row",
    "column",
    "label",
    "printed",
    "derived",
    "kind",
    "note",
}


@functools.cache
def _fresh() -> list:
    """The records computed here, never the installation's stored ones (check_errata may
    load those; the last test checks that they are these)."""
    return list(compare_all())


def _by_position() -> dict[tuple[str, str, int | None, int | None], object]:
    return {(r.equation, r.matrix, r.row, r.column): r for r in _fresh()}


def test_derived_A_equals_printed_A_entry_by_entry():
    derived, printed = derive_equations().A, printed_equations()["A"]
    assert derived.shape == printed.shape == (5, 5)
    for i in range(5):
        for j in range(5):
            assert sp.simplify(sp.expand_trig(printed[i, j] - derived[i, j])) == 0, (i, j)
    a_records = [r for r in _fresh() if r.matrix == "A"]
    assert len(a_records) == 25
    assert all(r.status == "verified" and r.kind is None for r in a_records)


def _independent_lagrange_residual():
    """d/dt(dL/dq') - dL/dq from sympy.physics.mechanics, with T built afresh from MODEL.md."""
    q = dynamicsymbols("x_p y_p phi_p phi_c phi_b")
    qd = [s.diff(dynamicsymbols._t) for s in q]
    p = {n: sp.Symbol(n, real=True) for n in PARAM_NAMES}
    x, y, pp, pc, pb = q

    def e(f):
        return sp.Matrix([sp.cos(f), -sp.sin(f)])

    def n(f):
        return sp.Matrix([sp.sin(f), sp.cos(f)])

    rp = sp.Matrix([x, y])
    rb = rp + p["l_p"] * e(pp) + p["l_c"] * e(pc) + p["l_b"] * e(pb)
    vp, vb = rp.diff(dynamicsymbols._t), rb.diff(dynamicsymbols._t)
    T = (
        p["m_p"] * vp.dot(vp)
        + p["a11"] * vp.dot(e(pp)) ** 2
        + p["a22"] * vp.dot(n(pp)) ** 2
        + (p["J_p"] + p["a66"]) * qd[2] ** 2
        + p["m_b"] * vb.dot(vb)
        + p["J_b"] * qd[4] ** 2
    ) / 2
    lm = LagrangesMethod(T, q)
    return lm.form_lagranges_equations(), q, qd, [s.diff(dynamicsymbols._t) for s in qd], p


def test_derived_equations_match_an_independent_lagrange_residual():
    d = derive_equations()
    residual, q, qd, qdd, p = _independent_lagrange_residual()
    qdd_sym = sp.symbols("ddq0:5")
    rng = random.Random(20090707)
    for _ in range(3):
        vals = {name: rng.uniform(0.2, 2.0) for name in PARAM_NAMES}
        vq = [rng.uniform(-3, 3) for _ in range(5)]
        vqd = [rng.uniform(-3, 3) for _ in range(5)]
        vqdd = [rng.uniform(-3, 3) for _ in range(5)]
        sub_d = {
            **{d.params[k]: v for k, v in vals.items()},
            **dict(zip(d.q, vq, strict=True)),
            **dict(zip(d.qd, vqd, strict=True)),
            **dict(zip(qdd_sym, vqdd, strict=True)),
        }
        mine = (d.A * sp.Matrix(qdd_sym) - d.B * sp.Matrix([v**2 for v in d.qd]) - d.C).subs(sub_d)
        sub_i = {
            **{p[k]: v for k, v in vals.items()},
            **dict(zip(qdd, vqdd, strict=True)),
            **dict(zip(qd, vqd, strict=True)),
            **dict(zip(q, vq, strict=True)),
        }
        ref = msubs(residual, sub_i)
        for i in range(5):
            assert abs(float(mine[i]) - float(ref[i])) < 1e-9 * (1 + abs(float(ref[i]))), i


def test_every_printed_B_and_C_entry_is_checked():
    records = _fresh()
    for name, count in (("B", 25), ("C", 5)):
        recs = [r for r in records if r.equation == "12" and r.matrix == name]
        assert len(recs) == count
        cols = 5 if name == "B" else 1
        assert {(r.row, r.column) for r in recs} == {
            (i, j) for i in range(1, 6) for j in range(1, cols + 1)
        }
        for r in recs:
            assert (r.status, r.kind is None) in {("verified", True), ("disagrees", False)}
            assert r.kind in {None, "sign", "misplaced", "typo"}
    listed = {(e["matrix"], e["row"], e["column"]) for e in disagreements_as_json(records)}
    for r in records:
        if r.status == "disagrees":
            assert (r.matrix, r.row, r.column) in listed


def test_expected_findings_and_kinds():
    rec = _by_position()
    expected = {
        ("12", "B", 3, 1): "sign",
        ("12", "B", 3, 2): "sign",
        ("12", "B", 3, 5): "misplaced",
        ("12", "B", 4, 5): "misplaced",
        ("12", "C", 1, 1): "sign",
        ("12", "C", 2, 1): "sign",
        ("11", "T", 1, 2): "sign",
        ("5", "T", 1, 2): "sign",
        ("5", "T", None, None): "typo",
    }
    for key, kind in expected.items():
        assert rec[key].status == "disagrees" and rec[key].kind == kind, key
    assert "B(4,5)" in rec["12", "B", 3, 5].note and "B(3,5)" in rec["12", "B", 4, 5].note
    # the printed a22 cross term has the flipped sign
    assert "a22" in rec["11", "T", 1, 2].note
    # the rest of eq. 11 (including its quadratic-form remainder) and C rows 3-5 are right
    assert rec["11", "T", None, None].status == "verified"
    assert all(rec["12", "C", i, 1].status == "verified" for i in (3, 4, 5))
    assert sp.sympify(rec["5", "T", None, None].printed) != 0


def test_json_has_exact_keys_and_one_based_indices():
    out = disagreements_as_json(_fresh())
    assert out and json.loads(json.dumps(out)) == out
    for entry in out:
        assert set(entry) == JSON_KEYS
        assert entry["kind"] in {"sign", "misplaced", "typo"}
        if entry["row"] is None:  # documented remainder convention of a kinetic energy
            assert entry["matrix"] == "T" and entry["column"] is None
        else:
            assert 1 <= entry["row"] <= 5 and 1 <= entry["column"] <= 5
        if entry["matrix"] == "C":
            assert entry["column"] == 1


def test_format_table_lists_disagreements_and_verified():
    text = format_table(_fresh())
    for label in ("B(3,1)", "B(3,5)", "B(4,5)", "C(1)", "C(2)", "T(rest)", "misplaced", "typo"):
        assert label in text
    assert "verified (eq. 12): A(1,1) A(1,2)" in text


def test_classifier_on_synthetic_expressions():
    a, b, c, x = sp.symbols("a b c x", real=True)
    assert classify_entry(sp.sin(x) ** 2, 1 - sp.cos(x) ** 2) == (None, "")
    assert classify_entry(2 * a * sp.sin(x) * sp.cos(x), a * sp.sin(2 * x))[0] is None
    kind, note = classify_entry(-a * sp.sin(2 * x), 2 * a * sp.sin(x) * sp.cos(x))
    assert kind == "sign" and "-derived" in note
    kind, note = classify_entry(a - b + c, a + b + c)
    assert kind == "sign" and "b" in note
    kind, note = classify_entry(b * sp.cos(x), a, {"M(1,2)": b * sp.cos(x), "M(2,1)": c})
    assert kind == "misplaced" and "M(1,2)" in note
    assert classify_entry(a + 2 * b, a + b, {"M(1,2)": c})[0] == "typo"
    assert classify_entry(0, a)[0] == "typo"
    assert classify_entry(a, 0, {"M(2,2)": 0})[0] == "typo"  # zero entries are never "moved"
    # a sign flip takes precedence over a coincidental match elsewhere
    assert classify_entry(-a, a, {"M(1,2)": -a})[0] == "sign"


def test_canonical_form_is_trig_reduced():
    x, y = sp.symbols("x y", real=True)
    assert canonical(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1) == 0
    assert canonical(sp.cos(x - y) - sp.cos(x) * sp.cos(y) - sp.sin(x) * sp.sin(y)) == 0
    assert canonical(sp.sin(x)) != 0


def test_the_records_are_kept_for_the_next_process(tmp_path, monkeypatch):
    """The first process computes and stores the records, the next one loads them without
    computing; an unreadable file is computed again and replaced.  The installation's own
    stored records are the ones computed here."""
    from crosscheck import _numba_cache

    errata._check_errata.cache_clear()
    assert check_errata() == _fresh()  # whatever this installation stored, or computed now
    computed = []

    def counted():
        computed.append(1)
        return tuple(_fresh())

    monkeypatch.setattr(_numba_cache, "cache_directory", lambda digest=None: tmp_path)
    monkeypatch.setattr(errata, "compare_all", counted)

    def fresh_process():
        errata._check_errata.cache_clear()
        return check_errata()

    try:
        first, second = fresh_process(), fresh_process()
        (stored,) = tmp_path.glob("errata-sympy*.pickle")
        stored.write_bytes(b"not a pickle")
        third = fresh_process()
    finally:
        errata._check_errata.cache_clear()
    assert first == second == third == _fresh()
    assert len(computed) == 2  # the first process and the one after the damage
    assert _numba_cache.load_derived(stored) == tuple(_fresh())  # replaced
