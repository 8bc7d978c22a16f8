"""Benchmark of the full-ODE judge: settled runs per second, parallel speed-up of the
process pool, and the overhead per task of a local Dask cluster.

    python scripts/bench_verify.py          # writes the "verify" section of docs/benchmarks.md

Every figure is a ratio against a baseline timed in the same run:

* measurement overhead: ``attractor.measure`` (integration + demodulation + settling
  tests) against ``simulate`` of the same time span without output (the bare integrator);
* speed-up: the same task list on ``Executor(jobs=2)`` against ``Executor(jobs=1)``;
* Dask: the same tasks on a LocalCluster (1 worker process, 1 thread, loopback) against
  the serial run; the difference divided by the number of tasks is the overhead per task;
* ``pendres sweep configs/fig4.yaml --verify --verify-num 41`` (a subprocess, wall and
  CPU time) with ``--jobs 1`` and ``--jobs 2``, against the plain sweep;
* the adiabatic sweep (``--ode-sweep``) of Fig. 4 at the default rate, against the plain
  sweep, and how far its jumps move when the rate is halved (Fig. 4, and the phi
  resonance alone, where the slow flow is valid).
"""

from __future__ import annotations

import os
import resource
import subprocess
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


def run_cli(*args):
    """(wall s, CPU s of the child) of ``pendres *args`` in a subprocess (this checkout)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pendres.cli.main", *args], check=False, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def jumps_at(scene, parameter, start, stop, rate):
    from pendres.ode_sweep import ode_sweep_scene
    r = ode_sweep_scene(scene, parameter, start, stop, rate)
    return r, {d: [j["value"] for j in getattr(r, d)["jumps"]] for d in ("up", "down")}


def shift_text(a, b):
    """Largest move of matched jumps (same direction, in order) between two runs."""
    moves = [abs(x - y) for d in ("up", "down") for x, y in zip(a[d], b[d])]
    same = all(len(a[d]) == len(b[d]) for d in ("up", "down"))
    return (f"{max(moves):.2e}" if moves else "-") + ("" if same else " (different numbers of jumps)")


def sweep_checks() -> str:
    from pendres import sweeps
    from pendres.ode_sweep import DEFAULT_RATE
    from pendres.params import Axis
    fig4 = str(ROOT / "configs" / "fig4.yaml")
    run_cli("sweep", fig4, "--verify", "--verify-num", "2", "--jobs", "1")       # compile caches warm
    t_plain, c_plain = run_cli("sweep", fig4)
    load0 = os.getloadavg()[0]
    t_v1, c_v1 = run_cli("sweep", fig4, "--verify", "--verify-num", "41", "--jobs", "1")
    t_v2, c_v2 = run_cli("sweep", fig4, "--verify", "--verify-num", "41", "--jobs", "2")
    load1 = os.getloadavg()[0]
    run_cli("sweep", fig4, "--ode-sweep", "--rate", "0.01")                      # compile
    t_o, c_o = run_cli("sweep", fig4, "--ode-sweep")
    sc4 = load_scene(fig4)
    s4 = sweeps.sweep_scene(sc4, sc4.sweep)
    folds4 = ", ".join(f"{f.value:.5f}" for f in s4.folds)
    _, j4a = jumps_at(sc4, "sigma1", sc4.sweep.start, sc4.sweep.stop, DEFAULT_RATE)
    _, j4b = jumps_at(sc4, "sigma1", sc4.sweep.start, sc4.sweep.stop, DEFAULT_RATE / 2)
    phi = load_scene(ROOT / "configs" / "fig5.yaml", ("params.rx=0", "params.f2=0.0003"))
    s5 = sweeps.sweep_scene(phi, Axis("sigma2", -0.012, 0.004, 801))
    folds5 = sorted(f.value for f in s5.folds)
    rows5 = []
    prev = None
    for rate in (4e-7, 2e-7, 1e-7):
        _, j = jumps_at(phi, "sigma2", -0.008, 0.0, rate)
        up = j["up"][0] - folds5[1] if j["up"] else float("nan")
        down = folds5[0] - j["down"][0] if j["down"] else float("nan")
        rows5.append(f"| {rate:g} | {', '.join(f'{v:.5f}' for v in j['up']) or '-'} | {up:.2e} | "
                     f"{', '.join(f'{v:.5f}' for v in j['down']) or '-'} | {down:.2e} | "
                     f"{shift_text(prev, j) if prev else '-'} |")
        prev = j
    fmt = lambda js: ", ".join(f"{v:.5f}" for v in js) or "-"  # noqa: E731
    speed = t_v1 / t_v2
    return f"""`pendres sweep configs/fig4.yaml --verify --verify-num 41` (subprocess, compiled caches warm;
1-minute load average {load0:.1f} before, {load1:.1f} after, on {os.cpu_count()} cores):

| run | wall time | CPU time | ratio (wall) |
|---|---|---|---|
| `pendres sweep configs/fig4.yaml` (baseline) | {t_plain:.2f} s | {c_plain:.2f} s | 1 |
| `... --verify --verify-num 41 --jobs 1` | {t_v1:.2f} s | {c_v1:.2f} s | {t_v1 / t_plain:.2f} |
| `... --verify --verify-num 41 --jobs 2` | {t_v2:.2f} s | {c_v2:.2f} s | {t_v2 / t_plain:.2f} |
| `pendres sweep configs/fig4.yaml --ode-sweep` (rate {DEFAULT_RATE:g}, up and down) | {t_o:.2f} s | {c_o:.2f} s | {t_o / t_plain:.2f} |

Target < 60 s for `--verify --verify-num 41`: {'met' if min(t_v1, t_v2) < 60 else 'NOT met'}
({min(t_v1, t_v2):.1f} s); speed-up of `--jobs 2` against `--jobs 1`: {speed:.2f}x (target >= 1.7x:
{'met' if speed >= 1.7 else 'NOT met'} at this load; the verification alone, the time beyond the
baseline sweep: {(t_v1 - t_plain) / max(t_v2 - t_plain, 1e-9):.2f}x; the pure-Python control above gives the
most 2 processes gave at the time). Adiabatic sweep of Fig. 4, both directions,
target < 60 s: {'met' if t_o < 60 else 'NOT met'} ({t_o:.1f} s).

Jumps of the adiabatic sweep of Fig. 4 (sigma1 from {sc4.sweep.start:g} to {sc4.sweep.stop:g} and back;
refined folds of the slow flow at {folds4}): rate {DEFAULT_RATE:g}: up {fmt(j4a['up'])}, down {fmt(j4a['down'])};
rate {DEFAULT_RATE / 2:g}: up {fmt(j4b['up'])}, down {fmt(j4b['down'])}; halving the rate moves them by at most
{shift_text(j4a, j4b)}. (Fig. 4's resonance lies outside the slow flow's validity range, a2 > 0.5:
the full equations' branches are not the slow flow's; see the verify counts of the same sweep.)

The phi resonance alone (configs/fig5.yaml with rx = 0, f2 = 0.0003: a2 <= 0.44), sigma2 from
-0.008 to 0 and back; refined folds {folds5[0]:.5f} (upper branch ends) and {folds5[1]:.5f} (lower
branch ends):

| rate | jump up | minus fold {folds5[1]:.5f} | jump down | fold {folds5[0]:.5f} minus it | move from the rate before |
|---|---|---|---|---|---|
""" + "\n".join(rows5)


def main():
    checks_text = sweep_checks()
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

""" + "\n\n" + checks_text
    benchlib.write_section("verify", body)


if __name__ == "__main__":
    main()
