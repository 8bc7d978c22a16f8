"""The compiled Runge-Kutta integrator against independent references.

References: scipy's ``solve_ivp`` (DOP853, rtol 1e-12, atol 1e-14) on the
NumPy right-hand side of conftest (written from eqs. (13)-(14), not from the
kernel), and the closed-form solution of the linear special case
z'' + c1 z' + z = f1 cos(p1 t) (phi = 0, rx = ry = f2 = 0).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from pendres import integrate as ig, ode
from pendres import simulation as sim_mod
from pendres.params import SERIES, Initial, Outputs, Params, SolverOptions, TimeGrid
from pendres.simulation import simulate

# --- the linear special case, solved in closed form ---------------------------
LIN = Params(w=0.7, c1=0.05, f1=0.3, p1=1.3)
LIN_Y0 = (0.1, -0.2, 0.0, 0.0)


def linear_exact(t, c1=LIN.c1, f1=LIN.f1, p1=LIN.p1, z0=LIN_Y0[0], v0=LIN_Y0[1]):
    """z, z' of z'' + c1 z' + z = f1 cos(p1 t), z(0) = z0, z'(0) = v0 (c1 < 2)."""
    d = (1 - p1 ** 2) ** 2 + (c1 * p1) ** 2
    a, b = f1 * (1 - p1 ** 2) / d, f1 * c1 * p1 / d          # steady forced response
    wd = np.sqrt(1 - c1 ** 2 / 4)
    k1 = z0 - a
    k2 = (v0 - p1 * b + c1 / 2 * k1) / wd
    e = np.exp(-c1 * t / 2)
    hom = k1 * np.cos(wd * t) + k2 * np.sin(wd * t)
    z = a * np.cos(p1 * t) + b * np.sin(p1 * t) + e * hom
    zd = (-a * p1 * np.sin(p1 * t) + b * p1 * np.cos(p1 * t)
          + e * (-c1 / 2 * hom + wd * (-k1 * np.sin(wd * t) + k2 * np.cos(wd * t))))
    return z, zd


def run(params, y0, end, dt=0.1, rtol=1e-10, atol=1e-13, method="dop853", series=SERIES,
        extrema=()):
    return simulate(params, Initial(*y0), TimeGrid(end=end, dt=dt),
                    SolverOptions(rtol=rtol, atol=atol, method=method),
                    Outputs(series=series, extrema=extrema))


def test_tables_are_scipys_and_consistent():
    import scipy.integrate._ivp.dop853_coefficients as d
    from scipy.integrate._ivp.rk import RK45

    from pendres.tableaus import DOP853, DOPRI5
    for mine, theirs in ((DOP853.A, d.A), (DOP853.b, d.B), (DOP853.c, d.C),
                         (DOP853.error[1], d.E3), (DOP853.error[0], d.E5), (DOP853.dense, d.D),
                         (DOPRI5.A, RK45.A), (DOPRI5.b, RK45.B), (DOPRI5.c, RK45.C),
                         (DOPRI5.error, RK45.E), (DOPRI5.dense, RK45.P)):
        np.testing.assert_array_equal(mine, theirs)
    # row sums of A are the nodes C; the weights sum to one
    np.testing.assert_allclose(DOP853.A.sum(axis=1), DOP853.c, atol=1e-14)
    np.testing.assert_allclose(DOPRI5.A.sum(axis=1), DOPRI5.c, atol=1e-15)
    assert abs(DOP853.b.sum() - 1) < 1e-14 and abs(DOPRI5.b.sum() - 1) < 1e-15


def test_same_step_sequence_as_scipy(fig2_params, reference_rhs):
    """Same tables, same controller, same initial step: same steps, same nfev."""
    y0, end = (0.01, 0.0, 0.05, 0.0), 200.0
    ref = solve_ivp(reference_rhs(fig2_params), (0, end), y0, method="DOP853", rtol=1e-9, atol=1e-12)
    tr = run(fig2_params, y0, end, rtol=1e-9, atol=1e-12, series=())
    assert tr.stats["steps"] == len(ref.t) - 1
    assert tr.stats["nfev"] == ref.nfev
    # differences are rounding only (the kernel groups terms differently)
    np.testing.assert_allclose(tr.final, ref.y[:, -1], rtol=0, atol=1e-12)


@pytest.mark.parametrize("method, scipy_method", [("dop853", "DOP853"), ("dopri5", "RK45")])
def test_samples_are_the_dense_output_of_scipys_steps(method, scipy_method, fig2_params,
                                                      reference_rhs):
    """The samples (and hence the extrema, located on the same interpolant) are each step's
    dense output: scipy's interpolant of the same steps (``dense_output=True``, evaluated at
    the grid) agrees to rounding. Every sample falls inside a step here (dt 0.05 is far below
    the steps), so the interpolant, not the step end, is what is compared."""
    y0, end = (0.01, 0.0, 0.05, 0.0), 200.0
    ref = solve_ivp(reference_rhs(fig2_params), (0, end), y0, method=scipy_method, rtol=1e-9,
                    atol=1e-12, dense_output=True)
    tr = run(fig2_params, y0, end, dt=0.05, rtol=1e-9, atol=1e-12, method=method)
    assert tr.stats["steps"] == len(ref.t) - 1 and tr.stats["nfev"] == ref.nfev
    got = np.stack([tr.series[k] for k in SERIES])
    # the step states differ by rounding only (the test above: 1e-12 at the end), grown over
    # ~2000 (dop853) / ~7700 (dopri5) steps; the interpolant adds a few roundings of the stage
    # sums, over states of size <= 0.14 (measured: 2.7e-13 and 6e-14, also under X86_V4 off)
    np.testing.assert_allclose(got, ref.sol(tr.t), rtol=0, atol=1e-12)


