"""Integrate the slow flow (44)-(47) from a scene's initial state.

The slow flow is integrated in its Cartesian form (``slowflow.rhs_cartesian``,
regular at zero amplitude) by a compiled Dormand-Prince 5(4) integrator with
its 4th-order dense output (the tables of Dormand & Prince 1980 / Shampine
1986, the same as scipy's ``RK45``). The state has four components and moves on
the slow time scale, so steps are of order one and a whole run of fig2.yaml
(t in [0, 5000]) costs a few milliseconds.

Initial amplitudes and phases (the mapping, section 3-4 of the paper)
--------------------------------------------------------------------
The first-order solution (28)-(29) with (40)-(41) is::

    z   ~ a1 cos(tau + psi1) = a1 cos(px tau - theta1),   theta1 = sigma1 tau - psi1
    phi ~ a2 cos(w tau + psi2) = a2 cos(p2 tau - theta2), theta2 = sigma2 tau - psi2

with the velocities taken on the fast scale, ``zdot ~ -a1 sin(tau + psi1)``
and ``phidot ~ -w a2 sin(w tau + psi2)`` (the slow derivatives are of higher
order). Inverting at the start time ``t0``::

    a1 = hypot(z, zdot),        Phi1 = atan2(-zdot, z),        theta1 = px t0 - Phi1
    a2 = hypot(phi, phidot/w),  Phi2 = atan2(-phidot/w, phi),  theta2 = p2 t0 - Phi2

(at t0 = 0: theta_i = -psi_i). The sign convention is the one that makes
(44)-(47) what averaging eqs. (13)-(14) gives: with z = a1 cos(px tau - theta1)
the forcing rx px^2 cos(px tau) feeds a1' = ... + F1 sin(theta1).

Before this inversion the non-resonant *linear* forced responses are taken out
of the initial state (``subtract_forced=True``, the default): the response of
z to f1 cos(p1 tau) and that of phi to the vertical support motion
ry py^2 sin(py tau) (the f1 term of (32) and the ry term of (31), here with
damping). They are part of every solution, are not described by a1, a2, and
they are not small at the start: a pendulum released at rest while the support
shakes at py = 7.3 must swing freely with amplitude ~ ry py^3 / (py^2 - w^2) / w
(about 0.03 for fig2.yaml) to cancel the forced velocity, and that free swing
*is* a2(0). Terms quadratic in the amplitudes (the DC shift w^2 a2^2 / 4 of z
and its 2w harmonic, the 1 +- w components of phi) are of relative size
a_i ~ 1e-2 and are not subtracted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from . import coefficients as _coefficients
from .errors import OutsideValidityError, SceneError
# Dormand-Prince 5(4) tables: those of the full-ODE integrator (one copy of the data)
from .integrate import _DOPRI5_A as DP_A, _DOPRI5_B as DP_B, _DOPRI5_C as DP_C
from .integrate import _DOPRI5_E as DP_E, _DOPRI5_P as DP_P
from .params import Initial, Params, SolverOptions, TimeGrid
from .slowflow import SlowFlow

#: Target spacing of the output grid of the slow flow (dimensionless time).
#: The fast periods are 2 pi and 2 pi / w; the envelopes change on the scale
#: 1 / |nu_i| (~ 50 for the paper's scenes), so a spacing of 1 resolves them
#: with cubic interpolation to ~1e-7 relative, at 1/20 of the samples of a
#: full-ODE grid with dt = 0.05.
SLOW_SPACING = 1.0

STATUS_MESSAGES = {
    0: "reached the end of the interval",
    -1: "stopped: the maximum number of steps (solver.max_steps) was reached",
    -2: "stopped: the step size fell below the resolution of the time axis",
    -3: "stopped: the slow flow produced a non-finite state",
}


@njit(cache=True)
def _rhs(p, y, out):
    """Cartesian slow flow; ``p = (c1, c2, sigma1, sigma2, F1, F2, alpha, beta, gamma)``."""
    a1sq = y[0] * y[0] + y[1] * y[1]
    a2sq = y[2] * y[2] + y[3] * y[3]
    nu1 = p[2] + p[6] * a2sq
    nu2 = p[3] + p[7] * a1sq + p[8] * a2sq
    h1 = 0.5 * p[0]
    h2 = 0.5 * p[1]
    out[0] = -h1 * y[0] - nu1 * y[1]
    out[1] = -h1 * y[1] + nu1 * y[0] + p[4]
    out[2] = -h2 * y[2] - nu2 * y[3]
    out[3] = -h2 * y[3] + nu2 * y[2] + p[5]


@njit(cache=True)
def _rms(v, scale):
    s = 0.0
    for i in range(v.size):
        q = v[i] / scale[i]
        s += q * q
    return math.sqrt(s / v.size)


@njit(cache=True)
def _dopri5(p, y0, t_eval, rtol, atol, max_steps, A, B, C, E, P):
    """Adaptive DOPRI5 from ``t_eval[0]`` to ``t_eval[-1]``, sampled at ``t_eval``.

    Returns (Y (len(t_eval), 4), status, nfev, nsteps, nrejected); status as
    in :data:`STATUS_MESSAGES`. ``t_eval`` must be increasing.
    """
    n = y0.size
    m = t_eval.size
    Y = np.full((m, n), np.nan)
    K = np.empty((7, n))
    y = y0.copy()
    ytmp = np.empty(n)
    ynew = np.empty(n)
    scale = np.empty(n)
    t = t_eval[0]
    tend = t_eval[m - 1]
    Y[0, :] = y
    _rhs(p, y, K[0])
    nfev = 1
    # initial step (Hairer, Norsett & Wanner, II.4)
    for i in range(n):
        scale[i] = atol + rtol * abs(y[i])
    d0 = _rms(y, scale)
    d1 = _rms(K[0], scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, tend - t)
    for i in range(n):
        ytmp[i] = y[i] + h0 * K[0, i]
    _rhs(p, ytmp, K[1])
    nfev += 1
    for i in range(n):
        ynew[i] = K[1, i] - K[0, i]
    d2 = _rms(ynew, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** 0.2
    h = min(100.0 * h0, h1, tend - t)
    j = 1
    nsteps = 0
    nrej = 0
    status = 0
    rejected_last = False
    while j < m:
        if nsteps >= max_steps:
            status = -1
            break
        last = False
        if h >= tend - t:
            h = tend - t
            last = True
        if h <= 1e-14 * max(1.0, abs(t)):
            status = -2
            break
        for s in range(1, 6):
            for i in range(n):
                acc = 0.0
                for q in range(s):
                    acc += A[s, q] * K[q, i]
                ytmp[i] = y[i] + h * acc
            _rhs(p, ytmp, K[s])
        for i in range(n):
            acc = 0.0
            for q in range(6):
                acc += B[q] * K[q, i]
            ynew[i] = y[i] + h * acc
        _rhs(p, ynew, K[6])
        nfev += 6
        nsteps += 1
        for i in range(n):
            acc = 0.0
            for q in range(7):
                acc += E[q] * K[q, i]
            ytmp[i] = h * acc
            scale[i] = atol + rtol * max(abs(y[i]), abs(ynew[i]))
        err = _rms(ytmp, scale)
        if not math.isfinite(err):
            status = -3
            break
        if err <= 1.0:
            tnew = tend if last else t + h
            while j < m and t_eval[j] <= tnew:
                x = (t_eval[j] - t) / h
                for i in range(n):
                    acc = 0.0
                    for q in range(7):
                        acc += K[q, i] * (x * (P[q, 0] + x * (P[q, 1] + x * (P[q, 2] + x * P[q, 3]))))
                    Y[j, i] = y[i] + h * acc
                j += 1
            t = tnew
            for i in range(n):
                y[i] = ynew[i]
                K[0, i] = K[6, i]
            fac = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** -0.2)
            if rejected_last:
                fac = min(fac, 1.0)
            h *= fac
            rejected_last = False
        else:
            nrej += 1
            h *= max(0.2, 0.9 * err ** -0.2)
            rejected_last = True
    return Y, status, nfev, nsteps, nrej


def flow_vector(flow: SlowFlow) -> np.ndarray:
    """The kernel's parameter vector of a scalar :class:`SlowFlow`."""
    return np.array([float(np.asarray(getattr(flow, k)).reshape(())) for k in
                     ("c1", "c2", "sigma1", "sigma2", "F1", "F2", "alpha", "beta", "gamma")])


