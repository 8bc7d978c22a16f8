"""Every steady state of the internal-1:2 slow flow (:mod:`.flow`), complete by construction.

Steady states (``solve``), complete by construction.  In complex form Z_j = (u_j - i v_j)/2
the fixed-point equations are

    0 = -(i sigma1 + c1/2) Z1 + i q Z2^2 - i F1/2
    0 = -(i nu + c2/2) Z2 - i kappa Z1 conj(Z2) - i F2/2

The first gives Z1 = (q Z2^2 - F1/2) / D with D = sigma1 - i c1/2; put into the second,
(G + H s) Z2 + K conj(Z2) = -L with s = |Z2|^2, G = D (nu - i c2/2), H = kappa q,
K = -kappa F1/2, L = D F2/2.  For given s that is a linear 2x2 system for (Z2, conj Z2),
whose solution must have |Z2|^2 = s:

    P(s) = |L|^2 (|g|^2 + K^2) - 2 K Re(L^2 conj g) - s (|g|^2 - K^2)^2 = 0,  g = G + H s,

a polynomial of degree 5 (leading coefficient -H^4 != 0).  Every real root s >= 0 gives one
state.  Degenerate cases, exact: F2 = 0 (L = 0): the trivial-swing state Z2 = 0,
Z1 = -F1/(2D), and the coupled states |g(s)| = |K| (a quadratic: the swing's amplitude
saturates the spring's at a1 = 2 sqrt(4 nu^2 + c2^2) / (2 - w)); D = 0 (sigma1 = c1 = 0):
Z2 = +-sqrt(F1/(2q)).  Mirror images: with f2 = 0 the equations are invariant under
phi -> -phi, so every state with a2 > 0 has a mirror image Z2 -> -Z2 (theta2 + pi), the same
motion reflected; only the representative with |theta2| <= pi/2 is listed ("complete up to
the mirror image").  A continuum of fixed points (F1 = F2 = 0 with an undamped resonant
mode) is flagged.  Every state is polished by Newton on the Cartesian equations.

numpy over all parameter points at once, no compiled kernel (a first ``sweep`` or ``steady``
compiles nothing and loads no numba): the candidates of every point in slots, Newton on all
candidates together, the duplicates and the ordering per point. Each point's arithmetic is
the same sequence of IEEE operations as a loop over the points in Python's complex
arithmetic (CPython's product and quotient written out in real arithmetic; LAPACK's
eigenvalues and solves per matrix), so the states are the same bitwise as the compiled loop
this replaced.
"""

from __future__ import annotations

import numpy as np

from ... import stability
from ..base import RESIDUAL_TOL, VALID_MAX, SteadyStates, flat_array, stability_slots
from .flow import _FIELDS, Flow, jacobian, rhs

#: Root slots: 5 roots of P (generic), or 1 + 2 (F2 = 0, mirror images not listed), or 2 (D = 0).
MAX_STATES = 5

#: Companion eigenvalues s are real candidates when |Im s| <= IMAG_TOL * (1 + |s|).
IMAG_TOL = 1e-5

NEWTON_STEPS = 6

#: Newton's step is taken only where the Jacobian's determinant is at least this in size.
DET_MIN = 1e-300


def _flat(fl: Flow):
    b = fl.broadcast()
    S = b.c1.shape
    return [flat_array(getattr(b, k)) for k in _FIELDS], S


# Complex numbers as pairs (real part, imaginary part) of float arrays, and the operations
# the candidates need written out in real arithmetic, one IEEE operation each, in the order
# of Python's complex arithmetic (CPython's _Py_c_prod, _Py_c_quot; a float operand taken
# as x + 0j): numpy's complex multiply fuses its products (FMA) where the CPU has it and its
# complex abs has an algorithm of its own, so their roundings would depend on the machine.

def _mul(a, b):
    return a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]


