"""A slow-flow model as the two callables the generic analysis uses: ``f(u, q)`` and ``J(u, q)``.

The one model -> field adapter. Folds and curves (:func:`pendres.curves.model_field`, two
parameters, q (..., 2)) and the cycles (:func:`pendres.cycles.field.of_scene`, one parameter,
q a scalar) see the model only through a :class:`ModelField`: ``f(u, q) = model.rhs(u,
flow(q))`` and ``jac(u, q) = model.jacobian(u, flow(q))``, with the model's flow at q built
once per value of q and kept while it is in use (Newton, the collocation and the test
functions evaluate many states at one q, and ask f and J at the same q in turn).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .base import Model

#: How many flows the cache keeps before it starts again (a corrector works at one q at a time).
CACHE_SIZE = 8


class ModelField:
    """``model``'s vector field at ``params`` with the scene parameters ``names`` free.

    One name: q is a scalar (a Python float reaches the model's ``flow``). Several: q has
    shape (..., len(names)), its last axis the values of ``names`` in order.
    """

    def __init__(self, model: Model, params, coefficients: str, names: tuple[str, ...]):
        self.model = model
        self.params = params
        self.coefficients = coefficients
        self.names = tuple(names)
        self._cache: dict = {}

    def flow(self, q):
        """The model's flow at the parameter values q (built once per value)."""
        if len(self.names) == 1:
            q = float(q)
            key, overrides = q, {self.names[0]: q}
        else:
            q = np.asarray(q, float)
            key = (q.shape, q.tobytes())
            overrides = {name: q[..., i] for i, name in enumerate(self.names)}
        fl = self._cache.get(key)
        if fl is None:
            if len(self._cache) > CACHE_SIZE:
                self._cache.clear()
            fl = self._cache[key] = self.model.flow(self.params, self.coefficients, **overrides)
        return fl

    def f(self, u, q) -> np.ndarray:
        """The slow flow's right-hand side (..., n) at states u and parameters q."""
        return self.model.rhs(u, self.flow(q))

    def jac(self, u, q) -> np.ndarray:
        """Its Jacobian (..., n, n) at states u and parameters q."""
        return self.model.jacobian(u, self.flow(q))

    def frozen(self, q) -> Callable:
        """``u -> f(u, q)`` at one fixed q (the flow built once)."""
        fl = self.flow(q)
        return lambda u: self.model.rhs(u, fl)
