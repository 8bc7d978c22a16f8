"""Ctrl-C (SIGINT), SIGTERM and SIGHUP stop a run cleanly.

Python turns SIGINT into a KeyboardInterrupt raised wherever the interpreter
happens to be. When that is inside a destructor or a weakref callback (h5py
closes its objects in such callbacks) the exception is only printed as
"Exception ignored in: ..." and the run goes on -- and would then replace the
output file. SIGTERM and SIGHUP kill the process without any cleanup at all.

While :func:`handled` is active, each of these signals is recorded and raised
as :class:`Interrupted` at once; the record stays, so that

* long loops call :func:`check` between chunks of work and stop there even if
  the first exception was swallowed;
* the atomic writers call :func:`check` before they rename a finished temporary
  file onto the target, so an interrupted run never replaces a file;
* the command line exits with ``128 + signal number`` (130 for Ctrl-C).

Further signals while the first is being handled are recorded but not raised
again, so that cleanup (removing temporary files) is not itself interrupted.
"""

from __future__ import annotations

import contextlib
import signal
import threading

#: The signals that stop a run.
SIGNALS = tuple(s for s in (getattr(signal, n, None) for n in ("SIGINT", "SIGTERM", "SIGHUP"))
                if s is not None)

_received: int | None = None


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal; ``signum`` is the signal's number."""

    def __init__(self, signum: int):
        self.signum = int(signum)
        super().__init__(f"interrupted by {signal.Signals(self.signum).name}")

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def received() -> int | None:
    """The number of the first signal received while :func:`handled` is active, or None."""
    return _received


def check() -> None:
    """Raise :class:`Interrupted` if a signal has been received."""
    if _received is not None:
        raise Interrupted(_received)


def _handler(signum, frame):
    global _received
    if _received is None:
        _received = signum
        raise Interrupted(signum)


_depth = 0


@contextlib.contextmanager
def handled():
    """Install the handlers for the duration of a run (main thread only; elsewhere a no-op).

    Nested uses share the outer one. On leaving the outermost block the record is cleared,
    so that a later run in the same process (tests, notebooks) is not stopped by it.
    """
    global _received, _depth
    if threading.current_thread() is not threading.main_thread() or _depth:
        yield
        return
    previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    _received = None
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        for s, h in previous.items():
            signal.signal(s, h)
        _received = None


def reset() -> None:
    """Forget the handlers' state inherited from a parent (a worker process started by fork
    while :func:`handled` was active in the parent)."""
    global _received, _depth
    _received = None
    _depth = 0
