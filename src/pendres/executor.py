"""One way to run many independent tasks: serially, on a local process pool, or on Dask.

``Executor(jobs=None, scheduler=None).run(tasks, fn, progress=None)`` applies
the pure, top-level function ``fn`` to every picklable task record and returns
the results in task order. Which executor runs them does not change a number:
each task is computed by the same code on the same inputs (seeds travel inside
the records, never from a worker's state).

* ``jobs=1``: in this process, one after the other;
* ``jobs=N`` (default: the machine's cores): a local pool of N worker
  processes; ``warm`` runs first in the calling process (so a kernel missing
  from numba's cache is compiled once, not by every worker), then once in each
  worker when it starts (import pendres, load the compiled kernels), never once
  per task;
* ``scheduler="tcp://HOST:PORT"``: the tasks go to a Dask distributed cluster
  (the optional extra ``cluster``: ``pip install '.[cluster]'``); ``warm`` is
  registered as a worker plugin, so each Dask worker runs it once as well (a
  worker whose machine has no warm cache compiles once; ``pendres warmup`` on
  the workers' machines or shared file system avoids even that).

``progress(done, total)`` is called after each finished task (in the calling
process). Ctrl-C cancels what has not started and re-raises KeyboardInterrupt.
"""

from __future__ import annotations

import math
import os
from functools import partial
from typing import Callable, Sequence

from .errors import SceneError