SCENES = {
    # configs/fig2.yaml parameters, small start off rest, ~50 periods of z
    "fig2": (None, (0.01, 0.0, 0.05, 0.0), 300.0),
    # large amplitudes: z0 = 0.3, phi0 = 1.2 rad (strongly nonlinear pendulum)
    "large": (None, (0.3, 0.0, 1.2, 0.1), 60.0),
    # ry/py excitation alone, py = w (resonance of the pendulum)
    "ry": (Params(w=0.5, c1=0.01, c2=0.01, ry=0.05, py=0.5), (0.0, 0.0, 0.0, 0.0), 200.0),
}


@pytest.mark.parametrize("name", list(SCENES))
def test_accuracy_against_scipy_reference(name, fig2_params, reference_rhs):
    params, y0, end = SCENES[name]
    params = params or fig2_params
    rtol, atol = 1e-10, 1e-13
    tr = run(params, y0, end, rtol=rtol, atol=atol)
    ref = solve_ivp(reference_rhs(params), (0, end), y0, method="DOP853", rtol=1e-12, atol=1e-14,
                    t_eval=tr.t)
    assert tr.complete and ref.success
    got = np.stack([tr.series[k] for k in SERIES])
    err = np.abs(got - ref.y).max(axis=1)
    # global error over tens of periods, in units of the tolerance applied to
    # each component's size; tolerance proportionality keeps it O(10)
    units = err / (atol + rtol * np.abs(ref.y).max(axis=1))
    assert units.max() < 100, units  # measured: 0.6 (fig2), 0.8 (large), 37 (ry)


def test_linear_case_matches_closed_form():
    rtol, atol = 1e-10, 1e-12
    tr = run(LIN, LIN_Y0, 60.0, dt=0.01, rtol=rtol, atol=atol)
    z, zd = linear_exact(tr.t)
    np.testing.assert_array_equal(tr.series["phi"], 0.0)
    np.testing.assert_array_equal(tr.series["phidot"], 0.0)
    # over ~10 periods the global error stays within 100 tolerance units
    # (measured: about 40 for dop853) at every sample
    assert np.max(np.abs(tr.series["z"] - z) / (atol + rtol * np.abs(z))) < 100
    assert np.max(np.abs(tr.series["zdot"] - zd) / (atol + rtol * np.abs(zd))) < 100


@pytest.mark.parametrize("method,order,bound", [("dop853", 8, 100), ("dopri5", 5, 300)])
def test_error_falls_at_the_method_order(method, order, bound):
    """log(max error) against log(number of steps) has slope -order (fit over
    rtol 1e-6 ... 1e-11, atol = rtol / 100, linear case on [0, 60]); and at each
    tolerance the error stays within ``bound`` tolerance units (measured:
    slopes -8.2 and -5.0, at most 45 and 129 units)."""
    steps, errors = [], []
    for rtol in 10.0 ** -np.arange(6, 12):
        atol = rtol / 100
        tr = run(LIN, LIN_Y0, 60.0, dt=0.05, rtol=rtol, atol=atol, method=method, series=("z",))
        z, _ = linear_exact(tr.t)
        err = np.abs(tr.series["z"] - z)
        assert np.max(err / (atol + rtol * np.abs(z))) < bound
        steps.append(tr.stats["steps"])
        errors.append(err.max())
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert -order - 1 < slope < -order + 1, slope


def exact_extrema(end):
    """Zeros of the exact z' on (0, end), bracketed on a fine grid, then brentq."""
    t = np.linspace(0, end, 200_001)[1:]
    _, zd = linear_exact(t)
    idx = np.nonzero(np.sign(zd[:-1]) != np.sign(zd[1:]))[0]
    times = np.array([brentq(lambda s: linear_exact(s)[1], t[i], t[i + 1], xtol=1e-15) for i in idx])
    return times, linear_exact(times)[0]


@pytest.mark.parametrize("method,tol_t", [("dop853", 1e-9), ("dopri5", 1e-9)])
def test_extrema_match_exact_solution(method, tol_t):
    end = 60.0
    tr = run(LIN, LIN_Y0, end, rtol=1e-10, atol=1e-12, method=method, series=(), extrema=("z",))
    assert "phi" not in tr.extrema
    et, ev = tr.extrema["z"]
    want_t, want_v = exact_extrema(end)
    assert len(et) == len(want_t) > 15
    # measured: times within 8e-11 (dop853) and 2e-10 (dopri5), values within 1.1e-10
    np.testing.assert_allclose(et, want_t, rtol=0, atol=tol_t)
    # z is flat at an extremum, so its value is far more accurate than its time
    np.testing.assert_allclose(ev, want_v, rtol=0, atol=1e-9)


