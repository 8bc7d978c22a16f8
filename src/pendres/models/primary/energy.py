"""Energy in each mode, from the full motion and from the primary slow flow (44)-(47).

Definitions (dimensionless, per m L^2 omega_1^2), those of the linearised modes
of (13)-(14) — z'' + z = 0 and phi'' + w^2 phi = 0::

    E_z   = (zdot^2 + z^2) / 2            E_phi = (phidot^2 + w^2 phi^2) / 2

For the first-order motion z = a1 cos(.), zdot = -a1 sin(.), phi = a2 cos(.),
phidot = -w a2 sin(.) they are constant over a fast period::

    E_1 = a1^2 / 2                         E_2 = w^2 a2^2 / 2

and (45), (47) give their balance on the slow scale::

    dE_1/dt = F1 a1 sin(theta1) - c1 a1^2 / 2          (kinematic excitation rx, minus damping)
    dE_2/dt = w^2 (F2 a2 sin(theta2) - c2 a2^2 / 2)     (moment f2, minus damping)

Applied to the full motion, E_z and E_phi are best taken of the state minus the
non-resonant forced responses (``models.firstorder.forced_response``), the part that
a1, a2 describe: the forced swing at py alone has phidot ~ ry py and would
dominate E_phi (the energy figure of this model, ``figures.py`` beside this file, does this).

In this slow flow the modes exchange no energy directly: the coupling
(alpha, beta, gamma) moves the phases, and through sin(theta_i) the share each
mode draws from its source.
"""

from __future__ import annotations

import numpy as np


def modal_energy(w, z, zdot, phi, phidot):
    """(E_z, E_phi) of the full motion, arrays of the shape of the inputs."""
    z, zdot, phi, phidot = (np.asarray(x, dtype=float) for x in (z, zdot, phi, phidot))
    return 0.5 * (zdot**2 + z**2), 0.5 * (phidot**2 + w**2 * phi**2)


def slow_energy(w, a1, a2):
    """(E_1, E_2) = (a1^2 / 2, w^2 a2^2 / 2)."""
    a1, a2 = np.asarray(a1, dtype=float), np.asarray(a2, dtype=float)
    return 0.5 * a1**2, 0.5 * w**2 * a2**2


def slow_power(flow, w, a1, theta1, a2, theta2):
    """Power balance of the slow flow: ((input_1, damping_1), (input_2, damping_2)).

    ``input_i`` is the power drawn from the excitation, ``damping_i`` the power
    dissipated (>= 0); dE_i/dt = input_i - damping_i.
    """
    a1, th1, a2, th2 = (np.asarray(x, dtype=float) for x in (a1, theta1, a2, theta2))
    in1 = flow.F1 * a1 * np.sin(th1)
    d1 = 0.5 * flow.c1 * a1**2
    in2 = w**2 * flow.F2 * a2 * np.sin(th2)
    d2 = 0.5 * w**2 * flow.c2 * a2**2
    return (in1, d1), (in2, d2)
