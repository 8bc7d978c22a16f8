"""verify --exact: the exact states (tori of (13)-(14)) judged by the full equations, and the
precision of what the judge measures on them.

References, all independent of pendres's measurement:

* scipy DOP853 (rtol 1e-10 started on the torus, as in the tests of pendres.torus; rtol
  1e-11 for the steady state started from its first-order reconstruction) of conftest's
  NumPy right-hand side, sampled on its dense output: amplitudes at px and p2 by numpy's
  least squares on the lattice |k1| <= 3, |k2| <= 12 over a long window (as
  tests/test_torus_hb.py), extrema as the largest and smallest samples every 0.01, refined
  by a parabola;
* the extrema of a trigonometric polynomial on the torus by brute force on a dense grid.
"""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

from pendres import io_hdf5
from pendres.attractor import Attractor, measure
from pendres.config import load_scene
from pendres.models import get
from pendres.trigpoly import extrema
from pendres.verify import EXACT_TOL, VERDICTS, exact_predictions, exact_verdict, passed, verify

from conftest import ROOT

FIG4 = ROOT / "configs" / "fig4.yaml"


def test_trigpoly_extrema_against_a_dense_grid():
    """A random polynomial on the lattice of a large swing (|k1| <= 3, |k2| <= 12): the
    refined extrema against a 1500 x 1500 grid (grid error ~ x'' h^2 / 8, h = 2 pi / 1500:
    below 1e-4 of the amplitude at the highest harmonic used)."""
    rng = np.random.default_rng(3)
    K = np.array([(m, n) for m in range(4) for n in range(-12, 13)], float)
    A = rng.normal(size=len(K)) * np.exp(1j * rng.uniform(0, 2 * np.pi, len(K))) \
        * np.exp(-0.6 * np.abs(K).sum(1))
    lo, hi = extrema(K, A)
    th = 2 * np.pi * np.arange(1500) / 1500
    grid = np.real((A[:, None] * np.exp(1j * np.outer(K[:, 0], th))).T @ np.exp(1j * np.outer(K[:, 1], th)))
    scale = np.abs(A).sum()
    assert grid.max() <= hi + 1e-12 * scale and hi - grid.max() < 1e-4 * scale
    assert grid.min() >= lo - 1e-12 * scale and grid.min() - lo < 1e-4 * scale


def _measured(**values):
    unc = {k[:-4]: v for k, v in values.items() if k.endswith("_unc")}
    vals = {k: v for k, v in values.items() if not k.endswith("_unc")}
    return Attractor(kind="steady", t_end=1.0, reason="", stats={}, uncertainty=unc, **vals)


def test_exact_verdicts_rest_on_the_uncertainty():
    pred = {"a1": 0.03, "a2": 1.2, "z_min": -0.08, "z_max": 0.1, "phi_min": -1.25, "phi_max": 1.25,
            "truncation": 1e-9}
    base = dict(a1=0.03, a2=1.2, z_min=-0.08, z_max=0.1, phi_min=-1.25, phi_max=1.25,
                a1_unc=1e-7, a2_unc=1e-7, z_min_unc=1e-7, z_max_unc=1e-7, phi_min_unc=1e-7,
                phi_max_unc=1e-7)
    assert exact_verdict(pred, _measured(**base))[0] == "confirmed"
    # z_max off by 2e-3 of z's scale 0.1: moved at tol 1e-3 with a small uncertainty ...
    v, err, unc = exact_verdict(pred, _measured(**{**base, "z_max": 0.1002}))
    assert v == "moved" and err == pytest.approx(2e-3)
    # ... undecided when the uncertainty reaches across the tolerance
    assert exact_verdict(pred, _measured(**{**base, "z_max": 0.1002, "z_max_unc": 1.5e-4}))[0] == "undecided"
    modulated = Attractor(kind="modulated", t_end=1.0, reason="", stats={})
    assert exact_verdict(pred, modulated)[0] == "modulated"


@pytest.fixture(scope="module")
def fig4_exact():
    """Fig. 4 at sigma1 = 0.03: three slow-flow states, three exact tori (small stable,
    large unstable, large stable), all started (all_roots)."""
    from pendres.torus import exact_states
    sc = load_scene(FIG4, ["params.sigma1=0.03"])
    ex = exact_states(sc.params, sc.model)
    result = verify(sc.params, sc.coefficients, starts=0, all_roots=True, solver=sc.solver,
                    model=sc.model, exact=ex)
    return sc, ex, result


