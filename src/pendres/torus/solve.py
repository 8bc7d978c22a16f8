"""One invariant torus of the full equations: Newton on the harmonic balance, adaptive box.

:func:`solve_torus` corrects a seed (a :class:`~pendres.torus.fourier.Torus`, e.g. the
slow flow's first-order motion from :func:`seed_from_slow`, or the small-amplitude
forced response from :func:`forced_seed`) onto a torus of (13)-(14) and raises the
box ``H_j`` per direction until

* the outermost ring ``|k_j| = H_j`` carries less than ``tol`` relative to the largest
  coefficient of its field (:func:`pendres.torus.hb.ring`), and
* the pointwise residual of the interpolant on a grid twice finer than the AFT grid,
  relative to the size of the equations' terms, is below ``tol``.

A seed from which Newton does not converge, or a torus whose truncation does not
converge as H grows up to :data:`H_MAX` (locking onto a resonance of high order, a
torus breaking down, chaos), raises :class:`TorusError` with that reason: it is never
returned as a state.
"""

from __future__ import annotations

import math

import numpy as np

from . import hb
from .fourier import Torus
from .pendulum import Pendulum, frame as _frame, scalars as _scalars
from .symmetry import SYMMETRIC, Reduced, half_shift

#: Default truncation tolerance (relative; module doc).
TOL = 1e-8
#: Largest box per direction, and largest number of grid values per field (N_MAX bounds the
#: cost: the dense factorisation grows like its cube). Along the first base frequency the
#: box may be long: near the spring's resonance (Fig. 4, sigma1 ~ 0) the swing's coefficients
#: carry the harmonics of 1 / (1 + z), which decay like r^|k_1|, r = a1 / (1 + sqrt(1 - a1^2)),
#: slowly as the spring's amplitude a1 approaches its length (r = 0.2 at a1 = 0.39, 0.4 at
#: a1 = 0.69), while its box along p2 stays small; along p2 a swing of 1.5 rad and more (Fig. 5
#: below sigma2 = -0.05) needs more than 32 harmonics, with few along px.
H_MAX = (64, 64)
N_MAX = 1600
#: The spectrum is taken not to decay (the truncation not to converge) when growing a box
#: of at least H_STALL harmonics lowers its outer ring by less than this factor per harmonic
#: added (a large swing's spectrum in k_2 decays by ~0.5 per harmonic before it falls fast:
#: a factor per growth step would end such a torus as not converging).
H_STALL, STALL = 8, 0.8
#: Box of a seed that does not bring its own, per number of base frequencies.
H_START = {1: (8,), 2: (3, 8)}
NEWTON_MAX = 30
#: Collocation on the box's own grid (the torus time-spectral method) rather than the
#: oversampled Galerkin projection: the same tori to the truncation tolerance (the aliasing
#: error is of the size of the truncated tail, which the residual check on the twice finer
#: grid bounds), at a fraction of the Jacobian's cost. ``hb.System(collocation=False)``
#: keeps the Galerkin form for checks.
COLLOCATION = True
#: Newton in the invariant subspace of the half-shift symmetry when the start lies in it
#: (:mod:`pendres.torus.symmetry`: half the unknowns, an eighth of the factorisation);
#: False solves every torus in the full space (for checks).
SYMMETRY = True


class TorusError(RuntimeError):
    """No torus: Newton did not converge, or the truncation did not converge as H grew."""


def _shape3(values) -> np.ndarray:
    """Torus values (2, N1[, N2]) -> (2, N1, N2) with N2 = 1 for one base frequency."""
    v = np.asarray(values, float)
    return v[:, :, None] if v.ndim == 2 else v


