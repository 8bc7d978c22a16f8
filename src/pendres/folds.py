"""Folds and stability changes along a sweep: located by bisection, polished by Newton.

* every **fold** (saddle-node): a bisection on the number of roots brackets it,
  Newton's method on the extended system ``f(u; p) = 0, det J(u; p) = 0``
  (u the model's Cartesian state, p the swept parameter) polishes it;
* where the stability changes along a branch and of which kind:
  ``fold`` (a real eigenvalue through zero where two branches meet),
  ``hopf`` (a complex pair through the imaginary axis, no fold),
  ``branch-point`` (det J changes sign without a fold);
* every **Hopf point** polished by Newton on ``f = 0, Re lambda_c = 0`` with its first
  Lyapunov coefficient (:func:`refine_hopf`, :func:`hopf_points`).

The functions take the slow-flow model (:mod:`pendres.models`), ``flow_at(p)``, the
model's flow at an array of values of the swept parameter, and ``solve_at(p, seeds)``, its
steady states there (:func:`pendres.sweeps.solve_at`): ``seeds`` (M, J, n) are states at
nearby values that a solver not certified complete (``Model.complete`` False: the second
orders) continues to ``p``. Every bisection seeds its midpoints with the states at its
bracket's two ends, so that what it counts is the model's own steady states, not only
those its solver finds unaided (a second order's states continued from the first order
end at the *first* order's folds). They are pure.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .kinds import CHANGE_KINDS, HOPF_KINDS, LABELS  # noqa: F401  (the kinds this module produces)
from .models.base import cartesian, polar
from . import normal_form

#: Bisection steps that bracket a fold or a stability change before it is polished.
BISECTION_STEPS = 24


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
    other: int              # fold: the unstable branch met there; branch point: the branch
                            # born there; else -1
    refined: bool           # located by bisection (hopf, branch-point) or Newton (fold)


@dataclass(frozen=True)
class BranchPoint:
    """A branch point (AUTO's BP): a branch is born at a state of another, which goes on
    through it -- a pitchfork (symmetry breaking) whose mirror image is not listed, e.g.
    the swing leaving a2 = 0 in the internal-1:2 model. An eigenvalue of the parent
    crosses zero there without a fold."""

    value: float            # swept parameter at the branch point
    a1: float               # the state there (the parent's; the child's limit)
    a2: float
    theta1: float
    theta2: float
    parent: int             # the branch that goes on through the point
    child: int              # the branch that starts (or ends) there
    side: int               # +1: the child exists for values above `value`, -1: below
    interval: int           # between values[interval] and values[interval + 1]
    converged: bool         # bisection on the sign of det J along the parent reached rounding
    residual: float         # max |f| at the reported point

    @property
    def label(self) -> str:
        return LABELS["branch-point"]


def fold_end(fold: Fold, increasing: bool) -> str:
    """Which end (in grid order) of its two branches a fold sits at."""
    return "start" if (fold.side > 0) == increasing else "stop"



# --------------------------------------------------------------------------- folds

def determinant(states) -> np.ndarray:
    """det J at every root (product of the eigenvalues), NaN where there is no root."""
    ev = np.asarray(states.eigenvalues)
    return np.prod(ev, axis=-1).real


@dataclass(frozen=True)
class View:
    """Solver arrays gathered onto the connection slots of :func:`expand_slots`."""

    a1: np.ndarray
    a2: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    stable: np.ndarray
    marginal: np.ndarray
    eigenvalues: np.ndarray


def gather(states, slot) -> View:
    """The solver's (N, K) arrays gathered onto the connection slots ``slot`` (N, K2)."""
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
    return View(**out)


def _cartesian(states, index) -> np.ndarray:
    pol = np.stack([np.asarray(getattr(states, n))[index] for n in ("a1", "theta1", "a2", "theta2")], -1)
    return cartesian(pol)


def extended_newton(model, flow_at, u, p, pscale, iterations=30):
    """Newton on f(u; p) = 0, det J(u; p) = 0 for M points at once.

    u (M, n) states of ``model``, p (M,) values of the swept parameter, ``flow_at(p)``
    the model's flow there. Returns (u, p, converged, residual).
    """
    u = np.array(u, float)
    p = np.array(p, float)
    m = p.size
    converged = np.zeros(m, dtype=bool)
    if m == 0:
        return u, p, converged, np.zeros(0)
    n = u.shape[1]
    eye = np.eye(n)

    def fg(uu, pp):
        flow = flow_at(pp)
        return model.rhs(uu, flow), np.linalg.det(model.jacobian(uu, flow))

    for _ in range(iterations):
        flow = flow_at(p)
        f = model.rhs(u, flow)
        jac = model.jacobian(u, flow)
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
    residual = np.max(np.abs(model.rhs(u, flow_at(p))), axis=1)
    return u, p, converged, residual


def seeds_of(*parts) -> np.ndarray:
    """Cartesian states (M, J_i, n) (or (M, n): one each) joined into seeds (M, sum J_i, n)."""
    parts = [np.asarray(p, float) for p in parts]
    return np.concatenate([p[:, None] if p.ndim == 2 else p for p in parts], axis=1)


def bisect(solve_at, lo, hi, keep_lo, steps: int = BISECTION_STEPS, ends=None):
    """Vectorised bisection: ``keep_lo(states)`` says whether each midpoint is like lo, like hi.

    ``ends``: (states at lo, states at hi), Cartesian (M, J, n) NaN padded: each midpoint's
    solve is seeded with the states at the bracket's current ends, and a midpoint's states
    become those of the end it replaces (module doc). Returns (lo, hi, ends at lo and hi
    (None without ``ends``))."""
    lo, hi = np.array(lo, float), np.array(hi, float)
    active = np.ones(lo.size, dtype=bool)
    y_lo, y_hi = (None, None) if ends is None else (np.asarray(e, float) for e in ends)
    for _ in range(steps):
        if not active.any():
            break
        mid = 0.5 * (lo + hi)
        states = solve_at(mid, None if ends is None else seeds_of(y_lo, y_hi))
        like_lo, like_hi = keep_lo(states)
        lo = np.where(active & like_lo, mid, lo)
        hi = np.where(active & like_hi, mid, hi)
        if ends is not None:
            y = states.cartesian
            y_lo, y_hi = (_replace_rows(e, y, active & like) for e, like in ((y_lo, like_lo), (y_hi, like_hi)))
        active &= like_lo | like_hi
    return lo, hi, (None if ends is None else (y_lo, y_hi))


def _replace_rows(old, new, which):
    """``old`` (M, J, n) with the rows ``which`` replaced by those of ``new`` (M, K, n)."""
    k = max(old.shape[1], new.shape[1])
    pad = [np.pad(a, ((0, 0), (0, k - a.shape[1]), (0, 0)), constant_values=np.nan) for a in (old, new)]
    return np.where(which[:, None, None], pad[1], pad[0])


def refine_folds(model, flow_at, values, states, view, slot_map, label, pairs, solve_at):
    """Fold objects for the (interval, side, slot, slot) pairs found by :func:`pendres.branches.connect`."""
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

    def keep_lo(st):
        c = np.asarray(st.count)
        return c == n_in, c == n_in - 2

    far = np.where(on_grid, idx, other)
    ends = (states.cartesian[idx], states.cartesian[far])
    p_in, _, ends = bisect(solve_at, values[idx], values[far], keep_lo, ends=ends)
    near = ends[0]              # the states at p_in, the last value with the pair
    rows = np.arange(len(pairs))
    ok = np.sum(np.isfinite(near[..., 0]), axis=1) == n_in
    u_pair = np.where(ok[:, None, None],
                      np.stack([near[rows, orig], near[rows, orig2]], 1),
                      np.stack([_cartesian(view, (idx, slot)), _cartesian(view, (idx, slot2))], 1))
    guess = u_pair.mean(axis=1)
    p_guess = np.where(ok, p_in, values[idx])
    u, p, conv, res = extended_newton(model, flow_at, guess, p_guess, pscale)
    lo = np.minimum(values[idx], values[other])
    hi = np.maximum(values[idx], values[other])
    spread = np.linalg.norm(u_pair[:, 0] - u_pair[:, 1], axis=1)
    amp = np.linalg.norm(guess, axis=1)
    step = hi - lo
    # inside its interval, to the fold's own precision: next to a fold the refined grid gets
    # within ~1e-13 of it (beside_folds), and a grid value there that a continued solver
    # (order 2) sees on the wrong side can put the fold a rounding-level step outside
    slack = 1e-9 * step + 1e-11 * pscale
    conv &= (p >= lo - slack) & (p <= hi + slack)
    conv &= np.linalg.norm(u - guess, axis=1) <= 10 * spread + 1e-6 * amp
    conv &= np.isfinite(p) & np.all(np.isfinite(u), axis=1)
    u = np.where(conv[:, None], u, guess)
    p = np.where(conv, p, p_guess)
    if not conv.all():
        res = np.where(conv, res, np.max(np.abs(model.rhs(u, flow_at(p))), axis=1))
    pol = polar(u)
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


# --------------------------------------------------------------------------- branch points

#: Bisection steps on det J along the parent of a branch point: from an interval of the
#: refined grid (>= 2^-10 of a grid step) to rounding.
BRANCH_POINT_STEPS = 60


def refine_branch_points(model, flow_at, values, states, slot_map, label, births, solve_at):
    """BranchPoint objects for the births ``(i, side, k_parent, k_child)`` of
    :func:`pendres.branches.connect` (connection slots).

    det J changes sign along the parent at a branch point (a simple real eigenvalue
    through zero), so a bisection on that sign locates it to rounding. The parent at a
    midpoint is the state nearest to the mean of its states at the bracket's ends: it
    moves like the distance from the point, the child like its square root, so the two
    are told apart down to the last bracket. A birth along which det J of the parent
    keeps its sign is no branch point (a root leaving the solver's domain): it is left out.
    """
    if not births:
        return ()
    births = list(births)
    i = np.array([b[0] for b in births])
    side = np.array([b[1] for b in births])
    parent_slot = np.array([b[2] for b in births])
    child_slot = np.array([b[3] for b in births])
    at = i + side                                  # where the child is
    other = i + 1 - side
    rows_ = np.arange(len(births))
    k_parent = slot_map[at, parent_slot]           # solver slot of the parent beside the child
    lo_v, hi_v = values[other].astype(float), values[at].astype(float)   # lo: no child
    u_lo = _cartesian(states, (other, _parent_on_other(states, at, other, k_parent)))
    u_hi = _cartesian(states, (at, k_parent))
    det_lo = np.sign(_det(model, flow_at, u_lo, lo_v))
    det_hi = np.sign(_det(model, flow_at, u_hi, hi_v))
    real = (det_lo != det_hi) & (det_lo != 0) & (det_hi != 0)
    active = real.copy()
    for _ in range(BRANCH_POINT_STEPS):
        mid = 0.5 * (lo_v + hi_v)
        st = solve_at(mid, seeds_of(u_lo, u_hi))
        a = np.stack([np.asarray(getattr(st, n), float) for n in ("a1", "theta1", "a2", "theta2")], -1)
        u = cartesian(a)                                                   # (M, K, n)
        d = np.linalg.norm(u - 0.5 * (u_lo + u_hi)[:, None], axis=-1)
        d = np.where(np.isfinite(d), d, np.inf)
        k = np.argmin(d, axis=1)
        um = u[rows_, k]
        ok = np.isfinite(d[rows_, k]) & active
        sm = np.sign(_det(model, flow_at, np.where(ok[:, None], um, u_lo), mid))
        like_lo = ok & (sm == det_lo)
        like_hi = ok & (sm == det_hi)
        lo_v, u_lo = np.where(like_lo, mid, lo_v), np.where(like_lo[:, None], um, u_lo)
        hi_v, u_hi = np.where(like_hi, mid, hi_v), np.where(like_hi[:, None], um, u_hi)
        active &= like_lo | like_hi          # a midpoint like neither: the bracket so far
    value = 0.5 * (lo_v + hi_v)
    u = 0.5 * (u_lo + u_hi)
    span = np.abs(values[i + 1] - values[i])
    converged = active & (np.abs(hi_v - lo_v) <= 1e-12 * np.maximum(span, np.abs(value)))
    residual = np.max(np.abs(model.rhs(u, flow_at(value))), axis=1)
    pol = polar(u)
    direction = np.sign(values[-1] - values[0]) or 1.0
    out = []
    for j in np.flatnonzero(real):
        out.append(BranchPoint(value=float(value[j]), a1=float(pol[j, 0]), a2=float(pol[j, 2]),
                               theta1=float(pol[j, 1]), theta2=float(pol[j, 3]),
                               parent=int(label[at[j], parent_slot[j]]),
                               child=int(label[at[j], child_slot[j]]),
                               side=int(direction if side[j] == 1 else -direction),
                               interval=int(i[j]), converged=bool(converged[j]),
                               residual=float(residual[j])))
    return tuple(out)


def _parent_on_other(states, at, other, k_at):
    """Solver slot of the parent at the value without the child: the root nearest to it."""
    u_at = _cartesian(states, (at, k_at))
    a = np.stack([np.asarray(getattr(states, n), float)[other] for n in ("a1", "theta1", "a2", "theta2")], -1)
    d = np.linalg.norm(cartesian(a) - u_at[:, None], axis=-1)
    return np.argmin(np.where(np.isfinite(d), d, np.inf), axis=1)


def _det(model, flow_at, u, p):
    return np.linalg.det(model.jacobian(u, flow_at(np.asarray(p, float))))


# --------------------------------------------------------------------------- beside the folds

#: Bisection steps that bracket a stability change between a fold and the grid value next to it
#: (a Hopf point 2e-7 from a fold in an interval of 1e-3: 2^-40 of it is 1e-15).
BESIDE_STEPS = 40


def beside_folds(model, flow_at, values, view, pairs, folds, solve_at) -> np.ndarray:
    """Values to add to the grid where a stability change lies between a fold and the
    grid value next to it, on the side where its two branches exist.

    The grid cannot show such a change (on fig4, Hopf points 2e-7 from the folds at
    sigma1 = 0.1116, 0.1175: no grid value falls between them), but the fold can: there one
    eigenvalue is zero and the two branches share the other n - 1, so next to the fold one
    of them is stable exactly when those n - 1 have Re < 0. If the number of stable states
    of the pair at the grid value differs, the stability changed in between. Bisection on
    the pair (the two states nearest the fold, with the solver's stability) brackets the
    change nearest the fold; the bracket's two values are returned (sorted, unique), so
    that on the grid with them the change lies in an interval of its own and is located,
    classified and refined as any other.
    """
    if not folds:
        return np.zeros(0)
    idx = np.array([i + side for i, side, _, _ in pairs])
    k0 = np.array([k for _, _, k, _ in pairs])
    k1 = np.array([k for _, _, _, k in pairs])
    p_f = np.array([f.value for f in folds])
    u_f = cartesian(np.array([[f.a1, f.theta1, f.a2, f.theta2] for f in folds]))
    lam = np.linalg.eigvals(model.jacobian(u_f, flow_at(p_f)))
    critical = np.argmin(np.abs(lam), axis=1)
    others = np.where(np.arange(lam.shape[1])[None] == critical[:, None], -np.inf, lam.real)
    near_fold = np.all(others < 0, axis=1).astype(int)          # stable states of the pair there
    at_end = view.stable[idx, k0].astype(int) + view.stable[idx, k1].astype(int)
    gap = np.flatnonzero((at_end != near_fold) & np.array([f.converged for f in folds]))
    if gap.size == 0:
        return np.zeros(0)
    end_value = values[idx[gap]]
    rows = np.arange(gap.size)[:, None]

    def keep_lo(st):
        a = np.stack([np.asarray(getattr(st, n), float) for n in ("a1", "theta1", "a2", "theta2")], -1)
        d = np.linalg.norm(cartesian(a) - u_f[gap, None], axis=-1)      # (M, K)
        d = np.where(np.isfinite(d), d, np.inf)
        two = np.argsort(d, axis=1)[:, :2]
        ok = np.all(np.isfinite(d[rows, two]), axis=1)
        n_stable = np.sum(np.asarray(st.stable, bool)[rows, two], axis=1)
        return ok & (n_stable == at_end[gap]), ok & (n_stable == near_fold[gap])

    pair = seeds_of(_cartesian(view, (idx[gap], k0[gap])), _cartesian(view, (idx[gap], k1[gap])))
    lo, hi, _ = bisect(solve_at, end_value, p_f[gap], keep_lo, steps=BESIDE_STEPS,
                       ends=(pair, u_f[gap][:, None]))
    out = []
    for a, b, e, f in zip(lo, hi, end_value, p_f[gap]):
        inside = [v for v in (a, b) if min(e, f) < v < max(e, f)]
        out += inside or [0.5 * (a + b)]     # no midpoint like either end: a start for the next pass
    return np.unique(np.array(out, float))


# --------------------------------------------------------------------------- stability changes

def stability_changes(values, view, slot_map, label, connection, folds, flow_at, solve_at,
                      branch_points=()):
    """Every StabilityChange along the branches ``label`` (and at the folds), sorted by value.

    A change of kind ``branch-point`` at one of ``branch_points`` (same parent, same
    interval) takes its refined place and names its child as ``other``."""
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
        rows = np.arange(ii.size)

        def keep_lo(st):
            c = np.asarray(st.count)
            ok = (c == n_at) & same_slot
            s = np.asarray(st.stable, bool)[rows, orig]
            return ok & (s == st_lo), ok & (s != st_lo)

        ends = tuple(_cartesian(view, (r[:, None], np.arange(view.a1.shape[1])[None])) for r in (ii, ii + 1))
        lo, hi, ends = bisect(solve_at, values[ii], values[ii + 1], keep_lo, ends=ends)
        mid = 0.5 * (lo + hi)
        near = solve_at(lo, seeds_of(*ends))
        okn = (np.asarray(near.count) == n_at) & same_slot
        a1 = np.where(okn, np.asarray(near.a1)[rows, orig], view.a1[ii, kk])
        a2 = np.where(okn, np.asarray(near.a2)[rows, orig], view.a2[ii, kk])
        at_bp = {(bp.parent, bp.interval): bp for bp in branch_points}
        for j in range(ii.size):
            before, after = bool(stable[ii[j], kk[j]]), bool(stable[ii[j] + 1, k2[j]])
            if not increasing:
                before, after = after, before
            change = StabilityChange(value=float(mid[j]), a1=float(a1[j]), a2=float(a2[j]),
                                     branch=int(label[ii[j], kk[j]]), kind=str(kinds[j]),
                                     stable_before=before, stable_after=after, other=-1,
                                     refined=bool(okn[j]))
            bp = at_bp.get((change.branch, int(ii[j])))
            if bp is not None and change.kind == "branch-point":
                change = replace(change, value=bp.value, a1=bp.a1, a2=bp.a2, other=bp.child,
                                 refined=bp.converged)
            changes.append(change)
    ends = _branch_stability_at_ends(label, stable)
    increasing = values[-1] > values[0]
    for fold in folds:
        b0, b1 = fold.branches
        end = fold_end(fold, increasing)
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

# --------------------------------------------------------------------------- Hopf points
#
# Hopf points of a one-parameter vector field: refinement and criticality.
#
# A Hopf point (y*, q*) of ``y' = f(y, q)`` is an equilibrium whose Jacobian has a
# pair of purely imaginary eigenvalues ``+-i omega``. It is refined by Newton on the
# n + 1 equations
#
#     f(y, q) = 0,        Re lambda_c(J(y, q)) = 0,
#
# where lambda_c is the eigenvalue of the complex pair nearest to the imaginary
# axis. Re lambda_c is used rather than the Hurwitz determinant Delta_{n-1} (for
# n = 4: G1 G2 G3 - G3^2 - G1^2 G4, ``stability.characteristic_coefficients``):
# both vanish at a Hopf point, but Delta_{n-1} also vanishes at a neutral saddle
# (lambda = +-kappa real), where Re lambda_c does not. The last row and the q column
# of the Newton matrix are central differences; f and J are exact, so the
# iteration converges to rounding (``residual`` reports max |f| at the result).
#
# Criticality: the first Lyapunov coefficient l1 (Kuznetsov's formula,
# ``pendres.normal_form.first_lyapunov``); l1 < 0 supercritical (a stable small
# cycle is born on the side where the equilibrium is unstable), l1 > 0
# subcritical. With the transversality ``mu' = d Re lambda_c / dq`` along the
# equilibrium branch, the normal form predicts the small cycle's radius
# ``r^2 = -mu' (q - q*) / (omega l1)`` (Kuznetsov's normalisation <v, v> = 1 of the
# critical eigenvector), i.e. a mean squared deviation from the mean state of 2 r^2.


@dataclass(frozen=True)
class HopfPoint:
    """A refined Hopf point."""

    q: float                    # the parameter value
    y: np.ndarray               # (n,) the equilibrium
    omega: float                # > 0, the imaginary part of the critical pair
    eigenvector: np.ndarray     # (n,) complex, J v = i omega v, <v, v> = 1
    transversality: float       # d Re lambda_c / dq along the equilibrium branch
    lyapunov: float             # first Lyapunov coefficient l1 (NaN when not computed)
    converged: bool
    residual: float             # max |f(y, q)| and |Re lambda_c| at the result

    @property
    def kind(self) -> str:
        if not np.isfinite(self.lyapunov):
            return "unknown"
        return "supercritical" if self.lyapunov < 0 else "subcritical" if self.lyapunov > 0 else "degenerate"

    @property
    def period(self) -> float:
        return 2 * np.pi / self.omega

    def radius_squared(self, q) -> np.ndarray:
        """Normal-form prediction of the small cycle's r^2 at q (negative: no cycle there)."""
        return -self.transversality * (np.asarray(q, float) - self.q) / (self.omega * self.lyapunov)

    def side(self) -> int:
        """+1 if the small cycles exist for q > q*, -1 for q < q*."""
        return int(np.sign(-self.transversality / (self.omega * self.lyapunov)))


def critical_pair(J) -> complex:
    """The eigenvalue with Im > 0 nearest to the imaginary axis, of J (n, n)."""
    return _pick_critical(np.linalg.eigvals(J))


def _pick_critical(lam) -> complex:
    cplx = lam[lam.imag > 1e-14 * max(1.0, np.max(np.abs(lam)))]
    if cplx.size == 0:
        return complex(np.nan, np.nan)
    return complex(cplx[np.argmin(np.abs(cplx.real))])


def _critical_real(Js) -> np.ndarray:
    """Re of :func:`critical_pair` of each of the matrices Js (k, n, n), in one eigenvalue call
    (LAPACK's geev on each matrix as one by one: the same values)."""
    lam = np.linalg.eigvals(Js)
    big = np.maximum(1.0, np.max(np.abs(lam), axis=1))
    mask = lam.imag > 1e-14 * big[:, None]
    k = np.argmin(np.where(mask, np.abs(lam.real), np.inf), axis=1)
    return np.where(np.any(mask, axis=1), lam[np.arange(lam.shape[0]), k].real, np.nan)


def _equilibrium(f, J, y, q, iterations=20):
    y = np.array(y, float)
    for _ in range(iterations):
        d = np.linalg.solve(J(y, q), -f(y, q))
        y = y + d
        if np.max(np.abs(d)) <= 1e-15 * max(1.0, np.max(np.abs(y))):
            break
    return y


def refine_hopf(f, J, y0, q0, *, lyapunov=True, iterations=30, dq=None) -> HopfPoint:
    """Newton on (f = 0, Re lambda_c = 0) from the guess (y0, q0); see the module doc.

    ``f`` and ``J`` are vectorised over leading axes of y (as the cycle fields are): the
    shifted states of the differences are evaluated as one stack, their eigenvalues in one
    call."""
    y, q = np.array(y0, float), float(q0)
    n = y.size
    ys = max(1.0, float(np.max(np.abs(y))))
    converged = False
    for _ in range(iterations):
        eps_q = dq or 1e-6 * max(abs(q), 1e-2)
        # y, then y + e_i and y - e_i (e_i = 1e-6 ys along axis i) for each i
        shifts = np.zeros((2 * n + 1, n))
        for i in range(n):
            shifts[1 + 2 * i, i] = 1e-6 * ys
            shifts[2 + 2 * i, i] = -1e-6 * ys
        Js = np.concatenate([J(y + shifts, q), J(y, q + eps_q)[None], J(y, q - eps_q)[None]])
        crit = _critical_real(Js)
        Jy = Js[0]
        g = np.concatenate([f(y, q), [crit[0]]])
        A = np.zeros((n + 1, n + 1))
        A[:n, :n] = Jy
        A[:n, n] = (f(y, q + eps_q) - f(y, q - eps_q)) / (2 * eps_q)
        A[n, n] = (crit[2 * n + 1] - crit[2 * n + 2]) / (2 * eps_q)
        for i in range(n):
            A[n, i] = (crit[1 + 2 * i] - crit[2 + 2 * i]) / (2e-6 * ys)
        d = np.linalg.solve(A, -g)
        y, q = y + d[:n], q + d[n]
        if not np.all(np.isfinite(d)):
            break
        if np.max(np.abs(d[:n])) <= 4e-16 * ys and abs(d[n]) <= 4e-16 * max(1.0, abs(q)):
            converged = True
            break
    Jy = J(y, q)
    lam_c = critical_pair(Jy)
    residual = float(max(np.max(np.abs(f(y, q))), abs(lam_c.real)))
    converged = converged or residual <= 1e-13 * max(1.0, float(np.max(np.abs(Jy))))
    omega = float(lam_c.imag)
    lam, vec = np.linalg.eig(Jy)
    v = vec[:, np.argmin(np.abs(lam - 1j * omega))]
    v = v / np.sqrt(np.vdot(v, v).real)
    # transversality along the equilibrium branch
    h = dq or 1e-5 * max(abs(q), 1e-2)
    mu = [critical_pair(J(_equilibrium(f, J, y, q + s * h), q + s * h)).real for s in (1, -1)]
    trans = (mu[0] - mu[1]) / (2 * h)
    l1 = np.nan
    if lyapunov:
        l1 = float(normal_form.first_lyapunov(lambda z: f(z, q), y, J=Jy, vectorised=True))
    return HopfPoint(q=q, y=y, omega=omega, eigenvector=v, transversality=float(trans),
                lyapunov=l1, converged=bool(converged), residual=residual)
