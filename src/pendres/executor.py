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
process). Ctrl-C, SIGTERM or SIGHUP cancels what has not started, ends the local
workers (those busy with a task included: SIGTERM, then SIGKILL after
:data:`STOP_GRACE_S`) and re-raises KeyboardInterrupt, so that a command exits
within a second of the signal.

Local workers die with their parent: each asks the kernel for SIGTERM when its
parent dies (Linux ``prctl(PR_SET_PDEATHSIG)``) and checks before every task that
its parent is the one that started it, so that a batch killed with SIGKILL leaves
no worker writing outputs behind it. Workers ignore SIGINT themselves (a Ctrl-C
at a terminal reaches the whole process group; the parent decides) and die
silently on SIGTERM.

On Dask a run waits at most ``wait_workers`` seconds (``--wait-workers``, default
``limits.WAIT_WORKERS_S``) while the cluster has no worker, at the start or after
every worker left, and then fails with one line; tasks lost with a worker are
resubmitted by the scheduler, and reported (one line) when they killed
workers repeatedly. A scheduler is reached within ``limits.CONNECT_S`` seconds or
refused.
"""

from __future__ import annotations

import contextlib
import math
import os
from functools import partial
from typing import Callable, Sequence

from .errors import SceneError
from . import interrupt, limits


def default_jobs() -> int:
    """The cores this process may use (the affinity mask, else os.cpu_count())."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _apply_chunk(fn, chunk):
    """Run ``fn`` over one chunk of tasks (a Dask task: one round trip per chunk)."""
    return [fn(task) for task in chunk]


#: Seconds between the SIGTERM that ends busy local workers and the SIGKILL of those left.
STOP_GRACE_S = 0.4

#: The PID of the process that started this worker (None outside a local pool's worker).
_PARENT: int | None = None

_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent: int) -> None:
    """Ask for SIGTERM when the parent dies (Linux); exit at once if it is already gone."""
    import signal
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - not Linux: the check per task remains
        pass
    if os.getppid() != parent:      # died before the request was made
        os._exit(1)


def in_worker() -> bool:
    """True inside a local pool's worker process."""
    return _PARENT is not None


def _init_worker(warm, parent: int) -> None:
    """Initializer of a local pool's worker: die with the parent, signals as a worker takes
    them (SIGINT ignored, SIGTERM and SIGHUP fatal, the parent's handlers and record of a
    signal, inherited by fork, dropped), then ``warm``."""
    global _PARENT
    import signal
    _PARENT = parent
    _die_with_parent(parent)
    interrupt.reset()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
    # the parent forked this worker with the signals blocked (_forking): a signal that came
    # in between is taken now, as a worker takes it
    _unblock(signal)
    _call_warm(warm)


def _unblock(signal) -> None:
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, interrupt.SIGNALS)


@contextlib.contextmanager
def _forking():
    """Signals blocked while a pool forks its workers: a worker inherits the parent's
    handlers, which until its initializer replaces them would raise the parent's exception
    in the worker (its traceback printed, the pool broken). The parent takes a signal that
    came in between when the block ends."""
    import signal
    if not hasattr(signal, "pthread_sigmask"):   # pragma: no cover - not POSIX
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, interrupt.SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _in_worker(fn, task):
    """Run one task in a local worker, unless the parent that started the worker is gone."""
    if _PARENT is not None and os.getppid() != _PARENT:
        os._exit(1)
    return fn(task)


def _stop_workers(pool) -> None:
    """End a local pool's worker processes now, busy ones included (SIGTERM, then SIGKILL)."""
    import time
    procs = list((getattr(pool, "_processes", None) or {}).values())
    # taken now: the pool's shutdown below forgets it
    manager = getattr(pool, "_executor_manager_thread", None)
    for p in procs:
        with _suppress():
            p.terminate()
    deadline = time.monotonic() + STOP_GRACE_S
    for p in procs:
        with _suppress():
            p.join(max(0.0, deadline - time.monotonic()))
    for p in procs:
        with _suppress():
            if p.is_alive():
                p.kill()
                p.join(1.0)
    with _suppress():
        pool.shutdown(wait=False, cancel_futures=True)
    # the pool's manager thread closes its wake-up pipe as it sees the workers gone; left
    # running, it races the interpreter's exit hook that writes to that pipe (a traceback
    # from threading._shutdown, "Bad file descriptor", after the command's own line)
    if manager is not None:
        with _suppress():
            manager.join(STOP_GRACE_S + 1.0)
        # and the exit hook is not left to wake it: where the join timed out (a loaded
        # machine) the hook's check of the pipe and the thread's closing of it still race.
        # The thread needs no wake-up: its workers are gone, it ends on its own, and the
        # interpreter joins it at exit as any thread.
        with _suppress():
            from concurrent.futures import process as _process
            _process._threads_wakeups.pop(manager, None)


