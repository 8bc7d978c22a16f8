"""One- and two-parameter sweeps of the steady states of the slow flow (44)-(47).

A sweep solves for every steady state at all values of one parameter in a few
vectorised calls of :func:`pendres.steady.solve`, then

* connects the roots at neighbouring values into **branches** (fold-free pieces
  of the frequency-response curve) and the branches into **curves** that turn
  at folds;
* locates every **fold** (saddle-node) precisely: a bisection on the number of
  roots brackets it, Newton's method on the extended system
  ``f(u; p) = 0, det J(u; p) = 0`` (u = (u1, v1, u2, v2), p the swept
  parameter) polishes it;
* reports where the stability changes along a branch and of which kind:
  ``fold`` (a real eigenvalue through zero where two branches meet),
  ``hopf`` (a complex pair through the imaginary axis, no fold),
  ``branch-point`` (det J changes sign without a fold).

Why the connection is simple: the steady states are the real roots y = a2^2 of
one polynomial eliminated from (48)-(49) (a1^2 follows from y), and the solver
returns them sorted by a2. Real roots of a polynomial keep their order while the
parameter moves and appear or vanish only in adjacent pairs, at double roots
(folds). So between two grid values with the same number of roots slot k
continues slot k; where the number changes, an alignment (dynamic programming
over the sorted lists, deletions in adjacent pairs) finds which pair vanished.

A map counts the steady states and the stable ones over a two-parameter grid,
computed in blocks so that memory grows with the output only.

The computations are pure functions on arrays (no I/O, printing or plotting);
:func:`sweep_layout` / :func:`map_layout` describe an output file as plain arrays,
which :func:`write_hdf5` hands to :mod:`pendres.io_hdf5`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Callable, Sequence

import numpy as np

from .errors import SceneError
from .params import SWEEPABLE, Params
from .slowflow import SlowFlow, jacobian_cartesian, rhs_cartesian, to_cartesian, to_polar

#: Scene parameters the slow flow (44)-(47), and so every steady state, does not depend on.
IGNORED = {
    name: f"the steady states do not depend on {name}: {what} enters only the full "
          "equations (13)-(14), not the slow flow (44)-(47)"
    for name, what in (("p1", "the moment frequency p1"), ("f1", "the moment amplitude f1"),
                       ("py", "the vertical excitation frequency py"),
                       ("ry", "the vertical excitation amplitude ry"))
}

#: Sweepable parameters the steady states depend on.
STEADY_PARAMETERS = tuple(p for p in SWEEPABLE if p not in IGNORED)

#: Kinds of stability change, with the integer codes used in output files.
CHANGE_KINDS = ("fold", "hopf", "branch-point")

#: Grid points per solver call (keeps memory bounded and lets a progress bar advance).
BLOCK = 4096

#: Bisection steps that bracket a fold or a stability change before it is polished.
BISECTION_STEPS = 24

#: Penalty (in normalised amplitude units) of a root that appears or vanishes alone,
#: which no fold explains (e.g. one leaving the solver's domain); large, so that
#: pairs are always preferred.
_SINGLE_PENALTY = 1.0e3

#: Identity matching of an interval is re-examined when one root moves more than this
#: many times its move on the neighbouring intervals (smooth curves: <= ~1, the square
#: root behaviour next to a fold: <= 2.5).
_JUMP_RATIO = 8.0


# --------------------------------------------------------------------------- parameters

def check_parameter(name: str, key: str = "sweep.parameter") -> str:
    """Refuse a parameter that cannot be swept or that the steady states do not depend on."""
    if name not in SWEEPABLE:
        raise SceneError(key, name, "one of " + ", ".join(STEADY_PARAMETERS))
    if name in IGNORED:
        raise SceneError(key, name, "a parameter the steady states depend on, one of "
                         + ", ".join(STEADY_PARAMETERS), IGNORED[name])
    return name


def flow_along(params: Params, coefficients: str, overrides: dict) -> SlowFlow:
    """Slow flow with some parameters replaced by arrays (broadcast together)."""
    for name in overrides:
        check_parameter(name)
    arrays = {k: np.asarray(v, dtype=float) for k, v in overrides.items()}
    return SlowFlow.from_params(params, coefficients, **arrays)


def _default_solver():
    from .steady import solve
    return solve


# --------------------------------------------------------------------------- solving

def _state_fields(states) -> list[str]:
    return [f.name for f in fields(states)]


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
    return type(first)(**out)


def solve_along(params: Params, coefficients: str, parameter: str, values, *,
                solver: Callable | None = None, progress: Callable | None = None,
                block: int = BLOCK):
    """All steady states at every value of one parameter: SteadyStates of shape (N, K)."""
    solver = solver or _default_solver()
    values = np.asarray(values, dtype=float)
    parts = []
    for start in range(0, values.size, block):
        chunk = values[start:start + block]
        parts.append(solver(flow_along(params, coefficients, {parameter: chunk})))
        if progress:
            progress(chunk.size)
    return concatenate_states(parts)


# --------------------------------------------------------------------------- connection

@dataclass(frozen=True)
class Connection:
    """How the roots at neighbouring grid values continue each other.

    ``next_slot[i, k]`` is the slot at value i+1 that continues slot k at value i
    (-1: the root ends there). ``pairs`` lists the roots that vanish or appear in
    adjacent pairs between values i and i+1: ``(i, side, k, k2)`` with ``side`` 0
    when the pair in slots (k, k2) exists at value i and not at i+1, 1 when it
    exists at i+1 and not at i. ``singles`` lists ``(i, side, k)`` for lone roots
    that end.
    """

    next_slot: np.ndarray
    pairs: tuple[tuple[int, int, int, int], ...]
    singles: tuple[tuple[int, int, int], ...]


def _align(r: np.ndarray, s: np.ndarray):
    """Optimal order-preserving alignment of sorted root lists r (n, 2) and s (m, 2).

    Operations: match r[a] with s[b] (cost: squared distance), drop the adjacent
    pair r[a], r[a+1] or s[b], s[b+1] (cost: their squared distance, small near the
    fold where they meet), or drop one root alone (a large penalty). Squared
    distances, because with plain ones the triangle inequality makes "drop both
    pairs" tie with "match" wherever two roots meet at a root listed twice (a fold
    on the grid) or at the last grid value before a fold. Returns (matches,
    pairs_r, pairs_s, singles_r, singles_s).
    """
    n, m = len(r), len(s)
    cost = np.full((n + 1, m + 1), np.inf)
    move = np.zeros((n + 1, m + 1), dtype=np.int8)
    cost[0, 0] = 0.0
    dist = lambda p, q: float(np.sum((p - q) ** 2))  # noqa: E731
    for a in range(n + 1):
        for b in range(m + 1):
            if not (a or b):
                continue
            options = []
            if a and b:
                options.append((cost[a - 1, b - 1] + dist(r[a - 1], s[b - 1]), 1))
            if a >= 2:
                options.append((cost[a - 2, b] + dist(r[a - 2], r[a - 1]), 2))
            if b >= 2:
                options.append((cost[a, b - 2] + dist(s[b - 2], s[b - 1]), 3))
            if a:
                options.append((cost[a - 1, b] + _SINGLE_PENALTY, 4))
            if b:
                options.append((cost[a, b - 1] + _SINGLE_PENALTY, 5))
            cost[a, b], move[a, b] = min(options)
    matches, pr, ps, sr, ss = [], [], [], [], []
    a, b = n, m
    while a or b:
        how = move[a, b]
        if how == 1:
            matches.append((a - 1, b - 1)); a -= 1; b -= 1
        elif how == 2:
            pr.append(a - 2); a -= 2
        elif how == 3:
            ps.append(b - 2); b -= 2
        elif how == 4:
            sr.append(a - 1); a -= 1
        else:
            ss.append(b - 1); b -= 1
    return matches[::-1], pr[::-1], ps[::-1], sr[::-1], ss[::-1]


def amplitude_scales(a1: np.ndarray, a2: np.ndarray) -> tuple[float, float]:
    """Scales that make a1 and a2 comparable in distances (largest amplitude of each)."""
    def scale(a):
        v = np.nanmax(np.abs(a)) if np.any(np.isfinite(a)) else 0.0
        return float(v) if v > 0 else 1.0
    return scale(a1), scale(a2)


def connect(a1: np.ndarray, a2: np.ndarray, present: np.ndarray | None = None) -> Connection:
    """Connect roots at neighbouring grid values.

    ``a1``, ``a2``: (N, K) amplitudes, each row sorted the way the solver sorts
    (by a2); ``present`` (default: finite entries) says which slots hold a root
    to connect. Works on any curves with that structure (order kept between
    folds, pairs appearing and vanishing together).
    """
    a1 = np.asarray(a1, float)
    a2 = np.asarray(a2, float)
    if present is None:
        present = np.isfinite(a1) & np.isfinite(a2)
    n_values, k_max = a1.shape
    slots = np.arange(k_max)
    next_slot = np.where(present[:-1], slots[None, :], -1)
    if n_values < 2:
        return Connection(next_slot.reshape(0, k_max), (), ())
    s1, s2 = amplitude_scales(np.where(present, a1, np.nan), np.where(present, a2, np.nan))
    x = np.stack([a1 / s1, a2 / s2], axis=-1)

    same = np.all(present[:-1] == present[1:], axis=1)
    with np.errstate(invalid="ignore"):
        jump = np.linalg.norm(x[1:] - x[:-1], axis=-1)            # (N-1, K)
        jump = np.where(same[:, None] & present[:-1], jump, np.nan)
        # reference move: the larger move of the same slot on the neighbouring intervals
        neighbour = np.full_like(jump, np.nan)
        neighbour[1:] = jump[:-1]
        neighbour[:-1] = np.fmax(neighbour[:-1], jump[1:])
        suspicious = np.any(jump > _JUMP_RATIO * neighbour + 1e-12, axis=1)
    examine = np.flatnonzero(~same | suspicious)

    pairs, singles = [], []
    for i in examine:
        here, there = slots[present[i]], slots[present[i + 1]]
        matches, pr, ps, sr, ss = _align(x[i, here], x[i + 1, there])
        next_slot[i] = -1
        for p, q in matches:
            next_slot[i, here[p]] = there[q]
        pairs += [(int(i), 0, int(here[p]), int(here[p + 1])) for p in pr]
        pairs += [(int(i), 1, int(there[q]), int(there[q + 1])) for q in ps]
        singles += [(int(i), 0, int(here[p])) for p in sr] + [(int(i), 1, int(there[q])) for q in ss]
    return Connection(next_slot, tuple(pairs), tuple(singles))


def label_branches(present: np.ndarray, connection: Connection) -> np.ndarray:
    """Branch id of every root, (N, K) int, -1 where there is no root.

    A branch is a maximal run of roots continuing each other; within runs of
    grid intervals matched slot by slot the labels are copied in one step.
    """
    n_values, k_max = present.shape
    label = np.full((n_values, k_max), -1, dtype=np.int64)
    identity = np.all(connection.next_slot == np.where(present[:-1], np.arange(k_max), -1), axis=1)
    identity &= np.all(present[:-1] == present[1:], axis=1)
    breaks = np.flatnonzero(~identity)                       # interval i breaks between i and i+1
    starts = np.concatenate([[0], breaks + 1])
    stops = np.concatenate([breaks, [n_values - 1]])
    next_id = 0
    for start, stop in zip(starts, stops):
        ids = np.full(k_max, -1, dtype=np.int64)
        if start > 0:
            prev = start - 1
            for k_prev, k_next in enumerate(connection.next_slot[prev]):
                if k_next >= 0 and present[prev, k_prev]:
                    ids[k_next] = label[prev, k_prev]
        for k in np.flatnonzero(present[start] & (ids < 0)):
            ids[k] = next_id
            next_id += 1
        label[start:stop + 1] = np.where(present[start:stop + 1], ids[None, :], -1)
    return label


# --------------------------------------------------------------------------- results

@dataclass(frozen=True)
class Fold:
    """A saddle-node point: two branches meet and end there."""

    value: float            # swept parameter at the fold
    a1: float
    a2: float
    theta1: float
    theta2: float
    branches: tuple[int, int]
    side: int               # +1: the two branches exist for values above `value`, -1: below
    interval: int           # the fold lies between values[interval] and values[interval + 1]
    converged: bool         # Newton on (f = 0, det J = 0) converged (else: the bisection estimate)
    residual: float         # max |f| at the reported point

    def as_dict(self) -> dict:
        return {"value": self.value, "a1": self.a1, "a2": self.a2,
                "theta1": self.theta1, "theta2": self.theta2, "branches": list(self.branches),
                "exists": "above" if self.side > 0 else "below", "converged": self.converged,
                "residual": self.residual}


@dataclass(frozen=True)
class StabilityChange:
    """Where a branch (or a pair of branches through a fold) changes stability."""

    value: float
    a1: float
    a2: float
    branch: int             # the branch whose stability changes (fold: the stable one)
    kind: str               # one of CHANGE_KINDS
    stable_before: bool     # hopf, branch-point: stability below the value; fold: of `branch`
    stable_after: bool      # hopf, branch-point: stability above the value; fold: of `other`
    other: int              # fold: the unstable branch met there; else -1
    refined: bool           # located by bisection (hopf, branch-point) or Newton (fold)

    def as_dict(self) -> dict:
        return {"value": self.value, "a1": self.a1, "a2": self.a2, "branch": self.branch,
                "other": self.other, "kind": self.kind, "stable_before": self.stable_before,
                "stable_after": self.stable_after, "refined": self.refined}


@dataclass(frozen=True)
class Sweep:
    """Steady states along one parameter, connected into branches and curves."""

    parameter: str
    values: np.ndarray          # (N,)
    states: object              # SteadyStates of shape (N, K)
    branch: np.ndarray          # (N, K2) branch id of each connection slot, -1 where none
    slot: np.ndarray            # (N, K2) solver slot of each connection slot (expand_slots)
    folds: tuple[Fold, ...]
    changes: tuple[StabilityChange, ...]
    ends: tuple[tuple[int, int], ...]     # (value index, branch) where a lone root ends
    fixed: dict                 # scalar parameters held fixed (e.g. a family value)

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
        lines = []
        for curve in self.curves():
            v, a1, a2, st = [], [], [], []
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
            lines.append(tuple(np.concatenate(x) for x in (v, a1, a2, st)))
        return lines


def _fold_end(fold: Fold, increasing: bool) -> str:
    """Which end (in grid order) of its two branches a fold sits at."""
    return "start" if (fold.side > 0) == increasing else "stop"


def _fold_ends(sweep: Sweep) -> dict:
    """(branch, 'start'|'stop') -> Fold attached to that end."""
    ends = {}
    increasing = sweep.values[-1] > sweep.values[0]
    for fold in sweep.folds:
        end = _fold_end(fold, increasing)
        for b in fold.branches:
            ends[(b, end)] = fold
    return ends


def _curves(sweep: Sweep):
    ends = _fold_ends(sweep)
    partner = {}
    increasing = sweep.values[-1] > sweep.values[0]
    for fold in sweep.folds:
        end = _fold_end(fold, increasing)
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


# --------------------------------------------------------------------------- folds

def determinant(states) -> np.ndarray:
    """det J at every root (product of the eigenvalues), NaN where there is no root."""
    ev = np.asarray(states.eigenvalues)
    return np.prod(ev, axis=-1).real


def merged_double_roots(states) -> np.ndarray:
    """(N, K) mask of roots that are two roots merged at a fold (a grid value on a fold).

    The steady states are the real roots Y = a2^2 of a polynomial with p(0) < 0 and a
    positive leading coefficient, so their number counted with multiplicity is odd.
    The solver lists a double root once; a row with an even count next to rows with
    an odd one therefore holds one, and it is the root with the smallest
    |lambda|_min / |lambda|_max (one eigenvalue vanishes at a fold). The branch
    connection counts such a root twice (:func:`expand_slots`).
    """
    count = np.asarray(states.count)
    out = np.zeros(np.shape(states.a1), dtype=bool)
    if count.size < 2:
        return out
    odd = count % 2 == 1
    neighbour_odd = np.zeros_like(odd)
    neighbour_odd[1:] |= odd[:-1]
    neighbour_odd[:-1] |= odd[1:]
    rows = np.flatnonzero(~odd & neighbour_odd & (count > 0))
    if rows.size:
        ev = np.abs(np.asarray(states.eigenvalues)[rows])
        missing = np.isnan(ev)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = (np.where(missing, np.inf, ev).min(axis=-1)
                     / np.where(missing, -np.inf, ev).max(axis=-1))
        ratio = np.where(np.isfinite(ratio), ratio, np.inf)
        out[rows, np.argmin(ratio, axis=1)] = True
    return out


def expand_slots(states) -> np.ndarray:
    """(N, K2) solver slot behind each connection slot, -1 for padding.

    Every root once, in the solver's order, except a merged double root
    (:func:`merged_double_roots`), which is listed twice: it is the coincident pair
    that meets at the fold, the end of two branches.
    """
    present = np.isfinite(np.asarray(states.a1)) & np.isfinite(np.asarray(states.a2))
    double = merged_double_roots(states) & present
    n, k = present.shape
    extra = int(double.sum(axis=1).max()) if double.size else 0
    slot = np.where(present, np.arange(k)[None, :], -1)
    if extra:
        slot = np.concatenate([slot, np.full((n, extra), -1)], axis=1)
        for i in np.flatnonzero(double.any(axis=1)):
            order = []
            for kk in np.flatnonzero(present[i]):
                order += [kk, kk] if double[i, kk] else [kk]
            slot[i] = -1
            slot[i, :len(order)] = order
    return slot


@dataclass(frozen=True)
class _View:
    """Solver arrays gathered onto the connection slots of :func:`expand_slots`."""

    a1: np.ndarray
    a2: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    stable: np.ndarray
    marginal: np.ndarray
    eigenvalues: np.ndarray


def _view(states, slot) -> _View:
    rows = np.arange(slot.shape[0])[:, None]
    safe = np.maximum(slot, 0)
    have = slot >= 0
    out = {}
    for name in ("a1", "a2", "theta1", "theta2"):
        out[name] = np.where(have, np.asarray(getattr(states, name))[rows, safe], np.nan)
    for name in ("stable", "marginal"):
        out[name] = have & np.asarray(getattr(states, name), bool)[rows, safe]
    ev = np.asarray(states.eigenvalues)[rows, safe]
    out["eigenvalues"] = np.where(have[..., None], ev, np.nan)
    return _View(**out)


def _cartesian(states, index) -> np.ndarray:
    pol = np.stack([np.asarray(getattr(states, n))[index] for n in ("a1", "theta1", "a2", "theta2")], -1)
    return to_cartesian(pol)


def _extended_newton(params, coefficients, parameter, u, p, pscale, iterations=30):
    """Newton on f(u; p) = 0, det J(u; p) = 0 for M points at once.

    u (M, 4), p (M,). Returns (u, p, converged, residual).
    """
    u = np.array(u, float)
    p = np.array(p, float)
    m = p.size
    converged = np.zeros(m, dtype=bool)
    if m == 0:
        return u, p, converged, np.zeros(0)
    eye = np.eye(4)

    def fg(uu, pp):
        flow = flow_along(params, coefficients, {parameter: pp})
        return rhs_cartesian(uu, flow), np.linalg.det(jacobian_cartesian(uu, flow))

    for _ in range(iterations):
        flow = flow_along(params, coefficients, {parameter: p})
        f = rhs_cartesian(u, flow)
        jac = jacobian_cartesian(u, flow)
        g = np.linalg.det(jac)
        amp = np.maximum(np.linalg.norm(u, axis=1), 1e-300)
        hu = 1e-7 * amp
        shifted = u[:, None, :] + np.concatenate([eye, -eye])[None] * hu[:, None, None]
        _, g_shift = fg(shifted, p[:, None])
        g_u = (g_shift[:, :4] - g_shift[:, 4:]) / (2 * hu[:, None])
        hp = 1e-7 * np.maximum(np.abs(p), pscale)
        f_hi, g_hi = fg(u, p + hp)
        f_lo, g_lo = fg(u, p - hp)
        f_p = (f_hi - f_lo) / (2 * hp[:, None])
        g_p = (g_hi - g_lo) / (2 * hp)
        a = np.zeros((m, 5, 5))
        a[:, :4, :4] = jac
        a[:, :4, 4] = f_p
        row = np.concatenate([g_u, g_p[:, None]], axis=1)
        norm = np.maximum(np.linalg.norm(row, axis=1), 1e-300)
        a[:, 4, :] = row / norm[:, None]
        rhs = -np.concatenate([f, (g / norm)[:, None]], axis=1)
        try:
            step = np.linalg.solve(a, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            break
        step = np.where(np.isfinite(step), step, 0.0)
        u = u + step[:, :4]
        p = p + step[:, 4]
        small = (np.linalg.norm(step[:, :4], axis=1) <= 1e-12 * amp) & (np.abs(step[:, 4]) <= 1e-13 * pscale)
        converged |= small
        if converged.all():
            break
    flow = flow_along(params, coefficients, {parameter: p})
    residual = np.max(np.abs(rhs_cartesian(u, flow)), axis=1)
    return u, p, converged, residual


def _bisect(solve_at, lo, hi, keep_lo):
    """Vectorised bisection: ``keep_lo(states, index)`` says whether the midpoint is like lo."""
    lo, hi = np.array(lo, float), np.array(hi, float)
    active = np.ones(lo.size, dtype=bool)
    for _ in range(BISECTION_STEPS):
        if not active.any():
            break
        mid = 0.5 * (lo + hi)
        states = solve_at(mid)
        like_lo, like_hi = keep_lo(states)
        lo = np.where(active & like_lo, mid, lo)
        hi = np.where(active & like_hi, mid, hi)
        active &= like_lo | like_hi
    return lo, hi


def _refine_folds(params, coefficients, parameter, values, states, view, slot_map, label, pairs,
                  solver):
    """Fold objects for the (interval, side, slot, slot) pairs found by :func:`connect`."""
    if not pairs:
        return ()
    pairs = list(pairs)
    idx = np.array([i + side for i, side, _, _ in pairs])          # where the pair exists
    other = np.array([i + 1 - side for i, side, _, _ in pairs])    # where it does not
    slot = np.array([k for _, _, k, _ in pairs])              # connection slots
    slot2 = np.array([k for _, _, _, k in pairs])
    orig, orig2 = slot_map[idx, slot], slot_map[idx, slot2]   # solver slots
    on_grid = orig == orig2          # a merged double root: the grid value is the fold
    count = np.asarray(states.count)
    n_in = count[idx]
    pscale = float(np.max(np.abs(values)) or 1.0)
    pscale = max(pscale, float(np.ptp(values)))

    def solve_at(v):
        return solver(flow_along(params, coefficients, {parameter: v}))

    def keep_lo(st):
        c = np.asarray(st.count)
        return c == n_in, c == n_in - 2

    p_in, _ = _bisect(solve_at, values[idx], np.where(on_grid, values[idx], values[other]), keep_lo)
    near = solve_at(p_in)
    rows = np.arange(len(pairs))
    ok = np.asarray(near.count) == n_in
    u_pair = np.where(ok[:, None, None],
                      np.stack([_cartesian(near, (rows, orig)), _cartesian(near, (rows, orig2))], 1),
                      np.stack([_cartesian(view, (idx, slot)), _cartesian(view, (idx, slot2))], 1))
    guess = u_pair.mean(axis=1)
    p_guess = np.where(ok, p_in, values[idx])
    u, p, conv, res = _extended_newton(params, coefficients, parameter, guess, p_guess, pscale)
    lo = np.minimum(values[idx], values[other])
    hi = np.maximum(values[idx], values[other])
    spread = np.linalg.norm(u_pair[:, 0] - u_pair[:, 1], axis=1)
    amp = np.linalg.norm(guess, axis=1)
    step = hi - lo
    conv &= (p >= lo - 1e-9 * step) & (p <= hi + 1e-9 * step)
    conv &= np.linalg.norm(u - guess, axis=1) <= 10 * spread + 1e-6 * amp
    conv &= np.isfinite(p) & np.all(np.isfinite(u), axis=1)
    u = np.where(conv[:, None], u, guess)
    p = np.where(conv, p, p_guess)
    if not conv.all():
        flow = flow_along(params, coefficients, {parameter: p})
        res = np.where(conv, res, np.max(np.abs(rhs_cartesian(u, flow)), axis=1))
    pol = to_polar(u)
    folds = []
    direction = np.sign(values[-1] - values[0]) or 1.0
    for j, (i, side, k, k2) in enumerate(pairs):
        exists_later = side == 1       # the pair exists at the later grid value
        sign = direction if exists_later else -direction
        folds.append(Fold(value=float(p[j]), a1=float(pol[j, 0]), a2=float(pol[j, 2]),
                          theta1=float(pol[j, 1]), theta2=float(pol[j, 3]),
                          branches=(int(label[idx[j], k]), int(label[idx[j], k2])),
                          side=int(sign), interval=int(i), converged=bool(conv[j]),
                          residual=float(res[j])))
    return tuple(folds)


# --------------------------------------------------------------------------- stability changes

def _stability_changes(params, coefficients, parameter, values, view, slot_map, label, connection,
                       folds, solver):
    stable = np.asarray(view.stable, bool)
    increasing = values[-1] > values[0]
    det_sign = np.sign(determinant(view))
    nxt = connection.next_slot
    ii, kk = np.nonzero(nxt >= 0)
    k2 = nxt[ii, kk]
    differ = stable[ii, kk] != stable[ii + 1, k2]
    ii, kk, k2 = ii[differ], kk[differ], k2[differ]
    changes = []
    if ii.size:
        kinds = np.where(det_sign[ii, kk] != det_sign[ii + 1, k2], "branch-point", "hopf")
        same_slot = kk == k2
        n_at = np.count_nonzero(slot_map[ii] >= 0, axis=1)
        orig = np.maximum(slot_map[ii, kk], 0)
        st_lo = stable[ii, kk]

        def solve_at(v):
            return solver(flow_along(params, coefficients, {parameter: v}))

        rows = np.arange(ii.size)

        def keep_lo(st):
            c = np.asarray(st.count)
            ok = (c == n_at) & same_slot
            s = np.asarray(st.stable, bool)[rows, orig]
            return ok & (s == st_lo), ok & (s != st_lo)

        lo, hi = _bisect(solve_at, values[ii], values[ii + 1], keep_lo)
        mid = 0.5 * (lo + hi)
        near = solve_at(lo)
        okn = (np.asarray(near.count) == n_at) & same_slot
        a1 = np.where(okn, np.asarray(near.a1)[rows, orig], view.a1[ii, kk])
        a2 = np.where(okn, np.asarray(near.a2)[rows, orig], view.a2[ii, kk])
        for j in range(ii.size):
            before, after = bool(stable[ii[j], kk[j]]), bool(stable[ii[j] + 1, k2[j]])
            if not increasing:
                before, after = after, before
            changes.append(StabilityChange(value=float(mid[j]), a1=float(a1[j]), a2=float(a2[j]),
                                           branch=int(label[ii[j], kk[j]]), kind=str(kinds[j]),
                                           stable_before=before, stable_after=after, other=-1,
                                           refined=bool(okn[j])))
    ends = _branch_stability_at_ends(label, stable)
    increasing = values[-1] > values[0]
    for fold in folds:
        b0, b1 = fold.branches
        end = _fold_end(fold, increasing)
        s0, s1 = ends.get((b0, end)), ends.get((b1, end))
        if s0 is None or s1 is None or s0 == s1:
            continue
        first, second = (b0, b1) if s0 else (b1, b0)
        changes.append(StabilityChange(value=fold.value, a1=fold.a1, a2=fold.a2, branch=first,
                                       kind="fold", stable_before=True, stable_after=False,
                                       other=second, refined=fold.converged))
    return tuple(sorted(changes, key=lambda c: c.value))


def _branch_stability_at_ends(label, stable):
    """(branch, 'start'|'stop') -> stability at its first / last grid value."""
    out = {}
    ii, kk = np.nonzero(label >= 0)
    order = np.argsort(ii, kind="stable")
    for i, k in zip(ii[order], kk[order]):
        b = int(label[i, k])
        out.setdefault((b, "start"), bool(stable[i, k]))
        out[(b, "stop")] = bool(stable[i, k])
    return out


# --------------------------------------------------------------------------- entry points

def sweep(params: Params, coefficients: str, parameter: str, values, *,
          solver: Callable | None = None, progress: Callable | None = None,
          fixed: dict | None = None) -> Sweep:
    """Steady states, branches, folds and stability changes along ``parameter``.

    ``values`` must be strictly monotonic. ``solver`` defaults to
    :func:`pendres.steady.solve` (any function with its contract will do).
    """
    check_parameter(parameter)
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size < 2:
        raise SceneError("sweep.num", values.size, "at least 2 values")
    d = np.diff(values)
    if not (np.all(d > 0) or np.all(d < 0)):
        raise SceneError("sweep", "values", "strictly monotonic values of the swept parameter")
    for value in (values.min(), values.max()):   # e.g. c2 >= 0, p2 >= 0
        check_value(params, parameter, value, "sweep.from" if value == values[0] else "sweep.to")
    solver = solver or _default_solver()
    states = solve_along(params, coefficients, parameter, values, solver=solver, progress=progress)
    slot = expand_slots(states)
    view = _view(states, slot)
    present = slot >= 0
    connection = connect(view.a1, view.a2, present)
    label = label_branches(present, connection)
    folds = _refine_folds(params, coefficients, parameter, values, states, view, slot, label,
                          connection.pairs, solver)
    changes = _stability_changes(params, coefficients, parameter, values, view, slot, label,
                                 connection, folds, solver)
    ends = tuple((i + side, int(label[i + side, k])) for i, side, k in connection.singles)
    return Sweep(parameter=parameter, values=values, states=states, branch=label, slot=slot,
                 folds=folds, changes=changes, ends=ends, fixed=dict(fixed or {}))


@dataclass(frozen=True)
class Family:
    """One sweep per value of a second parameter (e.g. Fig. 6: several c2)."""

    parameter: str              # the family parameter
    values: np.ndarray          # (M,)
    sweeps: tuple[Sweep, ...]


def family_sweep(params: Params, coefficients: str, parameter: str, values,
                 family: str, family_values, *, solver=None, progress=None) -> Family:
    """A :func:`sweep` for each value of ``family`` (the other parameters held)."""
    check_parameter(family, "sweep.family")
    check_parameter(parameter)
    if family == parameter:
        raise SceneError("sweep.family", family, f"a parameter other than the swept one ({parameter})")
    sweeps = []
    for v in family_values:
        member = params.replace(**{family: float(v)})
        sweeps.append(sweep(member, coefficients, parameter, values, solver=solver,
                            progress=progress, fixed={family: float(v)}))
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


def count_map(params: Params, coefficients: str, x: str, x_values, y: str, y_values, *,
              solver: Callable | None = None, progress: Callable | None = None,
              block: int = BLOCK) -> CountMap:
    """Count steady states (and stable ones) on the grid ``y_values x x_values``.

    Computed a few rows at a time; ``progress(n)`` is called with the number of
    grid points done in each block.
    """
    check_parameter(x, "map.x.parameter")
    check_parameter(y, "map.y.parameter")
    if x == y:
        raise SceneError("map.y.parameter", y, f"a parameter other than map.x.parameter ({x})")
    solver = solver or _default_solver()
    xv = np.asarray(x_values, float)
    yv = np.asarray(y_values, float)
    for name, vals, key in ((x, xv, "map.x"), (y, yv, "map.y")):
        for value in (vals.min(), vals.max()):
            check_value(params, name, value, f"{key}.from" if value == vals[0] else f"{key}.to")
    count = np.zeros((yv.size, xv.size), dtype=np.int16)
    stable = np.zeros((yv.size, xv.size), dtype=np.int16)
    rows = max(1, block // max(xv.size, 1))
    for start in range(0, yv.size, rows):
        ys = yv[start:start + rows]
        states = solver(flow_along(params, coefficients, {x: xv[None, :], y: ys[:, None]}))
        count[start:start + ys.size] = np.asarray(states.count)
        stable[start:start + ys.size] = np.sum(np.asarray(states.stable, bool), axis=-1)
        if progress:
            progress(ys.size * xv.size)
    return CountMap(x=x, y=y, x_values=xv, y_values=yv, count=count, stable=stable)


# --------------------------------------------------------------------------- serialisation

def sweep_record(s: Sweep) -> dict:
    """JSON-ready description: every point with its roots, folds, stability changes."""
    st = s.states
    a1, a2 = np.asarray(st.a1), np.asarray(st.a2)
    th1, th2 = np.asarray(st.theta1), np.asarray(st.theta2)
    stable = np.asarray(st.stable, bool)
    points = []
    for i, v in enumerate(s.values):
        roots = [{"a1": float(a1[i, k]), "a2": float(a2[i, k]), "theta1": float(th1[i, k]),
                  "theta2": float(th2[i, k]), "stable": bool(stable[i, k]),
                  "branch": (s.branches_of_root(i, k) or [-1])[0]}
                 for k in np.flatnonzero(np.isfinite(a1[i]))]
        points.append({"value": float(v), "roots": roots})
    return {"parameter": s.parameter, **{k: v for k, v in s.fixed.items()},
            "n_branches": s.n_branches, "points": points,
            "folds": [f.as_dict() for f in s.folds],
            "stability_changes": [c.as_dict() for c in s.changes]}


def family_record(fam: Family) -> dict:
    members = [sweep_record(s) for s in fam.sweeps]
    return {"parameter": fam.sweeps[0].parameter if fam.sweeps else None,
            "family": {"parameter": fam.parameter, "values": [float(v) for v in fam.values]},
            "members": members}


def map_record(m: CountMap) -> dict:
    return {"x": {"parameter": m.x, "values": m.x_values.tolist()},
            "y": {"parameter": m.y, "values": m.y_values.tolist()},
            "count": m.count.tolist(), "stable": m.stable.tolist()}


FLAG = {"flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "no yes"}


def sweep_layout(result) -> tuple[dict, list, dict]:
    """Scales and arrays of an output file for a :class:`Sweep` or a :class:`Family`.

    Returns ``(scales, arrays, attrs)``: ``scales`` maps a dimension name to its 1-D
    coordinate; ``arrays`` is a list of ``(name, data, dims, attrs)``; ``attrs`` are
    root attributes naming the swept (and family) parameter. Dimensions:
    the swept parameter (its values), ``branch``, ``fold``, ``change`` and, for a
    family, the family parameter first.
    """
    fam = result if isinstance(result, Family) else None
    sweeps = fam.sweeps if fam else (result,)
    s0 = sweeps[0]
    p = s0.parameter
    lead = (fam.parameter,) if fam else ()
    nb = max(max(s.n_branches for s in sweeps), 0)
    nf = max(len(s.folds) for s in sweeps)
    nc = max(len(s.changes) for s in sweeps)
    scales = {}
    if fam:
        scales[fam.parameter] = fam.values
    scales.update({p: s0.values, "branch": np.arange(nb), "fold": np.arange(nf),
                   "change": np.arange(nc)})

    def stack(fn, shape, fill, dtype=float):
        out = np.full((len(sweeps),) + shape, fill, dtype=dtype)
        for j, s in enumerate(sweeps):
            a = np.asarray(fn(s))
            out[(j,) + tuple(slice(0, n) for n in a.shape)] = a
        return out if fam else out[0]

    arrays = []
    units = {"a1": "amplitude of z (eq. 48)", "a2": "amplitude of phi (eq. 49)",
             "theta1": "modified phase theta1, rad", "theta2": "modified phase theta2, rad"}
    n = s0.values.size
    barr = [s.branch_arrays() for s in sweeps]
    lookup = {id(s): b for s, b in zip(sweeps, barr)}
    for name, desc in units.items():
        arrays.append((name, stack(lambda s: lookup[id(s)][name], (n, nb), np.nan),
                       lead + (p, "branch"), {"long_name": desc + ", per branch; NaN where absent"}))
    for name in ("stable", "marginal"):
        arrays.append((name, stack(lambda s: lookup[id(s)][name], (n, nb), 0, np.int8),
                       lead + (p, "branch"), {**FLAG, "long_name": f"{name} steady state (1) or not"}))
    arrays.append(("count", stack(lambda s: np.asarray(s.states.count), (n,), 0, np.int16),
                   lead + (p,), {"long_name": "number of steady states"}))
    arrays.append(("n_stable", stack(lambda s: np.asarray(s.states.stable, bool).sum(-1), (n,), 0,
                                     np.int16), lead + (p,), {"long_name": "number of stable steady states"}))
    arrays.append(("branch_curve", stack(lambda s: s.curve_of_branch(), (nb,), -1, np.int64),
                   lead + ("branch",), {"long_name": "curve (branches joined through folds) of each branch"}))
    fold_fields = {"value": float, "a1": float, "a2": float, "theta1": float, "theta2": float}
    for name in fold_fields:
        out_name = f"fold_{p}" if name == "value" else f"fold_{name}"
        arrays.append((out_name, stack(lambda s: [getattr(f, name) for f in s.folds], (nf,), np.nan),
                       lead + ("fold",), {"long_name": f"{name} at the fold (saddle-node)"}))
    for j in (0, 1):
        arrays.append((f"fold_branch_{j}", stack(lambda s: [f.branches[j] for f in s.folds], (nf,), -1,
                                                   np.int64), lead + ("fold",),
                       {"long_name": "one of the two branches that meet at the fold"}))
    arrays.append(("fold_side", stack(lambda s: [f.side for f in s.folds], (nf,), 0, np.int8),
                   lead + ("fold",), {"long_name": "+1: the branches exist above the fold value, -1: below"}))
    arrays.append(("fold_converged", stack(lambda s: [f.converged for f in s.folds], (nf,), 0, np.int8),
                   lead + ("fold",), {**FLAG, "long_name": "Newton on (f = 0, det J = 0) converged"}))
    arrays.append((f"change_{p}", stack(lambda s: [c.value for c in s.changes], (nc,), np.nan),
                   lead + ("change",), {"long_name": "parameter value of a stability change"}))
    for name in ("a1", "a2"):
        arrays.append((f"change_{name}", stack(lambda s: [getattr(c, name) for c in s.changes], (nc,), np.nan),
                       lead + ("change",), {"long_name": f"{name} at the stability change"}))
    arrays.append(("change_branch", stack(lambda s: [c.branch for c in s.changes], (nc,), -1, np.int64),
                   lead + ("change",), {"long_name": "branch whose stability changes"}))
    arrays.append(("change_kind", stack(lambda s: [CHANGE_KINDS.index(c.kind) for c in s.changes],
                                        (nc,), -1, np.int8), lead + ("change",),
                   {"flag_values": np.arange(len(CHANGE_KINDS), dtype=np.int8),
                    "flag_meanings": " ".join(CHANGE_KINDS), "long_name": "kind of stability change"}))
    attrs = {"kind": "family sweep" if fam else "sweep", "sweep_parameter": p}
    if fam:
        attrs["family_parameter"] = fam.parameter
    return scales, arrays, attrs


def map_layout(m: CountMap) -> tuple[dict, list, dict]:
    scales = {m.y: m.y_values, m.x: m.x_values}
    arrays = [("count", m.count, (m.y, m.x), {"long_name": "number of steady states"}),
              ("n_stable", m.stable, (m.y, m.x), {"long_name": "number of stable steady states"})]
    return scales, arrays, {"kind": "map", "map_x": m.x, "map_y": m.y}


# --------------------------------------------------------------------------- scenes and reports

def resolve_axis(scene_axis, parameter=None, start=None, stop=None, num=None, key="sweep",
                 option_prefix="--", params: Params | None = None):
    """The swept axis: command-line values first, then the scene's section for that parameter.

    The scene's from/to/num are used only when the scene sweeps the same
    parameter (they mean nothing for another one). With ``params`` the end
    values are checked as values of that parameter (e.g. c2 >= 0).
    """
    from .errors import MISSING
    from .params import Axis
    if parameter is None:
        if scene_axis is None:
            raise SceneError(f"{key}.parameter", MISSING,
                             "a parameter to sweep (on the command line or in the scene)")
        parameter = scene_axis.parameter
    check_parameter(parameter, f"{key}.parameter")
    same = scene_axis is not None and scene_axis.parameter == parameter
    chosen = {}
    for name, value, attr in (("from", start, "start"), ("to", stop, "stop"), ("num", num, "num")):
        if value is None and same:
            value = getattr(scene_axis, attr)
        if value is None:
            why = (f"the scene's {key} is for {scene_axis.parameter}" if scene_axis is not None
                   else f"the scene has no {key} section")
            raise SceneError(f"{option_prefix}{name}", MISSING, f"a value for {parameter} ({why})")
        chosen[name] = value
    axis = Axis(parameter, chosen["from"], chosen["to"], chosen["num"], key=key)
    if params is not None:
        for name, value in (("from", axis.start), ("to", axis.stop)):
            check_value(params, parameter, value, f"{key}.{name}")
    return axis


def resolve_map(scene, x=None, y=None, x_range=(None, None, None), y_range=(None, None, None)):
    """The two axes of a map: command-line values first, then the scene's map section."""
    sx, sy = scene.map if scene.map else (None, None)
    x_name = x or (sx.parameter if sx else None)
    y_name = y or (sy.parameter if sy else None)
    if x_name is not None and x_name == y_name:
        raise SceneError("map.y.parameter", y_name, f"a parameter other than map.x.parameter ({x_name})")
    ax = resolve_axis(sx, x, *x_range, key="map.x", option_prefix="--x-", params=scene.params)
    ay = resolve_axis(sy, y, *y_range, key="map.y", option_prefix="--y-", params=scene.params)
    return ax, ay


