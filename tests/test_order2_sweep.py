"""Sweeps at order 2: the states continued along the parameter, the second order's own folds.

The second order's solver continues the first-order states into the second-order terms, so
past a *first-order* fold it lacks the pair the second order still has. The sweep continues
the states along its parameter from the neighbouring values (``sweeps.continue_along``) and
seeds every bisection from its bracket's ends. References, independent of the solver and of
the sweep machinery:

* the roots of the second-order field by many-start scipy ``fsolve`` on ``model.rhs`` alone;
* the fold by ``fsolve`` on the extended system (f = 0, det J = 0) with J by central
  differences of ``model.rhs`` (not the model's Jacobian), started at the mean of the pair
  that fsolve found at a value before the fold.

Fig. 5 (sigma1 = -0.005): the first order's fold of the small-swing pair is at
sigma2 = -0.0070244, the second order's at -0.0067536 (the exact response's, by
``sweep --exact``: -0.0067615).
"""

from __future__ import annotations

import dataclasses

import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import fsolve

from pendres import models, sweeps
from pendres.config import load_scene
from pendres.params import Params

from conftest import ROOT

FIG5 = load_scene(str(ROOT / "configs" / "fig5.yaml"), ["order=2"])
M2 = models.get("primary", 2)


def _flow(sigma2):
    return M2.flow(FIG5.params, "derived", sigma2=np.float64(sigma2))


def _fixed(fl):
    """``fl`` with its field coefficients K evaluated once (as ``solve`` keeps them for its
    flat flow): ``model.rhs`` then gives the same numbers without evaluating them again at
    every call of a reference's fsolve."""
    return dataclasses.replace(fl, K=fl.field_coefficients())


def _fsolve_roots(sigma2, a1s, a2s, phases=4):
    """Distinct roots of the order-2 field from starts on a grid of amplitudes and phases."""
    fl = _fixed(_flow(sigma2))
    out = []
    th = np.linspace(-np.pi, np.pi, phases, endpoint=False) + 0.3
    for a1 in a1s:
        for a2 in a2s:
            for t1 in th:
                for t2 in th:
                    y0 = np.array([a1 * np.cos(t1), a1 * np.sin(t1), a2 * np.cos(t2), a2 * np.sin(t2)])
                    y, _, ier, _ = fsolve(lambda v: M2.rhs(v, fl), y0, xtol=1e-13, full_output=True)
                    if ier == 1 and M2.residual(y, fl) <= 1e-10 and not any(
                            np.max(np.abs(y - r)) < 1e-7 for r in out):
                        out.append(y)
    return sorted(out, key=lambda y: np.hypot(y[2], y[3]))


def _fold_by_fsolve(y0, p0):
    """(state, sigma2) of the fold: fsolve on f = 0, det J_fd = 0 (scaled to comparable sizes)."""
    def det(y, p):
        fl, h = _fixed(_flow(p)), 1e-7
        J = np.stack([(M2.rhs(y + h * e, fl) - M2.rhs(y - h * e, fl)) / (2 * h) for e in np.eye(4)], -1)
        return np.linalg.det(J)

    def F(x):
        return np.concatenate([M2.rhs(x[:4], _flow(x[4])) * 1e3, [det(x[:4], x[4]) * 1e9]])

    x, _, ier, _ = fsolve(F, np.concatenate([y0, [p0]]), xtol=1e-13, full_output=True)
    # converged (ier 5, "slow progress", is fsolve at rounding): the field vanishes to 1e-13
    # (3e-10 of its terms ~ c a ~ 3e-4: fsolve's difference Jacobian of det J, itself of
    # central differences, stalls there, measured 1e-14), det J to 1e-18 (1e-6 of its size
    # ~ (1e-3)^4 away from the fold; the central differences of J carry ~1e-9 relative rounding)
    r = F(x)
    assert ier in (1, 5) and np.max(np.abs(r[:4])) <= 1e-10 and abs(r[4]) <= 1e-9, (ier, r)
    return x[:4], x[4]


