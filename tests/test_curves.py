"""Fold and Hopf curves in two parameters (pendres.curves).

References: closed forms of a Duffing-type slow flow (fold curve and cusp), of the
Bogdanov-Takens normal form (fold, Hopf and neutral-saddle curves), a centre-manifold
reduction done by hand (cusp coefficient), eigenvalues (bialternate product), the
4x4 Gammas of pendres.stability, and on the Fig. 6 scene the complete steady-state
solver's count map and pendres.sweep's refined folds.
"""

from __future__ import annotations

import numpy as np
import pytest

from pendres import curves as C


# --------------------------------------------------------------------------- model fields

def duffing(mu=0.1, k=1.0):
    """Slow flow of a forced Duffing oscillator, z' = (-mu + i (sigma - k|z|^2)) z + i F,
    parameters q = (sigma, F). Steady states: rho (mu^2 + (sigma - k rho)^2) = F^2, rho = |z|^2."""

    def f(y, q):
        y, q = np.asarray(y, float), np.asarray(q, float)
        u, v, s, F = y[..., 0], y[..., 1], q[..., 0], q[..., 1]
        nu = s - k * (u * u + v * v)
        return np.stack(np.broadcast_arrays(-mu * u - nu * v, -mu * v + nu * u + F), -1)

    def jac(y, q):
        y, q = np.asarray(y, float), np.asarray(q, float)
        u, v, s = y[..., 0], y[..., 1], q[..., 0]
        nu = s - k * (u * u + v * v)
        J = np.zeros(np.broadcast(u, s).shape + (2, 2))
        J[..., 0, 0] = -mu + 2 * k * u * v
        J[..., 0, 1] = -nu + 2 * k * v * v
        J[..., 1, 0] = nu - 2 * k * u * u
        J[..., 1, 1] = -mu - 2 * k * u * v
        return J

    return C.VectorField(f, jac, 2, ("sigma", "F"))


def duffing_fold_seed(sigma, mu=0.1, k=1.0):
    """A point of the upper fold branch: d(F^2)/d rho = 0 solved for rho (closed form)."""
    rho = (2 * sigma + np.sqrt(sigma**2 - 3 * mu**2)) / (3 * k)
    nu = sigma - k * rho
    F = np.sqrt(rho * (mu**2 + nu**2))
    z = -1j * F / (-mu + 1j * nu)
    return C.Seed("fold", np.array([z.real, z.imag]), np.array([sigma, F]))


def test_duffing_fold_curve_and_cusp_match_the_closed_form():
    mu, k = 0.1, 1.0
    field = duffing(mu, k)
    box = C.Box(np.array([0.0, 0.005]), np.array([0.6, 0.1]))
    res = C.follow_curves(field, box, [duffing_fold_seed(0.4, mu, k), duffing_fold_seed(0.3, mu, k)])
    assert len(res.curves) == 1          # the second seed lies on the first curve
    curve = res.curves[0]
    assert curve.kind == "fold" and len(curve.q) > 20
    rho = np.sum(curve.y**2, axis=1)
    sigma, F = curve.q[:, 0], curve.q[:, 1]
    # the fold condition d(F^2)/d rho = 0 and the response curve, both closed forms
    assert np.max(np.abs(3 * k**2 * rho**2 - 4 * k * sigma * rho + sigma**2 + mu**2)) < 1e-8
    assert np.max(np.abs(F**2 - rho * (mu**2 + (sigma - k * rho)**2))) < 1e-8
    # both branches of the wedge, ending on the box's edges
    lower = (2 * sigma - np.sqrt(np.maximum(sigma**2 - 3 * mu**2, 0))) / (3 * k)
    assert np.any(np.abs(rho - lower) < 1e-6) and np.any(rho > 0.3)
    assert all("box" in s for s in curve.stop)
    cusps = [p for p in res.points if p.kind == "cusp"]
    assert len(cusps) == 1 and cusps[0].label == "CP" and cusps[0].converged
    sigma_c = np.sqrt(3) * mu                                 # sigma^2 = 3 mu^2
    F_c = np.sqrt(8 * np.sqrt(3) * mu**3 / (9 * k))           # F^2 = rho (mu^2 + sigma^2 / 9)
    assert np.max(np.abs(cusps[0].q - [sigma_c, F_c])) < 1e-6
    assert abs(np.sum(cusps[0].y**2) - 2 * sigma_c / (3 * k)) < 1e-6
    assert [p.kind for p in res.points] == ["cusp"]


