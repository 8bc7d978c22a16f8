"""Slow flow of the internal resonance 1 = 2w with the kinematic excitation px = 1.

Model ``internal-1:2`` (scene key ``model: internal-1:2``).  When the spring's natural
frequency (1) is twice the swing's (w), the spring mode driven by the vertical support motion
rx cos(px tau) excites the swing parametrically, and the swing feeds energy back through the
centrifugal term (1 + z) phi'^2 and the gravity term w^2 (1 - cos phi) (autoparametric
resonance).  The multiple-scale derivation (``scripts/derive_slowflow.py --set 1~2w,px~1``,
orderings in its comment above ``INTERNAL12_SCALING``: amplitudes O(eps), damping O(eps),
forcing O(eps^2), one solvability order) gives, with the first-order solution

    z ~ a1 cos(px tau - theta1),   phi ~ a2 cos(px tau / 2 - theta2),

and the Cartesian state (u_j, v_j) = (a_j cos theta_j, a_j sin theta_j):

    u1' = -c1/2 u1 - sigma1 v1 + q u2 v2                       sigma1 = px - 1
    v1' = sigma1 u1 - c1/2 v1 - q/2 (u2^2 - v2^2) + F1          F1 = rx px^2 / 2
    u2' = -c2/2 u2 - nu v2 + kappa/2 (u1 v2 - v1 u2)             nu = px/2 - w
    v2' = nu u2 - c2/2 v2 + kappa/2 (u1 u2 + v1 v2) + F2         F2 = f2 / (2 w)

with q = 3 w^2 / 4 and kappa = (w - 2)/2 (``internal12.coefficients``, generated; at
w = 1/2: q = 3/16, kappa = -3/4).  nu is the swing's detuning from half the excitation
frequency: 2 nu = sigma1 + (1 - 2w).

Autonomy: the slow flow has no explicit time dependence only if every excitation is at
px (the z-mode) or px/2 (the swing).  The moment f2 cos(p2 tau) therefore enters only at
p2 = px/2 (checked to 1e-9); with f2 > 0 at any other p2 the scene is refused with that
reason.  f1 (at p1) and ry (at py) enter the eps^2 equations only as non-resonant forced
responses, which ``initial_state`` / ``reconstruct`` take out / add back as the primary model
does; near their resonances (p1 = 1, py = w, ...: ``pendres.resonances``) the commands warn.  The parametric term rx px^2 cos(px tau) sin(phi) of (14) is O(eps^3)
in these orderings and is left out (it is smaller than the quadratic coupling by a factor
of order c1).

The vector field, its Jacobian, the compiled kernels (the field for the integrator, its
Jacobian for the second order's compiled homotopy) and the scaled residual of the
fixed-point equations; the steady states are :mod:`.steady` (numpy, no kernel).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from ...jit import njit

from ...errors import OutsideValidityError, SceneError
from ..base import CoefficientSet, FlowBase
from . import coefficients as _coef

NAME = "internal-1:2"

#: The model holds near 1 = 2w: |w - 1/2| at most this (its detuning 1 - 2w is treated
#: as O(eps); beyond it the primary model (44)-(47), which refuses |w - 1/2| < 0.05, applies).
W_GAP = 0.1

#: p2 must equal px/2 to this absolute tolerance when f2 > 0 (autonomy).
P2_TOL = 1e-9


COEFFICIENT_SETS = {"derived": CoefficientSet(
    "derived", "scripts/derive_slowflow.py --set 1~2w,px~1 (src/pendres/models/internal12/coefficients.py)")}


@dataclass(frozen=True)
class Flow(FlowBase):
    """Parameters of the 1:2 slow flow; floats or broadcastable arrays."""

    c1: np.ndarray
    c2: np.ndarray
    sigma1: np.ndarray   # px - 1
    nu: np.ndarray       # px/2 - w
    F1: np.ndarray       # rx px^2 / 2
    F2: np.ndarray       # f2 / (2 w)
    q: np.ndarray        # 3 w^2 / 4
    kappa: np.ndarray    # (w - 2) / 2



_FIELDS = tuple(f.name for f in fields(Flow))


def check(params) -> None:
    """Refuse scenes that the 1:2 slow flow does not describe (OutsideValidityError)."""
    w, px = params.w, params.px
    if abs(w - 0.5) > W_GAP:
        raise OutsideValidityError(
            f"params.w: got {w:g}, expected |w - 1/2| <= {W_GAP:g} for model {NAME} (it "
            "describes the internal resonance 1 = 2w; away from it use model primary)")
    if params.f2 > 0 and abs(params.p2 - px / 2) > P2_TOL:
        raise OutsideValidityError(
            f"params.p2: got {params.p2:g}, expected p2 = px/2 = {px / 2:g} when f2 > 0 for "
            f"model {NAME}: a moment at any other frequency makes the slow flow "
            "non-autonomous (the swing responds at px/2)")


#: The scene parameters the slow flow depends on (what sweeps and maps may vary).
PARAMETERS = ("sigma1", "px", "w", "c1", "c2", "rx", "f2")


def from_params(params, coefficients: str = "derived", **overrides) -> Flow:
    """The slow flow of a :class:`~pendres.params.Params`; ``overrides`` replace parameters
    (sigma1 or px, w, c1, c2, rx, f2) by arrays, so one Flow describes a sweep or a grid.
    The moment f2 acts at p2 = px/2 (checked for the scene's own values); along a sweep of
    px or sigma1 its frequency follows px/2."""
    if coefficients not in COEFFICIENT_SETS:
        raise SceneError("coefficients", coefficients,
                         "one of " + ", ".join(COEFFICIENT_SETS) + f" for model {NAME}")
    check(params)
    return flow_of_values(parameter_values(params, overrides))


def parameter_values(params, overrides: dict) -> dict:
    """The parameters w, c1, c2, rx, f2, px of the model as float arrays: the scene's, with
    ``overrides`` (sigma1 or px, w, c1, c2, rx, f2) by arrays; refuses w outside the band
    |w - 1/2| <= W_GAP (the flows of both orders are built from these)."""
    unknown = set(overrides) - set(PARAMETERS)
    if unknown:
        raise ValueError(f"the {NAME} slow flow does not depend on {sorted(unknown)}")
    if "px" in overrides and "sigma1" in overrides:
        raise ValueError("give px or sigma1, not both")
    v = {"w": params.w, "c1": params.c1, "c2": params.c2, "rx": params.rx, "f2": params.f2,
         "px": params.px}
    if "sigma1" in overrides:
        overrides["px"] = 1.0 + np.asarray(overrides.pop("sigma1"), float)
    v.update(overrides)
    v = {k: np.asarray(x, dtype=float) for k, x in v.items()}
    bad = np.atleast_1d(np.abs(v["w"] - 0.5) > W_GAP)
    if bad.any():
        raise OutsideValidityError(
            f"params.w: got {np.atleast_1d(v['w'])[bad][0]:g}, expected |w - 1/2| <= {W_GAP:g} for "
            f"model {NAME}")
    return v


def flow_of_values(v: dict) -> Flow:
    """The first-order :class:`Flow` of the parameter values ``v`` (:func:`parameter_values`)."""
    w, px = v["w"], v["px"]
    return Flow(c1=v["c1"], c2=v["c2"], sigma1=px - 1.0, nu=px / 2 - w, F1=_coef.F1(v["rx"], px),
                F2=_coef.F2(v["f2"], w), q=_coef.q(w), kappa=_coef.kappa(w))


# --------------------------------------------------------------------------- vector field

def rhs(y, fl: Flow):
    """Cartesian slow flow, ``y[..., 4] = (u1, v1, u2, v2)`` -> ``(..., 4)`` (broadcasting)."""
    y = np.asarray(y, dtype=float)
    u1, v1, u2, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    h1, h2, k2 = 0.5 * fl.c1, 0.5 * fl.c2, 0.5 * fl.kappa
    return np.stack([-h1 * u1 - fl.sigma1 * v1 + fl.q * u2 * v2,
                     fl.sigma1 * u1 - h1 * v1 - 0.5 * fl.q * (u2 * u2 - v2 * v2) + fl.F1,
                     -h2 * u2 - fl.nu * v2 + k2 * (u1 * v2 - v1 * u2),
                     fl.nu * u2 - h2 * v2 + k2 * (u1 * u2 + v1 * v2) + fl.F2], axis=-1)


def jacobian(y, fl: Flow):
    """d rhs / d y, shape ``(..., 4, 4)``."""
    y = np.asarray(y, dtype=float)
    u1, v1, u2, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    h1, h2, k2, q = 0.5 * fl.c1, 0.5 * fl.c2, 0.5 * fl.kappa, fl.q
    shape = np.broadcast(u1, h1, fl.nu, q).shape
    J = np.zeros(shape + (4, 4))
    J[..., 0, 0] = -h1
    J[..., 0, 1] = -fl.sigma1
    J[..., 0, 2] = q * v2
    J[..., 0, 3] = q * u2
    J[..., 1, 0] = fl.sigma1
    J[..., 1, 1] = -h1
    J[..., 1, 2] = -q * u2
    J[..., 1, 3] = q * v2
    J[..., 2, 0] = k2 * v2
    J[..., 2, 1] = -k2 * u2
    J[..., 2, 2] = -h2 - k2 * v1
    J[..., 2, 3] = -fl.nu + k2 * u1
    J[..., 3, 0] = k2 * u2
    J[..., 3, 1] = k2 * v2
    J[..., 3, 2] = fl.nu + k2 * u1
    J[..., 3, 3] = -h2 + k2 * v1
    return J


@njit(cache=True)
def kernel(t, y, p, out):
    """dy/dt of the Cartesian slow flow for one parameter point (t unused: autonomous).

    ``p`` = ``parameter_vector(flow)`` = (c1, c2, sigma1, nu, F1, F2, q, kappa).
    """
    u1, v1, u2, v2 = y[0], y[1], y[2], y[3]
    h1, h2, s1, nu, F1, F2, q, k2 = 0.5 * p[0], 0.5 * p[1], p[2], p[3], p[4], p[5], p[6], 0.5 * p[7]
    out[0] = -h1 * u1 - s1 * v1 + q * u2 * v2
    out[1] = s1 * u1 - h1 * v1 - 0.5 * q * (u2 * u2 - v2 * v2) + F1
    out[2] = -h2 * u2 - nu * v2 + k2 * (u1 * v2 - v1 * u2)
    out[3] = nu * u2 - h2 * v2 + k2 * (u1 * u2 + v1 * v2) + F2


@njit(cache=True)
def jacobian_kernel(y, p, J):
    """d kernel / d y for one parameter point into ``J`` (4, 4) (as :func:`jacobian`; for
    compiled callers: the second order's homotopy from this flow)."""
    u1, v1, u2, v2 = y[0], y[1], y[2], y[3]
    h1, h2, s1, nu, q, k2 = 0.5 * p[0], 0.5 * p[1], p[2], p[3], p[6], 0.5 * p[7]
    J[0, 0], J[0, 1], J[0, 2], J[0, 3] = -h1, -s1, q * v2, q * u2
    J[1, 0], J[1, 1], J[1, 2], J[1, 3] = s1, -h1, -q * u2, q * v2
    J[2, 0], J[2, 1], J[2, 2], J[2, 3] = k2 * v2, -k2 * u2, -h2 - k2 * v1, -nu + k2 * u1
    J[3, 0], J[3, 1], J[3, 2], J[3, 3] = k2 * u2, k2 * v2, nu + k2 * u1, -h2 + k2 * v1


def parameter_vector(fl: Flow) -> np.ndarray:
    """The kernel's ``p`` (8,) for a flow of one parameter point."""
    return np.array([float(np.asarray(getattr(fl, k)).reshape(())) for k in _FIELDS])


def residual(y, fl: Flow):
    """Scaled residual of the fixed-point equations: each equation divided by the sum of the
    absolute values of its terms; the maximum over the four (0 where all terms vanish)."""
    y = np.asarray(y, dtype=float)
    u1, v1, u2, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    h1, h2, k2, q = np.abs(0.5 * fl.c1), np.abs(0.5 * fl.c2), np.abs(0.5 * fl.kappa), np.abs(fl.q)
    s1, nu = np.abs(fl.sigma1), np.abs(fl.nu)
    au1, av1, au2, av2 = np.abs(u1), np.abs(v1), np.abs(u2), np.abs(v2)
    scale = np.stack([h1 * au1 + s1 * av1 + q * au2 * av2,
                      s1 * au1 + h1 * av1 + 0.5 * q * (u2 * u2 + v2 * v2) + np.abs(fl.F1),
                      h2 * au2 + nu * av2 + k2 * (au1 * av2 + av1 * au2),
                      nu * au2 + h2 * av2 + k2 * (au1 * au2 + av1 * av2) + np.abs(fl.F2)], -1)
    r = np.abs(rhs(y, fl))
    return np.max(np.where(scale > 0, r / np.where(scale > 0, scale, 1.0), r), axis=-1)
