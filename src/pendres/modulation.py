"""The slow flow in time from a scene's initial state, and against the full equations.

:func:`modulate` maps the scene's initial state to the model's slow state (the model's
``initial_state``, :mod:`pendres.models.firstorder`), integrates the model's slow flow with
the one slow-flow integration (:mod:`pendres.models.integration`) and returns the
:class:`Modulation` record (amplitudes and phases in time); :func:`compare` measures it
against a run of the full equations (13)-(14) by the paper's E_j (section 4). Every model
goes the same way: nothing here knows a particular model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import models as _models
from .limits import SLOW_SPACING
from .metrics import half_cycle_peaks, modulation_error
from .models.integration import integrate as _integrate
from .params import Initial, Params, SolverOptions, TimeGrid
from .simulation import Trajectory, simulate
from .status import Status, describe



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
             subtract_forced: bool = True, model=None) -> Modulation:
    """Integrate ``model``'s slow flow (default: (44)-(47)) over ``time`` from ``initial``.

    The tolerances and step limit are the scene's ``solver.rtol/atol/max_steps``
    (``solver.method`` names the full-ODE integrator and is not used here).
    Raises :class:`~pendres.errors.OutsideValidityError` where the model does not hold
    (for (44)-(47): w near 1/2) and ``SceneError`` for an unknown coefficient set.
    """
    model = _models.get(model)
    flow = model.flow(params, coefficients)
    t = slow_times(time, max_spacing)
    y0 = model.initial_state(params, initial, float(t[0]), subtract_forced=subtract_forced)
    sol = _integrate(model, flow, y0, t, solver.rtol, solver.atol, solver.max_steps)
    return Modulation(t=t, cartesian=sol.y, params=params, coefficients=coefficients,
                      status=int(sol.status), nfev=sol.nfev, nsteps=sol.nsteps,
                      subtract_forced=subtract_forced, stop_message=sol.message)


def _time_of(scene) -> TimeGrid:
    return scene.require_time("modulate")


def modulate_scene(scene, **kwargs) -> Modulation:
    """:func:`modulate` on a :class:`~pendres.params.Scene` (its model, coefficient set, solver)."""
    return modulate(scene.params, scene.initial, _time_of(scene), scene.coefficients,
                    scene.solver, model=scene.model_ref, **kwargs)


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

    mod = modulate_scene(scene, **kwargs)
    outputs = replace(scene.outputs, series=tuple(series), extrema=("z", "phi"))
    traj = simulate(scene.params, scene.initial, _time_of(scene), scene.solver, outputs)
    return compare(mod, traj)
