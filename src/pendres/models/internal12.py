"""Slow flow of the internal resonance 1 = 2w with the kinematic excitation px = 1.

Model ``internal-1:2`` (scene key ``model: internal-1:2``).  When the spring's natural
frequency (1) is twice the swing's (w), the spring mode driven by the vertical support motion
rx cos(px tau) excites the swing parametrically, and the swing feeds energy back through the
centrifugal term (1 + z) phi'^2 and the gravity term w^2 (1 - cos phi) (autoparametric
resonance).  The multiple-scale derivation (``scripts/derive_slowflow.py --set 1~2w,px~1``,
orderings in its comment above ``INTERNAL12_SCALING``: amplitudes O(eps), damping O(eps),
forcing O(eps^2), one solvability order) gives, with the first-order solution

    z ~ a1 cos(px tau - theta1),   phi ~ a2 cos(px tau / 2 - theta2),

and the Cartesian state (u_j, v_j) = (a_j cos theta_j, a_j sin theta_j):

    u1' = -c1/2 u1 - sigma1 v1 + q u2 v2                       sigma1 = px - 1
    v1' = sigma1 u1 - c1/2 v1 - q/2 (u2^2 - v2^2) + F1          F1 = rx px^2 / 2
    u2' = -c2/2 u2 - nu v2 + kappa/2 (u1 v2 - v1 u2)             nu = px/2 - w
    v2' = nu u2 - c2/2 v2 + kappa/2 (u1 u2 + v1 v2) + F2         F2 = f2 / (2 w)

with q = 3 w^2 / 4 and kappa = (w - 2)/2 (``internal12_coefficients``, generated; at
w = 1/2: q = 3/16, kappa = -3/4).  nu is the swing's detuning from half the excitation
frequency: 2 nu = sigma1 + (1 - 2w).

Autonomy: the slow flow has no explicit time dependence only if every excitation is at
px (the z-mode) or px/2 (the swing).  The moment f2 cos(p2 tau) therefore enters only at
p2 = px/2 (checked to 1e-9); with f2 > 0 at any other p2 the scene is refused with that
reason.  f1 (at p1) and ry (at py) enter the eps^2 equations only as non-resonant forced
responses, which ``initial_state`` / ``reconstruct`` take out / add back as the primary model
does; p1 near 1, px/2 or w and py near w, 1 - w, 1 + w, 1 (resonances of the spring or the
swing) are refused.  The parametric term rx px^2 cos(px tau) sin(phi) of (14) is O(eps^3)
in these orderings and is left out (it is smaller than the quadratic coupling by a factor
of order c1).

Steady states (``solve``), complete by construction.  In complex form Z_j = (u_j - i v_j)/2
the fixed-point equations are

    0 = -(i sigma1 + c1/2) Z1 + i q Z2^2 - i F1/2
    0 = -(i nu + c2/2) Z2 - i kappa Z1 conj(Z2) - i F2/2

The first gives Z1 = (q Z2^2 - F1/2) / D with D = sigma1 - i c1/2; put into the second,
(G + H s) Z2 + K conj(Z2) = -L with s = |Z2|^2, G = D (nu - i c2/2), H = kappa q,
K = -kappa F1/2, L = D F2/2.  For given s that is a linear 2x2 system for (Z2, conj Z2),
whose solution must have |Z2|^2 = s:

    P(s) = |L|^2 (|g|^2 + K^2) - 2 K Re(L^2 conj g) - s (|g|^2 - K^2)^2 = 0,  g = G + H s,

a polynomial of degree 5 (leading coefficient -H^4 != 0).  Every real root s >= 0 gives one
state.  Degenerate cases, exact: F2 = 0 (L = 0): the trivial-swing state Z2 = 0,
Z1 = -F1/(2D), and the coupled states |g(s)| = |K| (a quadratic: the swing's amplitude
saturates the spring's at a1 = 2 sqrt(4 nu^2 + c2^2) / (2 - w)), each with Z2 and -Z2 (the
swing's phase is fixed only modulo pi: two distinct fixed points); D = 0 (sigma1 = c1 = 0):
Z2 = +-sqrt(F1/(2q)).  A continuum of fixed points (F1 = F2 = 0 with an undamped resonant
mode) is flagged.  Every state is polished by Newton on the Cartesian equations.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import math

import numpy as np
from numba import njit

from .. import stability
from ..errors import OutsideValidityError, SceneError
from ..steady import RESIDUAL_TOL, VALID_A1_MAX, VALID_A2_MAX, SteadyStates
from . import internal12_coefficients as _coef

NAME = "internal-1:2"

#: Root slots: 5 roots of P (generic), or 1 + 2 x 2 (F2 = 0), or 2 (D = 0).
MAX_STATES = 5

#: The model holds near 1 = 2w: |w - 1/2| at most this (its detuning 1 - 2w is treated
#: as O(eps); beyond it the primary model (44)-(47), which refuses |w - 1/2| < 0.05, applies).
W_GAP = 0.1

#: p2 must equal px/2 to this absolute tolerance when f2 > 0 (autonomy).
P2_TOL = 1e-9

#: Half-width of the bands around the resonances of the non-resonant excitations f1, ry.
EXCITATION_GAP = 0.05

#: Companion eigenvalues s are real candidates when |Im s| <= IMAG_TOL * (1 + |s|) ...
IMAG_TOL = 1e-5
#: ... and a polished state is kept when its scaled residual is at most RESIDUAL_TOL.

NEWTON_STEPS = 6


@dataclass(frozen=True)
class CoefficientSet:
    name: str
    source: str


COEFFICIENT_SETS = {"derived": CoefficientSet(
    "derived", "scripts/derive_slowflow.py --set 1~2w,px~1 (src/pendres/models/internal12_coefficients.py)")}


@dataclass(frozen=True)
class Flow:
    """Parameters of the 1:2 slow flow; floats or broadcastable arrays."""

    c1: np.ndarray
    c2: np.ndarray
    sigma1: np.ndarray   # px - 1
    nu: np.ndarray       # px/2 - w
    F1: np.ndarray       # rx px^2 / 2
    F2: np.ndarray       # f2 / (2 w)
    q: np.ndarray        # 3 w^2 / 4
    kappa: np.ndarray    # (w - 2) / 2

    def broadcast(self) -> "Flow":
        arrays = np.broadcast_arrays(*(np.asarray(getattr(self, f.name), float) for f in fields(self)))
        return Flow(*arrays)

    def take(self, index) -> "Flow":
        b = self.broadcast()
        return Flow(*(getattr(b, f.name)[index] for f in fields(b)))

    @property
    def shape(self):
        return np.broadcast_shapes(*(np.shape(getattr(self, f.name)) for f in fields(self)))


_FIELDS = tuple(f.name for f in fields(Flow))


def check(params) -> None:
    """Refuse scenes that the 1:2 slow flow does not describe (OutsideValidityError)."""
    w, px = params.w, params.px
    if abs(w - 0.5) > W_GAP:
        raise OutsideValidityError(
            f"params.w: got {w:g}, expected |w - 1/2| <= {W_GAP:g} for model {NAME} (it "
            "describes the internal resonance 1 = 2w; away from it use model primary)")
    if params.f2 > 0 and abs(params.p2 - px / 2) > P2_TOL:
        raise OutsideValidityError(
            f"params.p2: got {params.p2:g}, expected p2 = px/2 = {px / 2:g} when f2 > 0 for "
            f"model {NAME}: a moment at any other frequency makes the slow flow "
            "non-autonomous (the swing responds at px/2)")
    g = EXCITATION_GAP
    if params.f1 > 0:
        for target, what in ((1.0, "1 (the spring's frequency)"), (px / 2, "px/2"), (w, "w")):
            if abs(params.p1 - target) < g:
                raise OutsideValidityError(
                    f"params.p1: got {params.p1:g}, expected p1 at least {g:g} away from {what} "
                    f"when f1 > 0: model {NAME} treats the f1 excitation as non-resonant")
    if params.ry > 0:
        for target, what in ((w, "w"), (abs(1 - w), "|1 - w|"), (1 + w, "1 + w"),
                             (1.0, "1")):
            if abs(params.py - target) < g:
                raise OutsideValidityError(
                    f"params.py: got {params.py:g}, expected py at least {g:g} away from {what} "
                    f"when ry > 0: model {NAME} treats the ry excitation as non-resonant")


#: The scene parameters the slow flow depends on (what sweeps and maps may vary).
PARAMETERS = ("sigma1", "px", "w", "c1", "c2", "rx", "f2")


def flow(params, coefficients: str = "derived", **overrides) -> Flow:
    """The slow flow of a :class:`~pendres.params.Params`; ``overrides`` replace parameters
    (sigma1 or px, w, c1, c2, rx, f2) by arrays, so one Flow describes a sweep or a grid."""
    if coefficients not in COEFFICIENT_SETS:
        raise SceneError("coefficients", coefficients,
                         "one of " + ", ".join(COEFFICIENT_SETS) + f" for model {NAME}")
    check(params)
    unknown = set(overrides) - set(PARAMETERS)
    if unknown:
        raise ValueError(f"the {NAME} slow flow does not depend on {sorted(unknown)}")
    if "px" in overrides and "sigma1" in overrides:
        raise ValueError("give px or sigma1, not both")
    v = {"w": params.w, "c1": params.c1, "c2": params.c2, "rx": params.rx, "f2": params.f2,
         "px": params.px}
    if "sigma1" in overrides:
        overrides["px"] = 1.0 + np.asarray(overrides.pop("sigma1"), float)
    v.update({k: np.asarray(x, dtype=float) for k, x in overrides.items()})
    w = np.asarray(v["w"], float)
    bad = np.atleast_1d(np.abs(w - 0.5) > W_GAP)
    if bad.any():
        raise OutsideValidityError(
            f"params.w: got {np.atleast_1d(w)[bad][0]:g}, expected |w - 1/2| <= {W_GAP:g} for "
            f"model {NAME}")
    px = np.asarray(v["px"], float)
    return Flow(c1=np.asarray(v["c1"], float), c2=np.asarray(v["c2"], float),
                sigma1=px - 1.0, nu=px / 2 - w, F1=_coef.F1(np.asarray(v["rx"], float), px),
                F2=_coef.F2(np.asarray(v["f2"], float), w), q=_coef.q(w), kappa=_coef.kappa(w))


# --------------------------------------------------------------------------- vector field

def rhs(y, fl: Flow):
    """Cartesian slow flow, ``y[..., 4] = (u1, v1, u2, v2)`` -> ``(..., 4)`` (broadcasting)."""
    y = np.asarray(y, dtype=float)
    u1, v1, u2, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    h1, h2, k2 = 0.5 * fl.c1, 0.5 * fl.c2, 0.5 * fl.kappa
    return np.stack([-h1 * u1 - fl.sigma1 * v1 + fl.q * u2 * v2,
                     fl.sigma1 * u1 - h1 * v1 - 0.5 * fl.q * (u2 * u2 - v2 * v2) + fl.F1,
                     -h2 * u2 - fl.nu * v2 + k2 * (u1 * v2 - v1 * u2),
                     fl.nu * u2 - h2 * v2 + k2 * (u1 * u2 + v1 * v2) + fl.F2], axis=-1)


def jacobian(y, fl: Flow):
    """d rhs / d y, shape ``(..., 4, 4)``."""
    y = np.asarray(y, dtype=float)
    u1, v1, u2, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    h1, h2, k2, q = 0.5 * fl.c1, 0.5 * fl.c2, 0.5 * fl.kappa, fl.q
    shape = np.broadcast(u1, h1, fl.nu, q).shape
    J = np.zeros(shape + (4, 4))
    J[..., 0, 0] = -h1
    J[..., 0, 1] = -fl.sigma1
    J[..., 0, 2] = q * v2
    J[..., 0, 3] = q * u2
    J[..., 1, 0] = fl.sigma1
    J[..., 1, 1] = -h1
    J[..., 1, 2] = -q * u2
    J[..., 1, 3] = q * v2
    J[..., 2, 0] = k2 * v2
    J[..., 2, 1] = -k2 * u2
    J[..., 2, 2] = -h2 - k2 * v1
    J[..., 2, 3] = -fl.nu + k2 * u1
    J[..., 3, 0] = k2 * u2
    J[..., 3, 1] = k2 * v2
    J[..., 3, 2] = fl.nu + k2 * u1
    J[..., 3, 3] = -h2 + k2 * v1
    return J


@njit(cache=True)
def kernel(t, y, p, out):
    """dy/dt of the Cartesian slow flow for one parameter point (t unused: autonomous).

    ``p`` = ``parameter_vector(flow)`` = (c1, c2, sigma1, nu, F1, F2, q, kappa).
    """
    u1, v1, u2, v2 = y[0], y[1], y[2], y[3]
    h1, h2, s1, nu, F1, F2, q, k2 = 0.5 * p[0], 0.5 * p[1], p[2], p[3], p[4], p[5], p[6], 0.5 * p[7]
    out[0] = -h1 * u1 - s1 * v1 + q * u2 * v2
    out[1] = s1 * u1 - h1 * v1 - 0.5 * q * (u2 * u2 - v2 * v2) + F1
    out[2] = -h2 * u2 - nu * v2 + k2 * (u1 * v2 - v1 * u2)
    out[3] = nu * u2 - h2 * v2 + k2 * (u1 * u2 + v1 * v2) + F2


def parameter_vector(fl: Flow) -> np.ndarray:
    """The kernel's ``p`` (8,) for a flow of one parameter point."""
    return np.array([float(np.asarray(getattr(fl, k)).reshape(())) for k in _FIELDS])


