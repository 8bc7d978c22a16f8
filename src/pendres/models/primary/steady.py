"""Every steady state of the slow flow (44)-(47) and its stability (sections 5-6).

A fixed point of the Cartesian slow flow (see :mod:`pendres.models.primary.flow`) solves,
with z_i = u_i + i v_i and h_i = c_i / 2,

    (-h_i + i nu_i) z_i + i F_i = 0,   so   z_i = F_i (-nu_i + i h_i) / (nu_i^2 + h_i^2),

and |z_i|^2 = a_i^2 gives the paper's (48)-(49). With X = a1^2 and Y = a2^2,
(48) gives X(Y) = F1^2 / D(Y), D(Y) = (sigma1 + alpha Y)^2 + h1^2, and (49)
becomes one equation in Y. Multiplied by D(Y)^2 it is the polynomial

    p(Y) = Y [ (P(Y) D(Y) + beta F1^2)^2 + h2^2 D(Y)^2 ] - F2^2 D(Y)^2,   P = sigma2 + gamma Y,

of degree 7 (leading coefficient gamma^2 alpha^4). Every steady state is a real
root Y >= 0 of p (each root gives exactly one state, the phases follow from
z_i), so taking *all* roots of p — companion-matrix eigenvalues, vectorised over
parameter points — finds every state by construction. Where roots crowd (weak
damping near nu1 = 0 puts several within 1e-3 relative) the rounding of the
expanded coefficients smears them, so such rows are refined by Aberth-Ehrlich
steps on p evaluated in factored form; near-real complex pairs are seeded as
two real candidates. Each candidate is polished by Newton's method on g(Y)
(the rational form of (49) with X(Y) substituted) and then on the four
Cartesian fixed-point equations, and kept if its scaled residual
(:func:`residual`) is at most ``RESIDUAL_TOL``.

Degenerate cases:

* F1 = 0 (rx = 0): a1 = 0 on every isolated state and p reduces to the cubic
  Y ((sigma2 + gamma Y)^2 + h2^2) - F2^2 (at most 3 states);
* F2 = 0 (f2 = 0): a2 = 0 on every isolated state, the single state
  a1^2 = F1^2 / (sigma1^2 + h1^2) (the trivial state a1 = a2 = 0 if F1 = 0 too);
* a vanishing leading coefficient (alpha = 0 or gamma = 0) lowers the degree;
  coefficients negligible against the others for every Y <= ``Y_CEILING`` are
  dropped with it (such roots lie at a2 > 100, far outside any meaning);
* zero damping is allowed; when F_i = 0, c_i = 0 and nu_i can vanish on a
  state, mode i has a whole circle of fixed points (any phase theta_i):
  ``continuum`` is then True for that parameter point and only the
  isolated states are listed;
* double roots at folds come out of the companion matrix as a close pair (real
  or complex with a tiny imaginary part); both are polished and merged when
  their Y agree to ``DEDUPE_RTOL`` (1e-7) relative, so a fold is one state (two
  genuine roots closer than that are numerically a double root and are one state too).

At most ``MAX_STATES`` = 7 states exist (degree of p); the degenerate cases
have at most 3 isolated ones, so every result has exactly 7 slots.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from ... import certify, jit, stability
from ...jit import njit
from ..base import RESIDUAL_TOL, VALID_MAX as _VALID_MAX, SteadyStates, flat_array, stability_slots
from . import flow as slowflow

#: Field names of a SlowFlow, in order (the flat flows below are built from them).
_FIELDS = tuple(f.name for f in fields(slowflow.SlowFlow))


def _subset(flow, index):
    """The flat flow of the rows ``index`` of a flat flow."""
    return slowflow.SlowFlow(*(getattr(flow, k)[index] for k in _FIELDS))

#: Number of root slots (the degree of p; the degenerate cases need fewer).
MAX_STATES = 7

#: A candidate is a steady state when its scaled residual is at most RESIDUAL_TOL
#: (``models.base``, the same for every model).

#: Two polished roots whose Y = a2^2 agree to this relative distance are one
#: state (a double root at a fold is only resolved to ~sqrt(eps) relative).
DEDUPE_RTOL = 1e-7

#: Companion eigenvalues (scaled to the unit disc) are real candidates when
#: their imaginary part is below this (near-double real roots can split into a
#: complex pair of that size by rounding; polishing and the residual decide).
IMAG_TOL = 1e-5

#: Which rows get their number of states certified by an exact count of the real roots
#: of p in [0, Y_CEILING] (:mod:`pendres.certify`, a Sturm sequence in rational
#: arithmetic, ~1.5 ms a row): "doubtful" (a candidate root that failed the residual
#: test, two candidates merged into one state, an even number of states where p(0) < 0
#: and a positive leading coefficient make the number of positive roots odd, or a mode
#: damped below WEAK_DAMPING_RTOL), "all" or "off". Where the exact count disagrees, the row's
#: states are recomputed from arb's certified roots. docs/benchmarks.md (roots) measures
#: how rare doubtful rows are and what certifying them costs.
CERTIFY = "doubtful"

#: Roots are searched for Y = a2^2 up to this value (a2 <= 100 rad).
Y_CEILING = 1e4

#: Bounds of the asymptotic validity of (44)-(47) (``models.base.VALID_MAX``).
VALID_A1_MAX = _VALID_MAX["a1"]
VALID_A2_MAX = _VALID_MAX["a2"]

#: Newton iterations in Y (on g) and then on the four Cartesian equations.
NEWTON_STEPS_Y = 12
NEWTON_STEPS = 4


# --------------------------------------------------------------------------- polynomial

# The kernels below are ``interpretable`` (``pendres.jit``): one parameter point runs them as
# Python without loading numba, with the same results bitwise, so squares are written as
# products (numba compiles x**2 to x * x; Python's pow can round differently).

@njit(cache=True, interpretable=True)
def _polymul_into(a, b, out):
    """out = a * b for polynomials stored lowest degree first (1-D, out zeroed here)."""
    out[:] = 0.0
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            out[i + j] += a[i] * b[j]


@njit(cache=True, interpretable=True)
def _polynomial_rows(c1, c2, s1, s2, F1, F2, al, be, ga, out):
    """Coefficients of p (or its degenerate variants) for flat parameter arrays into out (N, 8)."""
    D, P, E, Q, DD = np.empty(3), np.empty(2), np.empty(4), np.empty(7), np.empty(5)
    for r in range(out.shape[0]):
        h1, h2 = 0.5 * c1[r], 0.5 * c2[r]
        F2sq = F2[r] * F2[r]
        out[r, :] = 0.0
        if F2[r] == 0:                      # the state a2 = 0: the monomial Y
            out[r, 1] = 1.0
        elif F1[r] == 0:                    # Y ((sigma2 + gamma Y)^2 + h2^2) - F2^2
            out[r, 0] = -F2sq
            out[r, 1] = s2[r] * s2[r] + h2 * h2
            out[r, 2] = 2 * s2[r] * ga[r]
            out[r, 3] = ga[r] * ga[r]
        else:
            D[0], D[1], D[2] = s1[r] * s1[r] + h1 * h1, 2 * al[r] * s1[r], al[r] * al[r]
            P[0], P[1] = s2[r], ga[r]
            _polymul_into(P, D, E)
            E[0] += be[r] * (F1[r] * F1[r])
            _polymul_into(E, E, Q)
            _polymul_into(D, D, DD)
            for k in range(5):
                Q[k] += (h2 * h2) * DD[k]
            for k in range(7):
                out[r, k + 1] = Q[k]
            for k in range(5):
                out[r, k] -= F2sq * DD[k]


def polynomial(flow: slowflow.SlowFlow) -> np.ndarray:
    """Coefficients of p(Y) (module docstring), lowest degree first, shape S + (8,).

    For F1 = 0 the cubic Y ((sigma2 + gamma Y)^2 + h2^2) - F2^2 is returned
    instead (p divided by D^2), for F2 = 0 the monomial Y (the state a2 = 0).
    Library helper for inspection and tests; :func:`solve` works on the flat rows.
    """
    flat, shape = _flat_flow(flow)
    return _polynomial_flat(flat).reshape(shape + (8,))


def _polynomial_flat(flat):
    """:func:`polynomial` of a flat flow (contiguous arrays of shape (N,)), shape (N, 8)."""
    out = np.empty((flat.c1.shape[0], 8))
    _polynomial_rows(*(getattr(flat, k) for k in _FIELDS), out)
    return out


def _p_and_slope(Y, flow):
    """p(Y) and p'(Y) evaluated in factored form (complex Y allowed).

    The factored form is accurate where the expanded coefficients are not: near
    nu1 = 0 with little damping D(Y) is tiny and several roots crowd together.
    Same variants as :func:`polynomial` (cubic for F1 = 0, Y for F2 = 0).
    """
    h1sq, h2sq = (0.5 * flow.c1) ** 2, (0.5 * flow.c2) ** 2
    nu1 = flow.sigma1 + flow.alpha * Y
    D = nu1**2 + h1sq
    dD = 2 * flow.alpha * nu1
    P = flow.sigma2 + flow.gamma * Y
    E = P * D + flow.beta * flow.F1**2
    dE = flow.gamma * D + P * dD
    F2sq = flow.F2**2
    general = Y * (E**2 + h2sq * D**2) - F2sq * D**2
    dgeneral = E**2 + h2sq * D**2 + Y * (2 * E * dE + 2 * h2sq * D * dD) - 2 * F2sq * D * dD
    cubic = Y * (P**2 + h2sq) - F2sq
    dcubic = P**2 + h2sq + 2 * Y * P * flow.gamma
    f1zero, f2zero = flow.F1 == 0, flow.F2 == 0
    if not (f1zero.any() or f2zero.any()):
        return general, dgeneral
    p = np.where(f2zero, Y, np.where(f1zero, cubic, general))
    dp = np.where(f2zero, 1.0, np.where(f1zero, dcubic, dgeneral))
    return p, dp


#: Rows whose companion roots (scaled to the unit disc) have two within this distance,
#: one of them near the positive real axis, are refined by Aberth steps. The crowded
#: clusters that defeat the companion roots alone were ~1e-4 wide or narrower.
CROWD_GAP = 1e-3

#: Aberth-Ehrlich iterations that refine the companion roots on the factored p.
ABERTH_STEPS = 30


def _aberth(z, flow):
    """Refine all roots z (rows, n) of p at once (Aberth-Ehrlich); keeps roots apart in clusters.

    Each root's correction is Newton's p/p' deflated by the others
    (1 - (p/p') sum 1/(z_k - z_j)), so iterates repel and a cluster of close roots is
    resolved into all its members rather than collapsing onto one. Rows stop
    iterating once their corrections are at rounding level.
    """
    n = z.shape[1]
    if n < 2 or z.shape[0] == 0:
        return z
    off = ~np.eye(n, dtype=bool)
    # Iterates started conjugate-symmetric stay so: a pair r +- i d would never split into
    # two real roots. A small rotation, different for each root, breaks the symmetry.
    z = z + 1e-6 * np.abs(z) * np.exp(1j * (0.7 + 2.1 * np.arange(n)))
    live = np.arange(z.shape[0])
    sub = flow
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(ABERTH_STEPS):
            zl = z[live]
            p, dp = _p_and_slope(zl, sub)
            ratio = p / dp
            diff = zl[:, :, None] - zl[:, None, :]
            repel = np.sum(np.where(off, 1.0 / np.where(off, diff, 1.0), 0.0), axis=2)
            step = ratio / (1.0 - ratio * repel)
            good = np.isfinite(step)
            z[live] = np.where(good, zl - step, zl)
            moving = np.any(good & (np.abs(step) > 1e-14 * np.abs(zl)), axis=1)
            if not np.all(moving):
                live = live[moving]
                if live.size == 0:
                    break
                sub = _subset(flow, live)
    return z


_POWERS = Y_CEILING ** np.arange(8)


@njit(cache=True, interpretable=True)
def _degrees(coef, powers):
    """Degree of each row of ``coef`` (N, 8) once coefficients negligible for Y <= Y_CEILING are dropped."""
    N = coef.shape[0]
    degree = np.zeros(N, np.int64)
    size = np.empty(8)
    for r in range(N):
        biggest = -np.inf
        for k in range(8):
            size[k] = np.abs(coef[r, k]) * powers[k]
            if np.isnan(size[k]) or np.isnan(biggest):
                biggest = np.nan
            elif size[k] > biggest:
                biggest = size[k]
        for k in range(7, -1, -1):
            if size[k] > 1e-13 * biggest:
                degree[r] = k
                break
    return degree


@njit(cache=True, interpretable=True)
def _companions(coef, rows, n):
    """Companion matrices (len(rows), n, n) of the rows of degree n, scaled by Fujiwara's bound s."""
    comp = np.zeros((rows.shape[0], n, n))
    scale = np.empty(rows.shape[0])
    for i in range(rows.shape[0]):
        c = coef[rows[i]]
        lead = c[n]
        s = 0.0
        for k in range(n):
            ratio = np.abs(c[k] / lead)
            if ratio > 0:
                b = ratio ** (1.0 / (n - k))
                if b > s:
                    s = b
        s = 2.0 * s if s > 0 else 1.0
        scale[i] = s
        for k in range(n):
            comp[i, 0, n - 1 - k] = -(c[k] / lead * s ** float(k - n))   # b_k of t^n + sum b_k t^k
        for k in range(1, n):
            comp[i, k, k - 1] = 1.0
    return comp, scale


@njit(cache=True, interpretable=True)
def _crowded(t, gap_max):
    """Rows of roots t (rows, n) in the unit disc with two within gap_max, one near the positive real axis."""
    m, n = t.shape
    out = np.zeros(m, np.bool_)
    for i in range(m):
        for j in range(n):
            if np.abs(t[i, j].imag) < 1e-2 and t[i, j].real > -1e-2:
                for k in range(n):
                    if k != j and np.abs(t[i, j] - t[i, k]) < gap_max:
                        out[i] = True
    return out


@njit(cache=True, interpretable=True)
def _seeds(t, scale, rows, out):
    """Real candidates Y from the roots t (rows, n) into out[rows, :n] (NaN where not real)."""
    m, n = t.shape
    for i in range(m):
        for j in range(n):
            tr, ti = t[i, j].real, t[i, j].imag
            if np.abs(ti) <= IMAG_TOL and tr >= -IMAG_TOL:
                # a close pair of real roots may come out as a complex pair r +- i d: seed its
                # two members at r + d and r - d (r + Im t) so that polishing can find both
                out[rows[i], j] = max(tr + ti, 0.0) * scale[i]
            else:
                out[rows[i], j] = np.nan


def _real_roots(coef, flow):
    """Real non-negative candidate roots of each row of ``coef`` (N, 8), padded with NaN.

    Coefficients that cannot matter for Y <= Y_CEILING are dropped from the top;
    the polynomial is rescaled Y = s t so that its roots lie in the unit disc
    (s is Fujiwara's bound), and the roots are the eigenvalues of the companion
    matrix of the monic polynomial in t, one batched eigvals call per degree.
    Rows where roots crowd are then refined together by Aberth-Ehrlich steps on the
    factored p (``flow`` is the flat flow of the rows).
    """
    N = coef.shape[0]
    out = np.full((N, MAX_STATES), np.nan)
    degree = _degrees(coef, _POWERS)
    present = np.unique(degree) if N > 1 else degree
    for n in present.tolist():
        if n == 0:
            continue
        rows = np.nonzero(degree == n)[0] if present.size > 1 else np.arange(N)
        comp, s = _companions(coef, rows, n)
        t = np.linalg.eigvals(comp).astype(complex)
        # rows where roots crowd (two within CROWD_GAP in the unit disc, one of them near the
        # positive real axis) are refined on the factored p: there the rounding of the
        # expanded coefficients smears close real roots, even into a complex pair
        hard = np.nonzero(_crowded(t, CROWD_GAP))[0]
        if hard.size:
            sub = slowflow.SlowFlow(*(getattr(flow, k)[rows[hard], None] for k in _FIELDS))
            t[hard] = _aberth(t[hard] * s[hard, None], sub) / s[hard, None]
        _seeds(t, s, rows, out)

    return out


# --------------------------------------------------------------------------- states

@njit(cache=True, error_model="numpy", interpretable=True)
def _from_Y_rows(Y, c1, c2, s1, s2, F1, F2, al, be, ga):
    out = np.empty((Y.shape[0], 4))
    for m in range(Y.shape[0]):
        h1, h2 = 0.5 * c1[m], 0.5 * c2[m]
        nu1 = s1[m] + al[m] * Y[m]
        d1 = nu1 * nu1 + h1 * h1
        u1, v1 = (0.0, 0.0) if F1[m] == 0 else (-F1[m] * nu1 / d1, F1[m] * h1 / d1)
        X = u1 * u1 + v1 * v1
        nu2 = s2[m] + be[m] * X + ga[m] * Y[m]
        d2 = nu2 * nu2 + h2 * h2
        u2, v2 = (0.0, 0.0) if F2[m] == 0 else (-F2[m] * nu2 / d2, F2[m] * h2 / d2)
        out[m, 0], out[m, 1], out[m, 2], out[m, 3] = u1, v1, u2, v2
    return out


def _from_Y(Y, flow):
    """Cartesian states (u1, v1, u2, v2), shape (M, 4), determined by Y = a2^2 (M,) (phases
    from z_i); ``flow`` is the flat flow of the candidates."""
    return _from_Y_rows(Y, *(getattr(flow, k) for k in _FIELDS))


def residual(y, flow: slowflow.SlowFlow):
    """Scaled residual of the Cartesian fixed-point equations at ``y[..., 4]``.

    Each of the four equations is divided by the sum of the absolute values of
    its terms (|h u| + |nu v|, |h v| + |nu u| + |F|), so the residual is the
    relative cancellation error, independent of the amplitudes' size; the
    maximum over the equations is returned (0 where all terms vanish).
    """
    y = np.asarray(y, dtype=float)
    u1, v1, u2, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    nu1, nu2 = slowflow.detunings(flow, u1**2 + v1**2, u2**2 + v2**2)
    h1, h2 = 0.5 * flow.c1, 0.5 * flow.c2
    r = np.abs(slowflow.rhs_cartesian(y, flow))
    scale = np.empty(r.shape)
    scale[..., 0] = np.abs(h1 * u1) + np.abs(nu1 * v1)
    scale[..., 1] = np.abs(h1 * v1) + np.abs(nu1 * u1) + np.abs(flow.F1)
    scale[..., 2] = np.abs(h2 * u2) + np.abs(nu2 * v2)
    scale[..., 3] = np.abs(h2 * v2) + np.abs(nu2 * u2) + np.abs(flow.F2)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.divide(r, scale, out=r.copy(), where=scale > 0)
    return rel.max(axis=-1)


@njit(cache=True, inline="always", interpretable=True)
def _g_and_slope(Y, c1, c2, s1, s2, F1, F2, al, be, ga):
    """g(Y), g'(Y) and |g| relative to the size of its terms, for one candidate."""
    h1, h2 = 0.5 * c1, 0.5 * c2
    h1sq, h2sq = h1 * h1, h2 * h2
    F2sq = F2 * F2
    nu1 = s1 + al * Y
    d1 = nu1 * nu1 + h1sq
    X = F1 * F1 / d1
    nu2 = s2 + be * X + ga * Y
    q = nu2 * nu2 + h2sq
    g = Y * q - F2sq
    slope = q + 2 * Y * nu2 * (ga - 2 * be * al * nu1 * X / d1)
    return g, slope, np.abs(g) / (Y * q + F2sq)


@njit(cache=True, error_model="numpy", interpretable=True)
def _newton_Y_rows(Y, c1, c2, s1, s2, F1, F2, al, be, ga, steps):
    """Newton in Y on all candidates together (see :func:`_newton_Y`); Y is updated in place."""
    M = Y.shape[0]
    g, slope, rel = np.empty(M), np.empty(M), np.empty(M)
    for m in range(M):
        g[m], slope[m], rel[m] = _g_and_slope(Y[m], c1[m], c2[m], s1[m], s2[m], F1[m], F2[m],
                                              al[m], be[m], ga[m])
    for _ in range(steps):
        going = False
        for m in range(M):
            trial = Y[m] - g[m] / slope[m]
            if trial < 0.0:
                trial = 0.0
            g_t, slope_t, rel_t = _g_and_slope(trial, c1[m], c2[m], s1[m], s2[m], F1[m], F2[m],
                                               al[m], be[m], ga[m])
            if np.isfinite(rel_t) and rel_t < rel[m]:
                going |= rel[m] > 1e-15 and rel_t < 0.5 * rel[m]
                Y[m], g[m], slope[m], rel[m] = trial, g_t, slope_t, rel_t
        # go on while some candidate still converges (at a double root |g| falls by
        # ~4 per step); candidates far from any real root stall and do not hold it up
        if not going:
            break


def _newton_Y(Y, flow, steps=NEWTON_STEPS_Y):
    """Polish roots of g(Y) = Y (nu2^2 + h2^2) - F2^2 (with X = X(Y)) by Newton in Y.

    g is the eliminated equation in its rational form, better conditioned than
    the expanded polynomial. A step is kept only where it lowers |g| relative
    to the size of its terms, so roots at rounding level and folds (g' = 0) are
    never made worse. ``flow`` is the flat flow of the candidates (same shape as Y).
    """
    Y = np.array(Y, dtype=float)
    _newton_Y_rows(Y, *(getattr(flow, k) for k in _FIELDS), steps)
    return Y


def _newton(y, flow, steps=NEWTON_STEPS):
    """Polish states ``y (M, 4)`` by Newton on the four Cartesian equations.

    Only candidates that are near a root but not yet at rounding level
    (1e-13 < residual < 1) are iterated; a step is kept only where it lowers
    the scaled residual, so a fold (J singular) is never made worse.
    """
    res = residual(y, flow)
    active = np.nonzero((res > 1e-13) & (res < 1.0))[0]
    if active.size == 0:
        return y, res
    sub = flow if active.size == res.size else _subset(flow, active)
    ya, ra = y[active], res[active]
    for _ in range(steps):
        J = slowflow.jacobian_cartesian(ya, sub)
        r = slowflow.rhs_cartesian(ya, sub)
        try:
            step = np.linalg.solve(J, r[..., None])[..., 0]
        except np.linalg.LinAlgError:   # an exactly singular J somewhere (a fold)
            step = (np.linalg.pinv(J) @ r[..., None])[..., 0]
        trial = ya - step
        res_trial = residual(trial, sub)
        better = res_trial < ra
        if not better.any():
            break
        ya = np.where(better[..., None], trial, ya)
        ra = np.where(better, res_trial, ra)
    if active.size == res.size:
        return ya, ra
    y, res = y.copy(), res.copy()
    y[active], res[active] = ya, ra
    return y, res


def _flat_flow(flow):
    """The flow broadcast and flattened to shape (N,), and its parameter shape S."""
    arrays = np.broadcast_arrays(*(np.asarray(getattr(flow, k), float) for k in _FIELDS))
    S = arrays[0].shape
    return slowflow.SlowFlow(*(flat_array(a) for a in arrays)), S


def _continuum(flow) -> np.ndarray:
    """Whether mode 1 or mode 2 has a circle of fixed points (F_i = 0, c_i = 0, nu_i = 0).

    Flat flow of shape (N,). Rare and degenerate, so the few candidate points
    are examined one by one.
    """
    N = flow.c1.shape[0]
    out = np.zeros(N, bool)
    free1 = (flow.F1 == 0) & (flow.c1 == 0)
    free2 = (flow.F2 == 0) & (flow.c2 == 0)
    for i in np.nonzero(free1 | free2)[0]:
        s1, s2, al, be, ga = (float(getattr(flow, k)[i]) for k in ("sigma1", "sigma2", "alpha", "beta", "gamma"))
        F1, F2, h2 = float(flow.F1[i]), float(flow.F2[i]), 0.5 * float(flow.c2[i])
        h1 = 0.5 * float(flow.c1[i])
        if free1[i]:
            if al == 0:
                out[i] |= s1 == 0
            else:
                Ys = -s1 / al   # the a2^2 on which nu1 = 0; a1 is then free
                if Ys == 0:
                    out[i] |= F2 == 0
                elif Ys > 0:
                    R = F2**2 / Ys - h2**2
                    if R >= 0:
                        for sign in (1.0, -1.0):
                            target = -s2 - ga * Ys + sign * np.sqrt(R)   # = beta a1^2
                            out[i] |= (be != 0 and target / be > 0) or (be == 0 and target == 0)
        if free2[i]:
            # nu2 = 0 on a state with a2 > 0: (sigma2 + gamma Y) D(Y) + beta F1^2 = 0, D > 0
            D = np.array([s1**2 + h1**2, 2 * al * s1, al**2])
            if F1 == 0:
                roots = np.roots([ga, s2]) if ga != 0 else np.array([])
            else:
                E = np.convolve([ga, s2], D[::-1])
                E[-1] += be * F1**2
                E = np.trim_zeros(E, "f")
                roots = np.roots(E) if E.size > 1 else np.array([])
            for r in roots:
                if abs(r.imag) <= 1e-12 * max(1.0, abs(r)) and r.real > 0:
                    out[i] |= (F1 == 0) or np.polyval(D[::-1], r.real) > 0
    return out


def _states_table(flat, Y, doubtful=None, tol=RESIDUAL_TOL):
    """States of the candidate roots Y (N, 7) of the flat flow: polished, checked, sorted by
    a2 then a1 and merged where two candidates found one root. Returns the table
    (N, 7, 5) of (a1, theta1, a2, theta2, residual), NaN padded. Rows where a candidate
    failed, two merged, or the count has the wrong parity are marked in ``doubtful`` (N,)
    when it is given.
    """
    N = Y.shape[0]
    row, slot = np.nonzero(np.isfinite(Y))
    cand = _subset(flat, row)
    y0 = _from_Y(_newton_Y(Y[row, slot], cand), cand)
    ok = np.isfinite(y0).all(axis=-1)
    y, res = _newton(np.where(ok[:, None], y0, 0.0), cand)
    ok &= res <= tol
    # table of (a1, theta1, a2, theta2, residual) per slot
    table = np.full((N, MAX_STATES, 5), np.nan)
    r_ok, s_ok = row[ok], slot[ok]
    table[r_ok, s_ok, :4] = slowflow.to_polar(y[ok])
    table[r_ok, s_ok, 4] = res[ok]
    # order by a2 then a1 (NaN last), merge duplicates of one root, order again
    rows = np.arange(N)[:, None]
    order = np.lexsort((table[..., 0], table[..., 2]), axis=-1)
    table = table[rows, order]
    Ysorted = table[..., 2] ** 2
    prev = np.empty((N, MAX_STATES))
    prev[:, 0] = np.nan
    prev[:, 1:] = Ysorted[:, :-1]
    dup = (np.abs(Ysorted - prev) <= DEDUPE_RTOL * Ysorted) | ((Ysorted == 0) & (prev == 0))
    if doubtful is not None:
        doubtful |= dup.any(axis=1)
        # a candidate that polishing brought near a root but not onto it is suspicious; one
        # left far from any (residual >= FAILED_NEAR) is the expected fate of a near-real
        # complex pair seeded as two real candidates, and says nothing about the count (a
        # real root missed alone changes the parity, which is checked below)
        failed = np.zeros(N, bool)
        failed[row[~ok & (res < FAILED_NEAR)]] = True
        doubtful |= failed
        n = np.isfinite(table[..., 2]).sum(axis=1) - dup.sum(axis=1)
        doubtful |= (n % 2 == 0) & (flat.F2 != 0)
        # a mode damped so weakly that the two states on either side of its resonance
        # nu_i = 0 share Y to better than double precision can separate (seen at
        # c_i / (|sigma| + |coefficients|) ~ 1e-10: pairs 1e-11 apart, both missed)
        size = (np.abs(flat.sigma1) + np.abs(flat.sigma2) + np.abs(flat.alpha)
                + np.abs(flat.beta) + np.abs(flat.gamma))
        doubtful |= (np.minimum(flat.c1, flat.c2) <= WEAK_DAMPING_RTOL * size) & (flat.F2 != 0)
    if dup.any():
        table[dup] = np.nan
        order = np.argsort(np.isnan(table[..., 2]), axis=-1, kind="stable")
        table = table[rows, order]
    return table


#: A failed candidate makes its row doubtful when its polished residual is below this
#: (see :func:`_states_table`).
FAILED_NEAR = 1e-2

#: Damping below this fraction of the size of the detunings and coefficients makes a row's
#: count doubtful (see :func:`_states_table`).
WEAK_DAMPING_RTOL = 1e-6

#: Residual up to which the state of a certified root is always accepted (see :func:`_certify`):
#: the root is certified and its state computed in arb, so the residual only measures the
#: rounding of the state to doubles, which near nu_i = 0 is far above RESIDUAL_TOL. Beyond it
#: the state is accepted while its residual is within :func:`_rounding_bound`.
CERTIFIED_RESIDUAL_TOL = 1e-4


def _rounding_bound(y, flat):
    """What rounding the Cartesian state ``y (M, 4)`` of a certified root to doubles can do to
    its scaled residual (:func:`residual`), from the conditioning of the detunings: nu_i is a
    sum of terms of total size T_i (|sigma1| + |alpha| Y, |sigma2| + |beta| X + |gamma| Y),
    so rounding moves it by about eps T_i, and the scaled residual of mode i's equations by
    that over h_i + |nu_i|. A factor 64 covers the few roundings of the state and of the
    evaluation. Near a fold of a weakly damped mode (h_i, nu_i ~ 1e-12 against T_i ~ 10) this
    is far above CERTIFIED_RESIDUAL_TOL."""
    X = y[:, 0] ** 2 + y[:, 1] ** 2
    Y = y[:, 2] ** 2 + y[:, 3] ** 2
    nu1, nu2 = slowflow.detunings(flat, X, Y)
    T1 = np.abs(flat.sigma1) + np.abs(flat.alpha) * Y
    T2 = np.abs(flat.sigma2) + np.abs(flat.beta) * X + np.abs(flat.gamma) * Y
    eps = np.finfo(float).eps
    d1 = 0.5 * np.abs(flat.c1) + np.abs(nu1)
    d2 = 0.5 * np.abs(flat.c2) + np.abs(nu2)
    with np.errstate(divide="ignore", invalid="ignore"):   # a vanishing d_i accepts nothing more
        b1 = np.where((X > 0) & (d1 > 0), 64 * eps * T1 / d1, 0.0)
        b2 = np.where((Y > 0) & (d2 > 0), 64 * eps * T2 / d2, 0.0)
    return np.nan_to_num(np.maximum(b1, b2), nan=0.0, posinf=0.0)


def _merged(balls):
    """Certified roots (arb balls, ascending) with those closer than DEDUPE_RTOL merged."""
    out = []
    for b in balls:
        y = float(b.mid())
        if not out or y - float(out[-1].mid()) > DEDUPE_RTOL * y:
            out.append(b)
    return out


def _certify(flat, table, rows) -> np.ndarray:
    """Check the number of states of ``rows`` of ``table`` (in place) against the exact
    count of distinct real roots of p in [0, Y_CEILING]; where they differ, recompute the
    row's states from the certified roots. Returns the exact counts of ``rows``.

    Exact roots closer than DEDUPE_RTOL are one state, as everywhere in this module; the
    returned counts are those of the distinct exact roots.
    """
    exact = np.empty(rows.size, np.int64)
    for i, r in enumerate(rows.tolist()):
        args = [float(getattr(flat, k)[r]) for k in ("c1", "c2", "sigma1", "sigma2", "F1", "F2",
                                                     "alpha", "beta", "gamma")]
        p = certify.exact_polynomial(*args)
        exact[i] = certify.count_real_roots(p, Y_CEILING)
        numeric = int(np.sum(table[r, :, 2] ** 2 <= Y_CEILING))
        if numeric == exact[i]:
            continue
        balls = _merged(certify.real_root_balls(p, Y_CEILING))[:MAX_STATES]
        if len(balls) == numeric:   # roots closer than DEDUPE_RTOL: one state by contract
            continue
        sub = _subset(flat, np.zeros(len(balls), int) + r)
        y = np.array([certify.state_of_root(args, b) for b in balls]).reshape(-1, 4)
        y, res = _newton(y, sub)
        good = (res <= CERTIFIED_RESIDUAL_TOL) | (res <= _rounding_bound(y, sub))
        redo = np.concatenate([slowflow.to_polar(y[good]), res[good, None]], axis=1)
        redo = redo[np.lexsort((redo[:, 0], redo[:, 2]))]
        beyond = table[r, :, 2] ** 2 > Y_CEILING   # states above the ceiling are kept as they were
        keep = np.concatenate([redo, table[r][beyond]])[:MAX_STATES]
        table[r] = np.nan
        table[r, :len(keep)] = keep
    return exact


def solve(flow: slowflow.SlowFlow) -> SteadyStates:
    """Every steady state of ``flow`` with its stability, for every parameter point.

    Vectorised: the parameters of ``flow`` may be arrays of any common shape S;
    the heavy parts (companion eigenvalues, Newton, Jacobian eigenvalues) are
    batched calls over all points (numpy, and small numba kernels that loop over
    the rows), so one point and many points run the same code (a few points run the
    kernels' Python functions while numba is not loaded: the same code, not compiled).
    """
    flat, S = _flat_flow(flow)
    N = flat.c1.shape[0]
    doubtful = np.zeros(N, bool)
    # a few points: the kernels run as Python unless numba is loaded (``jit.interpreted``)
    with jit.interpreted(N):
        Y = _real_roots(_polynomial_flat(flat), flat)
        table = _states_table(flat, Y, doubtful)
    if CERTIFY == "all":
        doubtful[:] = True
    if CERTIFY != "off" and doubtful.any():
        _certify(flat, table, np.nonzero(doubtful)[0])
    a1, th1, a2, th2, resid = table[..., 0], table[..., 1], table[..., 2], table[..., 3], table[..., 4]
    found = np.isfinite(a2)
    # stability of the found states only (compact stack of 4x4 Jacobians)
    row, slot = np.nonzero(found)
    at = _subset(flat, row)
    st = stability.of_jacobian(slowflow.jacobian_cartesian(slowflow.to_cartesian(table[row, slot, :4]), at))
    stable, marginal, rh, lam = stability_slots((N, MAX_STATES), row, slot, st)

    def shaped(x):
        return x.reshape(S + x.shape[1:])

    return SteadyStates(
        a1=shaped(a1), a2=shaped(a2), theta1=shaped(th1), theta2=shaped(th2),
        count=shaped(found.sum(axis=1)),
        stable=shaped(stable), marginal=shaped(marginal),
        eigenvalues=shaped(lam), routh_hurwitz=shaped(rh),
        residual=shaped(resid),
        valid=shaped(found & (a1 <= VALID_A1_MAX) & (a2 <= VALID_A2_MAX)),
        continuum=shaped(_continuum(flat)),
    )
