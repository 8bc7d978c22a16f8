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


@pytest.mark.slow
def test_jumps_approach_the_refined_folds_as_the_rate_decreases():
    sc = load_scene(str(FIG5), PHI_ONLY)
    s = sweeps.sweep_scene(sc, Axis("sigma2", -0.012, 0.004, 801))
    folds = sorted(f.value for f in s.folds)
    assert len(folds) == 2
    lower_end, upper_end = folds[1], folds[0]    # lower branch ends at the right, upper at the left
    dist = {}
    for rate in (2e-7, 1e-7):
        r = osw.ode_sweep_scene(sc, "sigma2", -0.008, 0.0, rate)
        assert r.complete
        up = [j["value"] for j in r.up["jumps"]]
        down = [j["value"] for j in r.down["jumps"]]
        assert len(up) == 1 and len(down) == 1, (rate, up, down)
        assert up[0] > lower_end and down[0] < upper_end     # a jump lags behind its fold
        dist[rate] = (up[0] - lower_end, upper_end - down[0])
    # the stated tolerance (README): at rate 1e-7 within 6e-4 of the refined fold
    assert max(dist[1e-7]) < 6e-4
    assert dist[1e-7][0] < dist[2e-7][0] and dist[1e-7][1] < dist[2e-7][1]
