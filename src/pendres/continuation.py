"""Pseudo-arclength continuation of a curve F(x) = 0, F: R^(n+1) -> R^n.

One generic follower for every curve pendres traces: branches of periodic orbits
(the collocation system continued in one parameter), fold and Hopf curves (the
extended systems continued in two). It knows nothing about pendulums.

Method (Keller's pseudo-arclength, as in AUTO and BifurcationKit):

* predictor: ``x + h t`` along the unit tangent ``t`` (null vector of the Jacobian
  ``F_x`` (n, n+1), oriented to continue the previous one);
* corrector: Newton on the bordered system ``F(x) = 0, t . (x - x_pred) = 0``;
* step control: a step that does not converge within ``max_newton`` iterations, or
  whose tangent turns by more than ``max_turn`` radians, is halved; quick
  convergence (<= 3 iterations) lets the step grow by 1.5 up to ``max_step``;
* ``chord=True`` (dense Jacobians): modified Newton. The bordered matrix ``[F_x; t]``
  factored at each accepted point for its tangent is reused by the corrector of the next
  point (chord iterations, linear convergence at a rate of the order of the step), and a
  full Newton is run only where those stall: one Jacobian and one factorisation per
  point instead of one per iteration, for systems whose factorisation dominates (the
  dense harmonic balance of :mod:`pendres.torus`);
* ``chord=True`` with ``jvp`` (the Jacobian's product with a vector, without the matrix):
  the factor is kept across points. The tangent at a new point comes from iterative
  refinement of its bordered system with the kept factor (a few products), and a new
  Jacobian and factorisation are made only where the chord iterations or that refinement
  contract slowly: one factorisation per several points;
* the continuation stops when it leaves ``bounds`` (the boundary point itself is
  solved for and kept), closes on itself, reaches ``max_points``, when the step
  falls below ``min_step``, or when the caller's ``stop_on`` asks; ``Branch.reason`` says
  which (a :class:`Stop`, a closed vocabulary to test against), ``Branch.stop`` is the
  message with its numbers, ``Branch.tag`` what ``stop_on`` named.

Test functions ``tests[name](x, t) -> float`` are evaluated at every point; a sign
change between two points is an *event*, located by Newton on ``F(x) = 0,
test(x, t) = 0`` from the secant estimate (``Event.converged`` False if that
fails: the secant estimate is kept).

All work is done in scaled coordinates ``x / scale`` (``scale`` defaults to ones):
components of very different sizes (amplitudes ~ 0.1, detunings ~ 0.01) should be
given comparable weight in the arclength.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Callable, Mapping

import warnings

import numpy as np


@dataclass(frozen=True)
class Event:
    """A sign change of a test function between points ``index`` and ``index + 1``."""

    name: str
    index: int
    x: np.ndarray           # (n+1,) the located point (unscaled)
    converged: bool         # Newton on (F, test) converged; else the secant estimate
    residual: float         # max |F| at x


class Stop(Enum):
    """Why a continuation ended: the closed vocabulary of ``Branch.reason``."""

    MAX_POINTS = "max_points"       # reached max_points
    MIN_STEP = "min_step"           # the step fell below min_step (a singular point, or the end)
    LEFT_BOX = "left_box"           # left ``bounds`` (the boundary point is kept)
    CLOSED = "closed"               # closed on itself (the first point repeated last)
    REQUESTED = "requested"         # the caller's ``stop_on`` (``Branch.tag`` names why)


@dataclass
class Branch:
    """The points of one continued curve, in order, with its events."""

    points: np.ndarray                      # (m, n+1), unscaled
    tangents: np.ndarray                    # (m, n+1), unit tangents in scaled coordinates
    events: list = field(default_factory=list)
    stop: str = ""                          # the message of ``reason``, with its numbers
    newton_iterations: int = 0
    reason: Stop = Stop.MAX_POINTS
    tag: object = None                      # what ``stop_on`` named (with Stop.REQUESTED)

    def __len__(self) -> int:
        return self.points.shape[0]


class ContinuationError(ValueError):
    """The starting point could not be corrected onto the curve."""


def _norm(v):
    """``np.linalg.norm(v)``, computed as it computes it for a real vector (sqrt of the dot
    product: the same value and type), without its dispatch (a few microseconds a call, and
    the continuation takes several norms per corrector step)."""
    v = np.asarray(v)
    if v.ndim == 1 and v.dtype == np.float64:
        return np.sqrt(v.dot(v))
    return np.linalg.norm(v)


def _fd_jacobian(F, x, f0=None, rel=1e-7):
    """Central-difference Jacobian of F at x, shape (n, n+1)."""
    x = np.asarray(x, float)
    cols = []
    for i in range(x.size):
        h = rel * max(1.0, abs(x[i]))
        e = np.zeros_like(x)
        e[i] = h
        cols.append((np.asarray(F(x + e)) - np.asarray(F(x - e))) / (2 * h))
    return np.stack(cols, axis=-1)


def _issparse(J) -> bool:
    """A scipy.sparse matrix (tested without importing scipy on the start-up path) or a
    structured operator (:func:`_isoperator`): never densified."""
    return _isoperator(J) or (hasattr(J, "tocsc") and hasattr(J, "nnz"))


def _isoperator(J) -> bool:
    """A Jacobian that solves its own bordered systems: ``J.bordered_solve(row, rhs)``,
    ``J.scaled(s)`` (columns times s), ``J.shape``, ``J.toarray()`` (e.g. the condensed
    collocation Jacobian of ``cycles.compiled``)."""
    return hasattr(J, "bordered_solve")


def _bordered_solve(J, row, rhs):
    """Solve [J; row] x = rhs; J (n, n+1) dense, scipy.sparse (then a sparse LU) or an
    operator with its own solve."""
    if _isoperator(J):
        return J.bordered_solve(row, rhs)
    if _issparse(J):
        import scipy.sparse as _sparse
        import scipy.sparse.linalg as spla
        J = J.tocsr()
        nz = np.flatnonzero(row)
        A = _sparse.csr_matrix((np.concatenate([J.data, row[nz]]),
                                np.concatenate([J.indices, nz]),
                                np.concatenate([J.indptr, [J.indptr[-1] + nz.size]])),
                               shape=(J.shape[0] + 1, J.shape[1]))
        with warnings.catch_warnings():
            warnings.simplefilter("error", spla.MatrixRankWarning)
            try:
                return spla.spsolve(A, rhs)
            except (spla.MatrixRankWarning, RuntimeError):
                raise np.linalg.LinAlgError("singular bordered system") from None
    return np.linalg.solve(np.vstack([J, row[None, :]]), rhs)


def tangent(J, previous=None) -> np.ndarray:
    """Unit null vector of J (n, n+1), oriented along ``previous`` when given.

    With ``previous``, one LU solve of the bordered system [J; previous] t = e_{n+1}
    (a tenth of the cost of the SVD for the large collocation systems of cycle
    branches); the SVD when there is no previous tangent or the border is singular.
    A sparse J (scipy.sparse) is never densified: without ``previous`` it is
    bordered by a fixed pseudo-random row instead of the SVD.
    """
    rows = [previous] if previous is not None else []
    if _issparse(J):
        rows.append(None)       # the pseudo-random row, made only if needed (a generator costs
                                # more than the solve of a small condensed system)
    for row in rows:
        if row is None:
            row = np.random.default_rng(12345).standard_normal(J.shape[1])
        e = np.zeros(J.shape[0] + 1)
        e[-1] = 1.0
        try:
            t = _bordered_solve(J, np.asarray(row, float), e)
        except np.linalg.LinAlgError:
            continue
        if np.all(np.isfinite(t)):
            if previous is not None and np.dot(t, previous) < 0:
                t = -t
            return t / _norm(t)
    _, _, vt = np.linalg.svd(J.toarray() if _issparse(J) else J)
    t = vt[-1]
    if previous is not None and np.dot(t, previous) < 0:
        t = -t
    return t / _norm(t)


class _Scaled:
    """F and its Jacobian in the coordinates xs = x / scale."""

    def __init__(self, F, jac, scale, jvp=None):
        self.F0, self.jac0, self.scale, self.jvp0 = F, jac, scale, jvp
        self.nfev = 0

    def linear(self, xs):
        """``v -> J(xs) v`` in scaled coordinates (``jvp`` evaluated once at xs)."""
        apply = self.jvp0(xs * self.scale)
        return lambda v: np.asarray(apply(v * self.scale), float)

    def F(self, xs):
        self.nfev += 1
        return np.asarray(self.F0(xs * self.scale), float)

    def J(self, xs, f0=None):
        if self.jac0 is not None:
            J = self.jac0(xs * self.scale)
            if _isoperator(J):
                return J.scaled(self.scale)
            if _issparse(J):     # kept sparse: the cycle collocation systems
                J = J.tocsr(copy=True)
                J.data *= self.scale[J.indices]
                return J
            return np.asarray(J, float) * self.scale[None, :]
        return _fd_jacobian(self.F, xs, f0)


def _newton(sys, x, extra, tol, max_newton, J0=None, reuse=False):
    """Newton on [F(x); extra(x)] = 0. ``extra(x) -> (value, gradient (n+1,))``.

    ``J0``: a Jacobian near x (the one at the previous point of the branch) used for the
    first step instead of a new one: the predictor's error is O(h^2) and J0's O(h), so the
    first step leaves an O(h^3) error either way. ``reuse`` (systems whose Jacobian and its
    factorisation cost several residuals and solves: the cycle collocation systems): a
    Jacobian made at an iterate serves the following steps while they contract by
    :data:`REUSE_RATE` or better (a chord step on a Jacobian at distance d from the solution
    contracts by O(d), and the first iterate is already close), the iteration also stops
    when the contraction of the steps says the next one would be below ``tol`` (|dx_k| theta /
    (1 - theta), theta = |dx_k| / |dx_{k-1}|, the usual a-posteriori bound of a contraction),
    and the Jacobian returned is the one at the converged x (which the caller's tangent and
    test functions need there anyway). Together they save about two Jacobians and
    factorisations per point; the result differs from plain Newton within the tolerance.
    Returns (x, converged, iterations, J at x).
    """
    last = None
    J = None
    kept = False
    for k in range(1, max_newton + 1):
        f = sys.F(x)
        if k == 1 and J0 is not None:
            J = J0
        elif not kept:
            J = sys.J(x, f)
        g, dg = extra(x)
        r = np.concatenate([f, [g]])
        try:
            dx = _bordered_solve(J, dg, -r)
        except np.linalg.LinAlgError:
            return x, False, k, J
        if not np.all(np.isfinite(dx)):
            return x, False, k, J
        x = x + dx
        size = _norm(dx)
        small = size <= tol * (1.0 + _norm(x))
        if reuse and not small and last is not None and size < last:
            theta = size / last
            small = size * theta / (1.0 - theta) <= tol * (1.0 + _norm(x))
        # the step's Jacobian kept for the next one: made at an iterate (not J0), and
        # contracting well where it was already used
        kept = (reuse and not (k == 1 and J0 is not None)
                and (last is None or size <= REUSE_RATE * last))
        last = size
        if small:
            f = sys.F(x)
            if np.max(np.abs(f), initial=0.0) <= max(1e3 * tol, 1e-8) * (1.0 + np.max(np.abs(x))):
                return x, True, k, sys.J(x, f)
    return x, False, max_newton, (J if reuse else sys.J(x))


#: With ``reuse``: the contraction per step below which a Jacobian made at an earlier iterate
#: keeps serving (a slower one: a new Jacobian at the next step, as in plain Newton).
REUSE_RATE = 0.02


#: Chord iterations before a full Newton takes over, and the contraction per iteration
#: below which they continue (a slower one means the old factor no longer fits the point).
CHORD_MAX, CHORD_RATE = 12, 0.5
#: With a kept factor (``jvp``): chord iterations allowed on a factor made at an earlier
#: point (the iterations cost a residual and two triangular solves, a factorisation some
#: hundred of them), the count above which the factor is renewed at the new point, and the
#: tolerance of the tangent's refinement (relative; the tangent orients the predictor and
#: the fold test, whose sign it must get right).
KEEP_MAX, KEEP_RENEW, TANGENT_TOL = 30, 14, 1e-8
KEEP_TOL = 0.1
#: The tangent's tolerance where a fold is located (the zero of its parameter component).
EVENT_TANGENT_TOL = 1e-12
#: Step control with a kept factor: the chord's iteration count measures the factor's age as
#: much as the curve, so the step grows where the corrector moved the predictor by at most
#: KEEP_QUICK (scaled) and shrinks where it moved it by KEEP_SLOW or more (the distances at
#: which a fresh factor takes 6 and 10 iterations on the harmonic balance of Fig. 4: the
#: thresholds of the count rule).
KEEP_QUICK, KEEP_SLOW = 1e-3, 3e-3
#: ``follow(tangent_tol=...)`` looser than TANGENT_TOL: the refinement still goes on until its
#: last correction is below this fraction of the parameter component |t[-1]| (a contraction at
#: up to CHORD_RATE leaves an error below the last correction, so that the component's sign,
#: the fold test's, is certain; at a fold it falls back to TANGENT_TOL).
SIGN_MARGIN = 0.1


_GETRS: dict = {}


def _solve(lu, r):
    """``lu_solve`` in the factor's own precision (a float32 factor is not cast up to float64
    at every solve), the result in float64. LAPACK's getrs called directly: these solves are
    many and small (some thousand per branch), and ``lu_solve``'s argument checks cost a
    third of each."""
    a, piv = lu
    getrs = _GETRS.get(a.dtype)
    if getrs is None:
        from scipy.linalg import get_lapack_funcs   # only here (the start-up path imports no scipy)
        getrs = _GETRS[a.dtype] = get_lapack_funcs("getrs", (a,))
    x, info = getrs(a, piv, r.astype(a.dtype, copy=False))
    if info != 0:
        raise ValueError(f"getrs: illegal argument {-info}")
    return np.asarray(x, float)


def _kept_factor(sys, xs, row):
    """The LU factor of the bordered matrix [J(xs); row] (scaled) in single precision, or None
    where it is singular or J is not dense. The kept factor only preconditions iterations
    whose residuals are evaluated in double precision (chord corrections, the tangent's
    refinement), which therefore converge to double precision; single precision halves the
    factorisation and the memory each solve reads (mixed-precision iterative refinement).
    The matrix is scaled, bordered and rounded in one pass over the Jacobian, into Fortran
    order, and factored in place by LAPACK's getrf (``lu_factor`` would first copy a C-ordered
    matrix into that order: a tenth of the factorisation's time)."""
    J = sys.jac0(xs * sys.scale) if sys.jac0 is not None else None
    if not isinstance(J, np.ndarray) or J.ndim != 2:
        return None
    n = J.shape[0]
    A = np.empty((n + 1, J.shape[1]), np.float32, order="F")
    np.multiply(J, sys.scale[None, :], out=A[:n], casting="same_kind")
    A[n] = row
    getrf = _GETRS.get("getrf")
    if getrf is None:
        from scipy.linalg import get_lapack_funcs   # only here (the start-up path imports no scipy)
        getrf = _GETRS["getrf"] = get_lapack_funcs("getrf", (A,))
    lu, piv, info = getrf(A, overwrite_a=True)
    if info < 0:
        raise ValueError(f"getrf: illegal argument {-info}")
    # an exactly singular factor (info > 0) shows as non-finite solves; a non-finite matrix here
    return (lu, piv) if np.all(np.isfinite(lu)) else None