def _div(a, b):
    """a / b by CPython's algorithm (b's larger part divided out, each part of the quotient a
    division; numpy multiplies by a reciprocal). NaN where b = 0 (not met here: the divisors
    are D != 0, g != 0, 1j kappa conj(Z2) with Z2 != 0, and det != 0)."""
    (ar, ai), (br, bi) = a, b
    big_r = np.abs(br) >= np.abs(bi)
    bad = (big_r & (br == 0)) | np.isnan(br) | np.isnan(bi)
    if big_r.all():
        ratio = bi / br
        denom = br + bi * ratio
        re, im = (ar + ai * ratio) / denom, (ai - ar * ratio) / denom
    elif not big_r.any():
        ratio = br / bi
        denom = br * ratio + bi
        re, im = (ar * ratio + ai) / denom, (ai * ratio - ar) / denom
    else:
        ratio = np.where(big_r, bi / br, br / bi)
        denom = np.where(big_r, br + bi * ratio, br * ratio + bi)
        re = np.where(big_r, ar + ai * ratio, ar * ratio + ai) / denom
        im = np.where(big_r, ai - ar * ratio, ai * ratio - ar) / denom
    if bad.any():
        re, im = np.where(bad, np.nan, re), np.where(bad, np.nan, im)
    return re, im


def _real(x):
    """A float as a complex number, x + 0j."""
    return x, 0.0


def _sub_real(a, x):
    """a - x for a complex a and a float x."""
    return a[0] - x, a[1] - 0.0


def _add_real(a, x):
    """a + x for a complex a and a float x."""
    return a[0] + x, a[1] + 0.0


def _complex(a):
    out = np.empty(np.shape(a[0]), complex)
    out.real, out.imag = a
    return out


_J = (0.0, 1.0)          # 1j
_MINUS_J = (-0.0, -1.0)  # -1j (Python folds the constant: -(0 + 1j))
_HALF_J = (0.0, 0.5)     # 0.5j


def _residual_rows(y, fl: Flow):
    """Scaled residual of states ``y (n, 4)`` at the flows' rows ``fl`` (n,), as
    ``flow.residual`` but with a NaN term ignored (the largest of the others; 0 if all are
    NaN), as the polish has always judged its steps."""
    u1, v1, u2, v2 = np.abs(y[:, 0]), np.abs(y[:, 1]), np.abs(y[:, 2]), np.abs(y[:, 3])
    h1, h2, s1, nu = np.abs(0.5 * fl.c1), np.abs(0.5 * fl.c2), np.abs(fl.sigma1), np.abs(fl.nu)
    F1, F2, q, k2 = np.abs(fl.F1), np.abs(fl.F2), np.abs(fl.q), np.abs(0.5 * fl.kappa)
    sc = np.stack([h1 * u1 + s1 * v1 + q * u2 * v2,
                   s1 * u1 + h1 * v1 + 0.5 * q * (u2 * u2 + v2 * v2) + F1,
                   h2 * u2 + nu * v2 + k2 * (u1 * v2 + v1 * u2),
                   nu * u2 + h2 * v2 + k2 * (u1 * u2 + v1 * v2) + F2], -1)
    r = np.abs(rhs(y, fl))
    v = np.where(sc > 0, r / np.where(sc > 0, sc, 1.0), r)
    return np.fmax.reduce(v, axis=-1, initial=0.0)


def _take(fl: Flow, index) -> Flow:
    return Flow(*(getattr(fl, k)[index] for k in _FIELDS))


def _polish(y, fl: Flow, steps):
    """Newton on the Cartesian equations for every candidate at once (``y (n, 4)``, ``fl``
    its rows); a candidate's step is kept only if it lowers its residual, and its Newton
    stops at the first step that does not (or at a residual of 1e-15, or a singular
    Jacobian). Returns the polished states and their residuals."""
    y = y.copy()
    res = _residual_rows(y, fl)
    active = np.nonzero(res > 1e-15)[0]
    for _ in range(steps):
        if not active.size:
            break
        sub = _take(fl, active)
        ya = y[active]
        J = jacobian(ya, sub)
        r = rhs(ya, sub)
        go = ~(np.abs(np.linalg.det(J)) < DET_MIN)
        if not go.all():
            active, sub, ya, J, r = active[go], _take(sub, go), ya[go], J[go], r[go]
            if not active.size:
                break
        trial = ya - np.linalg.solve(J, r[:, :, None])[:, :, 0]
        rt = _residual_rows(trial, sub)
        better = rt < res[active]
        active, trial, rt = active[better], trial[better], rt[better]
        y[active], res[active] = trial, rt
        active = active[rt > 1e-15]
    return y, res


