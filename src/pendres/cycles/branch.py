"""Branches of periodic orbits: started at a Hopf point, continued in one parameter.

The collocation system of :mod:`.collocation` (unknowns Y (N m, n), period T and
parameter q) is one fixed map F: R^{M+2} -> R^{M+1}, M = N m n, continued by
:func:`pendres.continuation.follow` (pseudo-arclength with step control). The
branch starts at a Hopf point from the linear part of the normal form's small
cycle, ``y(t) = y* + 2 eps Re(v exp(i omega t))`` with ``<v, v> = 1``: that orbit is
corrected with its mean square deviation held at ``2 eps^2`` and q free
(:func:`.collocation.solve_at_amplitude`), so the start needs neither the side on
which the cycles lie nor l1 -- which stays an independent check.

Along the branch, every point carries its Floquet multipliers (the trivial one
first). Test functions (their sign changes are located by the continuation):

* ``fold`` (cycle saddle-node): dq/ds, the parameter component of the tangent;
* ``period-doubling``: prod (mu_i + 1) over the nontrivial multipliers (a real
  multiplier through -1);
* ``torus`` (Neimark-Sacker): prod_{i<j} (mu_i mu_j - 1) over the nontrivial ones
  (a complex pair through the unit circle; a real pair with mu_i mu_j = 1, a
  neutral saddle cycle, also changes its sign and is discarded).

The branch ends where its amplitude returns to zero (at another Hopf point), when
it leaves the parameter range, or when the period exceeds ``period_limit`` times
the Hopf period: the orbit is then approaching a homoclinic orbit (the period of
cycles near a homoclinic orbit to a saddle grows like -log|q - q_hom|), and the
stop message says so; likewise after ``wiggle_folds`` folds of cycles at growing
periods (a branch spiralling onto a homoclinic orbit to a saddle-focus turns back
and forth in q, with period doublings between the folds). The mesh is uniform in
time, so orbits very close to a homoclinic one are resolved less well: the branch
is not meant to be followed far into that regime.

Scaling of the arclength (``follow``'s ``scale``): node values by sqrt(N m) (so the
state part measures the L2 change of the orbit), the period by the Hopf period, the
parameter by ``parameter_scale``. The Jacobian handed to ``follow`` is the condensed
operator of :mod:`.compiled` (the model's compiled kernel; each corrector starts from the
previous point's Jacobian, ``follow``'s ``reuse_jacobian``), or with ``compiled=False`` (and
for a field without a kernel) the sparse CSR matrix of :func:`.collocation.jacobian`, solved
by SuperLU: the reference the compiled path is tested against.
"""

from __future__ import annotations

from dataclasses import dataclass, field as dc_field

import numpy as np

from .. import continuation
from ..kinds import CYCLE_KINDS
from ..folds import HopfPoint, refine_hopf
from . import collocation as col
from . import compiled as _compiled
from .field import Field

#: The special points of a cycle branch (``kinds.CYCLE_KINDS``; AUTO labels in ``kinds.LABELS``).
SPECIAL_KINDS = CYCLE_KINDS

#: Where a test function changes sign, its zero is located in the arclength s to this fraction
#: of the step that brackets it (``follow``'s ``event_tol``). The points of the bracket are
#: Newton solutions to ``tol`` = 1e-11 (scaled, the step 1e-3 to 0.1), so s is known to about
#: 1e-10 of the step at best: a tighter bracket only resolves the test function's rounding
#: (iterations of the regula falsi at its noise floor). A fold's parameter is quadratic in s
#: there, so its error is the square of this.
EVENT_TOL = 1e-9


@dataclass(frozen=True)
class SpecialPoint:
    """A special point on a cycle branch (AUTO's vocabulary: HB, LP, PD, TR)."""

    kind: str                   # one of SPECIAL_KINDS
    value: float                # the parameter value
    period: float
    a_min: tuple                # amplitude minima over the orbit
    a_max: tuple
    multipliers: np.ndarray     # (n,) complex
    converged: bool
    index: int                  # between branch points index and index + 1

    def as_dict(self, amplitude_names=("a1", "a2")) -> dict:
        d = {"kind": self.kind, "value": self.value, "period": self.period}
        for name, lo, hi in zip(amplitude_names, self.a_min, self.a_max):
            d[f"{name}_min"], d[f"{name}_max"] = lo, hi
        d["multipliers"] = [[float(m.real), float(m.imag)] for m in self.multipliers]
        d["converged"] = self.converged
        return d


