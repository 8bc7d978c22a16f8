"""Compile every kernel once, ahead of the first real run (``pendres warmup``).

numba compiles a kernel the first time it is called and keeps the machine code in its
disk cache (``NUMBA_CACHE_DIR``, else ``__pycache__`` beside the sources); later processes
load it in well under a second. A CI image, a cluster's shared environment or a new
install runs :func:`run` once so that no command, no pool worker and no Dask worker
compiles later. Each step calls the library the way the commands do, on a tiny problem,
so the kernels and their signatures are exactly the ones the commands use.

Each group of kernels has a key (:func:`keys`); ``python -m pendres.warmup --only KEYS --jobs
N`` runs the groups in N processes at once (:func:`run_shared`), as the build does for the
groups of :data:`DEFAULT` (``setup.py``: the wheel then carries them) and the suite's warm-up
for all of them.
"""

from __future__ import annotations

import os
import time

import numpy as np

from . import integrate, jit, ode_sweep
from .ode import Integrator
from .models import get
from .params import Params

#: the full equations' parameters of a warm-up run: every term present (a kernel serves
#: every scene: absent terms are skipped at run time, see ``ode.accel``)
_FULL = dict(w=0.23, c1=0.002, c2=0.004, f1=0.001, p1=1.76, f2=0.0005, rx=0.001, px=0.98,
             ry=0.001, py=7.3)


def _params(**kw):
    kw.setdefault("p2", kw["w"])
    return Params(**kw)


def _full_ode(method: str) -> None:
    integ = Integrator(_params(**_FULL), np.array([0.01, 0.0, 0.01, 0.0]), 0.0, 1.0,
                       method=method, extrema=(True, True))
    integ.run(np.array([0.0, 0.5]))


def _ramp(parameter: str, method: str) -> None:
    k = ode_sweep.kernel(parameter, method)
    p = np.zeros(ode_sweep.N_RAMP_PARAMS)
    p[0] = 0.23
    integrate.Stepper(k, p, np.full(5, 0.01), 0.0, 0.1).run(np.array([0.0, 0.05]))


def _model_steps(name: str, params, steady_kernels: bool = True) -> list:
    """The model's slow flow, and its steady states where their solver has kernels (the
    first-order solvers of both models are numpy)."""
    model = get(name)

    coefficients = next(iter(model.coefficient_sets))

    def slow_flow():
        fl = model.flow(params, coefficients)
        s0 = np.full(len(model.state_names), 0.01)
        integrate.solve(integrate.make_stepper(model.kernel, s0.size, "dopri5"),
                        model.parameter_vector(fl), s0, np.array([0.0, 0.5, 1.0]))

    def steady():
        model.solve(model.flow(params, coefficients))

    return [(f"flow-{name}", f"slow flow of the {name} model (integrator, dopri5)", slow_flow)] + (
        [(f"steady-{name}", f"steady states of the {name} model", steady)] if steady_kernels else [])


def _cycles(name: str, params) -> None:
    """The collocation kernels of the model's periodic orbits (``cycles.compiled``): the
    evaluation (with and without the Jacobian), the condensation, both solves, the
    monodromy and the parameter interpolant, on a small mesh (the kernels do not depend on
    its size)."""
    # imported on first use: scipy stays off the start-up path
    from .cycles import collocation as col
    from .cycles import compiled as cc
    from .cycles.field import of_scene
    model = get(name)
    coefficients = next(iter(model.coefficient_sets))
    q = params.sigma1
    field = of_scene(params, coefficients, "sigma1", name)
    mesh = col.Mesh.uniform(4, 4)
    s = np.sin(2 * np.pi * mesh.times())
    Y = 0.01 + 0.01 * np.stack([s, np.roll(s, 1), np.roll(s, 2), np.roll(s, 3)], axis=-1)
    for with_q in (True, False):
        system = cc.System(field, mesh, 0, 4, with_q, bounds=(q - 0.01, q + 0.01))
        R, jac = system.evaluate(Y, 1.0, q)
        system.residual(1.01 * Y, 1.0, q)
        if with_q:
            jac.scaled(np.ones(jac.shape[1])).bordered_solve(np.ones(jac.shape[1]), np.ones(jac.shape[1]))
        else:
            jac.solve(np.ones(jac.shape[0]))
        jac.monodromy()


