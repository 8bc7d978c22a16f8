"""Where exact branches end, and the stability along them.

Fig. 4's small-amplitude branch climbs the spring's resonance near sigma1 = 0: the spring's
amplitude a1 grows towards its length, and the swing's coefficients carry the harmonics of
1 / (1 + z), which decay along k_1 like r^|k_1|, r = a1 / (1 + sqrt(1 - a1^2)) (the zero of
1 + a1 cos theta_1 nearest the real axis). The branch used to end at sigma1 ~ -0.0023 on the
box limit H_1 <= 16 with the reason "locking"; it now continues, and loses stability by a
period doubling (the swing's autoparametric 1:2 resonance with the spring: an exponent with
imaginary part px / 2) that the full equations confirm.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pendres.config import load_scene
from pendres.torus import solve as S
from pendres.torus import stability as St
from pendres.torus.pendulum import frame

from conftest import ROOT

FIG4 = str(ROOT / "configs" / "fig4.yaml")


def _spectrum(H, rho, line=None):
    """Grid values (2, 2 H1 + 1, 2 H2 + 1) of z = sum rho^|k1| cos(k1 theta1), phi = cos theta2
    (+ ``line``: (k1, k2, amplitude) in phi)."""
    n1, n2 = 2 * H[0] + 1, 2 * H[1] + 1
    th1, th2 = np.meshgrid(2 * np.pi * np.arange(n1) / n1, 2 * np.pi * np.arange(n2) / n2,
                           indexing="ij")
    z = sum(rho ** k * np.cos(k * th1) for k in range(H[0] + 1))
    phi = np.cos(th2)
    if line is not None:
        k1, k2, a = line
        phi = phi + a * np.cos(k1 * th1 + k2 * th2)
    return np.stack([z, phi])


def test_box_limit_end_names_the_limit_and_the_measured_decay():
    sc = load_scene(FIG4, [])
    fr = frame(sc.params, sc.model)
    X = _spectrum((20, 4), 0.4)
    why = S.truncation_failure(fr, (1.0, 0.2), X, 2e-8, 1e-8, newH=(25, 4))
    assert why.startswith("the box the truncation needs exceeds the limits")
    # the decay per harmonic, read from the rings, is the spectrum's own 0.4
    decay = float(re.search(r"along px outer ring \S+ \(largest at k = \(-?20, 0\), z at -?20\), "
                            r"decay (\S+) per harmonic", why).group(1))
    assert decay == pytest.approx(0.4, abs=0.01)
    assert "H = (25, 4)" in why and "locking" not in why


def test_stalled_spectrum_names_the_combination_tone():
    sc = load_scene(FIG4, [])
    fr = frame(sc.params, sc.model)
    # a line at k = (12, 3) on the outer ring that a growth from H1 = 9 did not lower
    X = _spectrum((12, 4), 0.05, line=(12, 3, 1e-4))
    est = float(S.hb.ring(X)[0])
    why = S.truncation_failure(fr, (1.0, 0.2), X, 2e-8, 1e-8, previous=((9, 4), np.array([1.2 * est, 0.0])))
    assert why.startswith("the truncation does not converge as H grows")
    tone = re.search(r"along px outer ring \S+ \(largest at k = \((-?\d+), (-?\d+)\), phi at (\S+)\)", why)
    k = (int(tone.group(1)), int(tone.group(2)))
    assert k in ((12, 3), (-12, -3))
    assert float(tone.group(3)) == pytest.approx(np.dot(k, (1.0, 0.2)))
    assert "locking" in why


def _fake(exps, omega):
    exps = np.array(exps, complex)
    return St.TorusStability(exponents=exps, leading=float(exps.real.max()),
                             stable=bool(exps.real.max() < 0), method="test", omega=np.array(omega))


def test_period_doubling_is_told_on_its_unstable_side():
    # measured on Fig. 4's branch from sigma1 = 0.15 (Hill): the pair at px/2 splits, one up
    # one down; on the stable side sorting pairs the crossing one with a member near px
    # (the two points' px differ by the branch's step, 1.7e-5: more than the half-lattice test's
    # tolerance, so each exponent is read against its own point's frequencies)
    om = (1.0011577, 0.2)
    h = 0.5j * om[0]
    unstable = _fake([0.01789 - h, -0.001 + 0.99999j, -0.001 - 0.99999j, -0.02497 - h], om)
    stable = _fake([-0.001 + 0.99999j, -0.001 - 0.99999j, -0.003476 + 0.46335j, -0.003476 - 0.46335j],
                   (om[0] + 1.7e-5, 0.2))
    for a, b, gained in ((unstable, stable, -1), (stable, unstable, 1)):
        ch = St.classify_change(a, b)
        assert ch.kind == "period-doubling" and ch.gained == gained
        assert ch.exponent == unstable.exponents[0]


@pytest.mark.slow
def test_small_branch_continues_past_its_former_end_to_a_period_doubling(reference_rhs):
    from pendres.torus.branch import continue_torus, stability_along
    sc = load_scene(FIG4, [])
    p = sc.params.replace(sigma1=-0.0026)
    torus = S.solve_torus(p, model=sc.model, varying=("sigma1",))      # the forced response
    b = continue_torus(p, torus, "sigma1", -0.0026, -0.0010, sc.model)
    # through the former end (-0.0023, H1 <= 16) to the end of the range
    assert b.stop == ("left the box", "left the box")
    assert b.values.max() == pytest.approx(-0.0010, abs=1e-12)
    H1 = np.array([(t.shape[0] - 1) // 2 for t in b.tori])
    assert H1.max() > 16
    # the spectrum of phi along k1 decays like the harmonics of 1 / (1 + a1 cos theta1)
    last = b.tori[-1]
    a1 = abs(last.harmonic((1, 0))[0])
    r = a1 / (1 + np.sqrt(1 - a1 ** 2))
    c = np.abs(last.coefficients()[1])
    rings = np.array([max(c[k].max(), c[-k].max()) for k in range(8, 18)])
    assert np.median(rings[1:] / rings[:-1]) == pytest.approx(r, rel=0.05)

    stability_along(b)
    # one change, a period doubling: an exponent at px / 2 (the swing's 1:2 resonance)
    assert [c.kind for c in b.changes] == ["period-doubling"] and b.changes[0].gained == 1
    ch = b.changes[0]
    assert abs(abs(ch.exponent.imag) - 0.5 * b.tori[ch.index + 1].omega[0]) < 1e-6
    # the dense reference: the period map at every point, the Hill problem at every 8th,
    # both agree with the sampled verdicts and put the change between the same two points
    maps = [St.floquet(t, method="map") for t in b.tori]
    counts = np.array([m.unstable_count for m in maps])
    assert np.flatnonzero(np.diff(counts)).tolist() == [ch.index]
    assert np.array_equal(counts > 0, ~b.stable)
    for i in range(0, len(b), 8):
        assert St.floquet(b.tori[i]).unstable_count == counts[i]

    # the full equations (scipy DOP853): on the stable torus before the change a run started
    # on it stays there; on the last torus a perturbation along the leading mode grows at the
    # leading exponent
    kw = dict(method="DOP853", rtol=1e-10, atol=1e-13)
    i0 = int(np.argmin(np.abs(b.values + 0.0015)))
    tor = b.tori[i0]
    t = np.linspace(0.0, 300.0, 301)
    sol = solve_ivp(reference_rhs(tor.params), (0, t[-1]), tor.state([0.0])[:, 0], t_eval=t, **kw)
    assert np.max(np.abs(sol.y - tor.state(t))) < 1e-7 * np.max(np.abs(sol.y))
    st = St.floquet(last)
    assert st.leading > 0.05
    y0 = last.state([0.0])[:, 0]
    dy = 1e-9 * st.modes[:, 0].real / np.linalg.norm(st.modes[:, 0].real)
    t = np.linspace(0.0, 60.0, 241)
    run = solve_ivp(reference_rhs(last.params), (0, t[-1]), y0 + dy, t_eval=t, **kw).y
    dist = np.linalg.norm(run - last.state(t), axis=0)
    rate = np.polyfit(t[60:], np.log(dist[60:]), 1)[0]
    assert rate == pytest.approx(st.leading, rel=0.05)
