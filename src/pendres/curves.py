"""Fold and Hopf curves in two parameters, continued, with their codimension-2 points.

A count map (:func:`pendres.sweeps.count_map`) shows where the number of steady states
changes only as sharply as its grid. The boundaries themselves are curves in the plane
of two parameters q = (q_x, q_y), and this module follows them exactly.

For a vector field y' = f(y, q), y in R^n (the Cartesian slow flow (44)-(47): n = 4):

* a **fold curve** is the solution set of the extended system

      f(y, q) = 0,   det J(y, q) = 0          (n + 1 equations, n + 2 unknowns),

  J = df/dy. The determinant rather than the minimally augmented system: for the
  4x4 slow flow it is a polynomial in (y, q), cheap, with no borders to choose or to
  refresh, regular (non-zero gradient) at every simple fold; it is the test function
  :func:`pendres.sweep` refines its folds with, so a sweep's fold lies on the curve to
  rounding. Its size (the product of the other eigenvalues) only scales the equation,
  which is divided by its gradient norm at the seed.

* a **Hopf curve** is ``f = 0, det(2 J (.) I) = 0`` with ``2 J (.) I`` the bialternate
  product (:func:`pendres.normal_form.bialternate`), whose determinant is prod_{i<j} (lambda_i + lambda_j);
  for n = 4 it equals the Routh-Hurwitz quantity G1 G2 G3 - G3^2 - G1^2 G4 of
  section 6 (the Gammas of :func:`pendres.stability.characteristic_coefficients`).
  It vanishes where a pair lambda = +-i omega crosses the imaginary axis (Hopf) and
  at neutral saddles lambda = +-mu; only the parts with omega^2 > 0 are Hopf curves.

Both are continued by pseudo-arclength (:func:`pendres.continuation.follow`) in scaled
coordinates z = (y, (q - lo) / (hi - lo)), so that the box is the unit square, until
they leave the box, close or end. Test functions along them locate the codimension-2
points, named as in AUTO:

=================  ====  ==========================================================
kind               AUTO  test function (sign change along the curve)
=================  ====  ==========================================================
cusp               CP    fold: a = <w, B(v, v)> (made orientation-free, see below)
bogdanov-takens    BT    fold: c_{n-1} (a second zero eigenvalue); Hopf: omega^2
zero-hopf          ZH    fold: det(2 J (.) I) with a pair +-i omega; Hopf: det J
hopf-hopf          HH    Hopf: sum of the other pair, with that pair imaginary
generalised-hopf   GH    Hopf: the first Lyapunov coefficient l1
=================  ====  ==========================================================

(v, w the right and left null vectors of J, B and C the second and third derivatives
of f; c_k the coefficients of det(lambda I - J) = lambda^n + c_1 lambda^{n-1} + ... + c_n.)
The sign of a = <w, B(v, v)> depends on the orientation of w, which no rule fixes along a
curve; psi = a (w . v)(v . y') / |y'| with unit v, w and y' the state part of the curve's
tangent is invariant under v -> -v and w -> -w and continuous. Its other zeros (w . v = 0
at a Bogdanov-Takens point, v . y' = 0) are told apart at the located point. Every zero
is classified on what defines the point, read from the eigenvalues there at the resolution
the location allows (:data:`RESOLVE`): a zero-Hopf point needs a simple zero and a pair
+-i omega with omega > RESOLVE |J| (the fold's zero-Hopf test also vanishes at a
Bogdanov-Takens point, whose split double zero is no such pair, and at neutral saddles);
l1 through a pole at a zero-Hopf point is not a generalised Hopf point; points of any
kinds closer than SAME are one. A test function has no sign below its rounding level
(:data:`SIGN_TOL`), so one that vanishes identically reports nothing.
The cusp's normal-form coefficient c = <w, C(v,v,v) + 3 B(v, h)> / 6, J h = -B(v, v),
<w, v> = 1 (Kuznetsov, Elements of Applied Bifurcation Theory, sec. 8.2) is reported.

All kernels are pure functions on arrays; the slow flow enters through
:func:`model_field` only (two callables ``f(y, q)``, ``jac(y, q)`` from the model's
``rhs`` and ``jacobian``). Records, files and plots: :mod:`pendres.records`,
:func:`pendres.io_hdf5.write`, :mod:`pendres.plots.curves`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from . import kinds, models
from .limits import CURVE_MAX_POINTS, CURVE_SEED_LINES
from .continuation import Stop, follow
from .errors import SceneError
from .models.base import cartesian
from .models.field import ModelField
from .normal_form import _bilinear, _trilinear, first_lyapunov, hopf_test, lyapunov_scale
from .sweeps import (
    check_distinct, check_map_size, check_parameter, check_value, continue_on, flow_along,
    line_neighbours, map_scene, reshape_states, solve_points)

#: Kinds of curve and of special point (``kinds``), the points with their AUTO labels.
CURVE_KINDS = kinds.CURVE_KINDS
POINT_KINDS = {k: kinds.LABELS[k] for k in kinds.POINT_KINDS}

#: Continuation steps in the scaled coordinates (the box is the unit square).
STEP, MIN_STEP, MAX_STEP = 0.01, 1e-6, 0.04
#: Points per direction of one curve before it is given up.
MAX_POINTS = CURVE_MAX_POINTS
#: Newton tolerance on the scaled extended system.
TOL = 1e-11
#: Two special points of one kind closer than this in scaled coordinates (state, unit box) are one
#: (a Bogdanov-Takens or zero-Hopf point is found on a fold and on a Hopf curve).
SAME = 1e-3
#: Relative finite-difference step in the scaled coordinates.
FD_STEP = 1e-6


# --------------------------------------------------------------------------- linear algebra

def characteristic_polynomial(J):
    """Coefficients c_1..c_n of det(lambda I - J) = lambda^n + c_1 lambda^{n-1} + ... + c_n.

    Faddeev-LeVerrier recursion (a polynomial in the entries, smooth where the
    eigenvalues are not). ``J`` (..., n, n) -> (..., n). For n = 4 these are the
    Gammas of section 6 (:func:`pendres.stability.characteristic_coefficients`).
    """
    J = np.asarray(J, dtype=float)
    n = J.shape[-1]
    eye = np.broadcast_to(np.eye(n), J.shape)
    M = np.zeros_like(J)
    c = np.empty(J.shape[:-2] + (n,))
    prev = np.ones(J.shape[:-2])
    for k in range(1, n + 1):
        M = J @ M + prev[..., None, None] * eye
        prev = -np.trace(J @ M, axis1=-2, axis2=-1) / k
        c[..., k - 1] = prev
    return c


def hopf_function(J):
    """det(2 J (.) I) = prod_{i<j} (lambda_i + lambda_j), (..., n, n) -> (...):
    :func:`pendres.normal_form.hopf_test`."""
    return hopf_test(J)


def _hopf_pair(J):
    """Indices (i, j) of the eigenvalue pair with the smallest |lambda_i + lambda_j|,
    and omega^2 = lambda_i lambda_j (> 0: +-i omega, < 0: a neutral saddle). One J (n, n)."""
    lam = np.linalg.eigvals(J)
    n = lam.size
    best, pair = np.inf, (0, 1)
    for i in range(n):
        for j in range(i + 1, n):
            s = abs(lam[i] + lam[j])
            if s < best:
                best, pair = s, (i, j)
    i, j = pair
    return lam, pair, float((lam[i] * lam[j]).real)


# --------------------------------------------------------------------------- vector fields

@dataclass(frozen=True)
class VectorField:
    """y' = f(y, q): ``f(y (..., n), q (..., 2)) -> (..., n)``, ``jac -> (..., n, n)``."""

    f: Callable
    jac: Callable
    n: int
    parameters: tuple = ("x", "y")
    #: f is a polynomial of degree <= 3 in y (every slow flow of pendres): the
    #: difference formulas of its multilinear forms are then exact at any step
    cubic: bool = False
    #: optional ``frozen(q) -> (y -> f(y, q))``, a faster f at fixed parameters
    frozen: Callable | None = None

    def at(self, q) -> Callable:
        """y -> f(y, q) at fixed parameters q (2,)."""
        if self.frozen is not None:
            return self.frozen(q)
        return lambda y: self.f(y, q)


