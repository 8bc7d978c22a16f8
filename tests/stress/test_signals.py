"""Signals (reliability issue, items 1 and 2): SIGINT, SIGTERM and SIGHUP always stop the
run, leave an existing output file exactly as it was (bytes and mode), remove the temporary
file and exit with 128 + the signal number; the temporary files a SIGKILL leaves behind are
removed by the next writer to the same target.

Real subprocesses run this worktree's pendres (``python -m pendres.cli.main``).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pendres import files, interrupt
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parents[2]
FIG2 = ROOT / "configs" / "fig2.yaml"
FIG3 = ROOT / "configs" / "fig3.yaml"
PREVIOUS = b"previous result, not HDF5"
LONG = ("--set", "time.end=400000")   # 8e6 samples: minutes of work, far beyond any signal


def _env():
    return subprocess_env()


def _signals_by_default():
    """In the child: SIGINT and SIGHUP as an interactive shell leaves them. A test run in the
    background of a script inherits them ignored, and pendres keeps an inherited ignore."""
    for sig in (signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)


def _start(out: Path, *extra):
    return subprocess.Popen([sys.executable, "-m", "pendres.cli.main", "simulate", str(FIG2),
                             "-o", str(out), "-q", *LONG, *extra], env=_env(), preexec_fn=_signals_by_default,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _parts(folder: Path, name: str):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(f".{name}.") and p.name.endswith(".part"))


def _wait_for_part(proc, folder, name, timeout=120.0):
    """Until the writer's temporary file exists (the handlers are installed by then)."""
    t0 = time.monotonic()
    while not _parts(folder, name):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, "no temporary file appeared"
        time.sleep(0.02)


def _interrupt_run(tmp_path, sig, delay):
    out = tmp_path / "t.h5"
    out.write_bytes(PREVIOUS)
    os.chmod(out, 0o600)
    proc = _start(out)
    try:
        _wait_for_part(proc, tmp_path, out.name)
        time.sleep(delay)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, stderr, out


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=["SIGINT", "SIGTERM", "SIGHUP"])
def test_signal_stops_the_run_and_keeps_the_file(tmp_path, sig):
    code, stderr, out = _interrupt_run(tmp_path, sig, 0.3)
    assert code == 128 + sig, stderr
    assert out.read_bytes() == PREVIOUS
    assert (out.stat().st_mode & 0o777) == 0o600
    assert _parts(tmp_path, out.name) == []
    assert "Traceback" not in stderr and stderr.strip().splitlines() == \
        ["Interrupted; no output file was written or replaced."]


@pytest.mark.slow
def test_ctrl_c_at_random_moments_never_replaces_the_file(tmp_path):
    """The reproduction of item 1: SIGINT 0.65-1.2 s into the writing, repeated."""
    rng = random.Random(20261214)
    for trial in range(6):
        folder = tmp_path / str(trial)
        folder.mkdir()
        code, stderr, out = _interrupt_run(folder, signal.SIGINT, rng.uniform(0.0, 0.6))
        assert code == 130, stderr
        assert out.read_bytes() == PREVIOUS and _parts(folder, out.name) == []


def test_swallowed_interrupt_still_stops_the_rename(tmp_path):
    """A KeyboardInterrupt lost in a destructor ("Exception ignored in ...") must not let the
    writer replace the file: the atomic writer checks the recorded signal before renaming."""
    out = tmp_path / "t.h5"
    out.write_bytes(PREVIOUS)
    with interrupt.handled():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.1)
        except KeyboardInterrupt:
            pass          # swallowed, as in a weakref callback
        with pytest.raises(interrupt.Interrupted) as info:
            with files.atomic_path(out) as tmp:
                Path(tmp).write_bytes(b"new result")
    assert info.value.exit_code == 130
    assert out.read_bytes() == PREVIOUS and _parts(tmp_path, out.name) == []


def test_swallowed_interrupt_stops_the_integration_loop():
    """The driver of the full ODE checks for a recorded signal between chunks."""
    from pendres.config import load_scene
    from pendres.simulation import simulate_scene
    sc = load_scene(FIG2, ["time.end=100000"])
    with interrupt.handled():
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.1)
        except KeyboardInterrupt:
            pass
        t0 = time.monotonic()
        with pytest.raises(interrupt.Interrupted) as info:
            simulate_scene(sc)
    assert info.value.exit_code == 128 + signal.SIGTERM and time.monotonic() - t0 < 5


def test_temporary_name_carries_the_pid_and_stale_ones_are_removed(tmp_path):
    out = tmp_path / "t.h5"
    dead = tmp_path / ".t.h5.999999999.abcd1234.part"      # no such PID (above pid_max)
    live = tmp_path / f".t.h5.{os.getppid()}.abcd1234.part"  # the parent: alive
    other = tmp_path / ".u.h5.999999999.abcd1234.part"      # another target
    for p in (dead, live, other):
        p.write_bytes(b"x")
    with files.atomic_path(out) as tmp:
        name = Path(tmp).name
        assert name.startswith(f".t.h5.{os.getpid()}.") and name.endswith(".part")
        Path(tmp).write_bytes(b"new")
    assert not dead.exists() and live.exists() and other.exists()
    assert out.read_bytes() == b"new"


