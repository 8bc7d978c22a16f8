"""The exact branches continued with a kept factor (``follow(jvp=...)``) against the
continuation that factors the bordered Jacobian at every point (``branch.KEEP_FACTOR =
False``, the reference), and every point against a re-solve by plain Newton.

The kept factor is single precision and only preconditions iterations on double-precision
residuals, so the points lie on the same curve to the continuation's tolerance (1e-10 in
the scaled coordinates: well below 1e-8 of the grid values' size), the folds are located
to the event tolerance of both, and the branches have the same number, folds and ends.
"""

from __future__ import annotations

import numpy as np
import pytest

from pendres import continuation
from pendres.config import load_scene
from pendres.torus import branch as B
from pendres.torus import solve as S
from pendres.torus.symmetry import Reduced

from conftest import ROOT

FIG4 = str(ROOT / "configs" / "fig4.yaml")
SATURATION = str(ROOT / "configs" / "internal12_saturation.yaml")


def _resolve_error(branches, sc, parameter, fr):
    """Largest max |X - Newton(X)| / max |X| over the points: each re-solved on its box by the
    solver's own Newton (double-precision factor at every step, xtol 1e-12)."""
    worst = 0.0
    for b in branches:
        for lam, torus in zip(b.values, b.tori):
            pr = S.Problem(sc.params.replace(**{parameter: float(lam)}), sc.model, fr=fr)
            X = S._shape3(torus.values)
            Y, ok, _, _ = pr.solve_on_box(X)
            assert ok
            # (the swing-free torus at rx = 0 is zero)
            worst = max(worst, float(np.max(np.abs(Y - X)) / max(np.max(np.abs(X)), 1e-12)))
    return worst


@pytest.mark.parametrize("symmetric", [True, False])
def test_linearisation_is_the_extended_jacobian_times_a_vector(symmetric):
    sc = load_scene(FIG4, [])
    p = sc.params.replace(sigma1=0.03)
    pr = S.Problem(p, sc.model, varying=("sigma1",))
    X = S.seed_from_slow(pr, 0.03, 0.3, 1.2, 0.2, H=(4, 9)).values
    system = pr.system(X.shape)
    rng = np.random.default_rng(7)
    ds, dw = rng.standard_normal(5), rng.standard_normal(2)
    if symmetric:
        red = Reduced(system, pr.symmetry)
        y = red.restrict(X)
        E, apply = red.extended_jacobian(y, ds, dw), red.linearisation(y, ds, dw)
        v = rng.standard_normal(E.shape[1])
        got = apply(v[:-1], v[-1])
    else:
        E, apply = system.extended_jacobian(X, ds, dw), system.linearisation(X, ds, dw)
        v = rng.standard_normal(E.shape[1])
        got = apply(v[:-1].reshape(X.shape), v[-1]).reshape(-1)
    want = E @ v
    # the same partials contracted in another order: rounding of the largest term
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(E)) * np.sum(np.abs(v))


def test_kept_factor_branches_are_the_refactored_ones(monkeypatch):
    """internal-1:2 saturation over rx (one base frequency, the symmetry along theta_1): the
    trivial branch and the saturated one with its pitchfork's turn, both ways."""
    sc = load_scene(SATURATION, [])
    ax = sc.sweep
    factors = [0]
    kept = continuation._kept_factor

    def counting(*args):
        factors[0] += 1
        return kept(*args)

    monkeypatch.setattr(continuation, "_kept_factor", counting)
    fast = B.exact_branches(sc.params, ax.parameter, ax.start, ax.stop, sc.model, stability=False)
    monkeypatch.setattr(B, "KEEP_FACTOR", False)
    ref = B.exact_branches(sc.params, ax.parameter, ax.start, ax.stop, sc.model, stability=False)
    span = ax.stop - ax.start
    assert len(fast.branches) == len(ref.branches) == 2
    points = 0
    for a, b in zip(fast.branches, ref.branches):
        points += len(a)
        assert a.stop == b.stop == ("left the box", "left the box")
        # the ends on the range's bounds (the turns inside it are the folds below)
        assert abs(a.values[0] - b.values[0]) <= 1e-12 * span
        assert abs(a.values[-1] - b.values[-1]) <= 1e-12 * span
        assert [f.kind for f in a.folds] == [f.kind for f in b.folds]
        for fa, fb in zip(a.folds, b.folds):
            # both located to EVENT_TOL of their bracketing step (the parameter to its square)
            assert abs(fa.value - fb.value) <= 1e-8 * span
    assert sum(len(b.folds) for b in fast.branches) >= 1
    # the kept factor is used, and renewed at fewer points than there are
    assert 0 < factors[0] < points
    assert _resolve_error(fast.branches, sc, ax.parameter, fast.frame) < 1e-8


@pytest.mark.slow
def test_kept_factor_points_solve_the_harmonic_balance_fig4():
    """A Fig. 4 branch in the half-shift subspace (symmetry along theta_2, the reduced
    Jacobian assembled directly), over a short range: every point re-solved by Newton, and
    every point within the truncation tolerance."""
    sc = load_scene(FIG4, [])
    p = sc.params.replace(sigma1=0.12)
    torus = S.solve_torus(p, model=sc.model, varying=("sigma1",))        # the forced response
    b = B.continue_torus(p, torus, "sigma1", 0.10, 0.15, sc.model)
    assert len(b) > 10 and b.values.min() <= 0.10 + 1e-12 and b.values.max() >= 0.15 - 1e-12
    fr = B._frame(p, sc.model, varying=("sigma1",))
    assert _resolve_error([b], sc, "sigma1", fr) < 1e-8
    assert max(t.info["residual"] for t in b.tori) < B.TOL
