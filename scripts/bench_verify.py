"""Benchmark of the full-ODE judge: settled runs per second, parallel speed-up of the
process pool, and the overhead per task of a local Dask cluster.

    python scripts/bench_verify.py          # writes the "verify" section of docs/benchmarks.md

Every figure is a ratio against a baseline timed in the same run:

* measurement overhead: ``attractor.measure`` (integration + demodulation + settling
  tests) against ``simulate`` of the same time span without output (the bare integrator);
* speed-up: the same task list on ``Executor(jobs=2)`` against ``Executor(jobs=1)``;
* Dask: the same tasks on a LocalCluster (1 worker process, 1 thread, loopback) against
  the serial run; the difference divided by the number of tasks is the overhead per task.
"""

from __future__ import annotations

import os
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

from pendres import models  # noqa: E402
from pendres.attractor import Settle, measure  # noqa: E402
from pendres.config import load_scene  # noqa: E402
from pendres.executor import Executor  # noqa: E402
from pendres.params import Outputs, TimeGrid  # noqa: E402
from pendres.simulation import simulate  # noqa: E402
from pendres.verify import Task, random_starts, run_task, warm  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
N_RANDOM = 10
REPEAT = 6


def burn(n: int) -> int:
    """CPU-bound pure Python with no shared state: the speed-up the machine allows."""
    s = 0
    for i in range(n):
        s += i * i
    return s