def test_extrema_nonlinear_against_brute_force(fig2_params, reference_rhs):
    """z and phi extrema of the Fig. 2 system vs the reference's dense output,
    sampled every 1e-3 and refined with brentq."""
    y0, end = (0.01, 0.0, 0.05, 0.0), 150.0
    tr = run(fig2_params, y0, end, series=(), extrema=("z", "phi"))
    ref = solve_ivp(reference_rhs(fig2_params), (0, end), y0, method="DOP853", rtol=1e-12,
                    atol=1e-14, dense_output=True)
    t = np.linspace(0, end, 150_001)
    Y = ref.sol(t)
    for name, iv in (("z", 1), ("phi", 3)):
        v = Y[iv]
        idx = np.nonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)[0]
        times = np.array([brentq(lambda s: ref.sol(s)[iv], t[i], t[i + 1], xtol=1e-14) for i in idx])
        values = ref.sol(times)[iv - 1]
        et, ev = tr.extrema[name]
        assert len(et) == len(times), name
        # measured: times within 5e-11, values within 2e-12
        np.testing.assert_allclose(et, times, rtol=0, atol=1e-9)
        np.testing.assert_allclose(ev, values, rtol=0, atol=1e-11)


def test_start_at_rest_is_not_an_extremum():
    # zdot(0) = 0 with z'' > 0: the start is the boundary, not a local extremum
    tr = run(LIN, (0.0, 0.0, 0.0, 0.0), 20.0, series=(), extrema=("z", "phi"))
    assert tr.extrema["z"][0][0] > 1.0
    assert len(tr.extrema["phi"][0]) == 0  # phi stays exactly 0: no extrema


def test_chunked_run_is_identical_to_one_chunk(monkeypatch, fig2_params):
    """Splitting the run into many kernel calls changes nothing (resumable state)."""
    y0, end = (0.01, 0.0, 0.05, 0.0), 100.0
    whole = run(fig2_params, y0, end, dt=0.05, extrema=("z", "phi"))
    monkeypatch.setattr(sim_mod, "CHUNK", 37)
    orig = ode.Integrator.__init__

    def small(self, *a, **kw):
        kw.update(extrema_buffer=40, steps_per_call=11)
        orig(self, *a, **kw)

    monkeypatch.setattr(ode.Integrator, "__init__", small)
    parts = run(fig2_params, y0, end, dt=0.05, extrema=("z", "phi"))
    np.testing.assert_array_equal(parts.t, whole.t)
    for k in SERIES:
        np.testing.assert_array_equal(parts.series[k], whole.series[k])
    for k in ("z", "phi"):
        np.testing.assert_array_equal(parts.extrema[k][0], whole.extrema[k][0])
        np.testing.assert_array_equal(parts.extrema[k][1], whole.extrema[k][1])
    assert parts.stats == whole.stats


def test_samples_cover_the_grid_and_end_exactly():
    tr = run(LIN, LIN_Y0, 10.0, dt=0.3)
    np.testing.assert_allclose(tr.t, 0.3 * np.arange(34))
    assert tr.t_final == 10.0 and tr.complete and tr.stats["status"] == ig.SUCCESS
    z, _ = linear_exact(10.0)
    assert abs(tr.final[0] - z) < 1e-9
    assert tr.series["z"][0] == LIN_Y0[0]  # the first sample is the initial state


def test_domain_exit_stops_before_the_spring_collapses():
    """Linear case started hard toward compression: 1 + z reaches 0 at a time
    known from the closed form; the run stops there with status DOMAIN."""
    z0, v0 = 0.0, -3.0
    t_star = brentq(lambda s: 1 + linear_exact(s, z0=z0, v0=v0)[0], 0.0, 1.0, xtol=1e-15)
    tr = run(LIN, (z0, v0, 0.0, 0.0), 50.0, dt=0.01, rtol=1e-10, atol=1e-12)
    assert not tr.complete
    assert tr.stats["status"] == ig.DOMAIN
    assert "1 + z" in tr.message
    assert tr.t_final < t_star
    assert tr.t[-1] <= tr.t_final
    assert 1 + tr.final[0] > 0
    t_bad = float(tr.message.split("to t = ")[1].split(";")[0])
    assert t_bad >= t_star


def test_max_steps_and_nonfinite_statuses():
    tr = simulate(LIN, Initial(*LIN_Y0), TimeGrid(end=100.0, dt=0.1),
                  SolverOptions(max_steps=10), Outputs())
    assert tr.stats["status"] == ig.MAX_STEPS and not tr.complete
    assert tr.stats["steps"] == 10 and tr.t[-1] <= tr.t_final < 100.0
    integ = ode.Integrator(LIN, np.array([0.0, np.nan, 0.0, 0.0]), 0.0, 1.0)
    integ.run()
    assert integ.status == ig.NONFINITE and "non-finite" in integ.message()
