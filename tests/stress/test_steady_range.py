"""The steady solver over the documented parameter range (pendres.limits), and its edges.

References, independent of steady's polynomial route (tests/stress/steady_reference.py):
a brute-force scan of g(Y) (eq. (48) substituted into (49)) on a fine grid refined by
brentq, fsolve on the four Cartesian equations from many starts, and the residual of the
Cartesian equations written out again here. The exact count of pendres.certify (rational
arithmetic) is a further reference for rows where roots are too close for any grid.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from pendres import certify, limits, stability
from pendres.models.primary import coefficients
from pendres.models.primary import flow as slowflow
from pendres.models.primary import steady
from pendres.errors import OutsideValidityError, SceneError
from pendres.params import Params

from steady_reference import brute_force_Y, cartesian_residual, fsolve_states

KEYS = ("c1", "c2", "sigma1", "sigma2", "F1", "F2", "alpha", "beta", "gamma")
FIG3 = dict(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002, px=0.995, p2=0.2)


def solve_params(**changes):
    p = Params(**{**FIG3, **changes})
    flow = slowflow.SlowFlow.from_params(p)
    with warnings.catch_warnings():
        warnings.simplefilter("error")     # no RuntimeWarning may leak at any magnitude
        return flow, steady.solve(flow)


def states_Y(s):
    n = int(s.count)
    return s.a2[:n] ** 2


def check_states(flow, s):
    """Every listed state solves the Cartesian equations (independent residual, relative to
    the size of the terms), at most 7 states, and the stability verdicts agree."""
    n = int(s.count)
    assert 0 <= n <= steady.MAX_STATES
    y = slowflow.to_cartesian(np.stack([s.a1[:n], s.theta1[:n], s.a2[:n], s.theta2[:n]], -1))
    F = max(abs(float(flow.F1)), abs(float(flow.F2)))
    for k in range(n):
        r = cartesian_residual(y[k], flow)
        u1, v1, u2, v2 = y[k]
        size = (abs(float(flow.c1)) * np.hypot(u1, v1) + abs(float(flow.c2)) * np.hypot(u2, v2)
                + F + np.abs(y[k]).max() * (abs(float(flow.sigma1)) + abs(float(flow.sigma2)))
                + np.abs(y[k]).max() ** 3 * (abs(float(flow.alpha)) + abs(float(flow.beta))
                                              + abs(float(flow.gamma))))
        assert np.max(np.abs(r)) <= 1e-8 * size, (k, r, size)
    # stability: eigenvalue verdict and Routh-Hurwitz agree wherever the state is not marginal
    decided = ~s.marginal[:n]
    assert np.array_equal(s.stable[:n][decided], s.routh_hurwitz[:n][decided])
    assert not np.any(s.stable[:n] & s.marginal[:n])


def check_complete(flow, s, y_max=steady.Y_CEILING, n=50_001):
    """Every root of g found by the brute-force scan is a listed state (1e-6 relative)."""
    Y = states_Y(s)
    for r in brute_force_Y(flow, y_max=y_max, n=n):
        if r == 0:
            assert np.any(Y == 0), (r, Y)
        else:
            assert np.any(np.abs(Y - r) <= 1e-6 * r), (r, Y)


def exact_merged_count(flow):
    p = certify.exact_polynomial(*(float(getattr(flow, k)) for k in KEYS))
    return len(steady._merged(certify.real_root_balls(p, steady.Y_CEILING)))


# --------------------------------------------------------------------------- properties

magnitude = st.floats(-12, 4).map(lambda e: 10.0 ** e)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(c1=magnitude, c2=magnitude, rx=magnitude, f2=magnitude,
       w=st.floats(-3, 2).map(lambda e: 10.0 ** e),
       s1=st.floats(-1, 1), s2=st.floats(-1, 1), coef=st.sampled_from(["derived", "paper"]))
def test_states_over_the_range_solve_are_complete_and_at_most_seven(c1, c2, rx, f2, w, s1, s2, coef):
    """Property over the documented range: residuals, completeness against brute force, at
    most 7 states, stability consistent, and the count equal to the exact count."""
    assume(abs(w - 0.5) >= 0.06)
    p = Params(w=w, c1=c1, c2=c2, rx=rx, f2=f2, px=1 + s1, p2=w * (1 + s2))
    flow = slowflow.SlowFlow.from_params(p, coef)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = steady.solve(flow)
    check_states(flow, s)
    check_complete(flow, s)
    # the count in [0, Y_CEILING] jumps where a root lies at the ceiling itself: there a
    # root within rounding of it may fall on either side (one found by this property: a2 = 100,
    # Y = 1e4 exactly, with c2 = 1e-11, f2 = 5e-10)
    Y = states_Y(s)
    at_edge = int(np.sum(np.abs(Y / steady.Y_CEILING - 1.0) <= 1e-9))
    inside = int(np.sum(Y <= steady.Y_CEILING)) - at_edge
    assert inside <= exact_merged_count(flow) <= inside + at_edge


@pytest.mark.slow
@settings(max_examples=10, deadline=None)
@given(s1=st.floats(-0.03, 0.03), s2=st.floats(-0.06, 0.03))
def test_fig3_neighbourhood_agrees_with_many_start_fsolve(s1, s2):
    """Reference: fsolve from 150 random starts (every state it finds must be listed)."""
    flow, s = solve_params(px=1 + s1, p2=0.23 + s2)
    check_states(flow, s)
    y = slowflow.to_cartesian(np.stack([s.a1, s.theta1, s.a2, s.theta2], -1)[: int(s.count)])
    for z in fsolve_states(flow, starts=150, scale=0.5):
        assert np.any(np.linalg.norm(y - z, axis=1) <= 1e-6 * max(np.linalg.norm(z), 1e-12)), z


# --------------------------------------------------------------------------- edges

@pytest.mark.parametrize("c", [0.0, 1e-12, 1e-9, 1e-6])
def test_damping_to_zero_and_exactly_zero(c):
    flow, s = solve_params(c1=c, c2=c)
    check_states(flow, s)
    check_complete(flow, s)
    if c == 0:
        # no damping: every state neutral (eigenvalues on the imaginary axis) or unstable
        assert not np.any(s.stable[: int(s.count)])


@pytest.mark.parametrize("f", [0.0, 1e-12, 1e-8])
def test_forcing_to_zero_and_exactly_zero(f):
    flow, s = solve_params(rx=f, f2=f)
    check_states(flow, s)
    if f == 0:   # the trivial state a1 = a2 = 0 only (F2 = 0: a2 = 0; F1 = 0: a1 = 0)
        assert int(s.count) == 1 and s.a1[0] == 0 and s.a2[0] == 0
    else:
        check_complete(flow, s)


def test_rx_zero_with_f2_and_the_reverse():
    flow, s = solve_params(rx=0.0)
    check_states(flow, s)
    check_complete(flow, s)
    assert np.all(s.a1[: int(s.count)] == 0)                    # a1 = 0 on every state
    # the cubic Y ((sigma2 + gamma Y)^2 + h2^2) = F2^2, by numpy.roots as the reference
    ref = np.roots([float(flow.gamma) ** 2, 2 * float(flow.sigma2 * flow.gamma),
                    float(flow.sigma2) ** 2 + (float(flow.c2) / 2) ** 2, -float(flow.F2) ** 2])
    ref = np.sort(ref[np.abs(ref.imag) < 1e-12].real)
    np.testing.assert_allclose(np.sort(states_Y(s)), ref[ref >= 0], rtol=1e-9)
    flow, s = solve_params(f2=0.0)
    assert int(s.count) == 1 and s.a2[0] == 0
    # a1^2 = F1^2 / (sigma1^2 + h1^2), eq. (48) with a2 = 0
    a1 = float(flow.F1) / np.hypot(float(flow.sigma1), float(flow.c1) / 2)
    np.testing.assert_allclose(s.a1[0], a1, rtol=1e-12)


@pytest.mark.parametrize("w", [0.45 + 1e-3, 0.46, 0.5, 0.54, 0.549])
def test_w_near_one_half_is_refused_cleanly(w):
    w_ok = abs(w - 0.5) >= 0.05
    with pytest.raises(OutsideValidityError, match="params.w"):
        solve_params(w=w, p2=w)
    assert not w_ok


@pytest.mark.parametrize("w", [limits.W_MIN, 1e-2, 0.05])
def test_w_to_zero(w):
    flow, s = solve_params(w=w, p2=w * 0.9)
    check_states(flow, s)
    check_complete(flow, s)
    with pytest.raises(SceneError, match="params.w"):
        Params(w=limits.W_MIN / 2)


@pytest.mark.parametrize("s1, s2", [(1e3, 1e3), (-0.99, -0.2), (1e3, -0.2), (-0.99, 1e3)])
def test_far_detuning(s1, s2):
    """Far from resonance the responses are the linear ones: one state with
    a1 ~ F1 / |sigma1| and a2 ~ F2 / |nu2| (to the cubic corrections)."""
    flow, s = solve_params(px=1 + s1, p2=0.23 + s2)
    check_states(flow, s)
    check_complete(flow, s)
    assert int(s.count) >= 1


@pytest.mark.parametrize("name", ["rx", "c1", "f2", "c2"])
@pytest.mark.parametrize("value", [limits.PARAM_MIN_NONZERO, limits.PARAM_MAX])
def test_extreme_magnitudes_within_the_range(name, value):
    """Item 11: 0 states were reported at rx = 1e-320 and at 1e100; within the range the
    count is the brute force's and the exact one, with no warnings."""
    flow, s = solve_params(**{name: value})
    check_states(flow, s)
    check_complete(flow, s)
    assert int(s.count) >= 1
    assert int(np.sum(states_Y(s) <= steady.Y_CEILING)) == exact_merged_count(flow)


