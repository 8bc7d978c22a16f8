"""Benchmark of the internal-1:2 model's steady states (models/internal12/): every state
with stability, one point and vectorised over 10,000 points, against the primary model's
`steady.solve` and a many-start scipy fsolve timed in the same run.

    python scripts/bench_internal12.py      # writes the "internal12" section of docs/benchmarks.md
    python scripts/bench_internal12.py --commands --against DIR [--rounds 3]

Targets (issue): under 1 ms per point with stability; 10,000 points under 1 s.

``--commands --against DIR``: the model's commands as whole processes, first run (a fresh
numba cache for each) and warm (best of 3 on that cache), the code of the checkout DIR (its
``src`` first on the path) and of this one alternated command by command, ``--rounds``
times; CPU time (user + system) of the process. Prints the figures (min-max over the
rounds) and writes nothing: a before/after of a change, quoted where the change is
described.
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

import numpy as np
from scipy.optimize import fsolve

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

from pendres.models.primary import flow as slowflow  # noqa: E402
from pendres.models.primary import steady  # noqa: E402
from pendres.config import load_scene  # noqa: E402
from pendres.models.internal12 import flow as flow12  # noqa: E402
from pendres.models.internal12 import steady as steady12  # noqa: E402
from pendres.params import Params  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
N_VECTOR = 10_000

#: What was measured when the solver lost its compiled kernel (``--commands --against`` a
#: checkout of the compiled solver: 3 rounds alternated, CPU, load 3.5 to 6.7).
NUMPY_SOLVER = (
    "The solver is numpy over all points at once, with no compiled kernel (the first run and "
    "start-up section says what that saved). Against the compiled loop it replaced "
    "(`python scripts/bench_internal12.py --commands --against DIR`, DIR a checkout of the "
    "compiled solver; 3 rounds, the two codes alternated, CPU, the best of 5 (one point) or 3 per round, load 3.5 "
    "to 6.7): one point with f2 > 0 1.21-1.92 ms against 0.34-0.41 ms compiled, one with "
    "f2 = 0 0.85-1.43 ms against 0.28-0.50 ms (numpy's cost per call, about a hundred array "
    "operations, over a handful of states), 10000 points 523-612 ms against 352-614 ms, a "
    "2001-point sweep 36-37 ms against 13-24 ms. The target of 1 ms for one point is no "
    "longer met on this loaded machine; a whole command is faster, since it no longer loads "
    "numba (warm `sweep configs/internal12_sweep.yaml` 0.62-0.71 s against 1.04-1.13 s).")
N_STARTS = 36


def fsolve_all(fl, rng):
    """fsolve on the four Cartesian equations from N_STARTS random starts, deduplicated, with
    the Jacobian's eigenvalues at each root (what one would write without the model)."""
    roots = []
    for _ in range(N_STARTS):
        y, info, ier, _ = fsolve(lambda y: flow12.rhs(y, fl), rng.uniform(-0.1, 0.1, 4), full_output=True)
        if ier == 1 and not any(np.allclose(y, r, rtol=1e-6, atol=1e-9) for r in roots):
            roots.append(y)
    return [np.linalg.eigvals(flow12.jacobian(r, fl)) for r in roots]


def main():
    P = Params(w=0.5, c1=0.02, c2=0.01, rx=0.002, px=1.01, f2=2e-4, p2=0.505)
    one = flow12.from_params(P)
    rng = np.random.default_rng(0)
    many = flow12.from_params(P, sigma1=rng.uniform(-0.06, 0.06, N_VECTOR), rx=rng.uniform(0, 0.004, N_VECTOR))
    primary = slowflow.SlowFlow.from_params(load_scene(ROOT / "configs" / "fig3.yaml").params, "derived")
    for _ in range(500):
        steady12.solve(one)
        steady.solve(primary)
    t_one = benchlib.best_of(lambda: [steady12.solve(one) for _ in range(200)], repeat=7) / 200
    t_prim = benchlib.best_of(lambda: [steady.solve(primary) for _ in range(200)], repeat=7) / 200
    t_vec = benchlib.best_of(lambda: steady12.solve(many), repeat=3)
    res = steady12.solve(many)
    counts = np.bincount(res.count.ravel())
    t_fs = benchlib.best_of(lambda: fsolve_all(one, np.random.default_rng(1)), repeat=3)
    body = f"""## internal12: steady states of the internal-1:2 model (`scripts/bench_internal12.py`)

Scene w = 0.5, c1 = 0.02, c2 = 0.01, rx = 0.002, px = 1.01, f2 = 2e-4 at p2 = px/2
({int(steady12.solve(one).count)} states); the vectorised run draws sigma1 in [-0.06, 0.06] and rx in
[0, 0.004] ({N_VECTOR} points, states per point: {", ".join(f"{k}: {c}" for k, c in enumerate(counts) if c)}).
Targets: under 1 ms per point with stability, {N_VECTOR} points under 1 s.

| method | time | ratio |
| --- | --- | --- |
| `internal12.solve`, one point (degree-5 roots, polish, eigenvalues, Routh-Hurwitz) | {t_one * 1e6:.0f} us | 1 |
| primary model `steady.solve`, one point (Fig. 3 scene), same run | {t_prim * 1e6:.0f} us | {t_prim / t_one:.2f} |
| `internal12.solve`, vectorised, {N_VECTOR} points (whole call) | {t_vec * 1e3:.0f} ms ({t_vec / N_VECTOR * 1e6:.1f} us per point) | {t_vec / N_VECTOR / t_one:.3f} |
| `scipy.optimize.fsolve` from {N_STARTS} random starts + eigvals, one point | {t_fs * 1e3:.1f} ms | {t_fs / t_one:.0f} |

{NUMPY_SOLVER}
"""
    benchlib.write_section("internal12", body)


