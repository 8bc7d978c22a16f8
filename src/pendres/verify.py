"""The full equations as the judge of the slow flow's steady states.

:func:`verify_scene` starts every stable steady state of a scene's slow flow
(44)-(47) (with ``all_roots`` the unstable ones too) in the full equations
(13)-(14) from its first-order reconstruction (the slow-flow model's
``reconstruct`` at t = 0, :mod:`pendres.models`: z ~ a1 cos(px t - theta1), phi ~ a2 cos(p2 t - theta2), plus the
non-resonant forced responses), measures where each run settles
(:func:`pendres.attractor.measure`) and gives a verdict:

* ``confirmed`` -- settled steady with both amplitudes within ``tol`` of the
  prediction: max_k |a_k,measured - a_k| / max(a_k, floor_k) <= tol, where
  floor_k = 1 % of the validity bound of a_k (so that a state with a_k = 0 is
  judged on an absolute scale);
* ``moved`` -- settled steady elsewhere (another attractor, or the same state
  displaced by more than ``tol``);
* ``modulated``, ``escaped``, ``unsettled`` -- the class of the measured motion.

Besides, the state of rest and ``starts`` random initial states are run, to
find attractors the slow flow does not have. The random states are
first-order motions with amplitudes drawn uniformly inside the validity range
(0 <= a1 <= 0.3, 0 <= a2 <= 0.5) and phases uniformly in [-pi, pi), from
``numpy.random.default_rng(seed)``; each start reports the predicted stable
state it settled on (``matches``), if any.

Along a sweep, :func:`verify_sweep` does the same for the stable states of a
:class:`pendres.sweeps.Sweep` at some of its values (``sweep --verify``); over a
grid, :func:`validity_map` compares where the slow flow and the full equations
go from the same start (``map --verify``).

All runs are independent tasks for one :class:`pendres.executor.Executor`:
serial, a local process pool or a Dask cluster give the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from . import models
from .models.integration import integrate as integrate_slow
from .attractor import Attractor, Settle, measure
from .params import SERIES, Initial, Params, SolverOptions
from .status import Status

#: Verdicts of a predicted state, in the order used in output files.
VERDICTS = ("confirmed", "moved", "modulated", "escaped", "unsettled")

#: Default relative tolerance of ``confirmed``.
DEFAULT_TOL = 0.02

#: Amplitude floors of the relative error, as fractions of the validity bounds.
FLOOR_FRACTION = 0.01


@dataclass(frozen=True)
class Task:
    """One full-ODE run: picklable, everything the worker needs."""

    params: Params
    y0: tuple
    settle: Settle = Settle()
    solver: SolverOptions = SolverOptions()
    t0: float = 0.0


def run_task(task: Task) -> Attractor:
    """The executor's task function: :func:`pendres.attractor.measure` of one record."""
    return measure(task.params, np.asarray(task.y0, dtype=float), task.t0, task.settle, task.solver)


def warm(params: Params, method: str = "dop853") -> None:
    """Load the compiled kernels for ``params`` in a worker (once per process)."""
    import scipy.signal  # noqa: F401  (used by the modulation test)
    measure(params, np.zeros(4), settle=Settle(window=1.0, t_max=2.0),
            solver=SolverOptions(method=method))


@dataclass(frozen=True)
class Verification:
    """What :func:`verify_scene` found.

    ``states`` one dict per predicted state (a1, a2, theta1, theta2, stable,
    marginal, valid, initial, verdict, error, nearest: the index of the predicted
    state closest to the measured steady state, which tells a state displaced
    by more than ``tol`` from one that moved to another) with ``measured`` the
    :class:`Attractor`; ``starts`` one dict per extra start (initial, matches,
    measured); ``ok`` True when every stable state inside the validity range
    is confirmed.
    """

    params: Params
    coefficients: str
    tol: float
    seed: int
    settle: Settle
    states: list = field(default_factory=list)
    starts: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(s["verdict"] == "confirmed" for s in self.states if s["stable"] and s["valid"])

    def record(self) -> dict:
        """JSON-ready: ``{"parameters", "coefficients", "tol", "seed", "ok", "states", "starts"}``."""
        def clean(x):
            return None if (isinstance(x, float) and not math.isfinite(x)) else x
        states = [{**{k: clean(v) for k, v in s.items() if k != "measured"},
                   "measured": s["measured"].as_dict()} for s in self.states]
        starts = [{**{k: v for k, v in s.items() if k != "measured"},
                   "measured": s["measured"].as_dict()} for s in self.starts]
        return {"parameters": self.params.attrs(), "coefficients": self.coefficients,
                "tol": self.tol, "seed": self.seed, "ok": self.ok,
                "states": states, "starts": starts}


