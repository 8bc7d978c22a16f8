"""The primary-resonance model: the slow flow (44)-(47) of the paper (px ~ 1, p2 ~ w).

The first implementation of :class:`pendres.models.base.Model`. It wraps the modules
that hold the physics and keep their paths: :mod:`pendres.coefficients` (alpha, beta,
gamma, F1, F2 per coefficient set, validity), :mod:`pendres.slowflow` (vector field
and Jacobian), :mod:`pendres.steady` (complete steady-state solver) and
:mod:`pendres.modulation` (compiled kernel, first-order solution (28)-(29), (41)).
"""

from __future__ import annotations

import numpy as np

from ...params import SWEEPABLE
from ..base import Model, Resonance
from . import coefficients as _coefficients
from . import flow as _slowflow

#: Scene parameters the slow flow (44)-(47), and so every steady state, does not depend on.
IGNORED = {
    name: f"the steady states do not depend on {name}: {what} enters only the full "
          "equations (13)-(14), not the slow flow (44)-(47)"
    for name, what in (("p1", "the frequency p1 of the force along the pendulum"),
                       ("f1", "the amplitude f1 of the force along the pendulum"),
                       ("py", "the horizontal excitation frequency py"),
                       ("ry", "the horizontal excitation amplitude ry"))
}

#: Bounds of the asymptotic validity of (44)-(47): the third-order expansion
#: treats the amplitudes as small (Taylor series of sin, cos to the cubic term;
#: the neglected fifth-order terms are below a2^2/20 = 1.25 % of the kept cubic
#: ones at a2 = 0.5 rad, and a1 <= 0.3 keeps the spring length 1 + z within 30 %).
VALID_MAX = {"a1": 0.3, "a2": 0.5}

#: Scene parameters the slow flow depends on (what sweep, map and curves may vary).
PARAMETERS = tuple(p for p in SWEEPABLE if p not in IGNORED)


def check(params) -> None:
    """Refuse w near the internal resonance 1 = 2w, p1 near 1 (f1 > 0) and py near w, |1 - w|,
    1 + w (ry > 0): ``coefficients.check_validity``."""
    _coefficients.check_validity(params.w, py=params.py, ry=params.ry, p1=params.p1, f1=params.f1)


def slow_flow(params, coefficients: str = "derived", **overrides) -> _slowflow.SlowFlow:
    """The :class:`~pendres.slowflow.SlowFlow` of ``params``; overrides broadcast (S)."""
    return _slowflow.SlowFlow.from_params(params, coefficients, **overrides)


def parameter_vector(flow: _slowflow.SlowFlow) -> np.ndarray:
    """``p`` (9,) = (c1, c2, sigma1, sigma2, F1, F2, alpha, beta, gamma) of one parameter point."""
    from ...modulation import flow_vector
    return flow_vector(flow)


def solve(flow):
    """Every steady state of ``flow`` (:func:`pendres.steady.solve`)."""
    from .steady import solve as _solve
    return _solve(flow)


def residual(y, flow):
    """Scaled residual of the four Cartesian fixed-point equations (:func:`pendres.steady.residual`)."""
    from .steady import residual as _residual
    return _residual(y, flow)


def initial_state(params, initial, t0: float = 0.0, subtract_forced: bool = True) -> np.ndarray:
    """Cartesian slow state (4,) matching the full state ``initial`` at ``t0`` (eq. (41))."""
    from ...modulation import initial_slow_state
    return initial_slow_state(params, initial, t0=t0, subtract_forced=subtract_forced)


def reconstruct(params, slow, t, add_forced: bool = True):
    """(z, zdot, phi, phidot) of the first-order solution of slow states ``slow`` (..., 4) at ``t``."""
    from ...modulation import first_order_state
    return first_order_state(params, slow, t, add_forced=add_forced)


_compiled = {}


def _kernel():
    """``f(t, y, p, out)``: ``modulation.slow_rhs`` where it exists, else a wrapper of the
    compiled Cartesian slow flow ``modulation._rhs(p, y, out)`` with that signature."""
    if "f" not in _compiled:
        from ... import modulation
        f = getattr(modulation, "slow_rhs", None)
        if f is None:
            from numba import njit
            inner = modulation._rhs

            @njit(cache=False)
            def f(t, y, p, out):   # the slow flow is autonomous: t is unused
                inner(p, y, out)
        _compiled["f"] = f
    return _compiled["f"]


PRIMARY = Model(
    name="primary",
    description="primary resonances px ~ 1 (kinematic, rx) and p2 ~ w (moment, f2): "
                "the slow flow (44)-(47), third order in the amplitudes",
    state_names=("u1", "v1", "u2", "v2"),
    amplitudes=("a1", "a2"),
    phases=("theta1", "theta2"),
    parameters=PARAMETERS,
    coefficient_sets=_coefficients.SETS,
    valid_max=VALID_MAX,
    resonances=(Resonance("px = 1 + sigma1", "sigma1", "rx (vertical support motion)"),
                Resonance("p2 = w + sigma2", "sigma2", "f2 (moment on the swing)")),
    check=check,
    flow=slow_flow,
    rhs=_slowflow.rhs_cartesian,
    jacobian=_slowflow.jacobian_cartesian,
    parameter_vector=parameter_vector,
    solve=solve,
    residual=residual,
    initial_state=initial_state,
    reconstruct=reconstruct,
    ignored=IGNORED,
    _kernel_loader=_kernel,
)
