"""Compile time of a group of kernels in two versions of pendres, measured alternately.

    python3 scripts/ab_compile.py OLD_SRC NEW_SRC [--only steady-internal-1:2@2] [--rounds 3]

Each round runs, for OLD_SRC then NEW_SRC (each a ``src`` folder put on ``PYTHONPATH``;
the order alternates between rounds), a fresh process on a fresh numba cache
(``NUMBA_CACHE_DIR`` a new folder, ``PENDRES_INSTALLED_KERNELS=0``) that runs the
``pendres.warmup`` group ``--only`` and prints its CPU time (``time.process_time`` around
the group) and each compiled function's own CPU time: from numba's compile events, a
function's compile less the compiles nested in it (a kernel that calls another compiles
that one first), numba's library functions (``np.empty``'s, LAPACK's bindings, ...) by
their own names, and the sums by module. The ranges over the rounds are printed. Not a target: ``bench_*.py`` hold
those.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_PROBE = r"""
import json, sys, time
from numba.core import event
stack, own = [], {}

class Own(event.Listener):
    def on_start(self, ev):
        stack.append([time.process_time(), 0.0])

    def on_end(self, ev):
        t0, nested = stack.pop()
        spent = time.process_time() - t0
        py = getattr(ev.data.get("dispatcher"), "py_func", None)
        name = f"{py.__module__}.{py.__qualname__}" if py is not None else "?"
        own[name] = own.get(name, 0.0) + spent - nested
        if stack:
            stack[-1][1] += spent

event.register("numba:compile", Own())
from pendres import warmup
t0 = time.process_time()
warmup.run(only=[sys.argv[1]])
print(json.dumps({"group": time.process_time() - t0, "functions": own}))
"""


def _run(src: str, key: str) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PYTHONPATH=src, NUMBA_CACHE_DIR=cache, PENDRES_INSTALLED_KERNELS="0",
                   OPENBLAS_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
        out = subprocess.run([sys.executable, "-c", _PROBE, key], env=env, check=True,
                             capture_output=True, text=True, timeout=600).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python3 scripts/ab_compile.py")
    parser.add_argument("old")
    parser.add_argument("new")
    parser.add_argument("--only", default="steady-internal-1:2@2")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    runs = {"old": [], "new": []}
    for r in range(args.rounds):
        for which in (("old", "new") if r % 2 == 0 else ("new", "old")):
            runs[which].append(_run(getattr(args, which), args.only))
            print(f"round {r + 1} {which}: {runs[which][-1]['group']:.2f} s", file=sys.stderr)

    def span(values):
        return f"{min(values):.2f}-{max(values):.2f}" if values else "-"

    names = sorted({n for rs in runs.values() for r in rs for n in r["functions"]},
                   key=lambda n: -max(r["functions"].get(n, 0.0) for rs in runs.values() for r in rs))
    print(f"{'CPU s (min-max over rounds)':72s} {'old':>11s} {'new':>11s}")
    print(f"{'the group ' + args.only:72s} {span([r['group'] for r in runs['old']]):>11s} "
          f"{span([r['group'] for r in runs['new']]):>11s}")
    for n in names:
        cols = [span([r["functions"].get(n, 0.0) for r in runs[w]]) for w in ("old", "new")]
        print(f"{n[:72]:72s} {cols[0]:>11s} {cols[1]:>11s}")

    def module(name):
        return name.split(".<locals>")[0].rsplit(".", 1)[0]

    print(f"\n{'by module (the sum of its functions)':72s} {'old':>11s} {'new':>11s}")
    mods = sorted({module(n) for n in names})
    for m in mods:
        cols = [span([sum(v for n, v in r["functions"].items() if module(n) == m) for r in runs[w]])
                for w in ("old", "new")]
        print(f"{m[:72]:72s} {cols[0]:>11s} {cols[1]:>11s}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