def integrate_slow_flow(flow: SlowFlow, y0, t, rtol: float = 1e-9, atol: float = 1e-12,
                        max_steps: int = 50_000_000):
    """Integrate the Cartesian slow flow of one parameter point.

    ``y0`` (4,) = (u1, v1, u2, v2) at ``t[0]``; ``t`` (m,) increasing output
    times. Returns ``(Y (m, 4), status, nfev, nsteps)``; on failure the rows
    after the last reached time are NaN and ``status < 0``.
    """
    t = np.ascontiguousarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be an increasing 1-D array of at least two times")
    Y, status, nfev, nsteps, _ = _dopri5(flow_vector(flow), np.asarray(y0, float).copy(), t,
                                         float(rtol), float(atol), int(max_steps),
                                         DP_A, DP_B, DP_C, DP_E, DP_P)
    return Y, int(status), int(nfev), int(nsteps)


# --------------------------------------------------------------------------- initial mapping

def _linear_response(amplitude, omega, damping, frequency, key):
    """Complex amplitude X of x'' + damping x' + omega^2 x = Re(amplitude e^{i frequency t})."""
    den = omega**2 - frequency**2 + 1j * damping * frequency
    if amplitude == 0:
        return 0j
    if den == 0:
        raise OutsideValidityError(
            f"params.{key}: got {frequency:g}, expected a frequency away from the undamped "
            f"natural frequency {omega:g}: the forced response is unbounded")
    return amplitude / den


