"""Multiple-scale derivation of the slow flow (44)-(47) from the equations of motion (13)-(14).

Run ``python scripts/derive_slowflow.py`` to print the solvability conditions and the
closed forms of the cubic coefficients alpha, beta, gamma (resonance set {px ~ 1, p2 ~ w}, the
primary model), and ``python scripts/derive_slowflow.py --set 1~2w,px~1 --write`` to derive the
quadratic slow flow of the internal resonance 1 = 2w with px = 1 (model internal-1:2, orderings
in the comment above ``INTERNAL12_SCALING``) and write its coefficients to
src/pendres/models/internal12/coefficients.py; ``--order 2 --write`` carries the primary
model to the eps^4, eps^5 solvability conditions (section "the second order" below, about
5 s; the forcing's series in the detunings summed to its closed form, ``forcing2``) and
writes src/pendres/models/primary/coefficients2.py; ``--set 1~2w,px~1 --order 2
--write`` carries the internal resonance to eps^3 in the physical time (section "internal 1:2,
order 2", about 3-7 s) and writes src/pendres/models/internal12/coefficients2.py.

Method (section 3 of the paper, with its orderings):

* sin(phi) ~ phi - phi^3/6, cos(phi) ~ 1 - phi^2/2, eq. (16);
* c_i = eps^2 c~_i, f_i = eps^3 f~_i, r_x, r_y = eps^2 r~, eqs. (17)-(18);
* z = eps z1 + eps^2 z2 + eps^3 z3, phi = eps phi1 + eps^2 phi2 + eps^3 phi3 (the amplitudes
  are O(eps); this is what (19)-(20) mean, their printed form z = eps*zeta, zeta = sum eps^k
  zeta_k would make them O(eps^2));
* tau0 = tau, tau1 = eps tau, tau2 = eps^2 tau, d/dtau = D0 + eps D1 + eps^2 D2, eq. (21);
* px = 1 + eps sigma~1, p2 = w + eps sigma~2 (eq. (35)); py and p1 generic (no resonance).

Every quantity is a Laurent polynomial (class ``Laurent``) in eps, the fast exponentials
X = e^{i tau0}, Y = e^{i w tau0}, Q = e^{i py tau0}, R = e^{i p1 tau0}, the slow phases
E1 = e^{i sigma~1 tau1}, E2 = e^{i sigma~2 tau1}, the complex amplitudes A1, A2 with their
conjugates B1, B2 (independent generators), and their slow derivatives D1 A_j, D2 A_j, with
coefficients that are sympy expressions in the parameters.  D0 acts on a monomial
X^a Y^b Q^c R^d as multiplication by i (a + b w + c py + d p1).  A monomial is secular in the
z equation when it is X^{+-1} and in the phi equation when it is Y^{+-1} (w, py, p1 generic);
particular solutions of the other monomials bring the denominators that show where
resonances lie.

The eps^3 condition for A1 contains -D1^2 A1, which the O(eps^2) kinematic forcing makes
nonzero: the reconstituted z-forcing is rx px^2 (1 - sigma1/2) / 2 (see docs/errata.md, (38)).
The cubic coefficients are checked against the full equations in tests/test_frequency_shifts.py.

Reconstitution (eps -> 1, tildes dropped, A_j = a_j/2 e^{i psi_j}, theta_j = sigma_j tau - psi_j)
turns the solvability conditions 2i A1' = K1 A1 A2 B2 + ... and 2i w A2' = K2 A2 A1 B1 +
K3 A2^2 B2 + ... into (44)-(47) with alpha = K1/8, beta = K2/(8w), gamma = K3/(8w).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import sympy as sp

w, px, py, p1 = sp.symbols("w p_x p_y p_1", positive=True)
s1, s2 = sp.symbols("sigma1 sigma2", real=True)
rx, ry, f1, f2, c1, c2 = sp.symbols("r_x r_y f_1 f_2 c_1 c_2", positive=True)
I = sp.I

# generators of the Laurent polynomials, in a fixed order
GENS = ("eps", "X", "Y", "Q", "R", "P", "S", "E1", "E2",
        "A1", "B1", "A2", "B2",          # amplitudes and conjugates
        "P1", "PB1", "P2", "PB2",        # D1 of A1, B1, A2, B2 (unknown until solved)
        "S1", "SB1", "S2", "SB2")        # D2 of A1, B1, A2, B2 (unknown until solved)
IDX = {g: i for i, g in enumerate(GENS)}
p2 = sp.Symbol("p_2", positive=True)
# P = exp(i px tau0), S = exp(i p2 tau0): used only where px, p2 are generic (``denominators``);
# the resonant models write exp(i px tau) = X E1 and exp(i p2 tau) = Y E2 instead
FAST_RATES = {"X": sp.Integer(1), "Y": w, "Q": py, "R": p1, "P": px, "S": p2}
CONJ = {"A1": "B1", "B1": "A1", "A2": "B2", "B2": "A2", "P1": "PB1", "PB1": "P1",
        "P2": "PB2", "PB2": "P2", "S1": "SB1", "SB1": "S1", "S2": "SB2", "SB2": "S2"}
ORDER = 3   # highest power of eps kept (the primary model; a resonance set may choose another)


class Laurent:
    """Sparse Laurent polynomial {exponent tuple over GENS: sympy coefficient}, truncated in eps."""

    __slots__ = ("terms",)
    order = ORDER   # truncation; set for one derivation by ``_truncated``

    def __init__(self, terms=None):
        self.terms = {k: v for k, v in (terms or {}).items() if v != 0 and k[0] <= Laurent.order}

    @classmethod
    def gen(cls, name, power=1):
        key = [0] * len(GENS)
        key[IDX[name]] = power
        return cls({tuple(key): sp.Integer(1)})

    @classmethod
    def const(cls, c):
        return cls({(0,) * len(GENS): sp.sympify(c)})

    def __add__(self, other):
        other = other if isinstance(other, Laurent) else Laurent.const(other)
        out = dict(self.terms)
        for k, v in other.terms.items():
            out[k] = out.get(k, 0) + v
        return Laurent(out)

    __radd__ = __add__

    def __neg__(self):
        return Laurent({k: -v for k, v in self.terms.items()})

    def __sub__(self, other):
        return self + (-other)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, other):
        if not isinstance(other, Laurent):
            c = sp.sympify(other)
            return Laurent({k: c * v for k, v in self.terms.items()})
        out = {}
        for k1, v1 in self.terms.items():
            for k2, v2 in other.terms.items():
                if k1[0] + k2[0] > Laurent.order:
                    continue
                k = tuple(a + b for a, b in zip(k1, k2))
                out[k] = out.get(k, 0) + v1 * v2
        return Laurent(out)

    __rmul__ = __mul__

    def __pow__(self, n):
        out = Laurent.const(1)
        for _ in range(n):
            out = out * self
        return out

    def map_coeffs(self, f):
        return Laurent({k: f(v) for k, v in self.terms.items()})

    def derivation(self, images):
        """Apply the derivation that sends generator g to images[g] (a Laurent), by the product rule."""
        out = Laurent()
        for k, v in self.terms.items():
            mono = Laurent({k: v})
            for g, img in images.items():
                n = k[IDX[g]]
                if n:
                    out = out + mono * Laurent.gen(g, -1) * img * n
        return out

    def eps_coeff(self, n):
        """Coefficient of eps^n (a Laurent polynomial free of eps)."""
        return Laurent({(0,) + k[1:]: v for k, v in self.terms.items() if k[0] == n})

    def conj(self):
        out = {}
        for k, v in self.terms.items():
            key = list(k)
            for g in ("X", "Y", "Q", "R", "P", "S", "E1", "E2"):
                key[IDX[g]] = -k[IDX[g]]
            for g, h in CONJ.items():
                key[IDX[h]] = k[IDX[g]]
            out[tuple(key)] = sp.conjugate(v)
        return Laurent(out)

    def fast_frequency(self, key):
        return sum(key[IDX[g]] * r for g, r in FAST_RATES.items())

    def to_expr(self):
        syms = [sp.Symbol(g) for g in GENS]
        return sp.Add(*(v * sp.Mul(*(s**n for s, n in zip(syms, k))) for k, v in self.terms.items()))


def _d0(u: Laurent) -> Laurent:
    """D0 = d/dtau0: X^a Y^b Q^c R^d -> i (a + b w + c py + d p1) X^a Y^b Q^c R^d."""
    return Laurent({k: I * u.fast_frequency(k) * v for k, v in u.terms.items()})


def _time_derivative(D1: dict, D2: dict):
    """d/dtau = D0 + eps D1 + eps^2 D2 (eq. (21)); D1, D2 map generators to their derivatives."""
    eps = Laurent.gen("eps")

    def d(u):
        return _d0(u) + eps * u.derivation(D1) + eps**2 * u.derivation(D2)
    return d


#: eps powers of the small parameters, eqs. (17)-(18) (the primary model's orderings)
PRIMARY_SCALING = {"c": 2, "rx": 2, "ry": 2, "f1": 3, "f2": 3}


def _cos(fast, slow):
    """cos of the phase of the generator product fast * slow (slow may be None)."""
    G = Laurent.gen
    e = G(fast) * (G(slow) if slow else 1)
    e_inv = G(fast, -1) * (G(slow, -1) if slow else 1)
    return (e + e_inv) * sp.Rational(1, 2)


def _residuals(z: Laurent, phi: Laurent, d, scaling=None, p2_gens=("Y", "E2"),
               px_gens=("X", "E1")):
    """Left minus right sides of (13) and (14), Taylor expanded as in (16), to O(eps^order).

    ``scaling`` maps c (both dampings), rx, ry, f1, f2 to their power of eps; ``p2_gens``
    (``px_gens``) the fast and slow generators whose product is exp(i p2 tau) (exp(i px tau)).
    """
    G = Laurent.gen
    eps = G("eps")
    k = dict(PRIMARY_SCALING, **(scaling or {}))
    ec, erx, ery, ef1, ef2 = (eps**k[n] for n in ("c", "rx", "ry", "f1", "f2"))
    sin_phi = phi - phi**3 * sp.Rational(1, 6)
    cos_phi = 1 - phi**2 * sp.Rational(1, 2)
    cos_px = _cos(*px_gens)
    sin_py = (G("Q") - G("Q", -1)) * (1 / (2 * I))
    cos_p1 = (G("R") + G("R", -1)) * sp.Rational(1, 2)
    cos_p2 = _cos(*p2_gens)
    zd, phid = d(z), d(phi)
    zdd, phidd = d(zd), d(phid)
    rz = (zdd + ec * c1 * zd - (1 + z) * phid**2 + z + w**2 * (1 - cos_phi)
          - erx * rx * px**2 * cos_px * cos_phi - ery * ry * py**2 * sin_py * sin_phi
          - ef1 * f1 * cos_p1)
    rphi = ((1 + z)**2 * phidd + (ec * c2 + 2 * (1 + z) * zd) * phid + w**2 * sin_phi * (1 + z)
            - ery * ry * py**2 * (1 + z) * sin_py * cos_phi
            + erx * rx * px**2 * (1 + z) * cos_px * sin_phi - ef2 * f2 * cos_p2)
    return rz, rphi


Z_KEY = (1, 0, 0, 0, 0, 0)     # fast key of exp(i tau): the z-mode
PHI_KEY = (0, 1, 0, 0, 0, 0)   # fast key of exp(i w tau): the swing


def _fast_key(k):
    return tuple(k[IDX[g]] for g in FAST_RATES)


def _split(residual: Laurent, natural2, secular: tuple):
    """Secular part (fast key == secular, fast factor removed) and particular solution u of
    D0^2 u + natural2 u + residual = 0 for all other fast monomials."""
    sec, part = {}, {}
    anti = tuple(-s for s in secular)
    for k, v in residual.terms.items():
        fk = _fast_key(k)
        if fk == secular:
            key = list(k)
            for g in FAST_RATES:
                key[IDX[g]] = 0
            sec[tuple(key)] = sec.get(tuple(key), 0) + v
        elif fk == anti:
            continue   # the conjugate of the secular part: removed with it
        else:
            part[k] = part.get(k, 0) - v / (natural2 - residual.fast_frequency(k)**2)
    return (Laurent(sec).map_coeffs(sp.cancel), Laurent(part).map_coeffs(sp.cancel))


def _solve_linear(sec: Laurent, unknown: str) -> Laurent:
    """Solve sec = 0 for a generator that appears in it linearly with a constant coefficient."""
    i = IDX[unknown]
    lead = [(k, v) for k, v in sec.terms.items() if k[i] == 1]
    assert len(lead) == 1 and sum(lead[0][0]) == 1, (unknown, lead)
    a = lead[0][1]
    rest = Laurent({k: v for k, v in sec.terms.items() if k[i] == 0})
    assert len(rest.terms) + 1 == len(sec.terms)
    return (rest * (-1 / a)).map_coeffs(sp.cancel)


@functools.lru_cache(maxsize=None)
def solvability() -> dict:
    """Solvability conditions of orders eps^2 (36)-(37) and eps^3 (38)-(39).

    Returns {"D1": {generator: Laurent}, "D2": {...}} (the slow derivatives of A1, A2) and the
    particular solutions "z2", "phi2" (30)-(31) and "z3", "phi3" (32)-(33) for px = 1 + sigma1,
    p2 = w + sigma2 (so the kinematic and moment forcing are absorbed in the secular terms).
    """
    G = Laurent.gen
    eps = G("eps")
    z1 = G("A1") * G("X") + G("B1") * G("X", -1)           # (28)
    phi1 = G("A2") * G("Y") + G("B2") * G("Y", -1)         # (29)
    phases = {"E1": I * s1 * G("E1"), "E2": I * s2 * G("E2")}
    D1 = dict(phases, A1=G("P1"), B1=G("PB1"), A2=G("P2"), B2=G("PB2"))
    D2 = dict(A1=G("S1"), B1=G("SB1"), A2=G("S2"), B2=G("SB2"))
    d = _time_derivative(D1, D2)
    rz, rphi = _residuals(eps * z1, eps * phi1, d)
    assert not rz.eps_coeff(1).map_coeffs(sp.cancel).terms
    assert not rphi.eps_coeff(1).map_coeffs(sp.cancel).terms
    sec_z, z2 = _split(rz.eps_coeff(2), 1, Z_KEY)
    sec_phi, phi2 = _split(rphi.eps_coeff(2), w**2, PHI_KEY)
    dA1, dA2 = _solve_linear(sec_z, "P1"), _solve_linear(sec_phi, "P2")
    D1 = dict(phases, A1=dA1, B1=dA1.conj(), A2=dA2, B2=dA2.conj())
    d = _time_derivative(D1, D2)
    rz, rphi = _residuals(eps * z1 + eps**2 * z2, eps * phi1 + eps**2 * phi2, d)
    sec3z, z3 = _split(rz.eps_coeff(3), 1, Z_KEY)
    sec3phi, phi3 = _split(rphi.eps_coeff(3), w**2, PHI_KEY)
    D2 = {"A1": _solve_linear(sec3z, "S1"), "A2": _solve_linear(sec3phi, "S2")}
    return {"D1": {"A1": dA1, "A2": dA2}, "D2": D2, "z2": z2, "phi2": phi2,
            "z3": z3, "phi3": phi3}


@functools.lru_cache(maxsize=None)
def modulation() -> tuple[Laurent, Laurent]:
    """Reconstituted complex modulation equations (the corrected (42)-(43)).

    (rhs1, rhs2) of  2i dA1/dtau = rhs1  and  2i w dA2/dtau = rhs2  in the original parameters
    (eps = 1, tildes dropped, E_j = e^{i sigma_j tau}).
    """
    s = solvability()
    rhs1 = (s["D1"]["A1"] + s["D2"]["A1"]) * (2 * I)
    rhs2 = (s["D1"]["A2"] + s["D2"]["A2"]) * (2 * I * w)
    return rhs1.map_coeffs(sp.factor), rhs2.map_coeffs(sp.factor)


def structure() -> dict[str, dict[str, sp.Expr]]:
    """Every term of the reconstituted modulation equations.

    ``{"A1": {"A1*A2*B2": coefficient, ...}, "A2": {...}}``: keys are the monomials in the
    amplitudes and slow phases (as text, e.g. ``"E1"`` for the kinematic forcing), values the
    coefficients.  Used to confirm that nothing beyond the terms of (44)-(47) appears.
    """
    out = {}
    for name, rhs in zip(("A1", "A2"), modulation()):
        out[name] = {str(Laurent({k: sp.Integer(1)}).to_expr()): sp.factor(v)
                     for k, v in rhs.terms.items()}
    return out


def _coefficient(rhs: Laurent, monomial: str) -> sp.Expr:
    key = next(iter(Laurent.const(1).terms))
    key = list(key)
    for g in monomial.split("*"):
        key[IDX[g]] += 1
    return rhs.terms.get(tuple(key), sp.Integer(0))


@functools.lru_cache(maxsize=None)
def derive() -> dict[str, sp.Expr]:
    """Closed forms of the cubic coefficients of (44)-(47): {"alpha", "beta", "gamma"} in w."""
    rhs1, rhs2 = modulation()
    return {"alpha": sp.factor(_coefficient(rhs1, "A1*A2*B2") / 8),
            "beta": sp.factor(_coefficient(rhs2, "A2*A1*B1") / (8 * w)),
            "gamma": sp.factor(_coefficient(rhs2, "A2*A2*B2") / (8 * w))}


# --------------------------------------------------------------------------- resonance conditions

@functools.lru_cache(maxsize=None)
def denominators() -> frozenset:
    """Every small denominator of the expansion with all excitation frequencies generic.

    The derivation of ``solvability`` (the paper's orderings, to eps^3) with exp(i px tau)
    and exp(i p2 tau) as fast exponentials of their own (P, S) instead of X E1, Y E2, so that
    no excitation is assumed resonant.  The particular solutions z2, phi2, z3, phi3 then carry
    denominators natural^2 - frequency^2; their linear factors that can vanish for positive
    frequencies are the resonance conditions up to the order of the expansion.  Returns them
    as sympy expressions (each zero at one resonance), normalised to a positive leading
    coefficient in the order (px, p1, p2, py, w).
    """
    G = Laurent.gen
    eps = G("eps")
    z1 = G("A1") * G("X") + G("B1") * G("X", -1)
    phi1 = G("A2") * G("Y") + G("B2") * G("Y", -1)
    gens = {"px_gens": ("P", None), "p2_gens": ("S", None)}
    D1 = dict(A1=G("P1"), B1=G("PB1"), A2=G("P2"), B2=G("PB2"))
    D2 = dict(A1=G("S1"), B1=G("SB1"), A2=G("S2"), B2=G("SB2"))
    rz, rphi = _residuals(eps * z1, eps * phi1, _time_derivative(D1, D2), **gens)
    sec_z, z2 = _split(rz.eps_coeff(2), 1, Z_KEY)
    sec_phi, phi2 = _split(rphi.eps_coeff(2), w**2, PHI_KEY)
    dA1, dA2 = _solve_linear(sec_z, "P1"), _solve_linear(sec_phi, "P2")
    D1 = dict(A1=dA1, B1=dA1.conj(), A2=dA2, B2=dA2.conj())
    rz, rphi = _residuals(eps * z1 + eps**2 * z2, eps * phi1 + eps**2 * phi2,
                          _time_derivative(D1, D2), **gens)
    _, z3 = _split(rz.eps_coeff(3), 1, Z_KEY)
    _, phi3 = _split(rphi.eps_coeff(3), w**2, PHI_KEY)
    order = (px, p1, p2, py, w)
    out = set()
    for sol in (z2, phi2, z3, phi3):
        for v in sol.terms.values():
            for f, _ in sp.factor_list(sp.denom(sp.together(v)))[1]:
                poly = sp.Poly(f, *order)
                if poly.total_degree() != 1:
                    continue
                coeffs = [poly.coeff_monomial(x) for x in order] + [poly.coeff_monomial(1)]
                if all(c >= 0 for c in coeffs) or all(c <= 0 for c in coeffs):
                    continue   # cannot vanish for positive frequencies
                lead = next(c for c in coeffs if c != 0)
                out.add(sp.expand(f / lead))
    return frozenset(out)


# --------------------------------------------------------------------------- resonance sets
#
# The internal resonance 1 = 2w with the kinematic excitation px = 1 (model "internal-1:2").
# Orderings (amplitudes O(eps) as above):
#
# * z = eps z1 + eps^2 z2, phi = eps phi1 + eps^2 phi2; tau0 = tau, tau1 = eps tau; the
#   expansion stops at eps^2: the quadratic couplings (z phi, phi^2) enter one order earlier
#   than the cubic ones of (44)-(47), so the slow flow is quadratic;
# * c_i = eps c~_i (damping in the eps^2 condition), r_x, r_y, f_1, f_2 = eps^2 (forcing in
#   the eps^2 condition); the parametric term r_x px^2 cos(px tau) sin(phi) of (14) is then
#   O(eps^3) and drops out (it is smaller than the quadratic coupling z phi by c1: at a
#   steady state a1 ~ rx / c1);
# * 1 = 2w + eps sigma~_int, px = 1 + eps sigma~1; a monomial X^a Y^b is secular in the z
#   equation when a + b/2 = 1 and in the phi equation when a + b/2 = 1/2 (py, p1 generic);
#   the secular monomial keeps its fast factor relative to X (resp. Y), e.g. X^-1 Y^2 =
#   exp(i (2w - 1) tau), a slow phase.
#
# Reconstitution: A1 = Z1 exp(i sigma1 tau), A2 = Z2 exp(i nu tau) with nu = px/2 - w (the
# swing at half the excitation frequency), Z_j = (u_j - i v_j)/2 = a_j/2 exp(-i theta_j), so
# that z ~ a1 cos(px tau - theta1), phi ~ a2 cos(px tau/2 - theta2).  Every explicit time
# dependence cancels exactly when the moment is applied at p2 = px/2 (or f2 = 0): that is the
# condition for an autonomous slow flow, checked symbolically in ``internal12``.

INTERNAL12_SCALING = {"c": 1, "rx": 2, "ry": 2, "f1": 2, "f2": 2}

#: resonance set -> model name; the sets the derivation knows how to treat
RESONANCE_SETS = {frozenset({"px~1", "p2~w"}): "primary",
                  frozenset({"1~2w", "px~1"}): "internal-1:2"}


def _split_near(residual: Laurent, natural2, base: tuple, ratio=sp.Rational(1, 2)):
    """As ``_split``, for w = ratio + detuning: a monomial is secular when its fast frequency
    at w = ratio equals that of ``base`` (the fast key of the mode); the secular part keeps
    the fast factor relative to ``base`` (a slow phase)."""
    sec, part = {}, {}
    target = base[0] + base[1] * ratio
    for k, v in residual.terms.items():
        fk = _fast_key(k)
        f_at = fk[0] + fk[1] * ratio
        generic = not any(fk[2:])
        if generic and f_at == target:
            key = list(k)
            for g, b in zip(FAST_RATES, base):
                key[IDX[g]] -= b
            sec[tuple(key)] = sec.get(tuple(key), 0) + v
        elif generic and f_at == -target:
            continue
        else:
            part[k] = part.get(k, 0) - v / (natural2 - residual.fast_frequency(k)**2)
    return (Laurent(sec).map_coeffs(sp.cancel), Laurent(part).map_coeffs(sp.cancel))


@functools.lru_cache(maxsize=None)
def solvability_internal12() -> dict:
    """The eps^2 solvability conditions near 1 = 2w, px = 1 (orderings above).

    Returns {"D1": {"A1": Laurent, "A2": Laurent}, "z2", "phi2"}.
    """
    G = Laurent.gen
    eps = G("eps")
    saved, Laurent.order = Laurent.order, 2
    try:
        z1 = G("A1") * G("X") + G("B1") * G("X", -1)
        phi1 = G("A2") * G("Y") + G("B2") * G("Y", -1)
        phases = {"E1": I * s1 * G("E1"), "E2": I * s2 * G("E2")}
        D1 = dict(phases, A1=G("P1"), B1=G("PB1"), A2=G("P2"), B2=G("PB2"))
        d = _time_derivative(D1, {})
        rz, rphi = _residuals(eps * z1, eps * phi1, d, INTERNAL12_SCALING)
        assert not rz.eps_coeff(1).map_coeffs(sp.cancel).terms
        assert not rphi.eps_coeff(1).map_coeffs(sp.cancel).terms
        sec_z, z2 = _split_near(rz.eps_coeff(2), 1, Z_KEY)
        sec_phi, phi2 = _split_near(rphi.eps_coeff(2), w**2, PHI_KEY)
        return {"D1": {"A1": _solve_linear(sec_z, "P1"), "A2": _solve_linear(sec_phi, "P2")},
                "z2": z2, "phi2": phi2}
    finally:
        Laurent.order = saved


def structure_internal12() -> dict[str, dict[str, sp.Expr]]:
    """Terms of 2i A1' and 2i w A2' near 1 = 2w (as ``structure``; E2 = exp(i (p2 - w) tau))."""
    s = solvability_internal12()["D1"]
    out = {}
    for name, fac in (("A1", 2 * I), ("A2", 2 * I * w)):
        rhs = (s[name] * fac).map_coeffs(sp.factor)
        out[name] = {str(Laurent({k: sp.Integer(1)}).to_expr()): sp.factor(v)
                     for k, v in rhs.terms.items()}
    return out


@functools.lru_cache(maxsize=None)
def internal12() -> dict:
    """The Cartesian slow flow near 1 = 2w (model "internal-1:2") and its coefficients.

    Returns {"rhs": [u1', v1', u2', v2'] (sympy, in u1, v1, u2, v2, c1, c2, sigma1, nu, and
    the coefficients), "coefficients": {"q": .., "kappa": .., "F1": .., "F2": ..}} for

        u1' = -c1/2 u1 - sigma1 v1 + q u2 v2
        v1' = sigma1 u1 - c1/2 v1 - q/2 (u2^2 - v2^2) + F1
        u2' = -c2/2 u2 - nu v2 + kappa/2 (u1 v2 - v1 u2)
        v2' = nu u2 - c2/2 v2 + kappa/2 (u1 u2 + v1 v2) + F2

    with nu = px/2 - w.  Checks (assertions): the explicit time dependence cancels when
    p2 = px/2, and the equations have exactly this form.
    """
    t, nu = sp.symbols("tau nu", real=True)
    u1, v1, u2, v2 = sp.symbols("u1 v1 u2 v2", real=True)
    Z1, Z2 = (u1 - I * v1) / 2, (u2 - I * v2) / 2
    A = {"A1": Z1 * sp.exp(I * s1 * t), "B1": sp.conjugate(Z1) * sp.exp(-I * s1 * t),
         "A2": Z2 * sp.exp(I * nu * t), "B2": sp.conjugate(Z2) * sp.exp(-I * nu * t)}
    # slow phases: X -> exp(i t), Y -> exp(i w t) (relative factors only), E1, E2
    # with 1 - 2w = 2 nu - sigma1 (nu = px/2 - w, px = 1 + sigma1) and p2 - w = nu
    wv = (1 + s1) / 2 - nu
    sub = {"X": sp.exp(I * t), "Y": sp.exp(I * wv * t), "E1": sp.exp(I * s1 * t),
           "E2": sp.exp(I * nu * t)}
    s = solvability_internal12()["D1"]
    dZ = {}
    for name, rate in (("A1", s1), ("A2", nu)):
        expr = 0
        for k, v in s[name].terms.items():
            term = v.subs(w, wv)
            for g in GENS[1:]:
                n = k[IDX[g]]
                if n:
                    term *= (A[g] if g in A else sub[g]) ** n
            expr += term
        # A' = (Z' + i rate Z) e^{i rate t}  ->  Z' = A' e^{-i rate t} - i rate Z
        Z = Z1 if name == "A1" else Z2
        dZ[name] = sp.expand(sp.powsimp(sp.expand(expr * sp.exp(-I * rate * t)), combine="exp")
                             - I * rate * Z)
        assert not dZ[name].has(t), ("not autonomous", name, dZ[name])
    rhs = []
    for name in ("A1", "A2"):
        dz = dZ[name].subs(nu, (1 + s1) / 2 - w)   # back to w
        rhs += [sp.expand(2 * sp.re(dz)), sp.expand(-2 * sp.im(dz))]
    rhs = [sp.expand(r.subs(nu, (1 + s1) / 2 - w)) for r in rhs]
    nu_w = (1 + s1) / 2 - w
    q = sp.factor(rhs[0].coeff(u2).coeff(v2))
    kappa = sp.factor(2 * rhs[2].coeff(u1).coeff(v2))
    F1 = sp.factor(rhs[1].subs({u1: 0, v1: 0, u2: 0, v2: 0}))
    F2 = sp.factor(rhs[3].subs({u1: 0, v1: 0, u2: 0, v2: 0}))
    form = [-c1 / 2 * u1 - s1 * v1 + q * u2 * v2,
            s1 * u1 - c1 / 2 * v1 - q / 2 * (u2**2 - v2**2) + F1,
            -c2 / 2 * u2 - nu_w * v2 + kappa / 2 * (u1 * v2 - v1 * u2),
            nu_w * u2 - c2 / 2 * v2 + kappa / 2 * (u1 * u2 + v1 * v2) + F2]
    for r, f in zip(rhs, form):
        assert sp.simplify(r - f) == 0, (r, f)
    return {"rhs": form, "coefficients": {"q": q, "kappa": kappa, "F1": F1, "F2": F2}}


def derive_set(resonances) -> dict[str, sp.Expr]:
    """Coefficients of the slow flow for a resonance set, e.g. {"1~2w", "px~1"}.

    Known sets: ``RESONANCE_SETS``; others raise ValueError naming them.
    """
    model = RESONANCE_SETS.get(frozenset(resonances))
    if model == "primary":
        return derive()
    if model == "internal-1:2":
        return internal12()["coefficients"]
    known = ", ".join("{" + ", ".join(sorted(k)) + "}" for k in RESONANCE_SETS)
    raise ValueError(f"resonance set {sorted(resonances)}: expected one of {known}")


GENERATED = Path(__file__).resolve().parent.parent / "src" / "pendres" / "models" / "internal12" / "coefficients.py"


def internal12_module() -> str:
    """Text of src/pendres/models/internal12/coefficients.py (written with --write)."""
    plain = {px: sp.Symbol("px"), rx: sp.Symbol("rx"), f2: sp.Symbol("f2"),
             c1: sp.Symbol("c1"), c2: sp.Symbol("c2")}
    c = {k: v.subs(plain) for k, v in internal12()["coefficients"].items()}
    lines = [
        '"""Coefficients of the internal-resonance slow flow (1 = 2w, px = 1).',
        "",
        "GENERATED by `python scripts/derive_slowflow.py --set 1~2w,px~1 --write`; do not edit.",
        "The derivation and its checks are in that script (``internal12``); the slow flow is",
        "",
    ]
    for name, f in zip(("u1", "v1", "u2", "v2"), internal12()["rhs"]):
        lines.append(f"    {name}' = {f.subs(plain)}")
    lines += ['"""', "", "from __future__ import annotations", ""]
    args = {"q": "w", "kappa": "w", "F1": "rx, px", "F2": "f2, w"}
    docs = {"q": "Coefficient of the swing's quadratic forcing of the z-mode, u2 v2 in u1'.",
            "kappa": "Coefficient of the parametric coupling z phi in the swing's equations (x 2).",
            "F1": "Kinematic forcing of the z-mode (v1').",
            "F2": "Moment forcing of the swing (v2'), applied at p2 = px/2."}
    for name in ("q", "kappa", "F1", "F2"):
        expr = sp.pycode(c[name]).replace("math.", "")
        lines += ["", f"def {name}({args[name]}):", f'    """{docs[name]}"""', f"    return {expr}", ""]
    return "\n".join(lines).rstrip() + "\n"


