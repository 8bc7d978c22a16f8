"""Steady states of the slow flow: residuals, completeness against independent
brute-force searches, degenerate cases, vectorisation, and the full ODE."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, fsolve

from pendres.models.primary import coefficients
from pendres.models.primary import flow as slowflow
from pendres.models import steady_scene
from pendres.models.primary import steady
from pendres.config import load_scene

from conftest import ROOT

SETS = sorted(coefficients.SETS)
FIG3 = ROOT / "configs" / "fig3.yaml"


def make_flow(c1=0.002, c2=0.003, sigma1=-0.005, sigma2=-0.03, F1=0.001, F2=0.002,
              alpha=0.01, beta=0.05, gamma=0.013) -> slowflow.SlowFlow:
    return slowflow.SlowFlow(c1=c1, c2=c2, sigma1=sigma1, sigma2=sigma2, F1=F1, F2=F2,
                             alpha=alpha, beta=beta, gamma=gamma)


def fig3_flow(name):
    scene = load_scene(FIG3, [f"coefficients={name}"])
    return slowflow.SlowFlow.from_params(scene.params, name)


# ------------------------------------------------------------------ independent references

def g_of_Y(flow, Y):
    """The eliminated equation g(Y) = Y (nu2^2 + c2^2/4) - F2^2 with X(Y) from (48), and the
    size of its terms (for a relative zero test). Written from (48)-(49) directly."""
    X = flow.F1**2 / ((flow.sigma1 + flow.alpha * Y) ** 2 + flow.c1**2 / 4)
    nu2 = flow.sigma2 + flow.beta * X + flow.gamma * Y
    q = Y * (nu2**2 + flow.c2**2 / 4)
    return q - flow.F2**2, q + flow.F2**2


def brute_force_Y(flow, n=400_001):
    """Roots Y = a2^2 of g found by a dense scan: sign changes (refined by brentq) and
    local minima of |g| that reach zero to 1e-9 relative (tangencies, i.e. double roots).

    Every state has Y <= F2^2 / h2^2 (from (49), since nu2^2 >= 0), so the scan covers
    [0, that bound] with a uniform and a geometric grid.
    """
    ymax = min(flow.F2**2 / (flow.c2 / 2) ** 2 * 1.0001, steady.Y_CEILING)
    Y = np.unique(np.concatenate([np.linspace(0, ymax, n), np.geomspace(ymax * 1e-12, ymax, n)]))
    g, size = g_of_Y(flow, Y)
    roots = []
    s = np.sign(g)
    for i in np.nonzero(s[:-1] * s[1:] < 0)[0]:
        roots.append(brentq(lambda y: g_of_Y(flow, y)[0], Y[i], Y[i + 1], xtol=1e-15, rtol=1e-13))
    rel = np.abs(g) / size
    lm = np.nonzero((rel[1:-1] <= rel[:-2]) & (rel[1:-1] <= rel[2:]) & (rel[1:-1] < 1e-9))[0] + 1
    tangent = [Y[i] for i in lm if not any(abs(Y[i] - r) <= 1e-4 * max(r, 1e-12) for r in roots)]
    return np.array(roots), np.array(tangent)


def fsolve_states(flow, n_start=6):
    """Converged solutions of the four Cartesian equations from a grid of starting points."""
    ymax = math.sqrt(flow.F2**2 / (flow.c2 / 2) ** 2)
    xmax = math.sqrt(flow.F1**2 / (flow.c1 / 2) ** 2)
    found = []
    for a1 in np.linspace(0.05, 1.0, n_start) * xmax:
        for a2 in np.linspace(0.05, 1.0, n_start) * ymax:
            for t1 in (0.5, 2.5):
                for t2 in (0.5, 2.5):
                    y0 = slowflow.to_cartesian(np.array([a1, t1, a2, t2]))
                    y, info, ier, _ = fsolve(lambda y: slowflow.rhs_cartesian(y, flow), y0,
                                             fprime=lambda y: slowflow.jacobian_cartesian(y, flow),
                                             full_output=True, xtol=1e-13)
                    if ier == 1 and steady.residual(y, flow) < 1e-9:
                        found.append(slowflow.to_polar(y))
    return found


def assert_complete(flow, states):
    """Every root found by the brute-force scan is among the solver's states."""
    a2 = states.a2[: int(states.count)]
    roots, tangent = brute_force_Y(flow)
    for r in roots:
        err = np.min(np.abs(a2**2 - r)) if a2.size else np.inf
        assert err <= 1e-7 * max(r, 1e-300) + 1e-14, f"missed the root Y = {r!r}; found {a2**2}"
    for r in tangent:   # a near-double root: located only to ~sqrt of the 1e-9 zero test
        err = np.min(np.abs(a2**2 - r)) if a2.size else np.inf
        assert err <= 1e-3 * r, f"missed the near-double root Y ~ {r!r}; found {a2**2}"
    assert int(states.count) <= steady.MAX_STATES
    # the scan finds each simple root once; the solver may only add double roots
    assert int(states.count) >= len(roots)


