"""The compiled kernels' one decorator, and the one line said before numba compiles.

Every module with compiled kernels takes ``njit`` from here instead of from numba. When
numba is loaded (below), a listener is registered for numba's ``numba:compile`` event,
which numba fires only when a kernel is not in its disk cache, just before it compiles
it (``Dispatcher.compile``: the cache is tried first).
So a first run on a new machine (or after an upgrade) is never silent: the listener
hands one line per kernel that compiles (its kind, its name; the kind's forecast with the
first of its kind in a process) to the notifier that the command line
installed with :func:`set_notifier` (none under ``-q``; none in library use unless
asked). Compiles nested in another one (a helper of the integrator) say nothing more.

numba itself is imported only when a kernel is first called (or asked for its
attributes): until then :func:`njit` hands out a stand-in that remembers the function and
the options. A kernel's first use imports numba, makes that kernel's dispatcher and puts it
in place of the stand-in in the globals of pendres's modules; before numba compiles
anything, every remaining stand-in is turned into its dispatcher the same way (compiled
code looks its callees up in those globals). So reading a scene, refusing bad input,
``--help`` and the commands without kernels never pay numba's import (about half a
second), and a command that finds its kernels in the cache makes only their dispatchers.

The build compiles the default groups of kernels into numba's cache beside the sources
(``setup.py``, ``pendres.warmup.DEFAULT``), and the wheel carries them. numba reads them there
itself when that is its cache; when it is not (``NUMBA_CACHE_DIR`` set, or a folder numba
cannot write), a kernel missing from numba's cache is read from there
(:func:`_load_installed`), under numba's own keys (its version, the source's content, the
machine); ``PENDRES_INSTALLED_KERNELS=0`` turns that off.

Even with every kernel in the cache, and loaded without numba's compiler set-up
(:func:`_load_cached_without_refresh`), numba costs a third of a second or more of CPU
(its import, its runtime, the object code), and its first compile of a kernel a large
part of a second more than the kernel's own: work that is cheap in numpy over arrays (the
slow flow's steady states, :mod:`pendres.models.primary.steady` and
:mod:`pendres.models.internal12.steady`) is written in numpy instead, and loads no numba.
"""

from __future__ import annotations

import sys
import time

#: Which kernels a top-level compile belongs to (module -> what the line calls them),
#: and about how long that compile takes on a quiet 2-core x86-64 machine (s; measured
#: by ``scripts/bench_first_run.py``; the line is a forecast, not a promise).
KINDS = {
    "pendres.integrate": ("the integrator", 6),
    "pendres.ode": ("the integrator", 6),
    "pendres.ode_sweep": ("the integrator", 6),
    "pendres.models.primary.flow": ("the integrator", 6),
    "pendres.models.primary.second": ("the second-order primary model", 5),
    "pendres.models.internal12.flow": ("the 1:2 internal-resonance model", 5),
    "pendres.models.internal12.flow2": ("the second-order 1:2 internal-resonance model", 5),
    "pendres.models.internal12.steady2": ("the second-order 1:2 internal-resonance model", 8),
    "pendres.torus.variational": ("the stability of the exact response", 10),
    "pendres.cycles.compiled": ("the periodic-orbit solver", 9),
}
OTHER = ("pendres's compiled kernels", 5)

_notify = None
_said: set = set()
_installed = False
#: compiles (top level) seen in this process: (module, qualified name, seconds)
compiled: list = []


def set_notifier(fn) -> None:
    """``fn(line)`` is called before numba compiles a kernel, once per kernel and process
    (None: silent)."""
    global _notify
    _notify = fn


def message(module: str, kernel: str | None = None, first: bool = True) -> str:
    """The line said before ``kernel`` of ``module`` compiles: the kind of kernel, its name
    (so that a later command compiling another kernel of the same kind does not seem to
    repeat a compile that was said to happen once), the forecast for the whole kind with
    the first of its kernels in a process."""
    what, seconds = KINDS.get(module, OTHER)
    when = f"once, about {seconds} s" if first else "once"
    return f"compiling {what} for this machine ({when})" + (f": {kernel}" if kernel else "") + "…"


