"""pendres: resonance analysis of a kinematically excited spring pendulum.

The library is the product; the ``pendres`` command is a thin shell over it.
Heavy modules (numba kernels, h5py, matplotlib) are imported on first use.
"""

from __future__ import annotations

from importlib import import_module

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