@dataclass(frozen=True)
class Box:
    """The rectangle lo <= q <= hi of the two parameters."""

    lo: np.ndarray      # (2,)
    hi: np.ndarray      # (2,)

    @property
    def width(self):
        return self.hi - self.lo

    def to_unit(self, q):
        return (np.asarray(q, float) - self.lo) / self.width

    def from_unit(self, s):
        return self.lo + np.asarray(s, float) * self.width


@dataclass(frozen=True)
class Seed:
    """A point (y, q) on a fold or Hopf curve (e.g. a sweep's refined fold), or an
    estimate of one on a line of parameter ``fixed`` = ``q[fixed]``, known to lie
    between ``interval`` (two values of the other parameter): refined by Newton with
    q[fixed] held, unless a curve found before already crosses that interval."""

    kind: str           # "fold" | "hopf"
    y: np.ndarray       # (n,)
    q: np.ndarray       # (2,)
    fixed: int | None = None
    interval: tuple | None = None


@dataclass(frozen=True)
class SpecialPoint:
    kind: str           # a key of POINT_KINDS
    q: np.ndarray       # (2,)
    y: np.ndarray       # (n,)
    curve: int          # index of the curve it was found on (-1: on a neutral-saddle part)
    converged: bool     # refined to TOL (else the bisection estimate)
    coefficient: float  # cusp: normal-form c; generalised Hopf: l1 at the point (~0); BT: 0;
                        # else omega^2 (Hopf-Hopf: of the faster pair)
    eigenvalues: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))

    @property
    def label(self) -> str:
        return POINT_KINDS[self.kind]


@dataclass(frozen=True)
class Curve:
    kind: str           # "fold" | "hopf"
    q: np.ndarray       # (m, 2) the two parameters along the curve
    y: np.ndarray       # (m, n) the state along it
    stop: tuple         # why it ended at its first and at its last point
    closed: bool


@dataclass(frozen=True)
class Curves:
    """Every fold and Hopf curve found in a box, and their special points."""

    parameters: tuple   # (x name, y name)
    box: Box
    curves: tuple       # of Curve
    points: tuple       # of SpecialPoint
    seeds: int = 0      # seeds tried (each either started a curve or lay on one)
    amplitudes: tuple = ("a1", "a2")        # the model's names of the state pairs
    phases: tuple = ("theta1", "theta2")
    grid: object = None                     # the CountMap drawn under the curves, if any

    def columns(self, y) -> dict:
        """Amplitudes and phases of Cartesian states y (..., n): name -> (...)."""
        y = np.asarray(y, float)
        out = {}
        for k, (a, t) in enumerate(zip(self.amplitudes, self.phases)):
            out[a] = np.hypot(y[..., 2 * k], y[..., 2 * k + 1])
            out[t] = np.arctan2(y[..., 2 * k + 1], y[..., 2 * k])
        return out