def check_value(params: Params, parameter: str, value: float, key: str) -> None:
    """Refuse a value the parameter cannot take (the records' own validation)."""
    try:
        params.replace(**{parameter: float(value)})
    except SceneError as exc:
        raise SceneError(key, value, exc.expected) from None


def parse_family(text: str) -> tuple[str, tuple[float, ...]]:
    """``PARAM=v1,v2,...`` -> (PARAM, values)."""
    import math
    if "=" not in text:
        raise SceneError("--family", text, "PARAM=v1,v2,... e.g. c2=0.002,0.004")
    name, _, rest = text.partition("=")
    name = name.strip()
    try:
        values = tuple(float(v) for v in rest.split(","))
    except ValueError:
        raise SceneError("--family", text, "PARAM=v1,v2,... with numbers after '='") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise SceneError("--family", text, "PARAM=v1,v2,... with finite numbers")
    check_parameter(name, "--family")
    return name, values


def run(scene, axis, family=None, *, solver=None, progress=None):
    """The sweep of a scene along ``axis`` (a Family when ``family = (name, values)``)."""
    if family:
        name, values = family
        check_parameter(name, "sweep.family")
        if name == axis.parameter:
            raise SceneError("sweep.family", name, f"a parameter other than the swept one ({axis.parameter})")
        for v in values:   # validate every member before any work
            check_value(scene.params, name, v, f"sweep.family.{name}")
        return family_sweep(scene.params, scene.coefficients, axis.parameter, axis.values(),
                            name, values, solver=solver, progress=progress)
    return sweep(scene.params, scene.coefficients, axis.parameter, axis.values(),
                 solver=solver, progress=progress)


