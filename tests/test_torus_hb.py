"""The harmonic-balance core and the exact tori of (13)-(14) against independent references.

* a linear two-degree-of-freedom system under two-frequency forcing: closed form
  (the complex amplitude (K - nu^2 + i nu C)^-1 F at each forcing frequency nu);
* the analytic Jacobians (unknowns and continuation parameter) against central
  differences of the residual;
* f2 = 0 on the internal-1:2 saturation scene (a periodic orbit at px/2 with the swing
  excited): against a periodic orbit found by shooting with scipy (DOP853, rtol 1e-12);
* a large-swing state of Fig. 4 against a scipy DOP853 run (rtol 1e-10) of the
  independent right-hand side in conftest, started on the torus.
"""

from __future__ import annotations

import numpy as np
import pytest

from pendres.config import load_scene
from pendres.params import Params
from pendres.torus import hb, solve_torus
from pendres.torus import solve as S
from pendres.torus.features import features

from conftest import ROOT

FIG4 = str(ROOT / "configs" / "fig4.yaml")
SAT = str(ROOT / "configs" / "internal12_saturation.yaml")


class Linear2:
    """u'' + C u' + K u = (f cos theta_1, g cos theta_2 + h cos(theta_1 - 2 theta_2)), pointwise."""

    nf = 2
    scalars = ()

    def __init__(self, K, C, f, g, h):
        self.K, self.C, self.f, self.g, self.h = np.asarray(K), np.asarray(C), f, g, h

    def forcing(self, theta):
        t1, t2 = theta
        return np.stack([self.f * np.cos(t1), self.g * np.cos(t2) + self.h * np.cos(t1 - 2 * t2)])

    def pointwise(self, u, du, ddu, theta, jacobian=False):
        R = ddu + np.einsum("ab,bij->aij", self.C, du) + np.einsum("ab,bij->aij", self.K, u) - self.forcing(theta)
        if not jacobian:
            return R
        P = np.zeros((3, 2, 2) + u.shape[1:])
        P[0] = self.K[:, :, None, None]
        P[1] = self.C[:, :, None, None]
        P[2] = np.eye(2)[:, :, None, None]
        return R, P

    def scale(self, u, du, ddu, theta):
        return np.abs(ddu) + np.abs(du) + np.abs(u) + np.abs(self.forcing(theta))

    def parameter_partials(self, u, du, ddu, theta):
        return np.zeros((0, 2) + u.shape[1:])


@pytest.mark.parametrize("collocation", [True, False])
def test_linear_two_dof_matches_closed_form(collocation):
    K = np.array([[1.0, -0.3], [-0.3, 0.5]])
    C = np.array([[0.02, 0.0], [0.0, 0.01]])
    eq = Linear2(K, C, 0.01, 0.004, 0.002)
    omega = np.array([1.07, 0.41])
    sysm = hb.System(eq, (7, 9), omega, collocation=collocation)
    X, ok, _, _ = S.newton(sysm, np.zeros((2, 7, 9)))
    assert ok
    c = np.fft.fft2(X) / X[0].size
    for k, F in (((1, 0), [0.01, 0.0]), ((0, 1), [0.0, 0.004]), ((1, -2), [0.0, 0.002])):
        nu = k[0] * omega[0] + k[1] * omega[1]
        amp = np.linalg.solve(K - nu ** 2 * np.eye(2) + 1j * nu * C, np.asarray(F))   # closed form
        got = 2 * c[:, k[0] % 7, k[1] % 9]
        np.testing.assert_allclose(got, amp, rtol=1e-11, atol=1e-15)
    # nothing anywhere else in the box
    mask = np.ones((7, 9), bool)
    for k in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, -2), (-1, 2)):
        mask[k[0] % 7, k[1] % 9] = False
    assert np.max(np.abs(c[:, mask])) < 1e-15


@pytest.mark.parametrize("collocation", [True, False])
def test_pendulum_jacobians_match_central_differences(collocation):
    p = Params(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002, px=1.03, p2=0.2)
    pr = S.Problem(p)
    rng = np.random.default_rng(3)
    X = 0.3 * rng.standard_normal((2, 5, 7))
    sysm = hb.System(pr.eq, (5, 7), pr.omega, collocation=collocation)
    J = sysm.jacobian(X)
    v = rng.standard_normal(X.size)
    h = 1e-6            # central differences: error ~ h^2 |r'''| ~ 1e-12 against |J v| ~ 1
    fd = (sysm.residual(X.reshape(-1) + h * v) - sysm.residual(X.reshape(-1) - h * v)).reshape(-1) / (2 * h)
    assert np.max(np.abs(J @ v - fd)) < 1e-7 * np.max(np.abs(fd))
    # the continuation column: d r / d sigma1 through px (frequency and rx px^2)
    from pendres.torus.branch import _Tracer
    tr = _Tracer(p, "primary", "sigma1", -0.05, 0.15, 1e-8)
    F, jac, _ = tr.functions((2, 5, 7))
    x = np.concatenate([X.reshape(-1), [p.sigma1]])
    col = jac(x)[:, -1]
    e = np.zeros_like(x)
    e[-1] = 1e-6
    fd = (F(x + e) - F(x - e)) / 2e-6
    assert np.max(np.abs(col - fd)) < 1e-6 * np.max(np.abs(fd))


