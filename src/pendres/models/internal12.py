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
does; near their resonances (p1 = 1, py = w, ...: ``pendres.resonances``) the commands warn.  The parametric term rx px^2 cos(px tau) sin(phi) of (14) is O(eps^3)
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
saturates the spring's at a1 = 2 sqrt(4 nu^2 + c2^2) / (2 - w)); D = 0 (sigma1 = c1 = 0):
Z2 = +-sqrt(F1/(2q)).  Mirror images: with f2 = 0 the equations are invariant under
phi -> -phi, so every state with a2 > 0 has a mirror image Z2 -> -Z2 (theta2 + pi), the same
motion reflected; only the representative with |theta2| <= pi/2 is listed ("complete up to
the mirror image").  A continuum of fixed points (F1 = F2 = 0 with an undamped resonant
mode) is flagged.  Every state is polished by Newton on the Cartesian equations.
"""

from __future__ import annotations

from dataclasses import dataclass, fields


import numpy as np
from ..jit import njit

from .. import stability
from ..errors import OutsideValidityError, SceneError
from . import internal12_coefficients as _coef
from .primary import VALID_MAX   # the amplitude bounds of the expansion, as for (44)-(47)

# A polished candidate is a steady state when its scaled residual is at most
# pendres.steady.RESIDUAL_TOL (imported in ``solve``, at call time, to keep imports acyclic).

NAME = "internal-1:2"

#: Root slots: 5 roots of P (generic), or 1 + 2 (F2 = 0, mirror images not listed), or 2 (D = 0).
MAX_STATES = 5

#: The model holds near 1 = 2w: |w - 1/2| at most this (its detuning 1 - 2w is treated
#: as O(eps); beyond it the primary model (44)-(47), which refuses |w - 1/2| < 0.05, applies).
W_GAP = 0.1

#: p2 must equal px/2 to this absolute tolerance when f2 > 0 (autonomy).
P2_TOL = 1e-9

#: Companion eigenvalues s are real candidates when |Im s| <= IMAG_TOL * (1 + |s|).
IMAG_TOL = 1e-5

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


#: The scene parameters the slow flow depends on (what sweeps and maps may vary).
PARAMETERS = ("sigma1", "px", "w", "c1", "c2", "rx", "f2")


def flow(params, coefficients: str = "derived", **overrides) -> Flow:
    """The slow flow of a :class:`~pendres.params.Params`; ``overrides`` replace parameters
    (sigma1 or px, w, c1, c2, rx, f2) by arrays, so one Flow describes a sweep or a grid.
    The moment f2 acts at p2 = px/2 (checked for the scene's own values); along a sweep of
    px or sigma1 its frequency follows px/2."""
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
    return [np.ascontiguousarray(getattr(b, k).reshape(-1), dtype=float) for k in _FIELDS], S


@njit(cache=True)
def _rhs1(y, p, out):
    kernel(0.0, y, p, out)


@njit(cache=True)
def _residual1(y, p):
    """Scaled residual of one state (as ``residual``)."""
    u1, v1, u2, v2 = abs(y[0]), abs(y[1]), abs(y[2]), abs(y[3])
    h1, h2, s1, nu, F1, F2, q, k2 = (abs(0.5 * p[0]), abs(0.5 * p[1]), abs(p[2]), abs(p[3]),
                                     abs(p[4]), abs(p[5]), abs(p[6]), abs(0.5 * p[7]))
    sc0 = h1 * u1 + s1 * v1 + q * u2 * v2
    sc1 = s1 * u1 + h1 * v1 + 0.5 * q * (u2 * u2 + v2 * v2) + F1
    sc2 = h2 * u2 + nu * v2 + k2 * (u1 * v2 + v1 * u2)
    sc3 = nu * u2 + h2 * v2 + k2 * (u1 * u2 + v1 * v2) + F2
    r = np.empty(4)
    _rhs1(y, p, r)
    worst = 0.0
    for i, sc in enumerate((sc0, sc1, sc2, sc3)):
        v = abs(r[i]) / sc if sc > 0 else abs(r[i])
        if v > worst:
            worst = v
    return worst


@njit(cache=True)
def _jacobian1(y, p, J):
    u1, v1, u2, v2 = y[0], y[1], y[2], y[3]
    h1, h2, s1, nu, q, k2 = 0.5 * p[0], 0.5 * p[1], p[2], p[3], p[6], 0.5 * p[7]
    J[0, 0], J[0, 1], J[0, 2], J[0, 3] = -h1, -s1, q * v2, q * u2
    J[1, 0], J[1, 1], J[1, 2], J[1, 3] = s1, -h1, -q * u2, q * v2
    J[2, 0], J[2, 1], J[2, 2], J[2, 3] = k2 * v2, -k2 * u2, -h2 - k2 * v1, -nu + k2 * u1
    J[3, 0], J[3, 1], J[3, 2], J[3, 3] = k2 * u2, k2 * v2, nu + k2 * u1, -h2 + k2 * v1


@njit(cache=True)
def _polish(y, p, steps):
    """Newton on the Cartesian equations; a step is kept only if it lowers the residual."""
    res = _residual1(y, p)
    J = np.empty((4, 4))
    r = np.empty(4)
    for _ in range(steps):
        if not res > 1e-15:
            break
        _jacobian1(y, p, J)
        _rhs1(y, p, r)
        if abs(np.linalg.det(J)) < 1e-300:
            break
        trial = y - np.linalg.solve(J, r)
        rt = _residual1(trial, p)
        if not rt < res:
            break
        y, res = trial, rt
    return y, res


@njit(cache=True)
def _state_rows(c1, c2, sigma1, nu, F1, F2, q, kappa, imag_tol, residual_tol, newton_steps,
                out, resid, continuum):
    """Every steady state of each parameter row (see the module doc), polished, deduplicated
    and sorted by (a2, a1, theta2): ``out (N, MAX_STATES, 4)`` Cartesian, NaN padded;
    ``resid (N, MAX_STATES)``; ``continuum (N,)``."""
    N = c1.shape[0]
    M = out.shape[1]
    p = np.empty(8)
    Z1 = np.empty(M, np.complex128)
    Z2 = np.empty(M, np.complex128)
    C = np.zeros((5, 5))
    kept = np.empty((M, 4))
    kres = np.empty(M)
    for n in range(N):
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7] = (c1[n], c2[n], sigma1[n], nu[n], F1[n],
                                                          F2[n], q[n], kappa[n])
        D = sigma1[n] - 0.5j * c1[n]
        G = D * (nu[n] - 0.5j * c2[n])
        H = kappa[n] * q[n]
        K = -0.5 * kappa[n] * F1[n]
        L = 0.5 * D * F2[n]
        F1h, F2h = 0.5 * F1[n], 0.5 * F2[n]
        m = 0
        continuum[n] = False
        if D == 0:                      # sigma1 = c1 = 0: q Z2^2 = F1/2
            if F1h > 0:
                r = np.sqrt(F1h / q[n])
                for jj in range(1 if F2h == 0 else 2):   # f2 = 0: one of the mirror pair
                    z2 = (r if jj == 0 else -r) + 0j
                    Z2[m] = z2
                    Z1[m] = ((-1j * nu[n] - 0.5 * c2[n]) * z2 - 1j * F2h) / (1j * kappa[n] * np.conj(z2))
                    m += 1
            else:
                continuum[n] = F2h == 0
        elif L == 0:                    # f2 = 0: trivial swing + saturated pairs
            Z2[m] = 0.0
            Z1[m] = -F1h / D
            m += 1
            disc = K * K - G.imag * G.imag
            if K != 0 and disc >= 0:
                root = np.sqrt(disc)
                for sign in (1.0, -1.0):
                    if sign < 0 and root == 0:
                        break
                    s = (-G.real + sign * root) / H
                    if s > 0:
                        g = G + H * s
                        z2 = np.sqrt(s) * np.exp(0.5j * np.angle(-K / g))
                        if z2.real < 0 or (z2.real == 0 and z2.imag < 0):
                            z2 = -z2            # the representative with |theta2| <= pi/2
                        Z2[m] = z2              # (-z2, its mirror image, is not listed)
                        Z1[m] = (q[n] * z2 * z2 - F1h) / D
                        m += 1
            if K == 0 and G.imag == 0 and -G.real / H > 0:
                continuum[n] = True
        else:                           # generic: the real roots s >= 0 of P(s), degree 5
            Gr, Gi = G.real, G.imag
            m0, m1, m2 = Gr * Gr + Gi * Gi, 2 * Gr * H, H * H          # |g|^2
            L2 = L * L
            e0, e1 = L2.real * Gr + L2.imag * Gi, L2.real * H          # Re(L^2 conj g)
            k0 = m0 - K * K                                           # |g|^2 - K^2
            aL = abs(L) ** 2
            P = np.zeros(6)
            P[0] = aL * (m0 + K * K) - 2 * K * e0
            P[1] = aL * m1 - 2 * K * e1 - k0 * k0
            P[2] = aL * m2 - 2 * k0 * m1
            P[3] = -(m1 * m1 + 2 * k0 * m2)
            P[4] = -2 * m1 * m2
            P[5] = -m2 * m2
            C[:, :] = 0.0
            for i in range(4):
                C[i + 1, i] = 1.0
            for i in range(5):
                C[i, 4] = -P[i] / P[5]
            roots = np.linalg.eigvals(C.astype(np.complex128))
            for s in roots:
                if abs(s.imag) <= imag_tol * (1 + abs(s)) and s.real >= -imag_tol:
                    sr = max(s.real, 0.0)
                    g = G + H * sr
                    det = abs(g) ** 2 - K * K
                    if det == 0:
                        continue
                    z2 = (-L * np.conj(g) + K * np.conj(L)) / det
                    Z2[m] = z2
                    Z1[m] = (q[n] * z2 * z2 - F1h) / D
                    m += 1
        # polish, keep converged, drop duplicates
        nk = 0
        for j in range(m):
            y = np.array([2 * Z1[j].real, -2 * Z1[j].imag, 2 * Z2[j].real, -2 * Z2[j].imag])
            if not np.all(np.isfinite(y)):
                continue
            y, res = _polish(y, p, newton_steps)
            if not res <= residual_tol:
                continue
            tol = 1e-7 * (1 + np.max(np.abs(y)))
            dup = False
            for k in range(nk):
                if np.max(np.abs(kept[k] - y)) <= tol:
                    dup = True
                    break
            if not dup:
                kept[nk] = y
                kres[nk] = res
                nk += 1
        # insertion sort by (a2, a1, theta2)
        for i in range(nk):
            out[n, i] = kept[i]
            resid[n, i] = kres[i]
        for i in range(1, nk):
            j = i
            while j > 0 and _key_less(out[n, j], out[n, j - 1]):
                tmp = out[n, j].copy()
                out[n, j] = out[n, j - 1]
                out[n, j - 1] = tmp
                t = resid[n, j]
                resid[n, j] = resid[n, j - 1]
                resid[n, j - 1] = t
                j -= 1
        for i in range(nk, M):
            out[n, i] = np.nan
            resid[n, i] = np.nan


@njit(cache=True)
def _key_less(a, b):
    ka = (np.hypot(a[2], a[3]), np.hypot(a[0], a[1]), np.arctan2(a[3], a[2]))
    kb = (np.hypot(b[2], b[3]), np.hypot(b[0], b[1]), np.arctan2(b[3], b[2]))
    return ka < kb


def solve(fl: Flow) -> SteadyStates:
    """Every steady state of the 1:2 slow flow with its stability, for every parameter point
    (shape S of the flow); slots S + (MAX_STATES,), NaN padded, sorted by a2 then a1.

    Candidates, polishing and ordering run in one compiled loop over the points
    (``_state_rows``); the eigenvalues and the Routh-Hurwitz test in one batched call.
    """
    from ..steady import RESIDUAL_TOL, SteadyStates, stability_slots
    cols, S = _flat(fl)
    N = cols[0].shape[0]
    cart = np.empty((N, MAX_STATES, 4))
    resid = np.empty((N, MAX_STATES))
    continuum = np.empty(N, np.bool_)
    _state_rows(*cols, IMAG_TOL, RESIDUAL_TOL, NEWTON_STEPS, cart, resid, continuum)
    found = np.isfinite(resid)
    a1, a2 = np.hypot(cart[..., 0], cart[..., 1]), np.hypot(cart[..., 2], cart[..., 3])
    th1, th2 = np.arctan2(cart[..., 1], cart[..., 0]), np.arctan2(cart[..., 3], cart[..., 2])
    r2, s2 = np.nonzero(found)
    st = stability.of_jacobian(jacobian(cart[r2, s2], Flow(*(c[r2] for c in cols))))
    stable, marginal, rh, lam = stability_slots((N, MAX_STATES), r2, s2, st)

    def shaped(x):
        return x.reshape(S + x.shape[1:])

    return SteadyStates(
        a1=shaped(a1), a2=shaped(a2), theta1=shaped(th1), theta2=shaped(th2),
        count=shaped(found.sum(axis=1)), stable=shaped(stable), marginal=shaped(marginal),
        eigenvalues=shaped(lam), routh_hurwitz=shaped(rh), residual=shaped(resid),
        valid=shaped(found & (a1 <= VALID_MAX["a1"]) & (a2 <= VALID_MAX["a2"])),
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

def initial_state(params, initial, t0: float = 0.0, subtract_forced: bool = True) -> np.ndarray:
    """Cartesian slow state at ``t0`` matching the state ``initial`` (z, zdot, phi, phidot)
    through z ~ a1 cos(px t - theta1), phi ~ a2 cos(px t/2 - theta2) (first order: zdot ~
    -a1 sin, phidot ~ -w a2 sin), after the non-resonant responses to f1, ry are removed:
    :func:`pendres.modulation.initial_slow_state` with the swing measured against px/2."""
    from ..modulation import initial_slow_state
    return initial_slow_state(params, initial, t0, subtract_forced, swing_frequency=0.5 * params.px)


def reconstruct(params, slow, t, add_forced: bool = True):
    """First-order motion (z, zdot, phi, phidot) of slow states ``slow`` (..., 4) at ``t``
    (:func:`pendres.modulation.first_order_state` with the swing at px/2)."""
    from ..modulation import first_order_state
    return first_order_state(params, slow, t, add_forced, swing_frequency=0.5 * params.px)


# --------------------------------------------------------------------------- model object

#: Scene parameters the 1:2 slow flow, and so every steady state, does not depend on.
IGNORED = {
    "p1": "the steady states do not depend on p1: the force f1 enters model internal-1:2 only "
          "as a non-resonant forced response",
    "f1": "the steady states do not depend on f1: it enters model internal-1:2 only as a "
          "non-resonant forced response",
    "py": "the steady states do not depend on py: the support motion ry enters model "
          "internal-1:2 only as a non-resonant forced response",
    "ry": "the steady states do not depend on ry: it enters model internal-1:2 only as a "
          "non-resonant forced response",
    "p2": "p2 is tied to px in model internal-1:2 (the moment f2 acts at p2 = px/2); sweep px "
          "or sigma1",
    "sigma2": "model internal-1:2 has no sigma2: the swing's detuning is nu = px/2 - w; sweep "
              "px, sigma1 or w",
}

#: Keys of pendres.resonances.CONDITIONS this model is derived for.
RESONANCE_KEYS = ("1~2w", "px~1", "px~2w", "p2~w")


def _model():
    from .base import Model, Resonance
    return Model(
        name=NAME,
        description="internal resonance 1 = 2w with the vertical support motion at px ~ 1 "
                    "(autoparametric; quadratic slow flow, the swing at px/2)",
        state_names=("u1", "v1", "u2", "v2"),
        amplitudes=("a1", "a2"),
        phases=("theta1", "theta2"),
        parameters=PARAMETERS,
        coefficient_sets=COEFFICIENT_SETS,
        valid_max=VALID_MAX,
        resonances=(Resonance("1 = 2w", "w", "internal: the spring mode excites the swing"),
                    Resonance("px = 1 + sigma1", "sigma1", "rx (vertical support motion)"),
                    Resonance("p2 = px/2", "px", "f2 (moment on the swing), at p2 = px/2 only")),
        check=check,
        flow=flow,
        rhs=rhs,
        jacobian=jacobian,
        parameter_vector=parameter_vector,
        solve=solve,
        residual=residual,
        initial_state=initial_state,
        reconstruct=reconstruct,
        ignored=IGNORED,
        _kernel=kernel,
    )


INTERNAL12 = _model()
