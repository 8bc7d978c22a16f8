"""The compiled collocation path (pendres.cycles.compiled) against the numpy reference.

The reference is the numpy/SuperLU implementation that stays in the code
(``collocation.residual``, the sparse ``collocation.jacobian``, ``collocation.monodromy``,
``continue_from_hopf(..., compiled=False)``), independent of the compiled kernel, the
condensation and the banded solve; the dense solves are numpy's LAPACK on the assembled
matrix. Tolerances: the residual and Jacobian are the same sums in another order (rounding of
the largest entry, ~1e-15 relative; 1e-12 allowed); the q column of the reference is a central
difference with step 1e-7 (error ~1e-9 relative); the branch points are Newton solutions to
tol = 1e-11 of the same equations, so their periods and multipliers agree to that times the
conditioning (1e-8 relative allowed); special points are located by Newton on the test
functions, whose slopes are O(1), so their values agree to ~1e-9 (1e-7 allowed).
"""

from __future__ import annotations

import numpy as np
import pytest

from pendres import folds
from pendres.config import load_scene
from pendres.cycles import branch as cb
from pendres.cycles import collocation as col
from pendres.cycles import compiled as cc
from pendres.cycles.field import of_scene
from pendres.models.primary import steady
from pendres.models.primary.flow import SlowFlow

from conftest import ROOT


@pytest.fixture(scope="module")
def fig5_both():
    scene = load_scene(str(ROOT / "configs" / "fig5.yaml"))
    field = of_scene(scene.params, scene.coefficients, "sigma2")
    q0 = 0.0026716982543
    st = steady.solve(SlowFlow.from_params(scene.params, scene.coefficients, sigma2=q0))
    k = int(np.nanargmin(np.abs(st.a1 - 0.0792) + np.abs(st.a2 - 0.3966)))
    h = folds.refine_hopf(field.f, field.J, st.cartesian[k], q0)
    fast = cb.continue_from_hopf(field, h, bounds=(-0.1, 0.04), keep_orbits=True)
    ref = cb.continue_from_hopf(field, h, bounds=(-0.1, 0.04), keep_orbits=True, compiled=False)
    return field, h, fast, ref