class _Mixer:
    """Anderson acceleration (type II, Walker and Ni 2011) of a fixed-point iteration
    ``x -> x + d(x)`` whose correction ``d`` is a solve with a kept factor: the next iterate
    combines the last ``depth`` + 1 iterates and corrections so as to minimise the linearised
    correction (for a linear problem, GMRES on the factor-preconditioned system). It contracts
    where the factor made at an earlier point leaves a few slowly contracting directions,
    which the plain iteration resolves only at their own rate: a factor serves more points."""

    def __init__(self, depth: int):
        self.depth = depth
        self.last = None            # (x, d) of the previous iterate
        # the last ``depth`` differences of corrections (dD) and of iterates plus corrections
        # (dS = dX + dD, what the update combines), oldest first, as rows of fixed arrays
        self.dD = self.dS = None
        self.m = 0

    def next(self, x, d):
        if not self.depth:
            return x + d
        last, self.last = self.last, (x, d)
        if last is None:
            return x + d
        if self.dD is None:
            self.dD = np.empty((self.depth, d.size))
            self.dS = np.empty((self.depth, d.size))
        if self.m == self.depth:        # the oldest row dropped
            self.dD[:-1] = self.dD[1:]
            self.dS[:-1] = self.dS[1:]
            self.m -= 1
        m = self.m
        np.subtract(d, last[1], out=self.dD[m])
        np.subtract(x, last[0], out=self.dS[m])
        self.dS[m] += self.dD[m]
        self.m = m = m + 1
        dD = self.dD[:m]                                     # (m, n)
        # least squares min |d - dD^T gamma| by its normal equations (m <= depth: a small
        # system, solved by LAPACK's gesv called directly, np.linalg.solve's checks cost more
        # than the solve; a degenerate history falls back to the plain step)
        G = dD @ dD.T
        G.flat[::m + 1] += 1e-14 * np.trace(G)
        _, _, gamma, info = _gesv()(G, dD @ d, overwrite_a=True, overwrite_b=True)
        if info != 0:
            return x + d
        out = x + d - gamma @ self.dS[:m]
        # a sum is finite only where every term is (inf, nan propagate)
        return out if np.isfinite(np.sum(out)) else x + d


