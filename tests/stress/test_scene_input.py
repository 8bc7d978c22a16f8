"""Hostile and extreme scene input: every refusal is one line ``Error: KEY: got VALUE,
expected ...`` with exit code 2 and no traceback, before any large allocation or long run.

The reproductions are those of the reliability issue (items 3, 4, 5, 7, 8, 13); real
subprocesses run this worktree's pendres (``python -m pendres.cli.main`` with the source
folder first on PYTHONPATH).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from pendres import limits
from pendres.config import load_scene, parse_scene
from pendres.errors import OutsideValidityError, SceneError
from pendres.params import Params
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parents[2]
FIG2 = ROOT / "configs" / "fig2.yaml"
FIG3 = ROOT / "configs" / "fig3.yaml"
FIG4 = ROOT / "configs" / "fig4.yaml"
FIG6 = ROOT / "configs" / "fig6.yaml"


def pendres(*args, timeout=120):
    env = subprocess_env()
    return subprocess.run([sys.executable, "-m", "pendres.cli.main", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env)


class _Result:
    def __init__(self, returncode, stderr):
        self.returncode, self.stderr = returncode, stderr


def in_process(*args):
    """The command through click's CliRunner (in this process: no interpreter start-up);
    used where a subprocess adds nothing to what is checked."""
    from click.testing import CliRunner
    from pendres.cli.main import cli
    r = CliRunner().invoke(cli, [str(a) for a in args])
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        raise r.exception
    return _Result(r.exit_code, r.stderr)


def assert_one_line_refusal(proc, key):
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr[-2000:]
    assert lines[0].startswith(f"Error: {key}: got "), lines[0]
    assert "expected" in lines[0]
    assert "Traceback" not in proc.stderr
    return lines[0]


# --------------------------------------------------------------------------- item 3: validity

@pytest.mark.parametrize("command", ["modulate", "steady"])
@pytest.mark.parametrize("sets, key", [
    (("params.f1=0.001", "params.p1=1.0"), "params.p1"),
    (("params.ry=0.001", "params.py=0.23"), "params.py"),
    (("params.ry=0.001", "params.py=0.77"), "params.py"),     # |1 - w|
    (("params.ry=0.001", "params.py=1.23"), "params.py"),     # 1 + w
])
def test_slow_flow_commands_refuse_the_external_resonances(command, sets, key):
    args = [a for s in sets for a in ("--set", s)]
    proc = in_process(command, FIG2, *args)
    line = assert_one_line_refusal(proc, key)
    assert "horizontal" in line if key == "params.py" else "along the pendulum" in line


def test_sweep_and_map_refuse_them_too():
    from pendres import sweeps
    sc = load_scene(FIG6, ["params.f1=0.001", "params.p1=1.01"])
    with pytest.raises(OutsideValidityError, match="params.p1"):
        sweeps.sweep_scene(sc, sc.sweep)
    with pytest.raises(OutsideValidityError, match="params.py"):
        sc = load_scene(FIG6, ["params.ry=0.001", "params.py=0.24"])
        sweeps.count_map(sc.params, sc.coefficients, "sigma2", [-0.05, -0.04], "c2", [0.002, 0.003])


def test_simulate_integrates_the_full_ode_there():
    """The full equations hold at p1 = 1 and py = w: simulate must not refuse them."""
    proc = pendres("simulate", FIG2, "--set", "params.p1=1.0", "--set", "params.py=0.23",
                   "--set", "time.end=5")
    assert proc.returncode == 0, proc.stderr


def test_the_edges_of_the_bands_are_accepted():
    """|w - 1/2| = 0.05 exactly (0.45 is 0.04999999999999999 away in binary) is the documented edge."""
    from pendres.models.primary import coefficients
    coefficients.check_validity(0.45)
    coefficients.check_validity(0.55)
    coefficients.check_validity(0.23, py=0.28, ry=0.001, p1=1.05, f1=0.001)
    with pytest.raises(OutsideValidityError, match=r"\|w - 1/2\| >= 0.05"):
        coefficients.check_validity(0.4501)
    with pytest.raises(OutsideValidityError):
        coefficients.check_validity(0.23, p1=1.0499, f1=0.001)


# --------------------------------------------------------------------------- item 4: sizes

@pytest.mark.parametrize("args, key", [
    (("simulate", FIG2, "--set", "time.dt=null", "--set", "time.samples=1e12"), "time.samples"),
    (("simulate", FIG2, "--set", "time.dt=1e-300"), "time.dt"),
    (("simulate", FIG2, "--set", "time.end=1e50"), "time.end"),
    (("modulate", FIG2, "--set", "time.end=1e9"), "time.end"),
    (("modulate", FIG2, "--set", "time.end=1e7", "--set", "time.dt=0.1"), "time.dt"),
])
def test_unbounded_grids_are_refused_before_any_allocation(args, key):
    t0 = time.perf_counter()
    proc = in_process(*args)
    assert_one_line_refusal(proc, key)
    assert time.perf_counter() - t0 < 60


def test_device_files_fifos_and_oversized_scenes_are_refused(tmp_path):
    assert_one_line_refusal(pendres("simulate", "/dev/zero", timeout=60), "SCENE")
    fifo = tmp_path / "scene.fifo"
    os.mkfifo(fifo)
    line = assert_one_line_refusal(pendres("steady", fifo, timeout=60), "SCENE")   # must not block
    assert "regular file" in line
    big = tmp_path / "big.yaml"
    big.write_text("params: {w: 0.23}\n" + "#" * limits.MAX_SCENE_BYTES + "\n")
    line = assert_one_line_refusal(pendres("steady", big), "SCENE")
    assert str(limits.MAX_SCENE_BYTES) in line


@pytest.mark.slow
def test_estimate_output_bytes_matches_the_files_written(tmp_path):
    """Reference: the sizes of the HDF5 files the commands write (within a factor of 2)."""
    sc = load_scene(FIG2, ["time.end=200", "time.dt=0.001", "outputs.extrema=[]"])
    out = tmp_path / "sim.h5"
    assert pendres("simulate", FIG2, "-o", out, "-q", "--set", "time.end=200", "--set", "time.dt=0.001",
                   "--set", "outputs.extrema=[]").returncode == 0
    est, real = limits.estimate_output_bytes(sc, "simulate"), out.stat().st_size
    assert 0.5 < real / est < 2, (real, est)
    sc = load_scene(FIG2, ["time.end=20000"])
    out = tmp_path / "mod.h5"
    assert pendres("modulate", FIG2, "-o", out, "--set", "time.end=20000").returncode == 0
    est, real = limits.estimate_output_bytes(sc, "modulate"), out.stat().st_size
    assert 0.5 < real / est < 2, (real, est)
    fig6 = load_scene(FIG6)   # two 2-byte counts per point of the 201 x 119 map, plus the
    # file's fixed overhead and the scene's text (stored twice) that every estimate adds
    assert limits.estimate_output_bytes(fig6, "map") == (
        201 * 119 * 4 + limits.FILE_OVERHEAD_BYTES + 2 * len(fig6.source.encode("utf-8")))
    with pytest.raises(ValueError):
        limits.estimate_output_bytes(sc, "plot")


# --------------------------------------------------------------------------- item 5: tracebacks

@pytest.mark.parametrize("args, key", [
    (("sweep", FIG4, "--set", "sweep.num=1e24"), "sweep.num"),
    (("map", FIG6, "--set", "map.x.num=1e21"), "map.x.num"),
    (("map", FIG6, "--set", "map.x.num=4000", "--set", "map.y.num=4000"), "map.y.num"),
    (("simulate", FIG2, "--set", "solver.max_steps=1e23"), "solver.max_steps"),
    (("simulate", FIG2, "--set", "initial.phidot=1e100"), "initial.phidot"),
    (("simulate", FIG2, "--set", "initial.zdot=1e300"), "initial.zdot"),
    (("steady", FIG3, "--set", "params.sigma1=1e308"), "params.px"),
    (("steady", FIG3, "--set", "params.f2=1e308"), "params.f2"),
    (("steady", FIG3, "--set", "params.rx=1e-320"), "params.rx"),
    (("steady", FIG3, "--set", "params.c1=1e100"), "params.c1"),
])
def test_huge_numbers_get_one_line(args, key):
    proc = in_process(*args)
    assert_one_line_refusal(proc, key)
    assert "RuntimeWarning" not in proc.stderr


def test_deep_nesting_is_one_line(tmp_path):
    deep = tmp_path / "deep.yaml"
    deep.write_text("params: {w: 0.23}\nsweep: " + "[" * 5000 + "]" * 5000 + "\n")
    # the parser gives up first (the pure-Python one out of stack, libyaml at its own nesting
    # limit) and the file is named, or it composes the document and the depth check names
    # the key: which one depends on the parser PyYAML was built with
    proc = pendres("steady", deep)
    first = proc.stderr.strip().splitlines()[0] if proc.stderr.strip() else ""
    where = str(deep) if first.startswith(f"Error: {deep}: ") else "sweep" + "[0]" * 20
    line = assert_one_line_refusal(proc, where)
    assert "nested" in line
    deep.write_text("params: {w: 0.23}\nsweep: " + "[" * 30 + "]" * 30 + "\n")   # composes, then refused
    line = assert_one_line_refusal(pendres("steady", deep), "sweep" + "[0]" * 20)
    assert f"at most {limits.MAX_YAML_DEPTH} levels" in line
    deep.write_text("params:\n" + "".join(" " * (i + 1) + f"k{i}:\n" for i in range(1000)) + "\n")
    proc = pendres("steady", deep)
    first = proc.stderr.strip().splitlines()[0] if proc.stderr.strip() else ""
    where = str(deep) if first.startswith(f"Error: {deep}: ") else "params." + ".".join(f"k{i}" for i in range(20))
    assert_one_line_refusal(proc, where)


#: The value of every number in a scene must stay in a documented range: one key per section.
OUT_OF_RANGE = [
    ("params.w", 2e4), ("params.w", 1e-4), ("params.c1", 1e5), ("params.c2", 1e-13),
    ("params.f1", 1e5), ("params.f2", 1e-15), ("params.rx", 2e4), ("params.ry", 1e-300),
    ("params.p1", 1e5), ("params.p2", 1e6), ("params.px", 1e9), ("params.py", 1e5),
    ("initial.z", 1e4), ("initial.phi", -1e4), ("time.start", -1e8), ("solver.max_steps", 1e11),
]


@pytest.mark.parametrize("key, value", OUT_OF_RANGE)
def test_every_number_has_a_range(key, value):
    section, name = key.split(".")
    text = "params: {w: 0.23}\ntime: {end: 10}\n"
    with pytest.raises(SceneError) as exc:
        parse_scene(text, [f"{key}={value!r}"])
    assert str(exc.value).startswith(f"{key}: got "), str(exc.value)


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(["w", "c1", "c2", "f1", "f2", "p1", "p2", "rx", "px", "ry", "py"]),
       value=st.floats(allow_nan=False, allow_infinity=False))
def test_params_are_either_accepted_in_range_or_refused_by_name(name, value):
    """Property: any finite value is accepted exactly when it is in limits' documented range."""
    lo, hi = limits.param_range(name)
    inside = limits.param_ok(name, value) and (name != "w" or value > 0)
    try:
        Params(**{"w": 0.23, name: value})
    except SceneError as exc:
        assert str(exc).startswith(f"params.{name}: got "), str(exc)
        assert not inside
    else:
        assert inside and lo <= value <= hi


