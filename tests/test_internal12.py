"""The internal-resonance model (1 = 2w, px = 1) against independent references.

* Coefficients q, kappa against the nonlinear normal modes of the full free equations
  (13)-(14): at w = 1/2 the undamped, unforced slow flow has, for every frequency
  Omega near 1, a fixed point z ~ a1 cos(Omega tau), phi ~ a2 cos(Omega tau / 2) with
  Z1 = -nu/kappa, |Z2|^2 = -sigma nu / (kappa q) (sigma = Omega - 1, nu = Omega/2 - w): a
  periodic orbit of the full equations.  The orbit is found by shooting (scipy DOP853, rtol
  1e-12, right-hand side written here) from the turning point (z0, 0, a2, 0); its frequency
  and the Fourier amplitudes of z (at Omega) and phi (at Omega/2) give
  kappa = -2 nu / Re Z and q = -4 sigma nu / (kappa a2^2), fitted by a quadratic in the
  signed amplitude over both branches (Omega > 1, Omega < 1) and extrapolated to zero.
  Measured: kappa to 3e-7 relative, q to 2e-5; tolerance 1e-3.
* Threshold of the swing's (autoparametric) instability: the trivial-swing state is an
  exact solution of the full equations (phi = 0, z the linear forced response), so its
  threshold is where the Floquet multiplier of the linearised swing equation (the full
  (14), parametric term included) reaches 1: an exact reference by brentq on rx.
* Saturation on the full equations (pendres' compiled integrator, rtol 1e-10): above the
  threshold the spring's steady amplitude stays at the slow flow's saturation value while
  the swing's grows.
* E1, E2 of section 4 on a scene at w = 1/2 (configs/internal12_exchange.yaml).
* Completeness: a dense scan of the swing amplitude plane and many-start fsolve find nothing
  the solver misses.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve

from pendres import resonances
from pendres.errors import OutsideValidityError, SceneError
from pendres.models import internal12 as model12
from pendres.models.internal12 import coefficients as coef12
from pendres.models.internal12 import flow as flow12
from pendres.models.internal12 import steady as steady12
from pendres.params import Initial, Outputs, Params, SolverOptions, TimeGrid
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parent.parent


# --------------------------------------------------------------------------- derivation

@pytest.mark.slow
def test_generated_coefficients_are_the_derivation(derivation):
    """The model's coefficient module is exactly what the script writes."""
    text = (ROOT / "src" / "pendres" / "models" / "internal12" / "coefficients.py").read_text()
    assert text == derivation.internal12_module()


@pytest.mark.slow
def test_derivation_structure_and_reciprocity(derivation):
    """Only the terms of the classic autoparametric normal form appear, nothing from ry, f1;
    and, the system being Lagrangian, at w = 1/2 the coupling of 2i w A2' (A1 B2) is twice
    that of 2i A1' (A2^2), from one averaged coupling term."""
    import sympy as sp
    t = derivation.structure_internal12()
    assert set(t["A1"]) == {"A1", "A2**2*Y**2/X", "E1"}
    assert set(t["A2"]) == {"A2", "A1*B2*X/Y**2", "E2"}
    w = derivation.w
    k12, k21 = t["A1"]["A2**2*Y**2/X"], t["A2"]["A1*B2*X/Y**2"]
    assert sp.simplify((k21 - 2 * k12).subs(w, sp.Rational(1, 2))) == 0
    c = derivation.derive_set({"1~2w", "px~1"})
    for name, f in (("q", coef12.q), ("kappa", coef12.kappa)):
        for wv in (0.4, 0.5, 0.6):
            assert float(c[name].subs(w, wv)) == pytest.approx(f(wv), rel=1e-15)
    with pytest.raises(ValueError, match="resonance set"):
        derivation.derive_set({"1~3w"})


def free_rhs(t, y, w):
    """Eqs. (13)-(14) without damping or forcing, solved for z'' and phi''."""
    z, zd, ph, phd = y
    L = 1.0 + z
    return [zd, L * phd**2 - z - w**2 * (1.0 - np.cos(ph)), phd,
            -(2.0 * L * zd * phd + w**2 * np.sin(ph) * L) / L**2]