# --------------------------------------------------------------------------- internal 1:2, order 2
#
# The internal resonance 1 = 2w, px = 1 one order further (``--set 1~2w,px~1 --order 2``).
# Same orderings as ``INTERNAL12_SCALING`` (amplitudes, damping O(eps); rx, f2 O(eps^2)),
# expansion to eps^3: z = eps z1 + eps^2 z2, phi = eps phi1 + eps^2 phi2 and
#
#     dA_j/dtau = eps F1_j(A, tau) + eps^2 F2_j(A, tau)
#
# in the physical time (Nayfeh's reconstitution done during the expansion: one set of
# modulation equations, no hierarchy D1, D2).  Every exponential keeps its exact frequency:
# X = e^{i tau}, Y = e^{i w tau}, P = e^{i px tau}, S = e^{i p2 tau}, and d/dtau acts on a
# monomial as i (its exact frequency) plus the derivation A_j -> dA_j/dtau.  A monomial of
# the eps^n residual is near-resonant with the z-mode when its frequency at 1 = 2w, px = 1,
# p2 = px/2 is 1 (with the swing: 1/2); such a monomial m of exact frequency Omega_m goes
# into F(n-1) with the fast factor of the mode removed, from
#
#     residual_m + i (Omega_m + omega) F_m = 0      (omega = 1 for z, w for phi),
#
# the linear part of d^2/dtau^2 (A e^{i omega tau}) acting on it; every other monomial
# goes into the particular solution z_{n-1}, phi_{n-1} (denominator omega^2 - Omega_m^2).  The
# near-resonant exponentials (e.g. X^-1 Y^2 = e^{i (2w - 1) tau}) are thereby never
# expanded, the detunings 1 - 2w, px - 1 need no ordering of their own, and at exact
# resonance the factor i (Omega_m + omega) is the 2 i omega of the textbook expansion.
# The eps^3 residual contains F1 through d/dtau of z1, phi1, z2, phi2 (A'' terms, damping
# and nonlinearities acting on A'), and the cubic terms of (13)-(14): the swing's backbone
# bending phi^3, the spring's response z2 fed back through the quadratic couplings, and the
# parametric term rx px^2 cos(px tau) sin(phi) of (14) that the first order leaves out.
# ry, f1 stay non-resonant forced responses (their first secular terms are O(eps^4)).