# --------------------------------------------------------------------------- items 7, 8: YAML

def test_duplicate_keys_are_refused_with_both_lines():
    with pytest.raises(SceneError) as exc:
        parse_scene("params:\n  w: 0.23\n  w: 0.3\n")
    assert str(exc.value).startswith("params.w: got the key twice (lines 2 and 3)"), str(exc.value)
    with pytest.raises(SceneError) as exc:
        parse_scene("params:\n  w: 0.23\ntime: {end: 1}\nparams:\n  c1: 0.1\n")
    assert str(exc.value).startswith("params: got the key twice (lines 1 and 4)"), str(exc.value)


def _alias_bomb(levels: int) -> str:
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]")
    return "x:\n" + "\n".join("  " + s for s in lines) + f"\nparams: {{w: *a{levels - 1}}}\n"


@pytest.mark.slow
@pytest.mark.parametrize("levels", [9, 10])
def test_alias_bomb_is_refused_with_a_short_message_and_little_memory(tmp_path, levels):
    scene = tmp_path / "bomb.yaml"
    scene.write_text(_alias_bomb(levels))
    t0 = time.perf_counter()
    # the command's own peak memory: RUSAGE_CHILDREN of a fresh parent that runs only it (this
    # process's value is the largest of every child the suite started so far)
    probe = ("import resource, subprocess, sys; "
             "r = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
             "sys.stdout.write(str(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)); "
             "sys.stderr.write(r.stderr); sys.exit(r.returncode)")
    env = subprocess_env()
    proc = subprocess.run([sys.executable, "-c", probe, sys.executable, "-m", "pendres.cli.main",
                           "steady", str(scene)], capture_output=True, text=True, timeout=60, env=env)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr[-2000:]
    line = proc.stderr.strip()
    assert line.startswith("Error: params.w"), line   # the key whose value expands
    assert len(line) < 400
    assert str(limits.MAX_YAML_NODES) in line
    assert time.perf_counter() - t0 < 30
    assert int(proc.stdout) < 400_000   # KiB


def test_long_values_are_cut_in_messages():
    with pytest.raises(SceneError) as exc:
        parse_scene("params: {w: '" + "x" * 100_000 + "'}\n")
    assert len(str(exc.value)) < 400


# --------------------------------------------------------------------------- item 13: messages

def test_set_without_key_and_case_insensitive_did_you_mean():
    line = assert_one_line_refusal(in_process("steady", FIG3, "--set", "=3"), "--set")
    assert "dotted.key=VALUE" in line
    with pytest.raises(SceneError, match=r"params.W: got an unknown key.*did you mean 'w'\?"):
        parse_scene("params: {W: 0.23}\n")


def test_set_null_removes_a_key():
    sc = load_scene(FIG2, ["time.dt=null", "time.samples=11", "time.end=1"])
    assert sc.time.samples == 11 and sc.time.n_samples == 11
    with pytest.raises(SceneError, match="params.w"):
        load_scene(FIG2, ["params.w=null"])
