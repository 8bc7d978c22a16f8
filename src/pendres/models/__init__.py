"""Slow-flow models, one per resonance case; the interface is :mod:`pendres.models.base`.

A new model is one module here defining a :class:`~pendres.models.base.Model`, added
to :data:`MODELS`; the scene key ``model`` picks it (default ``primary``).
"""

from __future__ import annotations

from .base import Model, Resonance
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
        from ..errors import SceneError
        raise SceneError("model", name, "one of " + ", ".join(MODELS)) from None


__all__ = ["MODELS", "DEFAULT", "Model", "Resonance", "PRIMARY", "INTERNAL12", "get"]