def test_strong_damping_of_one_mode_does_not_make_the_other_marginal():
    """Item 11: with c1 = 1e4 the swing's own damping c2 = 1e-4 gives max Re lambda = -5e-5,
    far outside the band MARGINAL_RTOL * (swing's entries); reference: -c2/2 of a mode with
    a1 ~ 0 (the z-mode is overdamped and the swing decouples)."""
    flow, s = solve_params(c1=1e4, c2=1e-4)
    n = int(s.count)
    lam = s.max_real[:n]
    assert not np.any(s.marginal[:n] & (np.abs(lam) > 1e-6))
    assert np.array_equal(s.stable[:n], lam < 0)


@pytest.mark.slow
def test_double_root_at_a_fold_is_one_state():
    """Bisect sigma2 onto the fold where two states are born: at the fold one or two
    states (closer than DEDUPE_RTOL merged), never three; the exact count agrees."""
    base = dict(FIG3)
    count = lambda s2: int(solve_params(p2=0.23 + s2)[1].count)   # noqa: E731
    grid = np.linspace(-0.06, 0.0, 121)
    c = np.array([count(x) for x in grid])
    i = int(np.nonzero(np.diff(c) != 0)[0][0])
    lo, hi = grid[i], grid[i + 1]
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if count(mid) == c[i] else (lo, mid)
    for s2 in (lo, hi):
        flow, s = solve_params(p2=0.23 + s2)
        check_states(flow, s)
        assert min(c[i], c[i + 1]) <= int(s.count) <= max(c[i], c[i + 1])
        assert int(s.count) == exact_merged_count(flow)
    assert base == FIG3


