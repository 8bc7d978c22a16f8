"""The primary model at second order: (44)-(47) with the eps^4, eps^5 solvability conditions.

The slow flow is the reconstituted one of ``scripts/derive_slowflow.py --order 2`` (term
tables in :mod:`.coefficients2`): with Z_j = u_j + i v_j = a_j exp(i theta_j),

    dZ_j/dtau = sum_m K_m(w, px, sigma1, sigma2, c1, c2, rx, f2) Z1^p1 conj(Z1)^q1 Z2^p2 conj(Z2)^q2

(the terms from D1, D2 are (44)-(47) of the ``derived`` set, F1 = rx px^2/(1 + px),
F2 = f2/(w + p2): the forcing's series in the detunings is summed to these closed forms,
``derive_slowflow.forcing2``; those from D3, D4 add the quintic amplitude terms, damping and
detuning corrections of the cubic ones, the forcing's damping corrections and couplings such
as rx a1 a2 between the modes). The
homotopy of :mod:`pendres.models.secondorder` runs from the first-order ``derived`` flow
(lam = 0) to this one (lam = 1):  rhs(lam) = rhs1 + lam rhs2, rhs1 the k <= 2 terms (which
are (44)-(47)), rhs2 the others. The field is evaluated as two bilinear forms in the
factors of the modes, F1 . B_j F2 (:func:`forms`), which a solve builds once for all its
evaluations.

The motion adds the non-resonant harmonics z_2 .. z_4, phi_2 .. phi_4 (e.g. the mean
w^2 a2^2/4-like shift and the 2 p2 component of z, the px +- p2 components of phi) to the
first-order mapping (:func:`reconstruct`); :func:`initial_state` inverts it by fixed-point
iteration.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ...jit import njit
from ..base import FlowBase, VALID_MAX, flat_array
from ..firstorder import first_order_state, initial_slow_state
from .. import secondorder
from . import coefficients as _coefficients
from . import coefficients2 as _c2
from . import flow as _slowflow
from . import steady as _steady

#: Validity bounds of the second order, measured against the exact response (tori of
#: (13)-(14), docs/benchmarks.md): a2 to 0.9 rad, where the swing's stable state on its
#: backbone is within about 1 % (2 % to a2 = 1.0; order 1: 2 % to 0.63; section
#: order2-beyond); a1 to 0.3 (section order2-a1: the spring's amplitude raised by rx at
#: Fig. 5's ends, every stable state within 2 % up to a1 = 0.29 at sigma2 = -0.1 and 0.31 at
#: +0.04, 3.8 % at a1 = 0.39; the same bound the first order has from the spring's length).
VALID_MAX2 = {"a1": VALID_MAX["a1"], "a2": 0.9}

_FIELD = np.array(_c2.FIELD_TERMS, dtype=np.int64)          # (T, 6): j, k, p1, q1, p2, q2
_HARM = np.array(_c2.HARMONIC_TERMS, dtype=np.int64)        # (H, 8): field, k, a, b, p1, q1, p2, q2


@dataclass(frozen=True)
class SecondOrderFlow(FlowBase):
    """Parameters of the second-order slow flow (arrays broadcast to a common shape S)."""

    w: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    sigma1: np.ndarray
    sigma2: np.ndarray
    rx: np.ndarray
    f2: np.ndarray
    #: the K_m of :meth:`field_coefficients` (None: evaluated when needed)
    K: np.ndarray | None = None
    #: the first-order flow of :meth:`first` of a flat flow (N,), computed once by
    #: :func:`solve` (None: evaluated when needed)
    lam0: _slowflow.SlowFlow | None = None
    #: the field's bilinear forms (:func:`forms`) of a flat flow, computed once by
    #: :func:`solve` (None: evaluated when needed)
    forms: "_Forms | None" = None

    @classmethod
    def from_params(cls, params, coefficients: str = "derived", **overrides) -> "SecondOrderFlow":
        """As :meth:`pendres.models.primary.flow.SlowFlow.from_params` (same overrides and
        validity checks); only the ``derived`` set has a second order."""
        first = _slowflow.SlowFlow.from_params(params, coefficients, **dict(overrides))
        v = {"w": params.w, "c1": params.c1, "c2": params.c2, "rx": params.rx, "f2": params.f2,
             "sigma1": params.sigma1, "sigma2": params.sigma2}
        o = dict(overrides)
        if "px" in o:
            o["sigma1"] = np.asarray(o.pop("px"), float) - 1.0
        if "p2" in o:
            o["sigma2"] = np.asarray(o.pop("p2"), float) - o.get("w", params.w)
        v.update({k: np.asarray(x, float) for k, x in o.items()})
        del first
        return cls(**{k: np.asarray(x, float) for k, x in v.items()})

    # the parameter arrays only: K, lam0 and forms are caches of a flat flow, rebuilt where needed
    def broadcast(self):
        arrays = np.broadcast_arrays(*(np.asarray(getattr(self, f), float) for f in _PARAMS))
        return SecondOrderFlow(*arrays)

    def take(self, index):
        b = self.broadcast()
        return SecondOrderFlow(*(getattr(b, f)[index] for f in _PARAMS))

    @property
    def shape(self):
        return np.broadcast_shapes(*(np.shape(getattr(self, f)) for f in _PARAMS))

    def first(self) -> _slowflow.SlowFlow:
        """The first-order ``derived`` flow of the same parameters (lam = 0)."""
        if self.lam0 is not None:
            return self.lam0
        cset = _coefficients.DERIVED
        alpha, beta, gamma = cset(self.w)
        px = 1.0 + np.asarray(self.sigma1, float)
        p2 = np.asarray(self.w, float) + np.asarray(self.sigma2, float)
        F1, F2 = cset.forcing(self.rx, px, self.f2, self.w, p2)
        return _slowflow.SlowFlow(self.c1, self.c2, self.sigma1, self.sigma2, F1, F2, alpha, beta, gamma)

    def field_coefficients(self) -> np.ndarray:
        """K_m of every term of the second-order field, shape S + (T,) complex."""
        if self.K is not None:
            return self.K
        px = 1.0 + np.asarray(self.sigma1, float)
        k = _c2.field_coefficients(self.w, px, self.sigma1, self.sigma2, self.c1, self.c2,
                                   self.rx, self.f2)
        return np.stack(np.broadcast_arrays(*(np.asarray(x, complex) for x in k)), axis=-1)


_PARAMS = ("w", "c1", "c2", "sigma1", "sigma2", "rx", "f2")


def _monomials(y):
    """Z1, conj Z1, Z2, conj Z2 of Cartesian states (..., 4)."""
    y = np.asarray(y, float)
    Z1 = y[..., 0] + 1j * y[..., 1]
    Z2 = y[..., 2] + 1j * y[..., 3]
    return Z1, Z1.conjugate(), Z2, Z2.conjugate()


def _pow(x, n):
    return np.ones_like(x) if n == 0 else x**n


# The field as two bilinear forms: a term's monomial is a factor of mode 1, Z1^p1 conj(Z1)^q1,
# times one of mode 2, Z2^p2 conj(Z2)^q2, so dZ_j = F1 . B_j F2 with F1, F2 the distinct
# factors of each mode and B_j (n1, n2) the K_m of the terms of equation j at their factors'
# places (summed where terms share both factors). Split by order: B_low of the k <= 2 terms,
# which are (44)-(47) (module doc), B_high of the second order's; the homotopy's field is
# F1 . (B_low + lam B_high) F2.
_PAIRS1 = sorted({(int(a), int(b)) for a, b in _FIELD[:, 2:4]})
_PAIRS2 = sorted({(int(a), int(b)) for a, b in _FIELD[:, 4:6]})
_TOP = int(_FIELD[:, 2:].max())


def _placement():
    """(T, 2 (low, high), 2 (j), n1, n2): 1 where term m sits in the bilinear forms."""
    S = np.zeros((len(_FIELD), 2, 2, len(_PAIRS1), len(_PAIRS2)))
    for m, (j, k, p1, q1, p2, q2) in enumerate(_FIELD.tolist()):
        S[m, int(k > 2), j, _PAIRS1.index((p1, q1)), _PAIRS2.index((p2, q2))] = 1.0
    return S.reshape(len(_FIELD), -1)


_PLACE = _placement()


@dataclass(frozen=True)
class _Forms:
    """The bilinear forms of the field of a flow of shape S (:func:`forms`): ``low``,
    ``high`` S + (2, n1, n2) complex; ``size`` S + (2, n1, n2): the sum of |K_m| of the terms
    at each place (every order), so that |F1| . size |F2| is the sum of |terms| of an equation."""

    low: np.ndarray
    high: np.ndarray
    size: np.ndarray


def forms(flow: SecondOrderFlow) -> _Forms:
    """The bilinear forms of ``flow``'s field (the cached ones of a flat flow, :func:`solve`)."""
    if flow.forms is not None:
        return flow.forms
    K = flow.field_coefficients()
    shape = K.shape[:-1] + (2, 2, len(_PAIRS1), len(_PAIRS2))
    B = (K @ _PLACE).reshape(shape)
    size = (np.abs(K) @ _PLACE).reshape(shape).sum(axis=-4)
    return _Forms(B[..., 0, :, :, :], B[..., 1, :, :, :], size)