# --------------------------------------------------------------------------- extended systems

class _Extended:
    """F(z) = [f / s_f ; g / s_g] on z = (y, unit q), with its Jacobian (n + 1, n + 2)."""

    def __init__(self, field: VectorField, box: Box, kind: str, z0):
        self.field, self.box, self.kind, self.n = field, box, kind, field.n
        self.s_f = self.s_g = 1.0
        self._last = None
        z0 = np.asarray(z0, float)
        self.s_f = max(float(np.max(np.abs(self._evaluate(z0)[2]))), 1e-300)
        self._last = None
        self.s_g = max(float(np.linalg.norm(self._evaluate(z0)[1][-1])), 1e-300)

    def split(self, z):
        z = np.asarray(z, float)
        return z[..., :self.n], self.box.from_unit(z[..., self.n:])

    def test(self, J):
        return np.linalg.det(J) if self.kind == "fold" else hopf_function(J)

    def _evaluate(self, z):
        """(F (n+1,), dF/dz (n+1, n+2), J (n, n)) at one z, from one batched call of the
        field at z and at its 2 (n+2) central-difference neighbours (the continuation
        asks for F and its Jacobian at the same point in turn)."""
        if self._last is not None and np.array_equal(self._last[0], z):
            return self._last[1]
        n, m = self.n, self.n + 2
        h = FD_STEP * np.maximum(1.0, np.abs(z))
        e = np.eye(m) * h[None, :]
        y, q = self.split(np.concatenate([z + e, z - e, z[None]]))
        f = self.field.f(y, q)
        J = self.field.jac(y, q)
        g = self.test(J)
        F = np.concatenate([f[-1] / self.s_f, [g[-1] / self.s_g]])
        D = np.empty((n + 1, m))
        D[:n, :n] = J[-1] / self.s_f
        D[:n, n:] = ((f[n:m] - f[m + n:2 * m]) / (2 * h[n:, None])).T / self.s_f
        D[n] = (g[:m] - g[m:2 * m]) / (2 * h) / self.s_g
        out = (F, D, J[-1])
        self._last = (np.array(z), out)
        return out

    def __call__(self, z):
        return self._evaluate(np.asarray(z, float))[0]

    def jacobian(self, z):
        return self._evaluate(np.asarray(z, float))[1]

    def fixed(self, axis: int, value: float):
        """The square system with unit parameter ``axis`` held at ``value``: (z without it)."""
        n = self.n
        keep = [i for i in range(n + 2) if i != n + axis]

        def full(x):
            z = np.empty(n + 2)
            z[keep] = x
            z[n + axis] = value
            return z

        return keep, full


def _newton(ext: _Extended, z0, axis: int, value: float, iterations: int = 30):
    """Newton on the extended system with unit parameter ``axis`` fixed. Returns (z, ok)."""
    keep, full = ext.fixed(axis, value)
    x = np.asarray(z0, float)[keep]
    ok = False
    for _ in range(iterations):
        z = full(x)
        F = ext(z)
        A = ext.jacobian(z)[:, keep]
        try:
            dx = np.linalg.solve(A, -F)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(dx)):
            break
        x = x + dx
        if np.linalg.norm(dx) <= 1e-13 * max(1.0, np.linalg.norm(x)):
            ok = np.linalg.norm(ext(full(x))) <= 10 * TOL
            break
    z = full(x)
    return z, ok or bool(np.linalg.norm(ext(z)) <= TOL)


# --------------------------------------------------------------------------- multilinear forms

def _second(f, y, a, b, eps):
    """B(a, b) = d^2 f(y)[a, b] for real a, b (:mod:`pendres.normal_form`'s differences)."""
    return _bilinear(f, y, eps)(np.asarray(a, float), np.asarray(b, float)).real


def _third(f, y, a, eps):
    """C(a, a, a) = d^3 f(y)[a, a, a] for real a (:mod:`pendres.normal_form`'s differences)."""
    a = np.asarray(a, float)
    return _trilinear(f, y, eps)(a, a, a).real


def _null_vectors(J):
    """Unit right and left null vectors (v, w) of a (nearly) singular J (n, n)."""
    U, _, Vt = np.linalg.svd(J)
    return Vt[-1], U[:, -1]


def _scale(y):
    return max(1e-3, float(np.max(np.abs(y))))


def cusp_coefficient(f, y, J):
    """Normal-form coefficient c of a cusp point of y' = f(y) (Kuznetsov, sec. 8.2).

    c = <w, C(v,v,v) + 3 B(v, h)> / 6 with J v = 0, w^T J = 0, <w, v> = 1 and
    J h = -B(v, v) (h orthogonal to v). Independent of the orientation of v.
    """
    v, w = _null_vectors(J)
    w = w / np.dot(w, v)
    eps = 1e-4 * _scale(y)
    Bvv = _second(f, y, v, v, eps)
    h = np.linalg.lstsq(J, -Bvv, rcond=None)[0]
    h = h - np.dot(h, v) * v
    eps3 = 1e-3 * _scale(y)
    return float(np.dot(w, _third(f, y, v, eps3) + 3 * _second(f, y, v, h, eps)) / 6.0)


