"""The internal-resonance model ``internal-1:2``: 1 = 2w with the kinematic excitation px ~ 1.

The slow flow and its compiled kernel are :mod:`.flow` (with the physics of the case in its
docstring), the generated coefficients :mod:`.coefficients` (``scripts/derive_slowflow.py
--set 1~2w,px~1 --write``), the complete steady-state solver :mod:`.steady`; this module
holds the :class:`~pendres.models.base.Model` and the first-order mapping with the swing
measured against px/2. The second order (``order: 2``, :data:`INTERNAL12_2`): :mod:`.flow2`,
:mod:`.coefficients2` (``--order 2 --write``), :mod:`.steady2`. docs/internal12.md
describes the case.
"""

from __future__ import annotations

import numpy as np

from ..base import VALID_MAX, Model, Resonance
from ..firstorder import first_order_state, initial_slow_state
from . import flow as _flow
from . import flow2 as _flow2
from . import steady as _steady
from . import steady2 as _steady2
from .flow import COEFFICIENT_SETS, NAME, PARAMETERS


def initial_state(params, initial, t0: float = 0.0, subtract_forced: bool = True) -> np.ndarray:
    """Cartesian slow state at ``t0`` matching the state ``initial`` (z, zdot, phi, phidot)
    through z ~ a1 cos(px t - theta1), phi ~ a2 cos(px t/2 - theta2) (first order: zdot ~
    -a1 sin, phidot ~ -w a2 sin), after the non-resonant responses to f1, ry are removed:
    :func:`pendres.models.firstorder.initial_slow_state` with the swing measured against px/2."""
    return initial_slow_state(params, initial, t0, subtract_forced, swing_frequency=0.5 * params.px)


def reconstruct(params, slow, t, add_forced: bool = True):
    """First-order motion (z, zdot, phi, phidot) of slow states ``slow`` (..., 4) at ``t``
    (:func:`pendres.models.firstorder.first_order_state` with the swing at px/2)."""
    return first_order_state(params, slow, t, add_forced, swing_frequency=0.5 * params.px)


#: Scene parameters the 1:2 slow flow, and so every steady state, does not depend on.
IGNORED = {
    "p1": "the steady states do not depend on p1: the force f1 enters model internal-1:2 only "
          "as a non-resonant forced response",
    "f1": "the steady states do not depend on f1: it enters model internal-1:2 only as a "
          "non-resonant forced response",
    "py": "the steady states do not depend on py: the support motion ry enters model "
          "internal-1:2 only as a non-resonant forced response",
    "ry": "the steady states do not depend on ry: it enters model internal-1:2 only as a "
          "non-resonant forced response",
    "p2": "p2 is tied to px in model internal-1:2 (the moment f2 acts at p2 = px/2); sweep px "
          "or sigma1",
    "sigma2": "model internal-1:2 has no sigma2: the swing's detuning is nu = px/2 - w; sweep "
              "px, sigma1 or w",
}

#: Keys of pendres.resonances.CONDITIONS this model is derived for (px ~ 2w is the same
#: condition as px ~ 1 where 1 = 2w; p2 ~ w is covered with the moment at p2 = px/2).
RESONANCE_KEYS = ("1~2w", "px~1", "px~2w", "p2~w")


def _model():
    return Model(
        name=NAME,
        description="internal resonance 1 = 2w with the vertical support motion at px ~ 1 "
                    "(autoparametric; quadratic slow flow, the swing at px/2)",
        state_names=("u1", "v1", "u2", "v2"),
        amplitudes=("a1", "a2"),
        phases=("theta1", "theta2"),
        parameters=PARAMETERS,
        coefficient_sets=COEFFICIENT_SETS,
        valid_max=VALID_MAX,
        resonances=(Resonance("1 = 2w", "w", "internal: the spring mode excites the swing"),
                    Resonance("px = 1 + sigma1", "sigma1", "rx (vertical support motion)"),
                    Resonance("p2 = px/2", "px", "f2 (moment on the swing), at p2 = px/2 only")),
        covers=RESONANCE_KEYS,
        check=_flow.check,
        flow=_flow.from_params,
        rhs=_flow.rhs,
        jacobian=_flow.jacobian,
        parameter_vector=_flow.parameter_vector,
        solve=_steady.solve,
        residual=_flow.residual,
        initial_state=initial_state,
        reconstruct=reconstruct,
        ignored=IGNORED,
        _kernel=_flow.kernel,
    )


INTERNAL12 = _model()


#: The internal-1:2 model one order further (``order: 2``): :mod:`.flow2`, :mod:`.steady2`.
INTERNAL12_2 = Model(
    name=NAME,
    description="internal resonance 1 = 2w with the vertical support motion at px ~ 1: "
                "the quadratic slow flow with the eps^3 terms (second order: cubic terms, "
                "the parametric rx term, damping and detuning corrections, harmonics of the "
                "motion)",
    state_names=INTERNAL12.state_names,
    amplitudes=INTERNAL12.amplitudes,
    phases=INTERNAL12.phases,
    parameters=PARAMETERS,
    coefficient_sets=_flow2.COEFFICIENT_SETS2,
    valid_max=_steady2.VALID_MAX2,
    resonances=INTERNAL12.resonances,
    covers=RESONANCE_KEYS,
    check=_flow.check,
    flow=_flow2.from_params,
    rhs=_flow2.rhs,
    jacobian=_flow2.jacobian,
    parameter_vector=_flow2.parameter_vector,
    solve=_steady2.solve,
    residual=_flow2.residual,
    initial_state=_flow2.initial_state,
    reconstruct=_flow2.reconstruct,
    ignored=IGNORED,
    _kernel=_flow2.kernel,
    order=2,
    complete=False,
)