def normal_mode(a2, sign, w=0.5):
    """Shooting for the full equations' periodic orbit with phi amplitude a2 (turning point)."""
    kap, q = (w - 2) / 2, 3 * w**2 / 4
    sig = sign * a2 * np.sqrt(-kap * q / 2)          # slow-flow guess at w = 1/2
    guess = [-sig / kap + w**2 * a2**2 / 4, 4 * np.pi / (1 + sig)]

    def shoot(x):
        s = solve_ivp(free_rhs, (0, x[1] / 2), [x[0], 0, a2, 0], args=(w,), method="DOP853",
                      rtol=1e-12, atol=1e-14)
        return [s.y[1, -1], s.y[3, -1]]

    (z0, T), info, ier, msg = fsolve(shoot, guess, xtol=1e-13, full_output=True)
    assert ier == 1, msg
    om = 4 * np.pi / T
    t = np.linspace(0, T, 4097)[:-1]
    s = solve_ivp(free_rhs, (0, T), [z0, 0, a2, 0], args=(w,), method="DOP853", rtol=1e-12,
                  atol=1e-14, t_eval=t)
    Z = 2 * np.mean(s.y[0] * np.exp(-1j * om * t))
    Phi = 2 * np.mean(s.y[2] * np.exp(-0.5j * om * t))
    return om, Z, Phi


def test_coefficients_against_the_full_equations_normal_modes():
    w = 0.5
    xs, kaps, qs = [], [], []
    for sign in (1, -1):
        for a2 in (0.01, 0.02, 0.03, 0.04):
            om, Z, Phi = normal_mode(a2, sign)
            sig, nu = om - 1, om / 2 - w
            kap = -2 * nu / Z.real
            xs.append(sign * a2)
            kaps.append(kap)
            qs.append(-4 * sig * nu / (kap * abs(Phi)**2))
    kap0 = np.polyfit(xs, kaps, 2)[-1]
    q0 = np.polyfit(xs, qs, 2)[-1]
    assert kap0 == pytest.approx(coef12.kappa(w), rel=1e-3)
    assert q0 == pytest.approx(coef12.q(w), rel=1e-3)


# --------------------------------------------------------------------------- vector field

def random_flow(rng, n=None):
    size = n
    P = Params(w=0.5)
    return flow12.from_params(P, w=rng.uniform(0.42, 0.58, size), c1=rng.uniform(0, 0.03, size),
                  c2=rng.uniform(0, 0.03, size), sigma1=rng.uniform(-0.05, 0.05, size),
                  rx=rng.uniform(0, 3e-3, size),
                  f2=np.where(rng.uniform(size=size) < 0.5, 0.0, rng.uniform(0, 1e-3, size)))


def test_jacobian_kernel_and_rhs_agree():
    rng = np.random.default_rng(1)
    fl = random_flow(rng, 20).broadcast()
    y = rng.normal(scale=0.05, size=(20, 4))
    J = flow12.jacobian(y, fl)
    h = 1e-6
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        fd = (flow12.rhs(y + e, fl) - flow12.rhs(y - e, fl)) / (2 * h)
        np.testing.assert_allclose(J[..., :, k], fd, rtol=1e-7, atol=1e-12)
    out = np.empty(4)
    for i in range(3):
        one = fl.take(i)
        flow12.kernel(0.0, y[i], flow12.parameter_vector(one), out)
        np.testing.assert_allclose(out, flow12.rhs(y[i], one), rtol=1e-14, atol=1e-18)


def test_first_order_solution_round_trip():
    P = Params(w=0.5, c1=0.01, rx=1e-3, px=1.01, f1=1e-3, p1=1.7, ry=1e-3, py=3.0)
    ini = Initial(z=0.03, zdot=-0.01, phi=0.05, phidot=0.02)
    for t0 in (0.0, 3.7):
        y = model12.initial_state(P, ini, t0)
        back = model12.reconstruct(P, y, t0)
        np.testing.assert_allclose(back, [ini.z, ini.zdot, ini.phi, ini.phidot], atol=1e-14)


