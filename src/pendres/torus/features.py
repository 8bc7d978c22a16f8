"""What a table reports of a torus: components at the named frequencies, means, extrema.

All read off the torus's Fourier box (:meth:`pendres.torus.fourier.Torus.harmonic`):
the amplitude of z at px is ``|2 c_k|`` at the frame's lattice vector of px, and so on;
the means are ``c_0``; the extrema are the supremum and infimum of the trigonometric
interpolant over the torus (i.e. over the trajectory when the frequencies are
incommensurate), searched on a grid four times finer than the box and polished by Newton.
"""

from __future__ import annotations

import numpy as np

from .fourier import resample, wavenumbers

FIELDS = ("z", "phi")
#: Refinement of the grid on which the extrema are searched, and the number of its best
#: points polished by Newton on the interpolant's gradient.
EXTREMA_REFINE = 4
EXTREMA_CANDIDATES = 3


def _polish(c, grids, theta, sign, iterations: int = 8):
    """Newton on grad U = 0 from ``theta`` (m,) for the trigonometric polynomial with
    coefficients ``c`` (FFT order) on the wavenumber ``grids``: the better of the start
    and the end, ``sign * U`` compared."""
    def terms(th):
        return c * np.exp(1j * sum(k * t for k, t in zip(grids, th)))

    start = float(terms(theta).sum().real)
    th = np.array(theta, float)
    for _ in range(iterations):
        ph = terms(th)
        ik = [1j * k * ph for k in grids]
        grad = np.array([float(a.sum().real) for a in ik])
        hess = np.array([[float((1j * q * a).sum().real) for q in grids] for a in ik])
        try:
            step = np.linalg.solve(hess, grad)
        except np.linalg.LinAlgError:
            return start
        if not np.all(np.isfinite(step)) or np.max(np.abs(step)) > 0.5:
            return start            # left the grid point's cell: keep the grid value
        th = th - step
        if np.max(np.abs(step)) < 1e-12:
            break
    end = float(terms(th).sum().real)
    return end if sign * end >= sign * start else start


def extrema(torus) -> dict:
    """``{z_min, z_max, phi_min, phi_max}``: the supremum and infimum of the interpolant
    over the torus (over the trajectory, when the frequencies are incommensurate).

    Searched on a grid :data:`EXTREMA_REFINE` times finer than the box, then polished by
    Newton on the gradient of the trigonometric polynomial from its best
    :data:`EXTREMA_CANDIDATES` points (the grid's own maximum falls short of the
    supremum by about ``A (pi / M)^2 / 2`` for a component of amplitude A on M points:
    0.2 % for a spring dominated by its px component on the 45 points of a box H1 = 5).
    """
    shape = tuple(EXTREMA_REFINE * n + 1 for n in torus.shape)
    v = resample(torus.values, torus.m, shape)
    coeffs = torus.coefficients()
    grids = np.meshgrid(*[wavenumbers(n).astype(float) for n in torus.shape], indexing="ij")
    out = {}
    for c, name in enumerate(FIELDS):
        for sign, key in ((1.0, "max"), (-1.0, "min")):
            flat = sign * v[c].reshape(-1)
            top = np.argsort(flat)[::-1][:EXTREMA_CANDIDATES]
            best = float(flat[top[0]])
            for i in top:
                idx = np.unravel_index(i, shape)
                theta0 = np.array([2 * np.pi * j / n for j, n in zip(idx, shape)])
                val = _polish(coeffs[c], grids, theta0, sign)
                best = max(best, sign * val)
            out[f"{name}_{key}"] = float(sign * best)
    return out


def features(torus, fr) -> dict:
    """The reported quantities of ``torus`` in frame ``fr`` (a flat dict of floats).

    ``<field>_<freq>``: amplitude of z or phi at each named frequency of the frame;
    ``<field>_mean``; extrema; ``a1, theta1, a2, theta2``: the components the slow
    flow's amplitudes describe (z = a1 cos(k . theta - theta1), ...), NaN where absent;
    ``H``, ``residual``, ``truncation`` from the solver's info.
    """
    out = {}
    for name, k in fr.named.items():
        h = torus.harmonic(k)
        for c, field in enumerate(FIELDS):
            out[f"{field}_{name}"] = float(abs(h[c]))
    mean = torus.harmonic((0,) * torus.m).real
    out["z_mean"], out["phi_mean"] = float(mean[0]), float(mean[1])
    out.update(extrema(torus))
    for j, (c, k) in enumerate(fr.slow):
        if k is None:
            a, th = 0.0, float("nan")
        else:
            h = torus.harmonic(k)[c]
            a, th = float(abs(h)), float(-np.angle(h))
        out[f"a{j + 1}"], out[f"theta{j + 1}"] = a, th
    info = torus.info or {}
    out["residual"] = float(info.get("residual", np.nan))
    trunc = info.get("truncation") or [np.nan]
    out["truncation"] = float(max(trunc))
    H = list(info.get("H") or [(n - 1) // 2 for n in torus.shape])
    out["H1"] = int(H[0])
    out["H2"] = int(H[1]) if len(H) > 1 else 0
    return out