def _box(shape3) -> tuple:
    return tuple((n - 1) // 2 for n in shape3[1:])


def _grid_shape(H) -> tuple:
    return tuple(2 * h + 1 for h in H)


class Problem:
    """The harmonic balance of one parameter point: frame, equation set and frequencies."""

    def __init__(self, params, model: str = "primary", varying=(), fr=None):
        self.params = params
        self.model = model
        self.frame = fr if fr is not None else _frame(params, model, varying)
        self.eq = Pendulum(self.frame, _scalars(params))
        self.omega = self.frame.omega(params)
        self.symmetry = half_shift(self.frame) if SYMMETRY else None
        self._systems: dict = {}

    def system(self, shape3) -> hb.System:
        key = tuple(shape3[1:])
        s = self._systems.get(key)
        if s is None:
            s = self._systems[key] = hb.System(self.eq, key, self.omega, COLLOCATION)
        return s

    def symmetric(self, X) -> bool:
        """Whether grid values ``X (2, N1, N2)`` lie in the symmetric subspace (to
        :data:`~pendres.torus.symmetry.SYMMETRIC`), so that Newton may stay in it."""
        return self.symmetry is not None and self.symmetry.asymmetry(X) <= SYMMETRIC

    def solve_on_box(self, X, max_iter: int = NEWTON_MAX, single: bool = False):
        """Newton on the box of ``X (2, N1, N2)``, in the symmetric subspace when X lies in
        it: (X, converged, iterations, max |r|). ``single``: :func:`newton`'s."""
        system = self.system(X.shape)
        if self.symmetric(X):
            red = Reduced(system, self.symmetry)
            y, ok, its, rn = newton(red, red.restrict(X), max_iter, single=single)
            return red.lift(y), ok, its, rn
        return newton(system, X, max_iter, single=single)

    def torus(self, X, info=None) -> Torus:
        X = np.asarray(X, float)
        values = X[:, :, 0] if self.frame.m == 1 else X
        return Torus(self.omega, values.copy(), self.params, info)


#: A factorisation is reused for the next Newton step when the full step it gave shrank the
#: step before it by at least this factor (then the old factor's error, of the size of the
#: last step, contracts the iteration as fast): near the solution one factorisation serves
#: the last steps, whose Jacobians differ by less than the tolerance.
REUSE_RATE = 0.25


def newton(system: hb.System, X, max_iter: int = NEWTON_MAX, xtol: float = 1e-12,
           single: bool = False):
    """Damped Newton on the HB residual; returns (X, converged, iterations, max |r|).

    ``max_iter`` bounds the factorisations; a step on the previous factor (:data:`REUSE_RATE`)
    counts as an iteration too, up to four times as many. ``single``: the Jacobian factored in
    single precision (half the factorisation; the residual stays double, so that the iteration
    still converges to ``xtol``, at a linear rate of the factor's relative error, which the
    reuse rule then serves with the same factor): for a start already close to the solution
    (a continuation's point on a new box), where the caller falls back to double precision
    if it fails."""
    from scipy.linalg import lu_factor, lu_solve
    if single:
        from ..continuation import _solve as solve32

        def lu_solve(lu, r, check_finite=False):       # noqa: F811  (the factor's own precision)
            return solve32(lu, r)
    shape = X.shape
    x = X.reshape(-1).copy()
    r = system.residual(x).reshape(-1)
    rn = float(np.max(np.abs(r)))
    lu, reuse, last, factored = None, False, np.inf, 0
    for it in range(1, 4 * max_iter + 1):
        dx = None
        if reuse:
            dx = -lu_solve(lu, r, check_finite=False)
            if not (np.all(np.isfinite(dx)) and np.max(np.abs(dx)) <= REUSE_RATE * last):
                dx = None                   # the old factor no longer contracts: a new one
        if dx is None:
            if factored >= max_iter:
                return x.reshape(shape), False, it, rn
            r, J = system.residual_and_jacobian(x)
            r = r.reshape(-1)
            rn = float(np.max(np.abs(r)))
            try:
                lu = lu_factor(J.astype(np.float32) if single else J, check_finite=False)
            except (ValueError, np.linalg.LinAlgError):
                return x.reshape(shape), False, it, rn
            if single and not np.all(np.isfinite(lu[0])):
                return x.reshape(shape), False, it, rn
            factored += 1
            dx = -lu_solve(lu, r, check_finite=False)
        if not np.all(np.isfinite(dx)):
            return x.reshape(shape), False, it, rn
        size = float(np.max(np.abs(dx)))
        if size <= xtol * (1.0 + np.max(np.abs(x))):
            # converged: at the rounding floor the residual no longer decreases, and the
            # backtracking below would never take a full step
            x = x + dx
            return x.reshape(shape), True, it, float(np.max(np.abs(system.residual(x))))
        step = 1.0
        for _ in range(8):                   # backtrack on a growing residual (far seeds)
            trial = x + step * dx
            r_trial = system.residual(trial).reshape(-1)
            rt = float(np.max(np.abs(r_trial)))
            if np.isfinite(rt) and (rt < rn or rt < 1e-13 or step < 0.02):
                break
            step *= 0.5
        x = trial
        small = np.max(np.abs(step * dx)) <= xtol * (1.0 + np.max(np.abs(x)))
        if small and step == 1.0:
            return x.reshape(shape), True, it, rt
        rn, r = rt, r_trial
        reuse, last = step == 1.0, size
    return x.reshape(shape), False, 4 * max_iter, rn


def _grow(H, need, m):
    new = list(H)
    for j in range(m):
        if need[j]:
            new[j] = H[j] + max(2, int(math.ceil(0.25 * H[j])))
    return tuple(new)


def _tail(est, H, omega, m):
    """The direction to refine when the rings pass but the residual beyond the box does not:
    the one whose outer ring, weighted by the second derivative's factor (H_j omega_j)^2
    (the equations hold z'' and phi''), is largest."""
    w = np.array([est[j] * (H[j] * omega[j]) ** 2 for j in range(m)])
    return w >= w.max()


def _fits(H, m, n_max=None) -> bool:
    return all(h <= hm for h, hm in zip(H[:m], H_MAX)) and int(np.prod(_grid_shape(H[:m]))) <= (n_max or N_MAX)


def converge(problem: Problem, X, tol: float = TOL, solved: bool = False, single: bool = False,
             n_max: int | None = None):
    """Newton plus adaptive box from grid values ``X (2, N1, N2)``; returns (X, info).

    ``solved``: X already solves the harmonic balance on its own box (a continuation's point):
    its truncation is judged without a Newton there first. ``single``: Newton with a single
    precision factor first (:func:`newton`), in double precision where that does not converge.
    ``n_max``: the grid values per field allowed (default :data:`N_MAX`).
    Raises :class:`TorusError` (module doc)."""
    m = problem.frame.m
    total = 0
    X = np.asarray(X, float)
    previous = None                 # (H, ring) before the last growth
    while True:
        if solved:
            ok, its, rn, solved = True, 0, 0.0, False
        else:
            X1, ok, its, rn = problem.solve_on_box(X, single=single)
            if single and not ok:
                X1, ok, its2, rn = problem.solve_on_box(X)
                its += its2
            X = X1
        total += its
        H = _box(X.shape)
        if not ok:
            raise TorusError(f"Newton did not converge on the box H = {H[:m]} ({its} iterations, "
                             f"max |residual| {rn:.2e})")
        info, grow = judge(problem, X, tol, previous, n_max)
        if info is not None:
            info["iterations"] = total
            return X, info
        shape, previous = grow
        X = hb.resample_grid(X, shape)


def judge(problem: Problem, X, tol: float = TOL, previous=None, n_max: int | None = None):
    """The truncation of a solution ``X (2, N1, N2)`` on its box (module doc): ``(info, None)``
    where it passes; else ``(None, (shape, (H, rings)))``, the grown box to solve on next and
    what the next judgement compares its rings with (``previous``: that pair from the growth
    before, None at the first). Raises :class:`TorusError` where the truncation stops converging
    or the box it asks for exceeds the limits."""
    m = problem.frame.m
    system = problem.system(X.shape)
    H = _box(X.shape)
    est = hb.ring(X, X.shape)
    need = est[:m] >= tol
    res = system.pointwise_residual(X)
    if not need.any() and float(res.max()) >= tol:
        need = _tail(est, H, problem.omega, m)
    if not need.any():
        info = {"residual": float(res.max()), "truncation": [float(e) for e in est[:m]],
                "H": [int(h) for h in H[:m]], "converged": True, "iterations": 0,
                "tol": float(tol)}
        return info, None
    # a ring that does not fall is a failure only while it is above the tolerance (growth
    # asked for by the residual alone finds the rings at the rounding floor, which stays)
    stalled = previous is not None and any(
        H[j] > previous[0][j] and previous[0][j] >= H_STALL and est[j] >= tol
        and est[j] > STALL ** (H[j] - previous[0][j]) * previous[1][j]
        for j in range(m))
    newH = _grow(H, list(need) + [False], m)
    ahead = hb.needed_box(X, tol)[:m]
    hopeless = any(h >= H_STALL and a > hm for h, a, hm in zip(H[:m], ahead, H_MAX))
    if stalled or hopeless or not _fits(newH, m, n_max):
        raise TorusError(truncation_failure(problem.frame, problem.omega, X, float(res.max()), tol,
                                            previous if stalled else None, newH))
    return None, (_grid_shape(newH), (H, est))


def truncation_failure(fr, omega, X, residual: float, tol: float, previous=None, newH=None) -> str:
    """Why the box of grid values ``X (2, N1, N2)`` cannot be brought to ``tol``, in words and
    numbers: per direction the outer ring, its decay per harmonic (from the last rings) and the
    component that carries it (its lattice vector and frequency ``k . omega``), then the verdict.

    ``previous``: (H, rings) before a growth that did not lower the rings (the spectrum stops
    decaying: locking onto that combination tone, a torus breaking down, or chaos); else the
    spectrum still decays and the box it asks for (``newH``, or the extrapolation of
    :func:`pendres.torus.hb.needed_box` beyond :data:`H_MAX`) exceeds the limits :data:`H_MAX`
    and :data:`N_MAX`: the torus is there, the truncation is not allowed to resolve it.
    """
    m = fr.m
    H = _box(X.shape)
    est, deeper = hb.ring(X, X.shape), hb.ring(X, X.shape, depth=2)
    ahead = hb.needed_box(X, tol)
    c = np.abs(np.fft.fft2(X, axes=(-2, -1))) / (X.shape[1] * X.shape[2])
    top = c.reshape(2, -1).max(axis=1)[:, None, None]
    rel = c / np.where(top > 0, top, 1.0)
    parts = []
    for j in range(m):
        rho = (est[j] / deeper[j]) ** 0.5 if deeper[j] > 0 else 0.0
        edge = np.zeros(rel.shape, bool)
        n = X.shape[1 + j]
        sl = [slice(None)] * 3
        sl[1 + j] = [H[j], n - H[j]]
        edge[tuple(sl)] = True
        f, i1, i2 = np.unravel_index(np.argmax(np.where(edge, rel, -1.0)), rel.shape)
        k = (int(hb.wavenumbers(X.shape[1])[i1]), int(hb.wavenumbers(X.shape[2])[i2]))[:m]
        freq = float(np.dot(k, np.asarray(omega, float)[:m]))
        parts.append(f"along {fr.names[j]} outer ring {est[j]:.1e} (largest at k = {k}, "
                     f"{('z', 'phi')[f]} at {freq:.6g}), decay {rho:.2f} per harmonic")
    where = (f"H = {H[:m]}: {'; '.join(parts)}; residual {residual:.1e} on the twice finer grid, "
             f"tolerance {tol:g}")
    if previous is not None:
        grown = [j for j in range(m) if H[j] > previous[0][j]]
        j = grown[0] if grown else 0
        return (f"the truncation does not converge as H grows ({where}): growing H along "
                f"{fr.names[j]} from {previous[0][j]} to {H[j]} lowered its outer ring only from "
                f"{previous[1][j]:.1e} to {est[j]:.1e}: locking, a torus breaking down, or chaos")
    over = [j for j in range(m) if ahead[j] > H_MAX[j]]
    if any(not np.isfinite(ahead[j]) for j in over):
        return (f"the truncation does not converge as H grows ({where}): the spectrum along "
                f"{fr.names[over[0]]} does not decay: locking, a torus breaking down, or chaos")
    want = tuple(int(max(a, h)) for a, h in zip(ahead[:m], (newH or H)[:m])) if over else tuple(newH[:m])
    return (f"the box the truncation needs exceeds the limits ({where}): it asks for H = {want}, "
            f"beyond H_max = {H_MAX[:m]} or {N_MAX} grid values per field; the spectrum still "
            "decays (not a loss of the torus: pendres.torus.solve.H_MAX, N_MAX bound the cost)")


def solve_torus(params, seed: Torus | None = None, model: str = "primary", tol: float = TOL,
                varying=()) -> Torus:
    """The torus of (13)-(14) at ``params`` nearest ``seed`` (default: the forced response).

    ``model`` names the slow-flow model whose frame the response lives in
    (:func:`pendres.torus.pendulum.frame`). The returned torus's ``info``: ``residual``
    (pointwise, relative, on the twice finer grid), ``truncation`` (outer ring per
    direction), ``H`` (per direction), ``converged``, ``iterations``, ``tol``.
    Raises :class:`TorusError` when there is none to be had (module doc).
    """
    problem = Problem(params, model, varying)
    if seed is None:
        seed = forced_seed(problem)
    X = _shape3(seed.values)
    if seed.m != problem.frame.m or not np.allclose(seed.omega, problem.omega, rtol=1e-12, atol=0):
        raise ValueError(f"the seed's base frequencies {seed.omega} are not those of the frame "
                         f"{problem.frame.names} = {problem.omega}")
    X, info = converge(problem, X, tol)
    return problem.torus(X, info)


# --------------------------------------------------------------------------- seeds

def converge_near(problem: Problem, seed: Torus, solved, tol: float = TOL):
    """:func:`converge` from ``seed``; when Newton does not converge from it, from the seed
    with the spring's response to its swing (:func:`spring_response`), then from the seed
    plus the correction that took a neighbouring seed onto its torus (``solved``: pairs of
    (seed, torus) at the same point, nearest first): the first-order motion is off by much
    the same harmonics on neighbouring states (the large-swing saddle of Fig. 4 is reached
    that way from its stable neighbour). Returns (X, info); raises :class:`TorusError`
    with the first reason when every start fails."""
    X0 = _shape3(seed.values)
    try:
        return converge(problem, X0, tol)
    except TorusError as exc:
        first = exc
    try:
        return converge(problem, spring_response(problem, X0), tol)
    except TorusError:
        pass
    for other_seed, other in solved:
        Y = _shape3(other.values)
        shape = tuple(max(a, b) for a, b in zip(Y.shape[1:], X0.shape[1:]))
        start = (hb.resample_grid(Y, shape) - hb.resample_grid(_shape3(other_seed.values), shape)
                 + hb.resample_grid(X0, shape))
        try:
            return converge(problem, start, tol)
        except TorusError:
            continue
    raise first


def spring_response(problem: Problem, X) -> np.ndarray:
    """Grid values ``X (2, N1, N2)`` with z replaced, away from the support motion's own
    component, by the spring's linear response to the swing of X.

    Eq. (13) read as a forced linear oscillator, ``z'' + c1 z' + (1 - <phi'^2>) z = phi'^2
    - w^2 (1 - cos phi) + ax cos(k_x . theta) cos phi`` (the term ``z phi'^2`` by its mean),
    solved harmonic by harmonic: the spring's mean stretch and its response at 2 p2 that
    the centrifugal term drives, which the first-order motion leaves out and which are large
    on the large-swing states (their spring maximum is several times its px component). The
    component at ``k_x`` (the slow flow's a1, nonlinear in the coupling) is kept.
    """
    X = np.array(X, float)
    system = problem.system(X.shape)
    u, du, _, _ = system.fine(X)
    w2, c1, _, ax, _ = problem.eq.s
    cx, _ = problem.eq._forcing(system.g.theta)
    phi, phid = u[1], du[1]
    rhs = phid * phid - w2 * 2.0 * np.sin(0.5 * phi) ** 2 + ax * cx * np.cos(phi)
    om = system.omega
    k1 = hb.wavenumbers(X.shape[1])[:, None] * om[0]
    k2 = (hb.wavenumbers(X.shape[2])[None, :] * om[1]) if X.shape[2] > 1 else 0.0
    freq = k1 + k2
    den = -freq * freq + 1j * c1 * freq + (1.0 - float(np.mean(phid * phid)))
    c = np.fft.fft2(rhs) / np.where(np.abs(den) > 1e-12, den, np.inf)
    if problem.frame.kx is not None:
        k = tuple(problem.frame.kx) + (0,) * (2 - len(problem.frame.kx))
        keep = np.fft.fft2(X[0])
        for sgn in (1, -1):
            idx = (sgn * k[0] % X.shape[1], sgn * k[1] % X.shape[2])
            c[idx] = keep[idx]
    X[0] = np.fft.ifft2(c).real
    return X


def _angles(shape3):
    n1, n2 = shape3[1:]
    return np.meshgrid(2 * np.pi * np.arange(n1) / n1, 2 * np.pi * np.arange(n2) / n2, indexing="ij")


def _phase(k, th):
    k = tuple(k) + (0,) * (2 - len(k))
    return k[0] * th[0] + k[1] * th[1]


def seed_from_slow(problem: Problem, a1, theta1, a2, theta2, H=None) -> Torus:
    """The first-order motion of a slow-flow state on the torus grid:
    ``z = a1 cos(k_a1 . theta - theta1)``, ``phi = a2 cos(k_a2 . theta - theta2)``
    (the model's ``reconstruct`` without forced responses, whose angles along the flow are
    ``theta = omega t``)."""
    m = problem.frame.m
    H = tuple(H or H_START[m]) + (0,)
    shape3 = (2,) + _grid_shape(H[:2]) if m == 2 else (2, 2 * H[0] + 1, 1)
    th = _angles(shape3)
    X = np.zeros(shape3)
    (_, k1), (_, k2) = problem.frame.slow
    if k1 is not None:
        X[0] = a1 * np.cos(_phase(k1, th) - theta1)
    if k2 is not None:
        X[1] = a2 * np.cos(_phase(k2, th) - theta2)
    return problem.torus(X)


def forced_seed(problem: Problem, H=None) -> Torus:
    """The linear response to the excitations (the small-amplitude forced response):
    z at k_x with ``ax / (1 - px^2 + i c1 px)``, phi at k_2 with ``f2 / (w^2 - p2^2 + i c2 p2)``."""
    p = problem.params
    fr = problem.frame
    m = fr.m
    H = tuple(H or H_START[m]) + (0,)
    shape3 = (2,) + _grid_shape(H[:2]) if m == 2 else (2, 2 * H[0] + 1, 1)
    th = _angles(shape3)
    X = np.zeros(shape3)
    if fr.kx is not None:
        amp = p.rx * p.px ** 2 / complex(1 - p.px ** 2, p.c1 * p.px)
        X[0] = abs(amp) * np.cos(_phase(fr.kx, th) - np.angle(amp))
    if fr.k2 is not None:
        amp = p.f2 / complex(p.w ** 2 - p.p2 ** 2, p.c2 * p.p2)
        X[1] = abs(amp) * np.cos(_phase(fr.k2, th) - np.angle(amp))
    return problem.torus(X)