def test_check_refuses_what_the_model_does_not_describe():
    with pytest.raises(OutsideValidityError, match=r"params.w: got 0.3"):
        flow12.from_params(Params(w=0.3))
    with pytest.raises(OutsideValidityError, match=r"params.p2: .*non-autonomous"):
        flow12.from_params(Params(w=0.5, f2=1e-3, p2=0.52, px=1.0))
    flow12.from_params(Params(w=0.5, f2=1e-3, p2=0.505, px=1.01))     # p2 = px/2: accepted
    flow12.from_params(Params(w=0.5, f2=0.0, p2=0.9, px=1.01))        # no moment: p2 irrelevant
    flow12.from_params(Params(w=0.5, f1=1e-3, p1=1.02))     # near p1 = 1: warned about, not refused
    with pytest.raises(SceneError, match="coefficients"):
        flow12.from_params(Params(w=0.5), coefficients="paper")
    with pytest.raises(OutsideValidityError):
        flow12.from_params(Params(w=0.5), w=np.array([0.5, 0.7]))


# --------------------------------------------------------------------------- steady states

def test_closed_form_states_at_f2_zero():
    """f2 = 0: the trivial-swing state a1 = F1/|D| and the saturated pair at
    a1 = sqrt(4 nu^2 + c2^2)/|kappa| (closed forms of the slow flow, by hand)."""
    P = Params(w=0.5, c1=0.01, c2=0.01, rx=2e-3, px=1.01)
    fl = flow12.from_params(P)
    st = steady12.solve(fl)
    assert int(st.count) == 2     # the coupled state's mirror image (theta2 + pi) not listed
    D = np.hypot(0.01, 0.005)
    assert st.a1[0] == pytest.approx(fl.F1 / D, rel=1e-12) and st.a2[0] == 0
    nu = 1.01 / 2 - 0.5
    assert st.a1[1] == pytest.approx(np.sqrt(4 * nu**2 + 0.01**2) / 0.75, rel=1e-12)
    assert abs(st.theta2[1]) <= np.pi / 2
    mirror = np.array([st.a1[1] * np.cos(st.theta1[1]), st.a1[1] * np.sin(st.theta1[1]),
                       -st.a2[1] * np.cos(st.theta2[1]), -st.a2[1] * np.sin(st.theta2[1])])
    assert flow12.residual(mirror, fl) < 1e-12
    assert st.stable[1] and not st.stable[0]


def dense_scan(fl, bound=0.6, n=601):
    """Roots of the second fixed-point equation after eliminating Z1 with the first
    (Z1 = (q Z2^2 - F1/2) / D), found as grid cells of the Z2 plane where the real and the
    imaginary parts both change sign, refined by fsolve; returns Cartesian states."""
    D = fl.sigma1 - 0.5j * fl.c1
    if D == 0:
        return []

    def R(x, y):
        Z2 = x + 1j * y
        Z1 = (fl.q * Z2**2 - 0.5 * fl.F1) / D
        return (-(1j * fl.nu + 0.5 * fl.c2) * Z2 - 1j * fl.kappa * Z1 * np.conj(Z2)
                - 0.5j * fl.F2)

    g = np.linspace(-bound, bound, n)
    X, Y = np.meshgrid(g, g, indexing="ij")
    V = R(X, Y)
    out = []
    for part in (V.real, V.imag):
        s = np.sign(part)
        out.append((s[:-1, :-1] != s[1:, :-1]) | (s[:-1, :-1] != s[:-1, 1:])
                   | (s[:-1, :-1] != s[1:, 1:]))
    cells = np.argwhere(out[0] & out[1])
    states = []
    for i, j in cells:
        x0 = [0.5 * (g[i] + g[i + 1]), 0.5 * (g[j] + g[j + 1])]
        sol, info, ier, _ = fsolve(lambda v: [R(*v).real, R(*v).imag], x0, xtol=1e-14,
                                   full_output=True)
        if ier != 1 or abs(R(*sol)) > 1e-12 * (1 + abs(fl.F1) + abs(fl.F2)):
            continue
        Z2 = sol[0] + 1j * sol[1]
        Z1 = (fl.q * Z2**2 - 0.5 * fl.F1) / D
        states.append([2 * Z1.real, -2 * Z1.imag, 2 * Z2.real, -2 * Z2.imag])
    return states


def fsolve_states(fl, rng, n_start=80):
    out = []
    for _ in range(n_start):
        y0 = rng.uniform(-0.5, 0.5, 4) * rng.choice([0.02, 0.1, 1.0])
        y, info, ier, _ = fsolve(lambda y: flow12.rhs(y, fl), y0, xtol=1e-13, full_output=True)
        if ier == 1 and flow12.residual(y, fl) < 1e-9:
            out.append(y)
    return out


