"""The primary-resonance model: the slow flow (44)-(47) of the paper (px ~ 1, p2 ~ w).

:mod:`.coefficients` holds alpha, beta, gamma, F1, F2 per coefficient set and the validity
bands, :mod:`.flow` the vector field, its Jacobian and the compiled kernel, :mod:`.steady`
the complete steady-state solver; this module holds the
:class:`~pendres.models.base.Model` and the first-order mapping (28)-(29), (41) with the
swing measured against p2 (:mod:`pendres.models.firstorder`).
"""

from __future__ import annotations

import numpy as np

from ...params import SWEEPABLE
from ..base import VALID_MAX, Model, Resonance
from ..firstorder import first_order_state, initial_slow_state
from . import coefficients as _coefficients
from . import figures as _figures
from . import flow as _slowflow
from . import second as _second
from . import steady as _steady

#: Scene parameters the slow flow (44)-(47), and so every steady state, does not depend on.
IGNORED = {
    name: f"the steady states do not depend on {name}: {what} enters only the full "
          "equations (13)-(14), not the slow flow (44)-(47)"
    for name, what in (("p1", "the frequency p1 of the force along the pendulum"),
                       ("f1", "the amplitude f1 of the force along the pendulum"),
                       ("py", "the horizontal excitation frequency py"),
                       ("ry", "the horizontal excitation amplitude ry"))
}

#: Scene parameters the slow flow depends on (what sweep, map and curves may vary).
PARAMETERS = tuple(p for p in SWEEPABLE if p not in IGNORED)


def check(params) -> None:
    """Refuse w near the internal resonance 1 = 2w, p1 near 1 (f1 > 0) and py near w, |1 - w|,
    1 + w (ry > 0): ``coefficients.check_validity``."""
    _coefficients.check_validity(params.w, py=params.py, ry=params.ry, p1=params.p1, f1=params.f1)


def slow_flow(params, coefficients: str = "derived", **overrides) -> _slowflow.SlowFlow:
    """The :class:`~pendres.models.primary.flow.SlowFlow` of ``params``; overrides broadcast (S)."""
    return _slowflow.SlowFlow.from_params(params, coefficients, **overrides)


def initial_state(params, initial, t0: float = 0.0, subtract_forced: bool = True) -> np.ndarray:
    """Cartesian slow state (4,) matching the full state ``initial`` at ``t0`` (eq. (41))."""
    return initial_slow_state(params, initial, t0=t0, subtract_forced=subtract_forced)


def reconstruct(params, slow, t, add_forced: bool = True):
    """(z, zdot, phi, phidot) of the first-order solution of slow states ``slow`` (..., 4) at ``t``."""
    return first_order_state(params, slow, t, add_forced=add_forced)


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
    covers=("px~1", "p2~w"),
    check=check,
    flow=slow_flow,
    rhs=_slowflow.rhs_cartesian,
    jacobian=_slowflow.jacobian_cartesian,
    parameter_vector=_slowflow.parameter_vector,
    solve=_steady.solve,
    residual=_steady.residual,
    initial_state=initial_state,
    reconstruct=reconstruct,
    ignored=IGNORED,
    figures=_figures.FIGURES,
    _kernel=_slowflow.slow_rhs,
)


def second_order_flow(params, coefficients: str = "derived", **overrides) -> _second.SecondOrderFlow:
    """The :class:`~pendres.models.primary.second.SecondOrderFlow` of ``params`` (overrides broadcast)."""
    return _second.SecondOrderFlow.from_params(params, coefficients, **overrides)


#: The primary model one order further (``order: 2``): :mod:`.second`.
PRIMARY2 = Model(
    name="primary",
    description="primary resonances px ~ 1 (kinematic, rx) and p2 ~ w (moment, f2): "
                "(44)-(47) with the eps^4, eps^5 solvability conditions (second order: quintic "
                "amplitude terms, damping and detuning corrections, harmonics of the motion)",
    state_names=("u1", "v1", "u2", "v2"),
    amplitudes=("a1", "a2"),
    phases=("theta1", "theta2"),
    parameters=PARAMETERS,
    coefficient_sets={"derived": _coefficients.DERIVED},
    valid_max=_second.VALID_MAX2,
    resonances=PRIMARY.resonances,
    covers=PRIMARY.covers,
    check=check,
    flow=second_order_flow,
    rhs=_second.rhs,
    jacobian=_second.jacobian,
    parameter_vector=_second.parameter_vector,
    solve=_second.solve,
    residual=_second.residual,
    initial_state=_second.initial_state,
    reconstruct=_second.reconstruct,
    ignored=IGNORED,
    figures={},
    _kernel=_second.slow_rhs2,
    order=2,
    complete=False,
    degree=5,
)
