"""The internal-resonance model at second order (1 = 2w, px = 1) against independent references.

* The generated module is the derivation's (symbolic, ``scripts/derive_slowflow.py
  --set 1~2w,px~1 --order 2``), and its first-order part is the first-order model exactly
  at exact resonance (w = 1/2, px = 1, where the exact-frequency factors 1 + Omega, w + Omega
  are the textbook 2, 2w).
* Jacobian against central finite differences, kernel against the numpy field.
* Frequencies of the free nonlinear normal modes against periodic orbits of the full
  equations (13)-(14) (rx = f2 = 0, no damping; shooting with scipy DOP853, rtol 1e-12, the
  orbit finder of tests/test_internal12.py): the first order's frequency error scales as
  a2^2, the second order's as a2^3 (measured exponents 2.00 and 3.0), and the second
  order's is below 1/10 of the first order's at a2 <= 0.04 (measured 1/30 .. 1/460).
* Saturation: the spring's amplitude on the coupled branch against a settled run of the
  full equations (pendres' compiled integrator, rtol 1e-10, to t = 30000): second order
  within 0.5 % (measured 0.24 %), first order 10 % off.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares

from pendres import models
from pendres.models.internal12 import flow as flow1
from pendres.models.internal12 import flow2
from pendres.models.internal12 import steady as steady1
from pendres.models.internal12 import steady2
from pendres.params import Initial, Params

from test_internal12 import normal_mode
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_generated_module_is_the_derivation(derivation):
    text = (ROOT / "src" / "pendres" / "models" / "internal12" / "coefficients2.py").read_text()
    assert text == derivation.internal12_order2_module()


def test_terms_are_those_of_the_autoparametric_normal_form_at_second_order():
    """Order 1: forcing, linear terms, Z2^2 and Z1 conj(Z2) (the quadratic couplings); order
    2 adds exactly the cubic resonant monomials, the parametric rx conj(Z2), the f2 cross
    terms and damping corrections; nothing else.  Every term respects the mirror symmetry
    phi -> -phi (Z2 -> -Z2) where f2 = 0."""
    got = {(tuple(t), o) for t, o in zip(flow2.TERMS.tolist(), flow2.ORDERS.tolist())}
    first = {(1, 0, 0, 0, 0), (1, 1, 0, 0, 0), (1, 0, 0, 2, 0),
             (2, 0, 0, 0, 0), (2, 0, 0, 1, 0), (2, 1, 0, 0, 1)}
    second = {(1, 0, 0, 0, 0), (1, 1, 0, 0, 0), (1, 0, 0, 2, 0), (1, 1, 0, 1, 1),
              (1, 0, 0, 1, 0), (2, 0, 0, 0, 0), (2, 0, 0, 1, 0), (2, 1, 0, 0, 1),
              (2, 0, 0, 2, 1), (2, 1, 1, 1, 0), (2, 0, 0, 0, 1), (2, 1, 0, 0, 0)}
    assert got == {(t, 1) for t in first} | {(t, 2) for t in second}
    P = Params(w=0.49, px=1.01, c1=0.01, c2=0.02, rx=1e-3)
    y = np.array([0.02, -0.01, 0.07, 0.03])
    mirror = y * [1, 1, -1, -1]
    fl = flow2.from_params(P)
    np.testing.assert_allclose(flow2.rhs(mirror, fl), flow2.rhs(y, fl) * [1, 1, -1, -1],
                               rtol=1e-14, atol=1e-19)


def test_first_order_part_is_the_first_order_model_at_exact_resonance():
    rng = np.random.default_rng(3)
    y = rng.normal(scale=0.05, size=(30, 4))
    P = Params(w=0.5, px=1.0, c1=0.01, c2=0.02, rx=1e-3, f2=2e-4, p2=0.5)
    first, second = flow2.rhs_parts(y, flow2.from_params(P))
    np.testing.assert_allclose(first, flow1.rhs(y, flow1.from_params(P)), rtol=1e-13, atol=1e-18)
    np.testing.assert_allclose(first + second, flow2.rhs(y, flow2.from_params(P)),
                               rtol=1e-13, atol=1e-18)


def random_flow(rng, n):
    return flow2.from_params(Params(w=0.5), w=rng.uniform(0.42, 0.58, n),
                             c1=rng.uniform(0, 0.03, n), c2=rng.uniform(0, 0.03, n),
                             sigma1=rng.uniform(-0.05, 0.05, n), rx=rng.uniform(0, 3e-3, n),
                             f2=np.where(rng.uniform(size=n) < 0.5, 0.0, rng.uniform(0, 1e-3, n)))


def test_jacobian_kernel_and_rhs_agree():
    rng = np.random.default_rng(1)
    fl = random_flow(rng, 20).broadcast()
    y = rng.normal(scale=0.05, size=(20, 4))
    J = flow2.jacobian(y, fl)
    h = 1e-6
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        fd = (flow2.rhs(y + e, fl) - flow2.rhs(y - e, fl)) / (2 * h)
        # the field is a cubic polynomial: the central difference errs by h^2 |f'''| ~ 1e-12
        np.testing.assert_allclose(J[..., :, k], fd, rtol=1e-7, atol=1e-11)
    out = np.empty(4)
    for i in range(3):
        one = fl.take(i)
        flow2.kernel(0.0, y[i], flow2.parameter_vector(one), out)
        np.testing.assert_allclose(out, flow2.rhs(y[i], one), rtol=1e-13, atol=1e-18)
    # the Jacobian at zero amplitude (the monomials' derivatives there are exact zeros or ones)
    assert np.isfinite(flow2.jacobian(np.zeros(4), fl.take(0))).all()


def _lu_solve_compiled():
    """steady2's linear solve (a helper only compiled code calls) behind a compiled caller
    that returns (det, x) and leaves its arguments as they were."""
    from numba import njit
    from pendres import jit
    lu = jit.resolve(steady2._lu_solve)

    @njit
    def solve(A, b):
        A, x = A.copy(), b.copy()
        return lu(A, x), x

    return solve


def test_newton_step_solve_against_numpy():
    """The solve of Newton's step (``steady2._lu_solve``: Gaussian elimination with partial
    pivoting, no LAPACK) against numpy's (LAPACK's gesv, and det), on random 4 x 4 matrices
    of condition number 1 .. 1e13, some with their rows permuted, some with a tiny first
    entry (which needs the pivoting: elimination without it fails here). Both solves are
    backward stable, so they differ by at most a multiple of n eps cond(A) |x| (the
    forward-error bound of each, 2-norms) and det by a multiple of n^2 eps cond(A) |det|;
    the residual is at rounding relative to |A| |x| + |b| whatever the conditioning
    (measured: at most 0.14, 0.68 and 0.22 of those multiples).
    A zero pivot (a zero column) gives det 0, as numpy's; a permutation is solved exactly."""
    solve = _lu_solve_compiled()
    rng = np.random.default_rng(11)
    n, eps = 4, np.finfo(float).eps
    for k in range(600):
        U = np.linalg.qr(rng.normal(size=(n, n)))[0]
        V = np.linalg.qr(rng.normal(size=(n, n)))[0]
        s = np.geomspace(1.0, 10.0 ** -rng.uniform(0, 13), n) * 10.0 ** rng.uniform(-3, 3)
        A = (U * s) @ V.T
        if k % 3 == 0:
            A = A[rng.permutation(n)]
        elif k % 3 == 1:        # a tiny first pivot: elimination without pivoting fails here
            A[0, 0] *= 1e-15
        b = rng.normal(size=n)
        det, x = solve(A, b)
        ref, cond = np.linalg.solve(A, b), np.linalg.cond(A)
        err = np.linalg.norm(x - ref) / (n * eps * cond * np.linalg.norm(ref))
        assert err <= 20, (k, cond, err)
        assert np.max(np.abs(A @ x - b)) <= 20 * n * eps * np.max(np.abs(A) @ np.abs(x) + np.abs(b))
        d_ref = np.linalg.det(A)
        assert abs(det - d_ref) <= 20 * n * n * eps * cond * abs(d_ref), (k, cond, det, d_ref)
    A = rng.normal(size=(n, n))
    A[:, 0] = 0.0
    assert solve(A, np.ones(n))[0] == 0.0 == np.linalg.det(A)
    P = np.eye(n)[[2, 0, 3, 1]]
    det, x = solve(P, np.arange(1.0, n + 1))
    assert det == np.linalg.det(P) == -1.0 and np.array_equal(x, P.T @ np.arange(1.0, n + 1))


