"""Normal-form quantities at bifurcations of equilibria of y' = f(y), y in R^n.

* :func:`first_lyapunov` -- the first Lyapunov coefficient l1 at a Hopf point
  (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., eq. (3.20)):
  l1 < 0 supercritical (a stable cycle is born), l1 > 0 subcritical;
* :func:`hopf_test` -- a test function that vanishes where two eigenvalues of the
  Jacobian sum to zero (a Hopf pair +- i omega, or a neutral saddle +- lambda):
  the determinant of the bialternate product 2 J (.) I (Kuznetsov, sec. 10.2);
* :func:`hopf_frequency` -- omega of the critical pair.

The multilinear forms B (second derivatives) and C (third) are taken by central
differences of f unless supplied. For a vector field that is a polynomial of degree
at most 3 -- every slow flow of pendres -- these difference formulas are exact
whatever the step (the odd and even parts they cancel vanish), so only rounding
remains; for other fields the error is O(h^2).
"""

from __future__ import annotations

from typing import Callable

import numpy as np


def _bilinear(f, y0, h, vectorised=False):
    """Real symmetric B(u, v) = D^2 f(y0)[u, v] by central differences, extended to complex.

    ``vectorised``: ``f`` takes a stack of states (k, n) -> (k, n); the four points of a
    difference are then one call of f (the same sums in the same order: the same numbers)."""
    def real(u, v):
        if vectorised:
            F = f(np.stack([y0 + h * (u + v), y0 + h * (u - v), y0 - h * (u - v), y0 - h * (u + v)]))
            return (F[0] - F[1] - F[2] + F[3]) / (4.0 * h * h)
        return (f(y0 + h * (u + v)) - f(y0 + h * (u - v)) - f(y0 - h * (u - v))
                + f(y0 - h * (u + v))) / (4.0 * h * h)

    def B(u, v):
        ur, ui, vr, vi = u.real, u.imag, v.real, v.imag
        out = real(ur, vr).astype(complex)
        if np.any(ui) and np.any(vi):
            out -= real(ui, vi)
        if np.any(vi):
            out += 1j * real(ur, vi)
        if np.any(ui):
            out += 1j * real(ui, vr)
        return out
    return B


_SIGNS3 = [(s1, s2, s3) for s1 in (1.0, -1.0) for s2 in (1.0, -1.0) for s3 in (1.0, -1.0)]


def _trilinear(f, y0, h, vectorised=False):
    """Real symmetric C(u, v, w) = D^3 f(y0)[u, v, w] by central differences, extended to complex.

    ``vectorised``: as in :func:`_bilinear` (the points of every real part of a complex C in
    one call of f)."""
    def points(u, v, w):
        return [y0 + h * (s1 * u + s2 * v + s3 * w) for s1, s2, s3 in _SIGNS3]

    def combine(F):
        acc = 0.0
        for i, (s1, s2, s3) in enumerate(_SIGNS3):
            acc = acc + s1 * s2 * s3 * F[i]
        return acc / (8.0 * h ** 3)

    def real(u, v, w):
        acc = 0.0
        for s1, s2, s3 in _SIGNS3:
            acc = acc + s1 * s2 * s3 * f(y0 + h * (s1 * u + s2 * v + s3 * w))
        return acc / (8.0 * h ** 3)

    def C(u, v, w):
        terms = []          # (coefficient, real arguments) of the real parts, in order
        for a, ca in ((u.real, 1.0), (u.imag, 1j)):
            if not np.any(a):
                continue
            for b, cb in ((v.real, 1.0), (v.imag, 1j)):
                if not np.any(b):
                    continue
                for c, cc in ((w.real, 1.0), (w.imag, 1j)):
                    if not np.any(c):
                        continue
                    terms.append((ca * cb * cc, (a, b, c)))
        if vectorised and terms:
            F = f(np.stack([p for _, args in terms for p in points(*args)]))
            k = len(_SIGNS3)
            values = [combine(F[i * k:(i + 1) * k]) for i in range(len(terms))]
        else:
            values = [real(*args) for _, args in terms]
        out = 0j
        for (coef, _), val in zip(terms, values):
            out = out + coef * val
        return np.asarray(out, complex)
    return C


def _jacobian_fd(f, y0, h):
    """Five-point differences: exact for polynomials of degree <= 4 (rounding aside)."""
    n = y0.size
    cols = [(8.0 * (f(y0 + h * e) - f(y0 - h * e)) - (f(y0 + 2 * h * e) - f(y0 - 2 * h * e)))
            / (12.0 * h) for e in np.eye(n)]
    return np.stack(cols, axis=-1)


def hopf_frequency(J) -> float:
    """omega > 0 of the eigenvalue pair of J closest to the imaginary axis (with Im > 0)."""
    lam = np.linalg.eigvals(np.asarray(J, float))
    pos = lam[lam.imag > 0]
    if pos.size == 0:
        raise ValueError("the Jacobian has no complex eigenvalue pair: not a Hopf point")
    return float(pos[np.argmin(np.abs(pos.real))].imag)


