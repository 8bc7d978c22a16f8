"""What the full equations do where an exact branch has no stable state (pendres.torus.beyond).

Fig. 4's small branch loses stability at sigma1 = -0.00115 and +0.00117 by a period doubling
at px/2 (the swing's 1:2 resonance with the spring). On the right the full equations settle on
a period-doubled torus of (px/2, p2), which the harmonic balance on that lattice solves; on the
left they settle on a chaotic motion. The references: scipy DOP853 runs of the equations
written from the paper (tests/conftest.py), closed-form signals for the section fits.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pendres.config import load_scene
from pendres.torus import beyond as B
from pendres.torus import fourier as F
from pendres.torus import hb
from pendres.torus import solve as S
from pendres.torus import stability as St
from pendres.torus.pendulum import Pendulum, frame, scalars

from conftest import ROOT

FIG4 = str(ROOT / "configs" / "fig4.yaml")
KW = dict(method="DOP853", rtol=1e-10, atol=1e-13)


def test_doubled_frame_carries_the_same_equations():
    sc = load_scene(FIG4, [])
    p = sc.params
    fr = frame(p, sc.model)
    dfr = B.doubled_frame(fr, 0)
    assert dfr.names == ("px/2", "p2") and dfr.kx == (2, 0) and dfr.k2 == (0, 1)
    assert np.allclose(dfr.omega(p), (0.5 * p.px, p.p2), rtol=1e-15)
    assert dfr.named["px"] == (2, 0) and dfr.named["px/2"] == (1, 0)
    # a torus of (px, p2) is one of (px/2, p2) with only even harmonics of px/2: written on
    # the doubled lattice it solves the doubled equations to its own truncation
    tor = S.solve_torus(p, model=sc.model)
    c = F.coefficients(tor.values, 2)
    n1, n2 = c.shape[1:]
    d = np.zeros((2, 2 * n1 - 1, n2), complex)
    for k1 in F.wavenumbers(n1):
        d[:, (2 * k1) % (2 * n1 - 1), :] = c[:, k1 % n1, :]
    X = F.grid_values(d, 2)
    sys_d = hb.System(Pendulum(dfr, scalars(p)), X.shape[1:], dfr.omega(p), collocation=True)
    assert sys_d.pointwise_residual(X).max() < 10 * tor.info["residual"] + 1e-12
    # and with the excitation at the wrong lattice vector it does not
    wrong = B.Frame(dfr.model, dfr.names, (1, 0), dfr.k2, dfr.named, dfr.slow)
    sys_w = hb.System(Pendulum(wrong, scalars(p)), X.shape[1:], dfr.omega(p), collocation=True)
    assert sys_w.pointwise_residual(X).max() > 1e-4


def _section(n, doubled=False, noise=0.0):
    """Closed-form crossings of a section: a smooth curve in the angle psi_n = n * rho, the
    odd crossings on a second curve when ``doubled``."""
    rho = 2 * np.pi * 0.2002 / 0.9995
    k = np.arange(1, n + 1)
    psi = k * rho
    Y = np.stack([0.3 + 0.1 * np.cos(psi) + 0.02 * np.sin(3 * psi),
                  0.05 * np.sin(psi - 0.3) + 1e-3 * np.cos(5 * psi)])
    if doubled:
        Y[1] += 0.04 * (-1.0) ** k * (1 + 0.2 * np.cos(psi))
    if noise:
        Y = Y + noise * np.random.default_rng(3).standard_normal(Y.shape)
    return psi, Y


def test_section_fits_tell_a_torus_a_doubled_torus_and_a_broadband_motion():
    psi, Y = _section(800)
    assert B._circle_residual(psi, Y, 8) < 1e-12
    psi, Y = _section(800, doubled=True)
    assert B._circle_residual(psi, Y, 8) > 0.1
    assert max(B._circle_residual(psi[r::2], Y[:, r::2], 8) for r in (0, 1)) < 1e-12
    psi, Y = _section(800, noise=1e-3)
    assert B._circle_residual(psi, Y, 8) > 100 * B.FIT_TOL


def test_doubled_axis_reads_the_exponent():
    class T:
        omega = np.array([0.9995, 0.2])
    assert B.doubled_axis(T, complex(0.01, 0.5 * 0.9995)) == 0
    assert B.doubled_axis(T, complex(0.01, 0.5 * 0.9995 - 0.2)) == 0     # modulo the lattice
    assert B.doubled_axis(T, complex(0.01, 0.1)) == 1
    assert B.doubled_axis(T, complex(0.01, 0.2317)) is None


@pytest.mark.slow
def test_fig4_right_of_the_doubling_a_period_doubled_torus(reference_rhs):
    from pendres.torus.branch import ExactBranches, continue_torus, exact_summary, stability_along
    sc = load_scene(FIG4, [])
    p = sc.params.replace(sigma1=0.0016)
    fr = frame(p, sc.model, varying=("sigma1",))
    b = continue_torus(p, S.solve_torus(p, model=sc.model, varying=("sigma1",)), "sigma1",
                       0.0009, 0.0016, sc.model)
    stability_along(b)
    ex = ExactBranches("sigma1", 0.0009, 0.0016, sc.model, fr, (b,), (), S.TOL)
    B.probe_branches(ex)
    ch, = b.changes
    assert ch.kind == "period-doubling" and 0.00114 < ch.value < 0.00119
    # the period map on both sides of it: stable at larger sigma1, unstable at smaller
    lo, hi = sorted((ch.index, ch.index + 1), key=lambda k: b.values[k])
    assert not St.floquet(b.tori[lo], method="map").stable and St.floquet(b.tori[hi], method="map").stable
    assert [pr.verdict for pr in ch.beyond] == ["period-doubled torus"] * 2
    text = exact_summary(ex)
    assert "beyond it: the full equations at sigma1 = " in text
    assert "settle on a period-doubled torus of (px/2, p2)" in text
    # the doubled torus outlasts the change: on the stable side, beside the branch's stable
    # torus (Floquet), a run from the doubled torus's state swings at px/2 (scipy: phi's
    # component at px/2 over 600 time units, none on a torus of (px, p2))
    side = ch.stable_side
    assert side.verdict == "period-doubled torus" and "two stable motions there" in text
    j = int(np.argmin(np.abs(b.values - side.value)))
    assert St.floquet(b.tori[j], method="map").stable
    q = b.tori[j].params
    t0, y0 = side.settled                       # the state it settled on at side.value
    t = t0 + np.linspace(0.0, 600.0, 2401)
    run = solve_ivp(reference_rhs(q), (t0, t[-1]), y0, t_eval=t, **KW).y
    w = np.hanning(t.size)

    def at_half(phi):
        return 2 * abs(np.mean(phi * np.exp(-0.5j * q.px * t) * w)) / np.mean(w)
    assert at_half(run[2]) > 0.05 and at_half(b.tori[j].state(t)[2]) < 1e-3
    far = ch.beyond[-1]
    i = int(np.argmin(np.abs(b.values - far.value)))
    assert not St.floquet(b.tori[i], method="map").stable        # the start is unstable there
    T = B.doubled_torus(far, b.tori[i].params, fr, 0)
    assert T.info["converged"] and T.info["residual"] < S.TOL
    assert np.allclose(T.omega, (0.5 * T.params.px, T.params.p2), rtol=1e-15)
    # the swing at px/2: what no torus of (px, p2) carries
    assert abs(T.harmonic((1, 0))[1]) > 0.1
    assert St.floquet(T, method="map").stable
    # scipy from the doubled torus stays on it to its truncation
    t = np.linspace(0.0, 300.0, 301)
    run = solve_ivp(reference_rhs(T.params), (0, t[-1]), T.state([0.0])[:, 0], t_eval=t, **KW).y
    assert np.max(np.abs(run - T.state(t))) < 1e-6 * np.max(np.abs(run))
    # followed in steps past the doubling: at sigma1 = 0.0013 a stable doubled torus beside the
    # branch's stable torus of (px, p2)
    steps = B.doubled_steps(T, "sigma1", (0.0013,), fr, 0)
    v, T13 = steps[-1]
    assert v == 0.0013 and not isinstance(T13, str) and T13.info["residual"] < S.TOL
    assert St.floquet(T13, method="map").stable
    k = int(np.argmin(np.abs(b.values - 0.0013)))
    assert abs(b.values[k] - 0.0013) < 1e-4 and St.floquet(b.tori[k], method="map").stable


@pytest.mark.slow
def test_fig4_left_of_the_doubling_chaos(reference_rhs):
    from pendres.torus.branch import continue_torus
    sc = load_scene(FIG4, [])
    p = sc.params.replace(sigma1=-0.0016)
    fr = frame(p, sc.model, varying=("sigma1",))
    b = continue_torus(p, S.solve_torus(p, model=sc.model, varying=("sigma1",)), "sigma1",
                       -0.0016, -0.0008, sc.model)
    start = b.tori[int(np.argmax(b.values))]
    pr = B.probe(start, "sigma1", -0.0008, 0, fr)
    assert pr.verdict == "chaotic", pr.describe()
    assert pr.lyapunov > 1e-3 and min(pr.fits.values()) > 1e-2
    # scipy: two runs 1e-8 apart from the settled state separate exponentially, and their
    # crossings of the section every 2 pi / px fit no curve of either lattice
    q = start.params.replace(sigma1=-0.0008)
    t0, y0 = pr.settled
    d = np.array([1.0, 0.0, 1.0, 0.0]) * 1e-8 / np.sqrt(2)
    strobe = 2 * np.pi / q.px
    t = t0 + strobe * np.arange(0, 320)
    a = solve_ivp(reference_rhs(q), (t0, t[-1]), y0, t_eval=t, **KW).y
    c = solve_ivp(reference_rhs(q), (t0, t[-1]), y0 + d, t_eval=t, **KW).y
    dist = np.linalg.norm(a - c, axis=0)
    grow = dist < 1e-3                          # before the separation saturates
    rate = np.polyfit(t[grow] - t0, np.log(dist[grow]), 1)[0]
    # the separation's exponential rate: positive, the probe's exponent to the fluctuation
    # of a finite-time rate over 2000 time units
    assert rate > 1e-3 and pr.lyapunov / 3 < rate < 3 * pr.lyapunov
    psi = 2 * np.pi * q.p2 / q.px * np.arange(t.size)
    assert B._circle_residual(psi, a, 8) > 1e-2
    assert max(B._circle_residual(psi[r::2], a[:, r::2], 8) for r in (0, 1)) > 1e-2


def test_an_end_where_the_truncation_failed_gets_the_full_equations_verdict():
    # the plumbing of probe_branches at an end, on Fig. 4's stable small torus at sigma1 =
    # -0.005 given a failed truncation as its end: the Hill exponents say stable, so the run
    # started on it must stay on it (two independent methods that must agree)
    from pendres.torus.branch import ExactBranch, ExactBranches, exact_record
    sc = load_scene(FIG4, [])
    p = sc.params
    fr = frame(p, sc.model, varying=("sigma1",))
    tor = S.solve_torus(p, model=sc.model, varying=("sigma1",))
    assert St.floquet(tor).stable
    why = "the truncation does not converge as H grows (made up for the test)"
    b = ExactBranch("sigma1", np.array([p.sigma1]), (tor,), (), ("left the box", why), "test",
                    stable=np.array([True]), leading=np.array([-1e-3]))
    ex = ExactBranches("sigma1", p.sigma1, p.sigma1, sc.model, fr, (b,), (), S.TOL)
    B.probe_branches(ex, span=4000.0)
    assert b.stop[0] == "left the box"
    assert b.stop[1].startswith(why + "; there the full equations at sigma1 = -0.005 stay on the "
                                "torus they start on")
    assert exact_record(ex)["branches"][0]["stop"][1] == b.stop[1]


def test_exponent_of_a_record_against_closed_forms():
    # logs growing exactly linearly at rate lam: the exponent is lam, the halves' slopes agree,
    # so the uncertainty is 1 / T; a record whose second half grows faster than the first
    # carries their difference as uncertainty (closed forms of least-squares slopes of lines)
    tau, n, lam = 2.0, 4000, 3e-3
    T = tau * np.arange(1, n + 1)
    le, unc, s2, second = B._exponent(lam * T, tau)
    # (least-squares slopes of a line over 4000 points: exact to a few hundred rounding errors)
    assert abs(le - lam) <= 1e-10 * lam and abs(s2 - lam) <= 1e-10 * lam
    assert abs(unc - 1 / T[-1]) <= 1e-10 * lam
    assert second == T[-1] - T[n // 2]
    assert B._chaotic(le, unc, s2, second)
    kink = np.where(T <= T[n // 2 - 1], lam * T, lam * T[n // 2 - 1] + 2 * lam * (T - T[n // 2 - 1]))
    le, unc, s2, _ = B._exponent(kink, tau)
    assert abs(s2 - 2 * lam) <= 1e-10 * lam and abs(unc - (lam + 1 / T[-1])) <= 1e-10 * lam
    assert not B._chaotic(-1e-3, 1e-4, 1e-3, second)
