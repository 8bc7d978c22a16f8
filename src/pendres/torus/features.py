"""What a table reports of a torus: components at the named frequencies, means, extrema.

All read off the torus's Fourier box (:meth:`pendres.torus.fourier.Torus.harmonic`):
the amplitude of z at px is ``|2 c_k|`` at the frame's lattice vector of px, and so on;
the means are ``c_0``; the extrema are those of the trigonometric interpolant over the
torus, located on a fine grid and refined by Newton (the supremum over the torus, i.e.
over the trajectory when the frequencies are incommensurate).
"""

from __future__ import annotations

import numpy as np

from ..trigpoly import extrema as trig_extrema
from .fourier import wavenumbers

FIELDS = ("z", "phi")


def extrema(torus) -> dict:
    """``{z_min, z_max, phi_min, phi_max}``: the supremum and infimum of the trigonometric
    interpolant over the torus (over the trajectory, when the frequencies are
    incommensurate), by :func:`pendres.trigpoly.extrema`: a fine grid, then Newton (a grid's
    own maximum falls short of the supremum by about ``A (pi / M)^2 / 2`` for a component of
    amplitude A on M points: 0.2 % for a spring dominated by its px component on the 45
    points of a box H1 = 5)."""
    c = torus.coefficients()
    ks = np.meshgrid(*[wavenumbers(n) for n in torus.shape], indexing="ij")
    K = np.stack([k.ravel() for k in ks], axis=1)
    out = {}
    for i, name in enumerate(FIELDS):
        out[f"{name}_min"], out[f"{name}_max"] = trig_extrema(K, c[i].ravel())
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
