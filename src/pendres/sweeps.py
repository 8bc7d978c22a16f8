"""One- and two-parameter sweeps of the steady states of a slow-flow model.

A sweep solves for every steady state at all values of one parameter in a few
vectorised calls of the model's solver (:mod:`pendres.models`; today (44)-(47)), then
connects the roots at neighbouring values into **branches** and the branches into
**curves** that turn at folds (:mod:`pendres.branches`), and locates every **fold**
and **stability change** (:mod:`pendres.folds`).

Where the model's solver is not certified complete (``Model.complete`` False: the second
orders, whose states are the first-order ones continued into the second-order terms) a
value can lack a state its neighbours have: past a *first-order* fold the first-order pair
is gone, and with it the second-order pair it would continue to, although the second
order's own fold lies further on. So the sweep also **continues the states along its
parameter** (:func:`continue_along`): each value is solved again with its neighbours'
states as seeds (Newton's method on the model's equations) until no value gains a state,
and every later solve -- the refinement's midpoints, the bisections that bracket folds,
branch points and stability changes -- is seeded with the states at its interval's ends
(:func:`solve_at`). The folds found are then the model's own; completeness is still not
certified (the states' ``note`` says so, and the sweep's output repeats it).

A map counts the steady states and the stable ones over a two-parameter grid,
computed in blocks so that memory grows with the output only. Where the solver is not
certified complete the map continues the states over the grid as a sweep does along its
parameter (:func:`continue_on` with each point's neighbours along x and along y), so that a
state past a first-order fold is counted wherever a neighbouring point has it; its states
are then held for the whole grid (light, without eigenvalues), which bounds such a map at
:data:`pendres.limits.MAX_CONTINUED_MAP_POINTS` points.

Entry points on plain data: :func:`sweep`, :func:`family_sweep`, :func:`count_map`;
on a scene: :func:`sweep_scene`, :func:`map_scene`. Each validates its input once,
before any work. The results (:class:`Sweep`, :class:`Family`, :class:`CountMap`) are
written by :func:`pendres.io_hdf5.write` and described by :mod:`pendres.records`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from . import cycles as _cycles, interrupt
from . import models as _models
from .branches import connect, expand_slots, label_branches
from .errors import SceneError
from .folds import (
    BranchPoint, Fold, StabilityChange, beside_folds, fold_end, gather, refine_branch_points,
    refine_folds, stability_changes)
from .limits import MAX_CONTINUED_MAP_POINTS
from .models.base import join_notes
from .params import DEPENDENT, SWEEPABLE, Params
from .refine import _concat, _scales, _take, refine_values

if TYPE_CHECKING:
    from .models.base import SteadyStates

#: Grid points per solver call (keeps memory bounded and lets a progress bar advance).
BLOCK = 4096


# --------------------------------------------------------------------------- parameters

def check_parameter(name: str, key: str = "sweep.parameter", model=None) -> str:
    """Refuse a parameter that cannot be swept or that the steady states do not depend on."""
    m = _models.get(model)
    if name not in SWEEPABLE and name not in m.parameters:
        raise SceneError(key, name, "one of " + ", ".join(m.parameters))
    if name not in m.parameters:
        raise SceneError(key, name, "a parameter the steady states depend on, one of "
                         + ", ".join(m.parameters), m.ignored.get(name, ""))
    return name


def check_distinct(x: str, y: str, key: str = "map.y.parameter",
                   other: str = "map.x.parameter") -> None:
    """The two axes of a map (or a sweep and its family) are two independent parameters:
    not the same one, nor a pair of :data:`pendres.params.DEPENDENT` (sigma1 and px, sigma2
    and p2), of which one would silently override the other."""
    if x == y:
        raise SceneError(key, y, f"a parameter other than {other} ({x})")
    if frozenset({x, y}) in DEPENDENT:
        relation = "px = 1 + sigma1" if "px" in (x, y) else "p2 = w + sigma2"
        raise SceneError(key, y, f"a parameter independent of {other} ({x}; {relation}, eq. 35)")


def check_value(params: Params, parameter: str, value: float, key: str) -> None:
    """Refuse a value the parameter cannot take (the records' own validation)."""
    try:
        params.replace(**{parameter: float(value)})
    except SceneError as exc:
        raise SceneError(key, value, exc.expected) from None


def check_range(params: Params, parameter: str, values, key: str = "sweep") -> None:
    """Refuse end values the parameter cannot take (e.g. c2 >= 0), naming ``KEY.from``/``KEY.to``."""
    values = np.asarray(values, float)
    for value in (float(values.min()), float(values.max())):
        check_value(params, parameter, value, f"{key}.from" if value == values[0] else f"{key}.to")


def flow_along(params: Params, coefficients: str, overrides: dict, model=None):
    """The model's flow with some parameters replaced by arrays (broadcast together).

    The parameter names are checked by the entry points, once, before any work.
    """
    arrays = {k: np.asarray(v, dtype=float) for k, v in overrides.items()}
    return _models.get(model).flow(params, coefficients, **arrays)


# --------------------------------------------------------------------------- solving

def _state_fields(states) -> list[str]:
    """The array fields of ``states`` (the optional second-order ones only where present)."""
    return [f.name for f in fields(states)
            if not (getattr(states, f.name) is None or isinstance(getattr(states, f.name), str))]


def _pad(a: np.ndarray, k: int, axis: int) -> np.ndarray:
    extra = k - a.shape[axis]
    if extra <= 0:
        return a
    pad = [(0, 0)] * a.ndim
    pad[axis] = (0, extra)
    fill = False if a.dtype == bool else (np.nan if a.dtype.kind in "fc" else 0)
    return np.pad(a, pad, constant_values=fill)


def concatenate_states(parts: Sequence, axis: int = 0):
    """Join solver results along a grid axis, padding the root axis to the widest."""
    first = parts[0]
    ndim = np.ndim(first.count)
    k = max(np.shape(p.a1)[ndim] for p in parts)
    out = {}
    for name in _state_fields(first):
        arrays = []
        for p in parts:
            a = np.asarray(getattr(p, name))
            if a.ndim > ndim:
                a = _pad(a, k, ndim)
            arrays.append(a)
        out[name] = np.concatenate(arrays, axis=axis)
    # what each solve could not guarantee
    return type(first)(**out, note=join_notes(p.note for p in parts))


def solve_along(params: Params, coefficients: str, parameter: str, values, *,
                solver: Callable | None = None, progress: Callable | None = None,
                block: int = BLOCK, model=None, seeds=None):
    """All steady states at every value of one parameter: SteadyStates of shape (N, K).

    ``seeds`` (N, J, n), Cartesian: candidate states at each value, passed to the solver of
    a model that is not certified complete (``Model.complete`` False; ignored otherwise)."""
    m = _models.get(model)
    solver = solver or m.solve
    values = np.asarray(values, dtype=float)
    parts = []
    for start in range(0, values.size, block):
        interrupt.check()
        chunk = values[start:start + block]
        flow = flow_along(params, coefficients, {parameter: chunk}, m)
        if m.complete or seeds is None:
            parts.append(solver(flow))
        else:
            parts.append(solver(flow, seeds=np.asarray(seeds)[start:start + block]))
        if progress:
            progress(chunk.size)
    return concatenate_states(parts)


def solve_at(params: Params, coefficients: str, parameter: str, solver=None, model=None):
    """``f(values, seeds=None)``: the steady states at a 1-D array of values of ``parameter``
    (:func:`solve_along`), ``seeds`` (M, J, n) the states at nearby values that a solver not
    certified complete continues (module doc). A ``solver`` given for such a model takes
    ``seeds`` as the model's ``solve`` does."""
    def f(values, seeds=None):
        interrupt.check()
        return solve_along(params, coefficients, parameter, values, solver=solver, model=model,
                           seeds=seeds)
    return f


#: What a sweep adds to the states' note where the solver is not certified complete.
CONTINUED = ("along the sweep each value's states also continued from its neighbours' "
             "(Newton's method), and the folds located on the states so continued; "
             "completeness is not certified")

#: What a map adds to the states' note where the solver is not certified complete.
CONTINUED_MAP = ("each point's states also continued from its neighbours along x and y "
                 "(Newton's method); completeness is not certified")

#: Two states at neighbouring values are the same state continued when their amplitudes
#: differ by at most this, relative to the sweep's largest a1 and a2 (:func:`continue_along`).
CONTINUE_TOL = 0.01


def _lacking(states, scales, neighbours, rows=None) -> np.ndarray:
    """Which of ``rows`` (default: all) lack a state one of their grid neighbours has: fewer
    states than a neighbour, or a neighbour's state with none within CONTINUE_TOL here.
    ``neighbours`` (N, D): the indices of each row's neighbours (a row itself where it has
    fewer than D)."""
    a1, a2 = np.asarray(states.a1, float), np.asarray(states.a2, float)
    count = np.asarray(states.count)
    N = count.size
    rows = np.arange(N) if rows is None else np.asarray(rows, int)
    out = np.zeros(rows.size, bool)
    for d in range(neighbours.shape[1]):
        nb = neighbours[rows, d]
        with np.errstate(invalid="ignore"):
            dist = np.hypot((a1[nb][:, :, None] - a1[rows][:, None, :]) / scales[0],
                            (a2[nb][:, :, None] - a2[rows][:, None, :]) / scales[1])
        dist = np.where(np.isfinite(dist), dist, np.inf).min(axis=-1, initial=np.inf)
        has = np.isfinite(a1[nb])
        out |= (count[nb] > count[rows]) | np.any(has & (dist > CONTINUE_TOL), axis=-1)
    return out


def continue_on(neighbours, states, solve) -> "SteadyStates":
    """The states ``states`` (N, K) of N points continued over a grid whose point i has the
    neighbours ``neighbours[i]`` (N, D): every point that lacks a state of a neighbour
    (:func:`_lacking`) is solved again with its own and its neighbours' states as seeds
    (``solve(points, seeds)``, seeds (M, (D + 1) K, n)), and so on from the neighbours of
    the points that gained a state, until none does. Each pass carries a state one grid step
    further (a state is never lost: a point's own states are among its seeds), so at most N
    passes."""
    neighbours = np.asarray(neighbours, int)
    N = neighbours.shape[0]
    if N < 2:
        return states
    scales = _scales(np.asarray(states.a1, float), np.asarray(states.a2, float))
    todo = np.flatnonzero(_lacking(states, scales, neighbours))
    for _ in range(N):
        if todo.size == 0:
            break
        y = states.cartesian
        seeds = np.concatenate([y[todo]] + [y[neighbours[todo, d]] for d in range(neighbours.shape[1])],
                               axis=1)
        new = solve(todo, seeds)
        gained = np.flatnonzero(np.asarray(new.count) > np.asarray(states.count)[todo])
        if gained.size == 0:
            break
        index = np.arange(N)
        index[todo[gained]] = N + np.arange(gained.size)
        states = _take(_concat([states, new.take(gained)]), index)
        nxt = np.unique(neighbours[todo[gained]])
        todo = nxt[_lacking(states, scales, neighbours, nxt)]
    return states


def line_neighbours(n: int, lines: int = 1) -> np.ndarray:
    """(lines n, 2): the neighbours i - 1, i + 1 of the points of ``lines`` lines of n points
    each, flattened line by line (clipped at each line's ends)."""
    line, i = np.divmod(np.arange(lines * n), n)
    return np.stack([line * n + np.maximum(i - 1, 0), line * n + np.minimum(i + 1, n - 1)], axis=1)


def grid_neighbours(ny: int, nx: int) -> np.ndarray:
    """(ny nx, 4): the neighbours along x and along y of the points of a (ny, nx) grid
    flattened row by row (clipped at its edges)."""
    iy, ix = np.divmod(np.arange(ny * nx), nx)
    return np.stack([iy * nx + np.maximum(ix - 1, 0), iy * nx + np.minimum(ix + 1, nx - 1),
                     np.maximum(iy - 1, 0) * nx + ix, np.minimum(iy + 1, ny - 1) * nx + ix], axis=1)


def continue_along(values, states, solve) -> "SteadyStates":
    """The states ``states`` (N, K) at ``values`` continued along the parameter
    (:func:`continue_on` on the line of values): ``solve(values, seeds)``, :func:`solve_at`."""
    values = np.asarray(values, float)
    if values.size < 2:
        return states
    return continue_on(line_neighbours(values.size), states,
                       lambda points, seeds: solve(values[points], seeds))


# --------------------------------------------------------------------------- results

@dataclass(frozen=True)
class Sweep:
    """Steady states along one parameter, connected into branches and curves."""

    parameter: str
    values: np.ndarray          # (N,)
    states: "SteadyStates"      # of shape (N, K)
    branch: np.ndarray          # (N, K2) branch id of each connection slot, -1 where none
    slot: np.ndarray            # (N, K2) solver slot of each connection slot (expand_slots)
    folds: tuple[Fold, ...]
    changes: tuple[StabilityChange, ...]
    ends: tuple[tuple[int, int], ...]     # (value index, branch) where a lone root ends
    fixed: dict                 # scalar parameters held fixed (e.g. a family value)
    model: str = _models.DEFAULT  # name of the slow-flow model that gave the states
    requested: np.ndarray | None = None  # (N,) bool: value asked for (False: inserted by refinement)
    hopf: tuple | None = None   # folds.HopfPoint, refined, with l1 (None: cycles not asked for)
    cycles: tuple | None = None  # cycles.branch.CycleBranch born at those Hopf points
    branch_points: tuple[BranchPoint, ...] = ()   # where a branch is born at a state of another

    @property
    def n_branches(self) -> int:
        return int(self.branch.max()) + 1 if self.branch.size and self.branch.max() >= 0 else 0

    def branch_arrays(self) -> dict[str, np.ndarray]:
        """a1, a2, theta1, theta2 (N, B) NaN-padded, stable and marginal (N, B) bool."""
        n, b = self.values.size, self.n_branches
        ii, kk = np.nonzero(self.branch >= 0)
        bb = self.branch[ii, kk]
        ss = self.slot[ii, kk]
        out = {}
        for name in ("a1", "a2", "theta1", "theta2"):
            a = np.full((n, b), np.nan)
            a[ii, bb] = np.asarray(getattr(self.states, name))[ii, ss]
            out[name] = a
        for name in ("stable", "marginal"):
            a = np.zeros((n, b), dtype=bool)
            a[ii, bb] = np.asarray(getattr(self.states, name))[ii, ss]
            out[name] = a
        return out

    def branches_of_root(self, i: int, k: int) -> list[int]:
        """Branches through solver root k at value i (two at a merged double root)."""
        return [int(b) for b in self.branch[i][(self.slot[i] == k) & (self.branch[i] >= 0)]]

    def curves(self) -> list[list[tuple[int, bool]]]:
        """Branches chained through folds: each curve is a list of (branch, reversed)."""
        return _curves(self)

    def curve_of_branch(self) -> np.ndarray:
        cid = np.full(self.n_branches, -1, dtype=np.int64)
        for c, curve in enumerate(self.curves()):
            for b, _ in curve:
                cid[b] = c
        return cid

    def polylines(self):
        """Each curve as arrays (value, a1, a2, stable) that pass through its folds.

        A closed curve (an isola: two branches joined by folds at both ends) ends
        at its first point again.
        """
        arrays = self.branch_arrays()
        by_end = _fold_ends(self)
        born = _branch_point_ends(self)
        lines = []
        for curve in self.curves():
            v, a1, a2, st = [], [], [], []
            b0, rev0 = curve[0]
            bp = born.get((b0, "stop" if rev0 else "start"))
            if bp is not None:      # a branch born at a branch point starts there
                col = np.flatnonzero(np.isfinite(arrays["a1"][:, b0]))
                first = col[-1] if rev0 else col[0]
                v.append([bp.value]); a1.append([bp.a1]); a2.append([bp.a2])
                st.append([bool(arrays["stable"][first, b0])])
            for pos, (b, rev) in enumerate(curve):
                idx = np.flatnonzero(np.isfinite(arrays["a1"][:, b]))
                if rev:
                    idx = idx[::-1]
                v.append(self.values[idx]); a1.append(arrays["a1"][idx, b])
                a2.append(arrays["a2"][idx, b]); st.append(arrays["stable"][idx, b])
                end = ("start" if rev else "stop")
                fold = by_end.get((b, end))
                closing = (fold is not None and pos + 1 == len(curve) and len(curve) > 1
                           and curve[0][0] in fold.branches)
                if fold is not None and (pos + 1 < len(curve) or closing):
                    v.append([fold.value]); a1.append([fold.a1]); a2.append([fold.a2])
                    st.append([st[-1][-1] if len(st[-1]) else False])
                if closing:   # a closed curve (isola): back to its first point
                    v.append(v[0][:1]); a1.append(a1[0][:1]); a2.append(a2[0][:1]); st.append(st[0][:1])
            b1, rev1 = curve[-1]
            bp = born.get((b1, "start" if rev1 else "stop"))
            if bp is not None and len(v[-1]):      # ... or ends there
                v.append([bp.value]); a1.append([bp.a1]); a2.append([bp.a2]); st.append(st[-1][-1:])
            lines.append(tuple(np.concatenate(x) for x in (v, a1, a2, st)))
        return lines


def _branch_point_ends(sweep: Sweep) -> dict:
    """(child branch, 'start'|'stop') -> the BranchPoint at that end of it."""
    increasing = sweep.values[-1] > sweep.values[0]
    return {(b.child, "start" if (b.side > 0) == increasing else "stop"): b
            for b in sweep.branch_points}


def _fold_ends(sweep: Sweep) -> dict:
    """(branch, 'start'|'stop') -> Fold attached to that end."""
    ends = {}
    increasing = sweep.values[-1] > sweep.values[0]
    for fold in sweep.folds:
        end = fold_end(fold, increasing)
        for b in fold.branches:
            ends[(b, end)] = fold
    return ends


def _curves(sweep: Sweep):
    ends = _fold_ends(sweep)
    partner = {}
    increasing = sweep.values[-1] > sweep.values[0]
    for fold in sweep.folds:
        end = fold_end(fold, increasing)
        b0, b1 = fold.branches
        partner[(b0, end)] = b1
        partner[(b1, end)] = b0
    seen = set()
    curves = []

    def walk(b, rev):
        curve = []
        while b not in seen:
            seen.add(b)
            curve.append((b, rev))
            out_end = "start" if rev else "stop"
            nxt = partner.get((b, out_end))
            if nxt is None:
                break
            b = nxt
            rev = out_end == "stop"   # entering through its stop end means walking it backwards
        return curve

    for b in range(sweep.n_branches):  # curves with a free end first
        if b in seen:
            continue
        if (b, "start") not in ends:
            curves.append(walk(b, False))
        elif (b, "stop") not in ends:
            curves.append(walk(b, True))
    for b in range(sweep.n_branches):  # closed curves (isolas)
        if b not in seen:
            curves.append(walk(b, False))
    return curves



# --------------------------------------------------------------------------- entry points

def sweep(params: Params, coefficients: str, parameter: str, values, *,
          solver: Callable | None = None, progress: Callable | None = None,
          fixed: dict | None = None, model=None, refine: bool = False,
          cycles: bool = False) -> Sweep:
    """Steady states, branches, folds and stability changes along ``parameter``.

    ``values`` must be strictly monotonic. ``solver`` defaults to the model's
    ``solve`` (any function with its contract will do). With ``refine`` (what
    :func:`sweep_scene`, and so ``pendres sweep``, does) midpoints are inserted where the
    grid does not resolve the steady states (:func:`pendres.refine.refine_values`), so that
    the folds and stability changes do not depend on the grid or the direction; the sweep's
    ``values`` are then the requested values plus the inserted ones (non-uniform;
    ``requested`` marks which). With ``cycles``, the Hopf points are refined (with l1) and
    the branches of periodic orbits born there are continued across the range
    (:func:`pendres.cycles.along_sweep`).
    """
    m = _models.get(model)
    check_parameter(parameter, model=m)
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size < 2:
        raise SceneError("sweep.num", values.size, "at least 2 values")
    d = np.diff(values)
    if not (np.all(d > 0) or np.all(d < 0)):
        raise SceneError("sweep", "values", "strictly monotonic values of the swept parameter")
    check_range(params, parameter, values, "sweep")   # e.g. c2 >= 0, p2 >= 0
    result = _sweep(params, coefficients, parameter, values, solver or m.solve, progress, fixed, m,
                    refine)
    if cycles:
        hopf, branches = _cycles.along_sweep(result, params, coefficients, m)
        result = dataclasses.replace(result, hopf=hopf, cycles=branches)
    return result


def refined_grid(params, coefficients, parameter, values, solver, progress, model):
    """(values, states, requested) on the grid ``values`` refined by
    :func:`pendres.refine.refine_values` (states continued along it where the model's solver
    is not certified complete, :func:`continue_along`)."""
    solve = solve_at(params, coefficients, parameter, solver, model)
    states = _continued(model, values, solve_along(params, coefficients, parameter, values,
                                                   solver=solver, progress=progress, model=model),
                        solve)
    grid, states = refine_values(values, states, solve)
    for _ in range(0 if model.complete else REFINE_PASSES):
        # a state continued along the refined grid can change the counts there: refine again
        count = np.asarray(states.count)
        states = _continued(model, grid, states, solve)
        if np.array_equal(np.asarray(states.count), count):
            break
        grid, states = refine_values(grid, states, solve)
    for _ in range(BESIDE_PASSES):
        extra = _beside_folds(params, coefficients, parameter, grid, states, solver, model)
        extra = extra[~np.isin(extra, grid)]
        if extra.size == 0:
            break
        grid, states = _insert(grid, states, extra, solve(extra))
        states = _continued(model, grid, states, solve)
    return grid, states, np.isin(grid, values)


def _continued(model, values, states, solve):
    """:func:`continue_along` where the model's solver is not certified complete."""
    return states if model.complete else continue_along(values, states, solve)


#: Rounds of continuation along the refined grid and refinement again, where the model's
#: solver is not certified complete (each round carries a state up to a fold the previous
#: grid did not resolve).
REFINE_PASSES = 2

#: Passes of :func:`pendres.folds.beside_folds` (each brackets the change nearest each fold).
BESIDE_PASSES = 3


def _beside_folds(params, coefficients, parameter, values, states, solver, model):
    """Values that put a stability change hidden between a fold and its grid neighbour
    into an interval of its own (:func:`pendres.folds.beside_folds`)."""
    def flow_at(v):
        return flow_along(params, coefficients, {parameter: v}, model)

    solve = solve_at(params, coefficients, parameter, solver, model)
    slot = expand_slots(states)
    view = gather(states, slot)
    present = slot >= 0
    connection = connect(view.a1, view.a2, present)
    label = label_branches(present, connection)
    folds = refine_folds(model, flow_at, values, states, view, slot, label, connection.pairs, solve)
    return beside_folds(model, flow_at, values, view, connection.pairs, folds, solve)


def _insert(values, states, extra, new):
    """The grid ``values`` with ``extra`` added (its states ``new``), in the grid's order."""
    v = np.concatenate([values, extra])
    st = _concat([states, new])
    order = np.argsort(v, kind="stable")
    if values[-1] < values[0]:
        order = order[::-1]
    return v[order], _take(st, order)


def _sweep(params, coefficients, parameter, values, solver, progress, fixed, model,
           refine=True) -> Sweep:
    """:func:`sweep` on checked input."""
    def flow_at(v):
        return flow_along(params, coefficients, {parameter: v}, model)

    solve = solve_at(params, coefficients, parameter, solver, model)
    if refine:
        values, states, requested = refined_grid(params, coefficients, parameter, values, solver,
                                                 progress, model)
    else:
        states = _continued(model, values, solve_along(params, coefficients, parameter, values,
                                                       solver=solver, progress=progress,
                                                       model=model), solve)
        requested = np.ones(values.size, bool)
    if not model.complete:
        states = dataclasses.replace(states, note=join_notes([states.note, CONTINUED]))
    slot = expand_slots(states)
    view = gather(states, slot)
    present = slot >= 0
    connection = connect(view.a1, view.a2, present)
    label = label_branches(present, connection)
    folds = refine_folds(model, flow_at, values, states, view, slot, label, connection.pairs, solve)
    bps = refine_branch_points(model, flow_at, values, states, slot, label, connection.births, solve)
    changes = stability_changes(values, view, slot, label, connection, folds, flow_at, solve, bps)
    # lone roots that end: the singles, and the births that are no branch point
    ends = [(i + side, int(label[i + side, k])) for i, side, k in connection.singles]
    at_bp = {(b.interval, b.child) for b in bps}
    ends += [(i + side, int(label[i + side, k])) for i, side, _, k in connection.births
             if (i, int(label[i + side, k])) not in at_bp]
    ends = tuple(sorted(ends))
    return Sweep(parameter=parameter, values=values, states=states, branch=label, slot=slot,
                 folds=folds, changes=changes, ends=ends, fixed=dict(fixed or {}),
                 model=model.ident, requested=requested, branch_points=bps)


@dataclass(frozen=True)
class Family:
    """One sweep per value of a second parameter (e.g. Fig. 6: several c2)."""

    parameter: str              # the family parameter
    values: np.ndarray          # (M,)
    sweeps: tuple[Sweep, ...]


def family_sweep(params: Params, coefficients: str, parameter: str, values,
                 family: str, family_values, *, solver=None, progress=None, model=None,
                 refine: bool = False, cycles: bool = False) -> Family:
    """A :func:`sweep` for each value of ``family`` (the other parameters held).

    Every member value is checked before any work (key ``sweep.family.PARAM``). With
    ``refine`` every member is swept on one grid: the requested values plus the points
    the refinement of any member inserts (so the members share the swept coordinate).
    """
    m = _models.get(model)
    check_parameter(family, "sweep.family", model=m)
    check_parameter(parameter, model=m)
    check_distinct(parameter, family, "sweep.family", "the swept one")
    for v in family_values:
        check_value(params, family, v, f"sweep.family.{family}")
    values = np.asarray(values, float)
    grid = values
    if refine:
        solver_ = solver or m.solve
        grids = [refined_grid(params.replace(**{family: float(v)}), coefficients, parameter,
                              values, solver_, progress, m)[0] for v in family_values]
        grid = np.unique(np.concatenate(grids))
        if values.size > 1 and values[-1] < values[0]:
            grid = grid[::-1]
    sweeps = []
    for v in family_values:
        member = params.replace(**{family: float(v)})
        s = sweep(member, coefficients, parameter, grid, solver=solver,
                  progress=None if refine else progress, fixed={family: float(v)}, model=m,
                  refine=False, cycles=cycles)
        sweeps.append(dataclasses.replace(s, requested=np.isin(grid, values)))
    return Family(parameter=family, values=np.asarray(family_values, float), sweeps=tuple(sweeps))


@dataclass(frozen=True)
class CountMap:
    """Number of steady states and of stable ones over a two-parameter grid."""

    x: str
    y: str
    x_values: np.ndarray        # (nx,)
    y_values: np.ndarray        # (ny,)
    count: np.ndarray           # (ny, nx) int
    stable: np.ndarray          # (ny, nx) int
    note: str = ""              # what the counts do not guarantee (order 2: completeness)


def count_map(params: Params, coefficients: str, x: str, x_values, y: str, y_values, *,
              solver: Callable | None = None, progress: Callable | None = None,
              block: int = BLOCK, model=None) -> CountMap:
    """Count steady states (and stable ones) on the grid ``y_values x x_values``.

    Computed a few rows at a time; ``progress(n)`` is called with the number of
    grid points done in each block.
    """
    m = _models.get(model)
    check_parameter(x, "map.x.parameter", model=m)
    check_parameter(y, "map.y.parameter", model=m)
    check_distinct(x, y)
    solver = solver or m.solve
    xv = np.asarray(x_values, float)
    yv = np.asarray(y_values, float)
    check_range(params, x, xv, "map.x")
    check_range(params, y, yv, "map.y")
    check_map_size(m, xv.size, yv.size)
    if not m.complete:
        return _continued_map(params, coefficients, x, xv, y, yv, solver, progress, block, m)
    count = np.zeros((yv.size, xv.size), dtype=np.int16)
    stable = np.zeros((yv.size, xv.size), dtype=np.int16)
    rows = max(1, block // max(xv.size, 1))
    for start in range(0, yv.size, rows):
        interrupt.check()
        ys = yv[start:start + rows]
        states = solver(flow_along(params, coefficients, {x: xv[None, :], y: ys[:, None]}, m))
        count[start:start + ys.size] = np.asarray(states.count)
        stable[start:start + ys.size] = np.sum(np.asarray(states.stable, bool), axis=-1)
        if progress:
            progress(ys.size * xv.size)
    return CountMap(x=x, y=y, x_values=xv, y_values=yv, count=count, stable=stable)


def check_map_size(model, nx: int, ny: int) -> None:
    """Refuse a map larger than :data:`pendres.limits.MAX_CONTINUED_MAP_POINTS` for a model
    whose solver is not certified complete (its states are held over the whole grid)."""
    m = _models.get(model)
    if not m.complete and nx * ny > MAX_CONTINUED_MAP_POINTS:
        raise SceneError("map.y.num", ny, f"map.x.num * map.y.num <= {MAX_CONTINUED_MAP_POINTS} "
                         f"for model {m.ident} (its states are continued over the whole grid; "
                         f"got {nx} * {ny} = {nx * ny} points)")


def light_states(states):
    """``states`` without their eigenvalues (an axis of length 0): what a continuation over a
    grid needs to hold for every point (amplitudes, phases, verdicts)."""
    return dataclasses.replace(states, eigenvalues=np.asarray(states.eigenvalues)[..., :0])


def reshape_states(states, shape):
    """``states`` of a flat list of points (P, K) as states of shape ``shape`` (prod = P)."""
    shape = tuple(shape)

    def part(v):
        if v is None or isinstance(v, str):
            return v
        v = np.asarray(v)
        return v.reshape(shape + v.shape[1:])
    return type(states)(**{f.name: part(getattr(states, f.name)) for f in fields(states)})


def solve_points(params: Params, coefficients: str, names, values, solver, model,
                 block: int = BLOCK, progress: Callable | None = None):
    """``f(points, seeds=None)``: the steady states (light, :func:`light_states`) at the
    points ``points`` of a list of parameter points, ``values`` (P, len(names)) the values of
    the parameters ``names`` there; ``seeds`` (M, J, n) as for :func:`solve_at` (a model
    whose solver is not certified complete)."""
    values = np.asarray(values, float)

    def f(points, seeds=None):
        points = np.asarray(points, int)
        parts = []
        for start in range(0, points.size, block):
            interrupt.check()
            idx = points[start:start + block]
            flow = flow_along(params, coefficients,
                              {n: values[idx, k] for k, n in enumerate(names)}, model)
            st = solver(flow) if seeds is None else solver(flow, seeds=np.asarray(seeds)[start:start + block])
            parts.append(light_states(st))
            if progress:
                progress(idx.size)
        return concatenate_states(parts)
    return f


def _continued_map(params, coefficients, x, xv, y, yv, solver, progress, block, model) -> CountMap:
    """:func:`count_map` for a model whose solver is not certified complete: every point
    solved, then the states continued over the grid (:func:`continue_on` with the neighbours
    along x and along y), so that a state past a fold of the first order is found where a
    neighbouring point has it."""
    ny, nx = yv.size, xv.size
    XY = np.stack([np.broadcast_to(xv[None, :], (ny, nx)).reshape(-1),
                   np.broadcast_to(yv[:, None], (ny, nx)).reshape(-1)], axis=1)
    first = solve_points(params, coefficients, (x, y), XY, solver, model, block, progress)
    again = solve_points(params, coefficients, (x, y), XY, solver, model, block)
    states = continue_on(grid_neighbours(ny, nx), first(np.arange(nx * ny)), again)
    count = np.asarray(states.count).reshape(ny, nx).astype(np.int16)
    stable = np.sum(np.asarray(states.stable, bool), axis=-1).reshape(ny, nx).astype(np.int16)
    return CountMap(x=x, y=y, x_values=xv, y_values=yv, count=count, stable=stable,
                    note=join_notes([getattr(states, "note", ""), CONTINUED_MAP]))


# --------------------------------------------------------------------------- scenes

def sweep_scene(scene, axis, family=None, *, solver=None, progress=None, refine: bool = True,
                cycles: bool = False):
    """The sweep of a scene along ``axis`` (a :class:`Family` when ``family = (name, values)``),
    on the axis' values refined where they do not resolve the steady states (``refine``);
    ``cycles``: with Hopf points refined and cycle branches (see :func:`sweep`)."""
    if family:
        name, values = family
        return family_sweep(scene.params, scene.coefficients, axis.parameter, axis.values(),
                            name, values, solver=solver, progress=progress, model=scene.model_ref,
                            refine=refine, cycles=cycles)
    return sweep(scene.params, scene.coefficients, axis.parameter, axis.values(),
                 solver=solver, progress=progress, model=scene.model_ref, refine=refine, cycles=cycles)


def map_scene(scene, x_axis, y_axis, *, solver=None, progress=None) -> CountMap:
    """The count map of a scene over ``x_axis`` x ``y_axis``."""
    return count_map(scene.params, scene.coefficients, x_axis.parameter, x_axis.values(),
                     y_axis.parameter, y_axis.values(), solver=solver, progress=progress,
                     model=scene.model_ref)