@pytest.mark.slow
def test_sigkill_leftover_is_removed_by_the_next_run(tmp_path):
    out = tmp_path / "t.h5"
    proc = _start(out)
    _wait_for_part(proc, tmp_path, out.name)
    proc.kill()
    proc.communicate()
    left = _parts(tmp_path, out.name)
    assert len(left) == 1 and f".{proc.pid}." in left[0]
    r = subprocess.run([sys.executable, "-m", "pendres.cli.main", "steady", str(FIG3), "-o", str(out)],
                       env=_env(), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert _parts(tmp_path, out.name) == [] and out.exists()


# ------------------------------------------------------------------ second pass, items 5 and lower
def test_a_signal_inside_numba_or_llvmlite_code_is_deferred_not_raised_there():
    """The cause of the rare SIGSEGV on SIGTERM in `map`: the handler raised inside llvmlite's
    ObjectRef.__del__ (a kernel being disposed of while numba loaded the cached kernels), leaving
    an LLVM object half-disposed. A signal arriving in numba, llvmlite or h5py code, or in any
    destructor, is recorded and delivered again once the interpreter is out of it."""
    fake = {"__name__": "llvmlite.binding.ffi", "os": os, "signal": signal, "time": time}
    exec("def dispose(seconds):\n"
         "    os.kill(os.getpid(), signal.SIGTERM)\n"
         "    t0 = time.monotonic()\n"
         "    while time.monotonic() - t0 < seconds:\n"
         "        pass\n"
         "    return 'disposed'\n", fake)
    with interrupt.handled():
        assert fake["dispose"](0.3) == "disposed"           # not interrupted inside
        assert interrupt.received() == signal.SIGTERM
        t0 = time.monotonic()
        with pytest.raises(interrupt.Interrupted) as info:
            while time.monotonic() - t0 < 5:                 # safe code: delivered again here
                time.sleep(0.01)
        assert time.monotonic() - t0 < 1.0
    assert info.value.exit_code == 128 + signal.SIGTERM


def test_a_signal_inside_a_destructor_is_deferred_and_check_raises_it():
    finished = []

    class Resource:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.1)
            finished.append(True)       # not interrupted in here

    with interrupt.handled():
        with pytest.raises(interrupt.Interrupted):
            Resource()                  # the signal lands in __del__: not raised there (it would
            assert finished == [True]   # be printed as "Exception ignored" and lost), but by the
            assert interrupt.received() == signal.SIGINT   # timer in safe code or by check()
            interrupt.check()
    assert finished == [True]


def _maps_numpy(pid: int) -> bool:
    try:
        return "_multiarray_umath" in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_modules_load_is_one_line(tmp_path, sig):
    """A SIGINT in the first ~0.15 s gave a KeyboardInterrupt traceback (SIGTERM a silent
    death): once pendres is loading its modules (numpy mapped), a signal is one line and
    exit code 128 + N. (Before that, during the interpreter's own start-up, it is Python's.)"""
    proc = subprocess.Popen([sys.executable, "-m", "pendres.cli.main", "steady", str(FIG3), "-q",
                             "-o", str(tmp_path / "s.h5")], env=_env(), preexec_fn=_signals_by_default,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not _maps_numpy(proc.pid) and proc.poll() is None and time.monotonic() - t0 < 60:
            time.sleep(0.001)
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + sig, stderr
    assert stderr.strip().splitlines() == ["Interrupted; no output file was written or replaced."], stderr
    assert not (tmp_path / "s.h5").exists()


def test_a_signal_after_the_target_was_replaced_says_so(tmp_path):
    """The exit code of an interrupted run is 128 + N; when the signal came after a file was
    renamed into place, the message names it as complete instead of claiming nothing was written."""
    from pendres.cli.common import guarded
    out = tmp_path / "t.h5"

    @guarded
    def command():
        with files.atomic_path(out) as tmp:
            Path(tmp).write_bytes(b"complete result")
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.5)

    import click
    from click.testing import CliRunner
    r = CliRunner().invoke(click.command()(command))
    assert r.exit_code == 143
    assert r.output.strip() == (f"Interrupted; {out} had been written in full before the signal; "
                                "nothing else was written or replaced.")
    assert out.read_bytes() == b"complete result"