def test_fine_grid_residual_against_the_explicit_fourier_sum():
    """The check's pointwise residual on the twice finer grid: the fields there against the
    explicit sum over the box's Fourier coefficients (exp(i k . theta), the time derivatives
    i k . omega), the residual and the scale of both equations against the formulas (13)-(14)
    written out with numpy's cos and sin of phi."""
    p = Params(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002, px=1.03, p2=0.2)
    pr = S.Problem(p)
    rng = np.random.default_rng(5)
    shape = (5, 7)
    X = 0.3 * rng.standard_normal((2,) + shape)
    sysm = hb.System(pr.eq, shape, pr.omega, collocation=True)
    fine = tuple(2 * n + 1 for n in shape)
    g = hb.grid(shape, fine)
    u, du, ddu, _ = hb.fields_on_fine(g, X, pr.omega)
    c = np.fft.fft2(X, axes=(-2, -1)) / np.prod(shape)
    k1, k2 = (np.rint(np.fft.fftfreq(n) * n) for n in shape)
    t1, t2 = g.theta
    E = np.exp(1j * (k1[:, None, None, None] * t1 + k2[None, :, None, None] * t2))  # (N1, N2, M1, M2)
    nu = 1j * (k1[:, None] * pr.omega[0] + k2[None, :] * pr.omega[1])
    for got, factor in ((u, 1.0), (du, nu), (ddu, nu * nu)):
        want = np.einsum("fab,abmq->fmq", c * factor, E).real
        assert np.max(np.abs(got - want)) < 1e-12 * (1.0 + np.max(np.abs(want)))
    # (13)-(14) with their own trigonometry
    w2, c1, c2, ax, f2 = pr.eq.s
    cx, cf = np.cos(t1), np.cos(t2)
    z, phi, zd, phid, zdd, phidd = u[0], u[1], du[0], du[1], ddu[0], ddu[1]
    L = 1.0 + z
    R = [zdd + c1 * zd - L * phid ** 2 + z + w2 * (1 - np.cos(phi)) - ax * cx * np.cos(phi),
         L ** 2 * phidd + (c2 + 2 * L * zd) * phid + (w2 + ax * cx) * L * np.sin(phi) - f2 * cf]
    S_ = [np.abs(zdd) + c1 * np.abs(zd) + np.abs(L) * phid ** 2 + np.abs(z) + w2 * np.abs(1 - np.cos(phi))
          + ax * np.abs(cx * np.cos(phi)),
          L ** 2 * np.abs(phidd) + (c2 + 2 * np.abs(L * zd)) * np.abs(phid)
          + (w2 + ax * np.abs(cx)) * np.abs(L * np.sin(phi)) + f2 * np.abs(cf)]
    want = np.array([np.max(np.abs(r)) / np.max(s_) for r, s_ in zip(R, S_)])
    # 1 - cos phi there against its cancellation-free form: rounding of |phi|^2 / 2 ~ 1e-16
    np.testing.assert_allclose(sysm.pointwise_residual(X), want, rtol=1e-10)