def residual(y, fl: Flow):
    """Scaled residual of the fixed-point equations: each equation divided by the sum of the
    absolute values of its terms; the maximum over the four (0 where all terms vanish)."""
    y = np.asarray(y, dtype=float)
    u1, v1, u2, v2 = y[..., 0], y[..., 1], y[..., 2], y[..., 3]
    h1, h2, k2, q = np.abs(0.5 * fl.c1), np.abs(0.5 * fl.c2), np.abs(0.5 * fl.kappa), np.abs(fl.q)
    s1, nu = np.abs(fl.sigma1), np.abs(fl.nu)
    au1, av1, au2, av2 = np.abs(u1), np.abs(v1), np.abs(u2), np.abs(v2)
    scale = np.stack([h1 * au1 + s1 * av1 + q * au2 * av2,
                      s1 * au1 + h1 * av1 + 0.5 * q * (u2 * u2 + v2 * v2) + np.abs(fl.F1),
                      h2 * au2 + nu * av2 + k2 * (au1 * av2 + av1 * au2),
                      nu * au2 + h2 * av2 + k2 * (au1 * au2 + av1 * av2) + np.abs(fl.F2)], -1)
    r = np.abs(rhs(y, fl))
    return np.max(np.where(scale > 0, r / np.where(scale > 0, scale, 1.0), r), axis=-1)