def _candidates(c1, c2, sigma1, nu, F1, F2, q, kappa, imag_tol):
    """The unpolished states of every row from the closed forms of the module doc, as
    Cartesian states in slots (N, MAX_STATES, 4) (NaN where a slot has none; a row's
    candidates in the order of the one-row formulas, from its first slot), and the rows with
    a continuum. Each row's arithmetic is the same sequence of IEEE operations as the
    formulas in Python's complex arithmetic, over all rows at once."""
    N, M = c1.shape[0], MAX_STATES
    y = np.full((N, M, 4), np.nan)
    continuum = np.zeros(N, bool)

    def put(rows, slots, Z1, Z2):
        for i, x in enumerate((2 * Z1[0], -2 * Z1[1], 2 * Z2[0], -2 * Z2[1])):
            y[rows, slots, i] = x

    t = _mul(_HALF_J, _real(c1))
    D = sigma1 - t[0], 0.0 - t[1]                     # sigma1 - 0.5j c1
    t = _mul(_HALF_J, _real(c2))
    G = _mul(D, (nu - t[0], 0.0 - t[1]))              # D (nu - 0.5j c2)
    H = kappa * q
    K = -0.5 * kappa * F1
    L = _mul(_mul(_real(0.5), D), _real(F2))          # 0.5 D F2
    F1h, F2h = 0.5 * F1, 0.5 * F2
    zero_D = (D[0] == 0) & (D[1] == 0)
    zero_L = ~zero_D & (L[0] == 0) & (L[1] == 0)
    generic = ~zero_D & ~zero_L

    # sigma1 = c1 = 0: q Z2^2 = F1/2 (f2 = 0: one of the mirror pair)
    rows = np.nonzero(zero_D & (F1h > 0))[0]
    r = np.sqrt(F1h[rows] / q[rows])
    for jj in range(2 if rows.size else 0):
        k = np.arange(rows.size) if jj == 0 else np.nonzero(F2h[rows] != 0)[0]
        n = rows[k]
        rr = r[k] if jj == 0 else -r[k]
        z2 = rr + 0.0, 0.0 + 0.0 * rr                 # (+-r) + 0j
        num = _mul(_sub_real(_mul(_MINUS_J, _real(nu[n])), 0.5 * c2[n]), z2)
        t = _mul(_J, _real(F2h[n]))
        num = num[0] - t[0], num[1] - t[1]            # (-1j nu - c2/2) Z2 - 1j F2/2
        den = _mul(_mul(_J, _real(kappa[n])), (z2[0], -z2[1]))   # 1j kappa conj(Z2)
        put(n, jj, _div(num, den), z2)
    continuum |= zero_D & ~(F1h > 0) & (F2h == 0)

    # f2 = 0: the trivial swing, and the saturated pair |g(s)| = |K|
    rows = np.nonzero(zero_L)[0]
    if rows.size:
        Dr = D[0][rows], D[1][rows]
        Gr, Hr, Kr, F1r, qr = (G[0][rows], G[1][rows]), H[rows], K[rows], F1h[rows], q[rows]
        put(rows, 0, _div(_real(-F1r), Dr), _real(0.0))
        disc = Kr * Kr - Gr[1] * Gr[1]
        has = (Kr != 0) & (disc >= 0)
        root = np.sqrt(np.where(has, disc, 0.0))
        for slot, sign in ((1, 1.0), (2, -1.0)):
            s = (-Gr[0] + sign * root) / Hr
            ok = has & (s > 0)
            if sign < 0:
                ok &= root != 0
            k = np.nonzero(ok)[0]
            g = _add_real((Gr[0][k], Gr[1][k]), Hr[k] * s[k])
            w = _div(_real(-Kr[k]), g)                    # -K / g
            half = _mul(_HALF_J, _real(np.arctan2(w[1], w[0])))
            e = np.exp(_complex(half))
            z2 = _mul(_real(np.sqrt(s[k])), (e.real, e.imag))
            flip = (z2[0] < 0) | ((z2[0] == 0) & (z2[1] < 0))
            z2 = np.where(flip, -z2[0], z2[0]), np.where(flip, -z2[1], z2[1])
            # the representative with |theta2| <= pi/2 (-z2, its mirror image, is not listed)
            Z1 = _div(_sub_real(_mul(_mul(_real(qr[k]), z2), z2), F1r[k]), (Dr[0][k], Dr[1][k]))
            put(rows[k], slot, Z1, z2)
        continuum[rows] = (Kr == 0) & (Gr[1] == 0) & (-Gr[0] / Hr > 0)

    # generic: the real roots s >= 0 of P(s), degree 5
    rows = np.nonzero(generic)[0]
    if rows.size:
        Dg, Hg, Kg, F1g, qg = (D[0][rows], D[1][rows]), H[rows], K[rows], F1h[rows], q[rows]
        Gr, Gi = G[0][rows], G[1][rows]
        Lg = L[0][rows], L[1][rows]
        m0, m1, m2 = Gr * Gr + Gi * Gi, 2 * Gr * Hg, Hg * Hg          # |g|^2
        L2 = _mul(Lg, Lg)
        e0, e1 = L2[0] * Gr + L2[1] * Gi, L2[0] * Hg               # Re(L^2 conj g)
        k0 = m0 - Kg * Kg                                         # |g|^2 - K^2
        aL = np.hypot(*Lg)
        aL = aL * aL
        P = np.stack([aL * (m0 + Kg * Kg) - 2 * Kg * e0,
                      aL * m1 - 2 * Kg * e1 - k0 * k0,
                      aL * m2 - 2 * k0 * m1,
                      -(m1 * m1 + 2 * k0 * m2),
                      -2 * m1 * m2,
                      -m2 * m2], -1)
        C = np.zeros((rows.size, 5, 5))
        C[:, np.arange(1, 5), np.arange(4)] = 1.0
        C[:, :, 4] = -P[:, :5] / P[:, 5:]
        roots = np.linalg.eigvals(C.astype(np.complex128))
        re, im = roots.real, roots.imag
        real = (np.abs(im) <= imag_tol * (1 + np.hypot(re, im))) & (re >= -imag_tol)
        sr = np.where(0.0 > re, 0.0, re)              # max(Re s, 0) as Python's max
        g = Gr[:, None] + Hg[:, None] * sr, np.repeat(Gi[:, None] + 0.0, 5, axis=1)
        det = np.hypot(*g)
        det = det * det - Kg[:, None] * Kg[:, None]
        real &= det != 0
        # the real candidates of a row in the order of its eigenvalues, in its first slots
        order = np.argsort(~real, axis=1, kind="stable")
        i, j = np.nonzero(np.arange(5)[None, :] < real.sum(axis=1)[:, None])
        e = order[i, j]
        gs, dets = (g[0][i, e], g[1][i, e]), det[i, e]
        Li = Lg[0][i], Lg[1][i]
        a = _mul((-Li[0], -Li[1]), (gs[0], -gs[1]))
        b = _mul(_real(Kg[i]), (Li[0], -Li[1]))
        z2 = _div((a[0] + b[0], a[1] + b[1]), _real(dets))      # (-L conj g + K conj L) / det
        Z1 = _div(_sub_real(_mul(_mul(_real(qg[i]), z2), z2), F1g[i]), (Dg[0][i], Dg[1][i]))
        put(rows[i], j, Z1, z2)
    return y, continuum


