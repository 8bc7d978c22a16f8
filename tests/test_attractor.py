"""Attractor measurement: harmonic fits, the four classes, and their references.

References: the closed-form response of the forced, damped linear oscillator
(steady); a long run of the slow flow (44)-(47) with a stable limit cycle
(modulated); states that must leave the domain of (13)-(14) by energy
(escaped).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pendres.models import PRIMARY, firstorder
from pendres.models.integration import integrate as integrate_slow
from pendres.models.primary import flow as slowflow
from pendres.models.primary import steady
from pendres.attractor import CLASSES, Settle, fit_harmonic, harmonics, measure
from pendres.config import load_scene
from pendres.params import Params

from conftest import ROOT

FIG5 = ROOT / "configs" / "fig5.yaml"


def test_fit_recovers_amplitudes_and_phases_of_a_synthetic_signal():
    # x = a cos(f t - theta) + neighbours at the other fitted frequencies: exact by construction
    p = Params(w=0.23, rx=0.001, px=1.01, f2=0.001, p2=0.21)
    fz, fp = harmonics(p, 0.05)
    t = np.linspace(100.0, 160.0, 601)
    rng = np.random.default_rng(1)
    for freqs, a, th in ((fz, 0.07, 0.4), (fp, 0.3, -2.5)):
        x = a * np.cos(freqs[0] * t - th)
        for f in freqs[1:]:
            x = x + rng.uniform(-0.01, 0.01) * np.cos(f * t) + rng.uniform(-0.01, 0.01) * np.sin(f * t)
        A = fit_harmonic(t[None, :], x[None, :], freqs)[0]
        assert abs(A) == pytest.approx(a, rel=1e-10)
        assert -np.angle(A) == pytest.approx(th, abs=1e-10)


@pytest.mark.parametrize("f1", [0.0, 0.01])
def test_forced_linear_oscillator_is_steady_at_the_closed_form_amplitude(f1):
    # phi = phidot = 0 stays 0 without f2, ry; then (13) is z'' + c1 z' + z = rx px^2 cos(px t)
    # (+ f1 cos(p1 t)), whose steady response at px is X = rx px^2 / (1 - px^2 + i c1 px)
    p = Params(w=0.23, c1=0.05, rx=0.002, px=1.05, f1=f1, p1=0.75)
    r = measure(p, np.zeros(4))
    assert r.kind == "steady", r.reason
    X = p.rx * p.px**2 / (1 - p.px**2 + 1j * p.c1 * p.px)
    assert r.a1 == pytest.approx(abs(X), rel=1e-5)
    assert r.theta1 == pytest.approx(-np.angle(X), abs=1e-4)
    assert r.a2 == 0.0
    assert r.t_end > 0 and r.stats["nfev"] > 0
    d = r.as_dict()
    assert d["class"] == "steady" and d["a1_min"] is None and d["period"] is None
    # settled means the remaining transient is far below the tolerance: e^{-c1 t / 2} at t_end
    assert math.exp(-0.5 * p.c1 * r.t_end) < 1e-3


def test_limit_cycle_of_the_slow_flow_is_measured_as_modulated():
    # sigma2 = 0.004 lies between the Hopf points of Fig. 5: the only steady state is an
    # unstable focus and the slow flow settles on a limit cycle (checked below)
    sc = load_scene(FIG5, ["params.sigma2=0.004"])
    flow = slowflow.SlowFlow.from_params(sc.params, sc.coefficients)
    states = steady.solve(flow)
    assert int(states.count) == 1 and not states.stable[0]
    t = np.arange(0.0, 60000.0, 0.5)
    sol = integrate_slow(PRIMARY, flow, states.cartesian[0] * 1.01, t)
    Y, status = sol.y, int(sol.status)
    assert status == 0
    late = t > 30000
    a1s, a2s = np.hypot(Y[late, 0], Y[late, 1]), np.hypot(Y[late, 2], Y[late, 3])
    from scipy.signal import find_peaks
    peaks, _ = find_peaks(a2s, prominence=0.05)
    period_slow = float(np.mean(np.diff(t[late][peaks])))
    assert np.ptp(a2s[peaks]) < 1e-6          # a limit cycle: every crest equal

    y0 = firstorder.first_order_state(sc.params, states.cartesian[0], 0.0)
    r = measure(sc.params, np.array(y0))
    assert r.kind == "modulated", r.reason
    # the full equations follow the slow flow to within its asymptotic accuracy:
    # envelope extremes within 8 % of the largest amplitude, period within 2 %
    assert abs(r.a1_max - a1s.max()) < 0.08 * a1s.max()
    assert abs(r.a1_min - a1s.min()) < 0.08 * a1s.max()
    assert abs(r.a2_max - a2s.max()) < 0.08 * a2s.max()
    assert abs(r.a2_min - a2s.min()) < 0.08 * a2s.max()
    assert r.period == pytest.approx(period_slow, rel=0.02)
    d = r.as_dict()
    assert d["class"] == "modulated" and d["a1"] is None and d["a2_max"] == pytest.approx(r.a2_max)


def test_modulated_envelope_matches_the_crests_of_phi():
    # independent of the demodulation: the crests of phi (local maxima located by the
    # integrator's dense output) over the last modulation cycle bound a2 from both sides
    from pendres.params import Outputs, TimeGrid
    from pendres.simulation import simulate
    sc = load_scene(FIG5, ["params.sigma2=0.004"])
    r = measure(sc.params, np.zeros(4))
    assert r.kind == "modulated", r.reason
    traj = simulate(sc.params, np.zeros(4), TimeGrid(end=r.t_end, dt=r.t_end / 10),
                    outputs=Outputs(series=(), extrema=("phi",)))
    et, ev = traj.extrema["phi"]
    crest = ev[(et > r.t_end - r.period) & (ev > 0)]
    # (the crests also carry the px +- p2 and 3 p2 tones, a few per cent of a2)
    assert crest.max() == pytest.approx(r.a2_max, rel=0.04)
    assert crest.min() == pytest.approx(r.a2_min, rel=0.04)


def test_leaving_the_domain_is_escaped():
    p = Params(w=0.23, c1=0.002, c2=0.003, rx=0.002, f2=0.001, p2=0.2)
    # z(0) = 0, zdot(0) = -1.5: energy 1.125 > 1/2 carries the spring length 1 + z to 0
    r = measure(p, [0.0, -1.5, 0.0, 0.0])
    assert r.kind == "escaped" and "1 + z" in r.reason
    assert r.t_end < 2.0
    # phidot(0) = 3 w > 2 w: the pendulum goes over the top
    r = measure(p, [0.0, 0.0, 0.0, 3 * p.w])
    assert r.kind == "escaped" and "over the top" in r.reason


def test_time_cap_gives_unsettled_with_the_reason():
    sc = load_scene(FIG5)
    r = measure(sc.params, np.zeros(4), settle=Settle(window=200.0, t_max=400.0))
    assert r.kind == "unsettled" and "time cap" in r.reason
    # whole settling windows, each a whole number of periods of the slower excitation
    period = 2 * math.pi / min(sc.params.px, sc.params.p2)
    window = round(200.0 / period) * period
    # (up to the last sample, less than period / 8 before the end)
    assert r.t_end == pytest.approx(math.floor(400.0 / window) * window, abs=period / 8)
    assert r.kind in CLASSES


@pytest.mark.parametrize("bad", [{"rtol": 0.0}, {"flat": -1.0}, {"t_max": math.inf}, {"window": 0.0}])
def test_settle_options_are_checked(bad):
    with pytest.raises(ValueError):
        Settle(**bad)


def _peak_cases():
    """Envelope-like records and the edge cases of the peak definition: plateaus (also at
    the ends and on both sides of a peak), ties of the walk's barriers, NaN, short records."""
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 60.0, 3001)
    cases = [
        0.3 + 0.1 * np.sin(t) * np.exp(-0.02 * t) + 1e-4 * rng.standard_normal(t.size),
        0.2 + 0.05 * np.cos(0.7 * t) + 0.02 * np.cos(3.1 * t),
        np.round(rng.uniform(0, 1, 400), 1),             # many plateaus and equal heights
        np.array([0.0, 1.0, 1.0, 1.0, 0.0, 2.0, 2.0, 0.5, 2.0, 2.0]),  # plateau at the end
        np.array([1.0, 1.0, 0.0, 1.0, 0.0, 1.0, 1.0]),
        np.array([0.0, 1.0, np.nan, 3.0, 1.0, 2.0, 0.0, np.nan, 0.5, 0.0]),
        np.array([0.0, 1.0]), np.array([2.0]), np.zeros(0),
    ]
    cases += [rng.integers(0, 4, 60).astype(float) for _ in range(20)]
    return cases


def test_find_peaks_is_scipys_find_peaks_with_prominence():
    # reference: scipy.signal.find_peaks, whose definitions (plateau midpoints, prominence
    # walks to the nearest higher sample) attractor.find_peaks reimplements
    from scipy.signal import find_peaks as scipy_find_peaks

    from pendres.attractor import find_peaks

    compared = 0
    for x in _peak_cases():
        finite = x[np.isfinite(x)]
        ptp = float(np.ptp(finite)) if finite.size else 0.0
        for prominence in (0.0, 0.01, 0.25 * ptp, 0.5 * ptp, 0.9 * ptp, 2.0 * ptp + 1.0):
            want = scipy_find_peaks(x, prominence=prominence)[0] if x.size else np.zeros(0, int)
            got = find_peaks(x, prominence)
            assert np.array_equal(got, want), (x, prominence, got, want)
            compared += len(want)
    assert compared > 100        # the cases do have peaks to compare
