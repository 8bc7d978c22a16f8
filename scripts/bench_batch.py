"""Benchmark of `pendres batch`: a grid of `steady` points in one process per worker
against one `pendres steady` process per point; per-task overhead of the executor
(local pool and Dask); warm start-up of a single command.

    python scripts/bench_batch.py              # writes the "batch" section of docs/benchmarks.md
    python scripts/bench_batch.py --points 40  # a quicker, smaller grid

Every timing is a wall time on this machine in this run; the ratios are what the
targets are about (batch >= 20x faster than separate processes; overhead < 5 ms).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "PYTHONPATH": str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}
PENDRES = [sys.executable, "-m", "pendres.cli.main"]


def manifest(folder: Path, n_c2: int, n_s2: int) -> Path:
    """The shipped configs/batch.yaml, resized to n_c2 x n_s2 points."""
    text = (ROOT / "configs" / "batch.yaml").read_text()
    text = text.replace("scene: fig6.yaml", f"scene: {ROOT / 'configs' / 'fig6.yaml'}")
    text = text.replace("num: 10}", f"num: {n_c2}}}").replace("num: 21}", f"num: {n_s2}}}")
    p = folder / "bench.yaml"
    p.write_text(text)
    return p


def timed(cmd) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed ({r.returncode}): {r.stderr.strip()}")
    return dt, r


def separate_processes(tasks) -> tuple[float, list[dict]]:
    """Each point as its own `pendres steady ...` process, one after the other."""
    from pendres import batch
    t0 = time.perf_counter()
    results = []
    for t in tasks:
        _, r = timed([*PENDRES, t.command, *t.args])
        results.append(batch.digest(t.command, json.loads(r.stdout), t.args))
    return time.perf_counter() - t0, results


def executor_overhead(jobs: int, scheduler: str | None = None, n: int = 400) -> dict:
    """Per-task cost of the executor itself: ``n`` tasks that do no work (points refused
    before running: ``run_task`` returns their record at once) through the same
    ``Executor.run`` and ``run_task`` as a batch; jobs x the mean interval between
    completions once every worker has started (the first 2 x jobs are left out)."""
    import functools

    from pendres import batch
    from pendres.cli import batch as cli_batch
    from pendres.executor import Executor
    tasks = [batch.Task(index=i, command="steady", args=["--set", f"params.c2={i}"], overrides={"params.c2": i},
                        output=None, message="no work") for i in range(n)]
    stamps = []
    ex = Executor(jobs=jobs, scheduler=scheduler,
                  warm=functools.partial(cli_batch.warm, "steady", str(ROOT / "configs" / "fig6.yaml")))
    t0 = time.perf_counter()
    recs = ex.run(tasks, cli_batch.run_task, progress=lambda done, total: stamps.append(time.perf_counter()))
    wall = time.perf_counter() - t0
    assert [r["index"] for r in recs] == list(range(n))
    skip = 2 * jobs
    interval = (stamps[-1] - stamps[skip - 1]) / (len(stamps) - skip)
    return {"wall": wall, "overhead": jobs * interval}


def startup(repeat: int) -> dict:
    fig3 = str(ROOT / "configs" / "fig3.yaml")
    cmds = {
        "pendres steady configs/fig3.yaml": [*PENDRES, "steady", fig3],
        "pendres --help": [*PENDRES, "--help"],
        "python -c 'import numpy, scipy.linalg, numba, h5py'":
            [sys.executable, "-c", "import numpy, scipy.linalg, numba, h5py"],
        "python -c pass": [sys.executable, "-c", "pass"],
    }
    out = {name: min(timed(cmd)[0] for _ in range(repeat)) for name, cmd in cmds.items()}
    from pendres.cli.batch import invoke
    invoke("steady", [fig3])
    out["the same command in a warm process"] = benchlib.best_of(lambda: invoke("steady", [fig3]), repeat=20)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=200, help="grid points (10 values of c2 x points/10 of sigma2)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--separate", type=int, default=None,
                    help="time only the first N points as separate processes (default: all) and "
                         "scale their time to all points")
    args = ap.parse_args()
    from pendres import batch
    n_s2 = max(1, args.points // 10)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        m = manifest(tmp, 10, n_s2)
        man = batch.load_manifest(m, folder=str(tmp / "separate"))
        (tmp / "separate").mkdir()
        tasks = batch.tasks(man)
        n = len(tasks)

        t_batch = {}
        runs = {}
        for jobs in (1, 2):
            folder = tmp / f"batch{jobs}"
            t_batch[jobs], r = timed([*PENDRES, "batch", str(m), "--jobs", str(jobs), "--folder", str(folder),
                                      "--format", "json", "-q"])
            runs[jobs] = json.loads(r.stdout)["runs"]
        k = min(args.separate or n, n)
        t_sep, sep_results = separate_processes(tasks[:k])
        t_sep *= n / k
        for jobs in (1, 2):
            assert [x["results"] for x in runs[jobs][:k]] == sep_results, "batch and shell runs disagree"

        serial = executor_overhead(1)
        pool = executor_overhead(2)
        try:
            from distributed import LocalCluster
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                              dashboard_address=None) as cluster:
                dask = executor_overhead(2, scheduler=cluster.scheduler_address)
        except ImportError:  # pragma: no cover
            dask = None
        start = startup(args.repeat)

    per_sep = t_sep / n
    rows = [
        f"| {n} separate `pendres steady` processes, one after the other"
        + (f" ({k} timed, scaled to {n})" if k < n else "") + f" | {t_sep:.1f} s | {per_sep * 1e3:.0f} ms | 1 |",
        f"| `pendres batch --jobs 1` (one process) | {t_batch[1]:.1f} s | {t_batch[1] / n * 1e3:.0f} ms | "
        f"{t_sep / t_batch[1]:.1f} |",
        f"| `pendres batch --jobs 2` (local pool, 2 workers) | {t_batch[2]:.1f} s | {t_batch[2] / n * 1e3:.0f} ms | "
        f"{t_sep / t_batch[2]:.1f} |",
    ]
    task = statistics.fmean(x["seconds"] for x in runs[1][2:])
    over = [
        f"| {name} | {d['overhead'] * 1e3:.2f} ms | {d['overhead'] / task * 100:.1f} % |"
        for name, d in (("in this process (`--jobs 1`)", serial), ("local pool, 2 workers", pool),
                        ("Dask `LocalCluster`, 2 workers (loopback)", dask)) if d is not None
    ]
    base = start["python -c pass"]
    st = [f"| `{k}` | {v * 1e3:.0f} ms |" for k, v in start.items()]
    target = t_sep / t_batch[1] >= 20 and pool["overhead"] < 5e-3
    body = f"""## batch (`python scripts/bench_batch.py`)

