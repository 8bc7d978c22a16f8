"""The exact response of the full equations (13)-(14): invariant tori by harmonic balance.

Not a slow-flow model: a second way of solving the full equations, beside
:mod:`pendres.simulation`. A steady response of the forced pendulum with base
frequencies ``omega = (omega_1, ..., omega_m)`` (m = 1 or 2) is an invariant m-torus
``z(t), phi(t) = U(omega_1 t, ..., omega_m t)`` with ``U`` 2*pi-periodic in each angle.
:mod:`pendres.torus.fourier` holds its representation (:class:`Torus`) and the
spectral operations on it; :mod:`~pendres.torus.hb` the generic harmonic balance,
:mod:`~pendres.torus.pendulum` the equations (13)-(14) in it, :mod:`~pendres.torus.solve`
one torus (:func:`solve_torus`), :mod:`~pendres.torus.exact` the exact states of one
point (:func:`exact_states`), :mod:`~pendres.torus.branch` their branches
(:func:`exact_branches`), :mod:`~pendres.torus.beyond` what the full equations do where a
branch has no stable state (period-doubled tori, chaos).
"""

from .branch import ExactBranch, ExactBranches, continue_torus, exact_branches
from .exact import ExactStates, exact_states
from .fourier import Torus
from .solve import TOL, TorusError, solve_torus

__all__ = ["Torus", "TOL", "TorusError", "solve_torus", "exact_states", "ExactStates",
           "exact_branches", "ExactBranches", "ExactBranch", "continue_torus"]
