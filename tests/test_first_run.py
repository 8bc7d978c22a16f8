"""The first run on a new machine: one line before numba compiles a kernel that is not in
its disk cache (none when it is, none under -q), and ``pendres warmup``."""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import PENDRES_PATH, subprocess_env

ROOT = Path(__file__).resolve().parent.parent
FIG2 = str(ROOT / "configs" / "fig2.yaml")
FIG3 = str(ROOT / "configs" / "fig3.yaml")

_PROBE = """
import sys
import numpy as np
from pendres import jit
jit.set_notifier(lambda line: print("NOTICE", line))
from pendres import ode, ode_sweep
out = np.empty(5)
if "rhs" in sys.argv:
    ode.rhs_kernel(0.0, np.zeros(4), np.full(11, 0.1), out[:4])
    ode.rhs_kernel(0, np.zeros(4), np.full(11, 0.1), out[:4])   # a second signature, same kernel
if "ramp" in sys.argv:
    ode_sweep.ramp_px_rhs(0.0, np.zeros(5), np.full(ode_sweep.N_RAMP_PARAMS, 0.1), out)
print("compiled", len(jit.compiled))
"""


def _env(cache, installed="0"):
    """A cold cache in ``cache``; the kernels compiled with the package
    (``PENDRES_INSTALLED_KERNELS``, ``setup.py``) ignored unless ``installed`` is "1"."""
    return subprocess_env(NUMBA_CACHE_DIR=str(cache), PENDRES_INSTALLED_KERNELS=installed)


def test_one_line_per_kernel_that_compiles_and_none_from_the_cache(tmp_path):
    """A fresh cache: numba compiles, the notifier gets one line first (one for the kernel,
    not one per signature); a later process that compiles another kernel of the same kind
    names that kernel (the line of the first one does not seem to come back); a process
    that finds everything in the cache says nothing."""
    def probe(*what):
        r = subprocess.run([sys.executable, "-c", _PROBE, *what], capture_output=True, text=True,
                           env=_env(tmp_path / "cache"), timeout=600)
        assert r.returncode == 0, r.stderr
        return r.stdout.splitlines()
    first, second, third = probe("rhs"), probe("rhs", "ramp"), probe("rhs", "ramp")
    from pendres import jit
    assert [line for line in first if line.startswith("NOTICE")] == [
        "NOTICE " + jit.message("pendres.ode", "rhs_kernel")]
    assert first[0].startswith("NOTICE compiling the integrator for this machine (once, about ")
    assert first[-1] == "compiled 2"      # two signatures of rhs_kernel, one line
    assert second == ["NOTICE " + jit.message("pendres.ode_sweep", "ramp_px_rhs"), "compiled 1"]
    assert third == ["compiled 0"]


def test_messages_name_each_kind_of_kernel():
    from pendres import jit
    assert jit.message("pendres.integrate").startswith("compiling the integrator for this machine (once, about ")
    assert "periodic-orbit solver" in jit.message("pendres.cycles.compiled")
    assert jit.message("elsewhere").startswith("compiling pendres's compiled kernels")
    assert jit.message("pendres.ode", "rhs_kernel", first=False) == \
        "compiling the integrator for this machine (once): rhs_kernel…"
    # every module with kernels has its own kind in the line (none falls to the generic one)
    kernels = [p for p in (ROOT / "src" / "pendres").rglob("*.py")
               if re.search(r"^@njit", p.read_text(encoding="utf-8"), re.M) and p.name != "jit.py"]
    modules = {".".join(p.relative_to(ROOT / "src").with_suffix("").parts) for p in kernels}
    assert modules and modules <= set(jit.KINDS), sorted(modules - set(jit.KINDS))


def test_a_stepper_is_named_by_its_right_hand_side_and_method():
    from pendres import integrate, jit, ode
    k = integrate.make_stepper(ode.rhs_kernel, 4, "dopri5", True)
    assert jit._kernel_name(k.py_func) == "dopri5 steps of pendres.ode.rhs_kernel, with extrema"
    # the collocation's evaluation, also made per right-hand side, by its own name
    from pendres.cycles import compiled
    from pendres.models.primary import flow
    e = compiled.evaluator(flow.slow_rhs)
    assert jit._kernel_name(e.py_func) == "evaluate of pendres.models.primary.flow.slow_rhs"


