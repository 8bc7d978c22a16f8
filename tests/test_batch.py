"""`pendres batch`: manifests, failing points, resume after SIGKILL, --collect, the Dask path.

References: the grid against itertools.product / numpy.linspace; results against
the library (``steady.solve_scene`` at each point's scene) and against the
same command run on its own; a resumed batch against an uninterrupted one.
"""

from __future__ import annotations

import itertools
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from pendres import batch
from pendres.models import steady_scene
from pendres.models.primary import steady
from pendres.cli.main import cli
from pendres.config import load_scene
from pendres.errors import SceneError

from conftest import ROOT, subprocess_env

FIG6 = ROOT / "configs" / "fig6.yaml"
ENV = subprocess_env()


def write_manifest(tmp_path, body: str, name="m.yaml") -> Path:
    p = tmp_path / name
    p.write_text(f"scene: {FIG6}\n" + body, encoding="utf-8")
    return p


GRID = """command: steady
options: [--all-roots]
grid:
  params.c2: [0.002, 0.016]
  params.sigma2: {from: -0.06, to: -0.02, num: 3}
output: "c2={params.c2:.4f}_s2={params.sigma2:+.4f}.h5"
"""


def run_batch(*args):
    return CliRunner().invoke(cli, ["batch", *map(str, args)])


def reference_counts(overrides: dict):
    """n_states, n_stable of one point, from the library directly."""
    sets = [batch.override_text(k, v) for k, v in overrides.items()]
    st = steady_scene(load_scene(FIG6, sets))
    n = int(st.count)
    return n, int(np.sum(np.asarray(st.stable)[:n]))


# ------------------------------------------------------------------ manifest
def test_grid_is_the_cartesian_product_first_key_slowest(tmp_path):
    m = batch.load_manifest(write_manifest(tmp_path, GRID))
    s2 = np.linspace(-0.06, -0.02, 3)
    expected = [{"params.c2": a, "params.sigma2": b} for a, b in itertools.product([0.002, 0.016], s2)]
    assert len(m.points) == 6
    for got, want in zip(m.points, expected):
        assert got.keys() == want.keys()
        np.testing.assert_allclose(list(got.values()), list(want.values()), rtol=0, atol=1e-15)
    assert [k for k, _ in m.grid] == ["params.c2", "params.sigma2"]


def test_override_text_reads_back_to_the_same_value():
    from pendres.config import apply_overrides
    for v in (0.1 + 0.2, 1e-05, -0.06000000000000001, 3, "paper"):
        d = apply_overrides({}, [batch.override_text("params.c2", v)])
        assert d["params"]["c2"] == v


@pytest.mark.parametrize("body, key", [
    ("command: steady\ngrid: {params.c2: [1]}\noutput: a.h5\nbogus: 1\n", "bogus"),
    ("command: fly\ngrid: {params.c2: [1]}\noutput: a.h5\n", "command"),
    ("command: steady\noutput: a.h5\n", "grid"),
    ("command: steady\ngrid: {params.c2: [1]}\npoints: [{params.c2: 1}]\noutput: a.h5\n", "grid"),
    ("command: steady\ngrid: {params.c2: {from: 0, to: 1}}\noutput: a.h5\n", "grid.params.c2"),
    ("command: steady\noptions: [-o, x.h5]\ngrid: {params.c2: [1]}\noutput: a.h5\n", "options"),
])
def test_bad_manifests_are_refused_with_the_key(tmp_path, body, key):
    with pytest.raises(SceneError) as exc:
        batch.load_manifest(write_manifest(tmp_path, body))
    assert exc.value.key == key


def test_a_scene_given_as_manifest_is_named_as_such():
    """`pendres batch SCENE`: the line says what the file is, not a quoted 'an unknown key'."""
    with pytest.raises(SceneError) as exc:
        batch.load_manifest(FIG6)
    msg = str(exc.value)
    assert exc.value.key == "params"
    assert msg.startswith("params: got an unknown key, expected one of scene, command")
    assert "looks like a scene, not a manifest" in msg and "'an unknown key'" not in msg


def test_a_misspelt_or_missing_manifest_key_is_named(tmp_path):
    with pytest.raises(SceneError) as exc:
        batch.load_manifest(write_manifest(tmp_path, "command: steady\ngrid: {params.c2: [1]}\noutpt: a.h5\n"))
    assert str(exc.value).endswith("(did you mean 'output'?)")
    with pytest.raises(SceneError) as exc:
        batch.load_manifest(write_manifest(tmp_path, "command: steady\ngrid: {params.c2: [1]}\n", "m2.yaml"))
    assert str(exc.value).startswith("output: got nothing (the key is missing)")


