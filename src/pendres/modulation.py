"""Integrate the slow flow (44)-(47) from a scene's initial state.

The slow flow is integrated in its Cartesian form (``slowflow.rhs_cartesian``,
regular at zero amplitude) by the Runge-Kutta core of ``integrate.py`` with the
Dormand-Prince 5(4) pair and its 4th-order dense output (the tables of Dormand
& Prince 1980 / Shampine 1986, the same as scipy's ``RK45``), on the compiled
right-hand side :func:`slow_rhs`. The state has four components and moves on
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
z to f1 cos(p1 tau) and that of phi to the horizontal support motion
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
from typing import TYPE_CHECKING

import numpy as np
from .jit import njit

from . import coefficients as _coefficients
from . import integrate as _rk
from .errors import OutsideValidityError
from .params import Initial, Params, SolverOptions, TimeGrid
from .slowflow import SlowFlow
from .status import Status, describe

if TYPE_CHECKING:
    from .simulation import Trajectory

#: Target spacing of the output grid of the slow flow (dimensionless time).
#: The fast periods are 2 pi and 2 pi / w; the envelopes change on the scale
#: 1 / |nu_i| (~ 50 for the paper's scenes), so a spacing of 1 resolves them
#: with cubic interpolation to ~1e-7 relative, at 1/20 of the samples of a
#: full-ODE grid with dt = 0.05.
SLOW_SPACING = 1.0

#: Order of the slow flow's parameter array ``p`` (the coefficients of (44)-(47)).
SLOW_PARAM_ORDER = ("c1", "c2", "sigma1", "sigma2", "F1", "F2", "alpha", "beta", "gamma")
S_C1, S_C2, S_SIGMA1, S_SIGMA2, S_F1, S_F2, S_ALPHA, S_BETA, S_GAMMA = range(len(SLOW_PARAM_ORDER))

#: The Runge-Kutta method of the slow flow (a key of ``tableaus.TABLEAUS``).
SLOW_METHOD = "dopri5"


@njit(cache=True, inline="always")
def slow_rhs(t, y, p, out):
    """The compiled kernel of the Cartesian slow flow (44)-(47): dy/dt into ``out``.

    This is the right-hand side that the Runge-Kutta core integrates
    (``integrate.make_stepper(slow_rhs, 4, "dopri5")``) and that a slow-flow
    model exposes as its ``kernel``. ``t`` float (unused: the flow is
    autonomous), ``y`` (4,) = (u1, v1, u2, v2) = (a1 cos theta1, a1 sin theta1,
    a2 cos theta2, a2 sin theta2), ``p`` (9,) in :data:`SLOW_PARAM_ORDER`,
    ``out`` (4,), not aliasing ``y``. With nu1 = sigma1 + alpha a2^2 and
    nu2 = sigma2 + beta a1^2 + gamma a2^2::

        u1' = -c1/2 u1 - nu1 v1        v1' = -c1/2 v1 + nu1 u1 + F1
        u2' = -c2/2 u2 - nu2 v2        v2' = -c2/2 v2 + nu2 u2 + F2
    """
    a1sq = y[0] * y[0] + y[1] * y[1]
    a2sq = y[2] * y[2] + y[3] * y[3]
    nu1 = p[S_SIGMA1] + p[S_ALPHA] * a2sq
    nu2 = p[S_SIGMA2] + p[S_BETA] * a1sq + p[S_GAMMA] * a2sq
    h1 = 0.5 * p[S_C1]
    h2 = 0.5 * p[S_C2]
    out[0] = -h1 * y[0] - nu1 * y[1]
    out[1] = -h1 * y[1] + nu1 * y[0] + p[S_F1]
    out[2] = -h2 * y[2] - nu2 * y[3]
    out[3] = -h2 * y[3] + nu2 * y[2] + p[S_F2]


def flow_vector(flow: SlowFlow) -> np.ndarray:
    """The kernel's parameter vector (:data:`SLOW_PARAM_ORDER`) of a scalar :class:`SlowFlow`."""
    return np.array([float(np.asarray(getattr(flow, k)).reshape(())) for k in SLOW_PARAM_ORDER])


def solve_slow_flow(flow: SlowFlow, y0, t, rtol: float = 1e-9, atol: float = 1e-12,
                    max_steps: int = 50_000_000) -> _rk.Solution:
    """Integrate the Cartesian slow flow of one parameter point (the whole record).

    ``y0`` (4,) = (u1, v1, u2, v2) at ``t[0]``; ``t`` (m,) increasing output
    times. Returns an ``integrate.Solution``: ``y`` (m, 4), NaN after the last
    reached time on failure, ``status`` a :class:`~pendres.status.Status`.
    """
    t = np.ascontiguousarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be an increasing 1-D array of at least two times")
    kernel = _rk.make_stepper(slow_rhs, 4, SLOW_METHOD)
    return _rk.solve(kernel, flow_vector(flow), np.asarray(y0, float), t, rtol=float(rtol),
                     atol=float(atol), max_steps=int(max_steps))


