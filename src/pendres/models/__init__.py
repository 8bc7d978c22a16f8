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
from ..params import ORDERS, split_ident
from .base import Model, Resonance, SteadyStates
from .internal12 import INTERNAL12, INTERNAL12_2
from .primary import PRIMARY, PRIMARY2

#: name -> model (order 1, the paper's method); the scene key ``model`` is one of these names.
MODELS = {"primary": PRIMARY, "internal-1:2": INTERNAL12}

#: (name, order) -> model: every variant of every case. A case declares its second order
#: by adding ``(name, 2)`` here; the scene key ``order`` picks the variant (default 1).
VARIANTS: dict[tuple[str, int], Model] = {(m.name, m.order): m
                                          for m in (*MODELS.values(), PRIMARY2, INTERNAL12_2)}

DEFAULT = "primary"


def get(name: str | Model | None = None, order: int | None = None) -> Model:
    """The model ``name`` at ``order`` (a Model passes through; None: the default case;
    ``name`` may carry its order as a :attr:`Model.ident`, e.g. ``"primary@2"``)."""
    if isinstance(name, Model):
        if order is None or order == name.order:
            return name
        name = name.name
    case, own = split_ident(DEFAULT if name is None else name)
    if case not in MODELS:
        raise SceneError("model", name, "one of " + ", ".join(MODELS))
    order = own if order is None else order
    if order == 1:
        return MODELS[case]
    try:
        return VARIANTS[case, order]
    except (KeyError, TypeError):
        raise SceneError("order", order, _orders_expected(case)) from None


def _orders_expected(case: str) -> str:
    have = sorted({1} | {o for (n, o) in VARIANTS if n == case})
    return "one of " + ", ".join(map(str, have)) + (
        f" for model {case}" if len(have) < len(ORDERS) else "")


def check_scene(scene) -> None:
    """Refuse a scene whose ``model`` is unknown, whose ``order`` that model does not have,
    or whose ``coefficients`` are not one of that variant's coefficient sets (SceneError
    naming the key)."""
    if isinstance(scene.order, bool) or scene.order not in ORDERS:
        raise SceneError("order", scene.order, "one of " + ", ".join(map(str, ORDERS)))
    model = get(scene.model, scene.order)
    sets = tuple(model.coefficient_sets)
    if scene.coefficients not in sets:
        raise SceneError("coefficients", scene.coefficients, "one of " + ", ".join(sets)
                         + ("" if model.ident == DEFAULT else f" for model {model.ident}"))


def steady_scene(scene) -> SteadyStates:
    """Steady states of a :class:`~pendres.params.Scene` (its model, params and coefficient set)."""
    model = get(scene.model_ref)
    return model.solve(model.flow(scene.params, scene.coefficients))


__all__ = ["MODELS", "VARIANTS", "DEFAULT", "Model", "Resonance", "SteadyStates", "PRIMARY", "PRIMARY2", "INTERNAL12",
           "INTERNAL12_2",
           "get", "check_scene", "steady_scene"]
