"""Stability of steady states: eigenvalues against Routh-Hurwitz, against direct
integration of the slow flow, and the paper's printed linearisation (51)-(54)
and Gamma_1..Gamma_4 (section 6) against the Jacobian of (44)-(47)."""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pendres import stability
from pendres.models.primary import coefficients
from pendres.models.primary import flow as slowflow
from pendres.models.primary import steady
from pendres.config import load_scene

from conftest import ROOT
from test_steady import random_flows

SETS = sorted(coefficients.SETS)
FIG3 = ROOT / "configs" / "fig3.yaml"


def test_characteristic_coefficients_match_numpy_poly():
    """Newton's identities against numpy.poly (which multiplies out the eigenvalues)."""
    rng = np.random.default_rng(1)
    J = rng.normal(size=(200, 4, 4))
    ref = np.array([np.poly(j)[1:] for j in J])
    np.testing.assert_allclose(stability.characteristic_coefficients(J), ref, rtol=1e-10, atol=1e-10)


def test_routh_hurwitz_on_known_polynomials():
    """Polynomials built from chosen roots: stable iff every root has Re < 0."""
    cases = [([-1, -2, -3, -4], True), ([-1 + 2j, -1 - 2j, -0.1, -5], True),
             ([0.1, -2, -3, -4], False), ([0.01 + 1j, 0.01 - 1j, -1, -2], False),
             ([-1, -1, 1e-3, -2], False)]
    for roots, stable in cases:
        g = np.real(np.poly(roots))[1:]
        assert bool(stability.routh_hurwitz(g)) is stable


def test_eigenvalues_and_routh_hurwitz_agree_on_random_states():
    """Over 3000 random parameter points (all their states): both verdicts agree
    except on marginal states; marginal ones are rare."""
    s = steady.solve(random_flows(3000, seed=11))
    found = np.isfinite(s.a2)
    assert found.sum() > 5000
    clear = found & ~s.marginal
    np.testing.assert_array_equal(s.stable[clear], s.routh_hurwitz[clear])
    assert s.marginal.sum() <= 0.001 * found.sum()
    assert 0 < s.stable[found].sum() < found.sum()


def integrate_slow_flow(flow, y0, t_end):
    sol = solve_ivp(lambda t, y: slowflow.rhs_cartesian(y, flow), (0, t_end), y0,
                    method="DOP853", rtol=1e-10, atol=1e-14)
    return sol.y[:, -1]


def check_perturbations(flow, states):
    """From a 1e-6 relative perturbation of each non-marginal state, integrate the slow flow
    for 12 / |max Re lambda|: a stable state pulls it in (distance shrinks by > 100, the
    linear prediction is e^-12), an unstable one pushes it away (grows by > 100)."""
    n = int(states.count)
    y = states.cartesian
    rng = np.random.default_rng(3)
    checked = 0
    for k in range(n):
        if states.marginal[k]:
            continue
        lam = float(states.max_real[k])
        eps = 1e-6 * np.linalg.norm(y[k])
        d0 = rng.normal(size=4)
        d0 *= eps / np.linalg.norm(d0)
        end = integrate_slow_flow(flow, y[k] + d0, 12.0 / abs(lam))
        d = np.linalg.norm(end - y[k])
        if states.stable[k]:
            assert d < 1e-2 * eps, (k, d, eps)
        else:
            assert d > 1e2 * eps, (k, d, eps)
        checked += 1
    return checked


@pytest.mark.parametrize("name", SETS)
def test_perturbed_states_of_fig3_return_iff_stable(name):
    scene = load_scene(FIG3, [f"coefficients={name}"])
    flow = slowflow.SlowFlow.from_params(scene.params, name)
    s = steady.solve(flow)
    assert check_perturbations(flow, s) == int(s.count)


def test_perturbed_states_of_random_points_return_iff_stable():
    flows = random_flows(400, seed=5)
    s = steady.solve(flows)
    picked = [i for i in np.nonzero(s.count >= 5)[0][:3]] + [i for i in np.nonzero(s.count == 1)[0][:2]]
    total = sum(check_perturbations(flows.take(i), s.take(i)) for i in picked)
    assert total >= 12


