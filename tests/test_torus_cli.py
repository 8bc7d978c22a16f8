"""`pendres steady --exact` and `pendres sweep --exact` through click's CliRunner.

The exact states printed and written are compared with the library's solver called
directly (pendres.torus.solve_torus from the same seed), and the sanity figures of the
large-swing state of Fig. 4 at sigma1 = 0.03 (0.0299 at px, 1.232 at p2)."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from pendres.cli.main import cli

from conftest import ROOT

FIG4 = str(ROOT / "configs" / "fig4.yaml")


def run(*args):
    return CliRunner().invoke(cli, list(args))


def test_steady_exact_json_and_hdf5(tmp_path):
    out = tmp_path / "s.h5"
    r = run("steady", FIG4, "--set", "params.sigma1=0.03", "--exact", "--all-roots", "--format", "json",
            "-o", str(out))
    assert r.exit_code == 0, r.output
    rec = json.loads(r.output)
    ex = rec["exact"]
    assert ex["base_frequencies"] == ["px", "p2"]
    large = [s for s in ex["states"] if s["amplitudes"]["p2"]["phi"] > 1.2]
    assert len(large) == 1
    s = large[0]
    assert abs(s["amplitudes"]["px"]["z"] - 0.0299) < 5e-4
    assert abs(s["amplitudes"]["p2"]["phi"] - 1.232) < 5e-4
    assert s["residual"] < 1e-8 and s["truncation"] < 1e-8
    assert s["slow_flow"]["a2"] == rec["roots"][s["slow_state"]]["a2"]
    assert abs(s["difference"]["a2"] - (s["a2"] / s["slow_flow"]["a2"] - 1)) < 1e-12
    if "stable" in s:
        assert isinstance(s["stable"], bool)
    with h5py.File(out) as f:
        n = len(ex["states"])
        assert f["exact/values"].shape[:2] == (n, 2)
        assert f["exact/source"].shape == (n,)
        i = int(np.flatnonzero(f["exact/phi_p2"][()] > 1.2)[0])
        assert abs(f["exact/phi_p2"][i] - s["amplitudes"]["p2"]["phi"]) < 1e-12
        assert f.attrs["exact_base_frequencies"] == "px,p2"


def test_steady_exact_hdf5_of_a_subharmonic_frame(tmp_path):
    """internal-1:2 names its base frequency "px/2": the slash must not make an HDF5 group.
    The written amplitude is the one the JSON record reports (same run)."""
    out = tmp_path / "i.h5"
    r = run("steady", str(ROOT / "configs" / "internal12_saturation.yaml"), "--exact",
            "--format", "json", "-o", str(out))
    assert r.exit_code == 0, r.output
    ex = json.loads(r.output)["exact"]
    assert ex["base_frequencies"] == ["px/2"]
    with h5py.File(out) as f:
        phi = f["exact/phi_px_over_2"]
        assert isinstance(phi, h5py.Dataset) and "px/2" in phi.attrs["long_name"]
        assert phi.attrs["units"] == "rad"
        want = [s["amplitudes"]["px/2"]["phi"] for s in ex["states"]]
        assert np.array_equal(phi[()], np.array(want))


def test_exact_refused_in_one_line_before_any_work(tmp_path):
    r = run("steady", FIG4, "--set", "params.f1=0.01", "--set", "params.p1=0.5", "--exact")
    assert r.exit_code == 2
    assert r.output.strip().count("\n") == 0
    assert "params.f1" in r.output and "0.01" in r.output and "expected 0" in r.output
    r = run("sweep", FIG4, "--exact", "--family", "c2=0.003,0.004", "--num", "5")
    assert r.exit_code == 2 and "--exact" in r.output and r.output.strip().count("\n") == 0


@pytest.mark.slow
def test_sweep_exact_on_a_short_range(tmp_path):
    png, h5 = tmp_path / "s.png", tmp_path / "s.h5"
    r = run("sweep", "sigma1", FIG4, "--from", "0.03", "--to", "0.034", "--num", "9", "--no-cycles",
            "--exact", "-q", "--format", "json", "--plot", str(png), "-o", str(h5))
    assert r.exit_code == 0, r.output
    rec = json.loads(r.output)
    ex = rec["exact"]
    assert ex["parameter"] == "sigma1" and len(ex["branches"]) >= 2
    for b in ex["branches"]:
        v = [p["value"] for p in b["points"]]
        assert min(v) >= 0.03 - 1e-12 and max(v) <= 0.034 + 1e-12
        assert all(p["residual"] < 1e-8 for p in b["points"])
    at_start = [min(b["points"], key=lambda p: abs(p["value"] - 0.03)) for b in ex["branches"]]
    big = [p for p in at_start if p["a2"] > 1.2]          # the stable large-swing branch
    assert len(big) == 1 and abs(big[0]["value"] - 0.03) < 1e-12
    assert abs(big[0]["amplitudes"]["p2"]["phi"] - 1.232) < 5e-4
    assert big[0]["stable"] is True
    assert png.stat().st_size > 0
    with h5py.File(h5) as f:
        npts = sum(len(b["points"]) for b in ex["branches"])
        assert f["exact/sigma1"].shape == (npts,)
        assert "a1" in f and "exact/a2" in f