def test_nearly_coincident_roots_are_found_where_a_grid_cannot():
    """Weak damping of the swing at its resonance nu2 = 0: two roots 2e-11 apart in Y
    (found by comparing with the exact count, scripts/bench_roots.py), one state by the
    DEDUPE_RTOL contract. The uncertified route misses it; the certified one lists it.
    Reference: arb's certified roots."""
    row = dict(c1=3.7299250271e-10, c2=1.1332155232e-10, sigma1=-7.595995948658e-08,
               sigma2=-3.9941748421581478, F1=0.028926805249230064, F2=5.332779676e-11,
               alpha=-2.848404863467888, beta=-0.7131397537742307, gamma=7.644113010110755)
    flow = slowflow.SlowFlow(**{k: np.float64(v) for k, v in row.items()})
    p = certify.exact_polynomial(*(row[k] for k in KEYS))
    exact = certify.real_roots(p, steady.Y_CEILING)
    assert len(exact) == 3 and certify.count_real_roots(p, steady.Y_CEILING) == 3
    s = steady.solve(flow)
    np.testing.assert_allclose(np.sort(states_Y(s)), exact[:2], rtol=1e-9)
    assert abs(exact[2] - exact[1]) < steady.DEDUPE_RTOL * exact[2]
    old = steady.CERTIFY
    try:
        steady.CERTIFY = "off"
        assert int(steady.solve(flow).count) == 1   # what the certification repairs
    finally:
        steady.CERTIFY = old