def _reference_on(params, y0, t_end, rhs, rtol, window):
    """DOP853 from y0 to t_end: lattice amplitudes at px (z), p2 (phi) and the extrema of
    z and phi over the last ``window`` (samples every 0.01, parabola-refined)."""
    from scipy.integrate import solve_ivp
    sol = solve_ivp(rhs(params), (0.0, t_end), y0, method="DOP853", rtol=rtol, atol=1e-13,
                    dense_output=True)
    assert sol.success
    t = np.arange(t_end - window, t_end, 0.01)
    y = sol.sol(t)
    px, p2 = params.px, params.p2
    ks = [(a, b) for a in range(0, 4) for b in range(-12, 13) if (a, b) > (0, 0) or (a == 0 and b > 0)]
    tf = t[::20]                              # the fit on every 20th sample (0.2 apart)
    cols = [np.ones_like(tf)]
    for a, b in ks:
        cols += [np.cos((a * px + b * p2) * tf), np.sin((a * px + b * p2) * tf)]
    A = np.stack(cols, axis=1)
    out = {}
    for c, name, k in ((0, "a1", (1, 0)), (2, "a2", (0, 1))):
        coef = np.linalg.lstsq(A, y[c][::20], rcond=None)[0]
        j = 1 + 2 * ks.index(k)
        out[name] = float(np.hypot(coef[j], coef[j + 1]))
    for c, name in ((0, "z"), (2, "phi")):
        out[f"{name}_min"], out[f"{name}_max"] = -_vertex(-y[c]), _vertex(y[c])
    return out


def _vertex(x):
    """The largest sample refined by the parabola through it and its neighbours (error
    O(h^3) for samples h apart, instead of x'' h^2 / 8)."""
    i = int(np.clip(np.argmax(x), 1, x.size - 2))
    a, b, c = x[i - 1], x[i], x[i + 1]
    d = 0.5 * (a - c) / (a - 2 * b + c)
    return float(b - 0.25 * (a - c) * d)


@pytest.mark.slow
def test_large_stable_exact_state_is_confirmed_against_dop853(fig4_exact, reference_rhs):
    """The stable large-swing torus (a2 ~ 1.23 rad) started on itself: confirmed at 0.1 %,
    and what the judge measured agrees with an independent DOP853 run (rtol 1e-10) from
    the same initial state within the reported uncertainty (extrema: the reference's over
    a window three times as long as the measurement's, sampled every 0.01)."""
    sc, ex, result = fig4_exact
    large = [e for e in result.exact if e["stable"] and e["a2"] > 1.2]
    assert len(large) == 1
    e = large[0]
    m = e["measured"]
    assert e["verdict"] == "confirmed", (e["error"], e["error_unc"], m.reason)
    assert e["error"] + e["error_unc"] <= EXACT_TOL
    torus = ex.tori[[r["source"] for r in ex.rows()].index(e["source"])]
    y0 = torus.state([0.0])[:, 0]
    assert np.allclose([e["initial"][k] for k in ("z", "zdot", "phi", "phidot")], y0, rtol=0, atol=1e-15)
    period = 2 * math.pi / min(sc.params.px, sc.params.p2)
    ref = _reference_on(sc.params, y0, m.t_end, reference_rhs, 1e-10, 60 * period)
    for k in ("a1", "a2", "z_min", "z_max", "phi_min", "phi_max"):
        # the reference's own error (rtol 1e-10, refined samples every 0.01) is below 1e-7
        assert abs(getattr(m, k) - ref[k]) <= m.unc(k) + 1e-7, (k, getattr(m, k), ref[k], m.unc(k))
        assert abs(e[k] - ref[k]) <= 1e-3 * max(abs(ref[k]), 1e-2), (k, e[k], ref[k])


@pytest.mark.slow
def test_unstable_exact_state_is_judged_like_an_unstable_slow_flow_state(fig4_exact, tmp_path):
    """The large unstable torus: started only with all_roots, given a verdict of the one
    vocabulary, never deciding the exit code, exactly as the unstable slow-flow state; the
    record and the HDF5 file carry the exact states with units and long names."""
    sc, ex, result = fig4_exact
    unstable = [e for e in result.exact if not e["stable"]]
    slow_unstable = [s for s in result.states if not s["stable"]]
    assert len(unstable) == 1 and len(slow_unstable) == 1
    assert unstable[0]["verdict"] in VERDICTS and slow_unstable[0]["verdict"] in VERDICTS
    assert len(exact_predictions(ex, all_roots=False)) == len(result.exact) - 1
    # neither counts: flipping their verdicts changes nothing of ok or of counting
    flipped = [{**p, "verdict": "moved"} if not p["stable"] else p
               for p in result.states + result.exact]
    assert passed(flipped) == passed(result.states + result.exact) == result.ok
    stable = [p for p in result.states + result.cycles + result.exact if p["stable"] and p["valid"]]
    assert sum(result.counting.values()) == len(stable)
    assert sum(result.counts.values()) == len(result.states) + len(result.cycles) + len(result.exact)
    rec = result.record()
    assert rec["exact"]["tol"] == EXACT_TOL
    assert {"source", "a1", "a2", "z_max", "stable", "leading_exponent", "verdict", "error",
            "error_unc", "initial", "measured"} <= set(rec["exact"]["states"][0])
    out = tmp_path / "v.h5"
    io_hdf5.write(out, result, sc)
    from test_files_cf import check_file
    check_file(out)
    with h5py.File(out, "r") as f:
        names = f["exact_verdict"].attrs["flag_meanings"]
        names = names.decode() if isinstance(names, bytes) else names
        assert [names.split()[k] for k in f["exact_verdict"][()]] == [x["verdict"] for x in result.exact]
        assert f["exact_measured_z_max_unc"].shape == (len(result.exact),)
        assert f.attrs["exact_tol"] == EXACT_TOL


