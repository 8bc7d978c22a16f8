"""The iterations on a kept factor (``continuation.follow(jvp=...)``) on systems whose solution
is known independently: the Anderson-accelerated chord where the plain one stalls, the tangent
refined to a loose tolerance with the sign of its parameter component kept, and the interpolation
matrices and the single-precision Newton of the harmonic balance they rely on.

References: a linear-plus-sine system solved by Newton with its exact Jacobian (to rounding);
null vectors by the SVD; derivatives of a trigonometric polynomial in closed form; Newton with a
double-precision factor.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lu_factor

from pendres import continuation as C
from pendres.config import load_scene
from pendres.torus import hb
from pendres.torus import solve as S

from conftest import ROOT

N = 40


class _System:
    """F(x) = A x[:-1] + c x[-1] + 0.05 sin(x[:-1]) - b: (N,) of (N + 1,); ``linear`` its
    Jacobian's product."""

    def __init__(self, rng):
        self.A = np.eye(N) * 3.0 + rng.standard_normal((N, N)) / np.sqrt(N)
        self.c = rng.standard_normal(N)
        self.b = rng.standard_normal(N)

    def F(self, x):
        return self.A @ x[:-1] + self.c * x[-1] + 0.05 * np.sin(x[:-1]) - self.b

    def J(self, x):
        return np.hstack([self.A + np.diag(0.05 * np.cos(x[:-1])), self.c[:, None]])

    def linear(self, x):
        J = self.J(x)
        return lambda v: J @ v


def _stale_factor(M, rng, rate):
    """The single-precision factor of M plus a rank-one change that leaves one eigenvalue of
    I - factor^-1 M at ``rate`` (a factor made at another point)."""
    u = rng.standard_normal(M.shape[0])
    v = np.linalg.solve(M.T, rng.standard_normal(M.shape[0]))
    # M' = M (I + s w v^T) with w = M^-1 u: I - M'^-1 M has the eigenvalue s/(1+s) along w
    s = rate / (1.0 - rate)
    w = np.linalg.solve(M, u)
    Mp = M @ (np.eye(M.shape[0]) + s * np.outer(w, v) / float(v @ w))
    return lu_factor(Mp.astype(np.float32))


def _reference(sys, x0, t):
    """Newton with the exact Jacobian on F = 0, t . (x - x0) = 0, to rounding."""
    x = x0.copy()
    for _ in range(50):
        r = np.concatenate([sys.F(x), [t @ (x - x0)]])
        dx = np.linalg.solve(np.vstack([sys.J(x), t]), -r)
        x = x + dx
        if np.linalg.norm(dx) < 1e-15 * (1 + np.linalg.norm(x)):
            break
    return x


def test_accelerated_chord_converges_where_the_plain_one_stalls():
    rng = np.random.default_rng(3)
    sys = _System(rng)
    x0 = np.concatenate([np.linalg.solve(sys.A, sys.b), [0.0]]) + 0.01 * rng.standard_normal(N + 1)
    t = np.zeros(N + 1)
    t[-1] = 1.0
    ref = _reference(sys, x0, t)
    lu = _stale_factor(np.vstack([sys.J(ref), t]), rng, rate=0.85)
    extra = lambda x: (float(t @ (x - x0)), t)  # noqa: E731
    _, ok_plain, _ = C._chord(sys, x0.copy(), extra, lu, 1e-12, C.KEEP_MAX, depth=0)
    x, ok, k = C._chord(sys, x0.copy(), extra, lu, 1e-12, C.KEEP_MAX, depth=C.MIX_DEPTH)
    assert not ok_plain                      # contracts at 0.85 > CHORD_RATE: a new factor
    assert ok and k <= 15
    assert np.max(np.abs(x - ref)) <= 1e-10 * (1 + np.max(np.abs(ref)))