def test_cusp_coefficient_matches_a_centre_manifold_reduction():
    # x' = q1 + q2 x + c x^3 + x w, w' = -w + x^2: on the centre manifold w = x^2 + ...,
    # so x' = q1 + q2 x + (c + 1) x^3: the cusp at q = 0 has coefficient c + 1.
    c = 0.7

    def f(y, q):
        y, q = np.asarray(y, float), np.asarray(q, float)
        x, w = y[..., 0], y[..., 1]
        return np.stack(np.broadcast_arrays(q[..., 0] + q[..., 1] * x + c * x**3 + x * w, -w + x * x), -1)

    def jac(y, q):
        y, q = np.asarray(y, float), np.asarray(q, float)
        x, w = y[..., 0], y[..., 1]
        J = np.zeros(np.broadcast(x, q[..., 0]).shape + (2, 2))
        J[..., 0, 0] = q[..., 1] + 3 * c * x**2 + w
        J[..., 0, 1] = x
        J[..., 1, 0] = 2 * x
        J[..., 1, 1] = -1.0
        return J

    assert C.cusp_coefficient(lambda y: f(y, np.zeros(2)), np.zeros(2), jac(np.zeros(2), np.zeros(2))) \
        == pytest.approx(c + 1, rel=1e-6)
    # and found by continuation: the fold curve q1 = -q2 x - (c + 1) x^3 ... through the cusp
    field = C.VectorField(f, jac, 2)
    x0 = 0.2                                    # a fold point: solve f = 0, det J = 0 by Newton
    seed_q2 = -(3 * c + 3) * x0**2              # leading order on the centre manifold
    seed = C.Seed("fold", np.array([x0, x0**2]), np.array([-seed_q2 * x0 - (c + 1) * x0**3, seed_q2]))
    box = C.Box(np.array([-0.5, -1.0]), np.array([0.5, 0.5]))
    ext = C._Extended(field, box, "fold", np.concatenate([seed.y, box.to_unit(seed.q)]))
    z, ok = C._newton(ext, np.concatenate([seed.y, box.to_unit(seed.q)]), 1, box.to_unit(seed.q)[1])
    assert ok
    y, q = ext.split(z)
    res = C.follow_curves(field, box, [C.Seed("fold", y, q)])
    cusps = [p for p in res.points if p.kind == "cusp"]
    assert len(cusps) == 1
    assert np.max(np.abs(cusps[0].q)) < 1e-6 and np.max(np.abs(cusps[0].y)) < 1e-6
    assert cusps[0].coefficient == pytest.approx(c + 1, rel=1e-5)


def bogdanov_takens():
    """x' = y, y' = b1 + b2 x + x^2 - x y (Kuznetsov's BT normal form, s = -1).

    Equilibria y = 0, x^2 + b2 x + b1 = 0: folds on b1 = b2^2 / 4; trace = -x vanishes
    at x = 0, i.e. b1 = 0, a Hopf point where det = -b2 > 0 (b2 < 0) and a neutral
    saddle for b2 > 0. The Bogdanov-Takens point is b = 0.
    """

    def f(y, q):
        y, q = np.asarray(y, float), np.asarray(q, float)
        x, v = y[..., 0], y[..., 1]
        return np.stack(np.broadcast_arrays(v, q[..., 0] + q[..., 1] * x + x * x - x * v), -1)

    def jac(y, q):
        y, q = np.asarray(y, float), np.asarray(q, float)
        x, v = y[..., 0], y[..., 1]
        J = np.zeros(np.broadcast(x, q[..., 0]).shape + (2, 2))
        J[..., 0, 1] = 1.0
        J[..., 1, 0] = q[..., 1] + 2 * x - v
        J[..., 1, 1] = -x
        return J

    return C.VectorField(f, jac, 2, ("b1", "b2"))