def _gathers():
    """Indices into the powers (Z1, conj Z1, Z2, conj Z2)^0.._TOP flattened (4 (_TOP + 1)) of
    the factors F1, F2 side by side (n1 + n2): the power of Z_j, of conj Z_j, and of each
    lowered by one, with the exponents p, q (the derivatives' multipliers)."""
    n = _TOP + 1
    p, q = (np.array([c[i] for c in _PAIRS1] + [c[i] for c in _PAIRS2]) for i in (0, 1))
    base = np.array([0] * len(_PAIRS1) + [2 * n] * len(_PAIRS2))
    return (base + p, base + n + q, base + np.maximum(p - 1, 0), base + n + np.maximum(q - 1, 0),
            p.astype(float), q.astype(float))


_IZ, _IB, _IZ1, _IB1, _P, _Q = _gathers()
_RE, _IM, _CONJ = [0, 0, 2, 2], [1, 1, 3, 3], np.array([1.0, -1.0, 1.0, -1.0])
_N1 = len(_PAIRS1)


def _factors(y, jacobian: bool):
    """F1, F2 side by side (..., n1 + n2) of Cartesian states (..., 4), and with ``jacobian``
    their derivatives d/du_j = d/dZ_j + d/dconj(Z_j), d/dv_j = i (d/dZ_j - d/dconj(Z_j)) of
    their own mode (..., 2 (u, v), n1 + n2)."""
    y = np.asarray(y, float)
    P = np.empty(y.shape + (_TOP + 1,), complex)          # powers 0 .. _TOP of
    P[..., 0] = 1.0
    X = P[..., 1]                                         # Z1, conj Z1, Z2, conj Z2
    X.real = y[..., _RE]
    X.imag = y[..., _IM] * _CONJ
    for n in range(2, _TOP + 1):
        P[..., n] = P[..., n - 1] * X
    P = P.reshape(P.shape[:-2] + (-1,))
    Pz, Pb = P[..., _IZ], P[..., _IB]
    F = Pz * Pb
    if not jacobian:
        return F, None
    dz = _P * P[..., _IZ1] * Pb
    db = _Q * Pz * P[..., _IB1]
    return F, np.stack([dz + db, 1j * (dz - db)], axis=-2)