INTERNAL12_2_SCALING = {"c": 1, "rx": 2, "ry": 9, "f1": 9, "f2": 2}

#: frequency of each fast generator at the resonance 1 = 2w, px = 1, p2 = px/2
_AT_RESONANCE = {"X": sp.Integer(1), "Y": sp.Rational(1, 2), "P": sp.Integer(1),
                 "S": sp.Rational(1, 2)}


def _split_exact(residual: Laurent, natural2, omega, mode: str, target):
    """(F, u): the near-resonant part of ``residual`` solved for the amplitude's derivative
    F (fast factor ``mode`` removed) and the particular solution u of
    D0^2 u + natural2 u + (the rest) = 0 (comment above ``INTERNAL12_2_SCALING``)."""
    F, part = {}, {}
    for k, v in residual.terms.items():
        assert not (k[IDX["Q"]] or k[IDX["R"]] or k[IDX["E1"]] or k[IDX["E2"]]), k
        f_at = sum(k[IDX[g]] * r for g, r in _AT_RESONANCE.items())
        om = residual.fast_frequency(k)
        if f_at == target:
            key = list(k)
            key[IDX[mode]] -= 1
            key = tuple(key)
            F[key] = F.get(key, 0) - v / (I * (om + omega))
        elif f_at == -target:
            continue   # the conjugate of a near-resonant term: solved with it
        else:
            part[k] = part.get(k, 0) - v / (natural2 - om**2)
    return (Laurent(F).map_coeffs(lambda e: sp.factor(sp.cancel(e))),
            Laurent(part).map_coeffs(lambda e: sp.factor(sp.cancel(e))))


