"""The half-shift symmetry of (13)-(14) and the harmonic balance in its invariant subspace.

References: the subspace's operators against the explicit projections ``Q^T J Q`` of the
full collocation Jacobian (the basis built column by column); the subspace's tori against
the full-space collocation (``solve.SYMMETRY = False``, Newton on every grid value) to the
truncation tolerance; the branch points of the exact branches against the slow flow's.
"""

from __future__ import annotations

import numpy as np
import pytest

from pendres.config import load_scene
from pendres.torus import exact_states
from pendres.torus import solve as S
from pendres.torus.fourier import resample
from pendres.torus.symmetry import HalfShift, Reduced, half_shift

from conftest import ROOT

FIG3 = str(ROOT / "configs" / "fig3.yaml")
FIG4 = str(ROOT / "configs" / "fig4.yaml")
I12 = str(ROOT / "configs" / "internal12_sweep.yaml")


@pytest.mark.parametrize("axis, shape", [(1, (5, 9)), (0, (9, 1)), (1, (3, 7))])
def test_subspace_operators_are_the_explicit_projections(axis, shape):
    s = HalfShift(axis)
    n = 2 * shape[0] * shape[1]
    Q = np.stack([s.lift(e, shape).ravel() for e in np.eye(n // 2)], axis=1)
    Qa = np.stack([s.lift(e, shape, anti=True).ravel() for e in np.eye(n // 2)], axis=1)
    assert np.max(np.abs(Q.T @ Q - np.eye(n // 2))) < 1e-13          # orthonormal
    assert np.max(np.abs(Q.T @ Qa)) < 1e-13                           # complementary
    rng = np.random.default_rng(7)
    J = rng.standard_normal((n, n))
    np.testing.assert_allclose(s.reduce(J, shape), Q.T @ J @ Q, atol=1e-12)
    np.testing.assert_allclose(s.antisymmetric(J, shape), Qa.T @ J @ Qa, atol=1e-12)
    X = rng.standard_normal((2,) + shape)
    np.testing.assert_allclose(s.restrict(X), Q.T @ X.ravel(), atol=1e-13)


def test_direct_subspace_jacobian_is_the_projected_collocation_jacobian():
    sc = load_scene(FIG4, [])
    pr = S.Problem(sc.params.replace(sigma1=0.03), sc.model)
    assert isinstance(pr.symmetry, HalfShift) and pr.symmetry.axis == 1
    X = S.seed_from_slow(pr, 0.03, 0.3, 1.2, 0.2, H=(4, 9)).values
    X = X + 0.01 * pr.symmetry.lift(np.random.default_rng(3).standard_normal(X[0].size), X.shape[1:])
    sysm = pr.system(X.shape)
    red = Reduced(sysm, pr.symmetry)
    _, J = red.residual_and_jacobian(red.restrict(X))
    ref = pr.symmetry.reduce(sysm.jacobian(X), X.shape[1:])
    assert np.max(np.abs(J - ref)) < 1e-12 * np.max(np.abs(ref))
    E = red.extended_jacobian(red.restrict(X), np.ones(5), np.array([0.3, 0.7]))
    Ef = sysm.extended_jacobian(X, np.ones(5), np.array([0.3, 0.7]))
    col = pr.symmetry.restrict(Ef[:, -1].reshape(X.shape))
    assert np.max(np.abs(E[:, -1] - col)) < 1e-12 * np.max(np.abs(col))


def test_direct_residual_and_products_are_those_through_the_grid_values():
    """The subspace's residual and Jacobian products evaluated from its coordinates directly
    (``symmetry._Direct``: no grid values in between) against lift -> the full collocation
    residual -> restrict, and against the assembled extended Jacobian times a vector."""
    sc = load_scene(FIG4, [])
    pr = S.Problem(sc.params.replace(sigma1=0.03), sc.model)
    rng = np.random.default_rng(11)
    X = S.seed_from_slow(pr, 0.03, 0.3, 1.2, 0.2, H=(4, 9)).values
    X = X + 0.01 * pr.symmetry.lift(rng.standard_normal(X[0].size), X.shape[1:])
    sysm = pr.system(X.shape)
    red = Reduced(sysm, pr.symmetry)
    assert red._ops is not None
    y = red.restrict(X)
    ref = red.restrict(sysm.residual(red.lift(y)))
    # the same operators applied in another order: rounding of the derivative terms (|k omega|^2
    # times the values' size, ~1e2 here)
    assert np.max(np.abs(red.residual(y) - ref)) <= 1e-13 * (1.0 + np.max(np.abs(ref))) * 1e2
    ds, dw = rng.standard_normal(5), rng.standard_normal(2)
    E = red.extended_jacobian(y, ds, dw)
    v = rng.standard_normal(E.shape[1])
    got = red.linearisation(y, ds, dw)(v[:-1], v[-1])
    assert np.max(np.abs(got - E @ v)) <= 1e-12 * np.max(np.abs(E)) * np.sum(np.abs(v))


def test_frames_with_and_without_the_symmetry():
    from pendres.torus.pendulum import frame
    sc = load_scene(FIG4, [])
    assert half_shift(frame(sc.params)).axis == 1              # theta_2, the swing forcing
    assert half_shift(frame(sc.params.replace(f2=0.0))) is None  # support motion only at px
    i12 = load_scene(I12, [])
    assert half_shift(frame(i12.params, "internal-1:2")).axis == 0   # omega = px / 2


def _same(a, b):
    shape = tuple(max(x, y) for x, y in zip(a.shape, b.shape))
    va, vb = resample(a.values, a.m, shape), resample(b.values, b.m, shape)
    return float(np.max(np.abs(va - vb)) / np.max(np.abs(vb)))


def test_subspace_tori_are_the_full_collocation_tori(monkeypatch):
    """Fig. 4 at sigma1 = 0.03 (one small, two large states): the same tori to the
    truncation tolerance whether Newton runs in the subspace or on every grid value."""
    sc = load_scene(FIG4, [])
    p = sc.params.replace(sigma1=0.03)
    sym = exact_states(p, sc.model, stability=False)
    monkeypatch.setattr(S, "SYMMETRY", False)
    full = exact_states(p, sc.model, stability=False)
    assert len(sym.tori) == len(full.tori) == 3
    for t in sym.tori:
        assert t.info["residual"] < 1e-8
        assert min(_same(t, f) for f in full.tori) < 1e-8


def test_fig3_point_reaches_every_slow_flow_state(reference_rhs):
    """The three states of the Fig. 3 point (the large ones did not converge from the
    first-order motion alone); each is an invariant torus of the independent right-hand
    side: a scipy DOP853 run started on it stays on it (rtol 1e-10, 300 time units)."""
    from scipy.integrate import solve_ivp
    sc = load_scene(FIG3, [])
    ex = exact_states(sc.params, sc.model, stability=False)
    assert not ex.failures and sorted(ex.sources[:3]) == [0, 1, 2]
    assert "3 of the 3 slow-flow states reached" in ex.table()
    rhs = reference_rhs(sc.params)
    t = np.linspace(0.0, 300.0, 61)
    for torus in ex.tori:
        sol = solve_ivp(rhs, (0.0, 300.0), torus.state([0.0])[:, 0], method="DOP853", rtol=1e-10,
                        atol=1e-13, t_eval=t)
        drift = np.max(np.abs(sol.y - torus.state(t)))
        # the saddle's unstable exponent (~7e-3) grows its rounding by e^2 over the run
        assert drift < 1e-6 * np.max(np.abs(sol.y)), drift


def test_swing_onset_of_internal12_is_a_branch_point():
    """The trivial (swing-free) exact branch of the internal-1:2 scene loses stability
    where the swing sets in: a real exponent through zero with no fold of the branch, a
    branch point (AUTO's BP), near the slow flow's (first order: within a few 1e-3)."""
    from pendres.sweeps import sweep
    from pendres.torus.branch import continue_torus, stability_along
    sc = load_scene(I12, [])
    p = sc.params.replace(sigma1=-0.028)
    torus = S.solve_torus(p, model=sc.model, varying=("sigma1",))     # the forced response
    assert np.max(np.abs(torus.values[1])) < 1e-12                    # no swing
    b = stability_along(continue_torus(p, torus, "sigma1", -0.028, -0.022, sc.model))
    bp = [c for c in b.changes if c.kind == "branch-point"]
    assert len(bp) == 1 and not b.folds and bp[0].gained == 1
    slow = sweep(sc.params, sc.coefficients, "sigma1", np.linspace(-0.028, -0.022, 61), model=sc.model)
    ref = [c.value for c in slow.changes if c.kind == "branch-point"]
    assert len(ref) == 1 and abs(bp[0].value - ref[0]) < 3e-3
