"""`pendres sweep` and `pendres map` through click's CliRunner and a real subprocess:
defaults from the scene, JSON, HDF5, plots, and one-line refusals with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from pendres.models.primary import steady
from pendres import sweeps as sw
from pendres.cli.main import cli
from pendres.config import load_scene
from pendres.models.primary.flow import SlowFlow

ROOT = Path(__file__).resolve().parent.parent
FIG4 = str(ROOT / "configs" / "fig4.yaml")
FIG5 = str(ROOT / "configs" / "fig5.yaml")
FIG6 = str(ROOT / "configs" / "fig6.yaml")


def run(*args):
    return CliRunner().invoke(cli, list(args))


def one_line_error(result, *fragments):
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("Error: ")
    for f in fragments:
        assert f in lines[0], lines[0]
    assert "Traceback" not in result.output
    return lines[0]


def test_example_command_json_matches_the_solver():
    r = run("sweep", "sigma1", FIG4, "--from", "-0.05", "--to", "0.05", "--num", "201",
            "--format", "json")
    assert r.exit_code == 0, r.output
    assert r.stderr == ""                       # no progress bar when stderr is not a terminal
    d = json.loads(r.stdout)
    assert d["parameter"] == "sigma1" and len(d["points"]) == 201
    scene = load_scene(FIG4)
    values = np.linspace(-0.05, 0.05, 201)
    for i in (0, 50, 137, 200):
        pt = d["points"][i]
        assert pt["value"] == values[i]
        one = steady.solve(SlowFlow.from_params(scene.params.replace(sigma1=values[i]), scene.coefficients))
        assert len(pt["roots"]) == int(one.count)
        np.testing.assert_allclose([r_["a2"] for r_ in pt["roots"]], one.a2[: one.count], rtol=1e-12)
        assert [r_["stable"] for r_ in pt["roots"]] == one.stable[: one.count].tolist()
        assert set(pt["roots"][0]) >= {"a1", "a2", "theta1", "theta2", "stable"}
    for f in d["folds"]:
        assert {"value", "a1", "a2", "theta1", "theta2"} <= set(f)


def test_scene_defaults_hdf5_and_plot(tmp_path):
    xr = pytest.importorskip("xarray")
    out, png = tmp_path / "fig5.h5", tmp_path / "fig5.png"
    r = run("sweep", FIG5, "--num", "301", "-o", str(out), "--plot", str(png))
    assert r.exit_code == 0, r.output
    assert "sigma2 from -0.1 to 0.04, 301 values" in r.stdout      # the scene's sweep section
    assert png.stat().st_size > 10_000
    scene = load_scene(FIG5)
    ref = sw.sweep(scene.params, scene.coefficients, "sigma2", np.linspace(-0.1, 0.04, 301),
                   refine=True)   # what the command runs (sweeps.sweep_scene)
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["sigma2"].values, ref.values)
        np.testing.assert_array_equal(ds["a2"].values, ref.branch_arrays()["a2"])
        np.testing.assert_array_equal(ds["fold_sigma2"].values, [f.value for f in ref.folds])
        assert ds.attrs["kind"] == "sweep" and ds.attrs["coefficients"] == scene.coefficients


def test_family_from_the_command_line(tmp_path):
    xr = pytest.importorskip("xarray")
    out = tmp_path / "fam.h5"
    r = run("sweep", FIG6, "--num", "101", "--family", "c2=0.002,0.025", "-o", str(out),
            "--format", "json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["family"] == {"parameter": "c2", "values": [0.002, 0.025]}
    assert [m["c2"] for m in d["members"]] == [0.002, 0.025]
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds["a1"].dims == ("c2", "sigma2", "branch")
        assert ds.attrs["family_parameter"] == "c2"
    # the scene's own family (four values of c2), and --no-family
    r = run("sweep", FIG6, "--num", "51")
    assert r.exit_code == 0 and r.stdout.count("c2 = ") == 4
    r = run("sweep", FIG6, "--num", "51", "--no-family")
    assert r.exit_code == 0 and "c2 = " not in r.stdout


def test_family_plot(tmp_path):
    png = tmp_path / "fig6.png"
    r = run("sweep", FIG6, "--num", "201", "--plot", str(png))
    assert r.exit_code == 0, r.output
    assert png.stat().st_size > 10_000


def test_map_json_hdf5_and_plot(tmp_path):
    xr = pytest.importorskip("xarray")
    out, png = tmp_path / "map.h5", tmp_path / "map.png"
    r = run("map", FIG6, "--x-num", "11", "--y-num", "7", "--format", "json", "-o", str(out),
            "--plot", str(png))
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["x"]["parameter"] == "sigma2" and d["y"]["parameter"] == "c2"
    scene = load_scene(FIG6)
    counts = np.array(d["count"])
    assert counts.shape == (7, 11)
    for j, c2 in enumerate(d["y"]["values"]):
        for i, s2 in enumerate(d["x"]["values"]):
            one = steady.solve(SlowFlow.from_params(scene.params.replace(sigma2=s2, c2=c2),
                                                    scene.coefficients))
            assert counts[j, i] == int(one.count)
            assert d["stable"][j][i] == int(one.stable.sum())
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["count"].values, counts)
        assert ds["count"].dims == ("c2", "sigma2")
    assert png.stat().st_size > 10_000


def test_map_with_explicit_parameters():
    r = run("map", "c1", "rx", FIG4, "--x-from", "0.001", "--x-to", "0.004", "--x-num", "4",
            "--y-from", "0.001", "--y-to", "0.003", "--y-num", "3")
    assert r.exit_code == 0, r.output
    assert r.stdout.startswith("c1 from 0.001 to 0.004 (4) x rx from 0.001 to 0.003 (3)")


@pytest.mark.parametrize("args, fragments", [
    (["sweep", "p1", FIG4, "--from", "1", "--to", "2", "--num", "5"],
     ["sweep.parameter: got 'p1'", "do not depend on p1"]),
    (["sweep", "ry", FIG4, "--from", "0", "--to", "0.01", "--num", "5"], ["do not depend on ry"]),
    (["sweep", "sigma3", FIG4], ["sweep.parameter: got 'sigma3'", "one of"]),
    (["sweep", "sigma2", FIG4, "--num", "11"], ["--from", "sweep is for sigma1"]),
    (["sweep", FIG4, "--num", "1"], ["sweep.num", "integer >= 2"]),
    (["sweep", FIG4, "--num", "abc"], ["--num", "abc"]),
    (["sweep", FIG4, "--from", "0.05", "--to", "0.05"], ["sweep.to"]),
    (["sweep", "c2", FIG4, "--from", "-0.01", "--to", "0.01", "--num", "5"],
     ["sweep.from: got -0.01", "c2 >= 0"]),
    (["sweep", FIG4, "--family", "c2"], ["--family", "PARAM=v1,v2"]),
    (["sweep", FIG4, "--family", "sigma1=0.1,0.2"], ["sweep.family", "other than the swept one"]),
    (["sweep", FIG4, "--family", "c2=0.001,-0.002"], ["sweep.family.c2: got -0.002"]),
    (["sweep", "w", FIG4, "--from", "0.4", "--to", "0.6", "--num", "5"], ["params.w", "internal resonance"]),
    (["sweep", FIG4, "--plot", "out.txt"], ["--plot", ".png"]),
    (["sweep", FIG4, "-o", "no/such/dir/x.h5"], ["does not exist"]),
    (["sweep", "a", "b", "c"], ["[PARAM] SCENE"]),
    (["sweep", "missing.yaml"], ["SCENE: got 'missing.yaml'"]),
    (["sweep", FIG4, "--set", "params.c9=1"], ["params.c9"]),
    (["sweep", FIG4, "--set", "model=nope"], ["model: got 'nope'", "one of primary"]),
    (["map", FIG4, "--set", "model=nope"], ["model: got 'nope'", "one of primary"]),
    (["map", "sigma1", "sigma1", FIG4], ["map.y.parameter", "other than map.x.parameter"]),
    (["map", "sigma1", "p1", FIG4, "--y-from", "1", "--y-to", "2", "--y-num", "3"],
     ["map.y.parameter: got 'p1'"]),
    (["map", FIG4, "--x-num", "0"], ["map.x.num"]),
    (["map", "c1", "rx", FIG4], ["--x-from", "map.x is for sigma1"]),
])
def test_bad_input_is_one_line_exit_2(args, fragments):
    one_line_error(run(*args), *fragments)


def test_errors_leave_existing_outputs_alone(tmp_path):
    out = tmp_path / "keep.h5"
    out.write_bytes(b"previous")
    r = run("sweep", "p1", FIG4, "--from", "1", "--to", "2", "--num", "5", "-o", str(out))
    one_line_error(r, "p1")
    assert out.read_bytes() == b"previous"
    r = run("sweep", FIG4, "--family", "c2=0.001,-0.002", "-o", str(out))
    one_line_error(r, "c2")
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.h5"]


def test_real_process_one_line_and_exit_code(tmp_path):
    bad = subprocess.run([sys.executable, "-m", "pendres.cli.main", "sweep", "f1", FIG4,
                          "--from", "0", "--to", "1", "--num", "3"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == 2 and bad.stdout == ""
    assert len(bad.stderr.strip().splitlines()) == 1 and "do not depend on f1" in bad.stderr
    good = subprocess.run([sys.executable, "-m", "pendres.cli.main", "sweep", FIG5, "--num", "41",
                           "--format", "json"], capture_output=True, text=True, cwd=tmp_path)
    assert good.returncode == 0, good.stderr
    assert good.stderr == "" and len(json.loads(good.stdout)["points"]) == 41


def test_progress_bar_only_on_a_terminal(monkeypatch):
    import io
    from pendres.cli.common import progress_bar

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    term = Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    with progress_bar(10, "sweep sigma1", quiet=False) as advance:
        for _ in range(10):
            advance(1)
    assert "sweep sigma1" in term.getvalue()
    with progress_bar(10, "sweep sigma1", quiet=True) as advance:
        assert advance is None
    monkeypatch.setattr(sys, "stderr", io.StringIO())    # not a terminal
    with progress_bar(10, "sweep sigma1", quiet=False) as advance:
        assert advance is None



@pytest.mark.parametrize("scene, param, lo, hi, num, sets", [
    (FIG5, "sigma2", -0.1, 0.04, 5, []),                                              # 3 in 1
    (str(ROOT / "configs" / "internal12_saturation.yaml"), "sigma1", 0.1, 0.2, 3, ["params.rx=0"]),  # 1 in 1
])
def test_summary_counts_branches_and_curves_in_good_english(scene, param, lo, hi, num, sets):
    """'3 branches in 1 curve', '1 branch in 1 curve' (not '1 curves'), the counts the library's
    sweep of the same grid has."""
    args = [param, scene, "--from", str(lo), "--to", str(hi), "--num", str(num)]
    r = run("sweep", *args, *[a for s_ in sets for a in ("--set", s_)])
    assert r.exit_code == 0, r.output
    sc = load_scene(scene, sets)
    res = sw.sweep(sc.params, sc.coefficients, param, np.linspace(lo, hi, num), model=sc.model_ref,
                   refine=True)
    nb, nc = res.n_branches, len(res.curves())
    want = f"{nb} branch{'es' if nb != 1 else ''} in {nc} curve{'s' if nc != 1 else ''}"
    assert r.output.splitlines()[1].endswith("; " + want), (r.output, want)
    assert nc == 1