def test_certified_state_at_a_weakly_damped_fold_is_kept():
    """Found by the range property: c1 = 1, c2 = 1e-12, rx = 10, f2 = 1e-10, w = 10, px = 2,
    p2 = 20 (derived coefficients). Two roots 2.5e-14 apart in Y near 0.2133 (one state by the
    DEDUPE_RTOL contract) besides Y ~ 1e-28; the pair is a fold of the almost undamped swing,
    where nu2 ~ 7e-12 is the cancellation of terms of size ~70, so the state rounded to doubles
    has a scaled residual ~2e-4 by rounding alone, and was dropped as failed. Reference: arb's
    certified roots, and the residual of the listed state evaluated exactly (rational
    arithmetic at the double state) against the one that rounding the state implies."""
    import flint
    p_ = Params(w=10.0, c1=1.0, c2=1e-12, rx=10.0, f2=1e-10, px=2.0, p2=20.0)
    flow = slowflow.SlowFlow.from_params(p_, "derived")
    s = steady.solve(flow)
    assert int(s.count) == exact_merged_count(flow) == 2
    balls = steady._merged(certify.real_root_balls(
        certify.exact_polynomial(*(float(getattr(flow, k)) for k in KEYS)), steady.Y_CEILING))
    np.testing.assert_allclose(states_Y(s)[1], float(balls[1].mid()), rtol=1e-12)
    # exact detuning at the listed (double) state against the rounding scale of its terms
    q = lambda v: flint.fmpq(*float(v).as_integer_ratio())   # noqa: E731
    a1, a2 = q(s.a1[1]), q(s.a2[1])
    nu2 = q(flow.sigma2) + q(flow.beta) * a1 * a1 + q(flow.gamma) * a2 * a2
    terms = abs(float(flow.sigma2)) + abs(float(flow.beta)) * float(a1 * a1) \
        + abs(float(flow.gamma)) * float(a2 * a2)
    h2 = 0.5 * float(flow.c2)
    exact_nu2 = np.sqrt((float(flow.F2) / float(a2)) ** 2 - h2 * h2)   # a2^2 (nu2^2 + h2^2) = F2^2
    assert abs(abs(float(nu2)) - exact_nu2) <= 8 * np.finfo(float).eps * terms, (nu2, exact_nu2)
    check_states(flow, s)


def test_sturm_count_against_known_polynomials():
    """Reference: polynomials with known roots."""
    import flint
    P = flint.fmpq_poly
    Y = P([0, 1])
    assert certify.count_real_roots((Y - 1) * (Y - 2) * (Y - 3), 10) == 3
    assert certify.count_real_roots((Y - 1) ** 2 * (Y + 1), 10) == 1           # double root once
    assert certify.count_real_roots(Y * (Y - 5) * (Y * Y + 1), 4) == 1          # 0 counted, 5 beyond
    assert certify.count_real_roots((Y - flint.fmpq(1, 10**12)) * (Y - flint.fmpq(2, 10**12)), 1) == 2
    assert certify.real_roots((Y - 1) ** 2 * (Y - 3), 10) == [1.0, 3.0]


def test_exact_polynomial_is_the_float_one():
    """The rational p and steady.polynomial agree to rounding (the same formula twice)."""
    flow, _ = solve_params()
    p = certify.exact_polynomial(*(float(getattr(flow, k)) for k in KEYS))
    exact = np.array([float(c) for c in p.coeffs()])
    np.testing.assert_allclose(steady.polynomial(flow), exact, rtol=1e-12, atol=1e-30)


@pytest.mark.slow
def test_certify_all_rows_agrees_with_the_default_on_a_batch():
    """CERTIFY = "all" and the default give the same states on 300 Fig. 3 points (the
    default certifies only doubtful rows; docs/benchmarks.md measures the saving)."""
    rng = np.random.default_rng(3)
    flow = slowflow.SlowFlow.from_params(Params(**FIG3), "paper", sigma1=rng.uniform(-0.03, 0.03, 300),
                                         sigma2=rng.uniform(-0.06, 0.03, 300))
    a = steady.solve(flow)
    old = steady.CERTIFY
    try:
        steady.CERTIFY = "all"
        b = steady.solve(flow)
    finally:
        steady.CERTIFY = old
    np.testing.assert_array_equal(a.count, b.count)
    np.testing.assert_allclose(np.nan_to_num(a.a2), np.nan_to_num(b.a2), rtol=1e-12)
    _ = dataclasses, stability, coefficients
