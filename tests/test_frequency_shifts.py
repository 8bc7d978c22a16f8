"""The cubic coefficients of the slow flow against frequencies measured on the full equations.

With forcing and damping off, the slow flow (44)-(47) says (z ~ a1 cos, phi ~ a2 cos):

* swing alone (z slaved to it):              swing frequency  w - gamma a2^2
* z-mode at amplitude a1, swing vanishing:   swing frequency  w - beta  a1^2
* swing at amplitude a2, z-mode vanishing:   z-mode frequency 1 - alpha a2^2

Each is measured on the full free equations (13)-(14) with exact trigonometry, integrated by
scipy's DOP853 from a right-hand side written here (independent of pendres.ode):

* gamma: the swing's periodic orbit is found by shooting from the turning point
  (z0, 0, a2, 0): z0 is adjusted until zdot = 0 again at the next turning point of phi
  (time reversibility and phi -> -phi symmetry then make the orbit periodic); its frequency
  is 2 pi / T.
* beta: z = a1 cos(tau), phi = 0 is an exact solution; the swing's frequency in its
  vicinity is the Floquet exponent of the monodromy matrix over the period 2 pi, measured by
  integrating the full equations with phi started at 1e-5 (an exactly linear regime:
  corrections are O(1e-10)).
* alpha: the z-mode's Floquet exponent about the swing's periodic orbit, from the half-period
  map composed with the symmetry phi -> -phi (its trace is 2 + 2 cos(nu_z T/2)), with the
  Jacobian by central differences of step 1e-4 around the orbit.

Frequencies are measured at amplitudes 0.02, 0.04, 0.06, 0.08 and the shift is fitted by
c2 a^2 + c4 a^4 + c6 a^6 (the shifts are even in the amplitude); c2 is the measured coefficient.

Tolerance: |c2 - derived| <= 1e-3 |derived| + 1e-6.  Measured agreement (see docs/errata.md):
gamma to 1e-8 relative, beta to 1e-5, alpha to 1e-4 -- alpha's Floquet exponent comes
from a finite-difference Jacobian (step 1e-4 around states integrated at rtol 1e-12, so
about 1e-8 error in its entries, i.e. 1e-4 of the smallest shift alpha a2^2 at a2 = 0.02).
The fit truncation (the a^8 term over a <= 0.08) is below 1e-6 relative.  The tolerance
is ten times the worst extraction error; the paper's printed coefficients differ from the
measured ones by 20 % or more (in sign for alpha and beta), so the same check rejects them.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, newton

from pendres.models.primary import coefficients

W_VALUES = (0.15, 0.23, 0.3, 0.4)
AMPLITUDES = np.array([0.02, 0.04, 0.06, 0.08])
RTOL, ATOL = 1e-12, 1e-14
REL_TOL, ABS_TOL = 1e-3, 1e-6


def free_rhs(t, y, w):
    """Eqs. (13)-(14) with c_i = f_i = r_x = r_y = 0: (13) solved for z'', (14) for phi''."""
    z, zd, ph, phd = y
    L = 1.0 + z
    zdd = L * phd**2 - z - w**2 * (1.0 - np.cos(ph))
    phdd = -(2.0 * L * zd * phd + w**2 * np.sin(ph) * L) / L**2
    return [zd, zdd, phd, phdd]


def flow(y0, T, w):
    sol = solve_ivp(free_rhs, (0.0, T), y0, method="DOP853", rtol=RTOL, atol=ATOL, args=(w,))
    assert sol.success
    return sol.y[:, -1]


def _next_turning_point(z0, a, w):
    """Time and state at the next zero of phidot (phi near -a) after leaving (z0, 0, a, 0)."""
    def phidot_rises(t, y, w):
        return y[3]
    phidot_rises.direction = 1.0
    phidot_rises.terminal = True
    half = np.pi / w
    sol = solve_ivp(free_rhs, (0.0, 2 * half), [z0, 0.0, a, 0.0], method="DOP853",
                    rtol=RTOL, atol=ATOL, args=(w,), events=phidot_rises)
    t, y = sol.t_events[0], sol.y_events[0]
    k = int(np.argmax(t > 0.5 * half))   # skip a zero at tau = 0
    return t[k], y[k]


def swing_orbit(a, w):
    """(z0, T): turning-point elongation and period of the swing's periodic orbit."""
    guess = w**2 * a**2 / 4 * (1 + 3 / (4 * w**2 - 1))   # z2 of (30) at tau = 0
    z0 = newton(lambda z: _next_turning_point(z, a, w)[1][1], guess, tol=1e-15, maxiter=50)
    t_half, y_half = _next_turning_point(z0, a, w)
    assert abs(y_half[2] + a) < 1e-9 and abs(y_half[0] - z0) < 1e-9   # symmetric orbit
    return z0, 2 * t_half


