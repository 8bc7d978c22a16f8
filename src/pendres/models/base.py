"""What a slow-flow model provides: the seam between one resonance case and the rest.

A *model* is one set of modulation equations obtained by multiple scales for one
resonance case (today: the primary resonances px ~ 1, p2 ~ w of (44)-(47); next:
the internal resonance 1 ~ 2w). Stability, sweeps, folds, I/O, plots and the
command line talk to a model only through the attributes and methods below, so a
second model plugs in by writing one module in :mod:`pendres.models` and adding it
to ``MODELS`` there.

State and shapes
----------------
The state is Cartesian, ``y[..., n]`` with ``n = len(state_names)``, regular at zero
amplitude: pairs ``(y[2k], y[2k+1]) = (a_k cos theta_k, a_k sin theta_k)``, so the
amplitude ``amplitudes[k]`` is ``hypot(y[2k], y[2k+1])`` and the phase ``phases[k]``
is ``atan2(y[2k+1], y[2k])``. A *flow* (:meth:`Model.flow`) is a frozen dataclass of
parameter arrays of one common broadcast shape S (``broadcast()``, ``take(index)``),
so one flow describes one parameter point or a whole sweep or grid.

Methods (all pure: no I/O, no printing)
---------------------------------------
``check(params)``
    raise :class:`~pendres.errors.OutsideValidityError` where the model does not hold.
``flow(params, coefficients="derived", **overrides) -> Flow``
    overrides replace parameters (any of ``parameters``) by arrays that broadcast.
``rhs(y, flow) -> (..., n)``, ``jacobian(y, flow) -> (..., n, n)``
    the vector field and its Jacobian, numpy, broadcasting over states and S.
``kernel``, ``parameter_vector(flow) -> (k,)``
    a numba ``@njit`` function ``f(t, y, p, out)`` writing dy/dt for one parameter
    point ``p = parameter_vector(flow)`` (the slow flow is autonomous; t is unused).
``solve(flow) -> SteadyStates``
    every steady state (complete), NaN-padded slots, broadcast over S, with stability.
``residual(y, flow) -> (...)``
    scaled residual of the fixed-point equations.
``initial_state(params, initial, t0, subtract_forced=True) -> (n,)``,
``reconstruct(params, slow, t, add_forced=True) -> (z, zdot, phi, phidot)``
    the first-order solution: full state -> slow state and back.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np


@dataclass(frozen=True)
class Resonance:
    """One resonance condition a model covers, e.g. ``px ~ 1`` (the detuning that measures it)."""

    condition: str      # e.g. "px = 1 + sigma1"
    detuning: str       # the scene parameter that measures the distance, e.g. "sigma1"
    excitation: str     # what drives it, e.g. "rx (vertical support motion)"


@dataclass(frozen=True, repr=False)
class Model:
    """A slow-flow model: its vocabulary as data, its operations as functions.

    The functions are held as fields (each a pure function documented in the module
    that defines it) so that a model is a plain record one can read, test and list.
    """

    name: str
    description: str
    state_names: tuple[str, ...]
    amplitudes: tuple[str, ...]
    phases: tuple[str, ...]
    parameters: tuple[str, ...]
    coefficient_sets: Mapping[str, Any]
    valid_max: Mapping[str, float]
    resonances: tuple[Resonance, ...]
    check: Callable
    flow: Callable
    rhs: Callable
    jacobian: Callable
    parameter_vector: Callable
    solve: Callable
    residual: Callable
    initial_state: Callable
    reconstruct: Callable
    ignored: Mapping[str, str] = field(default_factory=dict)
    _kernel: Callable | None = None
    _kernel_loader: Callable | None = None

    def __repr__(self) -> str:
        return f"Model({self.name!r}: {self.description})"

    @property
    def kernel(self):
        """The compiled ``f(t, y, p, out)``, loaded on first use (numba compiles lazily)."""
        if self._kernel is not None:
            return self._kernel
        return self._kernel_loader()


def polar(y) -> np.ndarray:
    """Cartesian pairs (..., 2m) -> (a_1, theta_1, ..., a_m, theta_m), theta in (-pi, pi]."""
    y = np.asarray(y, dtype=float)
    out = np.empty(y.shape)
    out[..., 0::2] = np.hypot(y[..., 0::2], y[..., 1::2])
    out[..., 1::2] = np.arctan2(y[..., 1::2], y[..., 0::2])
    return out


def cartesian(p) -> np.ndarray:
    """(a_1, theta_1, ..., a_m, theta_m) (..., 2m) -> Cartesian pairs (a cos theta, a sin theta)."""
    p = np.asarray(p, dtype=float)
    out = np.empty(p.shape)
    out[..., 0::2] = p[..., 0::2] * np.cos(p[..., 1::2])
    out[..., 1::2] = p[..., 0::2] * np.sin(p[..., 1::2])
    return out