{n} `steady` points of `configs/batch.yaml` resized to 10 x {n_s2} (c2 x sigma2 on the Fig. 6
scene, `--all-roots`, one HDF5 file per point), every run's results checked equal between
the batch and the separate processes{f" (the first {k} points were run as separate processes, their time scaled to {n})" if k < n else ""}.

| run | wall | per point | speed-up |
|---|---|---|---|
{chr(10).join(rows)}

Per-task overhead of the executor beyond the task: 400 tasks that do no work through the same
`Executor.run` and `run_task` as a batch (task and record pickled, sent, returned, progress
reported); jobs x the mean interval between completions once the workers have started. For
scale: one `steady` point (scene, solve, HDF5 file, JSON, record) takes {task * 1e3:.1f} ms
inside a worker.

| executor | overhead per task | of one `steady` point |
|---|---|---|
{chr(10).join(over)}

Warm start-up (best of {args.repeat}; `python -c pass` alone: {base * 1e3:.0f} ms):

| command | wall |
|---|---|
{chr(10).join(st)}

Targets (`pendres batch --jobs 1` >= 20x faster than the separate processes, one after the
other: the same number of cores; local-pool overhead < 5 ms per task): {"met" if target else "NOT met"}. A separate process spends nearly all of its
time importing numpy, scipy, numba and h5py and loading the cached kernels; the work itself is
the last row.
"""
    benchlib.write_section("batch", body)


if __name__ == "__main__":
    main()