# ------------------------------------------------------------------ random parameter sets

def log_uniform(lo, hi):
    return st.floats(math.log(lo), math.log(hi)).map(math.exp)


def signed(lo, hi):
    return st.tuples(st.sampled_from([-1.0, 1.0]), log_uniform(lo, hi)).map(lambda t: t[0] * t[1])


#: Realistic magnitudes (those of the paper's figures: damping 1e-4..5e-3, forcing
#: 2e-4..5e-3, detunings of a few 1e-2) and cubic coefficients of either sign; about 15 %
#: of these draws have 5 or 7 states.
realistic = st.fixed_dictionaries({
    "c1": log_uniform(1e-4, 5e-3), "c2": log_uniform(1e-4, 5e-3),
    "sigma1": st.floats(-0.04, 0.04), "sigma2": st.floats(-0.06, 0.06),
    "F1": log_uniform(2e-4, 5e-3), "F2": log_uniform(2e-4, 5e-3),
    "alpha": signed(3e-3, 0.3), "beta": signed(3e-3, 0.3), "gamma": signed(3e-3, 0.3),
})


def random_flows(n, seed):
    """The same distribution drawn with numpy, as one vectorised flow of shape (n,)."""
    rng = np.random.default_rng(seed)
    lu = lambda lo, hi: np.exp(rng.uniform(math.log(lo), math.log(hi), n))
    sg = lambda: rng.choice([-1.0, 1.0], n)
    return slowflow.SlowFlow(c1=lu(1e-4, 5e-3), c2=lu(1e-4, 5e-3), sigma1=rng.uniform(-0.04, 0.04, n),
                             sigma2=rng.uniform(-0.06, 0.06, n), F1=lu(2e-4, 5e-3), F2=lu(2e-4, 5e-3),
                             alpha=sg() * lu(3e-3, 0.3), beta=sg() * lu(3e-3, 0.3),
                             gamma=sg() * lu(3e-3, 0.3))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(realistic)
def test_random_parameters_complete_and_accurate(p):
    """Residuals below RESIDUAL_TOL, brute-force scan finds nothing more, at most 7 states."""
    flow = make_flow(**p)
    s = steady.solve(flow)
    n = int(s.count)
    assert np.all(s.residual[:n] <= steady.RESIDUAL_TOL)
    assert np.all(np.isnan(s.a2[n:]))
    assert np.all(np.diff(s.a2[:n]) > 0)
    # each state satisfies (48) and (49) themselves (relative to their terms)
    X, Y = s.a1[:n] ** 2, s.a2[:n] ** 2
    nu1, nu2 = slowflow.detunings(flow, X, Y)
    e48 = X * (nu1**2 + flow.c1**2 / 4) - flow.F1**2
    e49 = Y * (nu2**2 + flow.c2**2 / 4) - flow.F2**2
    assert np.all(np.abs(e48) <= 1e-9 * flow.F1**2) and np.all(np.abs(e49) <= 1e-9 * flow.F2**2)
    assert_complete(flow, s)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(realistic)
