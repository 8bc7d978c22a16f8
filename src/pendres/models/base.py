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
    every steady state (complete), NaN-padded slots, broadcast over S, with stability
    (a model with ``complete`` False: ``solve(flow, seeds=None)``, see "Orders").
``residual(y, flow) -> (...)``
    scaled residual of the fixed-point equations.
``initial_state(params, initial, t0, subtract_forced=True) -> (n,)``,
``reconstruct(params, slow, t, add_forced=True) -> (z, zdot, phi, phidot)``
    the first-order solution: full state -> slow state and back
    (:mod:`pendres.models.firstorder` holds the mapping both models share).
``figures``
    optional model-specific figures (name -> ``draw(...)``, e.g. the energy balance of
    (44)-(47)); a command asked for a figure the model lacks refuses before any work.

The state dimension
-------------------
The generic analysis holds steady states as two amplitude-phase pairs: the columns
``a1, theta1, a2, theta2`` of :class:`SteadyStates`, the branches of a sweep, the HDF5
layouts (dimension ``eigenvalue`` of size n = 4) and the first-order mapping of the two
modes z and phi are written for them. A model of another shape is refused when it is
made (:class:`Model` checks ``state_names``, ``amplitudes``, ``phases``: n = 4, the
amplitudes ``a1, a2`` and the phases ``theta1, theta2``), not computed with silently.
The stability verdicts (:mod:`pendres.stability`) hold for any n: eigenvalues and the
Hurwitz determinants of the characteristic polynomial (section 6's four conditions where
n = 4).

Orders
------
A model is one resonance case at one order of the expansion (``order``; its
``ident``, e.g. ``"primary"`` or ``"primary@2"``, is what the analysis passes around
and :func:`pendres.models.get` resolves). Order 1 is the paper's method; order 2 carries
the solvability conditions one nonzero order further (reconstituted: one set of
modulation equations in the physical time) and reconstructs z, phi with the
non-resonant harmonics. An order-2 model has the same interface; its ``solve`` also
fills ``SteadyStates.correction`` and ``spurious`` (the guard against roots that are
artefacts of truncation, :mod:`pendres.models.secondorder`), and a spurious root is never
``valid``. Its states are not certified complete (``Model.complete`` False): they are the
first-order states continued into the second-order terms (and, for some cases, a scan), and
``solve`` takes ``seeds``, candidate states it polishes and adds, so that a sweep continues
every state along its parameter from the neighbouring values
(:func:`pendres.sweeps.continue_along`) and its folds are the second order's own. A case declares its order-2 variant by adding it to
:data:`pendres.models.VARIANTS` under ``(name, 2)``.