def _kernel_name(py) -> str:
    """A kernel's name as the compile line gives it; a chunk kernel made per right-hand side
    (``integrate.make_stepper``) by the right-hand side and its method, another kernel made
    per right-hand side (the collocation's evaluation) by its own name and the right-hand
    side."""
    name = getattr(py, "__qualname__", None) or "?"
    rhs = (getattr(py, "__globals__", None) or {}).get("RHS")
    if "<locals>" not in name or rhs is None:
        return name
    import sys
    free = dict(zip(py.__code__.co_freevars, (c.cell_contents for c in py.__closure__ or ())))
    rhs = getattr(rhs, "py_func", rhs)
    of = f"{getattr(rhs, '__module__', '?')}.{getattr(rhs, '__qualname__', '?')}"
    if "METHOD" not in free:
        return f"{name.split('.')[-1]} of {of}"
    ids = getattr(sys.modules.get("pendres.integrate"), "METHOD_IDS", {})
    method = next((m for m, i in ids.items() if i == free.get("METHOD")), "?")
    extrema = ", with extrema" if free.get("EXTREMA") else ""
    return f"{method} steps of {of}{extrema}"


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
                _load()     # every kernel a dispatcher before the compiler reads globals
                _fill_envs()
                _import_arraymath_without_scipy_linalg()
                _runtime_for(ev.data.get("dispatcher"))
                self.t0 = time.perf_counter()
                py = getattr(ev.data.get("dispatcher"), "py_func", None)
                module = getattr(py, "__module__", "") or ""
                self.module = module
                what = KINDS.get(module, OTHER)[0]
                kernel = ("kernel", id(ev.data.get("dispatcher")))
                if _notify is not None and kernel not in _said:   # once per kernel, not per signature
                    _said.add(kernel)
                    _notify(message(module, _kernel_name(py), first=what not in _said))
                    _said.add(what)
            self.depth += 1

        def on_end(self, ev):
            self.depth -= 1
            if self.depth == 0:
                py = getattr(ev.data.get("dispatcher"), "py_func", None)
                compiled.append((self.module, getattr(py, "__qualname__", "?"),
                                 time.perf_counter() - self.t0))

    event.register("numba:compile", _Listener())
    _load_cached_without_refresh()
    _installed = True


def _load_cached_without_refresh() -> None:
    """Load kernels from numba's disk cache without first refreshing its compiler.

    Before each load from the cache numba "refreshes" its target context: it imports every
    module of its compiler's implementations (numpy's arrays, random numbers, typed
    containers, ...; ``numba.np.arraymath`` imports scipy.linalg for a BLAS check) and
    installs their registries, about a third of a second on a 2-core machine, although a
    cached kernel is machine code that needs none of them: only numba's runtime (the
    memory allocator that ``NRT`` initialises), which is what is done here instead. A
    compile still refreshes first (numba's compiler does so itself). The cached kernel's
    environments are rebuilt as numba does, except those of numba's own library functions
    compiled into it (``np.empty``'s, of ``numba.np.arrayobj``): numba imports their module
    to hand its namespace to the environment, which machine code never reads (it reads
    the environment's constants), and that import (with numba's string and hashing
    implementations) costs about 0.03-0.05 s of a warm start; the namespace is filled in
    before anything compiles (:func:`_fill_envs`). Where numba's cache or environment
    classes do not have the expected shape (another numba version), numba is left as it is.
    """
    from numba.core import caching

    cache = getattr(caching, "Cache", None)
    if cache is None or not all(hasattr(cache, a) for a in (
            "load_overload", "_load_overload", "_guard_against_spurious_io_errors")):
        return

    from numba.core import environment
    rebuild = getattr(environment, "_rebuild_env", None)
    lazy = rebuild is not None and all(hasattr(environment, a) for a in (
        "Environment", "lookup_environment"))

    def lazy_rebuild(modname, consts, env_name):
        # the environment of a function of numba's own library (np.empty's implementation,
        # in numba.np.arrayobj) without importing its module: nopython code reads only the
        # constants; the module's names are added before anything compiles (_fill_envs)
        if modname in sys.modules or not str(modname).startswith("numba."):
            return rebuild(modname, consts, env_name)
        env = environment.lookup_environment(env_name)
        if env is not None:
            return env
        scope = {"__name__": modname}
        env = environment.Environment(scope)
        env.consts[:] = consts
        env.env_name = env_name
        environment.Environment._memo[env_name] = env
        _unfilled.append((modname, scope))
        return env

    def load_overload(self, sig, target_context):
        _initialize_runtime(target_context, getattr(self, "_cache_path", None), _installed_folder(self))
        if lazy:
            environment._rebuild_env = lazy_rebuild   # what the cached kernel's pickle calls
        try:
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context) or _load_installed(self, sig, target_context)
            # None returned if the `with` block swallows an exception (as numba's own)
        finally:
            if lazy:
                environment._rebuild_env = rebuild

    load_overload.__doc__ = cache.load_overload.__doc__
    cache.load_overload = load_overload


