"""Branches: connect the steady states at neighbouring grid values (pure, on (N, K) arrays).

Why the connection is simple: the steady states are the real roots y = a2^2 of
one polynomial eliminated from (48)-(49) (a1^2 follows from y), and the solver
returns them sorted by a2. Real roots of a polynomial keep their order while the
parameter moves and appear or vanish only in adjacent pairs, at double roots
(folds). So between two grid values with the same number of roots slot k
continues slot k; where the number changes, an alignment (dynamic programming
over the sorted lists, deletions in adjacent pairs) finds which pair vanished.

Inputs are arrays of shape (N, K): N grid values, K root slots per value (NaN
where there is no root). Nothing here knows which model produced the roots.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: which no fold explains (e.g. one leaving the solver's domain); large, so that
#: pairs are always preferred.
_SINGLE_PENALTY = 1.0e3

#: Cost of a lone root born at (or ending on) another root that continues: a branch point
#: (a pitchfork whose mirror image is not listed, e.g. the swing leaving a2 = 0 in the
#: internal-1:2 model). Above any squared distance of normalised amplitudes (<= 2), so a
#: pair (a fold) is preferred where the count changes by two; far below a lone end.
_BIRTH_PENALTY = 10.0

#: Identity matching of an interval is re-examined when one root moves more than this
#: many times its move on the neighbouring intervals (smooth curves: <= ~1, the square
#: root behaviour next to a fold: <= 2.5).
_JUMP_RATIO = 8.0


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
    #: lone roots born at a root that continues (branch points): ``(i, side, k_parent,
    #: k_child)``, the child in slot k_child at value i + side, not at the other value, the
    #: parent in slot k_parent at that same value
    births: tuple[tuple[int, int, int, int], ...] = ()


def align(r: np.ndarray, s: np.ndarray):
    """Optimal order-preserving alignment of sorted root lists r (n, 2) and s (m, 2).

    Operations: match r[a] with s[b] (cost: squared distance), drop the adjacent
    pair r[a], r[a+1] or s[b], s[b+1] (cost: their squared distance, small near the
    fold where they meet), match one root with two adjacent ones, of which the other
    is born there (a branch point: its squared distance to the parent plus
    _BIRTH_PENALTY), or drop one root alone (a large penalty). Squared
    distances, because with plain ones the triangle inequality makes "drop both
    pairs" tie with "match" wherever two roots meet at a root listed twice (a fold
    on the grid) or at the last grid value before a fold. Returns (matches,
    pairs_r, pairs_s, singles_r, singles_s, births_r, births_s); a birth is
    (parent, child), both indices into the list that has the child, the parent
    matched.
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
            if a and b >= 2:      # r[a-1] goes on as s[b-2] (6) or s[b-1] (7), the other is born
                d2, d1 = dist(r[a - 1], s[b - 2]), dist(r[a - 1], s[b - 1])
                options.append((cost[a - 1, b - 2] + d2 + d1 + _BIRTH_PENALTY, 6 if d2 <= d1 else 7))
            if b and a >= 2:      # the same with the child in r (it ends at the parent)
                d2, d1 = dist(r[a - 2], s[b - 1]), dist(r[a - 1], s[b - 1])
                options.append((cost[a - 2, b - 1] + d2 + d1 + _BIRTH_PENALTY, 8 if d2 <= d1 else 9))
            cost[a, b], move[a, b] = min(options)
    matches, pr, ps, sr, ss, br, bs = [], [], [], [], [], [], []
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
        elif how == 5:
            ss.append(b - 1); b -= 1
        elif how in (6, 7):
            parent, child = (b - 2, b - 1) if how == 6 else (b - 1, b - 2)
            matches.append((a - 1, parent)); bs.append((parent, child)); a -= 1; b -= 2
        else:
            parent, child = (a - 2, a - 1) if how == 8 else (a - 1, a - 2)
            matches.append((parent, b - 1)); br.append((parent, child)); a -= 2; b -= 1
    matches.sort()
    return matches, pr[::-1], ps[::-1], sr[::-1], ss[::-1], br[::-1], bs[::-1]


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

    pairs, singles, births = [], [], []
    for i in examine:
        here, there = slots[present[i]], slots[present[i + 1]]
        matches, pr, ps, sr, ss, br, bs = align(x[i, here], x[i + 1, there])
        next_slot[i] = -1
        for p, q in matches:
            next_slot[i, here[p]] = there[q]
        pairs += [(int(i), 0, int(here[p]), int(here[p + 1])) for p in pr]
        pairs += [(int(i), 1, int(there[q]), int(there[q + 1])) for q in ps]
        singles += [(int(i), 0, int(here[p])) for p in sr] + [(int(i), 1, int(there[q])) for q in ss]
        births += [(int(i), 0, int(here[p]), int(here[c])) for p, c in br]
        births += [(int(i), 1, int(there[p]), int(there[c])) for p, c in bs]
    return Connection(next_slot, tuple(pairs), tuple(singles), tuple(births))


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
    # inside the grid a fold on a grid value has the pair on one side only: counts c + 1, c,
    # c - 1 (a lone root born at a branch point gives c, c + 1, c + 1: no double root)
    between = np.ones_like(odd)
    between[1:-1] = (count[:-2] - count[1:-1]) * (count[1:-1] - count[2:]) == 1
    rows = np.flatnonzero(~odd & neighbour_odd & between & (count > 0))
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
