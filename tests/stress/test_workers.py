"""Worker processes (reliability issue, second pass, items 2, 3 and 6): a command with
``--jobs`` stops within about a second of SIGINT, SIGTERM or SIGHUP even while every worker
is busy in a long full-ODE run, and ends its workers; pool workers die with their parent
when it is killed with SIGKILL (they write no further output); on Dask a cluster without
workers is waited for a bounded, configurable time, then refused with one line.

Real subprocesses run this worktree's pendres; Dask runs on 127.0.0.1 only. Every wait is
bounded.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parents[2]
FIG6 = ROOT / "configs" / "fig6.yaml"
#: verify's runs that stay busy for minutes: with damping 1e-6 the transients of Fig. 6's
#: scene decay over ~2e6 time units, so no run settles before the --t-max cap (the scene's own
#: damping lets the runs settle within seconds, too soon to interrupt them mid-run). The runs
#: are those of the steady states and the --starts; the slow flow's cycles are not looked for
#: (at this damping their search takes the parent ~15 s before any worker starts).
LONG_RUNS = ("--set", "params.c1=1e-6", "--set", "params.c2=1e-6", "--t-max", "1e7", "--no-cycles")


def _env():
    return subprocess_env()


def _signals_by_default():
    """In the child: SIGINT and SIGHUP as an interactive shell leaves them (a test run in the
    background of a script inherits them ignored, and pendres keeps an inherited ignore)."""
    for sig in (signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def _pendres(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "pendres.cli.main", *map(str, args)], env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_signals_by_default, **kw)


def _children(pid: int) -> list[int]:
    """PIDs whose parent is ``pid`` (from /proc)."""
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(cond, timeout, what):
    t0 = time.monotonic()
    while not cond():
        assert time.monotonic() - t0 < timeout, f"timed out waiting for {what}"
        time.sleep(0.05)


def _busy(pid: int) -> bool:
    """The process is running (state R) rather than waiting for work."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "R"
    except OSError:
        return False


pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")


def _interrupt_busy_verify(sig):
    """verify --jobs 2 with runs that would take hours; the signal once both workers compute."""
    proc = _pendres("verify", FIG6, *LONG_RUNS, "--starts", "2", "-q", "--jobs", "2")
    try:
        _wait_for(lambda: len(_children(proc.pid)) == 2 or proc.poll() is not None, 120, "two workers")
        kids = _children(proc.pid)
        # past the warm-up: both workers inside their first long run
        _wait_for(lambda: proc.poll() is not None or all(_busy(k) for k in kids), 120, "busy workers")
        time.sleep(1.0)
        assert proc.poll() is None, proc.communicate()
        t0 = time.monotonic()
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=20)
        seconds = time.monotonic() - t0
        return proc.returncode, stderr, seconds, kids
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_sigterm_stops_verify_while_its_workers_are_busy():
    """The reproduction: SIGTERM while both workers are deep in a run printed the message and
    then waited forever for them."""
    code, stderr, seconds, kids = _interrupt_busy_verify(signal.SIGTERM)
    assert code == 143, stderr
    assert stderr.strip().splitlines() == ["Interrupted; no output file was written or replaced."], stderr
    assert seconds < 5.0      # about 1 s on an idle machine; the bound leaves room for a loaded one
    _wait_for(lambda: not any(_alive(k) for k in kids), 3, "the workers to end")


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGHUP], ids=["SIGINT", "SIGHUP"])
def test_other_signals_stop_verify_while_its_workers_are_busy(sig):
    code, stderr, seconds, kids = _interrupt_busy_verify(sig)
    assert code == 128 + sig, stderr
    assert "Traceback" not in stderr and seconds < 5.0
    _wait_for(lambda: not any(_alive(k) for k in kids), 3, "the workers to end")