def _physical_time_derivative(images: dict):
    """d/dtau = i (exact frequency) + the derivation A_j -> images[A_j] (B_j -> conjugates)."""
    full = {}
    for a, b in (("A1", "B1"), ("A2", "B2")):
        if a in images:
            full[a], full[b] = images[a], images[a].conj()

    def d(u):
        return _d0(u) + (u.derivation(full) if full else Laurent())
    return d


@functools.lru_cache(maxsize=None)
def solvability_internal12_order2() -> dict:
    """dA_j/dtau near 1 = 2w, px = 1 to eps^2 (comment above ``INTERNAL12_2_SCALING``).

    Returns {"F1": {"A1", "A2"}, "F2": {"A1", "A2"}} (Laurent, eps-free; eps = 1 recovers
    the physical amplitudes) and the second-order parts of the motion "z2", "phi2".
    """
    G = Laurent.gen
    eps = G("eps")
    saved, Laurent.order = Laurent.order, 3
    gens = {"px_gens": ("P", None), "p2_gens": ("S", None)}
    try:
        z1 = G("A1") * G("X") + G("B1") * G("X", -1)
        phi1 = G("A2") * G("Y") + G("B2") * G("Y", -1)
        rz, rphi = _residuals(eps * z1, eps * phi1, _physical_time_derivative({}),
                              INTERNAL12_2_SCALING, **gens)
        assert not rz.eps_coeff(1).map_coeffs(sp.cancel).terms
        assert not rphi.eps_coeff(1).map_coeffs(sp.cancel).terms
        F1z, z2 = _split_exact(rz.eps_coeff(2), 1, 1, "X", 1)
        F1p, phi2 = _split_exact(rphi.eps_coeff(2), w**2, w, "Y", sp.Rational(1, 2))
        d = _physical_time_derivative({"A1": eps * F1z, "A2": eps * F1p})
        rz, rphi = _residuals(eps * z1 + eps**2 * z2, eps * phi1 + eps**2 * phi2, d,
                              INTERNAL12_2_SCALING, **gens)
        # F1 removes the near-resonant part of the eps^2 residual exactly, z2, phi2 the rest
        for r in (rz, rphi):
            assert not r.eps_coeff(2).map_coeffs(sp.cancel).terms
        F2z, _ = _split_exact(rz.eps_coeff(3), 1, 1, "X", 1)
        F2p, _ = _split_exact(rphi.eps_coeff(3), w**2, w, "Y", sp.Rational(1, 2))
    finally:
        Laurent.order = saved
    return {"F1": {"A1": F1z, "A2": F1p}, "F2": {"A1": F2z, "A2": F2p}, "z2": z2, "phi2": phi2}


