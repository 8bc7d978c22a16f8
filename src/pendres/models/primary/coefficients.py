"""Cubic coefficients of the slow flow (44)-(47), one named set per source.

The slow flow has the structure (F1 = rx px^2 / 2, F2 = f2 / (2 w))::

    a1' = -c1/2 a1 + F1 sin(theta1)                                  (45)
    a1 theta1' = sigma1 a1 + alpha a1 a2^2 + F1 cos(theta1)          (44)
    a2' = -c2/2 a2 + F2 sin(theta2)                                  (47)
    a2 theta2' = sigma2 a2 + beta a2 a1^2 + gamma a2^3 + F2 cos(theta2)   (46)

so a set is three functions of w (alpha, beta, gamma) and the two forcing amplitudes
F1(rx, px), F2(f2, w, p2).  With z ~ a1 cos(tau + psi1),
phi ~ a2 cos(w tau + psi2) and theta_j = sigma_j tau - psi_j, the free (unforced, undamped)
frequencies are 1 - alpha a2^2 for the z-mode and w - beta a1^2 - gamma a2^2 for the swing.

Sets:

* ``derived`` -- the multiple-scale derivation of ``scripts/derive_slowflow.py`` applied to
  (13)-(14) with the paper's orderings; checked against frequencies measured on the full
  equations in ``tests/test_frequency_shifts.py``.
* ``paper`` -- as printed in (44) and (46) (identical to (42)-(43)).
* ``paper49`` -- alpha, beta as printed, and the gamma implied by the frequency response (49),
  which disagrees with (46); the curves of Figs. 3-6 may have been drawn from (48)-(49).

See docs/errata.md for the comparison.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...errors import OutsideValidityError, SceneError
from ..base import CoefficientSet


@dataclass(frozen=True)
class Coefficients(CoefficientSet):
    """A coefficient set of (44)-(47): the frequency shifts alpha, beta, gamma as functions
    of w and the forcing amplitudes F1, F2."""

    alpha: Callable  # coefficient of a1 a2^2 in (44): z-mode frequency shift by the swing
    beta: Callable   # coefficient of a2 a1^2 in (46): swing frequency shift by the z-mode
    gamma: Callable  # coefficient of a2^3 in (46): swing frequency shift by itself
    # forcing amplitudes of (45) and (47); the paper's rx px^2 / 2 and f2 / (2 w) by default
    F1: Callable = lambda rx, px: rx * px**2 / 2.0
    F2: Callable = lambda f2, w, p2: f2 / (2.0 * w)

    def __call__(self, w):
        w = np.asarray(w, dtype=float)
        return self.alpha(w), self.beta(w), self.gamma(w)

    def forcing(self, rx, px, f2, w, p2):
        """(F1, F2) of (45), (47) for these parameters (arrays broadcast)."""
        return self.F1(rx, px), self.F2(f2, w, p2)


DERIVED = Coefficients(
    name="derived",
    source="multiple-scale derivation from (13)-(14), scripts/derive_slowflow.py",
    alpha=lambda w: 3 * w**2 * (1 - w**2) / (4 * (4 * w**2 - 1)),
    beta=lambda w: 3 * w * (1 - w**2) / (4 * (4 * w**2 - 1)),
    gamma=lambda w: w * (w**2 - 1) * (8 * w**2 + 1) / (16 * (4 * w**2 - 1)),
    # The kinematic forcing enters at O(eps^2), so the third-order solvability condition
    # carries its O(sigma1) correction (docs/errata.md, (38)): F1 = rx px^2 (1 - sigma1/2) / 2
    # to this order. rx px^2 / (1 + px) is that value and is exact for the linear oscillator
    # z'' + z = rx px^2 cos(px tau); f2 / (w + p2) is its counterpart for the moment (its
    # correction is of fourth order, and it too makes the linear response exact).
    F1=lambda rx, px: rx * px**2 / (1.0 + px),
    F2=lambda f2, w, p2: f2 / (w + p2),
)

PAPER = Coefficients(
    name="paper",
    source="as printed in eqs. (44) and (46) of the paper",
    alpha=lambda w: (7 * w**2 - 1) * w**2 / (4 * (4 * w**2 - 1)),
    beta=lambda w: (7 * w**2 - 1) * w / (4 * (4 * w**2 - 1)),
    gamma=lambda w: (8 * w**4 + 5 * w**2 - 1) * w / (16 * (4 * w**2 - 1)),
)

PAPER49 = Coefficients(
    name="paper49",
    source="alpha, beta as printed in (44), (46); gamma as implied by the printed (49)",
    alpha=PAPER.alpha,
    beta=PAPER.beta,
    gamma=lambda w: (8 * w**4 - 5 * w**2 + 1) * w / (16 * (4 * w**2 - 1)),
)

SETS = {"derived": DERIVED, "paper": PAPER, "paper49": PAPER49}


def get(name: str) -> Coefficients:
    try:
        return SETS[name]
    except KeyError:
        raise SceneError("coefficients", name, "one of " + ", ".join(SETS)) from None


#: Half-width of the band around the internal resonance 1 = 2w where the slow flow
#: (44)-(47) is refused.  The coefficients are singular at w = 1/2, and a z-oscillation of
#: amplitude a1 makes the swing autoparametrically unstable (which the slow flow cannot
#: show) for |w - 1/2| < 3 a1 / 8 (measured on the full equations: +-0.018 at a1 = 0.05,
#: +-0.036 at a1 = 0.1).  0.05 keeps that band out for a1 up to about 0.13; at its edge
#: (w = 0.45) the swing's measured frequency shift at a2 = 0.05 is within 2 % of the
#: derived gamma a2^2.  No other value of w makes the third-order slow flow singular
#: (at w = 1 the would-be resonant cubic terms have zero coefficient).
INTERNAL_RESONANCE_GAP = 0.05

#: Half-width of the bands around the external resonances that (44)-(47) assumes absent:
#: py = w, py = |1 - w|, py = 1 + w (for ry > 0) and p1 = 1 (for f1 > 0); section 4.
EXTERNAL_RESONANCE_GAP = 0.05


def _first(values, bad) -> float:
    return float(np.broadcast_to(values, np.shape(bad))[bad][0])


#: Relative slack of the band edges: w = 0.45 is |w - 1/2| = 0.04999999999999999 in binary
#: floating point and must count as on the edge (accepted), as the message says.
_EDGE_RTOL = 1e-9


def check_validity(w, *, py=None, ry=None, p1=None, f1=None) -> None:
    """Refuse parameters where the slow flow (44)-(47) does not hold.

    Always: w near the internal resonance 1 = 2w.  If ``py`` and ``ry`` are given: py near
    w, |1 - w| or 1 + w while ry > 0 (the horizontal support motion).  If ``p1`` and ``f1``
    are given: p1 near 1 while f1 > 0 (the force along the pendulum).  A value on a band's
    edge is accepted. Arguments broadcast; the first offending value is named.
    """
    w = np.asarray(w, dtype=float)
    bad = np.atleast_1d(np.abs(2.0 * w - 1.0) < 2.0 * INTERNAL_RESONANCE_GAP * (1 - _EDGE_RTOL))
    if np.any(bad):
        raise OutsideValidityError(
            f"params.w: got {_first(np.atleast_1d(w), bad):g}, expected |w - 1/2| >= "
            f"{INTERNAL_RESONANCE_GAP:g}: near the internal resonance 1 = 2w the scene is "
            "outside the validity of the slow flow (44)-(47) (its coefficients are singular "
            "at w = 1/2; model internal-1:2 describes this resonance: --set model=internal-1:2)")
    g = EXTERNAL_RESONANCE_GAP * (1 - _EDGE_RTOL)
    if py is not None and ry is not None:
        py_, ry_, w_ = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, float)) for x in (py, ry, w)))
        near = np.minimum.reduce([np.abs(py_ - w_), np.abs(py_ - np.abs(1 - w_)), np.abs(py_ - 1 - w_)])
        bad = (near < g) & (ry_ > 0)
        if np.any(bad):
            raise OutsideValidityError(
                f"params.py: got {_first(py_, bad):g}, expected py at least {EXTERNAL_RESONANCE_GAP:g} away from w, "
                "|1 - w| and 1 + w when ry > 0: near these resonances the scene is outside "
                "the validity of the slow flow (44)-(47), which omits the horizontal excitation "
                "ry sin(py tau)")
    if p1 is not None and f1 is not None:
        p1_, f1_ = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, float)) for x in (p1, f1)))
        bad = (np.abs(p1_ - 1.0) < g) & (f1_ > 0)
        if np.any(bad):
            raise OutsideValidityError(
                f"params.p1: got {_first(p1_, bad):g}, expected |p1 - 1| >= {EXTERNAL_RESONANCE_GAP:g} "
                "when f1 > 0: "
                "near p1 = 1 the scene is outside the validity of the slow flow (44)-(47), "
                "which omits the force f1 cos(p1 tau) along the pendulum")
