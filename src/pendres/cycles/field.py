"""The vector field of a slow-flow model as the plain callables the cycle code uses.

The cycle, Hopf and continuation code is generic: it sees ``f(y, q) -> (..., n)``
and ``J(y, q) -> (..., n, n)`` (numpy, vectorised over leading axes of ``y``, q the
continued parameter as a scalar). This module is the only place that knows where
those come from: the slow-flow model interface (:mod:`pendres.models`), so every
model gets cycles.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import models
from ..models.field import ModelField
from ..errors import SceneError


@dataclass(frozen=True)
class Field:
    """A vector field ``f(y, q)``, its Jacobian ``J(y, q)`` and the name of q."""

    f: Callable
    J: Callable
    parameter: str
    state_names: tuple
    amplitude_pairs: tuple = ((0, 1), (2, 3))   # a_k = hypot(y[i], y[j])
    amplitude_names: tuple = ("a1", "a2")
    #: the model's compiled ``rhs(t, y, p, out)`` and ``parameters(qs (K,)) -> (K, k)``, its
    #: parameter vectors at the values qs of q (both None: only the numpy path of the cycles)
    kernel: Callable | None = None
    parameters: Callable | None = None

    def amplitudes(self, y) -> np.ndarray:
        """(..., n) states -> (..., k) amplitudes."""
        y = np.asarray(y, float)
        return np.stack([np.hypot(y[..., i], y[..., j]) for i, j in self.amplitude_pairs], axis=-1)


def of_scene(params, coefficients: str, parameter: str, model=None) -> Field:
    """The Cartesian slow flow of ``model`` (default: the scene default, today (44)-(47))
    at ``params`` with ``parameter`` free, through the model interface
    (:mod:`pendres.models.base`: ``flow``, ``rhs``, ``jacobian``).

    The field is the one model adapter, :class:`~pendres.models.field.ModelField` (the flow
    for one value of q built once and kept while it is in use).
    """
    mdl = models.get(model)
    if parameter not in mdl.parameters:
        raise SceneError("sweep.parameter", parameter, "one of " + ", ".join(mdl.parameters))
    mf = ModelField(mdl, params, coefficients, (parameter,))

    def parameters(qs):
        qs = np.atleast_1d(np.asarray(qs, float))
        fl = mdl.flow(params, coefficients, **{parameter: qs})
        return np.array([mdl.parameter_vector(fl.take(i)) for i in range(qs.size)])

    pairs = tuple((2 * k, 2 * k + 1) for k in range(len(mdl.amplitudes)))
    return Field(f=mf.f, J=mf.jac, parameter=parameter, state_names=tuple(mdl.state_names),
                 amplitude_pairs=pairs, amplitude_names=tuple(mdl.amplitudes),
                 kernel=mdl.kernel, parameters=parameters)
