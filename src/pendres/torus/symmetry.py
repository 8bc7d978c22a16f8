"""The half-shift symmetry of (13)-(14) and the harmonic balance in its invariant subspace.

Shifting one torus angle by pi and reversing the swing, ``theta_j -> theta_j + pi``,
``phi -> -phi``, maps solutions of (13)-(14) onto solutions when the support motion's
lattice vector ``k_x`` has an even j-th entry (its cosine is unchanged) and the moment's
``k_2`` an odd one (its cosine changes sign, as eq. (14), odd in phi, does): (13) is even
in phi, (14) odd. On the primary scenes with both excitations that is ``theta_2`` (the
swing forcing at p2); on the internal-1:2 scenes (``omega = px / 2``, ``k_x = 2``) the
only angle. The tori fixed by it,

    z(theta + pi e_j) = z(theta),   phi(theta + pi e_j) = -phi(theta),

have z on the even and phi on the odd harmonics ``k_j`` only: every seed pendres uses
(the slow flow's first-order motion, the forced response) lies in that subspace, and so
do the branches continued from them until a symmetry-breaking bifurcation. Solving there
takes half the unknowns (an eighth of the dense factorisation): :class:`HalfShift` maps
grid values ``X (2, N1, N2)`` to coordinates ``y`` on an orthonormal real Fourier basis
of the subspace (``restrict``, ``lift``) and the harmonic balance's residual and Jacobian
with them (``Q^T R(Q y)``, ``Q^T J Q``: a Galerkin projection of the collocation
residual onto the subspace's harmonics; on the odd grid the collocation equations are
equivariant only up to aliasing, so the subspace's torus and the full collocation's
differ by the size of the truncated tail, which the residual check on the twice finer
grid bounds).

The complementary (antisymmetric) block of the Jacobian, ``Q_perp^T J Q_perp``, is the
linearisation in the directions that break the symmetry: its determinant changes sign
where a symmetric branch meets a symmetry-breaking branch point (:meth:`HalfShift.
antisymmetric`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

#: A torus counts as symmetric when its antisymmetric part is below this (relative, max norm).
SYMMETRIC = 1e-7


@lru_cache(maxsize=64)
def _basis(n: int, parity: int) -> np.ndarray:
    """Orthonormal real basis (n, d) of the grid values of trigonometric polynomials of the
    odd grid of n points whose wavenumbers have the given parity (0 even, 1 odd)."""
    theta = 2 * np.pi * np.arange(n) / n
    cols = []
    for k in range((n - 1) // 2 + 1):
        if k % 2 != parity:
            continue
        if k == 0:
            cols.append(np.full(n, 1.0 / np.sqrt(n)))
            continue
        cols.append(np.cos(k * theta) * np.sqrt(2.0 / n))
        cols.append(np.sin(k * theta) * np.sqrt(2.0 / n))
    out = np.array(cols).T if cols else np.zeros((n, 0))
    out.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def _derivative(n: int, parity: int):
    """The angle derivative on the basis of :func:`_basis`: ``E^(1) Q = Q[:, perm] * sgn`` and
    ``E^(2) Q = -Q * ksq`` (each pair cos k, sin k maps to -k sin k, k cos k; exact on the odd
    grid). Returns (perm, sgn, ksq), each (d,)."""
    perm, sgn, ksq = [], [], []
    for k in range((n - 1) // 2 + 1):
        if k % 2 != parity:
            continue
        c = len(perm)
        if k == 0:
            perm.append(c)
            sgn.append(0.0)
            ksq.append(0.0)
            continue
        perm += [c + 1, c]              # column c (cos) is -k times sin's, column c+1 k times cos's
        sgn += [-float(k), float(k)]
        ksq += [float(k * k)] * 2
    out = tuple(np.array(v) for v in (perm, sgn, ksq))
    for v in out:
        v.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def _pair(n: int, pa: int, pc: int) -> np.ndarray:
    """``W (n, d_a d_c)``: ``W[m, (p, q)] = Q_a[m, p] Q_c[m, q]`` for the bases of parities
    ``pa``, ``pc`` (so that ``G @ W`` is ``Q_a^T diag(G) Q_c`` for every row of G)."""
    Qa, Qc = _basis(n, pa), _basis(n, pc)
    out = (Qa[:, :, None] * Qc[:, None, :]).reshape(n, -1)
    out.setflags(write=False)
    return out


def _parity_ok(k, axis, want) -> bool:
    return k is None or int(k[axis]) % 2 == want


def half_shift(fr) -> "HalfShift | None":
    """The half-shift symmetry of frame ``fr`` (module doc), or None when it has none."""
    for axis in range(fr.m):
        if _parity_ok(fr.kx, axis, 0) and _parity_ok(fr.k2, axis, 1):
            return HalfShift(axis)
    return None


class HalfShift:
    """``theta_axis -> theta_axis + pi``, ``phi -> -phi`` on grid values ``(2, N1, N2)``.

    Coordinates ``y``: z's coefficients on the even basis of ``axis`` then phi's on the odd
    one (the other grid direction kept as values), flattened; ``y`` of size ``N1 N2``.
    """

    def __init__(self, axis: int):
        self.axis = int(axis)

    def __repr__(self) -> str:
        return f"HalfShift(axis={self.axis})"

    # -- bases -------------------------------------------------------------------------
    def bases(self, shape, anti: bool = False):
        """The 1-D bases ``(Q_z, Q_phi)`` along the axis for grid ``shape (N1, N2)``; with
        ``anti`` those of the complementary subspace (z odd, phi even)."""
        n = shape[self.axis]
        return (_basis(n, 1), _basis(n, 0)) if anti else (_basis(n, 0), _basis(n, 1))

    def _apply(self, A, Q, transpose: bool):
        """Contract the axis of ``A (N1, N2)`` with ``Q (n, d)`` (or Q^T)."""
        if self.axis == A.ndim - 1:          # the usual case: no axes to move
            return A @ (Q if transpose else Q.T)
        A = np.moveaxis(A, self.axis, -1)
        out = A @ (Q if transpose else Q.T)
        return np.moveaxis(out, -1, self.axis)

    def restrict(self, X, anti: bool = False) -> np.ndarray:
        """Coordinates of the grid values ``X (2, N1, N2)`` (their projection onto the
        subspace): flat (N1 N2,)."""
        X = np.asarray(X, float)
        Q = self.bases(X.shape[1:], anti)
        return np.concatenate([self._apply(X[c], Q[c], True).reshape(-1) for c in range(2)])

    def sizes(self, shape, anti: bool = False):
        Q = self.bases(shape, anti)
        other = shape[1 - self.axis]
        return tuple(other * q.shape[1] for q in Q)

    def lift(self, y, shape, anti: bool = False) -> np.ndarray:
        """Grid values ``(2, N1, N2)`` of the coordinates ``y``."""
        shape = tuple(shape)
        Q = self.bases(shape, anti)
        other = shape[1 - self.axis]
        nz = other * Q[0].shape[1]
        out = np.empty((2,) + shape)
        for c, part in enumerate((y[:nz], y[nz:])):
            d = Q[c].shape[1]
            A = part.reshape((other, d) if self.axis == 1 else (d, other))
            out[c] = self._apply(A, Q[c], False)
        return out

    def asymmetry(self, X) -> float:
        """max |X - its projection onto the subspace| / max |X|."""
        X = np.asarray(X, float)
        P = self.lift(self.restrict(X), X.shape[1:])
        top = float(np.max(np.abs(X)))
        return float(np.max(np.abs(X - P))) / top if top > 0 else 0.0

    # -- operators ---------------------------------------------------------------------
    def reduce(self, J, shape, anti: bool = False) -> np.ndarray:
        """``Q^T J Q`` of a dense Jacobian ``J (n, n)`` in C order of ``(2, N1, N2)``."""
        shape = tuple(shape)
        N1, N2 = shape
        Q = self.bases(shape, anti)
        J6 = J.reshape(2, N1, N2, 2, N1, N2)
        rows = []
        for a in range(2):
            row = []
            for c in range(2):
                B = J6[a, :, :, c, :, :]
                if self.axis == 1:      # B[i1, p, j1, q] -> sum Q_a[p, r] B Q_c[q, s]
                    T = B @ Q[c]                                        # (N1, N2, N1, dc)
                    T = np.moveaxis(T, 1, -1) @ Q[a]                    # (N1, N1, dc, da)
                    row.append(T.transpose(0, 3, 1, 2).reshape(N1 * Q[a].shape[1], -1))
                else:                   # B[p, i2, q, j2]
                    T = np.tensordot(Q[a], B, axes=([0], [0]))         # (da, N2, N1, N2)
                    T = np.tensordot(T, Q[c], axes=([2], [0]))         # (da, N2, N2, dc)
                    row.append(T.transpose(0, 1, 3, 2).reshape(Q[a].shape[1] * N2, -1))
            rows.append(row)
        return np.block(rows)

    def collocation_jacobian(self, g, omega, Pd, into=None) -> np.ndarray:
        """``Q^T J Q`` of the collocation Jacobian assembled in the subspace directly, from the
        partials ``Pd (3, 2, 2, N1, N2)`` on the box's own grid ``g`` (``hb.System``'s
        collocation form; the symmetry along theta_2, ``axis`` 1).

        Every term of J is ``G(theta) K_1 (x) K_2`` with ``K_j`` the identity or a derivative
        matrix along theta_j (:meth:`pendres.torus.hb.System._assemble_collocation`); in the
        subspace it is ``K_1[i1, j1] (Q_a^T diag(G[i1, :]) K_2 Q_c)``: a small matrix per
        row of theta_1, never the full J (a few per cent of the cost of J and its reduction).
        ``into``: an (n, n) array (a view, e.g. the first columns of the extended Jacobian) to
        write J into.
        """
        (E1, _) = g.E
        w1, w2 = float(omega[0]), float(omega[1])
        N1, N2 = g.shape
        parity = (0, 1)                 # z on the even basis, phi on the odd one
        d = [_basis(N2, q).shape[1] for q in parity]
        offs = [0, N1 * d[0], N1 * (d[0] + d[1])]
        J = np.empty((offs[2], offs[2])) if into is None else into
        # theta_1's derivative matrices side by side: B[i1, j1, k] = E1^(k)[i1, j1], k = 1, 2
        B = np.ascontiguousarray(np.stack([E1[1], E1[2]], axis=-1))
        rows = np.arange(N1)
        for a in range(2):
            for c in range(2):
                da, dc = d[a], d[c]
                # Q_a^T diag(G[i1]) Q_c for the three partials G at once: one product with
                # W[m, p, q] = Q_a[m, p] Q_c[m, q]
                W = _pair(N2, parity[a], parity[c])
                M0, M1, M2 = np.matmul(Pd[:, a, c].reshape(3 * N1, N2), W).reshape(3, N1, da, dc)
                # theta_2's derivatives on the right: E2^(1) Q_c = Q_c D, E2^(2) Q_c = Q_c D^2
                perm, sgn, ksq = _derivative(N2, parity[c])
                M1D, M2D = M1[..., perm] * sgn, M2[..., perm] * sgn
                # by the theta_1 factor K_1: identity, E1^(1), E1^(2)
                K0 = M0 + w2 * M1D - (w2 * w2) * (M2 * ksq)
                K1 = w1 * M1 + (2 * w1 * w2) * M2D
                K2 = (w1 * w1) * M2
                # out[i1, :, j1, :] = delta_{i1 j1} K0[i1] + sum_k E1^(k)[i1, j1] Kk[i1]: the
                # sum over k as one batched product (N1, N1, 2) (N1, 2, da dc), laid out
                # (i1, j1, p, q), so that its copy into the block, viewed as (i1, p, j1, q),
                # moves rows of dc contiguous values
                A = np.stack([K1, K2], axis=1).reshape(N1, 2, da * dc)
                R = np.matmul(B, A).reshape(N1, N1, da, dc)
                V = J[offs[a]:offs[a + 1], offs[c]:offs[c + 1]].reshape(N1, da, N1, dc)
                V[...] = R.transpose(0, 2, 1, 3)
                V[rows, :, rows, :] += K0
        return J

    def antisymmetric(self, J, shape) -> np.ndarray:
        """The block of ``J`` on the complementary subspace (module doc)."""
        return self.reduce(J, shape, anti=True)


class _Direct:
    """The collocation fields of subspace coordinates without their grid values first
    (symmetry along theta_2, ``axis`` 1): per field ``u = A Q^T`` and its theta_2 derivatives
    ``A (E2^(k) Q)^T`` in one product, the theta_1 derivatives by E1 on those, the residual
    restricted by ``R Q``. The same operators as lift, ``hb.fields_on_fine`` and restrict,
    in four products instead of a dozen and without grid values in between (the corrector's
    iterations evaluate a residual or a Jacobian product each)."""

    def __init__(self, g, sym: HalfShift):
        E1, E2 = g.E
        Q = sym.bases(g.shape)
        self.N1, self.N2 = g.shape
        self.d = tuple(q.shape[1] for q in Q)
        self.nz = self.N1 * self.d[0]
        self.Q = tuple(np.ascontiguousarray(q) for q in Q)
        # (d_c, 3 N2): the basis and its first and second theta_2 derivatives, side by side
        self.right = tuple(np.ascontiguousarray(np.concatenate([q.T, (E2[1] @ q).T, (E2[2] @ q).T],
                                                               axis=1)) for q in Q)
        self.left = np.ascontiguousarray(np.concatenate([E1[1], E1[2]], axis=0))    # (2 N1, N1)

    def fields(self, y, omega, derivatives: bool = False):
        """``U (3, 2, N1, N2)``: u, u', u'' of the coordinates ``y`` at frequencies ``omega``;
        with ``derivatives`` also the angle derivatives (hb.fields_on_fine's ``d``)."""
        N1, N2 = self.N1, self.N2
        P = np.empty((2, N1, 3 * N2))
        np.matmul(y[:self.nz].reshape(N1, self.d[0]), self.right[0], out=P[0])
        np.matmul(y[self.nz:].reshape(N1, self.d[1]), self.right[1], out=P[1])
        D = np.matmul(self.left, P[:, :, :2 * N2])          # (2, 2 N1, 2 N2)
        d10, d11, d20 = D[:, :N1, :N2], D[:, :N1, N2:], D[:, N1:, :N2]
        d01, d02 = P[:, :, N2:2 * N2], P[:, :, 2 * N2:]
        w1, w2 = float(omega[0]), float(omega[1])
        U = np.empty((3, 2, N1, N2))
        U[0] = P[:, :, :N2]
        np.multiply(d10, w1, out=U[1])
        U[1] += w2 * d01
        np.multiply(d20, w1 * w1, out=U[2])
        U[2] += 2 * w1 * w2 * d11
        U[2] += w2 * w2 * d02
        if not derivatives:
            return U
        return U, {(0, 0): U[0], (1, 0): d10, (2, 0): d20, (0, 1): d01, (1, 1): d11, (0, 2): d02}

    def restrict(self, R) -> np.ndarray:
        """Coordinates of grid values ``R (2, N1, N2)`` (HalfShift.restrict)."""
        out = np.empty(self.nz + self.N1 * self.d[1])
        np.matmul(R[0], self.Q[0], out=out[:self.nz].reshape(self.N1, self.d[0]))
        np.matmul(R[1], self.Q[1], out=out[self.nz:].reshape(self.N1, self.d[1]))
        return out


_DIRECT: dict = {}


def _direct_ops(g, sym: HalfShift) -> _Direct:
    """The :class:`_Direct` operators of a box (built once per shape)."""
    key = (tuple(g.shape), sym.axis)
    ops = _DIRECT.get(key)
    if ops is None:
        if len(_DIRECT) > 64:       # bounded: the boxes of one run are few
            _DIRECT.clear()
        ops = _DIRECT[key] = _Direct(g, sym)
    return ops


class Reduced:
    """A :class:`pendres.torus.hb.System` seen in the coordinates of ``sym`` (same methods
    on flat coordinate vectors; ``n`` their size)."""

    def __init__(self, system, sym: HalfShift):
        self.system, self.sym = system, sym
        self.shape = tuple(system.g.shape)
        # residuals and Jacobian products straight from the coordinates (:class:`_Direct`)
        self._ops = (_direct_ops(system.g, sym) if self._direct and self.shape[1] > 1 else None)

    @property
    def n(self) -> int:
        return int(np.prod(self.shape))

    @property
    def g(self):
        return self.system.g

    def lift(self, y) -> np.ndarray:
        return self.sym.lift(np.asarray(y, float), self.shape)

    def restrict(self, X) -> np.ndarray:
        return self.sym.restrict(np.asarray(X, float).reshape((2,) + self.shape))

    def residual(self, y) -> np.ndarray:
        ops = self._ops
        if ops is not None:
            U = ops.fields(np.asarray(y, float), self.system.omega)
            return ops.restrict(self.system.eq.pointwise(U[0], U[1], U[2], self.system.g.theta))
        return self.restrict(self.system.residual(self.lift(y)))

    @property
    def _direct(self) -> bool:
        """The reduced Jacobian assembled directly (collocation, symmetry along theta_2)."""
        return self.sym.axis == 1 and self.system.g.fine == self.system.g.shape

    def residual_and_jacobian(self, y):
        X = self.lift(y)
        if self._direct:
            u, du, ddu, _ = self.system.fine(X)
            R, Pd = self.system.eq.pointwise(u, du, ddu, self.system.g.theta, jacobian=True)
            return (self.restrict(R),
                    self.sym.collocation_jacobian(self.system.g, self.system.omega, Pd))
        R, J = self.system.residual_and_jacobian(X)
        return self.restrict(R), self.sym.reduce(J, self.shape)

    def jacobian(self, y) -> np.ndarray:
        return self.residual_and_jacobian(y)[1]

    def linearisation(self, y, dscalars, domega):
        """``(v, v_lambda) -> `` the extended Jacobian's product in these coordinates
        (:meth:`pendres.torus.hb.System.linearisation`; the subspace is invariant under it)."""
        ops = self._ops
        if ops is None:
            apply = self.system.linearisation(self.lift(y), dscalars, domega)
            return lambda v, v_lambda: self.restrict(apply(self.lift(v), v_lambda))
        system, omega = self.system, self.system.omega.copy()
        U, d = ops.fields(np.asarray(y, float), omega, derivatives=True)
        _, Pd = system.eq.pointwise(U[0], U[1], U[2], system.g.theta, jacobian=True)
        col = ops.restrict(system.parameter_derivative(None, dscalars, domega, (U[0], U[1], U[2], d, Pd)))

        def apply(v, v_lambda: float) -> np.ndarray:
            # sum over the derivative order and the field of Pd[order, a, b] v_b^(order)
            V = ops.fields(np.asarray(v, float), omega)
            return ops.restrict(np.einsum("dabmq,dbmq->amq", Pd, V)) + float(v_lambda) * col

        return apply

    def extended_jacobian(self, y, dscalars, domega) -> np.ndarray:
        X = self.lift(y)
        if self._direct:
            fine = self.system._partials(X)
            # in Fortran order: the order the kept factor's LAPACK takes it in (its scaled
            # single-precision copy is then one contiguous pass)
            E = np.empty((self.n, self.n + 1), order="F")
            self.sym.collocation_jacobian(self.system.g, self.system.omega, fine[4], into=E[:, :-1])
            E[:, -1] = self.restrict(self.system.parameter_derivative(X, dscalars, domega, fine))
            return E
        E = self.system.extended_jacobian(X, dscalars, domega)
        return np.hstack([self.sym.reduce(E[:, :-1], self.shape), self.restrict(E[:, -1])[:, None]])
