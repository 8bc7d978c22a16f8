"""`pendres curves` and `pendres map --curves`: JSON, HDF5, plots, one-line refusals.

The curve points in the output are checked against the slow flow itself: each is a
steady state (f = 0) with a singular Jacobian (det J = 0, a fold), evaluated with
pendres.slowflow at the printed parameters and state."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from pendres.cli.main import cli
from pendres.config import load_scene
from pendres.models.primary.flow import SlowFlow, jacobian_cartesian, rhs_cartesian, to_cartesian

ROOT = Path(__file__).resolve().parent.parent
FIG6 = str(ROOT / "configs" / "fig6.yaml")


def run(*args):
    return CliRunner().invoke(cli, list(args))


def _check_fold_points(d, scene):
    for c in d["curves"]:
        assert c["kind"] == "fold"
        for k in range(0, len(c["x"]), 7):
            flow = SlowFlow.from_params(scene.params.replace(sigma2=c["x"][k], c2=c["y"][k]),
                                        scene.coefficients)
            u = to_cartesian(np.array([c["a1"][k], c["theta1"][k], c["a2"][k], c["theta2"][k]]))
            J = jacobian_cartesian(u, flow)
            assert np.max(np.abs(rhs_cartesian(u, flow))) < 1e-12
            assert abs(np.linalg.det(J)) < 1e-9 * np.prod(np.sort(np.abs(np.linalg.eigvals(J)))[1:])


def test_curves_json_hdf5_and_plot(tmp_path):
    xr = pytest.importorskip("xarray")
    out, png = tmp_path / "curves.h5", tmp_path / "curves.png"
    r = run("curves", FIG6, "--format", "json", "-o", str(out), "--plot", str(png))
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["x"]["parameter"] == "sigma2" and d["y"]["parameter"] == "c2"
    assert (d["x"]["from"], d["x"]["to"], d["y"]["from"], d["y"]["to"]) == (-0.1, 0.0, 0.0005, 0.03)
    assert "count" not in d                       # no grid asked for
    assert len(d["curves"]) == 1 and {"kind", "x", "y", "a1", "a2"} <= set(d["curves"][0])
    _check_fold_points(d, load_scene(FIG6))
    assert [p["kind"] for p in d["points"]] == ["cusp"] and d["points"][0]["label"] == "CP"
    assert {"x", "y", "a1", "a2", "coefficient"} <= set(d["points"][0])
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        np.testing.assert_array_equal(ds["curve_sigma2"].values, d["curves"][0]["x"])
        np.testing.assert_array_equal(ds["curve_c2"].values, d["curves"][0]["y"])
        assert ds["special_kind"].attrs["flag_meanings"].split()[int(ds["special_kind"].values[0])] == "cusp"
        assert ds["special_sigma2"].values[0] == d["points"][0]["x"]
        assert ds.attrs["kind"] == "curves" and ds.attrs["coefficients"] == "derived"
    assert png.stat().st_size > 10_000


def test_map_with_curves(tmp_path):
    xr = pytest.importorskip("xarray")
    out, png = tmp_path / "map.h5", tmp_path / "map.png"
    r = run("map", FIG6, "--curves", "--x-num", "21", "--y-num", "13", "--format", "json",
            "-o", str(out), "--plot", str(png))
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert np.array(d["count"]).shape == (13, 21) and len(d["x"]["values"]) == 21
    assert len(d["curves"]) == 1 and d["points"][0]["kind"] == "cusp"
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds["count"].dims == ("c2", "sigma2")
        np.testing.assert_array_equal(ds["count"].values, d["count"])
        assert ds["curve_sigma2"].size == len(d["curves"][0]["x"])
    assert png.stat().st_size > 10_000
    text = run("map", FIG6, "--curves", "--x-num", "5", "--y-num", "4")
    assert text.exit_code == 0 and "CP  cusp" in text.stdout and "steady states:" in text.stdout


@pytest.mark.parametrize("args, fragments", [
    (["curves", "p1", "c2", FIG6, "--x-from", "0.5", "--x-to", "0.6"], ["map.x.parameter: got 'p1'"]),
    (["curves", FIG6, "--y-from", "-0.01"], ["map.y.from: got -0.01", "c2 >= 0"]),
    (["curves", FIG6, "--x-from", "0", "--x-to", "0"], ["map.x.to"]),
    (["curves", "sigma1", "c2", FIG6], ["--x-from", "map.x is for sigma2"]),
    (["curves", "c2", "c2", FIG6], ["map.y.parameter", "other than"]),
    (["curves", FIG6, "--plot", "out.txt"], ["--plot", ".png"]),
    (["curves", "missing.yaml"], ["SCENE: got 'missing.yaml'"]),
    (["map", FIG6, "--curves", "--x-num", "1"], ["map.x.num"]),
])
def test_bad_input_is_one_line(args, fragments):
    r = run(*args)
    assert r.exit_code == 2, r.output
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: ") and "Traceback" not in r.output
    for f in fragments:
        assert f in lines[0], lines[0]


def test_real_process(tmp_path):
    good = subprocess.run([sys.executable, "-m", "pendres.cli.main", "curves", FIG6, "--format", "json"],
                          capture_output=True, text=True, cwd=tmp_path)
    assert good.returncode == 0, good.stderr
    assert good.stderr == "" and json.loads(good.stdout)["points"][0]["kind"] == "cusp"
    bad = subprocess.run([sys.executable, "-m", "pendres.cli.main", "curves", "f1", "c2", FIG6],
                         capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode == 2 and bad.stdout == "" and len(bad.stderr.strip().splitlines()) == 1


def test_quiet_silences_floating_point_warnings():
    """-q: no numpy RuntimeWarning reaches stderr (the computations avoid them where they
    can; a NaN where no state exists is an answer, and -q does not report it)."""
    import warnings
    from pendres.cli import common
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        np.ones(1) / np.zeros(1)
        assert [w.category for w in seen] == [RuntimeWarning]       # the filter is not stale
        common._quiet(None, None, True)
        np.ones(1) / np.zeros(1)
        np.nanmax(np.full(2, np.nan))
        assert len(seen) == 1
