"""Coefficient sets of the slow flow: the derived set is the symbolic derivation's output, the
paper sets are what the paper prints, and the validity check refuses the internal resonance.

Accuracy of the derived set against the full equations is in test_frequency_shifts.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from pendres.models.primary import coefficients
from pendres.errors import OutsideValidityError, PendresError, SceneError
from pendres.models import PRIMARY



W_GRID = np.concatenate([np.linspace(0.01, 0.44, 44), np.linspace(0.56, 3.0, 25)])


@pytest.mark.parametrize("name", ["alpha", "beta", "gamma"])
def test_derived_set_is_the_derivation(derivation, name):
    expr = derivation.derive()[name]
    w = derivation.w
    assert expr.free_symbols == {w}
    # symbolically ...
    assert sp.simplify(expr - getattr(coefficients.DERIVED, name)(w)) == 0
    # ... and numerically, over and beyond the range of the paper
    f = sp.lambdify(w, expr, "numpy")
    np.testing.assert_allclose(getattr(coefficients.DERIVED, name)(W_GRID), f(W_GRID),
                               rtol=1e-13, atol=0)


def test_derivation_has_exactly_the_terms_of_the_slow_flow(derivation):
    """No a1^3 term, no extra phase-coupled term, nothing from ry, py, f1, p1 (generic)."""
    terms = derivation.structure()
    assert set(terms["A1"]) == {"E1", "A1", "A1*A2*B2"}
    assert set(terms["A2"]) == {"E2", "A2", "A1*A2*B1", "A2**2*B2"}
    used = set().union(*(sp.sympify(c).free_symbols for t in terms.values() for c in t.values()))
    names = {s.name for s in used}
    assert names.isdisjoint({"r_y", "p_y", "f_1", "p_1"})
    d = derivation
    # damping and moment forcing as in (45)-(47): 2i a' terms -i c1 A1, -i c2 w A2, f2/2
    assert sp.simplify(terms["A1"]["A1"] + sp.I * d.c1) == 0
    assert sp.simplify(terms["A2"]["A2"] + sp.I * d.c2 * d.w) == 0
    assert sp.simplify(terms["A2"]["E2"] - d.f2 / 2) == 0
    # kinematic forcing: rx px^2/2 at leading order, with the O(sigma1) correction of the
    # eps^3 solvability condition (the D1^2 A1 term): rx px^2 (1 - sigma1/2) / 2
    assert sp.simplify(terms["A1"]["E1"] - d.rx * d.px**2 * (1 - d.s1 / 2) / 2) == 0


def test_derived_coefficients_are_singular_only_at_the_internal_resonance(derivation):
    w = derivation.w
    for expr in derivation.derive().values():
        poles = sp.solve(sp.denom(sp.together(expr)), w)
        assert set(poles) <= {sp.Rational(1, 2), -sp.Rational(1, 2)}, (expr, poles)


def test_cross_coefficients_are_reciprocal(derivation):
    """A Lagrangian system gives one coupling term: the a1 a2^2 coefficient of 2i A1' equals
    the a2 a1^2 coefficient of 2i w A2', i.e. alpha = w beta."""
    terms = derivation.structure()
    assert sp.simplify(terms["A1"]["A1*A2*B2"] - terms["A2"]["A1*A2*B1"]) == 0
    w = derivation.w
    d = derivation.derive()
    assert sp.simplify(d["alpha"] - w * d["beta"]) == 0


def test_rigid_pendulum_limit(derivation):
    """w -> 0 is an infinitely stiff spring: the swing frequency is w (1 - a2^2 / 16), the
    classical amplitude correction of the pendulum (from the elliptic-integral period)."""
    w = derivation.w
    assert sp.limit(derivation.derive()["gamma"] / w, w, 0) == sp.Rational(1, 16)


def test_second_order_solution_matches_printed_30_31_where_they_agree(derivation):
    """Cross-check of the machinery on (31), which the paper prints correctly."""
    d = derivation
    phi2 = d.solvability()["phi2"]

    def coefficient(**powers):
        key = [0] * len(d.GENS)
        for g, n in powers.items():
            key[d.IDX[g]] = n
        return phi2.terms.get(tuple(key), 0)

    printed = [(dict(X=1, Y=1, A1=1, A2=1), -d.w * (2 + d.w) / (1 + 2 * d.w)),
               (dict(X=1, Y=-1, A1=1, B2=1), d.w * (2 - d.w) / (1 - 2 * d.w))]
    for powers, coeff in printed:
        assert sp.simplify(coefficient(**powers) - coeff) == 0


# --- the paper's sets are what it prints ------------------------------------------------

w = sp.Symbol("w", positive=True)
a1, a2, s1, s2, c1, c2, f2, rx = sp.symbols("a1 a2 sigma1 sigma2 c1 c2 f2 rx", positive=True)


def _eq(expr_a, expr_b):
    return sp.simplify(sp.expand(expr_a - expr_b)) == 0