# --------------------------------------------------------------------------- test functions

#: A test function of degree d in J whose value is below SIGN_TOL |J|^d has no sign: it
#: vanishes there to rounding (a few machine epsilons times |J|^d; SIGN_TOL leaves a
#: factor ~1e4). Where a test vanishes identically -- the coefficient c_{n-1} on a fold
#: of an undamped (conservative) slow flow, whose zero eigenvalue is always double -- its
#: rounding would otherwise change sign at random and report points that are not there.
SIGN_TOL = 1e-12


def _signed(value, J, degree: int) -> float:
    """``value`` where its sign is determined, else NaN (no sign change is seen across it)."""
    value = float(np.real(value))
    scale = float(np.linalg.norm(J, 2)) ** degree
    return value if abs(value) > SIGN_TOL * scale else np.nan

def _tests(ext: _Extended, kind: str, lyapunov: Callable | None):
    """Test functions (z, tangent) -> float along a curve of ``kind``."""
    field, n = ext.field, ext.n

    def parts(z):
        y, q = ext.split(z)
        return y, q, field.jac(y, q)

    if kind == "fold":
        def cusp(z, t):
            y, q, J = parts(z)
            v, w = _null_vectors(J)
            eps = 1e-4 * _scale(y)
            fq = field.at(q)
            a = float(np.dot(w, _second(fq, y, v, v, eps)))
            # a is odd in w and even in v: (w . v)(v . y') makes it orientation-free
            ty = np.asarray(t, float)[:n]
            return a * float(np.dot(w, v)) * float(np.dot(v, ty) / max(np.linalg.norm(ty), 1e-300))

        def bt(z, t):
            J = parts(z)[2]
            return _signed(characteristic_polynomial(J)[n - 2], J, n - 1) if n >= 2 else 1.0

        def zh(z, t):
            J = parts(z)[2]
            return _signed(hopf_function(J), J, n * (n - 1) // 2)

        return {"cusp": cusp, "bogdanov-takens": bt, "zero-hopf": zh}

    def omega2(z, t):
        J = parts(z)[2]
        return _signed(_hopf_pair(J)[2], J, 2)

    def zh(z, t):
        J = parts(z)[2]
        return _signed(np.linalg.det(J), J, n)

    tests = {"bogdanov-takens": omega2, "zero-hopf": zh}
    if n >= 4:
        def hh(z, t):
            J = parts(z)[2]
            lam, (i, j), _ = _hopf_pair(J)
            rest = np.delete(lam, [i, j])
            sums = [(rest[a] + rest[b]).real for a in range(rest.size) for b in range(a + 1, rest.size)]
            return _signed(np.prod(sums), J, len(sums))
        tests["hopf-hopf"] = hh
    if lyapunov is not None:
        def gh(z, t):
            y, q, J = parts(z)
            if _hopf_pair(J)[2] <= 0:
                return np.nan
            return _l1(field, y, q, J, lyapunov, signed=True)
        tests["generalised-hopf"] = gh
    return tests


#: Relative resolution of the spectrum at a located special point: eigenvalues within
#: RESOLVE |J| of zero (or of each other) are not told apart. A point is located to TOL in
#: scaled coordinates, which perturbs J by about TOL |J|; a simple eigenvalue then moves by
#: its condition number times that, a defective double zero (a Bogdanov-Takens point: a
#: 2x2 Jordan block) splits into +-sqrt(TOL) |J| ~ 3e-6 |J|, real or imaginary as the last
#: bits fall. RESOLVE leaves a factor 30 above the split, so what defines each point (a
#: simple or a double zero, a pair +-i omega with omega > 0) is decided by the matrix, not
#: by the rounding of one CPU.
RESOLVE = 1e-4


@dataclass(frozen=True)
class Spectrum:
    """The eigenvalues at a point, read at the resolution RESOLVE |J| (see there)."""

    lam: np.ndarray         # (n,) complex
    scale: float            # |J|_2

    @property
    def tol(self) -> float:
        return RESOLVE * self.scale

    @property
    def zeros(self) -> int:
        """How many eigenvalues are zero at this resolution (1: simple, 2: double, ...)."""
        return int(np.count_nonzero(np.abs(self.lam) <= self.tol))

    def imaginary_pairs(self):
        """omega > tol of every pair +-i omega (|Re| <= tol), among the nonzero eigenvalues,
        largest first. A split Jordan block (|lambda| <= tol) is never such a pair."""
        up = self.lam[(self.lam.imag > self.tol) & (np.abs(self.lam.real) <= self.tol)]
        return sorted((float(z.imag) for z in up), reverse=True)


def spectrum(J) -> Spectrum:
    J = np.asarray(J, float)
    return Spectrum(np.linalg.eigvals(J), max(float(np.linalg.norm(J, 2)), 1e-300))


def _classify(ext: _Extended, curve_kind: str, name: str, z, converged: bool, curve: int,
              lyapunov: Callable | None):
    """The special point of test ``name`` at z, or None where the zero is not one.

    A test function vanishes at its point and elsewhere (the fold's zero-Hopf test at a
    Bogdanov-Takens point, omega^2 at a neutral saddle, l1 through a pole): the point is
    kept only where the spectrum at it (:class:`Spectrum`) has what defines it

    * cusp: a simple zero (and a = <w, B(v, v)> = 0);
    * Bogdanov-Takens: a double zero;
    * zero-Hopf: a simple zero and a pair +-i omega;
    * Hopf-Hopf: two pairs +-i omega_1, +-i omega_2 and no zero;
    * generalised Hopf: one pair +-i omega, no zero, l1 = 0.
    """
    y, q = ext.split(z)
    J = ext.field.jac(y, q)
    sp = spectrum(J)
    lam, zeros, pairs = sp.lam, sp.zeros, sp.imaginary_pairs()
    coefficient = 0.0
    if name == "cusp":
        if zeros != 1:
            return None         # the (w . v) factor: a Bogdanov-Takens point
        v, w = _null_vectors(J)
        eps = 1e-4 * _scale(y)
        fq = ext.field.at(q)
        a = abs(np.dot(w, _second(fq, y, v, v, eps)))
        bvv = np.linalg.norm(_second(fq, y, v, v, eps)) + np.linalg.norm(_second(fq, y, w, w, eps))
        if a > 1e-4 * max(bvv, 1e-300):    # the (v . y') factor: no cusp
            return None
        coefficient = cusp_coefficient(fq, y, J)
    elif name == "bogdanov-takens":
        if zeros < 2:
            return None         # on a Hopf curve: the critical pair switched, not a double zero
    elif name == "zero-hopf":
        if zeros != 1 or not pairs:
            return None         # a double zero (BT) or a neutral saddle +-mu
        coefficient = pairs[0] ** 2
    elif name == "hopf-hopf":
        if zeros or len(pairs) < 2:
            return None
        coefficient = pairs[0] ** 2
    elif name == "generalised-hopf":
        if not converged or zeros or not pairs:
            return None         # l1 changes sign through a pole at a zero-Hopf point, not a zero
        coefficient = _l1(ext.field, y, q, J, lyapunov) if lyapunov else np.nan
    return SpecialPoint(kind=name, q=q, y=y, curve=curve, converged=bool(converged),
                        coefficient=float(coefficient), eigenvalues=lam)


# --------------------------------------------------------------------------- continuation

def _l1(field: VectorField, y, q, J, lyapunov, signed: bool = False) -> float:
    """First Lyapunov coefficient at (y, q); for a cubic field with the multilinear forms
    of :mod:`pendres.normal_form` at one step (exact there), else as ``lyapunov`` chooses.
    ``signed``: NaN where l1 is zero to rounding (below SIGN_TOL of the size of its terms)."""
    f = field.at(q)
    if field.cubic and lyapunov is first_lyapunov:
        h = 1e-2 * max(1.0, float(np.max(np.abs(y))))
        B, C = _bilinear(f, y, h), _trilinear(f, y, h)
        l1 = float(lyapunov(f, y, J, h=h, B=B, C=C))
        if signed and abs(l1) <= SIGN_TOL * lyapunov_scale(f, y, J, h=h, B=B, C=C):
            return np.nan
        return l1
    return float(lyapunov(f, y, J))


def _follow_both(ext: _Extended, z0, tests, *, step, max_step):
    """Continue from z0 in both directions; returns (points, tangents, events, stops, closed)."""
    n = ext.n
    lo = np.concatenate([np.full(n, np.nan), np.zeros(2)])
    hi = np.concatenate([np.full(n, np.nan), np.ones(2)])
    kw = dict(jac=ext.jacobian, step=step, min_step=MIN_STEP, max_step=max_step,
              max_points=MAX_POINTS, bounds=(lo, hi), tests=tests, tol=TOL)
    forward = follow(ext, z0, **kw)
    if _is_closed(forward):
        return forward.points, list(forward.events), ("closed", "closed"), True, forward
    t0 = np.asarray(forward.tangents)[0]
    backward = follow(ext, z0, direction=-t0, **kw)
    pts = np.concatenate([backward.points[::-1], forward.points[1:]])
    m = len(backward.points)
    events = [(ev, m - 1 - ev.index) for ev in backward.events] + \
             [(ev, m - 1 + ev.index) for ev in forward.events]
    return pts, [e for e, _ in events], (backward.stop, forward.stop), False, forward


def _crosses(curve: Curve, seed: Seed) -> bool:
    """Whether ``curve`` crosses the seed's line q[fixed] = value inside its interval."""
    k = seed.fixed
    value = seed.q[k]
    s = curve.q[:, k] - value
    idx = np.flatnonzero(np.sign(s[:-1]) * np.sign(s[1:]) <= 0)
    if idx.size == 0:
        return False
    t = s[idx] / np.where(s[idx] != s[idx + 1], s[idx] - s[idx + 1], 1.0)
    run = curve.q[idx, 1 - k] + t * (curve.q[idx + 1, 1 - k] - curve.q[idx, 1 - k])
    a, b = min(seed.interval), max(seed.interval)
    return bool(np.any((run >= a) & (run <= b)))


def _refine_seed(field: VectorField, box: Box, seed: Seed):
    """Newton on the extended system with q[seed.fixed] held; None if it fails or leaves."""
    z0 = np.concatenate([np.asarray(seed.y, float), box.to_unit(seed.q)])
    ext = _Extended(field, box, seed.kind, z0)
    z, ok = _newton(ext, z0, seed.fixed, z0[field.n + seed.fixed])
    if not ok:
        return None
    y, q = ext.split(z)
    a, b = min(seed.interval), max(seed.interval)
    width = b - a
    if not (a - 2 * width <= q[1 - seed.fixed] <= b + 2 * width):
        return None       # converged onto some curve, far from the count change: its own seed will do
    return Seed(seed.kind, y, q)


def _clip(ext: _Extended, pts):
    """Ends outside the box replaced by the curve's crossing of the box edge (Newton)."""
    n = ext.n
    pts = np.array(pts, float)
    inside = np.all((pts[:, n:] >= -1e-12) & (pts[:, n:] <= 1 + 1e-12), axis=1)
    if inside.all() or not inside.any():
        return pts
    first, last = np.flatnonzero(inside)[[0, -1]]
    out = [pts[first:last + 1]]
    for a, b, at_end in ((first, first - 1, False), (last, last + 1, True)):
        if b < 0 or b >= len(pts):
            continue
        s_in, s_out = pts[a, n:], pts[b, n:]
        best = None
        for axis in range(2):
            for edge in (0.0, 1.0):
                d = s_out[axis] - s_in[axis]
                if (s_out[axis] - edge) * (s_in[axis] - edge) > 0 or d == 0:
                    continue
                t = (edge - s_in[axis]) / d
                if best is None or t < best[0]:
                    best = (t, axis, edge)
        if best is None:
            continue
        t, axis, edge = best
        z, ok = _newton(ext, pts[a] + t * (pts[b] - pts[a]), axis, edge)
        if ok:
            out.insert(len(out) if at_end else 0, z[None])
    return np.concatenate(out)


def _is_closed(branch) -> bool:
    return branch.reason is Stop.CLOSED


def _event_name(ev) -> str:
    return getattr(ev, "name", None) or getattr(ev, "kind")


def _on_curve(z, curve_pts, tol):
    """Whether z lies within ``tol`` of the polyline ``curve_pts`` (m, d)."""
    if len(curve_pts) == 0:
        return False
    a, b = curve_pts[:-1], curve_pts[1:]
    if len(a) == 0:
        return bool(np.linalg.norm(curve_pts[0] - z) <= tol)
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", z - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1)
    dist = np.linalg.norm(a + t[:, None] * d - z, axis=1)
    return bool(dist.min() <= tol)


def follow_curves(field: VectorField, box: Box, seeds, *, step: float = STEP,
                  max_step: float = MAX_STEP, lyapunov: Callable | None = None,
                  codim2: bool = True) -> Curves:
    """Continue every seed's curve through the box; seeds already on a curve are skipped.

    ``seeds``: iterable of :class:`Seed`. ``lyapunov(f, y, J) -> l1`` (default
    :func:`pendres.normal_form.first_lyapunov`) is used for generalised Hopf points.
    """
    lyapunov = lyapunov or (first_lyapunov if codim2 else None)
    curves, points = [], []
    scaled = []     # per curve, its points in scaled coordinates
    n_seeds = 0
    for seed in seeds:
        n_seeds += 1
        if seed.fixed is not None:
            if any(c.kind == seed.kind and _crosses(c, seed) for c in curves):
                continue
            seed = _refine_seed(field, box, seed)
            if seed is None:
                continue
        z0 = np.concatenate([np.asarray(seed.y, float), box.to_unit(seed.q)])
        if np.any(z0[field.n:] < -1e-12) or np.any(z0[field.n:] > 1 + 1e-12):
            continue
        if any(c.kind == seed.kind and _on_curve(z0, s, 0.05 * max_step)
               for c, s in zip(curves, scaled)):
            continue
        ext = _Extended(field, box, seed.kind, z0)
        tests = _tests(ext, seed.kind, lyapunov) if codim2 else None
        pts, events, stops, closed, _ = _follow_both(ext, z0, tests, step=step, max_step=max_step)
        pts = _clip(ext, pts)
        y, q = ext.split(pts)
        index = len(curves)
        curves.append(Curve(kind=seed.kind, q=q, y=y, stop=tuple(str(s) for s in stops),
                            closed=closed))
        scaled.append(pts)
        for ev in events:
            p = _classify(ext, seed.kind, _event_name(ev), np.asarray(ev.x, float),
                          getattr(ev, "converged", False), index, lyapunov)
            if p is not None:
                points.append(p)
    # the reported curves: Hopf curves cut to their Hopf parts; points renumbered to them
    out, parts_of = [], []
    for c in curves:
        parts = _hopf_parts([c], field)
        parts_of.append(list(range(len(out), len(out) + len(parts))))
        out.extend(parts)

    def renumber(p):
        parts = parts_of[p.curve]
        if not parts:
            return replace(p, curve=-1)
        near = [np.min(np.linalg.norm(box.to_unit(out[k].q) - box.to_unit(p.q), axis=1)) for k in parts]
        return replace(p, curve=parts[int(np.argmin(near))])

    return Curves(parameters=field.parameters, box=box, curves=tuple(out),
                  points=tuple(renumber(p) for p in _unique(points, box, field.n)), seeds=n_seeds)


def _hopf_parts(curves, field: VectorField):
    """Hopf curves cut to their parts with omega^2 > 0 (the rest are neutral saddles)."""
    out = []
    for c in curves:
        if c.kind != "hopf":
            out.append(c)
            continue
        J = field.jac(c.y, c.q)
        w2 = np.array([_hopf_pair(Jk)[2] for Jk in J])
        good = w2 > 0
        if good.all():
            out.append(c)
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], good.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            if b - a >= 2:
                out.append(Curve(kind="hopf", q=c.q[a:b], y=c.y[a:b],
                                 stop=(c.stop[0] if a == 0 else "bogdanov-takens",
                                       c.stop[1] if b == len(good) else "bogdanov-takens"),
                                 closed=False))
    return out