@pytest.mark.slow
def test_cli_says_it_compiles_unless_quiet(tmp_path):
    """`pendres simulate` on a cold cache: the line on stderr; with -q (another cold cache)
    stderr stays empty; warm, no line either. (`pendres steady` and `sweep` of the primary
    model compile nothing: its steady states are numpy, ``tests/test_startup.py``.)"""
    cmd = [sys.executable, "-m", "pendres.cli.main", "simulate", FIG2, "--set", "time.end=10"]
    loud = subprocess.run(cmd, capture_output=True, text=True, env=_env(tmp_path / "a"),
                          timeout=900, cwd=tmp_path)
    assert loud.returncode == 0, loud.stderr
    lines = loud.stderr.splitlines()
    assert lines[0].startswith("compiling the integrator for this machine (once, about "), lines
    # one line per kernel that compiles, each named once; the forecast only with the first
    assert all(x.startswith("compiling the integrator for this machine (once): ") for x in lines[1:])
    assert len({x.rsplit(": ", 1)[1] for x in lines}) == len(lines), lines
    quiet = subprocess.run(cmd + ["-q"], capture_output=True, text=True, env=_env(tmp_path / "b"),
                           timeout=900, cwd=tmp_path)
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr
    warm = subprocess.run(cmd, capture_output=True, text=True, env=_env(tmp_path / "a"),
                          timeout=900, cwd=tmp_path)
    assert warm.returncode == 0 and warm.stderr == "", warm.stderr
    assert warm.stdout == loud.stdout


@pytest.mark.slow
def test_warmup_then_nothing_compiles(tmp_path):
    """After `pendres warmup` a second one finds every kernel in the cache, and a command
    compiles nothing. (The suite's own cache, which the other tests have mostly filled: a
    cold warm-up compiles every kernel, a minute or more.)"""
    env = subprocess_env()
    cmd = [sys.executable, "-m", "pendres.cli.main", "warmup"]
    first = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1800)
    assert first.returncode == 0, first.stderr
    second = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=900)
    assert second.returncode == 0, second.stderr
    from pendres import warmup
    n = len(warmup.steps())
    assert f"{n} groups of kernels ready" in second.stdout
    assert f"(0 compiled, {n} already in the cache)" in second.stdout, second.stdout + second.stderr
    assert second.stderr.count("in the cache") == n and "compiling" not in second.stderr
    sim = subprocess.run([sys.executable, "-m", "pendres.cli.main", "simulate",
                          str(ROOT / "configs" / "fig2.yaml"), "--set", "time.end=10"],
                         capture_output=True, text=True, env=env, timeout=900, cwd=tmp_path)
    assert sim.returncode == 0 and "compiling" not in sim.stderr, sim.stderr


_NO_NUMBA = """
import sys
from click.testing import CliRunner
from pendres.cli.main import cli
bad = CliRunner().invoke(cli, ["steady", sys.argv[1], "--set", "params.c2=-1"])
assert bad.exit_code == 2, bad.output
ok = CliRunner().invoke(cli, ["resonances", sys.argv[1]])
assert ok.exit_code == 0, ok.output
from pendres import integrate, modulation, ode, ode_sweep, models  # noqa: F401
from pendres.models.primary import flow, steady  # noqa: F401
from pendres.models.internal12 import flow as flow12, steady as steady12  # noqa: F401
print("numba" in sys.modules)
"""


