"""`pendres sweep --verify` / `--ode-sweep`: records, HDF5 groups, JSON, plot, bad input.

Verdicts along a sweep are checked against `pendres.verify` run at the same
parameter values (an independent path: it solves the steady states at that
point itself instead of taking them from the sweep's branches).
"""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from pendres import sweeps, verify as vf
from pendres.attractor import CLASSES
from pendres.cli.main import cli
from pendres.config import load_scene
from pendres.params import Axis

from conftest import ROOT

FIG4 = str(ROOT / "configs" / "fig4.yaml")
FIG5 = str(ROOT / "configs" / "fig5.yaml")
#: Near the phi resonance, weakly driven in z too: two stable states between the folds
#: sigma2 = -0.0048 and -0.0035, one elsewhere; at -0.012, -0.004, 0.004 the full
#: equations confirm three of the four stable states and move the upper one at -0.004
#: (error 5 %).
SMALL = ("params.rx=0.0005", "params.f2=0.0003")
PHI_SET = ["--set", SMALL[0], "--set", SMALL[1]]
#: The phi resonance alone (a2 <= 0.44): folds sigma2 = -0.00487 and -0.00370.
PHI_ONLY = ["--set", "params.rx=0", "--set", "params.f2=0.0003"]
SWEEP = ["--from", "-0.012", "--to", "0.004", "--num", "41"]


def run(*args):
    return CliRunner().invoke(cli, ["sweep", *args])


def test_sweep_values_spread_over_the_grid():
    s = sweeps.sweep_scene(load_scene(FIG5, ()), Axis("sigma2", -0.1, 0.04, 11))
    grid = s.values[s.requested]          # the requested values (refinement inserts more)
    assert grid.size == 11
    assert vf.sweep_values(s, 3).tolist() == [grid[0], grid[5], grid[10]]
    assert vf.sweep_values(s, 50).size == 11


def test_verdicts_agree_with_pendres_verify_at_the_same_values():
    sc = load_scene(FIG5, SMALL)
    s = sweeps.sweep_scene(sc, Axis("sigma2", -0.012, 0.004, 41))
    values = vf.sweep_values(s, 3)
    res = vf.verify_sweep(s, sc, values)
    assert [len(r) for r in res.runs] == [1, 2, 1]          # bistable at sigma2 = -0.004 only
    for v, runs in zip(res.values, res.runs):
        ref = vf.verify(sc.params.replace(sigma2=float(v)), sc.coefficients, starts=0)
        ref_states = sorted((s["a2"], s["verdict"], s["measured"].a2) for s in ref.states)
        got = sorted((r["a2"], r["verdict"], r["measured"].a2) for r in runs)
        assert len(got) == len(ref_states)
        for g, e in zip(got, ref_states):
            assert g[0] == pytest.approx(e[0], rel=1e-9) and g[1] == e[1]
            assert g[2] == pytest.approx(e[2], rel=1e-9)
    assert res.counts["confirmed"] == 3 and res.counts["moved"] == 1


def test_sweep_verify_json_hdf5_and_plot(tmp_path):
    out, fig = tmp_path / "s.h5", tmp_path / "s.png"
    r = run(FIG5, *PHI_SET, *SWEEP, "--verify", "--verify-num", "3", "--jobs", "1",
            "--format", "json", "-o", str(out), "--plot", str(fig))
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["parameter"] == "sigma2" and len(d["points"]) == 41        # the sweep's record is kept
    v = d["verify"]
    assert v["tol"] == 0.02 and [len(p["runs"]) for p in v["points"]] == [1, 2, 1]
    run0 = v["points"][1]["runs"][0]
    assert set(run0) >= {"branch", "a1", "a2", "verdict", "error", "initial", "measured"}
    assert run0["measured"]["class"] == "steady"
    with h5py.File(out, "r") as f:
        assert f["verify/verdict"].shape == (3, 2)
        assert f["verify/verdict"][0, 1] == -1 and f["verify/branch"][0, 1] == -1     # padding
        assert f["verify/verified_sigma2"][()].tolist() == [p["value"] for p in v["points"]]
        assert f["verify/measured_class"][1, 0] == CLASSES.index("steady")
        assert f.attrs["verify_tol"] == 0.02
        assert int(f["requested"][()].sum()) == 41       # the requested values, + refinement's
    ds = xr.open_dataset(out, engine="h5netcdf", group="verify")
    assert ds["verdict"].dims == ("verified_sigma2", "start")
    assert fig.stat().st_size > 0


@pytest.mark.slow
def test_sweep_ode_sweep_reports_jumps_next_to_folds(tmp_path):
    out = tmp_path / "o.h5"
    r = run(FIG5, *PHI_ONLY, "--from", "-0.008", "--to", "0", "--num", "201", "--ode-sweep",
            "--rate", "2e-7", "-o", str(out))
    assert r.exit_code == 0, r.output
    assert "ode sweep: sigma2 -0.008 -> 0 -> -0.008 at rate 2e-07" in r.output
    assert r.output.count("nearest refined fold") == 2
    with h5py.File(out, "r") as f:
        assert f["ode_sweep/jump_direction"][()].tolist() == [0, 1] or \
            sorted(f["ode_sweep/jump_direction"][()].tolist()) == [0, 1]
        dist = f["ode_sweep/jump_distance"][()]
        assert np.all(np.abs(dist) < 1.5e-3)
        n = f["ode_sweep/up_a2"].shape[0]
        assert n > 100 and f["ode_sweep/down_a2"].shape[0] == n
        assert f.attrs["ode_sweep_rate"] == 2e-7 and f.attrs["ode_sweep_status"] == 0


@pytest.mark.parametrize("args, key", [
    (["--verify-num", "0", "--verify"], "--verify-num"),
    (["--rate", "-1", "--ode-sweep"], "--rate"),
    (["--jobs", "x", "--verify"], "--jobs"),
    (["c2", "--ode-sweep", "--from", "0.002", "--to", "0.004"], "--ode-sweep"),
    (["--verify", "--family", "sigma2=-0.03,-0.02"], "--verify/--ode-sweep"),
])
def test_bad_check_options_are_one_line_exit_2(args, key):
    pre = [a for a in args if a == "c2"]
    rest = [a for a in args if a != "c2"]
    r = run(*pre, FIG4, *rest, "--num", "3")
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: {key}: got "), r.output
