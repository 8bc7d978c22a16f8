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
"""

from __future__ import annotations

import numpy as np
from ...jit import njit

from ... import stability
from ..base import RESIDUAL_TOL, VALID_MAX, SteadyStates, flat_array, stability_slots
from .flow import _FIELDS, Flow, jacobian, kernel

#: Root slots: 5 roots of P (generic), or 1 + 2 (F2 = 0, mirror images not listed), or 2 (D = 0).
MAX_STATES = 5

#: Companion eigenvalues s are real candidates when |Im s| <= IMAG_TOL * (1 + |s|).
IMAG_TOL = 1e-5

NEWTON_STEPS = 6


def _flat(fl: Flow):
    b = fl.broadcast()
    S = b.c1.shape
    return [flat_array(getattr(b, k)) for k in _FIELDS], S


@njit(cache=True)
def _rhs1(y, p, out):
    kernel(0.0, y, p, out)


@njit(cache=True)
def _residual1(y, p):
    """Scaled residual of one state (as ``residual``)."""
    u1, v1, u2, v2 = abs(y[0]), abs(y[1]), abs(y[2]), abs(y[3])
    h1, h2, s1, nu, F1, F2, q, k2 = (abs(0.5 * p[0]), abs(0.5 * p[1]), abs(p[2]), abs(p[3]),
                                     abs(p[4]), abs(p[5]), abs(p[6]), abs(0.5 * p[7]))
    sc0 = h1 * u1 + s1 * v1 + q * u2 * v2
    sc1 = s1 * u1 + h1 * v1 + 0.5 * q * (u2 * u2 + v2 * v2) + F1
    sc2 = h2 * u2 + nu * v2 + k2 * (u1 * v2 + v1 * u2)
    sc3 = nu * u2 + h2 * v2 + k2 * (u1 * u2 + v1 * v2) + F2
    r = np.empty(4)
    _rhs1(y, p, r)
    worst = 0.0
    for i, sc in enumerate((sc0, sc1, sc2, sc3)):
        v = abs(r[i]) / sc if sc > 0 else abs(r[i])
        if v > worst:
            worst = v
    return worst


@njit(cache=True)
def _jacobian1(y, p, J):
    u1, v1, u2, v2 = y[0], y[1], y[2], y[3]
    h1, h2, s1, nu, q, k2 = 0.5 * p[0], 0.5 * p[1], p[2], p[3], p[6], 0.5 * p[7]
    J[0, 0], J[0, 1], J[0, 2], J[0, 3] = -h1, -s1, q * v2, q * u2
    J[1, 0], J[1, 1], J[1, 2], J[1, 3] = s1, -h1, -q * u2, q * v2
    J[2, 0], J[2, 1], J[2, 2], J[2, 3] = k2 * v2, -k2 * u2, -h2 - k2 * v1, -nu + k2 * u1
    J[3, 0], J[3, 1], J[3, 2], J[3, 3] = k2 * u2, k2 * v2, nu + k2 * u1, -h2 + k2 * v1


@njit(cache=True)
def _polish(y, p, steps):
    """Newton on the Cartesian equations; a step is kept only if it lowers the residual."""
    res = _residual1(y, p)
    J = np.empty((4, 4))
    r = np.empty(4)
    for _ in range(steps):
        if not res > 1e-15:
            break
        _jacobian1(y, p, J)
        _rhs1(y, p, r)
        if abs(np.linalg.det(J)) < 1e-300:
            break
        trial = y - np.linalg.solve(J, r)
        rt = _residual1(trial, p)
        if not rt < res:
            break
        y, res = trial, rt
    return y, res


@njit(cache=True)
def _state_rows(c1, c2, sigma1, nu, F1, F2, q, kappa, imag_tol, residual_tol, newton_steps,
                out, resid, continuum):
    """Every steady state of each parameter row (see the module doc), polished, deduplicated
    and sorted by (a2, a1, theta2): ``out (N, MAX_STATES, 4)`` Cartesian, NaN padded;
    ``resid (N, MAX_STATES)``; ``continuum (N,)``."""
    N = c1.shape[0]
    M = out.shape[1]
    p = np.empty(8)
    Z1 = np.empty(M, np.complex128)
    Z2 = np.empty(M, np.complex128)
    C = np.zeros((5, 5))
    kept = np.empty((M, 4))
    kres = np.empty(M)
    for n in range(N):
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7] = (c1[n], c2[n], sigma1[n], nu[n], F1[n],
                                                          F2[n], q[n], kappa[n])
        D = sigma1[n] - 0.5j * c1[n]
        G = D * (nu[n] - 0.5j * c2[n])
        H = kappa[n] * q[n]
        K = -0.5 * kappa[n] * F1[n]
        L = 0.5 * D * F2[n]
        F1h, F2h = 0.5 * F1[n], 0.5 * F2[n]
        m = 0
        continuum[n] = False
        if D == 0:                      # sigma1 = c1 = 0: q Z2^2 = F1/2
            if F1h > 0:
                r = np.sqrt(F1h / q[n])
                for jj in range(1 if F2h == 0 else 2):   # f2 = 0: one of the mirror pair
                    z2 = (r if jj == 0 else -r) + 0j
                    Z2[m] = z2
                    Z1[m] = ((-1j * nu[n] - 0.5 * c2[n]) * z2 - 1j * F2h) / (1j * kappa[n] * np.conj(z2))
                    m += 1
            else:
                continuum[n] = F2h == 0
        elif L == 0:                    # f2 = 0: trivial swing + saturated pairs
            Z2[m] = 0.0
            Z1[m] = -F1h / D
            m += 1
            disc = K * K - G.imag * G.imag
            if K != 0 and disc >= 0:
                root = np.sqrt(disc)
                for sign in (1.0, -1.0):
                    if sign < 0 and root == 0:
                        break
                    s = (-G.real + sign * root) / H
                    if s > 0:
                        g = G + H * s
                        z2 = np.sqrt(s) * np.exp(0.5j * np.angle(-K / g))
                        if z2.real < 0 or (z2.real == 0 and z2.imag < 0):
                            z2 = -z2            # the representative with |theta2| <= pi/2
                        Z2[m] = z2              # (-z2, its mirror image, is not listed)
                        Z1[m] = (q[n] * z2 * z2 - F1h) / D
                        m += 1
            if K == 0 and G.imag == 0 and -G.real / H > 0:
                continuum[n] = True
        else:                           # generic: the real roots s >= 0 of P(s), degree 5
            Gr, Gi = G.real, G.imag
            m0, m1, m2 = Gr * Gr + Gi * Gi, 2 * Gr * H, H * H          # |g|^2
            L2 = L * L
            e0, e1 = L2.real * Gr + L2.imag * Gi, L2.real * H          # Re(L^2 conj g)
            k0 = m0 - K * K                                           # |g|^2 - K^2
            aL = abs(L) ** 2
            P = np.zeros(6)
            P[0] = aL * (m0 + K * K) - 2 * K * e0
            P[1] = aL * m1 - 2 * K * e1 - k0 * k0
            P[2] = aL * m2 - 2 * k0 * m1
            P[3] = -(m1 * m1 + 2 * k0 * m2)
            P[4] = -2 * m1 * m2
            P[5] = -m2 * m2
            C[:, :] = 0.0
            for i in range(4):
                C[i + 1, i] = 1.0
            for i in range(5):
                C[i, 4] = -P[i] / P[5]
            roots = np.linalg.eigvals(C.astype(np.complex128))
            for s in roots:
                if abs(s.imag) <= imag_tol * (1 + abs(s)) and s.real >= -imag_tol:
                    sr = max(s.real, 0.0)
                    g = G + H * sr
                    det = abs(g) ** 2 - K * K
                    if det == 0:
                        continue
                    z2 = (-L * np.conj(g) + K * np.conj(L)) / det
                    Z2[m] = z2
                    Z1[m] = (q[n] * z2 * z2 - F1h) / D
                    m += 1
        # polish, keep converged, drop duplicates
        nk = 0
        for j in range(m):
            y = np.array([2 * Z1[j].real, -2 * Z1[j].imag, 2 * Z2[j].real, -2 * Z2[j].imag])
            if not np.all(np.isfinite(y)):
                continue
            y, res = _polish(y, p, newton_steps)
            if not res <= residual_tol:
                continue
            tol = 1e-7 * (1 + np.max(np.abs(y)))
            dup = False
            for k in range(nk):
                if np.max(np.abs(kept[k] - y)) <= tol:
                    dup = True
                    break
            if not dup:
                kept[nk] = y
                kres[nk] = res
                nk += 1
        # insertion sort by (a2, a1, theta2)
        for i in range(nk):
            out[n, i] = kept[i]
            resid[n, i] = kres[i]
        for i in range(1, nk):
            j = i
            while j > 0 and _key_less(out[n, j], out[n, j - 1]):
                tmp = out[n, j].copy()
                out[n, j] = out[n, j - 1]
                out[n, j - 1] = tmp
                t = resid[n, j]
                resid[n, j] = resid[n, j - 1]
                resid[n, j - 1] = t
                j -= 1
        for i in range(nk, M):
            out[n, i] = np.nan
            resid[n, i] = np.nan


@njit(cache=True)
def _key_less(a, b):
    ka = (np.hypot(a[2], a[3]), np.hypot(a[0], a[1]), np.arctan2(a[3], a[2]))
    kb = (np.hypot(b[2], b[3]), np.hypot(b[0], b[1]), np.arctan2(b[3], b[2]))
    return ka < kb


def solve(fl: Flow) -> SteadyStates:
    """Every steady state of the 1:2 slow flow with its stability, for every parameter point
    (shape S of the flow); slots S + (MAX_STATES,), NaN padded, sorted by a2 then a1.

    Candidates, polishing and ordering run in one compiled loop over the points
    (``_state_rows``); the eigenvalues and the Routh-Hurwitz test in one batched call.
    """
    cols, S = _flat(fl)
    N = cols[0].shape[0]
    cart = np.empty((N, MAX_STATES, 4))
    resid = np.empty((N, MAX_STATES))
    continuum = np.empty(N, np.bool_)
    _state_rows(*cols, IMAG_TOL, RESIDUAL_TOL, NEWTON_STEPS, cart, resid, continuum)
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
