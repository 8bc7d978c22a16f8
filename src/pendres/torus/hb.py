"""Two-frequency harmonic balance: the residual and its analytic Jacobian by AFT.

Generic in the equations: an *equation set* (see :class:`Equations`) gives the
pointwise residual ``R(u, u', u'', theta)`` of a second-order system of ``nf``
fields and its partial derivatives with respect to ``u``, ``u'`` and ``u''``; this
module turns it into the harmonic-balance system of an invariant torus with base
frequencies ``omega`` (m = 1 or 2). Time derivatives along the flow are
``d/dt = omega . grad_theta``.

Unknowns
--------
The grid values of every field on the odd coarse grid ``N_1 x N_2`` (module
:mod:`pendres.torus.fourier`), i.e. the Fourier box ``|k_j| <= H_j``. A box rather
than the diamond ``|k_1| + |k_2| <= H``: the response is strongly anisotropic (a few
harmonics of px carry the spring, many harmonics of p2 carry a large swing, whose
sin/cos have Bessel-like spectra in k_2), and a box lets each direction be refined
on its own while keeping the grid/coefficient equivalence and separable operators.

Residual (Galerkin, alternating frequency-time)
-----------------------------------------------
The trigonometric interpolant of the unknowns and its derivatives are evaluated on
an oversampled odd grid ``M_j = 2 N_j + 1`` (by 1-D interpolation matrices, one per
direction and derivative order), the pointwise residual is evaluated there with the
equations' own (exact) trigonometry, and projected back onto the box. ``M_j >= 2
N_j - 1 = 4 H_j + 1`` makes the projection alias-free for every product of up to four
box functions (Lindblad et al., J. Sci. Comput. 91:65, 2022: a polynomial nonlinearity
of degree p needs ``M >= (p + 1) H + 1``); the equations of the pendulum are cubic in
(z, z', z'', phi', phi'') times sin/cos of phi, whose own spectrum beyond the box is
below the truncation tolerance on a converged torus. The projected residual is
returned as values on the coarse grid (the box's coordinates).

Collocation (``System(collocation=True)``, what the solver uses): the AFT grid is the
box's own grid, the projection the identity; the residual vanishes at the grid points
(the torus time-spectral method of He, Li and Ekici). Its aliasing error is of the size
of the spectrum beyond the box, which the solver bounds by the residual on a twice finer
grid; the Jacobian then has one dense separable term instead of six, and the grid is
half as fine in each direction.

Jacobian
--------
``J = P diag(dR/du^(d)) B_d`` with ``P = P_1 (x) P_2`` the projection and ``B_d``
the (separable) interpolation-derivative operators; assembled exactly, as a dense
matrix, by two contractions per separable factor (no finite differences). Cost
``O(nf^2 N_1^2 N_2^2 M_2)``: a few milliseconds for the usual boxes.

A one-frequency torus (a periodic orbit) is the case m = 1, carried as a second
direction of size one with frequency zero, so there is one code path.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .fourier import resample, wavenumbers


class Equations(Protocol):
    """The pointwise second-order equations ``R(u, u', u'', theta) = 0`` of ``nf`` fields.

    ``u, du, ddu`` have shape ``(nf, M_1, M_2)``; ``theta`` is the pair of angle grids
    ``(M_1, M_2)`` each. ``pointwise`` returns ``R (nf, M_1, M_2)`` and, with
    ``jacobian``, the partials ``P (3, nf, nf, M_1, M_2)``: ``P[d, a, b] = dR_a /
    d(u_b^(d))``. ``scale`` returns per equation the pointwise sum of the magnitudes of
    its terms ``(nf, M_1, M_2)`` (the yardstick of a relative residual).
    ``parameter_partials`` returns ``dR/ds (S, nf, M_1, M_2)`` for the S scalars of
    :attr:`scalars` (names), used for the derivative along a continuation parameter.
    """

    nf: int
    scalars: tuple

    def pointwise(self, u, du, ddu, theta, jacobian: bool = False): ...

    def scale(self, u, du, ddu, theta): ...

    def parameter_partials(self, u, du, ddu, theta): ...


def _interp_matrices(n: int, m: int, orders=(0, 1, 2)) -> list[np.ndarray]:
    """``E^(a)`` (m, n): the a-th angle derivative of the trigonometric interpolant of the
    values on the odd grid of n points, at the m points of the odd grid of size m."""
    k = wavenumbers(n).astype(float)
    src = 2 * np.pi * np.arange(n) / n
    dst = 2 * np.pi * np.arange(m) / m
    # sum_k (ik)^a e^{ik (dst_i - src_j)} as the product of e^{ik dst_i} and e^{-ik src_j}
    to = np.exp(1j * np.outer(dst, k))             # (m, n): wavenumbers to the target points
    back = np.exp(-1j * np.outer(k, src))          # (n, n): source values to wavenumbers
    return [np.ascontiguousarray(((to * (1j * k) ** a) @ back).real / n) for a in orders]


@dataclass(frozen=True)
class Grid:
    """The operators of one box: shape ``(N_1, N_2)``, AFT grid ``(M_1, M_2)``.

    ``E[j][a]`` (M_j, N_j) interpolation/derivative matrices, ``P[j]`` (N_j, M_j) the
    projection back onto the box (as values on the coarse grid), ``theta`` the AFT
    grid's angles. A direction of size 1 is a frozen one (m = 1).
    """

    shape: tuple
    fine: tuple
    E: tuple
    P: tuple
    theta: tuple

    @classmethod
    def build(cls, shape, oversample=None) -> "Grid":
        shape = tuple(int(n) for n in shape)
        fine = tuple(oversample) if oversample is not None else tuple(1 if n == 1 else 2 * n + 1
                                                                      for n in shape)
        E, P = [], []
        for n, m in zip(shape, fine):
            mats = _interp_matrices(n, m)
            E.append(tuple(mats))
            P.append(np.ascontiguousarray(mats[0].T * (n / m)))
        angles = [2 * np.pi * np.arange(m) / m for m in fine]
        theta = tuple(np.meshgrid(*angles, indexing="ij"))
        return cls(shape, fine, tuple(E), tuple(P), theta)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))


_GRIDS: dict = {}


def grid(shape, oversample=None) -> Grid:
    """The operators of a box (and AFT grid), built once per shape: they depend on it only."""
    key = (tuple(int(n) for n in shape), None if oversample is None else tuple(oversample))
    if key not in _GRIDS:
        if len(_GRIDS) > 64:        # bounded: the boxes of one run are few
            _GRIDS.clear()
        _GRIDS[key] = Grid.build(*key)
    return _GRIDS[key]


def _two(a, b, X):
    """``a X b^T`` over the last two axes: (M1, N1) (..., N1, N2) (M2, N2) -> (..., M1, M2)."""
    return np.matmul(np.matmul(a, X), b.T)


def fields_on_fine(g: Grid, X, omega):
    """u, u', u'' on the AFT grid and the angle derivatives (for parameter derivatives).

    ``X (nf, N1, N2)``, ``omega (2,)`` (second 0 for m = 1). Returns
    ``(u, du, ddu, d)`` with ``d[(a1, a2)]`` the mixed angle derivatives of orders up to 2.
    """
    (E1, E2) = g.E
    w1, w2 = float(omega[0]), float(omega[1])
    if g.fine == g.shape:
        # collocation: E^(0) is the identity, so that each derivative is one product
        X = np.asarray(X, float)
        d = {(0, 0): X, (1, 0): np.matmul(E1[1], X), (2, 0): np.matmul(E1[2], X)}
        if g.shape[1] > 1:
            d[(0, 1)] = np.matmul(X, E2[1].T)
            d[(1, 1)] = np.matmul(d[(1, 0)], E2[1].T)
            d[(0, 2)] = np.matmul(X, E2[2].T)
    else:
        # E1^(a) X E2^(b)T for the six (a, b) needed: theta_1's three matrices stacked on X
        # first (one product), then theta_2's on the rows that need each (three)
        M1 = E1[0].shape[0]
        L = np.matmul(np.concatenate(E1, axis=0), X)            # (nf, 3 M1, N2)
        R0 = np.matmul(L, E2[0].T)
        d = {(0, 0): R0[:, :M1], (1, 0): R0[:, M1:2 * M1], (2, 0): R0[:, 2 * M1:]}
        if g.shape[1] > 1:
            R1 = np.matmul(L[:, :2 * M1], E2[1].T)
            d[(0, 1)] = R1[:, :M1]
            d[(1, 1)] = R1[:, M1:]
            d[(0, 2)] = np.matmul(L[:, :M1], E2[2].T)
    if g.shape[1] == 1:
        z = np.zeros_like(d[(0, 0)])
        d[(0, 1)] = d[(1, 1)] = d[(0, 2)] = z
    du = w1 * d[(1, 0)] + w2 * d[(0, 1)]
    ddu = w1 * w1 * d[(2, 0)] + 2 * w1 * w2 * d[(1, 1)] + w2 * w2 * d[(0, 2)]
    return d[(0, 0)], du, ddu, d


def project(g: Grid, R):
    """Galerkin projection of fine-grid values ``R (..., M1, M2)`` onto the box (coarse values;
    the identity under collocation)."""
    if g.fine == g.shape:
        return R
    return _two(g.P[0], g.P[1], R)


class System:
    """The harmonic-balance system of one equation set on one box, at fixed frequencies.

    ``residual(X)`` (nf, N1, N2) -> same shape; ``jacobian(X)`` -> (n, n) with
    ``n = nf N1 N2`` in C order of ``X``; ``omega`` (2,).
    """

    def __init__(self, equations, shape, omega, collocation: bool = False, g: Grid | None = None):
        """``g``: the box's operators when the caller holds them (``grid(shape, shape if
        collocation else None)``; a continuation makes a System per residual)."""
        self.eq = equations
        self.g = g if g is not None else grid(shape, tuple(shape) if collocation else None)
        om = np.zeros(2)
        om[:np.size(omega)] = np.asarray(omega, float)
        self.omega = om
        self.nf = equations.nf

    @property
    def n(self) -> int:
        return self.nf * self.g.size

    def fine(self, X):
        return fields_on_fine(self.g, np.asarray(X, float).reshape((self.nf,) + self.g.shape),
                              self.omega)

    def residual(self, X) -> np.ndarray:
        u, du, ddu, _ = self.fine(X)
        R = self.eq.pointwise(u, du, ddu, self.g.theta)
        return project(self.g, R)

    def residual_and_jacobian(self, X):
        u, du, ddu, _ = self.fine(X)
        R, Pd = self.eq.pointwise(u, du, ddu, self.g.theta, jacobian=True)
        return project(self.g, R), self._assemble(Pd)

    def jacobian(self, X) -> np.ndarray:
        return self.residual_and_jacobian(X)[1]

    def _partials(self, X):
        u, du, ddu, d = self.fine(X)
        R, Pd = self.eq.pointwise(u, du, ddu, self.g.theta, jacobian=True)
        return u, du, ddu, d, Pd

    def extended_jacobian(self, X, dscalars, domega) -> np.ndarray:
        """``[dr/dX, dr/dlambda]`` (n, n + 1) from one evaluation of the partials."""
        fine = self._partials(X)
        J = self._assemble(fine[4])
        col = self.parameter_derivative(X, dscalars, domega, fine).reshape(-1)
        return np.hstack([J, col[:, None]])

    def _assemble(self, Pd):
        """Dense ``J`` from the partials ``Pd (3, nf, nf, M1, M2)`` (module doc)."""
        g = self.g
        if g.fine == g.shape:
            return self._assemble_collocation(Pd)
        (E1, E2), (P1, P2) = g.E, g.P
        w1, w2 = self.omega
        nf, (N1, N2) = self.nf, g.shape
        # the separable factors (order in theta_1, order in theta_2) -> weight G (nf, nf, M1, M2)
        by_second = {0: [(0, Pd[0]), (1, w1 * Pd[1]), (2, w1 * w1 * Pd[2])]}
        if N2 > 1:
            by_second[1] = [(0, w2 * Pd[1]), (1, 2 * w1 * w2 * Pd[2])]
            by_second[2] = [(0, w2 * w2 * Pd[2])]
        J = np.zeros((nf, N1, N2, nf, N1, N2))
        for b, terms in by_second.items():
            # T[a, c, i1, j1, M2] = sum_m1 P1[i1, m1] G[a, c, m1, m2] E1^(order)[m1, j1]
            T = sum(np.einsum("im,acmq,mj->acijq", P1, G, E1[o], optimize=True) for o, G in terms)
            # J[a, i1, i2, c, j1, j2] += sum_m2 P2[i2, m2] T[a, c, i1, j1, m2] E2^(b)[m2, j2]
            K = np.matmul(T[..., None, :] * P2, E2[b])          # (a, c, i1, j1, i2, j2)
            J += K.transpose(0, 2, 4, 1, 3, 5)
        return J.reshape(self.n, self.n)

    def _assemble_collocation(self, Pd):
        """``J`` when the AFT grid is the box's own (collocation: P = E^(0) = I), so that
        only the mixed term (first order in both angles) is dense; the others are
        diagonal in one direction or in both."""
        g = self.g
        (E1, E2) = g.E
        w1, w2 = self.omega
        nf, (N1, N2) = self.nf, g.shape
        I1, I2 = np.arange(N1), np.arange(N2)
        J = np.zeros((nf, N1, N2, nf, N1, N2))
        # (0, 0): diagonal in both directions
        J[:, I1[:, None], I2[None, :], :, I1[:, None], I2[None, :]] += Pd[0].transpose(2, 3, 0, 1)
        # (1, 0) + (2, 0): dense in theta_1, diagonal in theta_2
        C = (np.einsum("acij,ik->jaick", w1 * Pd[1], E1[1])
             + np.einsum("acij,ik->jaick", w1 * w1 * Pd[2], E1[2]))
        J[:, :, I2, :, :, I2] += C
        if N2 > 1:
            D = (np.einsum("acij,jl->iajcl", w2 * Pd[1], E2[1])
                 + np.einsum("acij,jl->iajcl", w2 * w2 * Pd[2], E2[2]))
            J[:, I1, :, :, I1, :] += D
            J += np.einsum("acij,ik,jl->aijckl", 2 * w1 * w2 * Pd[2], E1[1], E2[1], optimize=True)
        return J.reshape(self.n, self.n)

    def linearisation(self, X, dscalars, domega):
        """``(V, v_lambda) -> dr/dX V + dr/dlambda v_lambda`` at ``X`` (the extended Jacobian's
        product with a vector, ``V (nf, N1, N2)``): the same partials as
        :meth:`extended_jacobian`, evaluated once, without assembling the matrix (a product
        costs about a residual evaluation)."""
        fine = self._partials(X)
        Pd = fine[4]
        col = self.parameter_derivative(X, dscalars, domega, fine)

        def apply(V, v_lambda: float) -> np.ndarray:
            v, dv, ddv, _ = self.fine(V)
            dR = (np.einsum("abmq,bmq->amq", Pd[0], v) + np.einsum("abmq,bmq->amq", Pd[1], dv)
                  + np.einsum("abmq,bmq->amq", Pd[2], ddv))
            return project(self.g, dR) + float(v_lambda) * col

        return apply

    def parameter_derivative(self, X, dscalars, domega, _fine=None) -> np.ndarray:
        """d residual / d lambda for scalars and frequencies moving at rates ``dscalars`` (S,)
        and ``domega`` (2,) (the grid values held): the continuation's last column."""
        u, du, ddu, d, Pd = _fine if _fine is not None else self._partials(X)
        dR = np.tensordot(np.asarray(dscalars, float), self.eq.parameter_partials(u, du, ddu, self.g.theta),
                          axes=(0, 0))
        w1, w2 = self.omega
        v1, v2 = float(domega[0]), float(domega[1])
        ddu_l = v1 * d[(1, 0)] + v2 * d[(0, 1)]
        dddu_l = 2 * w1 * v1 * d[(2, 0)] + 2 * (v1 * w2 + w1 * v2) * d[(1, 1)] + 2 * w2 * v2 * d[(0, 2)]
        dR = dR + np.einsum("abmq,bmq->amq", Pd[1], ddu_l) + np.einsum("abmq,bmq->amq", Pd[2], dddu_l)
        return project(self.g, dR)

    def pointwise_residual(self, X, refine: int = 2):
        """max |R| / max(scale) per equation, on a grid ``refine`` times finer than the AFT
        grid (an independent check of the truncation: the box's residual there is not
        projected away)."""
        shape = self.g.shape
        fine = tuple(1 if n == 1 else refine * m + 1 for n, m in zip(shape, self.g.fine))
        g = grid(shape, fine)
        u, du, ddu, _ = fields_on_fine(g, np.asarray(X, float).reshape((self.nf,) + shape), self.omega)
        if hasattr(self.eq, "pointwise_and_scale"):     # the two from one trigonometry
            R, S = self.eq.pointwise_and_scale(u, du, ddu, g.theta)
        else:
            R = self.eq.pointwise(u, du, ddu, g.theta)
            S = self.eq.scale(u, du, ddu, g.theta)
        top = np.max(np.abs(S).reshape(self.nf, -1), axis=1)
        res = np.max(np.abs(R).reshape(self.nf, -1), axis=1)
        return np.where(top > 0, res / np.where(top > 0, top, 1.0), res)


