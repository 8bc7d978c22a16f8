"""The Dask conventions, on a real loopback cluster (127.0.0.1, several single-threaded
worker processes): ``--scheduler``, ``--scheduler-file`` and ``DASK_SCHEDULER_ADDRESS`` all
reach it, the dashboard's link goes to stderr (not with -q), the numbers are those of a run
in this process, and tiny tasks are chunked.

References: the serial run (``--jobs 1``) of the same command; the chunk rule's arithmetic
(overhead / (share x task time)).
"""

from __future__ import annotations

import json
import math

import pytest
from click.testing import CliRunner

from pendres.cli.main import cli
from pendres.executor import DASK_TASK_OVERHEAD_S, OVERHEAD_SHARE, SCHEDULER_ENV, chunk_size

from conftest import ROOT

distributed = pytest.importorskip("distributed")

CFG = ROOT / "configs"


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address="127.0.0.1:0") as c:
        yield c


def manifest(tmp_path, n=4):
    p = tmp_path / "m.yaml"
    p.write_text(f"scene: {CFG / 'fig6.yaml'}\ncommand: steady\noptions: [--all-roots]\n"
                 f"grid: {{params.c2: {{from: 0.002, to: 0.02, num: {n}}}}}\n"
                 f"output: 'c2={{params.c2:.4f}}.h5'\nfolder: {tmp_path / 'runs'}\n")
    return str(p)


def results(stdout):
    return [(r["overrides"], r["results"]) for r in json.loads(stdout)["runs"]]


def invoke(args, env=None):
    return CliRunner().invoke(cli, [str(a) for a in args], env=env)


@pytest.mark.slow
def test_batch_reaches_the_cluster_three_ways(cluster, tmp_path):
    m = manifest(tmp_path)
    serial = invoke(["batch", m, "--jobs", "1", "--format", "json", "--redo", "-q"])
    assert serial.exit_code == 0, serial.output
    address = cluster.scheduler_address
    sfile = tmp_path / "scheduler.json"
    sfile.write_text(json.dumps({"address": address, "type": "Scheduler"}))
    for how, extra, env in (("--scheduler", ["--scheduler", address], None),
                            ("--scheduler-file", ["--scheduler-file", sfile], None),
                            (SCHEDULER_ENV, [], {SCHEDULER_ENV: address})):
        r = invoke(["batch", m, "--format", "json", "--redo", *extra], env=env)
        assert r.exit_code == 0, (how, r.output)
        assert f"Dask cluster at {address}: dashboard http://127.0.0.1:" in r.stderr, (how, r.stderr)
        assert results(r.stdout) == results(serial.stdout), how
    # -q: nothing on stderr, the dashboard line included
    r = invoke(["batch", m, "--format", "json", "--redo", "-q"], env={SCHEDULER_ENV: address})
    assert r.exit_code == 0 and r.stderr == "", r.stderr
    # --jobs given: local processes, the environment's scheduler is not used
    r = invoke(["batch", m, "--format", "json", "--redo", "--jobs", "1"], env={SCHEDULER_ENV: address})
    assert r.exit_code == 0 and "Dask" not in r.stderr


@pytest.mark.slow
def test_verify_on_the_cluster_gives_the_serial_numbers(cluster, tmp_path):
    args = ["verify", CFG / "fig4.yaml", "--set", "params.sigma1=-0.03", "--starts", "0", "--t-max", "300",
            "--format", "json"]
    serial = invoke([*args, "--jobs", "1", "-q"])
    sfile = tmp_path / "scheduler.json"
    sfile.write_text(json.dumps({"address": cluster.scheduler_address}))
    dask = invoke([*args, "--scheduler-file", sfile])
    assert serial.exit_code == dask.exit_code, dask.output
    assert "dashboard" in dask.stderr
    a, b = json.loads(serial.stdout), json.loads(dask.stdout)
    assert a["states"] == b["states"] and a["starts"] == b["starts"]


def test_scheduler_options_are_refused_with_one_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    for extra, env, key in (
            (["--scheduler-file", tmp_path / "missing.json"], None, "--scheduler-file"),
            (["--scheduler-file", bad], None, "--scheduler-file"),
            (["--scheduler", "tcp://127.0.0.1:1", "--scheduler-file", bad], None, "--scheduler-file"),
            ([], {SCHEDULER_ENV: "not-an-address"}, SCHEDULER_ENV)):
        r = invoke(["verify", CFG / "fig4.yaml", *extra], env=env)
        assert r.exit_code == 2, r.output
        assert r.stderr.startswith(f"Error: {key}: got ") and r.stderr.count("\n") == 1, r.stderr


def test_tiny_tasks_are_chunked_below_the_overhead_share():
    for seconds in (1e-4, 1e-3, 5e-3, 2e-2):
        for n, slots in ((10, 8), (210, 4), (5000, 64)):
            size = chunk_size(n, slots, cap=16, task_seconds=seconds)
            assert 1 <= size <= n
            if size < n:   # one chunk's scheduling cost against its work
                assert DASK_TASK_OVERHEAD_S / (size * seconds) <= OVERHEAD_SHARE + 1e-12
    # long runs (a full-ODE run: 0.1 s and more) keep the load-balancing chunks
    assert chunk_size(40, 8, cap=16, task_seconds=0.2) == math.ceil(40 / 32)
    assert chunk_size(40, 8, cap=16) == math.ceil(40 / 32)
