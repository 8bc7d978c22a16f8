"""The full equations as the judge of the slow flow's predictions.

:func:`verify_scene` starts every stable steady state of a scene's slow flow
(44)-(47) (with ``all_roots`` the unstable ones too) and every stable limit
cycle of it (a modulated response, :func:`pendres.cycles.at_point`) in the
full equations (13)-(14) from its first-order reconstruction (the slow-flow
model's ``reconstruct`` at t = 0, :mod:`pendres.models`: z ~ a1 cos(px t -
theta1), phi ~ a2 cos(p2 t - theta2), plus the non-resonant forced responses;
for a cycle, from a point of the orbit), measures where each run settles
(:func:`pendres.attractor.measure`, every number with its uncertainty) and
gives a verdict.

Verdicts (:data:`VERDICTS`, one vocabulary for ``verify``, ``sweep --verify``,
``map --verify`` and ``batch``; :data:`MEANINGS` says each in one line)
-----------------------------------------------------------------------------
The error of a steady prediction is max_k |a_k,measured - a_k| / max(a_k,
floor_k), floor_k = 1 % of the validity bound of a_k (so that a state with a_k
= 0 is judged on an absolute scale); that of a cycle is the largest of the
relative error of its period and the errors of a1_min, a1_max, a2_min, a2_max,
each relative to max(the predicted largest a_k, floor_k). Its uncertainty u
is the measurement's, carried the same way. Then

* ``confirmed`` -- the motion of the predicted kind, error + u <= ``tol``;
* ``moved`` -- the motion of the predicted kind, error - u > ``tol``
  (another attractor, or the same one displaced by more than ``tol``);
* ``undecided`` -- the motion of the predicted kind, |error - tol| < u: the
  measurement cannot tell (a verdict never rests on a difference smaller than
  its uncertainty);
* ``steady``, ``modulated`` -- the motion of the other kind (a cycle that
  settled steady, a state that settled modulated);
* ``escaped``, ``unsettled`` -- the class of the measured motion.

A prediction *counts* when it is stable and inside the validity range; the
result is ``ok`` (exit code 0) when every counting prediction is
``confirmed``, else exit code 1 (:func:`passed`).

Besides, the state of rest and ``starts`` random initial states are run, to
find attractors the slow flow does not have. The random states are
first-order motions with amplitudes drawn uniformly inside the validity range
(0 <= a1 <= 0.3, 0 <= a2 <= 0.5) and phases uniformly in [-pi, pi), from
``numpy.random.default_rng(seed)``; each start reports the predicted stable
state (``matches``) or cycle (``matches_cycle``) it settled on, if any.

Along a sweep, :func:`verify_sweep` does the same for the stable states (and
the stable cycles, where the sweep computed cycle branches) of a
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

from . import cycles as _cycles, models
from .models.integration import integrate as integrate_slow
from .attractor import Attractor, Settle, _plan, measure
from .kinds import CLASSES, CYCLE_KEYS, EXACT_KEYS, VERDICTS
from .params import SERIES, Initial, Params, SolverOptions
from .status import Status
from .cycles.field import of_scene
from .executor import Executor
from .sweeps import check_distinct


#: What each verdict means, one line each (the README's table says the same).
MEANINGS = {
    "confirmed": "the full equations settled on the predicted kind of motion, within tol "
                 "beyond the measurement's uncertainty",
    "moved": "the predicted kind of motion, farther than tol beyond the uncertainty",
    "undecided": "the predicted kind of motion; the error is within its uncertainty of tol",
    "steady": "a predicted cycle that settled on a steady motion",
    "modulated": "a predicted steady state that settled on a modulated motion",
    "escaped": "the run left the domain of eqs. (13)-(14) or went over the top",
    "unsettled": "the run did not settle before its time cap",
}

#: Default relative tolerance of ``confirmed``.
DEFAULT_TOL = 0.02

#: Relative tolerance of ``confirmed`` for an exact state: a torus of the full equations is
#: their own answer (truncated to 1e-8), so the run started on it must agree to the
#: measurement's precision, not to the slow flow's.
EXACT_TOL = 1e-3


#: Amplitude floors of the relative error, as fractions of the validity bounds.
FLOOR_FRACTION = 0.01


def decide(error: float, uncertainty: float, tol: float) -> str:
    """``confirmed``, ``moved`` or ``undecided`` from an error and its uncertainty."""
    if not (math.isfinite(error) and math.isfinite(uncertainty)):
        return "undecided"
    if error - uncertainty > tol:
        return "moved"
    if error + uncertainty <= tol:
        return "confirmed"
    return "undecided"


def count(verdicts) -> dict:
    """{verdict: number} over :data:`VERDICTS` (every word, zeros included)."""
    verdicts = list(verdicts)
    return {v: verdicts.count(v) for v in VERDICTS}


def passed(predictions) -> bool:
    """The one exit rule: every prediction that counts (dicts with ``stable``,
    ``valid``, ``verdict``) is confirmed."""
    return all(p["verdict"] == "confirmed" for p in predictions if p["stable"] and p["valid"])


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
    measure(params, np.zeros(4), settle=Settle(window=1.0, t_max=2.0),
            solver=SolverOptions(method=method))


@dataclass(frozen=True)
class Verification:
    """What :func:`verify_scene` found.

    ``states`` one dict per predicted state (a1, a2, theta1, theta2, stable,
    marginal, valid, initial, verdict, error, error_unc, nearest: the index of the
    predicted state closest to the measured steady state, which tells a state
    displaced by more than ``tol`` from one that moved to another) with
    ``measured`` the :class:`Attractor`; ``cycles`` one dict per stable slow-flow
    cycle (period, a1_min, a1_max, a2_min, a2_max, stable, valid, initial, verdict,
    error, error_unc, measured); ``starts`` one dict per extra start (initial,
    matches, matches_cycle, measured); ``ok`` :func:`passed` over states and cycles.
    """

    params: Params
    coefficients: str
    tol: float
    seed: int
    settle: Settle
    states: list = field(default_factory=list)
    starts: list = field(default_factory=list)
    cycles: list = field(default_factory=list)
    exact: list | None = None           # None: not asked for (--exact)
    exact_tol: float = EXACT_TOL
    exact_failed: tuple = ()            # (source, reason) of the seeds that gave no torus

    def _predictions(self):
        return self.states + self.cycles + (self.exact or [])

    @property
    def ok(self) -> bool:
        return passed(self._predictions())

    @property
    def counts(self) -> dict:
        """Verdicts of every prediction (states, cycles, exact states)."""
        return count(s["verdict"] for s in self._predictions())

    @property
    def counting(self) -> dict:
        """Verdicts of the predictions that decide ``ok`` (stable, inside validity)."""
        return count(s["verdict"] for s in self._predictions() if s["stable"] and s["valid"])

    def record(self) -> dict:
        """JSON-ready: ``{"parameters", "coefficients", "tol", "seed", "ok", "counts",
        "counting", "states", "cycles", "starts"}`` and, with exact states, ``"exact":
        {"tol", "states", "failed"}``."""
        def rows(items):
            return [{**{k: _clean(v) for k, v in s.items() if k != "measured"},
                     "measured": s["measured"].as_dict()} for s in items]
        out = {"parameters": self.params.attrs(), "coefficients": self.coefficients,
               "tol": self.tol, "seed": self.seed, "ok": self.ok, "counts": self.counts,
               "counting": self.counting, "states": rows(self.states),
               "cycles": rows(self.cycles), "starts": rows(self.starts)}
        if self.exact is not None:
            out["exact"] = {"tol": self.exact_tol, "states": rows(self.exact),
                            "failed": [{"source": int(k), "reason": why} for k, why in self.exact_failed]}
        return out


def _clean(x):
    return None if (isinstance(x, float) and not math.isfinite(x)) else x


def _floors(model):
    valid = models.get(model).valid_max
    return FLOOR_FRACTION * valid["a1"], FLOOR_FRACTION * valid["a2"]


def amplitude_error(predicted, measured, model=None) -> float:
    """max_k |m_k - p_k| / max(p_k, floor_k) over (a1, a2); NaN if not measured."""
    if not all(math.isfinite(m) for m in measured):
        return math.nan
    return max(abs(m - p) / max(p, f) for p, m, f in zip(predicted, measured, _floors(model)))


def amplitude_error_unc(predicted, uncertainty, model=None) -> float:
    """The uncertainty of :func:`amplitude_error`: max_k u_k / max(p_k, floor_k)."""
    return max(u / max(p, f) for p, u, f in zip(predicted, uncertainty, _floors(model)))


def verdict(predicted, measured: Attractor, tol: float, model=None) -> tuple[str, float, float]:
    """(verdict, error, its uncertainty) of a predicted state (a1, a2) against what the
    full equations did (module doc)."""
    if measured.kind != "steady":
        return measured.kind, math.nan, math.nan
    err = amplitude_error(predicted, (measured.a1, measured.a2), model)
    unc = amplitude_error_unc(predicted, (measured.unc("a1"), measured.unc("a2")), model)
    return decide(err, unc, tol), err, unc


def cycle_error(predicted: dict, measured: Attractor, model=None) -> tuple[float, float]:
    """(error, uncertainty) of a cycle prediction (dict with :data:`CYCLE_KEYS`) against a
    modulated measurement: the period relative to the predicted one, the envelope
    extrema of a_k relative to max(predicted a_k_max, floor_k)."""
    f1, f2 = _floors(model)
    scales = {"period": predicted["period"],
              "a1_min": max(predicted["a1_max"], f1), "a1_max": max(predicted["a1_max"], f1),
              "a2_min": max(predicted["a2_max"], f2), "a2_max": max(predicted["a2_max"], f2)}
    errs = [abs(getattr(measured, k) - predicted[k]) / scales[k] for k in CYCLE_KEYS]
    uncs = [measured.unc(k) / scales[k] for k in CYCLE_KEYS]
    if not all(math.isfinite(e) for e in errs):
        return math.nan, math.nan
    return max(errs), max(uncs)


def cycle_verdict(predicted: dict, measured: Attractor, tol: float,
                  model=None) -> tuple[str, float, float]:
    """(verdict, error, its uncertainty) of a predicted cycle (module doc)."""
    if measured.kind != "modulated":
        return measured.kind, math.nan, math.nan
    err, unc = cycle_error(predicted, measured, model)
    return decide(err, unc, tol), err, unc


def exact_error(predicted: dict, measured: Attractor, model=None) -> tuple[float, float]:
    """(error, uncertainty) of an exact state (dict with :data:`EXACT_KEYS` and the torus's
    ``truncation``) against a steady measurement: a_k relative to max(a_k, floor_k), the
    extrema of z (phi) relative to max(the largest |z| (|phi|) of the torus, floor_1
    (floor_2)); the uncertainty is the measurement's the same way, plus the torus's
    truncation estimate."""
    f1, f2 = _floors(model)
    zs = max(abs(predicted["z_min"]), abs(predicted["z_max"]), f1)
    ps = max(abs(predicted["phi_min"]), abs(predicted["phi_max"]), f2)
    scales = {"a1": max(predicted["a1"], f1), "a2": max(predicted["a2"], f2),
              "z_min": zs, "z_max": zs, "phi_min": ps, "phi_max": ps}
    errs = [abs(getattr(measured, k) - predicted[k]) / scales[k] for k in EXACT_KEYS]
    uncs = [measured.unc(k) / scales[k] for k in EXACT_KEYS]
    if not all(math.isfinite(e) for e in errs):
        return math.nan, math.nan
    trunc = predicted.get("truncation", 0.0)
    return max(errs), max(uncs) + (trunc if math.isfinite(trunc) else 0.0)


def exact_verdict(predicted: dict, measured: Attractor, tol: float = EXACT_TOL,
                  model=None) -> tuple[str, float, float]:
    """(verdict, error, its uncertainty) of an exact state: the verdicts of a steady
    prediction (module doc), at ``tol``."""
    if measured.kind != "steady":
        return measured.kind, math.nan, math.nan
    err, unc = exact_error(predicted, measured, model)
    return decide(err, unc, tol), err, unc


def exact_predictions(ex, all_roots: bool = False) -> list[dict]:
    """One prediction dict per exact state of ``ex`` (:class:`pendres.torus.ExactStates`), the
    unstable ones only with ``all_roots``: source (slow-flow state, -1: the forced response),
    :data:`EXACT_KEYS`, truncation, residual, stable, leading_exponent, valid (always: the
    full equations' own answer has no validity range) and the initial state: the torus's
    values at t = 0 (its angles are omega t), exact to its truncation."""
    out = []
    for torus, row in zip(ex.tori, ex.rows()):
        stable = bool(row.get("stable", False))
        if not (stable or all_roots):
            continue
        y = torus.state([0.0])[:, 0]
        out.append({"source": int(row["source"]), **{k: float(row[k]) for k in EXACT_KEYS},
                    "truncation": float(row["truncation"]), "residual": float(row["residual"]),
                    "stable": stable, "leading_exponent": float(row.get("leading", math.nan)),
                    "valid": True, "initial": _initial(y)})
    return out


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


def cycle_predictions(params: Params, orbits, envelopes, model=None) -> list[dict]:
    """One prediction dict per stable slow-flow orbit: period, a1/a2 ranges, stable, valid
    (the largest amplitudes inside the validity range) and the full initial state
    (the first-order reconstruction of the orbit's first node at t = 0).

    ``orbits`` :class:`pendres.cycles.collocation.Orbit` s, ``envelopes`` their
    (a_min (2,), a_max (2,))."""
    model = models.get(model)
    valid = model.valid_max
    out = []
    for o, (lo, hi) in zip(orbits, envelopes):
        if not (o.converged and o.stable):
            continue
        y = np.array(model.reconstruct(params, np.asarray(o.Y[0], float), 0.0), float)
        out.append({"period": float(o.period), "a1_min": float(lo[0]), "a1_max": float(hi[0]),
                    "a2_min": float(lo[1]), "a2_max": float(hi[1]), "stable": True,
                    "valid": bool(hi[0] <= valid["a1"] and hi[1] <= valid["a2"]),
                    "initial": _initial(y)})
    return out


def _y(initial: dict) -> tuple:
    return tuple(float(initial[k]) for k in SERIES)


def verify(params: Params, coefficients: str = "derived", starts: int = 8, tol: float = DEFAULT_TOL,
           all_roots: bool = False, seed: int = 0, settle: Settle = Settle(),
           solver: SolverOptions = SolverOptions(), executor=None, progress=None,
           model=None, cycles=None, exact=None, exact_tol: float = EXACT_TOL) -> Verification:
    """Judge the steady states (and ``cycles``, and ``exact`` states) of the slow flow at
    ``params`` by the full equations.

    ``model`` a slow-flow model or its name (default ``primary``); ``cycles`` a
    :class:`pendres.cycles.PointCycles` of these parameters (None: none judged);
    ``exact`` True (solve them here) or a :class:`pendres.torus.ExactStates` of these
    parameters: every stable exact state (with ``all_roots`` the unstable ones too) is
    started on its torus and judged at ``exact_tol`` (None, False: none judged);
    ``executor`` a :class:`pendres.executor.Executor` (default: serial);
    ``progress(done, total)`` is passed on to it.
    """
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
    cyc = ([] if cycles is None else
           cycle_predictions(params, cycles.orbits, zip(cycles.a_min, cycles.a_max), model))
    if not (math.isfinite(exact_tol) and exact_tol > 0):
        raise ValueError(f"exact_tol: got {exact_tol!r}, expected a number > 0")
    ex = None
    if exact is True:
        from .torus import exact_states
        ex = exact_states(params, getattr(model, "ident", model.name), states, coefficients)
    elif exact:
        ex = exact
    exa = None if ex is None else exact_predictions(ex, all_roots)
    y_starts = [np.zeros(4), *random_starts(params, starts, seed, model)]
    ys = (y_states + [np.array(_y(c["initial"])) for c in cyc]
          + [np.array(_y(e["initial"])) for e in exa or []] + y_starts)
    tasks = [Task(params, tuple(float(v) for v in y), settle, solver) for y in ys]
    executor = executor or Executor(jobs=1)
    measured = iter(executor.run(tasks, run_task, progress))
    m_states = [next(measured) for _ in chosen]
    m_cycles = [next(measured) for _ in cyc]
    for e in exa or []:
        e["measured"] = next(measured)
        e["verdict"], e["error"], e["error_unc"] = exact_verdict(e, e["measured"], exact_tol, model)
    m_starts = list(measured)

    out_states = []
    for k, y, m in zip(chosen, y_states, m_states):
        pred = (float(states.a1[k]), float(states.a2[k]))
        v, err, unc = verdict(pred, m, tol, model)
        out_states.append({
            "root": int(k), "a1": pred[0], "a2": pred[1],
            "theta1": float(states.theta1[k]), "theta2": float(states.theta2[k]),
            "stable": bool(states.stable[k]), "marginal": bool(states.marginal[k]),
            "valid": bool(states.valid[k]), "initial": _initial(y),
            "verdict": v, "error": err, "error_unc": unc, "measured": m})
    for s in out_states:
        s["nearest"] = _nearest(out_states, s["measured"], model)
    for c, m in zip(cyc, m_cycles):
        c["verdict"], c["error"], c["error_unc"] = cycle_verdict(c, m, tol, model)
        c["measured"] = m
    out_starts = []
    for y, m in zip(y_starts, m_starts):
        match = match_cycle = None
        if m.kind == "steady":
            for i, s in enumerate(out_states):
                if s["stable"] and verdict((s["a1"], s["a2"]), m, tol, model)[0] == "confirmed":
                    match = i
                    break
        elif m.kind == "modulated":
            for i, c in enumerate(cyc):
                if cycle_verdict(c, m, tol, model)[0] == "confirmed":
                    match_cycle = i
                    break
        out_starts.append({"initial": _initial(y), "matches": match, "matches_cycle": match_cycle,
                           "measured": m})
    return Verification(params=params, coefficients=coefficients, tol=float(tol), seed=int(seed),
                        settle=settle, states=out_states, starts=out_starts, cycles=cyc,
                        exact=exa, exact_tol=float(exact_tol),
                        exact_failed=tuple(ex.failures) if ex is not None else ())


def verify_scene(scene, with_cycles: bool = True, **kwargs) -> Verification:
    """:func:`verify` on a :class:`~pendres.params.Scene` (its params, coefficients, solver);
    with ``with_cycles`` the stable cycles of :func:`pendres.cycles.at_point` are judged too."""
    kwargs.setdefault("solver", scene.solver)
    kwargs.setdefault("model", getattr(scene, "model_ref", None))
    if with_cycles and "cycles" not in kwargs:
        # imported on first use: scipy stays off the start-up path
        from .cycles.point import at_point
        kwargs["cycles"] = at_point(scene)
    return verify(scene.params, scene.coefficients, **kwargs)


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
    value of dicts (branch, a1, a2, theta1, theta2, stable, valid, initial, verdict,
    error, error_unc, measured: an :class:`Attractor`), one per stable steady state
    there, in the solver's order (by a2 ascending); ``cycle_runs`` one list per value
    of cycle predictions (branch: the cycle branch's index, period, a1_min, a1_max,
    a2_min, a2_max, stable, valid, initial, verdict, error, error_unc, measured), one
    per stable cycle there (empty without cycle branches); ``tol``.
    """

    parameter: str
    values: np.ndarray
    runs: tuple
    tol: float
    coefficients: str = "derived"
    cycle_runs: tuple = ()
    exact_runs: tuple = ()              # per value, the exact states there (--exact)
    exact_tol: float = EXACT_TOL

    @property
    def exact_width(self) -> int:
        """The most exact states at one value (the ``exact`` dimension of the files)."""
        return max((len(r) for r in self.exact_runs), default=0)

    @property
    def width(self) -> int:
        """The most runs at one value (the ``start`` dimension of the files)."""
        return max((len(r) for r in self.runs), default=0)

    @property
    def cycle_width(self) -> int:
        """The most cycle runs at one value (the ``cycle`` dimension of the files)."""
        return max((len(r) for r in self.cycle_runs), default=0)

    def _all(self):
        return [r for runs in tuple(self.runs) + tuple(self.cycle_runs) + tuple(self.exact_runs)
                for r in runs]

    @property
    def counts(self) -> dict:
        return count(r["verdict"] for r in self._all())

    @property
    def counting(self) -> dict:
        return count(r["verdict"] for r in self._all() if r["stable"] and r["valid"])

    @property
    def ok(self) -> bool:
        return passed(self._all())

    def record(self) -> dict:
        """JSON-ready: ``{"parameter", "tol", "ok", "counts", "counting", "points":
        [{"value", "runs": [...], "cycles": [...]}]}``."""
        def rows(items):
            return [{**{k: _clean(x) for k, x in r.items() if k != "measured"},
                     "measured": r["measured"].as_dict()} for r in items]
        cyc = self.cycle_runs or tuple([] for _ in self.runs)
        points = [{"value": float(v), "runs": rows(runs), "cycles": rows(c)}
                  for v, runs, c in zip(self.values, self.runs, cyc)]
        out = {"parameter": self.parameter, "tol": self.tol, "ok": self.ok,
               "counts": self.counts, "counting": self.counting, "points": points}
        if self.exact_runs:
            for p, ex in zip(points, self.exact_runs):
                p["exact"] = rows(ex)
            out["exact_tol"] = self.exact_tol
        return out


def _sweep_cycles(s, scene, model, grid, idx) -> list[list[dict]]:
    """Stable cycle predictions at the grid values ``idx`` of a sweep with cycle branches.

    The sweep's branches keep no orbits; they are continued again with their orbits
    (:func:`pendres.cycles.along_sweep`, the same Hopf points and options) and the
    orbits at each value solved for (:func:`pendres.cycles.branch.cycles_at`)."""
    if not getattr(s, "cycles", None):
        return [[] for _ in idx]
    # imported on first use: scipy stays off the start-up path
    from .cycles import branch as _branch
    _, branches = _cycles.along_sweep(s, scene.params.replace(**s.fixed), scene.coefficients,
                                      model, keep_orbits=True)
    field = of_scene(scene.params.replace(**s.fixed), scene.coefficients, s.parameter, model)
    out = []
    for i in idx:
        value = float(grid[i])
        params = scene.params.replace(**{**s.fixed, s.parameter: value})
        here = []
        for b, br in enumerate(branches):
            orbits = [o for o in _branch.cycles_at(field, br, value) if o.stable]
            env = [_branch.envelope(field, o) for o in orbits]
            for c in cycle_predictions(params, orbits, env, model):
                here.append({"branch": b, **c})
        out.append(here)
    return out


def verify_sweep(sweep_result, scene, values, executor=None, tol: float = DEFAULT_TOL,
                 settle: Settle = Settle(), progress=None) -> SweepVerification:
    """Start every stable steady state of ``sweep_result`` at ``values`` in the full equations,
    and every stable cycle where the sweep computed cycle branches.

    ``sweep_result`` a :class:`pendres.sweeps.Sweep` of ``scene``; ``values`` swept
    values (each is taken at the nearest grid value of the sweep); ``executor`` as in
    :func:`verify`. Verdicts as in :func:`verify` (the same tasks and tests).
    """
    model = models.get(getattr(scene, "model_ref", None))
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
                         "theta1": float(th1[i, k]), "theta2": float(th2[i, k]), "stable": True,
                         "valid": bool(valid[i, k]), "initial": _initial(y)})
            tasks.append(Task(params, tuple(float(v) for v in y), settle, solver))
        plan.append(here)
    cyc = _sweep_cycles(s, scene, model, grid, idx)
    for i, here in zip(idx, cyc):
        params = scene.params.replace(**{**s.fixed, s.parameter: float(grid[i])})
        tasks += [Task(params, _y(c["initial"]), settle, solver) for c in here]
    executor = executor or Executor(jobs=1)
    measured = iter(executor.run(tasks, run_task, progress))
    for here in plan:
        for r in here:
            m = next(measured)
            r["verdict"], r["error"], r["error_unc"] = verdict((r["a1"], r["a2"]), m, tol, model)
            r["measured"] = m
    for here in cyc:
        for c in here:
            m = next(measured)
            c["verdict"], c["error"], c["error_unc"] = cycle_verdict(c, m, tol, model)
            c["measured"] = m
    return SweepVerification(parameter=s.parameter, values=grid[idx], runs=tuple(plan),
                             tol=float(tol), coefficients=scene.coefficients,
                             cycle_runs=tuple(cyc) if any(cyc) else ())