def amplitude_error(predicted, measured, model=None) -> float:
    """max_k |m_k - p_k| / max(p_k, floor_k) over (a1, a2); NaN if not measured."""
    valid = models.get(model).valid_max
    floors = (FLOOR_FRACTION * valid["a1"], FLOOR_FRACTION * valid["a2"])
    if not all(math.isfinite(m) for m in measured):
        return math.nan
    return max(abs(m - p) / max(p, f) for p, m, f in zip(predicted, measured, floors))


def verdict(predicted, measured: Attractor, tol: float, model=None) -> tuple[str, float]:
    """(verdict, error) of a predicted state (a1, a2) against what the full equations did."""
    if measured.kind != "steady":
        return measured.kind, math.nan
    err = amplitude_error(predicted, (measured.a1, measured.a2), model)
    return ("confirmed" if err <= tol else "moved"), err


def _nearest(states, m: Attractor, model=None):
    """Index of the predicted state closest (by :func:`amplitude_error`) to a steady measurement."""
    if m.kind != "steady" or not states:
        return None
    errs = [amplitude_error((s["a1"], s["a2"]), (m.a1, m.a2), model) for s in states]
    return int(np.argmin(errs))


def _initial(y) -> dict:
    return {name: float(v) for name, v in zip(SERIES, y)}


def random_starts(params: Params, n: int, seed: int, model=None) -> np.ndarray:
    """``n`` first-order initial states (n, 4) with amplitudes inside the validity range."""
    model = models.get(model)
    rng = np.random.default_rng(seed)
    a1 = rng.uniform(0.0, model.valid_max["a1"], n)
    a2 = rng.uniform(0.0, model.valid_max["a2"], n)
    th1 = rng.uniform(-math.pi, math.pi, n)
    th2 = rng.uniform(-math.pi, math.pi, n)
    slow = np.stack([a1 * np.cos(th1), a1 * np.sin(th1), a2 * np.cos(th2), a2 * np.sin(th2)], -1)
    return np.stack(model.reconstruct(params, slow, np.zeros(n)), -1)


def verify(params: Params, coefficients: str = "derived", starts: int = 8, tol: float = DEFAULT_TOL,
           all_roots: bool = False, seed: int = 0, settle: Settle = Settle(),
           solver: SolverOptions = SolverOptions(), executor=None, progress=None,
           model=None) -> Verification:
    """Judge the steady states of the slow flow at ``params`` by the full equations.

    ``model`` a slow-flow model or its name (default ``primary``); ``executor`` a
    :class:`pendres.executor.Executor` (default: serial); ``progress(done, total)``
    is passed on to it.
    """
    from .executor import Executor
    model = models.get(model)

    if not (isinstance(starts, int) and starts >= 0):
        raise ValueError(f"starts: got {starts!r}, expected a whole number >= 0")
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol: got {tol!r}, expected a number > 0")
    model.check(params)
    states = model.solve(model.flow(params, coefficients))
    chosen = [k for k in range(int(states.count)) if all_roots or bool(states.stable[k])]
    cart = states.cartesian
    y_states = [np.array(model.reconstruct(params, cart[k], 0.0)) for k in chosen]
    y_starts = [np.zeros(4), *random_starts(params, starts, seed, model)]
    tasks = [Task(params, tuple(float(v) for v in y), settle, solver) for y in y_states + y_starts]
    executor = executor or Executor(jobs=1)
    measured = executor.run(tasks, run_task, progress)

    out_states = []
    for k, y, m in zip(chosen, y_states, measured[:len(chosen)]):
        pred = (float(states.a1[k]), float(states.a2[k]))
        v, err = verdict(pred, m, tol, model)
        out_states.append({
            "a1": pred[0], "a2": pred[1],
            "theta1": float(states.theta1[k]), "theta2": float(states.theta2[k]),
            "stable": bool(states.stable[k]), "marginal": bool(states.marginal[k]),
            "valid": bool(states.valid[k]), "initial": _initial(y),
            "verdict": v, "error": err, "measured": m})
    for s in out_states:
        s["nearest"] = _nearest(out_states, s["measured"], model)
    out_starts = []
    for y, m in zip(y_starts, measured[len(chosen):]):
        match = None
        if m.kind == "steady":
            for i, s in enumerate(out_states):
                if s["stable"] and amplitude_error((s["a1"], s["a2"]), (m.a1, m.a2), model) <= tol:
                    match = i
                    break
        out_starts.append({"initial": _initial(y), "matches": match, "measured": m})
    return Verification(params=params, coefficients=coefficients, tol=float(tol), seed=int(seed),
                        settle=settle, states=out_states, starts=out_starts)


