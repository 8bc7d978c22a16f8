"""Linear stability of steady states of the slow flow (section 6).

Two independent verdicts for each fixed point of the Cartesian slow flow, for a
Jacobian of any size n x n (the models have n = 4):

* the eigenvalues of the Jacobian (the model's ``jacobian``; for (44)-(47)
  ``models.primary.flow.jacobian_cartesian``);
* the Routh-Hurwitz test on the characteristic polynomial
  ``lambda^n + G1 lambda^(n-1) + ... + Gn`` whose coefficients are computed from the
  same Jacobian (G1 = -trace, ..., Gn = (-1)^n det). For n = 4 this is section 6's
  polynomial with Gamma_1..Gamma_4 and its four conditions; for other n the leading
  principal minors of the Hurwitz matrix, all positive.

The polar linearisation (51)-(54) is the same linear map in other coordinates
wherever a_i > 0, so the characteristic polynomial does not depend on the
choice; the Cartesian Jacobian is used because it is regular at a_i = 0.

A state is *marginal* when ``|max Re lambda| <= MARGINAL_RTOL * scale``, with
``scale`` the largest entry of ``|J|`` (the natural unit of the eigenvalues) or, where that
flags a state, the entries of the rows the leading eigenvector lives on
(:func:`local_scale`: a weakly damped mode next to a strongly damped one);
there (folds, Hopf points, undamped modes) the two verdicts may differ by
rounding and neither is reported as stable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Relative width of the band around Re(lambda) = 0 that counts as marginal.
#: Steady states next to a fold are only accurate to about sqrt(machine eps)
#: relative, so the eigenvalue that crosses zero there is known to ~1e-8 * |J|.
MARGINAL_RTOL = 1e-7


@dataclass(frozen=True)
class Stability:
    eigenvalues: np.ndarray     # (..., n) complex, sorted by decreasing real part
    max_real: np.ndarray        # (...,) max Re lambda
    stable: np.ndarray          # (...,) bool: max Re lambda < -tol
    marginal: np.ndarray        # (...,) bool: |max Re lambda| <= tol
    routh_hurwitz: np.ndarray   # (...,) bool: all Routh-Hurwitz conditions hold


def characteristic_coefficients(J):
    """Gamma_1..Gamma_n of det(lambda I - J) = lambda^n + G1 lambda^(n-1) + ... + Gn.

    From the power sums p_k = tr J^k by Newton's identities; Gn = (-1)^n det J directly.
    ``J`` has shape ``(..., n, n)``; the result ``(..., n)``. For n = 4 (section 6):
    lambda^4 + G1 l^3 + G2 l^2 + G3 l + G4.
    """
    J = np.asarray(J, dtype=float)
    if J.shape[-1] != 4:
        return _characteristic_coefficients_n(J)
    J2 = J @ J
    p1 = np.trace(J, axis1=-2, axis2=-1)
    p2 = np.trace(J2, axis1=-2, axis2=-1)
    p3 = np.einsum("...ij,...ji->...", J2, J)
    e1 = p1
    e2 = 0.5 * (e1 * p1 - p2)
    e3 = (e2 * p1 - e1 * p2 + p3) / 3.0
    out = np.empty(J.shape[:-2] + (4,))
    out[..., 0] = -e1
    out[..., 1] = e2
    out[..., 2] = -e3
    out[..., 3] = np.linalg.det(J) if J.size else 0.0
    return out


def _characteristic_coefficients_n(J):
    """:func:`characteristic_coefficients` for any n: e_k = (1/k) sum_i (-1)^(i-1) e_(k-i) p_i,
    G_k = (-1)^k e_k, the last one from the determinant."""
    n = J.shape[-1]
    out = np.empty(J.shape[:-2] + (n,))
    if n == 0:
        return out
    p = []
    power = J
    for _ in range(n):
        p.append(np.trace(power, axis1=-2, axis2=-1))
        power = power @ J
    e = [np.ones(J.shape[:-2])]
    for k in range(1, n + 1):
        e.append(sum((-1) ** (i - 1) * e[k - i] * p[i - 1] for i in range(1, k + 1)) / k)
    for k in range(1, n):
        out[..., k - 1] = (-1) ** k * e[k]
    out[..., n - 1] = (-1) ** n * np.linalg.det(J) if J.size else 0.0
    return out


def routh_hurwitz(gammas):
    """Whether every root of lambda^n + G1 lambda^(n-1) + ... + Gn has Re < 0 (``gammas``
    (..., n)). n = 4, section 6: G1 > 0, G1 G2 - G3 > 0, G3 (G1 G2 - G3) - G4 G1^2 > 0,
    G4 > 0; other n: the leading principal minors of the Hurwitz matrix H_ij = G_(2j-i)
    (G_0 = 1, G_k = 0 outside 0..n) are all positive."""
    g = np.asarray(gammas, dtype=float)
    if g.shape[-1] != 4:
        return _hurwitz_minors_positive(g)
    g1, g2, g3, g4 = g[..., 0], g[..., 1], g[..., 2], g[..., 3]
    h2 = g1 * g2 - g3
    h3 = g3 * h2 - g4 * g1**2
    return (g1 > 0) & (h2 > 0) & (h3 > 0) & (g4 > 0)


def _hurwitz_minors_positive(g):
    """The Hurwitz test of ``g`` (..., n) for any n (see :func:`routh_hurwitz`)."""
    n = g.shape[-1]
    a = np.concatenate([np.ones(g.shape[:-1] + (1,)), g], axis=-1)   # a_0 .. a_n
    H = np.zeros(g.shape[:-1] + (n, n))
    for i in range(1, n + 1):
        for j in range(1, n + 1):
            k = 2 * j - i
            if 0 <= k <= n:
                H[..., i - 1, j - 1] = a[..., k]
    ok = np.ones(g.shape[:-1], bool)
    for m in range(1, n + 1):
        ok &= np.linalg.det(H[..., :m, :m]) > 0
    return ok


def local_scale(J) -> np.ndarray:
    """Scale of the leading eigenvalue of each J (M, n, n): the largest |J_ij| of each row,
    averaged with the weights |v_i| of the leading eigenvector (so a mode whose entries are
    tiny is measured against its own entries, not the other mode's)."""
    lam, V = np.linalg.eig(J)
    k = np.argmax(lam.real, axis=-1)
    v = np.abs(np.take_along_axis(V, k[:, None, None], axis=-1)[..., 0])
    rows = np.max(np.abs(J), axis=-1)
    return np.sum(v * rows, axis=-1) / np.sum(v, axis=-1)


def of_jacobian(J) -> Stability:
    """Both stability verdicts for a stack of Jacobians ``(..., n, n)``.

    Jacobians containing NaN (padding slots) give NaN eigenvalues and False verdicts.
    """
    J = np.asarray(J, dtype=float)
    batch = J.shape[:-2]
    everywhere = bool(np.isfinite(J).all())
    finite = (np.ones(batch, bool) if everywhere
              else np.all(np.isfinite(J), axis=(-2, -1)))
    Jf = J if everywhere else np.where(finite[..., None, None], J, 0.0)
    if Jf.size:
        lam = np.linalg.eigvals(Jf)
        order = np.argsort(-lam.real, axis=-1, kind="stable")
        if lam.ndim == 2:   # the usual flat stack: plain indexing is cheaper than take_along_axis
            lam = lam[np.arange(lam.shape[0])[:, None], order]
        else:
            lam = np.take_along_axis(lam, order, axis=-1)
        max_real = lam[..., 0].real
        scale = np.max(np.abs(Jf), axis=(-2, -1))
    else:
        lam = np.zeros(batch + (J.shape[-1],), complex)
        max_real = scale = np.zeros(batch)
    tol = MARGINAL_RTOL * scale
    gammas = characteristic_coefficients(Jf)
    stable, marginal, rh = max_real < -tol, np.abs(max_real) <= tol, routh_hurwitz(gammas)
    if Jf.size and marginal.any():
        # the band relative to max|J| is too wide where the modes' scales differ by orders of
        # magnitude (c1 = 1e4 next to c2 = 1e-4): measure the leading eigenvalue against the
        # rows of J its eigenvector lives on instead
        idx = np.nonzero(marginal)
        local = MARGINAL_RTOL * local_scale(Jf[idx])
        m = max_real[idx]
        marginal[idx] = np.abs(m) <= local
        stable[idx] = m < -local
    if not everywhere:
        lam = np.where(finite[..., None], lam, np.nan + 0j)
        max_real = np.where(finite, max_real, np.nan)
        stable, marginal, rh = stable & finite, marginal & finite, rh & finite
    return Stability(eigenvalues=lam, max_real=max_real, stable=stable,
                     marginal=marginal, routh_hurwitz=rh)


def of_states(y, flow, model) -> Stability:
    """Stability of Cartesian states ``y[..., n]`` of ``flow`` of ``model`` (a
    :class:`~pendres.models.base.Model`), broadcasting; the Jacobian is the model's."""
    return of_jacobian(model.jacobian(y, flow))