#: exponents (k1, l1, k2, l2) of Z1^k1 conj(Z1)^l1 Z2^k2 conj(Z2)^l2
_AMP_GENS = ("A1", "B1", "A2", "B2")


@functools.lru_cache(maxsize=None)
def internal12_order2() -> dict:
    """The complex slow flow of the 1:2 model at second order, autonomous form.

    With A1 = Z1 e^{i (px - 1) tau}, A2 = Z2 e^{i (px/2 - w) tau} (so z ~ Z1 e^{i px tau} +
    c.c., phi ~ Z2 e^{i px tau/2} + c.c.; Z_j = (u_j - i v_j)/2 as at first order) and
    p2 = px/2, every explicit time dependence cancels (checked here, monomial by monomial):

        dZ_j/dtau = sum over terms  coefficient * Z1^k1 conj(Z1)^l1 Z2^k2 conj(Z2)^l2

    Returns {"terms": {(j, k1, l1, k2, l2, order): coefficient}} with j = 1, 2 the equation
    and order 1 or 2 the eps power of the term (eps F1 or eps^2 F2: a monomial may appear
    at both; the rotation -i rate Z belongs to order 1), plus "z2", "phi2": the second-order
    motion as
    {(n_px_half, k1, l1, k2, l2): coefficient} of e^{i n px tau / 2} Z1^k1 ... (real part
    taken twice where n > 0; the n = 0 term as it stands).
    """
    s = solvability_internal12_order2()
    rate = {"A1": px - 1, "B1": -(px - 1), "A2": px / 2 - w, "B2": -(px / 2 - w)}
    fast = {"X": sp.Integer(1), "Y": w, "P": px, "S": px / 2}
    terms = {}
    for j, name, mode_rate in ((1, "A1", px - 1), (2, "A2", px / 2 - w)):
        for order in (1, 2):
            for k, v in s[f"F{order}"][name].terms.items():
                phase = sum(k[IDX[g]] * r for g, r in fast.items())
                phase += sum(k[IDX[g]] * rate[g] for g in _AMP_GENS) - mode_rate
                assert sp.expand(phase) == 0, ("not autonomous", name, k, phase)
                key = (j,) + tuple(k[IDX[g]] for g in _AMP_GENS) + (order,)
                terms[key] = terms.get(key, 0) + v.subs(p2, px / 2)
        key = (j,) + tuple(int(g == name) for g in _AMP_GENS) + (1,)
        terms[key] = terms.get(key, 0) - I * mode_rate    # Z' = A' e^{-i rate tau} - i rate Z
    terms = {k: sp.factor(sp.cancel(v)) for k, v in terms.items()}
    terms = {k: v for k, v in terms.items() if v != 0}
    motion = {}
    for name, part in (("z2", s["z2"]), ("phi2", s["phi2"])):
        out = {}
        for k, v in part.terms.items():
            phase = sum(k[IDX[g]] * r for g, r in fast.items())
            phase += sum(k[IDX[g]] * rate[g] for g in _AMP_GENS)
            n = sp.expand(2 * phase / px)
            assert n.is_integer, ("second-order motion not at a multiple of px/2", name, k)
            if n < 0:
                continue   # the conjugate of the n > 0 term
            key = (int(n),) + tuple(k[IDX[g]] for g in _AMP_GENS)
            out[key] = sp.factor(sp.cancel(out.get(key, 0) + v.subs(p2, px / 2)))
        motion[name] = out
    return {"terms": terms, "z2": motion["z2"], "phi2": motion["phi2"]}


GENERATED_INTERNAL12_2 = GENERATED.parent / "coefficients2.py"


def _pycode_complex(expr, plain) -> str:
    """Python text of a coefficient, split as real + 1j * imaginary (all symbols real), in
    the plain names ``plain``."""
    re_, im_ = (sp.factor(sp.cancel(x)).subs(plain)
                for x in sp.expand_complex(expr).as_real_imag())
    parts = []
    if re_ != 0:
        parts.append(f"({sp.pycode(re_)})")
    if im_ != 0:
        parts.append(f"1j * ({sp.pycode(im_)})")
    return (" + ".join(parts) or "0.0").replace("math.", "")


def internal12_order2_module() -> str:
    """Text of src/pendres/models/internal12/coefficients2.py (written with --order 2 --write)."""
    plain = {px: sp.Symbol("px"), rx: sp.Symbol("rx"), f2: sp.Symbol("f2"),
             c1: sp.Symbol("c1"), c2: sp.Symbol("c2")}
    r = internal12_order2()
    terms = sorted(r["terms"].items())
    lines = [
        '"""Coefficients of the internal-resonance slow flow at second order (1 = 2w, px = 1).',
        "",
        "GENERATED by `python scripts/derive_slowflow.py --set 1~2w,px~1 --order 2 --write`; do not",
        "edit.  The derivation and its checks are in that script (``internal12_order2``).  With",
        "Z_j = (u_j - i v_j)/2 (z ~ Z1 e^{i px tau} + c.c., phi ~ Z2 e^{i px tau/2} + c.c.):",
        "",
        "    dZ_j/dtau = sum over TERMS (j, k1, l1, k2, l2) of",
        "                coefficient * Z1^k1 conj(Z1)^l1 Z2^k2 conj(Z2)^l2",
        "",
        "and the second-order motion z2, phi2 (the non-resonant harmonics, Z2_TERMS, PHI2_TERMS",
        "(n, k1, l1, k2, l2): the term coefficient * Z-monomial * e^{i n px tau/2}, plus its",
        "conjugate where n > 0).  Terms, [eps order] (order 1: eps F1, the first order in",
        "the physical time with exact frequencies; order 2: eps^2 F2, the corrections):",
        "",
    ]
    for (j, *e, o), v in terms:
        lines.append(f"    Z{j}' += [{o}] ({sp.factor(v.subs(plain))}) * Z1^{e[0]} Z1b^{e[1]} Z2^{e[2]} Z2b^{e[3]}")
    lines += ['"""', "", "from __future__ import annotations", "", "import numpy as np", ""]
    lines += ["#: (equation, k1, l1, k2, l2) of every term of dZ_j/dtau",
              "TERMS = (" + "".join(f"\n    {k[:5]}," for k, _ in terms) + "\n)", "",
              "#: eps order of each term (1: first order, 2: the second-order correction)",
              "ORDERS = (" + ", ".join(str(k[5]) for k, _ in terms) + ",)", ""]
    lines += ["", "def coefficients(w, px, c1, c2, rx, f2):",
              '    """Complex coefficients of TERMS, shape broadcast(arguments) + (len(TERMS),)."""',
              "    shape = np.broadcast(w, px, c1, c2, rx, f2).shape",
              "    return np.stack([np.broadcast_to(np.asarray(x, complex), shape) for x in ("]
    for _, v in terms:
        lines.append(f"        {_pycode_complex(v, plain)},")
    lines += ["    )], axis=-1)", ""]
    for name, label in (("z2", "Z2_TERMS"), ("phi2", "PHI2_TERMS")):
        items = sorted(r[name].items())
        lines += ["", f"#: (n, k1, l1, k2, l2) of every term of {name}",
                  f"{label} = (" + "".join(f"\n    {k}," for k, _ in items) + "\n)", "",
                  "", f"def {name}_coefficients(w, px):",
                  f'    """Coefficients of {label}, shape broadcast(w, px) + (len({label}),)."""',
                  "    shape = np.broadcast(w, px).shape",
                  "    return np.stack([np.broadcast_to(np.asarray(x, complex), shape) for x in ("]
        for _, v in items:
            lines.append(f"        {_pycode_complex(v, plain)},")
        lines += ["    )], axis=-1)", ""]
    return "\n".join(lines).rstrip() + "\n"


