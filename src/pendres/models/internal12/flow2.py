"""Second-order slow flow of the internal resonance 1 = 2w with the kinematic excitation px = 1.

The multiple-scale expansion of :mod:`.flow` carried to eps^3
(``scripts/derive_slowflow.py --set 1~2w,px~1 --order 2``, method in the comment above
``INTERNAL12_2_SCALING`` there): the modulation equations in the physical time, every
exponential at its exact frequency, so that the first-order part already differs from
:mod:`.flow` by O(eps^2) (the factors 2 and 2w of the textbook expansion become
1 + Omega and w + Omega, Omega the exact frequency of the term: e.g. the kinematic forcing
is rx px^2 / (1 + px) instead of rx px^2 / 2).  In complex form, with Z_j = (u_j - i v_j)/2
(z ~ Z1 e^{i px tau} + c.c., phi ~ Z2 e^{i px tau/2} + c.c., the state and phases of
:mod:`.flow`):

    dZ_j/dtau = sum over the terms (j, k1, l1, k2, l2) of
                c(w, px, c1, c2, rx, f2) Z1^k1 conj(Z1)^l1 Z2^k2 conj(Z2)^l2

(:mod:`.coefficients2`, generated: 18 terms).  The second order adds the cubic terms (the
swing's backbone bending Z2 |Z2|^2 with the spring's static stretch z2 = w^2 |Z2|^2 fed
back, the cross terms Z1 |Z2|^2, Z2 |Z1|^2), the parametric term rx conj(Z2) of (14) that
the first order leaves out, and damping corrections of the couplings and of the
frequencies (c^2/8).  The motion at second order adds the non-resonant harmonics
(:data:`.coefficients2.Z2_TERMS`, ``PHI2_TERMS``): the spring's static stretch
z2 = w^2 |Z2|^2 and the swing's harmonic at 3 px / 2.

The vector field, its Jacobian, the compiled kernel, the scaled residual of the fixed-point
equations, and the size of the second-order part against the first-order terms
(:func:`correction_ratio`, for the guard against roots that are artefacts of truncation).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ...errors import SceneError
from ...jit import njit
from ..base import FlowBase
from ..firstorder import forced_response, initial_slow_state
from . import coefficients2 as _coef2
from .flow import COEFFICIENT_SETS, NAME, PARAMETERS, check, flow_of_values, parameter_values

#: (equation 1 or 2, k1, l1, k2, l2) of every term, and its eps order (1 or 2)
TERMS = np.array(_coef2.TERMS, dtype=np.int64)
ORDERS = np.array(_coef2.ORDERS, dtype=np.int64)
N_TERMS = len(TERMS)

COEFFICIENT_SETS2 = {"derived": type(COEFFICIENT_SETS["derived"])(
    "derived", "scripts/derive_slowflow.py --set 1~2w,px~1 --order 2 "
               "(src/pendres/models/internal12/coefficients2.py)")}


@dataclass(frozen=True)
class Flow2(FlowBase):
    """Parameters of the second-order 1:2 slow flow; floats or broadcastable arrays."""

    w: np.ndarray
    px: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    rx: np.ndarray
    f2: np.ndarray

    def coefficients(self) -> np.ndarray:
        """Complex coefficients of :data:`TERMS`, shape S + (N_TERMS,)."""
        return _coef2.coefficients(self.w, self.px, self.c1, self.c2, self.rx, self.f2)


_FIELDS = tuple(f.name for f in fields(Flow2))


def from_params(params, coefficients: str = "derived", **overrides) -> Flow2:
    """The second-order slow flow of a :class:`~pendres.params.Params`; ``overrides`` as in
    :func:`.flow.from_params` (sigma1 or px, w, c1, c2, rx, f2 by arrays)."""
    if coefficients not in COEFFICIENT_SETS2:
        raise SceneError("coefficients", coefficients,
                         "one of " + ", ".join(COEFFICIENT_SETS2) + f" for model {NAME}")
    check(params)
    v = parameter_values(params, overrides)
    return Flow2(**{k: v[k] for k in _FIELDS})


def first_order_flow(fl: Flow2):
    """The first-order flow (:mod:`.flow`) of the same parameters (seeds of the steady
    states, and the order-1 answer to compare with)."""
    return flow_of_values({k: np.asarray(getattr(fl, k), float) for k in ("w", "c1", "c2", "rx", "f2", "px")})


# --------------------------------------------------------------------------- vector field

def _complex(y):
    y = np.asarray(y, dtype=float)
    return 0.5 * (y[..., 0] - 1j * y[..., 1]), 0.5 * (y[..., 2] - 1j * y[..., 3])


def _powers(x, n=4):
    """x^0 .. x^(n-1), stacked on a new last axis (integer powers, exact at x = 0)."""
    out = [np.ones_like(x)]
    for _ in range(n - 1):
        out.append(out[-1] * x)
    return out


def _terms(y, fl: Flow2):
    """Every term c_m * monomial_m of dZ_j/dtau, shape (..., N_TERMS) complex (broadcast
    of the state's leading shape and S)."""
    Z1, Z2 = _complex(y)
    bases = [_powers(b) for b in (Z1, np.conj(Z1), Z2, np.conj(Z2))]
    mono = np.stack([bases[0][k1] * bases[1][l1] * bases[2][k2] * bases[3][l2]
                     for _, k1, l1, k2, l2 in TERMS], axis=-1)
    return fl.coefficients() * mono


def _to_cartesian(dZ1, dZ2):
    return np.stack([2 * dZ1.real, -2 * dZ1.imag, 2 * dZ2.real, -2 * dZ2.imag], axis=-1)


def _sum_eq(terms, mask=None):
    m = np.ones(N_TERMS, bool) if mask is None else mask
    return ((terms * ((TERMS[:, 0] == 1) & m)).sum(-1),
            (terms * ((TERMS[:, 0] == 2) & m)).sum(-1))


def rhs(y, fl: Flow2):
    """Cartesian slow flow, ``y[..., 4] = (u1, v1, u2, v2)`` -> ``(..., 4)`` (broadcasting)."""
    return _to_cartesian(*_sum_eq(_terms(y, fl)))


def rhs_parts(y, fl: Flow2):
    """(first-order part, second-order part) of :func:`rhs`, each ``(..., 4)``."""
    t = _terms(y, fl)
    return (_to_cartesian(*_sum_eq(t, ORDERS == 1)), _to_cartesian(*_sum_eq(t, ORDERS == 2)))


def correction_ratio(y, fl: Flow2):
    """Size of the second-order part of the equations against the first-order terms at the
    states ``y`` (..., 4): per complex equation j, |sum of the order-2 terms| / (sum of the
    |order-1 terms|), the larger of the two (0 where every first-order term vanishes and the
    second-order part too; inf where only the latter vanishes)."""
    t = _terms(y, fl)
    out = []
    for j in (1, 2):
        eq = TERMS[:, 0] == j
        second = np.abs((t * (eq & (ORDERS == 2))).sum(-1))
        first = (np.abs(t) * (eq & (ORDERS == 1))).sum(-1)
        out.append(np.where(first > 0, second / np.where(first > 0, first, 1.0),
                            np.where(second > 0, np.inf, 0.0)))
    return np.maximum(*out)


def jacobian(y, fl: Flow2):
    """d rhs / d y, shape ``(..., 4, 4)``: by the Wirtinger derivatives of every monomial
    (d/du_k = (d/dZ_k + d/dconj Z_k)/2, d/dv_k = -i (d/dZ_k - d/dconj Z_k)/2)."""
    Z1, Z2 = _complex(y)
    bases = [_powers(b) for b in (Z1, np.conj(Z1), Z2, np.conj(Z2))]
    c = fl.coefficients()
    zero = np.zeros_like(Z1)
    # derivative of each term's monomial with respect to Z1, conj Z1, Z2, conj Z2
    dmono = [[], [], [], []]
    for _, *e in TERMS:
        for g in range(4):
            if e[g] == 0:
                dmono[g].append(zero)
                continue
            f = e[g] * bases[g][e[g] - 1]
            for h in range(4):
                if h != g:
                    f = f * bases[h][e[h]]
            dmono[g].append(f)
    dmono = [c * np.stack(d, axis=-1) for d in dmono]     # each (..., N_TERMS)
    eq1, eq2 = TERMS[:, 0] == 1, TERMS[:, 0] == 2
    shape = np.broadcast_shapes(np.shape(Z1), np.shape(c)[:-1])
    J = np.zeros(shape + (4, 4))
    for k in (0, 1):                                     # mode k: columns 2k (u), 2k+1 (v)
        dZ, dZb = dmono[2 * k], dmono[2 * k + 1]
        du, dv = 0.5 * (dZ + dZb), -0.5j * (dZ - dZb)
        for j, eq in ((0, eq1), (1, eq2)):
            gu, gv = (du * eq).sum(-1), (dv * eq).sum(-1)
            J[..., 2 * j, 2 * k], J[..., 2 * j + 1, 2 * k] = 2 * gu.real, -2 * gu.imag
            J[..., 2 * j, 2 * k + 1], J[..., 2 * j + 1, 2 * k + 1] = 2 * gv.real, -2 * gv.imag
    return J


_TERMS_K = TERMS.copy()


@njit(cache=True)
def kernel(t, y, p, out):
    """dy/dt of the Cartesian second-order slow flow for one parameter point (t unused).

    ``p`` = ``parameter_vector(flow)`` = (Re c_0, Im c_0, ..., Re c_{M-1}, Im c_{M-1}), the
    coefficients of :data:`TERMS` (M = N_TERMS).
    """
    Z1 = 0.5 * (y[0] - 1j * y[1])
    Z2 = 0.5 * (y[2] - 1j * y[3])
    B1, B2 = np.conj(Z1), np.conj(Z2)
    d1 = 0j
    d2 = 0j
    for m in range(_TERMS_K.shape[0]):
        v = p[2 * m] + 1j * p[2 * m + 1]
        for _ in range(_TERMS_K[m, 1]):
            v *= Z1
        for _ in range(_TERMS_K[m, 2]):
            v *= B1
        for _ in range(_TERMS_K[m, 3]):
            v *= Z2
        for _ in range(_TERMS_K[m, 4]):
            v *= B2
        if _TERMS_K[m, 0] == 1:
            d1 += v
        else:
            d2 += v
    out[0] = 2 * d1.real
    out[1] = -2 * d1.imag
    out[2] = 2 * d2.real
    out[3] = -2 * d2.imag


def parameter_vector(fl: Flow2) -> np.ndarray:
    """The kernel's ``p`` (2 N_TERMS,) for a flow of one parameter point."""
    c = np.asarray(fl.coefficients()).reshape(N_TERMS)
    return np.stack([c.real, c.imag], axis=-1).reshape(-1).astype(float)


def residual(y, fl: Flow2):
    """Scaled residual of the fixed-point equations: each complex equation's |sum| divided
    by the sum of the absolute values of its terms; the larger of the two (0 where every
    term vanishes)."""
    t = _terms(y, fl)
    out = []
    for j in (1, 2):
        eq = TERMS[:, 0] == j
        s, scale = np.abs((t * eq).sum(-1)), (np.abs(t) * eq).sum(-1)
        out.append(np.where(scale > 0, s / np.where(scale > 0, scale, 1.0), s))
    return np.maximum(*out)


# --------------------------------------------------------------------------- motion

def _harmonics(table, coefficients, Z1, Z2, px, t):
    """sum of the terms of a second-order motion table (value, time derivative)."""
    bases = [_powers(b) for b in (Z1, np.conj(Z1), Z2, np.conj(Z2))]
    val = np.zeros(np.broadcast_shapes(np.shape(Z1), np.shape(t)))
    der = np.zeros_like(val)
    for m, (n, k1, l1, k2, l2) in enumerate(table):
        term = coefficients[..., m] * bases[0][k1] * bases[1][l1] * bases[2][k2] * bases[3][l2]
        if n == 0:
            val = val + term.real
        else:
            e = term * np.exp(0.5j * n * px * t)
            val = val + 2 * e.real
            der = der + 2 * (0.5j * n * px * e).real
    return val, der


def second_order_state(params, fl: Flow2, slow, t):
    """The second-order motion (z, zdot, phi, phidot) of slow states ``slow`` (..., 4) at
    ``t``, without the non-resonant forced responses: 2 Re(Z1 e^{i px t}) + z2, and its
    time derivative with dZ/dt from the slow flow (the slow variation of z2, phi2 is
    O(eps^3) and left out)."""
    slow = np.asarray(slow, dtype=float)
    t = np.asarray(t, dtype=float)
    Z1, Z2 = _complex(slow)
    d = rhs(slow, fl)
    dZ1, dZ2 = 0.5 * (d[..., 0] - 1j * d[..., 1]), 0.5 * (d[..., 2] - 1j * d[..., 3])
    px = params.px
    e1, e2 = np.exp(1j * px * t), np.exp(0.5j * px * t)
    z2, z2d = _harmonics(_coef2.Z2_TERMS, _coef2.z2_coefficients(params.w, px), Z1, Z2, px, t)
    p2, p2d = _harmonics(_coef2.PHI2_TERMS, _coef2.phi2_coefficients(params.w, px), Z1, Z2,
                         px, t)
    return (2 * (Z1 * e1).real + z2, 2 * ((1j * px * Z1 + dZ1) * e1).real + z2d,
            2 * (Z2 * e2).real + p2, 2 * ((0.5j * px * Z2 + dZ2) * e2).real + p2d)


def reconstruct(params, slow, t, add_forced: bool = True):
    """Second-order motion (z, zdot, phi, phidot) of slow states ``slow`` (..., 4) at ``t``
    (:func:`second_order_state`, plus the non-resonant forced responses to f1, ry as at
    first order)."""
    out = second_order_state(params, from_params(params), slow, t)
    if add_forced:
        out = tuple(x + f for x, f in zip(out, forced_response(params, np.asarray(t, float))))
    return out


def initial_state(params, initial, t0: float = 0.0, subtract_forced: bool = True) -> np.ndarray:
    """Cartesian slow state whose second-order motion (:func:`reconstruct`) is ``initial``
    (z, zdot, phi, phidot) at ``t0``: Newton from the first-order state (the two differ by
    O(eps^2))."""
    target = np.array([initial.z, initial.zdot, initial.phi, initial.phidot], float)
    y = initial_slow_state(params, initial, t0, subtract_forced, swing_frequency=0.5 * params.px)
    fl = from_params(params)
    if subtract_forced:
        target = target - np.array([float(x) for x in forced_response(params, t0)])

    def motion(s):
        return np.array([float(x) for x in second_order_state(params, fl, s, t0)])

    for _ in range(20):
        f = motion(y) - target
        h = 1e-7 * (1.0 + np.abs(y))
        J = np.stack([(motion(y + h[k] * np.eye(4)[k]) - motion(y - h[k] * np.eye(4)[k]))
                      / (2 * h[k]) for k in range(4)], -1)
        try:
            dy = np.linalg.solve(J, f)
        except np.linalg.LinAlgError:
            break
        y = y - dy
        if np.all(np.abs(dy) <= 1e-14 * (1.0 + np.abs(y))):
            break
    return y
