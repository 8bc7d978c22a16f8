"""Linear stability of steady states of the slow flow (section 6).

Two independent verdicts for each fixed point of the Cartesian slow flow:

* the eigenvalues of the 4x4 Jacobian (the model's ``jacobian``; for (44)-(47)
  ``slowflow.jacobian_cartesian``);
* the Routh-Hurwitz test of section 6 on the characteristic polynomial
  ``lambda^4 + G1 lambda^3 + G2 lambda^2 + G3 lambda + G4`` whose coefficients are
  computed from the same Jacobian (G1 = -trace, G2 = sum of principal 2x2
  minors, G3 = -sum of principal 3x3 minors, G4 = det), i.e. the polynomial
  the paper writes with Gamma_1..Gamma_4.

The polar linearisation (51)-(54) is the same linear map in other coordinates
wherever a_i > 0, so the characteristic polynomial does not depend on the
choice; the Cartesian Jacobian is used because it is regular at a_i = 0.

A state is *marginal* when ``|max Re lambda| <= MARGINAL_RTOL * scale``, with
``scale`` the largest entry of ``|J|`` (the natural unit of the eigenvalues);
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
    eigenvalues: np.ndarray     # (..., 4) complex, sorted by decreasing real part
    gammas: np.ndarray          # (..., 4) real: Gamma_1..Gamma_4
    max_real: np.ndarray        # (...,) max Re lambda
    stable: np.ndarray          # (...,) bool: max Re lambda < -tol
    marginal: np.ndarray        # (...,) bool: |max Re lambda| <= tol
    routh_hurwitz: np.ndarray   # (...,) bool: all four Routh-Hurwitz conditions hold


def characteristic_coefficients(J):
    """Gamma_1..Gamma_4 of det(lambda I - J) = lambda^4 + G1 l^3 + G2 l^2 + G3 l + G4.

    From the power sums p_k = tr J^k by Newton's identities; G4 = det J directly.
    ``J`` has shape ``(..., 4, 4)``; the result ``(..., 4)``.
    """
    J = np.asarray(J, dtype=float)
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


def routh_hurwitz(gammas):
    """Section 6: G1 > 0, G1 G2 - G3 > 0, G3 (G1 G2 - G3) - G4 G1^2 > 0, G4 > 0."""
    g = np.asarray(gammas, dtype=float)
    g1, g2, g3, g4 = g[..., 0], g[..., 1], g[..., 2], g[..., 3]
    h2 = g1 * g2 - g3
    h3 = g3 * h2 - g4 * g1**2
    return (g1 > 0) & (h2 > 0) & (h3 > 0) & (g4 > 0)


def of_jacobian(J) -> Stability:
    """Both stability verdicts for a stack of Jacobians ``(..., 4, 4)``.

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
        lam = np.zeros(batch + (4,), complex)
        max_real = scale = np.zeros(batch)
    tol = MARGINAL_RTOL * scale
    gammas = characteristic_coefficients(Jf)
    stable, marginal, rh = max_real < -tol, np.abs(max_real) <= tol, routh_hurwitz(gammas)
    if not everywhere:
        lam = np.where(finite[..., None], lam, np.nan + 0j)
        gammas = np.where(finite[..., None], gammas, np.nan)
        max_real = np.where(finite, max_real, np.nan)
        stable, marginal, rh = stable & finite, marginal & finite, rh & finite
    return Stability(eigenvalues=lam, gammas=gammas, max_real=max_real, stable=stable,
                     marginal=marginal, routh_hurwitz=rh)


def of_states(y, flow, model=None) -> Stability:
    """Stability of Cartesian states ``y[..., n]`` of ``flow`` of ``model`` (default: the
    primary model (44)-(47)), broadcasting; the Jacobian is the model's."""
    from .models import get
    return of_jacobian(get(model).jacobian(y, flow))