def listed(st):
    n = int(st.count)
    return np.stack([st.a1[:n] * np.cos(st.theta1[:n]), st.a1[:n] * np.sin(st.theta1[:n]),
                     st.a2[:n] * np.cos(st.theta2[:n]), st.a2[:n] * np.sin(st.theta2[:n])], -1)


@pytest.mark.slow
def test_complete_against_dense_scan_and_many_start_fsolve():
    rng = np.random.default_rng(12)
    fl_all = random_flow(rng, 24).broadcast()
    st_all = steady12.solve(fl_all)
    worst = 0.0
    for i in range(24):
        fl, st = fl_all.take(i), st_all.take(i)
        have = listed(st)
        assert np.all(st.residual[:int(st.count)] <= 1e-10)
        found = dense_scan(fl) + fsolve_states(fl, rng)
        for y in found:
            if np.hypot(y[2], y[3]) > 1.0:
                continue
            if fl.F2 == 0 and (y[2] < 0 or (y[2] == 0 and y[3] < 0)):
                y = np.array([y[0], y[1], -y[2], -y[3]])   # listed as its mirror image
            d = np.max(np.abs(have - y), axis=-1) if len(have) else np.array([np.inf])
            worst = max(worst, d.min())
            assert d.min() <= 1e-7 * (1 + np.max(np.abs(y))), (i, y, have)


def test_vectorised_equals_point_by_point():
    rng = np.random.default_rng(3)
    fl = random_flow(rng, 25).broadcast()
    st = steady12.solve(fl)
    for i in range(25):
        one = steady12.solve(fl.take(i))
        assert int(one.count) == int(st.count[i])
        n = int(one.count)
        np.testing.assert_allclose(one.a1[:n], st.a1[i, :n], rtol=1e-12)
        np.testing.assert_allclose(one.a2[:n], st.a2[i, :n], rtol=1e-12, atol=1e-15)


def test_stability_verdicts_agree_and_match_eigenvalues():
    rng = np.random.default_rng(5)
    fl = random_flow(rng, 60).broadcast()
    st = steady12.solve(fl)
    ok = np.isfinite(st.a1) & ~st.marginal
    assert np.array_equal(st.stable[ok], st.routh_hurwitz[ok])
    # eigenvalues recomputed from the Jacobian at the listed states
    y = np.stack([st.a1 * np.cos(st.theta1), st.a1 * np.sin(st.theta1),
                  st.a2 * np.cos(st.theta2), st.a2 * np.sin(st.theta2)], -1)
    flb = flow12.Flow(*(np.broadcast_to(np.asarray(getattr(fl, k))[:, None], st.a1.shape)
                   for k in flow12._FIELDS))
    r, s = np.nonzero(np.isfinite(st.a1))
    lam = np.linalg.eigvals(flow12.jacobian(y[r, s], flb.take((r, s))))
    np.testing.assert_allclose(np.max(lam.real, -1), st.max_real[r, s], atol=1e-12)


def test_degenerate_cases():
    # D = 0 (sigma1 = c1 = 0): Z2 = +-sqrt(F1/(2q))
    st = steady12.solve(flow12.from_params(Params(w=0.5, c2=0.01, rx=1e-3, px=1.0)))
    assert int(st.count) == 1     # and its mirror image
    assert st.a2[0] == pytest.approx(2 * np.sqrt(0.5 * 1e-3 / 2 / (3 / 16)), rel=1e-12)
    st = steady12.solve(flow12.from_params(Params(w=0.5, c2=0.01, rx=1e-3, px=1.0, f2=1e-4, p2=0.5)))
    assert int(st.count) == 2     # the moment breaks the mirror symmetry
    # no forcing, damped: only the rest state
    st = steady12.solve(flow12.from_params(Params(w=0.5, c1=0.01, c2=0.01, px=1.01)))
    assert int(st.count) == 1 and st.a1[0] == 0 and st.a2[0] == 0 and not st.continuum
    # no forcing or damping, sigma1 nu > 0: the circle of nonlinear normal modes
    # |Z2|^2 = -sigma1 nu / (kappa q), the swing's phase free
    st = steady12.solve(flow12.from_params(Params(w=0.5, px=1.02)))
    assert bool(st.continuum) and int(st.count) == 1 and st.a2[0] == 0
    st = steady12.solve(flow12.from_params(Params(w=0.5, c1=0.01, px=1.02)))
    assert not st.continuum


