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
from ..base import RESIDUAL_TOL, VALID_MAX, SteadyStates, flat_array, stability_slots
from .. import secondorder
from ..secondorder import SPURIOUS_RATIO
from . import flow as flow1
from . import steady as _steady1
from . import flow2
from .flow2 import Flow2, correction_ratio, first_order_flow, jacobian, kernel, residual, rhs

#: Validity bounds of the second order, measured against settled runs of the full equations
#: (``scripts/bench_saturation12.py``, docs/benchmarks.md section saturation12): the saturated
#: state of w = 0.48, c1 = c2 = 0.02 has its a1, a2 within 1.2 % of the full equations' at
#: a2 = 0.32, 1.8 % at a2 = 0.40 and 2.3 % at a2 = 0.46 (where the guard's ratio reaches 0.3),
#: so a2 to 0.4 (the first order's inherited 0.5 is not met: its a2 is 4-5 % off at every
#: amplitude there); a1 to 0.3, the bound of the spring's length, not measured (the saturated
#: spring stays below a1 = 0.06 in these cases).
VALID_MAX2 = {"a1": VALID_MAX["a1"], "a2": 0.4}

#: Root slots (the most found on random scenes in the validity range: 5).
MAX_STATES = 9

#: Newton iterations of the final polish, and steps of the homotopy from the first order.
NEWTON_STEPS = 30
HOMOTOPY_STEPS = 8
#: Newton iterations at each intermediate step of the homotopy.
HOMOTOPY_NEWTON = 6

#: How the states are found (``SteadyStates.note``).
NOTE = ("order 2: the first-order states continued in the second-order terms, and the "
        "states a scan of the swing's amplitude plane (a2 from 0.002 to 0.6) finds; "
        "completeness is not certified")


def _take(fl, idx):
    return type(fl)(*(np.asarray(getattr(fl, f.name))[idx] for f in fields(fl)))


_TERMS_K = flow2.TERMS.copy()


#: Helpers called only from compiled code: compiled once, without the wrappers that would
#: make them callable from Python (most of a small function's compile).
_CALLED = dict(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)


@njit(**_CALLED)
def _ipow(z, n):
    out = 1.0 + 0j
    for _ in range(n):
        out *= z
    return out


@njit(**_CALLED)
def _jacobian2(y, p, J):
    """d rhs / d y of the second-order field at one point (as :func:`.flow2.jacobian`);
    ``p`` = ``flow2.parameter_vector``."""
    b = np.empty(4, np.complex128)
    b[0] = 0.5 * (y[0] - 1j * y[1])
    b[2] = 0.5 * (y[2] - 1j * y[3])
    b[1], b[3] = np.conj(b[0]), np.conj(b[2])
    D = np.empty((2, 4), np.complex128)      # d(dZ_j/dtau) / d(Z1, conj Z1, Z2, conj Z2)
    for j in range(2):                       # (not np.zeros: one allocation's compile less)
        for g in range(4):
            D[j, g] = 0.0
    for m in range(_TERMS_K.shape[0]):
        c = p[2 * m] + 1j * p[2 * m + 1]
        j = _TERMS_K[m, 0] - 1
        for g in range(4):
            e = _TERMS_K[m, 1 + g]
            if e == 0:
                continue
            d = c * e * _ipow(b[g], e - 1)
            for h in range(4):
                if h != g:
                    d *= _ipow(b[h], _TERMS_K[m, 1 + h])
            D[j, g] += d
    for j in range(2):
        for k in range(2):
            du = 0.5 * (D[j, 2 * k] + D[j, 2 * k + 1])
            dv = -0.5j * (D[j, 2 * k] - D[j, 2 * k + 1])
            J[2 * j, 2 * k], J[2 * j + 1, 2 * k] = 2 * du.real, -2 * du.imag
            J[2 * j, 2 * k + 1], J[2 * j + 1, 2 * k + 1] = 2 * dv.real, -2 * dv.imag