def _bilinear(y, B, jacobian: bool):
    """dZ_j (..., 2) of the forms B (S + (2, n1, n2)) at states y (..., 4), and with
    ``jacobian`` d dZ_j / d(u1, v1, u2, v2) (..., 2, 4); also |F1|, |F2|."""
    F, D = _factors(y, jacobian)
    F1, F2 = F[..., :_N1], F[..., _N1:]
    G = np.einsum("...jab,...b->...ja", B, F2)
    dZ = np.einsum("...ja,...a->...j", G, F1)
    J = None
    if jacobian:
        H = np.einsum("...jab,...a->...jb", B, F1)
        J = np.concatenate([np.einsum("...ja,...ca->...jc", G, D[..., :_N1]),
                            np.einsum("...jb,...cb->...jc", H, D[..., _N1:])], axis=-1)
    return dZ, J, (np.abs(F1), np.abs(F2))


def _real(dZ):
    """(Re dZ_1, Im dZ_1, Re dZ_2, Im dZ_2) (..., 4) of dZ (..., 2)."""
    return np.ascontiguousarray(dZ).view(float)


def _real_jacobian(J):
    """d(Re dZ_1, Im dZ_1, Re dZ_2, Im dZ_2) / dy (..., 4, 4) of J (..., 2, 4)."""
    R = np.ascontiguousarray(J).view(float).reshape(J.shape + (2,))   # (..., j, k, re/im)
    return np.swapaxes(R, -1, -2).reshape(J.shape[:-2] + (4, 4))


def parts(y, flow: SecondOrderFlow):
    """The field at states y (..., 4) split by order: (its k <= 2 terms, which are
    (44)-(47), and the second order's terms), each (..., 4)."""
    f = forms(flow)
    return tuple(_real(_bilinear(y, B, False)[0]) for B in (f.low, f.high))