# --------------------------------------------------------------------------- full equations

def floquet_radius(P):
    """Spectral radius of the monodromy of the swing linearised about the exact trivial-swing
    solution z = Re(Zf exp(i px t)) of the full equations (parametric term included)."""
    w, c1, c2, rx, px = P.w, P.c1, P.c2, P.rx, P.px
    Zf = rx * px**2 / (1 - px**2 + 1j * c1 * px)

    def rhs(t, y):
        e = np.exp(1j * px * t)
        z, zd = (Zf * e).real, (1j * px * Zf * e).real
        L = 1 + z
        ph, phd = y[0::2], y[1::2]
        phdd = (-(c2 + 2 * L * zd) * phd - w**2 * L * ph - rx * px**2 * L * np.cos(px * t) * ph) / L**2
        out = np.empty_like(y)
        out[0::2], out[1::2] = phd, phdd
        return out

    s = solve_ivp(rhs, (0, 2 * np.pi / px), [1, 0, 0, 1], method="DOP853", rtol=1e-11, atol=1e-13)
    return np.max(np.abs(np.linalg.eigvals(s.y[:, -1].reshape(2, 2).T)))


#: (scene, tolerance on the relative threshold difference); measured 2.4e-4, 4.5e-2,
#: 1.5e-2, 1.1e-2: the slow flow's linear response rx px^2 / (2 |px - 1 - i c1/2|) differs
#: from the exact rx px^2 / |1 - px^2 + i c1 px| by O(sigma1), and the tongue's edge by O(nu).
THRESHOLD_CASES = [
    (dict(w=0.5, c1=0.02, c2=0.01, px=1.0), 2e-3),
    (dict(w=0.5, c1=0.02, c2=0.01, px=1.02), 0.06),
    (dict(w=0.49, c1=0.01, c2=0.01, px=0.99), 0.03),
    (dict(w=0.52, c1=0.01, c2=0.005, px=1.01), 0.03),
]


@pytest.mark.parametrize("base,tol", THRESHOLD_CASES)
def test_instability_threshold_against_floquet(base, tol):
    rx_slow = 2 * steady12.threshold_forcing(flow12.from_params(Params(**base))) / base["px"]**2
    rx_full = brentq(lambda rx: floquet_radius(Params(**base, rx=rx)) - 1,
                     0.5 * rx_slow, 2 * rx_slow, xtol=1e-13)
    assert abs(rx_slow / rx_full - 1) <= tol
    # the slow flow's own verdict: trivial state stable just below, unstable just above
    for f, stable in ((0.98, True), (1.02, False)):
        st = steady12.solve(flow12.from_params(Params(**base, rx=f * rx_slow)))
        k = int(np.nonzero(st.a2 == 0)[0][0])
        assert bool(st.stable[k]) is stable


def amplitudes_full(P, T=4000.0, window=40):
    from pendres.simulation import simulate
    tr = simulate(P, Initial(z=0.0, phi=0.01), TimeGrid(end=T, dt=0.05),
                  SolverOptions(rtol=1e-10, atol=1e-12))
    sel = tr.t >= T - window * 2 * np.pi / P.px * 2
    t = tr.t[sel]
    return (2 * abs(np.mean(tr.series["z"][sel] * np.exp(-1j * P.px * t))),
            2 * abs(np.mean(tr.series["phi"][sel] * np.exp(-0.5j * P.px * t))))


