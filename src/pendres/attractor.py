"""Where a run of the full equations (13)-(14) settles: attractor measurement.

From parameters and an initial state, :func:`measure` integrates the full
equations window by window until the motion has settled, classifies it and
measures it, every measured number with its estimated uncertainty:

* ``steady`` -- constant amplitudes at the excitation frequencies: z ~ a1
  cos(px t - theta1), phi ~ a2 cos(p2 t - theta2) (the first-order solution
  (41) with constant a_i, theta_i);
* ``modulated`` -- the envelope oscillates (a limit cycle of the slow flow,
  quasi-periodic motion of the full equations): min and max of a1 and a2 over
  whole modulation periods, and that period;
* ``escaped`` -- the run left the physical domain (the spring length 1 + z
  reached 0, non-finite values, step-size underflow) or the pendulum went over
  the top (|phi| > ``phi_limit``, default pi: no longer a swing about the
  hanging position, so amplitudes at p2 mean nothing);
* ``unsettled`` -- neither criterion was met before the time cap.

For both settled classes the raw extrema of the motion, ``z_min, z_max,
phi_min, phi_max`` (the spring's 2 p2 harmonic, the static shift and every
other tone included: how far it swings), are measured from the extreme values
located by the integrator on its dense output (event location of z' = 0 and
phi' = 0); a steady motion's, more precisely, from its fit (below).

The sampling grid
-----------------
Samples are dt = T_s / n_s apart, T_s = 2 pi / min(px, p2) the period of the
slowest base frequency and n_s the smallest whole number that gives at least
``samples_per_period`` samples per period of the fastest fitted tone. Every
window below holds a whole number of periods T_s, so a fit over it sees whole
periods of the slowest base frequency (and of its harmonics).

The envelope (demodulation)
---------------------------
The envelope of a base-frequency component at time t_c is the amplitude at px
(of z) or at p2 (of phi) of the linear least-squares fit over the window of
two periods T_s centred at t_c to the harmonics the motion is made of
(:func:`harmonics`): the combinations m px + n p2 up to third order, n even in
z (the static shift w^2 a2^2 / 4 and the 2 p2 coupling through phi'^2 and 1 -
cos phi, ...) and odd in phi (px +- p2 from the parametric term rx px^2 cos(px
t) sin phi, 3 p2 from sin phi, ...), the swing's harmonics counted at half
weight (4 p2, 6 p2, px +- 4 p2 in z, 5 p2, px +- 3 p2 in phi: a swing of a
radian carries them above the spring's own), each kept when it lies a window
resolution from every earlier one (a whole one beyond the third order), and
the non-resonant forced responses at p1 (f1) and py (ry) when present. The
windows slide by T_s / 16, finely enough
that a parabola through three envelope samples locates an extremum of a
modulation a few T_s long to well below 0.1 %. Fitting the neighbours instead
of filtering them keeps a steady motion's envelope flat to rounding level; the
two-period window is the definition's own resolution: a modulation of period
P is seen through a window 2 T_s long, which attenuates the oscillating part
of the envelope (its half range) by about (4 pi T_s / P)^2 / 24 (1.4 % for
the Fig. 5 cycle at sigma2 = 0.005, P ~ 22 T_s: 0.3 % of a2's maximum).

Steady: settling and measurement
--------------------------------
The run is cut into settling windows of length ``W`` (default 20 periods
T_s). It is ``steady`` when, in each of the last two windows, the envelope's
spread (max - min) is at most ``flat`` (default 0.5 %) and the change of its
mean from the previous window at most ``rtol`` (0.02 %) times the amplitude
(amplitudes below ``amplitude_floor`` count as that floor). The spread may not
be required to vanish: near a higher-order combination resonance (e.g. px ~ 4
p2) the full equations carry a small slow ripple that no fit over a short
window can separate, a steady motion for the slow flow's purposes. Then a1,
a2, theta1, theta2 are the least-squares fit over the whole last window (a
whole number of periods T_s) to the lattice m px + n p2, m <= 3, |n| <= 12 (the
parities above; the long window resolves them). The fit is a trigonometric
polynomial on the torus of the two base frequencies, and the extrema are its
extrema over the torus (:mod:`pendres.trigpoly`): the values the motion comes
arbitrarily close to, which the extreme values seen in one window approach
from inside only slowly (a two-tone motion reaches near its crest only when
both tones peak together). The uncertainty of each number is the larger of its
change from the window before (the transient still decaying: under a decay by
at least half per window it bounds what is left) and, for the fitted
amplitudes and phases, the fit's standard error from its residual; for the
extrema, the fit's largest residual (how far the polynomial is from the
motion) and the gap to the window's own extreme value. (With f1 or ry, whose
tones are not on the lattice, the extrema are the window's extreme values,
+- the difference between its two halves.)

Modulated: detection and measurement
------------------------------------
A modulation is detected when the envelope of the mode that oscillates more
(the leading one) has at least four local maxima, its relative depth over the
last cycle exceeds ``flat`` (a smaller ripple is left to the steady test), and
the last two cycles (maximum to maximum) agree: their min and max of a1 and a2
to ``mod_rtol`` times the cycle's depth plus ``rtol`` times the amplitude (a
decaying or growing oscillation fails this), their durations to ``mod_rtol``
relative. From the start of those two cycles the run goes on for whole
modulation cycles. The envelope is the slow motion seen at fixed forcing phase
(an amplitude in the frame of the forcing), and a cycle is the time between
two returns to a section of it: upward crossings of the leading envelope
through its mid level (min + max) / 2, interpolated between envelope samples
(with a hysteresis of a tenth of the depth). Over the last K cycles:

* ``period`` = (t_K - t_0) / K;
* ``a1_min, a1_max, a2_min, a2_max`` the extrema of the envelopes over the K
  cycles (parabolic refinement);
* ``z_min, z_max, phi_min, phi_max`` the extreme values of z and phi over them.

The uncertainty of an extremum is the largest of how much it moved between
the later ceil(K/2) cycles and all K (the change when the record is doubled:
what is left of the transient), the gap between the two most extreme
per-cycle values and their spread / K (an extremum of a quasi-periodic motion
differs a little from cycle to cycle; the gap is the order-statistics
estimate of how far the extremum of K cycles still is from the motion's own),
plus its resolution (the parabola's correction); that of the period is its
change between the later half and all K plus one envelope step / K.
The run stops when K >= ``cycles`` and the uncertainties of the envelope
extrema and the period are at most ``conv`` times their scales (the mode's
largest amplitude, the period; the latest ``cycles``, 2 ``cycles``, ... cycles
are tried), when K reaches ``max_cycles``, or at the time cap (the reason says which; the
uncertainties say how far it got).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .integrate import DOMAIN, MAX_STEPS, NONFINITE, PAUSED, STEP_TOO_SMALL, SUCCESS
from .kinds import CLASSES, QUANTITIES  # noqa: F401  (attractor.CLASSES: the producer names its words)
from .ode import Integrator
from .params import SolverOptions

#: Integrator statuses that mean the run left the domain of eqs. (13)-(14).
_ESCAPES = (DOMAIN, NONFINITE, STEP_TOO_SMALL)

#: Envelope samples per period T_s of the slowest base frequency.
_HOPS_PER_PERIOD = 16


@dataclass(frozen=True)
class Settle:
    """How long to integrate, when the motion counts as settled, how long to measure.

    ``window`` W and ``t_max`` (the cap) default to 20 and 800 periods of the
    slower excitation frequency min(px, p2) (for w = 0.23: W ~ 550,
    t_max ~ 22000, i.e. 22 decay times 2/c1 of the paper's c1 = 0.002); W is
    rounded to whole periods. ``cycles`` (at least) and ``max_cycles`` (at
    most) modulation cycles are measured, until every uncertainty is within
    ``conv`` of its scale (see the module doc).
    """

    rtol: float = 2e-4
    flat: float = 5e-3
    mod_rtol: float = 1e-2
    window: float | None = None
    t_max: float | None = None
    amplitude_floor: float = 1e-5
    phi_limit: float = math.pi
    samples_per_period: int = 8
    cycles: int = 8
    max_cycles: int = 32
    conv: float = 1e-3

    def __post_init__(self):
        for key in ("rtol", "flat", "mod_rtol", "amplitude_floor", "phi_limit", "conv"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{key}: got {v!r}, expected a finite number > 0")
        for key in ("window", "t_max"):
            v = getattr(self, key)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"{key}: got {v!r}, expected a finite number > 0 or None")
        if not (isinstance(self.cycles, int) and self.cycles >= 2):
            raise ValueError(f"cycles: got {self.cycles!r}, expected a whole number >= 2")
        if not (isinstance(self.max_cycles, int) and self.max_cycles >= self.cycles):
            raise ValueError(f"max_cycles: got {self.max_cycles!r}, expected a whole number >= "
                             f"cycles ({self.cycles})")


@dataclass(frozen=True)
class Attractor:
    """What one run settled on (see the module doc for the classes).

    ``kind`` one of :data:`CLASSES`; ``a1, a2, theta1, theta2`` (steady, else
    NaN); ``a1_min, a1_max, a2_min, a2_max, period`` (modulated, else NaN);
    ``z_min, z_max, phi_min, phi_max`` the raw extrema (both settled classes);
    ``uncertainty`` name -> estimated uncertainty of each of :data:`QUANTITIES`
    that was measured; ``cycles`` the modulation cycles measured; ``t_end``
    the time integrated (from t0); ``reason`` one line; ``stats`` the
    integrator's statistics (steps, rejected, nfev, status, message);
    ``envelope`` (t (m,), a1 (m,), a2 (m,)) the demodulated amplitudes of the
    whole run, for plots and checks.
    """

    kind: str
    t_end: float
    reason: str
    stats: dict
    a1: float = math.nan
    a2: float = math.nan
    theta1: float = math.nan
    theta2: float = math.nan
    a1_min: float = math.nan
    a1_max: float = math.nan
    a2_min: float = math.nan
    a2_max: float = math.nan
    period: float = math.nan
    z_min: float = math.nan
    z_max: float = math.nan
    phi_min: float = math.nan
    phi_max: float = math.nan
    uncertainty: dict = field(default_factory=dict, compare=False)
    cycles: int = 0
    envelope: tuple = field(default=(np.empty(0), np.empty(0), np.empty(0)), repr=False,
                            compare=False)

    def unc(self, name: str) -> float:
        """Estimated uncertainty of quantity ``name`` (NaN when not measured)."""
        return float(self.uncertainty.get(name, math.nan))

    def as_dict(self) -> dict:
        """JSON-ready record: each of :data:`QUANTITIES` and its ``<name>_unc``; the
        ones that do not apply are None."""
        def num(x):
            return None if not math.isfinite(x) else float(x)
        out = {"class": self.kind}
        for k in QUANTITIES:
            out[k] = num(getattr(self, k))
            out[f"{k}_unc"] = num(self.unc(k))
        out["cycles"] = int(self.cycles)
        out["t_end"] = float(self.t_end)
        out["reason"] = self.reason
        out["stats"] = dict(self.stats)
        return out


# --------------------------------------------------------------------------- harmonic fits

def _distinct(freqs, resolution):
    out = []
    for f in freqs:
        if f >= 0 and all(abs(f - g) > resolution for g in out):
            out.append(f)
    return out


def _distinct_tones(tones, resolution):
    """The (frequency, lattice vector) pairs of ``tones`` whose frequencies are not closer
    than ``resolution`` to an earlier one; a tone beyond the third order (not in
    :data:`THIRD_ORDER`) twice that: smaller than its neighbours, it would take part of
    theirs rather than its own amplitude."""
    out = []
    for f, k in tones:
        r = resolution if (k is None or k in THIRD_ORDER) else 2.0 * resolution
        if f >= 0 and all(abs(f - g) > r for g, _ in out):
            out.append((f, k))
    return out


#: The lattice tones (m, n) of m px + n p2 fitted besides the target, in the order they are
#: kept (an earlier one wins over a later one closer than the resolution): m + n / 2 <= 3
#: (third order, the swing's harmonics counted at half weight: on a large swing, phi
#: carries 3 p2 and 5 p2 through sin phi and z the even harmonics of p2 through phi'^2 and
#: 1 - cos phi, which outweigh the spring's own harmonics), n even in z and odd in phi.
Z_TONES = ((0, 0), (0, 2), (2, 0), (1, -2), (1, 2), (3, 0), (0, 4), (1, -4), (1, 4), (2, -2),
           (2, 2), (0, 6))
PHI_TONES = ((1, -1), (1, 1), (0, 3), (2, -1), (2, 1), (1, -3), (1, 3), (0, 5))
#: The tones up to third order, |m| + |n| <= 3 (the targets included).
THIRD_ORDER = frozenset([(1, 0), (0, 1)] + list(Z_TONES[:6]) + list(PHI_TONES[:5])
                        + [(-m, -n) for m, n in Z_TONES[:6] + PHI_TONES[:5]])


#: The settling window's fit (long: fine resolution) goes further: every tone m px + n p2
#: with m <= 3, |n| <= 12 (the parities as above) in the sampled band, by weighted order.
WINDOW_M, WINDOW_N = 3, 12


def _window_tones(parity):
    tones = [(m, n) for m in range(WINDOW_M + 1) for n in range(-WINDOW_N, WINDOW_N + 1)
             if n % 2 == parity and (m > 0 or n > 0 or (parity == 0 and n == 0))]
    return sorted(tones, key=lambda k: (k[0] + 0.5 * abs(k[1]), k[0], -k[1]))


def lattice(params, resolution: float, window: bool = False):
    """The tones fitted in z and in phi: lists of (frequency, lattice vector (m, n) with
    m px + n p2 = frequency, or None for p1 and py), the target first (see
    :func:`harmonics`); with ``window`` those of the settling window's fit."""
    px, p2 = float(params.px), float(params.p2)

    def tone(m, n):
        f = m * px + n * p2
        return (f, (m, n)) if f >= 0 else (-f, (-m, -n))
    # the linear forced responses first: they are larger than any combination tone
    tz = [tone(1, 0)] + ([(float(params.p1), None)] if params.f1 else [])
    tp = [tone(0, 1)] + ([(float(params.py), None)] if params.ry else [])
    tz += [tone(m, n) for m, n in (_window_tones(0) if window else Z_TONES) if (m, n) != (1, 0)]
    tp += [tone(m, n) for m, n in (_window_tones(1) if window else PHI_TONES) if (m, n) != (0, 1)]
    return _distinct_tones(tz, resolution), _distinct_tones(tp, resolution)


def harmonics(params, resolution: float):
    """Frequencies fitted in z and phi, the target (px, p2) first in each list.

    The combinations |m px + n p2| of :data:`Z_TONES` and :data:`PHI_TONES` (the symmetry
    phi -> -phi of eqs. (13)-(14): n even in z, which is even in phi, and odd in phi);
    after the target, p1 in z (f1) and py in phi (ry) when present. Frequencies closer
    than ``resolution`` to an earlier one are dropped.
    """
    tz, tp = lattice(params, resolution)
    return [f for f, _ in tz], [f for f, _ in tp]


def _design(freqs, s):
    """Columns cos(f s), sin(f s) (only the constant for f = 0); ``s`` (..., m)."""
    cols = []
    for f in freqs:
        if f == 0.0:
            cols.append(np.ones_like(s))
        else:
            cols.append(np.cos(f * s))
            cols.append(np.sin(f * s))
    return np.stack(cols, axis=-1)


def fit_harmonic(t, x, freqs):
    """Least-squares complex amplitude of ``freqs[0]`` in ``x`` over windows.

    ``t`` (..., m) sample times, ``x`` (..., m) values, windows along the
    leading axes; ``freqs[0] > 0``. Returns the complex amplitude A (...,) with
    x ~ Re(A exp(i freqs[0] t)) + the other harmonics, so that the amplitude is
    |A| and the phase theta of x ~ a cos(f t - theta) is -arg(A).
    """
    tc = 0.5 * (t[..., :1] + t[..., -1:])
    s = t - tc
    A = _design(freqs, s)                                   # (..., m, k)
    G = np.einsum("...mi,...mj->...ij", A, A)
    b = np.einsum("...mi,...m->...i", A, x)
    coef = np.linalg.solve(G, b[..., None])[..., 0]
    local = coef[..., 0] - 1j * coef[..., 1]                 # x ~ Re(local e^{i f s})
    return local * np.exp(-1j * freqs[0] * tc[..., 0])


def fit_with_error(t, x, freqs):
    """:func:`fit_harmonic` of one record with its standard error.

    ``t, x`` (m,); returns (A complex, se) with ``se`` the standard error of the
    amplitude |A| from the fit's residual (the larger of the two quadrature
    components' standard errors, sigma^2 (A^T A)^-1 with sigma^2 = |r|^2 / (m - k)).
    """
    A, se, _, _ = fit_tones(t, x, freqs)
    return A, se


def fit_tones(t, x, freqs):
    """:func:`fit_with_error` and the whole fit: (A, se, amplitudes (k,) complex of every
    tone referred to t = 0, x ~ Re sum_j amplitudes_j exp(i freqs_j t), max |residual|).

    ``t`` uniformly spaced; the least-squares operator depends only on the offsets from
    the window's centre, so it is computed once per (tones, length, step)."""
    tc = 0.5 * (t[0] + t[-1])
    dt = (t[-1] - t[0]) / max(len(t) - 1, 1)
    A, pinv, G_inv = _window_operator(tuple(float(f) for f in freqs), len(t), float(dt))
    coef = pinv @ x
    r = x - A @ coef
    dof = max(len(x) - A.shape[1], 1)
    var = float(r @ r) / dof
    amps, j = [], 0
    for f in freqs:
        if f == 0.0:
            amps.append(complex(coef[j]))
            j += 1
        else:
            amps.append(complex(coef[j] - 1j * coef[j + 1]) * np.exp(-1j * f * tc))
            j += 2
    se = math.sqrt(max(var * G_inv[0, 0], var * G_inv[1, 1], 0.0))
    return amps[0], se, np.array(amps), float(np.max(np.abs(r))) if r.size else 0.0


@lru_cache(maxsize=16)
def _window_operator(freqs: tuple, n: int, dt: float):
    """(design (n, k), its pseudo-inverse (k, n), (A^T A)^-1 (k, k)) of a window of ``n``
    samples ``dt`` apart, centred."""
    A = _design(list(freqs), (np.arange(n) - 0.5 * (n - 1)) * dt)
    # normal equations: over whole periods the columns are nearly orthogonal (well
    # conditioned), and a small solve is far cheaper than an SVD of the whole window
    G_inv = np.linalg.inv(A.T @ A)
    return A, G_inv @ A.T, G_inv


# --------------------------------------------------------------------------- measurement

@dataclass
class _Plan:
    dt: float
    n_period: int     # samples per period T_s of the slowest base frequency
    n_short: int      # samples per demodulation window (two periods T_s)
    hop: int          # samples between demodulation windows
    n_window: int     # samples per settling window W (whole periods T_s)
    n_windows: int    # settling windows before the cap
    fz: list
    fp: list
    qz: np.ndarray    # (n_short,) complex: least-squares projector onto px of a window of z
    qp: np.ndarray    # (n_short,) complex: the same onto p2 for phi
    tz: list = None   # (frequency, lattice vector) of the settling-window fit of z
    tp: list = None   # the same of phi


def _projector(freqs, s):
    """Row q (m,) with q @ x = the local complex amplitude at freqs[0] of the least-squares
    fit of x (m,) sampled at offsets ``s`` from the window centre (see :func:`fit_harmonic`)."""
    P = np.linalg.pinv(_design(freqs, s))
    return P[0] - 1j * P[1]


def _plan(params, settle: Settle) -> _Plan:
    px, p2 = float(params.px), float(params.p2)
    slow = min(px, p2)
    if not (slow > 0):
        raise ValueError(f"px and p2 must be > 0 to measure amplitudes at them, got {px}, {p2}")
    period = 2.0 * math.pi / slow
    tw = 2.0 * period
    # frequencies a two-period window resolves
    fz, fp = harmonics(params, 0.5 * 2.0 * math.pi / tw)
    fmax = max(fz + fp)
    n_period = int(math.ceil(settle.samples_per_period * fmax / slow))
    dt = period / n_period
    n_short = 2 * n_period
    hop = max(1, n_period // _HOPS_PER_PERIOD)
    window = settle.window if settle.window is not None else 20.0 * period
    n_window = max(int(round(window / period)), 2) * n_period
    t_max = settle.t_max if settle.t_max is not None else 800.0 * period
    n_windows = max(2, int(t_max // (n_window * dt)))
    # every demodulation window has the same offsets from its centre: one projector each
    s = (np.arange(n_short) - 0.5 * (n_short - 1)) * dt
    # the settling window resolves finer: the same tones, fewer of them merged (none above
    # the sampled band)
    tz, tp = lattice(params, 0.5 * 2.0 * math.pi / (n_window * dt), window=True)
    tz, tp = ([x for x in tones if x[0] <= fmax] for tones in (tz, tp))
    return _Plan(dt, n_period, n_short, hop, n_window, n_windows, fz, fp, _projector(fz, s),
                 _projector(fp, s), tz, tp)


def _envelope(t, z, phi, plan: _Plan):
    """Demodulated (t_centre, A1, A2) of sliding windows over one record."""
    m = len(t)
    starts = np.arange(0, m - plan.n_short + 1, plan.hop)
    idx = starts[:, None] + np.arange(plan.n_short)[None, :]
    tc = t[starts] + 0.5 * (plan.n_short - 1) * plan.dt
    # real and imaginary parts apart: numpy's real @ complex product bypasses BLAS
    zw, pw = z[idx], phi[idx]
    A1 = (zw @ plan.qz.real + 1j * (zw @ plan.qz.imag)) * np.exp(-1j * plan.fz[0] * tc)
    A2 = (pw @ plan.qp.real + 1j * (pw @ plan.qp.imag)) * np.exp(-1j * plan.fp[0] * tc)
    return tc, A1, A2


def _vertex(x, i):
    """Parabolic refinement (offset in samples, value) of an extremum at index i."""
    if i <= 0 or i >= len(x) - 1:
        return 0.0, float(x[i])
    a, b, c = x[i - 1], x[i], x[i + 1]
    den = a - 2.0 * b + c
    if den == 0:
        return 0.0, float(b)
    d = 0.5 * (a - c) / den
    return float(d), float(b - 0.25 * (a - c) * d)


def _cycle(tc, env, i0, i1):
    """(min, max) of each envelope over samples i0..i1 (parabolic refinement)."""
    out = []
    for x in env:
        seg = x[i0:i1 + 1]
        j = int(np.argmax(seg))
        k = int(np.argmin(seg))
        out.append((_vertex(x, i0 + k)[1], _vertex(x, i0 + j)[1]))
    return out


def find_peaks(x, prominence: float) -> np.ndarray:
    """Indices of the local maxima of ``x`` (1-D) whose prominence is at least ``prominence``:
    the same peaks as ``scipy.signal.find_peaks(x, prominence=prominence)[0]``, by the same
    definitions (tests/test_attractor.py compares the two).

    A local maximum is a run of equal samples (a plateau, one sample or more) with a smaller
    sample on each side, not touching either end; its index is the run's middle (rounded
    down). Its prominence is its height above the higher of the two lowest samples between
    it and the nearest higher (or non-finite-comparable) sample on each side, or the ends.
    scipy's module costs about a second of start-up (``scipy.signal`` imports
    ``scipy.stats``); this is the one function of it the settling test uses.
    """
    x = np.ascontiguousarray(x, dtype=float)
    n = x.size
    if n < 3:
        return np.zeros(0, np.intp)
    # runs of equal samples (NaN != NaN: each NaN is a run of its own, as scipy's loop sees it)
    starts = np.flatnonzero(np.concatenate([[True], x[1:] != x[:-1]]))
    ends = np.concatenate([starts[1:] - 1, [n - 1]])
    v = x[starts]
    inner = np.arange(1, v.size - 1)
    up = (v[inner - 1] < v[inner]) & (v[inner + 1] < v[inner])
    runs = inner[up]
    peaks = (starts[runs] + ends[runs]) // 2
    if peaks.size == 0:
        return peaks
    h = x[peaks]
    # range maxima over blocks of 2^l samples (a sparse table): np.maximum passes
    # NaN on, so "the block's max <= h" is "no sample of it stops the walk"
    hi_tab = [x]
    while (1 << len(hi_tab)) <= n:
        half = 1 << (len(hi_tab) - 1)
        hi_tab.append(np.maximum(hi_tab[-1][:-half], hi_tab[-1][half:]))
    # the walks, by blocks of decreasing length (binary lifting): [lo, p] and [p, hi) are the
    # longest ranges around p whose samples are all <= h
    lo, hi = peaks.copy(), peaks + 1
    for level in range(len(hi_tab) - 1, -1, -1):
        size, table = 1 << level, hi_tab[level]
        start = lo - size
        can = start >= 0
        clean = can & (table[np.where(can, start, 0)] <= h)
        lo = np.where(clean, start, lo)
        can = hi <= table.size - 1
        clean = can & (table[np.where(can, hi, 0)] <= h)
        hi = np.where(clean, hi + size, hi)
    # the lowest sample of each walk, x[lo:p + 1] and x[p:hi] (no NaN in them: all <= h)
    ext = np.append(x, np.inf)
    left = np.minimum.reduceat(ext, np.column_stack([lo, peaks + 1]).ravel())[::2]
    right = np.minimum.reduceat(ext, np.column_stack([peaks, hi]).ravel())[::2]
    return peaks[h - np.maximum(left, right) >= prominence]


def _modulation(tc, a1, a2, settle: Settle):
    """Start time of two agreeing modulation cycles when the envelope repeats, else None."""
    scales = [max(float(np.max(a)), settle.amplitude_floor) for a in (a1, a2)]
    spreads = [(float(np.ptp(a[len(a) // 2:]))) / s for a, s in zip((a1, a2), scales)]
    lead = a1 if spreads[0] >= spreads[1] else a2
    tail = lead[len(lead) // 2:]
    prominence = 0.25 * float(np.ptp(tail)) if len(tail) else 0.0
    if prominence <= 0:
        return None
    peaks = find_peaks(lead, prominence)
    if len(peaks) < 4:
        return None
    hop = tc[1] - tc[0]
    times = [tc[i] + _vertex(lead, i)[0] * hop for i in peaks[-3:]]
    c_prev = _cycle(tc, (a1, a2), peaks[-3], peaks[-2])
    c_last = _cycle(tc, (a1, a2), peaks[-2], peaks[-1])
    (l1, h1), (l2, h2) = c_last
    if max((h1 - l1) / scales[0], (h2 - l2) / scales[1]) <= settle.flat:
        return None               # a ripple the steady test accepts: not a modulation
    for (lo0, hi0), (lo1, hi1), s in zip(c_prev, c_last, scales):
        allowed = settle.mod_rtol * (hi1 - lo1) + settle.rtol * s
        if abs(lo1 - lo0) > allowed or abs(hi1 - hi0) > allowed:
            return None           # still growing or decaying
    p_prev, p_last = times[1] - times[0], times[2] - times[1]
    if abs(p_last - p_prev) > settle.mod_rtol * p_last:
        return None
    return float(tc[peaks[-3]])


def _returns(t, lead):
    """Times of the upward crossings of ``lead`` through its mid level, each after the
    envelope has been below it by a tenth of its depth (linear interpolation)."""
    lo, hi = float(np.min(lead)), float(np.max(lead))
    level, below = 0.5 * (lo + hi), lead < 0.5 * (lo + hi) - 0.1 * (hi - lo)
    up = np.flatnonzero((lead[:-1] < level) & (lead[1:] >= level))
    nbelow = np.cumsum(below)
    out, last = [], -1
    for i in up:
        if nbelow[i] > (nbelow[last] if last >= 0 else 0):
            w = (level - lead[i]) / (lead[i + 1] - lead[i])
            out.append(float(t[i] + w * (t[i + 1] - t[i])))
            last = i
    return np.array(out)


def _extreme(t, x, lo, hi, sign):
    """(value, parabola's correction) of the largest (sign +1) or smallest (-1) sample of the
    envelope ``x`` on [lo, hi], refined by a parabola."""
    i0, i1 = int(np.searchsorted(t, lo)), int(np.searchsorted(t, hi, side="right"))
    if i1 <= i0:
        return math.nan, math.nan
    j = i0 + int(np.argmax(sign * x[i0:i1]))
    v = _vertex(x, j)[1]
    return v, abs(v - float(x[j]))


def _raw_extreme(ext, lo, hi, sign):
    """(value, 0) of the largest (sign +1) or smallest (-1) of the extreme values ``ext``
    (times (k,), values (k,)) with times in [lo, hi] (NaN when none)."""
    t, v = ext
    v = v[(t >= lo) & (t <= hi)]
    return (float(sign * np.max(sign * v)) if v.size else math.nan), 0.0


def _raw(ext, lo, hi):
    """(min, max) of the extreme values ``ext`` with times in [lo, hi]."""
    return _raw_extreme(ext, lo, hi, -1.0)[0], _raw_extreme(ext, lo, hi, 1.0)[0]


def _over_cycles(c, get, sign):
    """An extremum over the cycles between the returns ``c`` (K + 1,) and its uncertainty.

    ``get(lo, hi, sign)`` -> (value, resolution) over one span. The value is the
    extremum of the per-cycle extrema e_1..e_K; its uncertainty the largest of how
    much it moved from the later half of the cycles to all of them, the gap
    between the two most extreme e_i (the order-statistics estimate of how far the
    extremum of K cycles still is from the motion's own) and their spread / K,
    plus the resolution.
    """
    K = c.size - 1
    per = [get(c[i], c[i + 1], sign) for i in range(K)]
    e = sign * np.array([p[0] for p in per])
    if not np.all(np.isfinite(e)):
        return math.nan, math.nan
    order = np.argsort(e)[::-1]
    h = (K + 1) // 2
    best, best_half = e[order[0]], np.max(e[K - h:])
    gap = e[order[0]] - e[order[1]] if K >= 2 else math.inf
    return float(sign * best), float(max(best - best_half, gap, np.ptp(e) / K) + per[order[0]][1])


def _cycles(tc, a1, a2, ez, ep, t_from, settle: Settle):
    """The modulated measurement over the whole cycles since ``t_from`` (module doc):
    (values, uncertainties, K, converged), or None before two cycles.

    The latest ``cycles`` cycles are tried first, then twice, four times as many
    (as far as they go, at most ``max_cycles``): the first set whose envelope
    extrema and period have uncertainties within ``conv`` of their scales is
    reported, else the one with the smallest largest relative uncertainty (the raw
    extrema of z and phi, slower to converge, are reported with theirs but do not
    decide).
    """
    sel = tc >= t_from
    t, x1, x2 = tc[sel], a1[sel], a2[sel]
    if t.size < 8:
        return None
    floor = settle.amplitude_floor
    scales = (max(float(np.max(x1)), floor), max(float(np.max(x2)), floor))
    lead = x1 if np.ptp(x1) / scales[0] >= np.ptp(x2) / scales[1] else x2
    returns = _returns(t, lead)
    available = min(returns.size - 1, settle.max_cycles)
    if available < 2:
        return None
    tries, K = [], settle.cycles
    while K < available:
        tries.append(K)
        K *= 2
    tries.append(available)
    out = None
    for K in tries:
        c = returns[-(K + 1):]
        values, unc = {}, {}
        for name, get in (("a1", lambda lo, hi, s: _extreme(t, x1, lo, hi, s)),
                          ("a2", lambda lo, hi, s: _extreme(t, x2, lo, hi, s)),
                          ("z", lambda lo, hi, s: _raw_extreme(ez, lo, hi, s)),
                          ("phi", lambda lo, hi, s: _raw_extreme(ep, lo, hi, s))):
            for suffix, sign in (("_min", -1.0), ("_max", 1.0)):
                values[name + suffix], unc[name + suffix] = _over_cycles(c, get, sign)
        h = (K + 1) // 2
        period, period_half = (c[-1] - c[0]) / K, (c[-1] - c[-(h + 1)]) / h
        values["period"] = float(period)
        unc["period"] = float(abs(period - period_half) + (t[1] - t[0]) / K)
        limits = {"a1_min": scales[0], "a1_max": scales[0], "a2_min": scales[1],
                  "a2_max": scales[1], "period": period}
        worst = max(unc[k] / s for k, s in limits.items())
        converged = worst <= settle.conv
        if out is None or worst < out[-1]:
            out = (values, unc, K, converged, worst)
        if converged:
            break
    return out[:4]


def _sup(t, x, tones, ext):
    """The settling-window fit of a steady motion over the tones (frequency, lattice
    vector): (complex amplitude of the target, its standard error, (min, max), their
    uncertainties (min_unc, max_unc)), with ``ext`` the extreme values the integrator
    located in the window.

    With every tone on the lattice of (px, p2), the extrema are those of the fitted
    trigonometric polynomial over the torus (:func:`pendres.trigpoly.extrema`): the values
    the motion comes arbitrarily close to, which a window's own extreme values approach
    from inside. Their uncertainty is the larger of the gap to the window's extreme value
    (how far the window still is from it) and the fit's largest residual (how far the
    polynomial is from the motion). Otherwise the window's extreme values, each +- the gap
    between the extreme values of the window's two halves.
    """
    from .trigpoly import extrema
    lo, hi = _raw(ext, t[0], t[-1])
    B, se, amps, res = fit_tones(t, x, [f for f, _ in tones])
    if all(k is not None for _, k in tones):
        fmin, fmax = extrema(np.array([k for _, k in tones], float), amps)
        gaps = [abs(fmin - lo) if math.isfinite(lo) else 0.0,
                abs(fmax - hi) if math.isfinite(hi) else 0.0]
        return B, se, (fmin, fmax), (max(gaps[0], res), max(gaps[1], res))
    mid = 0.5 * (t[0] + t[-1])
    (l1, h1), (l2, h2) = _raw(ext, t[0], mid), _raw(ext, mid, t[-1])
    return B, se, (lo, hi), (abs(l1 - l2), abs(h1 - h2))


def _window_fit(rec, ext, plan: _Plan) -> dict:
    """Fits at px and p2 over one settling window ``rec`` (m, 5) and its extrema."""
    t = rec[:, 0]
    B1, s1, (zl, zh), (uzl, uzh) = _sup(t, rec[:, 1], plan.tz, ext[0])
    B2, s2, (pl, ph), (upl, uph) = _sup(t, rec[:, 3], plan.tp, ext[1])
    return {"a1": float(abs(B1)), "a2": float(abs(B2)), "theta1": float(-np.angle(B1)),
            "theta2": float(-np.angle(B2)), "se1": s1, "se2": s2,
            "z_min": zl, "z_max": zh, "phi_min": pl, "phi_max": ph,
            "z_min_se": uzl, "z_max_se": uzh, "phi_min_se": upl, "phi_max_se": uph}


def _steady_values(last: dict, prev: dict) -> tuple[dict, dict]:
    """Values of the last settling window and their uncertainties (module doc)."""
    values = {k: last[k] for k in ("a1", "a2", "theta1", "theta2", "z_min", "z_max", "phi_min",
                                   "phi_max")}
    unc = {}
    for k in ("z_min", "z_max", "phi_min", "phi_max"):
        unc[k] = max(abs(last[k] - prev[k]), last[f"{k}_se"])
    for j in (1, 2):
        a, se = last[f"a{j}"], last[f"se{j}"]
        unc[f"a{j}"] = max(abs(a - prev[f"a{j}"]), se)
        dth = math.remainder(last[f"theta{j}"] - prev[f"theta{j}"], 2.0 * math.pi)
        unc[f"theta{j}"] = max(abs(dth), se / a) if a > 0 else math.pi
    return values, unc


def _sample(integ: Integrator, times):
    """Samples (k, 4) of ``times`` (all of them unless the run ended first) and the
    extrema of z and phi found on the way [(times, values), (times, values)]."""
    got, ext = [], ([], [], [], [])
    n = 0
    while n < len(times):
        s, e = integ.run(times[n:])
        got.append(s)
        for k in range(2):
            ext[2 * k].append(e[k][0])
            ext[2 * k + 1].append(e[k][1])
        n += len(s)
        if integ.done:
            break
    samples = np.concatenate(got) if got else np.empty((0, 4))
    cat = [np.concatenate(x) if x else np.empty(0) for x in ext]
    return samples, [(cat[0], cat[1]), (cat[2], cat[3])]


def measure(params, y0, t0: float = 0.0, settle: Settle = Settle(),
            solver: SolverOptions = SolverOptions()) -> Attractor:
    """Integrate eqs. (13)-(14) from ``y0`` (4,) = (z, zdot, phi, phidot) at ``t0``
    until the motion settles (see the module doc), classify and measure it.

    ``params`` a ``Params``; ``solver`` tolerances, method and step budget of the
    integrator (``max_steps`` reached counts as ``unsettled``).
    """
    plan = _plan(params, settle)
    dt = plan.dt
    t_cap = plan.n_windows * plan.n_window * dt
    integ = Integrator(params, np.asarray(y0, dtype=float), float(t0), float(t0) + t_cap,
                       rtol=solver.rtol, atol=solver.atol, method=solver.method,
                       max_steps=solver.max_steps, extrema=(True, True))
    floor = settle.amplitude_floor
    tcs, A1s, A2s = [], [], []
    carry = np.empty((0, 5))          # the last n_short - hop samples, to overlap windows
    means = []                        # (mean a1, mean a2) per settling window
    fits = []                         # (record, extrema) of the last two settling windows
    steady_windows = 0
    t_mod = None                      # start of the measured modulation cycles
    kept = ([], [], [], [])           # extrema of z and phi (times, values) of the run
    measured = None
    for k in range(plan.n_windows):
        times = float(t0) + (k * plan.n_window + np.arange(plan.n_window)) * dt
        times = np.minimum(times, float(t0) + t_cap)
        samples, ext = _sample(integ, times)
        rec = np.concatenate([carry, np.column_stack([times[:len(samples)], samples])])
        if len(samples) and np.any(np.abs(samples[:, 2]) > settle.phi_limit):
            i = int(np.argmax(np.abs(samples[:, 2]) > settle.phi_limit))
            return _result("escaped", times[i] - t0,
                           f"|phi| exceeded {settle.phi_limit:.6g} at t = {times[i]:.6g}: "
                           f"the pendulum went over the top", integ, tcs, A1s, A2s)
        if integ.done and integ.status in _ESCAPES:
            return _result("escaped", integ.t - t0, integ.message(), integ, tcs, A1s, A2s)
        if integ.done and integ.status == MAX_STEPS:
            return _result("unsettled", integ.t - t0, integ.message(), integ, tcs, A1s, A2s)
        if len(rec) < plan.n_short:
            break
        tc, A1, A2 = _envelope(rec[:, 0], rec[:, 1], rec[:, 3], plan)
        used = (len(rec) - plan.n_short) // plan.hop * plan.hop + plan.hop
        carry = rec[used:]
        tcs.append(tc)
        A1s.append(A1)
        A2s.append(A2)
        a1, a2 = np.abs(A1), np.abs(A2)
        m = (float(np.mean(a1)), float(np.mean(a2)))
        s = (max(m[0], floor), max(m[1], floor))
        flat = all(float(np.ptp(a)) <= settle.flat * sk for a, sk in zip((a1, a2), s))
        still = bool(means) and all(abs(mk - pk) <= settle.rtol * sk
                                    for mk, pk, sk in zip(m, means[-1], s))
        means.append(m)
        if t_mod is None and len(samples) == plan.n_window:
            # fitted only once the motion is judged steady (the fit is the costly part)
            fits = (fits + [(rec[-plan.n_window:], ext)])[-2:]
        steady_windows = steady_windows + 1 if (flat and still) else 0
        if t_mod is None and steady_windows >= 2 and len(fits) == 2:
            values, unc = _steady_values(*(_window_fit(r, e, plan) for r, e in reversed(fits)))
            return _result("steady", integ.t - t0,
                           f"envelope flat to {settle.flat:g} and still to {settle.rtol:g} over two "
                           f"windows of {plan.n_window * dt:.4g}",
                           integ, tcs, A1s, A2s, uncertainty=unc, **values)
        for j in range(2):
            kept[2 * j].append(ext[j][0])
            kept[2 * j + 1].append(ext[j][1])
        env = None
        if t_mod is None and not (flat and still) and len(tcs) >= 2:
            env = (np.concatenate(tcs), np.abs(np.concatenate(A1s)), np.abs(np.concatenate(A2s)))
            t_mod = _modulation(*env, settle)
        if t_mod is not None:
            env = env or (np.concatenate(tcs), np.abs(np.concatenate(A1s)),
                          np.abs(np.concatenate(A2s)))
            ez = (np.concatenate(kept[0]), np.concatenate(kept[1]))
            ep = (np.concatenate(kept[2]), np.concatenate(kept[3]))
            measured = _cycles(*env, ez, ep, t_mod, settle)
            if measured is not None:
                values, unc, K, converged = measured
                if (K >= settle.cycles and converged) or K >= settle.max_cycles:
                    how = (f"converged to {settle.conv:g}" if converged
                           else f"NOT converged to {settle.conv:g} (max_cycles reached)")
                    return _result("modulated", integ.t - t0,
                                   f"envelope repeats to {settle.mod_rtol:g}; {K} whole "
                                   f"modulation cycles measured, {how}",
                                   integ, tcs, A1s, A2s, uncertainty=unc, cycles=K, **values)
        if integ.done:
            break
    if measured is not None:
        values, unc, K, converged = measured
        return _result("modulated", integ.t - t0,
                       f"envelope repeats to {settle.mod_rtol:g}; time cap t = {t_cap:.6g} reached "
                       f"after {K} whole modulation cycles "
                       + ("(converged)" if converged else f"(NOT converged to {settle.conv:g})"),
                       integ, tcs, A1s, A2s, uncertainty=unc, cycles=K, **values)
    change = ""
    if len(means) >= 2:
        rel = max(abs(a - b) / max(a, floor) for a, b in zip(means[-1], means[-2]))
        change = f"; envelope mean still changes by {rel:.2g} per window"
    return _result("unsettled", integ.t - t0, f"time cap t = {t_cap:.6g} reached{change}",
                   integ, tcs, A1s, A2s)


def _result(kind, t_end, reason, integ, tcs, A1s, A2s, **values) -> Attractor:
    env = ((np.concatenate(tcs), np.abs(np.concatenate(A1s)), np.abs(np.concatenate(A2s)))
           if tcs else (np.empty(0), np.empty(0), np.empty(0)))
    stats = integ.stats()
    if kind == "steady" or kind == "modulated":
        # the integrator was stopped by the criterion, not by its end time
        stats["status"] = SUCCESS if integ.status in (SUCCESS, PAUSED) else stats["status"]
        stats["message"] = f"stopped when settled at t = {integ.t:.6g}"
    return Attractor(kind=kind, t_end=float(t_end), reason=reason, stats=stats,
                     envelope=env, **values)
