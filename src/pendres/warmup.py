"""Compile every kernel once, ahead of the first real run (``pendres warmup``).

numba compiles a kernel the first time it is called and keeps the machine code in its
disk cache (``NUMBA_CACHE_DIR``, else ``__pycache__`` beside the sources); later processes
load it in well under a second. A CI image, a cluster's shared environment or a new
install runs :func:`run` once so that no command, no pool worker and no Dask worker
compiles later. Each step calls the library the way the commands do, on a tiny problem,
so the kernels and their signatures are exactly the ones the commands use.
"""

from __future__ import annotations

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

    return [(f"slow flow of the {name} model (integrator, dopri5)", slow_flow)] + (
        [(f"steady states of the {name} model", steady)] if steady_kernels else [])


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


def steps() -> list:
    """(what, callable) for every group of kernels, in the order :func:`run` takes them."""
    out = [("full equations (13)-(14), dop853", lambda: _full_ode("dop853")),
           ("full equations (13)-(14), dopri5", lambda: _full_ode("dopri5"))]
    out += _model_steps("primary", _params(**_FULL), steady_kernels=False)
    out += _model_steps("internal-1:2", _params(w=0.5, rx=0.002, px=1.0, c1=0.02, c2=0.01),
                        steady_kernels=False)
    out += _model_steps("internal-1:2@2", _params(w=0.5, rx=0.002, px=1.0, c1=0.02, c2=0.01))
    out.append(("periodic orbits of the primary model (collocation)",
                lambda: _cycles("primary", _params(**_FULL))))
    out.append(("periodic orbits of the internal-1:2 model (collocation)",
                lambda: _cycles("internal-1:2", _params(w=0.5, rx=0.002, px=1.0, c1=0.02, c2=0.01))))
    for parameter in ("sigma1", "sigma2"):
        for method in ("dop853", "dopri5"):
            out.append((f"adiabatic sweep of {parameter} (full equations, {method})",
                        lambda p=parameter, m=method: _ramp(p, m)))
    for method in ("hill", "map"):
        out.append((f"stability of the exact response ({method})",
                    lambda m=method: _torus_stability(m)))
    return out


def run(before=None, after=None) -> list:
    """Run every step; returns ``[(what, seconds, compiled)]`` where ``compiled`` says
    whether numba compiled anything in that step (False: all loaded from the cache).
    ``before(what)`` is called before each step, ``after(what, seconds, compiled)`` after it."""
    rows = []
    for what, fn in steps():
        if before:
            before(what)
        n0 = len(jit.compiled)
        t0 = time.perf_counter()
        fn()
        rows.append((what, time.perf_counter() - t0, len(jit.compiled) > n0))
        if after:
            after(*rows[-1])
    return rows