@pytest.mark.slow
def test_saturation_on_the_full_equations():
    """Above the threshold the spring's amplitude stays at the saturation value (full ODE:
    within 0.5 % from 2x to 8x the threshold forcing; measured 0.3 %) while the swing's grows;
    the slow flow's stable states agree with the full ODE to 1 % (measured 0.1 %)."""
    base = dict(w=0.5, c1=0.02, c2=0.01, px=1.0)
    thr = 2 * steady12.threshold_forcing(flow12.from_params(Params(**base)))
    sat = float(steady12.saturation_amplitude(flow12.from_params(Params(**base))))
    a1s, a2s = [], []
    for mult in (0.5, 2.0, 4.0, 8.0):
        P = Params(**base, rx=mult * thr)
        A1, A2 = amplitudes_full(P)
        st = steady12.solve(flow12.from_params(P))
        k = int(np.nonzero(st.stable)[0][0])
        assert A1 == pytest.approx(st.a1[k], rel=1e-2)
        assert A2 == pytest.approx(st.a2[k], rel=1e-2, abs=1e-5)
        a1s.append(A1)
        a2s.append(A2)
    assert a2s[0] < 1e-5 and a1s[0] < sat                       # below: swing at rest
    np.testing.assert_allclose(a1s[1:], sat, rtol=5e-3)        # above: a1 saturated ...
    assert a2s[1] < a2s[2] < a2s[3]                            # ... the swing grows
    assert a2s[3] > 2.5 * a2s[1]


@pytest.mark.slow
def test_modulation_error_on_the_exchange_scene():
    """E1, E2 of section 4 (every extremum) on configs/internal12_exchange.yaml, slow flow
    integrated by scipy from the first-order initial state: at most 0.02 (measured
    E1 = 0.0126, E2 = 0.0008)."""
    from pendres.metrics import modulation_error
    from pendres.simulation import simulate
    sc = read_scene("internal12_exchange.yaml")
    P, T, ini = Params(**sc["params"]), sc["time"]["end"], Initial(**sc["initial"])
    assert sc["model"] == flow12.NAME
    tr = simulate(P, ini, TimeGrid(end=T, samples=2), SolverOptions(rtol=1e-10, atol=1e-12),
                  Outputs(series=(), extrema=("z", "phi")))
    fl = flow12.from_params(P)
    s = solve_ivp(lambda t, y: flow12.rhs(y, fl), (0, T), model12.initial_state(P, ini, 0.0),
                  method="DOP853", rtol=1e-10, atol=1e-13, dense_output=True)
    E = []
    for j, name in ((0, "z"), (2, "phi")):
        et, ev = tr.extrema[name]
        Y = s.sol(et).T
        E.append(modulation_error(np.hypot(Y[:, j], Y[:, j + 1]), ev))
    assert E[0] <= 0.02 and E[1] <= 0.02, E


def read_scene(name):
    """The scene's YAML as a dict (read directly: the model key is the scene loader's)."""
    import yaml
    return yaml.safe_load((ROOT / "configs" / name).read_text())