@pytest.mark.slow
def test_steady_extrema_uncertainty_covers_a_long_reference(reference_rhs):
    """A steady two-tone response (Fig. 4, sigma1 = -0.03, started from its first-order
    reconstruction): each extremum and amplitude of the measurement is within its reported
    uncertainty of a DOP853 reference (rtol 1e-11) run 4000 time units longer, its extrema
    over its last 4000 time units (the reference's own gap to the motion's extremum over so
    long a window is far below the uncertainties)."""
    sc = load_scene(FIG4, ["params.sigma1=-0.03"])
    model = get(sc.model)
    st = model.solve(model.flow(sc.params, sc.coefficients))
    k = next(i for i in range(int(st.count)) if st.stable[i] and st.valid[i])
    y0 = np.array(model.reconstruct(sc.params, st.cartesian[k], 0.0))
    m = measure(sc.params, y0, solver=sc.solver)
    assert m.kind == "steady", m.reason
    ref = _reference_on(sc.params, y0, m.t_end + 4000.0, reference_rhs, 1e-11, 4000.0)
    for key in ("a1", "a2", "z_min", "z_max", "phi_min", "phi_max"):
        assert abs(getattr(m, key) - ref[key]) <= m.unc(key) + 1e-7, (key, getattr(m, key), ref[key], m.unc(key))
    # amplitudes to the 0.05 % target; the extrema carry the free vibration still decaying in
    # the window (the fit's largest residual, ~1.6e-3 of z here), which the torus's do not
    assert max(m.unc("a1") / m.a1, m.unc("a2") / m.a2) <= 5e-4
    assert max(m.unc(k) / abs(ref[k]) for k in ("z_min", "z_max", "phi_min", "phi_max")) <= 3e-3


@pytest.mark.slow
def test_sweep_verify_exact_judges_the_exact_branches(tmp_path):
    """sweep --verify --exact on a short range of Fig. 4 (sigma1 0.03 .. 0.032): at the
    verified value the stable exact states (the small one and the large swing) are started on
    their tori and confirmed; JSON and HDF5 carry them (units, long names)."""
    import json

    from click.testing import CliRunner

    from pendres.cli.main import cli
    out = tmp_path / "s.h5"
    r = CliRunner().invoke(cli, ["sweep", "sigma1", str(FIG4), "--from", "0.03", "--to", "0.032",
                                 "--num", "5", "--no-cycles", "--exact", "--verify", "--verify-num", "1",
                                 "--jobs", "1", "--format", "json", "-q", "-o", str(out)])
    assert r.exit_code in (0, 1), r.output
    v = json.loads(r.output)["verify"]
    exact = v["points"][0]["exact"]
    assert v["exact_tol"] == EXACT_TOL
    large = [e for e in exact if e["a2"] > 1.2]
    assert len(large) == 1 and large[0]["stable"] and abs(large[0]["value"] - 0.03) < 1e-3
    assert all(e["verdict"] == "confirmed" for e in exact), [(e["verdict"], e["error"]) for e in exact]
    assert sum(v["counts"].values()) == len(exact) + sum(len(p["runs"]) for p in v["points"])
    from test_files_cf import check_file
    check_file(out)
    with h5py.File(out, "r") as f:
        assert f["verify/exact_verdict"].shape == (1, len(exact))


def test_verify_exact_refuses_a_third_base_frequency_in_one_line():
    from click.testing import CliRunner

    from pendres.cli.main import cli
    r = CliRunner().invoke(cli, ["verify", str(FIG4), "--set", "params.f1=0.01", "--exact", "-q"])
    assert r.exit_code == 2
    assert r.output.strip().splitlines() == [r.output.strip()] and "params.f1" in r.output
