"""Stability of an invariant torus of the full equations (13)-(14).

A torus ``U(theta)``, ``theta = omega t`` (:class:`~pendres.torus.fourier.Torus`), is
stable when every solution of the linearised equations along it,

    y' = A(theta) y,   A = d(dy/dt)/dy of (13)-(14) on the torus (``ode.jacobian_at``),
    theta' = omega,                                                               (V)

decays. Two independent answers:

Hill spectrum (:func:`floquet`)
    A solution ``y = exp(lambda t) v(omega t)`` of (V) with ``v`` on the torus solves
    ``(A(theta) - omega . grad_theta) v = lambda v``. On the torus grid (collocation:
    ``A`` pointwise, ``omega . grad`` the spectral derivative) that is a dense real
    eigenproblem of size ``4 N_1 ... N_m``. Its eigenvalues come in families
    ``lambda_i + i k . omega`` (``v exp(i k . theta)`` is an eigenvector too), one per
    Floquet exponent, all with the real part of the exponent; the truncation spoils the
    members whose eigenvectors reach the edge of the Fourier box. From each family the
    member whose eigenvector has its spectral centre of mass nearest the central harmonic
    is kept (greedy over all eigenvalues, in order of that distance, skipping members
    of a family already picked: same real part and imaginary parts differing by a
    lattice frequency ``k . omega``). For the periodic case this is the selection of
    Lazarus & Thomas (2010); the forced system is not autonomous, so no zero exponent is
    forced and all four exponents are selected. Two checks come with the answer: the
    share of each selected eigenvector on the outermost harmonic ring (``tail``; large
    means unresolved, refine the grid), and Liouville's identity: the four real parts
    sum to the torus average of trace A (``trace_defect``).

Lyapunov exponents (:func:`lyapunov`)
    (V) integrated along the torus in time with the one Runge-Kutta core
    (:func:`pendres.integrate.make_stepper`): a 4 x 4 fundamental matrix, the torus
    evaluated from its Fourier coefficients inside the compiled right-hand side, QR
    re-orthonormalisation after every ``interval``; the exponents are the slopes of the
    accumulated ``log |R_ii|`` (least squares after a transient). For the reducible
    linear systems of a smooth torus they are the real parts of the Floquet exponents
    (each of a complex pair twice).

The cheaper variant (:func:`floquet` with ``method="map"``)
    The fundamental matrices of (V) over one period ``T_1 = 2 pi / omega_1`` from the
    angles ``(0, theta_2)`` of an odd grid (fixed-step RK4 on the torus's Fourier series,
    :func:`period_map`) turn the problem into ``Phi(theta_2) v(theta_2) = mu v(theta_2 +
    omega_2 T_1)``: a Hill problem in theta_2 alone, of size ``4 N_2`` instead of
    ``4 N_1 N_2``, exact along theta_1, selected the same way; ``lambda = log(mu) / T_1``.
    For one base frequency it is the monodromy matrix itself.

Along a branch, :func:`classify_change` labels a change of stability between two
neighbouring points: ``fold`` (a real exponent through zero), ``torus`` (a complex
pair: Neimark-Sacker, the birth of a modulated response), ``period-doubling`` (an exponent
with imaginary part half a lattice frequency: period doubling of the torus); the branch
tells a fold from a branch point (:func:`pendres.torus.branch.stability_along`).

Cost of :func:`floquet`: a dense eigenproblem of ``n = 4 G`` with eigenvectors (G the
points of the Hill grid), ~ n^3. By default (``grid="auto"``, :func:`auto_grid`) the
Hill grid is the smallest box holding the harmonics of A(theta) above 1e-3 of the
largest, plus one ring; the linearisation is evaluated on the torus's own grid and
projected onto it, which resolves the exponents to ~1e-7 relative on the Fig. 4 states
at a fraction of the cost of the torus's grid (measured in docs/benchmarks.md, section
``torus``). A selection whose eigenvectors reach the edge of that box, or that breaks
Liouville's identity, is recomputed on the torus's own grid. ``method="map"`` costs
a few tens of milliseconds whatever N_1 (the RK4 products and one eigenproblem of 4 N_2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .. import integrate as _rk
from .. import ode
from . import fourier as F
from . import variational as V

#: Imaginary parts within this (times 1 + max omega) count as zero in :func:`classify_change`.
IMAG_TOL = 1e-7


# --------------------------------------------------------------------------- helpers
def lattice_vector(freq: float, omega, kmax: int = 8, rtol: float = 1e-9) -> np.ndarray:
    """The integer vector ``k`` (|k_j| <= kmax) with ``k . omega = freq``.

    The excitations of (13)-(14) are functions of the torus angles only if their
    frequencies lie on the lattice of the base frequencies (primary scenes: px = (1, 0),
    p2 = (0, 1); internal-1:2 with omega = px/2: px = (2,)). Raises ``ValueError`` when
    no such vector exists.
    """
    omega = np.asarray(omega, float)
    tol = rtol * max(1.0, abs(freq))
    if omega.size == 1:
        k = round(freq / omega[0])
        if abs(k) <= kmax and abs(k * omega[0] - freq) <= tol:
            return np.array([k])
    else:
        for k1 in sorted(range(-kmax, kmax + 1), key=abs):
            k2 = round((freq - k1 * omega[0]) / omega[1])
            if abs(k2) <= kmax and abs(k1 * omega[0] + k2 * omega[1] - freq) <= tol:
                return np.array([k1, k2])
    raise ValueError(f"excitation frequency {freq:.12g} is not an integer combination of the "
                     f"torus's base frequencies {omega.tolist()}")


def _params(torus, params):
    params = torus.params if params is None else params
    if params is None:
        raise ValueError("params: the torus carries none; pass params=")
    return params


def _angles(shape):
    """The torus angles on the grid: list of m arrays of ``shape``."""
    return np.meshgrid(*[2 * np.pi * np.arange(n) / n for n in shape], indexing="ij")


def _excitations(params, omega, angles):
    """``ax, ay, g2`` of :func:`pendres.ode.jacobian_at` as functions of the torus angles."""
    p = ode.param_array(params)
    out = []
    for amp, freq, fn in ((p[ode.RX] * p[ode.PX] ** 2, p[ode.PX], np.cos),
                          (p[ode.RY] * p[ode.PY] ** 2, p[ode.PY], np.sin),
                          (p[ode.F2], p[ode.P2], np.cos)):
        if amp == 0.0:
            out.append(np.zeros_like(angles[0]))
            continue
        k = lattice_vector(freq, omega)
        out.append(amp * fn(sum(kj * a for kj, a in zip(k, angles))))
    return out


def torus_jacobian(torus, params=None, grid=None):
    """The linearisation (V) on the torus grid, or projected onto the odd ``grid``.

    ``A`` is evaluated at the points of the torus's own grid; on another ``grid`` each
    of its 16 entries is resampled there (trigonometric interpolation; on a coarser grid
    the projection onto the smaller box, which keeps A's low harmonics exact where
    re-evaluating A on the coarse grid would alias). Returns ``(J, shape)``: ``J``
    (G, 4, 4) in C order of the grid ``shape``.
    """
    params = _params(torus, params)
    full = tuple(torus.shape)
    shape = full if grid is None else tuple(grid)
    vals = torus.values
    dv = F.derivative(vals, torus.omega)
    Y = np.stack([vals[0], dv[0], vals[1], dv[1]]).reshape(4, -1)
    ax, ay, g2 = (a.ravel() for a in _excitations(params, torus.omega, _angles(full)))
    J = V.jacobian_grid(np.ascontiguousarray(Y), ax, ay, g2, ode.param_array(params))
    if shape != full:
        J = _project(J, full, shape, torus.m)
    return J, shape


def _project(J, full, shape, m):
    """``J`` (G, 4, 4) on grid ``full`` resampled onto grid ``shape``."""
    Jg = np.moveaxis(J, 0, -1).reshape((4, 4) + tuple(full))
    Jg = F.resample(Jg, m, shape)
    return np.ascontiguousarray(np.moveaxis(Jg.reshape(4, 4, -1), -1, 0))


def _diff_matrix(n: int) -> np.ndarray:
    """Spectral d/dtheta on an odd grid of n points (real, n x n)."""
    k = F.wavenumbers(n)
    return np.real(np.fft.ifft(1j * k[:, None] * np.fft.fft(np.eye(n), axis=0), axis=0))


def hill_matrix(J: np.ndarray, shape, omega) -> np.ndarray:
    """``A(theta) - omega . grad_theta`` on the grid: (4G, 4G), component-major
    (index ``c * G + g``); ``J`` (G, 4, 4) from :func:`torus_jacobian`."""
    omega = np.asarray(omega, float)
    G = int(np.prod(shape))
    D = np.zeros((G, G))
    for j, n in enumerate(shape):
        mats = [np.eye(s) for s in shape]
        mats[j] = _diff_matrix(n)
        K = mats[0]
        for mat in mats[1:]:
            K = np.kron(K, mat)
        D += omega[j] * K
    M = np.zeros((4 * G, 4 * G))
    idx = np.arange(G)
    for a in range(4):
        for b in range(4):
            M[a * G + idx, b * G + idx] = J[:, a, b]
        M[a * G:(a + 1) * G, a * G:(a + 1) * G] -= D
    return M


# --------------------------------------------------------------------------- Hill
@dataclass(frozen=True)
class TorusStability:
    """The Floquet exponents of a torus.

    ``exponents`` complex (4,), sorted by real part descending (real part: growth rate
    per unit of time; imaginary part defined up to a lattice frequency ``k . omega``);
    ``leading`` the largest real part; ``stable`` all real parts negative; ``method``
    how they were obtained; ``grid`` the grid of the Hill problem; ``tail`` (4,) the share
    of each selected eigenvector on the outermost harmonic ring (resolution: small is
    good); ``centre`` (4, m) the spectral centre of mass of each eigenvector (lattice
    units, |.| <= ~0.5 for a clean selection); ``trace_defect`` = sum of the real parts
    minus the torus average of trace A (Liouville: zero for an exact answer);
    ``modes`` (4, 4) complex: column i is the eigenvector of exponent i at theta = 0 (the
    state perturbation ``Re(modes[:, i])`` at t = 0 excites that exponent alone; unit
    norm); ``seconds`` the wall time.
    """

    exponents: np.ndarray
    leading: float
    stable: bool
    method: str
    omega: np.ndarray
    grid: tuple = ()
    tail: np.ndarray = field(default_factory=lambda: np.zeros(4))
    centre: np.ndarray = field(default_factory=lambda: np.zeros((4, 1)))
    trace_defect: float = 0.0
    modes: np.ndarray = field(default_factory=lambda: np.zeros((4, 4), complex))
    seconds: float = 0.0

    @property
    def unstable_count(self) -> int:
        return int(np.sum(self.exponents.real > 0.0))

    @property
    def confidence(self) -> float:
        """1 - the largest ``tail``: near 1 when every selected eigenvector is resolved."""
        return float(1.0 - np.max(self.tail))


def _sort(lams):
    lams = np.asarray(lams, complex)
    return lams[np.lexsort((-lams.imag, -lams.real))]


def select_representatives(lams, vecs, shape, omega, count: int = 4, tol: float = 1e-6):
    """One member of each of ``count`` eigenvalue families ``lambda + i k . omega``.

    ``lams`` (n,), ``vecs`` (4G, n) the eigenpairs of :func:`hill_matrix`. Returns
    ``(indices, centre (count, m), tail (count,))``: the members whose eigenvectors have
    their spectral centre of mass nearest k = 0, one per family (module doc).
    """
    omega = np.asarray(omega, float)
    m = len(shape)
    n = lams.size
    V = vecs.reshape((4,) + tuple(shape) + (n,))
    E = np.sum(np.abs(np.fft.fftn(V, axes=tuple(range(1, m + 1)))) ** 2, axis=0)  # shape + (n,)
    total = E.reshape(-1, n).sum(axis=0)
    ks = np.meshgrid(*[F.wavenumbers(s) for s in shape], indexing="ij")
    centre = np.stack([np.tensordot(k, E, axes=(tuple(range(m)), tuple(range(m))))
                       for k in ks], axis=1) / total[:, None]
    ring = np.zeros(shape, bool)
    for k, s in zip(ks, shape):
        if s > 1:
            ring |= np.abs(k) == (s - 1) // 2
    tail = np.tensordot(ring.astype(float), E, axes=(tuple(range(m)), tuple(range(m)))) / total
    order = np.argsort(np.linalg.norm(centre, axis=1), kind="stable")
    scale = tol * (1.0 + np.max(np.abs(omega)))
    picked = []
    for i in order:
        same = False
        for q in picked:
            if abs(lams[i].real - lams[q].real) > scale:
                continue
            k = np.rint(centre[i] - centre[q])
            shift = float(k @ omega)
            d = lams[i].imag - lams[q].imag
            if min(abs(d - shift), abs(d + shift)) <= scale:
                same = True
                break
        if not same:
            picked.append(i)
            if len(picked) == count:
                break
    picked = np.array(picked)
    return picked, centre[picked], tail[picked]


#: Relative size of the harmonics of A(theta) that the automatic Hill grid resolves.
AUTO_TOL = 1e-3
#: Quality limits of a selection (``tail``, relative ``trace_defect``) above which the
#: automatic grid is refined to the torus's own.
TAIL_LIMIT = 1e-4
DEFECT_LIMIT = 1e-4


def auto_grid(J: np.ndarray, shape, tol: float = AUTO_TOL) -> tuple[int, ...]:
    """The smallest odd grid whose box holds every harmonic of A(theta) above ``tol``
    (relative to the largest coefficient of the same entry), plus one ring of margin,
    at most ``shape``. ``J`` (G, 4, 4) on ``shape``."""
    m = len(shape)
    Jg = np.moveaxis(J, 0, -1).reshape((16,) + tuple(shape))
    C = np.abs(np.fft.fftn(Jg, axes=tuple(range(1, m + 1))))
    scale = C.reshape(16, -1).max(axis=1)
    live = C > tol * np.maximum(scale, 1e-300).reshape((16,) + (1,) * m)
    live = live.any(axis=0)
    ks = np.meshgrid(*[F.wavenumbers(s) for s in shape], indexing="ij")
    out = []
    for k, n in zip(ks, shape):
        h = int(np.abs(k[live]).max()) + 1
        out.append(min(n, 2 * h + 1))
    return tuple(out)


def floquet(torus, params=None, grid="auto", method: str = "hill") -> TorusStability:
    """The Floquet exponents of ``torus`` by the Hill method (module doc).

    ``params`` (default ``torus.params``) the scene's :class:`~pendres.params.Params`.
    ``grid``: the odd grid of the Hill problem. ``"auto"`` (default): the smallest box
    holding the harmonics of A(theta) above :data:`AUTO_TOL` with a ring of margin
    (:func:`auto_grid`); when the selected eigenvectors reach its edge (``tail`` >
    :data:`TAIL_LIMIT`) or Liouville's identity fails (relative ``trace_defect`` >
    :data:`DEFECT_LIMIT`), the problem is solved again on the torus's own grid.
    ``None``: the torus's own grid. A tuple: that grid (the linearisation projected onto
    its box). The dense eigenproblem costs ~ (4 N_1 N_2)^3.

    ``method="map"``: the cheaper variant. The fundamental matrices of (V) over one
    period of omega_1 from each angle theta_2 of an odd grid (classical RK4 on the
    torus's Fourier series, :func:`period_map`) give ``Phi(theta2) v(theta2) = mu
    v(theta2 + omega_2 T_1)``: a Hill problem in theta_2 alone, of size 4 N_2 (``grid``:
    its last entry is N_2; default the torus's), exact along theta_1; ``lambda = log(mu)
    / T_1``. For a periodic torus (m = 1) it is the monodromy matrix. ``trace_defect``
    is then the Liouville check against the period map (sum of log|det Phi| / T_1).
    With ``grid="auto"`` a selection that fails the checks of the Hill problem (``tail``,
    ``trace_defect``) is recomputed on a theta_2 grid twice as fine: on the torus's own
    grid a member of a family beyond the box can be picked in place of its central one
    (an unstable count that changes at one point of a branch and back at the next).
    """
    import time
    t0 = time.perf_counter()
    params = _params(torus, params)
    if method == "map":
        J0, _ = torus_jacobian(torus, params)
        trace = float(np.mean(np.trace(J0, axis1=1, axis2=2)))
        exps, tail, centre, modes, shape = _floquet_map(torus, params, grid)
        if isinstance(grid, str) and torus.m == 2 and _suspect(exps, tail, trace):
            # a selected eigenvector at the edge of the theta_2 grid (a member of a family
            # beyond the box picked in place of its central one): the same problem on a
            # grid twice as fine, where the family's members are resolved
            exps, tail, centre, modes, shape = _floquet_map(torus, params, (2 * torus.shape[1] + 1,))
        leading = float(exps[0].real)
        return TorusStability(exponents=exps, leading=leading, stable=bool(leading < 0.0),
                              method="map", omega=torus.omega.copy(), grid=shape, tail=tail,
                              centre=centre, trace_defect=float(np.sum(exps.real) - trace),
                              modes=modes, seconds=time.perf_counter() - t0)
    if method != "hill":
        raise ValueError(f"method: got {method!r}, expected 'hill' or 'map'")
    J0, full = torus_jacobian(torus, params)
    if isinstance(grid, str):
        if grid != "auto":
            raise ValueError(f"grid: got {grid!r}, expected 'auto', None or odd grid sizes")
        shape = auto_grid(J0, full)
        sel = _solve(J0, full, shape, torus)
        if shape != full and (np.max(sel[2]) > TAIL_LIMIT or
                              abs(sel[1]) > DEFECT_LIMIT * abs(np.sum(sel[0].real))):
            shape = full
            sel = _solve(J0, full, shape, torus)
    else:
        shape = full if grid is None else tuple(int(n) for n in grid)
        F._check_grid(shape)
        if len(shape) != torus.m:
            raise ValueError(f"grid: got {shape}, expected {torus.m} odd sizes")
        sel = _solve(J0, full, shape, torus)
    exps, defect, tail, centre, modes = sel
    leading = float(exps[0].real)
    return TorusStability(exponents=exps, leading=leading, stable=bool(leading < 0.0),
                          method="hill", omega=torus.omega.copy(), grid=shape, tail=tail,
                          centre=centre, trace_defect=defect, modes=modes,
                          seconds=time.perf_counter() - t0)


def _suspect(exps, tail, trace) -> bool:
    """A selection whose eigenvectors reach the edge of its grid (``tail`` above
    :data:`TAIL_LIMIT`) or whose real parts break Liouville's identity (their sum against
    the torus average ``trace`` of trace A, relative, above :data:`DEFECT_LIMIT`)."""
    defect = abs(float(np.sum(np.real(exps))) - trace)
    return bool(np.max(tail) > TAIL_LIMIT or defect > DEFECT_LIMIT * abs(trace))


def _solve(J0, full, shape, torus):
    """Hill problem of ``J0`` (on ``full``) projected onto ``shape``: the four
    representatives ``(exponents, trace_defect, tail, centre, modes)``."""
    J = J0 if shape == full else _project(J0, full, shape, torus.m)
    M = hill_matrix(J, shape, torus.omega)
    lams, vecs = scipy.linalg.eig(M, overwrite_a=True, check_finite=False)
    trace = float(np.mean(np.trace(J, axis1=1, axis2=2)))
    idx, centre, tail = select_representatives(lams, vecs, shape, torus.omega)
    exps = lams[idx]
    order = np.lexsort((-exps.imag, -exps.real))
    exps = exps[order]
    G = int(np.prod(shape))
    modes = vecs[:, idx[order]][np.arange(4) * G]       # grid point 0 is theta = 0
    modes = modes / np.maximum(np.linalg.norm(modes, axis=0), 1e-300)
    return exps, float(np.sum(exps.real) - trace), tail[order], centre[order], modes


# --------------------------------------------------------------------------- map
#: Fixed RK4 steps per period of the fastest oscillation in the period map (error ~ (2 pi / n)^4).
MAP_STEPS = 400


def _torus_along(torus, t, theta2):
    """z, z', phi, phi' at ``theta = (omega_1 t, theta2_j + omega_2 t)``: (4, T, J).

    ``t`` (T,), ``theta2`` (J,); m = 1 tori: ``theta2`` is ignored (J = 1)."""
    c = torus.coefficients()                                   # (2, N1[, N2])
    w = torus.omega
    k1 = F.wavenumbers(torus.shape[0])
    E1 = np.exp(1j * np.outer(t, k1 * w[0]))                   # (T, N1)
    if torus.m == 1:
        u = np.einsum("tk,ck->ct", E1, c)[:, :, None]
        du = np.einsum("tk,ck->ct", E1 * (1j * k1 * w[0]), c)[:, :, None]
    else:
        k2 = F.wavenumbers(torus.shape[1])
        E2 = np.exp(1j * np.outer(t, k2 * w[1]))               # (T, N2)
        P = np.exp(1j * np.outer(theta2, k2))                  # (J, N2)
        fr = 1j * (k1[:, None] * w[0] + k2[None, :] * w[1])
        A = np.einsum("tk,ckl->ctl", E1, c) * E2               # (2, T, N2)
        Ad = np.einsum("tk,ckl->ctl", E1, c * fr) * E2
        u = np.einsum("ctl,jl->ctj", A, P)
        du = np.einsum("ctl,jl->ctj", Ad, P)
    return np.stack([u[0].real, du[0].real, u[1].real, du[1].real])


def _map_jacobians(torus, params, t, theta2):
    """A at ``theta = (omega_1 t, theta2_j + omega_2 t)``: (T, J, 4, 4)."""
    Y = _torus_along(torus, t, theta2)
    T, J = Y.shape[1:]
    th1 = np.broadcast_to((torus.omega[0] * t)[:, None], (T, J))
    angles = [th1] if torus.m == 1 else [th1, theta2[None, :] + torus.omega[1] * t[:, None]]
    ax, ay, g2 = (np.ascontiguousarray(a).ravel() for a in _excitations(params, torus.omega, angles))
    Jm = V.jacobian_grid(np.ascontiguousarray(Y.reshape(4, -1)), ax, ay, g2, ode.param_array(params))
    return Jm.reshape(T, J, 4, 4)


def period_map(torus, params=None, n2=None, steps=None):
    """The fundamental matrices of (V) over one period ``T_1 = 2 pi / omega_1`` from the
    points ``theta = (0, theta2_j)`` of an odd grid of ``n2`` angles: (J, 4, 4).

    Classical RK4 with ``steps`` fixed steps (default :data:`MAP_STEPS` per period of the
    fastest of omega_1 and the linearised oscillations, |A|^(1/2)), A from the torus's
    Fourier series at the stage times.
    """
    params = _params(torus, params)
    n2 = 1 if torus.m == 1 else int(n2 or torus.shape[1])
    theta2 = 2 * np.pi * np.arange(n2) / n2
    T1 = 2 * np.pi / torus.omega[0]
    if steps is None:
        J0, _ = torus_jacobian(torus, params)
        fast = max(torus.omega[0], float(np.sqrt(np.max(np.abs(J0)))))
        steps = int(np.ceil(MAP_STEPS * fast / torus.omega[0]))
    h = T1 / steps
    t = np.linspace(0.0, T1, 2 * steps + 1)                   # stage times: step ends and midpoints
    A = _map_jacobians(torus, params, t, theta2)               # (2 steps + 1, J, 4, 4)
    return V.rk4_products(np.ascontiguousarray(A), h), theta2, T1


def _floquet_map(torus, params, grid):
    """Exponents from the period map: ``Phi(theta2) v(theta2) = mu v(theta2 + rho)``,
    ``rho = omega_2 T_1``, on the odd grid of theta2 (a Hill problem in theta2 alone)."""
    n2 = None
    if grid is not None and not isinstance(grid, str):
        n2 = int(tuple(grid)[-1])
    Phi, theta2, T1 = period_map(torus, params, n2)
    J = theta2.size
    if torus.m == 1:
        mu, vecs = np.linalg.eig(Phi[0])
        lam = np.log(mu.astype(complex)) / T1
        order = np.lexsort((-lam.imag, -lam.real))
        return lam[order], np.zeros(4), np.zeros((4, 1)), vecs[:, order], (1,)
    rho = torus.omega[1] * T1
    k = F.wavenumbers(J)
    Fm = np.fft.fft(np.eye(J), axis=0)
    shift_back = np.real(np.fft.ifft(np.exp(-1j * k * rho)[:, None] * Fm, axis=0))  # v(th) <- v(th + rho)
    B = np.zeros((4 * J, 4 * J))
    idx = np.arange(J)
    for a in range(4):
        for b in range(4):
            B[a * J + idx, b * J + idx] = Phi[:, a, b]
    Sinv = np.kron(np.eye(4), shift_back)
    mu, vecs = scipy.linalg.eig(Sinv @ B, overwrite_a=True, check_finite=False)
    lam = np.log(mu.astype(complex)) / T1
    # families: lambda - i k omega_2 (and mod i omega_1 from the logarithm)
    idx_sel, centre, tail = select_representatives(lam, vecs, (J,), torus.omega[1:])
    exps = lam[idx_sel]
    order = np.lexsort((-exps.imag, -exps.real))
    modes = vecs[:, idx_sel[order]][np.arange(4) * J]
    modes = modes / np.maximum(np.linalg.norm(modes, axis=0), 1e-300)
    return exps[order], tail[order], centre[order], modes, (J,)


# --------------------------------------------------------------------------- changes
@dataclass(frozen=True)
class StabilityChange:
    """A change of stability between two neighbouring points of a branch.

    ``kind``: ``fold`` (a real exponent through zero), ``torus`` (a complex pair through
    zero real part: Neimark-Sacker), ``period-doubling`` (an exponent with imaginary part half
    a lattice frequency); ``fraction`` in [0, 1]: where between the two points the
    crossing real part is zero by linear interpolation; ``exponent`` the crossing
    exponent on the unstable side of the change; ``gained`` how many exponents became unstable
    (negative: stabilised).
    """

    kind: str
    fraction: float
    exponent: complex
    gained: int


def _half_lattice(imag: float, omega, tol: float, kmax: int = 8) -> bool:
    omega = np.asarray(omega, float)
    grids = np.meshgrid(*[np.arange(-kmax, kmax + 1)] * omega.size, indexing="ij")
    freqs = sum(g * w for g, w in zip(grids, omega)).ravel()
    odd = (sum(np.abs(g) for g in grids).ravel() % 2 == 1) | (np.abs(grids[0]).ravel() % 2 == 1)
    return bool(np.any(odd & (np.abs(2.0 * abs(imag) - np.abs(freqs)) <= tol)))


def classify_change(before: TorusStability, after: TorusStability,
                    imag_tol: float = IMAG_TOL) -> StabilityChange | None:
    """The stability change between two neighbouring points of a branch, or None.

    The exponents of the two points are matched by nearest real part in sorted order;
    those whose real part changes sign cross. One real crossing exponent -> ``fold`` (or a
    branch point: the exponents alone cannot tell, the branch's tangent can); a crossing
    with imaginary part half a lattice frequency (its conjugate is then a member of its
    own family) -> ``period-doubling``; a complex pair -> ``torus``.
    """
    a, b = before.exponents, after.exponents
    if before.unstable_count == after.unstable_count and not (
            np.any((a.real > 0) != (b.real > 0))):
        return None
    # match by sorted real part (both sorted descending), then pick the sign changes
    crossing = [i for i in range(4) if (a[i].real > 0.0) != (b[i].real > 0.0)]
    if not crossing:
        return None
    i = crossing[0]
    # the crossing exponent is told by its unstable side: on the stable one, matching by
    # sorted real part can pair it with another exponent (one that moved far down the
    # spectrum: the two of a period doubling split, one up, one down)
    side, at = (b, after) if b[i].real > 0.0 else (a, before)
    lam = side[i]
    ra, rb = a[i].real, b[i].real
    frac = float(ra / (ra - rb)) if ra != rb else 0.5
    gained = after.unstable_count - before.unstable_count
    scale = imag_tol * (1.0 + np.max(np.abs(after.omega)))
    pair = any(abs(side[j] - lam.conjugate()) <= scale + 1e-9 * abs(lam) for j in crossing if j != i)
    if abs(lam.imag) <= scale:
        kind = "fold"
    elif not pair and _half_lattice(lam.imag, at.omega,     # its own point's frequencies
                                    1e-6 * (1.0 + np.max(np.abs(at.omega)))):
        kind = "period-doubling"   # one family whose conjugate is itself: Im = (k . omega) / 2
    else:
        kind = "torus"
    return StabilityChange(kind=kind, fraction=min(1.0, max(0.0, frac)), exponent=complex(lam),
                           gained=int(gained))


# --------------------------------------------------------------------------- Lyapunov
def lyapunov(torus, t_end: float = 20000.0, params=None, interval: float | None = None,
             transient: float = 0.5, rtol: float = 1e-10, atol: float = 1e-12,
             method: str = "dop853", full: bool = False):
    """The Lyapunov exponents of (V) along ``torus``: (4,), descending.

    A 4 x 4 fundamental matrix from a fixed generic orthonormal basis at t = 0 (not the
    identity, which is invariant for uncoupled motions) is integrated to ``t_end`` by
    the one Runge-Kutta core and re-orthonormalised (QR) after every ``interval``
    (default: the period of the slowest base frequency); exponent i is the
    least-squares slope of the accumulated ``log |R_ii|`` over the last
    ``1 - transient`` of the run (the first part is left to the alignment of the
    columns with the Lyapunov directions, which takes a few ``1 / gap`` between
    exponents). ``full=True`` also returns ``(times (K,), accumulated logs (K, 4))``.
    The error is of the order of the bounded oscillation of ``log |R_ii|`` divided by
    the fitted span.
    """
    params = _params(torus, params)
    kern = _rk.make_stepper(V.variational_rhs, 16, method)
    p = V.variational_parameters(torus, params)
    if interval is None:
        interval = 2 * np.pi / float(np.min(np.abs(torus.omega)))
    n = max(4, int(math.ceil(t_end / interval)))
    times = np.linspace(0.0, t_end, n + 1)
    Q = np.linalg.qr(np.random.default_rng(4).standard_normal((4, 4)))[0]
    logs = np.zeros((n + 1, 4))
    for i in range(n):
        sol = _rk.solve(kern, p, Q.ravel(), times[i:i + 2], rtol=rtol, atol=atol)
        if sol.status != _rk.SUCCESS:
            raise RuntimeError(f"variational equations: {sol.message}")
        Y = sol.y[-1].reshape(4, 4)
        Q, R = np.linalg.qr(Y)
        d = np.diag(R)
        sign = np.sign(d)
        sign[sign == 0] = 1.0
        Q = Q * sign
        logs[i + 1] = logs[i] + np.log(np.abs(d))
    first = int(transient * n)
    tt = times[first:]
    A = np.vstack([tt - tt.mean(), np.ones_like(tt)]).T
    slopes = np.linalg.lstsq(A, logs[first:] - logs[first:].mean(axis=0), rcond=None)[0][0]
    if full:
        return slopes, (times, logs)
    return np.sort(slopes)[::-1]