#: (label, arguments after `pendres`) of --commands
COMMANDS = [
    ("sweep internal12_sweep", ["sweep", "configs/internal12_sweep.yaml"]),
    ("sweep internal12_saturation", ["sweep", "configs/internal12_saturation.yaml"]),
    ("steady internal12_sweep", ["steady", "configs/internal12_sweep.yaml"]),
    ("modulate internal12_exchange", ["modulate", "configs/internal12_exchange.yaml"]),
]


#: The library's cost per call, run with either code (CPU s, best of the repeats): one point
#: with f2 > 0 (3 states) and one with f2 = 0, 10000 random points, a 2001-point sweep.
_LIBRARY = r"""
import json, time, numpy as np
from pendres.models.internal12 import flow as flow12, steady as steady12
from pendres.params import Params
P = Params(w=0.5, c1=0.02, c2=0.01, rx=0.002, px=1.01, f2=2e-4, p2=0.505)
P0 = Params(w=0.5, c1=0.02, c2=0.01, rx=0.002, px=1.01)
one, one0 = flow12.from_params(P), flow12.from_params(P0)
rng = np.random.default_rng(0)
many = flow12.from_params(P, sigma1=rng.uniform(-0.06, 0.06, 10000), rx=rng.uniform(0, 0.004, 10000))
sweep = flow12.from_params(P0, sigma1=np.linspace(-0.06, 0.06, 2001))
for _ in range(50):
    steady12.solve(one), steady12.solve(one0)
def best(f, r):
    out = []
    for _ in range(r):
        t = time.process_time(); f(); out.append(time.process_time() - t)
    return min(out)
print(json.dumps({"one, f2 > 0": best(lambda: [steady12.solve(one) for _ in range(100)], 5) / 100,
                  "one, f2 = 0": best(lambda: [steady12.solve(one0) for _ in range(100)], 5) / 100,
                  "10000 points": best(lambda: steady12.solve(many), 3),
                  "2001-point sweep": best(lambda: steady12.solve(sweep), 3)}))
"""


def _cpu_of(cmd, env, cwd) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, check=True, env=env, cwd=cwd, stdout=subprocess.DEVNULL, timeout=900)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def commands(against: Path, rounds: int) -> None:
    """First and warm runs of COMMANDS, the checkout ``against`` and this one alternated."""
    codes = [("before", against.resolve()), ("after", ROOT)]
    got = {(c, lab, kind): [] for c, _ in codes for lab, _ in COMMANDS for kind in ("first", "warm")}
    lib = {c: [] for c, _ in codes}
    for r in range(rounds):
        for code, root in codes if r % 2 == 0 else codes[::-1]:
            with tempfile.TemporaryDirectory() as tmp:
                env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"),
                           PENDRES_INSTALLED_KERNELS="0", PYTHONPATH=str(root / "src"), OPENBLAS_NUM_THREADS="1")
                subprocess.run([sys.executable, "-c", "pass"], check=True, env=env)
                for _ in range(2):      # the second on a warm cache
                    out = subprocess.run([sys.executable, "-c", _LIBRARY], check=True, env=env,
                                         capture_output=True, text=True, timeout=900).stdout
                lib[code].append(json.loads(out))
        for label, args in COMMANDS:
            for code, root in codes if r % 2 == 0 else codes[::-1]:
                with tempfile.TemporaryDirectory() as tmp:
                    env = dict(os.environ, NUMBA_CACHE_DIR=str(Path(tmp) / "cache"),
                               PENDRES_INSTALLED_KERNELS="0", PYTHONPATH=str(root / "src"), OPENBLAS_NUM_THREADS="1",
                               NUMBA_NUM_THREADS="1")
                    cmd = [sys.executable, "-m", "pendres.cli.main", *args]
                    got[code, label, "first"].append(_cpu_of(cmd, env, root))
                    got[code, label, "warm"].append(min(_cpu_of(cmd, env, root) for _ in range(3)))
        print(f"round {r + 1} of {rounds} done (load {os.getloadavg()[0]:.1f})", file=sys.stderr)

    def span(x):
        return f"{min(x):.2f}-{max(x):.2f} s"
    print(f"| command | first run, before | first run, after | warm, before | warm, after |")
    print("|---|---|---|---|---|")
    for label, args in COMMANDS:
        print(f"| `pendres {' '.join(args)}` | " + " | ".join(
            span(got[c, label, k]) for k in ("first", "warm") for c, _ in codes) + " |")
    print(f"CPU s, {rounds} rounds, load {os.getloadavg()[0]:.1f} at the end")
    print()
    print("| `steady.solve` | before | after |")
    print("|---|---|---|")
    for key in lib[codes[0][0]][0]:
        def cell(c):
            x = [d[key] for d in lib[c]]
            return (f"{min(x) * 1e6:.0f}-{max(x) * 1e6:.0f} us" if max(x) < 0.01
                    else f"{min(x) * 1e3:.1f}-{max(x) * 1e3:.1f} ms")
        print(f"| {key} | {cell(codes[0][0])} | {cell(codes[1][0])} |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--commands", action="store_true", help="time the model's commands (see the doc)")
    ap.add_argument("--against", type=Path, help="with --commands: the checkout of the code before")
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    if a.commands:
        if a.against is None:
            ap.error("--commands needs --against DIR")
        commands(a.against, a.rounds)
    else:
        main()