def test_cartesian_jacobian_matches_finite_differences_at_states():
    s = steady.solve(random_flows(50, seed=2))
    for i in range(50):
        one = s.take(i)
        flow = random_flows(50, seed=2).take(i)
        for y in one.cartesian[: int(one.count)]:
            J = slowflow.jacobian_cartesian(y, flow)
            h = 1e-7 * max(np.abs(y).max(), 1e-3)
            fd = np.stack([(slowflow.rhs_cartesian(y + h * e, flow) - slowflow.rhs_cartesian(y - h * e, flow)) / (2 * h)
                           for e in np.eye(4)], axis=1)
            np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-9 * np.abs(J).max())


# ---------------------------------------------------------------- the paper's section 6

def paper_terms(w):
    """D1, D2/F1, D4 of section 6 (D2 = F1, D5 = F2 are passed separately)."""
    D1 = (7 * w**2 - 1) / (4 * (4 * w**2 - 1)) * w
    D4 = (8 * w**4 + 5 * w**2 - 1) / (16 * (4 * w**2 - 1)) * w
    return D1, D4


def printed_linearisation(flow, w, a1, t1, a2, t2, a21_in_53=True):
    """(51)-(54) as printed, as the matrix of (a11', theta11', a21', theta21') on
    (a11, theta11, a21, theta21), after dividing (51) by a10 and (53) by a20.
    (53) is printed without the factor a21 on its bracket; a21_in_53 restores it."""
    D1, D4 = paper_terms(w)
    alpha, beta, gamma = w * D1, D1, D4
    F1, F2 = flow.F1, flow.F2
    r51 = [flow.sigma1 + alpha * a2**2, -F1 * math.sin(t1), 2 * alpha * a1 * a2, 0.0]
    r52 = [-flow.c1 / 2, F1 * math.cos(t1), 0.0, 0.0]
    r53 = [2 * beta * a2 * a1, 0.0, (flow.sigma2 + beta * a1**2 + 3 * gamma * a2**2) if a21_in_53 else 0.0,
           -F2 * math.sin(t2)]
    r54 = [0.0, 0.0, -flow.c2 / 2, F2 * math.cos(t2)]
    return np.array([r52, np.array(r51) / a1, r54, np.array(r53) / a2])


def printed_gammas(flow, w, a1, t1, a2, t2):
    """Gamma_1..Gamma_4 exactly as printed in section 6."""
    D1, D4 = paper_terms(w)
    D2, D5 = flow.F1, flow.F2
    c1, c2, s1, s2 = flow.c1, flow.c2, flow.sigma1, flow.sigma2
    C1, S1, C2, S2 = math.cos(t1), math.sin(t1), math.cos(t2), math.sin(t2)
    B = a1**2 * D1 + 3 * a2**2 * D4 + s2
    A = a2**2 * D1 * w + s1
    g1 = c1 / 2 + c2 / 2 + D2 * S1 + D5 * S2
    g2 = (c1 * c2 / 4 - a2**2 * D1 * D2 * w * C1 - D2 * s1 * C1 - D5 * B * C2 + c1 * D2 * S1 / 2
          + c2 * D2 * S1 / 2 + c1 * D5 * S2 / 2 + c2 * D5 * S2 / 2 + D2 * D5 * S1 * S2)
    g3 = (-a2**2 * c2 * D1 * D2 * w * C1 / 2 - c2 * D2 * s1 * C1 / 2 - c1 * D5 * B * C2 / 2
          + c1 * c2 * D2 * S1 / 4 + c1 * c2 * D5 * S2 / 4 + D2 * D5 * (c1 + c2) * S1 * S2 / 2
          + D2 * D5 * A * C1 * S2)
    g4 = (-4 * a1**2 * a2**2 * D1**2 * D2 * D5 * w * C1 * C2 + D2 * D5 * B * A * C1 * C2
          - c1 * D2 * D5 * B * C2 * S1 / 2 - c2 * D2 * D5 * A * C1 * S2 / 2 - c1 * c2 * D2 * D5 * S1 * S2 / 4)
    return np.array([g1, g2, g3, g4])


