"""The compiled kernels' one decorator, and the one line said before numba compiles.

Every module with compiled kernels takes ``njit`` from here instead of from numba. When
numba is loaded (below), a listener is registered for numba's ``numba:compile`` event,
which numba fires only when a kernel is not in its disk cache, just before it compiles
it (``Dispatcher.compile``: the cache is tried first).
So a first run on a new machine (or after an upgrade) is never silent: the listener
hands one line per kind of kernel and process to the notifier that the command line
installed with :func:`set_notifier` (none under ``-q``; none in library use unless
asked). Compiles nested in another one (a helper of the integrator) say nothing more.

numba itself is imported only when a kernel is first called (or asked for its
attributes): until then :func:`njit` hands out a stand-in that remembers the function and
the options. The first use imports numba, turns every stand-in into its dispatcher and puts
the dispatchers in place of the stand-ins in the globals of pendres's modules (where
compiled code looks them up), so reading a scene, refusing bad input, ``--help`` and the
commands without kernels never pay numba's import (about half a second).
"""

from __future__ import annotations

import time

#: Which kernels a top-level compile belongs to (module -> what the line calls them),
#: and about how long that compile takes on a quiet 2-core x86-64 machine (s; measured
#: by ``scripts/bench_first_run.py``; the line is a forecast, not a promise).
KINDS = {
    "pendres.integrate": ("the integrator", 10),
    "pendres.ode": ("the integrator", 10),
    "pendres.ode_sweep": ("the integrator", 10),
    "pendres.models.primary.flow": ("the integrator", 10),
    "pendres.models.primary.steady": ("the steady-state solver", 6),
    "pendres.models.internal12.flow": ("the 1:2 internal-resonance model", 5),
    "pendres.models.internal12.steady": ("the 1:2 internal-resonance model", 5),
    "pendres.torus.variational": ("the stability of the exact response", 10),
    "pendres.cycles.compiled": ("the periodic-orbit solver", 20),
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


_pending: list = []
_numba_njit = None


class Deferred:
    """A kernel before numba is imported: calls and attribute reads go to its dispatcher
    (created, with every other pending one, on the first of them)."""

    def __init__(self, fn, options):
        self.py_func = fn
        self.options = options
        self.dispatcher = None
        self.__wrapped__ = fn
        self.__doc__ = fn.__doc__
        self.__name__ = fn.__name__
        self.__qualname__ = fn.__qualname__
        self.__module__ = fn.__module__

    def __call__(self, *args, **kwargs):
        return resolve(self)(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(resolve(self), name)

    def __repr__(self):
        return f"<pendres kernel {self.__module__}.{self.__qualname__} (numba not loaded yet)>"


def _load() -> None:
    """Import numba, make every pending kernel's dispatcher, swap them into the modules."""
    global _numba_njit
    if _numba_njit is not None:
        return
    _install()
    from numba import njit as _njit
    _numba_njit = _njit
    for d in _pending:
        d.dispatcher = _njit(**d.options)(d.py_func)
    _pending.clear()
    import sys
    for name, module in list(sys.modules.items()):
        if module is None or not (name == "pendres" or name.startswith("pendres.")):
            continue
        space = vars(module)
        for key, value in list(space.items()):
            if isinstance(value, Deferred):
                space[key] = value.dispatcher


def resolve(fn):
    """The numba dispatcher of ``fn`` (a :class:`Deferred` or a dispatcher already)."""
    if isinstance(fn, Deferred):
        if fn.dispatcher is None:
            _load()
        return fn.dispatcher
    return fn


def njit(*args, **kwargs):
    """``numba.njit`` (same arguments), deferred until a kernel is first used, with the
    compile notice installed."""
    if args and callable(args[0]) and len(args) == 1 and not kwargs:
        return njit()(args[0])
    if args:
        raise TypeError("pendres.jit.njit takes keyword options only (no signatures)")

    def decorate(fn):
        if _numba_njit is not None:
            return _numba_njit(**kwargs)(fn)
        d = Deferred(fn, kwargs)
        _pending.append(d)
        return d

    return decorate


def say(line: str) -> None:
    """Hand ``line`` to the notifier of :func:`set_notifier` (once per process; nothing
    under ``-q`` or in library use): for what a run must not do silently, such as leaving
    a compiled path for a slower one."""
    if _notify is not None and line not in _said:
        _said.add(line)
        _notify(line)
