"""Entry point: a click group whose commands are imported only when run.

Keeping the command modules (and so numpy, numba, h5py, matplotlib) out of
the start-up path keeps ``pendres --help`` fast.
"""

from __future__ import annotations

import atexit
import os
import sys
import threading
from importlib import import_module

import click

from .. import _COMMAND_PROCESS, __version__
from .common import OneLineUsage

#: command name -> (module in pendres.cli, one-line summary shown by --help)
COMMANDS = {
    "simulate": ("simulate", "Integrate the full equations of motion (13)-(14)."),
    "modulate": ("modulate", "Integrate the slow flow (44)-(47); --compare measures E_j against the full ODE."),
    "steady": ("steady", "Every steady state of the slow flow and its stability (Fig. 3)."),
    "sweep": ("sweep", "Frequency-response curves: branches, stability and folds (Figs. 4-6)."),
    "map": ("map", "Two-parameter map of the number of steady and stable states."),
    "curves": ("curves", "Fold and Hopf curves in two parameters with their cusp, BT, ... points."),
    "verify": ("verify", "Run the slow flow's steady states in the full equations; confirm or refute them."),
    "batch": ("batch", "Run a command over a grid of scenes (manifest), resumable, in parallel."),
    "warmup": ("warmup", "Compile every kernel now, once per machine (CI images, clusters)."),
    "resonances": ("resonances", "Every resonance condition, the scene's distance from it, the model covering it."),
}


def exit_now(code) -> None:
    """End a ``pendres`` process with exit status ``code`` (a ``SystemExit`` code) without
    Python's finalisation.

    Python's own exit clears every module and collects what they hold, which for numba's
    and LLVM's objects costs 0.1-0.25 s of CPU in a process about to end (half as much
    again as the kernel's whole load from the cache). Everything an exit must do is done
    first: the exit handlers run (``atexit``: h5py closing its files, multiprocessing
    joining its children, temporary folders removed) and stdout and stderr are flushed; a
    pipe closed by its reader gives exit status 120 as in Python. Where another thread
    still runs, the ordinary exit, which waits for it, is kept.
    """
    if code is None:
        code = 0
    elif not isinstance(code, int):
        print(code, file=sys.stderr)
        code = 1
    if threading.active_count() > 1:
        raise SystemExit(code)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):   # the reader closed the pipe (or the stream is closed)
            code = code or 120
    os._exit(code)


class LazyGroup(OneLineUsage, click.Group):
    def main(self, *args, **kwargs):
        """click's ``main``; in a ``pendres`` process (not a library call, a test's runner or
        a batch run), the process then ends by :func:`exit_now`."""
        if not _COMMAND_PROCESS or kwargs.get("standalone_mode", True) is False:
            return super().main(*args, **kwargs)
        try:
            super().main(*args, **kwargs)
        except SystemExit as exc:
            exit_now(exc.code)
        exit_now(0)

    def list_commands(self, ctx):
        return list(COMMANDS)

    def get_command(self, ctx, name):
        if name not in COMMANDS:
            return None
        module = import_module(f".{COMMANDS[name][0]}", __package__)
        return getattr(module, "command")

    def format_commands(self, ctx, formatter):
        rows = [(name, summary) for name, (_, summary) in COMMANDS.items()]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="pendres")
def cli():
    """pendres: resonance analysis of a kinematically excited spring pendulum.

    Every command reads one YAML scene (see configs/ for the paper's figures).
    """


if __name__ == "__main__":  # pragma: no cover
    cli()