def corrected_gammas(flow, a1, a2):
    """Gamma_1..Gamma_4 of the polar linearisation at a fixed point, simplified with the
    fixed-point relations F1 sin(theta10) = h1 a10, F1 cos(theta10) = -nu1 a10 (and for mode 2)."""
    h1, h2 = flow.c1 / 2, flow.c2 / 2
    nu1, nu2 = slowflow.detunings(flow, a1**2, a2**2)
    m1 = h1**2 + nu1**2
    m2 = h2**2 + nu2 * (nu2 + 2 * flow.gamma * a2**2)
    k = 4 * flow.alpha * flow.beta * a1**2 * a2**2 * nu1 * nu2
    return np.array([flow.c1 + flow.c2, m1 + m2 + 4 * h1 * h2, flow.c2 * m1 + flow.c1 * m2, m1 * m2 - k])


State = namedtuple("State", "a1 theta1 a2 theta2 cartesian")


def paper_states():
    """States with a1, a2 > 0 at the Fig. 3 parameters and nearby detunings (paper set)."""
    scene = load_scene(FIG3, ["coefficients=paper"])
    out = []
    for s1 in (-0.005, 0.01):
        for s2 in (-0.03, -0.027, 0.01):
            p = scene.params.replace(sigma1=s1, sigma2=s2)
            flow = slowflow.SlowFlow.from_params(p, "paper")
            s = steady.solve(flow)
            out += [(flow, p.w, State(s.a1[k], s.theta1[k], s.a2[k], s.theta2[k], s.cartesian[k]))
                    for k in range(int(s.count))]
    return out


def test_printed_linearisation_51_54_is_the_jacobian_of_44_47():
    """With the factor a21 restored in (53), the printed (51)-(54) equal the central-difference
    Jacobian of the polar form (44)-(47) at every state; without it they do not."""
    for flow, w, st in paper_states():
        y = np.array([st.a1, st.theta1, st.a2, st.theta2], float)
        steps = 1e-7 * np.maximum(np.abs(y), 1e-3)
        Jfd = np.stack([(polar_rates(y + h * e, flow) - polar_rates(y - h * e, flow)) / (2 * h)
                        for e, h in zip(np.eye(4), steps)], axis=1)
        M = printed_linearisation(flow, w, *y)
        np.testing.assert_allclose(M, Jfd, rtol=1e-6, atol=1e-8 * np.abs(M).max())
        bad = printed_linearisation(flow, w, *y, a21_in_53=False)
        assert abs(bad[3, 2] - Jfd[3, 2]) > 1e-3 * abs(Jfd[3, 2])


def polar_rates(y, flow):
    """(a1', theta1', a2', theta2') from (44)-(47) in the order of the state (a1, theta1, a2, theta2)."""
    a1, th1, a2, th2 = y
    nu1, nu2 = slowflow.detunings(flow, a1**2, a2**2)
    return np.array([-flow.c1 / 2 * a1 + flow.F1 * math.sin(th1),
                     nu1 + flow.F1 * math.cos(th1) / a1,
                     -flow.c2 / 2 * a2 + flow.F2 * math.sin(th2),
                     nu2 + flow.F2 * math.cos(th2) / a2])


def test_printed_gammas_are_not_the_characteristic_polynomial():
    """Gamma_1..4 as printed differ from those of (51)-(54) (the ones Routh-Hurwitz needs);
    the corrected closed forms equal the characteristic polynomial of the Cartesian Jacobian."""
    wrong = 0
    for flow, w, st in paper_states():
        y = np.array([st.a1, st.theta1, st.a2, st.theta2], float)
        true = stability.characteristic_coefficients(printed_linearisation(flow, w, *y))
        cart = stability.characteristic_coefficients(slowflow.jacobian_cartesian(st.cartesian, flow))
        np.testing.assert_allclose(cart, true, rtol=1e-8, atol=1e-14)
        np.testing.assert_allclose(corrected_gammas(flow, st.a1, st.a2), cart, rtol=1e-8, atol=1e-14)
        printed = printed_gammas(flow, w, *y)
        wrong += not np.allclose(printed, true, rtol=1e-3, atol=0)
    assert wrong == len(paper_states())


