"""Modulation (slow-flow) equations (44)-(47) and their Jacobian.

Two forms of the same system:

* polar ``(a1, theta1, a2, theta2)`` as printed in the paper, singular at a_i = 0;
* Cartesian ``(u1, v1, u2, v2) = (a1 cos theta1, a1 sin theta1, a2 cos theta2, a2 sin theta2)``,
  regular everywhere, used internally for integration, steady states and stability:

      u1' = -c1/2 u1 - nu1 v1            nu1 = sigma1 + alpha a2^2
      v1' = -c1/2 v1 + nu1 u1 + F1
      u2' = -c2/2 u2 - nu2 v2            nu2 = sigma2 + beta a1^2 + gamma a2^2
      v2' = -c2/2 v2 + nu2 u2 + F2

with the forcing amplitudes F1 ~ rx px^2 / 2 and F2 ~ f2 / (2 w) of the chosen
coefficient set (``coefficients.Coefficients.forcing``). All functions broadcast over
leading array axes of the parameters, so one call serves many parameter points; the
compiled kernel :func:`slow_rhs` is the same field for one parameter point, the
right-hand side the Runge-Kutta core integrates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ...jit import njit

from ..base import FlowBase
from . import coefficients as _coefficients


@dataclass(frozen=True)
class SlowFlow(FlowBase):
    """Parameters of the slow flow; every field is a float or a broadcastable array."""

    c1: np.ndarray
    c2: np.ndarray
    sigma1: np.ndarray
    sigma2: np.ndarray
    F1: np.ndarray      # ~ rx px^2 / 2, the kinematic forcing of the z-mode
    F2: np.ndarray      # ~ f2 / (2 w), the forcing of the swing by the moment f2
    alpha: np.ndarray
    beta: np.ndarray
    gamma: np.ndarray

    @classmethod
    def from_params(cls, params, coefficients: str = "derived", **overrides) -> "SlowFlow":
        """Slow flow of a :class:`~pendres.params.Params`.

        ``overrides`` replace scene parameters by arrays (w, c1, c2, rx, f2,
        sigma1, sigma2, px, p2) so that one object describes a whole sweep.
        """
        v = {"w": params.w, "c1": params.c1, "c2": params.c2, "rx": params.rx, "f2": params.f2,
             "sigma1": params.sigma1, "sigma2": params.sigma2}
        if "px" in overrides:
            overrides["sigma1"] = np.asarray(overrides.pop("px"), float) - 1.0
        if "p2" in overrides:
            w = overrides.get("w", params.w)
            overrides["sigma2"] = np.asarray(overrides.pop("p2"), float) - w
        unknown = set(overrides) - set(v)
        if unknown:
            raise ValueError(f"slow flow does not depend on {sorted(unknown)}")
        v.update({k: np.asarray(x, dtype=float) for k, x in overrides.items()})
        # the excitations the slow flow omits must be away from their resonances (f1, p1,
        # ry, py are scalars of the scene: the slow flow does not depend on them)
        _coefficients.check_validity(v["w"], py=params.py, ry=params.ry, p1=params.p1,
                                     f1=params.f1)
        cset = _coefficients.get(coefficients)
        alpha, beta, gamma = cset(v["w"])
        px = 1.0 + np.asarray(v["sigma1"], float)
        p2 = np.asarray(v["w"], float) + np.asarray(v["sigma2"], float)
        F1, F2 = cset.forcing(v["rx"], px, v["f2"], v["w"], p2)
        return cls(c1=v["c1"], c2=v["c2"], sigma1=v["sigma1"], sigma2=v["sigma2"],
                   F1=F1, F2=F2, alpha=alpha, beta=beta, gamma=gamma)


def detunings(flow: SlowFlow, a1sq, a2sq):
    """nu1, nu2: the amplitude-dependent detunings of the two modes."""
    nu1 = flow.sigma1 + flow.alpha * a2sq
    nu2 = flow.sigma2 + flow.beta * a1sq + flow.gamma * a2sq
    return nu1, nu2


def rhs_cartesian(y, flow: SlowFlow):
    """Right-hand side in Cartesian form; ``y[..., 4] = (u1, v1, u2, v2)``."""
    y = np.asarray(y, dtype=float)
    u1, v1, u2, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    nu1, nu2 = detunings(flow, u1**2 + v1**2, u2**2 + v2**2)
    h1, h2 = 0.5 * flow.c1, 0.5 * flow.c2
    return np.stack([-h1 * u1 - nu1 * v1,
                     -h1 * v1 + nu1 * u1 + flow.F1,
                     -h2 * u2 - nu2 * v2,
                     -h2 * v2 + nu2 * u2 + flow.F2], axis=-1)


def jacobian_cartesian(y, flow: SlowFlow):
    """Jacobian d rhs / d y, shape ``(..., 4, 4)``."""
    y = np.asarray(y, dtype=float)
    u1, v1, u2, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    nu1, nu2 = detunings(flow, u1**2 + v1**2, u2**2 + v2**2)
    h1, h2 = 0.5 * flow.c1, 0.5 * flow.c2
    al, be, ga = flow.alpha, flow.beta, flow.gamma
    shape = np.broadcast(u1, nu1, h1).shape
    J = np.zeros(shape + (4, 4))
    # d nu1 = 2 alpha (u2 du2 + v2 dv2); d nu2 = 2 beta (u1 du1 + v1 dv1) + 2 gamma (u2 du2 + v2 dv2)
    J[..., 0, 0] = -h1
    J[..., 0, 1] = -nu1
    J[..., 0, 2] = -2 * al * u2 * v1
    J[..., 0, 3] = -2 * al * v2 * v1
    J[..., 1, 0] = nu1
    J[..., 1, 1] = -h1
    J[..., 1, 2] = 2 * al * u2 * u1
    J[..., 1, 3] = 2 * al * v2 * u1
    J[..., 2, 0] = -2 * be * u1 * v2
    J[..., 2, 1] = -2 * be * v1 * v2
    J[..., 2, 2] = -h2 - 2 * ga * u2 * v2
    J[..., 2, 3] = -nu2 - 2 * ga * v2 * v2
    J[..., 3, 0] = 2 * be * u1 * u2
    J[..., 3, 1] = 2 * be * v1 * u2
    J[..., 3, 2] = nu2 + 2 * ga * u2 * u2
    J[..., 3, 3] = -h2 + 2 * ga * v2 * u2
    return J


def rhs_polar(y, flow: SlowFlow):
    """Right-hand side of (44)-(47) as printed; ``y[..., 4] = (a1, theta1, a2, theta2)``.

    Singular at a_i = 0; for a_i > 0 it is the Cartesian flow in other coordinates.
    The printed form, kept as a reference (tests, benchmarks): pendres computes with
    :func:`rhs_cartesian`.
    """
    y = np.asarray(y, dtype=float)
    a1, th1, a2, th2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    nu1, nu2 = detunings(flow, a1**2, a2**2)
    return np.stack([-0.5 * flow.c1 * a1 + flow.F1 * np.sin(th1),
                     nu1 + flow.F1 * np.cos(th1) / a1,
                     -0.5 * flow.c2 * a2 + flow.F2 * np.sin(th2),
                     nu2 + flow.F2 * np.cos(th2) / a2], axis=-1)


def to_polar(y):
    """(u1, v1, u2, v2) -> (a1, theta1, a2, theta2), theta in (-pi, pi]."""
    y = np.asarray(y, dtype=float)
    return np.stack([np.hypot(y[..., 0], y[..., 1]), np.arctan2(y[..., 1], y[..., 0]),
                     np.hypot(y[..., 2], y[..., 3]), np.arctan2(y[..., 3], y[..., 2])], axis=-1)


def to_cartesian(y):
    """(a1, theta1, a2, theta2) -> (u1, v1, u2, v2)."""
    y = np.asarray(y, dtype=float)
    return np.stack([y[..., 0] * np.cos(y[..., 1]), y[..., 0] * np.sin(y[..., 1]),
                     y[..., 2] * np.cos(y[..., 3]), y[..., 2] * np.sin(y[..., 3])], axis=-1)


# --------------------------------------------------------------------------- compiled kernel

#: Order of the slow flow's parameter array ``p`` (the coefficients of (44)-(47)).
SLOW_PARAM_ORDER = ("c1", "c2", "sigma1", "sigma2", "F1", "F2", "alpha", "beta", "gamma")
S_C1, S_C2, S_SIGMA1, S_SIGMA2, S_F1, S_F2, S_ALPHA, S_BETA, S_GAMMA = range(len(SLOW_PARAM_ORDER))

@njit(cache=True, inline="always")
def slow_rhs(t, y, p, out):
    """The compiled kernel of the Cartesian slow flow (44)-(47): dy/dt into ``out``.

    This is the right-hand side that the Runge-Kutta core integrates
    (``models.integration.integrate``) and that a slow-flow
    model exposes as its ``kernel``. ``t`` float (unused: the flow is
    autonomous), ``y`` (4,) = (u1, v1, u2, v2) = (a1 cos theta1, a1 sin theta1,
    a2 cos theta2, a2 sin theta2), ``p`` (9,) in :data:`SLOW_PARAM_ORDER`,
    ``out`` (4,), not aliasing ``y``. With nu1 = sigma1 + alpha a2^2 and
    nu2 = sigma2 + beta a1^2 + gamma a2^2::

        u1' = -c1/2 u1 - nu1 v1        v1' = -c1/2 v1 + nu1 u1 + F1
        u2' = -c2/2 u2 - nu2 v2        v2' = -c2/2 v2 + nu2 u2 + F2
    """
    a1sq = y[0] * y[0] + y[1] * y[1]
    a2sq = y[2] * y[2] + y[3] * y[3]
    nu1 = p[S_SIGMA1] + p[S_ALPHA] * a2sq
    nu2 = p[S_SIGMA2] + p[S_BETA] * a1sq + p[S_GAMMA] * a2sq
    h1 = 0.5 * p[S_C1]
    h2 = 0.5 * p[S_C2]
    out[0] = -h1 * y[0] - nu1 * y[1]
    out[1] = -h1 * y[1] + nu1 * y[0] + p[S_F1]
    out[2] = -h2 * y[2] - nu2 * y[3]
    out[3] = -h2 * y[3] + nu2 * y[2] + p[S_F2]


def parameter_vector(flow: SlowFlow) -> np.ndarray:
    """The kernel's parameter vector (:data:`SLOW_PARAM_ORDER`) of a scalar :class:`SlowFlow`."""
    return np.array([float(np.asarray(getattr(flow, k)).reshape(())) for k in SLOW_PARAM_ORDER])