def _installed_folder(cache):
    """The ``__pycache__`` folder beside the source of ``cache``'s kernel, where the kernels
    compiled when the package was built are (``setup.py``), when numba's cache for this
    process is elsewhere (``NUMBA_CACHE_DIR`` set, or the installed folder not writable:
    numba then caches in the user's folder); None where it is this process's cache itself
    (numba reads it as its own), does not exist, or ``PENDRES_INSTALLED_KERNELS=0``."""
    import os
    found = getattr(cache, "_pendres_installed", False)
    if found is not False:
        return found
    folder = None
    try:
        if os.environ.get("PENDRES_INSTALLED_KERNELS", "1").strip() != "0":
            import inspect
            here = os.path.join(os.path.dirname(os.path.abspath(inspect.getfile(cache._py_func))),
                                "__pycache__")
            if os.path.isdir(here) and os.path.abspath(cache._cache_path) != here:
                folder = here
    except Exception:   # a kernel without a source file, or another numba's cache
        folder = None
    cache._pendres_installed = folder
    return folder


def _installed_index(cache):
    """numba's index of ``cache``'s kernel in its :func:`_installed_folder` (an
    ``IndexDataCacheFile`` there, with this process's source stamp: numba's own checks of
    its version, of the source's content and of the machine apply), or None."""
    folder = _installed_folder(cache)
    own = getattr(cache, "_cache_file", None)
    if folder is None or own is None:
        return None
    try:
        return type(own)(cache_path=folder, filename_base=cache._impl.filename_base,
                         source_stamp=own._source_stamp)
    except Exception:   # another numba's cache files
        return None


def _load_installed(cache, sig, target_context):
    """``sig``'s overload of ``cache``'s kernel from the kernels compiled at build time
    (:func:`_installed_folder`), read where they are (nothing is copied or written), or
    None: not there, not for this machine, this numba or this source, or unreadable (numba
    then compiles as without them)."""
    if not getattr(cache, "_enabled", True):
        return None
    index = _installed_index(cache)
    if index is None:
        return None
    try:
        data = index.load(cache._index_key(sig, target_context.codegen()))
        return None if data is None else cache._impl.rebuild(target_context, data)
    except Exception:
        return None


def _initialize_runtime(target_context, folder, installed=None) -> None:
    """Initialise numba's runtime (``rtsys.initialize``) with its few compiled functions
    (reference counts, the data of a memory block, atomics) loaded from a file of object
    code in ``folder`` (the kernels' cache folder) instead of compiled by LLVM, as every
    process does otherwise (about 0.035 s of CPU, against 0.003 s loaded),
    or loaded from the same file in ``installed`` (the folder of the kernels compiled when
    the package was built, :func:`_installed_folder`).

    The file is named by a hash of what determines the machine code (the functions' LLVM
    IR, which numba builds afresh each time, the machine as numba's cache keys it, the
    llvmlite and numba versions) and written the first time, or again where it cannot be
    read (atomically; a folder that cannot be written only means compiling again next
    time). Where numba's runtime does not have the expected shape (another numba version),
    or anything else fails, numba initialises it as it does itself."""
    from numba.core.runtime import nrtdynmod, rtsys
    if getattr(rtsys, "_init", False):
        return
    compile_nrt = getattr(nrtdynmod, "compile_nrt_functions", None)
    if folder is None or compile_nrt is None or not hasattr(nrtdynmod, "create_nrt_module"):
        rtsys.initialize(target_context)
        return

    def compile_or_load(ctx):
        import hashlib
        import os
        import pickle

        import llvmlite
        import numba
        try:
            ir_mod, library = nrtdynmod.create_nrt_module(ctx)
            codegen = ctx.codegen()
            key = hashlib.sha256(repr((str(ir_mod), codegen.magic_tuple(), llvmlite.__version__,
                                       numba.__version__)).encode()).hexdigest()[:24]
            name = f"numba-runtime-{key}.nbo"
            path = os.path.join(folder, name)
            for where in (folder, installed) if installed else (folder,):
                try:
                    with open(os.path.join(where, name), "rb") as fh:
                        return codegen.unserialize_library(pickle.load(fh))
                except Exception:   # none yet, or not readable: compiled and written anew
                    pass
            library.enable_object_caching()
            library.add_ir_module(ir_mod)
            library.finalize()
            try:
                tmp = f"{path}.{os.getpid()}.tmp"
                with open(tmp, "wb") as fh:
                    pickle.dump(library.serialize_using_object_code(), fh, protocol=4)
                os.replace(tmp, path)
            except OSError:
                pass
            return library
        except Exception:   # another numba's runtime, or a broken file: numba's own way
            return compile_nrt(ctx)

    nrtdynmod.compile_nrt_functions = compile_or_load   # what rtsys.initialize calls
    try:
        rtsys.initialize(target_context)
    finally:
        nrtdynmod.compile_nrt_functions = compile_nrt