def test_printed_gammas_are_the_polynomial_of_the_undivided_system_with_two_slips():
    """Gamma_1, Gamma_2 as printed are exactly the characteristic polynomial of (51)-(54) with
    a10, a20 kept on the left (theta11', theta21' rows not divided by a10, a20). Gamma_3 and
    Gamma_4 are that too once two further slips are undone (found by sympy):
    Gamma_3 lacks -D2 D5 B cos(theta20) sin(theta10) and has the sign of
    D2 D5 A cos(theta10) sin(theta20) flipped; the last term of Gamma_4 has the wrong sign
    (A = a20^2 D1 w + sigma1, B = a10^2 D1 + 3 a20^2 D4 + sigma2)."""
    for flow, w, st in paper_states():
        y = np.array([st.a1, st.theta1, st.a2, st.theta2], float)
        M = printed_linearisation(flow, w, *y)
        M[1] *= st.a1
        M[3] *= st.a2
        undivided = stability.characteristic_coefficients(M)
        printed = printed_gammas(flow, w, *y)
        D1, D4 = paper_terms(w)
        D2, D5 = flow.F1, flow.F2
        A = st.a2**2 * D1 * w + flow.sigma1
        B = st.a1**2 * D1 + 3 * st.a2**2 * D4 + flow.sigma2
        C1, S1, C2, S2 = math.cos(st.theta1), math.sin(st.theta1), math.cos(st.theta2), math.sin(st.theta2)
        fixed = printed.copy()
        fixed[2] += -D2 * D5 * (2 * A * C1 * S2 + B * C2 * S1)
        fixed[3] += flow.c1 * flow.c2 * D2 * D5 * S1 * S2 / 2
        np.testing.assert_allclose(printed[:2], undivided[:2], rtol=1e-9, atol=1e-16)
        np.testing.assert_allclose(fixed, undivided, rtol=1e-9, atol=1e-16)
        assert not np.allclose(printed[2:], undivided[2:], rtol=1e-6, atol=0)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 6])
def test_verdicts_hold_for_any_state_dimension(n):
    """Jacobians of another size than 4: the Hurwitz minors against the eigenvalues (their
    real parts decide), and the characteristic coefficients against numpy.poly."""
    rng = np.random.default_rng(20 + n)
    J = rng.normal(size=(400, n, n)) - 0.3 * np.eye(n)
    st = stability.of_jacobian(J)
    assert st.eigenvalues.shape == (400, n)
    clear = ~st.marginal
    np.testing.assert_array_equal(st.stable[clear], st.routh_hurwitz[clear])
    assert 0 < st.stable.sum() < 400
    ref = np.array([np.poly(j)[1:] for j in J[:50]])
    np.testing.assert_allclose(stability.characteristic_coefficients(J[:50]), ref,
                               rtol=1e-10, atol=1e-10)


def test_a_stable_focus_in_two_dimensions_is_stable():
    """lambda = -0.1 +- i: both verdicts say stable; mirrored (Re lambda = +0.1), both unstable."""
    J = np.array([[-0.1, -1.0], [1.0, -0.1]])
    st = stability.of_jacobian(J)
    np.testing.assert_allclose(np.sort_complex(st.eigenvalues), [-0.1 - 1j, -0.1 + 1j], rtol=1e-14)
    assert bool(st.stable) and bool(st.routh_hurwitz) and not bool(st.marginal)
    st = stability.of_jacobian(-J)
    assert not bool(st.stable) and not bool(st.routh_hurwitz)