def default_jobs() -> int:
    """The cores this process may use (the affinity mask, else os.cpu_count())."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _apply_chunk(fn, chunk):
    """Run ``fn`` over one chunk of tasks (a Dask task: one round trip per chunk)."""
    return [fn(task) for task in chunk]


def _call_warm(warm):
    if warm is not None:
        warm()


class _WarmPlugin:
    """Dask worker plugin that runs ``warm`` once when a worker starts."""

    name = "pendres-warm"

    def __init__(self, warm):
        self.warm = warm

    def setup(self, worker):
        _call_warm(self.warm)


#: Environment variable naming a Dask scheduler (Dask's own convention, as ``Client()`` reads it).
SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"

#: Scheduling and transfer cost of one Dask task (seconds): the ~1 ms Dask's documentation
#: ("Dask best practices: avoid very large graphs") gives per task on an idle scheduler; a
#: busy machine costs more (26 ms per no-op task measured on a loopback cluster of 2
#: workers at a load of 13 on 2 cores), which larger chunks absorb as well.
DASK_TASK_OVERHEAD_S = 1e-3
#: Largest share of a Dask task's time its overhead may take: tiny runs are chunked so that
#: the work of one chunk is at least ``DASK_TASK_OVERHEAD_S / OVERHEAD_SHARE`` (20 ms).
OVERHEAD_SHARE = 0.05


def scheduler_address(scheduler: str | None = None, scheduler_file: str | None = None,
                      jobs: int | None = None) -> str | None:
    """The Dask scheduler to use, as Dask users expect: ``--scheduler ADDRESS``, else the
    ``address`` in ``--scheduler-file`` (the JSON file ``dask scheduler --scheduler-file``
    writes), else, unless ``--jobs`` was given, the environment's
    ``DASK_SCHEDULER_ADDRESS``; None: local processes."""
    if scheduler and scheduler_file:
        raise SceneError("--scheduler-file", scheduler_file, "one of --scheduler, --scheduler-file")
    if scheduler:
        return scheduler
    if scheduler_file:
        import json
        try:
            with open(scheduler_file, encoding="utf-8") as f:
                address = json.load(f).get("address")
        except (OSError, ValueError, AttributeError) as exc:
            raise SceneError("--scheduler-file", scheduler_file,
                             f"a scheduler file written by `dask scheduler --scheduler-file` "
                             f"({getattr(exc, 'strerror', None) or exc})") from None
        if not isinstance(address, str) or "://" not in address:
            raise SceneError("--scheduler-file", scheduler_file,
                             "a scheduler file with an \"address\" such as tcp://10.0.0.1:8786")
        return address
    address = os.environ.get(SCHEDULER_ENV, "").strip()
    if jobs is None and address:
        if "://" not in address:
            raise SceneError(SCHEDULER_ENV, address, "a Dask scheduler address such as tcp://127.0.0.1:8786")
        return address
    return None


def chunk_size(n_tasks: int, slots: int, cap: int, task_seconds: float | None = None) -> int:
    """Tasks per Dask task: about four chunks per worker thread (load balance), at most
    ``cap``; and, for tasks of ``task_seconds`` each, at least enough that the per-task
    overhead stays below :data:`OVERHEAD_SHARE` of a chunk's work."""
    size = max(1, min(cap, -(-n_tasks // (4 * max(1, slots)))))
    if task_seconds and task_seconds > 0:
        need = math.ceil(DASK_TASK_OVERHEAD_S / (OVERHEAD_SHARE * task_seconds) - 1e-9)
        size = max(size, min(need, n_tasks))
    return size


class Executor:
    """Runs ``fn`` over task records; see the module doc.

    ``jobs`` worker processes (None: :func:`default_jobs`; 1: serial in this
    process); ``scheduler`` a Dask scheduler address (``tcp://HOST:PORT``),
    which takes precedence over ``jobs``; ``warm`` a picklable top-level
    callable run once per worker process before its first task; ``chunk`` the
    most tasks Dask sends as one (fewer round trips for many short runs), raised for
    runs of ``task_seconds`` each where the overhead would exceed :data:`OVERHEAD_SHARE`;
    ``announce(line)`` is told the cluster's dashboard link once connected.
    """

    task_seconds: float | None = None
    announce: Callable[[str], None] | None = None

    def __init__(self, jobs: int | None = None, scheduler: str | None = None,
                 warm: Callable[[], None] | None = None, chunk: int = 16):
        if jobs is not None and (not isinstance(jobs, int) or jobs < 1):
            raise SceneError("--jobs", jobs, "a whole number >= 1")
        if scheduler is not None and "://" not in str(scheduler):
            raise SceneError("--scheduler", scheduler, "a Dask scheduler address such as tcp://127.0.0.1:8786")
        self.jobs = default_jobs() if jobs is None else jobs
        self.scheduler = scheduler
        self.warm = warm
        self.chunk = max(1, int(chunk))

    @property
    def kind(self) -> str:
        if self.scheduler:
            return "dask"
        return "serial" if self.jobs == 1 else "pool"

    def describe(self) -> str:
        if self.scheduler:
            return f"Dask cluster at {self.scheduler}"
        return "this process" if self.jobs == 1 else f"{self.jobs} local processes"

    def run(self, tasks: Sequence, fn: Callable, progress: Callable[[int, int], None] | None = None) -> list:
        """``[fn(task) for task in tasks]``, computed by this executor, in task order."""
        tasks = list(tasks)
        if not tasks:
            return []
        if self.scheduler:
            return self._run_dask(tasks, fn, progress)
        if self.jobs == 1 or len(tasks) == 1:
            return self._run_serial(tasks, fn, progress)
        return self._run_pool(tasks, fn, progress)

    # -------------------------------------------------------------- backends
    def _run_serial(self, tasks, fn, progress):
        out = []
        from . import interrupt
        for i, task in enumerate(tasks):
            interrupt.check()   # a signal stops the run between tasks, even if swallowed
            out.append(fn(task))
            if progress:
                progress(i + 1, len(tasks))
        return out

    def _run_pool(self, tasks, fn, progress):
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        results = [None] * len(tasks)
        # compile (or load) the kernels here first: the workers then load them from the
        # disk cache (or inherit them when forked) instead of each compiling its own
        _call_warm(self.warm)
        pool = ProcessPoolExecutor(max_workers=min(self.jobs, len(tasks)), initializer=_call_warm,
                                   initargs=(self.warm,))
        try:
            futures = {pool.submit(fn, task): i for i, task in enumerate(tasks)}
            pending, done_n = set(futures), 0
            from . import interrupt
            while pending:
                interrupt.check()
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    results[futures[fut]] = fut.result()
                    done_n += 1
                    if progress:
                        progress(done_n, len(tasks))
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
        return results

    def _run_dask(self, tasks, fn, progress):
        try:
            from distributed import Client, as_completed
        except ImportError:
            raise SceneError("--scheduler", self.scheduler,
                             "no address: Dask is not installed (pip install 'pendres[cluster]')") from None
        try:
            client = Client(self.scheduler, timeout="10s", set_as_default=False)
        except OSError as exc:
            raise SceneError("--scheduler", self.scheduler,
                             f"the address of a running Dask scheduler ({exc})") from None
        futures = []
        if self.announce is not None:
            self.announce(f"Dask cluster at {self.scheduler}: dashboard {_dashboard(client)}")
        try:
            if self.warm is not None:
                _register(client, _WarmPlugin(self.warm))
            # chunks of tasks, about 4 per worker thread: a Dask task costs a few ms of
            # scheduling and transfer, which a chunk pays once for all its runs
            slots = max(1, sum(client.nthreads().values()))
            size = chunk_size(len(tasks), slots, self.chunk, self.task_seconds)
            chunks = [tasks[i:i + size] for i in range(0, len(tasks), size)]
            futures = client.map(partial(_apply_chunk, fn), chunks, pure=False)
            index = {f.key: i for i, f in enumerate(futures)}
            parts = [None] * len(chunks)
            done = 0
            for fut in as_completed(futures, loop=client.loop):
                parts[index[fut.key]] = fut.result()
                done += len(parts[index[fut.key]])
                if progress:
                    progress(done, len(tasks))
            return [r for part in parts for r in part]
        except BaseException:
            if futures:
                client.cancel(futures)
            raise
        finally:
            client.close()


def _dashboard(client) -> str:
    """The link to the cluster's dashboard, or why there is none."""
    try:
        return client.dashboard_link or "not served by this scheduler"
    except Exception:   # noqa: BLE001 - no dashboard service: the scheduler says nothing more
        return "not served by this scheduler"


def _register(client, plugin):
    """Register a worker plugin (the API was renamed in distributed 2023.9)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class Plugin(WorkerPlugin):
        name = plugin.name

        def __init__(self, inner):
            self.inner = inner

        def setup(self, worker):
            self.inner.setup(worker)

    wrapped = Plugin(plugin)
    if hasattr(client, "register_plugin"):
        client.register_plugin(wrapped)
    else:  # pragma: no cover - older distributed
        client.register_worker_plugin(wrapped)
