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


def _run(code, *args, timeout=600):
    env = subprocess_env()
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
