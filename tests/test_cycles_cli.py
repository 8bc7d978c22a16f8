"""Cycles on the command line: `sweep` (JSON, HDF5, plot) and `steady --cycles`.

The numbers themselves are checked against independent references in test_cycles.py;
here the plumbing: what the records and files hold, and that they agree with the
library called directly and with the sweep's own (bisected) Hopf labels.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from pendres.cli.main import cli

ROOT = Path(__file__).resolve().parent.parent
FIG5 = str(ROOT / "configs" / "fig5.yaml")
CYCLE_KEYS = {"period", "a1_min", "a1_max", "a2_min", "a2_max", "stable", "multipliers"}


def run(*args):
    return CliRunner().invoke(cli, list(args))


@pytest.fixture(scope="module")
def fig5_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("cycles") / "fig5.h5"
    r = run("sweep", FIG5, "--num", "201", "--cycles", "--format", "json", "-q", "-o", str(out))
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout), out


def test_sweep_json_hopf_points_and_cycles(fig5_sweep):
    d, _ = fig5_sweep
    bisected = [c["value"] for c in d["stability_changes"] if c["kind"] == "hopf"]
    assert len(d["hopf"]) == 2
    for h, b in zip(d["hopf"], bisected):
        assert {"value", "a1", "a2", "lyapunov", "kind"} <= set(h)
        assert h["kind"] == "supercritical" and h["lyapunov"] < 0
        # the bisection decides stability with the marginal band |Re lambda| <= 1e-7 max|J|
        # (stability.MARGINAL_RTOL), i.e. to ~1e-9 in sigma2 here
        assert abs(h["value"] - b) < 1e-8
    cycles = d["cycles"]
    assert len(cycles) > 20
    assert all(CYCLE_KEYS | {"branch", "value"} <= set(c) for c in cycles)
    assert all(len(c["multipliers"]) == 4 and abs(c["multipliers"][0][0] - 1) < 1e-8 for c in cycles)
    values = [c["value"] for c in cycles]
    assert min(values) >= d["hopf"][0]["value"] - 1e-12
    (branch,) = d["cycle_branches"]
    kinds = [s["kind"] for s in branch["special"]]
    assert kinds[0] == "hopf" and kinds[-1] == "hopf" and "period-doubling" in kinds
    assert abs(branch["special"][-1]["value"] - d["hopf"][1]["value"]) < 1e-12
    # next to the first Hopf point the cycles are small and stable (supercritical)
    first = cycles[1]
    assert first["stable"] and first["a1_max"] - first["a1_min"] < 0.05


def test_sweep_hdf5_cycles_group(fig5_sweep):
    d, path = fig5_sweep
    with h5py.File(path, "r") as f:
        g = f["cycles"]
        n = len(d["cycles"])
        for name in ("sigma2", "period", "a1_min", "a1_max", "a2_min", "a2_max", "stable", "branch"):
            assert g[name].shape == (n,)
        assert g["multiplier_real"].shape == (n, 4)
        np.testing.assert_allclose(g["period"][()], [c["period"] for c in d["cycles"]], rtol=0, atol=0)
        np.testing.assert_array_equal(g["stable"][()].astype(bool), [c["stable"] for c in d["cycles"]])
        kinds = g["special_kind"].attrs["flag_meanings"].split()
        assert [kinds[k] for k in g["special_kind"][()]] == [
            s["kind"] for s in d["cycle_branches"][0]["special"]]
        np.testing.assert_allclose(f["hopf_lyapunov"][()], [h["lyapunov"] for h in d["hopf"]])
        np.testing.assert_allclose(f["hopf_sigma2"][()], [h["value"] for h in d["hopf"]])
    import xarray as xr
    with xr.open_dataset(path, engine="h5netcdf") as ds:     # the root group still opens
        assert ds["hopf_kind"].size == 2


def test_sweep_no_cycles(tmp_path):
    r = run("sweep", FIG5, "--num", "101", "--format", "json", "-q", "--no-cycles")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert "cycles" not in d and "hopf" not in d


def test_sweep_default_skips_cycles_and_says_so():
    """Cycles are opt-in: the default sweep is --no-cycles, and its summary counts the Hopf
    points (the sweep's own stability changes) and names the option."""
    r = run("sweep", FIG5, "--num", "101", "-q")
    assert r.exit_code == 0, r.output
    (line,) = [s for s in r.stdout.splitlines() if "Hopf points" in s]
    assert line.strip() == "Hopf points: 2; the cycle branches born there were not computed (sweep --cycles)"
    j = run("sweep", FIG5, "--num", "101", "-q", "--format", "json")
    assert json.loads(j.stdout) == json.loads(run("sweep", FIG5, "--num", "101", "-q", "--format", "json",
                                                  "--no-cycles").stdout)


@pytest.mark.slow
def test_sweep_plot_with_cycles(tmp_path):
    out = tmp_path / "fig5.png"
    r = run("sweep", FIG5, "--num", "101", "--cycles", "-q", "--plot", str(out))
    assert r.exit_code == 0, r.output
    assert out.stat().st_size > 10_000
    assert "cycle branches" in r.stdout and "period-doubling" in r.stdout


@pytest.mark.slow
def test_steady_cycles_json_and_text():
    r = run("steady", FIG5, "--set", "params.sigma2=0.004", "--cycles", "--format", "json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["roots"] == []                     # no stable steady state there ...
    (c,) = d["cycles"]                          # ... but one stable modulated response
    assert set(c) == CYCLE_KEYS and c["stable"]
    # the same orbit from the library directly
    from pendres.config import load_scene
    from pendres.cycles.point import at_point
    import dataclasses
    sc = load_scene(FIG5)
    found = at_point(dataclasses.replace(sc, params=sc.params.replace(sigma2=0.004)))
    assert abs(found.orbits[0].period - c["period"]) < 1e-8 * c["period"]
    t = run("steady", FIG5, "--set", "params.sigma2=0.004", "--cycles")
    assert t.exit_code == 0 and "stable periodic orbits of the slow flow" in t.stdout
    plain = run("steady", FIG5, "--set", "params.sigma2=0.004", "--format", "json")
    assert "cycles" not in json.loads(plain.stdout)


def test_cycles_at_a_point_without_a_sweep_are_the_branchs_orbits():
    # Fig. 3's scene has no sweep section: at_point integrates the slow flow from a few
    # starts and seeds a collocation solve with the run that keeps moving. Fig. 5's scene
    # (the same parameters, with a sweep over sigma2) finds its orbits on the cycle branch
    # continued from the Hopf point instead: an independent route to the same stable orbit.
    from pendres.config import load_scene
    from pendres.cycles.point import at_point
    runs = at_point(load_scene(ROOT / "configs" / "fig3.yaml", ("params.sigma2=0.005",)))
    branch = at_point(load_scene(FIG5, ("params.sigma2=0.005",)))
    assert runs.source == "slow-flow runs from a few starts"
    assert branch.source.startswith("cycle branches")
    (i,) = [k for k, o in enumerate(runs.orbits) if o.stable]
    (j,) = [k for k, o in enumerate(branch.orbits) if o.stable]
    # both are Newton solutions of the same collocation equations (one mesh, 24 intervals of
    # degree 4; Newton stops at steps below 1e-11 of the state and of the period): they agree
    # to that, far below the 1e-2 verify judges a cycle at (the 1e-8 allows for 1e3 of
    # conditioning)
    assert (runs.orbits[i].mesh.intervals, runs.orbits[i].mesh.m) == (branch.orbits[j].mesh.intervals,
                                                                      branch.orbits[j].mesh.m)
    assert runs.orbits[i].period == pytest.approx(branch.orbits[j].period, rel=1e-8)
    np.testing.assert_allclose(runs.a_min[i], branch.a_min[j], rtol=0, atol=1e-8)
    np.testing.assert_allclose(runs.a_max[i], branch.a_max[j], rtol=0, atol=1e-8)
