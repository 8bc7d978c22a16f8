"""Periodic orbits of an autonomous vector field by orthogonal collocation.

A periodic orbit of ``y' = f(y, q)`` (n states, one parameter q) with period T is
written on the unit time interval, ``x(s) = y(T s)``, ``x' = T f(x, q)``,
``x(0) = x(1)``. The interval [0, 1] is cut into N mesh intervals; on each, x is
a polynomial of degree m through m + 1 equispaced nodes, and the equation is
imposed at the m Gauss-Legendre points of the interval (orthogonal collocation,
as in AUTO and COLSYS). At the mesh points the solution is then accurate to
O(h^{2m}) (superconvergence); m = 4 gives order 8.

Why collocation rather than multiple shooting: the slow flow's cycles near their
Hopf points are weakly attracting and far from them (near a homoclinic orbit)
they have strongly contracting and expanding directions; shooting integrates
across those directions and loses digits as exp(|Re lambda| T), while
collocation solves one sparse, well-conditioned system whose size does not grow
with T. The same system also yields the monodromy matrix by condensing each
interval (:func:`monodromy`), without a second integration, and its Jacobian
is an exact block matrix, so Newton converges quadratically.

Unknowns: the node values ``Y`` of shape ``(N m, n)`` (node 0 of interval j is
``Y[j m]``; the last node of the last interval is ``Y[0]``, which imposes
periodicity), the period T and, when continued, q. The phase is fixed by
``f_k(Y[0], q) = 0``: t = 0 sits at an extremum of component k (a condition
that does not depend on a reference orbit, so the extended system is one fixed
map F: R^{N m n + 2} -> R^{N m n + 1}, as pseudo-arclength continuation needs).

Callables: ``f(y, q) -> (..., n)`` and ``J(y, q) -> (..., n, n)`` vectorised
over leading axes of ``y`` with a scalar q.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=None)
def _basis(m: int):
    """Lagrange basis on nodes i/m (i = 0..m) at the m Gauss points of [0, 1].

    Returns ``(L, D, zeta, weights)``: ``L[k, i] = l_i(zeta_k)``, ``D[k, i] = l_i'(zeta_k)``.
    """
    g, w = np.polynomial.legendre.leggauss(m)
    zeta, weights = 0.5 * (g + 1.0), 0.5 * w
    nodes = np.arange(m + 1) / m
    L = np.empty((m, m + 1))
    D = np.empty((m, m + 1))
    for i in range(m + 1):
        others = np.delete(nodes, i)
        c = np.poly(others) / np.prod(nodes[i] - others)
        L[:, i] = np.polyval(c, zeta)
        D[:, i] = np.polyval(np.polyder(c), zeta)
    return L, D, zeta, weights


@lru_cache(maxsize=None)
def _sample_basis(m: int, k: int):
    """Lagrange basis on the m + 1 nodes at k equispaced points of [0, 1)."""
    nodes = np.arange(m + 1) / m
    s = np.arange(k) / k
    B = np.empty((k, m + 1))
    for i in range(m + 1):
        others = np.delete(nodes, i)
        B[:, i] = np.polyval(np.poly(others) / np.prod(nodes[i] - others), s)
    return B


@dataclass(frozen=True)
class Mesh:
    """N intervals of [0, 1] (widths ``h``, shape (N,)) with degree-m polynomials."""

    h: np.ndarray
    m: int = 4

    @classmethod
    def uniform(cls, intervals: int = 40, degree: int = 4) -> "Mesh":
        return cls(h=np.full(intervals, 1.0 / intervals), m=degree)

    @property
    def intervals(self) -> int:
        return self.h.size

    @property
    def nodes(self) -> int:
        return self.h.size * self.m

    def times(self) -> np.ndarray:
        """Scaled times of the nodes, shape (N m,), in [0, 1)."""
        t0 = np.concatenate([[0.0], np.cumsum(self.h)[:-1]])
        return (t0[:, None] + self.h[:, None] * (np.arange(self.m) / self.m)).ravel()

    def node_index(self) -> np.ndarray:
        """(N, m + 1): index into Y of the nodes of each interval (periodic wrap)."""
        N, m = self.intervals, self.m
        return (np.arange(N)[:, None] * m + np.arange(m + 1)[None, :]) % (N * m)


@lru_cache(maxsize=64)
def _pattern(N: int, m: int, n: int, extra: int):
    """CSR column indices and row pointers of the collocation Jacobian.

    Row (j, k, a) (interval, Gauss point, component) holds the (m + 1) n node
    columns of interval j, then the ``extra`` columns (T, q); the phase row holds
    the n columns of Y[0] and q (when continued).
    """
    if N < 2:
        raise ValueError("the collocation mesh needs at least 2 intervals")
    M = N * m * n
    idx = (np.arange(N)[:, None] * m + np.arange(m + 1)[None, :]) % (N * m)
    node_cols = (idx[:, None, None, :, None] * n + np.arange(n)[None, None, None, None, :])
    node_cols = np.broadcast_to(node_cols, (N, m, n, m + 1, n)).reshape(M, (m + 1) * n)
    extra_cols = np.broadcast_to(M + np.arange(extra), (M, extra))
    cols = np.concatenate([node_cols, extra_cols], axis=1).ravel()
    width = (m + 1) * n + extra
    phase = np.concatenate([np.arange(n), [M + 1]] if extra == 2 else [np.arange(n)])
    indices = np.concatenate([cols, phase]).astype(np.int32)
    indptr = np.concatenate([np.arange(M + 1) * width, [M * width + phase.size]]).astype(np.int32)
    row = np.repeat(np.arange(M + 1), np.diff(indptr))
    order = np.lexsort((indices, row))          # sorted columns within each row
    indices = indices[order]
    for a in (indices, indptr, order):
        a.flags.writeable = False
    return indices, indptr, order


def _at_collocation(Y, mesh: Mesh):
    """x and dx/ds at the Gauss points, each (N, m, n), from node values Y (N m, n)."""
    L, D, _, _ = _basis(mesh.m)
    X = Y[mesh.node_index()]                        # (N, m+1, n)
    P = np.einsum("ki,jin->jkn", L, X)
    dP = np.einsum("ki,jin->jkn", D, X) / mesh.h[:, None, None]
    return P, dP


def residual(Y, T, q, f, mesh: Mesh, phase_index: int):
    """Collocation residual ``x' - T f(x, q)`` at the Gauss points (scaled by h) and the phase.

    Shapes: Y (N m, n) -> (N m n + 1,).
    """
    P, dP = _at_collocation(Y, mesh)
    R = (dP - T * f(P, q)) * mesh.h[:, None, None]
    phase = f(Y[0], q)[phase_index]
    return np.concatenate([R.ravel(), [phase]])


def jacobian(Y, T, q, f, J, mesh: Mesh, phase_index: int, with_q: bool = False, dq: float = None,
             dense: bool = False):
    """Sparse (CSR) Jacobian of :func:`residual` in (Y, T[, q]); shape (M+1, M+1[+1]), M = N m n.

    Assembled directly in CSR order from a cached pattern (no COO conversion):
    this runs once per Newton step of the continuation. ``dense``: the same entries as a
    dense array, without scipy (the compiled path's check against this reference imports
    no scipy.sparse).
    """
    N, m, n = mesh.intervals, mesh.m, Y.shape[1]
    L, D, _, _ = _basis(m)
    P, _ = _at_collocation(Y, mesh)
    JP = J(P, q)                                    # (N, m, n, n)
    h = mesh.h[:, None, None, None, None]
    blocks = (D[None, :, :, None, None] * np.eye(n)
              - h * T * L[None, :, :, None, None] * JP[:, :, None, :, :])   # (N, m, m+1, n, n)
    M = N * m * n
    extra = 2 if with_q else 1
    cols = [blocks.transpose(0, 1, 3, 2, 4).reshape(M, (m + 1) * n),
            (-mesh.h[:, None, None] * f(P, q)).reshape(M, 1)]
    y0 = Y[0]
    phase = [J(y0, q)[phase_index]]
    if with_q:
        dq = dq or 1e-7 * max(1.0, abs(q))
        fq = (f(P, q + dq) - f(P, q - dq)) / (2 * dq)
        fq0 = (f(y0, q + dq) - f(y0, q - dq)) / (2 * dq)
        cols.append((-mesh.h[:, None, None] * T * fq).reshape(M, 1))
        phase.append([fq0[phase_index]])
    data = np.concatenate([np.concatenate(cols, axis=1).ravel()] + [np.asarray(p, float) for p in phase])
    indices, indptr, order = _pattern(N, m, n, extra)
    if dense:
        out = np.zeros((M + 1, M + extra))
        out[np.repeat(np.arange(M + 1), np.diff(indptr)), indices] = data[order]
        return out
    import scipy.sparse as sp     # the reference path only: the compiled one imports no scipy.sparse
    A = sp.csr_matrix((data[order], indices.copy(), indptr.copy()), shape=(M + 1, M + extra))
    A.has_sorted_indices = True
    return A


def monodromy(Y, T, q, J, mesh: Mesh) -> np.ndarray:
    """Monodromy matrix (n, n) of the orbit, condensed from the collocation equations.

    On interval j the linearised collocation equations read
    ``A0 dx_j + A' (interior, dx_{j+1}) = 0``; eliminating the interior nodes gives
    ``dx_{j+1} = M_j dx_j``, and the monodromy is ``M_{N-1} ... M_0`` (the
    variational equation discretised by the same collocation, so the trivial
    multiplier equals 1 to the collocation error O(h^{2m})).
    """
    N, m, n = mesh.intervals, mesh.m, Y.shape[1]
    L, D, _, _ = _basis(m)
    P, _ = _at_collocation(Y, mesh)
    JP = J(P, q)
    h = mesh.h[:, None, None, None, None]
    A = (D[None, :, :, None, None] * np.eye(n)
         - h * T * L[None, :, :, None, None] * JP[:, :, None, :, :])      # (N, m, m+1, n, n)
    A = A.transpose(0, 1, 3, 2, 4).reshape(N, m * n, (m + 1) * n)
    A0, Ar = A[:, :, :n], A[:, :, n:]
    Mj = -np.linalg.solve(Ar, A0)[:, -n:, :]        # (N, n, n)
    out = np.eye(n)
    for j in range(N):
        out = Mj[j] @ out
    return out


@dataclass(frozen=True)
class Orbit:
    """A periodic orbit: node values on the mesh, period, parameter, Floquet multipliers."""

    Y: np.ndarray                # (N m, n) states at the nodes, t = T * mesh.times()
    period: float
    q: float
    mesh: Mesh
    multipliers: np.ndarray      # (n,) complex, the trivial one first, the rest by decreasing modulus
    residual: float              # max |collocation residual| at convergence
    converged: bool
    iterations: int

    @property
    def trivial_multiplier(self) -> complex:
        return complex(self.multipliers[0])

    @property
    def stable(self) -> bool:
        """All nontrivial multipliers strictly inside the unit circle."""
        return bool(np.all(np.abs(self.multipliers[1:]) < 1.0 - 1e-6))

    def sample(self, per_interval: int = 16) -> tuple[np.ndarray, np.ndarray]:
        """Times (K,) and states (K, n) on a fine grid over one period, K = N * per_interval."""
        B = _sample_basis(self.mesh.m, per_interval)
        X = self.Y[self.mesh.node_index()]
        Z = np.einsum("si,jin->jsn", B, X).reshape(-1, self.Y.shape[1])
        t0 = np.concatenate([[0.0], np.cumsum(self.mesh.h)[:-1]])
        s = (t0[:, None] + self.mesh.h[:, None] * (np.arange(per_interval) / per_interval)).ravel()
        return s * self.period, Z


def sort_multipliers(mu: np.ndarray) -> np.ndarray:
    """The multiplier nearest to 1 first (the trivial one), then by decreasing modulus."""
    mu = np.asarray(mu, complex)
    k = int(np.argmin(np.abs(mu - 1.0)))
    rest = np.delete(mu, k)
    rest = rest[np.argsort(-np.abs(rest), kind="stable")]
    return np.concatenate([[mu[k]], rest])


def solve(f, J, Y, T, q, mesh: Mesh, phase_index: int, *, tol: float = 1e-11,
          max_iter: int = 30, system=None) -> Orbit:
    """Newton on the collocation equations at fixed q from the guess (Y, T).

    ``system``: a compiled :class:`~.compiled.System` of the same field, mesh and phase
    (q fixed) that evaluates and solves instead of the numpy field and SuperLU (the same
    equations; :func:`residual`, :func:`jacobian` and :func:`monodromy` stay the reference).
    """
    Y = np.array(Y, float)
    T = float(T)
    converged, it, res = False, 0, np.inf
    scale = max(1.0, float(np.max(np.abs(Y))))
    for it in range(1, max_iter + 1):
        if system is not None:
            R, A = system.evaluate(Y, T, q)
            d = A.solve(-R)
        else:
            R = residual(Y, T, q, f, mesh, phase_index)
            A = jacobian(Y, T, q, f, J, mesh, phase_index)
            d = _spsolve(A, -R)
        Y = Y + d[:-1].reshape(Y.shape)
        T = T + d[-1]
        step = float(np.max(np.abs(d[:-1])))
        if not np.all(np.isfinite(d)) or T <= 0:
            break
        if step <= tol * scale and abs(d[-1]) <= tol * max(1.0, abs(T)):
            converged = True
            break
    res, mono = _final(Y, T, q, f, J, mesh, phase_index, system)
    mu = sort_multipliers(np.linalg.eigvals(mono))
    return Orbit(Y=Y, period=T, q=float(q), mesh=mesh, multipliers=mu, residual=res,
                 converged=converged and np.isfinite(res), iterations=it)


def _spsolve(A, b):
    """SuperLU's solve of the sparse A (the reference path; scipy imported here only)."""
    import scipy.sparse.linalg as spla
    return spla.spsolve(A, b)