#: Which of two coincident special points is kept (the more degenerate one: a
#: Bogdanov-Takens point fires the cusp test through its (w . v) factor and the zero-Hopf
#: tests through its second zero).
_PRECEDENCE = ("bogdanov-takens", "zero-hopf", "hopf-hopf", "cusp", "generalised-hopf")


def _unique(points, box: Box, n: int):
    """One special point per place: a BT or ZH point is found on two curves, and points
    closer than SAME (scaled state and unit box) are one point, whatever their kinds."""
    def at(p):
        return np.concatenate([p.y, box.to_unit(p.q)])

    kept = []       # (index in the order found, point)
    for i in sorted(range(len(points)),
                    key=lambda i: (not points[i].converged, _PRECEDENCE.index(points[i].kind))):
        if not any(np.linalg.norm(at(k) - at(points[i])) <= SAME for _, k in kept):
            kept.append((i, points[i]))
    return [p for _, p in sorted(kept, key=lambda ip: ip[0])]


def crossings(field: VectorField, box: Box, curve: Curve, axis: int, value: float):
    """Points where ``curve`` crosses q[axis] = value, refined on the extended system.

    Returns a list of (y (n,), q (2,), converged). The refinement is Newton's method
    on the same equations the curve solves, with that parameter held fixed.
    """
    s = (curve.q[:, axis] - value)
    idx = np.flatnonzero(np.sign(s[:-1]) * np.sign(s[1:]) <= 0)
    unit = (value - box.lo[axis]) / box.width[axis]
    out = []
    for i in idx:
        t = s[i] / (s[i] - s[i + 1]) if s[i] != s[i + 1] else 0.0
        y = curve.y[i] + t * (curve.y[i + 1] - curve.y[i])
        q = curve.q[i] + t * (curve.q[i + 1] - curve.q[i])
        z0 = np.concatenate([y, box.to_unit(q)])
        ext = _Extended(field, box, curve.kind, z0)
        z, ok = _newton(ext, z0, axis, unit)
        yy, qq = ext.split(z)
        out.append((yy, qq, ok))
    return out


