"""The shell contract of every command (README, "Shell contract"): one JSON document on
stdout with --format json, nothing on stderr with -q unless an error, exit codes 0 / 1 / 2 /
3 / 130, templated output names; and a real bash loop over three scenes.

References: exit codes and stream contents as the README table states them; the loop's
results against ``steady.solve_scene`` at each scene.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from click.testing import CliRunner

from pendres.models import steady_scene
from pendres.models.primary import steady
from pendres.cli.main import COMMANDS, cli
from pendres.config import load_scene

from conftest import ROOT, subprocess_env

CFG = ROOT / "configs"
ENV = subprocess_env()


def manifest(tmp_path, points="[{params.c2: 0.002}, {params.c2: 0.02}]"):
    p = tmp_path / "m.yaml"
    p.write_text(f"scene: {CFG / 'fig6.yaml'}\ncommand: steady\npoints: {points}\n"
                 f"output: 'c2={{params.c2}}.h5'\nfolder: {tmp_path / 'runs'}\n")
    return str(p)


#: command -> arguments of a short successful run (before the shared options)
SUCCESS = {
    "simulate": lambda tmp: [str(CFG / "fig2.yaml"), "--set", "time.end=20"],
    "modulate": lambda tmp: [str(CFG / "fig2.yaml"), "--set", "time.end=200"],
    "steady": lambda tmp: [str(CFG / "fig3.yaml")],
    "sweep": lambda tmp: [str(CFG / "fig4.yaml"), "--num", "41"],
    "map": lambda tmp: [str(CFG / "fig6.yaml"), "--x-num", "5", "--y-num", "4"],
    # (the slow flow's cycles not looked for: ~3 s of each run, and the contract is the same)
    "verify": lambda tmp: [str(CFG / "fig4.yaml"), "--set", "params.sigma1=-0.03", "--starts", "0",
                           "--jobs", "1", "--no-cycles"],
    "curves": lambda tmp: [str(CFG / "fig6.yaml")],
    "batch": lambda tmp: [manifest(tmp), "--jobs", "1"],
    "resonances": lambda tmp: [str(CFG / "fig4.yaml")],
}
#: commands that take -o (the batch takes --collect and the manifest's template instead)
WRITERS = ("simulate", "modulate", "steady", "sweep", "map", "curves", "verify")


def invoke(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def test_every_command_is_covered():
    # warmup reads no scene: its contract below
    assert set(SUCCESS) | {"warmup"} == set(COMMANDS)


def test_warmup_json_quiet_and_bad_option():
    r = invoke("warmup", "--format", "json", "-q")
    assert r.exit_code == 0 and r.stderr == "", r.output
    steps = json.loads(r.stdout)["steps"]
    assert steps and all(set(s) == {"what", "seconds", "compiled"} for s in steps)
    r = invoke("warmup", "--no-such-option")
    assert r.exit_code == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("Error: ")


@pytest.mark.parametrize("name", sorted(SUCCESS))
def test_json_is_one_document_on_stdout_and_quiet_stderr_is_empty(name, tmp_path):
    r = invoke(name, *SUCCESS[name](tmp_path), "--format", "json", "-q")
    assert r.exit_code == 0, r.output
    assert r.stderr == ""
    json.loads(r.stdout)   # one document, nothing else


@pytest.mark.parametrize("name", WRITERS)
def test_output_names_are_templated_from_the_scene(name, tmp_path):
    template = str(tmp_path / "{scene}_c2={params.c2}_s1={params.sigma1:.3f}_{coefficients}.h5")
    r = invoke(name, *SUCCESS[name](tmp_path), "-q", "--set", "params.c2=0.0031", "-o", template)
    assert r.exit_code == 0, r.output
    args = SUCCESS[name](tmp_path)
    scene, sets = args[0], [v for k, v in zip(args, args[1:]) if k == "--set"]
    s1 = load_scene(scene, sets).params.sigma1
    stem = os.path.splitext(os.path.basename(scene))[0]
    assert [p.name for p in tmp_path.glob("*.h5")] == [f"{stem}_c2=0.0031_s1={s1:.3f}_derived.h5"]


@pytest.mark.parametrize("name", WRITERS)
def test_unknown_template_field_is_a_usage_error(name, tmp_path):
    r = invoke(name, *SUCCESS[name](tmp_path), "-o", str(tmp_path / "x_{params.c3}.h5"))
    assert r.exit_code == 2
    assert r.stdout == ""
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("Error: --output: got ")
    assert "unknown field {params.c3}" in r.stderr and "{params.c2}" in r.stderr
    assert not list(tmp_path.glob("*.h5"))


@pytest.mark.parametrize("name", sorted(SUCCESS))
def test_exit_2_for_a_scene_or_usage_error(name, tmp_path):
    if name == "batch":
        bad = [manifest(tmp_path, "[{params.cc: 1}]"), "--jobs", "1"]
    else:
        bad = [*SUCCESS[name](tmp_path), "--set", "params.cc=1"]
    r = invoke(name, *bad, "--format", "json")
    assert r.exit_code == 2
    assert r.stdout == ""
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("Error: params.cc: got an unknown key")
    r = invoke(name, *SUCCESS[name](tmp_path), "--no-such-option")
    assert r.exit_code == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("Error: ")


@pytest.mark.parametrize("name, args", [
    ("simulate", [str(CFG / "fig2.yaml"), "--set", "time.end=200", "--set", "solver.max_steps=5"]),
    ("modulate", [str(CFG / "fig2.yaml"), "--set", "time.end=2000", "--set", "solver.max_steps=5"]),
])
def test_exit_3_when_the_computation_stops_early(name, args, tmp_path):
    out = tmp_path / "partial.h5"
    r = invoke(name, *args, "-o", out, "--format", "json", "-q")
    assert r.exit_code == 3, r.output
    assert r.stderr.startswith("Error: ") and r.stderr.count("\n") == 1
    doc = json.loads(r.stdout)
    from pendres import io_hdf5
    assert io_hdf5.read_attr(out, "complete") == 0
    if name == "simulate":
        assert doc["complete"] is False
    else:
        assert doc["slow_flow"]["status"] != 0


def test_exit_1_when_a_verdict_failed(tmp_path):
    """verify: a stable state not confirmed (here: runs cut at t = 50, before they settle)."""
    r = invoke("verify", *SUCCESS["verify"](tmp_path), "--t-max", "50", "--format", "json", "-q")
    assert r.exit_code == 1, r.output
    assert r.stderr == ""
    assert json.loads(r.stdout)["ok"] is False


def test_exit_1_when_some_batch_runs_failed(tmp_path):
    r = invoke("batch", manifest(tmp_path, "[{params.c2: 0.002}, {params.c2: -1}]"), "--jobs", "1",
               "--format", "json", "-q")
    assert r.exit_code == 1
    assert [x["status"] for x in json.loads(r.stdout)["runs"]] == ["done", "failed"]
    assert r.stderr == "Error: 1 of 2 runs failed\n"


def _interrupt(cmd, ready, tmp_path):
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not ready() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    return proc.returncode, out, err


@pytest.mark.slow
def test_exit_130_when_interrupted(tmp_path):
    """SIGINT (Ctrl-C) once the work has started: exit 130, one line, no file left behind."""
    out = tmp_path / "long.h5"
    code, _, err = _interrupt(
        [sys.executable, "-m", "pendres.cli.main", "simulate", str(CFG / "fig2.yaml"), "--set", "time.end=2e5", "--set", "outputs.series=[]",
         "-o", str(out)], lambda: any(tmp_path.glob(".long.h5.*.part")), tmp_path)
    assert code == 130, err
    assert err.strip().splitlines()[-1].startswith("Interrupted")
    assert not out.exists() and not list(tmp_path.glob("*.part"))
    # a batch: stops at once (not only its current run), says how to resume
    m = tmp_path / "b.yaml"
    m.write_text(f"scene: {CFG / 'fig2.yaml'}\ncommand: simulate\nset: [time.end=2e4, \"outputs.series=[]\"]\n"
                 f"grid: {{params.c2: [0.001, 0.002, 0.003, 0.004, 0.005, 0.006]}}\noutput: 'c2={{params.c2}}.h5'\n"
                 f"folder: {tmp_path / 'b'}\n")
    code, out_text, err = _interrupt(
        [sys.executable, "-m", "pendres.cli.main", "batch", str(m), "--jobs", "1", "--format", "json"],
        lambda: any((tmp_path / "b").glob(".*.part")), tmp_path)
    assert code == 130, err
    assert out_text == ""
    assert "run the same command again to resume" in err.strip().splitlines()[-1]


LOOP = re.compile(r"```sh\n(for c2 in .*?)```", re.S)


@pytest.mark.slow
def test_a_real_bash_loop_over_three_scenes(tmp_path):
    """The README's shell loop, verbatim, with `pendres` this checkout's module."""
    bash = shutil.which("bash")
    if bash is None:
        pytest.skip("no bash")
    values = ("0.002", "0.008", "0.016")
    prelude = f'pendres() {{ "{sys.executable}" -m pendres.cli.main "$@"; }}\ncd "{ROOT}"\n'
    loop = (f"for c2 in {' '.join(values)}; do pendres steady configs/fig6.yaml --set params.c2=$c2 "
            f"--all-roots --format json; done\n")
    r = subprocess.run([bash, "-c", prelude + loop], env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    decoder, pos, docs = json.JSONDecoder(), 0, []
    text = r.stdout
    while pos < len(text.rstrip()):
        doc, pos = decoder.raw_decode(text, pos)
        docs.append(doc)
        while pos < len(text) and text[pos].isspace():
            pos += 1
    assert len(docs) == 3
    for c2, doc in zip(values, docs):
        ref = steady_scene(load_scene(CFG / "fig6.yaml", [f"params.c2={c2}"]))
        n = int(ref.count)
        assert doc["parameters"]["c2"] == float(c2)
        assert len(doc["roots"]) == n
        np.testing.assert_allclose([x["a2"] for x in doc["roots"]], ref.a2[:n], rtol=1e-12)
    readme = (ROOT / "README.md").read_text()
    shown = LOOP.search(readme)
    assert shown, "README: the Batch runs section shows the loop"
    if shutil.which("jq"):
        r = subprocess.run([bash, "-c", prelude + shown.group(1)], env=ENV, capture_output=True, text=True,
                           timeout=600)
        assert r.returncode == 0, r.stderr
        rows = [ln.split("\t") for ln in r.stdout.strip().splitlines()]
        assert [float(x[0]) for x in rows] == [float(v) for v in values]
        assert [int(x[1]) for x in rows] == [len(d["roots"]) for d in docs]
        assert [int(x[2]) for x in rows] == [sum(x["stable"] for x in d["roots"]) for d in docs]
