"""The exact response of the full equations (13)-(14): invariant tori by harmonic balance.

Not a slow-flow model: a second way of solving the full equations, beside
:mod:`pendres.simulation`. A steady response of the forced pendulum with base
frequencies ``omega = (omega_1, ..., omega_m)`` (m = 1 or 2) is an invariant m-torus
``z(t), phi(t) = U(omega_1 t, ..., omega_m t)`` with ``U`` 2*pi-periodic in each angle.
:mod:`pendres.torus.fourier` holds its representation (:class:`Torus`) and the
spectral operations on it.
"""

from .fourier import Torus

__all__ = ["Torus"]
