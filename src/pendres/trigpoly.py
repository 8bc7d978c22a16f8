"""Extrema of a real trigonometric polynomial on the m-torus (m = 1 or 2).

x(theta) = Re sum_k A_k exp(i k . theta), k integer lattice vectors (K, m), A_k complex (K,).
The supremum over the torus is the largest value a quasi-periodic motion with these
harmonics comes arbitrarily close to (over the trajectory, when the base frequencies are
incommensurate): how far it swings in the long run.

:func:`extrema` samples x on a grid of :data:`SAMPLES` points per period of
the highest harmonic in each direction (an inverse FFT of the coefficients), then refines the best local maxima (and minima)
of the grid by Newton's method on the gradient (analytic gradient and Hessian). A grid
alone is off by up to x'' h^2 / 8 (h the grid step): 3e-4 of the amplitude of a
harmonic sampled 8 times per period (enough to tell the basins apart); the refinement
leaves rounding.
"""

from __future__ import annotations

import numpy as np

#: Grid points per period of the highest harmonic of each direction.
SAMPLES = 8
#: Grid local maxima refined by Newton.
CANDIDATES = 4
NEWTON_STEPS = 20


def _eval(K, A, theta):
    """x, gradient (m,), Hessian (m, m) at ``theta`` (m,)."""
    e = A * np.exp(1j * (K @ theta))
    re, im = e.real, e.imag            # real products: numpy's mixed complex-real ones are slow
    return float(re.sum()), -(K.T @ im), -(K.T * re) @ K


def _refine(K, A, theta, sign):
    best = None
    for _ in range(NEWTON_STEPS):
        x, g, H = _eval(K, A, theta)
        if best is None or sign * x > sign * best[0]:
            best = (x, theta.copy())
        try:
            step = np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(step)) or np.max(np.abs(step)) > 0.5:
            break                   # not in the extremum's basin: keep the best seen
        theta = theta - step
        if np.max(np.abs(step)) < 1e-13:
            x, _, _ = _eval(K, A, theta)
            if sign * x > sign * best[0]:
                best = (x, theta.copy())
            break
    return best[0]


def _grid(K, A, n, axes) -> np.ndarray:
    """x on the grid of ``n`` (m,) points per direction: for integer K an inverse FFT of the
    coefficients placed at ``k mod n`` (exact: every ``n_j >= 2 max |k_j| + 1``, no aliasing),
    else the separable sum ``sum_k A_k prod_j exp(i k_j theta_j)``."""
    m = K.shape[1]
    Ki = np.rint(K).astype(np.int64)
    if np.array_equal(Ki, K):
        C = np.zeros(tuple(n), complex)
        np.add.at(C, tuple(Ki[:, j] % n[j] for j in range(m)), A)
        return np.fft.ifftn(C).real * float(np.prod(n))
    phase = [np.exp(1j * np.outer(K[:, j], axes[j])) for j in range(m)]     # (T, n_j)
    if m == 1:
        return np.real(A @ phase[0])
    # contiguous: numpy's complex product of a transposed operand bypasses BLAS (~1000x slower)
    return np.real(np.ascontiguousarray((A[:, None] * phase[0]).T) @ phase[1])


def extrema(K, A) -> tuple[float, float]:
    """(min, max) over the torus of x(theta) = Re sum_k A_k exp(i k . theta).

    ``K`` (T, m) integer lattice vectors, ``A`` (T,) complex amplitudes (a constant term
    is the vector k = 0)."""
    K = np.atleast_2d(np.asarray(K, float))
    A = np.asarray(A, complex)
    m = K.shape[1]
    n = [max(SAMPLES * int(np.max(np.abs(K[:, j]))), 8) for j in range(m)]
    axes = [2 * np.pi * np.arange(nj) / nj for nj in n]
    grid = _grid(K, A, n, axes)
    out = []
    for sign in (-1.0, 1.0):
        flat = sign * grid
        local = np.ones_like(flat, bool)
        for j in range(m):
            local &= (flat >= np.roll(flat, 1, axis=j)) & (flat >= np.roll(flat, -1, axis=j))
        idx = np.flatnonzero(local.ravel())
        idx = idx[np.argsort(flat.ravel()[idx])[::-1][:CANDIDATES]]
        vals = [sign * flat.ravel()[idx[0]]] if idx.size else [sign * flat.max()]
        for i in idx:
            theta = np.array([axes[j][u] for j, u in enumerate(np.unravel_index(i, flat.shape))])
            vals.append(_refine(K, A, theta, sign))
        out.append(float(sign * max(sign * v for v in vals)))
    return out[0], out[1]