def summary(result) -> str:
    """Plain-text report: roots per value, branches, folds and stability changes."""
    sweeps = result.sweeps if isinstance(result, Family) else (result,)
    lines = []
    for s in sweeps:
        p = s.parameter
        count = np.asarray(s.states.count)
        head = f"{p} from {s.values[0]:g} to {s.values[-1]:g}, {s.values.size} values"
        if s.fixed:
            head = ", ".join(f"{k} = {v:g}" for k, v in s.fixed.items()) + ": " + head
        lines.append(head)
        lines.append(f"  steady states per value: {count.min()} to {count.max()}; "
                     f"{s.n_branches} branches in {len(s.curves())} curves")
        lines.append(f"  folds: {len(s.folds)}")
        for f in s.folds:
            lines.append(f"    {p} = {f.value:.10g}  a1 = {f.a1:.6g}  a2 = {f.a2:.6g}  "
                         f"branches {f.branches[0]}, {f.branches[1]} (exist {'above' if f.side > 0 else 'below'})"
                         + ("" if f.converged else "  [not refined]"))
        lines.append(f"  stability changes: {len(s.changes)}")
        for c in s.changes:
            if c.kind == "fold":
                what = f"stable branch {c.branch} meets unstable branch {c.other}"
            else:
                what = (f"branch {c.branch}: {'stable' if c.stable_before else 'unstable'} -> "
                        f"{'stable' if c.stable_after else 'unstable'}")
            lines.append(f"    {p} = {c.value:.10g}  {c.kind:<12}  a1 = {c.a1:.6g}  a2 = {c.a2:.6g}  {what}")
    return "\n".join(lines)


