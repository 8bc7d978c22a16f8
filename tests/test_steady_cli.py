"""`pendres steady` through click's CliRunner: table, JSON, HDF5, plot, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from pendres.models.primary import coefficients
from pendres.models import steady_scene
from pendres.models.primary import steady
from pendres.cli.main import cli
from pendres.config import load_scene

from conftest import ROOT

FIG3 = str(ROOT / "configs" / "fig3.yaml")
SETS = sorted(coefficients.SETS)


def run(*args):
    return CliRunner().invoke(cli, ["steady", *args])


def reference(name):
    return steady_scene(load_scene(FIG3, [f"coefficients={name}"]))


@pytest.mark.parametrize("name", SETS)
def test_table_lists_every_root_with_all_roots(name):
    r = run(FIG3, "--all-roots", "--set", f"coefficients={name}")
    assert r.exit_code == 0, r.output
    ref = reference(name)
    n = int(ref.count)
    lines = r.output.strip().splitlines()
    assert lines[0].startswith(f"{n} steady states of {n} (coefficients: {name}")
    assert lines[1].split() == ["state", "a1", "a2", "theta1", "theta2", "stable", "max", "Re", "lam",
                                "residual", "valid"]
    rows = [ln.split() for ln in lines[2:]]
    assert len(rows) == n
    assert [int(x[0]) for x in rows] == list(range(n))
    np.testing.assert_allclose([float(x[2]) for x in rows], ref.a2[:n], rtol=1e-5)
    assert [x[5] for x in rows] == ["marginal" if m else "yes" if s else "no"
                                    for s, m in zip(ref.stable[:n], ref.marginal[:n])]


def test_without_all_roots_only_stable_states_are_printed():
    r = run(FIG3, "--set", "coefficients=paper")
    assert r.exit_code == 0, r.output
    ref = reference("paper")
    k = int(ref.stable.sum())
    assert 0 < k < int(ref.count)
    assert r.output.splitlines()[0].startswith(f"{k} stable steady states of {int(ref.count)}")
    assert len(r.output.strip().splitlines()) == 2 + k
    # the stable states keep their index among all the states (as --all-roots and --exact name them)
    rows = r.output.strip().splitlines()[2:]
    assert [int(x.split()[0]) for x in rows] == [i for i in range(int(ref.count)) if ref.stable[i]]


@pytest.mark.parametrize("name", SETS)
def test_json(name):
    r = run(FIG3, "--all-roots", "--format", "json", "--set", f"coefficients={name}")
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    ref = reference(name)
    n = int(ref.count)
    assert d["coefficients"] == name and d["parameters"]["w"] == 0.23
    assert abs(d["parameters"]["sigma2"] + 0.03) < 1e-12
    assert len(d["roots"]) == n
    for k, root in enumerate(d["roots"]):
        assert {"a1", "a2", "theta1", "theta2", "stable", "marginal", "eigenvalues", "residual", "valid"} <= set(root)
        assert root["a2"] == ref.a2[k] and root["stable"] == bool(ref.stable[k])
        lam = np.array(root["eigenvalues"])
        assert lam.shape == (4, 2)
        np.testing.assert_array_equal(lam[:, 0] + 1j * lam[:, 1], ref.eigenvalues[k])


def test_h5_opens_in_xarray(tmp_path):
    xr = pytest.importorskip("xarray")
    out = tmp_path / "s.h5"
    r = run(FIG3, "--all-roots", "--set", "coefficients=paper", "-o", str(out))
    assert r.exit_code == 0, r.output
    ref = reference("paper")
    n = int(ref.count)
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds.sizes["root"] == n and ds.sizes["eigenvalue"] == 4
        assert ds["a1"].dims == ("root",)
        assert ds["eigenvalue_real"].dims == ("root", "eigenvalue")
        np.testing.assert_array_equal(ds["a2"].values, ref.a2[:n])
        np.testing.assert_array_equal(ds["stable"].values.astype(bool), ref.stable[:n])
        np.testing.assert_array_equal(ds["eigenvalue_imag"].values, ref.eigenvalues[:n].imag)
        assert ds.attrs["coefficients"] == "paper" and ds.attrs["kind"] == "steady_states"
        assert "scene_yaml" in ds.attrs and "command_line" in ds.attrs


def test_plot_file_is_created(tmp_path):
    out = tmp_path / "fig3.png"
    r = run(FIG3, "--all-roots", "--set", "coefficients=paper", "--plot", str(out))
    assert r.exit_code == 0, r.output
    assert out.stat().st_size > 10_000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, words", [
    (["--set", "params.c1=-1"], ["params.c1", "-1", "c1 >= 0"]),
    (["--set", "coefficients=nope"], ["coefficients", "nope", "one of"]),
    (["--set", "params.w=0.5"], ["params.w", "0.5"]),
    (["--set", "params.wx=1"], ["params.wx", "unknown"]),
])
def test_bad_input_one_line_exit_2_no_file(tmp_path, args, words):
    out = tmp_path / "s.h5"
    r = run(FIG3, *args, "-o", str(out))
    assert r.exit_code == 2
    err = r.stderr if hasattr(r, "stderr") else r.output
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert len(lines) == 1 and "Traceback" not in r.output
    for w in words:
        assert w in lines[0]
    assert not out.exists()


def test_missing_scene_and_bad_output_paths(tmp_path):
    r = run(str(tmp_path / "nothing.yaml"))
    assert r.exit_code == 2 and "SCENE" in r.output
    r = run(FIG3, "-o", str(tmp_path / "no" / "x.h5"))
    assert r.exit_code == 2 and "does not exist" in r.output
    r = run(FIG3, "--plot", str(tmp_path / "x.txt"))
    assert r.exit_code == 2 and ".png" in r.output


def test_existing_output_survives_a_refused_run(tmp_path):
    out = tmp_path / "s.h5"
    out.write_bytes(b"old")
    r = run(FIG3, "--set", "params.c2=-3", "-o", str(out))
    assert r.exit_code == 2
    assert out.read_bytes() == b"old"