def rhs(y, flow: SecondOrderFlow, lam=1.0):
    """The second-order Cartesian field (..., 4); ``lam`` scales its second-order terms
    (the homotopy from (44)-(47) at lam = 0)."""
    return evaluate(y, flow, lam, residual=False)[0]


def jacobian(y, flow: SecondOrderFlow, lam=1.0):
    """d rhs / d y, (..., 4, 4)."""
    return evaluate(y, flow, lam, jacobian=True, residual=False)[2]


def _scale1(y, first):
    """Per component the sum of |terms| of the first-order field (the scale of its residual):
    |h_j u_j| + |nu_j v_j|, |h_j v_j| + |nu_j u_j| + |F_j| (h_j = c_j / 2)."""
    y = np.asarray(y, float)
    sq = y * y
    nu1, nu2 = _slowflow.detunings(first, sq[..., 0] + sq[..., 1], sq[..., 2] + sq[..., 3])
    h1, h2 = 0.5 * np.asarray(first.c1, float), 0.5 * np.asarray(first.c2, float)
    F1, F2 = np.abs(first.F1), np.abs(first.F2)
    h = np.stack(np.broadcast_arrays(h1, h1, h2, h2), axis=-1)
    F = np.stack(np.broadcast_arrays(0.0 * F1, F1, 0.0 * F2, F2), axis=-1)
    return np.abs(h * y) + np.abs(np.stack([nu1, nu1, nu2, nu2], axis=-1) * y[..., _SWAP]) + F


#: (v1, u1, v2, u2) of (u1, v1, u2, v2): the component each detuning multiplies
_SWAP = [1, 0, 3, 2]