def exact_at(exact, value: float, all_roots: bool = False) -> list[dict]:
    """The exact states of the branches ``exact`` (:class:`pendres.torus.ExactBranches`) at
    ``value``: on each branch, at every crossing of the value, the point of the two around it
    nearer to it (an exact state at its own parameter value, ``value`` in the dict); the
    stable ones (every one with ``all_roots``), as :func:`exact_predictions` makes them."""
    fr = exact.frame
    out = []
    for b_index, b in enumerate(exact.branches):
        vals = np.asarray(b.values, float)
        if vals.size == 0:
            continue
        d = vals - float(value)
        picks = sorted({i if abs(d[i]) <= abs(d[i + 1]) else i + 1
                        for i in np.flatnonzero(d[:-1] * d[1:] <= 0)})
        tab = b.table(fr)
        for i in picks:
            stable = bool(b.stable[i]) if b.stable is not None else False
            if not (stable or all_roots):
                continue
            torus = b.tori[i]
            y = torus.state([0.0])[:, 0]
            out.append({"branch": b_index, "value": float(vals[i]),
                        **{k: float(tab[k][i]) for k in EXACT_KEYS},
                        "truncation": float(tab["truncation"][i]), "residual": float(tab["residual"][i]),
                        "stable": stable, "valid": True, "initial": _initial(y),
                        "_params": torus.params})
    return out


