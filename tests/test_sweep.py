"""Sweeps, branches, folds, stability changes and maps (pendres.sweeps).

Reference values come from independent computations:

* the single-mode (Duffing-like) response a^2 ((sigma + gamma a^2)^2 + c^2/4) = F^2,
  which is mode 2 of the slow flow when rx = 0: its roots from ``numpy.roots`` of the
  cubic, its folds in closed form (see :func:`duffing_folds`);
* the eliminated polynomial of (48)-(49), built here with ``numpy.polynomial``
  from the slow-flow coefficients (not from pendres.steady);
* the single-point solver ``steady.solve`` called once per parameter value.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from pendres.models.primary import coefficients
from pendres.models.primary import steady
from pendres import branches, folds, io_hdf5, records
from pendres import sweeps as sw
from pendres.cli import axes
from pendres.models import primary
from pendres.errors import SceneError
from pendres.params import Params
from pendres.models.primary.flow import SlowFlow, jacobian_cartesian, to_cartesian

#: Every coefficient set that exists; the properties below hold for any of them.
SETS = sorted(coefficients.SETS)

#: Fig. 4 of the paper (section 5: w, f2, c1, c2, rx; caption: sigma2 = -0.03).
FIG4 = Params(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002).replace(sigma2=-0.03)


def single_point(params, coef, parameter, value):
    """steady.solve at one parameter value (no sweep machinery involved)."""
    return steady.solve(SlowFlow.from_params(params.replace(**{parameter: float(value)}), coef))


def eliminated_polynomial(flow) -> Polynomial:
    """p(Y), Y = a2^2, from (48)-(49): a1^2 = F1^2 / D(Y) put into (49), times D(Y)^2."""
    h1, h2 = flow.c1 / 2, flow.c2 / 2
    y = Polynomial([0.0, 1.0])
    d = (flow.sigma1 + flow.alpha * y) ** 2 + h1 ** 2
    e = (flow.sigma2 + flow.gamma * y) * d + flow.beta * flow.F1 ** 2
    return y * (e ** 2 + h2 ** 2 * d ** 2) - flow.F2 ** 2 * d ** 2


def relative_value(poly: Polynomial, y: float) -> float:
    """|poly(y)| relative to the sum of the magnitudes of its terms at y."""
    c = poly.coef
    return abs(poly(y)) / np.sum(np.abs(c) * abs(y) ** np.arange(c.size))


def duffing_folds(gamma, F, h):
    """Folds (sigma, Y) of Y ((sigma + gamma Y)^2 + h^2) = F^2 for fixed F, in closed form.

    With s = sigma + gamma Y, a double root also satisfies s^2 + h^2 + 2 gamma Y s = 0,
    so Y = -(s^2 + h^2) / (2 gamma s) and then (s^2 + h^2)^2 + 2 gamma F^2 s = 0.
    """
    coeffs = [1.0, 0.0, 2 * h * h, 2 * gamma * F * F, h ** 4]     # s^4 + 2h^2 s^2 + 2 gamma F^2 s + h^4
    out = []
    for s in np.roots(coeffs):
        if abs(s.imag) > 1e-12 * abs(s):
            continue
        s = s.real
        y = -(s * s + h * h) / (2 * gamma * s)
        if y > 0:
            out.append((s - gamma * y, y))
    return sorted(out)


def duffing_folds_in_forcing(gamma, sigma, h):
    """Folds (F, Y) of the same response for fixed sigma: Y from the double-root
    condition 3 gamma^2 Y^2 + 4 sigma gamma Y + sigma^2 + h^2 = 0, then F^2 = Y (...)."""
    disc = 16 * sigma ** 2 * gamma ** 2 - 12 * gamma ** 2 * (sigma ** 2 + h ** 2)
    ys = [(-4 * sigma * gamma + sign * np.sqrt(disc)) / (6 * gamma ** 2) for sign in (-1, 1)]
    return sorted((np.sqrt(y * ((sigma + gamma * y) ** 2 + h ** 2)), y) for y in ys if y > 0)


@pytest.fixture(scope="module", params=SETS)
def coef(request):
    return request.param


#: sigma1 values of the Fig. 4 sweep used below: every coefficient set has its folds
#: (and at least one Hopf point) in this range.
FIG4_VALUES = np.linspace(-0.05, 0.15, 801)


@pytest.fixture(scope="module")
def fig4_sweep(coef):
    return sw.sweep(FIG4, coef, "sigma1", FIG4_VALUES)


# --------------------------------------------------------------------------- alignment unit tests

def test_align_finds_the_pair_that_vanished():
    # roots 1.00 and 1.02 meet between the two lists, the others move a little
    r = np.array([[0, 0.0], [0, 1.0], [0, 1.02], [0, 2.0]])
    s = np.array([[0, 0.01], [0, 2.01]])
    matches, pr, ps, sr, ss, _, _ = branches.align(r, s)
    assert matches == [(0, 0), (3, 1)] and pr == [1] and ps == [] and sr == [] and ss == []


def test_align_pair_vanishing_and_another_appearing():
    r = np.array([[0, 0.0], [0, 0.50], [0, 0.51], [0, 2.0]])
    s = np.array([[0, 0.0], [0, 2.0], [0, 3.00], [0, 3.01]])
    matches, pr, ps, sr, ss, _, _ = branches.align(r, s)
    assert matches == [(0, 0), (3, 1)] and pr == [1] and ps == [2]


def test_align_a_lone_root_born_at_a_root_that_goes_on_is_a_branch_point():
    # a pitchfork whose mirror image is not listed: the parent (a2 = 0) goes on, the child
    # (a2 ~ sqrt) starts next to it; both directions, and a lone end far from any root is not one
    r = np.array([[0.50, 0.0], [0.9, 1.0]])
    s = np.array([[0.51, 0.0], [0.50, 0.05], [0.9, 1.01]])
    matches, pr, ps, sr, ss, br, bs = branches.align(r, s)
    assert matches == [(0, 0), (1, 2)] and bs == [(0, 1)] and not (pr or ps or sr or ss or br)
    matches, pr, ps, sr, ss, br, bs = branches.align(s, r)
    assert matches == [(0, 0), (2, 1)] and br == [(0, 1)] and not (pr or ps or sr or ss or bs)


def test_a_row_next_to_a_branch_point_holds_no_merged_double_root():
    """Counts 1, 1, 2, 2 (a lone root born): no fold on a grid value, whatever the parity;
    counts 3, 2, 1 (a fold on the middle value): its root nearest singular is listed twice."""
    from types import SimpleNamespace
    def states(count):
        n = len(count)
        ev = np.full((n, 3, 4), -1.0 + 0j)
        ev[:, 1, 0] = -1e-9
        a = np.where(np.arange(3)[None] < np.array(count)[:, None], 0.1, np.nan)
        return SimpleNamespace(count=np.array(count), eigenvalues=ev, a1=a, a2=a)
    assert not branches.merged_double_roots(states([1, 1, 2, 2])).any()
    assert np.flatnonzero(branches.merged_double_roots(states([3, 2, 1])).any(axis=1)).tolist() == [1]


def test_connect_flags_a_swap_hidden_by_equal_counts():
    # slots 0..2 on a smooth grid; between rows 5 and 6 the pair (1, 2) vanishes and
    # a new pair appears above: equal counts, but slot-by-slot matching would jump.
    n = 12
    base = np.linspace(0, 0.011, n)
    a2 = np.full((n, 3), np.nan)
    a2[:, 0] = base
    a2[:6, 1] = 0.5 + base[:6]
    a2[:6, 2] = 0.52 - base[:6]
    a2[6:, 1] = 3.0 + base[6:]
    a2[6:, 2] = 3.05 - base[6:]
    a1 = np.where(np.isfinite(a2), 1.0, np.nan)
    con = branches.connect(a1, a2)
    assert sorted(con.pairs) == [(5, 0, 1, 2), (5, 1, 1, 2)]
    assert con.next_slot[5].tolist() == [0, -1, -1]


# --------------------------------------------------------------------------- Duffing: exact answers

def duffing_params(f2=0.0015, c2=0.003, sigma2=0.0):
    # rx = 0 switches the z-mode off (F1 = 0, a1 = 0): mode 2 is then the Duffing response
    return Params(w=0.23, f2=f2, c2=c2, c1=0.002, rx=0.0).replace(sigma2=sigma2)


def test_duffing_connection_on_synthetic_roots(coef):
    """connect/label_branches on roots from numpy.roots alone (no pendres solver)."""
    flow = SlowFlow.from_params(duffing_params(), coef)
    gamma, F, h = float(flow.gamma), float(flow.F2), float(flow.c2) / 2
    folds = duffing_folds(gamma, F, h)
    assert len(folds) == 2, "these parameters have a hysteresis loop"
    lo, hi = folds[0][0], folds[1][0]
    values = np.linspace(lo - 2 * (hi - lo), hi + 2 * (hi - lo), 601)
    a2 = np.full((values.size, 3), np.nan)
    for i, s in enumerate(values):
        r = np.roots([gamma ** 2, 2 * s * gamma, s * s + h * h, -F * F])
        y = np.sort(r[np.abs(r.imag) <= 1e-9 * np.abs(r)].real)
        a2[i, :y.size] = np.sqrt(y)
    a1 = np.where(np.isfinite(a2), 0.0, np.nan)
    con = branches.connect(a1, a2)
    present = np.isfinite(a2)
    label = branches.label_branches(present, con)
    assert len(con.pairs) == 2 and not con.singles
    for (i, side, k, k2), (sigma_exact, _) in zip(sorted(con.pairs, key=lambda p: p[0]), folds):
        assert values[i] <= sigma_exact <= values[i + 1]
        assert k2 == k + 1
    assert label.max() + 1 == 3          # lower, middle and upper branch


def _duffing_f2_folds(coef):
    """Scene and exact folds (f2, Y) in f2 of the Duffing response (mode 2, rx = 0)."""
    flow = SlowFlow.from_params(duffing_params(), coef)
    gamma, h = float(flow.gamma), float(flow.c2) / 2
    sigma2 = -0.03 * np.sign(gamma)      # on the side where the response bends: bistable
    params = duffing_params(sigma2=sigma2)
    # F2 is proportional to f2 (for fixed w, sigma2): F2 per unit f2 from the flow
    per_f2 = float(SlowFlow.from_params(params.replace(f2=1.0), coef).F2)
    exact = [(F / per_f2, y) for F, y in duffing_folds_in_forcing(gamma, sigma2, h)]
    return params, exact


def test_duffing_folds_refined_to_the_closed_form(coef):
    params, exact = _duffing_f2_folds(coef)
    assert len(exact) == 2
    lo, hi = exact[0][0], exact[1][0]
    values = np.linspace(max(lo - (hi - lo), 0.0), hi + (hi - lo), 301)
    result = sw.sweep(params, coef, "f2", values)
    got = sorted((f.value, f.a2 ** 2) for f in result.folds)
    assert len(got) == 2 and all(f.converged for f in result.folds)
    for (v, y), (v_ref, y_ref) in zip(got, exact):
        # Newton on (f, det J) is regular at a fold: the fold value to rounding level
        # relative to the sweep's range, Y to 1e-7 relative
        assert abs(v - v_ref) <= 1e-12 * np.ptp(values)
        assert abs(y - y_ref) <= 1e-7 * y_ref
    # one S-shaped curve: lower branch -> fold -> middle -> fold -> upper
    assert len(result.curves()) == 1 and result.n_branches == 3


def test_duffing_folds_on_grid_values(coef):
    """Grid values exactly at the folds, where the solver may list the double root
    once, twice or not at all: still two folds, one curve, no lone ends."""
    params, exact = _duffing_f2_folds(coef)
    lo, hi = exact[0][0], exact[1][0]
    step = (hi - lo) / 40
    below = min(30, int(0.9 * lo / step))            # keep f2 > 0
    values = lo + step * np.arange(-below, 71)       # lo and hi (up to rounding) are grid values
    result = sw.sweep(params, coef, "f2", values)
    got = sorted(f.value for f in result.folds)
    assert len(got) == 2 and all(f.converged for f in result.folds)
    np.testing.assert_allclose(got, [lo, hi], rtol=0, atol=1e-12 * np.ptp(values))
    assert len(result.curves()) == 1 and not result.ends


# --------------------------------------------------------------------------- two-mode sweep

def test_sweep_roots_equal_single_point_solver(fig4_sweep, coef):
    s = fig4_sweep
    for i in range(0, s.values.size, 9):
        one = single_point(FIG4, coef, "sigma1", s.values[i])
        n = int(one.count)
        assert int(s.states.count[i]) == n
        for name in ("a1", "a2", "theta1", "theta2"):
            np.testing.assert_allclose(np.asarray(getattr(s.states, name))[i, :n],
                                       getattr(one, name)[:n], rtol=1e-9, atol=1e-12)
        assert np.array_equal(np.asarray(s.states.stable)[i, :n], one.stable[:n])


def test_branches_are_continuous(fig4_sweep, coef):
    """Every connected step (i, k) -> (i + 1, k') is a piece of one curve.

    Check: at the middle value the single-point solver has a root near the mean of
    the two ends, nearer than any other root. For a smooth branch the mid root is
    off the chord mean by ~ dp^2 |a''| / 8, much less than the step |a'| dp; next
    to a fold (a ~ sqrt(dp)) at most 0.21 of the step. So 0.3 of the step plus a
    rounding floor is the tolerance; a step joining two different branches fails.
    """
    s = fig4_sweep
    a1, a2 = np.asarray(s.states.a1), np.asarray(s.states.a2)
    s1, s2 = branches.amplitude_scales(a1, a2)
    x = np.stack([a1 / s1, a2 / s2], -1)
    # the solver at every middle value at once (one call; no sweep machinery)
    mids = steady.solve(SlowFlow.from_params(FIG4, coef, sigma1=0.5 * (s.values[1:] + s.values[:-1])))
    checked = 0
    for i in range(s.values.size - 1):
        mid = mids.take(i)
        xm = np.stack([mid.a1 / s1, mid.a2 / s2], -1)[: int(mid.count)]
        for k in np.flatnonzero(s.branch[i] >= 0):
            k2 = np.flatnonzero(s.branch[i + 1] == s.branch[i, k])
            if k2.size == 0:
                continue
            p, q = x[i, k], x[i + 1, k2[0]]
            d = np.linalg.norm(xm - 0.5 * (p + q), axis=1)
            step = np.linalg.norm(q - p)
            assert d.min() <= 0.3 * step + 1e-9, (i, k)
            checked += 1
    assert checked >= s.values.size - 1


def test_folds_are_double_roots_where_det_j_changes_sign(fig4_sweep, coef):
    s = fig4_sweep
    assert s.folds, "the Fig. 4 parameters have folds"
    dv = abs(s.values[1] - s.values[0])
    for fold in s.folds:
        i = fold.interval
        assert min(s.values[i], s.values[i + 1]) <= fold.value <= max(s.values[i], s.values[i + 1])
        assert fold.converged and fold.residual < 1e-15
        # det J has opposite signs on the two branches that meet
        exists = i + 1 if (fold.side > 0) == (s.values[-1] > s.values[0]) else i
        flow = SlowFlow.from_params(FIG4.replace(sigma1=float(s.values[exists])), coef)
        dets = []
        for b in fold.branches:
            k = np.flatnonzero(s.branch[exists] == b)[0]
            u = to_cartesian(np.array([s.states.a1[exists, k], s.states.theta1[exists, k],
                                       s.states.a2[exists, k], s.states.theta2[exists, k]]))
            dets.append(np.linalg.det(jacobian_cartesian(u, flow)))
        assert dets[0] * dets[1] < 0
        # p(Y*) = p'(Y*) = 0 at the fold: relative to the size of their terms, p to
        # 1e-12 and p' to 1e-7 (p' is a difference of large terms at a double root)
        flow = SlowFlow.from_params(FIG4.replace(sigma1=fold.value), coef)
        p = eliminated_polynomial(flow)
        y = fold.a2 ** 2
        assert relative_value(p, y) <= 1e-12
        assert relative_value(p.deriv(), y) <= 1e-7
        # the number of states changes by two across it (a quarter of the grid step
        # away, so that the solver resolves the two roots of the pair: a flat fold
        # separates them only like sqrt(distance))
        eps = 0.25 * dv
        n_in = int(single_point(FIG4, coef, "sigma1", fold.value + fold.side * eps).count)
        n_out = int(single_point(FIG4, coef, "sigma1", fold.value - fold.side * eps).count)
        assert n_in == n_out + 2


def test_hopf_changes_are_complex_pairs(fig4_sweep, coef):
    s = fig4_sweep
    hopf = [c for c in s.changes if c.kind == "hopf"]
    assert hopf, "the Fig. 4 parameters have Hopf points"
    dv = abs(s.values[1] - s.values[0])
    for c in hopf:
        assert c.refined
        sides = []
        for sign in (-1, 1):
            one = single_point(FIG4, coef, "sigma1", c.value + sign * 1e-5 * dv)
            k = np.argmin(np.hypot(one.a1[: one.count] - c.a1, one.a2[: one.count] - c.a2))
            lam = one.eigenvalues[k, 0]              # largest real part
            assert abs(lam.imag) > 1e3 * abs(lam.real)   # a complex pair at the imaginary axis
            sides.append(bool(one.stable[k]))
        assert sides == [c.stable_before, c.stable_after] and sides[0] != sides[1]


def test_stability_changes_only_where_reported(fig4_sweep):
    s = fig4_sweep
    arrays = s.branch_arrays()
    st = arrays["stable"]
    present = np.isfinite(arrays["a1"])
    reported = {c.branch for c in s.changes if c.kind != "fold"}
    for b in range(s.n_branches):
        idx = np.flatnonzero(present[:, b])
        flips = np.count_nonzero(st[idx[1:], b] != st[idx[:-1], b])
        assert flips == sum(1 for c in s.changes if c.kind != "fold" and c.branch == b)
        assert (flips > 0) == (b in reported)


def test_descending_values_give_the_same_folds(coef):
    values = FIG4_VALUES[::4]
    up = sw.sweep(FIG4, coef, "sigma1", values)
    down = sw.sweep(FIG4, coef, "sigma1", values[::-1])
    np.testing.assert_allclose(sorted(f.value for f in up.folds),
                               sorted(f.value for f in down.folds), rtol=0, atol=1e-12)
    assert sorted(f.side for f in up.folds) == sorted(f.side for f in down.folds)
    assert len(up.curves()) == len(down.curves())


def test_polylines_pass_through_every_root_and_fold(fig4_sweep):
    """Each polyline is a path: consecutive points are neighbouring grid values of one
    branch, or one of them is a fold; together they hold every root and every fold."""
    s = fig4_sweep
    lines = s.polylines()
    index = {v: i for i, v in enumerate(s.values.tolist())}
    fold_points = {(f.value, f.a2) for f in s.folds}
    seen = set()
    for v, a1, a2, st in lines:
        for j in range(v.size - 1):
            here, there = (v[j], a2[j]), (v[j + 1], a2[j + 1])
            if here in fold_points or there in fold_points:
                continue
            assert abs(index[v[j]] - index[v[j + 1]]) == 1
        seen |= set(zip(v.tolist(), a2.tolist()))
    roots = {(s.values[i], s.states.a2[i, k]) for i, k in zip(*np.nonzero(s.branch >= 0))}
    assert roots | fold_points == seen


def test_family_members_equal_separate_sweeps(coef):
    params = Params(w=0.23, f2=0.004, c1=0.004, rx=0.004, c2=0.005).replace(sigma1=-0.01, sigma2=-0.04)
    values = np.linspace(-0.1, 0.0, 101)
    fam = sw.family_sweep(params, coef, "sigma2", values, "c2", [0.005, 0.02])
    assert [s.fixed for s in fam.sweeps] == [{"c2": 0.005}, {"c2": 0.02}]
    for v, member in zip(fam.values, fam.sweeps):
        alone = sw.sweep(params.replace(c2=v), coef, "sigma2", values)
        np.testing.assert_array_equal(member.states.a2, alone.states.a2)
        assert [f.value for f in member.folds] == [f.value for f in alone.folds]


# --------------------------------------------------------------------------- maps

def test_map_counts_equal_point_by_point(coef):
    xs = np.linspace(-0.05, 0.05, 9)
    ys = np.linspace(-0.08, 0.02, 7)
    done = []
    m = sw.count_map(FIG4, coef, "sigma1", xs, "sigma2", ys, block=9, progress=done.append)
    assert sum(done) == xs.size * ys.size and len(done) == ys.size   # one row per block here
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            one = steady.solve(SlowFlow.from_params(FIG4.replace(sigma1=x, sigma2=y), coef))
            assert m.count[j, i] == int(one.count)
            assert m.stable[j, i] == int(np.count_nonzero(one.stable))
    assert m.count.max() > m.count.min()   # the grid spans multistability


# --------------------------------------------------------------------------- refusals

@pytest.mark.parametrize("name", sorted(primary.IGNORED))
def test_parameters_the_slow_flow_ignores_are_refused(name):
    with pytest.raises(SceneError) as info:
        sw.sweep(FIG4, SETS[0], name, np.linspace(0.1, 1.0, 5))
    msg = str(info.value)
    assert "\n" not in msg and repr(name) in msg
    assert msg.startswith(f"sweep.parameter: got '{name}'")
    assert f"the steady states do not depend on {name}" in msg


def test_unknown_parameter_and_same_axes_refused():
    with pytest.raises(SceneError, match="sweep.parameter"):
        sw.check_parameter("sigma3")
    with pytest.raises(SceneError, match="map.y.parameter"):
        sw.count_map(FIG4, SETS[0], "sigma1", [0, 1e-3], "sigma1", [0, 1e-3])
    with pytest.raises(SceneError, match="sweep.family"):
        sw.family_sweep(FIG4, SETS[0], "sigma1", [0, 1e-3], "sigma1", [0.0])


def test_values_must_be_monotonic():
    with pytest.raises(SceneError, match="monotonic"):
        sw.sweep(FIG4, SETS[0], "sigma1", [0.0, 0.01, 0.005])


def test_resolve_axis_defaults_and_checks():
    from pendres.params import Axis
    scene_axis = Axis("sigma1", -0.05, 0.05, 11)
    a = axes.resolve_axis(scene_axis, None, None, 0.02, None)
    assert (a.parameter, a.start, a.stop, a.num) == ("sigma1", -0.05, 0.02, 11)
    with pytest.raises(SceneError, match=r"--from: got nothing .*sweep is for sigma1"):
        axes.resolve_axis(scene_axis, "sigma2", None, 0.02, 11)
    with pytest.raises(SceneError, match=r"sweep.from: got -0.01, expected c2 >= 0"):
        axes.resolve_axis(None, "c2", -0.01, 0.02, 11, params=FIG4)
    assert axes.parse_family("c2=0.001, 0.002") == ("c2", (0.001, 0.002))
    for bad in ("c2", "c2=a,b", "c2=nan", "p1=1,2"):
        with pytest.raises(SceneError, match="--family"):
            axes.parse_family(bad)


# --------------------------------------------------------------------------- serialisation

def test_json_record_round_trip(fig4_sweep):
    s = fig4_sweep
    rec = json.loads(json.dumps(records.record(s)))
    assert rec["parameter"] == "sigma1" and len(rec["points"]) == s.values.size
    for i in (0, 77, 200, 400, 800):
        pt = rec["points"][i]
        assert pt["value"] == s.values[i]
        n = int(s.states.count[i])
        assert [r["a2"] for r in pt["roots"]] == s.states.a2[i, :n].tolist()
        assert [r["stable"] for r in pt["roots"]] == s.states.stable[i, :n].tolist()
    assert [f["value"] for f in rec["folds"]] == [f.value for f in s.folds]
    assert {c["kind"] for c in rec["stability_changes"]} <= set(folds.CHANGE_KINDS)


def test_hdf5_round_trip_with_xarray(tmp_path, fig4_sweep, coef):
    xr = pytest.importorskip("xarray")
    s = fig4_sweep
    path = tmp_path / "sweep.h5"
    io_hdf5.write(path, s)
    arrays = s.branch_arrays()
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["sigma1"].values, s.values)
        assert ds["a1"].dims == ("sigma1", "branch")
        np.testing.assert_array_equal(ds["a1"].values, arrays["a1"])
        np.testing.assert_array_equal(ds["stable"].values.astype(bool), arrays["stable"])
        np.testing.assert_array_equal(ds["fold_sigma1"].values, [f.value for f in s.folds])
        np.testing.assert_array_equal(ds["count"].values, s.states.count)
        assert ds.attrs["sweep_parameter"] == "sigma1"


def test_hdf5_family_and_map_round_trip(tmp_path, coef):
    xr = pytest.importorskip("xarray")
    values = np.linspace(-0.05, 0.05, 51)
    fam = sw.family_sweep(FIG4, coef, "sigma1", values, "c2", [0.003, 0.006])
    io_hdf5.write(tmp_path / "fam.h5", fam)
    with xr.open_dataset(tmp_path / "fam.h5", engine="h5netcdf") as ds:
        assert ds["a2"].dims == ("c2", "sigma1", "branch")
        np.testing.assert_array_equal(ds["c2"].values, [0.003, 0.006])
        for j, member in enumerate(fam.sweeps):
            b = member.n_branches
            np.testing.assert_array_equal(ds["a2"].values[j, :, :b], member.branch_arrays()["a2"])
            assert np.all(np.isnan(ds["a2"].values[j, :, b:]))
    m = sw.count_map(FIG4, coef, "sigma1", values[::10], "c2", [0.002, 0.004, 0.008])
    io_hdf5.write(tmp_path / "map.h5", m)
    with xr.open_dataset(tmp_path / "map.h5", engine="h5netcdf") as ds:
        assert ds["count"].dims == ("c2", "sigma1")
        np.testing.assert_array_equal(ds["count"].values, m.count)
        np.testing.assert_array_equal(ds["n_stable"].values, m.stable)


#: a short range of every parameter the steady states depend on, around FIG4
RANGES = {"w": (0.2, 0.3), "c1": (0.001, 0.004), "c2": (0.001, 0.006), "f2": (0.0005, 0.003),
          "p2": (0.18, 0.24), "rx": (0.001, 0.004), "px": (0.95, 1.05),
          "sigma1": (-0.05, 0.05), "sigma2": (-0.06, 0.0)}


def test_every_steady_parameter_is_covered():
    assert set(RANGES) == set(primary.PARAMETERS)


@pytest.mark.parametrize("name", sorted(RANGES))
def test_any_parameter_sweep_matches_single_points(name):
    """The array overrides of a sweep mean the same as Params.replace for one value."""
    coef = SETS[0]
    values = np.linspace(*RANGES[name], 23)
    s = sw.sweep(FIG4, coef, name, values)
    for i in (0, 7, 22):
        one = single_point(FIG4, coef, name, values[i])
        n = int(one.count)
        assert int(s.states.count[i]) == n
        np.testing.assert_allclose(s.states.a2[i, :n], one.a2[:n], rtol=1e-9)
        np.testing.assert_allclose(s.states.a1[i, :n], one.a1[:n], rtol=1e-9)