def _main_internal12_order2(write: bool) -> int:
    """Print (and with ``write`` write) the second-order 1:2 slow flow."""
    import time
    t0 = time.perf_counter()
    r = internal12_order2()
    print(f"Second-order slow flow near 1 = 2w, px = 1 (derived in {time.perf_counter() - t0:.1f} s);")
    print("dZ_j/dtau = sum of coefficient * Z1^k1 conj(Z1)^l1 Z2^k2 conj(Z2)^l2, [eps order]:")
    for (j, *e, o), v in sorted(r["terms"].items()):
        print(f"  Z{j}' [{o}] (k1, l1, k2, l2) = {tuple(e)}:  {v}")
    for name in ("z2", "phi2"):
        print(f"\nSecond-order motion {name} (n: at e^(i n px tau/2), + c.c. for n > 0):")
        for (n, *e), v in sorted(r[name].items()):
            print(f"  n = {n}, (k1, l1, k2, l2) = {tuple(e)}:  {v}")
    if write:
        GENERATED_INTERNAL12_2.write_text(internal12_order2_module())
        print(f"\nwrote {GENERATED_INTERNAL12_2}")
    return 0



# --------------------------------------------------------------------------- the second order
#
# The primary resonances carried to the next nonzero order: eps^4 and eps^5 solvability
# conditions (D3 A_j, D4 A_j), same orderings as above (c, rx = eps^2, f2 = eps^3,
# sigma_j = eps sigma~_j, amplitudes O(eps)), sin and cos to the fifth power, ry = f1 = 0 (the
# primary model's slow flow does not depend on them). sympy's rational functions are far too
# slow for this size, so the coefficients are flint polynomials: ``_Cx`` holds
# (re + i im) / den with re, im in Q[w, px, sigma1, sigma2, c1, c2, rx, f2] and den in Q[w]
# (a product of the small denominators natural^2 - frequency^2), combined without gcds except
# where two denominators differ. The reconstitution (eps -> 1) is Nayfeh's: one complex
# modulation equation per mode, dA_j/dtau = D1 A_j + ... + D4 A_j, written in the slow flow's
# Cartesian variables Z_j = u_j + i v_j = a_j exp(i theta_j), A_j = conj(Z_j)/2 E_j:
#
#     dZ_j/dtau = i sigma_j Z_j + 2 conj(E_j^{-1} sum_k D_k A_j).

import flint  # noqa: E402  (python-flint, a dependency of pendres)

O2_VARS = ("w", "px", "sigma1", "sigma2", "c1", "c2", "rx", "f2")
_CTX = flint.fmpq_mpoly_ctx.get(O2_VARS, "lex")
_GW = _CTX.gens()
_P1 = _CTX.from_dict({(0,) * len(O2_VARS): 1})
_P0 = _P1 - _P1
O2_GENS = ("eps", "X", "Y", "E1", "E2", "A1", "B1", "A2", "B2")
O2_IDX = {g: i for i, g in enumerate(O2_GENS)}
O2_CONJ = {"A1": "B1", "B1": "A1", "A2": "B2", "B2": "A2"}


def _pvar(name):
    return _GW[O2_VARS.index(name)]


class _Cx:
    """(re + i im) / den: re, im polynomials in O2_VARS, den a polynomial in w (flint)."""

    __slots__ = ("re", "im", "den")

    def __init__(self, re, im=None, den=None):
        self.re, self.im = re, (_P0 if im is None else im)
        self.den = _P1 if den is None else den

    def is_zero(self):
        return self.re == 0 and self.im == 0

    def __add__(self, o):
        if self.den == o.den:
            return _Cx(self.re + o.re, self.im + o.im, self.den)
        g = self.den.gcd(o.den)
        a, b = o.den / g, self.den / g
        return _Cx(self.re * a + o.re * b, self.im * a + o.im * b, self.den * a)

    def __neg__(self):
        return _Cx(-self.re, -self.im, self.den)

    def __mul__(self, o):
        return _Cx(self.re * o.re - self.im * o.im, self.re * o.im + self.im * o.re,
                   self.den * o.den)

    def scale(self, p):
        """times the real polynomial p"""
        return _Cx(self.re * p, self.im * p, self.den)

    def times_i(self):
        return _Cx(-self.im, self.re, self.den)

    def over(self, p):
        """divided by the real polynomial p in w"""
        return _Cx(self.re, self.im, self.den * p)

    def conj(self):
        return _Cx(self.re, -self.im, self.den)

    def reduced(self):
        g = self.den.gcd(self.re).gcd(self.im) if not self.is_zero() else self.den
        out = _Cx(self.re / g, self.im / g, self.den / g)
        lead = out.den.leading_coefficient() if hasattr(out.den, "leading_coefficient") else None
        return out if lead in (None, 1) else _Cx(out.re / lead, out.im / lead, out.den / lead)

    def sympy(self):
        syms = {n: sp.Symbol(n, real=True) for n in O2_VARS}

        def conv(p):
            return sp.Add(*(sp.Rational(int(c.p), int(c.q)) * sp.Mul(*(syms[n]**e for n, e in zip(O2_VARS, m)))
                            for m, c in p.to_dict().items()))
        return (conv(self.re) + sp.I * conv(self.im)) / conv(self.den)


def _cx(c):
    """A rational (or Gaussian rational via sympy) constant as _Cx."""
    c = sp.nsimplify(c)
    re, im = sp.re(c), sp.im(c)
    return _Cx(_P1 * flint.fmpq(int(sp.fraction(re)[0]), int(sp.fraction(re)[1])),
               _P1 * flint.fmpq(int(sp.fraction(im)[0]), int(sp.fraction(im)[1])))


