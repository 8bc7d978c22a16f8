"""The primary model at second order (``order: 2``): coefficients against the full equations,
the field's consistency, the continued steady states, the guard and the scene key.

The quintic coefficients are checked as the cubic ones are in ``test_frequency_shifts.py``:
against frequencies of free vibrations of the full equations (13)-(14), integrated by scipy's
DOP853 at rtol 1e-12 from the right-hand side written there (independent of pendres):

* the swing's periodic orbit (z slaved): its frequency against its *fundamental* amplitude
  (the slow flow's a2 is the amplitude of the p2 component, not the turning point), by a
  Fourier projection of the orbit sampled on 4096 points;
* a vanishing swing while z = a1 cos(tau) (an exact solution): its Floquet frequency.

The second order must leave an error that is much smaller than the first order's and that
scales with the next power of the amplitude (a^6 for the frequency, against a^4 at order 1).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.integrate import solve_ivp

from pendres import models
from pendres.cli.main import cli
from pendres.config import load_scene
from pendres.models import secondorder
from pendres.models.primary import coefficients2 as c2
from pendres.models.primary import second
from pendres.params import Initial, Params

from conftest import ROOT
from test_frequency_shifts import ATOL, RTOL, free_rhs, swing_floquet_frequency, swing_orbit

FIG3 = str(ROOT / "configs" / "fig3.yaml")


def _coefficient(j, k, exps, w):
    """Imaginary part of the field coefficient of the term (j, k, exps) at w (a frequency shift)."""
    K = c2.field_coefficients(w, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for m, t in enumerate(c2.FIELD_TERMS):
        if t[0] == j and t[1] == k and tuple(t[2:]) == exps:
            return complex(K[m]).imag
    raise KeyError((j, k, exps))


def _fundamental(a, w):
    """(fundamental amplitude of phi, frequency) of the swing's periodic orbit of turning point a."""
    z0, T = swing_orbit(a, w)
    sol = solve_ivp(free_rhs, (0, T), [z0, 0, a, 0], method="DOP853", rtol=RTOL, atol=ATOL,
                    args=(w,), dense_output=True)
    t = np.linspace(0, T, 4097)[:-1]
    return 2 * abs(np.mean(sol.sol(t)[2] * np.exp(-2j * np.pi * t / T))), 2 * np.pi / T


@pytest.mark.parametrize("w", (0.23, 0.4))
def test_swing_frequency_error_drops_to_the_next_order(w):
    gamma = _coefficient(1, 2, (0, 0, 2, 1), w)
    gamma2 = _coefficient(1, 4, (0, 0, 3, 2), w)
    errors = []
    for A in (0.1, 0.2):
        a, exact = _fundamental(A, w)
        e1 = abs(w - gamma * a**2 - exact)
        e2 = abs(w - gamma * a**2 - gamma2 * a**4 - exact)
        assert e2 < 0.2 * e1, (A, e1, e2)
        errors.append((a, e1, e2))
    (a, e1, e2), (b, f1, f2) = errors
    # measured: order 1 ~ a^4 (factor 16 for twice the amplitude), order 2 ~ a^6 (64)
    assert 10 < f1 / e1 < 24
    assert 35 < f2 / e2 < 110


def test_swing_frequency_under_the_z_mode_drops_to_the_next_order():
    w = 0.3
    beta = _coefficient(1, 2, (1, 1, 1, 0), w)
    beta2 = _coefficient(1, 4, (2, 2, 1, 0), w)
    out = []
    for a1 in (0.05, 0.1):
        exact = swing_floquet_frequency(a1, w)
        e1 = abs(w - beta * a1**2 - exact)
        e2 = abs(w - beta * a1**2 - beta2 * a1**4 - exact)
        assert e2 < 0.1 * e1, (a1, e1, e2)
        out.append((e1, e2))
    assert 10 < out[1][0] / out[0][0] < 24 and 35 < out[1][1] / out[0][1] < 110


def _flow(**over):
    p = Params(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002, px=0.995, p2=0.2)
    return p, models.get("primary", 2).flow(p, "derived", **over)


def test_kernel_and_jacobian_are_the_field():
    p, fl = _flow()
    rng = np.random.default_rng(1)
    y = rng.normal(scale=0.2, size=(5, 4))
    f = second.rhs(y, fl)
    out = np.empty(4)
    pv = second.parameter_vector(fl)
    for k in range(5):
        second.slow_rhs2(0.0, y[k], pv, out)
        np.testing.assert_allclose(out, f[k], rtol=1e-12, atol=1e-15)
    # Jacobian against central differences (step 1e-6: truncation ~1e-12, rounding ~1e-10)
    J = second.jacobian(y, fl)
    h = 1e-6
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        fd = (second.rhs(y + e, fl) - second.rhs(y - e, fl)) / (2 * h)
        np.testing.assert_allclose(J[..., i], fd, rtol=1e-6, atol=1e-9)