def integrate_slow_flow(flow: SlowFlow, y0, t, rtol: float = 1e-9, atol: float = 1e-12,
                        max_steps: int = 50_000_000):
    """Integrate the Cartesian slow flow of one parameter point.

    ``y0`` (4,) = (u1, v1, u2, v2) at ``t[0]``; ``t`` (m,) increasing output
    times. Returns ``(Y (m, 4), status, nfev, nsteps)``; on failure the rows
    after the last reached time are NaN and ``status < 0`` (``pendres.status``).
    """
    sol = solve_slow_flow(flow, y0, t, rtol, atol, max_steps)
    return sol.y, int(sol.status), sol.nfev, sol.nsteps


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
                       subtract_forced: bool = True,
                       swing_frequency: float | None = None) -> np.ndarray:
    """Cartesian slow state (u1, v1, u2, v2) = (a1 cos th1, a1 sin th1, a2 cos th2, a2 sin th2)
    that matches the state ``initial`` at time ``t0`` (see the module doc).

    ``swing_frequency`` is the frequency the swing's phase theta2 is measured against:
    p2 for (44)-(47) (the default), px / 2 for the internal resonance 1 = 2w.
    """
    p2 = params.p2 if swing_frequency is None else swing_frequency
    z, zd, ph, phd = initial.z, initial.zdot, initial.phi, initial.phidot
    if subtract_forced:
        fz, fzd, fph, fphd = (float(x) for x in forced_response(params, t0))
        z, zd, ph, phd = z - fz, zd - fzd, ph - fph, phd - fphd
    a1, Phi1 = math.hypot(z, zd), math.atan2(-zd, z)
    a2, Phi2 = math.hypot(ph, phd / params.w), math.atan2(-phd / params.w, ph)
    th1 = params.px * t0 - Phi1
    th2 = p2 * t0 - Phi2
    return np.array([a1 * math.cos(th1), a1 * math.sin(th1), a2 * math.cos(th2), a2 * math.sin(th2)])


def first_order_state(params: Params, slow, t, add_forced: bool = True,
                      swing_frequency: float | None = None):
    """The first-order motion (z, zdot, phi, phidot) described by slow states ``slow``
    (..., 4) Cartesian at times ``t`` — the inverse of :func:`initial_slow_state` (same
    ``swing_frequency``)."""
    p2 = params.p2 if swing_frequency is None else swing_frequency
    slow = np.asarray(slow, dtype=float)
    t = np.asarray(t, dtype=float)
    a1 = np.hypot(slow[..., 0], slow[..., 1])
    a2 = np.hypot(slow[..., 2], slow[..., 3])
    ph1 = params.px * t - np.arctan2(slow[..., 1], slow[..., 0])
    ph2 = p2 * t - np.arctan2(slow[..., 3], slow[..., 2])
    out = [a1 * np.cos(ph1), -a1 * np.sin(ph1), a2 * np.cos(ph2), -params.w * a2 * np.sin(ph2)]
    if add_forced:
        out = [x + f for x, f in zip(out, forced_response(params, t))]
    return tuple(out)


# --------------------------------------------------------------------------- result

@dataclass(frozen=True)
class Modulation:
    """Slow-flow solution sampled at ``t`` (n,).

    ``a1, a2`` amplitudes of z and phi; ``theta1, theta2`` modified phases
    (41) wrapped to (-pi, pi]; ``cartesian`` (n, 4) = (u1, v1, u2, v2);
    ``status`` a :class:`~pendres.status.Status` integer, ``stop_message`` the
    integrator's message (``message`` falls back to the status table).
    """

    t: np.ndarray
    cartesian: np.ndarray
    params: Params
    coefficients: str
    status: int = 0
    nfev: int = 0
    nsteps: int = 0
    subtract_forced: bool = True
    stop_message: str = field(default="", repr=False)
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
        return self.status == Status.SUCCESS

    @property
    def message(self) -> str:
        if self.stop_message:
            return self.stop_message
        return describe(self.status, t_end=float(self.t[-1]) if len(self.t) else math.nan)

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
    sol = solve_slow_flow(flow, y0, t, solver.rtol, solver.atol, solver.max_steps)
    return Modulation(t=t, cartesian=sol.y, params=params, coefficients=coefficients,
                      status=int(sol.status), nfev=sol.nfev, nsteps=sol.nsteps,
                      subtract_forced=subtract_forced, stop_message=sol.message)


def _time_of(scene) -> TimeGrid:
    return scene.require_time("modulate")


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
    trajectory: "Trajectory"    # the full ODE on the same scene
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
