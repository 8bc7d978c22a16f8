"""CPU time of two versions of pendres, measured alternately (for refactorings on a busy machine).

    python3 scripts/ab_timing.py OLD_SRC NEW_SRC [--rounds 3] [--cold 0]

Each round runs, for OLD_SRC then NEW_SRC (each a ``src`` folder put on
``PYTHONPATH``; the order alternates between rounds), a fresh process that times
in-process the Fig. 2 scene's full-ODE run on [0, 5000] without outputs and with all
outputs, and ``modulate_scene``; a fresh process that times its first kernel's load from
numba's cache with that kernel's first call (a run to t = 1, after numba's import, which
is timed on its own); then the warm-cache commands ``pendres simulate`` and ``pendres
modulate`` with ``-o``. With ``--cold K``, K more rounds on fresh numba caches
(``NUMBA_CACHE_DIR`` a new folder each time): numba's compiler set-up as pendres meets
it (a one-line kernel's first compile, numba's import excluded) and a whole first
``pendres simulate configs/fig2.yaml -o``. CPU time (``time.process_time``,
``RUSAGE_CHILDREN``) is used instead of wall time because it is far less
disturbed by other processes sharing the cores; the best and the median over rounds are
printed. Python's bytecode is written beside the sources, as an installed package has it
(see ``bench_first_run._env``). Not a target: ``bench_*.py`` hold those.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_PROBE = r"""
import json, sys, time
from pendres.config import load_scene
from pendres.modulation import modulate_scene
from pendres.params import Outputs, TimeGrid
from pendres.simulation import simulate
sc = load_scene(sys.argv[1])
def best(fn, r):
    b = 1e9
    for _ in range(r):
        t0 = time.process_time(); fn(); b = min(b, time.process_time() - t0)
    return b
bare = lambda: simulate(sc.params, sc.initial, TimeGrid(end=5000.0, dt=0.05), sc.solver,
                        Outputs(series=(), extrema=()))
full = lambda: simulate(sc.params, sc.initial, sc.time, sc.solver, sc.outputs)
mod = lambda: modulate_scene(sc)
bare(); full(); mod()
print(json.dumps({"simulate, no outputs (s)": best(bare, 9), "simulate, all outputs (s)": best(full, 5),
                  "modulate_scene (ms)": 1e3 * best(mod, 100)}))
"""

#: a warm process's first kernel: numba's import, then the kernel's load from the cache and
#: its first call (a run of the Fig. 2 scene to t = 1)
_LOAD = r"""
import json, sys, time
from pendres.config import load_scene
sc = load_scene(sys.argv[1], ["time.end=1"])
from pendres import jit
t0 = time.process_time(); jit._numba_njit_loaded(); t1 = time.process_time()
from pendres.simulation import simulate_scene
simulate_scene(sc); t2 = time.process_time()
assert not jit.compiled, "warm the cache first"
print(json.dumps({"numba's import (s)": t1 - t0,
                  "first kernel from the cache, its first call (s)": t2 - t1}))
"""

#: numba's compiler set-up as pendres meets it: the first compile of a one-line kernel
_SETUP = r"""
import json, time
import numpy as np
from pendres import jit
jit._numba_njit_loaded()
plus = jit.njit(lambda a: a[0] + 1.0)
t0 = time.process_time(); plus(np.ones(2)); t1 = time.process_time()
print(json.dumps({"cold: numba's compiler set-up, a one-line kernel (s)": t1 - t0}))
"""


def _env(src, cache=None):
    env = dict(os.environ, PYTHONPATH=str(Path(src).resolve()))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.pop("PYTHONPYCACHEPREFIX", None)
    if cache is not None:       # a cold cache: kernels compiled with an install ignored too
        env["NUMBA_CACHE_DIR"] = str(cache)
        env["PENDRES_INSTALLED_KERNELS"] = "0"
    return env


def _child_cpu(cmd, env):
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, env=env, check=True, cwd=ROOT, capture_output=True)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime


def _probe(code, env, *args):
    return json.loads(subprocess.run([sys.executable, "-c", code, *args], env=env, check=True,
                                     capture_output=True, text=True).stdout)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", help="src folder of the old version")
    ap.add_argument("new", help="src folder of the new version")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--cold", type=int, default=0, help="rounds on fresh numba caches")
    a = ap.parse_args(argv)
    fig2 = str(ROOT / "configs" / "fig2.yaml")
    runs: dict = {}
    versions = (("old", a.old), ("new", a.new))
    with tempfile.TemporaryDirectory() as tmp:
        for label, src in versions:        # both caches warm before anything is timed
            for cmd in ("simulate", "modulate"):
                subprocess.run([sys.executable, "-m", "pendres.cli.main", cmd, fig2, "-q", "-o",
                                str(Path(tmp) / f"warm-{label}-{cmd}.h5")],
                               env=_env(src), check=True, capture_output=True)
        for i in range(a.rounds + a.cold):
            for label, src in (versions if i % 2 == 0 else versions[::-1]):
                cache = None if i < a.rounds else Path(tmp) / f"cache-{label}-{i}"
                env = _env(src, cache)
                if cache is None:
                    row = _probe(_PROBE, env, fig2)
                    row.update(_probe(_LOAD, env, fig2))
                    cmds = ("simulate", "modulate")
                else:
                    cache.mkdir()
                    row = _probe(_SETUP, env)
                    shutil.rmtree(cache)
                    cache.mkdir()
                    cmds = ("simulate",)
                for cmd in cmds:
                    args = [sys.executable, "-m", "pendres.cli.main", cmd, fig2, "-o",
                            str(Path(tmp) / f"{label}-{cmd}-{i}.h5")]
                    key = f"`pendres {cmd} fig2.yaml -o` CPU (s)"
                    row["cold: " + key if cache is not None else key] = _child_cpu(args, env)
                for k, v in row.items():
                    runs.setdefault((k, label), []).append(v)
    print(f"| measure (CPU time; {a.rounds} warm, {a.cold} cold rounds) | old best | new best "
          "| new / old | old median | new median |")
    print("|---|---|---|---|---|---|")
    for k in dict.fromkeys(k for k, _ in runs):
        o, n = runs[(k, "old")], runs[(k, "new")]
        print(f"| {k} | {min(o):.3g} | {min(n):.3g} | {min(n) / min(o):.2f} "
              f"| {statistics.median(o):.3g} | {statistics.median(n):.3g} |")
    print(f"load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