def fig4_tasks():
    """The Fig. 4 scene (the Fig. 3 point): its stable states, rest and N_RANDOM random starts."""
    sc = load_scene(ROOT / "configs" / "fig4.yaml")
    model = models.get(sc.model)
    st = model.solve(model.flow(sc.params, sc.coefficients))
    ys = [np.array(model.reconstruct(sc.params, st.cartesian[k], 0.0))
          for k in range(int(st.count)) if st.stable[k]]
    ys += [np.zeros(4), *random_starts(sc.params, N_RANDOM, seed=0)]
    return sc, [Task(sc.params, tuple(float(v) for v in y), Settle(), sc.solver) for y in ys]


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def cpu_timed(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


#: Short runs for the Dask overhead: the run itself is ~1 ms, so the difference is Dask's.
N_SHORT = 200
SHORT = Settle(window=20.0, t_max=40.0)


def main():
    sc, tasks = fig4_tasks()
    warm(sc.params)
    t_serial, serial = timed(lambda: Executor(jobs=1).run(tasks, run_task))
    c_serial, _ = cpu_timed(lambda: Executor(jobs=1).run(tasks, run_task))
    t_int = sum(r.t_end for r in serial)
    kinds = {k: sum(r.kind == k for r in serial) for k in ("steady", "modulated", "escaped", "unsettled")}
    # bare integrator over the same spans (no samples, no extrema)
    t_bare, _ = timed(lambda: [simulate(t.params, np.asarray(t.y0), TimeGrid(end=r.t_end, samples=2),
                                        t.solver, Outputs(series=(), extrema=()))
                               for t, r in zip(tasks, serial)])
    ex2 = Executor(jobs=2, warm=partial(warm, sc.params))
    t_pool, pooled = timed(lambda: ex2.run(tasks, run_task))
    same_pool = [a.as_dict() for a in pooled] == [a.as_dict() for a in serial]
    # speed-up on a longer list (pool start-up and warm-up, ~0.5 s, amortised)
    many = tasks * REPEAT
    t_many1, _ = timed(lambda: Executor(jobs=1).run(many, run_task))
    t_many2, _ = timed(lambda: ex2.run(many, run_task))
    burns = [2_000_000] * 8
    t_burn1, _ = timed(lambda: Executor(jobs=1).run(burns, burn))
    t_burn2, _ = timed(lambda: Executor(jobs=2).run(burns, burn))

    dask_rows = ""
    try:
        import distributed
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                      host="127.0.0.1", dashboard_address=None) as cluster:
            exd = Executor(scheduler=cluster.scheduler_address, warm=partial(warm, sc.params))
            exd.run(tasks[:1], run_task)             # connect once, warm the worker
            t_dask, viad = timed(lambda: exd.run(tasks, run_task))
            short = [Task(t.params, t.y0, SHORT, t.solver) for t in (tasks * N_SHORT)[:N_SHORT]]
            t_short_dask, _ = timed(lambda: exd.run(short, run_task))
        t_short, _ = timed(lambda: Executor(jobs=1).run(short, run_task))
        same_dask = [a.as_dict() for a in viad] == [a.as_dict() for a in serial]
        over = (t_short_dask - t_short) / N_SHORT
        dask_rows = (f"| same tasks on a Dask LocalCluster (1 worker, 1 thread, loopback) | "
                     f"{t_dask:.2f} s | {t_dask / t_serial:.2f} |\n")
        dask_rows += (f"| {N_SHORT} short runs (t_max = {SHORT.t_max:g}) serially | {t_short:.2f} s | "
                      f"{t_short / t_serial:.2f} |\n"
                      f"| the same {N_SHORT} short runs on the Dask LocalCluster | {t_short_dask:.2f} s | "
                      f"{t_short_dask / t_serial:.2f} |\n")
        dask_text = (f"Dask overhead per task beyond the run itself (the {N_SHORT} short runs on Dask "
                     f"minus serially, per task): {1e3 * over:.1f} ms "
                     f"(target < 20 ms: {'met' if over < 0.020 else 'NOT met'}); "
                     f"results identical to the serial run: {same_dask}.")
    except ImportError:
        dask_text = "Dask: not installed (pip install '.[cluster]'), not measured."

    load = os.getloadavg()[0]
    speedup = t_many1 / t_many2
    body = f"""## verify (`python scripts/bench_verify.py`)

Fig. 4 scene at the Fig. 3 point (sigma1 = -0.005, sigma2 = -0.03, derived coefficients):
{len(tasks)} full-ODE runs (its {len(tasks) - 1 - N_RANDOM} stable states, rest, {N_RANDOM} random starts),
each integrated until settled (default `Settle`, rtol 1e-9): {kinds['steady']} steady,
{kinds['modulated']} modulated, {kinds['unsettled']} unsettled, {kinds['escaped']} escaped;
{t_int:.0f} time units in all.

| run | wall time | ratio |
|---|---|---|
| `Executor(jobs=1)`: measure every run, serially | {t_serial:.2f} s | 1 |
| bare integrator (`simulate`, no output) over the same spans | {t_bare:.2f} s | {t_bare / t_serial:.2f} |
| `Executor(jobs=2)`: local process pool | {t_pool:.2f} s | {t_pool / t_serial:.2f} |
{dask_rows}| the task list {REPEAT} times, `Executor(jobs=1)` | {t_many1:.2f} s | {t_many1 / t_serial:.2f} |
| the task list {REPEAT} times, `Executor(jobs=2)` | {t_many2:.2f} s | {t_many2 / t_serial:.2f} |

Settled full-ODE runs per second per core: {len(tasks) / c_serial:.2f} by CPU time
({len(tasks) / t_serial:.2f} by wall time; {t_int / c_serial:.0f} time units per CPU second). The demodulation and settling tests cost
{100 * (t_serial - t_bare) / t_serial:.0f} % of a run.

Parallel speed-up on 2 processes against 1 ({len(many)} runs, pool start-up included):
{speedup:.2f}x (target >= 1.7x:
{'met' if speedup >= 1.7 else 'NOT met'}; 1-minute load average during the run {load:.1f} on
{os.cpu_count()} cores: other processes share the cores; a control, 8 pure-Python loops with
nothing shared, ran {t_burn1 / t_burn2:.2f}x faster on 2 processes than on 1 in the same run,
the most this machine gave at the time). Results identical to the serial
run: {same_pool}. {dask_text}

`pendres sweep configs/fig4.yaml --verify --verify-num 41` (target < 60 s): not measured,
the sweep integration is not built yet."""
    benchlib.write_section("verify", body)


if __name__ == "__main__":
    main()
