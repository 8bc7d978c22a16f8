"""Branches of exact tori: pseudo-arclength continuation of the harmonic balance in one parameter.

The curve ``F(X, lambda) = 0`` (F the HB residual of :mod:`pendres.torus.hb` on a fixed
box, lambda any scene parameter the full equations depend on) is followed by
:func:`pendres.continuation.follow` with the analytic Jacobian ``[dF/dX, dF/dlambda]``
(the lambda column exact too: the scalars and frequencies are at most quadratic in the
parameter, so a second-order one-sided difference of that scalar map is exact up to
rounding). Folds are the sign changes of the lambda component of the tangent, located by
follow's event search.

Adaptive box along the branch: when the outer ring of a new point reaches the tolerance
the point is re-solved on a larger box and the continuation restarts there (along the
old tangent, resampled); when three rings in a direction carry less than a tenth of the
tolerance the box shrinks. A point whose box stops converging ends the branch with that
reason (:class:`~pendres.torus.solve.TorusError`).

Seeds (:func:`exact_branches`): the small-amplitude forced response and every slow-flow
steady state at the start value, the same at the last value (a branch whose truncation
stops converging inside the range is reached from the other side), and a state inside
every slow-flow curve that reaches neither end (a curve living only inside the range);
each is corrected onto an exact torus, and continued both ways unless it lies on a
branch already traced (coinciding branches are merged that way).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import interrupt
from ..continuation import ContinuationError, Stop, follow
from ..errors import SceneError
from . import hb
from .features import features
from .pendulum import Pendulum, frame as _frame, scalars as _scalars
from . import solve as _solve
from .solve import (COLLOCATION, H_MAX, H_STALL, TOL, Problem, TorusError, converge, converge_near,
                    forced_seed, judge, seed_from_slow, truncation_failure, _shape3)
from .symmetry import SYMMETRIC, Reduced, half_shift
from ..models import get
from ..records import record, summary
from .stability import classify_change, floquet

#: Amplitude units of z and phi in the arclength (with the swept range as lambda's unit).
AMPLITUDE_UNITS = (0.05, 0.5)
#: Continuation steps (arclength in those units). The step grows only where the corrector
#: moved the predictor by at most continuation.KEEP_QUICK = 1e-3 (the curve's deviation from
#: the chord between two points is a quarter of that): MAX_STEP bounds it on the nearly straight
#: parts, where the points of Fig. 4 with MAX_STEP 0.1 lie within 2e-4 of the chords of those
#: with 0.25 (docs/benchmarks.md, torus, Speed).
STEP, MAX_STEP = 0.01, 0.25
#: A fold is located to this fraction of its bracketing step (its parameter to the square).
EVENT_TOL = 1e-7
#: Points per direction of one branch (bounds the work and the memory).
MAX_POINTS = 1500
#: The spring length below which a branch stops (the equations are singular at 1 + z = 0).
MIN_LENGTH = 0.02
#: A seed lies on a traced branch when its slow-flow components differ by less than this
#: (relative, against the branch interpolated at the seed's value).
SAME = 5e-3

#: A fold lies on another branch (a branch point) within these (relative; absolute floors
#: times BP_FLOOR, i.e. 1e-3 of the amplitude units).
BP_SAME, BP_FLOOR = 2e-2, 25.0

_GROW, _SHRINK = "box: grow", "box: shrink"
#: Continue with the bordered factor kept across points (``follow``'s ``jvp``: a new
#: factorisation only where the old one stops contracting); False factors at every point.
KEEP_FACTOR = True
#: Points after a restart on a new box before the box may shrink again, and the interval
#: (points) between the trials of a smaller box after that.
SETTLE, SHRINK_EVERY = 8, 4
#: The relative accuracy of the tangent at each point (``follow``'s ``tangent_tol``; refined
#: further near a fold, whose test is the sign of its parameter component): it orients the
#: predictor, whose error it changes by 1e-5 of a step (2.5e-6 at MAX_STEP), against the
#: curvature's 1e-3 at which the step stops growing (continuation.KEEP_QUICK); on Fig. 4 the
#: points, folds and ends are those of 1e-6.
TANGENT_TOL = 1e-5


@dataclass(frozen=True)
class ExactFold:
    """A fold of an exact branch: ``value`` of the parameter, the torus there. ``kind``
    ``"branch-point"`` where the turn lies on another branch (a branch bifurcating from a
    symmetric one turns there in the parameter: the pitchfork's other half), with
    ``meets`` that branch's index."""

    value: float
    index: int                  # between points index and index + 1 of the branch
    torus: object
    converged: bool
    kind: str = "fold"
    meets: int | None = None


@dataclass(frozen=True)
class ExactChange:
    """A change of stability between points ``index`` and ``index + 1`` of a branch:
    ``kind`` one of :data:`pendres.kinds.TORUS_KINDS` (:func:`stability_along`), ``value`` where the crossing exponent's real part vanishes (linear
    interpolation), ``exponent`` the crossing one on the unstable side of the change;
    ``beyond``: what the full equations do on its unstable side (``pendres.torus.beyond``
    probes, when asked for); ``stable_side``: a probe on its stable side started from a
    period-doubled torus found beyond it."""

    index: int
    value: float
    kind: str
    exponent: complex
    gained: int
    beyond: tuple = ()
    stable_side: object = None


#: Stability along a branch: the exponents by the period map (``floquet(method="map")``, a
#: Hill problem in theta_2 alone) at every STABILITY_EVERY-th point, at both ends and beside
#: every fold; then, by bisection, between two evaluated points whose counts of unstable
#: exponents differ (down to neighbouring points: each change is located between two) or
#: where the exponents do not keep a margin from the imaginary axis (:func:`_quiet`: some real
#: part that moves between the two by more than MARGIN times its distance from zero could
#: cross and come back in between); and by the full Hill problem at the two points beside each
#: change (its reference verdict and the exponents that classify it). The points in between
#: two evaluated ones inherit their verdict (their ``leading`` is NaN).
STABILITY_EVERY = 8
#: The margin of :func:`_quiet` (a real part may move by at most 1/MARGIN of its distance from zero).
MARGIN = 2.0
#: The method of the sampled points (``"hill"`` computes every one by the Hill problem).
STABILITY_METHOD = "map"


def _quiet(a, b, margin: float = MARGIN) -> bool:
    """Whether no stability change is to be looked for between two evaluated points: the same
    count of unstable exponents, and every real part (matched in sorted order) at a distance
    from zero of more than ``margin`` times its change between the two. The exponents vary
    smoothly along the branch on the scale of its steps: one that keeps that distance is taken
    not to cross in between (a crossing and back within one interval, with both ends far from
    the axis, is what this cannot see, as the fixed sampling could not)."""
    if a.unstable_count != b.unstable_count:
        return False
    ra, rb = np.sort(a.exponents.real), np.sort(b.exponents.real)
    return bool(np.all(np.minimum(np.abs(ra), np.abs(rb)) > margin * np.abs(ra - rb)))


def stability_along(branch: "ExactBranch", method: str = STABILITY_METHOD) -> "ExactBranch":
    """``branch`` with ``stable``, ``leading`` and ``changes`` filled (rule above).

    A real exponent through zero is a fold where the branch folds between the two points
    (its tangent's parameter component changes sign there) and a branch point where it does
    not (a symmetric torus meeting the branch that breaks its symmetry: the internal-1:2
    swing's onset, AUTO's BP)."""
    n = len(branch)
    res: list = [None] * n

    def at(i, how=method):
        if res[i] is None or (how == "hill" and res[i].method != "hill"):
            interrupt.check()
            res[i] = floquet(branch.tori[i], method=how)
        return res[i]

    idx = set(range(0, n, STABILITY_EVERY)) | {n - 1}
    for f in branch.folds:
        idx |= {min(f.index, n - 1), min(f.index + 1, n - 1)}
    sampled = sorted(idx)
    for i in sampled:
        at(i)
    work = list(zip(sampled, sampled[1:]))
    while work:
        a, b = work.pop()
        if b - a > 1 and not _quiet(at(a), at(b)):
            c = (a + b) // 2
            at(c)
            work += [(a, c), (c, b)]
    done = [i for i in range(n) if res[i] is not None]
    if method != "hill":
        for a, b in zip(done, done[1:]):
            if res[a].unstable_count != res[b].unstable_count:
                at(a, "hill")
                at(b, "hill")
    stable = np.zeros(n, bool)
    leading = np.full(n, np.nan)
    last = None
    for i in range(n):
        if res[i] is not None:
            last = res[i]
            leading[i] = res[i].leading
        stable[i] = last.stable
    changes = []
    for a, b in zip(done, done[1:]):
        ch = classify_change(res[a], res[b])
        if ch is None:
            continue
        kind = ch.kind
        if kind == "fold" and not any(a <= f.index < b for f in branch.folds):
            kind = "branch-point"
        v = branch.values[a] + ch.fraction * (branch.values[b] - branch.values[a])
        changes.append(ExactChange(a, float(v), kind, complex(ch.exponent), int(ch.gained)))
    branch.stable, branch.leading, branch.changes = stable, leading, tuple(changes)
    return branch


@dataclass
class ExactBranch:
    """One continued branch of tori, in arclength order."""

    parameter: str
    values: np.ndarray          # (P,)
    tori: tuple                 # P Tori
    folds: tuple
    stop: tuple                 # (reason at the first point's end, reason at the last point's end)
    seed: str
    stable: np.ndarray | None = None     # (P,) bool, from the torus stability when computed
    leading: np.ndarray | None = None    # (P,) largest real part of the exponents (NaN: inferred)
    changes: tuple = ()                  # ExactChange, in arclength order
    _table: dict | None = field(default=None, repr=False)
    _keys: dict | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(self.tori)

    def keys(self, fr) -> dict:
        """Per point a1, a2 and z's mean (:func:`_key`) as arrays (P,): what tells branches
        apart (:func:`_covered`), without the extremum searches of the full :meth:`table`."""
        if self._keys is None:
            if self._table is not None:
                self._keys = {k: self._table[k] for k in ("a1", "a2", "z_mean")}
            else:
                rows = [_key(_shape3(t.values), fr) for t in self.tori]
                self._keys = {k: np.array([r[k] for r in rows]) for k in ("a1", "a2", "z_mean")}
        return self._keys

    def table(self, fr) -> dict:
        """Per point the :func:`~pendres.torus.features.features` as arrays (P,)."""
        if self._table is None:
            rows = [features(t, fr) for t in self.tori]
            self._table = {k: np.array([r[k] for r in rows]) for k in rows[0]} if rows else {}
        return self._table


@dataclass(frozen=True)
class ExactBranches:
    """The exact branches of a scene along one parameter, and the seeds that gave none."""

    parameter: str
    start: float
    stop: float
    model: str
    frame: object
    branches: tuple
    failures: tuple             # (seed description, reason)
    tol: float


class _Tracer:
    """F, its Jacobian and the box checks of the continuation in ``parameter``."""

    def __init__(self, params, model, parameter, lo, hi, tol, fr=None):
        self.base, self.model, self.parameter = params, model, parameter
        self.lo, self.hi, self.tol = float(lo), float(hi), float(tol)
        self.frame = fr if fr is not None else _frame(params, model, varying=(parameter,))
        self.eq = Pendulum(self.frame, _scalars(params))
        self._params = {}
        self._rates = None
        self._quad = None
        self.others = []            # branches traced before: (values, {a1, a2, z_mean})
        # the half-shift symmetry, used by a trace whose start lies in its subspace
        self.symmetry = half_shift(self.frame) if _solve.SYMMETRY else None
        self.sym = None
        self._checked = {}          # box_check's residual and rings of the points it passed
        self._grids = {}            # shape3 -> the box's hb.Grid (collocation)

    # -- coordinates of the continuation: grid values, or the symmetric subspace's -----
    def use_symmetry(self, X) -> None:
        """Continue in the symmetric subspace when X lies in it (module doc of symmetry)."""
        self.sym = (self.symmetry if self.symmetry is not None
                    and self.symmetry.asymmetry(X) <= SYMMETRIC else None)

    def coords(self, X) -> np.ndarray:
        """Flat coordinates of grid values ``X (2, N1, N2)`` (a linear map: tangents too)."""
        return self.sym.restrict(X) if self.sym is not None else np.asarray(X, float).reshape(-1)

    def values(self, x, shape3) -> np.ndarray:
        """Grid values ``(2, N1, N2)`` of flat coordinates ``x``."""
        return self.sym.lift(x, shape3[1:]) if self.sym is not None else np.asarray(x).reshape(shape3)

    def size(self, shape3) -> int:
        return int(np.prod(shape3[1:])) if self.sym is not None else int(np.prod(shape3))

    def params(self, lam):
        key = float(lam)
        p = self._params.get(key)
        if p is None:
            if len(self._params) > 16:
                self._params.clear()
            p = self._params[key] = self.base.replace(**{self.parameter: key})
        return p

    def _exact_point(self, lam):
        try:
            p = self.params(lam)
        except SceneError:
            return None
        om = np.zeros(2)
        om[:self.frame.m] = self.frame.omega(p)
        return _scalars(p), om

    def _quadratic(self):
        """(nodes, values (3, 7)) of the Lagrange quadratic through lo, the middle and hi of
        (scalars, omega), when it reproduces them at two more values to rounding (the maps are
        at most quadratic: :meth:`rates`), else False: the corrector's iterates then need no
        parameter point of their own (a Params and its checks per residual)."""
        if self._quad is None:
            self._quad = False
            span = self.hi - self.lo
            nodes = np.array([self.lo, self.lo + 0.5 * span, self.hi])
            pts = [self._exact_point(v) for v in nodes] if span > 0 else [None]
            if all(q is not None for q in pts):
                quad = (nodes, np.array([np.concatenate(q) for q in pts]))
                for f in (0.3, 0.8):
                    q = self._exact_point(self.lo + f * span)
                    want = None if q is None else np.concatenate(q)
                    if want is None or np.max(np.abs(_lagrange(quad, self.lo + f * span) - want)) > (
                            1e-14 * (1.0 + np.max(np.abs(want)))):
                        return False
                self._quad = quad
        return self._quad

    def _point(self, lam):
        """(scalars, omega) at lambda, or None where the parameter cannot take that value."""
        quad = self._quadratic()
        if quad is not False and self.lo <= lam <= self.hi:
            v = _lagrange(quad, float(lam))
            return v[:-2], v[-2:]
        return self._exact_point(lam)

    def rates(self, lam):
        """d(scalars)/dlambda, d(omega)/dlambda: second-order one-sided differences, exact
        for the (at most quadratic) maps lambda -> scalars, frequencies."""
        key = float(lam)
        if self._rates is not None and self._rates[0] == key:
            return self._rates[1]
        h = 1e-3 * (self.hi - self.lo) if self.hi > self.lo else 1e-6
        for sign in (1.0, -1.0):
            pts = [self._point(lam + sign * j * h) for j in range(3)]
            if all(q is not None for q in pts):
                (s0, o0), (s1, o1), (s2, o2) = pts
                out = ((-3 * s0 + 4 * s1 - s2) / (2 * sign * h), (-3 * o0 + 4 * o1 - o2) / (2 * sign * h))
                self._rates = (key, out)
                return out
        raise ContinuationError(f"{self.parameter} = {lam:g}: no neighbourhood where the "
                                "parameter is defined")

    def system(self, shape3, lam, full: bool = False):
        """The harmonic balance at lambda on the box of ``shape3``, in the continuation's
        coordinates (the symmetric subspace's unless ``full``); None off the parameter's range."""
        q = self._point(lam)
        if q is None:
            return None
        self.eq.s = q[0]
        g = self._grids.get(shape3)
        sysm = hb.System(self.eq, shape3[1:], q[1], COLLOCATION, g=g)
        if g is None:
            if len(self._grids) > 64:       # bounded: the boxes of one branch are few
                self._grids.clear()
            self._grids[shape3] = sysm.g
        return Reduced(sysm, self.sym) if self.sym is not None and not full else sysm

    def functions(self, shape3):
        n = self.size(shape3)

        def F(x):
            sysm = self.system(shape3, x[-1])
            if sysm is None:
                return np.full(n, np.nan)
            y = x[:-1] if self.sym is not None else x[:-1].reshape(shape3)
            return sysm.residual(y).reshape(-1)

        def jac(x):
            sysm = self.system(shape3, x[-1])
            if sysm is None:
                return np.full((n, n + 1), np.nan)
            ds, dw = self.rates(x[-1])
            y = x[:-1] if self.sym is not None else x[:-1].reshape(shape3)
            return sysm.extended_jacobian(y, ds, dw)

        def jvp(x):
            # v -> [dF/dX, dF/dlambda] v at x, without the matrix (follow's kept factor)
            sysm = self.system(shape3, x[-1])
            if sysm is None:
                return lambda v: np.full(n, np.nan)
            ds, dw = self.rates(x[-1])
            y = x[:-1] if self.sym is not None else x[:-1].reshape(shape3)
            apply = sysm.linearisation(y, ds, dw)
            if self.sym is not None:
                return lambda v: apply(v[:-1], v[-1])
            return lambda v: apply(v[:-1].reshape(shape3), v[-1]).reshape(-1)

        return F, jac, jvp

    def scale(self, shape3):
        """Per coordinate the amplitude unit of its field (orthonormal coordinates of the
        subspace keep the norm of the grid values), lambda's the range."""
        ng = np.sqrt(np.prod(shape3[1:]))
        sizes = (self.sym.sizes(shape3[1:]) if self.sym is not None
                 else (int(np.prod(shape3[1:])),) * 2)
        s = np.empty(sum(sizes) + 1)
        s[:-1] = np.concatenate([np.full(k, u * ng) for k, u in zip(sizes, AMPLITUDE_UNITS)])
        s[-1] = max(self.hi - self.lo, 1e-12)
        return s

    def box_check(self, X, lam, shrink: bool = True):
        """_GROW, _SHRINK or None for the grid values ``X (2, N1, N2)``. A point that passes
        (None, _SHRINK) leaves its outer rings and residual for :meth:`torus`."""
        m = self.frame.m
        est = hb.ring(X, X.shape)[:m]
        if np.any(est >= self.tol):
            H = [(n - 1) // 2 for n in X.shape[1:]]
            ahead = hb.needed_box(X, self.tol)[:m]
            for j in range(m):
                if H[j] >= H_STALL and ahead[j] > H_MAX[j]:
                    return truncation_failure(self.frame, self.frame.omega(self.params(lam)), X,
                                              self.residual(X, lam), self.tol)
            return _GROW
        res = self.residual(X, lam)
        if res >= self.tol:
            return _GROW
        if len(self._checked) < 4 * MAX_POINTS:     # bounded: one tracer traces one branch
            self._checked[_digest(X, lam)] = (res, est)
        if shrink and self.smaller(X, lam) is not None:
            return _SHRINK
        return None

    def residual(self, X, lam):
        """The pointwise residual of ``X`` at ``lam`` on the twice finer grid."""
        return float(self.system(X.shape, lam, full=True).pointwise_residual(X).max())

    def smaller(self, X, lam):
        """A smaller box on which ``X`` still carries less than tol/10 in its outer ring and
        its residual (before re-solving), so that the shrunk box is not grown back at once."""
        m = self.frame.m
        H = [(n - 1) // 2 for n in X.shape[1:]]
        new = list(H)
        spec = None
        for j in range(m):
            if H[j] - 3 < 2:
                continue
            # the outer ring of X truncated to H_j - 3 along j (what hb.ring gives on the
            # resampled values: truncation keeps the coefficients), from X's own spectrum
            spec = _spectrum(X) if spec is None else spec
            if _truncated_ring(spec, j, H[j] - 3) < 0.1 * self.tol:
                new[j] = H[j] - 3
        if new == H:
            return None
        shape = tuple(2 * h + 1 for h in new)
        if self.residual(hb.resample_grid(X, shape), lam) >= 0.1 * self.tol:
            return None
        return shape

    def solve_at(self, X, lam, solved: bool = False):
        """The torus at lambda from grid values X (adaptive box): (X, info). ``solved``: X is
        a point of the continuation on its box (:func:`~pendres.torus.solve.converge`)."""
        problem = Problem(self.params(lam), self.model, fr=self.frame)
        return converge(problem, X, self.tol, solved, single=True)

    def torus(self, X, lam, info=None):
        problem = Problem(self.params(lam), self.model, fr=self.frame)
        if info is None:
            # the check that admitted the point (box_check), else computed here
            known = self._checked.get(_digest(X, lam))
            if known is None:
                known = (float(problem.system(X.shape).pointwise_residual(X).max()),
                         hb.ring(X, X.shape)[:self.frame.m])
            res, est = known
            info = {"residual": float(res),
                    "truncation": [float(e) for e in est],
                    "H": [(n - 1) // 2 for n in X.shape[1:self.frame.m + 1]],
                    "converged": True, "tol": self.tol}
        return problem.torus(X, info)


def _spectrum(X) -> np.ndarray:
    """|c_k| of grid values ``X (nf, N1, N2)`` (FFT order; hb.ring's normalisation)."""
    return np.abs(np.fft.fft2(X, axes=(-2, -1))) / (X.shape[-1] * X.shape[-2])


def _truncated_ring(spec, j: int, h: int) -> float:
    """:func:`pendres.torus.hb.ring` along direction ``j`` of the values whose spectrum ``spec``
    is truncated to ``|k_j| <= h``: the largest |c_k| at ``|k_j| = h`` relative to the largest of
    the same field within the truncation, maximised over the fields."""
    n = spec.shape[1 + j]
    keep = np.r_[0:h + 1, n - h:n]                  # |k_j| <= h in FFT order
    inside = np.take(spec, keep, axis=1 + j)
    top = inside.reshape(spec.shape[0], -1).max(axis=1)
    edge = np.take(spec, [h, n - h], axis=1 + j).reshape(spec.shape[0], -1).max(axis=1)
    rel = np.where(top > 0, edge / np.where(top > 0, top, 1.0), 0.0)
    return float(rel.max())


def _digest(X, lam) -> tuple:
    """A key of grid values and parameter (the values' bytes hashed: a point, not its copy)."""
    import hashlib
    X = np.ascontiguousarray(X, float)
    return (float(lam), X.shape, hashlib.blake2b(X.tobytes(), digest_size=16).digest())


def _lagrange(quad, lam) -> np.ndarray:
    """The quadratic through ``quad = (nodes (3,), values (3, k))`` at ``lam``: (k,)."""
    x, y = quad
    x0, x1, x2 = (float(v) for v in x)         # the weights in Python floats: a residual
    lam = float(lam)                            # evaluation asks for one point each
    w = (((lam - x1) * (lam - x2)) / ((x0 - x1) * (x0 - x2)),
         ((lam - x0) * (lam - x2)) / ((x1 - x0) * (x1 - x2)),
         ((lam - x0) * (lam - x1)) / ((x2 - x0) * (x2 - x1)))
    return w[0] * y[0] + w[1] * y[1] + w[2] * y[2]


def _trace(tr: _Tracer, X0, lam0, sign: float, budget: int):
    """Continue from the torus X0 at lam0 in the direction ``sign`` of lambda until the
    branch leaves [lo, hi], stops, or uses ``budget`` points: (points [(X, lam)], folds
    [(index, X, lam, converged)], stop reason)."""
    pts = [(X0, float(lam0))]
    folds = []
    X, lam = X0, float(lam0)
    tr.use_symmetry(X0)
    t0 = np.zeros(tr.size(X0.shape) + 1)
    t0[-1] = sign
    h = STEP
    unsolved = False            # X is a point resampled onto a grown box, not yet corrected
    grown = None                # (H, rings) of the growth that gave it (solve.judge's previous)
    while True:
        interrupt.check()
        shape3 = X.shape
        F, jac, jvp = tr.functions(shape3)
        scale = tr.scale(shape3)
        lo = np.full(tr.size(shape3) + 1, np.nan)
        hi = lo.copy()
        lo[-1], hi[-1] = tr.lo, tr.hi

        count = [0]
        failed = [False]            # the last point did not pass the truncation check

        def why(x, shape3):
            interrupt.check()       # a long segment stops cleanly on a signal
            Y = tr.values(x[:-1], shape3)
            count[0] += 1
            if float(np.min(1.0 + Y[0])) < MIN_LENGTH:
                return f"the spring length 1 + z falls below {MIN_LENGTH:g}"
            if count[0] > SETTLE and tr.others and _covered(tr.others, tr.frame, x[-1], _key(Y, tr.frame)):
                return "joins an exact branch already traced"
            # no shrinking right after a restart: a box just grown is not given back at once;
            # then tried at every SHRINK_EVERY-th point (a trial costs a residual on the finer
            # grid; a box kept a few points longer than needed only costs)
            out = tr.box_check(Y, x[-1], shrink=count[0] > SETTLE
                               and (count[0] - SETTLE - 1) % SHRINK_EVERY == 0)
            failed[0] = out is not None and out != _SHRINK
            return out

        def stop_on(x, t, shape3=shape3):
            reason = why(x, shape3)
            return (reason, reason) if reason else None     # (tag, message) of follow

        x0 = np.concatenate([tr.coords(X), [lam]])
        try:
            br = follow(F, x0, jac=jac, tangent0=t0, step=h, max_step=MAX_STEP, min_step=1e-5,
                        max_points=max(2, budget - len(pts) + 1), bounds=(lo, hi), scale=scale,
                        tests={"fold": lambda x, t: float(t[-1])}, tol=1e-10, stop_on=stop_on,
                        chord=True, jvp=jvp if KEEP_FACTOR else None, event_tol=EVENT_TOL,
                        tangent_tol=TANGENT_TOL, check_start=unsolved)
        except ContinuationError as exc:
            return pts, folds, f"continuation could not start: {exc}"
        # a resampled start is the segment's first point once corrected (and checked)
        first = 0 if unsolved else 1
        base = len(pts) - 1 + (1 - first)
        if len(br) > 1:
            # a restart on a new box goes on with the step the segment had reached (from STEP
            # again, the steps after every box change were a ramp of short ones)
            h = float(np.clip(np.linalg.norm((br.points[-1] - br.points[-2]) / scale), STEP, MAX_STEP))
            grown = None            # the next growth is at another point: nothing to compare
        for i in range(first, len(br)):
            x = br.points[i]
            pts.append((tr.values(x[:-1], shape3).copy(), float(x[-1])))
        for ev in br.events:
            if ev.name == "fold":
                folds.append((base + ev.index, tr.values(ev.x[:-1], shape3).copy(), float(ev.x[-1]),
                              bool(ev.converged)))
        if br.stop not in (_GROW, _SHRINK) or len(pts) >= budget:
            if failed[0] and br.reason == Stop.REQUESTED and len(pts) > 1:
                pts.pop()           # a point is reported only where it meets the tolerance
            return pts, folds, br.stop if len(pts) < budget else f"reached {budget} points"
        Xl, laml = pts[-1]
        t_old = br.tangents[-1] * scale
        unsolved = False
        if br.stop == _GROW:
            # the last point fails its box: judged there (solve.judge, what converge does on
            # a solved point) and resampled onto the grown box, where the next segment's start
            # corrects it with the factor it makes anyway (one Newton and factorisation fewer
            # than re-solving it first) and checks it before going on
            pts.pop()
            try:
                info, grow = judge(Problem(tr.params(laml), tr.model, fr=tr.frame), Xl, tr.tol, grown)
            except TorusError as exc:
                return pts, folds, str(exc)
            if grow is None:        # passes after all (its residual at the check's rounding)
                Xn = Xl
                pts.append((Xl, laml))
            else:
                Xn, grown, unsolved = hb.resample_grid(Xl, grow[0]), grow[1], True
        else:
            # re-solve the last point on the smaller box and restart along the old tangent
            try:
                Xn, _ = tr.solve_at(hb.resample_grid(Xl, tr.smaller(Xl, laml)), laml)
            except TorusError as exc:
                return pts, folds, str(exc)
            pts[-1] = (Xn, laml)
        tX = hb.resample_grid(tr.values(t_old[:-1], shape3), Xn.shape[1:])
        t0 = np.concatenate([tr.coords(tX), [t_old[-1]]])
        X, lam = Xn, laml


def continue_torus(params, torus, parameter: str, lo: float, hi: float, model: str = "primary",
                   tol: float = TOL, seed: str = "", fr=None, max_points: int = MAX_POINTS,
                   others=()) -> ExactBranch:
    """The branch through ``torus`` (a solution at ``params``) in ``parameter`` over [lo, hi],
    both ways, in arclength order; it stops where it joins one of ``others`` (branches
    traced before), so that no branch is traced twice."""
    tr = _Tracer(params, model, parameter, lo, hi, tol, fr)
    tr.others = [(b.values, b.keys(tr.frame)) for b in others]
    lam0 = float(getattr(params, parameter))
    X0 = _shape3(torus.values)
    back, fb, stop_b = _trace(tr, X0, lam0, -1.0, max_points)
    fwd, ff, stop_f = _trace(tr, X0, lam0, +1.0, max_points)
    span = max(hi - lo, 1e-300)

    def at_edge(stop, pts):
        # a parameter that cannot go beyond its bound (rx >= 0) ends the curve there
        lam = pts[-1][1]
        if stop.startswith("step size") and min(abs(lam - lo), abs(lam - hi)) <= 1e-9 * span:
            return "left the box"
        return stop

    stop_b, stop_f = at_edge(stop_b, back), at_edge(stop_f, fwd)
    nb = len(back)
    pts = back[::-1] + fwd[1:]
    folds = [(nb - 2 - i, X, lam, ok) for i, X, lam, ok in fb] + [(nb - 1 + i, X, lam, ok)
                                                                  for i, X, lam, ok in ff]
    tori = tuple(tr.torus(X, lam) for X, lam in pts)
    exfolds = tuple(ExactFold(lam, max(i, 0), tr.torus(X, lam), ok) for i, X, lam, ok in
                    sorted(folds, key=lambda f: f[0]))
    return ExactBranch(parameter, np.array([lam for _, lam in pts]), tori, exfolds,
                       (stop_b, stop_f), seed)


def _key(X, fr) -> dict:
    """a1, a2 (the slow flow's components) and z's mean of grid values ``X (2, N1, N2)``."""
    c = np.fft.fft2(X, axes=(-2, -1)) / (X.shape[1] * X.shape[2])
    out = {"z_mean": float(c[0, 0, 0].real)}
    for name, (field_, k) in zip(("a1", "a2"), fr.slow):
        if k is None:
            out[name] = 0.0
            continue
        k = tuple(k) + (0,) * (2 - len(k))
        out[name] = float(2 * abs(c[field_, k[0] % X.shape[1], k[1] % X.shape[2]]))
    return out


def _covered(branches, fr, lam, feats, same: float = SAME, floor: float = 1.0) -> bool:
    """Whether a torus with ``feats`` (a1, a2, z_mean) at ``lam`` lies on one of ``branches``
    (relative difference below ``same`` above ``floor`` times the absolute floors)."""
    keys = [k for k, (c, kk) in zip(("a1", "a2"), fr.slow) if kk is not None] + ["z_mean"]
    for b in branches:
        tab = b.keys(fr) if isinstance(b, ExactBranch) else b[1]
        v = np.asarray(b.values if isinstance(b, ExactBranch) else b[0], float)
        a, c = v[:-1], v[1:]
        seg = np.flatnonzero((np.minimum(a, c) <= lam) & (lam <= np.maximum(a, c)))
        if seg.size == 0:
            continue
        da = c[seg] - a[seg]
        s = np.where(da == 0, 0.0, (lam - a[seg]) / np.where(da == 0, 1.0, da))
        ok = np.ones(seg.size, bool)
        for k in keys:
            col = np.asarray(tab[k], float)
            ref = (1 - s) * col[seg] + s * col[seg + 1]
            low = floor * (1e-3 if k != "z_mean" else 1e-4)
            ok &= np.abs(feats[k] - ref) <= same * (np.abs(ref) + low)
        if ok.any():
            return True
    return False


def slow_seeds(sweep, ends):
    """Seeds from a slow-flow :class:`~pendres.sweeps.Sweep`: (value, a1, theta1, a2, theta2,
    description) for every state at each value of ``ends`` (the range's first and last) and
    a state inside every curve that reaches none of them."""
    arrays = sweep.branch_arrays()
    v = sweep.values
    out, reach = [], set()
    for end in ends:
        i0 = int(np.argmin(np.abs(v - end)))
        for b in range(sweep.n_branches):
            if np.isfinite(arrays["a1"][i0, b]):
                reach.add(b)
                out.append((float(v[i0]), *(float(arrays[k][i0, b]) for k in ("a1", "theta1", "a2", "theta2")),
                            f"slow-flow branch {b} at {sweep.parameter} = {v[i0]:g}"))
    for curve in sweep.curves():
        if any(b in reach for b, _ in curve):
            continue
        b, rev = curve[0]
        idx = np.flatnonzero(np.isfinite(arrays["a1"][:, b]))
        if idx.size == 0:
            continue
        i = int(idx[len(idx) // 2])       # inside the branch: away from its fold ends
        out.append((float(v[i]), *(float(arrays[k][i, b]) for k in ("a1", "theta1", "a2", "theta2")),
                    f"slow-flow branch {b} at {sweep.parameter} = {v[i]:g}"))
    return out


def _seed_tori(cands, params, parameter, model, fr):
    for lam, a1, th1, a2, th2, desc in cands:
        pr = Problem(params.replace(**{parameter: lam}), model, fr=fr)
        yield lam, seed_from_slow(pr, a1, th1, a2, th2), desc


def exact_branches(params, parameter: str, start: float, stop: float, model: str = "primary",
                   sweep=None, tol: float = TOL, max_points: int = MAX_POINTS,
                   progress=None, stability: bool = True) -> ExactBranches:
    """Every exact branch over [start, stop] reached from the seeds (module doc).

    ``sweep``: the slow-flow sweep over the same range (its states are the seeds; the
    states at ``start`` are solved for when it is None). ``stability``: each branch's
    stability and its changes (:func:`stability_along`).
    """
    lo, hi = min(start, stop), max(start, stop)
    p0 = params.replace(**{parameter: float(start)})
    fr = _frame(p0, model, varying=(parameter,))
    seeds = []
    for end in (start, stop):
        problem0 = Problem(params.replace(**{parameter: float(end)}), model, fr=fr)
        seeds.append((float(end), forced_seed(problem0),
                      f"small-amplitude forced response at {parameter} = {end:g}"))
    if sweep is not None:
        cands = slow_seeds(sweep, (start, stop))
    else:
        m = get(model)
        cands = []
        for end in (start, stop):
            st = m.solve(m.flow(params.replace(**{parameter: float(end)})))
            cands += [(float(end), float(st.a1[k]), float(st.theta1[k]), float(st.a2[k]),
                       float(st.theta2[k]), f"slow-flow state {k} at {parameter} = {end:g}")
                      for k in range(int(st.count))]
    # the forced responses first, then the slow flow's states, the start's before the stop's
    seeds = [seeds[0]] + [c for c in _seed_tori(cands, params, parameter, model, fr)
                          if c[0] == float(start)] + [seeds[1]] + [
        c for c in _seed_tori(cands, params, parameter, model, fr) if c[0] != float(start)]
    branches, failures = [], []
    solved: dict = {}                  # value -> [(seed, torus)] of the seeds solved there
    queue = [(lam, seed, desc, False) for lam, seed, desc in seeds]
    while queue:
        lam, seed, desc, retry = queue.pop(0)
        interrupt.check()
        pr = Problem(params.replace(**{parameter: lam}), model, fr=fr)
        near = solved.get(lam, [])[::-1]
        try:
            X, info = converge_near(pr, seed, near, tol)
        except TorusError as exc:
            if retry:
                failures.append((desc, str(exc)))
            else:       # once more at the end, with every neighbour at that value solved
                queue.append((lam, seed, desc, True))
            continue
        torus = pr.torus(X, info)
        solved.setdefault(lam, []).append((seed, torus))
        if _covered(branches, fr, lam, _key(_shape3(torus.values), fr)):
            continue
        b = continue_torus(pr.params, torus, parameter, lo, hi, model, tol, seed=desc, fr=fr,
                           max_points=max_points, others=branches)
        if stability:
            stability_along(b)
        branches.append(b)
        if progress:
            progress(1)
    _label_branch_points(branches, fr)
    return ExactBranches(parameter, float(start), float(stop), model, fr, tuple(branches),
                         tuple(failures), float(tol))


def _label_branch_points(branches, fr) -> None:
    """Folds that lie on another branch are branch points of the two (:class:`ExactFold`)."""
    from dataclasses import replace
    for k, b in enumerate(branches):
        out = []
        for f in b.folds:
            feats = _key(_shape3(f.torus.values), fr)
            # a fold at a branch point is not refined (the extended system is singular
            # there): compared as loosely as its secant estimate allows
            meets = next((j for j, o in enumerate(branches) if j != k
                          and _covered([o], fr, f.value, feats, BP_SAME, BP_FLOOR)), None)
            out.append(f if meets is None else replace(f, kind="branch-point", meets=meets))
        b.folds = tuple(out)


# --------------------------------------------------------------------------- beside a slow-flow sweep

@dataclass(frozen=True)
class ExactSweep:
    """A slow-flow sweep (``base``: a Sweep, or the SweepChecks of --verify/--ode-sweep)
    with the exact branches over its range (``exact``)."""

    base: object
    exact: ExactBranches

    @property
    def sweep(self):
        return self.base.sweep if type(self.base).__name__ == "SweepChecks" else self.base

    def branch_rows(self) -> list:
        """Per branch the feature table (arrays over its points)."""
        return [b.table(self.exact.frame) for b in self.exact.branches]

    def record(self, scene=None) -> dict:
        out = record(self.base, scene)
        out["exact"] = exact_record(self.exact)
        return out

    def summary(self, scene=None) -> str:
        return summary(self.base, scene) + "\n" + exact_summary(self.exact)


def _stability_columns(b):
    if b.stable is None:
        return {}
    return {"stable": np.asarray(b.stable, bool), "leading": np.asarray(b.leading, float)}


def exact_record(ex: ExactBranches) -> dict:
    """The exact branches as JSON-ready data: per branch its seed, ends, points and folds."""
    fr = ex.frame
    branches = []
    for k, b in enumerate(ex.branches):
        tab = b.table(fr)
        extra = _stability_columns(b)
        points = []
        for i in range(len(b)):
            row = {"value": float(b.values[i]), "a1": float(tab["a1"][i]), "a2": float(tab["a2"][i]),
                   "amplitudes": {n: {"z": float(tab[f"z_{n}"][i]), "phi": float(tab[f"phi_{n}"][i])}
                                  for n in fr.named},
                   "means": {"z": float(tab["z_mean"][i]), "phi": float(tab["phi_mean"][i])},
                   "extrema": {k2: float(tab[k2][i]) for k2 in ("z_min", "z_max", "phi_min", "phi_max")},
                   "H": [int(tab["H1"][i])] + ([int(tab["H2"][i])] if fr.m == 2 else []),
                   "residual": float(tab["residual"][i])}
            if extra:
                row["stable"] = bool(extra["stable"][i])
                # NaN (null): the verdict inherited from agreeing neighbours (stability_along)
                row["leading_exponent"] = float(extra["leading"][i])
            points.append(row)
        folds = [{"value": f.value, "a1": features(f.torus, fr)["a1"], "a2": features(f.torus, fr)["a2"],
                  "converged": f.converged, "kind": f.kind, "meets_branch": f.meets} for f in b.folds]
        changes = [{"value": c.value, "kind": c.kind, "between": [c.index, c.index + 1],
                    "exponent": [c.exponent.real, c.exponent.imag], "gained": c.gained,
                    "beyond": [pr.record() for pr in c.beyond],
                    "stable_side": c.stable_side.record() if c.stable_side is not None else None}
                   for c in b.changes]
        branches.append({"branch": k, "seed": b.seed, "stop": list(b.stop), "points": points,
                         "folds": folds, "stability_changes": changes})
    return {"parameter": ex.parameter, "from": ex.start, "to": ex.stop, "model": ex.model,
            "tol": ex.tol, "base_frequencies": list(fr.names), "branches": branches,
            "failed": [{"seed": s, "reason": r} for s, r in ex.failures]}


def exact_summary(ex: ExactBranches) -> str:
    p = ex.parameter
    lines = [f"  exact branches (full equations, harmonic balance on {', '.join(ex.frame.names)}, "
             f"tolerance {ex.tol:g}): {len(ex.branches)}"]
    for k, b in enumerate(ex.branches):
        tab = b.table(ex.frame)
        Hs = sorted(set(zip(tab["H1"].tolist(), tab["H2"].tolist())))
        top = Hs[-1] if Hs else (0, 0)
        lines.append(f"    branch {k} from the {b.seed}: {len(b)} points, {p} in "
                     f"[{b.values.min():.6g}, {b.values.max():.6g}], a1 {tab['a1'].min():.4g}..{tab['a1'].max():.4g}, "
                     f"a2 {tab['a2'].min():.4g}..{tab['a2'].max():.4g}, box up to H = "
                     f"{top[0]}" + (f",{top[1]}" if ex.frame.m == 2 else "")
                     + f", residual <= {tab['residual'].max():.1e}")
        for f in b.folds:
            ft = features(f.torus, ex.frame)
            what = "fold" if f.kind == "fold" else f"branch point (meets branch {f.meets})"
            lines.append(f"      {what}  {p} = {f.value:.10g}  a1 = {ft['a1']:.6g}  a2 = {ft['a2']:.6g}"
                         + ("" if f.converged else "  [not refined]"))
        for c in b.changes:
            lines.append(f"      stability change  {p} = {c.value:.8g}  {c.kind:<8}  exponent "
                         f"{c.exponent.real:+.3e}{c.exponent.imag:+.4f}i  "
                         f"({'loses' if c.gained > 0 else 'gains'} stability along the branch)")
            for pr in c.beyond:
                lines.append(f"        beyond it: {pr.describe()}")
            if c.stable_side is not None:
                pr = c.stable_side
                both = (" beside the branch's stable torus: two stable motions there"
                        if pr.verdict == "period-doubled torus" else "")
                lines.append(f"        on the stable side, started from that period-doubled torus: "
                             f"{pr.describe()}{both}")
            if c.beyond:
                lines.append("        on that side no exact state is continued (the branch's torus there is "
                             "unstable; a period-doubled torus is solved by pendres.torus.beyond.doubled_torus)")
        if b.stable is not None:
            st = np.asarray(b.stable, bool)
            lines.append(f"      {int(st.sum())} of {len(st)} points stable")
        lines.append(f"      ends: {b.stop[0]} / {b.stop[1]}")
    for seed, why in ex.failures:
        lines.append(f"    no exact branch from the {seed}: {why}")
    return "\n".join(lines)