def map_summary(m: CountMap) -> str:
    lines = [f"{m.x} from {m.x_values[0]:g} to {m.x_values[-1]:g} ({m.x_values.size}) x "
             f"{m.y} from {m.y_values[0]:g} to {m.y_values[-1]:g} ({m.y_values.size})"]
    for n, k in zip(*np.unique(m.count, return_counts=True)):
        lines.append(f"  {int(n)} steady states: {int(k)} grid points")
    for n, k in zip(*np.unique(m.stable, return_counts=True)):
        lines.append(f"  {int(n)} stable: {int(k)} grid points")
    return "\n".join(lines)


def write_hdf5(path, layout, scene=None, command: str | None = None) -> None:
    """Write ``(scales, arrays, attrs)`` from :func:`sweep_layout` or :func:`map_layout` atomically.

    With a family the root attribute of the family parameter is the scene's value;
    the members' values are the family coordinate.
    """
    from . import io_hdf5
    scales, arrays, attrs = layout
    with io_hdf5.atomic_file(path) as f:
        io_hdf5.set_attrs(f, io_hdf5.standard_attrs(scene, command))
        io_hdf5.set_attrs(f, attrs)
        for name, data in scales.items():
            io_hdf5.add_scale(f, name, data)
        for name, data, dims, a in arrays:
            io_hdf5.add_array(f, name, data, dims=dims, attrs=a)