def _suppress():
    import contextlib
    return contextlib.suppress(Exception)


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
                 warm: Callable[[], None] | None = None, chunk: int = 16,
                 wait_workers: float | None = None):
        most = limits.MAX_JOBS_PER_CORE * default_jobs()
        if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or not 1 <= jobs <= most):
            raise SceneError("--jobs", jobs, f"a whole number in [1, {most}] ({limits.MAX_JOBS_PER_CORE} "
                             f"per available core, limits.MAX_JOBS_PER_CORE)")
        if scheduler is not None:
            check_address(scheduler)
        wait = limits.WAIT_WORKERS_S if wait_workers is None else wait_workers
        if isinstance(wait, bool) or not isinstance(wait, (int, float)) or not 0 < wait <= 86400:
            raise SceneError("--wait-workers", wait_workers, "a number of seconds in (0, 86400]")
        self.jobs = default_jobs() if jobs is None else jobs
        self.scheduler = scheduler
        self.warm = warm
        self.chunk = max(1, int(chunk))
        self.wait_workers = float(wait)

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
        pool = ProcessPoolExecutor(max_workers=min(self.jobs, len(tasks)), initializer=_init_worker,
                                   initargs=(self.warm, os.getpid()))
        try:
            with _forking():    # the first submit forks the workers
                futures = {pool.submit(_in_worker, fn, task): i for i, task in enumerate(tasks)}
            pending, done_n = set(futures), 0
            while pending:
                interrupt.check()   # a signal stops the run even if its exception was swallowed
                done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                for fut in done:
                    results[futures[fut]] = fut.result()
                    done_n += 1
                    if progress:
                        progress(done_n, len(tasks))
            pool.shutdown(wait=True)   # a signal meanwhile: the workers are ended as below
        except BaseException:
            _stop_workers(pool)
            raise
        return results

    def _run_dask(self, tasks, fn, progress):
        try:
            from distributed import Client
        except ImportError:
            raise SceneError("--scheduler", self.scheduler,
                             "no address: Dask is not installed (pip install 'pendres[cluster]')") from None
        import logging
        # distributed logs a lost connection or worker on stderr (also while the client closes);
        # the run reports it in one line. The pendres process keeps them quiet to its end.
        handlers = logging.getLogger("distributed").handlers
        levels = [h.level for h in handlers]
        for h in handlers:
            h.setLevel(logging.CRITICAL + 1)
        try:
            return self._on_cluster(Client, tasks, fn, progress)
        finally:
            if not interrupt.in_pendres_process():
                for h, level in zip(handlers, levels):
                    h.setLevel(level)

    def _on_cluster(self, Client, tasks, fn, progress):
        try:
            client = Client(self.scheduler, timeout=f"{limits.CONNECT_S}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SceneError("--scheduler", self.scheduler,
                             f"the address of a running Dask scheduler, reached within {limits.CONNECT_S:g} s "
                             f"({exc.__class__.__name__})") from None
        futures = []
        if self.announce is not None:
            self.announce(f"Dask cluster at {self.scheduler}: dashboard {_dashboard(client)}")
        try:
            if self.warm is not None:
                try:   # the workers warm up while this waits: a worker or the scheduler may go
                    _register(client, _WarmPlugin(self.warm))
                except OSError:
                    try:
                        client.nthreads()   # the scheduler is there: a worker went while warming
                    except OSError:
                        raise SchedulerLost(self.scheduler) from None
            slots = self._wait_for_workers(client)
            # chunks of tasks, about 4 per worker thread: a Dask task costs a few ms of
            # scheduling and transfer, which a chunk pays once for all its runs
            size = chunk_size(len(tasks), slots, self.chunk, self.task_seconds)
            chunks = [tasks[i:i + size] for i in range(0, len(tasks), size)]
            futures = client.map(partial(_apply_chunk, fn), chunks, pure=False)
            parts = self._gather(client, futures, len(tasks), progress)
            return [r for part in parts for r in part]
        except BaseException:
            if futures:
                with _suppress():
                    client.cancel(futures)
            raise
        finally:
            with _suppress():
                client.close(timeout=2)

    def _wait_for_workers(self, client) -> int:
        """Worker threads of the cluster, once it has a worker (at most ``wait_workers`` s)."""
        import time
        deadline = time.monotonic() + self.wait_workers
        while True:
            interrupt.check()
            try:
                slots = sum(client.nthreads().values())
            except OSError:
                raise SchedulerLost(self.scheduler) from None
            if slots:
                return slots
            if time.monotonic() > deadline:
                raise NoWorkers(self.scheduler, self.wait_workers, "at the start")
            time.sleep(0.1)

    def _gather(self, client, futures, total, progress):
        """The chunks' results in order; fails when the cluster stays without a worker for
        ``wait_workers`` s, when the scheduler is lost, or when a task was lost with workers
        too often (KilledWorker). Tasks lost with one worker are resubmitted by the scheduler."""
        import time
        from concurrent.futures import CancelledError
        from distributed import as_completed
        index = {f.key: i for i, f in enumerate(futures)}
        parts, done, remaining = [None] * len(futures), 0, len(futures)
        alone_since = None
        ready = as_completed(futures, loop=client.loop)
        while remaining:
            interrupt.check()
            finished = ready.next_batch(block=False)
            for fut in finished:
                try:
                    part = fut.result()
                except Exception as exc:
                    if exc.__class__.__name__ == "KilledWorker":
                        raise LostTasks(self.scheduler, exc) from None
                    if isinstance(exc, (OSError, CancelledError)):
                        raise SchedulerLost(self.scheduler) from None   # the client gave up on it
                    raise
                parts[index[fut.key]] = part
                remaining -= 1
                done += len(part)
                if progress:
                    progress(done, total)
            if not remaining:
                break
            if finished:
                continue
            time.sleep(0.2)
            try:
                workers = client.nthreads()
            except (OSError, CancelledError):
                raise SchedulerLost(self.scheduler) from None
            if workers:
                alone_since = None
            elif alone_since is None:
                alone_since = time.monotonic()
            elif time.monotonic() - alone_since > self.wait_workers:
                raise NoWorkers(self.scheduler, self.wait_workers, f"after {done} of {total} runs")
        return parts