def _runtime_for(dispatcher) -> None:
    """Before a compile for the CPU: numba's runtime as :func:`_initialize_runtime` sets it
    up, its file in the folder of the kernel's cache (a kernel without a disk cache, or
    for another target: numba sets it up itself, as before)."""
    from numba.core.cpu import CPUContext
    ctx = getattr(dispatcher, "targetctx", None)
    if isinstance(ctx, CPUContext):
        cache = getattr(dispatcher, "_cache", None)
        _initialize_runtime(ctx, getattr(cache, "_cache_path", None),
                            _installed_folder(cache) if cache is not None else None)


def _import_arraymath_without_scipy_linalg() -> None:
    """Import ``numba.np.arraymath`` (numba's NumPy functions, which its compiler's set-up
    imports before the first compile) with its test for a BLAS done without importing
    ``scipy.linalg``: 0.15-0.3 s of CPU of the first compile in a process, for kernels
    that use no linear algebra.

    At its import the module asks ``numba.np.linalg.ensure_blas()`` whether scipy's BLAS
    can be had (the answer picks the inner product of ``np.correlate``/``np.convolve``),
    which imports ``scipy.linalg.cython_blas`` and with it all of ``scipy.linalg``. During
    that import the question is answered by whether that extension module is installed
    (found on scipy's path, not imported) and by numba's own test of its integer width;
    numba's ``ensure_blas`` is put back right after, so every kernel that does use BLAS
    or LAPACK imports scipy's modules as before, when it compiles. Where numba does not
    have the expected shape (another version), or arraymath is imported already, numba
    imports it itself."""
    if "numba.np.arraymath" in sys.modules:
        return
    try:
        from importlib.machinery import PathFinder
        from os import path

        import scipy
        from numba.np import linalg
        real = linalg.ensure_blas
        width = linalg._check_lapack_int_width
    except (ImportError, AttributeError):
        return

    def ensure_blas():
        where = [path.join(p, "linalg") for p in scipy.__path__]
        if PathFinder.find_spec("scipy.linalg.cython_blas", where) is None:
            raise ImportError("scipy 0.16+ is required for linear algebra")
        width()

    linalg.ensure_blas = ensure_blas
    try:
        from numba.np import arraymath
    finally:
        linalg.ensure_blas = real
    if getattr(arraymath, "ensure_blas", None) is ensure_blas:
        arraymath.ensure_blas = real


#: (module name, namespace) of the environments rebuilt without their module
_unfilled: list = []


def _fill_envs() -> None:
    """Give the environments of :func:`_load_cached_without_refresh` their module's names
    (before a compile, which imports those modules anyway)."""
    from importlib import import_module
    while _unfilled:
        modname, scope = _unfilled.pop()
        scope.update(vars(import_module(modname)))