def test_many_start_fsolve_finds_nothing_new(p):
    """fsolve on the four Cartesian equations from 144 starts converges only to listed states."""
    flow = make_flow(**p)
    s = steady.solve(flow)
    n = int(s.count)
    for a1, th1, a2, th2 in fsolve_states(flow):
        d = np.hypot(s.a1[:n] - a1, s.a2[:n] - a2)
        assert n and d.min() <= 1e-6 * max(a1, a2), f"fsolve found a1={a1}, a2={a2} not in {s.a1[:n]}, {s.a2[:n]}"
        k = int(np.argmin(d))
        assert abs(np.angle(np.exp(1j * (s.theta2[k] - th2)))) < 1e-5


def test_many_root_points_complete():
    """Of 3000 random points, every one with 5 or more states (a few hundred) is checked by
    the brute-force scan; the residual bound holds on all of them."""
    flow = random_flows(3000, seed=7)
    s = steady.solve(flow)
    assert np.nanmax(s.residual) <= steady.RESIDUAL_TOL
    many = np.nonzero(s.count >= 5)[0]
    assert len(many) > 100 and np.any(s.count == 7)
    for i in many[:120]:
        assert_complete(flow.take(i), s.take(i))


#: Parameter points where weak damping of mode 1 crowds 4 roots into a relative width of
#: ~1e-3 around nu1 = 0 (found by a 60 000-point stress run of the brute-force comparison);
#: there the expanded polynomial's companion roots are off by ~1e-4 relative, or come out as a
#: complex pair; the refinement (Aberth steps on the factored p, split seeds for near-real
#: pairs, Newton) must separate them. Each of the first two failed before that refinement,
#: the third fails without the Aberth steps.
CLUSTERED = [
    dict(c1=0.0002375108520226813, c2=0.0013267380678516402, sigma1=-0.037542378757241715,
         sigma2=0.055258720990496724, F1=0.00021293850634535882, F2=0.0004784558471424542,
         alpha=0.1245543017230484, beta=-0.010689300889576078, gamma=-0.0842203410684124),
    dict(c1=0.0003659278092742371, c2=0.0029518230577875813, sigma1=-0.03360927246375873,
         sigma2=0.05008624211893331, F1=0.0005543263060675115, F2=0.0032404514944243397,
         alpha=0.007183597111757716, beta=-0.10539381120254022, gamma=0.16990201829613935),
    dict(c1=4.032183208273451e-05, c2=0.00012880239540290063, sigma1=-0.05644141603054729,
         sigma2=-0.0030615002109077166, F1=1.0995571603602742e-05, F2=8.13160697838247e-05,
         alpha=0.08858403205442406, beta=0.003194500324858335, gamma=0.00445866984104468),
]


@pytest.mark.parametrize("p", CLUSTERED)
def test_clustered_roots_near_a_weakly_damped_resonance(p):
    flow = make_flow(**p)
    s = steady.solve(flow)
    roots, _ = brute_force_Y(flow)
    assert len(roots) >= 5
    assert int(s.count) == len(roots)
    assert_complete(flow, s)


