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

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
FIG2 = ROOT / "configs" / "fig2.yaml"
FIG3 = ROOT / "configs" / "fig3.yaml"
PREVIOUS = b"previous result, not HDF5"
LONG = ("--set", "time.end=400000")   # 8e6 samples: minutes of work, far beyond any signal


def _env():
    return dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def _start(out: Path, *extra):
    return subprocess.Popen([sys.executable, "-m", "pendres.cli.main", "simulate", str(FIG2),
                             "-o", str(out), "-q", *LONG, *extra], env=_env(),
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