def test_accelerated_chord_still_refuses_a_factor_that_does_not_fit():
    rng = np.random.default_rng(4)
    sys = _System(rng)
    x0 = np.concatenate([np.linalg.solve(sys.A, sys.b), [0.0]])
    t = np.zeros(N + 1)
    t[-1] = 1.0
    lu = lu_factor(np.vstack([sys.J(x0), t]).astype(np.float32)
                   + np.float32(2.0) * rng.standard_normal((N + 1, N + 1)).astype(np.float32))
    extra = lambda x: (float(t @ (x - x0)), t)  # noqa: E731
    _, ok, k = C._chord(sys, x0 + 0.01, extra, lu, 1e-12, C.KEEP_MAX, depth=C.MIX_DEPTH)
    assert not ok and k < C.KEEP_MAX         # gives up early rather than running to the limit


def _null_system(rng, last):
    """A linear curve F(x) = J x whose unit tangent n has the parameter component ``last``."""
    n = rng.standard_normal(N + 1)
    n[-1] = 0.0
    n *= np.sqrt(1 - last ** 2) / np.linalg.norm(n)
    n[-1] = last
    R = rng.standard_normal((N, N + 1))
    J = R - np.outer(R @ n, n)
    return J, n


class _Linear:
    def __init__(self, J):
        self.Jm = J

    def linear(self, x):
        return lambda v: self.Jm @ v


def test_loose_tangent_is_accurate_and_keeps_the_sign_of_its_parameter_component():
    rng = np.random.default_rng(5)
    for last in (0.3, -0.3, 1e-7, -1e-7):       # the last two: at a fold
        J, n = _null_system(rng, last)
        ref = np.linalg.svd(J)[2][-1]             # the SVD's null vector: the reference
        previous = n + 0.02 * rng.standard_normal(N + 1)
        previous /= np.linalg.norm(previous)
        ref = ref if ref @ previous > 0 else -ref
        lu = _stale_factor(np.vstack([J, previous]), rng, rate=0.4)
        t, _ = C._refined_tangent(_Linear(J), None, previous, lu, loose=1e-5)
        assert t is not None
        assert np.sign(t[-1]) == np.sign(ref[-1])
        assert np.linalg.norm(t - ref) <= (2e-5 if abs(last) > 1e-3 else 2e-8 + 2 * C.SIGN_MARGIN * abs(last))


def test_interpolation_matrices_give_the_trigonometric_polynomial_and_its_derivatives():
    n, m = 15, 31
    src = 2 * np.pi * np.arange(n) / n
    dst = 2 * np.pi * np.arange(m) / m
    # f = cos(3 t) + 0.5 sin(7 t) + 0.2 (wavenumbers within the odd grid's |k| <= 7)
    f = [lambda t: np.cos(3 * t) + 0.5 * np.sin(7 * t) + 0.2,
         lambda t: -3 * np.sin(3 * t) + 3.5 * np.cos(7 * t),
         lambda t: -9 * np.cos(3 * t) - 24.5 * np.sin(7 * t)]
    for a, E in enumerate(hb._interp_matrices(n, m)):
        assert np.max(np.abs(E @ f[0](src) - f[a](dst))) <= 1e-12 * 25


def test_single_precision_newton_finds_the_double_precision_torus():
    sc = load_scene(str(ROOT / "configs" / "fig4.yaml"), [])
    pr = S.Problem(sc.params.replace(sigma1=0.03), sc.model)
    X0 = S.seed_from_slow(pr, 0.03, 0.3, 1.2, 0.2, H=(5, 14)).values
    X64, ok64, _, _ = pr.solve_on_box(X0)
    X32, ok32, _, _ = pr.solve_on_box(X64 * (1 + 1e-6), single=True)
    assert ok64 and ok32
    # both converged to Newton's xtol (1e-12 of the largest value); the torus is the same
    assert np.max(np.abs(X32 - X64)) <= 1e-10 * np.max(np.abs(X64))