def swing_frequency(a2, w):
    return 2 * np.pi / swing_orbit(a2, w)[1]


def swing_floquet_frequency(a1, w, d=1e-5):
    """Frequency of a vanishing swing while z = a1 cos(tau) (Floquet exponent over 2 pi)."""
    M = np.empty((2, 2))
    for j in range(2):
        y0 = np.array([a1, 0.0, 0.0, 0.0])
        y0[2 + j] = d
        yT = flow(y0, 2 * np.pi, w)
        assert abs(yT[0] - a1) < 1e-9   # z is not disturbed
        M[:, j] = yT[2:] / d
    half_trace = np.trace(M) / 2
    assert abs(half_trace) < 1 - 1e-3   # elliptic: a frequency exists
    return np.arccos(half_trace) / (2 * np.pi)   # in (0, 1/2), as w is


def z_floquet_frequency(a2, w, d=1e-4):
    """Frequency of a vanishing z-mode about the swing's periodic orbit of amplitude a2."""
    z0, T = swing_orbit(a2, w)
    x0 = np.array([z0, 0.0, a2, 0.0])
    M = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = d
        M[:, j] = (flow(x0 + e, T / 2, w) - flow(x0 - e, T / 2, w)) / (2 * d)
    N = np.diag([1.0, 1.0, -1.0, -1.0]) @ M   # half-period map followed by phi -> -phi
    # eigenvalues 1, 1 (the orbit and its amplitude) and exp(+-i nu_z T/2)
    cos_theta = np.trace(N) / 2 - 1
    assert abs(cos_theta) < 1 - 1e-3
    theta = np.arccos(cos_theta)
    candidates = [(2 * np.pi * k + s * theta) / (T / 2) for k in range(40) for s in (1, -1)]
    return min(candidates, key=lambda nu: abs(nu - 1.0))   # the branch that is 1 at a2 = 0


def quadratic_coefficient(amplitudes, shifts):
    """c2 of shift = c2 a^2 + c4 a^4 + c6 a^6, least squares."""
    a2 = np.asarray(amplitudes) ** 2
    A = np.stack([a2, a2**2, a2**3], axis=1)
    return np.linalg.lstsq(A, np.asarray(shifts), rcond=None)[0][0]


def measured(name, w):
    """The coefficient ``name`` of (44)/(46) as measured on the full equations."""
    if name == "gamma":
        shifts = [swing_frequency(a, w) - w for a in AMPLITUDES]
    elif name == "beta":
        shifts = [swing_floquet_frequency(a, w) - w for a in AMPLITUDES]
    else:
        shifts = [z_floquet_frequency(a, w) - 1.0 for a in AMPLITUDES]
    return -quadratic_coefficient(AMPLITUDES, shifts)   # frequency = base - coefficient a^2


def close(value, reference):
    return abs(value - reference) <= REL_TOL * abs(reference) + ABS_TOL


@pytest.mark.parametrize("w", W_VALUES)
@pytest.mark.parametrize("name", ["alpha", "beta", "gamma"])
def test_measured_coefficient_matches_derived_and_rejects_paper(name, w):
    value = measured(name, w)
    derived = float(getattr(coefficients.DERIVED, name)(w))
    assert close(value, derived), (name, w, value, derived)
    for wrong in (coefficients.PAPER, coefficients.PAPER49):
        printed = float(getattr(wrong, name)(w))
        assert not close(value, printed), (wrong.name, name, w, value, printed)