def test_bogdanov_takens_normal_form():
    field = bogdanov_takens()
    box = C.Box(np.array([-0.3, -0.6]), np.array([0.3, 0.6]))
    b2 = 0.5
    seeds = [C.Seed("fold", np.array([-b2 / 2, 0.0]), np.array([b2**2 / 4, b2])),
             C.Seed("hopf", np.array([0.0, 0.0]), np.array([0.0, -0.4]))]
    res = C.follow_curves(field, box, seeds, lyapunov=lambda f, y, J: 1.0)
    folds = [c for c in res.curves if c.kind == "fold"]
    hopfs = [c for c in res.curves if c.kind == "hopf"]
    assert len(folds) == 1 and len(hopfs) == 1
    fq = folds[0].q
    assert np.max(np.abs(fq[:, 0] - fq[:, 1]**2 / 4)) < 1e-9      # b1 = b2^2 / 4
    assert fq[:, 1].min() < -0.55 and fq[:, 1].max() > 0.55         # through b = 0, edge to edge
    hq = hopfs[0].q
    assert np.max(np.abs(hq[:, 0])) < 1e-9                           # b1 = 0 ...
    assert hq[:, 1].max() <= 1e-6 and hq[:, 1].min() < -0.55         # ... for b2 < 0 only
    bts = [p for p in res.points if p.kind == "bogdanov-takens"]
    assert len(bts) == 1 and bts[0].label == "BT"                    # found twice, reported once
    assert np.max(np.abs(bts[0].q)) < 1e-6 and np.max(np.abs(bts[0].y)) < 1e-6
    assert not [p for p in res.points if p.kind == "cusp"]


# --------------------------------------------------------------------------- linear algebra

def test_characteristic_polynomial_and_routh_hurwitz_quantity_for_n4():
    from pendres.stability import characteristic_coefficients
    rng = np.random.default_rng(5)
    J = rng.normal(size=(6, 4, 4))
    g = characteristic_coefficients(J)
    assert C.characteristic_polynomial(J) == pytest.approx(g, rel=1e-10, abs=1e-12)
    assert np.allclose(C.characteristic_polynomial(J[:1, :3, :3])[0], np.poly(J[0, :3, :3])[1:])
    g1, g2, g3, g4 = g.T
    # section 6: the Hopf quantity of the quartic is the bialternate determinant
    assert C.hopf_function(J) == pytest.approx(g1 * g2 * g3 - g3**2 - g1**2 * g4, rel=1e-9)


# --------------------------------------------------------------------------- the Fig. 6 scene

@pytest.fixture(scope="module")
def fig6():
    from pendres.config import load_scene
    from conftest import ROOT
    scene = load_scene(ROOT / "configs" / "fig6.yaml")
    box = ((-0.1, 0.0), (0.0005, 0.03))
    curves = C.find_curves(scene.params, scene.coefficients, "sigma2", box[0], "c2", box[1])
    return scene, box, curves


def _count_changes_explained(curves, m):
    """Every pair of neighbouring grid points whose counts differ has a fold curve within
    one cell of the segment joining them (distance measured in cells)."""
    dx = np.diff(m.x_values).mean()
    dy = np.diff(m.y_values).mean()
    polys = [np.column_stack([(c.q[:, 0] - m.x_values[0]) / dx, (c.q[:, 1] - m.y_values[0]) / dy])
             for c in curves.curves if c.kind == "fold"]
    pts = np.concatenate(polys)
    # densify: chords at most a tenth of a cell
    dense = []
    for p in polys:
        for a, b in zip(p[:-1], p[1:]):
            k = int(np.ceil(np.linalg.norm(b - a) * 10)) + 1
            dense.append(a + np.linspace(0, 1, k)[:, None] * (b - a))
    pts = np.concatenate(dense)
    mids = []
    ii, jj = np.nonzero(m.count[:, 1:] != m.count[:, :-1])
    mids += [(j + 0.5, i) for i, j in zip(ii, jj)]
    ii, jj = np.nonzero(m.count[1:, :] != m.count[:-1, :])
    mids += [(j, i + 0.5) for i, j in zip(ii, jj)]
    mids = np.array(mids, float)
    from scipy.spatial import cKDTree
    dist, _ = cKDTree(pts).query(mids)
    return len(mids), float(dist.max())


