"""`pendres modulate` through click's CliRunner: files, JSON, errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from pendres.models.primary import coefficients
from pendres.cli.main import cli
from pendres.config import load_scene
from pendres.modulation import modulate_scene

ROOT = Path(__file__).resolve().parent.parent
FIG2 = str(ROOT / "configs" / "fig2.yaml")
COEFF = "derived" if "derived" in coefficients.SETS else "paper"
SHORT = ["--set", f"coefficients={COEFF}", "--set", "time.end=400"]


def run(*args):
    return CliRunner().invoke(cli, ["modulate", *args])


def test_h5_round_trip_through_xarray(tmp_path):
    xr = pytest.importorskip("xarray")
    out = tmp_path / "m.h5"
    r = run(FIG2, *SHORT, "-o", str(out))
    assert r.exit_code == 0, r.output
    ref = modulate_scene(load_scene(FIG2, [f"coefficients={COEFF}", "time.end=400"]))
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert set(ds.data_vars) == {"a1", "a2", "theta1", "theta2"}
        assert ds["a1"].dims == ("t",)
        np.testing.assert_array_equal(ds["t"].values, ref.t)
        for name in ("a1", "a2", "theta1", "theta2"):
            np.testing.assert_array_equal(ds[name].values, getattr(ref, name))
        assert ds.attrs["w"] == 0.23 and ds.attrs["coefficients"] == COEFF
        assert ds.attrs["kind"] == "modulation" and "scene_yaml" in ds.attrs
        assert ds.attrs["complete"] == 1


def test_compare_json_and_plots(tmp_path):
    plot, eplot, out = tmp_path / "fig2.png", tmp_path / "energy.png", tmp_path / "c.h5"
    r = run(FIG2, *SHORT, "--compare", "--format", "json", "--plot", str(plot),
            "--energy-plot", str(eplot), "-o", str(out))
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    for key in ("E1", "E2", "n1", "n2", "E1_peaks", "E2_peaks", "coefficients", "parameters",
                "slow_initial", "full_ode"):
        assert key in d
    assert 0 < d["E1"] < 1 and 0 < d["E2"] < 1 and d["n1"] > 100 and d["n2"] > 20
    assert d["coefficients"] == COEFF and d["parameters"]["py"] == 7.3
    assert plot.stat().st_size > 10_000 and eplot.stat().st_size > 10_000
    from pendres import io_hdf5
    assert io_hdf5.read(out)["attrs"]["E1"] == pytest.approx(d["E1"], rel=1e-15)


def test_text_summary_without_output():
    r = run(FIG2, *SHORT)
    assert r.exit_code == 0, r.output
    assert "a1" in r.output and "steps" in r.output


@pytest.mark.parametrize("args, words", [
    (["--set", "params.c1=-1"], ["params.c1", "-1"]),
    (["--set", "params.w=0.49"], ["params.w", "0.49", "internal resonance"]),
    (["--set", "time.ends=3"], ["time.ends"]),
    (["--set", "coefficients=printed"], ["coefficients", "printed"]),
])
def test_bad_input_one_line_exit_2_no_file(tmp_path, args, words):
    out = tmp_path / "m.h5"
    r = run(FIG2, *SHORT, *args, "-o", str(out))
    assert r.exit_code == 2
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error:")
    for w in words:
        assert w in lines[0]
    assert "Traceback" not in r.output
    assert not out.exists()


def test_missing_time_section(tmp_path):
    scene = tmp_path / "s.yaml"
    scene.write_text("params: {w: 0.23, rx: 0.001, f2: 0.0005}\ncoefficients: paper\n")
    r = run(str(scene))
    assert r.exit_code == 2 and "time" in r.output and len(r.output.strip().splitlines()) == 1


@pytest.mark.parametrize("command", ["modulate", "simulate"])
def test_missing_time_section_is_named_alike_by_every_command(tmp_path, command):
    # one check (Scene.require_time): the missing section is shown unquoted, like a missing key
    scene = tmp_path / "s.yaml"
    scene.write_text("params: {w: 0.23, rx: 0.001, f2: 0.0005}\n")
    r = CliRunner().invoke(cli, [command, str(scene)])
    assert r.exit_code == 2
    assert r.stderr.strip() == ("Error: time: got nothing (the section is missing), expected a "
                                f"mapping with at least 'end' ({command} integrates over a time interval)")


def test_bad_output_paths_are_refused_before_work(tmp_path):
    r = run(FIG2, *SHORT, "-o", str(tmp_path / "m.txt"))
    assert r.exit_code == 2 and ".h5" in r.output
    r = run(FIG2, *SHORT, "--energy-plot", str(tmp_path / "nowhere" / "e.png"))
    assert r.exit_code == 2 and "does not exist" in r.output


def test_existing_output_kept_on_error(tmp_path):
    out = tmp_path / "m.h5"
    out.write_bytes(b"previous")
    r = run(FIG2, *SHORT, "--set", "params.w=0.5", "-o", str(out))
    assert r.exit_code == 2
    assert out.read_bytes() == b"previous"


def test_real_process_json():
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "pendres.cli.main", "modulate", FIG2, *SHORT,
                        "--format", "json"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["slow_flow"]["status"] == 0 and d["samples"] == 401