def _final(Y, T, q, f, J, mesh, phase_index, system):
    """max |residual| and the monodromy matrix at a converged (Y, T, q)."""
    if system is not None and np.all(np.isfinite(Y)) and np.isfinite(T):
        R, A = system.evaluate(Y, T, q)
        return float(np.max(np.abs(R))), A.monodromy()
    res = float(np.max(np.abs(residual(Y, T, q, f, mesh, phase_index))))
    return res, monodromy(Y, T, q, J, mesh)


def mean_square_deviation(Y, mesh: Mesh, gradient: bool = True):
    """A^2 = int_0^1 |x(s) - xbar|^2 ds by Gauss quadrature (exact for the collocation polynomial
    up to degree 2m - 1), with xbar the mean state; and its gradient with respect to Y (N m, n)
    (``gradient`` False: None, A^2 alone, the same number, at a fraction of the cost)."""
    L, _, _, w = _basis(mesh.m)
    P = np.einsum("ki,jin->jkn", L, Y[mesh.node_index()])   # x at the Gauss points, as _at_collocation
    W = mesh.h[:, None] * w[None, :]                    # (N, m) quadrature weights, sum 1
    xbar = np.einsum("jk,jkn->n", W, P)
    dev = P - xbar
    a2 = float(np.einsum("jk,jkn,jkn->", W, dev, dev))
    if not gradient:
        return a2, None
    dP = 2 * W[:, :, None] * dev                        # d a2 / d P (the xbar terms cancel)
    G = np.zeros_like(Y)
    np.add.at(G, mesh.node_index(), np.einsum("ki,jkn->jin", L, dP))
    return a2, G