@pytest.mark.slow
@pytest.mark.parametrize("nx, ny", [(201, 119), (200, 118)])
def test_fig6_every_count_change_lies_on_a_fold_curve(fig6, nx, ny):
    from pendres.sweeps import count_map
    scene, box, curves = fig6
    m = count_map(scene.params, scene.coefficients, "sigma2", np.linspace(*box[0], nx),
                  "c2", np.linspace(*box[1], ny))
    n, worst = _count_changes_explained(curves, m)
    assert n > 100                          # the wedge of 3 states is crossed many times
    assert worst <= 1.0                     # within one cell of a continued fold curve
    # the curves do not depend on the grid: asked again, the same arrays
    again = C.find_curves(scene.params, scene.coefficients, "sigma2", box[0], "c2", box[1])
    assert len(again.curves) == len(curves.curves)
    for a, b in zip(again.curves, curves.curves):
        assert np.array_equal(a.q, b.q) and np.array_equal(a.y, b.y)


def test_fig6_curves_and_cusp(fig6):
    scene, box, curves = fig6
    folds = [c for c in curves.curves if c.kind == "fold"]
    assert len(folds) == 1 and not [c for c in curves.curves if c.kind == "hopf"]
    cusps = [p for p in curves.points if p.kind == "cusp"]
    assert len(cusps) == 1 and cusps[0].converged
    # the tip of the wedge of three states: above it the count map has one state only
    from pendres.models.primary.steady import solve
    from pendres.sweeps import flow_along
    sx, sy = cusps[0].q
    above = solve(flow_along(scene.params, scene.coefficients, {"sigma2": np.linspace(-0.1, 0, 401), "c2": sy + 1e-5}))
    below = solve(flow_along(scene.params, scene.coefficients, {"sigma2": np.linspace(-0.1, 0, 401), "c2": sy - 1e-4}))
    assert np.all(np.asarray(above.count) == 1)
    # just below it the wedge is narrow: between the fold curve's two crossings, 3 states
    field = C.model_field(scene.params, scene.coefficients, "sigma2", "c2")
    hits = sorted(h[1][0] for h in C.crossings(field, curves.box, folds[0], 1, sy - 1e-4))
    assert len(hits) == 2 and abs(hits[1] - hits[0]) < 1e-3
    mid = solve(flow_along(scene.params, scene.coefficients, {"sigma2": 0.5 * (hits[0] + hits[1]),
                                                              "c2": sy - 1e-4}))
    assert int(mid.count) == 3


def test_fig6_sweep_folds_lie_on_the_curve(fig6):
    from pendres.sweeps import sweep
    scene, box, curves = fig6
    field = C.model_field(scene.params, scene.coefficients, "sigma2", "c2")
    checked = 0
    for c2 in (0.0031, 0.0123, 0.0201):      # not on a seeding line
        s = sweep(scene.params.replace(c2=c2), scene.coefficients, "sigma2", np.linspace(-0.1, 0, 401))
        for fold in s.folds:
            assert fold.converged
            from pendres.models.primary.flow import to_cartesian
            u = to_cartesian(np.array([fold.a1, fold.theta1, fold.a2, fold.theta2]))
            hits = [h for c in curves.curves if c.kind == "fold"
                    for h in C.crossings(field, curves.box, c, 1, c2)]
            best = min(hits, key=lambda h: abs(h[1][0] - fold.value))
            assert best[2]
            assert abs(best[1][0] - fold.value) < 1e-8
            assert np.max(np.abs(best[0] - u)) < 1e-8
            checked += 1
    assert checked >= 4