def _gesv():
    """LAPACK's dgesv (scipy's wrapper, made once)."""
    f = _GETRS.get("gesv")
    if f is None:
        from scipy.linalg import get_lapack_funcs   # only here (the start-up path imports no scipy)
        f = _GETRS["gesv"] = get_lapack_funcs("gesv", (np.zeros(1),))
    return f


#: Depth of the Anderson acceleration of the iterations on a kept factor (``follow(jvp=...)``:
#: chord corrections and the tangent's refinement); 0 for the plain iterations. An accelerated
#: iteration counts as contracting while each correction is below MIX_RATE times the one two
#: iterations before (a factorisation costs some twenty-five iterations: on Fig. 4, 0.7 renews
#: a sixth fewer factors than CHORD_RATE for a tenth more iterations; 0.8, a fifth fewer, left
#: a point of the internal-1:2 saturation branch beside its fold 6e-8 from a re-solve by Newton,
#: test_torus_kept_factor).
MIX_DEPTH, MIX_RATE = 4, 0.7


def _slow(step, history, k, depth) -> bool:
    """Whether an iteration on a kept factor stopped contracting: the correction grew beyond
    CHORD_RATE times the previous one (plain), or, accelerated, beyond MIX_RATE times the one
    two iterations before (a mixed step need not shrink the next correction at once)."""
    if not np.isfinite(step):
        return True
    if not depth:
        return step > CHORD_RATE * history[-1]
    return step > (MIX_RATE * history[-2] if k > 2 else history[-1] / CHORD_RATE)


