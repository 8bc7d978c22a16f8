"""Stability of invariant tori: Hill spectrum, Lyapunov exponents, stability changes.

References, each independent of pendres.torus.stability:
* the trivial torus z = phi = 0 (rx = f2 = 0): two damped linear oscillators,
  exponents -c/2 +- i sqrt(w0^2 - c^2/4) in closed form;
* the swing's parametric (Mathieu-type) resonance px = 2w on the exact periodic
  motion z = Re(Z e^{i px t}), phi = 0 (closed form; eq. (13) is linear there):
  Floquet multipliers of the monodromy matrix built by central differences of the
  flow map of the full equations integrated by scipy DOP853 (rtol 1e-12) with the
  test suite's own right-hand side (conftest.full_ode_rhs);
* a stable two-frequency torus of the Fig. 4 scene fitted to a settled full-ODE run:
  its decay rate measured from a perturbed scipy DOP853 run (rtol 1e-10);
* the Jacobian of (13)-(14) against central differences of ode.rhs.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import ROOT, full_ode_rhs
from pendres import ode
from pendres.params import Params
from pendres.torus import Torus, sampled
from pendres.torus import stability as S


def test_jacobian_matches_central_differences():
    p = Params(w=0.31, c1=0.013, c2=0.007, f1=0.01, p1=0.9, f2=0.004, p2=0.33,
               rx=0.02, px=0.97, ry=0.015, py=1.3)
    rng = np.random.default_rng(1)
    for _ in range(5):
        t = rng.uniform(0, 50)
        y = rng.uniform(-0.5, 0.5, 4)
        J = ode.jacobian(t, y, p)
        h = 1e-6  # central differences: error ~ h^2 |f'''| ~ 1e-12, rounding ~ 1e-10
        fd = np.stack([(ode.rhs(t, y + h * e, p) - ode.rhs(t, y - h * e, p)) / (2 * h)
                       for e in np.eye(4)], axis=1)
        assert np.max(np.abs(J - fd)) < 1e-8


def _trivial(m):
    p = Params(w=0.23, c1=0.02, c2=0.01, px=0.97, p2=0.21)
    shape = (5, 7)[:m]
    omega = [p.px, p.p2][:m]
    exact = np.array([complex(-p.c2 / 2, np.sqrt(p.w ** 2 - p.c2 ** 2 / 4)),
                      complex(-p.c2 / 2, -np.sqrt(p.w ** 2 - p.c2 ** 2 / 4)),
                      complex(-p.c1 / 2, np.sqrt(1 - p.c1 ** 2 / 4)),
                      complex(-p.c1 / 2, -np.sqrt(1 - p.c1 ** 2 / 4))])
    return Torus(omega=omega, values=np.zeros((2,) + shape), params=p), exact


@pytest.mark.parametrize("m", [1, 2])
def test_trivial_torus_has_the_closed_form_exponents(m):
    tor, exact = _trivial(m)
    st = S.floquet(tor, grid=None)
    # the representatives are the k = 0 members: the imaginary parts too are the closed form
    assert np.max(np.abs(np.sort_complex(st.exponents) - np.sort_complex(exact))) < 1e-12
    assert st.stable and abs(st.leading - (-0.005)) < 1e-12
    assert np.max(np.abs(st.centre)) < 1e-8 and abs(st.trace_defect) < 1e-12
    # the period map: imaginary parts only modulo the lattice; RK4 error ~ (2 pi / 400)^4
    mp = S.floquet(tor, method="map")
    assert mp.method == "map"
    assert np.max(np.abs(np.sort(mp.exponents.real) - np.sort(exact.real))) < 1e-8
    mult = np.exp(2 * np.pi / tor.omega[0] * np.array([mp.exponents, exact]))
    if m == 1:  # one base frequency: the multipliers themselves agree
        assert np.max(np.abs(np.sort_complex(mult[0]) - np.sort_complex(mult[1]))) < 1e-7


# --- the swing's parametric resonance px = 2w on the periodic spring motion ----------
W, PX, C1, C2 = 0.3, 0.6, 0.02, 0.003


def _mathieu(rx, base="px", m=1):
    """The exact periodic motion z = Re(Z e^{i px t}), phi = 0, as a torus."""
    p = Params(w=W, c1=C1, c2=C2, rx=rx, px=PX, p2=0.37)
    Z = rx * PX ** 2 / (1 - PX ** 2 + 1j * C1 * PX)
    if base == "px":       # theta = px t
        n, omega, harm = 9, [PX], 1
    else:                  # theta = (px/2) t, the internal-1:2 convention: z at harmonic 2
        n, omega, harm = 11, [PX / 2], 2
    th = 2 * np.pi * np.arange(n) / n
    z = (Z * np.exp(1j * harm * th)).real
    if m == 1:
        values = np.stack([z, 0 * z])
    else:                  # the same motion on a 2-torus that does not depend on theta_2
        values = np.stack([np.repeat(z[:, None], 7, 1), np.zeros((n, 7))])
        omega = omega + [p.p2]
    return Torus(omega=omega, values=values, params=p), Z


def _monodromy_exponents(rx):
    """Real parts log|mu| / T of the multipliers of the periodic motion (scipy reference)."""
    p = Params(w=W, c1=C1, c2=C2, rx=rx, px=PX)
    Z = rx * PX ** 2 / (1 - PX ** 2 + 1j * C1 * PX)
    y0 = np.array([Z.real, (1j * PX * Z).real, 0.0, 0.0])
    T = 2 * np.pi / PX
    f = full_ode_rhs(p)
    eps = 1e-5  # central differences of the flow map: error ~ eps^2 + rtol / eps ~ 1e-7
    cols = []
    for e in np.eye(4):
        ends = [solve_ivp(f, (0, T), y0 + s * eps * e, method="DOP853", rtol=1e-12,
                          atol=1e-14).y[:, -1] for s in (1, -1)]
        cols.append((ends[0] - ends[1]) / (2 * eps))
    mu = np.linalg.eigvals(np.stack(cols, axis=1))
    return np.sort(np.log(np.abs(mu)) / T)[::-1]


@pytest.mark.parametrize("rx", [0.002, 0.02])
def test_parametric_resonance_matches_the_monodromy_matrix(rx):
    ref = _monodromy_exponents(rx)
    for base, m in (("px", 1), ("half", 1), ("px", 2)):
        tor, _ = _mathieu(rx, base, m)
        for method in ("hill", "map"):
            st = S.floquet(tor, grid=None, method=method)
            got = np.sort(st.exponents.real)[::-1]
            # reference error ~1e-7 / T absolute; Hill spectrally exact, the map's RK4 ~1e-8
            assert np.max(np.abs(got - ref)) < 1e-6, (base, m, method, got, ref)
            assert st.stable == bool(ref[0] < 0)
    # the two sides of the tongue's edge: stable below, unstable above
    assert (ref[0] < 0) == (rx == 0.002)


def test_classify_change_on_the_parametric_resonance():
    below = {b: S.floquet(_mathieu(0.002, b)[0], grid=None) for b in ("px", "half")}
    above = {b: S.floquet(_mathieu(0.02, b)[0], grid=None) for b in ("px", "half")}
    # base frequency px: the swing answers at px/2, half the base frequency: doubling
    ch = S.classify_change(below["px"], above["px"])
    assert ch is not None and ch.kind == "period-doubling" and ch.gained == 1
    # base frequency px/2 (the internal-1:2 convention): a real exponent through zero
    ch = S.classify_change(below["half"], above["half"])
    assert ch is not None and ch.kind == "fold" and ch.gained == 1
    assert 0 < ch.fraction < 1
    assert S.classify_change(below["px"], below["px"]) is None


def _fake(exps, omega=(1.0, 0.23)):
    exps = np.array(exps, complex)
    return S.TorusStability(exponents=exps, leading=float(exps.real.max()),
                            stable=bool(exps.real.max() < 0), method="test",
                            omega=np.array(omega))


def test_classify_change_labels_a_complex_pair_as_torus():
    a = _fake([-0.001 + 0.3j, -0.001 - 0.3j, -0.002 + 1j, -0.002 - 1j])
    b = _fake([0.002 + 0.31j, 0.002 - 0.31j, -0.002 + 1j, -0.002 - 1j])
    ch = S.classify_change(a, b)
    assert ch.kind == "torus" and ch.gained == 2 and abs(ch.fraction - 1 / 3) < 1e-12
    assert S.classify_change(b, a).gained == -2
    c = _fake([0.001, -0.003, -0.002 + 1j, -0.002 - 1j])
    d = _fake([-0.001, -0.003, -0.002 + 1j, -0.002 - 1j])
    assert S.classify_change(d, c).kind == "fold"


def test_excitation_off_the_lattice_is_refused():
    p = Params(w=0.23, rx=0.002, px=0.995, f2=0.001, p2=0.2)
    tor = Torus(omega=[0.995, 0.21], values=np.zeros((2, 5, 5)), params=p)
    with pytest.raises(ValueError, match="not an integer combination"):
        S.floquet(tor)
    with pytest.raises(ValueError, match="params"):
        S.floquet(Torus(omega=[1.0], values=np.zeros((2, 5))))


def test_sampled_fit_recovers_a_trigonometric_polynomial():
    omega = np.array([0.995, 0.2])
    t = np.arange(0, 3000, 0.3)

    def u(t1, t2):
        return 0.1 + 0.3 * np.cos(t1 + 0.2) - 0.05 * np.sin(2 * t2 - t1) + 0.01 * np.cos(3 * t2)

    vals, res = sampled.fit(t, u(omega[0] * t, omega[1] * t)[None], omega, (5, 7))
    t1, t2 = np.meshgrid(2 * np.pi * np.arange(5) / 5, 2 * np.pi * np.arange(7) / 7, indexing="ij")
    assert np.max(np.abs(vals[0] - u(t1, t2))) < 1e-11 and res[0] < 1e-11


# --- a stable two-frequency torus of the Fig. 4 scene --------------------------------
@pytest.fixture(scope="module")
def fig4_torus():
    """The small stable state of the Fig. 3 point, settled by the full equations from the
    slow flow's state and fitted on the box |k1| <= 5, |k2| <= 10."""
    from pendres import models
    from pendres.config import load_scene
    from pendres.ode import Integrator
    sc = load_scene(ROOT / "configs" / "fig4.yaml")
    p = sc.params
    model = models.get(sc.model)
    st = model.solve(model.flow(p, sc.coefficients))
    k = next(i for i in range(int(st.count)) if st.stable[i])
    y0 = np.array(model.reconstruct(p, st.cartesian[k], 0.0))
    tt = np.arange(20000.0, 26000.0, 0.25)  # transients decay like exp(-0.001 t): ~2e-9 left
    run = Integrator(p, y0, 0.0, tt[-1], rtol=1e-11, atol=1e-13)
    Y, done = np.empty((tt.size, 4)), 0
    while not run.done:
        s, _ = run.run(tt[done:])
        Y[done:done + len(s)] = s
        done += len(s)
    omega = np.array([p.px, p.p2])
    vals, res = sampled.fit(tt, Y[:, [0, 2]].T, omega, (11, 21))
    # what is left: the box's truncation and the transient (~1e-8 measured); the exponents
    # move by ~|residual| / |amplitude| relative at most
    assert np.max(res) < 1e-6
    return Torus(omega=omega, values=vals, params=p)


