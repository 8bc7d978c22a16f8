"""The compiled kernels' one decorator, and the one line said before numba compiles.

Every module with compiled kernels takes ``njit`` from here instead of from numba. The
first such decoration imports numba and registers a listener for numba's
``numba:compile`` event, which numba fires only when a kernel is not in its disk
cache, just before it compiles it (``Dispatcher.compile``: the cache is tried first).
So a first run on a new machine (or after an upgrade) is never silent: the listener
hands one line per kind of kernel and process to the notifier that the command line
installed with :func:`set_notifier` (none under ``-q``; none in library use unless
asked). Compiles nested in another one (a helper of the integrator) say nothing more.

Importing this module does not import numba: ``pendres steady`` and ``--help`` never
load it unless a kernel is used.
"""

from __future__ import annotations

import time

#: Which kernels a top-level compile belongs to (module -> what the line calls them),
#: and about how long that compile takes on one core of a 2-core x86-64 machine (s;
#: ``scripts/bench_first_run.py`` measures it: the line is a forecast, not a promise).
KINDS = {
    "pendres.integrate": ("the integrator", 6),
    "pendres.ode": ("the integrator", 6),
    "pendres.modulation": ("the integrator", 6),
    "pendres.ode_sweep": ("the integrator", 6),
    "pendres.steady": ("the steady-state solver", 4),
    "pendres.models.internal12": ("the 1:2 internal-resonance model", 4),
}
OTHER = ("pendres's compiled kernels", 5)

_notify = None
_said: set = set()
_installed = False
#: compiles (top level) seen in this process: (module, qualified name, seconds)
compiled: list = []


def set_notifier(fn) -> None:
    """``fn(line)`` is called once per kind of kernel before numba compiles it (None: silent)."""
    global _notify
    _notify = fn


def message(module: str) -> str:
    what, seconds = KINDS.get(module, OTHER)
    return f"compiling {what} for this machine (once, about {seconds} s)…"


def _install() -> None:
    global _installed
    if _installed:
        return
    from numba.core import event

    class _Listener(event.Listener):
        depth = 0
        t0 = 0.0

        def on_start(self, ev):
            if self.depth == 0:
                self.t0 = time.perf_counter()
                module = getattr(getattr(ev.data.get("dispatcher"), "py_func", None), "__module__", "")
                self.module = module
                what = KINDS.get(module, OTHER)[0]
                if _notify is not None and what not in _said:
                    _said.add(what)
                    _notify(message(module))
            self.depth += 1

        def on_end(self, ev):
            self.depth -= 1
            if self.depth == 0:
                py = getattr(ev.data.get("dispatcher"), "py_func", None)
                compiled.append((self.module, getattr(py, "__qualname__", "?"),
                                 time.perf_counter() - self.t0))

    event.register("numba:compile", _Listener())
    _installed = True


def njit(*args, **kwargs):
    """``numba.njit``, with the compile notice installed first (same arguments)."""
    _install()
    from numba import njit as _njit
    return _njit(*args, **kwargs)
