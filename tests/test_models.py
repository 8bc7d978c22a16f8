"""The slow-flow model interface (pendres.models) and its first implementation, (44)-(47).

References: central finite differences of the vector field (Jacobian), the scalar
formulas of (44)-(47) written out here (vector field), the numba kernel against the
numpy field (two implementations), the inverse map (first-order reconstruction), and
a sweep run through a wrapped copy of the model, which must call the model's functions
and give the same result as the unwrapped one.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pendres import models, stability, sweeps
from pendres.models.primary import steady
from pendres.config import parse_scene
from pendres.errors import OutsideValidityError, SceneError
from pendres.models import PRIMARY
from pendres.models.base import cartesian, polar
from pendres.params import Initial, Params

FIG4 = Params(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002).replace(sigma2=-0.03)   # as tests/test_sweep.py
RNG = np.random.default_rng(8)


def test_registry_and_scene_key():
    assert models.get() is PRIMARY and models.get("primary") is PRIMARY
    assert set(models.MODELS) == {"primary", "internal-1:2"} and models.MODELS["primary"] is PRIMARY
    with pytest.raises(SceneError, match=r"^model: got 'internal', expected one of primary, internal-1:2$"):
        models.get("internal")
    assert parse_scene("params: {w: 0.23}\n").model == "primary"
    with pytest.raises(SceneError, match=r"^model: got 'nope'"):
        parse_scene("params: {w: 0.23}\nmodel: nope\n")


def test_vocabulary_is_consistent():
    m = PRIMARY
    assert m.state_names == ("u1", "v1", "u2", "v2")
    assert len(m.amplitudes) == len(m.phases) == len(m.state_names) // 2
    assert set(m.valid_max) == set(m.amplitudes)
    assert set(m.coefficient_sets) == {"derived", "paper", "paper49"}
    assert all(cs.name == name and cs.source for name, cs in m.coefficient_sets.items())
    assert {r.detuning for r in m.resonances} == {"sigma1", "sigma2"}
    assert not set(m.ignored) & set(m.parameters)
    assert steady.VALID_A1_MAX == m.valid_max["a1"] and steady.VALID_A2_MAX == m.valid_max["a2"]


def test_check_refuses_the_internal_resonance():
    PRIMARY.check(FIG4)
    with pytest.raises(OutsideValidityError, match="params.w"):
        PRIMARY.check(FIG4.replace(w=0.51))


@pytest.mark.parametrize("name", PRIMARY.parameters)
def test_every_parameter_changes_the_flow(name):
    # what sweep and map may vary: each one must move some field of the flow
    base = PRIMARY.flow(FIG4, "derived").broadcast()
    value = getattr(FIG4, name) + 0.01
    moved = PRIMARY.flow(FIG4, "derived", **{name: np.array([value])}).broadcast()
    assert any(not np.allclose(getattr(base, f.name), getattr(moved, f.name)[0], rtol=0, atol=0)
               for f in dataclasses.fields(base))


@pytest.mark.parametrize("name", sorted(PRIMARY.ignored))
def test_parameters_the_flow_ignores_are_refused_by_sweeps(name):
    with pytest.raises(SceneError, match=f"do not depend on {name}"):
        sweeps.check_parameter(name, model=PRIMARY)


def test_rhs_is_44_to_47_and_broadcasts():
    s1 = np.linspace(-0.02, 0.02, 5)[:, None]
    flow = PRIMARY.flow(FIG4, "paper", sigma1=s1)
    y = RNG.normal(scale=0.05, size=(5, 3, 4))
    f = PRIMARY.rhs(y, flow)
    assert f.shape == (5, 3, 4)
    w = FIG4.w
    al = (7 * w**2 - 1) * w**2 / (4 * (4 * w**2 - 1))
    be = (7 * w**2 - 1) * w / (4 * (4 * w**2 - 1))
    ga = (8 * w**4 + 5 * w**2 - 1) * w / (16 * (4 * w**2 - 1))
    F1, F2 = FIG4.rx * (1 + s1) ** 2 / 2, FIG4.f2 / (2 * w)
    u1, v1, u2, v2 = np.moveaxis(y, -1, 0)
    nu1 = s1 + al * (u2**2 + v2**2)
    nu2 = FIG4.sigma2 + be * (u1**2 + v1**2) + ga * (u2**2 + v2**2)
    ref = np.stack([-FIG4.c1 / 2 * u1 - nu1 * v1, -FIG4.c1 / 2 * v1 + nu1 * u1 + F1,
                    -FIG4.c2 / 2 * u2 - nu2 * v2, -FIG4.c2 / 2 * v2 + nu2 * u2 + F2], -1)
    np.testing.assert_allclose(f, ref, rtol=1e-13, atol=1e-18)


def test_jacobian_matches_finite_differences():
    flow = PRIMARY.flow(FIG4, "derived")
    y = RNG.normal(scale=0.1, size=(6, 4))
    J = PRIMARY.jacobian(y, flow)
    h = 1e-6
    fd = np.stack([(PRIMARY.rhs(y + h * e, flow) - PRIMARY.rhs(y - h * e, flow)) / (2 * h)
                   for e in np.eye(4)], axis=-1)
    np.testing.assert_allclose(J, fd, rtol=1e-7, atol=1e-11)


def test_kernel_matches_rhs():
    flow = PRIMARY.flow(FIG4, "derived")
    p = PRIMARY.parameter_vector(flow)
    out = np.empty(4)
    for y in RNG.normal(scale=0.1, size=(5, 4)):
        PRIMARY.kernel(0.0, y, p, out)
        np.testing.assert_allclose(out, PRIMARY.rhs(y, flow), rtol=1e-14, atol=1e-18)


def test_solve_and_residual_and_amplitudes():
    flow = PRIMARY.flow(FIG4, "derived", sigma1=np.array([-0.01, 0.0, 0.02]))
    st = PRIMARY.solve(flow)
    assert st.shape == (3,)
    found = np.isfinite(st.a1)
    y = st.cartesian[found]
    flat = flow.broadcast()
    rows = np.nonzero(found)[0]
    sub = type(flat)(*(getattr(flat, f.name)[rows] for f in dataclasses.fields(flat)))
    assert np.all(PRIMARY.residual(y, sub) <= steady.RESIDUAL_TOL)
    # the amplitudes are the hypot of the state pairs, the phases their angle
    np.testing.assert_allclose(np.hypot(y[:, 0], y[:, 1]), st.a1[found], rtol=1e-14)
    np.testing.assert_allclose(np.hypot(y[:, 2], y[:, 3]), st.a2[found], rtol=1e-14)
    # stability through the model is the stability of the model's Jacobian
    via_model = stability.of_states(y, sub, PRIMARY)
    np.testing.assert_array_equal(via_model.stable, st.stable[found])


def test_polar_and_cartesian_are_inverse():
    pol = np.stack([RNG.uniform(0, 1, 10), RNG.uniform(-3, 3, 10),
                    RNG.uniform(0, 1, 10), RNG.uniform(-3, 3, 10)], -1)
    np.testing.assert_allclose(polar(cartesian(pol)), pol, rtol=1e-12, atol=1e-15)


def test_reconstruct_inverts_initial_state():
    params = FIG4.replace(ry=0.0005, py=7.3, f1=0.001, p1=3.1)
    initial = Initial(z=0.01, zdot=-0.02, phi=0.05, phidot=0.01)
    for t0, forced in ((0.0, True), (12.5, True), (3.0, False)):
        slow = PRIMARY.initial_state(params, initial, t0, subtract_forced=forced)
        back = PRIMARY.reconstruct(params, slow, t0, add_forced=forced)
        np.testing.assert_allclose(back, initial.as_array(), rtol=1e-12, atol=1e-15)


def test_a_second_model_plugs_into_sweeps(monkeypatch):
    # a copy of the primary model whose functions count their calls: sweeps and folds
    # must use the model they are given, and give what the primary model gives
    calls = {"flow": 0, "rhs": 0, "jacobian": 0, "solve": 0}

    def counted(name, f):
        def wrapper(*args, **kwargs):
            calls[name] += 1
            return f(*args, **kwargs)
        return wrapper

    twin = dataclasses.replace(PRIMARY, name="twin",
                               **{k: counted(k, getattr(PRIMARY, k)) for k in calls})
    monkeypatch.setitem(models.MODELS, "twin", twin)
    values = np.linspace(-0.05, 0.15, 201)
    ref = sweeps.sweep(FIG4, "derived", "sigma1", values)
    got = sweeps.sweep(FIG4, "derived", "sigma1", values, model="twin")
    assert all(n > 0 for n in calls.values()), calls
    assert got.model == "twin" and ref.model == "primary"
    assert [f.value for f in got.folds] == [f.value for f in ref.folds] and len(ref.folds) >= 2
    assert [(c.kind, c.value) for c in got.changes] == [(c.kind, c.value) for c in ref.changes]
    xs, ys = np.linspace(-0.05, 0.15, 21), np.linspace(-0.1, 0.04, 5)
    np.testing.assert_array_equal(sweeps.count_map(FIG4, "derived", "sigma1", xs, "sigma2", ys,
                                                   model="twin").count,
                                  sweeps.count_map(FIG4, "derived", "sigma1", xs, "sigma2", ys).count)


def test_w_near_one_half_points_to_the_model_that_covers_it():
    """The primary model's refusal names the model that describes 1 = 2w, and that model
    (with its own conditions: here the resonance 1 = 2w at px = 1, no moment) accepts it."""
    text = "params: {w: 0.52, c1: 0.002, c2: 0.003, rx: 0.002}\n"
    with pytest.raises(OutsideValidityError) as exc:
        models.get("primary").check(parse_scene(text).params)
    assert str(exc.value).startswith("params.w: got 0.52, expected |w - 1/2| >= 0.05")
    assert "--set model=internal-1:2" in str(exc.value)
    sc = parse_scene(text, ["model=internal-1:2"])
    models.get(sc.model_ref).check(sc.params)      # no error: the hint leads somewhere