Generic pieces
--------------
:class:`FlowBase` (``broadcast``, ``take``, ``shape`` of a flow's parameter arrays),
:class:`SteadyStates` (every model's ``solve`` returns one), :func:`stability_slots`,
:data:`RESIDUAL_TOL`, :class:`CoefficientSet` (the record of a named coefficient set), and
:func:`polar` / :func:`cartesian` of the state pairs; the first-order mapping is
:mod:`pendres.models.firstorder`, the one time integration of a slow flow
:mod:`pendres.models.integration`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any, Callable, Mapping

import numpy as np

from ..params import model_ident


#: The state dimension n, the amplitudes and the phases every model has (module doc).
STATE_DIMENSION = 4
AMPLITUDES = ("a1", "a2")
PHASES = ("theta1", "theta2")

#: Bounds of the asymptotic validity of the slow flows of (13)-(14): the expansions treat
#: the amplitudes as small (for (44)-(47), the Taylor series of sin, cos to the cubic term:
#: the neglected fifth-order terms are below a2^2/20 = 1.25 % of the kept cubic ones at
#: a2 = 0.5 rad, and a1 <= 0.3 keeps the spring length 1 + z within 30 %). The models
#: share them (``Model.valid_max``).
VALID_MAX = {"a1": 0.3, "a2": 0.5}

#: A polished candidate is a steady state when its scaled residual is at most this
#: (every model's solver).
RESIDUAL_TOL = 1e-10


@dataclass(frozen=True)
class CoefficientSet:
    """One named set of a model's slow-flow coefficients (``Model.coefficient_sets``): its
    name in scenes (``coefficients: <name>``) and where it comes from. A model whose sets
    differ in more than their source adds its coefficients as fields of a subclass
    (``models.primary.coefficients.Coefficients``: alpha, beta, gamma, F1, F2)."""

    name: str
    source: str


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
    covers: tuple[str, ...]     # keys of pendres.resonances.CONDITIONS the model is derived for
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
    figures: Mapping[str, Callable] = field(default_factory=dict)
    _kernel: Callable | None = None
    #: order of the expansion: 1 the paper's method (the solvability conditions to the
    #: first nonzero order), 2 one order further (module doc, "Orders")
    order: int = 1
    #: degree of the vector field as a polynomial in the state (3 for (44)-(47); the
    #: difference formulas of :mod:`pendres.normal_form` are exact up to 3)
    degree: int = 3
    #: ``solve`` lists every steady state (certified, e.g. by elimination to one
    #: polynomial). Where False (the second orders) ``solve(flow, seeds=None)`` also takes
    #: candidate states, S + (M, n) Cartesian, polished by Newton's method and listed where
    #: they converge: a sweep seeds each value with its neighbours' states (module doc,
    #: "Orders")
    complete: bool = True

    def __post_init__(self):
        # the one shape the generic analysis holds (module doc, "The state dimension")
        if (len(self.state_names) != STATE_DIMENSION or tuple(self.amplitudes) != AMPLITUDES
                or tuple(self.phases) != PHASES):
            raise ValueError(
                f"model {self.name!r}: state {tuple(self.state_names)}, amplitudes "
                f"{tuple(self.amplitudes)}, phases {tuple(self.phases)}; the analysis holds "
                f"n = {STATE_DIMENSION} states with amplitudes {AMPLITUDES} and phases {PHASES}")

    @property
    def ident(self) -> str:
        """The reference ``models.get`` resolves back to this model (name, and order if not 1)."""
        return model_ident(self.name, self.order)

    def figure(self, name: str):
        """The model's figure ``name``, or None where the model has none."""
        return self.figures.get(name)

    def __repr__(self) -> str:
        return f"Model({self.name!r}: {self.description})"

    @property
    def kernel(self):
        """The compiled ``f(t, y, p, out)`` (numba compiles it on first call)."""
        return self._kernel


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


class FlowBase:
    """What every flow (a frozen dataclass of parameter arrays, shape S) can do."""

    def broadcast(self):
        """The same flow with every field broadcast to the common shape S."""
        arrays = np.broadcast_arrays(*(np.asarray(getattr(self, f.name), float) for f in fields(self)))
        return type(self)(*arrays)

    def take(self, index):
        """The flow of one parameter point (or a sub-array) of S."""
        b = self.broadcast()
        return type(self)(*(getattr(b, f.name)[index] for f in fields(b)))

    @property
    def shape(self):
        return np.broadcast_shapes(*(np.shape(getattr(self, f.name)) for f in fields(self)))


@dataclass(frozen=True)
class SteadyStates:
    """All steady states of a slow flow, broadcast over its parameter shape S.

    Per-state arrays have shape S + (K,) with K the model's number of root slots
    (eigenvalues S + (K, n)), NaN / False padded, sorted by a2 ascending, then a1.
    """

    a1: np.ndarray
    a2: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    count: np.ndarray           # S: number of isolated states
    stable: np.ndarray          # asymptotically stable (max Re lambda < -tol)
    marginal: np.ndarray        # |max Re lambda| <= tol (see stability.MARGINAL_RTOL)
    eigenvalues: np.ndarray     # S + (K, n) complex, by decreasing real part
    routh_hurwitz: np.ndarray   # Routh-Hurwitz verdict of section 6
    residual: np.ndarray        # scaled residual of the Cartesian equations
    valid: np.ndarray           # a1, a2 within the model's valid_max (and not spurious)
    continuum: np.ndarray       # S: a continuum of fixed points exists besides the listed ones
    # second order only (None at order 1): per state the ratio of the second-order terms
    # to the first-order ones (``models.secondorder.correction_ratio``) and whether it
    # exceeds ``SPURIOUS_RATIO``, i.e. the root is an artefact of truncation, not a state
    correction: np.ndarray | None = None
    spurious: np.ndarray | None = None
    # what the solver could not guarantee (e.g. completeness of a continued order 2), said
    # with every table of the states ("" where nothing needs saying)
    note: str = ""

    @property
    def shape(self):
        return self.count.shape

    @property
    def max_real(self) -> np.ndarray:
        """max Re lambda of every state (NaN in padding slots)."""
        return self.eigenvalues[..., 0].real

    @property
    def cartesian(self) -> np.ndarray:
        """States as (u1, v1, u2, v2), shape S + (K, 4)."""
        return cartesian(np.stack([self.a1, self.theta1, self.a2, self.theta2], -1))

    def take(self, index) -> "SteadyStates":
        """The states of one parameter point (or a sub-array) of S."""
        def part(v):
            return v if v is None or isinstance(v, str) else v[index]
        return SteadyStates(*(part(getattr(self, f.name)) for f in fields(self)))


def flat_array(a) -> np.ndarray:
    """``a`` flattened to (N,) floats in memory of its own (contiguous, writeable). A field of
    a broadcast flow is a read-only view (stride 0 where broadcast), and
    ``np.ascontiguousarray`` hands such a view back unchanged where it has one element;
    passed to a compiled kernel it makes numba warn (FutureWarning: broadcast arrays will
    not be writeable). The solvers flatten their flows with this."""
    return np.array(a, dtype=float).reshape(-1)


def join_notes(notes) -> str:
    """The notes of several solves as one: each clause (``"; "``-separated) once, in order."""
    return "; ".join(dict.fromkeys(c for n in notes if n for c in n.split("; ") if c))


def stability_slots(shape, row, slot, st):
    """The verdicts of ``st`` (a :class:`~pendres.stability.Stability` of the states found
    at ``(row, slot)``) spread onto slots of ``shape`` (N, K): stable, marginal,
    Routh-Hurwitz (False in empty slots) and eigenvalues (N, K, n) (NaN there). Shared by
    every model's solver."""
    stable = np.zeros(shape, bool)
    marginal, rh = stable.copy(), stable.copy()
    lam = np.full(tuple(shape) + (st.eigenvalues.shape[-1],), np.nan + 0j)
    stable[row, slot], marginal[row, slot], rh[row, slot], lam[row, slot] = (
        st.stable, st.marginal, st.routh_hurwitz, st.eigenvalues)
    return stable, marginal, rh, lam