@dataclass(frozen=True)
class CycleBranch:
    """A continued branch of periodic orbits, one row per point."""

    parameter: str
    values: np.ndarray          # (m,) parameter
    period: np.ndarray          # (m,)
    a_min: np.ndarray           # (m, k) amplitude minima over each orbit
    a_max: np.ndarray           # (m, k)
    stable: np.ndarray          # (m,) bool
    multipliers: np.ndarray     # (m, n) complex, trivial first
    special: tuple              # SpecialPoint, ordered along the branch
    stop: str                   # why the continuation ended
    hopf: HopfPoint                  # where it started
    phase_index: int = 0        # the phase condition's component (for re-solving orbits)
    orbits: tuple = dc_field(default=(), repr=False)   # Orbit per point (node values)

    def __len__(self) -> int:
        return self.values.size

    def contains(self, value: float) -> list[int]:
        """Indices i with value between values[i] and values[i+1] (the branch may fold)."""
        v = self.values
        return [i for i in range(v.size - 1) if min(v[i], v[i + 1]) <= value <= max(v[i], v[i + 1])]


class Problem:
    """The extended collocation system of one field on one mesh, packed for ``follow``.

    ``system``: the compiled :class:`~.compiled.System` (q free) that evaluates and solves
    it; None: the numpy reference (:func:`.collocation.residual`, sparse
    :func:`.collocation.jacobian`, :func:`.collocation.monodromy`).
    """

    def __init__(self, field: Field, mesh: col.Mesh, phase_index: int, n: int, system=None):
        self.field, self.mesh, self.phase_index, self.n = field, mesh, phase_index, n
        self.M = mesh.nodes * n
        self.system = system
        self._mu = {}       # multipliers by point: the tests' values serve the record again

    def pack(self, Y, T, q) -> np.ndarray:
        return np.concatenate([np.asarray(Y, float).ravel(), [T, q]])

    def unpack(self, x):
        return x[:self.M].reshape(self.mesh.nodes, self.n), float(x[self.M]), float(x[self.M + 1])

    def F(self, x):
        Y, T, q = self.unpack(x)
        if self.system is not None:
            return self.system.residual(Y, T, q)
        return col.residual(Y, T, q, self.field.f, self.mesh, self.phase_index)

    def jac(self, x):
        Y, T, q = self.unpack(x)
        if self.system is not None:
            return self.system.jacobian(Y, T, q)
        return col.jacobian(Y, T, q, self.field.f, self.field.J, self.mesh, self.phase_index,
                            with_q=True)

    def multipliers(self, x) -> np.ndarray:
        key = np.asarray(x, float).tobytes()
        mu = self._mu.get(key)
        if mu is None:
            Y, T, q = self.unpack(x)
            if self.system is not None:
                mono = self.system.jacobian(Y, T, q).monodromy()
            else:
                mono = col.monodromy(Y, T, q, self.field.J, self.mesh)
            mu = self._mu[key] = col.multipliers(mono)
        return mu

    def orbit(self, x, converged=True, residual=True) -> col.Orbit:
        """The orbit at x (``residual`` False: its ``residual`` NaN, not evaluated)."""
        Y, T, q = self.unpack(x)
        res = float(np.max(np.abs(self.F(x)))) if residual else np.nan
        return col.Orbit(Y=Y, period=T, q=q, mesh=self.mesh, multipliers=self.multipliers(x),
                         residual=res, converged=converged, iterations=0)

    def envelope(self, x, per_interval=8):
        """(a_min (k,), a_max (k,)) of the orbit at x."""
        lo, hi = envelope(self.field, self.orbit(x), per_interval)
        return tuple(lo), tuple(hi)


def _test_period_doubling(problem):
    def test(x, t):
        return float(np.prod(problem.multipliers(x)[1:] + 1.0).real)
    test.needs_tangent = False
    return test


def _pair_products(mu):
    rest = mu[1:]
    return [rest[i] * rest[j] for i in range(rest.size) for j in range(i + 1, rest.size)]