@njit(**_CALLED)
def _lu_solve(A, b):
    """Solve A x = b for the square ``A`` (n, n) by Gaussian elimination with partial
    pivoting (the largest |entry| of the column, the first of equals, as LAPACK's getrf),
    ``b`` (n,) overwritten by x and ``A`` by U and the multipliers; returns det(A), the
    product of the pivots with the sign of the row swaps. A zero pivot stops the
    elimination: 0.0 is returned and ``b`` is not solved. Plain loops, no LAPACK: the
    system is 4 x 4, and numba's bindings of LAPACK cost seconds of compile."""
    n = A.shape[0]
    det = 1.0
    for c in range(n):
        r = c
        big = abs(A[c, c])
        for i in range(c + 1, n):
            if abs(A[i, c]) > big:
                big = abs(A[i, c])
                r = i
        if r != c:
            det = -det
            for t in range(n):
                A[c, t], A[r, t] = A[r, t], A[c, t]
            b[c], b[r] = b[r], b[c]
        d = A[c, c]
        det *= d
        if d == 0.0:
            return 0.0
        for i in range(c + 1, n):
            f = A[i, c] / d
            A[i, c] = f
            for t in range(c + 1, n):
                A[i, t] -= f * A[c, t]
            b[i] -= f * b[c]
    for c in range(n - 1, -1, -1):
        s = b[c]
        for t in range(c + 1, n):
            s -= A[c, t] * b[t]
        b[c] = s / A[c, c]
    return det


@njit(**_CALLED)
def _newton_point(y, p, p1, lam, steps):
    """Newton on (1 - lam) (first-order field, parameters p1) + lam (second-order field, p)
    from y (4,), updated in place; stops when the step is below rounding, or the iterate is no
    longer finite, beyond 10, or the Jacobian singular, |det| < 1e-300 (the residual decides
    afterwards)."""
    f, f1 = np.empty(4), np.empty(4)
    J, J1 = np.empty((4, 4)), np.empty((4, 4))
    for _ in range(steps):
        kernel(0.0, y, p, f)
        _jacobian2(y, p, J)
        if lam < 1.0:
            flow1.kernel(0.0, y, p1, f1)
            flow1.jacobian_kernel(y, p1, J1)
            for i in range(4):
                f[i] = (1.0 - lam) * f1[i] + lam * f[i]
                for k in range(4):
                    J[i, k] = (1.0 - lam) * J1[i, k] + lam * J[i, k]
        finite = True
        for i in range(4):
            finite = finite and np.isfinite(f[i])
            for k in range(4):
                finite = finite and np.isfinite(J[i, k])
        if not finite:
            break
        if abs(_lu_solve(J, f)) < 1e-300:      # f is now the step
            break
        inside = True
        small = True
        for i in range(4):
            y[i] -= f[i]
            inside = inside and np.isfinite(y[i]) and abs(y[i]) < 10.0
            small = small and abs(f[i]) <= 1e-15 * (1.0 + abs(y[i]))
        if not inside:
            break
        if small:
            break


@njit(cache=True)
def _continue_rows(y0, P, P1, homotopy_steps, homotopy_newton, newton_steps, out):
    """Every row of y0 (R, 4) continued from the first-order field (P1 rows) to the second
    (P rows) in homotopy_steps steps of lam (homotopy_newton Newton iterations each), then
    polished (newton_steps); homotopy_steps = 0: Newton on the second-order field only."""
    for r in range(y0.shape[0]):
        y = out[r]
        for i in range(4):      # element by element: a row assigned whole compiles numba's
            y[i] = y0[r, i]     # shape-mismatch message (its string formatting, seconds)
        for k in range(1, homotopy_steps):
            _newton_point(y, P[r], P1[r], k / homotopy_steps, homotopy_newton)
        _newton_point(y, P[r], P1[r], 1.0, newton_steps)