def ring(X, m_shape=None, depth: int = 0) -> np.ndarray:
    """Truncation estimate per direction: the largest |c_k| with ``|k_j| = H_j - depth``
    relative to the largest |c_k| of the same field, maximised over the fields; ``(2,)``
    (0 for a frozen direction). ``X (nf, N1, N2)``."""
    c = np.abs(np.fft.fft2(X, axes=(-2, -1))) / (X.shape[-1] * X.shape[-2])
    top = c.reshape(c.shape[0], -1).max(axis=1)
    out = np.zeros(2)
    for j, n in enumerate(X.shape[1:]):
        if n == 1:
            continue
        h = (n - 1) // 2 - depth
        if h < 1:
            out[j] = 1.0
            continue
        edge = np.take(c, [h, n - h], axis=j + 1)     # wavenumbers +h and -h (FFT order)
        e = edge.reshape(c.shape[0], -1).max(axis=1)
        rel = np.where(top > 0, e / np.where(top > 0, top, 1.0), 0.0)
        out[j] = float(rel.max())
    return out


def needed_box(X, tol: float) -> np.ndarray:
    """Per direction the box at which the outer ring would fall below ``tol``, extrapolated
    from the decay of the last two rings (inf where the spectrum does not decay); ``(2,)``."""
    H = np.array([(n - 1) // 2 for n in X.shape[1:]], float)
    r0, r1 = ring(X), ring(X, depth=2)
    out = H.copy()
    for j in range(2):
        if X.shape[1 + j] == 1 or r0[j] < tol:
            continue
        rho = (r0[j] / r1[j]) ** 0.5 if r1[j] > 0 else 0.0     # decay per harmonic
        out[j] = np.inf if rho >= 0.99 else H[j] + np.ceil(np.log(tol / r0[j]) / np.log(rho))
    return out


def resample_grid(X, shape) -> np.ndarray:
    """Grid values ``X (nf, N1, N2)`` on another odd box ``shape`` (zero padding or truncation)."""
    if tuple(X.shape[1:]) == tuple(shape):
        return X
    return resample(X, 2, tuple(shape))
