"""Independent references for the steady states of the slow flow (44)-(47).

Written from the paper's (48)-(49) and the Cartesian slow flow, without the
eliminated polynomial p(Y) of pendres.steady or its root finder:

* ``brute_force_Y``: sign changes of g(Y) = Y [(nu2)^2 + h2^2] - F2^2 with
  X = a1^2 = F1^2 / ((sigma1 + alpha Y)^2 + h1^2) substituted (eq. (48) into (49)),
  on a fine grid in Y, each bracket refined by scipy's brentq;
* ``fsolve_states``: scipy.optimize.fsolve on the four Cartesian equations from many
  starts (used where the grid cannot see a root: tangencies at folds).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq, fsolve


def g_of_Y(Y, c1, c2, s1, s2, F1, F2, al, be, ga):
    h1, h2 = c1 / 2, c2 / 2
    D = (s1 + al * Y) ** 2 + h1**2
    X = F1**2 / D if F1 != 0 else 0.0 * Y
    nu2 = s2 + be * X + ga * Y
    return Y * (nu2**2 + h2**2) - F2**2


def brute_force_Y(flow, y_max=1e4, n=200_001):
    """Roots Y in [0, y_max] of g (flow of scalars), from sign changes on a grid
    spaced geometrically from 1e-300 (plus linearly, to resolve the middle)."""
    args = [float(getattr(flow, k)) for k in ("c1", "c2", "sigma1", "sigma2", "F1", "F2",
                                              "alpha", "beta", "gamma")]
    grid = np.unique(np.concatenate([np.geomspace(1e-300, y_max, n),
                                     np.linspace(0, y_max, n)[1:]]))
    with np.errstate(all="ignore"):
        g = g_of_Y(grid, *args)
    roots = [0.0] if args[5] == 0 else []   # F2 = 0: the state a2 = 0
    s = np.sign(g)
    for i in np.nonzero(s[:-1] * s[1:] < 0)[0]:
        roots.append(brentq(lambda y: g_of_Y(y, *args), grid[i], grid[i + 1], xtol=1e-300,
                            rtol=1e-15, maxiter=500))
    return np.array(roots)


def cartesian_residual(y, flow):
    u1, v1, u2, v2 = y
    c1, c2, s1, s2, F1, F2, al, be, ga = (float(getattr(flow, k)) for k in
                                          ("c1", "c2", "sigma1", "sigma2", "F1", "F2",
                                           "alpha", "beta", "gamma"))
    nu1 = s1 + al * (u2**2 + v2**2)
    nu2 = s2 + be * (u1**2 + v1**2) + ga * (u2**2 + v2**2)
    return np.array([-c1 / 2 * u1 - nu1 * v1, -c1 / 2 * v1 + nu1 * u1 + F1,
                     -c2 / 2 * u2 - nu2 * v2, -c2 / 2 * v2 + nu2 * u2 + F2])


def fsolve_states(flow, starts=400, scale=1.0, seed=0):
    """Distinct solutions (u1, v1, u2, v2) found by fsolve from random starts in a box of
    half-width ``scale``; kept when the residual is below 1e-12 of the forcing."""
    rng = np.random.default_rng(seed)
    F = max(abs(float(flow.F1)), abs(float(flow.F2)), 1e-300)
    found = []
    for _ in range(starts):
        y0 = rng.uniform(-scale, scale, 4)
        y, info, ier, _ = fsolve(cartesian_residual, y0, args=(flow,), full_output=True, xtol=1e-14)
        if ier == 1 and np.max(np.abs(cartesian_residual(y, flow))) <= 1e-12 * F:
            if not any(np.allclose(y, z, rtol=1e-6, atol=1e-9 * scale) for z in found):
                found.append(y)
    return np.array(found)