def _chord(sys, x, extra, lu, tol, limit=CHORD_MAX, depth=0):
    """Chord iterations on [F(x); extra(x)] = 0 with the fixed factor ``lu`` of an earlier
    bordered matrix (``depth`` > 0: Anderson-accelerated, :class:`_Mixer`). Returns (x,
    converged, iterations)."""
    history = [np.inf, np.inf]
    mix = _Mixer(depth)
    for k in range(1, limit + 1):
        f = sys.F(x)
        r = np.concatenate([f, [extra(x)[0]]])
        dx = _solve(lu, -r)
        step = float(_norm(dx))
        if _slow(step, history, k, depth):
            return x, False, k
        history.append(step)
        small = step <= tol * (1.0 + _norm(x + dx))
        if small and depth and np.isfinite(history[-2]):
            # the error left after a step is about step theta / (1 - theta) at the contraction
            # theta the last two show: an accelerated iteration may stop contracting faster than
            # MIX_RATE, so its last step is not taken for the error unless theta <= 1/2
            theta = step / history[-2]
            small = theta <= 0.5 or (theta < 1.0 and step * theta / (1.0 - theta)
                                     <= tol * (1.0 + _norm(x + dx)))
        if small:
            x = x + dx
            f = sys.F(x)
            ok = np.max(np.abs(f), initial=0.0) <= max(1e3 * tol, 1e-8) * (1.0 + np.max(np.abs(x)))
            return x, bool(ok), k
        x = mix.next(x, dx)
    return x, False, limit


def _refined_tangent(sys, x, previous, lu, tol=None, loose=None, start=None, depth=None):
    """The unit tangent at x (oriented along ``previous``): the solution of the bordered
    system [J(x); previous] t = e_{n+1} of :func:`_tangent_factor`, by iterative refinement
    preconditioned with the factor ``lu`` of an earlier bordered matrix (one product with
    J(x) per iteration: ``sys.linear``), from ``previous``. Returns (t, iterations), t None
    where the refinement contracts slowly (the factor no longer fits). ``loose``: a relative
    tolerance above ``tol`` met where the correction is also below SIGN_MARGIN |t[-1]|.
    ``start``: an estimate of the tangent to refine from (instead of ``previous``; the same
    solution, fewer iterations)."""
    tol = TANGENT_TOL if tol is None else tol
    depth = MIX_DEPTH if depth is None else depth
    apply = sys.linear(x)
    if start is not None and np.all(np.isfinite(start)) and float(np.dot(previous, start)) > 0.5:
        # previous . t = 1 from the start; where the estimate leaves only the error the old
        # factor contracts slowly, from previous again (a new factor costs some hundred steps)
        t, k = _refine(apply, previous, lu, np.asarray(start, float) / float(np.dot(previous, start)),
                       tol, loose, depth)
        if t is not None:
            return t, k
        t, k2 = _refine(apply, previous, lu, np.array(previous, float), tol, loose, depth)
        return t, k + k2
    return _refine(apply, previous, lu, np.array(previous, float), tol, loose, depth)