#: The scan of the swing's plane (``_scan_seeds``): radii |Z2| (geometric, a2 = 2 |Z2| from
#: 2e-3 to the first order's VALID_MAX["a2"] and a little beyond, past VALID_MAX2) and angles.
SCAN_RADII = 0.5 * np.geomspace(2e-3, 1.2 * VALID_MAX["a2"], 48)
SCAN_ANGLES = 64

# the spring's equation is linear in Z1 (terms Z1 or free of Z1, never conj Z1): the scan
# eliminates Z1 exactly
_EQ1 = flow2.TERMS[flow2.TERMS[:, 0] == 1]
assert np.all(_EQ1[:, 2] == 0) and np.all(_EQ1[:, 1] <= 1)


#: At most this many seeds per parameter point from the scan.
SCAN_MAX_SEEDS = 64


_EQ1_K = np.ascontiguousarray(np.nonzero(flow2.TERMS[:, 0] == 1)[0])
_EQ2_K = np.ascontiguousarray(np.nonzero(flow2.TERMS[:, 0] == 2)[0])


@njit(**_CALLED)
def _reduced(Z2, c):
    """(Z1, dZ2/dtau) at the swing's Z2 with Z1 from the spring's equation, linear in Z1:
    Z1 M(Z2) + C(Z2) = 0 (NaN where M = 0); ``c`` the complex coefficients of TERMS."""
    B2 = Z2.conjugate()
    pz = np.empty((2, 4), np.complex128)       # powers 0..3 of Z2, conj Z2
    pz[0, 0] = pz[1, 0] = 1.0
    for e in range(1, 4):
        pz[0, e], pz[1, e] = pz[0, e - 1] * Z2, pz[1, e - 1] * B2
    C = 0j
    M = 0j
    for m in _EQ1_K:
        v = c[m] * pz[0, _TERMS_K[m, 3]] * pz[1, _TERMS_K[m, 4]]
        if _TERMS_K[m, 1] == 0:
            C += v
        else:
            M += v
    if M == 0:
        return complex(np.nan, np.nan), complex(np.nan, np.nan)
    Z1 = -C / M
    B1 = Z1.conjugate()
    g = 0j
    for m in _EQ2_K:
        v = c[m] * pz[0, _TERMS_K[m, 3]] * pz[1, _TERMS_K[m, 4]]
        for _ in range(_TERMS_K[m, 1]):
            v *= Z1
        for _ in range(_TERMS_K[m, 2]):
            v *= B1
        g += v
    return Z1, g


