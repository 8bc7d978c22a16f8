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

All runs are independent tasks for one :class:`pendres.executor.Executor`:
serial, a local process pool or a Dask cluster give the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from . import models
from .attractor import Attractor, Settle, measure
from .params import SERIES, Params, SolverOptions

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