def _system_and_orbit(fig5_both, with_q=True):
    field, _, fast, _ = fig5_both
    o = fast.orbits[len(fast.orbits) // 3]
    return field, o, cc.System(field, o.mesh, fast.phase_index, o.Y.shape[1], with_q,
                               bounds=(-0.1, 0.04))


@pytest.mark.parametrize("with_q", [True, False])
def test_residual_jacobian_and_monodromy_equal_the_reference(fig5_both, with_q):
    field, o, system = _system_and_orbit(fig5_both, with_q)
    R0 = col.residual(o.Y, o.period, o.q, field.f, o.mesh, fig5_both[2].phase_index)
    A0 = col.jacobian(o.Y, o.period, o.q, field.f, field.J, o.mesh, fig5_both[2].phase_index,
                      with_q=with_q).toarray()
    R, jac = system.evaluate(o.Y, o.period, o.q)
    A = jac.toarray()
    assert A.shape == A0.shape
    size = np.max(np.abs(A0))
    assert np.max(np.abs(R - R0)) <= 1e-12 * max(1.0, np.max(np.abs(o.Y))) * o.period
    assert np.max(np.abs(A[:, :o.Y.size + 1] - A0[:, :o.Y.size + 1])) <= 1e-12 * size
    if with_q:          # the reference's q column: a central difference (module doc)
        assert np.allclose(A[:, -1], A0[:, -1], rtol=1e-6, atol=1e-8 * np.max(np.abs(A0[:, -1])))
    assert np.array_equal(system.residual(o.Y, o.period, o.q), R)
    M0 = col.monodromy(o.Y, o.period, o.q, field.J, o.mesh)
    assert np.max(np.abs(jac.monodromy() - M0)) <= 1e-10 * max(1.0, np.max(np.abs(M0)))
    assert system.agrees(o.Y, o.period, o.q)


def test_condensed_solves_equal_dense_lapack(fig5_both):
    field, o, system = _system_and_orbit(fig5_both)
    _, jac = system.evaluate(o.Y, o.period, o.q)
    A = jac.toarray()
    rng = np.random.default_rng(7)
    row, rhs = rng.standard_normal(A.shape[1]), rng.standard_normal(A.shape[1])
    ref = np.linalg.solve(np.vstack([A, row]), rhs)
    cond = np.linalg.cond(np.vstack([A, row]))
    x = jac.bordered_solve(row, rhs)
    assert np.max(np.abs(x - ref)) <= 1e-15 * cond * np.max(np.abs(ref))
    # in scaled columns (the continuation's coordinates): [A diag(s); row] x = rhs
    s = rng.uniform(0.1, 10.0, A.shape[1])
    ref = np.linalg.solve(np.vstack([A * s, row]), rhs)
    x = jac.scaled(s).bordered_solve(row, rhs)
    cond = np.linalg.cond(np.vstack([A * s, row]))
    assert np.max(np.abs(x - ref)) <= 1e-15 * cond * np.max(np.abs(ref))
    # the square system at fixed q
    _, o, sq = _system_and_orbit(fig5_both, with_q=False)
    _, jq = sq.evaluate(o.Y, o.period, o.q)
    B = jq.toarray()
    ref = np.linalg.solve(B, rhs[:B.shape[0]])
    assert np.max(np.abs(jq.solve(rhs[:B.shape[0]]) - ref)) <= 1e-15 * np.linalg.cond(B) * np.max(np.abs(ref))


def test_parameter_interpolant_reproduces_the_model(fig5_both):
    field = fig5_both[0]
    curve = cc.ParameterCurve(field.parameters, (-0.1, 0.04))
    assert curve.cheb is not None
    qs = np.linspace(-0.1, 0.04, 37)
    exact = field.parameters(qs)
    got = np.array([curve.at(q)[0] for q in qs])
    assert np.all(np.abs(got - exact) <= 1e-12 * np.max(np.abs(exact), axis=0))
    dq = 1e-6
    fd = (field.parameters(qs + dq) - field.parameters(qs - dq)) / (2 * dq)
    der = np.array([curve.at(q)[1] for q in qs])
    assert np.allclose(der, fd, rtol=1e-6, atol=1e-9 * np.max(np.abs(fd)))
    # outside the interval: the model itself, and the central difference
    p, dp = curve.at(0.05)
    assert np.array_equal(p, field.parameters([0.05])[0])


def test_branch_special_points_and_ends_equal_the_reference(fig5_both):
    _, h, fast, ref = fig5_both
    assert [s.kind for s in fast.special] == [s.kind for s in ref.special]
    assert fast.stop.split(" near ")[0] == ref.stop.split(" near ")[0]
    for a, b in zip(fast.special, ref.special):
        assert abs(a.value - b.value) <= 1e-7 * max(1.0, abs(b.value)) + 1e-9
        assert abs(a.period / b.period - 1) <= 1e-7
        assert np.allclose(a.a_min, b.a_min, rtol=1e-6) and np.allclose(a.a_max, b.a_max, rtol=1e-6)
        if a.kind == "hopf" and a.index > 0:
            # the end: a Hopf point refined on its own (compared above); the multipliers it
            # carries are those of the last orbit, wherever each continuation stopped
            assert a.multipliers[0] == pytest.approx(1.0, abs=1e-8)
            continue
        assert np.max(np.abs(a.multipliers - b.multipliers)) <= 1e-6
    # the same range of the parameter and of the period is covered (to a continuation step)
    step = max(np.max(np.abs(np.diff(fast.values))), np.max(np.abs(np.diff(ref.values))))
    dT = max(np.max(np.abs(np.diff(fast.period))), np.max(np.abs(np.diff(ref.period))))
    for get in (np.min, np.max):
        assert abs(get(fast.values) - get(ref.values)) <= step
        assert abs(get(fast.period) - get(ref.period)) <= dT


def test_branch_points_are_reference_solutions(fig5_both):
    """Every fifth orbit of the compiled branch, re-solved by the reference Newton at its q
    from the orbit itself: it does not move, and its period, multipliers and envelope are the
    reference's."""
    field, _, fast, _ = fig5_both
    for i in range(0, len(fast), 5):
        o = fast.orbits[i]
        r = col.solve(field.f, field.J, o.Y, o.period, o.q, o.mesh, fast.phase_index)
        assert r.converged
        assert abs(r.period / o.period - 1) <= 1e-8
        assert np.max(np.abs(r.Y - o.Y)) <= 1e-8 * max(1.0, np.max(np.abs(o.Y)))
        assert np.max(np.abs(r.multipliers - fast.multipliers[i])) <= 1e-7
        lo, hi = cb.envelope(field, r)
        assert np.allclose(lo, fast.a_min[i], rtol=1e-7) and np.allclose(hi, fast.a_max[i], rtol=1e-7)


def test_envelope_extrema_equal_pair_extrema(fig5_both):
    field, _, fast, _ = fig5_both
    for o in fast.orbits[::7]:
        lo, hi = col.envelope_extrema(o, field.amplitude_pairs)
        for k, (i, j) in enumerate(field.amplitude_pairs):
            ref = col.pair_extrema(o, i, j)
            assert abs(lo[k] - ref[0]) <= 1e-12 * ref[1] and abs(hi[k] - ref[1]) <= 1e-12 * ref[1]


def test_a_kernel_that_disagrees_is_not_used(fig5_both, monkeypatch):
    """A field whose compiled kernel is not its numpy field (here: parameters 1 % off) falls
    back to the reference path instead of computing a wrong branch, and says so: one line to
    the command line's notifier (once per process), none without a notifier (``-q``)."""
    import dataclasses
    from pendres import jit
    field, o, _ = _system_and_orbit(fig5_both)
    wrong = dataclasses.replace(field, parameters=lambda qs: 1.01 * field.parameters(qs))
    said = []
    monkeypatch.setattr(jit, "_said", set())
    monkeypatch.setattr(jit, "_notify", None)
    assert cc.system(wrong, o.mesh, 0, 4, True, bounds=(-0.1, 0.04),
                     check=(o.Y, o.period, o.q)) is None
    jit.set_notifier(said.append)
    assert cc.system(field, o.mesh, 0, 4, True, bounds=(-0.1, 0.04),
                     check=(o.Y, o.period, o.q)) is not None
    assert said == []
    for _ in range(2):
        assert cc.system(wrong, o.mesh, 0, 4, True, bounds=(-0.1, 0.04),
                         check=(o.Y, o.period, o.q)) is None
    assert said == [cc.FALLBACK]


@pytest.fixture(scope="module")
def fig3_set_both():
    """The first cycle branch of the sweep in sigma1 of the Fig. 3 parameter set at
    sigma2 = -0.01 (Hopf point to Hopf point, with a fold between), compiled and reference."""
    import dataclasses
    from pendres import cycles, sweeps
    sc = load_scene(str(ROOT / "configs" / "fig4.yaml"))
    params = dataclasses.replace(sc.params, p2=sc.params.w - 0.01)
    values = np.linspace(sc.sweep.start, sc.sweep.stop, 201)
    sw = sweeps.sweep(params, sc.coefficients, "sigma1", values)
    field = of_scene(params, sc.coefficients, "sigma1")
    value, y = min(cycles._hopf_guesses(sw), key=lambda g: g[0])
    h = folds.refine_hopf(field.f, field.J, y, value)
    bounds = (float(values[0]), float(values[-1]))
    fast = cb.continue_from_hopf(field, h, bounds=bounds)
    ref = cb.continue_from_hopf(field, h, bounds=bounds, compiled=False)
    return fast, ref


def test_fig3_set_branch_equals_the_reference(fig3_set_both):
    """The compiled path's Newton (a Jacobian kept over the quadratically contracting steps),
    its special points and multipliers against the numpy/SuperLU reference with plain Newton
    (tolerances: module doc)."""
    fast, ref = fig3_set_both
    assert [s.kind for s in fast.special] == [s.kind for s in ref.special] == ["hopf", "fold", "hopf"]
    for a, b in zip(fast.special, ref.special):
        assert abs(a.value - b.value) <= 1e-7 * max(1.0, abs(b.value)) + 1e-9
        assert abs(a.period / b.period - 1) <= 1e-7
    fold_f, fold_r = fast.special[1], ref.special[1]
    # at a fold two multipliers meet at 1 (a square-root singularity in the located point):
    # compared to the square root of the location's tolerance; the others to 1e-6
    assert np.max(np.abs(fold_f.multipliers - fold_r.multipliers)) <= 1e-4
    assert np.max(np.abs(fold_f.multipliers[2:] - fold_r.multipliers[2:])) <= 1e-6
    # every compiled point lies on the reference's curve: period and multipliers interpolated
    # in the parameter between the reference's points (the two sides of the fold apart)
    for part in (slice(0, int(np.argmax(ref.values)) + 1), slice(int(np.argmax(ref.values)), None)):
        rv, rT = ref.values[part], ref.period[part]
        o = np.argsort(rv)
        inside = (fast.values > rv.min()) & (fast.values < rv.max())
        side = np.arange(len(fast)) <= int(np.argmax(fast.values)) if part.start == 0 else \
            np.arange(len(fast)) >= int(np.argmax(fast.values))
        sel = inside & side
        assert np.count_nonzero(sel) >= 3
        T = np.interp(fast.values[sel], rv[o], rT[o])
        # linear interpolation between reference points a step apart: error ~ step^2 T''
        assert np.max(np.abs(fast.period[sel] / T - 1)) <= 2e-3