def solve_at_amplitude(f, J, Y, T, q, mesh: Mesh, phase_index: int, amplitude2: float, *,
                       tol: float = 1e-11, max_iter: int = 40, system=None):
    """Newton on collocation + phase + ``A^2(Y) = amplitude2`` for (Y, T, q).

    Used to start a cycle branch at a Hopf point without knowing on which side of
    it the cycles lie: the amplitude is fixed, the parameter is found. ``system``: a
    compiled :class:`~.compiled.System` with q free (as in :func:`solve`).
    Returns the :class:`Orbit` (``converged`` says whether Newton converged).
    """
    Y, T, q = np.array(Y, float), float(T), float(q)
    scale = max(1.0, float(np.max(np.abs(Y))))
    converged = False
    last = np.inf       # the previous step, relative to its unknowns
    for it in range(1, max_iter + 1):
        a2, G = mean_square_deviation(Y, mesh)
        row = np.concatenate([G.ravel(), [0.0, 0.0]])
        if system is not None:
            R, A = system.evaluate(Y, T, q)
            d = A.bordered_solve(row, -np.concatenate([R, [a2 - amplitude2]]))
        else:
            R = residual(Y, T, q, f, mesh, phase_index)
            A = jacobian(Y, T, q, f, J, mesh, phase_index, with_q=True)
            import scipy.sparse as sp
            K = sp.vstack([A, sp.csr_matrix(row[None, :])]).tocsc()
            d = _spsolve(K, -np.concatenate([R, [a2 - amplitude2]]))
        if not np.all(np.isfinite(d)):
            break
        Y = Y + d[:-2].reshape(Y.shape)
        T, q = T + d[-2], q + d[-1]
        size = max(float(np.max(np.abs(d[:-2]))) / scale, abs(d[-2]) / max(1.0, T),
                   abs(d[-1]) / max(1.0, abs(q)))
        if size <= tol:
            converged = True
            break
        # At the rounding floor: the residual is below the tolerance and the steps have
        # stopped contracting. They are then the rounding of an ill-conditioned unknown
        # (the period of the slow cycles born near a Bogdanov-Takens point, thousands of
        # time units long, is fixed only to about 1e-9 of itself), not progress.
        if (float(np.max(np.abs(R))) <= tol * scale and abs(a2 - amplitude2) <= tol * amplitude2
                and size >= 0.5 * last):
            converged = True
            break
        last = size
    res, mono = _final(Y, T, q, f, J, mesh, phase_index, system)
    mu = sort_multipliers(np.linalg.eigvals(mono))
    return Orbit(Y=Y, period=T, q=q, mesh=mesh, multipliers=mu, residual=res,
                 converged=converged, iterations=it)


