"""Warm start-up: `pendres steady` and `sweep` of the primary and the internal-1:2 model run
without numba (their steady states are numpy); kernels loaded from numba's cache skip numba's compiler set-up
and give the same numbers as with it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from conftest import subprocess_env

ROOT = Path(__file__).resolve().parent.parent
FIG2 = str(ROOT / "configs" / "fig2.yaml")
FIG3 = str(ROOT / "configs" / "fig3.yaml")
FIG5 = str(ROOT / "configs" / "fig5.yaml")


def _run(code, *args, timeout=600, env=None):
    env = subprocess_env(**(env or {}))
    env["PYTHONPATH"] += os.pathsep + str(ROOT / "tests")
    r = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                       env=env, timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


_STEADY = """
import json, sys
from click.testing import CliRunner
from pendres.cli.main import cli
r = CliRunner().invoke(cli, ["steady", sys.argv[1], "--all-roots", "--format", "json"])
assert r.exit_code == 0, r.output
print(json.dumps({"numba": "numba" in sys.modules, "scipy.linalg": "scipy.linalg" in sys.modules,
                  "states": len(json.loads(r.output)["roots"])}))
# a sweep of many points (the states, their stability, folds and Hopf points) neither
r = CliRunner().invoke(cli, ["sweep", sys.argv[2], "--set", "sweep.num=201", "--format", "json"])
assert r.exit_code == 0, r.output
print("numba after a sweep", "numba" in sys.modules, len(json.loads(r.output)["points"]))
"""


def test_steady_and_sweep_commands_do_not_load_numba():
    """`pendres steady` on one scene: no numba, no scipy.linalg (each costs a large part of
    a second at start-up); `pendres sweep` of the primary model: no numba."""
    import json
    first, second = _run(_STEADY, FIG3, FIG5).splitlines()
    got = json.loads(first)
    assert got == {"numba": False, "scipy.linalg": False, "states": 3}
    assert second == "numba after a sweep False 201"


def test_internal12_steady_and_sweep_do_not_load_numba():
    """The same for the internal-1:2 model (its steady states are numpy too): `steady` of the
    sweep scene's point sigma1 = 0 (the trivial swing and the saturated state), a sweep
    with its folds and branch points."""
    import json
    scene = str(ROOT / "configs" / "internal12_sweep.yaml")
    first, second = _run(_STEADY, scene, scene).splitlines()
    assert json.loads(first) == {"numba": False, "scipy.linalg": False, "states": 2}
    assert second == "numba after a sweep False 201"


#: A short full-ODE run with kernels loaded from numba's cache, either the way numba loads
#: them (``plain``: its compiler's registries refreshed first) or as pendres does.
_FULL = """
import sys
from pendres import jit
if sys.argv[1] == "plain":
    jit._load_cached_without_refresh = lambda: None
if len(sys.argv) > 3:       # the runtime's file in this folder, not the cache's
    _init = jit._initialize_runtime
    jit._initialize_runtime = lambda ctx, folder, installed=None: _init(ctx, sys.argv[3])
from pendres.config import load_scene
from pendres.simulation import simulate_scene
traj = simulate_scene(load_scene(sys.argv[2], ["time.end=300"]))
import hashlib, numpy as np
numbers = np.concatenate([traj.t, *traj.series.values(), traj.final,
                          *(np.ravel(v) for e in traj.extrema.values() for v in e)])
print("scipy.linalg" in sys.modules, "numba.np.arraymath" in sys.modules,
      "numba.np.arrayobj" in sys.modules, "numpy.ma" in sys.modules,
      hashlib.sha256(numbers.tobytes()).hexdigest(), numbers.size, len(jit.compiled))
