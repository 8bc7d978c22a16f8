"""Warm start-up: `pendres steady` on one scene runs without numba, with the compiled
kernels' results bitwise; kernels loaded from numba's cache skip numba's compiler set-up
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


def _run(code, *args, timeout=600):
    env = subprocess_env()
    env["PYTHONPATH"] += os.pathsep + str(ROOT / "tests")
    r = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                       env=env, timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout


#: Every point solved alone twice in one process: first with the kernels run as Python
#: (numba not loaded), then compiled (numba loaded); every field must agree bitwise. The
#: points: random ones over a wide range (damping down to 1e-5, so crowded roots and the
#: certified recount occur), the degenerate cases (F1 = 0, F2 = 0, alpha = 0, gamma = 0,
#: undamped with and without forcing), and the hard and clustered points of test_steady.
_SAME = """
import dataclasses, math, sys
import numpy as np
from pendres import jit
from pendres.models.primary import flow as slowflow, steady
from test_steady import CLUSTERED, HARD

jit.INTERPRET_BUDGET = 10**9
rng = np.random.default_rng(20)
n = 100
lu = lambda lo, hi: np.exp(rng.uniform(math.log(lo), math.log(hi), n))
sg = lambda: rng.choice([-1.0, 1.0], n)
F = dict(c1=lu(1e-5, 5e-3), c2=lu(1e-5, 5e-3), sigma1=rng.uniform(-0.1, 0.1, n),
         sigma2=rng.uniform(-0.1, 0.1, n), F1=lu(1e-5, 5e-3), F2=lu(1e-5, 5e-3),
         alpha=sg() * lu(1e-3, 0.8), beta=sg() * lu(1e-3, 0.8), gamma=sg() * lu(1e-3, 0.8))
F["F1"][:8] = 0; F["F2"][8:16] = 0; F["alpha"][16:24] = 0; F["gamma"][24:32] = 0
F["c1"][32:36] = 0; F["F2"][32:36] = 0; F["c2"][36:40] = 0; F["F1"][36:40] = 0
F["c1"][40:44] = 0; F["c2"][40:44] = 0
for p in CLUSTERED + HARD:
    for k in F:
        F[k] = np.append(F[k], p[k])
flow = slowflow.SlowFlow(**F)
N = F["c1"].size
python = [steady.solve(flow.take(i)) for i in range(N)]
assert "numba" not in sys.modules
jit._load()
assert "numba" in sys.modules
compiled = [steady.solve(flow.take(i)) for i in range(N)]
differ = []
for f in dataclasses.fields(python[0]):
    if isinstance(getattr(python[0], f.name), (str, type(None))):
        continue
    a = np.ascontiguousarray([getattr(s, f.name) for s in python])
    b = np.ascontiguousarray([getattr(s, f.name) for s in compiled])
    if a.tobytes() != b.tobytes():
        differ.append(f.name)
counts = np.array([int(s.count) for s in compiled])
print(N, sorted(set(counts.tolist())), differ)
"""


def test_one_point_in_python_is_the_compiled_kernels_bitwise():
    out = _run(_SAME).split(maxsplit=1)
    assert int(out[0]) == 100 + 5
    counts, differ = out[1].rsplit("] ", 1)
    assert {1, 3, 5, 7} <= set(eval(counts + "]"))   # the draws reach every count of states
    assert differ.strip() == "[]", differ


_STEADY = """
import json, sys
from click.testing import CliRunner
from pendres.cli.main import cli
from pendres import jit
r = CliRunner().invoke(cli, ["steady", sys.argv[1], "--all-roots", "--format", "json"])
assert r.exit_code == 0, r.output
print(json.dumps({"numba": "numba" in sys.modules, "scipy.linalg": "scipy.linalg" in sys.modules,
                  "states": len(json.loads(r.output)["roots"])}))
# a library loop over single points interprets until the budget is spent, then loads numba
from pendres.models import steady_scene
from pendres.config import load_scene
scene = load_scene(sys.argv[1])
for _ in range(jit.INTERPRET_BUDGET):
    steady_scene(scene)
print("numba after the budget", "numba" in sys.modules)
"""


def test_steady_command_does_not_load_numba():
    """`pendres steady` on one scene: no numba, no scipy.linalg (each costs a large part of
    a second at start-up); a loop of single points switches to the compiled kernels."""
    import json
    first, second = _run(_STEADY, FIG3).splitlines()
    got = json.loads(first)
    assert got == {"numba": False, "scipy.linalg": False, "states": 3}
    assert second == "numba after the budget True"


#: A short full-ODE run with kernels loaded from numba's cache, either the way numba loads
#: them (``plain``: its compiler's registries refreshed first) or as pendres does.
_FULL = """
import sys
from pendres import jit
if sys.argv[1] == "plain":
    jit._load_cached_without_refresh = lambda: None
from pendres.config import load_scene
from pendres.simulation import simulate_scene
traj = simulate_scene(load_scene(sys.argv[2], ["time.end=300"]))
import hashlib, numpy as np
numbers = np.concatenate([traj.t, *traj.series.values(), traj.final,
                          *(np.ravel(v) for e in traj.extrema.values() for v in e)])
print("scipy.linalg" in sys.modules, "numba.np.arraymath" in sys.modules,
      hashlib.sha256(numbers.tobytes()).hexdigest(), numbers.size, len(jit.compiled))
"""


def test_cached_kernels_load_without_numba_compiler_setup_same_numbers():
    light = _run(_FULL, "light", FIG2).split()
    plain = _run(_FULL, "plain", FIG2).split()
    assert plain[0:2] == ["True", "True"]      # numba's own loading imports both
    if light[-1] == "0":                       # nothing compiled: a pure cache load
        assert light[0:2] == ["False", "False"]
    assert light[2:4] == plain[2:4]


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