def _test_torus(problem):
    def test(x, t):
        return float(np.prod([p - 1.0 for p in _pair_products(problem.multipliers(x))]).real)

    def spurious(x0, x1):
        # every nontrivial multiplier real at both points: the sign change is a real pair's
        # product through 1 (a neutral saddle cycle), which _record would discard anyway
        return bool(np.all(problem.multipliers(x0)[1:].imag == 0.0)
                    and np.all(problem.multipliers(x1)[1:].imag == 0.0))
    test.spurious = spurious
    test.needs_tangent = False
    return test


def _is_torus(mu, tol=1e-3):
    """At a located torus event: is the critical pair complex on the unit circle?"""
    rest = mu[1:]
    best, pair = np.inf, None
    for i in range(rest.size):
        for j in range(i + 1, rest.size):
            d = abs(rest[i] * rest[j] - 1.0)
            if d < best:
                best, pair = d, (rest[i], rest[j])
    return pair is not None and abs(pair[0].imag) > tol and abs(abs(pair[0]) - 1.0) < 1e-2


def phase_component(hopf: HopfPoint) -> int:
    """The component with the largest share of the critical eigenvector: the phase
    condition's (t = 0 at its extremum)."""
    return int(np.argmax(np.abs(hopf.eigenvector)))


def start_orbit(field: Field, hopf: HopfPoint, mesh: col.Mesh, eps: float, system=None):
    """The small cycle at amplitude eps from the normal form, corrected (see module doc).

    Returns ``(Orbit, phase_index)``; t = 0 at the extremum of the component
    :func:`phase_component`. ``system``: the compiled :class:`~.compiled.System` (q free,
    that phase) to correct it with (None: the numpy reference).
    """
    v = hopf.eigenvector
    k = phase_component(hopf)
    v = v * np.exp(-1j * np.angle(v[k]))        # component k: a cosine, extremum at t = 0
    s = 2 * np.pi * mesh.times()
    Y = hopf.y + 2 * eps * np.real(v[None, :] * np.exp(1j * s)[:, None])
    orbit = col.solve_at_amplitude(field.f, field.J, Y, hopf.period, hopf.q, mesh, k, 2 * eps ** 2,
                                   system=system)
    return orbit, k