def test_first_order_part_of_the_series_is_44_47():
    """The k <= 2 terms are (44)-(47) of the ``derived`` set, with its F1 = rx px^2/(1 + px),
    F2 = f2/(w + p2): the forcing's exact frequency dependence (``derive_slowflow.forcing2``)."""
    p, fl = _flow()
    y = np.array([0.1, -0.05, 0.2, 0.03])
    low, _ = second.parts(y, fl)
    ref = second._slowflow.rhs_cartesian(y, fl.first())
    np.testing.assert_allclose(low, ref, rtol=1e-12, atol=1e-16)


def _term_sum(y, K):
    """Reference field: dZ_j of one state y (4,) as the plain sum over FIELD_TERMS of
    K_m Z1^p1 conj(Z1)^q1 Z2^p2 conj(Z2)^q2 (Python complex arithmetic, term by term,
    independent of the solver's bilinear forms), with its Jacobian (2, 4), the sums of
    |terms| (2,) of each equation and those of the Jacobian's entries (2, 4); ``K`` (T,) the
    field coefficients of one parameter point."""
    Z1, Z2 = complex(y[0], y[1]), complex(y[2], y[3])
    B1, B2 = Z1.conjugate(), Z2.conjugate()
    dZ, J = np.zeros(2, complex), np.zeros((2, 4), complex)
    size, Jsize = np.zeros(2), np.zeros((2, 4))
    for Km, (j, _, p1, q1, p2, q2) in zip(K, c2.FIELD_TERMS):
        M1, M2 = Z1**p1 * B1**q1, Z2**p2 * B2**q2
        d1z = p1 * Z1 ** max(p1 - 1, 0) * B1**q1          # d M1 / d Z1
        d1b = q1 * Z1**p1 * B1 ** max(q1 - 1, 0)          # d M1 / d conj Z1
        d2z = p2 * Z2 ** max(p2 - 1, 0) * B2**q2
        d2b = q2 * Z2**p2 * B2 ** max(q2 - 1, 0)
        dZ[j] += Km * M1 * M2
        size[j] += abs(Km * M1 * M2)
        dterm = Km * np.array([(d1z + d1b) * M2, 1j * (d1z - d1b) * M2,
                               M1 * (d2z + d2b), M1 * 1j * (d2z - d2b)])
        J[j] += dterm
        Jsize[j] += np.abs(dterm)
    return dZ, J, size, Jsize


def test_bilinear_forms_are_the_sum_of_the_terms():
    """rhs, Jacobian and the homotopy's field of the solver (the bilinear forms built once per
    solve) against the term-by-term sum (:func:`_term_sum`) over parameter rows (a flat flow,
    as ``solve`` builds it, with its cached forms) and lam in [0, 1]. Tolerance: the sums
    cancel (the forced equations' terms nearly balance near a root), so the error is bounded
    by a few T eps times the sum of |terms| of each equation, not by |rhs|."""
    p = Params(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002, px=0.995, p2=0.2)
    m2 = models.get("primary", 2)
    sig = np.linspace(-0.1, 0.04, 6)
    fl = m2.flow(p, "derived", sigma2=sig)
    flat = second.SecondOrderFlow(*(np.array(getattr(fl.broadcast(), f)) for f in second._PARAMS))
    cached = second.SecondOrderFlow(*(getattr(flat, f) for f in second._PARAMS),
                                    lam0=flat.first(),
                                    forms=second.forms(flat))
    rng = np.random.default_rng(7)
    y = rng.normal(scale=0.4, size=(sig.size, 4))
    lam = rng.uniform(size=sig.size)
    lam[0], lam[1] = 0.0, 1.0
    K = flat.field_coefficients()
    first = second._slowflow.rhs_cartesian(y, flat.first())
    first_J = second._slowflow.jacobian_cartesian(y, flat.first())
    f, res, J = second.evaluate(y, cached, lam, jacobian=True)
    tol = 64 * len(c2.FIELD_TERMS) * np.finfo(float).eps
    for n in range(sig.size):
        dZ, dJ, size, Jsize = _term_sum(y[n], K[n])
        ref = second._real(dZ)
        ref_J = second._real_jacobian(dJ)
        scale = np.repeat(size, 2)
        assert np.all(np.abs(second.rhs(y[n], flat.take(n)) - ref) <= tol * scale)
        # the homotopy: (44)-(47) + lam (series - (44)-(47))
        hom = first[n] + lam[n] * (ref - first[n])
        assert np.all(np.abs(f[n] - hom) <= tol * (scale + np.abs(first[n])))
        hom_J = first_J[n] + lam[n] * (ref_J - first_J[n])
        jscale = np.repeat(Jsize, 2, axis=0) + np.abs(first_J[n])
        assert np.all(np.abs(J[n] - hom_J) <= tol * jscale)
        # the scaled residual: |rhs_i| over (44)-(47)'s and the series' sums of |terms|
        s1 = second._scale1(y[n], flat.first().take(n))
        np.testing.assert_allclose(res[n], np.max(np.abs(f[n]) / (s1 + scale)), rtol=1e-12)