def verify_exact_sweep(verification: SweepVerification, exact, scene, executor=None,
                       settle: Settle = Settle(), progress=None) -> SweepVerification:
    """``verification`` with the stable exact states at each of its values judged
    (:func:`exact_at`; each run at the state's own parameter value, started on its torus)."""
    from dataclasses import replace
    model = models.get(getattr(scene, "model", None))
    plan = [exact_at(exact, v) for v in verification.values]
    tasks = [Task(e["_params"], _y(e["initial"]), settle, scene.solver) for here in plan for e in here]
    executor = executor or Executor(jobs=1)
    measured = iter(executor.run(tasks, run_task, progress))
    for here in plan:
        for e in here:
            del e["_params"]
            e["measured"] = next(measured)
            e["verdict"], e["error"], e["error_unc"] = exact_verdict(e, e["measured"],
                                                                     verification.exact_tol, model)
    return replace(verification, exact_runs=tuple(plan))


@dataclass(frozen=True)
class SweepChecks:
    """A sweep with what the full equations say about it: ``verification`` (a
    :class:`SweepVerification` or None) and ``ode`` (a
    :class:`pendres.ode_sweep.OdeSweep` or None)."""

    sweep: object
    verification: SweepVerification | None = None
    ode: object = None

    @property
    def ok(self) -> bool:
        """The verification's verdict (True without one: the adiabatic sweep judges nothing)."""
        return self.verification is None or self.verification.ok

    def record(self, base: dict) -> dict:
        out = dict(base)
        if self.verification is not None:
            out["verify"] = self.verification.record()
        if self.ode is not None:
            out["ode_sweep"] = self.ode.record([f.value for f in self.sweep.folds])
        return out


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
    (NaN unless steady), ``full_class`` (indices into kinds.CLASSES), ``nfev``;
    ``verdict`` (indices into :data:`VERDICTS`, -1 where the slow flow did not settle
    steady: no prediction) of the slow flow's steady answer against the full
    equations' attractor at ``tol``, ``error_unc`` the uncertainty of ``difference``
    and ``valid`` whether the slow answer lies inside the validity range (the points
    that count for ``ok``).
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
    verdict: np.ndarray = None
    error_unc: np.ndarray = None
    valid: np.ndarray = None
    tol: float = DEFAULT_TOL

    def _judged(self):
        v = np.asarray(self.verdict)
        return [{"verdict": VERDICTS[k], "stable": True, "valid": bool(ok)}
                for k, ok in zip(v.ravel(), np.asarray(self.valid).ravel()) if k >= 0]

    @property
    def counts(self) -> dict:
        return count(p["verdict"] for p in self._judged())

    @property
    def counting(self) -> dict:
        return count(p["verdict"] for p in self._judged() if p["valid"])

    @property
    def ok(self) -> bool:
        return passed(self._judged())

    def record(self) -> dict:
        def grid(a):
            return [[None if isinstance(v, float) and not math.isfinite(v) else v for v in row]
                    for row in np.asarray(a).tolist()]
        return {"x": {"parameter": self.x, "values": self.x_values.tolist()},
                "y": {"parameter": self.y, "values": self.y_values.tolist()},
                "start": dict(zip(SERIES, self.start)),
                "difference": grid(self.difference), "slow_a1": grid(self.slow_a1),
                "slow_a2": grid(self.slow_a2), "slow_steady": self.slow_steady.tolist(),
                "full_a1": grid(self.full_a1), "full_a2": grid(self.full_a2),
                "full_class": [[CLASSES[k] for k in row] for row in self.full_class.tolist()],
                "difference_unc": grid(self.error_unc), "valid": self.valid.tolist(),
                "verdict": [[VERDICTS[k] if k >= 0 else None for k in row]
                            for row in self.verdict.tolist()],
                "tol": self.tol, "ok": self.ok, "counts": self.counts, "counting": self.counting}