# --------------------------------------------------------------------------- steady states

def _flat(fl: Flow):
    b = fl.broadcast()
    S = b.c1.shape
    return {k: getattr(b, k).reshape(-1) for k in _FIELDS}, S


def _polymul(a, b):
    """Row-wise product of coefficient arrays (ascending powers), shapes (N, m), (N, n)."""
    out = np.zeros((a.shape[0], a.shape[1] + b.shape[1] - 1), dtype=np.result_type(a, b))
    for i in range(a.shape[1]):
        out[:, i:i + b.shape[1]] += a[:, i:i + 1] * b
    return out


def polynomial(fl: Flow) -> np.ndarray:
    """Coefficients of P(s), s = a2^2 / 4 = |Z2|^2, ascending powers, shape S + (6,)."""
    p, S = _flat(fl)
    return _poly_rows(p).reshape(S + (6,))


def _complex_parts(p):
    D = p["sigma1"] - 0.5j * p["c1"]
    G = D * (p["nu"] - 0.5j * p["c2"])
    H = p["kappa"] * p["q"]
    K = -0.5 * p["kappa"] * p["F1"]
    L = 0.5 * D * p["F2"]
    return D, G, H, K, L


def _poly_rows(p):
    D, G, H, K, L = _complex_parts(p)
    N = D.shape[0]
    Gr, Gi = G.real, G.imag
    m = np.stack([Gr**2 + Gi**2, 2 * Gr * H, H**2], -1)                 # |g|^2
    L2 = L * L
    reL2g = np.stack([L2.real * Gr + L2.imag * Gi, L2.real * H], -1)   # Re(L^2 conj g)
    mk = m.copy()
    mk[:, 0] -= K**2
    P = np.zeros((N, 6))
    absL2 = np.abs(L)**2
    P[:, :3] += absL2[:, None] * m
    P[:, 0] += absL2 * K**2
    P[:, :2] -= 2 * K[:, None] * reL2g
    P[:, 1:] -= _polymul(mk, mk)
    return P