@pytest.fixture(scope="module")
def roots_between():
    """The roots fsolve finds at sigma2 = -0.0068, between the first order's fold (-0.00702)
    and the second's, from starts around the small-swing pair."""
    return _fsolve_roots(-0.0068, (0.1, 0.13), (0.23, 0.3), phases=3)


@pytest.fixture(scope="module")
def small_fold_sweep():
    """Fig. 5 at order 2 over a range holding the first order's fold and the second order's."""
    return sweeps.sweep(FIG5.params, "derived", "sigma2", np.linspace(-0.0072, -0.0064, 17),
                        model=FIG5.model_ref, refine=True)


def test_seeded_solve_finds_the_pair_past_the_first_order_fold(roots_between):
    ref = roots_between
    assert len(ref) >= 2        # the pair of the second order (and maybe the large swing)
    alone = M2.solve(_flow(-0.0068))
    # continued by hand from -0.0071, where the first order still has the pair
    seeded = M2.solve(_flow(-0.0071))
    assert int(seeded.count) == 3
    for v in (-0.0070, -0.0069, -0.0068):
        assert int(M2.solve(_flow(v)).count) == 1      # the solver alone: the pair is gone
        seeded = M2.solve(_flow(v), seeds=seeded.cartesian)
    assert int(seeded.count) == int(alone.count) + 2
    y = seeded.cartesian[: int(seeded.count)]
    for r in ref:       # every root fsolve found is listed
        assert np.min(np.max(np.abs(y - r), axis=-1)) <= 1e-9
    assert np.all(M2.residual(y, _flow(-0.0068)) <= 1e-10)
    # seeds add only roots: NaN rows are ignored, a listed state as a seed changes nothing
    again = M2.solve(_flow(-0.0068), seeds=np.concatenate([y, np.full((1, 4), np.nan)]))
    np.testing.assert_array_equal(again.count, seeded.count)
    np.testing.assert_allclose(again.cartesian[: int(again.count)], y, rtol=0, atol=1e-12)


def test_order2_sweep_folds_where_the_second_order_folds(small_fold_sweep, roots_between):
    s = small_fold_sweep
    assert len(s.folds) == 1
    f = s.folds[0]
    assert f.converged and f.side < 0            # the pair exists below the fold
    # reference: the extended system by fsolve from the pair fsolve finds at -0.0068
    pair = [r for r in roots_between if 0.2 < np.hypot(r[2], r[3]) < 0.32]
    assert len(pair) == 2
    y, p = _fold_by_fsolve(0.5 * (pair[0] + pair[1]), -0.0068)
    # the fold is a simple quadratic turning point: value to ~1e-12, state to ~1e-6 (sqrt)
    assert abs(f.value - p) <= 1e-10
    assert abs(f.a1 - np.hypot(y[0], y[1])) <= 1e-5 and abs(f.a2 - np.hypot(y[2], y[3])) <= 1e-5
    # not the first order's fold of the same pair
    first = sweeps.sweep(FIG5.params, "derived", "sigma2", np.linspace(-0.0072, -0.0064, 17),
                         model="primary", refine=True)
    assert len(first.folds) == 1 and abs(first.folds[0].value - f.value) > 2e-4
    # the states were continued past the first order's fold: 3 states between the folds
    between = (s.values > first.folds[0].value) & (s.values < f.value)
    assert between.any() and np.all(np.asarray(s.states.count)[between] == 3)
    assert "not certified" in s.states.note