"""


def test_cached_kernels_load_without_numba_compiler_setup_same_numbers(tmp_path):
    """Loaded as pendres loads them (no compiler set-up, numba's own implementation modules
    and numpy.ma not imported, the runtime's functions from their file), the cached kernels
    give the numbers of numba's own loading; and so they do after the runtime's file is
    written, and with a broken one."""
    first = _run(_FULL, "light", FIG2, str(tmp_path)).split()   # writes the runtime's file
    (runtime,) = tmp_path.glob("numba-runtime-*.nbo")
    written = runtime.read_bytes()
    light = _run(_FULL, "light", FIG2, str(tmp_path)).split()   # reads it
    assert runtime.read_bytes() == written
    runtime.write_bytes(b"not a pickle")
    broken = _run(_FULL, "light", FIG2, str(tmp_path)).split()  # compiles, writes it again
    assert runtime.read_bytes() == written
    plain = _run(_FULL, "plain", FIG2).split()
    assert plain[0:2] == ["True", "True"]      # numba's own loading imports both
    if light[-1] == broken[-1] == "0":         # nothing compiled: a pure cache load imports none
        assert light[0:4] == broken[0:4] == ["False"] * 4
    assert first[4:6] == light[4:6] == broken[4:6] == plain[4:6]


_TYPEOF = """
import numpy as np
from pendres import jit
from pendres.integrate import make_stepper
from pendres.ode import rhs_kernel
kernel = make_stepper(rhs_kernel, 4, "dop853", extrema=True)
import numba
ours = jit._typeof_exact_arrays(lambda v: numba.typeof(v, numba.core.typing.typeof.Purpose.argument))
a = np.arange(24.0).reshape(4, 6)
ro = np.ones(3); ro.flags.writeable = False
cases = [a, a.T, a[:, ::2], a[0], np.empty((0, 3)), np.array(2.5), ro, np.zeros(3, bool),
         np.zeros(2, np.int64), np.zeros((2, 2), np.complex128), np.zeros(3, np.float32),
         np.zeros(2, dtype=[("x", "f8"), ("n", "i4")]), np.ma.masked_array([1.0]), 1.5, 3, True]
for v in cases:
    try:
        want = numba.typeof(v, numba.core.typing.typeof.Purpose.argument)
    except Exception as e:
        want = type(e).__name__
    try:
        got = ours(v)
    except Exception as e:
        got = type(e).__name__
    print(repr(want) == repr(got), repr(want), repr(got))
"""


def test_arrays_typed_as_numba_types_them():
    """The kernel's argument typing without numba's test for masked arrays gives numba's
    own types (layouts, read-only, 0-d, empty, other dtypes), and leaves what is not a
    plain ndarray (a masked array, scalars) to numba."""
    lines = _run(_TYPEOF).splitlines()
    assert len(lines) == 16
    assert all(line.startswith("True ") for line in lines), "\n".join(lines)


def test_a_command_process_ends_with_its_code_and_all_its_output(tmp_path):
    """A `pendres` process ends by ``cli.main.exit_now`` (no finalisation of the modules):
    the exit status is the command's, stdout arrives whole through a pipe, and the HDF5
    file is complete."""
    import json

    import h5py

    def pendres(*args):
        return subprocess.run([sys.executable, "-m", "pendres.cli.main", *args], capture_output=True,
                              text=True, cwd=tmp_path, timeout=300,
                              env=subprocess_env())

    ok = pendres("steady", FIG3, "--all-roots", "--format", "json", "-o", "s.h5")
    assert ok.returncode == 0, ok.stderr
    assert len(json.loads(ok.stdout)["roots"]) == 3
    with h5py.File(tmp_path / "s.h5") as f:
        assert f.attrs["kind"] == "steady_states" and f["a2"].shape == (3,)
    bad = pendres("steady", FIG3, "--set", "params.c2=-1")
    assert bad.returncode == 2 and bad.stderr.startswith("Error: params.c2") and bad.stdout == ""
    stopped = pendres("simulate", FIG2, "--set", "solver.max_steps=50", "-o", "t.h5")
    assert stopped.returncode == 3, stopped.stderr
    assert "integration stopped" in stopped.stderr and "t_final" in stopped.stdout
    with h5py.File(tmp_path / "t.h5") as f:
        assert f.attrs["complete"] == 0 and f["t"].shape[0] >= 1


_BLAS = """
import sys
import numpy as np
from pendres import jit

@jit.njit
def plus(x):
    return x + 1.0

plus(1.0)       # numba's compiler set-up, with its NumPy functions, then one compile
set_up = "scipy.linalg" in sys.modules

@jit.njit
def products(a, b):
    return np.dot(a, b), np.correlate(a, b)   # BLAS's ddot; the product arraymath chose

a, b = np.arange(1.0, 4.0), np.array([2.0, -1.0, 0.5])
got = products(a, b)
from numba.np import arraymath
print(set_up, "scipy.linalg" in sys.modules,
      got[0] == np.dot(a, b) and np.array_equal(got[1], np.correlate(a, b)),
      arraymath._HAVE_BLAS == arraymath._check_blas())    # numba's own answer, by importing
"""


def test_compiler_set_up_without_scipy_linalg_and_blas_kernels_still_work():
    """numba's compiler set-up (its NumPy functions' module) does not import scipy.linalg;
    a kernel with BLAS's dot imports it when it compiles, and it and np.correlate (whose
    inner product arraymath chose at its import) give numpy's values (small halves and
    integers: exact in any order of summation); that choice is numba's own answer."""
    assert _run(_BLAS).split() == ["False", "True", "True", "True"]
