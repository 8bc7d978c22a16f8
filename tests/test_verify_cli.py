"""`pendres verify`: exit codes, JSON, HDF5, plot, bad input, a real subprocess."""

from __future__ import annotations

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from pendres.cli.main import cli
from pendres.verify import VERDICTS

from conftest import ROOT

FIG4 = str(ROOT / "configs" / "fig4.yaml")
# sigma1 = -0.03: the stable state inside the validity range is confirmed (error 0.24 %)
# (--t-max 5000: it settles by t ~ 2600; the state outside the validity range needs no more)
CONFIRMED = ["--set", "params.sigma1=-0.03", "--t-max", "5000"]


def run(*args):
    return CliRunner().invoke(cli, ["verify", *args])


def test_confirmed_scene_exits_0_with_json(tmp_path):
    out, fig = tmp_path / "v.h5", tmp_path / "v.png"
    r = run(FIG4, *CONFIRMED, "--starts", "1", "--jobs", "1", "--format", "json", "-o", str(out),
            "--plot", str(fig))
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["ok"] is True and d["tol"] == 0.02
    valid = [s for s in d["states"] if s["valid"]]
    assert [s["verdict"] for s in valid] == ["confirmed"]
    assert len(d["starts"]) == 2 and d["starts"][0]["initial"] == {"z": 0.0, "zdot": 0.0, "phi": 0.0,
                                                                    "phidot": 0.0}
    assert fig.stat().st_size > 0
    with h5py.File(out, "r") as f:
        assert f.attrs["kind"] == "verify" and f.attrs["ok"] == 1
        n = len(d["states"])
        assert f["a1"].shape == (n,) and f["start_measured_class"].shape == (2,)
        np.testing.assert_allclose(f["measured_a1"][()], [s["measured"]["a1"] or np.nan
                                                          for s in d["states"]])
        meanings = f["verdict"].attrs["flag_meanings"].split()
        assert [meanings[k] for k in f["verdict"][()]] == [s["verdict"] for s in d["states"]]
    xr = pytest.importorskip("xarray")
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.sizes["state"] == n and ds.sizes["start"] == 2


def test_unconfirmed_state_exits_1_with_a_table():
    # the Fig. 3 point: the valid stable state's a2 is off by 2.1 % > the default 2 %
    r = run(FIG4, "--starts", "0", "--jobs", "1")
    assert r.exit_code == 1, r.output
    lines = r.output.splitlines()
    assert lines[0].startswith("verify: 2 slow-flow state(s), 0 stable slow-flow cycle(s), 1 start(s)")
    assert "moved" in lines[2] and lines[-1].startswith("NOT every stable prediction")
    # each row is named by the state's index among all the slow flow's states (as `steady
    # --all-roots` lists them, the index `--exact`'s "slow k" uses): the stable ones, 0 and 2
    from pendres.config import load_scene
    from pendres.models import steady_scene
    st = steady_scene(load_scene(FIG4))
    stable = [k for k in range(int(st.count)) if st.stable[k]]
    assert lines[1].split()[:3] == ["state", "a1", "a2"]
    assert [int(line.split()[0]) for line in lines[2:2 + len(stable)]] == stable == [0, 2]
    # the summary line counts every verdict of the one vocabulary
    assert lines[-2].startswith("verdicts: ") and all(f" {v}" in lines[-2] for v in VERDICTS)


@pytest.mark.parametrize("args, key", [
    (["--starts", "-1"], "--starts"), (["--starts", "two"], "--starts"),
    (["--tol", "0"], "--tol"), (["--tol", "nan"], "--tol"), (["--jobs", "0"], "--jobs"),
    (["--seed", "-3"], "--seed"), (["--t-max", "-5"], "--t-max"),
    (["--scheduler", "nowhere"], "--scheduler"), (["-o", "out.txt"], "--output"),
    (["--set", "params.w=-1"], "params.w"),
])
def test_bad_input_is_one_line_exit_2(args, key):
    r = run(FIG4, *args)
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: {key}: got"), r.output


def test_real_subprocess_process_pool():
    proc = subprocess.run([sys.executable, "-m", "pendres.cli.main", "verify", FIG4, *CONFIRMED,
                           "--starts", "1", "--jobs", "2", "--format", "json"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["ok"] is True and len(d["starts"]) == 2
    assert proc.stderr == ""            # no progress bar when stderr is not a terminal