# --------------------------------------------------------------------------- the slow flow

def model_field(params, coefficients: str, x: str, y: str, model=None) -> VectorField:
    """A slow-flow model (:mod:`pendres.models`) as a field in the two parameters (x, y).

    The one place where this module meets a model: ``f(u, q) = model.rhs(u, flow)``,
    ``jac(u, q) = model.jacobian(u, flow)`` with the model's flow at q (..., 2) = (x, y)
    values. A slow flow is a polynomial in the state of degree ``model.degree`` (3 at
    order 1, :mod:`pendres.normal_form`: then ``cubic``).
    """
    m = models.get(model)
    mf = ModelField(m, params, coefficients, (x, y))
    return VectorField(f=mf.f, jac=mf.jac,
                       n=len(m.state_names), parameters=(x, y), cubic=m.degree <= 3,
                       frozen=mf.frozen)


#: Seeding lines: how many lines along each axis, and points per line.
SEED_LINES = CURVE_SEED_LINES
SEED_NUM = 81


def _line_values(lo, hi, k):
    return lo + (hi - lo) * (np.arange(k) + 0.5) / k


def line_seeds(params, coefficients: str, x: str, y: str, box: Box, *,
               lines=SEED_LINES, num: int = SEED_NUM, solver=None, model=None):
    """Seeds on the fold and Hopf curves from lines across the box.

    ``lines[0]`` lines along x at fixed y values, ``lines[1]`` along y at fixed x,
    ``num`` points each, all solved in one vectorised call of the model's complete
    steady-state solver (``model.solve``; where it is not certified complete, the second
    orders, the states are then continued along each line as a sweep continues them,
    :func:`pendres.sweeps.continue_on`, so that a fold's pair is the model's own, not the
    first order's). The states are sorted by a2 and real roots
    appear or vanish in adjacent pairs (see :mod:`pendres.sweeps`), so

    * where the count drops by two between neighbours, the closest adjacent pair on the
      richer side is a fold's two states: their midpoint is an estimate for Newton's
      method on (f = 0, det J = 0) with the line's fixed parameter held;
    * where the count stays, slot k continues slot k, and a sign change of
      det(2 J (.) I) with omega^2 > 0 on both sides estimates a point of a Hopf curve.

    The estimates are refined in :func:`follow_curves` only when no curve found before
    crosses their interval; any converged point is a point of some curve, which is all
    a seed must be.
    This is a one-parameter sweep without its branch bookkeeping: the curves need a
    point on each, not the sweep's branches.
    """
    m = models.get(model)
    solver = solver or m.solve
    field = model_field(params, coefficients, x, y, m)
    qs = []
    for axis, count in ((0, lines[0]), (1, lines[1])):
        run = np.linspace(box.lo[axis], box.hi[axis], num)
        for fixed in _line_values(box.lo[1 - axis], box.hi[1 - axis], count):
            q = np.empty((num, 2))
            q[:, axis], q[:, 1 - axis] = run, fixed
            qs.append((axis, q))
    Q = np.stack([q for _, q in qs])                                   # (L, num, 2)
    if m.complete:
        states = solver(flow_along(params, coefficients, {x: Q[..., 0], y: Q[..., 1]}, m))
    else:
        # states continued along each line (as a sweep continues them): past a fold of the
        # first order the solver alone lacks the pair that ends at the model's own fold
        solve = solve_points(params, coefficients, (x, y), Q.reshape(-1, 2), solver, m)
        flat = continue_on(line_neighbours(num, len(qs)), solve(np.arange(Q.shape[0] * num)), solve)
        states = reshape_states(flat, Q.shape[:2])
    names = [n for pair in zip(m.amplitudes, m.phases) for n in pair]   # a1, theta1, a2, theta2
    U = cartesian(np.stack([np.asarray(getattr(states, k), float) for k in names], -1))   # (L, num, K, n)
    count = np.asarray(states.count)
    seeds = []
    for line, (axis, q) in enumerate(qs):
        seeds.extend(_line_fold_seeds(field, box, U[line], count[line], q, axis))
        seeds.extend(_line_hopf_seeds(field, box, U[line], count[line], q, axis))
    return seeds