def _refine(apply, previous, lu, t, tol, loose, depth=0):
    """:func:`_refined_tangent`'s iteration from ``t``."""
    history = [np.inf, np.inf]
    mix = _Mixer(depth)
    for k in range(1, KEEP_MAX + 1):
        r = np.concatenate([-apply(t), [1.0 - float(np.dot(previous, t))]])
        dt = _solve(lu, r)
        size = float(_norm(dt))
        # the first corrections need not shrink at the asymptotic rate
        if k <= 2 and not depth:
            if not np.isfinite(size) or size > history[-1]:
                return None, k
        elif _slow(size, history, k, depth):
            return None, k
        history.append(size)
        norm = _norm(t + dt)
        if size <= tol * norm or (loose is not None and size <= loose * norm
                                  and size <= SIGN_MARGIN * abs(t[-1] + dt[-1])):
            t = t + dt
            break
        t = mix.next(t, dt)
    else:
        return None, KEEP_MAX
    if np.dot(t, previous) < 0:
        t = -t
    return t / _norm(t), k


def _tangent_factor(J, previous):
    """The unit tangent at a point (oriented along ``previous``) and the LU factor of the
    bordered matrix [J; previous] it was solved with (None when that is singular: the
    tangent then comes from :func:`tangent`)."""
    from scipy.linalg import lu_factor, lu_solve
    e = np.zeros(J.shape[0] + 1)
    e[-1] = 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # a singular factor shows as non-finite t
        lu = lu_factor(np.vstack([J, previous[None, :]]), check_finite=False)
        t = lu_solve(lu, e, check_finite=False)
    if not np.all(np.isfinite(t)) or not np.all(np.isfinite(lu[0])):
        return tangent(J, previous), None
    if np.dot(t, previous) < 0:
        t = -t
    return t / _norm(t), lu


def _kept_start(sys, xs, t0, tol):
    """The start of a continuation with a kept factor (``jvp``) from ``xs`` (scaled) along the
    approximate tangent ``t0``: one Jacobian and one factorisation, of [J; t0], serve the
    correction onto the curve (chord iterations orthogonal to t0), the tangent there
    (refined) and the next points. Returns (x, t, lu), or None where any of it fails (the
    caller then starts as without ``jvp``)."""
    try:
        lu = _kept_factor(sys, xs, t0)
    except (ValueError, np.linalg.LinAlgError):
        return None
    if lu is None:
        return None
    base = xs.copy()
    # to the kept factor's tolerance (follow's ctol): the start may be a point not yet on the curve
    x, ok, _ = _chord(sys, xs, lambda x: (float(np.dot(t0, x - base)), t0), lu, tol * KEEP_TOL,
                      KEEP_MAX, MIX_DEPTH)
    if not ok:
        return None
    t1 = _refined_tangent(sys, x, t0, lu)[0]
    return None if t1 is None else (x, t1, lu)


def correct(F, x0, *, jac=None, scale=None, tol=1e-11, max_newton=20, fix=None,
            normal=None) -> np.ndarray:
    """Put a point near the curve onto it: Newton with one extra equation.

    ``fix`` = index of a component held at its value (default: the minimum-norm
    step, i.e. the extra equation is orthogonality to the null vector); ``normal``
    (n+1,), in scaled coordinates: the step orthogonal to it instead (a known
    approximate tangent: no SVD of the Jacobian).
    Raises :class:`ContinuationError` when Newton does not converge.
    """
    x0 = np.asarray(x0, float)
    scale = np.ones_like(x0) if scale is None else np.asarray(scale, float)
    sys = _Scaled(F, jac, scale)
    xs = x0 / scale
    if fix is None:
        t = tangent(sys.J(xs)) if normal is None else np.asarray(normal, float) / _norm(normal)
        base = xs.copy()
        extra = lambda x: (float(np.dot(t, x - base)), t)  # noqa: E731
    else:
        e = np.zeros_like(xs)
        e[fix] = 1.0
        extra = lambda x: (float(x[fix] - xs[fix]), e)  # noqa: E731
    x, ok, _, _ = _newton(sys, xs, extra, tol, max_newton)
    if not ok:
        raise ContinuationError("Newton did not converge onto the curve from the starting point")
    return x * scale


def _inside(bounds, x):
    lo, hi = bounds
    return bool(np.all((x >= lo) | np.isnan(lo)) and np.all((x <= hi) | np.isnan(hi)))


