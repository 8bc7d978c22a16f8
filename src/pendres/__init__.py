"""pendres: resonance analysis of a kinematically excited spring pendulum.

The library is the product; the ``pendres`` command is a thin shell over it.
Heavy modules (numba kernels, h5py, matplotlib) are imported on first use.
"""

from __future__ import annotations

from importlib import import_module

__version__ = "0.1.0"

# public name -> module that defines it (imported lazily, keeps `pendres --help` fast)
_EXPORTS = {
    "Params": "params",
    "Initial": "params",
    "TimeGrid": "params",
    "SolverOptions": "params",
    "Outputs": "params",
    "Scene": "params",
    "PendresError": "errors",
    "SceneError": "errors",
    "load_scene": "config",
    "parse_scene": "config",
    "simulate": "simulate",
    "Trajectory": "simulate",
}


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'pendres' has no attribute {name!r}")
    return getattr(import_module(f".{module}", __name__), name)


def __dir__():
    return sorted(list(globals()) + list(_EXPORTS))


__all__ = ["__version__", *_EXPORTS]