def _scaled(f, y, flow: SecondOrderFlow, size):
    """max over the equations of |f_i| / (sum of |terms| of equation i), ``size`` (..., 2)
    the series' sums of |terms| of each complex equation."""
    r = np.abs(f)
    scale = _scale1(y, flow.first()) + np.repeat(size, 2, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.divide(r, scale, out=r.copy(), where=scale > 0)
    return rel.max(axis=-1)


def residual(y, flow: SecondOrderFlow, lam=1.0):
    """Scaled residual: max over the equations of |rhs_i| / (sum of |terms| of equation i)."""
    return evaluate(y, flow, lam)[1]


def evaluate(y, flow: SecondOrderFlow, lam=1.0, jacobian: bool = False, residual: bool = True):
    """(rhs, residual or None, d rhs / d y or None) of :func:`rhs`, :func:`residual`,
    :func:`jacobian` at once (what a step of Newton's method needs, ``secondorder``)."""
    f = forms(flow)
    lam = np.asarray(lam, float)[..., None, None, None]
    dZ, J, (A1, A2) = _bilinear(y, f.low + lam * f.high, jacobian)
    out = _real(dZ)
    res = None
    if residual:
        size = np.einsum("...a,...ja->...j", A1, np.einsum("...jab,...b->...ja", f.size, A2))
        res = _scaled(out, y, flow, size)
    return out, res, None if J is None else _real_jacobian(J)


def correction_ratio(y, flow: SecondOrderFlow, lam=1.0):
    """The guard's ratio (``secondorder``): per mode |second-order part of dZ_j| over the
    first-order terms of mode j (sum of |terms| of its two equations); max over the modes."""
    d2 = parts(y, flow)[1]
    num = np.hypot(d2[..., 0::2], d2[..., 1::2])
    s = _scale1(y, flow.first())
    den = s[..., 0::2] + s[..., 1::2]
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return rel.max(axis=-1)


def solve(flow: SecondOrderFlow, seeds=None):
    """The second-order states continued from the complete first-order ones, and those
    Newton's method reaches from ``seeds`` (shape S + (M, 4), Cartesian; ``secondorder``)."""
    b = SecondOrderFlow(*(getattr(flow, f) for f in _PARAMS)).broadcast()
    S = b.shape
    flat = SecondOrderFlow(*(flat_array(getattr(b, f)) for f in _PARAMS))
    # what depends on the parameters only, once for every evaluation of the field
    flat = dataclasses.replace(flat, lam0=flat.first(), forms=forms(flat))
    first = _steady.solve(flat.first())
    return secondorder.solve_continued(first, flow, flat, S, evaluate, correction_ratio,
                                       VALID_MAX2, _steady.MAX_STATES, seeds)


# --------------------------------------------------------------------------- compiled kernel

@njit(cache=True)
def slow_rhs2(t, y, p, out):
    """The compiled second-order field: dy/dt into ``out`` (4,) for ``y`` (4,) = (u1, v1, u2,
    v2); ``p`` (2T,) the real and imaginary parts of the K_m (:func:`parameter_vector`).

    Written in real arithmetic on (re, im) pairs, so that complex arguments (the complex-step
    derivatives of the compiled cycles) pass through analytically."""
    u1, v1, u2, v2 = y[0], y[1], y[2], y[3]
    zero = 0.0 * u1
    d1r, d1i, d2r, d2i = zero, zero, zero, zero
    for m in range(_FIELD.shape[0]):
        tr = p[2 * m] + zero
        ti = p[2 * m + 1] + zero
        for _ in range(_FIELD[m, 2]):            # times Z1
            tr, ti = tr * u1 - ti * v1, tr * v1 + ti * u1
        for _ in range(_FIELD[m, 3]):            # times conj Z1
            tr, ti = tr * u1 + ti * v1, ti * u1 - tr * v1
        for _ in range(_FIELD[m, 4]):            # times Z2
            tr, ti = tr * u2 - ti * v2, tr * v2 + ti * u2
        for _ in range(_FIELD[m, 5]):            # times conj Z2
            tr, ti = tr * u2 + ti * v2, ti * u2 - tr * v2
        if _FIELD[m, 0] == 0:
            d1r += tr
            d1i += ti
        else:
            d2r += tr
            d2i += ti
    out[0], out[1], out[2], out[3] = d1r, d1i, d2r, d2i


def parameter_vector(flow: SecondOrderFlow) -> np.ndarray:
    """The kernel's parameters: real and imaginary parts of the K_m of a scalar flow, (2T,)."""
    K = flow.field_coefficients().reshape(-1)
    out = np.empty(2 * K.size)
    out[0::2], out[1::2] = K.real, K.imag
    return out


# --------------------------------------------------------------------------- the motion

def harmonics(params, slow, t):
    """The second-order part of the motion: (z, zdot, phi, phidot) of the harmonics z_2 .. z_4,
    phi_2 .. phi_4 of slow states ``slow`` (..., 4) at times ``t`` (broadcast)."""
    px, p2 = params.px, params.p2
    K = _c2.harmonic_coefficients(params.w, px, px - 1.0, p2 - params.w, params.c1, params.c2,
                                  params.rx, params.f2)
    Z1, B1, Z2, B2 = _monomials(slow)
    t = np.asarray(t, float)
    out = [np.zeros(np.broadcast_shapes(Z1.shape, t.shape), complex) for _ in range(4)]
    for m, (f, k, a, b, p1, q1, q2p, q2) in enumerate(_HARM.tolist()):
        om = a * px + b * p2
        term = K[m] * _pow(Z1, p1) * _pow(B1, q1) * _pow(Z2, q2p) * _pow(B2, q2) * np.exp(1j * om * t)
        out[2 * f] = out[2 * f] + term
        out[2 * f + 1] = out[2 * f + 1] + 1j * om * term
    return tuple(x.real for x in out)


def reconstruct(params, slow, t, add_forced: bool = True):
    """(z, zdot, phi, phidot) of the second-order solution of slow states ``slow`` at ``t``."""
    first = first_order_state(params, slow, t, add_forced=add_forced)
    return tuple(a + b for a, b in zip(first, harmonics(params, slow, t)))


#: Most fixed-point iterations of :func:`initial_state` (each gains a factor of the size of
#: the harmonics' slope, ~ a1 a2 |coefficient|; it stops at rounding level).
INVERT_STEPS = 60


def initial_state(params, initial, t0: float = 0.0, subtract_forced: bool = True) -> np.ndarray:
    """Cartesian slow state (4,) whose second-order motion matches ``initial`` at ``t0``."""
    y = initial_slow_state(params, initial, t0=t0, subtract_forced=subtract_forced)
    for _ in range(INVERT_STEPS):
        hz, hzd, hp, hpd = (float(x) for x in harmonics(params, y, t0))
        shifted = type(initial)(z=initial.z - hz, zdot=initial.zdot - hzd,
                                phi=initial.phi - hp, phidot=initial.phidot - hpd)
        y, prev = initial_slow_state(params, shifted, t0=t0, subtract_forced=subtract_forced), y
        if np.max(np.abs(y - prev)) <= 1e-15 * (1.0 + np.max(np.abs(y))):
            break
    return y
