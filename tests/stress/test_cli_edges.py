"""Command-line edges (reliability issue, items 4, 5, 6, 13): the help without arguments,
unwritable output paths refused before any work, output-size and free-space limits,
dependent axis pairs and a repeated --family refused -- one line, exit code 2."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from pendres.cli.main import cli
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parents[2]
FIG2, FIG3, FIG4, FIG6 = (ROOT / "configs" / f"fig{k}.yaml" for k in (2, 3, 4, 6))


def pendres(*args, timeout=120):
    env = subprocess_env()
    return subprocess.run([sys.executable, "-m", "pendres.cli.main", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env)


def one_line(proc, *fragments):
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), proc.stderr
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


def test_no_arguments_prints_the_help():
    r = pendres()
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert "Usage:" in r.stdout and "simulate" in r.stdout and "sweep" in r.stdout


@pytest.mark.parametrize("args,key", [
    (("steady", FIG3, "-o", "/proc/x.h5"), "--output"),
    (("steady", FIG3, "-o", "/sys/x.h5"), "--output"),
    (("steady", FIG3, "--plot", "/proc/x.png"), "--plot"),
    (("simulate", FIG2, "-o", "/proc/x.h5"), "--output"),
])
def test_unwritable_targets_are_refused_before_any_work(args, key):
    if not Path(args[-1]).parent.exists():
        pytest.skip(f"no {Path(args[-1]).parent} here")
    t0 = time.monotonic()
    one_line(pendres(*args), key, "writable folder")
    assert time.monotonic() - t0 < 30


def test_output_size_limit_names_key_estimate_and_limit(tmp_path):
    line = one_line(pendres("simulate", FIG2, "--set", "time.dt=null", "--set", "time.samples=1000000",
                            "--max-output-gb", "0.01", "-o", tmp_path / "t.h5"),
                    "time.samples: got 1000000", "0.01 GB", "0.0441 GB")   # 1.1 x 5 x 8 x 1e6 + 0.1 MB
    assert "--max-output-gb" in line and not (tmp_path / "t.h5").exists()
    one_line(pendres("sweep", FIG4, "--num", "100000", "--max-output-gb", "0.001"), "--num: got 100000")
    one_line(pendres("map", FIG6, "--max-output-gb", "1e-6"), "map: got '201 x 119 points'")
    one_line(pendres("simulate", FIG2, "--max-output-gb", "0"), "--max-output-gb")


def test_free_space_is_checked_for_the_output(tmp_path, monkeypatch):
    from pendres import files
    monkeypatch.setattr(files, "free_bytes", lambda path: 1000)
    r = CliRunner().invoke(cli, ["simulate", str(FIG2), "-o", str(tmp_path / "t.h5")])
    assert r.exit_code == 2
    assert r.stderr.strip().startswith("Error: --output: got") and "(1 kB free)" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_axis_counts_from_the_command_line_get_the_scene_ranges():
    one_line(pendres("sweep", FIG4, "--num", "100000000000"), "sweep.num", "<= 1000000")
    one_line(pendres("map", FIG6, "--x-num", "100000000"), "map.x.num")


@pytest.mark.parametrize("args,key", [
    (("map", "sigma2", "p2", FIG6, "--x-from", "0", "--x-to", "0.1", "--x-num", "3",
      "--y-from", "0.2", "--y-to", "0.3", "--y-num", "3"), "map.y.parameter: got 'p2'"),
    (("map", "sigma1", "px", FIG6, "--x-from", "0", "--x-to", "0.1", "--x-num", "3",
      "--y-from", "1", "--y-to", "1.1", "--y-num", "3"), "map.y.parameter: got 'px'"),
    (("map", "px", "sigma1", FIG6, "--x-from", "1", "--x-to", "1.1", "--x-num", "3",
      "--y-from", "0", "--y-to", "0.1", "--y-num", "3"), "map.y.parameter: got 'sigma1'"),
    (("sweep", "sigma1", FIG4, "--family", "px=1.0,1.1"), "sweep.family: got 'px'"),
    (("sweep", "sigma2", FIG4, "--from", "0", "--to", "0.1", "--num", "5", "--family", "p2=0.2,0.3"),
     "sweep.family: got 'p2'"),
])
def test_dependent_axis_pairs_are_refused(args, key):
    line = one_line(pendres(*args), key)
    assert "independent" in line and "eq. 35" in line


def test_dependent_pairs_refused_by_the_library_too():
    from pendres import sweeps
    from pendres.config import load_scene
    from pendres.errors import SceneError
    sc = load_scene(FIG6)
    with pytest.raises(SceneError, match="independent"):
        sweeps.count_map(sc.params, sc.coefficients, "sigma2", [0, 0.1], "p2", [0.2, 0.3])
    with pytest.raises(SceneError, match="independent"):
        sweeps.family_sweep(sc.params, sc.coefficients, "sigma1", [0, 0.1], "px", [1.0, 1.1])


def test_a_second_family_is_refused():
    one_line(pendres("sweep", FIG4, "--family", "c2=0.001", "--family", "c2=0.002"),
             "--family: got 'c2=0.002'", "once")
