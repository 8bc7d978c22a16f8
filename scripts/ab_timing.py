"""CPU time of two versions of pendres, measured alternately (for refactorings on a busy machine).

    python3 scripts/ab_timing.py OLD_SRC NEW_SRC [--rounds 3]

Each round runs, for OLD_SRC then NEW_SRC (each a ``src`` folder put on
``PYTHONPATH``), a fresh process that times in-process the Fig. 2 scene's
full-ODE run on [0, 5000] without outputs and with all outputs, and
``modulate_scene``; then the warm-cache commands ``pendres simulate`` and
``pendres modulate`` with ``-o``. CPU time (``time.process_time``,
``RUSAGE_CHILDREN``) is used instead of wall time because it is far less
disturbed by other processes sharing the cores; the best over rounds is
printed. Not a target: ``bench_*.py`` hold those.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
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


def _child_cpu(cmd, env):
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, env=env, check=True, cwd=ROOT, capture_output=True)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", help="src folder of the old version")
    ap.add_argument("new", help="src folder of the new version")
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args(argv)
    fig2 = str(ROOT / "configs" / "fig2.yaml")
    best: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(a.rounds):
            for label, src in (("old", a.old), ("new", a.new)):
                env = dict(os.environ, PYTHONPATH=str(Path(src).resolve()))
                out = subprocess.run([sys.executable, "-c", _PROBE, fig2], env=env, check=True,
                                     capture_output=True, text=True).stdout
                row = json.loads(out)
                for cmd in ("simulate", "modulate"):
                    args = [sys.executable, "-m", "pendres.cli.main", cmd, fig2, "-o",
                            str(Path(tmp) / f"{label}-{cmd}.h5")]
                    row[f"`pendres {cmd} fig2.yaml -o` CPU (s)"] = _child_cpu(args, env)
                for k, v in row.items():
                    best[(k, label)] = min(best.get((k, label), float("inf")), v)
    print(f"| measure (best of {a.rounds}, CPU time) | old | new | new / old |")
    print("|---|---|---|---|")
    for k in dict.fromkeys(k for k, _ in best):
        o, n = best[(k, "old")], best[(k, "new")]
        print(f"| {k} | {o:.3g} | {n:.3g} | {n / o:.2f} |")
    print(f"load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