def verify_scene(scene, **kwargs) -> Verification:
    """:func:`verify` on a :class:`~pendres.params.Scene` (its params, coefficients, solver)."""
    kwargs.setdefault("solver", scene.solver)
    kwargs.setdefault("model", getattr(scene, "model", None))
    return verify(scene.params, scene.coefficients, **kwargs)


# --------------------------------------------------------------------------- reporting

def _fmt(x, spec="10.5g"):
    return f"{'-':>{spec.split('.')[0]}}" if x is None or not math.isfinite(x) else format(x, spec)


def _measured_text(m: Attractor) -> str:
    if m.kind == "steady":
        return f"steady a1 = {m.a1:.5g}, a2 = {m.a2:.5g}"
    if m.kind == "modulated":
        return (f"modulated a1 {m.a1_min:.4g}..{m.a1_max:.4g}, a2 {m.a2_min:.4g}..{m.a2_max:.4g}, "
                f"period {m.period:.4g}")
    return f"{m.kind}: {m.reason}"


def summary(result: Verification) -> str:
    """Plain-text report: one line per predicted state and per start."""
    p = result.params
    lines = [f"verify: {len(result.states)} slow-flow state(s), {len(result.starts)} start(s) "
             f"(coefficients: {result.coefficients}; sigma1 = {p.sigma1:g}, sigma2 = {p.sigma2:g}; "
             f"tol = {result.tol:g})",
             f"{'a1':>10} {'a2':>10} {'stable':>6} {'valid':>5} {'verdict':>10} {'error':>9} "
             f"{'t_end':>8}  measured"]
    for s in result.states:
        m = s["measured"]
        lines.append(f"{s['a1']:10.5g} {s['a2']:10.5g} {'yes' if s['stable'] else 'no':>6} "
                     f"{'yes' if s['valid'] else 'no':>5} {s['verdict']:>10} "
                     f"{_fmt(s['error'], '9.2e')} {m.t_end:8.0f}  {_measured_text(m)}")
    lines.append("starts:")
    for i, s in enumerate(result.starts):
        m = s["measured"]
        y = s["initial"]
        where = f" = state {s['matches'] + 1}" if s["matches"] is not None else ""
        label = "rest" if i == 0 else f"random {i}"
        lines.append(f"  {label:>9} (z {y['z']:+.3g}, phi {y['phi']:+.3g}): "
                     f"{_measured_text(m)}{where} (t_end {m.t_end:.0f})")
    lines.append("every stable state inside the validity range is confirmed" if result.ok
                 else "NOT every stable state inside the validity range is confirmed")
    return "\n".join(lines)


# --------------------------------------------------------------------------- along a sweep

def sweep_values(sweep, num: int) -> np.ndarray:
    """``num`` of the swept values, evenly spread over the requested grid (both ends included).

    The points a refined sweep inserted (``sweep.requested`` False) are not chosen: they
    crowd at folds, and the verification is about the grid the user asked for.
    """
    values = np.asarray(sweep.values)
    requested = getattr(sweep, "requested", None)
    if requested is not None:
        values = values[np.asarray(requested, bool)]
    n = values.size
    if not (isinstance(num, int) and num >= 1):
        raise ValueError(f"--verify-num: got {num!r}, expected a whole number >= 1")
    idx = np.unique(np.round(np.linspace(0, n - 1, min(num, n))).astype(int))
    return values[idx]


