"""Every steady state of the slow flow (44)-(47) and its stability (sections 5-6).

A fixed point of the Cartesian slow flow (see :mod:`pendres.slowflow`) solves,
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

from dataclasses import dataclass, fields

import numpy as np

from . import slowflow, stability

#: Number of root slots (the degree of p; the degenerate cases need fewer).
MAX_STATES = 7

#: A candidate is a steady state when its scaled residual is at most this.
RESIDUAL_TOL = 1e-10

#: Two polished roots whose Y = a2^2 agree to this relative distance are one
#: state (a double root at a fold is only resolved to ~sqrt(eps) relative).
DEDUPE_RTOL = 1e-7

#: Companion eigenvalues (scaled to the unit disc) are real candidates when
#: their imaginary part is below this (near-double real roots can split into a
#: complex pair of that size by rounding; polishing and the residual decide).
IMAG_TOL = 1e-5

#: Roots are searched for Y = a2^2 up to this value (a2 <= 100 rad).
Y_CEILING = 1e4

#: Bounds of the asymptotic validity of (44)-(47): the third-order expansion
#: treats the amplitudes as small (Taylor series of sin, cos to the cubic term;
#: the neglected fifth-order terms are below a2^2/20 = 1.25 % of the kept cubic
#: ones at a2 = 0.5 rad, and a1 <= 0.3 keeps the spring length 1 + z within 30 %).
VALID_A1_MAX = 0.3
VALID_A2_MAX = 0.5

#: Newton iterations in Y (on g) and then on the four Cartesian equations.
NEWTON_STEPS_Y = 12
NEWTON_STEPS = 4


@dataclass(frozen=True)
class SteadyStates:
    """All steady states of a slow flow, broadcast over its parameter shape S.

    Per-state arrays have shape S + (MAX_STATES,) (eigenvalues S + (7, 4)),
    NaN / False padded, sorted by a2 ascending, then a1.
    """

    a1: np.ndarray
    a2: np.ndarray
    theta1: np.ndarray
    theta2: np.ndarray
    count: np.ndarray           # S: number of isolated states
    stable: np.ndarray          # asymptotically stable (max Re lambda < -tol)
    marginal: np.ndarray        # |max Re lambda| <= tol (see stability.MARGINAL_RTOL)
    eigenvalues: np.ndarray     # S + (7, 4) complex, by decreasing real part
    routh_hurwitz: np.ndarray   # Routh-Hurwitz verdict of section 6
    residual: np.ndarray        # scaled residual of the Cartesian equations
    valid: np.ndarray           # a1 <= VALID_A1_MAX and a2 <= VALID_A2_MAX
    continuum: np.ndarray       # S: a continuum of fixed points exists besides the listed ones

    @property
    def shape(self):
        return self.count.shape

    @property
    def max_real(self) -> np.ndarray:
        """max Re lambda of every state (NaN in padding slots)."""
        return self.eigenvalues[..., 0].real

    @property
    def cartesian(self) -> np.ndarray:
        """States as (u1, v1, u2, v2), shape S + (7, 4)."""
        return slowflow.to_cartesian(np.stack([self.a1, self.theta1, self.a2, self.theta2], -1))

    def take(self, index) -> "SteadyStates":
        """The states of one parameter point (or a sub-array) of S."""
        return SteadyStates(*(getattr(self, f.name)[index] for f in fields(self)))


# --------------------------------------------------------------------------- polynomial

def _polymul(a, b):
    """Product of polynomials stored lowest degree first along the last axis."""
    m, n = a.shape[-1], b.shape[-1]
    out = np.zeros(np.broadcast_shapes(a.shape[:-1], b.shape[:-1]) + (m + n - 1,))
    for i in range(m):
        out[..., i:i + n] += a[..., i:i + 1] * b
    return out


def polynomial(flow: slowflow.SlowFlow) -> np.ndarray:
    """Coefficients of p(Y) (module docstring), lowest degree first, shape S + (8,).

    For F1 = 0 the cubic Y ((sigma2 + gamma Y)^2 + h2^2) - F2^2 is returned
    instead (p divided by D^2), for F2 = 0 the monomial Y (the state a2 = 0).
    """
    values = [getattr(flow, f.name) for f in fields(flow)]
    same = all(isinstance(v, np.ndarray) for v in values) and len({v.shape for v in values}) == 1
    b = flow if same else flow.broadcast()
    h1, h2 = 0.5 * b.c1, 0.5 * b.c2
    s1, s2, al, be, ga, F1, F2 = b.sigma1, b.sigma2, b.alpha, b.beta, b.gamma, b.F1, b.F2
    D = np.stack([s1**2 + h1**2, 2 * al * s1, al**2], -1)
    P = np.stack([s2, ga], -1)
    E = _polymul(P, D)
    E[..., 0] += be * F1**2
    Q = _polymul(E, E)
    Q[..., :5] += (h2**2)[..., None] * _polymul(D, D)
    general = np.zeros(b.c1.shape + (8,))
    general[..., 1:] = Q
    general[..., :5] -= (F2**2)[..., None] * _polymul(D, D)
    cubic = np.zeros_like(general)
    cubic[..., :4] = np.stack([-F2**2, s2**2 + h2**2, 2 * s2 * ga, ga**2], -1)
    monomial = np.zeros_like(general)
    monomial[..., 1] = 1.0
    out = np.where((F1 == 0)[..., None], cubic, general)
    return np.where((F2 == 0)[..., None], monomial, out)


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
    if not (np.any(f1zero) or np.any(f2zero)):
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
                sub = slowflow.SlowFlow(*(getattr(flow, f.name)[live] for f in fields(flow)))
    return z


def _real_roots(coef, flow):
    """Real non-negative candidate roots of each row of ``coef`` (N, 8), padded with NaN.

    Coefficients that cannot matter for Y <= Y_CEILING are dropped from the top;
    the polynomial is rescaled Y = s t so that its roots lie in the unit disc
    (s is Fujiwara's bound), and the roots are the eigenvalues of the companion
    matrix of the monic polynomial in t, one batched eigvals call per degree.
    They are then refined together by Aberth-Ehrlich steps on the factored p
    (``flow`` is the flat flow of the rows).
    """
    N = coef.shape[0]
    out = np.full((N, MAX_STATES), np.nan)
    powers = Y_CEILING ** np.arange(8)
    size = np.abs(coef) * powers
    biggest = size.max(axis=1, keepdims=True)
    kept = size > 1e-13 * biggest
    degree = np.where(kept.any(axis=1), 7 - np.argmax(kept[:, ::-1], axis=1), 0)
    for n in range(1, 8):
        rows = np.nonzero(degree == n)[0]
        if rows.size == 0:
            continue
        c = coef[rows, : n + 1]
        lead = c[:, n:n + 1]
        ratio = np.abs(c[:, :n] / lead)
        k = np.arange(n)
        with np.errstate(divide="ignore"):
            s = np.max(np.where(ratio > 0, ratio ** (1.0 / (n - k)), 0.0), axis=1)
        s = np.where(s > 0, 2.0 * s, 1.0)
        monic = c[:, :n] / lead * s[:, None] ** (k - n)   # b_k of t^n + sum b_k t^k
        comp = np.zeros((rows.size, n, n))
        comp[:, 0, :] = -monic[:, ::-1]
        if n > 1:
            comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
        t = np.linalg.eigvals(comp).astype(complex)
        # rows with a near-real complex pair (possibly two close real roots smeared by the
        # rounding of the expanded coefficients) are refined on the factored p
        # rows where roots crowd (two within CROWD_GAP in the unit disc, one of them near the
        # positive real axis) are refined on the factored p: there the rounding of the
        # expanded coefficients smears close real roots, even into a complex pair
        near_axis = (np.abs(t.imag) < 1e-2) & (t.real > -1e-2)
        gap = np.abs(t[:, :, None] - t[:, None, :]) + 2 * np.eye(n)
        crowded = np.any(near_axis & (gap.min(axis=2) < CROWD_GAP), axis=1)
        hard = np.nonzero(crowded)[0]
        if hard.size:
            sub = slowflow.SlowFlow(*(getattr(flow, f.name)[rows[hard], None] for f in fields(flow)))
            t[hard] = _aberth(t[hard] * s[hard, None], sub) / s[hard, None]
        ok = (np.abs(t.imag) <= IMAG_TOL) & (t.real >= -IMAG_TOL)
        # a close pair of real roots may come out as a complex pair r +- i d: seed its two
        # members at r + d and r - d so that polishing can find both
        seed = t.real + np.sign(t.imag) * np.abs(t.imag)
        Y = np.where(ok, np.maximum(seed, 0.0) * s[:, None], np.nan)
        out[rows, :n] = Y
    return out


# --------------------------------------------------------------------------- states

def _from_Y(Y, flow):
    """Cartesian state (u1, v1, u2, v2) determined by Y = a2^2 (phases from z_i)."""
    h1, h2 = 0.5 * flow.c1, 0.5 * flow.c2
    nu1 = flow.sigma1 + flow.alpha * Y
    d1 = nu1**2 + h1**2
    with np.errstate(divide="ignore", invalid="ignore"):
        u1 = np.where(flow.F1 == 0, 0.0, -flow.F1 * nu1 / d1)
        v1 = np.where(flow.F1 == 0, 0.0, flow.F1 * h1 / d1)
        X = u1**2 + v1**2
        nu2 = flow.sigma2 + flow.beta * X + flow.gamma * Y
        d2 = nu2**2 + h2**2
        u2 = np.where(flow.F2 == 0, 0.0, -flow.F2 * nu2 / d2)
        v2 = np.where(flow.F2 == 0, 0.0, flow.F2 * h2 / d2)
    return np.stack([u1, v1, u2, v2], -1)


def residual(y, flow: slowflow.SlowFlow):
    """Scaled residual of the Cartesian fixed-point equations at ``y[..., 4]``.

    Each of the four equations is divided by the sum of the absolute values of
    its terms (|h u| + |nu v|, |h v| + |nu u| + |F|), so the residual is the
    relative cancellation error, independent of the amplitudes' size; the
    maximum over the equations is returned (0 where all terms vanish).
    """
    y = np.asarray(y, dtype=float)
    u1, v1, u2, v2 = (y[..., i] for i in range(4))
    nu1, nu2 = slowflow.detunings(flow, u1**2 + v1**2, u2**2 + v2**2)
    h1, h2 = 0.5 * flow.c1, 0.5 * flow.c2
    r = slowflow.rhs_cartesian(y, flow)
    scale = np.stack([np.abs(h1 * u1) + np.abs(nu1 * v1),
                      np.abs(h1 * v1) + np.abs(nu1 * u1) + np.abs(flow.F1),
                      np.abs(h2 * u2) + np.abs(nu2 * v2),
                      np.abs(h2 * v2) + np.abs(nu2 * u2) + np.abs(flow.F2)], -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(scale > 0, np.abs(r) / scale, np.abs(r))
    return rel.max(axis=-1)


def _newton_Y(Y, flow, steps=NEWTON_STEPS_Y):
    """Polish roots of g(Y) = Y (nu2^2 + h2^2) - F2^2 (with X = X(Y)) by Newton in Y.

    g is the eliminated equation in its rational form, better conditioned than
    the expanded polynomial. A step is kept only where it lowers |g| relative
    to the size of its terms, so roots at rounding level and folds (g' = 0) are
    never made worse.
    """
    h1sq, h2sq = (0.5 * flow.c1) ** 2, (0.5 * flow.c2) ** 2
    F1sq, F2sq = flow.F1**2, flow.F2**2

    def g_and_slope(Y):
        nu1 = flow.sigma1 + flow.alpha * Y
        d1 = nu1**2 + h1sq
        X = F1sq / d1
        nu2 = flow.sigma2 + flow.beta * X + flow.gamma * Y
        q = nu2**2 + h2sq
        g = Y * q - F2sq
        slope = q + 2 * Y * nu2 * (flow.gamma - 2 * flow.beta * flow.alpha * nu1 * X / d1)
        return g, slope, np.abs(g) / (Y * q + F2sq)

    with np.errstate(divide="ignore", invalid="ignore"):
        g, slope, rel = g_and_slope(Y)
        for _ in range(steps):
            trial = np.maximum(Y - g / slope, 0.0)
            g_t, slope_t, rel_t = g_and_slope(trial)
            better = np.isfinite(rel_t) & (rel_t < rel)
            # go on while some candidate still converges (at a double root |g| falls by
            # ~4 per step); candidates far from any real root stall and do not hold it up
            if not np.any(better & (rel > 1e-15) & (rel_t < 0.5 * rel)):
                Y = np.where(better, trial, Y)
                break
            Y = np.where(better, trial, Y)
            g, slope, rel = (np.where(better, a, b) for a, b in ((g_t, g), (slope_t, slope), (rel_t, rel)))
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
    sub = slowflow.SlowFlow(*(np.broadcast_to(getattr(flow, f.name), res.shape)[active] for f in fields(flow)))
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
        if not np.any(better):
            break
        ya = np.where(better[..., None], trial, ya)
        ra = np.where(better, res_trial, ra)
    y, res = y.copy(), res.copy()
    y[active], res[active] = ya, ra
    return y, res


def _flat_flow(flow, n):
    b = flow.broadcast()
    return slowflow.SlowFlow(*(np.reshape(getattr(b, f.name), (n,)) for f in fields(b)))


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


def solve(flow: slowflow.SlowFlow) -> SteadyStates:
    """Every steady state of ``flow`` with its stability, for every parameter point.

    Vectorised: the parameters of ``flow`` may be arrays of any common shape S;
    the heavy parts (companion eigenvalues, Newton, Jacobian eigenvalues) are
    batched numpy calls over all points.
    """
    S = flow.broadcast().c1.shape
    N = int(np.prod(S))
    flat = _flat_flow(flow, N)
    Y = _real_roots(polynomial(flat).reshape(N, 8), flat)
    row, slot = np.nonzero(np.isfinite(Y))
    cand = slowflow.SlowFlow(*(getattr(flat, f.name)[row] for f in fields(flat)))
    y0 = _from_Y(_newton_Y(Y[row, slot], cand), cand)
    ok = np.all(np.isfinite(y0), axis=-1)
    y, res = _newton(np.where(ok[:, None], y0, 0.0), cand)
    ok &= res <= RESIDUAL_TOL
    polar = np.full((N, MAX_STATES, 4), np.nan)
    resid = np.full((N, MAX_STATES), np.nan)
    polar[row[ok], slot[ok]] = slowflow.to_polar(y[ok])
    resid[row[ok], slot[ok]] = res[ok]
    # order by a2 then a1 (NaN last), merge duplicates of one root, order again
    table = np.concatenate([polar, resid[..., None]], axis=-1)          # (N, 7, 5)
    order = np.lexsort((table[..., 0], table[..., 2]), axis=-1)
    table = np.take_along_axis(table, order[..., None], axis=1)
    Ysorted = table[..., 2] ** 2
    prev = np.concatenate([np.full((N, 1), np.nan), Ysorted[:, :-1]], axis=1)
    dup = (np.abs(Ysorted - prev) <= DEDUPE_RTOL * Ysorted) | ((Ysorted == 0) & (prev == 0))
    if np.any(dup):
        table[dup] = np.nan
        order = np.argsort(np.isnan(table[..., 2]), axis=-1, kind="stable")
        table = np.take_along_axis(table, order[..., None], axis=1)
    a1, th1, a2, th2, resid = (table[..., i] for i in range(5))
    found = np.isfinite(a2)
    # stability of the found states only (compact stack of 4x4 Jacobians)
    row, slot = np.nonzero(found)
    at = slowflow.SlowFlow(*(getattr(flat, f.name)[row] for f in fields(flat)))
    st = stability.of_states(slowflow.to_cartesian(
        np.stack([a1[found], th1[found], a2[found], th2[found]], -1)), at)
    stable = np.zeros((N, MAX_STATES), bool)
    marginal, rh = stable.copy(), stable.copy()
    lam = np.full((N, MAX_STATES, 4), np.nan + 0j)
    stable[found], marginal[found], rh[found], lam[found] = st.stable, st.marginal, st.routh_hurwitz, st.eigenvalues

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


def solve_scene(scene) -> SteadyStates:
    """Steady states of a :class:`~pendres.params.Scene` (its params and coefficient set)."""
    return solve(slowflow.SlowFlow.from_params(scene.params, scene.coefficients))


# --------------------------------------------------------------------------- reporting

def records(states: SteadyStates, only_stable: bool = False) -> list[dict]:
    """The states of one parameter point as plain dicts (JSON-ready)."""
    if states.count.ndim:
        raise ValueError("records() takes the states of one parameter point")
    out = []
    for k in range(int(states.count)):
        if only_stable and not states.stable[k]:
            continue
        out.append({
            "a1": float(states.a1[k]), "a2": float(states.a2[k]),
            "theta1": float(states.theta1[k]), "theta2": float(states.theta2[k]),
            "stable": bool(states.stable[k]), "marginal": bool(states.marginal[k]),
            "routh_hurwitz": bool(states.routh_hurwitz[k]),
            "max_real": float(states.max_real[k]),
            "eigenvalues": [[float(z.real), float(z.imag)] for z in states.eigenvalues[k]],
            "residual": float(states.residual[k]), "valid": bool(states.valid[k]),
        })
    return out


def report(scene, states: SteadyStates, only_stable: bool = False) -> dict:
    """``{"parameters", "coefficients", "continuum", "roots"}`` for ``--format json``."""
    return {"parameters": scene.params.attrs(), "coefficients": scene.coefficients,
            "continuum": bool(states.continuum), "roots": records(states, only_stable)}


def table(scene, states: SteadyStates, only_stable: bool = False) -> str:
    """A plain-text table of the states of one parameter point."""
    rows = records(states, only_stable)
    which = "stable steady states" if only_stable else "steady states"
    head = (f"{len(rows)} {which} of {int(states.count)} "
            f"(coefficients: {scene.coefficients}; sigma1 = {scene.params.sigma1:g}, "
            f"sigma2 = {scene.params.sigma2:g})")
    lines = [head]
    if bool(states.continuum):
        lines.append("note: a continuum of fixed points also exists (F_i = 0 and c_i = 0 "
                     "for an undamped, unforced mode); only isolated states are listed")
    lines.append(f"{'a1':>12} {'a2':>12} {'theta1':>10} {'theta2':>10} {'stable':>8} "
                 f"{'max Re lam':>12} {'residual':>10} {'valid':>6}")
    for r in rows:
        verdict = "marginal" if r["marginal"] else ("yes" if r["stable"] else "no")
        lines.append(f"{r['a1']:12.6g} {r['a2']:12.6g} {r['theta1']:10.5f} {r['theta2']:10.5f} "
                     f"{verdict:>8} {r['max_real'] + 0.0:12.4e} {r['residual']:10.2e} "
                     f"{'yes' if r['valid'] else 'no':>6}")
    return "\n".join(lines)


def write_hdf5(path, scene, states: SteadyStates, command: str | None = None) -> None:
    """Every state of one parameter point to HDF5 (dimension ``root``; xarray-openable)."""
    from . import io_hdf5
    n = int(states.count)
    with io_hdf5.atomic_file(path) as f:
        io_hdf5.set_attrs(f, io_hdf5.standard_attrs(scene, command))
        f.attrs["kind"] = "steady_states"
        f.attrs["continuum"] = np.int8(bool(states.continuum))
        f.attrs["valid_a1_max"] = VALID_A1_MAX
        f.attrs["valid_a2_max"] = VALID_A2_MAX
        io_hdf5.add_scale(f, "root", np.arange(n), attrs={"long_name": "steady state, by a2 ascending"})
        io_hdf5.add_scale(f, "eigenvalue", np.arange(4), attrs={"long_name": "by decreasing real part"})
        for name, units in (("a1", "1"), ("a2", "rad"), ("theta1", "rad"), ("theta2", "rad")):
            io_hdf5.add_array(f, name, getattr(states, name)[:n], dims=("root",), attrs={"units": units})
        for name in ("stable", "marginal", "routh_hurwitz", "valid"):
            io_hdf5.add_array(f, name, getattr(states, name)[:n].astype(np.int8), dims=("root",))
        io_hdf5.add_array(f, "residual", states.residual[:n], dims=("root",))
        io_hdf5.add_array(f, "max_real", states.max_real[:n], dims=("root",))
        io_hdf5.add_array(f, "eigenvalue_real", states.eigenvalues[:n].real, dims=("root", "eigenvalue"))
        io_hdf5.add_array(f, "eigenvalue_imag", states.eigenvalues[:n].imag, dims=("root", "eigenvalue"))