def follow(F: Callable, x0, *, jac: Callable | None = None, direction=None, step: float = 1e-2,
           min_step: float = 1e-9, max_step: float = 0.1, max_points: int = 2000,
           bounds=None, tests: Mapping[str, Callable] | None = None, scale=None,
           tol: float = 1e-11, max_newton: int = 8, max_turn: float = 0.5,
           stop_on: Callable | None = None, tangent0=None,
           reuse_jacobian: bool = False, chord: bool = False, event_tol: float = 1e-13,
           jvp: Callable | None = None, tangent_tol: float | None = None,
           check_start: bool = False, quadratic_events: bool = False) -> Branch:
    """Continue the curve F(x) = 0 through ``x0`` (corrected onto it first).

    ``F(x) -> (n,)`` for ``x (n+1,)``; ``jac(x) -> (n, n+1)``, dense or scipy.sparse (finite differences
    when absent); ``direction`` (n+1,) picks the sense of the first tangent;
    ``step``/``min_step``/``max_step`` are arclengths in scaled coordinates;
    ``bounds = (lo, hi)`` arrays of shape (n+1,) (NaN: unbounded) on the unscaled
    x; ``tests`` name -> ``f(x, t)`` (unscaled x, scaled tangent) whose sign
    changes become events; ``stop_on(x, t) -> (tag, message) | None`` ends the branch
    (``reason`` :attr:`Stop.REQUESTED`, ``tag``, ``stop`` the message) when it returns a pair
    (e.g. a period growing without bound); ``tangent0`` (n+1,), unscaled: an approximate
    tangent at ``x0`` (e.g. where an earlier branch stopped), which orients the first
    tangent and replaces the two SVDs of the Jacobian at the start by bordered solves.
    ``reuse_jacobian``: each corrector starts from the Jacobian of the previous point and
    keeps a Jacobian over the steps that contract quadratically (:func:`_newton`'s ``J0`` and
    ``reuse``): about two factorisations fewer per point, for systems whose factorisation is
    most of the cost (the cycle collocation systems); the points agree with plain Newton
    within ``tol``. ``chord``: modified Newton reusing each point's factor at the next (module
    doc; a sparse Jacobian keeps the full Newton); its fallback is the Newton above.
    ``event_tol``: an event is located to this fraction of the step that brackets it (at a
    fold the parameter's error is its square). ``jvp(x) -> (v -> J(x) v)`` (unscaled x and v):
    with ``chord``, the factor is kept across points (module doc). ``tangent_tol``: with ``jvp``,
    the relative accuracy to which the tangent at each point is refined where that leaves the
    sign of its parameter component certain (:data:`SIGN_MARGIN`; default and near a fold
    :data:`TANGENT_TOL`): the predictor needs no more (an error e moves it by e h, against the
    curve's h^2 curvature / 2), a fold test reading that sign none either. ``check_start``:
    ``stop_on`` asked at the corrected start point too (a start that was not a point of the curve,
    e.g. a point resampled onto a new discretisation): where it answers, the branch is that one
    point. ``quadratic_events``: events located by inverse quadratic interpolation with an
    a-posteriori stop (:func:`_locate`), to the same ``event_tol`` in fewer corrections, for
    systems whose corrections are costly (the cycle collocation systems).
    """
    x0 = np.asarray(x0, float)
    scale = np.ones_like(x0) if scale is None else np.asarray(scale, float)
    sys = _Scaled(F, jac, scale, jvp)
    tests = dict(tests or {})
    if bounds is not None:
        bounds = (np.broadcast_to(np.asarray(bounds[0], float), x0.shape),
                  np.broadcast_to(np.asarray(bounds[1], float), x0.shape))
    t0 = None
    if tangent0 is not None:
        t0 = np.asarray(tangent0, float) / scale
        t0 = t0 / _norm(t0)
    keep = bool(chord) and jvp is not None
    start = _kept_start(sys, x0 / scale, t0, tol) if keep and t0 is not None else None
    if start is not None:
        xs, t, lu = start
        J = J_last = None
    else:
        xs = correct(F, x0, jac=jac, scale=scale, tol=tol, normal=t0) / scale
        J = J_last = sys.J(xs)
        t = tangent(J, t0)
    if direction is not None and np.dot(t, np.asarray(direction, float) / scale) < 0:
        t = -t
    chord = bool(chord) and (J is None or not _issparse(J))
    keep = keep and chord
    # a kept factor contracts at up to CHORD_RATE: its last step is about the remaining error,
    # so it stops at KEEP_TOL of the tolerance (a fresh factor's last step is several times
    # the error left)
    ctol = tol * KEEP_TOL if keep else tol
    if start is None:
        lu = _tangent_factor(J, t)[1] if chord else None
    if check_start and stop_on is not None:
        why = stop_on(xs * scale, t)
        if why:
            return Branch(np.array([xs]) * scale, np.array([t]), [], why[1], 0, Stop.REQUESTED, why[0])
    pts, tans = [xs], [t]
    values = {name: fn(xs * scale, t) for name, fn in tests.items()}
    earlier: dict = {}      # the tests' values one point further back (``quadratic_events``)
    events: list[Event] = []
    h = float(step)
    iterations = 0
    # with a kept factor: the derivative of the unit tangent along the arclength at the last
    # step (scaled), for the quadratic predictor and the tangent's first estimate
    bend = None
    stop, reason, tag = f"reached max_points = {max_points}", Stop.MAX_POINTS, None
    while len(pts) < max_points:
        x_prev, t_prev = pts[-1], tans[-1]
        while True:
            pred = x_prev + h * t_prev
            extra = lambda x, p=pred, tt=t_prev: (float(np.dot(tt, x - p)), tt)  # noqa: E731
            # with a kept factor the corrections start from the quadratic predictor (the same
            # point solves the same system, in fewer chord iterations); pred, the linear one,
            # stays the step control's yardstick
            x_start = pred if (bend is None or not keep) else pred + (0.5 * h * h) * bend
            ok, used_chord = False, False
            if lu is not None:
                x_new, ok, k = _chord(sys, x_start, extra, lu, ctol, KEEP_MAX if keep else CHORD_MAX,
                                      MIX_DEPTH if keep else 0)
                iterations += k
                if not ok and keep:
                    # a factor from some points back: renewed at the predictor before Newton
                    lu_p = _kept_factor(sys, x_start, t_prev)
                    if lu_p is not None:
                        lu = lu_p
                        x_new, ok, k = _chord(sys, x_start, extra, lu, ctol, KEEP_MAX, MIX_DEPTH)
                        iterations += k
                if ok:
                    used_chord = True
                    if not keep:
                        J = sys.J(x_new)
            if not ok:
                x_new, ok, k, J = _newton(sys, x_start, extra, tol, max_newton,
                                          J0=J_last if reuse_jacobian else None, reuse=reuse_jacobian)
                iterations += k
            if ok:
                t_new = None
                guess = None if bend is None else t_prev + float(_norm(x_new - x_prev)) * bend
                if keep and used_chord and k <= KEEP_RENEW:
                    t_new = _refined_tangent(sys, x_new, t_prev, lu, loose=tangent_tol, start=guess)[0]
                    lu_new = lu
                if t_new is None and keep and used_chord:
                    # renewed at the new point: a slow chord, or a tangent it did not refine
                    lu_new = _kept_factor(sys, x_new, t_prev)
                    if lu_new is not None:
                        t_new = _refined_tangent(sys, x_new, t_prev, lu_new, loose=tangent_tol,
                                                 start=guess)[0]
                    if t_new is None:
                        J = sys.J(x_new)
                if t_new is None and chord:
                    t_new, lu_new = _tangent_factor(J, t_prev)
                elif t_new is None:
                    t_new = tangent(J, t_prev)
                turn = np.arccos(np.clip(np.dot(t_new, t_prev), -1.0, 1.0))
                if turn <= max_turn and _norm(x_new - x_prev) <= 2.0 * h:
                    if chord:
                        lu = lu_new
                    break
            h *= 0.5
            if h < min_step:
                return Branch(np.array(pts) * scale, np.array(tans), events,
                              f"step size fell below min_step = {min_step:g} (a singular point, or "
                              "the curve ends)", iterations, Stop.MIN_STEP)
        if bounds is not None and not _inside(bounds, x_new * scale):
            edge = _boundary_point(sys, x_prev, x_new, bounds, scale, tol, max_newton)
            if edge is not None:
                pts.append(edge)
                tans.append(t_new)
                _scan(tests, values, pts, tans, events, sys, scale, tol, max_newton, reuse_jacobian,
                      event_tol, lu if keep else None, quadratic_events, earlier)
            stop, reason = "left the box", Stop.LEFT_BOX
            break
        if keep:
            ds = float(_norm(x_new - x_prev))
            bend = (t_new - t_prev) / ds if ds > 0 else None
        pts.append(x_new)
        tans.append(t_new)
        J_last = J
        _scan(tests, values, pts, tans, events, sys, scale, tol, max_newton, reuse_jacobian, event_tol,
              lu if keep else None, quadratic_events, earlier)
        if len(pts) > 8 and _norm(x_new - pts[0]) < 0.75 * h and np.dot(t_new, tans[0]) > 0.9:
            pts.append(pts[0])
            tans.append(tans[0])
            stop, reason = "closed on itself", Stop.CLOSED
            break
        if stop_on is not None:
            why = stop_on(x_new * scale, t_new)
            if why:
                (tag, stop), reason = why, Stop.REQUESTED
                break
        if keep and used_chord:
            moved = float(_norm(x_new - pred))
            quick, slow = moved <= KEEP_QUICK, moved >= KEEP_SLOW
        elif used_chord:
            quick, slow = k <= 6, k >= 10      # linear convergence: more, cheaper iterations
        else:
            if reuse_jacobian:
                k -= 1      # the first step, on the previous point's Jacobian, counts as the predictor's
            quick, slow = k <= 3, k >= 6
        if quick:
            h = min(1.5 * h, max_step)
        elif slow:
            h = max(0.7 * h, min_step)
    return Branch(np.array(pts) * scale, np.array(tans), events, stop, iterations, reason, tag)