def _state_rows(c1, c2, sigma1, nu, F1, F2, q, kappa, imag_tol=IMAG_TOL,
                residual_tol=RESIDUAL_TOL, newton_steps=NEWTON_STEPS):
    """Every steady state of each parameter row (see the module doc), polished, deduplicated
    and sorted by (a2, a1, theta2): ``(cart (N, MAX_STATES, 4), resid (N, MAX_STATES),
    continuum (N,))``, Cartesian states and residuals NaN padded. numpy over all rows at
    once: the candidates in slots, Newton on every candidate together, then the
    duplicates (in slot order) and the ordering."""
    N, M = c1.shape[0], MAX_STATES
    with np.errstate(all="ignore"):     # the closed forms' degenerate cases, overflow in Newton
        y, continuum = _candidates(c1, c2, sigma1, nu, F1, F2, q, kappa, imag_tol)
        resid = np.full((N, M), np.nan)
        row, slot = np.nonzero(np.all(np.isfinite(y), axis=-1))
        yp, res = _polish(y[row, slot],
                          Flow(*(c[row] for c in (c1, c2, sigma1, nu, F1, F2, q, kappa))),
                          newton_steps)
    ok = res <= residual_tol
    y[:] = np.nan
    y[row[ok], slot[ok]], resid[row[ok], slot[ok]] = yp[ok], res[ok]
    # a state within 1e-7 (1 + its largest component) of one kept in an earlier slot is that state
    kept = np.isfinite(resid)
    tol = 1e-7 * (1 + np.max(np.abs(y), axis=-1))
    near = np.max(np.abs(y[:, None, :, :] - y[:, :, None, :]), axis=-1) <= tol[:, :, None]
    for j in range(1, M):       # near[n, j, k]: state j within the tolerance of state k
        kept[:, j] &= ~np.any(kept[:, :j] & near[:, j, :j], axis=1)
    y[~kept], resid[~kept] = np.nan, np.nan
    # ordered by (a2, a1, theta2), stable, the empty slots last
    a2, a1 = np.hypot(y[..., 2], y[..., 3]), np.hypot(y[..., 0], y[..., 1])
    th2 = np.arctan2(y[..., 3], y[..., 2])
    order = np.lexsort((th2, a1, a2, ~kept), axis=1)
    n = np.arange(N)[:, None]
    return y[n, order], resid[n, order], continuum


