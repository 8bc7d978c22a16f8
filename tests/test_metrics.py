"""The error measure E_j of section 4 on cases with a known answer."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from pendres.metrics import half_cycle_peaks, local_extrema, modulation_error


def _signed_extrema(rng, n=200):
    amp = rng.uniform(0.01, 0.1, n)
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)  # maxima and minima alternate
    return amp, sign * amp


def test_self_comparison_is_zero():
    amp, ext = _signed_extrema(np.random.default_rng(1))
    assert modulation_error(amp, ext) == 0.0


@settings(max_examples=50, deadline=None)
@given(k=st.floats(0.0, 3.0), seed=st.integers(0, 1000))
def test_scaled_amplitude_gives_k_minus_one(k, seed):
    # a = k |a^| => sqrt(mean((k-1)^2 a^2) / mean(a^2)) = |k - 1| exactly
    amp, ext = _signed_extrema(np.random.default_rng(seed))
    assert modulation_error(k * amp, ext) == pytest.approx(abs(k - 1.0), rel=1e-12, abs=1e-14)


def test_minima_are_compared_by_magnitude():
    # Taken literally (a - a^ with signed minima) a perfect amplitude would give ~1.
    amp, ext = _signed_extrema(np.random.default_rng(2))
    literal = np.sqrt(np.mean((amp - ext) ** 2) / np.mean(ext**2))
    assert literal > 0.9
    assert modulation_error(amp, ext) == 0.0


def _exact_extrema(A, dA, t_end):
    """Extrema of x = A(t) cos t: roots of x' = A' cos t - A sin t, one in each
    interval (k pi - pi/2, k pi + pi/2) (brentq; independent of local_extrema)."""
    f = lambda t: dA(t) * np.cos(t) - A(t) * np.sin(t)
    ts = [brentq(f, k * np.pi - np.pi / 2 + 1e-9, k * np.pi + np.pi / 2 - 1e-9, xtol=1e-14)
          for k in range(1, int(t_end / np.pi))]
    ts = np.array(ts)
    return ts, A(ts) * np.cos(ts)


def test_analytic_envelope_gives_almost_zero():
    # x = A(t) cos t with A slowly varying: the extrema sit at t_k + delta with
    # delta ~ A'/A ~ 3e-3 and |x| = A cos(delta) ~ A (1 - delta^2/2), so E ~ 1e-5.
    A = lambda t: 1.0 + 0.3 * np.sin(0.01 * t)
    dA = lambda t: 0.003 * np.cos(0.01 * t)
    te, xe = _exact_extrema(A, dA, 3000.0)
    E = modulation_error(A(te), xe)
    assert E < 2e-5
    # a wrong envelope (10 % too small over half the interval) is seen
    wrong = np.where(te < 1500, 0.9, 1.0) * A(te)
    assert modulation_error(wrong, xe) > 0.05


def test_local_extrema_of_sampled_signal():
    A = lambda t: 1.0 + 0.3 * np.sin(0.01 * t)
    dA = lambda t: 0.003 * np.cos(0.01 * t)
    te, xe = _exact_extrema(A, dA, 500.0)
    t = np.arange(0.0, 500.0, 0.05)
    ts, xs = local_extrema(t, A(t) * np.cos(t))
    ts, xs = ts[ts < te[-1] + 1.0], xs[ts < te[-1] + 1.0]
    assert ts.size == te.size
    # parabolic refinement on dt = 0.05: time error O(dt^2), value error O(dt^3)
    assert np.max(np.abs(ts - te)) < 1e-3
    assert np.max(np.abs(xs - xe)) < 1e-5


def test_half_cycle_peaks_drop_ripple_extrema():
    # slow oscillation plus a fast ripple that adds extrema near every crest
    t = np.arange(0.0, 130 * np.pi, 0.01)  # ends on a zero of cos(0.25 t): whole half cycles
    x = 0.05 * np.cos(0.25 * t) + 0.001 * np.sin(7.3 * t)
    te, xe = local_extrema(t, x)
    assert te.size > 3 * (2 * 400 * 0.25 / (2 * np.pi))  # many ripple extrema
    pt, pv = half_cycle_peaks(te, xe)
    # one crest per half period of the slow oscillation (period 8 pi)
    assert pt.size == 33  # crests at t = 4 pi k, k = 0..32
    assert np.all(np.abs(np.abs(pv) - 0.05) <= 0.0011)


def test_shape_mismatch_and_empty():
    with pytest.raises(ValueError):
        modulation_error(np.ones(3), np.ones(4))
    assert np.isnan(modulation_error([], []))
