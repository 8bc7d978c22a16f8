"""The executor: serial, a local process pool and a real Dask LocalCluster give
identical results, in task order; workers warm up once; bad settings are refused."""

from __future__ import annotations

import os
from functools import partial

import numpy as np
import pytest

from pendres.attractor import Settle
from pendres.config import load_scene
from pendres.errors import SceneError
from pendres.executor import Executor, default_jobs
from pendres.verify import Task, random_starts, run_task, warm

from conftest import ROOT

FIG4 = ROOT / "configs" / "fig4.yaml"


def tasks():
    """Five short full-ODE runs of the Fig. 4 scene (rest and four random starts)."""
    sc = load_scene(FIG4)
    ys = [np.zeros(4), *random_starts(sc.params, 4, seed=7)]
    settle = Settle(t_max=1500.0)
    return sc.params, [Task(sc.params, tuple(float(v) for v in y), settle) for y in ys]


def same(a, b):
    assert [x.as_dict() for x in a] == [x.as_dict() for x in b]
    for x, y in zip(a, b):
        for u, v in zip(x.envelope, y.envelope):
            np.testing.assert_array_equal(u, v)


def _pid_task(k):
    return k, os.getpid()


def _record_warm(folder):
    with open(os.path.join(folder, f"{os.getpid()}"), "a") as f:
        f.write("warm\n")


def test_pool_gives_the_serial_results_in_task_order():
    params, ts = tasks()
    serial = Executor(jobs=1).run(ts, run_task)
    seen = []
    pool = Executor(jobs=2, warm=partial(warm, params)).run(ts, run_task,
                                                            progress=lambda d, n: seen.append((d, n)))
    same(serial, pool)
    assert seen[-1] == (len(ts), len(ts)) and [d for d, _ in seen] == list(range(1, len(ts) + 1))


def test_pool_workers_warm_up_once(tmp_path):
    """Once in the calling process first (a cold kernel cache is filled once, not by each
    worker), then once per worker, never per task."""
    out = Executor(jobs=2, warm=partial(_record_warm, str(tmp_path))).run(range(20), _pid_task)
    assert [k for k, _ in out] == list(range(20))
    pids = {p for _, p in out}
    for p in pids | {os.getpid()}:
        assert (tmp_path / str(p)).read_text() == "warm\n"
    assert len(list(tmp_path.iterdir())) <= 3


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_results():
    distributed = pytest.importorskip("distributed")
    params, ts = tasks()
    serial = Executor(jobs=1).run(ts, run_task)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        ex = Executor(scheduler=cluster.scheduler_address, warm=partial(warm, params))
        assert ex.kind == "dask"
        seen = []
        got = ex.run(ts, run_task, progress=lambda d, n: seen.append(d))
    same(serial, got)
    assert sorted(seen) == list(range(1, len(ts) + 1))


@pytest.mark.parametrize("kw, key", [({"jobs": 0}, "--jobs"), ({"jobs": 1.5}, "--jobs"),
                                     ({"scheduler": "localhost:8786"}, "--scheduler")])
def test_bad_settings_are_refused(kw, key):
    with pytest.raises(SceneError, match=f"^{key}: got"):
        Executor(**kw)


def test_defaults():
    assert Executor().jobs == default_jobs() >= 1
    assert Executor(jobs=1).kind == "serial" and Executor(jobs=2).kind == "pool"
    assert Executor(jobs=3).run([], run_task) == []


def test_a_stopped_pool_leaves_the_exit_hook_nothing_to_wake():
    """After an interrupt ends a local pool (``executor._stop_workers``), the interpreter's
    exit hook (concurrent.futures' ``_python_exit``, which writes to each pool manager's
    wake-up pipe) no longer holds this pool's manager: on a loaded machine the manager could
    still be closing that pipe when the hook wrote to it ('Bad file descriptor', a traceback
    after the command's own line)."""
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures import process as cf_process
    from pendres import executor
    pool = ProcessPoolExecutor(max_workers=1)
    assert pool.submit(os.getpid).result(timeout=60) != os.getpid()
    manager = pool._executor_manager_thread
    assert manager in cf_process._threads_wakeups
    executor._stop_workers(pool)
    assert manager not in cf_process._threads_wakeups
    manager.join(10)
    assert not manager.is_alive()
