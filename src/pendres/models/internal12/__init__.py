"""The internal-resonance model 1 = 2w with the kinematic excitation px ~ 1 (``internal-1:2``)."""

from __future__ import annotations

from .steady import INTERNAL12

__all__ = ["INTERNAL12"]