def test_states_found_are_roots_of_the_term_sum():
    """The states of a solve over Fig. 5's range (the first-order states continued) are roots
    of the term-by-term field (:func:`_term_sum`, independent of the solver's evaluation):
    scipy's ``root`` polishes each near the solver's state at a tighter tolerance (xtol 1e-14),
    and the two agree to what the conditioning allows, the Newton-step size J^-1 f of the
    solver's state in the reference field (times 10, plus rounding of the state)."""
    from scipy.optimize import root

    p = Params(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002, px=0.995, p2=0.2)
    m2 = models.get("primary", 2)
    sig = np.linspace(-0.1, 0.04, 15)
    fl = m2.flow(p, "derived", sigma2=sig)
    st = m2.solve(fl)
    K = fl.field_coefficients()
    y = st.cartesian
    checked = 0
    for n, k in zip(*np.nonzero(np.isfinite(st.a1))):
        def F(x):
            return second._real(_term_sum(x, K[n])[0])

        def dF(x):
            return second._real_jacobian(_term_sum(x, K[n])[1])

        y0 = y[n, k]
        dZ, _, size, _ = _term_sum(y0, K[n])
        f0 = second._real(dZ)
        # the solver's acceptance (RESIDUAL_TOL) holds in the reference field
        s1 = second._scale1(y0, fl.take(n).first())
        assert np.max(np.abs(f0) / (s1 + np.repeat(size, 2))) <= models.base.RESIDUAL_TOL
        # polished in the reference field: from a point displaced by 1e-6 (so that scipy
        # has to find the root, not stop at the start) to xtol 1e-14
        sol = root(F, y0 * (1 + 1e-6), jac=dF, method="hybr", options={"xtol": 1e-14})
        assert np.max(np.abs(F(sol.x)) / (s1 + np.repeat(size, 2))) <= 1e-13, (n, k, sol.message)
        newton = np.linalg.solve(dF(y0), f0)
        bound = 10 * np.max(np.abs(newton)) + 1e-13 * (1 + np.max(np.abs(y0)))
        assert np.max(np.abs(sol.x - y0)) <= bound, (n, k, sol.x - y0, bound)
        checked += 1
    assert checked >= sig.size        # one to three states per value over Fig. 5's range


@pytest.mark.parametrize("sigma", (-0.1, -0.05, 0.04, 0.1))
def test_linear_forced_response_is_exact_to_the_damping_squared(sigma):
    """Tiny forcing (nonlinear terms below 1e-9 relative): the second-order state against the
    closed-form response of the linear oscillators phi'' + c2 phi' + w^2 phi = f2 cos(p2 tau)
    and z'' + c1 z' + z = rx px^2 cos(px tau).  The flow carries the damping's corrections to
    c^2, so what remains is of higher order in c (checked: ten times c, a hundred times the
    error); a forcing amplitude expanded in the detuning would leave (sigma/2w)^3 (1e-2 for
    the swing at sigma = -0.1), (sigma1/2)^4 (6e-6 for the spring at sigma1 = 0.1)."""
    m2 = models.get("primary", 2)
    w, c1 = 0.23, 0.002
    errors = {}
    for c2 in (0.003, 0.03):
        p2 = w + sigma
        p = Params(w=w, f2=1e-6, c1=c1, c2=c2, rx=0.0, px=0.995, p2=p2)
        st = m2.solve(m2.flow(p, "derived"))
        assert int(st.count) == 1
        exact = 1e-6 / abs(w * w - p2 * p2 + 1j * c2 * p2)
        errors[c2] = abs(st.a2[0] - exact) / exact
    assert errors[0.003] < (0.003 / w) ** 2, errors
    assert 60 < errors[0.03] / errors[0.003] < 180, errors
    px = 1.0 + sigma
    p = Params(w=w, f2=0.0, c1=c1, c2=0.003, rx=1e-6, px=px, p2=w - 0.05)
    st = m2.solve(m2.flow(p, "derived"))
    exact = 1e-6 * px**2 / abs(1 - px**2 + 1j * c1 * px)
    assert abs(st.a1[0] - exact) / exact < c1**2, (st.a1[0], exact)