def test_saturation_scene_shows_saturation():
    """configs/internal12_saturation.yaml: below the threshold a2 = 0 and a1 grows linearly;
    above, the stable states have a1 at the saturation value while a2 grows."""
    sc = read_scene("internal12_saturation.yaml")
    p = dict(sc["params"])
    sw = sc["sweep"]
    rx = np.linspace(sw["from"], sw["to"], sw["num"])
    fl = flow12.from_params(Params(**p), rx=rx)
    st = steady12.solve(fl)
    thr = 2 * steady12.threshold_forcing(fl.take(0)) / p["px"]**2
    sat = steady12.saturation_amplitude(fl.take(0))
    for i in (rx.size // 10, rx.size // 2, rx.size - 1):
        k = np.nonzero(st.stable[i])[0]
        assert k.size
        if rx[i] < 0.95 * thr:
            assert st.a2[i, k[0]] == 0 and st.a1[i, k[0]] == pytest.approx(fl.F1[i] / 0.01)
        elif rx[i] > 1.05 * thr:
            np.testing.assert_allclose(st.a1[i, k], sat, rtol=1e-10)
            assert np.all(st.a2[i, k] > 0)
    big = np.nonzero(rx > 1.05 * thr)[0]
    a2_top = np.array([np.nanmax(np.where(st.stable[i], st.a2[i], np.nan)) for i in big])
    assert np.all(np.diff(a2_top) > 0)


# --------------------------------------------------------------------------- resonances

def test_model_lists_its_resonances():
    assert set(model12.RESONANCE_KEYS) <= set(resonances.BY_KEY)
    assert set(model12.RESONANCE_KEYS) == set(resonances.COVERED_BY[flow12.NAME])


# --------------------------------------------------------------------------- through the CLI

def _cli(*args):
    import subprocess
    import sys
    env = subprocess_env()
    return subprocess.run([sys.executable, "-m", "pendres.cli.main", *args], capture_output=True,
                          text=True, env=env, cwd=ROOT)


@pytest.mark.slow
def test_cli_steady_sweep_and_modulate_run_the_model():
    import json
    r = _cli("steady", "configs/internal12_saturation.yaml", "--all-roots", "--format", "json")
    assert r.returncode == 0, r.stderr
    roots = json.loads(r.stdout)["roots"]
    assert {"a1", "a2", "theta1", "theta2", "stable"} <= set(roots[0])
    fl = flow12.from_params(Params(w=0.5, px=1.0, rx=0.001, c1=0.02, c2=0.01))
    sat = float(steady12.saturation_amplitude(fl))
    assert [x["stable"] for x in roots] == [False, True]
    assert roots[1]["a1"] == pytest.approx(sat, rel=1e-12)
    r = _cli("sweep", "configs/internal12_sweep.yaml", "--num", "201", "--format", "json", "-q")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert len(out["points"]) == 201 and out["folds"]
    r = _cli("modulate", "configs/internal12_exchange.yaml", "--compare", "--format", "json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["E1"] <= 0.02 and out["E2"] <= 0.02
    r = _cli("steady", "configs/internal12_sweep.yaml", "--set", "params.f2=0.001",
             "--set", "params.p2=0.7")
    assert r.returncode == 2 and r.stderr.startswith("Error: params.p2")
    assert r.stderr.count("\n") == 1


# --------------------------------------------------------------------------- branch points

def _bp_threshold(w, c1, c2, px):
    """rx where the trivial state a2 = 0 loses stability, from the Jacobian's swing block
    there (module doc's equations at Z2 = 0): det = c2^2/4 + nu^2 - kappa^2 a1^2/4 with the
    trivial a1 = F1 / |D|, F1 = rx px^2 / 2, |D| = sqrt(sigma1^2 + c1^2/4)."""
    sigma1, nu, kappa = px - 1, px / 2 - w, (w - 2) / 2
    a1 = np.sqrt(4 * nu**2 + c2**2) / abs(kappa)
    return 2 * a1 * np.hypot(sigma1, c1 / 2) / px**2


@pytest.mark.parametrize("base", [dict(w=0.5, c1=0.02, c2=0.01, px=1.0),
                                  dict(w=0.49, c1=0.01, c2=0.01, px=0.99)])
@pytest.mark.parametrize("num,reverse", [(401, False), (11, False), (41, True)])
def test_sweep_finds_the_branch_point_where_the_swing_leaves_a2_zero(base, num, reverse):
    """The coupled branch is born at the trivial one (a pitchfork whose mirror image is not
    listed): one branch point (BP), refined to rounding at the closed-form threshold, the
    trivial branch's stability change there, no folds, and the coupled branch's polyline
    starting at it."""
    from pendres import sweeps
    thr = _bp_threshold(**base)
    values = np.linspace(0.0, 7.5 * thr, num)
    s = sweeps.sweep(Params(**base, rx=1e-4), "derived", "rx", values[::-1] if reverse else values,
                     model="internal-1:2", refine=True)
    assert s.folds == () and len(s.branch_points) == 1
    bp = s.branch_points[0]
    assert bp.converged and bp.label == "BP" and bp.side == 1 and bp.a2 == 0
    assert bp.value == pytest.approx(thr, rel=1e-12)
    changes = [c for c in s.changes]
    assert [(c.kind, c.branch, c.other, c.stable_before, c.stable_after) for c in changes] == \
        [("branch-point", bp.parent, bp.child, True, False)]
    assert changes[0].value == bp.value
    lines = {tuple(np.round(line[0][[0, -1]], 15)) for line in s.polylines()}
    child = [line for line in s.polylines() if bp.value in (line[0][0], line[0][-1])
             and np.nanmax(line[2]) > 0]
    assert len(child) == 1 and len(lines) == 2
    v, a1, a2, st = child[0]
    end = 0 if v[0] == bp.value else -1
    assert a2[end] == 0 and a1[end] == pytest.approx(bp.a1) and st.all()      # born stable
