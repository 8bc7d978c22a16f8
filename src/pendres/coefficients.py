"""Cubic coefficients of the slow flow (44)-(47), one named set per source.

The slow flow has the structure (F1 = rx px^2 / 2, F2 = f2 / (2 w))::

    a1' = -c1/2 a1 + F1 sin(theta1)                                  (45)
    a1 theta1' = sigma1 a1 + alpha a1 a2^2 + F1 cos(theta1)          (44)
    a2' = -c2/2 a2 + F2 sin(theta2)                                  (47)
    a2 theta2' = sigma2 a2 + beta a2 a1^2 + gamma a2^3 + F2 cos(theta2)   (46)

so a set is three functions of w: alpha, beta, gamma.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class CoefficientSet:
    name: str
    source: str
    alpha: Callable  # coefficient of a1 a2^2 in (44): z-mode frequency shift by the swing
    beta: Callable   # coefficient of a2 a1^2 in (46): swing frequency shift by the z-mode
    gamma: Callable  # coefficient of a2^3 in (46): swing frequency shift by itself

    def __call__(self, w):
        w = np.asarray(w, dtype=float)
        return self.alpha(w), self.beta(w), self.gamma(w)


PAPER = CoefficientSet(
    name="paper",
    source="as printed in eqs. (44) and (46) of the paper",
    alpha=lambda w: (7 * w**2 - 1) * w**2 / (4 * (4 * w**2 - 1)),
    beta=lambda w: (7 * w**2 - 1) * w / (4 * (4 * w**2 - 1)),
    gamma=lambda w: (8 * w**4 + 5 * w**2 - 1) * w / (16 * (4 * w**2 - 1)),
)

SETS = {"paper": PAPER}


def get(name: str) -> CoefficientSet:
    try:
        return SETS[name]
    except KeyError:
        from .errors import SceneError
        raise SceneError("coefficients", name, "one of " + ", ".join(SETS)) from None


#: Half-width of the band around the internal resonance 1 = 2w where the
#: slow flow (44)-(47) does not hold (its coefficients are singular at w = 1/2).
INTERNAL_RESONANCE_GAP = 0.03


def check_validity(w) -> None:
    """Refuse w near the internal resonance 1 = 2w, where this slow flow breaks down."""
    w = np.asarray(w, dtype=float)
    bad = np.abs(2.0 * w - 1.0) < 2.0 * INTERNAL_RESONANCE_GAP
    if np.any(bad):
        from .errors import OutsideValidityError
        wb = float(np.atleast_1d(w)[np.atleast_1d(bad)][0])
        raise OutsideValidityError(
            f"params.w: got {wb:g}, expected |w - 1/2| >= {INTERNAL_RESONANCE_GAP:g}: near the "
            "internal resonance 1 = 2w the slow flow (44)-(47) is outside its validity "
            "(its coefficients are singular at w = 1/2)")