def _boundary_point(sys, x_prev, x_new, bounds, scale, tol, max_newton):
    """The point where the curve crosses the box boundary between two points (scaled)."""
    lo, hi = bounds[0] / scale, bounds[1] / scale
    with np.errstate(invalid="ignore"):
        out_hi = np.where(np.isnan(hi), False, x_new > hi)
        out_lo = np.where(np.isnan(lo), False, x_new < lo)
    # the component that leaves first along the secant
    best, frac, target = None, 2.0, 0.0
    for i in np.flatnonzero(out_hi | out_lo):
        b = hi[i] if out_hi[i] else lo[i]
        d = x_new[i] - x_prev[i]
        if d != 0:
            s = (b - x_prev[i]) / d
            if 0 <= s < frac:
                best, frac, target = i, s, b
    if best is None:
        return None
    e = np.zeros_like(x_prev)
    e[best] = 1.0
    guess = x_prev + frac * (x_new - x_prev)
    x, ok, _, _ = _newton(sys, guess, lambda x: (float(x[best] - target), e), tol, max_newton)
    return x if ok else guess


def _scan(tests, values, pts, tans, events, sys, scale, tol, max_newton, reuse=False, event_tol=1e-13,
          lu=None, quadratic=False, earlier=None):
    """Evaluate the tests at the newest point; locate sign changes since the previous one.

    A sign change is located in the arclength s along the previous tangent t0:
    x(s) solves F = 0 with t0 . (x - x0) = s, and the test (with the tangent at x(s))
    is a function of s alone, whose zero in (0, s1) is found by Illinois regula
    falsi. Each evaluation costs one short Newton correction, whatever the size of
    the system; with a kept factor ``lu`` (``follow``'s ``jvp``), chord iterations on it and
    the tangent refined with it. ``quadratic``: by :func:`_locate`'s inverse quadratic
    interpolation, whose first estimate also uses the point before (its s along t0 and its
    value, kept in ``earlier``: a point of the same curve, so a sample of the same function
    of s). A test may carry ``spurious(x0, x1) -> bool`` (unscaled points): a sign change
    it calls spurious there is not located (no event); and ``needs_tangent = False`` where its
    value does not depend on the tangent (then not solved for at each correction).
    """
    if not tests:
        return
    x1, t1 = pts[-1], tans[-1]
    x0, t0 = pts[-2], tans[-2]
    s1 = float(np.dot(t0, x1 - x0))
    for name, fn in tests.items():
        v0 = values[name]
        v1 = fn(x1 * scale, t1)
        values[name] = v1
        vm = None
        if earlier is not None:
            vm, earlier[name] = earlier.get(name), v0
        if not (np.isfinite(v0) and np.isfinite(v1)) or v0 == 0 or np.sign(v0) == np.sign(v1):
            continue
        spurious = getattr(fn, "spurious", None)
        if spurious is not None and spurious(x0 * scale, x1 * scale):
            continue
        before = None
        if quadratic and vm is not None and len(pts) >= 3 and np.isfinite(vm):
            before = (float(np.dot(t0, pts[-3] - x0)), float(vm))
        x, ok = _locate(fn, sys, scale, x0, t0, x1, s1, v0, v1, tol, max_newton, reuse=reuse,
                        xtol=event_tol, lu=lu, quadratic=quadratic, before=before)
        res = float(np.max(np.abs(sys.F(x)), initial=0.0))
        events.append(Event(name=name, index=len(pts) - 2, x=x * scale, converged=bool(ok),
                            residual=res))


