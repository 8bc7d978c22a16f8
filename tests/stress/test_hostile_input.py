"""Hostile input to the newer paths (reliability issue, second pass: "tracebacks, hangs or
unbounded work instead of one Error: line" and the lower list): batch manifests and their
scenes, records, templates, grids, scheduler addresses, huge integers, output names,
option bounds. Each class is checked with variants: one line ``Error: ...`` naming the
key, exit code 2, no traceback, quickly, nothing written.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from pendres.cli.main import cli

ROOT = Path(__file__).resolve().parents[2]
FIG6 = ROOT / "configs" / "fig6.yaml"
STEADY = "command: steady\ngrid:\n  params.c2: [0.002, 0.016]\noutput: 'c2={params.c2}.h5'\n"


def refused(args, key: str, *fragments, seconds: float = 20.0):
    t0 = time.monotonic()
    r = CliRunner().invoke(cli, [*map(str, args)])
    assert time.monotonic() - t0 < seconds
    assert r.exit_code == 2, (r.exit_code, r.output, r.exception)
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: {key}"), r.output
    assert len(lines[0]) < 1000
    for f in fragments:
        assert f in lines[0], lines[0]
    return lines[0]


def manifest(tmp_path, body, scene=FIG6, name="m.yaml"):
    p = tmp_path / name
    p.write_text(f"scene: {scene}\n{body}", encoding="utf-8")
    return p


def batch(tmp_path, m, *extra):
    return ["batch", m, "--folder", tmp_path / "out", "-j", 1, "-q", *extra]


# ------------------------------------------------------------------ manifests and their scenes
@pytest.mark.parametrize("content, fragment", [
    (b"params: {w: [0.23\n", "valid YAML"),
    (b"- params\n- time\n", "a YAML mapping"),
    (b"params: {w: 0.23, c2: \xff}\n", "UTF-8"),
    (b"params: {w: 0.23}\nbogus: 1\n", "bogus"),
    (b"params: {w: 'fast'}\n", "a number"),
    (b"params: {w: 0.23}\n" + b"#" * 1_000_001, "at most 1000000 bytes"),
])
def test_a_manifest_scene_gets_every_check_of_a_scene(tmp_path, content, fragment):
    scene = tmp_path / "scene.yaml"
    scene.write_bytes(content)
    refused(batch(tmp_path, manifest(tmp_path, STEADY, scene)), "", fragment)
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


@pytest.mark.parametrize("make", ["dev_zero", "fifo", "directory", "not_utf8", "huge", "list"])
def test_manifests_get_the_scene_file_rules(tmp_path, make):
    path = tmp_path / "m.yaml"
    if make == "dev_zero":
        path = Path("/dev/zero")
        if not path.exists():
            pytest.skip("no /dev/zero")
    elif make == "fifo":
        os.mkfifo(path)       # opening it would block
    elif make == "directory":
        path.mkdir()
    elif make == "not_utf8":
        path.write_bytes(b"scene: \xff\xfe\n")
    elif make == "huge":
        path.write_bytes(b"# " + b"x" * 2_000_000)
    else:
        path.write_text("- a\n- b\n")
    refused(["batch", path, "-j", 1, "-q", "--folder", tmp_path / "out"], "", seconds=10)


@pytest.mark.parametrize("grid, key", [
    ("params.c2: {from: 0.001, to: 0.02, num: 1000000000000}", "grid.params.c2.num"),
    ("params.c2: {from: 0.001, to: 0.02, num: 10000000}", "grid.params.c2.num"),
    ("params.c2: {from: 0.001, to: 0.02, num: 1000}\n  params.sigma2: {from: -0.1, to: 0, num: 1000}", "grid"),
    ("params.c2: {from: 0.001, to: 0.02, num: 100}\n  params.sigma2: {from: -0.1, to: 0, num: 100}\n"
     "  params.f2: {from: 0.001, to: 0.01, num: 100}", "grid"),
    ("params.c2: {from: 0.001, to: 1" + "0" * 5000 + ", num: 3}", ""),
])
def test_grid_sizes_are_capped_before_expanding(tmp_path, grid, key):
    body = f"command: steady\ngrid:\n  {grid}\noutput: 'x{{params.c2}}.h5'\n"
    refused(batch(tmp_path, manifest(tmp_path, body)), key, seconds=5)


# ------------------------------------------------------------------ templates and output names
@pytest.mark.parametrize("template, fragment", [
    ("c2={params.c2:>999999999}.h5", "width and precision"),
    ("c2={params.c2:.999999999f}.h5", "width and precision"),
    ("c2={params.c2:0>9999}.h5", "width and precision"),
    ("c2={params.c2:>199}" + "x" * 100 + ".h5", "at most 200 bytes"),
    ("../../x_{params.c2}.h5", "inside the folder"),
    ("/tmp/abs_{params.c2}.h5", "inside the folder"),
    ("sub/../../x_{params.c2}.h5", "inside the folder"),
    ("{params.c2}/../same.h5", "its own file"),
    ("a/{params.c2}/../../same.h5", "its own file"),
])
def test_templates_stay_bounded_and_inside_the_folder(tmp_path, template, fragment):
    body = f"command: steady\ngrid:\n  params.c2: [0.002, 0.016]\noutput: '{template}'\n"
    refused(batch(tmp_path, manifest(tmp_path, body)), "output", fragment, seconds=10)
    assert not list(tmp_path.parent.glob("x_*.h5")) and not Path("/tmp/abs_0.002.h5").exists()


@pytest.mark.parametrize("template, folder, name", [
    ("c2={{{params.c2}}}.h5", "out", "c2={0.002}.h5"),
    ("c2_{params.c2}.h5", "out{x}", "c2_0.002.h5"),
    ("{{literal}}_{params.c2}.h5", "o}{", "{literal}_0.002.h5"),
])
def test_names_are_rendered_once(tmp_path, template, folder, name):
    """`{{` in a template and braces in --folder made every point fail (names rendered twice)."""
    body = f"command: steady\ngrid:\n  params.c2: [0.002]\noutput: '{template}'\n"
    r = CliRunner().invoke(cli, ["batch", str(manifest(tmp_path, body)), "--folder", str(tmp_path / folder),
                                 "-j", "1", "-q", "--format", "json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["counts"]["done"] == 1
    assert (tmp_path / folder / name).is_file()


def test_collect_may_not_be_one_of_the_batch_files(tmp_path):
    m = manifest(tmp_path, STEADY)
    for target in (tmp_path / "out" / "c2=0.002.h5", tmp_path / "out" / "sub" / ".." / "c2=0.016.h5"):
        (tmp_path / "out" / "sub").mkdir(parents=True, exist_ok=True)
        refused(batch(tmp_path, m, "--collect", target), "--collect", "own outputs")


@pytest.mark.parametrize("name, fragment", [
    ("x" * 300 + ".h5", "at most 200 bytes"),
    ("d" * 250 + "/x.h5", "at most 200 bytes"),
    ("a\udcff.h5", "UTF-8"),
])
def test_output_names_are_checked_before_any_work(tmp_path, name, fragment):
    for command in (["steady", FIG6], ["simulate", ROOT / "configs" / "fig2.yaml"]):
        refused([*command, "-o", tmp_path / name], "--output", fragment, seconds=5)
        refused([*command, "--plot", tmp_path / (name[:-3] + ".png")], "--plot", fragment, seconds=5)


# ------------------------------------------------------------------ options and numbers
@pytest.mark.parametrize("args, key", [
    (["verify", FIG6, "--starts", "1000000000"], "--starts"),
    (["verify", FIG6, "--starts", "9" * 5000], "--starts"),
    (["verify", FIG6, "--t-max", "1e300"], "--t-max"),
    (["verify", FIG6, "--t-max", "inf"], "--t-max"),
    (["verify", FIG6, "--jobs", "1000000"], "--jobs"),
    (["batch", ROOT / "configs" / "batch.yaml", "--jobs", "1000000"], "--jobs"),
    (["sweep", FIG6, "--no-family", "--ode-sweep", "--rate", "1e-300"], "--rate"),
    (["sweep", FIG6, "--verify", "--verify-num", "100000000"], "--verify-num"),
    (["verify", FIG6, "--scheduler", "tcp://127.0.0.1:abc"], "--scheduler"),
    (["verify", FIG6, "--scheduler", "tcp://127.0.0.1:99999"], "--scheduler"),
    (["batch", ROOT / "configs" / "batch.yaml", "--scheduler", "127.0.0.1:8786"], "--scheduler"),
    (["verify", FIG6, "--wait-workers", "0"], "--wait-workers: got '0'"),
])
def test_option_values_are_bounded(args, key):
    refused(args, key, seconds=15)


@pytest.mark.parametrize("value, key", [
    ("9" * 5000, "--set params.c2"),
    ("-" + "9" * 4301, "--set params.c2"),
    ("1" + "0" * 400, "params.c2"),
])
def test_integers_beyond_the_digit_limit(value, key):
    refused(["steady", FIG6, "--set", f"params.c2={value}"], key)


def test_keys_in_messages_are_cut():
    line = refused(["steady", FIG6, "--set", "params." + "k" * 100_000 + "=1"], "")
    assert len(line) < 1000


@pytest.mark.parametrize("text", ["1:30", "-1:30:00", "0x1", "017", "0b101", "1:30.5"])
def test_yaml_1_1_numbers_nobody_means_are_refused(text):
    refused(["steady", FIG6, "--set", f"params.w={text}"], "--set params.w", "decimal number")


def test_yaml_numbers_people_write_still_read(tmp_path):
    from pendres.config import parse_scene
    for text, value in (("0", 0.0), ("00", 0.0), ("07", 7.0), ("1_000", 1000.0), ("1e-3", 1e-3), ("0.5", 0.5)):
        assert parse_scene(f"params: {{w: 0.23, c2: {text}}}").params.c2 == value


# ------------------------------------------------------------------ the newest features
FIG4 = ROOT / "configs" / "fig4.yaml"


@pytest.mark.parametrize("args, key, fragment", [
    # a family the user gave is left out, not "--no-family"-ed (the advice was the scene's case)
    (["sweep", FIG4, "--exact", "--family", "c2=0.001,0.002"], "--exact", "leave out --family"),
    (["sweep", FIG6, "--exact"], "--exact", "add --no-family"),
    (["sweep", FIG4, "--verify", "--family", "c2=0.001,0.002"], "--verify/--ode-sweep", "leave out --family"),
    (["sweep", FIG6, "--verify"], "--verify/--ode-sweep", "add --no-family"),
    (["steady", FIG4, "--exact", "--set", "params.f1=0.01"], "params.f1", "expected 0 for the exact response"),
    (["verify", FIG6, "--exact", "--tol", "nan"], "--tol", "(0, 1)"),
    (["verify", FIG6, "--exact", "--tol", "-1"], "--tol", "(0, 1)"),
    (["verify", FIG6, "--exact", "--tol", "1e308"], "--tol", "(0, 1)"),
    (["steady", FIG6, "--set", "order=3"], "order", "one of 1, 2"),
    (["steady", FIG6, "--set", "order=true"], "order", "an integer"),
    (["steady", FIG6, "--set", "order=2", "--set", "coefficients=paper"], "coefficients", "primary@2"),
    (["steady", FIG6, "--set", "order=2", "--plot", "x.png"], "--plot", "order 2"),
])
def test_the_newest_options_refuse_in_one_line(args, key, fragment):
    refused(args, key, fragment)


@pytest.mark.parametrize("value, fragment", [('"2"', "got '2', expected an integer"),
                                             ("2.5", "an integer"), ("[2]", "an integer"),
                                             ("null", "an integer"), ("1e400", "an integer")])
def test_order_written_in_the_scene_as_no_integer_is_refused(tmp_path, value, fragment):
    scene = tmp_path / "s.yaml"
    scene.write_text(FIG6.read_text(encoding="utf-8") + f"\norder: {value}\n", encoding="utf-8")
    for command in ("steady", "sweep", "map", "curves", "verify"):
        refused([command, scene], "order", fragment, seconds=10)


def test_a_manifest_set_that_every_point_refuses_is_refused_before_any_run(tmp_path):
    """`set: [order=3]` in a manifest: each run failed on its own (exit 1, "2 of 2 runs
    failed"); the same refusal at every point is the manifest's: one line, exit 2, no folder."""
    m = manifest(tmp_path, "command: steady\nset: [order=3]\ngrid: {params.c2: [0.002, 0.02]}\n"
                           "output: 'c2={params.c2}.h5'\n")
    refused(batch(tmp_path, m), "order", "one of 1, 2")
    assert not (tmp_path / "out").exists()
    # one point's own bad value still fails only that point (exit 1, the other runs)
    m = manifest(tmp_path, "command: steady\ngrid: {params.c2: [0.002, -1]}\noutput: 'c2={params.c2}.h5'\n",
                 name="m2.yaml")
    r = CliRunner().invoke(cli, [*map(str, batch(tmp_path, m))])
    assert r.exit_code == 1, r.output