def _torus_stability(method: str) -> None:
    # imported on first use: scipy stays off the start-up path
    from .torus import Torus
    from .torus.stability import floquet
    params = _params(w=0.23, c1=0.002, c2=0.003, f2=0.001, rx=0.002, px=1.03, p2=0.2)
    torus = Torus(omega=[params.px, params.p2], values=np.zeros((2, 3, 3)), params=params)
    floquet(torus, params, grid=None, method=method)


def _all_steps() -> list:
    """(key, what, callable) for every group of kernels, in the order :func:`run` takes them;
    the key names the group in ``--only`` and ``PENDRES_BUILD_KERNELS``."""
    out = [("ode-dop853", "full equations (13)-(14), dop853", lambda: _full_ode("dop853")),
           ("ode-dopri5", "full equations (13)-(14), dopri5", lambda: _full_ode("dopri5"))]
    out += _model_steps("primary", _params(**_FULL), steady_kernels=False)
    out += _model_steps("internal-1:2", _params(w=0.5, rx=0.002, px=1.0, c1=0.02, c2=0.01),
                        steady_kernels=False)
    out += _model_steps("internal-1:2@2", _params(w=0.5, rx=0.002, px=1.0, c1=0.02, c2=0.01))
    out.append(("cycles-primary", "periodic orbits of the primary model (collocation)",
                lambda: _cycles("primary", _params(**_FULL))))
    out.append(("cycles-internal-1:2", "periodic orbits of the internal-1:2 model (collocation)",
                lambda: _cycles("internal-1:2", _params(w=0.5, rx=0.002, px=1.0, c1=0.02, c2=0.01))))
    for parameter in ("sigma1", "sigma2"):
        for method in ("dop853", "dopri5"):
            out.append((f"ramp-{parameter}-{method}",
                        f"adiabatic sweep of {parameter} (full equations, {method})",
                        lambda p=parameter, m=method: _ramp(p, m)))
    for method in ("hill", "map"):
        out.append((f"torus-{method}", f"stability of the exact response ({method})",
                    lambda m=method: _torus_stability(m)))
    return out


#: the groups of ``"default"``, the set compiled when the package is built (``setup.py``,
#: ``PENDRES_BUILD_KERNELS`` unset): those of the commands the README shows on the shipped
#: scenes (``simulate``, ``modulate`` and ``verify`` of both models, ``--cycles``); the others
#: compile on first use (with the compile line) or with ``pendres warmup``. The stability
#: of the exact response would also need scipy in the build environment.
DEFAULT = ("ode-dop853", "flow-primary", "flow-internal-1:2", "cycles-primary")

#: about how long each group compiles (CPU s, ``pendres warmup`` on a quiet 2-core machine):
#: processes sharing the steps (:func:`run_shared`) take the longest first, so that none is
#: left with a long one at the end
SECONDS = {"ode-dop853": 6, "ode-dopri5": 4, "flow-primary": 4, "flow-internal-1:2": 3,
           "flow-internal-1:2@2": 4, "steady-internal-1:2@2": 7, "cycles-primary": 11,
           "cycles-internal-1:2": 2, "ramp-sigma1-dop853": 5, "ramp-sigma1-dopri5": 4,
           "ramp-sigma2-dop853": 5, "ramp-sigma2-dopri5": 4, "torus-hill": 1, "torus-map": 6}


def keys(which: str = "all") -> list:
    """The keys of the groups ``which`` names: ``"all"``, ``"default"`` (:data:`DEFAULT`) or
    keys separated by commas, in the order of the steps; ``ValueError`` names an unknown key."""
    every = [k for k, _, _ in _all_steps()]
    which = which.strip()
    if which == "all":
        return every
    if which == "default":
        return [k for k in every if k in DEFAULT]
    asked = [k.strip() for k in which.split(",") if k.strip()]
    unknown = [k for k in asked if k not in every]
    if unknown or not asked:
        raise ValueError(f"unknown group of kernels {unknown[0] if unknown else which!r}; expected "
                         f"'all', 'default' or keys among: {', '.join(every)}")
    return [k for k in every if k in asked]


def _chosen(only) -> list:
    """(key, what, callable) of every group, or of the groups of the keys ``only``."""
    return [(k, what, fn) for k, what, fn in _all_steps() if only is None or k in only]