def test_extraction_resolves_the_amplitude_dependence():
    """The measurement sees more than its tolerance: the raw shift/a^2 at a = 0.08 differs
    from the fitted a^2 coefficient by more than the tolerance (so the fit is needed and
    does work), and halving the amplitudes changes the fitted value by less than it."""
    w = 0.23
    a = AMPLITUDES
    shifts = np.array([swing_frequency(x, w) - w for x in a])
    c2 = quadratic_coefficient(a, shifts)
    raw = shifts[-1] / a[-1] ** 2
    assert abs(raw - c2) > REL_TOL * abs(c2)
    small = a / 2
    c2_small = quadratic_coefficient(small, [swing_frequency(x, w) - w for x in small])
    assert abs(c2_small - c2) < 0.25 * REL_TOL * abs(c2)


def swing_half_trace(a1, w, d=1e-5):
    """cos(2 pi nu) of the swing's monodromy while z = a1 cos(tau); below -1 it is unstable."""
    M = np.empty((2, 2))
    for j in range(2):
        y0 = np.array([a1, 0.0, 0.0, 0.0])
        y0[2 + j] = d
        M[:, j] = flow(y0, 2 * np.pi, w)[2:] / d
    return np.trace(M) / 2


def instability_band(a1):
    """Edges (w_lo, w_hi) of the autoparametric instability of the swing at z-amplitude a1."""
    f = lambda w: swing_half_trace(a1, w) + 1.0    # noqa: E731
    centre = 0.5                                    # the band straddles w = 1/2
    assert f(centre) < 0
    lo = brentq(f, 0.5 - 0.8 * a1, centre, xtol=1e-6)
    hi = brentq(f, centre, 0.5 + 0.8 * a1, xtol=1e-6)
    return lo, hi


def test_refused_band_covers_the_autoparametric_instability():
    """INTERNAL_RESONANCE_GAP: for a z-amplitude a1 the full equations make the swing unstable
    for |w - 1/2| < ~3 a1 / 8 (the slow flow (44)-(47) cannot: its swing is neutral); the
    refused band contains that band for a1 = 0.1, and at its edge the swing's frequency shift
    at a2 = 0.05 is still within 3 % of the derived gamma a2^2."""
    gap = coefficients.INTERNAL_RESONANCE_GAP
    lo, hi = instability_band(0.1)
    assert 0.5 - gap < lo < 0.5 < hi < 0.5 + gap
    assert abs((hi - lo) / 2 - 3 * 0.1 / 8) < 0.05 * 3 * 0.1 / 8   # leading-order width
    w = 0.5 - gap
    a = 0.05
    shift = swing_frequency(a, w) - w
    assert abs(shift / (-coefficients.DERIVED.gamma(w) * a**2) - 1) < 0.03


def main() -> None:
    """Print the measured coefficients next to the derived and printed ones (docs/errata.md)."""
    print("| w | coefficient | measured (full ODE) | derived | rel. difference | paper (44)/(46) | paper (49) |")
    print("|---|---|---|---|---|---|---|")
    for w in W_VALUES:
        for name in ("alpha", "beta", "gamma"):
            value = measured(name, w)
            derived = float(getattr(coefficients.DERIVED, name)(w))
            print(f"| {w} | {name} | {value:.7f} | {derived:.7f} | {(value - derived) / derived:.1e} "
                  f"| {float(getattr(coefficients.PAPER, name)(w)):.5f} "
                  f"| {float(getattr(coefficients.PAPER49, name)(w)):.5f} |")
    print()
    print("| a1 | swing unstable for w in | half-width | 3 a1 / 8 |")
    print("|---|---|---|---|")
    for a1 in (0.02, 0.05, 0.1, 0.2):
        lo, hi = instability_band(a1)
        print(f"| {a1} | ({lo:.4f}, {hi:.4f}) | {(hi - lo) / 2:.4f} | {3 * a1 / 8:.4f} |")
    print()
    print("| w | a2 | measured shift / (-gamma a2^2) |")
    print("|---|---|---|")
    for w in (0.40, 0.44, 0.45, 0.46, 0.47, 0.48):
        for a in (0.02, 0.05, 0.1):
            ratio = (swing_frequency(a, w) - w) / (-coefficients.DERIVED.gamma(w) * a**2)
            print(f"| {w} | {a} | {ratio:.4f} |")


if __name__ == "__main__":
    main()