@pytest.mark.slow
def test_ctrl_c_at_a_terminal_reaches_the_workers_too_and_nothing_is_printed_by_them():
    """A terminal's Ctrl-C goes to the whole process group: idle and busy workers alike stay
    silent (no traceback), the parent ends them and exits 130."""
    proc = _pendres("verify", FIG6, *LONG_RUNS, "--starts", "3", "-q", "--jobs", "2",
                    start_new_session=True)
    try:
        _wait_for(lambda: len(_children(proc.pid)) == 2 or proc.poll() is not None, 120, "two workers")
        kids = _children(proc.pid)
        _wait_for(lambda: proc.poll() is not None or all(_busy(k) for k in kids), 120, "busy workers")
        os.killpg(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, stderr
    assert stderr.strip().splitlines() == ["Interrupted; no output file was written or replaced."], stderr
    _wait_for(lambda: not any(_alive(k) for k in kids), 3, "the workers to end")


def _many_points_manifest(tmp_path) -> Path:
    m = tmp_path / "m.yaml"
    m.write_text(f"scene: {FIG6}\ncommand: steady\noptions: [--all-roots]\n"
                 "grid:\n  params.c2: {from: 0.002, to: 0.02, num: 20}\n"
                 "  params.sigma2: {from: -0.1, to: 0.0, num: 20}\n"
                 "output: 'c2={params.c2:.5f}_s2={params.sigma2:+.4f}.h5'\n", encoding="utf-8")
    return m


def test_pool_workers_die_with_a_killed_batch(tmp_path):
    """The reproduction: SIGKILL of `batch -j 2` mid-run left both workers alive, writing
    more outputs and records. Now they end within a moment and write nothing more."""
    out = tmp_path / "out"
    proc = _pendres("batch", _many_points_manifest(tmp_path), "--folder", out, "-j", "2", "-q")
    try:
        _wait_for(lambda: len(list(out.glob("*.h5.json"))) >= 4 or proc.poll() is not None, 180,
                  "the first records")
        kids = _children(proc.pid)
        assert len(kids) == 2 and proc.poll() is None
        proc.kill()
        proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    t_kill = time.monotonic()
    _wait_for(lambda: not any(_alive(k) for k in kids), 5, "the orphaned workers to end")
    assert time.monotonic() - t_kill < 5
    settled = sorted(p.name for p in out.glob("*.h5*"))
    time.sleep(1.0)
    assert sorted(p.name for p in out.glob("*.h5*")) == settled     # nothing written afterwards
    assert len(list(out.glob("*.h5.json"))) < 400


def test_a_worker_whose_parent_is_gone_runs_no_task(monkeypatch):
    """The check between tasks (besides PR_SET_PDEATHSIG): a worker started by another
    process than its parent now exits instead of running the task."""
    from pendres import executor
    code = subprocess.run([sys.executable, "-c", (
        "import os, pendres.executor as e\n"
        "e._PARENT = os.getppid() + 1\n"          # not the parent any more
        "e._in_worker(print, 'ran')\n")], env=_env(), capture_output=True, text=True, timeout=60)
    assert code.returncode == 1 and "ran" not in code.stdout
    assert executor._in_worker(len, "abc") == 3   # outside a worker: runs


# ------------------------------------------------------------------ Dask
def _scheduler(tmp_path):
    """A real scheduler on 127.0.0.1 (a subprocess) and its address."""
    pytest.importorskip("distributed")
    f = tmp_path / "scheduler.json"
    proc = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                             "--port", "0", "--no-dashboard", "--scheduler-file", str(f)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env())
    import json
    _wait_for(lambda: f.exists() and f.stat().st_size > 0 or proc.poll() is not None, 60, "the scheduler")
    _wait_for(lambda: "address" in json.loads(f.read_text() or "{}"), 10, "the scheduler file")
    return proc, json.loads(f.read_text())["address"]


def _wait_for_runs_on_the_cluster(address, timeout=120):
    """Until the scheduler at ``address`` has a task of the run on a worker (pendres submits
    its runs once the workers' warm-up plugin is registered: its warm-up is done by then),
    asked by a client of the test's own (no worker)."""
    from distributed import Client
    with Client(address, timeout="30s", set_as_default=False) as client:
        _wait_for(lambda: any(client.processing().values()), timeout, "a run on a worker")