#: ``quadratic_events``: trials closer than this fraction of the step whose test values do
#: not fall by half are at the test's rounding floor (the search stops there).
FLOOR_SPACING = 1e-7


def _inverse_quadratic(points):
    """The zero of the quadratic s(g) through three (s, g) (inverse quadratic interpolation),
    or None where two g coincide."""
    (s0, g0), (s1, g1), (s2, g2) = points
    if g0 == g1 or g1 == g2 or g0 == g2:
        return None
    return (s0 * g1 * g2 / ((g0 - g1) * (g0 - g2)) + s1 * g0 * g2 / ((g1 - g0) * (g1 - g2))
            + s2 * g0 * g1 / ((g2 - g0) * (g2 - g1)))


def _locate(fn, sys, scale, x0, t0, x1, s1, v0, v1, tol, max_newton, iterations=40, reuse=False,
            xtol=1e-13, lu=None, quadratic=False, before=None):
    """Zero of the test ``fn`` between two consecutive points (see :func:`_scan`).

    ``quadratic``: each estimate from inverse quadratic interpolation through the last three
    evaluations (the two points first, then a regula falsi step) while it stays inside the
    bracket and the test falls at least by half per evaluation (else a bisection), and the
    search stops once the next estimate is within ``xtol`` (of the step) of the last point
    evaluated: on a smooth test the iteration converges superlinearly, so that distance bounds
    the last point's error. About half the evaluations of the regula falsi, whose bracket
    must close on both sides. It also stops at the test's rounding floor, two trials within
    :data:`FLOOR_SPACING` of the step whose values do not fall by half (a test whose noise
    over its slope exceeds ``xtol`` resolves its zero no better). ``before``: (s, test) at a
    point of the curve before the bracket (s < 0), which makes the first estimate an inverse
    quadratic one too.
    """
    a, b, ga, gb = 0.0, s1, v0, v1
    xa, xb = x0, x1
    best = xb if abs(gb) < abs(ga) else xa
    side = 0
    J = None
    seen = [(0.0, v0), (s1, v1)]    # quadratic: the evaluations (s, test), in order
    if before is not None and before[0] < 0.0:
        seen.insert(0, before)
    last = None                     # quadratic: (s, x, test) of the last evaluation
    halve = False
    for _ in range(iterations):
        if abs(b - a) <= xtol * max(abs(s1), 1e-300):
            return best, True
        s = (a * gb - b * ga) / (gb - ga) if gb != ga else 0.5 * (a + b)
        if quadratic:
            iq = _inverse_quadratic(seen[-3:]) if len(seen) >= 3 else None
            if halve:
                s = 0.5 * (a + b)
            elif iq is not None and min(a, b) < iq < max(a, b):
                s = iq
        if not (min(a, b) < s < max(a, b)):
            s = 0.5 * (a + b)
        if last is not None and abs(s - last[0]) <= xtol * abs(s1) and not halve:
            return last[1], True
        # the guess between the two points of the bracket (located ones once it shrinks): its
        # error is O((b - a)^2), so the correction takes fewer steps as the bracket closes
        guess = xa + ((s - a) / (b - a)) * (xb - xa)
        extra = lambda x, s=s: (float(np.dot(t0, x - x0) - s), t0)  # noqa: E731
        t = None
        if lu is not None:
            x, ok, _ = _chord(sys, guess, extra, lu, tol, KEEP_MAX, MIX_DEPTH)
            if not ok:          # renewed at the guess
                lu = _kept_factor(sys, guess, t0)
                if lu is not None:
                    x, ok, _ = _chord(sys, guess, extra, lu, tol, KEEP_MAX, MIX_DEPTH)
            if ok:
                t = _refined_tangent(sys, x, t0, lu, EVENT_TANGENT_TOL)[0]
        if t is None:
            # with ``reuse``, each correction starts from the previous one's Jacobian (nearby)
            x, ok, _, J = _newton(sys, guess, extra, tol, max_newton, J0=J if reuse else None,
                                  reuse=reuse)
            if not ok:
                return guess, False
            # a test that reads only x (``needs_tangent`` False) is given t0 instead
            t = tangent(J, t0) if getattr(fn, "needs_tangent", True) else t0
        g = fn(x * scale, t)
        best = x
        if g == 0.0:
            return x, True
        if quadratic:
            halve = last is not None and abs(g) > 0.5 * abs(last[2])
            if halve and abs(s - last[0]) <= FLOOR_SPACING * abs(s1):
                # two trials this close whose test does not fall: its rounding floor, which
                # resolves the zero no better (the smaller of the two)
                return (x if abs(g) <= abs(last[2]) else last[1]), True
            seen.append((s, g))
            last = (s, x, g)
        if np.sign(g) == np.sign(ga):
            a, ga, xa = s, g, x
            if side == -1:
                gb *= 0.5
            side = -1
        else:
            b, gb, xb = s, g, x
            if side == 1:
                ga *= 0.5
            side = 1
    return best, False
