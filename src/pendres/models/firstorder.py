"""The first-order solution: full state (z, zdot, phi, phidot) <-> slow state, both models.

Every model's slow state is two Cartesian pairs (u_j, v_j) = (a_j cos theta_j, a_j sin
theta_j) of the modes z and phi; the models differ only in the frequency the swing's phase
is measured against (p2 for (44)-(47), px/2 for the internal resonance 1 = 2w), which the
functions take as ``swing_frequency``. A model's ``initial_state`` / ``reconstruct`` call
them.

Initial amplitudes and phases (the mapping, section 3-4 of the paper)
--------------------------------------------------------------------
The first-order solution (28)-(29) with (40)-(41) is::

    z   ~ a1 cos(tau + psi1) = a1 cos(px tau - theta1),   theta1 = sigma1 tau - psi1
    phi ~ a2 cos(w tau + psi2) = a2 cos(p2 tau - theta2), theta2 = sigma2 tau - psi2

with the velocities taken on the fast scale, ``zdot ~ -a1 sin(tau + psi1)``
and ``phidot ~ -w a2 sin(w tau + psi2)`` (the slow derivatives are of higher
order). Inverting at the start time ``t0``::

    a1 = hypot(z, zdot),        Phi1 = atan2(-zdot, z),        theta1 = px t0 - Phi1
    a2 = hypot(phi, phidot/w),  Phi2 = atan2(-phidot/w, phi),  theta2 = p2 t0 - Phi2

(at t0 = 0: theta_i = -psi_i). The sign convention is the one that makes
(44)-(47) what averaging eqs. (13)-(14) gives: with z = a1 cos(px tau - theta1)
the forcing rx px^2 cos(px tau) feeds a1' = ... + F1 sin(theta1).

Before this inversion the non-resonant *linear* forced responses are taken out
of the initial state (``subtract_forced=True``, the default): the response of
z to f1 cos(p1 tau) and that of phi to the horizontal support motion
ry py^2 sin(py tau) (the f1 term of (32) and the ry term of (31), here with
damping). They are part of every solution, are not described by a1, a2, and
they are not small at the start: a pendulum released at rest while the support
shakes at py = 7.3 must swing freely with amplitude ~ ry py^3 / (py^2 - w^2) / w
(about 0.03 for fig2.yaml) to cancel the forced velocity, and that free swing
*is* a2(0). Terms quadratic in the amplitudes (the DC shift w^2 a2^2 / 4 of z
and its 2w harmonic, the 1 +- w components of phi) are of relative size
a_i ~ 1e-2 and are not subtracted.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..errors import OutsideValidityError

if TYPE_CHECKING:
    from ..params import Initial, Params


def _linear_response(amplitude, omega, damping, frequency, key):
    """Complex amplitude X of x'' + damping x' + omega^2 x = Re(amplitude e^{i frequency t})."""
    den = omega**2 - frequency**2 + 1j * damping * frequency
    if amplitude == 0:
        return 0j
    if den == 0:
        raise OutsideValidityError(
            f"params.{key}: got {frequency:g}, expected a frequency away from the undamped "
            f"natural frequency {omega:g}: the forced response is unbounded")
    return amplitude / den


def forced_response(params: Params, t):
    """Non-resonant linear forced responses (z, zdot, phi, phidot) at times ``t``.

    z:   z'' + c1 z' + z = f1 cos(p1 t)                (f1 term of (13), cf. (32))
    phi: phi'' + c2 phi' + w^2 phi = ry py^2 sin(py t)  (ry term of (14), cf. (31))

    Their steady (damped) solutions, which the slow flow does not describe.
    """
    t = np.asarray(t, dtype=float)
    Z = _linear_response(params.f1, 1.0, params.c1, params.p1, "p1")
    # ry py^2 sin(py t) = Re(-i ry py^2 e^{i py t})
    Phi = _linear_response(-1j * params.ry * params.py**2, params.w, params.c2, params.py, "py")
    ez, ep = np.exp(1j * params.p1 * t), np.exp(1j * params.py * t)
    return ((Z * ez).real, (1j * params.p1 * Z * ez).real,
            (Phi * ep).real, (1j * params.py * Phi * ep).real)


def initial_slow_state(params: Params, initial: Initial, t0: float = 0.0,
                       subtract_forced: bool = True,
                       swing_frequency: float | None = None) -> np.ndarray:
    """Cartesian slow state (u1, v1, u2, v2) = (a1 cos th1, a1 sin th1, a2 cos th2, a2 sin th2)
    that matches the state ``initial`` at time ``t0`` (see the module doc).

    ``swing_frequency`` is the frequency the swing's phase theta2 is measured against:
    p2 for (44)-(47) (the default), px / 2 for the internal resonance 1 = 2w.
    """
    p2 = params.p2 if swing_frequency is None else swing_frequency
    z, zd, ph, phd = initial.z, initial.zdot, initial.phi, initial.phidot
    if subtract_forced:
        fz, fzd, fph, fphd = (float(x) for x in forced_response(params, t0))
        z, zd, ph, phd = z - fz, zd - fzd, ph - fph, phd - fphd
    a1, Phi1 = math.hypot(z, zd), math.atan2(-zd, z)
    a2, Phi2 = math.hypot(ph, phd / params.w), math.atan2(-phd / params.w, ph)
    th1 = params.px * t0 - Phi1
    th2 = p2 * t0 - Phi2
    return np.array([a1 * math.cos(th1), a1 * math.sin(th1), a2 * math.cos(th2), a2 * math.sin(th2)])


def first_order_state(params: Params, slow, t, add_forced: bool = True,
                      swing_frequency: float | None = None):
    """The first-order motion (z, zdot, phi, phidot) described by slow states ``slow``
    (..., 4) Cartesian at times ``t`` — the inverse of :func:`initial_slow_state` (same
    ``swing_frequency``)."""
    p2 = params.p2 if swing_frequency is None else swing_frequency
    slow = np.asarray(slow, dtype=float)
    t = np.asarray(t, dtype=float)
    a1 = np.hypot(slow[..., 0], slow[..., 1])
    a2 = np.hypot(slow[..., 2], slow[..., 3])
    ph1 = params.px * t - np.arctan2(slow[..., 1], slow[..., 0])
    ph2 = p2 * t - np.arctan2(slow[..., 3], slow[..., 2])
    out = [a1 * np.cos(ph1), -a1 * np.sin(ph1), a2 * np.cos(ph2), -params.w * a2 * np.sin(ph2)]
    if add_forced:
        out = [x + f for x, f in zip(out, forced_response(params, t))]
    return tuple(out)