class ClusterError(SceneError):
    """The Dask cluster cannot finish the runs (one line, like bad input: nothing is written)."""


class NoWorkers(ClusterError):
    def __init__(self, address, wait, when):
        super().__init__("--scheduler", address, f"a cluster with at least one worker (none for "
                         f"{wait:g} s {when}; --wait-workers sets how long to wait)")


class SchedulerLost(ClusterError):
    def __init__(self, address):
        super().__init__("--scheduler", address, "a scheduler that stays reachable during the run "
                         "(the connection was lost)")


class LostTasks(ClusterError):
    def __init__(self, address, exc):
        super().__init__("--scheduler", address, "workers that finish their runs (a task was lost with "
                         f"its worker several times: {str(exc).splitlines()[0][:200]})")


def check_address(address) -> None:
    """Refuse, without connecting, what cannot be a scheduler address: ``PROTOCOL://HOST:PORT``
    with a port in 1..65535 (``tcp``, ``tls``, ``ws``, ``wss``, ``inproc``, ``ucx``)."""
    import re
    text = str(address)
    expected = "a Dask scheduler address such as tcp://127.0.0.1:8786"
    m = re.fullmatch(r"(tcp|tls|ws|wss|ucx)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):([0-9]{1,5})/?", text)
    if text.startswith("inproc://"):
        return
    if not m or not 1 <= int(m.group(3)) <= 65535:
        raise SceneError("--scheduler", address, expected)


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