def preload(dispatcher):
    """Load ``dispatcher``'s one overload from numba's disk cache now, by the signature
    in the cache's index, instead of on its first call; returns ``dispatcher``.

    numba's first call of a kernel with no overload yet types every argument in Python
    (``typeof``: for an array that imports ``numpy.ma``, 0.01-0.02 s, for its test of
    masked arrays) and runs the compile chain's set-up (entry points) before it looks in
    the cache; with the overload in place, the first call is dispatched as every later
    one (by the arguments' types, in numba's C code), and the arrays among them that numba
    has not seen yet in this process are typed by :func:`_typeof_exact_arrays`. Nothing
    is done where the index holds no entry for this machine and this code, or more than
    one (numba then picks the overload on the first call as usual), or where numba's
    cache does not have the expected shape (another numba version); nothing ever
    compiles here.
    """
    cache = getattr(dispatcher, "_cache", None)
    index_file = getattr(cache, "_cache_file", None)
    if getattr(dispatcher, "overloads", True) or not hasattr(index_file, "_load_index") \
            or not hasattr(cache, "_index_key"):
        return dispatcher
    from numba.core.compiler_lock import global_compiler_lock
    with global_compiler_lock:
        try:
            ctx = dispatcher.targetctx
            codegen = ctx.codegen()
            sigs = [key[0] for key in index_file._load_index()
                    if key == cache._index_key(key[0], codegen)]
            installed = _installed_index(cache) if not sigs else None
            if installed is not None:   # none in this process's cache: those built with pendres
                sigs = [key[0] for key in installed._load_index()
                        if key == cache._index_key(key[0], codegen)]
        except Exception:   # an unreadable index: numba's own first call will say why
            return dispatcher
        if len(sigs) != 1 or dispatcher.overloads:
            return dispatcher
        cres = cache.load_overload(sigs[0], ctx)
        if cres is None:
            return dispatcher
        dispatcher._cache_hits[sigs[0]] += 1
        if not cres.objectmode:     # as numba's Dispatcher.compile after a cache hit
            ctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
        dispatcher.add_overload(cres)
    dispatcher.typeof_pyval = _typeof_exact_arrays(dispatcher.typeof_pyval)
    return dispatcher


def _typeof_exact_arrays(general):
    """numba's typing of a call's argument (``Dispatcher.typeof_pyval``, which numba's C
    dispatcher asks once per process for each kind of array it has not seen), with the
    arrays of type ``numpy.ndarray`` itself typed as numba's ``typeof`` types them
    (dtype, dimensions, layout, writeable) but without its test for masked arrays, which
    imports ``numpy.ma`` (0.01-0.02 s; an exact ndarray is no masked array).
    ``tests/test_startup.py`` holds the two the same."""
    import numpy as np
    from numba.core import types
    from numba.np import numpy_support

    def typeof_pyval(val):
        if type(val) is np.ndarray:
            try:
                return types.Array(numpy_support.from_dtype(val.dtype), val.ndim,
                                   numpy_support.map_layout(val), readonly=not val.flags.writeable)
            except Exception:   # what numba does not support: its own typeof says so
                pass
        return general(val)

    return typeof_pyval


_pending: list = []
_numba_njit = None


class Deferred:
    """A kernel before numba is imported: calls and attribute reads go to its dispatcher
    (created on the first of them)."""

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
        # numba reads a global kernel's attributes when it compiles a caller (its type,
        # ``targetoptions`` for inlining): they are the dispatcher's. Python's own special
        # names are not forwarded (copying or pickling a stand-in must not load numba).
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return getattr(resolve(self), name)

    def __repr__(self):
        return f"<pendres kernel {self.__module__}.{self.__qualname__} (numba not loaded yet)>"


def _numba_njit_loaded():
    """numba's ``njit``, numba imported (once) with the compile notice and the cache loads
    of :func:`_load_cached_without_refresh` installed."""
    global _numba_njit
    if _numba_njit is None:
        _install()
        from numba import njit as _njit
        _numba_njit = _njit
    return _numba_njit


def _swap(done) -> None:
    """Put the dispatchers of the stand-ins ``done`` in their place in pendres's modules
    (where Python callers and compiled code look them up)."""
    import sys
    ids = {id(d) for d in done}
    for name, module in list(sys.modules.items()):
        if module is None or not (name == "pendres" or name.startswith("pendres.")):
            continue
        space = vars(module)
        for key, value in list(space.items()):
            if id(value) in ids and isinstance(value, Deferred):
                space[key] = value.dispatcher


def _make(d) -> None:
    """The dispatcher of one stand-in, swapped into the modules."""
    d.dispatcher = _numba_njit_loaded()(**d.options)(d.py_func)
    if d in _pending:
        _pending.remove(d)
    _swap([d])


def _load() -> None:
    """Import numba, make every pending kernel's dispatcher, swap them into the modules.

    Done before numba compiles anything (the compile notice's listener calls it), so that
    the compiler finds dispatchers in every module; a kernel loaded from the cache needs
    only its own (:func:`resolve`), and making all ~40 costs about 0.07 s."""
    _numba_njit_loaded()
    done = list(_pending)
    for d in done:
        if d.dispatcher is None:
            d.dispatcher = _numba_njit(**d.options)(d.py_func)
    _pending.clear()
    _swap(done)


def resolve(fn):
    """The numba dispatcher of ``fn`` (a :class:`Deferred` or a dispatcher already)."""
    if isinstance(fn, Deferred):
        if fn.dispatcher is None:
            _make(fn)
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