def test_continued_states_are_roots_and_the_guard_flags_the_large_one():
    p, fl = _flow()
    st = models.get("primary", 2).solve(fl)
    n = int(st.count)
    assert n >= 2
    y = st.cartesian[:n]
    assert np.all(second.residual(y, fl) <= 1e-10)
    # the state of Fig. 3 (a2 ~ 0.06): second-order terms ~1 % of the first-order ones
    assert st.correction[0] < 0.05 and not st.spurious[0] and st.valid[0]
    # the large-swing state (a2 ~ 1.3 rad): the quintic terms are as large as the cubic ones
    big = np.nonzero(st.a2[:n] > 1.0)[0]
    assert big.size and np.all(st.spurious[big]) and not np.any(st.valid[big])
    assert np.all(st.correction[big] > secondorder.SPURIOUS_RATIO)
    assert "continued" in st.note


def test_reconstruct_and_initial_state_invert_each_other():
    p, fl = _flow()
    m = models.get("primary", 2)
    y = np.array([0.15, 0.02, 0.05, -0.01])
    z, zd, ph, phd = (float(x) for x in m.reconstruct(p, y, 3.0))
    back = m.initial_state(p, Initial(z=z, zdot=zd, phi=ph, phidot=phd), t0=3.0)
    np.testing.assert_allclose(back, y, rtol=0, atol=1e-10)
    # and the harmonics are second order: small against the first-order motion
    h = second.harmonics(p, y, 3.0)
    assert abs(h[0]) < 0.02 * np.hypot(y[0], y[1]) + 0.01 and abs(h[2]) < 0.01


def test_scene_key_order():
    r = CliRunner().invoke(cli, ["steady", FIG3, "--set", "order=2", "--all-roots", "--format", "json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["order"] == 2 and "continued" in d["note"]
    assert all("spurious" in x and "correction" in x for x in d["roots"])
    assert any(x["spurious"] for x in d["roots"])
    for bad, word in (("order=3", "order: got 3"), ("order=two", "order: got 'two'"),
                      ("order=true", "order: got True")):
        r = CliRunner().invoke(cli, ["steady", FIG3, "--set", bad])
        assert r.exit_code == 2 and "Traceback" not in r.output, r.output
        assert len(r.output.strip().splitlines()) == 1 and word in r.output, r.output
    r = CliRunner().invoke(cli, ["steady", FIG3, "--set", "order=2", "--set", "coefficients=paper"])
    assert r.exit_code == 2 and "coefficients: got 'paper'" in r.output, r.output
    assert load_scene(FIG3).order == 1   # default: the paper's method


def test_hdf5_carries_the_guard(tmp_path):
    from pendres import io_hdf5
    out = tmp_path / "s.h5"
    r = CliRunner().invoke(cli, ["steady", FIG3, "--set", "order=2", "--all-roots", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert "SPURIOUS" in r.output and "continued" in r.output
    d = io_hdf5.read(out)
    st = models.get("primary", 2).solve(models.get("primary", 2).flow(load_scene(FIG3).params))
    n = int(st.count)
    np.testing.assert_array_equal(np.asarray(d["spurious"]), st.spurious[:n].astype(np.int8))
    np.testing.assert_allclose(np.asarray(d["correction"]), st.correction[:n], rtol=1e-12)
    assert d["attrs"]["order"] == 2


@pytest.mark.slow
def test_generated_module_is_the_derivation(derivation):
    """models/primary/coefficients2.py is exactly what ``derive_slowflow.py --order 2 --write``
    writes (the derivation takes about 5 s)."""
    text = (ROOT / "src" / "pendres" / "models" / "primary" / "coefficients2.py").read_text()
    assert text == derivation.primary2_module(5)


def test_figure_titles_and_refusals_name_the_order():
    """A figure of an order-2 scene says so in its title; a figure the order-2 model lacks is
    refused naming the order (the Fig. 3 curves are the first order's)."""
    from pendres.cli.common import model_figure, plot_title
    from pendres.errors import SceneError
    fig5 = str(ROOT / "configs" / "fig5.yaml")
    assert plot_title(load_scene(fig5, ["order=2"])).endswith("(derived coefficients, order 2)")
    assert plot_title(load_scene(fig5)).endswith("(derived coefficients)")
    with pytest.raises(SceneError, match="primary at order 2"):
        model_figure(load_scene(fig5, ["order=2"]), "steady", "--plot", "x.png")
