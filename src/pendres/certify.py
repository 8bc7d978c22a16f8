"""Exact real-root counts of the eliminated polynomial p(Y) of :mod:`pendres.models.primary.steady`.

The floating-point route (expanded coefficients, companion eigenvalues, polishing)
can lose a root where roots crowd or where the coefficients spread over many orders
of magnitude. Here the same polynomial is built in exact rational arithmetic from
the double-precision parameters (every double is a rational), so its real roots are
those of the slow flow for exactly these parameters; a Sturm sequence counts the
distinct ones in [0, Y_max] exactly, and arb's certified root isolation
(python-flint) locates them when the count disagrees with the numerical one.

Pure functions on the parameters of one row; python-flint is imported on first use.
"""

from __future__ import annotations

from fractions import Fraction


#: Working precision of arb (bits) for the roots and the states on them.
PRECISION = 212


def _flint():
    import flint
    flint.ctx.prec = max(flint.ctx.prec, PRECISION)
    return flint


def _q(x: float):
    flint = _flint()
    n, d = Fraction(float(x)).as_integer_ratio()
    return flint.fmpq(n, d)


def exact_polynomial(c1, c2, s1, s2, F1, F2, al, be, ga):
    """p(Y) of steady's module docstring (or its F1 = 0 / F2 = 0 variants) as an exact
    ``flint.fmpq_poly``, from the double parameters of one row (same variants as
    ``steady.polynomial``)."""
    flint = _flint()
    P_ = flint.fmpq_poly
    c1, c2, s1, s2, F1, F2, al, be, ga = (_q(v) for v in (c1, c2, s1, s2, F1, F2, al, be, ga))
    h1, h2 = c1 / 2, c2 / 2
    Y = P_([0, 1])
    if F2 == 0:
        return Y
    P = P_([s2, ga])
    if F1 == 0:
        return Y * (P * P + h2 * h2) - F2 * F2
    nu1 = P_([s1, al])
    D = nu1 * nu1 + h1 * h1
    E = P * D + be * F1 * F1
    return Y * (E * E + h2 * h2 * D * D) - F2 * F2 * D * D


def _variations(chain, x) -> int:
    signs = [s for s in ((1 if v > 0 else -1 if v < 0 else 0) for v in (p(x) for p in chain)) if s]
    return sum(1 for a, b in zip(signs, signs[1:]) if a != b)


def count_real_roots(p, y_max: float) -> int:
    """Number of distinct real roots of the exact polynomial ``p`` in [0, y_max] (Sturm)."""
    flint = _flint()
    if p.is_zero():
        raise ValueError("the zero polynomial has every number as a root")
    count = 0
    Y = flint.fmpq_poly([0, 1])
    if p(0) == 0:
        count = 1
        while p(0) == 0:
            p = p // Y
    if p.degree() < 1:
        return count
    # positive rescaling of each member leaves the sign variations unchanged and keeps
    # the rationals short: each member is made primitive with integer coefficients
    def primitive(q):
        z = q.numer()
        c = z.content()
        return flint.fmpq_poly(z / c if c != 0 else z)

    chain = [primitive(p), primitive(p.derivative())]
    while not chain[-1].is_zero() and chain[-1].degree() > 0:
        chain.append(primitive(-(chain[-2] % chain[-1])))
    if chain[-1].is_zero():
        chain.pop()
    b = _q(y_max)
    return count + _variations(chain, 0) - _variations(chain, b)


def real_roots(p, y_max: float) -> list[float]:
    """The distinct real roots of ``p`` in [0, y_max], certified by arb and rounded to
    doubles, ascending (the squarefree part is isolated, so a double root is listed once)."""
    return [float(r.mid()) for r in real_root_balls(p, y_max)]


def real_root_balls(p, y_max: float) -> list:
    """As :func:`real_roots`, as arb balls (ascending by midpoint)."""
    flint = _flint()
    out = []
    if p(0) == 0:
        out.append(flint.arb(0))
    Y = flint.fmpq_poly([0, 1])
    while p(0) == 0 and p.degree() > 0:
        p = p // Y
    if p.degree() < 1:
        return out
    g = p.gcd(p.derivative())
    sqfree = p // g if g.degree() > 0 else p
    z = sqfree.numer()
    for root, _mult in z.complex_roots():
        if root.imag == 0 or (root.imag.contains(0) and abs(float(root.imag.mid())) <= 1e-300):
            y = float(root.real.mid())
            if 0 < y <= y_max:
                out.append(root.real)
    return sorted(out, key=lambda b: float(b.mid()))


def state_of_root(args, Y) -> tuple[float, float, float, float]:
    """(u1, v1, u2, v2) of the steady state on the root ``Y`` (an arb ball) of p, for the
    double parameters ``args`` = (c1, c2, sigma1, sigma2, F1, F2, alpha, beta, gamma) of one
    row, evaluated in arb and rounded to doubles.

    z1 = F1 (-nu1 + i h1) / (nu1^2 + h1^2) and likewise z2 with nu2 = sigma2 + beta |z1|^2
    + gamma Y (steady's module docstring). Near nu2 = 0 the double-precision reconstruction
    cancels catastrophically; here the cancellation happens at the ball's precision.
    """
    flint = _flint()
    c1, c2, s1, s2, F1, F2, al, be, ga = (flint.arb(_q(v)) for v in args)
    h1, h2 = c1 / 2, c2 / 2
    nu1 = s1 + al * Y
    d1 = nu1 * nu1 + h1 * h1
    if F1 == 0:
        u1 = v1 = flint.arb(0)
    else:
        u1, v1 = -F1 * nu1 / d1, F1 * h1 / d1
    nu2 = s2 + be * (u1 * u1 + v1 * v1) + ga * Y
    d2 = nu2 * nu2 + h2 * h2
    if F2 == 0:
        u2 = v2 = flint.arb(0)
    else:
        u2, v2 = -F2 * nu2 / d2, F2 * h2 / d2
    return tuple(float(x.mid()) for x in (u1, v1, u2, v2))