@dataclass(frozen=True)
class SweepVerification:
    """:func:`verify` of the stable states along a sweep, at some of its values.

    ``parameter``; ``values`` (M,) the swept values verified; ``runs`` one list per
    value of dicts (branch, a1, a2, theta1, theta2, valid, initial, verdict, error,
    measured: an :class:`Attractor`), one per stable steady state there, in the
    solver's order (by a2 ascending); ``tol``.
    """

    parameter: str
    values: np.ndarray
    runs: tuple
    tol: float
    coefficients: str = "derived"

    @property
    def width(self) -> int:
        """The most runs at one value (the ``start`` dimension of the files)."""
        return max((len(r) for r in self.runs), default=0)

    @property
    def counts(self) -> dict:
        out = {v: 0 for v in VERDICTS}
        for runs in self.runs:
            for r in runs:
                out[r["verdict"]] += 1
        return out

    def record(self) -> dict:
        """JSON-ready: ``{"parameter", "tol", "counts", "points": [{"value", "runs": [...]}]}``."""
        def clean(x):
            return None if (isinstance(x, float) and not math.isfinite(x)) else x
        points = [{"value": float(v),
                   "runs": [{**{k: clean(x) for k, x in r.items() if k != "measured"},
                             "measured": r["measured"].as_dict()} for r in runs]}
                  for v, runs in zip(self.values, self.runs)]
        return {"parameter": self.parameter, "tol": self.tol, "counts": self.counts,
                "points": points}


def verify_sweep(sweep_result, scene, values, executor=None, tol: float = DEFAULT_TOL,
                 settle: Settle = Settle(), progress=None) -> SweepVerification:
    """Start every stable steady state of ``sweep_result`` at ``values`` in the full equations.

    ``sweep_result`` a :class:`pendres.sweeps.Sweep` of ``scene``; ``values`` swept
    values (each is taken at the nearest grid value of the sweep); ``executor`` as in
    :func:`verify`. Verdicts as in :func:`verify` (the same tasks and tests).
    """
    from .executor import Executor
    model = models.get(getattr(scene, "model", None))
    s = sweep_result
    grid = np.asarray(s.values)
    idx = [int(np.argmin(np.abs(grid - float(v)))) for v in np.atleast_1d(values)]
    states = s.states
    a1, a2 = np.asarray(states.a1), np.asarray(states.a2)
    th1, th2 = np.asarray(states.theta1), np.asarray(states.theta2)
    stable, valid = np.asarray(states.stable, bool), np.asarray(states.valid, bool)
    cart = states.cartesian
    solver = scene.solver
    plan, tasks = [], []
    for i in idx:
        params = scene.params.replace(**{**s.fixed, s.parameter: float(grid[i])})
        here = []
        for k in np.flatnonzero(stable[i] & np.isfinite(a1[i])):
            y = np.array(model.reconstruct(params, cart[i, k], 0.0))
            branch = (s.branches_of_root(i, int(k)) or [-1])[0]
            here.append({"branch": int(branch), "a1": float(a1[i, k]), "a2": float(a2[i, k]),
                         "theta1": float(th1[i, k]), "theta2": float(th2[i, k]),
                         "valid": bool(valid[i, k]), "initial": _initial(y)})
            tasks.append(Task(params, tuple(float(v) for v in y), settle, solver))
        plan.append(here)
    executor = executor or Executor(jobs=1)
    measured = iter(executor.run(tasks, run_task, progress))
    for here in plan:
        for r in here:
            m = next(measured)
            r["verdict"], r["error"] = verdict((r["a1"], r["a2"]), m, tol, model)
            r["measured"] = m
    return SweepVerification(parameter=s.parameter, values=grid[idx], runs=tuple(plan),
                             tol=float(tol), coefficients=scene.coefficients)


@dataclass(frozen=True)
class SweepChecks:
    """A sweep with what the full equations say about it: ``verification`` (a
    :class:`SweepVerification` or None) and ``ode`` (a
    :class:`pendres.ode_sweep.OdeSweep` or None)."""

    sweep: object
    verification: SweepVerification | None = None
    ode: object = None

    def record(self, base: dict) -> dict:
        out = dict(base)
        if self.verification is not None:
            out["verify"] = self.verification.record()
        if self.ode is not None:
            out["ode_sweep"] = self.ode.record([f.value for f in self.sweep.folds])
        return out