def validity_map(scene, x_axis, y_axis, executor=None, start=None, settle: Settle = Settle(),
                 progress=None) -> ValidityMap:
    """Over the grid ``x_axis`` x ``y_axis`` (:class:`~pendres.params.Axis`), the relative
    difference between the slow flow's answer and the full equations' attractor from
    the same start ``start`` (4,) (default: the scene's ``initial``).

    Each grid point is one task (:func:`run_validity_task`) for ``executor``.
    """
    check_distinct(x_axis.parameter, y_axis.parameter)
    model = models.get(getattr(scene, "model_ref", None))
    init = scene.initial
    y0 = tuple(float(v) for v in (start if start is not None else
                                  (init.z, init.zdot, init.phi, init.phidot)))
    xs, ys = np.asarray(x_axis.values(), float), np.asarray(y_axis.values(), float)
    tasks = [ValidityTask(scene.params.replace(**{x_axis.parameter: float(xv), y_axis.parameter: float(yv)}),
                          y0, scene.coefficients, model.ident, settle, scene.solver)
             for yv in ys for xv in xs]
    for t in tasks:
        model.check(t.params)
    executor = executor or Executor(jobs=1)
    out = executor.run(tasks, run_validity_task, progress)
    shape = (ys.size, xs.size)
    diff, fa1, fa2, dunc = (np.full(shape, np.nan) for _ in range(4))
    verdicts = np.full(shape, -1, np.int8)
    inside = np.zeros(shape, bool)
    bounds = model.valid_max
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
            v, diff[j, i], dunc[j, i] = verdict((a1, a2), m, DEFAULT_TOL, model)
            verdicts[j, i] = VERDICTS.index(v)
            inside[j, i] = a1 <= bounds["a1"] and a2 <= bounds["a2"]
    return ValidityMap(x_axis.parameter, xs, y_axis.parameter, ys, y0, diff, sa1, sa2, ssteady,
                       fa1, fa2, cls, nfev, verdicts, dunc, inside, DEFAULT_TOL)
