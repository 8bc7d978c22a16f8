"""The vector field of a slow-flow model as the plain callables the cycle code uses.

The cycle, Hopf and continuation code is generic: it sees ``f(y, q) -> (..., n)``
and ``J(y, q) -> (..., n, n)`` (numpy, vectorised over leading axes of ``y``, q the
continued parameter as a scalar). This module is the only place that knows where
those come from; switching to another model means changing :func:`of_scene`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import slowflow


@dataclass(frozen=True)
class Field:
    """A vector field ``f(y, q)``, its Jacobian ``J(y, q)`` and the name of q."""

    f: Callable
    J: Callable
    parameter: str
    state_names: tuple
    amplitude_pairs: tuple = ((0, 1), (2, 3))   # a_k = hypot(y[i], y[j])

    def amplitudes(self, y) -> np.ndarray:
        """(..., n) states -> (..., k) amplitudes."""
        y = np.asarray(y, float)
        return np.stack([np.hypot(y[..., i], y[..., j]) for i, j in self.amplitude_pairs], axis=-1)


def of_scene(params, coefficients: str, parameter: str) -> Field:
    """The Cartesian slow flow (44)-(47) of ``params`` with ``parameter`` free.

    The flow for one value of q is built once and kept until q changes (Newton
    and the collocation evaluate many states at one q).
    """
    cache = {}

    def flow(q):
        q = float(q)
        fl = cache.get(q)
        if fl is None:
            if len(cache) > 8:
                cache.clear()
            fl = cache[q] = slowflow.SlowFlow.from_params(params, coefficients, **{parameter: q})
        return fl

    def f(y, q):
        return slowflow.rhs_cartesian(y, flow(q))

    def J(y, q):
        return slowflow.jacobian_cartesian(y, flow(q))

    return Field(f=f, J=J, parameter=parameter, state_names=("u1", "v1", "u2", "v2"))