@pytest.mark.slow
def test_fig6_paper_coefficients_all_boundaries_and_their_points():
    """The printed coefficients give up to 7 states: three fold curves with three cusps,
    Hopf curves between Bogdanov-Takens points, a zero-Hopf point. Each special point is
    checked on the eigenvalues of the slow flow's Jacobian at it; the count map is checked
    against the fold curves as above."""
    from pendres.config import load_scene
    from pendres.models.primary.flow import jacobian_cartesian
    from pendres.sweeps import count_map, flow_along
    from conftest import ROOT
    scene = load_scene(ROOT / "configs" / "fig6.yaml")
    box = ((-0.1, 0.0), (0.0005, 0.03))
    curves = C.find_curves(scene.params, "paper", "sigma2", box[0], "c2", box[1])
    kinds = sorted(p.kind for p in curves.points)
    assert kinds.count("cusp") == 3 and kinds.count("bogdanov-takens") >= 2
    for p in curves.points:                       # each point lies on the curve it names
        on = curves.curves[p.curve]
        assert np.min(np.linalg.norm(curves.box.to_unit(on.q) - curves.box.to_unit(p.q), axis=1)) < 0.05
    # one point per place: a BT point fires the fold's zero-Hopf and cusp tests too
    z = np.array([np.concatenate([p.y, curves.box.to_unit(p.q)]) for p in curves.points])
    gaps = np.linalg.norm(z[:, None] - z[None], axis=-1) + np.eye(len(z))
    assert gaps.min() > C.SAME
    for p in curves.points:
        J = jacobian_cartesian(p.y, flow_along(scene.params, "paper", {"sigma2": p.q[0], "c2": p.q[1]}))
        lam = np.linalg.eigvals(J)
        lam = lam[np.argsort(np.abs(lam))]
        # tolerances from the conditioning: the point is located to C.TOL = 1e-11 (scaled), so a
        # simple zero is ~1e-11 |J| (1e-6 |J| leaves 1e5), a double zero (a Jordan block) splits
        # into +-sqrt(1e-11) |J| ~ 3e-6 |J| (1e-4 |J| leaves 30), real or imaginary by the CPU
        norm = np.linalg.norm(J, 2)
        simple, double = 1e-6 * norm, 1e-4 * norm
        if p.kind == "bogdanov-takens":           # a double zero eigenvalue, the others not zero
            assert np.abs(lam[1]) < double < np.abs(lam[2])
        elif p.kind == "zero-hopf":               # a simple zero and +-i omega, omega not small
            pair = lam[1:][np.argsort(np.abs(lam[1:].real))][:2]
            assert np.abs(lam[0]) < simple and np.all(np.abs(pair.real) < simple)
            assert np.all(np.abs(pair.imag) > 1e-2 * norm)
        else:                                     # cusp: a simple zero
            assert np.abs(lam[0]) < simple and np.abs(lam[1]) > double
    m = count_map(scene.params, "paper", "sigma2", np.linspace(*box[0], 121), "c2", np.linspace(*box[1], 71))
    assert set(np.unique(m.count)) == {1, 3, 5, 7}
    n, worst = _count_changes_explained(curves, m)
    assert n > 100 and worst <= 1.0
    # the Hopf curves carry a pair +-i omega (the neutral-saddle parts are cut off)
    hopf = [c for c in curves.curves if c.kind == "hopf"]
    assert hopf
    for c in hopf:
        J = jacobian_cartesian(c.y, flow_along(scene.params, "paper", {"sigma2": c.q[:, 0], "c2": c.q[:, 1]}))
        lam = np.linalg.eigvals(J)
        crit = np.take_along_axis(lam, np.argsort(np.abs(lam.real), axis=1), axis=1)[:, 0]
        assert np.all(np.abs(crit.real) < 1e-6 * np.abs(J).max()) and np.all(np.abs(crit.imag) > 0)


def test_generalised_hopf_point_of_the_bautin_normal_form():
    # z' = (b1 + i) z + b2 z |z|^2 - z |z|^4: Hopf at b1 = 0 with l1 = 2 b2 (normal_form's
    # convention for z' = i z + c z |z|^2 in (Re z, Im z)): a generalised Hopf point at b = 0.
    def f(y, q):
        y, q = np.asarray(y, float), np.asarray(q, float)
        x, v = y[..., 0], y[..., 1]
        r2 = x * x + v * v
        g = q[..., 0] + q[..., 1] * r2 - r2 * r2
        return np.stack(np.broadcast_arrays(g * x - v, x + g * v), -1)

    def jac(y, q):
        y, q = np.asarray(y, float), np.asarray(q, float)
        x, v = y[..., 0], y[..., 1]
        r2 = x * x + v * v
        g = q[..., 0] + q[..., 1] * r2 - r2 * r2
        dg = 2 * q[..., 1] - 4 * r2                   # dg/d(r2) times 2
        J = np.zeros(np.broadcast(x, q[..., 0]).shape + (2, 2))
        J[..., 0, 0] = g + dg * x * x
        J[..., 0, 1] = dg * x * v - 1
        J[..., 1, 0] = 1 + dg * x * v
        J[..., 1, 1] = g + dg * v * v
        return J

    field = C.VectorField(f, jac, 2, ("b1", "b2"))
    from pendres.normal_form import first_lyapunov
    assert first_lyapunov(field.at(np.array([0.0, 0.3])), np.zeros(2), jac(np.zeros(2), np.array([0.0, 0.3]))) \
        == pytest.approx(0.6, rel=1e-6)
    box = C.Box(np.array([-0.5, -1.0]), np.array([0.5, 1.0]))
    res = C.follow_curves(field, box, [C.Seed("hopf", np.zeros(2), np.array([0.0, -0.5]))])
    assert len(res.curves) == 1 and res.curves[0].kind == "hopf"
    assert np.max(np.abs(res.curves[0].q[:, 0])) < 1e-10
    assert res.curves[0].q[:, 1].min() == pytest.approx(-1) and res.curves[0].q[:, 1].max() == pytest.approx(1)
    gh = [p for p in res.points if p.kind == "generalised-hopf"]
    assert [p.kind for p in res.points] == ["generalised-hopf"] and gh[0].label == "GH"
    assert np.max(np.abs(gh[0].q)) < 1e-6 and abs(gh[0].coefficient) < 1e-5


