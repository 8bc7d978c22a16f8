"""A torus fitted to a sampled motion: least squares on the Fourier box.

An independent way to a :class:`~pendres.torus.fourier.Torus`: sample a settled
full-ODE run (or any quasi-periodic signal with base frequencies ``omega``) and fit
the real trigonometric polynomial of the box ``|k_j| <= H_j`` to it by linear least
squares. The fit is well conditioned when the samples span many beat periods of the
box, ``t_span >> 2 pi / min |k . omega - k' . omega|``; the residual of the fit is
returned so a caller can judge it.
"""

from __future__ import annotations

import numpy as np

from . import fourier as F


def _half_box(shape):
    """Lattice vectors k of the box with k > 0 in lexicographic order, k = 0 first."""
    hs = [(n - 1) // 2 for n in shape]
    ks = [np.zeros(len(shape), int)]
    grids = np.meshgrid(*[np.arange(-h, h + 1) for h in hs], indexing="ij")
    for k in np.stack([g.ravel() for g in grids], axis=1):
        nz = np.flatnonzero(k)
        if nz.size and k[nz[0]] > 0:
            ks.append(k)
    return np.array(ks)


def fit(t, samples, omega, shape):
    """Least-squares torus values of ``samples`` (C, T) taken at times ``t`` (T,).

    Returns ``(values (C, *shape), rms residual (C,))``; ``shape`` odd grid sizes, one
    per base frequency; the angles are ``theta = omega t`` (fourier's convention).
    """
    omega = np.asarray(omega, float)
    t = np.asarray(t, float)
    samples = np.atleast_2d(np.asarray(samples, float))
    F._check_grid(shape)
    ks = _half_box(shape)
    ph = np.outer(t, ks @ omega)                       # (T, K)
    X = np.hstack([np.cos(ph), np.sin(ph[:, 1:])])      # k = 0 has no sine
    coef, *_ = np.linalg.lstsq(X, samples.T, rcond=None)
    res = np.sqrt(np.mean((X @ coef - samples.T) ** 2, axis=0))
    angles = grid_angles(shape)
    gp = np.tensordot(ks, angles, axes=(1, 0))          # (K, *shape)
    K = ks.shape[0]
    values = (np.tensordot(coef[:K].T, np.cos(gp), axes=(1, 0))
              + np.tensordot(coef[K:].T, np.sin(gp[1:]), axes=(1, 0)))
    return values, res


def grid_angles(shape) -> np.ndarray:
    """The torus angles of the grid: (m, *shape)."""
    return np.stack(np.meshgrid(*[2 * np.pi * np.arange(n) / n for n in shape], indexing="ij"))
