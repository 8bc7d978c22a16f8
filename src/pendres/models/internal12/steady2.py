"""Steady states of the second-order 1:2 slow flow (:mod:`.flow2`), with the guard.

The second-order fixed-point equations are cubic in (Z1, Z2, conjugates); unlike the first
order's (:mod:`.steady`: one polynomial of degree 5 in |Z2|^2) they are not eliminated to
one polynomial here, so completeness is not certified.  The candidates:

* every first-order state (complete by construction) continued to the second order along
  the homotopy (1 - lam) (first-order field) + lam (second-order field), lam = 1/8, 2/8,
  .. 1, Newton's method at each step;
* a scan of the swing's plane for states with no first-order counterpart (between the
  thresholds or folds of the two orders): the spring's equation is linear in Z1 (its terms
  are Z1 or free of Z1), so Z1 is eliminated exactly and the swing's equation is sampled on
  a polar grid of Z2 (SCAN_RADII x SCAN_ANGLES); every cell where both its real and its
  imaginary part change sign seeds Newton's method.

The converged points (scaled residual at most RESIDUAL_TOL), without duplicates, are the
states, with stability from the second-order Jacobian and the guard of
:mod:`pendres.models.secondorder`: ``correction`` is :func:`.flow2.correction_ratio` (the
order-2 terms of each complex equation against the sum of its order-1 terms), a state
with ``correction > SPURIOUS_RATIO`` is ``spurious`` and never ``valid``.  Checked against
many-start fsolve on random scenes (tests/test_internal12_order2.py); the limitation is in
``SteadyStates.note``.  With f2 = 0 the mirror image Z2 -> -Z2 is listed once,
|theta2| <= pi/2, as at first order.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from ... import stability
from ...jit import njit
from ..base import RESIDUAL_TOL, VALID_MAX, SteadyStates, stability_slots
from ..secondorder import SPURIOUS_RATIO
from . import flow as flow1
from . import steady as _steady1
from . import flow2
from .flow2 import Flow2, correction_ratio, first_order_flow, jacobian, kernel, residual, rhs

#: Root slots (the most found on random scenes in the validity range: 5).
MAX_STATES = 9

#: Newton iterations of the final polish, and steps of the homotopy from the first order.
NEWTON_STEPS = 30
HOMOTOPY_STEPS = 8

#: How the states are found (``SteadyStates.note``).
NOTE = ("order 2: the first-order states continued in the second-order terms, and the "
        "states a scan of the swing's amplitude plane (a2 from 0.002 to 0.6) finds; "
        "completeness is not certified")


def _take(fl, idx):
    return type(fl)(*(np.asarray(getattr(fl, f.name))[idx] for f in fields(fl)))


def _newton(y, field, steps):
    """Newton on field(y, idx) = (f, J) = 0 (rows idx of the flows) from every row of y
    (N, 4); a row leaves when its step is below rounding or it is no longer finite or
    beyond 10 (far outside the models' validity); the residual decides afterwards."""
    y = y.copy()
    active = np.arange(len(y))
    for _ in range(steps):
        if not len(active):
            break
        f, J = field(y[active], active)
        ok = np.isfinite(f).all(-1) & np.isfinite(J).all((-1, -2))
        ok &= np.abs(np.linalg.det(np.where(ok[:, None, None], J, np.eye(4)))) > 0
        dy = np.zeros((len(active), 4))
        if ok.any():
            dy[ok] = np.linalg.solve(J[ok], f[ok][..., None])[..., 0]
        new = y[active] - dy
        y[active] = new
        moving = ok & (np.abs(dy) > 1e-15 * (1 + np.abs(new))).any(-1)
        moving &= np.isfinite(new).all(-1) & (np.abs(new) < 10).all(-1)
        active = active[moving]
    return y


def _field(fl, fl1=None, lam=1.0):
    """(f, J) of (1 - lam) (first-order field fl1) + lam (second-order field fl), by rows."""
    def f(y, idx):
        a = _take(fl, idx)
        if fl1 is None or lam == 1.0:
            return rhs(y, a), jacobian(y, a)
        b = _take(fl1, idx)
        return ((1 - lam) * flow1.rhs(y, b) + lam * rhs(y, a),
                (1 - lam) * flow1.jacobian(y, b) + lam * jacobian(y, a))
    return f


def _continued(seeds, fl_rows, fl1_rows):
    """Every first-order state continued to the second order along the homotopy
    (1 - lam) first-order field + lam second-order field, lam = 1/HOMOTOPY_STEPS .. 1,
    Newton at each step, polished at lam = 1."""
    y = seeds
    for lam in np.arange(1, HOMOTOPY_STEPS) / HOMOTOPY_STEPS:
        y = _newton(y, _field(fl_rows, fl1_rows, lam), 6)
    return _newton(y, _field(fl_rows), NEWTON_STEPS)


#: The scan of the swing's plane (``_scan_seeds``): radii |Z2| (geometric, a2 = 2 |Z2| from
#: 2e-3 to VALID_MAX["a2"] and a little beyond) and angles.
SCAN_RADII = 0.5 * np.geomspace(2e-3, 1.2 * VALID_MAX["a2"], 48)
SCAN_ANGLES = 64

# the spring's equation is linear in Z1 (terms Z1 or free of Z1, never conj Z1): the scan
# eliminates Z1 exactly
_EQ1 = flow2.TERMS[flow2.TERMS[:, 0] == 1]
assert np.all(_EQ1[:, 2] == 0) and np.all(_EQ1[:, 1] <= 1)


#: At most this many seeds per parameter point from the scan.
SCAN_MAX_SEEDS = 64


@njit(cache=True)
def _eq(Z1, Z2, p, out):
    """(dZ1/dtau, dZ2/dtau) of the compiled field at (Z1, Z2)."""
    y = np.empty(4)
    y[0], y[1], y[2], y[3] = 2 * Z1.real, -2 * Z1.imag, 2 * Z2.real, -2 * Z2.imag
    kernel(0.0, y, p, out)
    return 0.5 * (out[0] - 1j * out[1]), 0.5 * (out[2] - 1j * out[3])


@njit(cache=True)
def _scan_point(p, radii, n_angles, seeds):
    """Seeds of one parameter point (``_scan_seeds``) into ``seeds`` (K, 4); returns their
    number.  Z1 from the spring's equation, linear in Z1: Z1 M(Z2) + C(Z2) = 0."""
    R = radii.shape[0]
    gr = np.empty((R, n_angles + 1))
    gi = np.empty((R, n_angles + 1))
    z1s = np.empty((R, n_angles + 1), np.complex128)
    out = np.empty(4)
    for i in range(R):
        for j in range(n_angles + 1):
            Z2 = radii[i] * np.exp(1j * 2 * np.pi * j / n_angles)
            C = _eq(0j, Z2, p, out)[0]
            M = _eq(1.0 + 0j, Z2, p, out)[0] - C
            if M == 0:
                gr[i, j] = np.nan
                gi[i, j] = np.nan
                continue
            Z1 = -C / M
            g = _eq(Z1, Z2, p, out)[1]
            gr[i, j], gi[i, j], z1s[i, j] = g.real, g.imag, Z1
    k = 0
    for i in range(R - 1):
        for j in range(n_angles):
            ok = True
            for g in (gr, gi):
                a, b, c, d = g[i, j], g[i + 1, j], g[i, j + 1], g[i + 1, j + 1]
                hi = max(max(a, b), max(c, d))
                lo = min(min(a, b), min(c, d))
                if not (hi > 0 and lo < 0):
                    ok = False
            if ok and k < seeds.shape[0]:
                Z2 = np.sqrt(radii[i] * radii[i + 1]) * np.exp(1j * np.pi * (2 * j + 1) / n_angles)
                C = _eq(0j, Z2, p, out)[0]
                M = _eq(1.0 + 0j, Z2, p, out)[0] - C
                Z1 = -C / M
                seeds[k, 0], seeds[k, 1] = 2 * Z1.real, -2 * Z1.imag
                seeds[k, 2], seeds[k, 3] = 2 * Z2.real, -2 * Z2.imag
                k += 1
    return k


def _scan_seeds(flat: Flow2):
    """Seeds (rows, y) from a polar scan of the swing's plane Z2 (SCAN_RADII x SCAN_ANGLES):
    with Z1 eliminated (the spring's equation is linear in it), the cells where both the
    real and the imaginary part of the swing's equation change sign."""
    N = flat.w.shape[0]
    c = flat.coefficients().reshape(N, -1)
    P = np.ascontiguousarray(np.stack([c.real, c.imag], -1).reshape(N, -1))
    rows, ys = [], []
    buf = np.empty((SCAN_MAX_SEEDS, 4))
    for n in range(N):
        k = _scan_point(P[n], SCAN_RADII, SCAN_ANGLES, buf)
        rows.append(np.full(k, n))
        ys.append(buf[:k].copy())
    return np.concatenate(rows), np.concatenate(ys).reshape(-1, 4)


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
    seeds = first.cartesian.reshape(N * _steady1.MAX_STATES, 4)
    rows = np.repeat(np.arange(N), _steady1.MAX_STATES)
    have = np.isfinite(seeds).all(-1)
    seeds, rows = seeds[have], rows[have]
    fl_rows = Flow2(*(getattr(flat, k)[rows] for k in ("w", "px", "c1", "c2", "rx", "f2")))
    fl1 = first_order_flow(flat).broadcast()
    fl1_rows = _take(fl1, rows)
    y = _continued(seeds, fl_rows, fl1_rows)
    srows, sy = _scan_seeds(flat)
    fl_s = Flow2(*(getattr(flat, k)[srows] for k in ("w", "px", "c1", "c2", "rx", "f2")))
    sy = _newton(sy, _field(fl_s), NEWTON_STEPS)
    y, rows = np.concatenate([y, sy]), np.concatenate([rows, srows])
    fl_rows = Flow2(*(getattr(flat, k)[rows] for k in ("w", "px", "c1", "c2", "rx", "f2")))
    res = residual(y, fl_rows)
    good = np.isfinite(res) & (res <= RESIDUAL_TOL)
    y, rows, res, f2 = y[good], rows[good], res[good], fl_rows.f2[good]
    # the mirror image (f2 = 0) once: |theta2| <= pi/2
    flip = (f2 == 0) & (y[:, 2] < 0)
    y[flip, 2:] *= -1
    a1, a2 = np.hypot(y[:, 0], y[:, 1]), np.hypot(y[:, 2], y[:, 3])
    order = np.lexsort((np.arctan2(y[:, 3], y[:, 2]), a1, a2, rows))
    y, rows, res = y[order], rows[order], res[order]
    cart = np.full((N, MAX_STATES, 4), np.nan)
    resid = np.full((N, MAX_STATES), np.nan)
    count = np.zeros(N, int)
    for i in range(len(rows)):      # candidates sorted by row: keep the first of duplicates
        n, yi = rows[i], y[i]
        k = count[n]
        tol = 1e-7 * (1 + np.max(np.abs(yi)))
        if k and np.any(np.max(np.abs(cart[n, :k] - yi), axis=-1) <= tol):
            continue
        if k == MAX_STATES:
            raise RuntimeError(f"more than {MAX_STATES} second-order states at one point")
        cart[n, k], resid[n, k] = yi, res[i]
        count[n] += 1
    found = np.isfinite(resid)
    a1, a2 = np.hypot(cart[..., 0], cart[..., 1]), np.hypot(cart[..., 2], cart[..., 3])
    th1, th2 = np.arctan2(cart[..., 1], cart[..., 0]), np.arctan2(cart[..., 3], cart[..., 2])
    r2, s2 = np.nonzero(found)
    correction = np.full((N, MAX_STATES), np.nan)
    correction[r2, s2] = correction_ratio(cart[r2, s2], _take(flat, r2))
    spurious = found & ~(correction <= SPURIOUS_RATIO)
    fl_found = Flow2(*(getattr(flat, k)[r2] for k in ("w", "px", "c1", "c2", "rx", "f2")))
    st = stability.of_jacobian(jacobian(cart[r2, s2], fl_found))
    stable, marginal, rh, lam = stability_slots((N, MAX_STATES), r2, s2, st)

    def shaped(x):
        return x.reshape(S + x.shape[1:])

    return SteadyStates(
        a1=shaped(a1), a2=shaped(a2), theta1=shaped(th1), theta2=shaped(th2),
        count=shaped(found.sum(axis=1)), stable=shaped(stable), marginal=shaped(marginal),
        eigenvalues=shaped(lam), routh_hurwitz=shaped(rh), residual=shaped(resid),
        valid=shaped(found & (a1 <= VALID_MAX["a1"]) & (a2 <= VALID_MAX["a2"]) & ~spurious),
        continuum=shaped(first.continuum.reshape(-1)),
        correction=shaped(correction), spurious=shaped(spurious), note=NOTE)