def _shoot(params, y0, period, reference_rhs):
    """A periodic orbit of the full equations by shooting: y(T; y0) = y0 (scipy)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import fsolve
    rhs = reference_rhs(params)

    def gap(y):
        sol = solve_ivp(rhs, (0.0, period), y, method="DOP853", rtol=1e-12, atol=1e-14)
        return sol.y[:, -1] - y

    # started off the torus's point (1e-5), so that the reference is the shooting's own; its
    # check is the gap it reaches (fsolve's "no good progress" at the integrator's
    # precision floor is success)
    start = np.asarray(y0, float) + 1e-5 * np.array([1.0, -0.5, 0.7, 0.3])
    y, info, ok, msg = fsolve(gap, start, full_output=True, xtol=1e-13)
    assert np.max(np.abs(gap(y))) < 1e-11 * (1.0 + np.max(np.abs(y))), msg
    return y


def test_periodic_orbit_at_px_half_matches_shooting(reference_rhs):
    """f2 = 0, internal 1:2: the saturated state is a periodic orbit of period 4 pi / px."""
    sc = load_scene(SAT, [])
    from pendres.models import get
    m = get(sc.model)
    st = m.solve(m.flow(sc.params))
    k = int(np.argmax(np.asarray(st.a2)[: int(st.count)]))      # the coupled (swinging) state
    pr = S.Problem(sc.params, sc.model)
    torus = solve_torus(sc.params, S.seed_from_slow(pr, st.a1[k], st.theta1[k], st.a2[k], st.theta2[k]),
                        model=sc.model)
    assert torus.m == 1 and torus.info["residual"] < 1e-8
    y_torus = torus.state([0.0])[:, 0]
    assert abs(y_torus[2]) + abs(y_torus[3]) > 1e-3          # the swing is excited
    y = _shoot(sc.params, y_torus, 4 * np.pi / sc.params.px, reference_rhs)
    np.testing.assert_allclose(y_torus, y, rtol=0, atol=1e-8 * np.max(np.abs(y)) + 1e-11)


def test_fig4_large_swing_state_converges_in_the_box():
    """sigma1 = 0.03 on Fig. 4: the stable large-swing state, a2 > 1.2 (sanity figures of the issue:
    0.0299 at px, 1.232 at p2, max z 0.0993, max phi 1.250)."""
    sc = load_scene(FIG4, ["params.sigma1=0.03"])
    from pendres.torus import exact_states
    ex = exact_states(sc.params, sc.model, stability=False)
    rows = [r for r in ex.rows() if r["phi_p2"] > 1.2]
    assert len(rows) == 1
    r = rows[0]
    assert abs(r["z_px"] - 0.0299) < 5e-4 and abs(r["phi_p2"] - 1.232) < 5e-4
    assert abs(r["z_max"] - 0.0993) < 5e-4 and abs(r["phi_max"] - 1.250) < 1e-3
    assert r["truncation"] < 1e-8 and r["residual"] < 1e-8


@pytest.mark.slow
def test_fig4_large_swing_torus_against_dop853(reference_rhs):
    """The torus followed by an independent DOP853 run (rtol 1e-10) started on it: the
    trajectory stays on the torus, and the amplitudes at px and p2, measured by least
    squares over the run (mean and the lattice harmonics of the box), are the torus's."""
    from scipy.integrate import solve_ivp
    sc = load_scene(FIG4, ["params.sigma1=0.03"])
    from pendres.torus import exact_states
    ex = exact_states(sc.params, sc.model, stability=False)
    torus = [t for t, r in zip(ex.tori, ex.rows()) if r["phi_p2"] > 1.2][0]
    T = 400.0
    t = np.linspace(0.0, T, 8001)
    sol = solve_ivp(reference_rhs(sc.params), (0.0, T), torus.state([0.0])[:, 0], method="DOP853",
                    rtol=1e-10, atol=1e-12, t_eval=t)
    assert sol.success
    on = torus.state(t)
    assert np.max(np.abs(sol.y - on)) < 1e-6          # stays on the torus (stable, accurate)
    # least squares over the run: z, phi on the lattice k1 px + k2 p2, |k1| <= 3, |k2| <= 12
    px, p2 = sc.params.px, sc.params.p2
    ks = [(a, b) for a in range(0, 4) for b in range(-12, 13) if (a, b) > (0, 0) or (a == 0 and b > 0)]
    cols = [np.ones_like(t)]
    for a, b in ks:
        nu = a * px + b * p2
        cols += [np.cos(nu * t), np.sin(nu * t)]
    A = np.stack(cols, axis=1)
    for c, name, k in ((0, "z_px", (1, 0)), (1, "phi_p2", (0, 1))):
        coef = np.linalg.lstsq(A, sol.y[2 * c], rcond=None)[0]
        j = 1 + 2 * ks.index(k)
        measured = np.hypot(coef[j], coef[j + 1])
        assert abs(measured - abs(torus.harmonic(k)[c])) < 1e-6 * max(1.0, measured)


def test_primary_without_moment_is_a_periodic_orbit_at_px(reference_rhs):
    """f2 = 0 on Fig. 4: one base frequency px; the torus is the periodic orbit (shooting)."""
    sc = load_scene(FIG4, ["params.sigma1=0.03", "params.f2=0"])
    torus = solve_torus(sc.params)
    assert torus.m == 1 and np.allclose(torus.omega, [sc.params.px])
    y_torus = torus.state([0.0])[:, 0]
    y = _shoot(sc.params, y_torus, 2 * np.pi / sc.params.px, reference_rhs)
    np.testing.assert_allclose(y_torus, y, rtol=0, atol=1e-9 * np.max(np.abs(y)) + 1e-12)