def continue_from_hopf(field: Field, hopf: HopfPoint, *, bounds=None, mesh: col.Mesh | None = None,
                       eps: float | None = None, step: float = 0.01, max_step: float = 0.1,
                       max_points: int = 400, period_limit: float = 20.0,
                       parameter_scale: float = 0.01, end_amplitude: float | None = None,
                       wiggle_folds: int = 4,
                       keep_orbits: bool = False, compiled: bool = True) -> CycleBranch:
    """The cycle branch born at ``hopf``, continued in ``field.parameter``.

    ``bounds = (lo, hi)`` limits the parameter; ``eps`` the starting amplitude
    (default 1e-3 of the state scale). The branch stops at a Hopf point (amplitude
    back below ``end_amplitude``, default eps / 2), at the bounds, at
    ``period_limit`` x the Hopf period or after ``wiggle_folds`` folds with the period
    growing (both: the approach to a homoclinic orbit), or at ``max_points``.
    ``compiled`` False: the numpy reference path (see :class:`Problem`) throughout.
    """
    mesh = mesh or col.Mesh.uniform(24, 4)
    n = hopf.y.size
    yscale = max(float(np.max(np.abs(hopf.y))), 1e-3)
    eps = eps or 1e-3 * yscale
    end_amplitude = end_amplitude or 0.5 * eps
    system = None
    if compiled:
        # checked against the numpy field near the Hopf state (any state would do)
        system = _compiled.system(field, mesh, phase_component(hopf), n, True, bounds=bounds,
                                  check=(np.broadcast_to(hopf.y, (mesh.nodes, n)) + 1e-3 * yscale
                                         * np.sin(2 * np.pi * mesh.times())[:, None],
                                         hopf.period, hopf.q))
    orbit, k = start_orbit(field, hopf, mesh, eps, system)
    if not orbit.converged:
        raise continuation.ContinuationError(
            f"no small cycle near the Hopf point at {field.parameter} = {hopf.q:.10g}")
    problem = Problem(field, mesh, k, n, system)
    x0 = problem.pack(orbit.Y, orbit.period, orbit.q)
    scale = np.concatenate([np.full(problem.M, np.sqrt(mesh.nodes)),
                            [hopf.period, parameter_scale]])
    # the branch leaves the Hopf point in the direction of growing amplitude
    direction = x0 - problem.pack(np.broadcast_to(hopf.y, orbit.Y.shape), hopf.period, hopf.q)
    lo = np.full(x0.size, np.nan)
    hi = np.full(x0.size, np.nan)
    if bounds is not None:
        lo[-1], hi[-1] = min(bounds), max(bounds)
    t_limit = period_limit * hopf.period
    history = []    # rms amplitude sqrt(A^2) of the points so far
    turns = []      # periods where the branch turned in q (folds of cycles)
    turn_q = []     # and the parameter there
    last_dir = [np.sign(direction[-1]) or 1.0]

    def stop_on(x, t):
        Y, T, q = problem.unpack(x)
        if T > t_limit:
            return ("homoclinic", f"period {T:.6g} exceeds {period_limit:g} x the Hopf period at "
                                  f"{field.parameter} = {q:.8g}: approaching a homoclinic orbit")
        d = np.sign(t[-1])
        if d and d != last_dir[0]:
            last_dir[0] = d
            turns.append(T)
            turn_q.append(q)
            # folds that accumulate while the period grows: the wiggles of a branch that
            # spirals onto a homoclinic orbit to a saddle-focus (Shil'nikov)
            # (the period at each fold exceeds the one two folds earlier)
            recent = np.asarray(turns[-wiggle_folds:])
            if (len(turns) >= wiggle_folds and np.all(recent[2:] > recent[:-2])
                    and turns[-1] > 2.0 * hopf.period):
                # the folds alternate about the homoclinic orbit's parameter and close in on
                # it: the last two bracket it
                lo_q, hi_q = sorted(turn_q[-2:])
                return ("homoclinic",
                        f"{len(turns)} folds of cycles with the period growing to {T:.6g} "
                        f"({T / hopf.period:.3g} x the Hopf period), the last two at "
                        f"{field.parameter} = {lo_q:.6g} and {hi_q:.6g}, closing in on a homoclinic "
                        f"orbit between them (stopped at {q:.8g}): approaching a homoclinic orbit")
        a = np.sqrt(col.mean_square_deviation(Y, mesh, gradient=False)[0])
        history.append(a)
        if len(history) >= 3 and a < history[-2] and a < 0.25 * max(history):
            # the amplitude falls linearly to zero at a Hopf point: stop before the step
            # would carry the branch through it (beyond, it retraces itself shifted by T/2)
            if a <= 1.5 * (history[-2] - a) or a < end_amplitude:
                return "hopf", f"amplitude falls to zero near {field.parameter} = {q:.8g}: a Hopf point"
        return None

    tests = {"fold": lambda x, t: float(t[-1]),
             "period-doubling": _test_period_doubling(problem),
             "torus": _test_torus(problem)}
    br = continuation.follow(problem.F, x0, jac=problem.jac, direction=direction, step=step,
                             max_step=max_step, max_points=max_points, bounds=(lo, hi),
                             tests=tests, scale=scale, stop_on=stop_on,
                             reuse_jacobian=system is not None, event_tol=EVENT_TOL,
                             quadratic_events=system is not None)
    return _record(problem, field, hopf, br, keep_orbits)