def solve(fl: Flow) -> SteadyStates:
    """Every steady state of the 1:2 slow flow with its stability, for every parameter point
    (shape S of the flow); slots S + (MAX_STATES,), NaN padded, sorted by a2 then a1.

    Candidates, polishing and ordering in numpy over all points at once (``_state_rows``);
    the eigenvalues and the Routh-Hurwitz test in one batched call. No compiled kernel: the
    commands that only need steady states (``steady``, ``sweep``, ``map``) load no numba.
    """
    cols, S = _flat(fl)
    N = cols[0].shape[0]
    cart, resid, continuum = _state_rows(*cols)
    found = np.isfinite(resid)
    a1, a2 = np.hypot(cart[..., 0], cart[..., 1]), np.hypot(cart[..., 2], cart[..., 3])
    th1, th2 = np.arctan2(cart[..., 1], cart[..., 0]), np.arctan2(cart[..., 3], cart[..., 2])
    r2, s2 = np.nonzero(found)
    st = stability.of_jacobian(jacobian(cart[r2, s2], Flow(*(c[r2] for c in cols))))
    stable, marginal, rh, lam = stability_slots((N, MAX_STATES), r2, s2, st)

    def shaped(x):
        return x.reshape(S + x.shape[1:])

    return SteadyStates(
        a1=shaped(a1), a2=shaped(a2), theta1=shaped(th1), theta2=shaped(th2),
        count=shaped(found.sum(axis=1)), stable=shaped(stable), marginal=shaped(marginal),
        eigenvalues=shaped(lam), routh_hurwitz=shaped(rh), residual=shaped(resid),
        valid=shaped(found & (a1 <= VALID_MAX["a1"]) & (a2 <= VALID_MAX["a2"])),
        continuum=shaped(continuum))


def saturation_amplitude(fl: Flow):
    """a1 on the coupled branch with f2 = 0: |Z1| = |nu - i c2/2| / |kappa|, so
    a1 = 2 |nu - i c2/2| / |kappa| = sqrt(4 nu^2 + c2^2) / |kappa|, whatever the forcing."""
    return 2.0 * np.hypot(fl.nu, 0.5 * fl.c2) / np.abs(fl.kappa)


def threshold_forcing(fl: Flow):
    """F1 (= rx px^2 / 2) at which the trivial-swing state (a1 = F1 / |D|, f2 = 0) reaches the
    saturation amplitude: there it loses stability to the swing (|g(0)| = |K|, s = 0 is a
    root) and the coupled branch bifurcates from it."""
    D = np.hypot(fl.sigma1, 0.5 * fl.c1)
    return saturation_amplitude(fl) * D