def test_broken_manifest_yaml_is_named_in_words(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text("command: [steady\n", encoding="utf-8")
    with pytest.raises(SceneError) as exc:
        batch.load_manifest(p)
    assert ": got broken YAML, expected valid YAML: " in str(exc.value), str(exc.value)


def test_manifest_errors_are_one_line_exit_2(tmp_path):
    cases = [
        "command: steady\ngrid: {params.cc: [1, 2]}\noutput: 'x{params.c2}.h5'\n",   # unknown scene key
        "command: steady\ngrid: {params.c2: [1, 2]}\noutput: 'x{params.cc}.h5'\n",   # unknown template field
        "command: steady\ngrid: {params.c2: [0.01, 0.010001]}\noutput: 'x{params.c2:.2f}.h5'\n",  # same file
    ]
    for i, body in enumerate(cases):
        r = run_batch(write_manifest(tmp_path, body, f"m{i}.yaml"), "--folder", tmp_path / "out", "--jobs", 1)
        assert r.exit_code == 2, r.output
        assert r.output.startswith("Error: ") and r.output.count("\n") == 1, r.output
    assert not list((tmp_path / "out").glob("*.h5"))


# ------------------------------------------------------------------ runs
def test_records_equal_the_library_and_a_shell_run(tmp_path):
    out = tmp_path / "out"
    r = run_batch(write_manifest(tmp_path, GRID), "--folder", out, "--jobs", 1, "--format", "json", "-q")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["counts"] == {"done": 6, "skipped": 0, "failed": 0}
    for rec in doc["runs"]:
        assert {"overrides", "status", "exit_code", "seconds", "output", "results"} <= set(rec)
        assert rec["status"] == "done" and rec["exit_code"] == 0
        n, n_stable = reference_counts(rec["overrides"])
        assert (rec["results"]["n_states"], rec["results"]["n_stable"]) == (n, n_stable)
        assert Path(rec["output"]).is_file()
    # a point equals the same command run on its own: same JSON, same arrays in the file
    rec = doc["runs"][4]
    sets = [a for k, v in rec["overrides"].items() for a in ("--set", batch.override_text(k, v))]
    alone = tmp_path / "alone.h5"
    shell = CliRunner().invoke(cli, ["steady", str(FIG6), "--all-roots", *sets, "-o", str(alone),
                                     "--format", "json"])
    assert shell.exit_code == 0, shell.output
    assert batch.digest("steady", json.loads(shell.stdout), ["--all-roots"]) == rec["results"]
    from pendres import io_hdf5
    a, b = io_hdf5.read(alone), io_hdf5.read(rec["output"])
    for name in ("a1", "a2", "theta1", "theta2", "stable", "eigenvalue_real"):
        np.testing.assert_array_equal(a[name], b[name])
    assert b["attrs"]["command_line"].startswith(f"pendres steady {FIG6} --all-roots --set params.c2=")


def test_one_failing_point_does_not_stop_the_others(tmp_path):
    body = """command: simulate
set: [time.end=20, "outputs.series=[]"]
points:
  - {params.c2: 0.002}
  - {params.c2: -1}              # refused by the scene's validation
  - {solver.max_steps: 5, params.c2: 0.003}   # runs, stops early: exit 3, file complete = 0
  - {params.c2: 0.02}
output: "run_c2={params.c2}_{scene}.h5"
"""
    m = write_manifest(tmp_path, body)
    r = run_batch(m, "--folder", tmp_path / "o2", "--jobs", 1, "--format", "json")
    assert r.exit_code == 1, r.output
    runs = json.loads(r.stdout)["runs"]
    assert [x["status"] for x in runs] == ["done", "failed", "failed", "done"]
    assert [x["exit_code"] for x in runs] == [0, 2, 3, 0]
    assert runs[1]["message"] == "params.c2: got -1.0, expected c2 >= 0 (damping cannot be negative)"
    assert runs[1]["output"] is None
    assert "integration stopped" in runs[2]["message"]
    assert runs[2]["results"]["complete"] is False
    from pendres import io_hdf5
    assert io_hdf5.read_attr(runs[2]["output"], "complete") == 0
    assert runs[3]["results"]["complete"] is True and runs[3]["results"]["t_final"] == 20.0
    assert "2 failed" in r.stderr and "params.c2=-1 -> params.c2: got -1.0" in r.stderr
    # a re-run redoes only the failed ones (the partial file is not counted complete)
    r2 = run_batch(m, "--folder", tmp_path / "o2", "--jobs", 1, "--format", "json")
    assert [x["status"] for x in json.loads(r2.stdout)["runs"]] == ["skipped", "failed", "failed", "skipped"]


def test_resume_after_sigkill(tmp_path):
    body = """command: steady
options: [--all-roots]
grid:
  params.c2: {from: 0.002, to: 0.02, num: 4}
  params.sigma2: {from: -0.08, to: -0.01, num: 8}
output: "c2={params.c2:.4f}_s2={params.sigma2:+.4f}.h5"
"""
    m = write_manifest(tmp_path, body)
    folder = tmp_path / "killed"
    cmd = [sys.executable, "-m", "pendres.cli.main", "batch", str(m), "--folder", str(folder),
           "--jobs", "1", "--format", "json"]
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while len(list(folder.glob("*.h5.json"))) < 3 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    recorded = sorted(folder.glob("*.h5.json"))
    assert 3 <= len(recorded) < 32, "the batch should have been killed mid-run"
    kept = {p.with_suffix(""): p.with_suffix("").stat().st_mtime_ns for p in recorded}
    # nothing partial counts as complete: every .part is an unfinished write, no record without a file
    assert all(p.is_file() for p in kept)
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    runs = json.loads(r.stdout)["runs"]
    skipped = {Path(x["output"]) for x in runs if x["status"] == "skipped"}
    assert skipped == set(kept)
    assert all(x["status"] == "done" for x in runs if Path(x["output"]) not in kept)
    assert {p: p.stat().st_mtime_ns for p in kept} == kept   # not recomputed
    full = subprocess.run([*cmd[:4], str(m), "--folder", str(tmp_path / "full"), "--jobs", "1",
                           "--format", "json"], env=ENV, capture_output=True, text=True, timeout=600)
    ref = json.loads(full.stdout)["runs"]
    assert [x["results"] for x in runs] == [x["results"] for x in ref]
    assert [x["overrides"] for x in runs] == [x["overrides"] for x in ref]


def test_collect_gives_a_labelled_cube(tmp_path):
    xr = pytest.importorskip("xarray")
    cube = tmp_path / "cube.h5"
    r = run_batch(write_manifest(tmp_path, GRID), "--folder", tmp_path / "out", "--jobs", 1,
                  "--collect", cube, "--format", "json", "-q")
    assert r.exit_code == 0, r.output
    runs = json.loads(r.stdout)["runs"]
    with xr.open_dataset(cube, engine="h5netcdf") as ds:
        assert ds["n_stable"].dims == ("c2", "sigma2")
        np.testing.assert_array_equal(ds["c2"].values, [0.002, 0.016])
        np.testing.assert_allclose(ds["sigma2"].values, np.linspace(-0.06, -0.02, 3), rtol=0, atol=1e-15)
        assert ds.attrs["complete"] == 1 and ds.attrs["command"] == "steady"
        for rec in runs:
            at = {"c2": rec["overrides"]["params.c2"], "sigma2": rec["overrides"]["params.sigma2"]}
            n, n_stable = reference_counts(rec["overrides"])
            assert ds["n_states"].sel(at).item() == n == rec["results"]["n_states"]
            assert ds["n_stable"].sel(at).item() == n_stable
            assert ds["a2_max_stable"].sel(at).item() == rec["results"]["a2_max_stable"]
            assert ds["failed"].sel(at).item() == 0


def test_collect_of_a_list_with_a_failure(tmp_path):
    xr = pytest.importorskip("xarray")
    body = """command: steady
points: [{params.c2: 0.002}, {params.c2: -1}, {params.c2: 0.02, params.sigma2: -0.03}]
output: "c2={params.c2}.h5"
"""
    cube = tmp_path / "list.h5"
    r = run_batch(write_manifest(tmp_path, body), "--folder", tmp_path / "o", "--jobs", 1, "--collect", cube)
    assert r.exit_code == 1
    with xr.open_dataset(cube, engine="h5netcdf") as ds:
        assert ds["n_stable"].dims == ("run",)
        np.testing.assert_array_equal(ds["params_c2"].values, [0.002, -1, 0.02])
        np.testing.assert_array_equal(ds["params_sigma2"].values[[0, 1]], [np.nan, np.nan])
        assert ds["params_sigma2"].values[2] == -0.03
        np.testing.assert_array_equal(ds["failed"].values, [0, 1, 0])
        assert np.isnan(ds["n_stable"].values[1]) and ds.attrs["complete"] == 0
        assert ds["n_stable"].values[0] == reference_counts({"params.c2": 0.002})[1]


@pytest.mark.slow
def test_dask_local_cluster_gives_the_records_of_the_local_pool(tmp_path):
    distributed = pytest.importorskip("distributed")
    m = write_manifest(tmp_path, GRID)

    def records(*args):
        r = run_batch(m, *args, "--format", "json", "-q")
        assert r.exit_code == 0, r.output
        return [{k: v for k, v in x.items() if k not in ("seconds", "output")} | {"file": Path(x["output"]).name}
                for x in json.loads(r.stdout)["runs"]]

    pool = records("--folder", tmp_path / "pool", "--jobs", "2")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        dask = records("--folder", tmp_path / "dask", "--scheduler", cluster.scheduler_address)
    assert dask == pool


def test_shipped_manifest_has_200_distinct_steady_points(tmp_path):
    m = batch.load_manifest(ROOT / "configs" / "batch.yaml", folder=str(tmp_path))
    assert m.command == "steady" and len(m.points) >= 200
    assert [k for k, _ in m.grid] == ["params.c2", "params.sigma2"]
    todo = batch.tasks(m)   # refuses two points with one file name
    assert len({t.output for t in todo}) == len(m.points) and not any(t.message for t in todo)
    assert all(t.output.startswith(str(tmp_path)) for t in todo)


def test_readme_manifest_runs_and_matches_the_library(tmp_path):
    import re
    readme = (ROOT / "README.md").read_text()
    text = re.search(r"The equivalent manifest:\n\n```yaml\n(.*?)```", readme, re.S).group(1)
    m = tmp_path / "readme.yaml"
    m.write_text(text.replace("scene: fig6.yaml", f"scene: {FIG6}"))
    r = run_batch(m, "--folder", tmp_path / "out", "--jobs", 1, "--format", "json", "-q")
    assert r.exit_code == 0, r.output
    runs = json.loads(r.stdout)["runs"]
    assert [x["overrides"] for x in runs] == [{"params.c2": v} for v in (0.002, 0.008, 0.016)]
    for x in runs:
        assert (x["results"]["n_states"], x["results"]["n_stable"]) == reference_counts(x["overrides"])


def test_collect_with_a_grid_of_coefficient_sets(tmp_path):
    xr = pytest.importorskip("xarray")
    body = """command: steady
options: [--all-roots]
grid:
  coefficients: [derived, paper]
  params.c2: [0.002, 0.02]
output: "{coefficients}_c2={params.c2}.h5"
"""
    cube = tmp_path / "sets.h5"
    r = run_batch(write_manifest(tmp_path, body), "--folder", tmp_path / "o", "--jobs", 1, "--collect", cube)
    assert r.exit_code == 0, r.output
    with xr.open_dataset(cube, engine="h5netcdf") as ds:
        assert [v.decode() for v in ds["coefficients"].values] == ["derived", "paper"]
        for name in ("derived", "paper"):
            for c2 in (0.002, 0.02):
                n, n_stable = reference_counts({"coefficients": name, "params.c2": c2})
                at = {"coefficients": name.encode(), "c2": c2}
                assert ds["n_states"].sel(at).item() == n and ds["n_stable"].sel(at).item() == n_stable


def test_summary_counts_the_verdicts_of_verify_runs():
    # digests of verify documents, and the summary line summing them over the runs
    from pendres import batch
    from pendres.verify import VERDICTS
    doc = {"ok": False, "states": [{"stable": True, "verdict": "moved", "error": 0.05}],
           "cycles": [{"verdict": "confirmed", "error": 0.01}], "starts": [],
           "counts": {"moved": 1, "confirmed": 1}}
    d = batch.digest("verify", doc)
    assert {f"n_{v}" for v in VERDICTS} <= set(d) and d["n_moved"] == 1 and d["n_cycles"] == 1
    assert d["max_error"] == 0.05
    records = [{"index": i, "overrides": {}, "status": "done", "exit_code": 1, "results": d,
                "message": ""} for i in range(2)]
    text = batch.summary_table(records, 1.0)
    assert "verdicts over 2 run(s): 2 confirmed, 2 moved, 0 undecided" in text


# ------------------------------------------------------------------ resume keyed on the point
def _cube(path):
    """Every variable of a collection, with its coordinates (the reference for a resume)."""
    from pendres import io_hdf5
    d = io_hdf5.read(path)
    return {k: np.asarray(v).tolist() for k, v in d.items() if k != "attrs"}


def test_resume_of_a_reordered_grid_equals_a_redo(tmp_path):
    """A skipped point takes its labels from the manifest, never from its old record: the
    grid [0.002, 0.016] run once, then reordered, resumed and collected, equals the
    reordered grid recomputed with --redo (n_states [1, 3] over c2 [0.016, 0.002])."""
    body = "command: steady\noptions: [--all-roots]\ngrid:\n  params.c2: {}\noutput: 'c2={{params.c2}}.h5'\n"
    first = write_manifest(tmp_path, body.format("[0.002, 0.016]"), "a.yaml")
    again = write_manifest(tmp_path, body.format("[0.016, 0.002]"), "b.yaml")
    out = tmp_path / "out"
    assert run_batch(first, "--folder", out, "-j", 1, "-q", "--collect", tmp_path / "a.h5").exit_code == 0
    r = run_batch(again, "--folder", out, "-j", 1, "-q", "--collect", tmp_path / "b.h5", "--format", "json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["counts"] == {"done": 0, "skipped": 2, "failed": 0}
    assert run_batch(again, "--folder", tmp_path / "redo", "-j", 1, "-q", "--redo",
                     "--collect", tmp_path / "c.h5").exit_code == 0
    resumed, redone = _cube(tmp_path / "b.h5"), _cube(tmp_path / "c.h5")
    assert resumed == redone
    assert resumed["c2"] == [0.016, 0.002]
    assert resumed["n_states"] == [reference_counts({"params.c2": c})[0] for c in (0.016, 0.002)]


def test_resume_keys_on_resolved_paths_and_content(tmp_path, monkeypatch):
    """`out`, `./out`, an absolute path and a run from another folder resume the same points;
    a changed scene text (same path) or a changed override redoes them."""
    scene = tmp_path / "scene.yaml"
    scene.write_text(FIG6.read_text())
    m = tmp_path / "m.yaml"
    m.write_text("scene: scene.yaml\ncommand: steady\ngrid:\n  params.c2: [0.002, 0.016]\n"
                 "output: 'c2={params.c2}.h5'\n")
    monkeypatch.chdir(tmp_path)

    def counts(*args, manifest="m.yaml"):
        r = run_batch(manifest, *args, "-j", 1, "-q", "--format", "json")
        assert r.exit_code == 0, r.output
        return json.loads(r.stdout)["counts"]

    assert counts("--folder", "out") == {"done": 2, "skipped": 0, "failed": 0}
    assert counts("--folder", "./out")["skipped"] == 2
    assert counts("--folder", str(tmp_path / "out") + "/")["skipped"] == 2
    sub = tmp_path / "elsewhere"
    sub.mkdir()
    monkeypatch.chdir(sub)
    assert counts("--folder", "../out", manifest="../m.yaml")["skipped"] == 2
    scene.write_text(FIG6.read_text() + "\n# the same scene, another text\n")
    assert counts("--folder", "../out", manifest="../m.yaml") == {"done": 2, "skipped": 0, "failed": 0}


@pytest.mark.parametrize("record", ["[]", "3", '"done"', "null", '{"status": "done"}',
                                    '{"status": "done", "key": 1, "results": []}', "[" * 100000])
def test_a_record_that_is_not_a_record_is_redone(tmp_path, record):
    m = write_manifest(tmp_path, "command: steady\ngrid:\n  params.c2: [0.002]\noutput: 'c2={params.c2}.h5'\n")
    out = tmp_path / "out"
    assert run_batch(m, "--folder", out, "-j", 1, "-q").exit_code == 0
    (out / "c2=0.002.h5.json").write_text(record)
    r = run_batch(m, "--folder", out, "-j", 1, "-q", "--format", "json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["counts"] == {"done": 1, "skipped": 0, "failed": 0}
