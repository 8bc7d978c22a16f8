"""Ctrl-C (SIGINT), SIGTERM and SIGHUP stop a run cleanly (unless the process was started
with the signal ignored, as ``nohup`` does for SIGHUP and a shell for the SIGINT of a
background job: it then stays ignored).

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

A signal that arrives while the interpreter is inside numba, llvmlite or h5py (a
kernel being compiled or loaded, an LLVM or HDF5 object being disposed of) or inside
a destructor is not raised there: an exception in the middle of such code leaves
objects held in C half-disposed, and the process crashes later with SIGSEGV. It is
recorded, and a timer (SIGALRM, every :data:`RETRY_S` seconds) raises it as soon as
the interpreter is in safe code (or :func:`check` raises it first). In the pendres
process, a signal still deferred after :data:`DEFER_MAX_S` ends the process at once
(temporary files removed, the usual line, 128 + N, no destructor run).

The files an atomic writer renamed into place during the run are noted
(:func:`written`), so that the message of an interrupted command names those that
are complete instead of claiming that nothing was written.

In a process started as the ``pendres`` command (:func:`cli_process`), a signal
before the handlers are installed (while the modules are imported) ends the process
at once with one line and exit code 128 + N (``pendres/__init__``), and once a run is over (its exit code
decided, its files written) a first signal is ignored (the exit code tells the truth
about the files) and a second one of the same kind ends the process.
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
    global _deferred
    if _received is not None:
        _deferred = False
        raise Interrupted(_received)


#: Modules inside which an exception raised by a signal handler corrupts state kept in C:
#: llvmlite's objects (numba compiling or loading a kernel from its cache, or disposing of
#: one in a destructor) are left half-disposed, and the process crashes later with SIGSEGV;
#: h5py's objects likewise. A signal arriving there is deferred (see :func:`_handler`).
UNSAFE_MODULES = ("numba", "llvmlite", "h5py")

#: Seconds between re-deliveries of a deferred signal, until it lands in safe code.
RETRY_S = 0.05

#: In the pendres process, the longest a deferred signal waits for safe code (numba loading
#: its cached kernels stays in its own code for seconds): then the process ends at once,
#: after removing its temporary files, without running a destructor (``os._exit``).
DEFER_MAX_S = 0.3

_deferred = False
_deferred_at = 0.0
_parts: set[str] = set()
#: The line printed when the pendres process ends at once (a command may set its own).
stop_message: str | None = None


def temporary(path, active: bool) -> None:
    """An atomic writer's temporary file, open (``active``) or gone: removed if the process
    has to end at once."""
    (_parts.add if active else _parts.discard)(str(path))


def message() -> str:
    """What an interrupted command says: nothing written, or the files that are complete."""
    if stop_message:
        return stop_message
    done = written()
    if done:   # the signal came after these were renamed into place: they are complete
        return (f"Interrupted; {', '.join(done)} had been written in full before the signal; "
                "nothing else was written or replaced.")
    return "Interrupted; no output file was written or replaced."


def _end_now(signum: int):   # pragma: no cover - exercised in a subprocess
    import os
    for part in list(_parts):
        try:
            os.unlink(part)
        except OSError:
            pass
    os.write(2, (message() + "\n").encode("utf-8", "replace"))
    os._exit(128 + signum)


#: Modules whose functions run as weakref callbacks: an exception there is printed
#: ("Exception ignored in ...") and swallowed, as in a destructor.
CALLBACK_MODULES = ("weakref", "_weakrefset")

_held = 0


@contextlib.contextmanager
def held():
    """A block that a signal does not interrupt (a temporary file created and noted, a file
    renamed into place and noted as written): a signal inside it is deferred as in unsafe
    code and raised when the block ends."""
    global _held
    _held += 1
    try:
        yield
    finally:
        _held -= 1
    if not _held and _deferred:
        check()


def _unsafe(frame) -> bool:
    """The interpreter is inside one of :data:`UNSAFE_MODULES`, inside a destructor or a
    weakref callback (where an exception is only printed, "Exception ignored in ...", and
    swallowed), or inside a :func:`held` block."""
    if _held:
        return True
    depth = 0
    while frame is not None and depth < 500:
        name = frame.f_globals.get("__name__", "") or ""
        code = frame.f_code.co_name
        # a module's own top-level code (these libraries being imported) is not such a place:
        # an import stopped half-way leaves no object behind, and deferring through a whole
        # import of numba would delay the stop by seconds
        if code == "__del__" or (code != "<module>" and name.split(".", 1)[0] in UNSAFE_MODULES):
            return True
        # weakref callbacks (WeakValueDictionary's remove, a WeakSet's _remove, finalize):
        # called like a destructor, their exception is only printed and swallowed
        if name in CALLBACK_MODULES:
            return True
        frame, depth = frame.f_back, depth + 1
    return False


def _retry(signum, frame):
    """SIGALRM after a deferral: raise the recorded signal here if this is safe code, else
    look again in :data:`RETRY_S` seconds."""
    global _deferred
    if not (_deferred and _depth and _received is not None):
        return
    if _unsafe(frame):
        import time
        if _cli and time.monotonic() - _deferred_at > DEFER_MAX_S:
            _end_now(_received)
        signal.setitimer(signal.ITIMER_REAL, RETRY_S)
        return
    _deferred = False
    raise Interrupted(_received)


def _handler(signum, frame):
    global _received, _deferred, _deferred_at
    if _received is None or _deferred:
        _received = _received or signum
        if _unsafe(frame):
            # record it (check() raises it at the next chunk, task or rename) and look again
            # soon from a timer signal: no thread is started inside a signal handler
            if not _deferred:
                import time
                _deferred_at = time.monotonic()
            _deferred = True
            signal.setitimer(signal.ITIMER_REAL, RETRY_S)
            return
        _deferred = False
        raise Interrupted(_received)


_depth = 0
_written: list[str] = []
_cli = False


def note_written(path) -> None:
    """Record that ``path`` was renamed into place, complete, during the current run."""
    if _depth:
        _written.append(str(path))


def written() -> list[str]:
    """The files completed during the current run (in order, without repeats)."""
    return list(dict.fromkeys(_written))


_late: set[int] = set()


def _after_run(signum, frame):   # pragma: no cover - exercised in a subprocess
    """A signal once the run is over: its files are written and its exit code decided, so the
    first one is ignored (exiting takes milliseconds); a second one ends the process."""
    if signum in _late:
        import os
        os._exit(128 + signum)
    _late.add(signum)


def in_pendres_process() -> bool:
    """True in the process of the ``pendres`` command (:func:`cli_process`)."""
    return _cli


def cli_process() -> None:
    """Called when the process is the ``pendres`` command (never for a library use); the
    handler for a SIGINT while the modules load is installed by ``pendres/__init__``."""
    global _cli
    if threading.current_thread() is threading.main_thread():
        _cli = True


@contextlib.contextmanager
def handled():
    """Install the handlers for the duration of a run (main thread only; elsewhere a no-op).

    Nested uses share the outer one. On leaving the outermost block the record is cleared,
    so that a later run in the same process (tests, notebooks) is not stopped by it.
    """
    global _received, _depth, _deferred, stop_message
    if threading.current_thread() is not threading.main_thread() or _depth:
        yield
        return
    # a signal the process was started with ignored (nohup: SIGHUP; a background job of a
    # script: SIGINT) stays ignored, as Python itself leaves it
    previous = {s: signal.signal(s, _handler) for s in SIGNALS if signal.getsignal(s) != signal.SIG_IGN}
    previous_alarm = signal.signal(signal.SIGALRM, _retry)
    _received = None
    _deferred = False
    _written.clear()
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        stop_message = None
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous_alarm)
        for s, h in previous.items():
            # the command's outcome is decided: in the pendres process nothing is left to stop
            signal.signal(s, _after_run if _cli else h)
        _received = None
        _deferred = False


def reset() -> None:
    """Forget the handlers' state inherited from a parent (a worker process started by fork
    while :func:`handled` was active in the parent)."""
    global _received, _depth, _cli, stop_message
    _received = None
    _depth = 0
    _cli = False
    stop_message = None
    _written.clear()
    _parts.clear()