def mp_roots(flow, digits=60):
    """Real non-negative roots of p(Y) (module docstring of steady) by mpmath.polyroots at
    ``digits`` significant digits, the coefficients multiplied out in that precision from the
    float parameters: an independent reference that resolves roots 1e-10 apart."""
    mp = pytest.importorskip("mpmath")
    ctx = mp.mp.clone()
    ctx.dps = digits
    c1, c2, s1, s2, F1, F2, al, be, ga = (ctx.mpf(float(getattr(flow, k))) for k in
                                          "c1 c2 sigma1 sigma2 F1 F2 alpha beta gamma".split())
    h1, h2 = c1 / 2, c2 / 2

    def mul(a, b):   # highest degree first
        out = [ctx.mpf(0)] * (len(a) + len(b) - 1)
        for i, x in enumerate(a):
            for j, y in enumerate(b):
                out[i + j] += x * y
        return out

    def add(a, b):
        n = max(len(a), len(b))
        a, b = [0] * (n - len(a)) + a, [0] * (n - len(b)) + b
        return [x + y for x, y in zip(a, b)]

    D = [al**2, 2 * al * s1, s1**2 + h1**2]
    E = add(mul([ga, s2], D), [be * F1**2])
    DD = mul(D, D)
    p = add(add(mul(E, E), [h2**2 * x for x in DD]) + [ctx.mpf(0)], [-F2**2 * x for x in DD])
    roots = ctx.polyroots(p, maxsteps=400, extraprec=400)
    tiny = ctx.mpf(10) ** (-digits // 2)
    return sorted(float(r.real) for r in roots if abs(r.imag) <= tiny * max(1, abs(r)) and r.real >= 0)


#: Points with pairs of real roots only 1e-7 .. 2e-5 apart (relative), too close for any
#: scan; found by comparing 3000 points of a wide distribution with mp_roots.
HARD = [
    dict(c1=2.096964455870072e-05, c2=2.5617872397902557e-05, sigma1=0.08669300933756816,
         sigma2=0.08542069806650918, F1=0.00285546230971597, F2=0.002985359580124348,
         alpha=-0.0020265829082623857, beta=0.00481013416117602, gamma=-0.11426285405684138),
    dict(c1=8.277173029782106e-05, c2=0.0023735922585549044, sigma1=-0.007415395055000634,
         sigma2=-0.09825646729058451, F1=1.994387964449346e-05, F2=0.00021237170387611916,
         alpha=0.23631909280905405, beta=0.7352829642453168, gamma=-0.00975268207540219),
]


def assert_matches_mp(flow, states):
    Y = states.a2[: int(states.count)] ** 2
    ref = [r for r in mp_roots(flow) if r <= steady.Y_CEILING]
    merged = []
    for r in ref:   # the contract: roots closer than DEDUPE_RTOL are one state
        if not merged or r - merged[-1] > steady.DEDUPE_RTOL * r:
            merged.append(r)
    assert len(Y) == len(merged), (Y, merged)
    np.testing.assert_allclose(Y, merged, rtol=1e-8)


@pytest.mark.parametrize("p", HARD + CLUSTERED)
def test_hard_points_match_high_precision_roots(p):
    flow = make_flow(**p)
    assert_matches_mp(flow, steady.solve(flow))


def test_random_points_match_high_precision_roots():
    """40 random points with 5 or 7 states, damping down to 1e-5: every root, no extra."""
    rng = np.random.default_rng(21)
    n = 2000
    lu = lambda lo, hi: np.exp(rng.uniform(math.log(lo), math.log(hi), n))
    sg = lambda: rng.choice([-1.0, 1.0], n)
    flow = slowflow.SlowFlow(c1=lu(1e-5, 1e-2), c2=lu(1e-5, 1e-2), sigma1=rng.uniform(-0.1, 0.1, n),
                             sigma2=rng.uniform(-0.1, 0.1, n), F1=lu(1e-5, 1e-2), F2=lu(1e-5, 1e-2),
                             alpha=sg() * lu(1e-3, 1), beta=sg() * lu(1e-3, 1), gamma=sg() * lu(1e-3, 1))
    s = steady.solve(flow)
    for i in np.nonzero(s.count >= 5)[0][:40]:
        assert_matches_mp(flow.take(i), s.take(i))


@pytest.mark.parametrize("name", SETS)
def test_fig3_scene_complete(name):
    flow = fig3_flow(name)
    s = steady.solve(flow)
    assert 1 <= int(s.count) <= 7
    assert np.all(s.residual[: int(s.count)] <= steady.RESIDUAL_TOL)
    assert_complete(flow, s)


def test_seven_states_exist_and_are_all_found():
    """Near Fig. 3 (paper coefficients) a region with the maximal 7 states exists (sec. 5)."""
    flow = fig3_flow("paper")
    flow = dataclasses.replace(flow, sigma1=-0.005, sigma2=-0.027)
    s = steady.solve(flow)
    roots, tangent = brute_force_Y(flow)
    assert len(roots) == 7 and len(tangent) == 0
    assert int(s.count) == 7
    assert_complete(flow, s)


# ------------------------------------------------------------------ degenerate cases

def test_rx_zero_gives_a1_zero_and_the_cubic_roots():
    """F1 = 0: a1 = 0 and a2^2 the positive roots of Y((sigma2 + gamma Y)^2 + h2^2) = F2^2
    (reference: numpy.roots of that cubic)."""
    flow = make_flow(F1=0.0, sigma2=-0.05, c2=0.001, gamma=0.1)
    s = steady.solve(flow)
    n = int(s.count)
    h2 = flow.c2 / 2
    ref = np.roots([flow.gamma**2, 2 * flow.sigma2 * flow.gamma, flow.sigma2**2 + h2**2, -flow.F2**2])
    ref = np.sort(ref[(abs(ref.imag) < 1e-12) & (ref.real > 0)].real)
    assert n == len(ref) == 3
    np.testing.assert_allclose(s.a2[:n] ** 2, ref, rtol=1e-10)
    assert np.all(s.a1[:n] == 0)
    assert np.all(s.residual[:n] <= steady.RESIDUAL_TOL)


def test_f2_zero_gives_the_semi_trivial_state():
    flow = make_flow(F2=0.0)
    s = steady.solve(flow)
    assert int(s.count) == 1 and s.a2[0] == 0
    np.testing.assert_allclose(s.a1[0], flow.F1 / math.hypot(flow.sigma1, flow.c1 / 2), rtol=1e-13)


def test_no_forcing_gives_the_trivial_state():
    s = steady.solve(make_flow(F1=0.0, F2=0.0))
    assert int(s.count) == 1 and s.a1[0] == 0 and s.a2[0] == 0
    assert s.stable[0] and not s.continuum


def test_zero_damping_states_are_found_and_never_asymptotically_stable():
    """c1 = c2 = 0: the trace of J is 0, so no state is asymptotically stable."""
    flow = make_flow(c1=0.0, c2=0.0)
    s = steady.solve(flow)
    n = int(s.count)
    assert n >= 1 and np.all(s.residual[:n] <= steady.RESIDUAL_TOL)
    assert not np.any(s.stable[:n])
    # zero damping: the scan bound F2/h2 is infinite, so compare with g on a wide grid
    Y = np.linspace(1e-8, 4.0, 2_000_001)
    g, _ = g_of_Y(flow, Y)
    changes = np.count_nonzero(np.sign(g[:-1]) != np.sign(g[1:]))
    assert changes == np.count_nonzero(s.a2[:n] ** 2 < 4.0)


@pytest.mark.parametrize("which", ["alpha", "gamma", "both"])
def test_degree_drop(which):
    """alpha = 0 or gamma = 0 makes the leading coefficient vanish; roots still complete."""
    kw = {"alpha": 0.0} if which == "alpha" else {"gamma": 0.0} if which == "gamma" else {"alpha": 0.0, "gamma": 0.0}
    flow = make_flow(**kw)
    assert steady.polynomial(flow)[-1] == 0
    s = steady.solve(flow)
    assert np.all(s.residual[: int(s.count)] <= steady.RESIDUAL_TOL)
    assert_complete(flow, s)


def test_continuum_is_reported():
    """F1 = 0 and c1 = 0 with nu1 = 0 reachable: a circle of states with a1 free."""
    flow = make_flow(F1=0.0, c1=0.0, sigma1=-0.001, alpha=0.1)   # nu1 = 0 at Y = 0.01
    s = steady.solve(flow)
    assert bool(s.continuum)
    # check one member of the family independently: a2^2 = 0.01, a1 from (49)
    Ys = 0.01
    R = flow.F2**2 / Ys - (flow.c2 / 2) ** 2
    X = (-flow.sigma2 - flow.gamma * Ys + math.sqrt(R)) / flow.beta
    assert X > 0
    for th1 in (0.0, 1.0, 2.0):
        y = np.array([math.sqrt(X) * math.cos(th1), math.sqrt(X) * math.sin(th1), 0.0, 0.0])
        nu2 = flow.sigma2 + flow.beta * X + flow.gamma * Ys
        z2 = flow.F2 * (-nu2 + 1j * flow.c2 / 2) / (nu2**2 + flow.c2**2 / 4)
        y[2:] = z2.real, z2.imag
        assert np.max(np.abs(slowflow.rhs_cartesian(y, flow))) < 1e-15
    # the isolated a1 = 0 states are still listed
    assert int(s.count) >= 1 and np.all(s.a1[: int(s.count)] == 0)
    assert not bool(steady.solve(make_flow(F1=0.0, c1=0.0, sigma1=0.001, alpha=0.1)).continuum)


def test_fold_double_root_neither_lost_nor_duplicated():
    """Bisect sigma2 onto a fold (two roots merge); on both sides and at the fold the states
    are distinct, and the fold side keeps its two roots until they are DEDUPE_RTOL apart."""
    base = fig3_flow("paper")
    counts = lambda s2: int(steady.solve(dataclasses.replace(base, sigma2=s2)).count)
    grid = np.linspace(-0.06, 0.0, 601)
    c = np.array([counts(x) for x in grid])
    i = int(np.nonzero(np.diff(c) != 0)[0][0])
    lo, hi = grid[i], grid[i + 1]
    nlo, nhi = c[i], c[i + 1]
    assert abs(nlo - nhi) == 2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if counts(mid) == nlo:
            lo = mid
        else:
            hi = mid
    for s2 in (lo, hi, 0.5 * (lo + hi)):
        s = steady.solve(dataclasses.replace(base, sigma2=s2))
        n = int(s.count)
        assert min(nlo, nhi) <= n <= max(nlo, nhi)
        Y = s.a2[:n] ** 2
        assert np.all(np.diff(Y) > steady.DEDUPE_RTOL * Y[1:])
        assert np.all(s.residual[:n] <= steady.RESIDUAL_TOL)
        roots, tangent = brute_force_Y(dataclasses.replace(base, sigma2=s2))
        assert n >= len(roots)
    # the side with more roots, right at the fold: the merged pair is one marginal state or two
    many = lo if nlo > nhi else hi
    s = steady.solve(dataclasses.replace(base, sigma2=many))
    assert int(s.count) >= max(nlo, nhi) - 1


def test_huge_amplitudes_are_reported_and_flagged():
    """Weak damping and strong forcing put states far outside the asymptotic validity."""
    flow = make_flow(F2=0.05, c2=0.0005, F1=0.05, c1=0.0005)
    s = steady.solve(flow)
    n = int(s.count)
    assert n >= 1
    big = (s.a1[:n] > steady.VALID_A1_MAX) | (s.a2[:n] > steady.VALID_A2_MAX)
    assert np.any(big)
    np.testing.assert_array_equal(s.valid[:n], ~big)
    assert_complete(flow, s)


# ------------------------------------------------------------------ vectorisation

@pytest.mark.parametrize("name", SETS)
def test_vectorised_equals_point_by_point(name):
    scene = load_scene(FIG3, [f"coefficients={name}"])
    s1 = np.linspace(-0.03, 0.03, 9)
    s2 = np.linspace(-0.06, 0.02, 7)[:, None]
    flow = slowflow.SlowFlow.from_params(scene.params, name, sigma1=s1, sigma2=s2)
    s = steady.solve(flow)
    assert s.a1.shape == (7, 9, 7) and s.eigenvalues.shape == (7, 9, 7, 4) and s.count.shape == (7, 9)
    for j in range(7):
        for i in range(9):
            one = steady.solve(flow.take((j, i)))
            n = int(one.count)
            assert int(s.count[j, i]) == n
            np.testing.assert_allclose(s.a2[j, i, :n], one.a2[:n], rtol=1e-12)
            np.testing.assert_allclose(s.a1[j, i, :n], one.a1[:n], rtol=1e-12)
            np.testing.assert_array_equal(s.stable[j, i], one.stable)


def test_solve_scene_uses_the_scene_coefficients():
    for name in SETS:
        scene = load_scene(FIG3, [f"coefficients={name}"])
        a = steady_scene(scene)
        b = steady.solve(slowflow.SlowFlow.from_params(scene.params, name))
        np.testing.assert_array_equal(a.a2, b.a2)


# ------------------------------------------------------------------ against the full ODE

def fourier_amplitude(t, x, p):
    """Amplitude and phase of the component of x(t) at frequency p (x ~ a cos(p t - theta))."""
    c = np.mean(x * np.exp(-1j * p * t))
    return 2 * abs(c), -np.angle(c)


@pytest.mark.skipif("derived" not in coefficients.SETS,
                    reason="the 'derived' coefficient set is not in coefficients.SETS yet; "
                           "the full-ODE comparison is only meaningful with it")
def test_stable_state_matches_the_full_ode(reference_rhs):
    """Fig. 3 parameters (derived coefficients): the stable state of moderate amplitude.

    The full ODE (13)-(14) is started on the first-order solution z = a1 cos(px t - theta1),
    phi = a2 cos(p2 t - theta2) of that state, perturbed by 2 %, and run to t = 6000 (six
    times 1/|max Re lambda| of the slow flow, so the perturbation decays by ~e^-6). The
    amplitudes of the px- and p2-components over the last 8 swing periods must agree with the
    slow flow to 5 % (relative): the slow flow is a first-order multiple-scale approximation
    whose neglected terms are O(a^2) relative, a1^2 ~ 0.04 here. (Measured: +0.3 % in a1,
    +2.1 % in a2; the 'paper' set misses a2 by 17 % on the same run, so the test separates them.)
    """
    from scipy.integrate import solve_ivp
    scene = load_scene(FIG3, ["coefficients=derived"])
    p = scene.params
    s = steady_scene(scene)
    k = [i for i in range(int(s.count)) if s.stable[i] and s.valid[i]]
    assert k, "no stable valid state at the Fig. 3 parameters"
    k = k[0]
    a1, a2, th1, th2 = (float(x[k]) for x in (s.a1, s.a2, s.theta1, s.theta2))
    t_end = 6.0 / abs(float(s.max_real[k]))
    y0 = [1.02 * a1 * math.cos(th1), 1.02 * a1 * p.px * math.sin(th1),
          0.98 * a2 * math.cos(th2), 0.98 * a2 * p.p2 * math.sin(th2)]
    sol = solve_ivp(reference_rhs(p), (0, t_end), y0, method="DOP853", rtol=1e-9, atol=1e-12,
                    dense_output=True)
    assert sol.success
    window = 8 * 2 * math.pi / p.p2
    t = np.linspace(t_end - window, t_end, 4000, endpoint=False)
    z, _, phi, _ = sol.sol(t)
    A1, T1 = fourier_amplitude(t, z, p.px)
    A2, T2 = fourier_amplitude(t, phi, p.p2)
    assert abs(A1 - a1) <= 0.05 * a1, (A1, a1)
    assert abs(A2 - a2) <= 0.05 * a2, (A2, a2)
    # the phases follow the same first-order solution (0.02 rad: the O(a^2) error times a
    # phase of order 1, with the same margin as the amplitudes)
    assert abs(np.angle(np.exp(1j * (T1 - th1)))) <= 0.02, (T1, th1)
    assert abs(np.angle(np.exp(1j * (T2 - th2)))) <= 0.02, (T2, th2)
