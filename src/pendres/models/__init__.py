"""Slow-flow models, one per resonance case; the interface is :mod:`pendres.models.base`.

A new model is one folder here (``__init__`` with its :class:`~pendres.models.base.Model`,
``coefficients``, ``flow``: vector field, Jacobian and compiled kernel, ``steady``: its
complete solver), added to :data:`MODELS`; the scene key ``model`` picks it (default
``primary``). Nothing outside this package imports a specific model: the analysis asks
:func:`get` for the scene's model and talks to it through the interface
(``tests/test_models.py`` reads the imports and holds that rule).
"""

from __future__ import annotations

from ..errors import SceneError
from .base import Model, Resonance, SteadyStates
from .internal12 import INTERNAL12
from .primary import PRIMARY

#: name -> model; the scene key ``model`` is one of these names.
MODELS = {"primary": PRIMARY, "internal-1:2": INTERNAL12}

DEFAULT = "primary"


def get(name: str | Model | None = None) -> Model:
    """The model called ``name`` (a Model passes through; None: the default)."""
    if isinstance(name, Model):
        return name
    try:
        return MODELS[DEFAULT if name is None else name]
    except (KeyError, TypeError):
        raise SceneError("model", name, "one of " + ", ".join(MODELS)) from None


def check_scene(scene) -> None:
    """Refuse a scene whose ``model`` is unknown or whose ``coefficients`` are not one of
    that model's coefficient sets (SceneError naming the key)."""
    model = get(scene.model)
    sets = tuple(model.coefficient_sets)
    if scene.coefficients not in sets:
        raise SceneError("coefficients", scene.coefficients, "one of " + ", ".join(sets)
                         + ("" if model.name == DEFAULT else f" for model {model.name}"))


def steady_scene(scene) -> SteadyStates:
    """Steady states of a :class:`~pendres.params.Scene` (its model, params and coefficient set)."""
    model = get(scene.model)
    return model.solve(model.flow(scene.params, scene.coefficients))


__all__ = ["MODELS", "DEFAULT", "Model", "Resonance", "SteadyStates", "PRIMARY", "INTERNAL12",
           "get", "check_scene", "steady_scene"]
