"""Adiabatic sweeps: the full equations (13)-(14) with a slowly ramped excitation frequency.

:func:`ode_sweep` integrates eqs. (13)-(14) while the swept detuning ramps
linearly from ``start`` to ``stop`` at ``rate`` (detuning per unit of time
tau) and back, without restarting: the end state of the up ramp starts the
down ramp. Where the slow flow has two stable states, the motion follows the
branch it is on until that branch ends at a fold, then jumps: the jumps up and
down, located on the measured envelopes, are the full equations' answer to the
slow flow's refined folds (:mod:`pendres.folds`).

The ramped frequency keeps phase continuity
--------------------------------------------
A frequency that changes in time is the derivative of a phase: the forcing
term's argument ``p t`` becomes psi(t) = integral of p(s) ds, with
psi' = p(t) = p_start + slope (t - t_start). psi is a fifth state component
(:func:`ramp_px_rhs`, :func:`ramp_p2_rhs`, compiled kernels of the one
Runge-Kutta core, :func:`pendres.integrate.make_stepper`), so the forcing never
jumps in phase and the step control sees it like every other component.

* ``sigma1`` (px = 1 + sigma1 ramped): the support moves as x(t) = -rx cos psi,
  whose acceleration -x'' = -rx (psi'^2 cos psi + psi'' sin psi) replaces
  rx px^2 cos(px t) in (13) and (14) (psi'' = slope: a term of the size of the
  rate, kept for exactness);
* ``sigma2`` (p2 = w + sigma2 ramped): f2 cos(p2 t) in (14) becomes f2 cos psi.

Other parameters are refused (:data:`RAMPED`).

The envelopes
-------------
The run is sampled at ``samples_per_period`` points per period of the fastest
tone (px + 2 p2) and cut into consecutive windows of two periods of the slower
excitation; over each window z and phi are fitted by linear least squares to
the harmonics of the motion written in the two phases psi_x (of px) and psi_2
(of p2) -- z: 1, psi_x, 2 psi_2, psi_x +- 2 psi_2; phi: psi_2, psi_x +- psi_2,
3 psi_2 -- and a1, a2 are the amplitudes at psi_x and psi_2. The window's
parameter value is the ramp's value at its centre.

Jumps
-----
Along each direction the normalised change of the envelope from one window to
the next, d_i = |da1| / A1 + |da2| / A2 (A_k the largest a_k of the direction),
is largest at a jump. The steepest step is a jump when d_i exceeds
``jump_slope`` times the parameter step per window divided by the sweep's span
(a change ``jump_slope`` times faster than a uniform drift over the whole
sweep) and a1 or a2 changes by more than ``jump_size`` (relative to A_k) from
span / 40 before it to span / 40 after it; the neighbourhood is then masked and
the next steepest step tried. A jump's value is the centre of its steepest
step. At a finite rate it leaves later than the
fold (slow passage through a saddle-node: the delay shrinks like rate^(2/3)),
so the jump moves toward the fold as the rate decreases.

Convergence to the quasi-static limit
-------------------------------------
The sweep is run at ``rate`` r and at r / 2 (:func:`ode_sweep`, ``two_rates``).
The jumps of one direction are paired in order when both rates found as many,
else each with the nearest one of the other rate (within span / 20). With the
delay law q(r) = q* + C r^(2/3), Richardson's extrapolation of the pair gives
the quasi-static value q* = q(r/2) + (q(r/2) - q(r)) / (2^(2/3) - 1); its
uncertainty is the location resolution of the two jumps (half a window step
in the parameter, r T_w / 2 and r T_w / 4) carried through the same formula. A
jump is ``flagged`` when the estimate moves from the slower run by more than
``jump_tol`` beyond that uncertainty (the slower run is not yet quasi-static to
``jump_tol``), or when the other rate has no partner for it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from .jit import njit

from . import models, ode
from . import integrate as _rk
from .errors import SceneError
from .params import Params, SolverOptions
from .status import Status
from .limits import MAX_SAMPLES, TIME_MAX

#: The parameters an adiabatic sweep can ramp, and the frequency each one moves.
RAMPED = {"sigma1": "px", "sigma2": "p2"}

#: Default ramp rate (detuning per unit of dimensionless time tau); see the README.
DEFAULT_RATE = 1e-6

#: Indices of the ramp's data in the kernel's parameter array, after ode.PARAM_ORDER.
R_P0, R_SLOPE, R_T0 = 11, 12, 13
N_RAMP_PARAMS = 14

#: Amplitude scales of the jump test, as fractions of the validity bounds (as in verify).
FLOOR_FRACTION = 0.01

#: The delay of a jump past its fold shrinks like rate^DELAY_EXPONENT (slow passage).
DELAY_EXPONENT = 2.0 / 3.0

#: Default tolerance of a jump's quasi-static estimate (detuning).
DEFAULT_JUMP_TOL = 1e-4


# --------------------------------------------------------------------------- kernels

@njit(cache=True)
def ramp_px_rhs(t, y, p, out):
    """dy/dt of eqs. (13)-(14) with px ramped; ``y`` (5,) = (z, z', phi, phi', psi).

    ``p`` (14,): ode.PARAM_ORDER (p[PX] unused), then px at t0, the slope dpx/dt
    and t0. psi' = px(t) = p0 + slope (t - t0); the support acceleration
    rx px^2 cos(px t) of (13)-(14) becomes rx (psi'^2 cos psi + psi'' sin psi).
    """
    ode.accel(t, y, p, out, False, True)
    freq = p[R_P0] + p[R_SLOPE] * (t - p[R_T0])
    psi = y[4]
    ax = p[ode.RX] * (freq * freq * math.cos(psi) + p[R_SLOPE] * math.sin(psi))
    length = 1.0 + y[0]
    out[1] += ax * math.cos(y[2])
    out[3] -= ax * math.sin(y[2]) / length
    out[4] = freq


@njit(cache=True)
def ramp_p2_rhs(t, y, p, out):
    """dy/dt of eqs. (13)-(14) with p2 ramped; ``y`` (5,) = (z, z', phi, phi', psi).

    ``p`` (14,) as in :func:`ramp_px_rhs`; f2 cos(p2 t) of (14) becomes f2 cos psi,
    psi' = p2(t) = p0 + slope (t - t0).
    """
    ode.accel(t, y, p, out, True, False)
    freq = p[R_P0] + p[R_SLOPE] * (t - p[R_T0])
    length = 1.0 + y[0]
    out[3] += p[ode.F2] * math.cos(y[4]) / (length * length)
    out[4] = freq


_RHS = {"sigma1": ramp_px_rhs, "sigma2": ramp_p2_rhs}


def kernel(parameter: str, method: str = "dop853"):
    """The compiled chunk kernel of the ramped full ODE for ``parameter`` (memoised)."""
    return _rk.make_stepper(_RHS[parameter], 5, method, extrema=False, inside=ode.inside)


def check_parameter(parameter: str) -> str:
    if parameter not in RAMPED:
        raise SceneError("--ode-sweep parameter", parameter,
                         "one of " + ", ".join(RAMPED) + " (a ramped excitation frequency)")
    return parameter


def ramp_parameters(params: Params, parameter: str, value0: float, slope: float, t0: float):
    """The kernel's parameter array (14,) for a ramp starting at ``value0`` at ``t0``."""
    base = params.replace(**{parameter: value0})
    p = np.zeros(N_RAMP_PARAMS)
    p[:11] = ode.param_array(base)
    p[R_P0] = getattr(base, RAMPED[parameter])
    p[R_SLOPE] = slope
    p[R_T0] = t0
    return p


# --------------------------------------------------------------------------- envelopes

def _phases(params: Params, parameter: str, t, psi):
    """(psi_x, psi_2) at the samples: the ramped one is the state's psi."""
    if parameter == "sigma1":
        return psi, float(params.p2) * t
    return float(params.px) * t, psi


def _fit(x, cols):
    """Least squares per window: ``x`` (nw, m), ``cols`` (nw, m, k); coefficients (nw, k)."""
    G = np.einsum("wmi,wmj->wij", cols, cols)
    b = np.einsum("wmi,wm->wi", cols, x)
    return np.linalg.solve(G, b[..., None])[..., 0]


def envelopes(t, z, phi, psx, ps2, m: int):
    """Amplitudes a1 (of z at psi_x) and a2 (of phi at psi_2) over windows of ``m`` samples.

    ``t, z, phi, psx, ps2`` (n,); returns (t_centre (nw,), a1 (nw,), a2 (nw,)).
    """
    nw = len(t) // m
    sl = slice(0, nw * m)
    T, Z, P, X, Y = (np.asarray(a)[sl].reshape(nw, m) for a in (t, z, phi, psx, ps2))

    def cs(arg):
        return [np.cos(arg), np.sin(arg)]

    cz = np.stack([np.ones_like(X), *cs(X), *cs(2 * Y), *cs(X - 2 * Y), *cs(X + 2 * Y)], -1)
    cp = np.stack([*cs(Y), *cs(X - Y), *cs(X + Y), *cs(3 * Y)], -1)
    kz = _fit(Z, cz)
    kp = _fit(P, cp)
    return T.mean(axis=1), np.hypot(kz[:, 1], kz[:, 2]), np.hypot(kp[:, 0], kp[:, 1])


def find_jumps(values, a1, a2, span: float, jump_slope: float = 5.0, jump_size: float = 0.1,
               floors=(0.0, 0.0), max_jumps: int = 4) -> list[dict]:
    """Jumps of one direction's envelope (see the module doc).

    ``values`` (nw,) parameter at the window centres (monotonic), ``a1, a2`` (nw,);
    ``span`` |stop - start|; ``floors`` the smallest amplitude scales (so that a
    mode at rounding level does not count). Each jump: value (the centre of its
    steepest step), a1_before, a2_before, a1_after, a2_after (the envelope
    span / 40 before and after).
    """
    values, a1, a2 = (np.asarray(v, float) for v in (values, a1, a2))
    if values.size < 3:
        return []
    s1 = max(float(np.nanmax(a1)), floors[0], 1e-12)
    s2 = max(float(np.nanmax(a2)), floors[1], 1e-12)
    d = np.abs(np.diff(a1)) / s1 + np.abs(np.diff(a2)) / s2
    step = abs(float(values[1] - values[0]))
    k = max(1, int(round(span / 40.0 / step)))
    free = np.ones(d.size, bool)
    jumps = []
    while len(jumps) < max_jumps and free.any():
        i = int(np.argmax(np.where(free, d, -1.0)))
        if d[i] <= jump_slope * step / span:
            break
        lo, hi = max(0, i - k), min(values.size - 1, i + 1 + k)
        free[max(0, i - 2 * k):i + 2 * k + 1] = False
        if abs(a1[hi] - a1[lo]) / s1 > jump_size or abs(a2[hi] - a2[lo]) / s2 > jump_size:
            jumps.append({"value": float(0.5 * (values[i] + values[i + 1])),
                          "a1_before": float(a1[lo]), "a2_before": float(a2[lo]),
                          "a1_after": float(a1[hi]), "a2_after": float(a2[hi])})
    return sorted(jumps, key=lambda j: j["value"])


# --------------------------------------------------------------------------- the sweep

@dataclass(frozen=True)
class OdeSweep:
    """An adiabatic sweep of the full equations.

    ``parameter``, ``start``, ``stop``, ``rate``; ``up`` and ``down`` dicts with
    ``value``, ``t``, ``a1``, ``a2`` (nw,) the envelopes at the window centres and
    ``jumps`` (list of dicts, :func:`find_jumps`); ``status``, ``message`` and
    ``nfev`` of the integration (both legs); ``complete`` True when both legs reached
    their end; ``resolution`` the parameter step of one envelope window. With two
    rates, ``half`` the same sweep at ``rate / 2`` and ``convergence`` one dict per
    jump of this rate (:func:`convergence`), ``jump_tol``.
    """

    parameter: str
    start: float
    stop: float
    rate: float
    up: dict
    down: dict
    status: int
    message: str
    nfev: int
    initial: tuple = field(default=())
    resolution: float = math.nan
    half: "OdeSweep | None" = None
    convergence: tuple = ()
    jump_tol: float = DEFAULT_JUMP_TOL

    @property
    def complete(self) -> bool:
        return self.status == Status.SUCCESS and (self.half is None or
                                                   self.half.status == Status.SUCCESS)

    @property
    def jumps(self) -> list[tuple[str, dict]]:
        return [("up", j) for j in self.up["jumps"]] + [("down", j) for j in self.down["jumps"]]

    @property
    def flagged(self) -> int:
        """Jumps not quasi-static to ``jump_tol`` (or without a partner at the other rate)."""
        return sum(bool(c["flagged"]) for c in self.convergence)

    def nearest_folds(self, folds=()) -> list[dict]:
        """``{"fold", "distance"}`` of the nearest of ``folds`` (values) for each of :attr:`jumps`
        (``None`` without folds)."""
        return [_nearest_fold(j["value"], folds) for _, j in self.jumps]

    def record(self, folds=()) -> dict:
        """JSON-ready; with ``folds`` (values) each jump and estimate names the nearest fold."""
        def leg(d):
            return {"value": d["value"].tolist(), "a1": d["a1"].tolist(), "a2": d["a2"].tolist(),
                    "jumps": [{**j, **_nearest_fold(j["value"], folds)} for j in d["jumps"]]}
        out = {"parameter": self.parameter, "from": self.start, "to": self.stop,
               "rate": self.rate, "status": self.status, "message": self.message,
               "nfev": self.nfev, "resolution": self.resolution, "up": leg(self.up),
               "down": leg(self.down)}
        if self.half is not None:
            out["half"] = {"rate": self.half.rate, "status": self.half.status,
                           "message": self.half.message, "nfev": self.half.nfev,
                           "resolution": self.half.resolution,
                           "up": {"jumps": self.half.up["jumps"]},
                           "down": {"jumps": self.half.down["jumps"]}}
            out["jump_tol"] = self.jump_tol
            out["flagged"] = self.flagged
            out["convergence"] = [{**c, **_nearest_fold(c["quasi_static"], folds)}
                                  if c["quasi_static"] is not None else {**c, "fold": None,
                                                                         "distance": None}
                                  for c in self.convergence]
        return out

    def summary(self, folds=()) -> str:
        """Text lines: the run(s), each jump with its convergence and nearest fold."""
        folds = [float(f) for f in folds]
        rates = f"{self.rate:g}" + (f" and {self.half.rate:g}" if self.half is not None else "")
        lines = [f"ode sweep: {self.parameter} {self.start:g} -> {self.stop:g} -> {self.start:g} at "
                 f"rate {rates} per unit time ({self.message}); {len(self.jumps)} jump(s)"
                 + (f", {self.flagged} flagged (quasi-static estimate moves more than "
                    f"{self.jump_tol:g})" if self.half is not None else "")]
        conv = {(c["direction"], c["value"]): c for c in self.convergence}
        for direction, j in self.jumps:
            near = _nearest_fold(j["value"], folds)
            where = (f"; nearest refined fold {near['fold']:.6g} (distance {near['distance']:+.2e})"
                     if near["fold"] is not None else "")
            lines.append(f"  {direction:>4}: jump at {self.parameter} = {j['value']:.6g}: a1 "
                         f"{j['a1_before']:.4g} -> {j['a1_after']:.4g}, a2 {j['a2_before']:.4g} -> "
                         f"{j['a2_after']:.4g}{where}")
            c = conv.get((direction, j["value"]))
            if c is None:
                continue
            if c["value_half"] is None:
                lines.append(f"        no partner at rate {self.half.rate:g}: FLAGGED")
                continue
            near = _nearest_fold(c["quasi_static"], folds)
            lines.append(f"        rate {self.half.rate:g}: {c['value_half']:.6g} (moved "
                         f"{-c['rate_difference']:+.2e}); quasi-static estimate "
                         f"{c['quasi_static']:.6g} +- {c['quasi_static_unc']:.1e}"
                         + (f" (fold {near['fold']:.6g}: {near['distance']:+.2e})"
                            if near["fold"] is not None else "")
                         + (": FLAGGED" if c["flagged"] else ""))
        return "\n".join(lines)


def convergence(fast: OdeSweep, slow: OdeSweep, span: float, jump_tol: float) -> tuple:
    """Each jump of ``fast`` (rate r) paired with ``slow`` (rate r / 2), with its quasi-static
    estimate (module doc): dicts direction, value, value_half, rate_difference (value -
    value_half), quasi_static, quasi_static_unc, correction (quasi_static - value_half),
    flagged; the *_half keys None where no partner was found."""
    c = 2.0 ** DELAY_EXPONENT - 1.0
    out = []
    for direction in ("up", "down"):
        a = [j["value"] for j in getattr(fast, direction)["jumps"]]
        b = [j["value"] for j in getattr(slow, direction)["jumps"]]
        if len(a) == len(b):
            pairs = list(zip(a, b))
        else:
            pairs = []
            for v in a:
                near = min(b, key=lambda w: abs(w - v), default=None)
                pairs.append((v, near if near is not None and abs(near - v) <= span / 20 else None))
        for v, w in pairs:
            if w is None:
                out.append({"direction": direction, "value": v, "value_half": None,
                            "rate_difference": None, "quasi_static": None,
                            "quasi_static_unc": None, "correction": None, "flagged": True})
                continue
            q = w + (w - v) / c
            unc = 0.5 * slow.resolution * (1.0 + 1.0 / c) + 0.5 * fast.resolution / c
            out.append({"direction": direction, "value": v, "value_half": w,
                        "rate_difference": v - w, "quasi_static": q, "quasi_static_unc": unc,
                        "correction": q - w, "flagged": bool(abs(q - w) - unc > jump_tol)})
    return tuple(out)


def _nearest_fold(value, folds) -> dict:
    folds = [float(f) for f in folds]
    if not folds:
        return {"fold": None, "distance": None}
    k = int(np.argmin([abs(value - f) for f in folds]))
    return {"fold": folds[k], "distance": float(value - folds[k])}


def _leg(params, parameter, v0, v1, rate, y0, t0, solver, samples_per_period, window_periods):
    """One ramp from ``v0`` to ``v1``: (leg dict without jumps, end state, end time, stepper)."""
    slope = math.copysign(rate, v1 - v0)
    duration = abs(v1 - v0) / rate
    hi = params.replace(**{parameter: max(v0, v1)})
    lo = params.replace(**{parameter: min(v0, v1)})
    fast = max(float(hi.px) + 2.0 * float(hi.p2), float(hi.px), 3.0 * float(hi.p2))
    slow = min(float(lo.px), float(lo.p2))
    dt = 2.0 * math.pi / fast / samples_per_period
    m = max(8, int(math.ceil(window_periods * 2.0 * math.pi / slow / dt)))
    if not (duration <= TIME_MAX and duration / dt < MAX_SAMPLES):
        # before any allocation: the ramp's samples are held in memory
        least = abs(v1 - v0) / min(TIME_MAX, MAX_SAMPLES * dt)
        raise SceneError("--rate", rate, f"a rate >= {least:.3g} (a ramp over {abs(v1 - v0):g} may last at "
                         f"most {min(TIME_MAX, MAX_SAMPLES * dt):.3g} time units: limits.TIME_MAX, "
                         "limits.MAX_SAMPLES)")
    n = int(duration // dt) + 1
    times = t0 + np.arange(n) * dt
    p = ramp_parameters(params, parameter, v0, slope, t0)
    run = _rk.Stepper(kernel(parameter, solver.method), p, y0, t0, t0 + duration,
                      rtol=solver.rtol, atol=solver.atol, max_steps=solver.max_steps)
    out = np.full((n, 5), np.nan)
    done = 0
    while not run.done:
        samples, _ = run.run(times[done:])
        out[done:done + len(samples)] = samples
        done += len(samples)
    out = out[:done]
    times = times[:done]
    psx, ps2 = _phases(params, parameter, times, out[:, 4])
    tc, a1, a2 = envelopes(times, out[:, 0], out[:, 2], psx, ps2, m)
    leg = {"t": tc, "value": v0 + slope * (tc - t0), "a1": a1, "a2": a2}
    return leg, run.y, run.t, run


def ode_sweep(params: Params, parameter: str, start: float, stop: float, rate: float = DEFAULT_RATE,
              coefficients: str = "derived", model=None, solver: SolverOptions = SolverOptions(),
              y0=None, samples_per_period: int = 8, window_periods: float = 2.0,
              jump_slope: float = 5.0, jump_size: float = 0.1, two_rates: bool = True,
              jump_tol: float = DEFAULT_JUMP_TOL) -> OdeSweep:
    """The full equations with ``parameter`` ramped from ``start`` to ``stop`` and back.

    ``rate`` > 0 detuning per unit time; ``y0`` (4,) the initial (z, z', phi, phi')
    at ``start`` (default: the first-order reconstruction of the slow flow's stable
    state of smallest a1 there, rest if it has none); the phase psi starts at 0.
    With ``two_rates`` the sweep is run again at ``rate / 2`` and every jump gets its
    quasi-static estimate (module doc), flagged beyond ``jump_tol``.
    """
    if not (math.isfinite(jump_tol) and jump_tol > 0):
        raise SceneError("--jump-tol", jump_tol, "a number > 0 (detuning)")
    one = _one_rate(params, parameter, start, stop, rate, coefficients, model, solver, y0,
                    samples_per_period, window_periods, jump_slope, jump_size)
    if not two_rates:
        return one
    half = _one_rate(params, parameter, start, stop, 0.5 * rate, coefficients, model, solver,
                     one.initial, samples_per_period, window_periods, jump_slope, jump_size)
    conv = convergence(one, half, abs(stop - start), jump_tol)
    return dataclasses.replace(one, half=half, convergence=conv, jump_tol=float(jump_tol))


def _one_rate(params, parameter, start, stop, rate, coefficients, model, solver, y0,
              samples_per_period, window_periods, jump_slope, jump_size) -> OdeSweep:
    """:func:`ode_sweep` at one rate."""
    check_parameter(parameter)
    if not (math.isfinite(rate) and rate > 0):
        raise SceneError("--rate", rate, "a number > 0 (detuning per unit time)")
    if not (math.isfinite(start) and math.isfinite(stop) and start != stop):
        raise SceneError("--from/--to", f"{start}, {stop}", "two different finite values")
    if y0 is None:
        y0 = start_state(params, parameter, start, coefficients, model)
    y = np.zeros(5)
    y[:4] = np.asarray(y0, float)
    up, y_end, t_end, r1 = _leg(params, parameter, start, stop, rate, y, 0.0, solver,
                                samples_per_period, window_periods)
    span = abs(stop - start)
    resolution = (float(abs(up["value"][1] - up["value"][0])) if up["value"].size >= 2
                  else math.nan)
    valid = models.get(model).valid_max
    floors = (FLOOR_FRACTION * valid["a1"], FLOOR_FRACTION * valid["a2"])
    up["jumps"] = find_jumps(up["value"], up["a1"], up["a2"], span, jump_slope, jump_size, floors)
    if r1.status != _rk.SUCCESS:
        down = {"t": np.empty(0), "value": np.empty(0), "a1": np.empty(0), "a2": np.empty(0),
                "jumps": []}
        return OdeSweep(parameter, float(start), float(stop), float(rate), up, down,
                        int(r1.status), "up: " + r1.message(), int(r1.cnt[_rk.CNT_NFEV]),
                        tuple(float(v) for v in y[:4]), resolution)
    down, _, _, r2 = _leg(params, parameter, stop, start, rate, y_end, t_end, solver,
                          samples_per_period, window_periods)
    down["jumps"] = find_jumps(down["value"], down["a1"], down["a2"], span, jump_slope, jump_size,
                               floors)
    nfev = int(r1.cnt[_rk.CNT_NFEV] + r2.cnt[_rk.CNT_NFEV])
    return OdeSweep(parameter, float(start), float(stop), float(rate), up, down, int(r2.status),
                    ("" if r2.status == _rk.SUCCESS else "down: ") + r2.message(), nfev,
                    tuple(float(v) for v in y[:4]), resolution)


def start_state(params: Params, parameter: str, value: float, coefficients: str = "derived",
                model=None) -> np.ndarray:
    """(4,) first-order reconstruction at t = 0 of the stable steady state of smallest a1 + a2."""
    model = models.get(model)
    p = params.replace(**{parameter: value})
    states = model.solve(model.flow(p, coefficients))
    stable = [k for k in range(int(states.count)) if bool(states.stable[k])]
    if not stable:
        return np.zeros(4)
    k = min(stable, key=lambda k: float(states.a2[k]) + float(states.a1[k]))
    return np.asarray(model.reconstruct(p, states.cartesian[k], 0.0), float)


def ode_sweep_scene(scene, parameter: str, start: float, stop: float, rate: float = DEFAULT_RATE,
                    **kwargs) -> OdeSweep:
    """:func:`ode_sweep` on a scene (its params, coefficients, model, solver)."""
    kwargs.setdefault("solver", scene.solver)
    return ode_sweep(scene.params, parameter, start, stop, rate, coefficients=scene.coefficients,
                     model=getattr(scene, "model_ref", None), **kwargs)