@pytest.mark.parametrize("split", [1e-19, -1e-19])
def test_a_split_double_zero_is_a_bogdanov_takens_point_never_a_zero_hopf_point(split):
    """The defect seen on an AVX2-only CPU, built on purpose: at a Bogdanov-Takens point the
    Jordan block of the double zero splits, by rounding, into +-sqrt(split) -- real on one
    CPU, imaginary on another. Either way the point is BT; ZH needs a simple zero and a pair
    +-i omega with omega bounded away from 0 (here 4.7e-3: found; 1e-9: a split block, not)."""
    Q = np.linalg.qr(np.random.default_rng(1).normal(size=(4, 4)))[0]   # non-diagonal J

    def classify(block, name, curve_kind):
        J = Q @ block @ Q.T
        field = C.VectorField(lambda y, q: y @ J.T, lambda y, q: np.broadcast_to(J, np.shape(y)[:-1] + (4, 4)), 4)
        box = C.Box(np.zeros(2), np.ones(2))
        z = np.concatenate([np.zeros(4), [0.5, 0.5]])
        return C._classify(C._Extended(field, box, curve_kind, z), curve_kind, name, z, True, 0, None)

    bt = np.diag([0.0, 0.0, -0.0031, -0.017])
    bt[0, 1], bt[1, 0] = 0.02, split / 0.02
    for curve_kind in ("fold", "hopf"):
        assert classify(bt, "zero-hopf", curve_kind) is None
        assert classify(bt, "bogdanov-takens", curve_kind).kind == "bogdanov-takens"
    for omega, found in ((4.7e-3, True), (1e-9, False)):
        zh = np.diag([0.0, 0.0, 0.0, -0.016])
        zh[1, 2], zh[2, 1] = omega, -omega
        p = classify(zh, "zero-hopf", "fold")
        assert (p is not None) == found
        if found:
            assert p.coefficient == pytest.approx(omega**2, rel=1e-9)
            assert classify(zh, "bogdanov-takens", "fold") is None


def test_undamped_flow_has_no_codim2_points_on_its_folds_and_no_warnings():
    """With c1 = c2 = 0 the slow flow conserves phase volume (trace J = 0): the zero of a
    fold is always double and c_3 vanishes identically, so its rounding changes sign at
    random -- 9 'BT points', 3 ZH, 4 GH and 3 HH, and a divide-by-zero warning before. The test
    functions have no sign below their rounding level (C.SIGN_TOL), and nothing divides by
    trace J = 0."""
    import warnings
    from pendres.config import load_scene
    from conftest import ROOT
    scene = load_scene(ROOT / "configs" / "fig6.yaml", ["params.c1=0", "params.c2=0"])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        curves = C.find_curves(scene.params, scene.coefficients, "sigma2", (-0.1, 0.0), "f2", (0.001, 0.01))
    assert [c.kind for c in curves.curves].count("fold") == 1
    # l1 of its Hopf points is 1e-18 of the size of its terms: zero, not a sign change (GH)
    assert curves.points == ()
