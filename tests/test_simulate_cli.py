"""``pendres simulate``: bad input, HDF5 layout, incomplete runs, a real subprocess."""

from __future__ import annotations

import subprocess
import sys

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from pendres.cli.main import cli
from pendres.config import load_scene, parse_scene
from pendres.simulation import simulate_scene

SHORT = """params: {w: 0.23, sigma1: -0.02, sigma2: 0.02, p1: 1.76, py: 7.3, f1: 0.001,
         f2: 0.0005, c1: 0.002, c2: 0.004, rx: 0.001, ry: 0.001}
initial: {z: 0.01, phi: 0.05}
time: {end: 40.0, dt: 0.1}
outputs: {series: [z, zdot, phi, phidot], extrema: [z, phi]}
"""


def invoke(*args):
    return CliRunner().invoke(cli, ["simulate", *map(str, args)])


def one_line_error(result):
    assert result.exit_code == 2, (result.exit_code, result.output)
    assert "Traceback" not in result.output
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error:"), result.stderr
    return lines[0]


BAD = {
    "broken yaml": ("params: {w: 0.23\ntime: [end", "valid YAML"),
    "unknown key": (SHORT.replace("c1: 0.002", "cc1: 0.002"), "did you mean 'c1'?"),
    "wrong type": (SHORT.replace("w: 0.23", "w: fast"), "params.w"),
    "non-finite": (SHORT.replace("c2: 0.004", "c2: .nan"), "finite"),
    "w <= 0": (SHORT.replace("w: 0.23", "w: 0.0"), "w > 0"),
    "negative damping": (SHORT.replace("c1: 0.002", "c1: -0.1"), "c1 >= 0"),
    "end <= start": (SHORT.replace("end: 40.0", "end: 40.0, start: 50.0"), "end > start"),
    "rtol out of range": (SHORT + "solver: {rtol: 0.5}\n", "solver.rtol"),
    "px and sigma1": (SHORT.replace("p1: 1.76", "p1: 1.76, px: 0.98"), "not both"),
    "no time section": ("params: {w: 0.23}\n", "time"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_scene_is_one_line_and_touches_no_file(case, write_scene, tmp_path):
    text, fragment = BAD[case]
    scene = write_scene(text)
    fresh = tmp_path / "fresh.h5"
    old = tmp_path / "old.h5"
    old.write_bytes(b"previous result")
    line = one_line_error(invoke(scene, "-o", fresh))
    assert fragment in line
    assert not fresh.exists()
    line = one_line_error(invoke(scene, "-o", old, "--plot", tmp_path / "p.png"))
    assert old.read_bytes() == b"previous result"
    assert not (tmp_path / "p.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.h5", "scene.yaml"]


def test_missing_scene_file(tmp_path):
    line = one_line_error(invoke(tmp_path / "nope.yaml", "-o", tmp_path / "o.h5"))
    assert "nope.yaml" in line and "existing scene file" in line
    assert not (tmp_path / "o.h5").exists()


@pytest.mark.parametrize("override,fragment", [
    ("params.w=-1", "w > 0"),
    ("params.ww=1", "did you mean 'w'?"),
    ("solver.rtol=abc", "solver.rtol"),
    ("time.end=nothing-like-a-number", "time.end"),
    ("solver.method=rk4", "dop853"),
    ("noequals", "dotted.key=VALUE"),
])
def test_bad_override(override, fragment, write_scene, tmp_path):
    line = one_line_error(invoke(write_scene(SHORT), "-o", tmp_path / "o.h5", "--set", override))
    assert fragment in line
    assert not (tmp_path / "o.h5").exists()


def test_bad_output_paths_refused_before_work(write_scene, tmp_path):
    scene = write_scene(SHORT)
    r = invoke(scene, "-o", tmp_path / "missing-dir" / "o.h5")
    assert r.exit_code == 2 and "does not exist" in r.output + r.stderr
    r = invoke(scene, "-o", tmp_path / "o.txt")
    assert r.exit_code == 2 and ".h5" in r.output + r.stderr
    r = invoke(scene, "-o", tmp_path / "o.h5", "--plot", tmp_path / "p.jpg")
    assert r.exit_code == 2 and not (tmp_path / "o.h5").exists()


def test_hdf5_round_trip_and_xarray(write_scene, tmp_path, monkeypatch):
    xr = pytest.importorskip("xarray")
    scene = write_scene(SHORT)
    out = tmp_path / "o.h5"
    # the command line recorded in the file is the process's argv
    monkeypatch.setattr(sys, "argv", ["pendres", "simulate", str(scene), "-o", str(out),
                                      "--set", "params.c2=0.003"])
    r = invoke(scene, "-o", out, "--set", "params.c2=0.003")
    assert r.exit_code == 0, r.output + r.stderr
    expected = simulate_scene(load_scene(scene, ["params.c2=0.003"]))
    with h5py.File(out, "r") as f:
        np.testing.assert_array_equal(f["t"][()], expected.t)
        for name in ("z", "zdot", "phi", "phidot"):
            np.testing.assert_array_equal(f[name][()], expected.series[name])
        for name in ("z", "phi"):
            np.testing.assert_array_equal(f[f"{name}_extrema_t"][()], expected.extrema[name][0])
            np.testing.assert_array_equal(f[f"{name}_extrema"][()], expected.extrema[name][1])
        a = dict(f.attrs)
        assert f["t"].attrs["CLASS"] == b"DIMENSION_SCALE"
    assert a["c2"] == 0.003 and a["w"] == 0.23 and a["px"] == pytest.approx(0.98)
    assert a["sigma1"] == pytest.approx(-0.02) and a["sigma2"] == pytest.approx(0.02)
    assert a["complete"] == 1 and a["status"] == 0
    for key in ("steps", "rejected", "nfev"):
        assert a[key] == expected.stats[key]
    assert "params.c2=0.003" in a["command_line"]
    assert a["scene_yaml"] == SHORT
    for key in ("pendres_version", "created", "message", "rtol", "atol", "method"):
        assert key in a
    np.testing.assert_array_equal(a["final_state"], expected.final)
    ds = xr.open_dataset(out, engine="h5netcdf")
    try:
        assert ds["z"].dims == ("t",)
        assert ds["phi_extrema"].dims == ("phi_extrema_t",)
        np.testing.assert_array_equal(ds["t"].values, expected.t)
        assert int(ds.attrs["complete"]) == 1
    finally:
        ds.close()


def test_outputs_not_asked_are_not_stored(write_scene, tmp_path):
    text = SHORT.replace("series: [z, zdot, phi, phidot], extrema: [z, phi]", "series: [phi], extrema: []")
    out = tmp_path / "o.h5"
    assert invoke(write_scene(text), "-o", out).exit_code == 0
    with h5py.File(out, "r") as f:
        assert sorted(f) == ["phi", "t"]
    text = SHORT.replace("series: [z, zdot, phi, phidot], extrema: [z, phi]", "series: [], extrema: [z]")
    assert invoke(write_scene(text), "-o", out).exit_code == 0
    with h5py.File(out, "r") as f:
        assert sorted(f) == ["z_extrema", "z_extrema_t"]
        assert len(f["z_extrema"]) > 5


def test_domain_stop_writes_incomplete_file(write_scene, tmp_path):
    # phi = 0 and no forcing of phi: z'' + z = 0 with z(0) = 0, z'(0) = -5, so
    # 1 + z = 1 - 5 sin t vanishes at t = asin(0.2)
    text = "params: {w: 0.5}\ninitial: {zdot: -5.0}\ntime: {end: 10, dt: 0.01}\n"
    out = tmp_path / "o.h5"
    r = invoke(write_scene(text), "-o", out, "--plot", tmp_path / "p.png")
    assert r.exit_code == 3
    assert "1 + z" in r.stderr and "complete = 0" in r.stderr
    with h5py.File(out, "r") as f:
        assert f.attrs["complete"] == 0
        assert f.attrs["status"] < 0
        assert "1 + z" in f.attrs["message"]
        t = f["t"][()]
        assert 0 < t[-1] <= f.attrs["t_final"] < np.arcsin(0.2)
        np.testing.assert_allclose(f["z"][()], -5 * np.sin(t), atol=1e-8)
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_interrupt_leaves_previous_file(write_scene, tmp_path, monkeypatch):
    from pendres import ode

    out = tmp_path / "o.h5"
    out.write_bytes(b"previous result")
    calls = {"n": 0}
    orig = ode.Integrator.run

    def interrupted(self, *a, **kw):
        calls["n"] += 1
        if calls["n"] > 1:
            raise KeyboardInterrupt
        return orig(self, *a, **kw)

    monkeypatch.setattr(ode.Integrator, "run", interrupted)
    monkeypatch.setattr("pendres.simulation.CHUNK", 50)
    r = invoke(write_scene(SHORT), "-o", out)
    assert r.exit_code == 130 and calls["n"] == 2
    assert out.read_bytes() == b"previous result"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.h5", "scene.yaml"]


def test_plot_formats(write_scene, tmp_path):
    scene = write_scene(SHORT)
    for suffix, magic in ((".png", b"\x89PNG"), (".pdf", b"%PDF"), (".svg", b"<?xml")):
        p = tmp_path / f"fig{suffix}"
        r = invoke(scene, "--plot", p, "-q")
        assert r.exit_code == 0 and r.output == ""
        assert p.read_bytes()[:len(magic)] == magic


def test_plot_with_envelopes():
    from pendres.plots.trajectory import plot_trajectory
    traj = simulate_scene(parse_scene(SHORT))
    tau = traj.t
    fig = plot_trajectory(traj, envelopes={"z": (tau, np.full_like(tau, 0.01)),
                                           "phi": (tau, np.full_like(tau, 0.05))})
    z_ax, phi_ax = fig.axes
    assert len(z_ax.lines) == 3 and len(phi_ax.lines) == 3  # series and +-a
    assert phi_ax.get_ylabel() == r"$\varphi$" and phi_ax.get_xlabel() == r"$\tau$"


def test_real_subprocess_run(tmp_path):
    from conftest import FIG2

    out = tmp_path / "fig2.h5"
    proc = subprocess.run([sys.executable, "-m", "pendres.cli.main", "simulate", str(FIG2), "-o", str(out),
                           "--set", "time.end=100"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "wrote" in proc.stdout
    with h5py.File(out, "r") as f:
        assert f["t"][-1] == 100.0 and len(f["t"]) == 2001
        assert f.attrs["complete"] == 1
        assert "time.end=100" in f.attrs["command_line"]