def test_numba_is_imported_only_when_a_kernel_runs(tmp_path):
    """Reading a scene, refusing bad input, a command without kernels and importing the
    modules that define kernels leave numba unloaded (it costs about half a second)."""
    r = subprocess.run([sys.executable, "-c", _NO_NUMBA, FIG3], capture_output=True, text=True,
                       env=_env(tmp_path / "cache"), timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


_STEPPER = """
import sys
import numpy as np
from pendres import integrate, jit
from pendres.models.primary import flow
jit.set_notifier(lambda line: print("NOTICE", line))
k = integrate.make_stepper(flow.slow_rhs, 4, "dopri5")
p = np.array([0.01, 0.02, 0.0, 0.005, 0.003, 0.002, 0.1, -0.2, 0.3])   # flow.SLOW_PARAM_ORDER
sol = integrate.solve(k, p, np.array([0.1, 0.2, 0.3, 0.4]), np.linspace(0.0, 50.0, 6))
print("compiled", len(jit.compiled))
print(sol.y.tolist())
"""


def _load_setup():
    spec = importlib.util.spec_from_file_location("pendres_setup", ROOT / "setup.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)     # defines the build step; setup() runs only as a script
    return module


@pytest.mark.slow
def test_kernels_compiled_at_build_time_are_used_by_a_fresh_cache(tmp_path):
    """The build step of ``setup.py`` (``compile_kernels``) on a copy of the package: numba
    compiles the kernels of the group it is given into ``__pycache__`` beside the copy's
    sources; a process with a fresh ``NUMBA_CACHE_DIR`` then loads them from there and
    compiles nothing (what ``pip install .`` ships: the wheel carries those files), with
    the same numbers as a process that compiles them itself (``PENDRES_INSTALLED_KERNELS=0``).
    Cache files of an earlier build there are removed first."""
    build = tmp_path / "build"
    shutil.copytree(PENDRES_PATH / "pendres", build / "pendres",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    stale = build / "pendres" / "__pycache__" / "old.py311.nbi"
    stale.parent.mkdir()
    stale.write_bytes(b"an earlier build")
    logged = []
    assert _load_setup().compile_kernels(build, "flow-primary", log=logged.append), logged
    assert not stale.exists() and logged[0].startswith("pendres: kernels (flow-primary) compiled")
    assert any((build / "pendres").rglob("__pycache__/integrate.*.nbi"))

    def probe(cache, installed):
        env = {**_env(tmp_path / cache, installed), "PYTHONPATH": str(build)}
        r = subprocess.run([sys.executable, "-c", _STEPPER], capture_output=True, text=True,
                           env=env, timeout=600, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        return r.stdout.splitlines()
    shipped, again, compiled = probe("a", "1"), probe("a", "1"), probe("b", "0")
    assert shipped[0] == "compiled 0" and shipped == again, shipped
    assert compiled[0].startswith("NOTICE compiling the integrator") and compiled[-2] != "compiled 0"
    assert compiled[-1] == shipped[-1]      # the same numbers, bit for bit
    assert not any((tmp_path / "a").rglob("*.nbi"))     # read where they are, not copied


def test_build_kernels_names_its_groups():
    """``PENDRES_BUILD_KERNELS``'s values (``pendres.warmup.keys``): the default is the groups
    of ``DEFAULT``; every group has a cost for the order of a shared run; an unknown key is
    refused by name."""
    from pendres import warmup
    every = warmup.keys("all")
    assert len(every) == len(warmup.steps()) == len(set(every)) == len(warmup.SECONDS)
    assert set(warmup.SECONDS) == set(every) and set(warmup.DEFAULT) < set(every)
    assert warmup.keys("default") == [k for k in every if k in warmup.DEFAULT]
    assert warmup.keys(" torus-map,ode-dop853 ") == ["ode-dop853", "torus-map"]   # the steps' order
    with pytest.raises(ValueError, match="unknown group of kernels 'ode-rk4'"):
        warmup.keys("ode-dop853,ode-rk4")


def test_a_shared_warmup_runs_each_step_once_and_goes_on_after_a_failure(tmp_path, monkeypatch):
    """Two runs sharing a claims folder (as ``run_shared``'s processes do) run each step once
    between them, the longest first; with ``errors``, a failing step is recorded and the
    others still run."""
    from pendres import warmup
    ran = []

    def step(key):
        def fn():
            ran.append(key)
            if key == "b":
                raise RuntimeError("no such module")
        return fn
    monkeypatch.setattr(warmup, "_all_steps", lambda: [(k, k.upper(), step(k)) for k in "abc"])
    monkeypatch.setattr(warmup, "SECONDS", {"a": 1, "b": 2, "c": 3})
    errors = []
    first = warmup.run(claims=str(tmp_path), only=["a", "b", "c"], errors=errors)
    second = warmup.run(claims=str(tmp_path), errors=errors)
    assert ran == ["c", "b", "a"] and second == []
    assert [r[0] for r in first] == ["C", "A"] and [(w, str(e)) for w, e in errors] == [("B", "no such module")]
    with pytest.raises(RuntimeError):
        warmup.run(only=["b"])