def test_auto_grid_agrees_with_the_full_grid(fig4_torus):
    full = S.floquet(fig4_torus, grid=None)
    auto = S.floquet(fig4_torus)
    assert np.prod(auto.grid) < np.prod(full.grid)
    # both resolve the exponents to ~1e-9 relative (tail, Liouville); 1e-6 leaves room
    assert np.max(np.abs(auto.exponents - full.exponents)) < 1e-6 * abs(full.leading)
    assert full.stable and full.confidence > 1 - 1e-6
    assert abs(full.trace_defect) < 1e-6 * abs(np.sum(full.exponents.real))
    # the period map (exact along theta_1, Hill in theta_2 alone) agrees in the real parts
    mp = S.floquet(fig4_torus, method="map")
    assert np.max(np.abs(np.sort(mp.exponents.real) - np.sort(full.exponents.real))) \
        < 1e-6 * abs(full.leading)


@pytest.mark.slow
def test_hill_agrees_with_lyapunov_and_the_perturbed_decay(fig4_torus):
    tor = fig4_torus
    st = S.floquet(tor)
    re = np.sort(st.exponents.real)[::-1]
    # the gap between the two pairs is ~6e-4: alignment takes a few 1/gap, then the
    # slope's error is the bounded oscillation of log|R_ii| over the fitted last 1e4
    # (measured: 2e-4 relative at t_end = 4e4)
    ly = S.lyapunov(tor, t_end=20000.0)
    assert np.max(np.abs(ly / re - 1)) < 0.02, (ly, re)
    # Liouville: the exponents sum to the average trace
    assert abs(np.sum(ly) - np.sum(re)) < 1e-3 * abs(np.sum(re))
    # the decay of a perturbation along the leading mode, measured by scipy
    f = full_ode_rhs(tor.params)
    y0 = tor.state([0.0])[:, 0]
    dy = 1e-5 * st.modes[:, 0].real / np.linalg.norm(st.modes[:, 0].real)
    t = np.linspace(0.0, 1000.0, 2001)
    kw = dict(method="DOP853", rtol=1e-10, atol=1e-14, t_eval=t)
    a = solve_ivp(f, (0, t[-1]), y0, **kw).y
    b = solve_ivp(f, (0, t[-1]), y0 + dy, **kw).y
    dist = np.linalg.norm(b - a, axis=0)
    rate = np.polyfit(t[300:], np.log(dist[300:]), 1)[0]
    assert abs(rate / st.leading - 1) < 0.05, (rate, st.leading)


@pytest.mark.slow
def test_lyapunov_of_the_trivial_torus():
    tor, exact = _trivial(2)
    ly = S.lyapunov(tor, t_end=4000.0)
    assert np.max(np.abs(ly - np.array([-0.005, -0.005, -0.01, -0.01]))) < 0.02 * 0.005
    # the unstable parametric resonance: a positive exponent, as the monodromy says
    tor, _ = _mathieu(0.02)
    ly = S.lyapunov(tor, t_end=4000.0)
    ref = _monodromy_exponents(0.02)
    assert ly[0] > 0 and abs(ly[0] / ref[0] - 1) < 0.02
