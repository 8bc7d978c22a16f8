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


class Executor:
    """Runs ``fn`` over task records; see the module doc.

    ``jobs`` worker processes (None: :func:`default_jobs`; 1: serial in this
    process); ``scheduler`` a Dask scheduler address (``tcp://HOST:PORT``),
    which takes precedence over ``jobs``; ``warm`` a picklable top-level
    callable run once per worker process before its first task; ``chunk`` the
    most tasks Dask sends as one (fewer round trips for many short runs).
    """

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
        try:
            if self.warm is not None:
                _register(client, _WarmPlugin(self.warm))
            # chunks of tasks, about 4 per worker thread: a Dask task costs a few ms of
            # scheduling and transfer, which a chunk pays once for all its runs
            slots = max(1, sum(client.nthreads().values()))
            size = max(1, min(self.chunk, -(-len(tasks) // (4 * slots))))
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
