"""pendres: resonance analysis of a kinematically excited spring pendulum.

The library is the product; the ``pendres`` command is a thin shell over it.
Heavy modules (numba kernels, h5py, matplotlib) are imported on first use.
"""

from __future__ import annotations

import sys as _sys


def _started_as_pendres() -> bool:
    """The process is the ``pendres`` command (its script or ``python -m pendres.cli.main``)."""
    if _sys.argv and _sys.argv[0].rsplit("/", 1)[-1] == "pendres":
        return True
    argv = getattr(_sys, "orig_argv", None) or _sys.argv
    return "-m" in argv and argv.index("-m") + 1 < len(argv) and argv[argv.index("-m") + 1] == "pendres.cli.main"


def _interrupted_while_loading(signum, frame):   # pragma: no cover - exercised in a subprocess
    import os
    os.write(2, b"Interrupted; no output file was written or replaced.\n")
    os._exit(128 + signum)


#: Whether this process is the ``pendres`` command, decided once when the package is first
#: imported (tests and batch runs set ``sys.argv`` to a command line later).
_COMMAND_PROCESS = _started_as_pendres()

if _COMMAND_PROCESS:
    # first thing, before any heavy import: a signal while the modules load is one line and
    # exit code 128 + N, not a KeyboardInterrupt traceback or a silent death (pendres.interrupt
    # takes over when the command runs)
    import signal as _signal
    for _name, _default in (("SIGINT", _signal.default_int_handler), ("SIGTERM", _signal.SIG_DFL),
                            ("SIGHUP", _signal.SIG_DFL)):
        _sig = getattr(_signal, _name, None)
        if _sig is not None and _signal.getsignal(_sig) is _default:
            _signal.signal(_sig, _interrupted_while_loading)

from importlib import import_module  # noqa: E402

__version__ = "0.1.0"

# public name -> module that defines it (imported lazily, keeps `pendres --help` fast)
_EXPORTS = {
    # records and errors
    "Params": "params",
    "Initial": "params",
    "TimeGrid": "params",
    "SolverOptions": "params",
    "Outputs": "params",
    "Scene": "params",
    "Axis": "params",
    "PendresError": "errors",
    "SceneError": "errors",
    "OutsideValidityError": "errors",
    # scenes
    "load_scene": "config",
    "parse_scene": "config",
    # full equations of motion (13)-(14)
    "simulate": "simulation",
    "simulate_scene": "simulation",
    "Trajectory": "simulation",
    # slow flow (44)-(47)
    "SlowFlow": "models.primary.flow",
    "modulate": "modulation",
    "modulate_scene": "modulation",
    "compare": "modulation",
    "compare_scene": "modulation",
    "Modulation": "modulation",
    "modulation_error": "metrics",
    # steady states and stability
    "solve_steady": ("models.primary.steady", "solve"),
    "steady_scene": "models",
    "SteadyStates": "models.base",
    # sweeps and maps
    "sweep": "sweeps",
    "family_sweep": "sweeps",
    "count_map": "sweeps",
    "sweep_scene": "sweeps",
    "map_scene": "sweeps",
    # fold and Hopf curves in two parameters
    "find_curves": "curves",
    "curves_scene": "curves",
    "Curves": "curves",
    # slow-flow models and the output convention
    "models": ("models", None),
    "record": "records",
    "summary": "records",
    "write": "io_hdf5",
    # the full equations as the judge
    "measure_attractor": ("attractor", "measure"),
    "Attractor": "attractor",
    "verify_scene": "verify",
    "Executor": "executor",
}


def __getattr__(name):
    where = _EXPORTS.get(name)
    if where is None:
        raise AttributeError(f"module 'pendres' has no attribute {name!r}")
    module, attr = where if isinstance(where, tuple) else (where, name)
    loaded = import_module(f".{module}", __name__)
    return loaded if attr is None else getattr(loaded, attr)


def __dir__():
    return sorted(list(globals()) + list(_EXPORTS))


__all__ = ["__version__", *_EXPORTS]