@pytest.mark.slow
def test_signals_at_many_moments_of_a_map_never_crash(tmp_path):
    """The reproduction of item 5 (SIGSEGV once in 125 trials of SIGTERM at 2.0 s into `map`):
    SIGTERM and SIGINT spread over start-up, kernel loading, the computation and the writing.
    Every trial must exit 128 + N with at most the one message line, soon, and no file."""
    rng = random.Random(20261217)
    # 401 x 476 points: the map outlasts the latest signal (3 s) on an idle machine (401 x 238
    # took 2.7 s there, so a late signal could find it already done)
    crashes, trials = [], 10
    for trial in range(trials):
        out = tmp_path / f"t{trial}.h5"
        sig = (signal.SIGTERM, signal.SIGINT)[trial % 2]
        proc = subprocess.Popen([sys.executable, "-X", "faulthandler", "-m", "pendres.cli.main", "map",
                                 str(ROOT / "configs" / "fig6.yaml"), "--x-num", "401", "--y-num", "476",
                                 "-o", str(out), "-q"], env=_env(), preexec_fn=_signals_by_default,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(rng.uniform(0.2, 3.0))
        proc.send_signal(sig)
        t0 = time.monotonic()
        _, stderr = proc.communicate(timeout=120)
        seconds = time.monotonic() - t0
        lines = stderr.strip().splitlines()
        if proc.returncode not in (128 + sig, -sig) or len(lines) > 1 or "Traceback" in stderr \
                or seconds > 5:   # about 0.3 s on an idle machine (interrupt.DEFER_MAX_S at most)
            crashes.append((trial, proc.returncode, round(seconds, 2), stderr[-2000:]))
        if proc.returncode == 128 + sig:
            assert not out.exists()
    assert crashes == []


@pytest.mark.parametrize("sig", [signal.SIGHUP, pytest.param(signal.SIGINT, marks=pytest.mark.slow)],
                         ids=["nohup-SIGHUP", "background-SIGINT"])
def test_a_signal_the_process_was_started_with_ignored_stays_ignored(tmp_path, sig):
    """`nohup pendres ...` ignores SIGHUP, a background job of a script SIGINT (the shells'
    convention, which Python keeps): the run goes on and completes."""
    def ignored():
        signal.signal(sig, signal.SIG_IGN)
    out = tmp_path / "s.h5"
    proc = subprocess.Popen([sys.executable, "-m", "pendres.cli.main", "simulate", str(FIG2), "-q",
                             "--set", "time.end=60", "-o", str(out)], env=_env(), preexec_fn=ignored,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_part(proc, tmp_path, out.name)
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0 and stderr == "", stderr
    assert out.is_file()


# ------------------------------------------------------------------ races seen under load
def test_a_signal_inside_a_weakref_callback_is_deferred_not_printed(monkeypatch):
    """The reproduction (`simulate` interrupted under load, about 1 in 8): the SIGINT landed in
    the callback of a WeakValueDictionary (h5py's object registry), where its exception was only
    printed ("Exception ignored in: ... weakref.py ... remove") above the command's own line.
    A weakref callback is treated as a destructor: the signal waits for safe code."""
    import weakref
    unraisable = []
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    finished = []

    class Thing:
        pass

    def callback():
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.1)
        finished.append(True)           # not interrupted in here

    with interrupt.handled():
        with pytest.raises(interrupt.Interrupted):
            thing = Thing()
            weakref.finalize(thing, callback)
            del thing                   # the callback runs inside weakref.finalize.__call__
            assert finished == [True] and interrupt.received() == signal.SIGINT
            interrupt.check()
    assert finished == [True] and unraisable == []


@pytest.mark.parametrize("where", ["mkstemp", "rename"])
def test_a_signal_as_the_temporary_file_is_made_or_renamed_leaves_nothing_behind(tmp_path, monkeypatch,
                                                                                  where):
    """The reproduction (`test_exit_130_when_interrupted` under load): the test signals as soon
    as the temporary file appears; a SIGINT between its creation and its note as a temporary
    (or inside ``tempfile.mkstemp`` after the file was made) left the ``.part`` file behind. A
    signal just after the rename: the file is complete and noted as written."""
    import tempfile
    target = tmp_path / "t.h5"
    real_mkstemp, real_replace = tempfile.mkstemp, os.replace

    def mkstemp(*a, **kw):
        out = real_mkstemp(*a, **kw)
        if where == "mkstemp":
            os.kill(os.getpid(), signal.SIGINT)   # delivered at the next bytecode, inside mkstemp
            sum(range(1000))
        return out

    def replace(src, dst):
        real_replace(src, dst)
        if where == "rename":
            os.kill(os.getpid(), signal.SIGINT)
            sum(range(1000))

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    monkeypatch.setattr(files.os, "replace", replace)
    with interrupt.handled():
        with pytest.raises(interrupt.Interrupted):
            with files.atomic_path(target) as tmp:
                Path(tmp).write_bytes(b"complete")
        written = interrupt.written()
    assert _parts(tmp_path, target.name) == []
    if where == "mkstemp":
        assert not target.exists() and written == []
    else:
        assert target.read_bytes() == b"complete" and written == [str(target)]


def test_a_signal_while_writability_is_probed_leaves_nothing_behind(tmp_path, monkeypatch):
    import tempfile
    real_mkstemp = tempfile.mkstemp

    def mkstemp(*a, **kw):
        out = real_mkstemp(*a, **kw)
        os.kill(os.getpid(), signal.SIGINT)
        sum(range(1000))
        return out

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    with interrupt.handled():
        with pytest.raises(interrupt.Interrupted):
            files.probe_writable(tmp_path / "t.h5")
    assert list(tmp_path.iterdir()) == []