def forced_response(params: Params, t):
    """Non-resonant linear forced responses (z, zdot, phi, phidot) at times ``t``.

    z:   z'' + c1 z' + z = f1 cos(p1 t)                (f1 term of (13), cf. (32))
    phi: phi'' + c2 phi' + w^2 phi = ry py^2 sin(py t)  (ry term of (14), cf. (31))

    Their steady (damped) solutions, which the slow flow does not describe.
    """
    t = np.asarray(t, dtype=float)
    Z = _linear_response(params.f1, 1.0, params.c1, params.p1, "p1")
    # ry py^2 sin(py t) = Re(-i ry py^2 e^{i py t})
    Phi = _linear_response(-1j * params.ry * params.py**2, params.w, params.c2, params.py, "py")
    ez, ep = np.exp(1j * params.p1 * t), np.exp(1j * params.py * t)
    return ((Z * ez).real, (1j * params.p1 * Z * ez).real,
            (Phi * ep).real, (1j * params.py * Phi * ep).real)


def initial_slow_state(params: Params, initial: Initial, t0: float = 0.0,
                       subtract_forced: bool = True) -> np.ndarray:
    """Cartesian slow state (u1, v1, u2, v2) = (a1 cos th1, a1 sin th1, a2 cos th2, a2 sin th2)
    that matches the state ``initial`` at time ``t0`` (see the module doc)."""
    z, zd, ph, phd = initial.z, initial.zdot, initial.phi, initial.phidot
    if subtract_forced:
        fz, fzd, fph, fphd = (float(x) for x in forced_response(params, t0))
        z, zd, ph, phd = z - fz, zd - fzd, ph - fph, phd - fphd
    a1, Phi1 = math.hypot(z, zd), math.atan2(-zd, z)
    a2, Phi2 = math.hypot(ph, phd / params.w), math.atan2(-phd / params.w, ph)
    th1 = params.px * t0 - Phi1
    th2 = params.p2 * t0 - Phi2
    return np.array([a1 * math.cos(th1), a1 * math.sin(th1), a2 * math.cos(th2), a2 * math.sin(th2)])