def _record(problem: Problem, field: Field, hopf: HopfPoint, br, keep_orbits: bool) -> CycleBranch:
    pts = br.points
    m = pts.shape[0]
    values = pts[:, -1].copy()
    period = pts[:, -2].copy()
    # the located special points: (kind, x, converged, index)
    located = [(ev.name, ev.x, ev.converged, ev.index) for ev in br.events
               if ev.name != "torus" or _is_torus(problem.multipliers(ev.x))]
    homoclinic = br.reason is continuation.Stop.REQUESTED and br.tag == "homoclinic"
    if homoclinic:
        located.append(("homoclinic", pts[-1], False, m - 1))
    # every envelope, of the points and of the special points, in one batched computation
    # (collocation.envelopes)
    orbits = tuple(problem.orbit(x) for x in pts) if keep_orbits else ()
    shapes = list(orbits) if keep_orbits else [problem.orbit(x, residual=False) for x in pts]
    shapes += [problem.orbit(x, residual=False) for _, x, _, _ in located]
    lo, hi = col.envelopes(shapes, field.amplitude_pairs)
    mins, maxs = lo[:m], hi[:m]
    mus = np.array([problem.multipliers(x) for x in pts])
    stable = np.all(np.abs(mus[:, 1:]) < 1.0 - 1e-6, axis=1)
    a_h = tuple(field.amplitudes(hopf.y))
    special = [SpecialPoint(kind="hopf", value=hopf.q, period=hopf.period, a_min=a_h, a_max=a_h,
                            multipliers=problem.multipliers(pts[0]), converged=hopf.converged, index=0)]
    for i, (kind, x, converged, index) in enumerate(located):
        Y, T, q = problem.unpack(x)
        special.append(SpecialPoint(kind=kind, value=q, period=T, a_min=tuple(lo[m + i]),
                                    a_max=tuple(hi[m + i]), multipliers=problem.multipliers(x),
                                    converged=bool(converged), index=int(index)))
    if br.reason is continuation.Stop.REQUESTED and br.tag == "hopf":
        special.append(_end_hopf(problem, field, pts[-1], m - 1))
    special.sort(key=lambda s: s.index)
    return CycleBranch(parameter=field.parameter, values=values, period=period,
                       a_min=np.array(mins), a_max=np.array(maxs), stable=stable, multipliers=mus,
                       special=tuple(special), stop=br.stop, hopf=hopf,
                       phase_index=problem.phase_index, orbits=orbits)


def _special(problem, kind, x, converged, index) -> SpecialPoint:
    lo, hi = problem.envelope(x)
    Y, T, q = problem.unpack(x)
    return SpecialPoint(kind=kind, value=q, period=T, a_min=lo, a_max=hi,
                        multipliers=problem.multipliers(x), converged=bool(converged), index=int(index))


def _end_hopf(problem, field, x, index) -> SpecialPoint:
    """The Hopf point where the branch ends, refined from the last orbit's mean state."""
    Y, T, q = problem.unpack(x)
    try:
        h = refine_hopf(field.f, field.J, Y.mean(axis=0), q, lyapunov=False)
        ok = h.converged and abs(h.q - q) < 0.1 * max(abs(q), 1e-3)
    except np.linalg.LinAlgError:
        ok = False
    if not ok:
        return _special(problem, "hopf", x, False, index)
    a = tuple(field.amplitudes(h.y))
    return SpecialPoint(kind="hopf", value=h.q, period=h.period, a_min=a, a_max=a,
                        multipliers=problem.multipliers(x), converged=True, index=int(index))


def cycles_at(field: Field, br: CycleBranch, value: float, compiled: bool = True) -> list:
    """Every orbit of the branch at parameter ``value`` (the branch may fold: several).

    Each is a fixed-q collocation solve started from the nearer of the two branch
    points that bracket ``value``; needs ``br.orbits`` (``keep_orbits=True``).
    """
    if not br.orbits:
        raise ValueError("the branch was computed without keep_orbits=True")
    system = None
    if compiled and br.orbits:
        o = br.orbits[0]
        system = _compiled.system(field, o.mesh, br.phase_index, o.Y.shape[1], False,
                                  check=(o.Y, o.period, o.q))
    out = []
    for i in br.contains(value):
        v0, v1 = br.values[i], br.values[i + 1]
        j = i if abs(value - v0) <= abs(value - v1) else i + 1
        o = br.orbits[j]
        w = 0.0 if v1 == v0 else (value - v0) / (v1 - v0)
        Y = (1 - w) * br.orbits[i].Y + w * br.orbits[i + 1].Y
        T = (1 - w) * br.orbits[i].period + w * br.orbits[i + 1].period
        orbit = col.solve(field.f, field.J, Y, T, value, o.mesh, br.phase_index, system=system)
        if orbit.converged and not any(_same_orbit(orbit, p) for p in out):
            out.append(orbit)
    return out


def _same_orbit(a: col.Orbit, b: col.Orbit) -> bool:
    return (abs(a.period - b.period) <= 1e-8 * a.period
            and np.max(np.abs(a.Y - b.Y)) <= 1e-7 * max(1.0, float(np.max(np.abs(a.Y)))))


def envelope(field: Field, orbit: col.Orbit, per_interval: int = 8):
    """(a_min (k,), a_max (k,)) of the amplitudes over one orbit."""
    return col.envelope_extrema(orbit, field.amplitude_pairs, per_interval)