def _stop(proc):
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.mark.slow
def test_dask_without_workers_gives_up_after_the_wait(tmp_path):
    sched, address = _scheduler(tmp_path)
    try:
        t0 = time.monotonic()
        proc = _pendres("verify", FIG6, "--starts", "1", "-q", "--no-cycles", "--scheduler", address,
                        "--wait-workers", "2")
        _, stderr = proc.communicate(timeout=60)
        seconds = time.monotonic() - t0
    finally:
        _stop(sched)
    assert proc.returncode == 2, stderr
    assert stderr.strip().splitlines() == [
        f"Error: --scheduler: got {address!r}, expected a cluster with at least one worker (none for 2 s "
        "at the start; --wait-workers sets how long to wait)"]
    assert 2 <= seconds < 30


@pytest.mark.slow
def test_dask_workers_gone_mid_run_gives_up_after_the_wait(tmp_path):
    """The reproduction: the worker launcher stopped mid-run; the run waited forever."""
    sched, address = _scheduler(tmp_path)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                               "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=_env())
    try:
        proc = _pendres("verify", FIG6, *LONG_RUNS, "--starts", "1", "-q", "--scheduler", address,
                        "--wait-workers", "3")
        # until the runs are on the worker (its warm-up done), then end the launcher
        _wait_for_runs_on_the_cluster(address)
        assert proc.poll() is None, proc.communicate()
        worker.send_signal(signal.SIGKILL)
        worker.wait(10)
        for k in _children(worker.pid):
            os.kill(k, signal.SIGKILL)
        t0 = time.monotonic()
        _, stderr = proc.communicate(timeout=120)
        seconds = time.monotonic() - t0
    finally:
        _stop(worker)
        _stop(sched)
    assert proc.returncode == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: --scheduler:") and "none for 3 s" in lines[0], stderr
    assert seconds < 60


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:abc", "tcp://127.0.0.1:0", "tcp://127.0.0.1:70000",
                                     "tcp://:8786", "127.0.0.1:8786", "tcp://127.0.0.1", "tcp://a b:1"])
def test_malformed_scheduler_addresses_are_refused_at_once(address):
    from pendres.errors import SceneError
    from pendres.executor import Executor
    with pytest.raises(SceneError) as info:
        Executor(scheduler=address)
    assert info.value.key == "--scheduler"


def test_unreachable_scheduler_is_refused_within_seconds():
    """A well-formed address nobody listens on: refused within limits.CONNECT_S (was 10-14 s)."""
    import socket
    pytest.importorskip("distributed")
    from pendres.errors import SceneError
    from pendres.executor import Executor
    from pendres.limits import CONNECT_S
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()                                   # a port nobody listens on
    import distributed  # noqa: F401  (its import is not part of the wait)
    t0 = time.monotonic()
    with pytest.raises(SceneError) as info:
        Executor(scheduler=f"tcp://127.0.0.1:{port}").run([1, 2], abs)
    assert info.value.key == "--scheduler" and "reached within 3 s" in str(info.value)
    assert time.monotonic() - t0 < CONNECT_S + 2


def _worker(address):
    return subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                             "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env())