def first_order_state(params: Params, slow, t, add_forced: bool = True):
    """The first-order motion (z, zdot, phi, phidot) described by slow states ``slow``
    (..., 4) Cartesian at times ``t`` — the inverse of :func:`initial_slow_state`."""
    slow = np.asarray(slow, dtype=float)
    t = np.asarray(t, dtype=float)
    a1 = np.hypot(slow[..., 0], slow[..., 1])
    a2 = np.hypot(slow[..., 2], slow[..., 3])
    ph1 = params.px * t - np.arctan2(slow[..., 1], slow[..., 0])
    ph2 = params.p2 * t - np.arctan2(slow[..., 3], slow[..., 2])
    out = [a1 * np.cos(ph1), -a1 * np.sin(ph1), a2 * np.cos(ph2), -params.w * a2 * np.sin(ph2)]
    if add_forced:
        out = [x + f for x, f in zip(out, forced_response(params, t))]
    return tuple(out)


# --------------------------------------------------------------------------- result

@dataclass(frozen=True)
class Modulation:
    """Slow-flow solution sampled at ``t`` (n,).

    ``a1, a2`` amplitudes of z and phi; ``theta1, theta2`` modified phases
    (41) wrapped to (-pi, pi]; ``cartesian`` (n, 4) = (u1, v1, u2, v2).
    """

    t: np.ndarray
    cartesian: np.ndarray
    params: Params
    coefficients: str
    status: int = 0
    nfev: int = 0
    nsteps: int = 0
    subtract_forced: bool = True
    a1: np.ndarray = field(init=False, repr=False)
    a2: np.ndarray = field(init=False, repr=False)
    theta1: np.ndarray = field(init=False, repr=False)
    theta2: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        y = self.cartesian
        object.__setattr__(self, "a1", np.hypot(y[:, 0], y[:, 1]))
        object.__setattr__(self, "a2", np.hypot(y[:, 2], y[:, 3]))
        object.__setattr__(self, "theta1", np.arctan2(y[:, 1], y[:, 0]))
        object.__setattr__(self, "theta2", np.arctan2(y[:, 3], y[:, 2]))

    @property
    def complete(self) -> bool:
        return self.status == 0

    @property
    def message(self) -> str:
        return STATUS_MESSAGES.get(self.status, f"status {self.status}")

    def amplitudes_at(self, t):
        """(a1(t), a2(t)) by cubic-spline interpolation of the smooth Cartesian
        components (the amplitudes themselves have a kink where they touch 0)."""
        from scipy.interpolate import CubicSpline
        spline = CubicSpline(self.t, self.cartesian, axis=0)
        y = spline(np.asarray(t, dtype=float))
        return np.hypot(y[..., 0], y[..., 1]), np.hypot(y[..., 2], y[..., 3])


def slow_times(time: TimeGrid, max_spacing: float = SLOW_SPACING) -> np.ndarray:
    """Output times of the slow flow: the scene's sample times thinned to a spacing of
    at most ``max_spacing`` (never finer than the scene's own grid), ends included."""
    n = time.n_samples
    spacing = (time.end - time.start) / (n - 1) if time.samples is not None else time.dt
    stride = max(1, int(math.floor(max_spacing / spacing * (1 + 1e-12))))
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return np.asarray(time.sample_time(idx), dtype=float)