def _estimate(kind, u, q, axis, qa, qb):
    return Seed(kind, np.asarray(u, float), np.asarray(q, float), fixed=1 - axis,
                interval=(float(qa[axis]), float(qb[axis])))


def _line_fold_seeds(field, box, U, count, q, axis):
    seeds = []
    for i in np.flatnonzero(np.abs(np.diff(count)) >= 2):
        rich = i if count[i] > count[i + 1] else i + 1
        u = U[rich, :count[rich]]
        gaps = np.linalg.norm(np.diff(u, axis=0), axis=1)
        if gaps.size == 0:
            continue
        k = int(np.argmin(gaps))
        seeds.append(_estimate("fold", 0.5 * (u[k] + u[k + 1]), q[rich], axis, q[i], q[i + 1]))
    return seeds


def _line_hopf_seeds(field, box, U, count, q, axis):
    ok = np.all(np.isfinite(U), axis=-1)                                # (num, K)
    J = field.jac(np.where(ok[..., None], U, 0.0), q[:, None, :])
    H = np.where(ok, hopf_function(J), np.nan)
    c = characteristic_polynomial(J)
    if field.n == 4:    # omega^2 = c_3 / c_1 on the Hopf curve; c_1 = -trace J = 0: no Hopf point
        w2 = np.divide(c[..., 2], c[..., 0], out=np.full(ok.shape, np.nan), where=ok & (c[..., 0] != 0))
    else:
        w2 = np.ones(ok.shape)
    same = (count[:-1] == count[1:])[:, None] & ok[:-1] & ok[1:]
    ii, kk = np.nonzero(same & (np.sign(H[:-1]) != np.sign(H[1:])) & (w2[:-1] > 0) & (w2[1:] > 0))
    seeds = []
    for i, k in zip(ii, kk):
        t = H[i, k] / (H[i, k] - H[i + 1, k])
        seeds.append(_estimate("hopf", U[i, k] + t * (U[i + 1, k] - U[i, k]),
                               q[i] + t * (q[i + 1] - q[i]), axis, q[i], q[i + 1]))
    return seeds