@lru_cache(maxsize=None)
def _basis_coefficients(m: int) -> np.ndarray:
    """(m + 1, m + 1): row i = power-series coefficients (ascending) of l_i on [0, 1]."""
    nodes = np.arange(m + 1) / m
    C = np.empty((m + 1, m + 1))
    for i in range(m + 1):
        others = np.delete(nodes, i)
        C[i] = (np.poly(others) / np.prod(nodes[i] - others))[::-1]
    return C


def pair_extrema(orbit: Orbit, i: int, j: int, per_interval: int = 8) -> tuple[float, float]:
    """Min and max over the orbit of a = hypot(x_i, x_j), exact for the collocation polynomial.

    a^2 is a polynomial of degree 2m on each mesh interval; its extrema are the real
    roots of its derivative in the interval (or the ends). The intervals searched are
    those around the sampled extremum (``per_interval`` samples each) and their
    neighbours. An amplitude near zero has a sharp minimum: sampling alone would miss
    it by O(h^2 / per_interval^2).
    """
    P = np.polynomial.polynomial
    C = _basis_coefficients(orbit.mesh.m)
    X = orbit.Y[orbit.mesh.node_index()]                    # (N, m+1, n)
    _, Z = orbit.sample(per_interval)
    a2 = Z[:, i] ** 2 + Z[:, j] ** 2
    N = orbit.mesh.intervals
    out = []
    for sgn in (1.0, -1.0):                                  # min, then max
        k = int(np.argmin(sgn * a2)) // per_interval
        best = a2.min() if sgn > 0 else a2.max()
        for jj in ((k - 1) % N, k, (k + 1) % N):
            u = X[jj, :, i] @ C
            v = X[jj, :, j] @ C
            q = P.polyadd(P.polymul(u, u), P.polymul(v, v))
            r = P.polyroots(P.polyder(q)) if np.any(q[1:]) else np.array([])
            cand = np.concatenate([r[(np.abs(r.imag) < 1e-9) & (r.real >= 0) & (r.real <= 1)].real,
                                   [0.0, 1.0]])
            vals = P.polyval(cand, q)
            best = min(best, vals.min()) if sgn > 0 else max(best, vals.max())
        out.append(np.sqrt(max(best, 0.0)))
    return out[0], out[1]