def steps(only=None) -> list:
    """(what, callable) for every group of kernels (or the groups of the keys ``only``), in
    the order :func:`run` takes them."""
    return [(what, fn) for _, what, fn in _chosen(only)]


def run(before=None, after=None, only=None, claims=None, errors=None) -> list:
    """Run every step (or those of the keys ``only``); returns ``[(what, seconds, compiled)]``
    where ``compiled`` says whether numba compiled anything in that step (False: all loaded
    from the cache). ``before(what)`` is called before each step, ``after(what, seconds,
    compiled)`` after it. With ``claims`` (a folder shared by several processes, see
    :func:`run_shared`) a step is run only by the process that claims it first, a file
    created exclusively there. With ``errors`` (a list), a step that fails adds ``(what,
    exception)`` to it and the others still run; without, its exception propagates."""
    rows = []
    chosen = _chosen(only)
    if claims is not None:      # the longest first
        chosen.sort(key=lambda step: -SECONDS.get(step[0], 5))
    for key, what, fn in chosen:
        if claims is not None and not _claim(claims, key):
            continue
        if before:
            before(what)
        n0 = len(jit.compiled)
        t0 = time.perf_counter()
        try:
            fn()
        except Exception as e:
            if errors is None:
                raise
            errors.append((what, e))
            continue
        rows.append((what, time.perf_counter() - t0, len(jit.compiled) > n0))
        if after:
            after(*rows[-1])
    return rows


def _claim(folder, key: str) -> bool:
    try:
        os.close(os.open(os.path.join(folder, key.replace(":", "_")), os.O_CREAT | os.O_EXCL))
    except FileExistsError:
        return False
    return True


def run_shared(jobs: int, only=None, env=None, timeout=None) -> list:
    """Run the steps in ``jobs`` processes at once (``python -m pendres.warmup``), each step
    in the first process free to take it: numba compiles in one thread, so a cold cache
    compiles about ``jobs`` times faster on as many cores. ``env`` is the processes'
    environment (None: this one's). Returns the output of each process that failed (empty:
    every step done); a process still running after ``timeout`` seconds is stopped and
    counts as failed."""
    import subprocess
    import sys
    import tempfile
    jobs = max(1, min(jobs, len(keys() if only is None else only)))
    cmd = [sys.executable, "-m", "pendres.warmup"]
    if only is not None:
        cmd += ["--only", ",".join(only)]
    with tempfile.TemporaryDirectory() as claims:
        procs = [subprocess.Popen(cmd + ["--claims", claims], env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True) for _ in range(jobs)]
        failed = []
        try:
            for p in procs:
                try:
                    out = p.communicate(timeout=timeout)[0]
                except subprocess.TimeoutExpired:
                    p.kill()
                    out = p.communicate()[0] + f"\n(stopped after {timeout} s)"
                if p.returncode != 0:
                    failed.append(out)
        finally:
            for p in procs:     # an interrupt: no process outlives the caller
                if p.poll() is None:
                    p.kill()
                    p.wait()
    return failed


def main(argv=None) -> int:
    """``python -m pendres.warmup [--only KEYS] [--claims FOLDER] [--jobs N]``: the steps of
    the keys (all by default; see :func:`keys`), one line per step on stdout; with
    ``--jobs`` in that many processes (:func:`run_shared`)."""
    import argparse
    import traceback
    parser = argparse.ArgumentParser(prog="python -m pendres.warmup")
    parser.add_argument("--only", default="all")
    parser.add_argument("--claims")
    parser.add_argument("--jobs", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        only = keys(args.only)
    except ValueError as e:
        parser.error(str(e))
    if args.jobs > 0:
        failed = run_shared(args.jobs, only)
        for out in failed:
            print(out, end="")
        return 1 if failed else 0
    jit.set_notifier(None)
    failed = []
    run(after=lambda what, s, c: print(f"{what}: {'compiled' if c else 'in the cache'} ({s:.1f} s)",
                                       flush=True), only=only, claims=args.claims, errors=failed)
    for what, e in failed:
        print("".join(traceback.format_exception(e)).rstrip(), flush=True)
        print(f"not compiled: {what}: {type(e).__name__}: {e}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
