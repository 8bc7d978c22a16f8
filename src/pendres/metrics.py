"""The paper's error measure E_j (section 4) and its building blocks.

Section 4 defines, for j = 1 (z) and j = 2 (phi)::

    E_j = sqrt( (1/n_j) sum_i (a_j(tau_i) - a^_j(tau_i))^2  /  (1/n_j) sum_i a^_j(tau_i)^2 )

where a^_j(tau_i) are the extreme values of z (phi) of the full equations at
the instants tau_i in (0, tau_max) at which they occur, n_j their number, and
a_j(tau_i) the slow-flow amplitude at the same instants.

Minima are negative while a_j >= 0 is an amplitude, so the formula can only
mean the magnitude of the extreme value: here a^_j(tau_i) is |extreme value|.
(Taken literally, a minimum of -a would contribute (2a)^2 and E_j would be
about 1 for a perfect model.) The denominator is unchanged by this reading.
"""

from __future__ import annotations

import numpy as np


def modulation_error(amplitude, extreme_values) -> float:
    """E_j of section 4.

    ``amplitude`` (n,): the slow-flow amplitude a_j at the instants of the
    extrema; ``extreme_values`` (n,): the signed extreme values of z (j = 1)
    or phi (j = 2) at those instants. Returns
    ``sqrt(mean((a - |x|)^2) / mean(x^2))``; NaN when there is no extremum
    or every extreme value is zero.
    """
    a = np.asarray(amplitude, dtype=float)
    x = np.asarray(extreme_values, dtype=float)
    if a.shape != x.shape:
        raise ValueError(f"amplitude {a.shape} and extreme_values {x.shape} differ in shape")
    if a.size == 0:
        return float("nan")
    den = np.mean(x * x)
    if den == 0:
        return float("nan")
    return float(np.sqrt(np.mean((a - np.abs(x)) ** 2) / den))


def local_extrema(t, x):
    """Local maxima and minima of a sampled signal, refined by a parabola through
    the three samples around each one. Returns (times, values), interior only.

    For sampled signals (tests, data from files); the full-ODE integrator finds
    its extrema by event location instead.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    d = np.diff(x)
    i = np.nonzero(d[:-1] * d[1:] < 0)[0] + 1
    x0, x1, x2 = x[i - 1], x[i], x[i + 1]
    den = x0 - 2 * x1 + x2
    s = np.where(den != 0, 0.5 * (x0 - x2) / np.where(den != 0, den, 1.0), 0.0)
    h = t[i + 1] - t[i]  # uniform sampling assumed locally
    return t[i] + s * h, x1 - 0.25 * (x0 - x2) * s


def half_cycle_peaks(times, values):
    """The largest |extremum| of each half cycle: one (time, value) per run of
    consecutive extrema of one sign.

    A small fast ripple on a slow oscillation (e.g. the response of phi to the
    support motion at py) adds local extrema near every crest; keeping the
    crest of each half cycle leaves one extremum per half period, the samples
    of the envelope itself. Returns (times, values) with the signed values.
    """
    t = np.asarray(times, dtype=float)
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return t.copy(), x.copy()
    sign = np.sign(x)
    starts = np.concatenate(([0], np.nonzero(sign[1:] != sign[:-1])[0] + 1))
    ends = np.concatenate((starts[1:], [x.size]))
    pick = np.array([s + int(np.argmax(np.abs(x[s:e]))) for s, e in zip(starts, ends)], dtype=int)
    return t[pick], x[pick]
