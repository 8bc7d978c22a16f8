"""What every second-order model shares: states continued from the first order, the guard.

A second-order slow flow is the first-order one plus the terms of the next nonzero order of
the solvability conditions, ``rhs = rhs1 + lam * rhs2`` with ``lam = 1`` (a model's
``rhs2``). Its steady states are not found by elimination to one polynomial (the
second-order terms couple the phases of the two modes, e.g. the parametric term
rx a1 a2 cos(theta1 - ...) of the primary model's swing equation), so they are the
*first-order states continued*: every state of the complete first-order solver, stable
and unstable, is followed by Newton's method in the homotopy parameter lam from 0 to 1
(:func:`continue_states`). What that cannot guarantee is said with the states
(``SteadyStates.note``): a second-order state not connected to a first-order one is not
searched, and a first-order state whose path folds back in lam (it meets another and
both vanish) is lost, counted in the note. Such states are reached by *seeds*: candidate
states (e.g. the states of a neighbouring parameter value, which is how a sweep continues
the states along its parameter, :func:`pendres.sweeps.continue_along`) polished by Newton's
method on the second-order equations (lam = 1) and listed with the continued ones.

The guard (Nayfeh 2005, Nonlinear Dyn. 40:61-102: second-order frequency responses have
roots that are artefacts of truncation): at a root y, the ratio

    correction = max_i |rhs2_i(y)| / S_i(y),   S_i = sum of |terms| of rhs1_i at y

(the scale of the model's ``residual``) measures the second-order terms against the
first-order ones they correct. A root with ``correction > SPURIOUS_RATIO`` is flagged
``spurious``: it is listed, marked in every table, JSON and HDF5 output, and never
``valid``. On a genuine small-amplitude state the ratio is of the size of the neglected
amplitude powers (a^2 against 1); on a root created by the truncation it is of order one.
A flag says that the truncated expansion does not decide the root, not that the full
equations have no state near it: over Figs. 4-5 the large-swing roots (a2 ~ 1.2 rad) are
flagged (ratio ~ 0.5) and the full equations do have stable tori there, 11-41 % away
(docs/benchmarks.md, order2).
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass

import numpy as np

from .. import stability
from .base import RESIDUAL_TOL, SteadyStates, cartesian, polar, stability_slots

#: A root whose second-order terms exceed this fraction of the first-order ones is spurious.
#: 0.25: the expansion's next term would be of relative size ~ 0.25^2 of the kept ones at
#: best, i.e. the truncated series no longer decides the root (module doc). Measured on the
#: primary model's swing backbone: ratio 0.21 at 1.0 % error of a2 against the exact
#: response, 0.30 at 1.7 %, 0.40 at 2.9 % (docs/benchmarks.md, order2-beyond).
SPURIOUS_RATIO = 0.25

#: Steps of lam from 0 to 1 (each halved up to HOMOTOPY_HALVINGS times where Newton fails).
HOMOTOPY_STEPS = 4
HOMOTOPY_HALVINGS = 4
NEWTON_STEPS = 10

#: Two continued states closer than this (relative, Cartesian) are one.
SAME_RTOL = 1e-7

NOTE = ("order 2: the states are the first-order states continued in the second-order "
        "terms (scaled 0 -> 1); a second-order state not connected to a first-order one "
        "is not searched")


def rows(flow, index):
    """The flat flow of the rows ``index`` of a flat flow (a FlowBase of (N,) arrays, and of
    such flows: a cache such as a second-order flow's first-order one)."""
    def pick(x):
        if x is None:
            return None
        return rows(x, index) if is_dataclass(x) else np.asarray(x)[index]

    return type(flow)(*(pick(getattr(flow, f.name)) for f in fields(flow)))


def _newton(y, flow, lam, evaluate, monotone: bool = True):
    """Newton on rhs(y, flow, lam) = 0 for each row; returns (y, residual). ``evaluate(y,
    flow, lam, jacobian)``: (rhs, scaled residual, Jacobian or None) of the model (e.g.
    :func:`pendres.models.primary.second.evaluate`). ``monotone``: a step is taken only
    where it lowers the scaled residual (the homotopy's guard against leaving its path); else
    every finite step is taken (a seed near a root: the scaled residual is no merit function
    of Newton's method, and a first step can raise it on the way to the root next to the
    seed), the residual judging the result. Only the rows not yet converged are evaluated,
    and the field at a row's accepted step is the one its residual was judged on."""
    y = np.array(y, dtype=float)
    lam = np.broadcast_to(np.asarray(lam, float), (y.shape[0],))
    r, res, _ = evaluate(y, flow, lam)
    for _ in range(NEWTON_STEPS):
        live = np.flatnonzero(res > RESIDUAL_TOL * 1e-3)
        if live.size == 0:
            break
        if live.size == y.shape[0]:
            sub, lsub, yl = flow, lam, y
        else:
            sub, lsub, yl = rows(flow, live), lam[live], y[live]
        J = evaluate(yl, sub, lsub, jacobian=True)[2]
        with np.errstate(all="ignore"):
            try:
                step = np.linalg.solve(J, r[live][..., None])[..., 0]
            except np.linalg.LinAlgError:
                step = (np.linalg.pinv(J) @ r[live][..., None])[..., 0]
        trial = yl - step
        rt_f, rt, _ = evaluate(trial, sub, lsub)
        better = np.isfinite(rt) & (rt < res[live]) if monotone else np.isfinite(rt)
        if not better.any():
            break
        took = live[better]
        y[took], r[took], res[took] = trial[better], rt_f[better], rt[better]
    return y, res


def continue_states(y0, flow, evaluate):
    """Follow the roots ``y0`` (M, n) of ``rhs(., flow, 0)`` to roots of ``rhs(., flow, 1)``.

    ``flow``: a flat flow of M rows (one per root); ``evaluate`` as :func:`_newton`'s. Steps
    of lam are halved where Newton does not reach ``RESIDUAL_TOL``; a row that fails even so
    is lost. Returns (y (M, n), residual (M,), ok (M,)).
    """
    y = np.array(y0, dtype=float)
    M = y.shape[0]
    lam = np.zeros(M)
    step = np.full(M, 1.0 / HOMOTOPY_STEPS)
    ok = np.ones(M, bool)
    res = np.zeros(M)
    while True:
        going = ok & (lam < 1.0)
        if not going.any():
            break
        idx = np.nonzero(going)[0]
        target = np.minimum(lam[idx] + step[idx], 1.0)
        sub = rows(flow, idx)
        yt, rt = _newton(y[idx], sub, target, evaluate)
        good = rt <= RESIDUAL_TOL
        y[idx[good]], lam[idx[good]], res[idx[good]] = yt[good], target[good], rt[good]
        bad = idx[~good]
        step[bad] *= 0.5
        ok[bad[step[bad] < 1.0 / (HOMOTOPY_STEPS * 2**HOMOTOPY_HALVINGS)]] = False
    res[~ok] = np.nan
    return y, res, ok


def seed_rows(seeds, N: int, n: int):
    """(row, state) of the finite seeds: ``seeds`` (N, M, n) (or None), rows 0 .. N-1."""
    if seeds is None:
        return np.zeros(0, int), np.zeros((0, n))
    seeds = np.asarray(seeds, float).reshape(N, -1, n)
    row, k = np.nonzero(np.all(np.isfinite(seeds), axis=-1))
    return row, seeds[row, k]


def solve_continued(first: SteadyStates, flow, flat, shape, evaluate, ratio, valid_max,
                    slots: int, seeds=None) -> SteadyStates:
    """The second-order states continued from the complete first-order states ``first``.

    ``flat``: the second-order flow flattened to N rows (parameter shape ``shape``);
    ``first``: the first-order states of the same points (shape ``shape`` + (K,));
    ``evaluate(y, flow, lam, jacobian)``: the model's (rhs, scaled residual, Jacobian or
    None) (:func:`_newton`); ``ratio(y, flow)``: the guard's correction ratio (module doc);
    ``slots``: the least number of root slots of the result (more where more states are
    found). ``seeds``
    (shape ``shape`` + (M, n), NaN rows ignored): candidates polished by Newton at lam = 1
    and listed where they converge (module doc). Stability from the Jacobian at lam = 1, as
    at order 1.
    """
    N = int(np.prod(shape, dtype=int))
    cart = first.cartesian.reshape(N, -1, first.cartesian.shape[-1])
    n = cart.shape[-1]
    row, slot = np.nonzero(np.isfinite(cart[..., 0]))
    y, res, ok = continue_states(cart[row, slot], rows(flat, row), evaluate)
    srow, sy = seed_rows(seeds, N, n)
    if srow.size:
        ys, rs = _newton(sy, rows(flat, srow), np.ones(srow.size), evaluate, monotone=False)
        good = np.isfinite(rs) & (rs <= RESIDUAL_TOL)
        # seeds after the continued states: a state both find keeps the continued one
        row = np.concatenate([row, srow[good]])
        y, res = np.concatenate([y, ys[good]]), np.concatenate([res, rs[good]])
        ok = np.concatenate([ok, np.ones(int(good.sum()), bool)])
    # one table row per point: (polar state, residual, correction), NaN padded
    width = max(slots, int(np.bincount(row[ok], minlength=N).max(initial=0)))
    table = np.full((N, width, n + 2), np.nan)
    lost = np.zeros(N, int)
    filled = np.zeros(N, int)
    corr = ratio(y, rows(flat, row), 1.0)
    for i in range(row.size):
        r = row[i]
        if not ok[i]:
            lost[r] += 1
            continue
        same = [k for k in range(filled[r])
                if np.max(np.abs(cartesian(table[r, k, :n]) - y[i])) <= SAME_RTOL * (1 + np.max(np.abs(y[i])))]
        if same:
            continue
        table[r, filled[r], :n] = polar(y[i])
        table[r, filled[r], n], table[r, filled[r], n + 1] = res[i], corr[i]
        filled[r] += 1
    order = np.lexsort((table[..., 0], table[..., 2]), axis=-1)
    table = table[np.arange(N)[:, None], order][:, :max(slots, int(filled.max(initial=0)))]
    found = np.isfinite(table[..., 2])
    r2, s2 = np.nonzero(found)
    yc = cartesian(table[r2, s2, :n])
    st = stability.of_jacobian(evaluate(yc, rows(flat, r2), 1.0, jacobian=True)[2])
    stable, marginal, rh, lam = stability_slots(table.shape[:2], r2, s2, st)
    a1, th1, a2, th2 = (table[..., k] for k in range(4))
    correction = table[..., n + 1]
    spurious = found & ~(correction <= SPURIOUS_RATIO)
    valid = found & (a1 <= valid_max["a1"]) & (a2 <= valid_max["a2"]) & ~spurious
    note = NOTE
    if lost.any():
        # the number at one parameter point; over many, one clause whatever the numbers (the
        # notes of several solves are joined clause by clause, base.join_notes)
        one = len(shape) == 0
        many = "" if one else " at some parameter values"
        note += (f"; {int(lost.sum()) if one else 'some'} first-order state(s) lost on the way"
                 f"{many} (their path in the homotopy folds back: no second-order counterpart)")

    def shaped(x):
        return x.reshape(tuple(shape) + x.shape[1:])

    return SteadyStates(
        a1=shaped(a1), a2=shaped(a2), theta1=shaped(th1), theta2=shaped(th2),
        count=shaped(found.sum(axis=1)), stable=shaped(stable), marginal=shaped(marginal),
        eigenvalues=shaped(lam), routh_hurwitz=shaped(rh), residual=shaped(table[..., n]),
        valid=shaped(valid), continuum=first.continuum,
        correction=shaped(correction), spurious=shaped(spurious), note=note)