def find_curves(params, coefficients: str, x: str, x_range, y: str, y_range, *,
                lines=SEED_LINES, num: int = SEED_NUM, solver=None, codim2: bool = True,
                model=None) -> Curves:
    """Every fold and Hopf curve of the slow flow in the box x_range x y_range.

    ``x_range``, ``y_range``: (from, to). Seeds come from :func:`line_seeds`; the
    curves do not depend on any map grid.
    """
    m = models.get(model)
    check_parameter(x, "map.x.parameter", model=m)
    check_parameter(y, "map.y.parameter", model=m)
    check_distinct(x, y)
    lo = np.array([min(x_range), min(y_range)], float)
    hi = np.array([max(x_range), max(y_range)], float)
    for name, key, k, rng in ((x, "map.x", 0, x_range), (y, "map.y", 1, y_range)):
        if not hi[k] > lo[k]:
            raise SceneError(f"{key}.to", float(rng[1]), f"a value different from {key}.from")
        check_value(params, name, rng[0], f"{key}.from")
        check_value(params, name, rng[1], f"{key}.to")
    box = Box(lo, hi)
    seeds = line_seeds(params, coefficients, x, y, box, lines=lines, num=num, solver=solver, model=m)
    field = model_field(params, coefficients, x, y, m)
    res = follow_curves(field, box, seeds, codim2=codim2)
    return replace(res, amplitudes=tuple(m.amplitudes), phases=tuple(m.phases))


def curves_scene(scene, x_axis, y_axis, *, grid: bool = False, solver=None, progress=None) -> Curves:
    """The curves of a scene in the box of ``x_axis`` x ``y_axis`` (their ends; ``num`` is the
    grid's), with the count map on that grid under them when ``grid``."""
    if grid:
        check_map_size(scene.model_ref, x_axis.num, y_axis.num)
    res = find_curves(scene.params, scene.coefficients, x_axis.parameter, (x_axis.start, x_axis.stop),
                      y_axis.parameter, (y_axis.start, y_axis.stop), solver=solver, model=scene.model_ref)
    if grid:
        res = replace(res, grid=map_scene(scene, x_axis, y_axis, solver=solver, progress=progress))
    return res