@pytest.mark.slow
def test_order2_sweep_finds_the_large_swing_fold():
    """The large-swing pair (a2 ~ 1.83, flagged spurious): the solver's homotopy finds it
    only for sigma2 >= -0.040; continued down the range it folds at -0.04316 (fsolve:
    three roots at -0.0431, one at -0.0432), not at the first order's -0.0729."""
    s = sweeps.sweep(FIG5.params, "derived", "sigma2", np.linspace(-0.0440, -0.0395, 16),
                     model=FIG5.model_ref, refine=True)
    assert len(s.folds) == 1 and s.folds[0].converged and s.folds[0].side > 0
    f = s.folds[0]
    assert -0.0432 < f.value < -0.0431 and f.a2 > 1.7
    # the bracket by fsolve (the extended system is too ill-conditioned at a2 ~ 1.8 for
    # fsolve to polish): the pair exists at -0.0431, not at -0.0432
    above = _fsolve_roots(-0.0431, (0.09,), (1.83,), phases=4)
    assert len([r for r in above if np.hypot(r[2], r[3]) > 1.7]) == 2
    below = _fsolve_roots(-0.0432, (0.09,), (1.83,), phases=4)
    assert not [r for r in below if np.hypot(r[2], r[3]) > 1.7]


def test_internal12_order2_sweep_refines_both_branch_points():
    """The swing's onset on both sides of the 1:2 resonance (configs/internal12_sweep.yaml):
    where the state a2 = 0 loses stability a branch is born; at order 2 the one at sigma1 > 0
    lies before the first order's, so only continued states show it. Reference: det J of the
    second-order field at its state a2 = 0 (fsolve) changes sign there (bisection)."""
    sc = load_scene(str(ROOT / "configs" / "internal12_sweep.yaml"), ["order=2"])
    m = models.get(sc.model_ref)
    s = sweeps.sweep(sc.params, "derived", "sigma1", np.linspace(0.02, 0.03, 21),
                     model=sc.model_ref, refine=True)
    assert len(s.branch_points) == 1
    bp = s.branch_points[0]
    assert bp.converged

    def det_at_rest(sigma1):
        fl = m.flow(sc.params, "derived", sigma1=np.float64(sigma1))
        y, info, _, _ = fsolve(lambda v: m.rhs(np.array([v[0], v[1], 0.0, 0.0]), fl)[:2],
                               [0.03, 0.0], xtol=1e-12, full_output=True)
        assert np.max(np.abs(info["fvec"])) < 1e-13   # the state a2 = 0 itself, to rounding
        y = np.array([y[0], y[1], 0.0, 0.0])
        h = 1e-7
        J = np.stack([(m.rhs(y + h * e, fl) - m.rhs(y - h * e, fl)) / (2 * h) for e in np.eye(4)], -1)
        return np.linalg.det(J)

    lo, hi = 0.02, 0.03
    d_lo = np.sign(det_at_rest(lo))
    assert d_lo != np.sign(det_at_rest(hi))
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sign(det_at_rest(mid)) == d_lo else (lo, mid)
    assert abs(bp.value - 0.5 * (lo + hi)) <= 1e-8
    # the first order's branch point lies elsewhere (0.02627 on this scene)
    first = sweeps.sweep(sc.params, "derived", "sigma1", np.linspace(0.02, 0.03, 21),
                         model="internal-1:2", refine=True)
    assert len(first.branch_points) == 1 and abs(first.branch_points[0].value - bp.value) > 5e-4


_WARNS = """
import numpy as np
from pendres import models
from pendres.params import Params
for name, p, key in (("primary", Params(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002), "sigma2"),
                     ("internal-1:2", Params(w=0.5, c1=0.02, c2=0.01, rx=0.002), "sigma1")):
    m = models.get(name, 2)
    for v in (np.array([-0.01]), np.array([[-0.01]]), np.linspace(-0.01, 0.01, 3)):
        st = m.solve(m.flow(p, "derived", **{key: v}))
        assert np.asarray(st.count).shape == v.shape and np.all(np.asarray(st.count) >= 1)
print("ok")
"""


def test_order2_solve_over_an_array_warns_nothing():
    """A flow broadcast from one array value reached the compiled kernels as a read-only
    broadcast view (numba: FutureWarning, on the first call of each array type in a process,
    so in a process of its own); the solvers flatten into arrays of their own."""
    r = subprocess.run([sys.executable, "-W", "error::FutureWarning", "-c", _WARNS],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]
