"""Adiabatic sweeps of the full equations (pendres.ode_sweep).

References: the fixed-frequency full ODE (``ode.rhs``, a separate code path for
the forcing terms), the closed-form phase of a linear frequency ramp, a
synthetic step for the jump finder, and the slow flow's refined folds
(Newton on (f, det J), pendres.folds) for the jumps of the full equations.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pendres import integrate, ode, ode_sweep as osw, sweeps
from pendres.config import load_scene
from pendres.errors import SceneError
from pendres.params import Axis, Params

from conftest import ROOT

FIG5 = ROOT / "configs" / "fig5.yaml"
#: The phi resonance alone, small enough for the slow flow (a2 <= 0.44 < 0.5):
#: folds near sigma2 = -0.00487 (upper branch ends) and -0.00370 (lower branch ends).
PHI_ONLY = ("params.rx=0", "params.f2=0.0003")


@pytest.mark.parametrize("parameter", ["sigma1", "sigma2"])
def test_ramp_kernel_at_zero_slope_is_the_fixed_frequency_ode(parameter):
    params = Params(w=0.23, c1=0.002, c2=0.003, f1=0.001, p1=0.7, f2=0.001, p2=0.2, rx=0.002,
                    px=0.99, ry=0.001, py=0.4)
    rng = np.random.default_rng(3)
    freq = params.px if parameter == "sigma1" else params.p2
    value = params.sigma1 if parameter == "sigma1" else params.sigma2
    p = osw.ramp_parameters(params, parameter, value, 0.0, 0.0)
    for _ in range(5):
        t = float(rng.uniform(0, 100))
        y = np.array([*rng.normal(0, 0.2, 4), freq * t])
        out = np.empty(5)
        osw._RHS[parameter](t, y, p, out)
        ref = ode.rhs(t, y[:4], params)
        np.testing.assert_allclose(out[:4], ref, rtol=1e-12, atol=1e-15)
        assert out[4] == pytest.approx(freq)


def test_ramped_phase_is_the_integral_of_the_frequency():
    """psi(T) = p0 T + slope T^2 / 2 (closed form), and the run starts in phase."""
    params = Params(w=0.23, c2=0.003, f2=0.001, p2=0.2)
    slope = 1e-4
    p = osw.ramp_parameters(params, "sigma2", params.sigma2, slope, 0.0)
    T = 500.0
    sol = integrate.solve(osw.kernel("sigma2"), p, np.zeros(5), np.array([0.0, T]),
                          rtol=1e-11, atol=1e-13)
    assert sol.status == 0
    assert sol.y[-1, 4] == pytest.approx(0.2 * T + 0.5 * slope * T * T, rel=1e-10)


def test_find_jumps_locates_a_synthetic_step():
    v = np.linspace(0.0, 1.0, 1001)
    a2 = np.where(v < 0.3131, 0.4 - 0.1 * v, 0.05)
    a1 = np.full_like(v, 1e-6)
    jumps = osw.find_jumps(v, a1, a2, 1.0, floors=(0.003, 0.005))
    assert len(jumps) == 1
    assert abs(jumps[0]["value"] - 0.3131) < 1e-3
    assert jumps[0]["a2_before"] > 0.3 and jumps[0]["a2_after"] == pytest.approx(0.05)
    assert osw.find_jumps(v, a1, 0.4 - 0.1 * v, 1.0) == []        # a drift is no jump


def test_other_parameters_are_refused_in_one_line():
    with pytest.raises(SceneError) as e:
        osw.check_parameter("c1")
    assert "sigma1, sigma2" in str(e.value) and "\n" not in str(e.value)


def test_richardson_recovers_the_quasi_static_jump_of_the_delay_law():
    # jumps placed by the delay law q(r) = q* + C r^(2/3) exactly: the estimate is q*
    def sweep_at(rate, ups, downs, resolution):
        def leg(vals):
            return {"value": np.empty(0), "t": np.empty(0), "a1": np.empty(0), "a2": np.empty(0),
                    "jumps": [{"value": v} for v in vals]}
        return osw.OdeSweep("sigma2", -0.01, 0.0, rate, leg(ups), leg(downs), 0, "", 0,
                            resolution=resolution)
    q_up, q_down, C = -0.0037, -0.0049, 15.0
    r = 2e-7
    delay = [C * x ** (2 / 3) for x in (r, r / 2)]
    fast = sweep_at(r, [q_up + delay[0]], [q_down - delay[0]], 1e-6)
    slow = sweep_at(r / 2, [q_up + delay[1]], [q_down - delay[1]], 5e-7)
    conv = {c["direction"]: c for c in osw.convergence(fast, slow, 0.01, 1e-4)}
    assert conv["up"]["quasi_static"] == pytest.approx(q_up, abs=1e-12)
    assert conv["down"]["quasi_static"] == pytest.approx(q_down, abs=1e-12)
    assert conv["up"]["rate_difference"] == pytest.approx(delay[0] - delay[1])
    c = 2 ** (2 / 3) - 1
    assert conv["up"]["quasi_static_unc"] == pytest.approx(0.5 * 5e-7 * (1 + 1 / c) + 0.5e-6 / c)
    # the correction from the slower run is C (r/2)^(2/3) = 3.2e-4 > 1e-4: flagged
    assert conv["up"]["correction"] == pytest.approx(-delay[1])
    assert conv["up"]["flagged"] and conv["down"]["flagged"]
    assert not any(c["flagged"] for c in osw.convergence(fast, slow, 0.01, 1e-3))
    # a jump without a partner at the other rate is flagged, with no estimate
    lone = osw.convergence(sweep_at(r, [q_up], [], 1e-6), sweep_at(r / 2, [], [], 5e-7), 0.01, 1.0)
    assert len(lone) == 1 and lone[0]["flagged"] and lone[0]["quasi_static"] is None


@pytest.mark.slow
def test_jumps_approach_the_refined_folds_as_the_rate_decreases():
    sc = load_scene(str(FIG5), PHI_ONLY)
    s = sweeps.sweep_scene(sc, Axis("sigma2", -0.012, 0.004, 801))
    folds = sorted(f.value for f in s.folds)
    assert len(folds) == 2
    lower_end, upper_end = folds[1], folds[0]    # lower branch ends at the right, upper at the left
    r = osw.ode_sweep_scene(sc, "sigma2", -0.008, 0.0, 2e-7)     # and at 1e-7 (two rates)
    assert r.complete and r.half is not None and r.half.rate == pytest.approx(1e-7)
    dist = {}
    for run in (r, r.half):
        up = [j["value"] for j in run.up["jumps"]]
        down = [j["value"] for j in run.down["jumps"]]
        assert len(up) == 1 and len(down) == 1, (run.rate, up, down)
        assert up[0] > lower_end and down[0] < upper_end     # a jump lags behind its fold
        dist[run.rate] = (up[0] - lower_end, upper_end - down[0])
    # the stated tolerance (README): at rate 1e-7 within 6e-4 of the refined fold
    assert max(dist[r.half.rate]) < 6e-4
    assert all(a < b for a, b in zip(dist[r.half.rate], dist[r.rate]))
    # the quasi-static estimates: nearer the folds than the slower run's jumps
    conv = {c["direction"]: c for c in r.convergence}
    assert set(conv) == {"up", "down"}
    for direction, fold in (("up", lower_end), ("down", upper_end)):
        c = conv[direction]
        assert abs(c["quasi_static"] - fold) < abs(c["value_half"] - fold)
        assert c["flagged"] == (abs(c["correction"]) - c["quasi_static_unc"] > r.jump_tol)
    assert r.flagged == sum(c["flagged"] for c in r.convergence)
