"""Adaptive refinement of a sweep's grid where the steady states change character.

A sweep connects the roots at neighbouring grid values; that is only safe where
the grid resolves what happens between them. On a coarse grid two folds can fall
into one interval (the count of states is the same at both ends, or it changes by
two although four roots took part), a root can move so far that it is matched with
the wrong neighbour, and a stability change can be attributed to the wrong branch.
The fold and Hopf lists then depend on the grid and even on the sweep's direction.

:func:`refine_values` inserts midpoints into every interval that is not resolved,
level by level (all flagged intervals of a level in one vectorised solver call),
until every interval is resolved or ``max_depth`` halvings are spent. An interval
is *unresolved* when

* the number of states differs at its ends (a fold inside), or
* the number of stable states differs (a fold or a Hopf point inside), or
* with equal counts, some root moves by more than ``move_tol`` in amplitudes
  normalised by the sweep's largest a1 and a2 (a fast move: the neighbourhood of a
  fold, or two events that cancel in the count).

Midpoints are exact binary fractions of the interval, so a sweep run in the other
direction inserts the same points, and the refined grid (and so every fold and
stability change found on it) does not depend on the direction. Near a fold the
roots move like the square root of the distance, so the move criterion keeps a
fold's interval flagged down to ``max_depth``: each fold costs at most about
``2 max_depth`` extra solves.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Callable

import numpy as np

from .models.base import join_notes

#: Halvings of an interval of the requested grid at most.
MAX_DEPTH = 10

#: Largest normalised move of a root across an interval that counts as resolved.
MOVE_TOL = 0.03


def _concat(parts):
    """Join SteadyStates-like records along axis 0, padding the slot axis to the widest."""
    first = parts[0]
    k = max(np.shape(p.a1)[1] for p in parts)
    out = {}
    for f in fields(first):
        if getattr(first, f.name) is None or isinstance(getattr(first, f.name), str):
            continue   # the optional second-order fields where absent, the note
        arrays = []
        for p in parts:
            a = np.asarray(getattr(p, f.name))
            if a.ndim > 1 and a.shape[1] < k:
                pad = [(0, 0)] * a.ndim
                pad[1] = (0, k - a.shape[1])
                fill = False if a.dtype == bool else (np.nan if a.dtype.kind in "fc" else 0)
                a = np.pad(a, pad, constant_values=fill)
            arrays.append(a)
        out[f.name] = np.concatenate(arrays, axis=0)
    notes = join_notes(getattr(p, "note", "") for p in parts)
    return type(first)(**out, **({"note": notes} if notes else {}))


def _take(states, index):
    return states.take(index)


def unresolved(states, scales=None, move_tol: float = MOVE_TOL) -> np.ndarray:
    """(N-1,) bool: which intervals between consecutive rows of ``states`` are unresolved."""
    count = np.asarray(states.count)
    n_stable = np.sum(np.asarray(states.stable, bool), axis=-1)
    a1, a2 = np.asarray(states.a1, float), np.asarray(states.a2, float)
    if scales is None:
        scales = _scales(a1, a2)
    s1, s2 = scales
    flag = (count[1:] != count[:-1]) | (n_stable[1:] != n_stable[:-1])
    with np.errstate(invalid="ignore"):
        move = np.hypot((a1[1:] - a1[:-1]) / s1, (a2[1:] - a2[:-1]) / s2)
    move = np.where(np.isfinite(move), move, 0.0).max(axis=-1) if move.size else np.zeros(flag.shape)
    return flag | (move > move_tol)


def _scales(a1, a2):
    def scale(a):
        v = np.nanmax(np.abs(a)) if np.any(np.isfinite(a)) else 0.0
        return float(v) if v > 0 else 1.0
    return scale(a1), scale(a2)


def refine_values(values, states, solve: Callable, *, max_depth: int = MAX_DEPTH,
                  move_tol: float = MOVE_TOL, max_points: int | None = None):
    """The grid ``values`` (N,) with midpoints inserted where it is unresolved.

    ``states`` are the solver's results at ``values`` (shape (N, K)); ``solve(v, seeds)``
    returns them for a 1-D array of values, ``seeds`` (M, J, n) the Cartesian states at the
    two ends of each midpoint's interval (for a solver that continues them, e.g. a second
    order's, :func:`pendres.sweeps.solve_at`; a complete one ignores them). Returns
    ``(values, states)`` on the
    refined grid, in the order of the input (increasing or decreasing).
    ``max_points`` bounds the inserted points (default 20 N + 2000).
    """
    values = np.asarray(values, float)
    if values.size < 2:
        return values, states
    budget = 20 * values.size + 2000 if max_points is None else int(max_points)
    # work in increasing order so both directions make the same choices
    flip = values[-1] < values[0]
    v = values[::-1] if flip else values
    st = _take(states, np.arange(values.size)[::-1]) if flip else states
    scales = _scales(np.asarray(st.a1, float), np.asarray(st.a2, float))
    span = v[-1] - v[0]
    for _ in range(max_depth):
        bad = np.flatnonzero(unresolved(st, scales, move_tol) & (np.diff(v) > span * 2.0 ** -40))
        if bad.size == 0 or budget <= 0:
            break
        bad = bad[:budget]
        mid = 0.5 * (v[bad] + v[bad + 1])
        y = st.cartesian
        new = solve(mid, np.concatenate([y[bad], y[bad + 1]], axis=1))
        budget -= mid.size
        v = np.concatenate([v, mid])
        st = _concat([st, new])
        order = np.argsort(v, kind="stable")
        v = v[order]
        st = _take(st, order)
    if flip:
        idx = np.arange(v.size)[::-1]
        return v[idx], _take(st, idx)
    return v, st