def test_second_order_motion_round_trip():
    P = Params(w=0.49, c1=0.004, c2=0.004, rx=4e-3, px=1.01, f1=1e-3, p1=1.7, ry=1e-3, py=3.0)
    ini = Initial(z=0.03, zdot=-0.01, phi=0.12, phidot=0.02)
    for t0 in (0.0, 3.7):
        y = flow2.initial_state(P, ini, t0)
        back = flow2.reconstruct(P, y, t0)
        np.testing.assert_allclose(back, [ini.z, ini.zdot, ini.phi, ini.phidot], atol=1e-13)
    # the static stretch of the spring: z2 = w^2 |Z2|^2 = w^2 a2^2 / 4 on average
    t = np.linspace(0.0, 4 * np.pi / P.px, 257)[:-1]
    z = flow2.reconstruct(P, np.array([0.0, 0.0, 0.1, 0.0]), t, add_forced=False)[0]
    assert np.mean(z) == pytest.approx(P.w**2 * 0.1**2 / 4, rel=1e-12)


def _slow_mode(fl_of_px, A2, guess):
    """Undamped, unforced slow-flow fixed point with swing amplitude A2 (Z2 real): unknowns
    (u1, v1, px); 4 equations, consistent by the phase symmetry."""
    def F(x):
        return fl_of_px(x[2])[0](np.array([x[0], x[1], A2, 0.0]), fl_of_px(x[2])[1])
    r = least_squares(F, guess, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert np.abs(r.fun).max() < 1e-12
    return r.x[2]


@pytest.mark.slow
def test_frequencies_against_periodic_orbits_of_the_full_equations():
    w = 0.5
    orders = {1: lambda px: (flow1.rhs, flow1.from_params(Params(w=w, px=px))),
              2: lambda px: (flow2.rhs, flow2.from_params(Params(w=w, px=px)))}
    amps = np.array([0.01, 0.02, 0.04])
    for sign in (1, -1):
        err = {1: [], 2: []}
        for a2 in amps:
            om, Z, Phi = normal_mode(a2, sign, w=w)
            # the slow state of the orbit: Z2 real = |Phi|/2 (phi2 is at 3 om/2, not om/2)
            Zr = Z * np.exp(-2j * np.angle(Phi))
            for k in (1, 2):
                om_k = _slow_mode(orders[k], abs(Phi), [Zr.real, -Zr.imag, om])
                err[k].append(abs(om_k - om))
        e1, e2 = np.array(err[1]), np.array(err[2])
        assert np.polyfit(np.log(amps), np.log(e1), 1)[0] == pytest.approx(2.0, abs=0.15)
        assert np.polyfit(np.log(amps), np.log(e2), 1)[0] == pytest.approx(3.0, abs=0.2)
        assert np.all(e2 < 0.1 * e1)


def test_seeded_solver_states_are_fixed_points_with_consistent_stability():
    rng = np.random.default_rng(5)
    fl = random_flow(rng, 40)
    st = steady2.solve(fl)
    found = np.isfinite(st.a1)
    assert found.any(axis=-1).all()              # the trivial-swing state at least
    y = st.cartesian[found]
    b = fl.broadcast()
    rows = np.nonzero(found)[0]
    fl_rows = flow2.Flow2(*(getattr(b, k)[rows] for k in ("w", "px", "c1", "c2", "rx", "f2")))
    assert np.all(flow2.residual(y, fl_rows) <= 1e-10)
    lam = np.linalg.eigvals(flow2.jacobian(y, fl_rows))
    decided = ~st.marginal[found]
    assert np.array_equal(st.stable[found][decided], (lam.real.max(-1) < 0)[decided])
    # vectorised equals point by point
    for i in (0, 7, 23):
        one = steady2.solve(fl.take(i))
        np.testing.assert_allclose(one.a1, st.a1[i], rtol=1e-12, equal_nan=True)
        np.testing.assert_allclose(one.a2, st.a2[i], rtol=1e-12, atol=1e-15, equal_nan=True)


def test_second_order_states_are_near_the_first_order_ones():
    """Every second-order state of the saturation case is within O(eps^2) of a first-order
    state, and its correction ratio says so (below 0.1 at these amplitudes)."""
    P = Params(w=0.49, px=1.0, c1=0.004, c2=0.004, rx=0.002)
    fl = flow2.from_params(P)
    st2, st1 = steady2.solve(fl), steady1.solve(flow1.from_params(P))
    assert st2.count == st1.count == 2
    np.testing.assert_allclose(st2.a1[:2], st1.a1[:2], rtol=0.1)
    np.testing.assert_allclose(st2.a2[:2], st1.a2[:2], rtol=0.1, atol=1e-12)
    r = st2.correction
    assert np.all(r[:2] < 0.1) and np.all(np.isnan(r[2:]))
    assert not st2.spurious.any() and "order 2" in st2.note
    # valid: the coupled state; the trivial-swing one has a1 = 0.5 > VALID_MAX["a1"]
    assert list(st2.valid[:2]) == [False, True] and st2.a1[0] > 0.3


def test_validity_bound_is_the_measured_one():
    """``valid`` at order 2 ends at a2 = 0.4, the bound measured against the full equations
    (docs/benchmarks.md, saturation12: within 2 % to a2 = 0.40, 2.3 % at 0.46): on the saturated
    state of w = 0.48, c1 = c2 = 0.02 a root of a2 = 0.33 is valid, one of a2 = 0.42 (stable,
    not flagged by the guard) is not; the model's ``valid_max`` says the same."""
    m = models.get("internal-1:2", 2)
    assert m.valid_max == steady2.VALID_MAX2 and m.valid_max["a2"] == 0.4
    for rx, a2_range, valid in ((0.02, (0.3, 0.35), True), (0.033, (0.41, 0.45), False)):
        st = m.solve(m.flow(Params(w=0.48, px=1.0, c1=0.02, c2=0.02, rx=rx)))
        k = [i for i in range(int(st.count)) if a2_range[0] < st.a2[i] < a2_range[1]]
        assert len(k) == 1 and st.stable[k[0]] and not st.spurious[k[0]], (rx, st.a2)
        assert bool(st.valid[k[0]]) is valid


@pytest.mark.slow
def test_saturation_against_the_full_equations():
    """w = 0.49, px = 1, c1 = c2 = 0.004, rx = 0.004 (scripts/bench_saturation12.py has the
    scipy runs: a1 = 0.024485): a settled run of the full equations, Fourier amplitude at px
    over whole periods."""
    from pendres.params import SolverOptions, TimeGrid
    from pendres.simulation import simulate
    P = Params(w=0.49, px=1.0, c1=0.004, c2=0.004, rx=0.004)
    T = 30000.0   # settled: a1 within 1e-5 relative of the scipy run to 130000
    tr = simulate(P, Initial(z=0.0, phi=0.01), TimeGrid(end=T, dt=4 * np.pi / 64),
                  SolverOptions(rtol=1e-10, atol=1e-12))
    n = 20 * 64
    t, z = tr.t[-n:], tr.series["z"][-n:]
    A1 = 2 * abs(np.mean(z * np.exp(-1j * P.px * t)))
    st2, st1 = steady2.solve(flow2.from_params(P)), steady1.solve(flow1.from_params(P))
    k2, k1 = int(np.nonzero(st2.stable)[0][0]), int(np.nonzero(st1.stable)[0][0])
    assert st2.a1[k2] == pytest.approx(A1, rel=5e-3)
    assert abs(st1.a1[k1] / A1 - 1) > 0.05


# --------------------------------------------------------------------------- through the commands

def _cli(tmp_path, *args):
    import subprocess
    import sys
    env = subprocess_env()
    return subprocess.run([sys.executable, "-m", "pendres.cli.main", *args], capture_output=True,
                          text=True, env=env, cwd=tmp_path)


SATURATION = """model: internal-1:2
order: {order}
params: {{w: 0.49, px: 1.0, rx: 0.004, c1: 0.004, c2: 0.004}}
sweep: {{parameter: rx, from: 0.0, to: 0.004, num: 41}}
"""


@pytest.mark.slow
def test_order_2_through_steady_sweep_and_modulate(tmp_path, write_scene):
    import json
    scene = write_scene(SATURATION.format(order=2), "sat2.yaml")
    r = _cli(tmp_path, "steady", str(scene), "--all-roots", "--format", "json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    st = steady2.solve(flow2.from_params(Params(w=0.49, px=1.0, rx=0.004, c1=0.004, c2=0.004)))
    assert out["order"] == 2 and "order 2" in out["note"]
    assert [x["a1"] for x in out["roots"]] == pytest.approx(list(st.a1[:st.count]), rel=1e-12)
    assert all("correction" in x and x["spurious"] is False for x in out["roots"])
    r = _cli(tmp_path, "sweep", str(scene), "--format", "json", "-q")
    assert r.returncode == 0, r.stderr
    assert len(json.loads(r.stdout)["points"]) == 41
    # the exchange scene (w = 1/2): the second order follows the swing's envelope closer
    text = (ROOT / "configs" / "internal12_exchange.yaml").read_text()
    E = {}
    for order in (1, 2):
        ex = write_scene(text + f"order: {order}\n", f"exchange{order}.yaml")
        r = _cli(tmp_path, "modulate", str(ex), "--compare", "--format", "json")
        assert r.returncode == 0, r.stderr
        E[order] = json.loads(r.stdout)
    assert E[2]["E2"] < 0.5 * E[1]["E2"] and E[2]["E1"] <= 0.02
    bad = write_scene(SATURATION.format(order=3), "bad.yaml")
    r = _cli(tmp_path, "steady", str(bad))
    assert r.returncode == 2 and r.stderr.startswith("Error: order") and r.stderr.count("\n") == 1