def first_lyapunov(f: Callable, y0, J=None, *, h: float | None = None,
                   B: Callable | None = None, C: Callable | None = None,
                   vectorised: bool = False) -> float:
    """First Lyapunov coefficient l1 of y' = f(y) at the Hopf point y0.

    The multilinear forms are taken by differences with steps h and 2h and
    Richardson-extrapolated (error O(h^4) for a general field, exact up to rounding
    for a polynomial of degree <= 3); default h = 1e-2 max(1, |y0|_inf). See
    :func:`_first_lyapunov` for the formula. ``vectorised``: f takes a stack of states
    (k, n) -> (k, n), and the points of each difference go to it in one call (the same value).
    """
    y0 = np.asarray(y0, float)
    if B is not None and C is not None:
        return _first_lyapunov(f, y0, J, h=h or 1e-3, B=B, C=C)
    if h is None:
        h = 1e-2 * max(1.0, float(np.max(np.abs(y0))))
    l_h = _first_lyapunov(f, y0, J, h=h, B=B, C=C, vectorised=vectorised)
    l_2h = _first_lyapunov(f, y0, J, h=2 * h, B=B, C=C, vectorised=vectorised)
    return (4.0 * l_h - l_2h) / 3.0


def lyapunov_scale(f: Callable, y0, J, *, h: float, B: Callable, C: Callable) -> float:
    """The size l1 is made of: the sum of the magnitudes of the three terms of
    :func:`_first_lyapunov` over 2 omega. l1 far below it is zero to rounding (an undamped
    flow, whose Hopf points are all degenerate, has l1 ~ 1e-18 of it)."""
    return _first_lyapunov(f, y0, J, h=h, B=B, C=C, scale=True)


def _first_lyapunov(f: Callable, y0, J=None, *, h: float,
                    B: Callable | None = None, C: Callable | None = None, scale: bool = False,
                    vectorised: bool = False) -> float:
    """First Lyapunov coefficient l1 of y' = f(y) at the Hopf point y0.

    ``f(y) -> (n,)`` at the bifurcation parameter; ``J`` its Jacobian at y0 (by
    differences when absent); ``B(u, v)``, ``C(u, v, w)`` the multilinear forms
    (complex arguments) if known. With A q = i omega q, A^T p = -i omega p,
    <p, q> = 1 (<p, v> = conj(p) . v)::

        l1 = Re[<p, C(q, q, qbar)> - 2 <p, B(q, A^-1 B(q, qbar))>
                + <p, B(qbar, (2 i omega - A)^-1 B(q, q))>] / (2 omega)

    normalised as in Kuznetsov's (3.20) (<q, q> = 1): in the coordinate z of
    y = z q + conj(z q) the normal form is z' = (mu + i omega) z + c1 z |z|^2 with
    Re c1 = omega l1, so the cycle born at the Hopf point has |z|^2 = -mu / (omega l1).
    (For z' = i omega z + c z |z|^2 written in (Re z, Im z), l1 = 2 Re(c) / omega.)
    """
    y0 = np.asarray(y0, float)
    n = y0.size
    fy = lambda y: np.asarray(f(y), float)  # noqa: E731
    A = np.asarray(J, float) if J is not None else _jacobian_fd(fy, y0, h)
    B = B or _bilinear(fy, y0, h, vectorised)
    C = C or _trilinear(fy, y0, h, vectorised)
    omega = hopf_frequency(A)
    lam, vec = np.linalg.eig(A)
    q = vec[:, np.argmin(np.abs(lam - 1j * omega))]
    q = q / np.linalg.norm(q)
    lamT, vecT = np.linalg.eig(A.T)
    p = vecT[:, np.argmin(np.abs(lamT + 1j * omega))]
    p = p / np.conj(np.vdot(p, q))          # so that vdot(p, q) = conj(p) . q = 1
    qb = np.conj(q)
    b_qqb = B(q, qb)
    b_qq = B(q, q)
    terms = (np.vdot(p, C(q, q, qb)),
             -2.0 * np.vdot(p, B(q, np.linalg.solve(A, b_qqb))),
             np.vdot(p, B(qb, np.linalg.solve(2j * omega * np.eye(n) - A, b_qq))))
    if scale:
        return float(sum(abs(t) for t in terms) / (2.0 * omega))
    return float(sum(terms).real / (2.0 * omega))


def bialternate(J) -> np.ndarray:
    """The bialternate product 2 J (.) I, shape (m, m) with m = n (n - 1) / 2.

    Its eigenvalues are lambda_i + lambda_j (i < j) over the eigenvalues of J.
    Rows and columns are indexed by pairs (p, q), p > q, in lexicographic order.
    """
    J = np.asarray(J, float)
    n = J.shape[-1]
    pairs = [(p, q) for p in range(1, n) for q in range(p)]
    m = len(pairs)
    out = np.zeros(J.shape[:-2] + (m, m))
    for a, (p, q) in enumerate(pairs):
        for b, (r, s) in enumerate(pairs):
            if r == q:
                out[..., a, b] = -J[..., p, s]
            elif r != p and s == q:
                out[..., a, b] = J[..., p, r]
            elif r == p and s == q:
                out[..., a, b] = J[..., p, p] + J[..., q, q]
            elif r == p and s != q:
                out[..., a, b] = J[..., q, s]
            elif s == p:
                out[..., a, b] = -J[..., q, r]
    return out


def hopf_test(J) -> np.ndarray:
    """det(2 J (.) I) = prod_{i<j} (lambda_i + lambda_j): zero at a Hopf point (or a
    neutral saddle). Broadcasts over leading axes of ``J (..., n, n)``."""
    return np.linalg.det(bialternate(J))
