"""Periodic orbits of the slow flow: collocation, Floquet multipliers, cycle branches, Hopf points.

Independent references:

* the Stuart-Landau oscillator z' = (mu + i omega) z + c z |z|^2, c = -1 + i beta, written
  as a two-state field: its cycle has radius sqrt(mu), period 2 pi / (omega + beta mu) and
  nontrivial Floquet multiplier exp(-2 mu T) exactly; its first Lyapunov coefficient is
  2 Re(c) / omega (Kuznetsov's normalisation, see pendres.normal_form);
* the Bogdanov-Takens normal form x' = y, y' = b1 + b2 x + x^2 - x y (Kuznetsov, sec. 8.4),
  whose Hopf cycles end at a homoclinic orbit near b1 = -(6/25) b2^2;
* long runs of the Fig. 5 slow flow with scipy's DOP853 (independent of the collocation
  code): envelope and period of the attracting cycle, and the monodromy matrix from the
  variational equations;
* the complete steady-state solver (pendres.steady, eliminated polynomial) at a refined
  Hopf point: a pair of eigenvalues on the imaginary axis.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pendres import folds
from pendres.models.primary import steady
from pendres.config import load_scene
from pendres.cycles import branch as cb
from pendres.cycles import collocation as col
from pendres.cycles.field import Field, of_scene
from pendres.models.primary.flow import SlowFlow

from conftest import ROOT

OMEGA, BETA = 1.0, 0.5


def stuart_landau() -> Field:
    def f(y, mu):
        x, v = y[..., 0], y[..., 1]
        r2 = x * x + v * v
        return np.stack([mu * x - OMEGA * v - r2 * (x + BETA * v),
                         mu * v + OMEGA * x - r2 * (v - BETA * x)], -1)

    def J(y, mu):
        x, v = y[..., 0], y[..., 1]
        r2 = x * x + v * v
        out = np.empty(y.shape + (2,))
        out[..., 0, 0] = mu - r2 - 2 * x * (x + BETA * v)
        out[..., 0, 1] = -OMEGA - r2 * BETA - 2 * v * (x + BETA * v)
        out[..., 1, 0] = OMEGA + r2 * BETA - 2 * x * (v - BETA * x)
        out[..., 1, 1] = mu - r2 - 2 * v * (v - BETA * x)
        return out
    return Field(f=f, J=J, parameter="mu", state_names=("x", "y"), amplitude_pairs=((0, 1),),
                 amplitude_names=("r",))


def test_stuart_landau_cycle_radius_period_multipliers():
    field, mu = stuart_landau(), 0.3
    mesh = col.Mesh.uniform(24, 4)
    s = 2 * np.pi * mesh.times()
    guess = 0.7 * np.stack([np.cos(s), np.sin(s)], -1)      # wrong radius and period
    orbit = col.solve(field.f, field.J, guess, 2 * np.pi, mu, mesh, 1)
    T = 2 * np.pi / (OMEGA + BETA * mu)
    assert orbit.converged
    assert abs(orbit.period - T) < 1e-8
    assert np.max(np.abs(np.hypot(*orbit.Y.T) - np.sqrt(mu))) < 1e-8
    assert abs(orbit.multipliers[0] - 1) < 1e-8
    assert abs(orbit.multipliers[1] - np.exp(-2 * mu * T)) < 1e-8
    assert orbit.stable


def test_stuart_landau_branch_from_hopf():
    field = stuart_landau()
    h = folds.refine_hopf(field.f, field.J, [1e-3, -2e-3], 0.01)
    assert h.converged and abs(h.q) < 1e-14 and abs(h.omega - OMEGA) < 1e-12
    assert abs(h.lyapunov - (-2.0 / OMEGA)) < 1e-8 and h.kind == "supercritical"
    br = cb.continue_from_hopf(field, h, bounds=(-1.0, 0.5), parameter_scale=0.1)
    assert br.stop == "left the box" and abs(br.values[-1] - 0.5) < 1e-10
    mu, T = br.values[1:], br.period[1:]
    assert np.max(np.abs(T - 2 * np.pi / (OMEGA + BETA * mu))) < 1e-8
    assert np.max(np.abs(br.a_max[1:, 0] - np.sqrt(mu))) < 1e-8
    assert np.max(np.abs(br.a_min[1:, 0] - np.sqrt(mu))) < 1e-8
    assert np.max(np.abs(br.multipliers[1:, 1] - np.exp(-2 * mu * T))) < 1e-8
    assert br.stable[1:].all()       # the first point sits at the Hopf point itself (marginal)
    assert [s.kind for s in br.special] == ["hopf"]


def bogdanov_takens(b2: float) -> Field:
    def f(y, b1):
        x, v = y[..., 0], y[..., 1]
        return np.stack([v, b1 + b2 * x + x * x - x * v], -1)

    def J(y, b1):
        x, v = y[..., 0], y[..., 1]
        out = np.zeros(y.shape + (2,))
        out[..., 0, 1] = 1.0
        out[..., 1, 0] = b2 + 2 * x - v
        out[..., 1, 1] = -x
        return out
    return Field(f=f, J=J, parameter="b1", state_names=("x", "y"), amplitude_pairs=((0, 1),),
                 amplitude_names=("r",))


def test_homoclinic_approach_stops_the_branch():
    b2 = -0.2
    field = bogdanov_takens(b2)
    # the equilibrium x = 0 at b1 = 0 has trace 0 and eigenvalues +- i sqrt(-b2)
    h = folds.refine_hopf(field.f, field.J, [0.0, 0.0], 1e-4)
    assert abs(h.q) < 1e-14 and abs(h.omega - np.sqrt(-b2)) < 1e-12
    br = cb.continue_from_hopf(field, h, bounds=(-0.1, 0.1), period_limit=4.0,
                               mesh=col.Mesh.uniform(40, 4), parameter_scale=0.01)
    assert "homoclinic" in br.stop
    assert br.special[-1].kind == "homoclinic"
    assert br.period[-1] > 4.0 * h.period
    # the homoclinic orbit lies near b1 = -(6/25) b2^2 (Kuznetsov, eq. (8.62)); the
    # period grows only logarithmically, so the branch stops short of it but past halfway
    b_hom = -6.0 / 25.0 * b2 ** 2
    assert 0.5 * b_hom > br.values[-1] > 1.2 * b_hom
    assert np.all(np.diff(br.period[5:]) > 0)


# --------------------------------------------------------------------------- Fig. 5

@pytest.fixture(scope="module")
def fig5():
    scene = load_scene(str(ROOT / "configs" / "fig5.yaml"))
    field = of_scene(scene.params, scene.coefficients, "sigma2")
    hopfs = []
    # the sweep's labelled Hopf points (bisection on a grid of 2001 values)
    for q0, a1, a2 in [(0.0026716982543, 0.0792, 0.3966), (0.0138762709558, 0.1432, 0.1974)]:
        st = steady.solve(SlowFlow.from_params(scene.params, scene.coefficients, sigma2=q0))
        k = int(np.nanargmin(np.abs(st.a1 - a1) + np.abs(st.a2 - a2)))
        hopfs.append(folds.refine_hopf(field.f, field.J, st.cartesian[k], q0))
    br = cb.continue_from_hopf(field, hopfs[0], bounds=(-0.1, 0.04), keep_orbits=True)
    return scene, field, hopfs, br


def test_fig5_hopf_points_refined_to_rounding(fig5):
    scene, field, hopfs, _ = fig5
    for h in hopfs:
        assert h.converged and h.residual < 1e-15
        # independent: the complete steady-state solver at the refined value
        st = steady.solve(SlowFlow.from_params(scene.params, scene.coefficients, sigma2=h.q))
        k = int(np.nanargmin(np.abs(st.a1 - np.hypot(h.y[0], h.y[1]))))
        lam = st.eigenvalues[k]
        crit = lam[np.argmin(np.abs(lam.real) + (np.abs(lam.imag) < 1e-12))]
        assert abs(crit.real) < 1e-13 and abs(abs(crit.imag) - h.omega) < 1e-12
    assert [h.kind for h in hopfs] == ["supercritical", "supercritical"]


def test_fig5_cycle_amplitude_grows_with_the_lyapunov_slope(fig5):
    """Near the Hopf point A^2 = -2 mu' (q - q*) / (omega l1): the normal form's prediction."""
    _, field, hopfs, _ = fig5
    for h in hopfs:
        mesh = col.Mesh.uniform(24, 4)
        slopes = []
        for eps in (1e-3, 2e-3):
            orbit, _ = cb.start_orbit(field, h, mesh, eps)
            assert orbit.converged
            slopes.append(2 * eps ** 2 / (orbit.q - h.q))
        measured = 2 * slopes[0] - slopes[1]        # Richardson: A^2 / (q - q*) at eps -> 0
        predicted = -2 * h.transversality / (h.omega * h.lyapunov)
        assert abs(measured / predicted - 1) < 1e-2


def _long_run(field, q, y0, t_end, periods=4):
    """Envelope and period of the attractor from scipy (events on d(a_k^2)/dt = 0)."""
    def rhs(t, y):
        return field.f(y, q)

    def da(k):
        def ev(t, y):
            d = field.f(y, q)
            return y[2 * k] * d[2 * k] + y[2 * k + 1] * d[2 * k + 1]
        return ev
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-14,
                    events=[da(0), da(1)])
    t2, y2 = sol.t_events[1], sol.y_events[1]
    a2 = np.hypot(y2[:, 2], y2[:, 3])
    top = np.flatnonzero(a2 > a2[-40:].max() - 1e-7)     # the global maxima of a2, once a period
    period = np.diff(t2[top])[-periods:]
    t_last = t2[top[-periods - 1]]
    ext = []
    for k in (0, 1):
        keep = sol.t_events[k] >= t_last
        a = np.hypot(sol.y_events[k][keep, 2 * k], sol.y_events[k][keep, 2 * k + 1])
        ext.append((a.min(), a.max()))
    return period, ext


@pytest.mark.slow
def test_fig5_cycle_against_a_long_scipy_run(fig5):
    _, field, hopfs, br = fig5
    q = 0.004
    (orbit,) = cb.cycles_at(field, br, q)
    assert orbit.stable and abs(orbit.multipliers[0] - 1) < 1e-8
    lo, hi = cb.envelope(field, orbit)
    # start at the unstable focus, perturbed: the run finds the cycle by itself
    st = steady.solve(field_flow(field, q))
    y0 = st.cartesian[int(np.nanargmax(st.max_real))] + np.array([0.0, 0.0, 0.02, 0.0])
    period, ext = _long_run(field, q, y0, 40 * orbit.period)
    assert np.ptp(period) < 1e-6 * orbit.period             # settled
    assert abs(period.mean() / orbit.period - 1) < 1e-4
    for k in (0, 1):
        assert abs(ext[k][0] / lo[k] - 1) < 1e-4 and abs(ext[k][1] / hi[k] - 1) < 1e-4


def field_flow(field, q):
    scene = load_scene(str(ROOT / "configs" / "fig5.yaml"))
    return SlowFlow.from_params(scene.params, scene.coefficients, sigma2=q)


def test_fig5_branch_special_points(fig5):
    _, field, hopfs, br = fig5
    kinds = [s.kind for s in br.special]
    assert kinds == ["hopf", "period-doubling", "period-doubling", "fold", "fold", "hopf"]
    assert "Hopf point" in br.stop
    # the branch ends at the second Hopf point, refined independently
    assert abs(br.special[-1].value - hopfs[1].q) < 1e-12
    # every point: the trivial multiplier is 1 to the collocation error
    assert np.max(np.abs(br.multipliers[:, 0] - 1)) < 1e-8
    assert all(s.converged for s in br.special)


def _scipy_multipliers(field, orbit):
    """Floquet multipliers from the variational equations integrated by scipy."""
    n = orbit.Y.shape[1]

    def rhs(t, z):
        y, M = z[:n], z[n:].reshape(n, n)
        return np.concatenate([field.f(y, orbit.q), (field.J(y, orbit.q) @ M).ravel()])
    z0 = np.concatenate([orbit.Y[0], np.eye(n).ravel()])
    sol = solve_ivp(rhs, (0.0, orbit.period), z0, method="DOP853", rtol=1e-12, atol=1e-14)
    return np.linalg.eigvals(sol.y[n:, -1].reshape(n, n))


def test_fig5_period_doubling_located(fig5):
    """A real multiplier crosses -1 at the reported value: checked on both sides with
    monodromy matrices from scipy, 1e-6 away (the continuation steps are ~1e-3)."""
    _, field, _, br = fig5
    pds = [s for s in br.special if s.kind == "period-doubling"]
    steps = np.abs(np.diff(br.values))
    for s in pds:
        assert steps[s.index] > 1e-5
        sides = []
        for dq in (-1e-6, 1e-6):
            orbits = cb.cycles_at(field, br, s.value + dq)
            orbit = min(orbits, key=lambda o: abs(o.period - s.period))
            mu = _scipy_multipliers(field, orbit)
            real = mu[np.abs(mu.imag) < 1e-9].real
            sides.append(real.min() + 1.0)
        assert sides[0] * sides[1] < 0


def stuart_landau_times_focus(Omega=0.7, nu0=0.5) -> Field:
    """A Stuart-Landau cycle (mu = q) times a linear focus x2' = (q - nu0 + i Omega) x2.

    The cycle (x1 on its circle, x2 = 0) has the multipliers 1, exp(-2 q T) and
    exp((q - nu0 +- i Omega) T): a Neimark-Sacker (torus) point at exactly q = nu0.
    """
    sl = stuart_landau()

    def f(y, q):
        a = sl.f(y[..., :2], q)
        x, v = y[..., 2], y[..., 3]
        nu = q - nu0
        return np.concatenate([a, np.stack([nu * x - Omega * v, Omega * x + nu * v], -1)], -1)

    def J(y, q):
        out = np.zeros(y.shape + (4,))
        out[..., :2, :2] = sl.J(y[..., :2], q)
        nu = q - nu0
        out[..., 2, 2] = out[..., 3, 3] = nu
        out[..., 2, 3], out[..., 3, 2] = -Omega, Omega
        return out
    return Field(f=f, J=J, parameter="q", state_names=("x1", "y1", "x2", "y2"))


def test_torus_point_located_exactly():
    field = stuart_landau_times_focus()
    h = folds.refine_hopf(field.f, field.J, [1e-3, 0.0, 0.0, 0.0], 0.01)
    assert abs(h.q) < 1e-14 and abs(h.omega - OMEGA) < 1e-12
    br = cb.continue_from_hopf(field, h, bounds=(-1.0, 0.8), parameter_scale=0.1)
    tori = [s for s in br.special if s.kind == "torus"]
    assert len(tori) == 1 and tori[0].converged
    assert abs(tori[0].value - 0.5) < 1e-8
    assert br.stable[(br.values > 1e-3) & (br.values < 0.5)].all()
    assert not br.stable[br.values > 0.5].any()
    assert [s.kind for s in br.special if s.kind != "torus"] == ["hopf"]


@pytest.mark.slow
def test_fig4_branch_stops_at_the_wiggles_of_a_homoclinic_approach():
    """Fig. 4 (sweep in sigma1): the cycle branch turns back and forth with folds at growing
    periods (a Shil'nikov spiral); the continuation stops there and says why."""
    scene = load_scene(str(ROOT / "configs" / "fig4.yaml"))
    field = of_scene(scene.params, scene.coefficients, "sigma1")
    q0 = 0.04781753156      # the sweep's (bisected) Hopf label
    st = steady.solve(SlowFlow.from_params(scene.params, scene.coefficients, sigma1=q0))
    k = int(np.nanargmin(np.abs(st.a1 - 0.0711626) + np.abs(st.a2 - 1.14836)))
    h = folds.refine_hopf(field.f, field.J, st.cartesian[k], q0)
    assert h.kind == "supercritical"
    br = cb.continue_from_hopf(field, h, bounds=(0.0, 0.1))
    assert br.stop.endswith("approaching a homoclinic orbit") and "folds of cycles" in br.stop
    assert br.special[-1].kind == "homoclinic"
    fold_periods = [s.period for s in br.special if s.kind == "fold"]
    assert len(fold_periods) >= 4 and fold_periods[-1] > 2 * h.period


def test_multipliers_are_the_eigenvalues_in_their_order():
    """``col.multipliers`` (numpy's eigenvalue gufunc called directly, sorted in Python)
    against np.linalg.eigvals of the same matrices sorted by the definition: the one nearest
    to 1 first (the first of equals), then by decreasing modulus, equal moduli (conjugate
    pairs, repeated values) in LAPACK's order. The same routine: the values must be equal,
    not close. Not finite input raises as np.linalg.eigvals does."""
    rng = np.random.default_rng(7)
    mats = [rng.standard_normal((n, n)) * s for n in (1, 2, 4, 6) for s in (1e-3, 1.0, 1e3)]
    mats += [np.round(3 * rng.standard_normal((4, 4))) for _ in range(20)]     # ties
    mats += [np.eye(4), np.diag([1.0, -1.0, 1.0, 0.5]), np.array([[0.0, -1.0], [1.0, 0.0]])]
    for a in mats:
        w = np.linalg.eigvals(a).astype(complex)
        d = np.abs(w - 1.0)
        k = int(np.flatnonzero(d == d.min())[0])
        rest = [i for i in range(w.size) if i != k]
        order = [k] + sorted(rest, key=lambda i: (-abs(w[i]), rest.index(i)))
        assert np.array_equal(col.multipliers(a), w[order])
    with pytest.raises(np.linalg.LinAlgError):
        col.multipliers(np.array([[np.nan, 0.0], [0.0, 1.0]]))
