"""verify: the slow flow's steady states judged by the full equations.

The measured amplitudes are checked against an independent scipy run of the
same equations (conftest's NumPy right-hand side, Hann-windowed Fourier
projection instead of pendres's least-squares demodulation).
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
from pendres.verify import VERDICTS, amplitude_error, random_starts, verdict, verify_scene

from conftest import ROOT

FIG4 = ROOT / "configs" / "fig4.yaml"


def hann_amplitude(t, x, f):
    """Complex amplitude A of x ~ Re(A e^{i f t}) by a Hann-windowed projection."""
    w = np.hanning(len(t))
    return 2.0 * np.sum(w * x * np.exp(-1j * f * t)) / np.sum(w)


@pytest.mark.slow
def test_state_inside_validity_is_confirmed_and_matches_scipy(reference_rhs):
    from scipy.integrate import solve_ivp
    sc = load_scene(FIG4, ["params.sigma1=-0.03"])
    res = verify_scene(sc, starts=0, settle=Settle(t_max=5000.0))   # settles by t ~ 2600
    valid = [s for s in res.states if s["valid"]]
    assert len(valid) == 1
    s = valid[0]
    m = s["measured"]
    assert s["verdict"] == "confirmed" and s["error"] <= 0.02 and s["nearest"] == 0
    assert res.ok

    y0 = [s["initial"][k] for k in ("z", "zdot", "phi", "phidot")]
    t_end = m.t_end
    sol = solve_ivp(reference_rhs(sc.params), (0.0, t_end), y0, method="DOP853", rtol=1e-9,
                    atol=1e-12, dense_output=True)
    assert sol.success
    t = np.linspace(t_end - 600.0, t_end, 6001)
    z, phi = sol.sol(t)[0], sol.sol(t)[2]
    A1, A2 = hann_amplitude(t, z, sc.params.px), hann_amplitude(t, phi, sc.params.p2)
    assert m.a1 == pytest.approx(abs(A1), rel=2e-3)
    assert m.a2 == pytest.approx(abs(A2), rel=2e-3)
    assert m.theta1 == pytest.approx(-np.angle(A1), abs=5e-3)
    assert m.theta2 == pytest.approx(-np.angle(A2), abs=5e-3)


def test_state_outside_validity_gets_a_failing_verdict_not_a_crash():
    # Fig. 3 point: the stable state at a2 ~ 1.13 rad lies outside a2 <= 0.5; the full
    # equations settle elsewhere. The valid stable state is within 5 % (2.1 % on a2).
    sc = load_scene(FIG4)
    res = verify_scene(sc, starts=0, tol=0.05)
    outside = [s for s in res.states if not s["valid"]]
    assert outside and all(s["stable"] for s in outside)
    for s in outside:
        assert s["verdict"] in ("moved", "modulated", "escaped", "unsettled")
        assert s["verdict"] != "confirmed"
    inside = [s for s in res.states if s["valid"]]
    assert [s["verdict"] for s in inside] == ["confirmed"]
    assert res.ok                         # only states inside the validity range count
    rec = json.loads(json.dumps(res.record()))
    assert rec["ok"] is True and len(rec["states"]) == len(res.states)


def test_verdicts_and_errors():
    steady_at = Attractor(kind="steady", t_end=1.0, reason="", stats={}, a1=0.102, a2=0.3)
    assert verdict((0.1, 0.3), steady_at, 0.05) == ("confirmed", pytest.approx(0.02))
    assert verdict((0.1, 0.3), steady_at, 0.01)[0] == "moved"
    for kind in ("modulated", "escaped", "unsettled"):
        v, err = verdict((0.1, 0.3), Attractor(kind=kind, t_end=1.0, reason="", stats={}), 0.02)
        assert v == kind and math.isnan(err)
    assert set(VERDICTS) == {"confirmed", "moved", "modulated", "escaped", "unsettled"}
    # a predicted zero amplitude is judged on the floor (1 % of the validity bound)
    assert amplitude_error((0.0, 0.3), (0.003 * 0.5, 0.3)) == pytest.approx(0.5)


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
    res = verify_scene(sc, starts=1, seed=1)
    rec = json.loads(json.dumps(res.record()))
    assert {"parameters", "states", "starts"} <= set(rec)
    keys = {"class", "a1", "a2", "a1_min", "a1_max", "a2_min", "a2_max", "period", "t_end"}
    for s in rec["states"]:
        assert {"a1", "a2", "theta1", "theta2", "stable", "valid", "verdict", "error",
                "measured"} <= set(s)
        assert keys <= set(s["measured"])
    assert len(rec["starts"]) == 2
    # released from rest the pendulum settles on the stable state inside the validity range
    assert rec["starts"][0]["matches"] == 0 and rec["states"][0]["valid"]
    for s in rec["starts"]:
        assert set(s["initial"]) == {"z", "zdot", "phi", "phidot"}
        assert keys <= set(s["measured"])
        if s["measured"]["class"] == "steady":
            assert s["measured"]["a1_min"] is None and s["measured"]["period"] is None