class _L:
    """Sparse Laurent polynomial over O2_GENS with _Cx coefficients, truncated in eps."""

    __slots__ = ("t",)
    order = 5

    def __init__(self, t=None):
        self.t = {k: v for k, v in (t or {}).items() if k[0] <= _L.order and not v.is_zero()}

    @classmethod
    def gen(cls, name, power=1, coeff=None):
        k = [0] * len(O2_GENS)
        k[O2_IDX[name]] = power
        return cls({tuple(k): coeff or _Cx(_P1)})

    @classmethod
    def const(cls, c):
        return cls({(0,) * len(O2_GENS): c if isinstance(c, _Cx) else _cx(c)})

    def __add__(self, o):
        o = o if isinstance(o, _L) else _L.const(o)
        out = dict(self.t)
        for k, v in o.t.items():
            out[k] = out[k] + v if k in out else v
        return _L(out)

    __radd__ = __add__

    def __neg__(self):
        return _L({k: -v for k, v in self.t.items()})

    def __sub__(self, o):
        return self + (-o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if not isinstance(o, _L):
            o = _L.const(o)
        out = {}
        top = _L.order
        for k1, v1 in self.t.items():
            for k2, v2 in o.t.items():
                if k1[0] + k2[0] > top:
                    continue
                k = tuple(a + b for a, b in zip(k1, k2))
                p = v1 * v2
                out[k] = out[k] + p if k in out else p
        return _L(out)

    __rmul__ = __mul__

    def __pow__(self, n):
        out = _L.const(1)
        for _ in range(n):
            out = out * self
        return out

    def map(self, f):
        return _L({k: f(v) for k, v in self.t.items()})

    def eps(self, n):
        return _L({(0,) + k[1:]: v for k, v in self.t.items() if k[0] == n})

    def conj(self):
        out = {}
        for k, v in self.t.items():
            key = list(k)
            for g in ("X", "Y", "E1", "E2"):
                key[O2_IDX[g]] = -k[O2_IDX[g]]
            for g, h in O2_CONJ.items():
                key[O2_IDX[h]] = k[O2_IDX[g]]
            out[tuple(key)] = v.conj()
        return _L(out)

    def derivation(self, images):
        out = _L()
        for k, v in self.t.items():
            for g, img in images.items():
                n = k[O2_IDX[g]]
                if n:
                    key = list(k)
                    key[O2_IDX[g]] -= 1
                    out = out + _L({tuple(key): v.scale(_P1 * n)}) * img
        return out


def _omega(k):
    """fast frequency a + b w of a key (a polynomial)"""
    return _P1 * k[O2_IDX["X"]] + _pvar("w") * k[O2_IDX["Y"]]


def _o2_d0(u):
    return _L({k: v.scale(_omega(k)).times_i() for k, v in u.t.items()})


def _o2_time_derivative(Ds):
    """d/dtau = D0 + sum_k eps^k D_k; Ds = {k: {generator: _L image}}."""
    def d(u):
        out = _o2_d0(u)
        for k, img in Ds.items():
            out = out + _L.gen("eps", k) * u.derivation(img)
        return out
    return d


def _o2_residuals(z, phi, d):
    """(13), (14) minus their right sides, sin/cos to phi^5, ry = f1 = 0 (see above)."""
    G, eps = _L.gen, _L.gen("eps")
    half = _cx(sp.Rational(1, 2))
    w2 = _Cx(_pvar("w")**2)
    p2_ = phi * phi
    p3_ = p2_ * phi
    sin_phi = phi - p3_ * _L.const(sp.Rational(1, 6)) + p3_ * p2_ * _L.const(sp.Rational(1, 120))
    cos_phi = 1 - p2_ * _L.const(sp.Rational(1, 2)) + p2_ * p2_ * _L.const(sp.Rational(1, 24))
    cos_px = (G("X") * G("E1") + G("X", -1) * G("E1", -1)) * _L.const(half)
    cos_p2 = (G("Y") * G("E2") + G("Y", -1) * G("E2", -1)) * _L.const(half)
    c1_, c2_ = _L.const(_Cx(_pvar("c1"))), _L.const(_Cx(_pvar("c2")))
    rxpx2 = _L.const(_Cx(_pvar("rx") * _pvar("px")**2))
    f2_ = _L.const(_Cx(_pvar("f2")))
    W2 = _L.const(w2)
    zd, phid = d(z), d(phi)
    zdd, phidd = d(zd), d(phid)
    one_z = 1 + z
    e2, e3 = eps * eps, eps * eps * eps
    rz = (zdd + e2 * c1_ * zd - one_z * phid * phid + z + W2 * (1 - cos_phi)
          - e2 * rxpx2 * cos_px * cos_phi)
    rphi = (one_z * one_z * phidd + (e2 * c2_ + 2 * one_z * zd) * phid + W2 * sin_phi * one_z
            + e2 * rxpx2 * one_z * cos_px * sin_phi - e3 * f2_ * cos_p2)
    return rz, rphi


def _o2_split(res, natural2, secular):
    """secular part (fast factor removed) and particular solution of D0^2 u + natural2 u + res = 0"""
    sec, part = {}, {}
    ix, iy = O2_IDX["X"], O2_IDX["Y"]
    for k, v in res.t.items():
        fk = (k[ix], k[iy])
        if fk == secular:
            key = list(k)
            key[ix] = key[iy] = 0
            sec[tuple(key)] = v
        elif fk == (-secular[0], -secular[1]):
            continue
        else:
            om = _omega(k)
            part[k] = (-v).over(natural2 - om * om)
    return _L(sec), _L(part)


@functools.lru_cache(maxsize=None)
def solvability2(top: int = 5) -> dict:
    """The solvability conditions of the primary model through eps^top (D1 .. D_{top-1}) and
    the particular solutions z_2 .. z_top, phi_2 .. phi_top (eps = 1 in neither)."""
    G, eps = _L.gen, _L.gen("eps")
    saved, _L.order = _L.order, top
    try:
        z = [None, G("A1") * G("X") + G("B1") * G("X", -1)]
        phi = [None, G("A2") * G("Y") + G("B2") * G("Y", -1)]
        phases = {"E1": G("E1", 1, _Cx(_pvar("sigma1")).times_i()),
                  "E2": G("E2", 1, _Cx(_pvar("sigma2")).times_i())}
        Ds = {}
        w = _pvar("w")
        for n in range(2, top + 1):
            _L.order = n
            Z = sum((eps ** k * z[k] for k in range(1, n)), _L())
            PHI = sum((eps ** k * phi[k] for k in range(1, n)), _L())
            rz, rphi = _o2_residuals(Z, PHI, _o2_time_derivative(Ds))
            assert n > 2 or (not rz.eps(1).t and not rphi.eps(1).t)
            sz, pz = _o2_split(rz.eps(n), _P1, (1, 0))
            sp_, pp = _o2_split(rphi.eps(n), w * w, (0, 1))
            # 2i D_{n-1}A1 + sz = 0,  2i w D_{n-1}A2 + sp = 0
            dA1 = sz.map(lambda v: v.times_i().over(_P1 * 2))            # -sz/(2i) = i sz/2
            dA2 = sp_.map(lambda v: v.times_i().over(2 * w))
            dA1, dA2 = dA1.map(lambda v: v.reduced()), dA2.map(lambda v: v.reduced())
            Ds[n - 1] = dict(phases if n == 2 else {}, A1=dA1, B1=dA1.conj(), A2=dA2, B2=dA2.conj())
            z.append(pz.map(lambda v: v.reduced()))
            phi.append(pp.map(lambda v: v.reduced()))
        return {"D": {k: {"A1": v["A1"], "A2": v["A2"]} for k, v in Ds.items()},
                "z": z, "phi": phi}
    finally:
        _L.order = saved


def _power_of_two(n):
    return _cx(sp.Rational(1, 2**n))


@functools.lru_cache(maxsize=None)
def modulation2(top: int = 5):
    """The reconstituted Cartesian slow flow, as terms of dZ_j/dtau (module comment above).

    Returns a list of (j, k, p1, q1, p2, q2, coefficient _Cx): the term
    coefficient * Z1^p1 conj(Z1)^q1 Z2^p2 conj(Z2)^q2 of dZ_j/dtau (j = 0: Z1, 1: Z2) from
    D_k A_j (the i sigma_j Z_j of the phases is k = 1). Checks (assertions): no fast factor
    remains, every term has the phase of its mode (the flow is autonomous).
    """
    s = solvability2(top)
    out = []
    ie = {"E1": O2_IDX["E1"], "E2": O2_IDX["E2"]}
    for j, name, E in ((0, "A1", "E1"), (1, "A2", "E2")):
        sig = _Cx(_pvar("sigma1" if j == 0 else "sigma2")).times_i()
        out.append((j, 1, 1 - j, 0, j, 0, sig))
        for k, D in s["D"].items():
            for key, v in D[name].t.items():
                assert key[O2_IDX["X"]] == key[O2_IDX["Y"]] == 0, key
                n1, m1, n2, m2 = (key[O2_IDX[g]] for g in ("A1", "B1", "A2", "B2"))
                e1 = key[ie["E1"]] + n1 - m1
                e2 = key[ie["E2"]] + n2 - m2
                assert (e1, e2) == ((1, 0) if j == 0 else (0, 1)), ("not autonomous", key)
                c = (v * _power_of_two(n1 + m1 + n2 + m2)).conj().scale(_P1 * 2).reduced()
                out.append((j, k, n1, m1, n2, m2, c))
    return out


def _undamped(p):
    """the monomials of the polynomial p free of c1 and c2"""
    ic1, ic2 = O2_VARS.index("c1"), O2_VARS.index("c2")
    return _CTX.from_dict({m: c for m, c in p.to_dict().items() if m[ic1] == 0 and m[ic2] == 0})


def _lowest_degree(p, name):
    """the lowest power of the variable ``name`` in the polynomial p (None for p = 0)"""
    i = O2_VARS.index(name)
    degrees = [m[i] for m in p.to_dict()]
    return min(degrees) if degrees else None


#: The forcing's exact frequency dependence, kept unexpanded at second order (``forcing2``):
#: for each equation j, (sigma the series runs in, its first dropped power, the first-order
#: term k that carries the closed form, i (forcing amplitude) as (numerator, denominator)).
#: rx px^2 / (1 + px) and f2 / (w + p2) = f2 / (2w + sigma2) are the first order's F1, F2
#: (models/primary/coefficients.py, DERIVED): the amplitudes that make the linear response
#: of z'' + z = rx px^2 cos(px tau) and phi'' + w^2 phi = f2 cos(p2 tau) exact.
def _exact_forcing():
    w, px, s2, rx, f2 = (_pvar(n) for n in ("w", "px", "sigma2", "rx", "f2"))
    s1 = _pvar("sigma1")
    return {0: ("sigma1", 4, 1, rx * px**2, 1 + px, 2 + s1),
            1: ("sigma2", 3, 2, f2, 2 * w + s2, 2 * w + s2)}


@functools.lru_cache(maxsize=None)
def forcing2(top: int = 5):
    """The second-order field of ``modulation2`` with the forcing's exact frequency dependence.

    The eps expansion (sigma_j = eps sigma~_j) turns the forcing's amplitude into a series in
    the detuning: the amplitude-free, undamped terms of dZ_1/dtau sum to
    i rx px^2 (1/2 - sigma1/4 + sigma1^2/8 - sigma1^3/16), the Taylor series of
    i rx px^2 / (1 + px) = i rx px^2 / (2 + sigma1) truncated after sigma1^3, and those of
    dZ_2/dtau to i f2 (1/(2w) - sigma2/(4w^2) + sigma2^2/(8w^3)), that of i f2 / (2w + sigma2)
    truncated after sigma2^2.  The truncation is a choice of the reconstitution (eps -> 1),
    not of the expansion: its remainder (sigma2 / 2w)^3 is 1 % of the swing's forced
    amplitude at sigma2 = -0.1, w = 0.23, larger than the second order's amplitude
    corrections there.  The series is replaced by its closed form, the first order's F1, F2
    (checked here: the series is that Taylor expansion, exactly to its order), carried by the
    first-order term; the damped parts (c rx, c f2: the linear response's damping
    corrections) stay as derived.  Same layout as ``modulation2``.
    """
    terms = modulation2(top)
    exact = _exact_forcing()
    out, seen = [], set()
    for j, (var, first_dropped, k_exact, num, den, den_check) in exact.items():
        free = [t for t in terms if t[0] == j and t[2:6] == (0, 0, 0, 0)]
        assert free and all(t[6].den.degrees()[O2_VARS.index(var)] == 0 for t in free), free
        series = _Cx(_P0)
        for t in free:
            c = t[6]
            series = series + _Cx(_undamped(c.re), _undamped(c.im), c.den)
        assert series.re == 0, ("forcing series not in quadrature", j)
        # series * den_check - i num = O(var^first_dropped): the Taylor expansion to its order
        rest = series.im * den_check - num * series.den
        assert _lowest_degree(rest, var) == first_dropped, ("not the Taylor series", j, rest)
        seen.add(j)
    for t in terms:
        j, k = t[0], t[1]
        if j in exact and t[2:6] == (0, 0, 0, 0):
            c = t[6]
            damped = _Cx(c.re - _undamped(c.re), c.im - _undamped(c.im), c.den)
            if k == exact[j][2]:
                closed = _Cx(_P0, exact[j][3], exact[j][4])
                t = t[:6] + (closed if damped.is_zero() else (damped + closed).reduced(),)
            elif damped.is_zero():
                continue
            else:
                t = t[:6] + (damped.reduced(),)
        out.append(t)
    assert seen == set(exact)
    return out


@functools.lru_cache(maxsize=None)
def harmonics2(top: int = 4):
    """The reconstruction z = sum_k z_k, phi = sum_k phi_k (k = 2 .. top) in the slow variables:
    a list of (field (0: z, 1: phi), k, a, b, p1, q1, p2, q2, coefficient _Cx), the term
    coefficient * Z1^p1 conj(Z1)^q1 Z2^p2 conj(Z2)^q2 exp(i (a px + b p2) tau)."""
    s = solvability2(5)
    out = []
    for f, name in ((0, "z"), (1, "phi")):
        for k in range(2, top + 1):
            for key, v in s[name][k].t.items():
                a, b = key[O2_IDX["X"]], key[O2_IDX["Y"]]
                n1, m1, n2, m2 = (key[O2_IDX[g]] for g in ("A1", "B1", "A2", "B2"))
                e1 = key[O2_IDX["E1"]] + n1 - m1
                e2 = key[O2_IDX["E2"]] + n2 - m2
                assert (e1, e2) == (a, b), ("not a harmonic of px, p2", key)
                # A1 = conj(Z1)/2 E1, B1 = Z1/2 / E1: conj(Z1) carries A1's power
                c = (v * _power_of_two(n1 + m1 + n2 + m2)).reduced()
                out.append((f, k, a, b, m1, n1, m2, n2, c))
    return out


def _pyexpr(p):
    text = str(p).replace("^", "**")
    return "(" + text + ")"


GENERATED2 = (Path(__file__).resolve().parent.parent / "src" / "pendres" / "models" / "primary"
              / "coefficients2.py")


def primary2_module(top: int = 5) -> str:
    """Text of src/pendres/models/primary/coefficients2.py (written with --order 2 --write)."""
    terms = forcing2(top)
    harm = harmonics2(top - 1)
    args = ", ".join(O2_VARS)
    lines = [
        '"""The second-order slow flow of the primary model and its reconstruction: term tables.',
        "",
        "GENERATED by `python scripts/derive_slowflow.py --order 2 --write`; do not edit.",
        "The derivation and its checks are in that script (``solvability2``, ``modulation2``,",
        "``harmonics2``): the eps^2 .. eps^5 solvability conditions of (13)-(14) with the paper's",
        "orderings, reconstituted in the physical time. With Z_j = u_j + i v_j = a_j exp(i theta_j):",
        "",
        "    dZ_j/dtau = sum over FIELD_TERMS[m] = (j, k, p1, q1, p2, q2) of",
        "                field_coefficients(...)[m] * Z1^p1 conj(Z1)^q1 Z2^p2 conj(Z2)^q2",
        "",
        "where k is the order of the solvability condition the term comes from (D_k A_j; k <= 2:",
        "the first-order slow flow (44)-(47), k = 3, 4: the second order). The forcing keeps its",
        "exact frequency dependence (``forcing2``): its series in the detunings is summed to the",
        "first order's F1 = rx px^2 / (1 + px), F2 = f2 / (w + p2), carried by the k = 1, 2",
        "terms, so that k <= 2 is (44)-(47) of the derived set. The motion is",
        "",
        "    z   = Re(conj(Z1) e^{i px tau}) + sum over HARMONIC_TERMS with field 0,",
        "    phi = Re(conj(Z2) e^{i p2 tau}) + sum over HARMONIC_TERMS with field 1,",
        "",
        "a term (field, k, a, b, p1, q1, p2, q2) being",
        "harmonic_coefficients(...)[m] * Z1^p1 conj(Z1)^q1 Z2^p2 conj(Z2)^q2 e^{i (a px + b p2) tau}",
        "(the conjugate terms are listed too, so the sum is real). Arguments broadcast (numpy).",
        '"""',
        "",
        "from __future__ import annotations",
        "",
        "#: (j, k, p1, q1, p2, q2) of every term of dZ_j/dtau",
        "FIELD_TERMS = (",
    ]
    lines += [f"    {t[:6]}," for t in terms]
    lines += [")", "", "#: (field, k, a, b, p1, q1, p2, q2) of every term of the reconstruction",
              "HARMONIC_TERMS = ("]
    lines += [f"    {t[:8]}," for t in harm]
    lines += [")", ""]
    for fname, table, doc in (("field_coefficients", terms, "FIELD_TERMS"),
                              ("harmonic_coefficients", harm, "HARMONIC_TERMS")):
        lines += ["", f"def {fname}({args}):",
                  f'    """Complex coefficient of each entry of {doc} (a tuple, same order)."""',
                  "    return ("]
        for t in table:
            c = t[-1]
            re, im, den = _pyexpr(c.re), _pyexpr(c.im), _pyexpr(c.den)
            body = []
            if c.re != 0:
                body.append(f"{re}")
            if c.im != 0:
                body.append(f"1j * {im}")
            num = " + ".join(body) if body else "0"
            lines.append(f"        ({num}) / {den} + 0j," if str(c.den) != "1" else f"        ({num}) + 0j,")
        lines += ["    )", ""]
    return "\n".join(lines).rstrip() + "\n"


def main(argv=None) -> int:
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", default="px~1,p2~w",
                    help="resonance set, comma separated: px~1,p2~w (primary, default) or 1~2w,px~1")
    ap.add_argument("--write", action="store_true",
                    help="for 1~2w,px~1: write src/pendres/models/internal12/coefficients.py; "
                         "with --order 2: src/pendres/models/primary/coefficients2.py "
                         "(primary) or src/pendres/models/internal12/coefficients2.py (1~2w,px~1)")
    ap.add_argument("--order", type=int, default=1, choices=(1, 2),
                    help="2: one order further (primary: eps^4, eps^5 conditions; "
                         "1~2w,px~1: the eps^3 terms)")
    args = ap.parse_args(argv)
    chosen = frozenset(x.strip() for x in args.set.split(","))
    if args.order == 2 and RESONANCE_SETS.get(chosen) == "internal-1:2":
        return _main_internal12_order2(args.write)
    if args.order == 2:
        import time
        t0 = time.perf_counter()
        terms = forcing2(5)
        print("Reconstituted Cartesian slow flow, second order (dZ_j/dtau, Z_j = a_j exp(i theta_j);")
        print("term: coefficient * Z1^p1 conj(Z1)^q1 Z2^p2 conj(Z2)^q2, from D_k A_j):")
        for j, k, p1_, q1, p2_, q2, c in terms:
            print(f"  dZ{j + 1}  k={k}  ({p1_},{q1},{p2_},{q2})  {sp.factor(c.sympy())}")
        text = primary2_module(5)
        print(f"\nderived in {time.perf_counter() - t0:.1f} s")
        if args.write:
            GENERATED2.write_text(text)
            print(f"wrote {GENERATED2}")
        return 0
    chosen = frozenset(x.strip() for x in args.set.split(","))
    try:
        coeffs = derive_set(chosen)
    except ValueError as exc:
        print(f"Error: --set: {exc}", file=sys.stderr)
        return 2
    if RESONANCE_SETS[chosen] == "internal-1:2":
        print("Complex modulation equations near 1 = 2w, px = 1 (eps = 1; X = exp(i tau),")
        print("Y = exp(i w tau), E1 = exp(i sigma1 tau), E2 = exp(i (p2 - w) tau)):")
        for lhs, name in (("2 i dA1/dtau", "A1"), ("2 i w dA2/dtau", "A2")):
            print(f"  {lhs} =")
            for mono, coeff in structure_internal12()[name].items():
                print(f"      + ({coeff}) * {mono}")
        print("\nCartesian slow flow (autonomous for p2 = px/2; nu = px/2 - w):")
        for name, f in zip(("u1", "v1", "u2", "v2"), internal12()["rhs"]):
            print(f"  {name}' = {f}")
        print("\nCoefficients:")
        for k, v in coeffs.items():
            print(f"  {k:5s} = {v}")
        if args.write:
            GENERATED.write_text(internal12_module())
            print(f"\nwrote {GENERATED}")
        return 0
    print("Reconstituted complex modulation equations (eps = 1; A_j = a_j/2 exp(i psi_j),")
    print("B_j = conj(A_j), E_j = exp(i sigma_j tau)):")
    for lhs, name in (("2 i dA1/dtau", "A1"), ("2 i w dA2/dtau", "A2")):
        print(f"  {lhs} =")
        for mono, coeff in structure()[name].items():
            print(f"      + ({coeff}) * {mono}")
    print("\nCubic coefficients of (44)-(47):")
    for k, v in coeffs.items():
        print(f"  {k:5s} = {v}")
    s = solvability()
    print("\nSecond-order solutions (30)-(31), X = exp(i tau), Y = exp(i w tau), Q = exp(i py tau):")
    print("  z2   =", s["z2"].to_expr())
    print("  phi2 =", s["phi2"].to_expr())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
