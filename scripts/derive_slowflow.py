"""Multiple-scale derivation of the slow flow (44)-(47) from the equations of motion (13)-(14).

Run ``python scripts/derive_slowflow.py`` to print the solvability conditions and the
closed forms of the cubic coefficients alpha, beta, gamma.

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

import sympy as sp

w, px, py, p1 = sp.symbols("w p_x p_y p_1", positive=True)
s1, s2 = sp.symbols("sigma1 sigma2", real=True)
rx, ry, f1, f2, c1, c2 = sp.symbols("r_x r_y f_1 f_2 c_1 c_2", positive=True)
I = sp.I

# generators of the Laurent polynomials, in a fixed order
GENS = ("eps", "X", "Y", "Q", "R", "E1", "E2",
        "A1", "B1", "A2", "B2",          # amplitudes and conjugates
        "P1", "PB1", "P2", "PB2",        # D1 of A1, B1, A2, B2 (unknown until solved)
        "S1", "SB1", "S2", "SB2")        # D2 of A1, B1, A2, B2 (unknown until solved)
IDX = {g: i for i, g in enumerate(GENS)}
FAST_RATES = {"X": sp.Integer(1), "Y": w, "Q": py, "R": p1}
CONJ = {"A1": "B1", "B1": "A1", "A2": "B2", "B2": "A2", "P1": "PB1", "PB1": "P1",
        "P2": "PB2", "PB2": "P2", "S1": "SB1", "SB1": "S1", "S2": "SB2", "SB2": "S2"}
ORDER = 3   # highest power of eps kept


class Laurent:
    """Sparse Laurent polynomial {exponent tuple over GENS: sympy coefficient}, truncated in eps."""

    __slots__ = ("terms",)

    def __init__(self, terms=None):
        self.terms = {k: v for k, v in (terms or {}).items() if v != 0 and k[0] <= ORDER}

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
                if k1[0] + k2[0] > ORDER:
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
            for g in ("X", "Y", "Q", "R", "E1", "E2"):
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


def _residuals(z: Laurent, phi: Laurent, d):
    """Left minus right sides of (13) and (14), Taylor expanded as in (16), to O(eps^3)."""
    G = Laurent.gen
    eps = G("eps")
    e2, e3 = eps**2, eps**3
    sin_phi = phi - phi**3 * sp.Rational(1, 6)
    cos_phi = 1 - phi**2 * sp.Rational(1, 2)
    cos_px = (G("X") * G("E1") + G("X", -1) * G("E1", -1)) * sp.Rational(1, 2)
    sin_py = (G("Q") - G("Q", -1)) * (1 / (2 * I))
    cos_p1 = (G("R") + G("R", -1)) * sp.Rational(1, 2)
    cos_p2 = (G("Y") * G("E2") + G("Y", -1) * G("E2", -1)) * sp.Rational(1, 2)
    zd, phid = d(z), d(phi)
    zdd, phidd = d(zd), d(phid)
    rz = (zdd + e2 * c1 * zd - (1 + z) * phid**2 + z + w**2 * (1 - cos_phi)
          - e2 * rx * px**2 * cos_px * cos_phi - e2 * ry * py**2 * sin_py * sin_phi
          - e3 * f1 * cos_p1)
    rphi = ((1 + z)**2 * phidd + (e2 * c2 + 2 * (1 + z) * zd) * phid + w**2 * sin_phi * (1 + z)
            - e2 * ry * py**2 * (1 + z) * sin_py * cos_phi
            + e2 * rx * px**2 * (1 + z) * cos_px * sin_phi - e3 * f2 * cos_p2)
    return rz, rphi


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
    sec_z, z2 = _split(rz.eps_coeff(2), 1, (1, 0, 0, 0))
    sec_phi, phi2 = _split(rphi.eps_coeff(2), w**2, (0, 1, 0, 0))
    dA1, dA2 = _solve_linear(sec_z, "P1"), _solve_linear(sec_phi, "P2")
    D1 = dict(phases, A1=dA1, B1=dA1.conj(), A2=dA2, B2=dA2.conj())
    d = _time_derivative(D1, D2)
    rz, rphi = _residuals(eps * z1 + eps**2 * z2, eps * phi1 + eps**2 * phi2, d)
    sec3z, z3 = _split(rz.eps_coeff(3), 1, (1, 0, 0, 0))
    sec3phi, phi3 = _split(rphi.eps_coeff(3), w**2, (0, 1, 0, 0))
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


def main(argv=None) -> int:
    print("Reconstituted complex modulation equations (eps = 1; A_j = a_j/2 exp(i psi_j),")
    print("B_j = conj(A_j), E_j = exp(i sigma_j tau)):")
    for lhs, name in (("2 i dA1/dtau", "A1"), ("2 i w dA2/dtau", "A2")):
        print(f"  {lhs} =")
        for mono, coeff in structure()[name].items():
            print(f"      + ({coeff}) * {mono}")
    print("\nCubic coefficients of (44)-(47):")
    for k, v in derive().items():
        print(f"  {k:5s} = {v}")
    s = solvability()
    print("\nSecond-order solutions (30)-(31), X = exp(i tau), Y = exp(i w tau), Q = exp(i py tau):")
    print("  z2   =", s["z2"].to_expr())
    print("  phi2 =", s["phi2"].to_expr())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
