"""verify: the slow flow's steady states and cycles judged by the full equations.

The measured amplitudes are checked against independent scipy runs of the
same equations (conftest's NumPy right-hand side, DOP853 at rtol 1e-11),
demodulated by numpy's least squares written here instead of pendres's
projector; the verdict rules against synthetic measurements.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pendres.models import firstorder
from pendres.models.primary import steady
from pendres.attractor import Attractor, Settle
from pendres.config import load_scene
from pendres.params import Initial
from pendres.verify import (MEANINGS, VERDICTS, amplitude_error, count, cycle_verdict, passed,
                            random_starts, verdict, verify_scene)

from conftest import ROOT

FIG4 = ROOT / "configs" / "fig4.yaml"


def lsq_amplitude(t, x, freqs):
    """Complex amplitude A of freqs[0] in x ~ Re(A e^{i f t}) + the other tones, by
    numpy's least squares (written here, not pendres's projector); x may also hold one
    column per sample set (an array of amplitudes, each fitted on its own)."""
    cols = []
    for f in freqs:
        cols += [np.ones_like(t)] if f == 0 else [np.cos(f * t), np.sin(f * t)]
    c = np.linalg.lstsq(np.stack(cols, -1), x, rcond=None)[0]
    return c[0] - 1j * c[1]


def tones(p):
    """The fitted tones of z and phi (the envelope's definition, attractor module doc)."""
    fz = [p.px, 0.0, 2 * p.p2, 2 * p.px, abs(p.px - 2 * p.p2), p.px + 2 * p.p2, 3 * p.px]
    fp = [p.p2, abs(p.px - p.p2), p.px + p.p2, 3 * p.p2, abs(2 * p.px - p.p2), 2 * p.px + p.p2]
    return fz, fp


@pytest.mark.slow
def test_state_inside_validity_is_confirmed_and_matches_scipy(reference_rhs):
    """Steady precision: the measured amplitudes and phases against a longer, tighter run
    (scipy DOP853, rtol 1e-11, to t_end + 2000, about 2 more decay times 2/c1) fitted by
    numpy's least squares over its last 40 periods of the slower excitation: within
    0.05 %, and within the uncertainty the measurement reports (times 3)."""
    from scipy.integrate import solve_ivp
    sc = load_scene(FIG4, ["params.sigma1=-0.03"])
    res = verify_scene(sc, starts=0, settle=Settle(t_max=5000.0), with_cycles=False)
    valid = [s for s in res.states if s["valid"]]
    assert len(valid) == 1
    s = valid[0]
    m = s["measured"]
    assert s["verdict"] == "confirmed" and s["error"] <= 0.02 and s["nearest"] == 0
    assert res.ok

    y0 = [s["initial"][k] for k in ("z", "zdot", "phi", "phidot")]
    t_end = m.t_end + 2000.0
    sol = solve_ivp(reference_rhs(sc.params), (0.0, t_end), y0, method="DOP853", rtol=1e-11,
                    atol=1e-13, dense_output=True)
    assert sol.success
    p = sc.params
    period = 2 * np.pi / min(p.px, p.p2)
    t = t_end - 40 * period + np.arange(40 * 64) * (period / 64)
    y = sol.sol(t)
    fz, fp = tones(p)
    A1, A2 = lsq_amplitude(t, y[0], fz), lsq_amplitude(t, y[2], fp)
    for got, ref, name in ((m.a1, abs(A1), "a1"), (m.a2, abs(A2), "a2")):
        assert got == pytest.approx(ref, rel=5e-4)
        assert abs(got - ref) <= 3 * m.unc(name)
    assert m.theta1 == pytest.approx(-np.angle(A1), abs=1e-3)
    assert m.theta2 == pytest.approx(-np.angle(A2), abs=1e-3)
    # the raw extrema: the largest z and phi of the reference's last 40 periods (an extremum
    # of a motion with incommensurate tones depends a little on the span it is taken over)
    assert m.z_max == pytest.approx(y[0].max(), rel=3e-3)
    assert m.phi_max == pytest.approx(y[2].max(), rel=3e-3)


@pytest.mark.slow
def test_modulated_response_is_measured_to_its_uncertainty_and_the_cycle_is_judged(reference_rhs):
    """The Fig. 5 case at sigma2 = 0.005 (the slow flow's only stable motion is a limit
    cycle). (1) Every run settles on the same modulated attractor and they agree within
    0.3 % in envelope extrema (relative to the mode's largest amplitude) and period.
    (2) The fundamental envelope -- the amplitude at px (p2) of a least-squares fit over
    two periods of p2 to the motion's tones -- matches a reference: scipy DOP853 at rtol
    1e-11 over four modulation cycles from a point of the attractor, demodulated by
    numpy's least squares, within 0.5 %; so do the raw extrema max z, max phi. (3) The
    slow-flow cycle is compared: its period and ranges against the run started on it."""
    from scipy.integrate import solve_ivp
    from pendres.ode import Integrator
    sc = load_scene(ROOT / "configs" / "fig5.yaml", ["params.sigma2=0.005"])
    res = verify_scene(sc, starts=1)
    assert res.states == [] and len(res.cycles) == 1
    c = res.cycles[0]
    runs = [c["measured"]] + [s["measured"] for s in res.starts]
    assert all(m.kind == "modulated" for m in runs), [m.reason for m in runs]
    ref_run = runs[0]
    for k, scale in (("a1_min", ref_run.a1_max), ("a1_max", ref_run.a1_max),
                     ("a2_min", ref_run.a2_max), ("a2_max", ref_run.a2_max),
                     ("period", ref_run.period)):
        values = [getattr(m, k) for m in runs]
        assert np.ptp(values) <= 3e-3 * scale, (k, values)
    # (3) the cycle's verdict rests on the numbers: its error is the largest of them
    pred = {k: c[k] for k in ("period", "a1_min", "a1_max", "a2_min", "a2_max")}
    m = c["measured"]
    errs = [abs(m.period - pred["period"]) / pred["period"]]
    errs += [abs(getattr(m, f"a{j}_{e}") - pred[f"a{j}_{e}"]) / pred[f"a{j}_max"]
             for j in (1, 2) for e in ("min", "max")]
    assert c["error"] == pytest.approx(max(errs))
    assert c["verdict"] == ("confirmed" if max(errs) + c["error_unc"] <= res.tol else
                            "moved" if max(errs) - c["error_unc"] > res.tol else "undecided")
    assert res.counts[c["verdict"]] == 1 and res.ok == (c["verdict"] == "confirmed")

    # (2) a point of the attractor (pendres's integrator, 14 cycles from the cycle's start),
    # then the reference's own integration and demodulation over four cycles
    p = sc.params
    y0 = np.array([c["initial"][k] for k in ("z", "zdot", "phi", "phidot")])
    t0 = 8200.0
    integ = Integrator(p, y0, 0.0, t0)
    start = integ.run(np.array([t0]))[0][0]
    span = 4 * m.period
    sol = solve_ivp(reference_rhs(p), (t0, t0 + span), start, method="DOP853", rtol=1e-11,
                    atol=1e-13, dense_output=True)
    assert sol.success
    period = 2 * np.pi / min(p.px, p.p2)
    fz, fp = tones(p)
    s = (np.arange(128) + 0.5) / 128 * 2 * period - period     # two periods, whole
    centres = np.arange(t0 + period, t0 + span - period, period / 32)
    # every window's samples at once (one dense-output evaluation), one least-squares fit
    # per window: a window's amplitude does not depend on where its time origin is, so all
    # share the design matrix of s (lstsq with one column of samples per window)
    y = sol.sol((centres[:, None] + s).ravel()).reshape(4, centres.size, s.size)
    a1 = np.abs(lsq_amplitude(s, y[0].T, fz))
    a2 = np.abs(lsq_amplitude(s, y[2].T, fp))
    for got, ref in ((m.a1_max, max(a1)), (m.a2_max, max(a2))):
        assert got == pytest.approx(ref, rel=5e-3)
    for got, ref, scale in ((m.a1_min, min(a1), max(a1)), (m.a2_min, min(a2), max(a2))):
        assert abs(got - ref) <= 5e-3 * scale
    yy = sol.sol(np.linspace(t0, t0 + span, 200001))
    assert m.z_max == pytest.approx(yy[0].max(), rel=5e-3)
    assert m.phi_max == pytest.approx(yy[2].max(), rel=5e-3)


def test_state_outside_validity_gets_a_failing_verdict_not_a_crash():
    # Fig. 3 point: the stable state at a2 ~ 1.13 rad lies outside a2 <= 0.5; the full
    # equations settle elsewhere. The valid stable state is within 5 % (2.1 % on a2).
    sc = load_scene(FIG4)
    res = verify_scene(sc, starts=0, tol=0.05, with_cycles=False)
    outside = [s for s in res.states if not s["valid"]]
    assert outside and all(s["stable"] for s in outside)
    for s in outside:
        assert s["verdict"] in ("moved", "undecided", "modulated", "escaped", "unsettled")
        assert s["verdict"] != "confirmed"
    inside = [s for s in res.states if s["valid"]]
    assert [s["verdict"] for s in inside] == ["confirmed"]
    assert res.ok                         # only states inside the validity range count
    rec = json.loads(json.dumps(res.record()))
    assert rec["ok"] is True and len(rec["states"]) == len(res.states)


def test_verdicts_and_errors():
    unc = {"a1": 1e-4, "a2": 1e-4}
    steady_at = Attractor(kind="steady", t_end=1.0, reason="", stats={}, a1=0.102, a2=0.3,
                          uncertainty=unc)
    v, err, u = verdict((0.1, 0.3), steady_at, 0.05)
    assert (v, err, u) == ("confirmed", pytest.approx(0.02), pytest.approx(1e-3))
    assert verdict((0.1, 0.3), steady_at, 0.01)[0] == "moved"
    # a difference within the measurement's uncertainty of tol decides nothing
    assert verdict((0.1, 0.3), steady_at, 0.0195)[0] == "undecided"
    assert verdict((0.1, 0.3), steady_at, 0.0205)[0] == "undecided"
    assert verdict((0.1, 0.3), steady_at, 0.0211)[0] == "confirmed"
    # no uncertainty, no verdict on the amplitudes
    bare = Attractor(kind="steady", t_end=1.0, reason="", stats={}, a1=0.102, a2=0.3)
    assert verdict((0.1, 0.3), bare, 0.05)[0] == "undecided"
    for kind in ("modulated", "escaped", "unsettled"):
        v, err, u = verdict((0.1, 0.3), Attractor(kind=kind, t_end=1.0, reason="", stats={}), 0.02)
        assert v == kind and math.isnan(err) and math.isnan(u)
    assert VERDICTS == ("confirmed", "moved", "undecided", "steady", "modulated", "escaped",
                        "unsettled")
    assert set(MEANINGS) == set(VERDICTS)
    # a predicted zero amplitude is judged on the floor (1 % of the validity bound)
    assert amplitude_error((0.0, 0.3), (0.003 * 0.5, 0.3)) == pytest.approx(0.5)


def test_cycle_verdicts():
    pred = {"period": 500.0, "a1_min": 0.01, "a1_max": 0.2, "a2_min": 0.2, "a2_max": 0.4}
    small = {k: 1e-4 for k in ("period", "a1_min", "a1_max", "a2_min", "a2_max")}

    def mod(**over):
        values = dict(pred, **over)
        return Attractor(kind="modulated", t_end=1.0, reason="", stats={}, uncertainty=small,
                         **values)
    assert cycle_verdict(pred, mod(), 0.02)[0] == "confirmed"
    # the period relative to itself: 2.5 % off
    v, err, _ = cycle_verdict(pred, mod(period=512.5), 0.02)
    assert v == "moved" and err == pytest.approx(0.025)
    # a minimum relative to the mode's largest predicted amplitude: 0.004 / 0.2
    v, err, _ = cycle_verdict(pred, mod(a1_min=0.014), 0.05)
    assert v == "confirmed" and err == pytest.approx(0.02)
    steady_at = Attractor(kind="steady", t_end=1.0, reason="", stats={}, a1=0.1, a2=0.3)
    assert cycle_verdict(pred, steady_at, 0.02)[0] == "steady"
    # the one exit rule: only stable predictions inside the validity range count
    rows = [{"stable": True, "valid": True, "verdict": "confirmed"},
            {"stable": False, "valid": True, "verdict": "moved"},
            {"stable": True, "valid": False, "verdict": "escaped"}]
    assert passed(rows)
    assert not passed(rows + [{"stable": True, "valid": True, "verdict": "undecided"}])
    assert count(r["verdict"] for r in rows) == {"confirmed": 1, "moved": 1, "undecided": 0,
                                                  "steady": 0, "modulated": 0, "escaped": 1,
                                                  "unsettled": 0}


def test_random_starts_are_seeded_and_inside_the_validity_range():
    sc = load_scene(FIG4)
    a = random_starts(sc.params, 50, seed=3)
    assert a.shape == (50, 4)
    np.testing.assert_array_equal(a, random_starts(sc.params, 50, seed=3))
    assert not np.array_equal(a, random_starts(sc.params, 50, seed=4))
    # the inverse mapping (firstorder.initial_slow_state) recovers amplitudes in range
    for y in a:
        u = firstorder.initial_slow_state(sc.params, Initial(*y), 0.0)
        assert math.hypot(u[0], u[1]) <= steady.VALID_A1_MAX + 1e-12
        assert math.hypot(u[2], u[3]) <= steady.VALID_A2_MAX + 1e-12


def test_record_has_the_documented_keys():
    sc = load_scene(FIG4, ["params.sigma1=0.1"])
    res = verify_scene(sc, starts=1, seed=1, with_cycles=False)
    rec = json.loads(json.dumps(res.record()))
    assert {"parameters", "states", "starts"} <= set(rec)
    keys = {"class", "a1", "a2", "a1_min", "a1_max", "a2_min", "a2_max", "period", "t_end",
            "z_min", "z_max", "phi_min", "phi_max", "cycles"}
    keys |= {f"{k}_unc" for k in ("a1", "a2", "theta1", "theta2", "a1_min", "a2_max", "period",
                                  "z_max", "phi_min")}
    for s in rec["states"]:
        assert {"root", "a1", "a2", "theta1", "theta2", "stable", "valid", "verdict", "error",
                "error_unc", "measured"} <= set(s)
        assert keys <= set(s["measured"])
        m = s["measured"]
        if m["class"] == "steady":
            # every measured number carries its uncertainty, smaller than the number itself
            assert 0 < m["a1_unc"] < 1e-2 * m["a1"] and 0 < m["a2_unc"] < 1e-2 * m["a2"]
            assert m["z_max"] > 0 > m["z_min"] and m["z_max_unc"] >= 0
    assert {"counts", "counting", "cycles"} <= set(rec)
    assert set(rec["counts"]) == set(VERDICTS)
    assert len(rec["starts"]) == 2
    # released from rest the pendulum settles on the stable state inside the validity range
    assert rec["starts"][0]["matches"] == 0 and rec["states"][0]["valid"]
    for s in rec["starts"]:
        assert set(s["initial"]) == {"z", "zdot", "phi", "phidot"}
        assert keys <= set(s["measured"])
        if s["measured"]["class"] == "steady":
            assert s["measured"]["a1_min"] is None and s["measured"]["period"] is None