@njit(cache=True)
def _scan_point(p, radii, n_angles, seeds):
    """Seeds of one parameter point (``_scan_seeds``) into ``seeds`` (K, 4); returns their
    number.  Z1 from the spring's equation, linear in Z1: Z1 M(Z2) + C(Z2) = 0."""
    R = radii.shape[0]
    c = np.empty(p.shape[0] // 2, np.complex128)
    for m in range(c.shape[0]):
        c[m] = p[2 * m] + 1j * p[2 * m + 1]
    gr = np.empty((R, n_angles + 1))
    gi = np.empty((R, n_angles + 1))
    for i in range(R):
        for j in range(n_angles + 1):
            Z1, g = _reduced(radii[i] * np.exp(1j * 2 * np.pi * j / n_angles), c)
            gr[i, j], gi[i, j] = g.real, g.imag
    k = 0
    for i in range(R - 1):
        for j in range(n_angles):
            ok = True
            for g in (gr, gi):
                g00, g10, g01, g11 = g[i, j], g[i + 1, j], g[i, j + 1], g[i + 1, j + 1]
                hi = max(max(g00, g10), max(g01, g11))
                lo = min(min(g00, g10), min(g01, g11))
                if not (hi > 0 and lo < 0):
                    ok = False
            if ok and k < seeds.shape[0]:
                Z2 = np.sqrt(radii[i] * radii[i + 1]) * np.exp(1j * np.pi * (2 * j + 1) / n_angles)
                Z1 = _reduced(Z2, c)[0]
                seeds[k, 0], seeds[k, 1] = 2 * Z1.real, -2 * Z1.imag
                seeds[k, 2], seeds[k, 3] = 2 * Z2.real, -2 * Z2.imag
                k += 1
    return k


def _scan_seeds(flat: Flow2, P):
    """Seeds (rows, y) from a polar scan of the swing's plane Z2 (SCAN_RADII x SCAN_ANGLES):
    with Z1 eliminated (the spring's equation is linear in it), the cells where both the
    real and the imaginary part of the swing's equation change sign."""
    N = flat.w.shape[0]
    rows, ys = [], []
    buf = np.empty((SCAN_MAX_SEEDS, 4))
    for n in range(N):
        k = _scan_point(P[n], SCAN_RADII, SCAN_ANGLES, buf)
        rows.append(np.full(k, n))
        ys.append(buf[:k].copy())
    return np.concatenate(rows), np.concatenate(ys).reshape(-1, 4)


def solve(fl: Flow2, seeds=None) -> SteadyStates:
    """The second-order steady states with their stability for every parameter point (shape
    S of the flow); slots S + (MAX_STATES,), NaN padded, sorted by a2 then a1 (module doc:
    seeded from the first order, not complete). ``seeds`` (S + (M, 4), Cartesian, NaN rows
    ignored): further candidates polished by Newton's method on the second-order equations,
    e.g. a neighbouring parameter value's states (how a sweep continues the states along
    its parameter, :func:`pendres.sweeps.continue_along`)."""
    b = fl.broadcast()
    S = b.w.shape
    flat = Flow2(*(flat_array(getattr(b, k))
                   for k in ("w", "px", "c1", "c2", "rx", "f2")))
    N = flat.w.shape[0]
    first = _steady1.solve(first_order_flow(flat))
    starts = first.cartesian.reshape(N * _steady1.MAX_STATES, 4)
    rows = np.repeat(np.arange(N), _steady1.MAX_STATES)
    have = np.isfinite(starts).all(-1)
    starts, rows = starts[have], rows[have]
    fl1 = first_order_flow(flat)
    c = flat.coefficients().reshape(N, -1)
    P = np.ascontiguousarray(np.stack([c.real, c.imag], -1).reshape(N, -1))
    P1 = np.ascontiguousarray(np.stack([np.broadcast_to(np.asarray(getattr(fl1, f.name), float), (N,))
                                        for f in fields(fl1)], -1))
    y = np.empty_like(starts)
    _continue_rows(np.ascontiguousarray(starts), P[rows], P1[rows], HOMOTOPY_STEPS,
                   HOMOTOPY_NEWTON, NEWTON_STEPS, y)
    srows, sy = _scan_seeds(flat, P)
    ys = np.empty_like(sy)
    _continue_rows(np.ascontiguousarray(sy), P[srows], P1[srows], 0, HOMOTOPY_NEWTON,
                   NEWTON_STEPS, ys)
    y, rows = np.concatenate([y, ys]), np.concatenate([rows, srows])
    crow, cy = secondorder.seed_rows(seeds, N, 4)
    if crow.size:
        yc = np.empty_like(cy)
        _continue_rows(np.ascontiguousarray(cy), P[crow], P1[crow], 0, HOMOTOPY_NEWTON,
                       NEWTON_STEPS, yc)
        y, rows = np.concatenate([y, yc]), np.concatenate([rows, crow])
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
        valid=shaped(found & (a1 <= VALID_MAX2["a1"]) & (a2 <= VALID_MAX2["a2"]) & ~spurious),
        continuum=shaped(first.continuum.reshape(-1)),
        correction=shaped(correction), spurious=shaped(spurious), note=NOTE)