def sweep_checks_summary(checks: SweepChecks) -> str:
    """Text lines of the verification and the adiabatic sweep (after the sweep's summary)."""
    lines = []
    vs = checks.verification
    if vs is not None:
        c = vs.counts
        lines.append(f"verify: {sum(c.values())} stable state(s) at {vs.values.size} value(s) of "
                     f"{vs.parameter} (tol = {vs.tol:g}): "
                     + ", ".join(f"{n} {k}" for k, n in c.items() if n))
        for v, runs in zip(vs.values, vs.runs):
            for r in runs:
                if r["verdict"] != "confirmed":
                    lines.append(f"  {vs.parameter} = {v:.6g}: a1 = {r['a1']:.4g}, a2 = {r['a2']:.4g} "
                                 f"(branch {r['branch']}{'' if r['valid'] else ', outside validity'}): "
                                 f"{r['verdict']}, {_measured_text(r['measured'])}")
    o = checks.ode
    if o is not None:
        folds = [f.value for f in checks.sweep.folds]
        lines.append(f"ode sweep: {o.parameter} {o.start:g} -> {o.stop:g} -> {o.start:g} at rate "
                     f"{o.rate:g} per unit time ({o.message}); {len(o.jumps)} jump(s)")
        from .ode_sweep import _nearest_fold
        for direction, j in o.jumps:
            near = _nearest_fold(j["value"], folds)
            where = (f"; nearest refined fold {near['fold']:.6g} (distance {near['distance']:+.2e})"
                     if near["fold"] is not None else "")
            lines.append(f"  {direction:>4}: jump at {o.parameter} = {j['value']:.6g}: a1 "
                         f"{j['a1_before']:.4g} -> {j['a1_after']:.4g}, a2 {j['a2_before']:.4g} -> "
                         f"{j['a2_after']:.4g}{where}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- validity maps

@dataclass(frozen=True)
class ValidityTask:
    """One grid point of :func:`validity_map`: the slow flow and the full equations from one start."""

    params: Params
    y0: tuple
    coefficients: str = "derived"
    model: str | None = None
    settle: Settle = Settle()
    solver: SolverOptions = SolverOptions()


def slow_answer(params: Params, coefficients: str, y0, t_end: float, window: float, model=None):
    """Where the slow flow goes from the full state ``y0`` (4,): (a1, a2, steady).

    The slow state of ``y0`` (the model's ``initial_state`` at t = 0) is integrated
    to ``t_end`` by the one slow-flow integration (``models.integration``, rtol 1e-9); ``steady`` when
    a1 and a2 at t_end - window and t_end agree to 0.1 % (of max(a, 1 % of the
    validity bound)).
    """
    model = models.get(model)
    flow = model.flow(params, coefficients)
    s0 = np.asarray(model.initial_state(params, Initial(*(float(v) for v in y0)), 0.0), float)
    sol = integrate_slow(model, flow, s0, np.array([0.0, max(t_end - window, 0.5 * t_end), t_end]))
    if sol.status != Status.SUCCESS or not np.all(np.isfinite(sol.y[-1])):
        return math.nan, math.nan, False
    a = np.hypot(sol.y[:, 0], sol.y[:, 1]), np.hypot(sol.y[:, 2], sol.y[:, 3])
    valid = model.valid_max
    floors = (FLOOR_FRACTION * valid["a1"], FLOOR_FRACTION * valid["a2"])
    steady = all(abs(x[-1] - x[-2]) <= 1e-3 * max(x[-1], f) for x, f in zip(a, floors))
    return float(a[0][-1]), float(a[1][-1]), bool(steady)


def run_validity_task(task: ValidityTask):
    """(Attractor of the full equations, slow a1, slow a2, slow steady) of one grid point."""
    from .attractor import _plan
    m = measure(task.params, np.asarray(task.y0, float), 0.0, task.settle, task.solver)
    plan = _plan(task.params, task.settle)
    t_end = plan.n_windows * plan.n_window * plan.dt
    a1, a2, steady = slow_answer(task.params, task.coefficients, task.y0, t_end,
                                 plan.n_window * plan.dt, task.model)
    return m, a1, a2, steady


@dataclass(frozen=True)
class ValidityMap:
    """Slow flow against full equations over a grid (:func:`validity_map`).

    ``x, y`` parameter names, ``x_values`` (nx,), ``y_values`` (ny,); ``start`` the
    full initial state (z, zdot, phi, phidot); arrays of shape (ny, nx):
    ``difference`` (the relative amplitude difference, :func:`amplitude_error`, NaN
    unless both settled steady), ``slow_a1, slow_a2, slow_steady``, ``full_a1, full_a2``
    (NaN unless steady), ``full_class`` (indices into attractor.CLASSES), ``nfev``.
    """

    x: str
    x_values: np.ndarray
    y: str
    y_values: np.ndarray
    start: tuple
    difference: np.ndarray
    slow_a1: np.ndarray
    slow_a2: np.ndarray
    slow_steady: np.ndarray
    full_a1: np.ndarray
    full_a2: np.ndarray
    full_class: np.ndarray
    nfev: np.ndarray

    def record(self) -> dict:
        def grid(a):
            return [[None if isinstance(v, float) and not math.isfinite(v) else v for v in row]
                    for row in np.asarray(a).tolist()]
        from .attractor import CLASSES
        return {"x": {"parameter": self.x, "values": self.x_values.tolist()},
                "y": {"parameter": self.y, "values": self.y_values.tolist()},
                "start": dict(zip(SERIES, self.start)),
                "difference": grid(self.difference), "slow_a1": grid(self.slow_a1),
                "slow_a2": grid(self.slow_a2), "slow_steady": self.slow_steady.tolist(),
                "full_a1": grid(self.full_a1), "full_a2": grid(self.full_a2),
                "full_class": [[CLASSES[k] for k in row] for row in self.full_class.tolist()]}


def validity_map(scene, x_axis, y_axis, executor=None, start=None, settle: Settle = Settle(),
                 progress=None) -> ValidityMap:
    """Over the grid ``x_axis`` x ``y_axis`` (:class:`~pendres.params.Axis`), the relative
    difference between the slow flow's answer and the full equations' attractor from
    the same start ``start`` (4,) (default: the scene's ``initial``).

    Each grid point is one task (:func:`run_validity_task`) for ``executor``.
    """
    from .executor import Executor
    from .sweeps import check_distinct
    check_distinct(x_axis.parameter, y_axis.parameter)
    model = models.get(getattr(scene, "model", None))
    init = scene.initial
    y0 = tuple(float(v) for v in (start if start is not None else
                                  (init.z, init.zdot, init.phi, init.phidot)))
    xs, ys = np.asarray(x_axis.values(), float), np.asarray(y_axis.values(), float)
    tasks = [ValidityTask(scene.params.replace(**{x_axis.parameter: float(xv), y_axis.parameter: float(yv)}),
                          y0, scene.coefficients, model.name, settle, scene.solver)
             for yv in ys for xv in xs]
    for t in tasks:
        model.check(t.params)
    executor = executor or Executor(jobs=1)
    out = executor.run(tasks, run_validity_task, progress)
    from .attractor import CLASSES
    shape = (ys.size, xs.size)
    diff, fa1, fa2 = (np.full(shape, np.nan) for _ in range(3))
    sa1, sa2 = (np.full(shape, np.nan) for _ in range(2))
    ssteady = np.zeros(shape, bool)
    cls = np.zeros(shape, np.int8)
    nfev = np.zeros(shape, np.int64)
    for n, (m, a1, a2, steady) in enumerate(out):
        j, i = divmod(n, xs.size)
        sa1[j, i], sa2[j, i], ssteady[j, i] = a1, a2, steady
        cls[j, i] = CLASSES.index(m.kind)
        nfev[j, i] = m.stats.get("nfev", 0)
        if m.kind == "steady":
            fa1[j, i], fa2[j, i] = m.a1, m.a2
            if steady:
                diff[j, i] = amplitude_error((a1, a2), (m.a1, m.a2), model)
    return ValidityMap(x_axis.parameter, xs, y_axis.parameter, ys, y0, diff, sa1, sa2, ssteady,
                       fa1, fa2, cls, nfev)


def validity_summary(vm: ValidityMap) -> str:
    d = vm.difference
    ok = np.isfinite(d)
    lines = [f"validity map: {vm.x} from {vm.x_values[0]:g} to {vm.x_values[-1]:g} ({vm.x_values.size}) x "
             f"{vm.y} from {vm.y_values[0]:g} to {vm.y_values[-1]:g} ({vm.y_values.size}), start "
             + ", ".join(f"{k} = {v:g}" for k, v in zip(SERIES, vm.start)),
             f"  relative difference slow flow vs full equations: < 1 %: {int(np.sum(d[ok] < 0.01))}, "
             f"1-5 %: {int(np.sum((d[ok] >= 0.01) & (d[ok] < 0.05)))}, >= 5 %: {int(np.sum(d[ok] >= 0.05))}, "
             f"not compared (not both steady): {int(np.sum(~ok))} grid points"]
    if ok.any():
        lines.append(f"  largest difference {np.nanmax(d):.3g}, median {np.nanmedian(d):.3g}")
    return "\n".join(lines)