def envelope_extrema(orbit: Orbit, pairs, per_interval: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pair_extrema` of every pair in ``pairs`` at once: (min (k,), max (k,))."""
    lo, hi = envelopes([orbit], pairs, per_interval)
    return lo[0], hi[0]


def envelopes(orbits, pairs, per_interval: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pair_extrema` of every pair in ``pairs`` for every orbit (one mesh): (min (K, k),
    max (K, k)).

    The same candidates (the real roots in [0, 1] of d(a^2)/ds on the three intervals around
    each sampled extremum, and the interval ends) and the same companion matrices as
    ``numpy.polynomial.polynomial.polyroots``, with all of them in one batched eigenvalue
    call and array arithmetic instead of one ``numpy.polynomial`` call per interval (which
    cost more than the orbit itself). A polynomial whose leading coefficient vanishes (e.g.
    a mode at rest) goes through ``polyroots`` as in :func:`pair_extrema`.
    """
    P = np.polynomial.polynomial
    mesh = orbits[0].mesh
    m, N = mesh.m, mesh.intervals
    C = _basis_coefficients(m)
    idx = mesh.node_index()
    B = _sample_basis(m, per_interval)
    Ys = np.stack([o.Y for o in orbits])                     # (K, N m, n)
    X = Ys[:, idx]                                          # (K, N, m+1, n)
    Z = np.einsum("si,kjin->kjsn", B, X).reshape(len(orbits), -1, Ys.shape[-1])   # as Orbit.sample
    pairs = np.asarray(pairs, int).reshape(-1, 2)
    k = pairs.shape[0]
    a2 = Z[:, :, pairs[:, 0]] ** 2 + Z[:, :, pairs[:, 1]] ** 2                      # (K, S, k)
    at = np.stack([np.argmin(a2, axis=1), np.argmax(a2, axis=1)], axis=2) // per_interval  # (K, k, 2)
    sampled = np.stack([a2.min(axis=1), a2.max(axis=1)], axis=2)                    # (K, k, 2)
    jj = (at[..., None] + np.arange(-1, 2)) % N                                     # (K, k, 2, 3)
    U = np.einsum("ojic,ik->ojkc", X, C)                    # (K, N, m+1, n) power series
    o_ = np.arange(len(orbits))[:, None, None, None]
    u = U[o_, jj, :, pairs[:, 0][None, :, None, None]]      # (K, k, 2, 3, m+1)
    v = U[o_, jj, :, pairs[:, 1][None, :, None, None]]
    Q = np.zeros(u.shape[:-1] + (2 * m + 1,))
    for a in range(m + 1):
        Q[..., a:a + m + 1] += u[..., a:a + 1] * u + v[..., a:a + 1] * v
    Q = Q.reshape(-1, 2 * m + 1)                            # (batch, 2m + 1)
    dQ = Q[:, 1:] * np.arange(1, 2 * m + 1)                 # derivative, degree 2m - 1
    d = dQ.shape[1] - 1
    lead = dQ[:, -1]
    regular = (lead != 0.0) & np.any(Q[:, 1:], axis=1)
    R = np.full((Q.shape[0], d + 2), np.nan)                # candidates: roots, then 0 and 1
    R[:, d] = 0.0
    R[:, d + 1] = 1.0
    if np.any(regular):
        # numpy's polycompanion, reversed as polyroots does
        comp = np.zeros((int(np.sum(regular)), d, d))
        comp[:, np.arange(1, d), np.arange(d - 1)] = 1.0
        comp[:, :, -1] -= dQ[regular, :-1] / lead[regular, None]
        r = np.linalg.eigvals(comp[:, ::-1, ::-1])
        ok = (np.abs(r.imag) < 1e-9) & (r.real >= 0) & (r.real <= 1)
        R[np.flatnonzero(regular)[:, None], np.arange(d)] = np.where(ok, r.real, np.nan)
    for b in np.flatnonzero(~regular):
        r = P.polyroots(P.polyder(Q[b])) if np.any(Q[b, 1:]) else np.array([])
        r = r[(np.abs(r.imag) < 1e-9) & (r.real >= 0) & (r.real <= 1)].real
        R[b, :r.size] = r
    vals = np.zeros_like(R) + Q[:, -1:]                     # Horner, as polyval
    for i in range(2, Q.shape[1] + 1):
        vals = Q[:, -i:-i + 1] + vals * R
    vals = vals.reshape(len(orbits), k, 2, 3 * (d + 2))
    lo = np.minimum(sampled[..., 0], np.nanmin(vals[:, :, 0], axis=2))
    hi = np.maximum(sampled[..., 1], np.nanmax(vals[:, :, 1], axis=2))
    return np.sqrt(np.maximum(lo, 0.0)), np.sqrt(np.maximum(hi, 0.0))
