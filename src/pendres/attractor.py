"""Where a run of the full equations (13)-(14) settles: attractor measurement.

From parameters and an initial state, :func:`measure` integrates the full
equations window by window until the motion has settled, and classifies it:

* ``steady`` -- constant amplitudes at the excitation frequencies: z ~ a1
  cos(px t - theta1), phi ~ a2 cos(p2 t - theta2) (the first-order solution
  (41) with constant a_i, theta_i);
* ``modulated`` -- the envelope oscillates (a limit cycle of the slow flow,
  quasi-periodic motion of the full equations): min and max of a1 and a2 over
  one modulation period, and that period;
* ``escaped`` -- the run left the physical domain (the spring length 1 + z
  reached 0, non-finite values, step-size underflow) or the pendulum went over
  the top (|phi| > ``phi_limit``, default pi: no longer a swing about the
  hanging position, so amplitudes at p2 mean nothing);
* ``unsettled`` -- neither criterion was met before the time cap.

The envelope (demodulation)
---------------------------
Over short windows of length ``Tw`` (two periods of the slower excitation),
sliding by ``Tw / 4``, z and phi are fitted by linear least squares to the
harmonics the motion is made of (:func:`harmonics`): the combinations
m px + n p2 up to third order, n even in z (the static shift w^2 a2^2 / 4 and
the 2 p2 coupling through phi'^2 and 1 - cos phi, ...) and odd in phi (px +- p2
from the parametric term rx px^2 cos(px t) sin phi, 3 p2 from sin phi, ...),
and the non-resonant forced responses at p1 (f1) and py (ry) when present. The
amplitudes at px and p2 of these fits are a1(t), a2(t). Fitting the
neighbours instead of filtering them keeps a steady motion's envelope flat to
rounding level and resolves a modulation whose period is a few Tw.

The settling criterion
----------------------
The run is cut into windows of length ``W`` (default 20 periods of the slower
excitation). It is ``steady`` when, in each of the last two windows, the
envelope's spread (max - min) is at most ``flat`` (default 0.5 %) and the
change of its mean from the previous window at most ``rtol`` (0.1 %) times the
amplitude (amplitudes below ``amplitude_floor`` count as that floor). The
spread may not be required to vanish: near a higher-order combination
resonance (e.g. px ~ 4 p2) the full equations carry a small slow ripple that
no fit over a short window can separate, a steady motion for the slow flow's
purposes. Then a1, a2, theta1, theta2 are the
least-squares fit over the whole last window. It is ``modulated`` when the
envelope of the mode that oscillates more has at least four local maxima, its
relative depth over the last cycle exceeds ``flat`` (a smaller ripple is left
to the steady test), and the last two modulation cycles (maximum to maximum)
agree: their min and max of a1 and a2 to ``mod_rtol`` times the cycle's depth
plus ``rtol / 10`` times the amplitude (a decaying or growing oscillation fails
this), their durations to ``mod_rtol`` relative. The min, max and period reported are those of the last
cycle (extrema refined by a parabola through three envelope samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .integrate import DOMAIN, MAX_STEPS, NONFINITE, PAUSED, STEP_TOO_SMALL, SUCCESS, Integrator
from .params import SolverOptions

#: Classes of settled motion, in the order used in output files.
CLASSES = ("steady", "modulated", "escaped", "unsettled")

#: Integrator statuses that mean the run left the domain of eqs. (13)-(14).
_ESCAPES = (DOMAIN, NONFINITE, STEP_TOO_SMALL)


@dataclass(frozen=True)
class Settle:
    """How long to integrate and when the motion counts as settled.

    ``window`` W and ``t_max`` (the cap) default to 20 and 800 periods of the
    slower excitation frequency min(px, p2) (for w = 0.23: W ~ 550,
    t_max ~ 22000, i.e. 22 decay times 2/c1 of the paper's c1 = 0.002).
    """

    rtol: float = 1e-3
    flat: float = 5e-3
    mod_rtol: float = 1e-2
    window: float | None = None
    t_max: float | None = None
    amplitude_floor: float = 1e-5
    phi_limit: float = math.pi
    samples_per_period: int = 8

    def __post_init__(self):
        for key in ("rtol", "flat", "mod_rtol", "amplitude_floor", "phi_limit"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{key}: got {v!r}, expected a finite number > 0")
        for key in ("window", "t_max"):
            v = getattr(self, key)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"{key}: got {v!r}, expected a finite number > 0 or None")


@dataclass(frozen=True)
class Attractor:
    """What one run settled on (see the module doc for the classes).

    ``kind`` one of :data:`CLASSES`; ``a1, a2, theta1, theta2`` (steady, else
    NaN); ``a1_min, a1_max, a2_min, a2_max, period`` (modulated, else NaN);
    ``t_end`` the time integrated (from t0); ``reason`` one line; ``stats`` the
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
    envelope: tuple = field(default=(np.empty(0), np.empty(0), np.empty(0)), repr=False,
                            compare=False)

    def as_dict(self) -> dict:
        """JSON-ready record; amplitude keys that do not apply are None."""
        def num(x):
            return None if not math.isfinite(x) else float(x)
        out = {"class": self.kind}
        for k in ("a1", "a2", "theta1", "theta2", "a1_min", "a1_max", "a2_min", "a2_max",
                  "period"):
            out[k] = num(getattr(self, k))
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


def harmonics(params, resolution: float):
    """Frequencies fitted in z and phi, the target (px, p2) first in each list.

    The combinations |m px + n p2| with |m| + |n| <= 3 that the symmetry
    phi -> -phi of eqs. (13)-(14) allows: n even in z (z is even in phi), n
    odd in phi; after the target, p1 in z (f1) and py in phi (ry) when present.
    Frequencies closer than ``resolution`` to an earlier one are dropped.
    """
    px, p2 = float(params.px), float(params.p2)
    # the linear forced responses first: they are larger than any combination tone
    fz = [px] + ([float(params.p1)] if params.f1 else [])
    fp = [p2] + ([float(params.py)] if params.ry else [])
    fz += [0.0, 2.0 * p2, 2.0 * px, abs(px - 2.0 * p2), px + 2.0 * p2, 3.0 * px]
    fp += [abs(px - p2), px + p2, 3.0 * p2, abs(2.0 * px - p2), 2.0 * px + p2]
    return _distinct(fz, resolution), _distinct(fp, resolution)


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


# --------------------------------------------------------------------------- measurement

@dataclass
class _Plan:
    dt: float
    n_short: int      # samples per demodulation window Tw
    hop: int          # samples between demodulation windows
    n_window: int     # samples per settling window W
    n_windows: int    # settling windows before the cap
    fz: list
    fp: list
    qz: np.ndarray    # (n_short,) complex: least-squares projector onto px of a window of z
    qp: np.ndarray    # (n_short,) complex: the same onto p2 for phi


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
    # resolution of a two-period window of the slower excitation
    tw = 2.0 * 2.0 * math.pi / slow
    fz, fp = harmonics(params, 0.5 * 2.0 * math.pi / tw)
    fmax = max(fz + fp)
    dt = 2.0 * math.pi / fmax / settle.samples_per_period
    n_short = int(math.ceil(tw / dt)) + 1
    hop = max(1, n_short // 4)
    window = settle.window if settle.window is not None else 20.0 * 2.0 * math.pi / slow
    n_window = max(int(math.ceil(window / dt / hop)) * hop, 2 * n_short)
    t_max = settle.t_max if settle.t_max is not None else 800.0 * 2.0 * math.pi / slow
    n_windows = max(2, int(t_max // (n_window * dt)))
    # every demodulation window has the same offsets from its centre: one projector each
    s = (np.arange(n_short) - 0.5 * (n_short - 1)) * dt
    return _Plan(dt, n_short, hop, n_window, n_windows, fz, fp, _projector(fz, s), _projector(fp, s))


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


def _modulation(tc, a1, a2, settle: Settle):
    """(a1_min, a1_max, a2_min, a2_max, period) when the envelope repeats, else None."""
    from scipy.signal import find_peaks

    scales = [max(float(np.max(a)), settle.amplitude_floor) for a in (a1, a2)]
    spreads = [(float(np.ptp(a[len(a) // 2:]))) / s for a, s in zip((a1, a2), scales)]
    lead = a1 if spreads[0] >= spreads[1] else a2
    tail = lead[len(lead) // 2:]
    prominence = 0.25 * float(np.ptp(tail)) if len(tail) else 0.0
    if prominence <= 0:
        return None
    peaks, _ = find_peaks(lead, prominence=prominence)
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
        allowed = settle.mod_rtol * (hi1 - lo1) + 0.1 * settle.rtol * s
        if abs(lo1 - lo0) > allowed or abs(hi1 - hi0) > allowed:
            return None           # still growing or decaying
    p_prev, p_last = times[1] - times[0], times[2] - times[1]
    if abs(p_last - p_prev) > settle.mod_rtol * p_last:
        return None
    return l1, h1, l2, h2, p_last


def _sample(integ: Integrator, times):
    """Samples (k, 4) of ``times`` (all of them unless the run ended first)."""
    got = []
    n = 0
    while n < len(times):
        s, _ = integ.run(times[n:])
        got.append(s)
        n += len(s)
        if integ.done:
            break
    return np.concatenate(got) if got else np.empty((0, 4))


def measure(params, y0, t0: float = 0.0, settle: Settle = Settle(),
            solver: SolverOptions = SolverOptions()) -> Attractor:
    """Integrate eqs. (13)-(14) from ``y0`` (4,) = (z, zdot, phi, phidot) at ``t0``
    until the motion settles (see the module doc) and classify it.

    ``params`` a ``Params``; ``solver`` tolerances, method and step budget of the
    integrator (``max_steps`` reached counts as ``unsettled``).
    """
    plan = _plan(params, settle)
    dt = plan.dt
    t_cap = plan.n_windows * plan.n_window * dt
    integ = Integrator(params, np.asarray(y0, dtype=float), float(t0), float(t0) + t_cap,
                       rtol=solver.rtol, atol=solver.atol, method=solver.method,
                       max_steps=solver.max_steps)
    floor = settle.amplitude_floor
    tcs, A1s, A2s = [], [], []
    carry = np.empty((0, 5))          # the last n_short - hop samples, to overlap windows
    means = []                        # (mean a1, mean a2) per settling window
    steady_windows = 0
    for k in range(plan.n_windows):
        times = float(t0) + (k * plan.n_window + np.arange(plan.n_window)) * dt
        times = np.minimum(times, float(t0) + t_cap)
        samples = _sample(integ, times)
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
        steady_windows = steady_windows + 1 if (flat and still) else 0
        if steady_windows >= 2:
            last = rec[-plan.n_window:] if len(rec) >= plan.n_window else rec
            B1 = fit_harmonic(last[:, 0], last[:, 1], plan.fz)
            B2 = fit_harmonic(last[:, 0], last[:, 3], plan.fp)
            return _result("steady", integ.t - t0,
                           f"envelope flat to {settle.flat:g} and still to {settle.rtol:g} over two "
                           f"windows of {plan.n_window * dt:.4g}",
                           integ, tcs, A1s, A2s,
                           a1=float(abs(B1)), a2=float(abs(B2)),
                           theta1=float(-np.angle(B1)), theta2=float(-np.angle(B2)))
        if not (flat and still) and len(tcs) >= 2:
            env_t = np.concatenate(tcs)
            mod = _modulation(env_t, np.abs(np.concatenate(A1s)), np.abs(np.concatenate(A2s)),
                              settle)
            if mod is not None:
                l1, h1, l2, h2, period = mod
                return _result("modulated", integ.t - t0,
                               f"envelope repeats to {settle.mod_rtol:g} over two cycles",
                               integ, tcs, A1s, A2s, a1_min=l1, a1_max=h1, a2_min=l2,
                               a2_max=h2, period=period)
        if integ.done:
            break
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
