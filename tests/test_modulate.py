"""Slow-flow integration: the integrator, the initial mapping, steady states,
and the accuracy of the envelopes against the full equations of motion."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from pendres.models.primary import coefficients
from pendres import modulation as M
from pendres.models import PRIMARY, firstorder
from pendres.models.integration import SLOW_METHOD, integrate as integrate_slow
from pendres.config import load_scene
from pendres.errors import OutsideValidityError
from pendres.params import Initial, Params, TimeGrid
from pendres.models.primary.flow import SlowFlow, rhs_cartesian, rhs_polar, to_cartesian

ROOT = Path(__file__).resolve().parent.parent
FIG2 = ROOT / "configs" / "fig2.yaml"
#: the coefficient set the product uses by default, once it exists
DEFAULT_SET = "derived" if "derived" in coefficients.SETS else "paper"
SETS = sorted(coefficients.SETS)


def fig2(*overrides, coefficients=DEFAULT_SET):
    return load_scene(FIG2, [f"coefficients={coefficients}", *overrides])


def test_butcher_tables_are_scipys_rk45():
    from scipy.integrate import RK45

    from pendres.tableaus import TABLEAUS
    tab = TABLEAUS[SLOW_METHOD]   # the tables the slow flow is integrated with
    mine = {"A": tab.A, "B": tab.b, "C": tab.c, "E": tab.error, "P": tab.dense}
    for name in ("A", "B", "C", "E", "P"):
        np.testing.assert_allclose(mine[name], getattr(RK45, name), rtol=0, atol=1e-15)


def test_linear_slow_flow_matches_exact_solution():
    # alpha = beta = gamma = 0: (u + i v)' = (-c/2 + i sigma)(u + i v) + i F, solved exactly.
    flow = SlowFlow(c1=0.002, c2=0.004, sigma1=-0.02, sigma2=0.03, F1=5e-4, F2=1e-3,
                    alpha=0.0, beta=0.0, gamma=0.0)
    y0 = np.array([0.01, -0.02, 0.0, 0.03])
    t = np.linspace(0.0, 3000.0, 3001)
    sol = integrate_slow(PRIMARY, flow, y0, t, rtol=1e-10, atol=1e-14)
    Y, status = sol.y, int(sol.status)
    assert status == 0
    for (iu, iv), c, s, F in (((0, 1), 0.002, -0.02, 5e-4), ((2, 3), 0.004, 0.03, 1e-3)):
        lam = -c / 2 + 1j * s
        zs = 1j * F / -lam                      # fixed point
        exact = zs + (y0[iu] + 1j * y0[iv] - zs) * np.exp(lam * t)
        err = np.abs(Y[:, iu] + 1j * Y[:, iv] - exact)
        assert err.max() < 1e-7 * np.abs(exact).max()


def test_agrees_with_tight_solve_ivp():
    sc = fig2()
    flow = SlowFlow.from_params(sc.params, sc.coefficients)
    mod = M.modulate_scene(sc)
    ref = solve_ivp(lambda t, y: rhs_cartesian(y, flow), (mod.t[0], mod.t[-1]), mod.cartesian[0],
                    method="DOP853", rtol=1e-12, atol=1e-15, t_eval=mod.t)
    # scene tolerances rtol 1e-9, atol 1e-12; the global error stays within 100 rtol
    assert np.max(np.abs(ref.y.T - mod.cartesian)) < 1e-7 * np.max(np.abs(mod.cartesian))


@pytest.mark.parametrize("coeffs", SETS)
def test_polar_and_cartesian_forms_agree(coeffs):
    # start on large amplitudes so that a1, a2 stay away from 0, where the polar form is singular
    sc = fig2("time.end=2000", "initial.z=0.03", "initial.phi=0.06", coefficients=coeffs)
    mod = M.modulate_scene(sc)
    flow = SlowFlow.from_params(sc.params, coeffs)
    y0 = np.array([mod.a1[0], mod.theta1[0], mod.a2[0], mod.theta2[0]])
    ref = solve_ivp(lambda t, y: rhs_polar(y, flow), (mod.t[0], mod.t[-1]), y0,
                    method="DOP853", rtol=1e-12, atol=1e-15, t_eval=mod.t)
    a1, th1, a2, th2 = ref.y
    assert min(a1.min(), a2.min()) > 1e-3
    scale = max(mod.a1.max(), mod.a2.max())
    assert np.max(np.abs(a1 - mod.a1)) < 1e-7 * scale
    assert np.max(np.abs(a2 - mod.a2)) < 1e-7 * scale
    wrap = lambda d: np.angle(np.exp(1j * d))
    assert np.max(np.abs(wrap(th1 - mod.theta1)) * a1) < 1e-7 * scale
    assert np.max(np.abs(wrap(th2 - mod.theta2)) * a2) < 1e-7 * scale


@pytest.mark.parametrize("coeffs", SETS)
def test_long_run_settles_on_a_steady_state(coeffs):
    # ten times the paper's damping: transients decay like exp(-c t / 2) ~ e^-30 by t = 3000
    sc = fig2("params.c1=0.02", "params.c2=0.02", "time.end=3000", coefficients=coeffs)
    mod = M.modulate_scene(sc)
    p = sc.params
    cset = coefficients.get(coeffs)
    al, be, ga = cset(p.w)
    a1, a2, th1, th2 = mod.a1[-1], mod.a2[-1], mod.theta1[-1], mod.theta2[-1]
    # the set's forcing amplitudes (the paper's rx px^2/2, f2/(2w) for the printed sets)
    F1, F2 = cset.forcing(p.rx, p.px, p.f2, p.w, p.p2)
    # (44)-(47) with zero derivatives, written out here independently of slowflow.py
    res = [-p.c1 / 2 * a1 + F1 * math.sin(th1),
           p.sigma1 * a1 + al * a1 * a2**2 + F1 * math.cos(th1),
           -p.c2 / 2 * a2 + F2 * math.sin(th2),
           p.sigma2 * a2 + be * a2 * a1**2 + ga * a2**3 + F2 * math.cos(th2)]
    assert max(abs(r) for r in res) < 1e-9 * max(F1, F2)
    # and the phase-free form (48)-(49)
    r48 = a1**2 * (p.sigma1 + al * a2**2) ** 2 + p.c1**2 / 4 * a1**2 - F1**2
    r49 = a2**2 * (p.sigma2 + be * a1**2 + ga * a2**2) ** 2 + p.c2**2 / 4 * a2**2 - F2**2
    assert abs(r48) < 1e-9 * F1**2 and abs(r49) < 1e-9 * F2**2


@settings(max_examples=60, deadline=None)
@given(z=st.floats(-0.2, 0.2), zdot=st.floats(-0.2, 0.2), phi=st.floats(-0.3, 0.3),
       phidot=st.floats(-0.1, 0.1), t0=st.floats(0.0, 100.0), subtract=st.booleans())
def test_initial_mapping_round_trips(z, zdot, phi, phidot, t0, subtract):
    p = fig2().params
    ini = Initial(z=z, zdot=zdot, phi=phi, phidot=phidot)
    y = firstorder.initial_slow_state(p, ini, t0=t0, subtract_forced=subtract)
    back = firstorder.first_order_state(p, y, t0, add_forced=subtract)
    np.testing.assert_allclose(back, ini.as_array(), rtol=0, atol=1e-12)


def test_initial_mapping_follows_the_papers_phase_convention():
    # z = a1 cos(px t - theta1), phi = a2 cos(p2 t - theta2) (eqs. (28)-(29), (40)-(41))
    p = Params(w=0.23, px=0.98, p2=0.25)        # no forced responses
    a1, th1, a2, th2, t0 = 0.02, 0.7, 0.05, -2.0, 3.0
    ini = Initial(z=a1 * math.cos(p.px * t0 - th1), zdot=-a1 * math.sin(p.px * t0 - th1),
                  phi=a2 * math.cos(p.p2 * t0 - th2), phidot=-p.w * a2 * math.sin(p.p2 * t0 - th2))
    np.testing.assert_allclose(firstorder.initial_slow_state(p, ini, t0),
                               to_cartesian([a1, th1, a2, th2]), atol=1e-15)
    # at t0 = 0 from rest-free state: theta_i(0) = -psi_i(0)
    ini0 = Initial(z=a1 * math.cos(0.4), zdot=-a1 * math.sin(0.4))
    u1, v1 = firstorder.initial_slow_state(p, ini0)[:2]
    assert math.atan2(v1, u1) == pytest.approx(-0.4)


def test_forced_responses_solve_their_linear_equations():
    p = fig2().params
    t = np.linspace(0.0, 20.0, 20001)
    z, zd, ph, phd = firstorder.forced_response(p, t)
    np.testing.assert_allclose(np.gradient(z, t)[5:-5], zd[5:-5], atol=1e-8)
    zdd, phdd = np.gradient(zd, t), np.gradient(phd, t)
    s = slice(5, -5)
    r1 = zdd + p.c1 * zd + z - p.f1 * np.cos(p.p1 * t)
    r2 = phdd + p.c2 * phd + p.w**2 * ph - p.ry * p.py**2 * np.sin(p.py * t)
    assert np.max(np.abs(r1[s])) < 1e-6 * p.f1
    assert np.max(np.abs(r2[s])) < 1e-5 * p.ry * p.py**2


def test_slow_times_are_scene_samples():
    tg = TimeGrid(end=100.0, dt=0.05)
    t = M.slow_times(tg)
    assert t[0] == 0.0 and t[-1] == 100.0
    assert np.allclose(np.diff(t), 1.0)
    assert M.slow_times(TimeGrid(end=100.0, dt=7.0)).tolist() == [0, 7, 14, 21, 28, 35, 42, 49,
                                                                   56, 63, 70, 77, 84, 91, 98]
    t = M.slow_times(TimeGrid(end=10.0, samples=7))
    assert t.size == 7


def test_refuses_w_near_internal_resonance():
    sc = fig2("params.w=0.49")
    with pytest.raises(OutsideValidityError):
        M.modulate_scene(sc)


def _linear_bound(p):
    # In the linear limit the slow flow's steady amplitude is F / sqrt(sigma^2 + c^2/4) and
    # the exact one rx px^2 / |1 - px^2 + i c1 px| (likewise for phi). With the paper's
    # F1 = rx px^2 / 2, F2 = f2 / (2 w) they differ by the relative factor ~ |sigma| / (2 omega)
    # (|sigma1|/2 for z, sigma2/(2w) for phi); the derived set's F1 = rx px^2/(1 + px),
    # F2 = f2/(w + p2) removes that first-order error.
    return abs(p.sigma1) / 2, abs(p.sigma2) / (2 * p.w)


SMALL = ("params.rx=1e-4", "params.f2=5e-5", "params.ry=0", "params.f1=0", "time.end=2000")


@pytest.mark.parametrize("detuning", [1.0, 0.25])
def test_envelopes_follow_the_full_ode_at_small_amplitude(detuning):
    # amplitudes ~ 0.005: cubic terms are negligible, and what is left is the linear error
    # of the forcing normalisation: of size _linear_bound for the paper's set (and shrinking
    # with the detuning), well below it for the derived set.
    s1, s2 = -0.02 * detuning, 0.02 * detuning
    sc = fig2(*SMALL, f"params.sigma1={s1}", f"params.sigma2={s2}",
              f"params.rx={1e-4 * detuning}", f"params.f2={5e-5 * detuning}")
    cd = M.compare_scene(sc, series=())
    cp = M.compare(M.modulate_scene(fig2(*SMALL, f"params.sigma1={s1}", f"params.sigma2={s2}",
                                         f"params.rx={1e-4 * detuning}",
                                         f"params.f2={5e-5 * detuning}", coefficients="paper")),
                   cd.trajectory)
    b1, b2 = _linear_bound(sc.params)
    assert cd.n1 > 100 and cd.n2 > 30
    assert 0.5 * b1 < cp.E1 < 1.3 * b1 and 0.5 * b2 < cp.E2 < 1.3 * b2  # the bound is the actual size
    assert cd.E1 < 0.3 * b1 and cd.E2 < 0.3 * b2


def test_subtracting_the_forced_response_improves_fig2():
    # released at rest while the support shakes at py: the free swing a2(0) ~ 0.03
    with_sub = M.compare_scene(fig2(), series=())
    without = M.compare(M.modulate_scene(fig2(), subtract_forced=False), with_sub.trajectory)
    assert with_sub.modulation.a2[0] > 0.02 and without.modulation.a2[0] == 0.0
    assert with_sub.E2 < without.E2 and with_sub.E2_peaks < without.E2_peaks


@pytest.mark.skipif("derived" not in coefficients.SETS, reason="no derived coefficient set yet")
def test_derived_set_at_least_as_good_as_paper_on_fig2():
    cd = M.compare_scene(fig2(coefficients="derived"), series=())
    cp = M.compare(M.modulate_scene(fig2(coefficients="paper")), cd.trajectory)
    assert cd.E2_peaks <= cp.E2_peaks
    assert cd.E1_peaks <= cp.E1_peaks


def test_rest_without_forcing_stays_at_rest():
    sc = fig2("params.rx=0", "params.f2=0", "params.f1=0", "params.ry=0", "time.end=500")
    mod = M.modulate_scene(sc)
    assert mod.complete and np.all(mod.cartesian == 0.0)


def test_undamped_exact_resonance_of_a_forced_response_is_refused():
    sc = fig2("params.p1=1.0", "params.c1=0")
    with pytest.raises(OutsideValidityError, match="params.p1"):
        M.modulate_scene(sc)


@pytest.mark.skipif("derived" not in coefficients.SETS, reason="no derived coefficient set yet")
def test_fig2_without_ripple_error_is_first_order_averaging_only():
    # fig2's amplitudes (a2 up to 0.1, cubic terms matter) without the fast
    # responses to f1 and ry: with the right cubic coefficients the error left is the
    # linear first-order one of _linear_bound; the printed (44) misplaces the beats of z.
    sc = fig2("params.ry=0", "params.f1=0", coefficients="derived")
    cd = M.compare_scene(sc, series=())
    cp = M.compare(M.modulate_scene(fig2("params.ry=0", "params.f1=0", coefficients="paper")),
                   cd.trajectory)
    b1, b2 = _linear_bound(sc.params)
    assert cd.E1 < 1.3 * b1 and cd.E2 < 1.3 * b2
    assert cp.E1 > 3 * b1