def _roots_deg5(P):
    """Complex roots of the degree-5 rows P (N, 6) (leading coefficient nonzero), (N, 5)."""
    N = P.shape[0]
    C = np.zeros((N, 5, 5))
    C[:, np.arange(1, 5), np.arange(4)] = 1.0
    C[:, :, -1] = -P[:, :5] / P[:, 5:6]
    return np.linalg.eigvals(C)


def _candidates(p):
    """Candidate states (N, MAX_STATES, 4) Cartesian (NaN = empty) and the continuum flag."""
    D, G, H, K, L = _complex_parts(p)
    N = D.shape[0]
    Z1 = np.full((N, MAX_STATES), np.nan + 0j)
    Z2 = np.full((N, MAX_STATES), np.nan + 0j)
    continuum = np.zeros(N, bool)
    F1h, F2h = 0.5 * p["F1"], 0.5 * p["F2"]
    q, kap, nu, h2 = p["q"], p["kappa"], p["nu"], 0.5 * p["c2"]
    d0 = D == 0
    l0 = (L == 0) & ~d0
    gen = ~d0 & ~l0
    # --- generic: the roots of P
    if gen.any():
        i = np.nonzero(gen)[0]
        P = _poly_rows({k: v[i] for k, v in p.items()})
        s = _roots_deg5(P)
        real = (np.abs(s.imag) <= IMAG_TOL * (1 + np.abs(s))) & (s.real >= -IMAG_TOL)
        s = np.where(real, np.maximum(s.real, 0.0), np.nan)
        g = G[i, None] + H[i, None] * s
        det = np.abs(g)**2 - K[i, None]**2
        Li = L[i, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            z2 = (-Li * np.conj(g) + K[i, None] * np.conj(Li)) / det
        Z2[i] = z2
        Z1[i] = (q[i, None] * z2**2 - F1h[i, None]) / D[i, None]
    # --- F2 = 0: trivial swing + saturated (coupled) states, each with +-Z2
    if l0.any():
        i = np.nonzero(l0)[0]
        Z2[i, 0] = 0.0
        Z1[i, 0] = -F1h[i] / D[i]
        Gr, Gi, Hi, Ki = G[i].real, G[i].imag, H[i], K[i]
        disc = Ki**2 - Gi**2
        root = np.sqrt(np.where(disc >= 0, disc, np.nan))
        for j, sign in enumerate((1.0, -1.0)):
            s = (-Gr + sign * root) / Hi
            ok = (s > 0) & (Ki != 0) & ~((j == 1) & (root == 0))
            g = G[i] + Hi * s
            chi = 0.5 * np.angle(-Ki / np.where(ok, g, 1.0))
            z2 = np.where(ok, np.sqrt(np.where(ok, s, 0.0)) * np.exp(1j * chi), np.nan)
            for k, zz in ((1 + 2 * j, z2), (2 + 2 * j, -z2)):
                Z2[i, k] = zz
                Z1[i, k] = (q[i] * zz**2 - F1h[i]) / D[i]
        # F1 = F2 = 0 with g(s) = 0 for some s > 0: a circle of fixed points
        s0 = -Gr / Hi
        continuum[i] = (Ki == 0) & (Gi == 0) & (s0 > 0)
    # --- D = 0 (sigma1 = c1 = 0): q Z2^2 = F1/2
    if d0.any():
        i = np.nonzero(d0)[0]
        r = np.sqrt(F1h[i] / q[i])
        ok = r > 0
        for k, zz in ((0, r), (1, -r)):
            zz = np.where(ok, zz, np.nan) + 0j
            Z2[i, k] = zz
            Z1[i, k] = ((-1j * nu[i] - h2[i]) * zz - 1j * F2h[i]) / (1j * kap[i] * np.conj(zz))
        continuum[i] = (F1h[i] == 0) & (F2h[i] == 0)
    y = np.stack([2 * Z1.real, -2 * Z1.imag, 2 * Z2.real, -2 * Z2.imag], -1)
    return y, continuum


def _newton(y, p):
    """Newton on the Cartesian equations, (M, 4) states with flat parameters p (M,)."""
    fl = Flow(**p)
    res = residual(y, fl)
    for _ in range(NEWTON_STEPS):
        active = (res > 1e-14) & np.isfinite(res)
        if not active.any():
            break
        J = jacobian(y, fl)
        r = rhs(y, fl)
        Js = np.where(active[:, None, None], J, np.eye(4))
        try:
            step = np.linalg.solve(Js, r[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = (np.linalg.pinv(Js) @ r[..., None])[..., 0]
        trial = y - np.where(active[:, None], step, 0.0)
        rt = residual(trial, fl)
        better = rt < res
        if not better.any():
            break
        y = np.where(better[:, None], trial, y)
        res = np.where(better, rt, res)
    return y, res


def solve(fl: Flow) -> SteadyStates:
    """Every steady state of the 1:2 slow flow with its stability, for every parameter point
    (shape S of the flow); slots S + (MAX_STATES,), NaN padded, sorted by a2 then a1."""
    p, S = _flat(fl)
    N = p["c1"].shape[0]
    y, continuum = _candidates(p)
    row, slot = np.nonzero(np.isfinite(y).all(-1))
    sub = {k: v[row] for k, v in p.items()}
    ys, res = _newton(y[row, slot], sub)
    ok = res <= RESIDUAL_TOL
    table = np.full((N, MAX_STATES, 5), np.nan)
    polar = np.stack([np.hypot(ys[:, 0], ys[:, 1]), np.arctan2(ys[:, 1], ys[:, 0]),
                      np.hypot(ys[:, 2], ys[:, 3]), np.arctan2(ys[:, 3], ys[:, 2]), res], -1)
    table[row[ok], slot[ok]] = polar[ok]
    cart = np.full((N, MAX_STATES, 4), np.nan)
    cart[row[ok], slot[ok]] = ys[ok]
    # merge duplicates (a double root at a fold, found twice): same Cartesian state
    scale = 1e-7 * (1.0 + np.nanmax(np.abs(cart), axis=(1, 2), initial=0.0))
    for a in range(MAX_STATES):
        for b in range(a + 1, MAX_STATES):
            dup = np.max(np.abs(cart[:, a] - cart[:, b]), axis=-1) <= scale
            table[dup, b] = np.nan
            cart[dup, b] = np.nan
    rows = np.arange(N)[:, None]
    order = np.lexsort((table[..., 3], table[..., 0], table[..., 2]), axis=-1)
    table, cart = table[rows, order], cart[rows, order]
    found = np.isfinite(table[..., 2])
    r2, s2 = np.nonzero(found)
    st = stability.of_jacobian(jacobian(cart[r2, s2], Flow(**{k: v[r2] for k, v in p.items()})))
    stable = np.zeros((N, MAX_STATES), bool)
    marginal, rh = stable.copy(), stable.copy()
    lam = np.full((N, MAX_STATES, 4), np.nan + 0j)
    stable[r2, s2], marginal[r2, s2], rh[r2, s2], lam[r2, s2] = (
        st.stable, st.marginal, st.routh_hurwitz, st.eigenvalues)
    a1, th1, a2, th2, resid = (table[..., k] for k in range(5))

    def shaped(x):
        return x.reshape(S + x.shape[1:])

    return SteadyStates(
        a1=shaped(a1), a2=shaped(a2), theta1=shaped(th1), theta2=shaped(th2),
        count=shaped(found.sum(axis=1)), stable=shaped(stable), marginal=shaped(marginal),
        eigenvalues=shaped(lam), routh_hurwitz=shaped(rh), residual=shaped(resid),
        valid=shaped(found & (a1 <= VALID_A1_MAX) & (a2 <= VALID_A2_MAX)),
        continuum=shaped(continuum))


def saturation_amplitude(fl: Flow):
    """a1 on the coupled branch with f2 = 0: |Z1| = |nu - i c2/2| / |kappa|, so
    a1 = 2 |nu - i c2/2| / |kappa| = sqrt(4 nu^2 + c2^2) / |kappa|, whatever the forcing."""
    return 2.0 * np.hypot(fl.nu, 0.5 * fl.c2) / np.abs(fl.kappa)


def threshold_forcing(fl: Flow):
    """F1 (= rx px^2 / 2) at which the trivial-swing state (a1 = F1 / |D|, f2 = 0) reaches the
    saturation amplitude: there it loses stability to the swing (|g(0)| = |K|, s = 0 is a
    root) and the coupled branch bifurcates from it."""
    D = np.hypot(fl.sigma1, 0.5 * fl.c1)
    return saturation_amplitude(fl) * D


# --------------------------------------------------------------------------- first order

def _forced(params, t):
    from ..modulation import forced_response
    return forced_response(params, t)


def initial_state(params, initial, t0: float = 0.0, subtract_forced: bool = True) -> np.ndarray:
    """Cartesian slow state at ``t0`` matching the state ``initial`` (z, zdot, phi, phidot)
    through z ~ a1 cos(px t - theta1), phi ~ a2 cos(px t/2 - theta2) (first order: zdot ~
    -a1 sin, phidot ~ -w a2 sin), after the non-resonant responses to f1, ry are removed."""
    z, zd, ph, phd = initial.z, initial.zdot, initial.phi, initial.phidot
    if subtract_forced:
        fz, fzd, fph, fphd = (float(x) for x in _forced(params, t0))
        z, zd, ph, phd = z - fz, zd - fzd, ph - fph, phd - fphd
    a1, P1 = math.hypot(z, zd), math.atan2(-zd, z)
    a2, P2 = math.hypot(ph, phd / params.w), math.atan2(-phd / params.w, ph)
    th1 = params.px * t0 - P1
    th2 = 0.5 * params.px * t0 - P2
    return np.array([a1 * math.cos(th1), a1 * math.sin(th1), a2 * math.cos(th2), a2 * math.sin(th2)])


def reconstruct(params, slow, t, add_forced: bool = True):
    """First-order motion (z, zdot, phi, phidot) of slow states ``slow`` (..., 4) at ``t``."""
    slow = np.asarray(slow, dtype=float)
    t = np.asarray(t, dtype=float)
    a1 = np.hypot(slow[..., 0], slow[..., 1])
    a2 = np.hypot(slow[..., 2], slow[..., 3])
    ph1 = params.px * t - np.arctan2(slow[..., 1], slow[..., 0])
    ph2 = 0.5 * params.px * t - np.arctan2(slow[..., 3], slow[..., 2])
    out = [a1 * np.cos(ph1), -a1 * np.sin(ph1), a2 * np.cos(ph2), -params.w * a2 * np.sin(ph2)]
    if add_forced:
        out = [x + f for x, f in zip(out, _forced(params, t))]
    return tuple(out)


# --------------------------------------------------------------------------- model object

class Internal12Model:
    """The model object of the slow-flow model interface (``pendres.models``)."""

    name = NAME
    description = ("internal resonance 1 = 2w with the vertical support motion at px = 1 "
                   "(quadratic slow flow; swing at px/2)")
    state_names = ("u1", "v1", "u2", "v2")
    amplitudes = ("a1", "a2")
    phases = ("theta1", "theta2")
    parameters = PARAMETERS
    coefficient_sets = COEFFICIENT_SETS
    valid_max = {"a1": VALID_A1_MAX, "a2": VALID_A2_MAX}
    resonances = ("1~2w", "px~1", "p2~w")
    max_states = MAX_STATES
    Flow = Flow

    check = staticmethod(check)
    flow = staticmethod(flow)
    rhs = staticmethod(rhs)
    jacobian = staticmethod(jacobian)
    kernel = staticmethod(kernel)
    parameter_vector = staticmethod(parameter_vector)
    solve = staticmethod(solve)
    residual = staticmethod(residual)
    initial_state = staticmethod(initial_state)
    reconstruct = staticmethod(reconstruct)


INTERNAL12 = Internal12Model()
