"""Steady states of the second-order 1:2 slow flow (:mod:`.flow2`), seeded from the first order.

The second-order fixed-point equations are cubic in (Z1, Z2, conjugates); unlike the first
order's (:mod:`.steady`: one polynomial of degree 5 in |Z2|^2) no elimination is done here,
so completeness is not guaranteed.  Every first-order state (complete by construction)
seeds Newton's method on the second-order equations; the converged points (scaled residual
at most RESIDUAL_TOL), without duplicates, are the states, with stability from the
second-order Jacobian.  Limitation (``SEEDED``): a second-order state with no first-order
counterpart nearby (between the thresholds of the two orders, or an artefact of the
truncation far from the first-order states) is not found.  With f2 = 0 the mirror image
Z2 -> -Z2 is listed once, |theta2| <= pi/2, as at first order.
"""

from __future__ import annotations

import numpy as np

from ... import stability
from ..base import RESIDUAL_TOL, VALID_MAX, SteadyStates, stability_slots
from . import steady as _steady1
from .flow2 import Flow2, correction_ratio, first_order_flow, jacobian, residual, rhs

#: Root slots: those of the first order (every seed may converge to its own state).
MAX_STATES = _steady1.MAX_STATES

#: Newton iterations from each first-order seed.
NEWTON_STEPS = 30

#: How the states are found (for the output's record).
SEEDED = ("seeded from the first-order states and polished by Newton on the second-order "
          "equations: a second-order state with no first-order counterpart is not found")


def _newton(y, fl, steps):
    """Newton on rhs = 0 from every row of y (N, 4); fl of shape (N,); non-converging rows
    end wherever they end (the residual decides)."""
    for _ in range(steps):
        f = rhs(y, fl)
        J = jacobian(y, fl)
        ok = np.isfinite(f).all(-1) & np.isfinite(J).all((-1, -2))
        ok &= np.abs(np.linalg.det(np.where(ok[:, None, None], J, np.eye(4)))) > 0
        dy = np.zeros_like(y)
        if ok.any():
            dy[ok] = np.linalg.solve(J[ok], f[ok][..., None])[..., 0]
        y = y - dy
        if np.all(np.abs(dy) <= 1e-15 * (1 + np.abs(y))):
            break
    return y


def solve(fl: Flow2) -> SteadyStates:
    """The second-order steady states with their stability for every parameter point (shape
    S of the flow); slots S + (MAX_STATES,), NaN padded, sorted by a2 then a1 (module doc:
    seeded from the first order, not complete)."""
    b = fl.broadcast()
    S = b.w.shape
    flat = Flow2(*(np.ascontiguousarray(getattr(b, k), float).reshape(-1)
                   for k in ("w", "px", "c1", "c2", "rx", "f2")))
    N = flat.w.shape[0]
    first = _steady1.solve(first_order_flow(flat))
    seeds = first.cartesian.reshape(N * MAX_STATES, 4)
    rows = np.repeat(np.arange(N), MAX_STATES)
    have = np.isfinite(seeds).all(-1)
    seeds, rows = seeds[have], rows[have]
    fl_rows = Flow2(*(getattr(flat, k)[rows] for k in ("w", "px", "c1", "c2", "rx", "f2")))
    y = _newton(seeds, fl_rows, NEWTON_STEPS)
    res = residual(y, fl_rows)
    good = np.isfinite(res) & (res <= RESIDUAL_TOL)
    # the mirror image (f2 = 0) once: |theta2| <= pi/2
    flip = good & (fl_rows.f2 == 0) & (y[:, 2] < 0)
    y[flip, 2:] *= -1
    cart = np.full((N, MAX_STATES, 4), np.nan)
    resid = np.full((N, MAX_STATES), np.nan)
    count = np.zeros(N, int)
    for i in np.nonzero(good)[0]:
        n, yi = rows[i], y[i]
        k = count[n]
        tol = 1e-7 * (1 + np.max(np.abs(yi)))
        if k and np.any(np.max(np.abs(cart[n, :k] - yi), axis=-1) <= tol):
            continue
        cart[n, k], resid[n, k] = yi, res[i]
        count[n] += 1
    a1, a2 = np.hypot(cart[..., 0], cart[..., 1]), np.hypot(cart[..., 2], cart[..., 3])
    th2 = np.arctan2(cart[..., 3], cart[..., 2])
    # sort by (a2, a1, theta2), NaN slots last
    order = np.lexsort((np.nan_to_num(th2, nan=np.inf), np.nan_to_num(a1, nan=np.inf),
                        np.nan_to_num(a2, nan=np.inf)), axis=-1)
    cart = np.take_along_axis(cart, order[..., None], 1)
    resid = np.take_along_axis(resid, order, 1)
    found = np.isfinite(resid)
    a1, a2 = np.hypot(cart[..., 0], cart[..., 1]), np.hypot(cart[..., 2], cart[..., 3])
    th1, th2 = np.arctan2(cart[..., 1], cart[..., 0]), np.arctan2(cart[..., 3], cart[..., 2])
    r2, s2 = np.nonzero(found)
    fl_found = Flow2(*(getattr(flat, k)[r2] for k in ("w", "px", "c1", "c2", "rx", "f2")))
    st = stability.of_jacobian(jacobian(cart[r2, s2], fl_found))
    stable, marginal, rh, lam = stability_slots((N, MAX_STATES), r2, s2, st)

    def shaped(x):
        return x.reshape(S + x.shape[1:])

    return SteadyStates(
        a1=shaped(a1), a2=shaped(a2), theta1=shaped(th1), theta2=shaped(th2),
        count=shaped(found.sum(axis=1)), stable=shaped(stable), marginal=shaped(marginal),
        eigenvalues=shaped(lam), routh_hurwitz=shaped(rh), residual=shaped(resid),
        valid=shaped(found & (a1 <= VALID_MAX["a1"]) & (a2 <= VALID_MAX["a2"])),
        continuum=shaped(first.continuum.reshape(-1)))


def corrections(fl: Flow2, st: SteadyStates) -> np.ndarray:
    """:func:`.flow2.correction_ratio` of every listed state (NaN in empty slots)."""
    b = fl.broadcast()
    K = st.a1.shape[-1]
    fl_k = Flow2(*(np.asarray(getattr(b, k), float)[..., None] for k in ("w", "px", "c1", "c2", "rx", "f2")))
    y = st.cartesian
    r = correction_ratio(np.where(np.isfinite(y), y, 0.0), fl_k)
    return np.where(np.isfinite(st.a1), r, np.nan) * np.ones(st.a1.shape[:-1] + (K,))
