"""Shared fixtures: the paper's Fig. 2 parameters, a scene-file writer, and an
independent right-hand side of eqs. (13)-(14) for reference solutions."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

import pendres

ROOT = Path(__file__).resolve().parent.parent
FIG2 = ROOT / "configs" / "fig2.yaml"

#: the folder holding the pendres under test: the checkout's src/ with an editable install,
#: the environment's site-packages after ``pip install '.[test]'`` (as in CI). numba keeps
#: one disk cache per copy of the sources, so a subprocess must run this same copy to load
#: the kernels the warm-up compiled (another copy compiles every kernel again).
PENDRES_PATH = Path(pendres.__file__).resolve().parent.parent


def subprocess_env(**overrides) -> dict:
    """``os.environ`` with :data:`PENDRES_PATH` first on PYTHONPATH, for subprocesses
    that run pendres (``python -m pendres.cli.main ...``), plus ``overrides``."""
    path = os.pathsep.join(p for p in (str(PENDRES_PATH), os.environ.get("PYTHONPATH")) if p)
    return {**os.environ, "PYTHONPATH": path, **overrides}


def full_ode_rhs(params):
    """dy/dt of eqs. (13)-(14), written from the paper's equations, for scipy.

    Kept independent of ``pendres.ode`` so that reference solutions do not
    share its code: (13) solved for z'', (14) divided by (1 + z)^2. One state (scipy's
    calls) is evaluated in Python floats with :mod:`math` (a call costs a few microseconds
    instead of numpy's ~20 on scalars: the long references are mostly these calls), states
    stacked along further axes with numpy; the same expressions either way.
    """
    w, c1, c2, f1, f2 = params.w, params.c1, params.c2, params.f1, params.f2
    p1, p2, rx, px, ry, py = params.p1, params.p2, params.rx, params.px, params.ry, params.py
    w2, rx2, ry2 = w ** 2, rx * px ** 2, ry * py ** 2

    def accelerations(t, z, zd, ph, phd, cos, sin):
        L = 1.0 + z
        cph, sph, cx, sy = cos(ph), sin(ph), cos(px * t), sin(py * t)
        zdd = (f1 * cos(p1 * t) - c1 * zd + L * phd ** 2 - z - w2 * (1 - cph)
               + rx2 * cx * cph + ry2 * sy * sph)
        phdd = (f2 * cos(p2 * t) - (c2 + 2 * L * zd) * phd - w2 * sph * L
                + ry2 * L * sy * cph - rx2 * L * cx * sph) / L ** 2
        return zdd, phdd

    def rhs(t, y):
        y = np.asarray(y)
        if y.ndim == 1:
            z, zd, ph, phd = y.tolist()
            zdd, phdd = accelerations(float(t), z, zd, ph, phd, math.cos, math.sin)
        else:
            z, zd, ph, phd = y
            zdd, phdd = accelerations(t, z, zd, ph, phd, np.cos, np.sin)
        return np.array([zd, zdd, phd, phdd])

    return rhs


@pytest.fixture(scope="session")
def derivation():
    """scripts/derive_slowflow.py imported as a module (the symbolic derivation)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("derive_slowflow",
                                                  ROOT / "scripts" / "derive_slowflow.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def fig2_params():
    from pendres.config import load_scene
    return load_scene(FIG2).params


@pytest.fixture
def write_scene(tmp_path):
    """write_scene(text, name="scene.yaml") -> path of a scene file in tmp_path."""
    def write(text: str, name: str = "scene.yaml") -> Path:
        p = tmp_path / name
        p.write_text(text, encoding="utf-8")
        return p
    return write


@pytest.fixture(scope="session")
def reference_rhs():
    """The factory :func:`full_ode_rhs` (params -> rhs(t, y) for scipy)."""
    return full_ode_rhs


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels():
    """Every kernel compiled (or loaded from numba's cache) once, before the first test:
    no test then meets the compile line on stderr, whatever order the tests run in, and
    subprocesses of the tests load the kernels from the same cache (``pendres.warmup``).
    On xdist's workers the kernels are already in the cache (:func:`pytest_sessionstart`):
    each worker only loads them."""
    from pendres import warmup
    warmup.run()


# --------------------------------------------------------------------------- parallel runs
# The suite runs on pytest-xdist's workers (pyproject's addopts: ``-n 2 --dist loadgroup``).
# Tests that must share one process go to one worker by an ``xdist_group`` mark, given here
# from the rules below rather than in each module.

#: modules whose tests run on one worker, one after the other: README order in one shared
#: folder (test_readme), and the tests that time signals, process pools and Dask clusters
#: (a second such test at the same moment would double their load; each still runs beside
#: one other worker's test, as it would beside any other work on a 2-core machine)
_ONE_WORKER = {
    "test_readme.py": "readme",
    "stress/test_signals.py": "processes",
    "stress/test_workers.py": "processes",
    "test_cluster.py": "processes",
    "test_executor.py": "processes",
    "test_shell_contract.py": "processes",
    "test_batch.py": "processes",
}


def pytest_sessionstart(session):
    """With workers, the controlling process has every kernel compiled into the cache before
    they start: a cold cache is compiled once, not once per worker (each worker's
    ``compiled_kernels`` then only loads them). numba compiles in one thread, so the steps
    of ``pendres.warmup`` are shared out between one process per worker
    (``warmup.run_shared``)."""
    config = session.config
    n = getattr(config.option, "numprocesses", None)
    if getattr(config, "workerinput", None) is not None or not n:
        return
    from pendres import warmup
    failed = warmup.run_shared(n, env=subprocess_env())
    if failed:
        raise pytest.UsageError("the warm-up of the compiled kernels failed:\n" + failed[0][-3000:])


def pytest_collection_modifyitems(config, items):
    """The ``xdist_group`` of each test: its module's entry in :data:`_ONE_WORKER`, else its
    module when it uses a module-scoped fixture (computed once, on that module's worker)."""
    tests = Path(__file__).resolve().parent
    for item in items:
        module = item.path.resolve().relative_to(tests).as_posix()
        group = _ONE_WORKER.get(module)
        if group is None and any(defs[-1].scope == "module"
                                 for defs in item._fixtureinfo.name2fixturedefs.values()):
            group = module
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