def modulate(params: Params, initial: Initial, time: TimeGrid, coefficients: str = "derived",
             solver: SolverOptions = SolverOptions(), max_spacing: float = SLOW_SPACING,
             subtract_forced: bool = True) -> Modulation:
    """Integrate the slow flow (44)-(47) over ``time`` from the state ``initial``.

    The tolerances and step limit are the scene's ``solver.rtol/atol/max_steps``
    (``solver.method`` names the full-ODE integrator and is not used here).
    Raises :class:`OutsideValidityError` for w near 1/2 and ``SceneError`` for
    an unknown coefficient set.
    """
    _coefficients.check_validity(params.w)
    flow = SlowFlow.from_params(params, coefficients)
    t = slow_times(time, max_spacing)
    y0 = initial_slow_state(params, initial, t0=float(t[0]), subtract_forced=subtract_forced)
    Y, status, nfev, nsteps = integrate_slow_flow(flow, y0, t, solver.rtol, solver.atol,
                                                  solver.max_steps)
    return Modulation(t=t, cartesian=Y, params=params, coefficients=coefficients,
                      status=status, nfev=nfev, nsteps=nsteps, subtract_forced=subtract_forced)


def _time_of(scene) -> TimeGrid:
    if scene.time is None:
        raise SceneError("time", "nothing (the section is missing)",
                         "a mapping with at least 'end' (modulate integrates over a time interval)")
    return scene.time


def modulate_scene(scene, **kwargs) -> Modulation:
    """:func:`modulate` on a :class:`~pendres.params.Scene` (other models than the primary
    one: ``pendres.models.integration.modulate`` through the model interface)."""
    if getattr(scene, "model", "primary") != "primary":
        from .models import get
        from .models.integration import modulate as modulate_model
        return modulate_model(get(scene.model), scene.params, scene.initial, _time_of(scene),
                              scene.coefficients, scene.solver, **kwargs)
    return modulate(scene.params, scene.initial, _time_of(scene), scene.coefficients,
                    scene.solver, **kwargs)


# --------------------------------------------------------------------------- comparison

@dataclass(frozen=True)
class Comparison:
    """Slow flow against the full ODE: the paper's error measure E_j (section 4).

    ``E1, E2`` over every extremum of z, phi in (t_start, t_end) (``n1, n2`` of
    them), as section 4 defines it; ``E1_peaks, E2_peaks`` the same measure over
    the crest of each half cycle only (``metrics.half_cycle_peaks``), which
    leaves out the extrema a small fast ripple adds near every crest.
    """

    modulation: Modulation
    trajectory: object          # pendres Trajectory of the same scene
    E1: float
    E2: float
    n1: int
    n2: int
    E1_peaks: float
    E2_peaks: float
    n1_peaks: int
    n2_peaks: int

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("E1", "E2", "n1", "n2",
                                              "E1_peaks", "E2_peaks", "n1_peaks", "n2_peaks")}


def compare(modulation: Modulation, trajectory) -> Comparison:
    """E_1 (z) and E_2 (phi) of ``modulation`` against the extrema of ``trajectory``."""
    from .metrics import half_cycle_peaks, modulation_error
    t0, t1 = float(modulation.t[0]), float(modulation.t[-1])
    out = {}
    for j, name in ((1, "z"), (2, "phi")):
        times, values = trajectory.extrema[name]
        times, values = np.asarray(times, float), np.asarray(values, float)
        inside = (times > t0) & (times < t1)
        times, values = times[inside], values[inside]
        out[f"E{j}"] = modulation_error(modulation.amplitudes_at(times)[j - 1], values)
        out[f"n{j}"] = int(times.size)
        pt, pv = half_cycle_peaks(times, values)
        out[f"E{j}_peaks"] = modulation_error(modulation.amplitudes_at(pt)[j - 1], pv)
        out[f"n{j}_peaks"] = int(pt.size)
    return Comparison(modulation, trajectory, **out)


def compare_scene(scene, series=("z", "zdot", "phi", "phidot"), **kwargs) -> Comparison:
    """Run the slow flow and the full ODE (``pendres.simulate``) on ``scene``; measure E_j."""
    from dataclasses import replace

    from .simulation import simulate
    mod = modulate_scene(scene, **kwargs)
    outputs = replace(scene.outputs, series=tuple(series), extrema=("z", "phi"))
    traj = simulate(scene.params, scene.initial, _time_of(scene), scene.solver, outputs)
    return compare(mod, traj)