def _kill_tree(proc):
    kids = _children(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    for k in kids:
        try:
            os.kill(k, signal.SIGKILL)
        except ProcessLookupError:
            pass


@pytest.mark.slow
def test_dask_tasks_lost_with_a_worker_are_run_by_the_next_one(tmp_path):
    """A worker killed mid-run: its tasks go to the worker that joins within --wait-workers,
    and the verdicts equal those of a local run."""
    import json
    sched, address = _scheduler(tmp_path)
    first = _worker(address)
    second = None
    try:
        # enough runs that the first worker cannot finish them all before it is killed
        # (the runs of the states and starts: the slow flow's cycles, not the subject, not looked for)
        proc = _pendres("verify", FIG6, "--starts", "12", "--no-cycles", "--format", "json", "-q",
                        "--scheduler", address, "--wait-workers", "120")
        _wait_for_runs_on_the_cluster(address)      # runs on the first worker, not all done
        assert proc.poll() is None, proc.communicate()
        _kill_tree(first)
        second = _worker(address)
        out, err = proc.communicate(timeout=300)
    finally:
        for p in (first, second):
            if p is not None:
                _stop(p)
        _stop(sched)
    assert proc.returncode in (0, 1) and out.strip(), (proc.returncode, out, err)
    local = subprocess.run([sys.executable, "-m", "pendres.cli.main", "verify", str(FIG6), "--starts", "12",
                            "--no-cycles", "--format", "json", "-q", "--jobs", "2"], env=_env(), capture_output=True,
                           text=True, timeout=300)
    assert local.returncode in (0, 1) and local.stdout.strip(), (local.returncode, local.stderr)
    verdicts = [s["verdict"] for s in json.loads(out)["states"]]
    assert verdicts == [s["verdict"] for s in json.loads(local.stdout)["states"]]


@pytest.mark.slow
def test_dask_scheduler_gone_mid_run_is_one_line(tmp_path):
    sched, address = _scheduler(tmp_path)
    worker = _worker(address)
    try:
        proc = _pendres("verify", FIG6, *LONG_RUNS, "--starts", "1", "-q", "--scheduler", address)
        _wait_for_runs_on_the_cluster(address)
        assert proc.poll() is None, proc.communicate()
        _kill_tree(sched)
        _, stderr = proc.communicate(timeout=120)
    finally:
        _stop(worker)
        _stop(sched)
    lines = stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and lines[0].startswith("Error: --scheduler:"), stderr


def _square(x):
    return x * x


def _init_after_a_signal(warm, parent):
    """A worker's initializer that a Ctrl-C reaches first (a terminal's reaches the whole
    group): the signal lands between the fork and the worker's own handlers."""
    from pendres import executor
    os.kill(os.getpid(), signal.SIGINT)
    sum(range(10000))               # a pending signal's handler runs at the next bytecodes
    executor._real_init_worker(warm, parent)


def test_a_signal_as_the_pool_forks_does_not_reach_the_workers_with_the_parents_handler(monkeypatch):
    """The race behind the tracebacks of interrupted pool runs under load: a worker forked
    while the run's handlers were installed kept them until its initializer, and a signal
    then raised the parent's exception inside the worker (traceback printed, pool broken).
    The workers are forked with the signals blocked; their initializer takes them as a worker
    does (SIGINT ignored)."""
    from pendres import executor, interrupt
    monkeypatch.setattr(executor, "_real_init_worker", executor._init_worker, raising=False)
    monkeypatch.setattr(executor, "_init_worker", _init_after_a_signal)
    with interrupt.handled():
        assert executor.Executor(jobs=2).run(list(range(6)), _square) == [x * x for x in range(6)]
        assert interrupt.received() is None


def test_a_signal_while_the_pool_forks_is_taken_by_the_parent_once_forked(monkeypatch):
    from concurrent.futures import ProcessPoolExecutor
    from pendres import executor, interrupt
    real_submit = ProcessPoolExecutor.submit

    def submit(self, *a, **kw):
        out = real_submit(self, *a, **kw)
        os.kill(os.getpid(), signal.SIGTERM)      # blocked while the workers are forked
        sum(range(10000))
        return out

    monkeypatch.setattr(ProcessPoolExecutor, "submit", submit)
    with interrupt.handled():
        t0 = time.monotonic()
        with pytest.raises(interrupt.Interrupted) as info:
            executor.Executor(jobs=2).run([0.5] * 4, time.sleep)
        assert time.monotonic() - t0 < 5 and info.value.signum == signal.SIGTERM