def test_paper_set_is_printed_42_43_and_stability_D1_D4():
    """(44)/(46) as stored equal the differently written (42)-(43) and D1, D4 of section 6."""
    P = coefficients.PAPER
    assert _eq(P.alpha(w), (7 * w**2 - 1) / (4 * (4 * w**2 - 1)) * w**2)          # (44)
    assert _eq(P.alpha(w), (1 - 7 * w**2) / (4 * (1 - 4 * w**2)) * w**2)         # (42)
    D1 = (7 * w**2 - 1) / (4 * (4 * w**2 - 1)) * w
    D4 = (8 * w**4 + 5 * w**2 - 1) / (16 * (4 * w**2 - 1)) * w
    assert _eq(P.beta(w), D1) and _eq(P.alpha(w), D1 * w) and _eq(P.gamma(w), D4)


def _printed_48_49():
    F1sq = rx**2 * (1 + s1)**4 / 4
    eq48 = (a1**2 * (w**2 * (7 * w**2 - 1) * a2**2 / (4 * (1 - 4 * w**2)) - s1)**2
            + c1**2 / 4 * a1**2 - F1sq)
    eq49 = (a2**2 * (-s2 + (7 * w**2 - 1) * w * a1**2 / (4 * (1 - 4 * w**2))
                     + (1 - 5 * w**2 + 8 * w**4) * w * a2**2 / (16 * (1 - 4 * w**2)))**2
            + c2**2 / 4 * a2**2 - f2**2 / (4 * w**2))
    return eq48, eq49


def _steady_state_relations(cs):
    """Frequency responses implied by (44)-(47) with a coefficient set (phases eliminated)."""
    al, be, ga = cs.alpha(w), cs.beta(w), cs.gamma(w)
    F1, F2 = rx * (1 + s1)**2 / 2, f2 / (2 * w)
    r48 = a1**2 * (s1 + al * a2**2)**2 + c1**2 / 4 * a1**2 - F1**2
    r49 = a2**2 * (s2 + be * a1**2 + ga * a2**2)**2 + c2**2 / 4 * a2**2 - F2**2
    return r48, r49


def test_printed_48_follows_from_44_but_49_does_not_follow_from_46():
    eq48, eq49 = _printed_48_49()
    r48, r49 = _steady_state_relations(coefficients.PAPER)
    assert _eq(eq48, r48)
    assert not _eq(eq49, r49)
    r48, r49 = _steady_state_relations(coefficients.PAPER49)
    assert _eq(eq48, r48) and _eq(eq49, r49)


# --- the registry and the validity check ------------------------------------------------

def test_registry():
    assert list(coefficients.SETS)[0] == "derived"
    assert tuple(PRIMARY.coefficient_sets) == tuple(coefficients.SETS)   # what a scene accepts
    for name, cs in coefficients.SETS.items():
        assert coefficients.get(name) is cs and cs.name == name and cs.source
        al, be, ga = cs(np.array([0.1, 0.23]))
        assert al.shape == be.shape == ga.shape == (2,)
    with pytest.raises(SceneError) as info:
        coefficients.get("nonsense")
    assert "coefficients" in str(info.value) and "derived" in str(info.value)


@pytest.mark.parametrize("w_bad", [0.5, 0.46, 0.54, 0.4501, [0.23, 0.49], np.array([[0.3], [0.52]])])
def test_check_validity_refuses_the_internal_resonance(w_bad):
    with pytest.raises(OutsideValidityError) as info:
        coefficients.check_validity(w_bad)
    msg = str(info.value)
    assert isinstance(info.value, PendresError)
    assert "\n" not in msg
    assert msg.startswith("params.w: got ")
    assert "outside the validity of the slow flow" in msg
    bad = [x for x in np.ravel(w_bad) if abs(x - 0.5) < coefficients.INTERNAL_RESONANCE_GAP][0]
    assert f"got {bad:g}" in msg


@pytest.mark.parametrize("w_ok", [0.05, 0.23, 0.4, 0.449, 0.551, 1.0, 2.0, np.linspace(0.1, 0.44, 7)])
def test_check_validity_accepts_away_from_it(w_ok):
    coefficients.check_validity(w_ok)


def test_check_validity_external_resonances():
    ok = dict(py=7.3, ry=0.001, p1=1.76, f1=0.001)           # the paper's Fig. 2 scene
    coefficients.check_validity(0.23, **ok)
    for key, value in (("py", 0.23), ("py", 0.77), ("py", 1.25), ("p1", 1.02)):
        with pytest.raises(OutsideValidityError) as info:
            coefficients.check_validity(0.23, **dict(ok, **{key: value}))
        msg = str(info.value)
        assert msg.startswith(f"params.{key}: got {value:g}") and "\n" not in msg
        assert "outside the validity of the slow flow" in msg
    # without the excitation there is nothing resonant to omit
    coefficients.check_validity(0.23, py=0.77, ry=0.0, p1=1.0, f1=0.0)
