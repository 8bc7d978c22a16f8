"""Benchmark of `pendres sweep` and `pendres map` (section "sweep" of docs/benchmarks.md).

* a 10,000-point sigma1 sweep of the Fig. 4 scene (all steady states, stability, branch
  connection, fold refinement, stability changes), against a per-point loop that calls
  steady.solve on one parameter value at a time (timed on 1,000 values, per value);
* a 400 x 400 map (sigma1 x sigma2) of the number of steady and stable states, against
  the same per-point loop;
* peak resident memory of fresh processes running maps of growing size, to show that
  memory follows the output (the map is computed in blocks of sweep.BLOCK points).

Run: python scripts/bench_sweep.py
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FIG4 = ROOT / "configs" / "fig4.yaml"


def _peak_rss_child(kind: str, n: int) -> dict:
    """Run one sweep or map in a fresh process; its RSS after imports and at the end (MiB)."""
    code = f"""
import json, resource, numpy as np
from pendres.config import load_scene
from pendres import sweeps as sw
from pendres.models.primary import steady
sc = load_scene({str(FIG4)!r})
steady.solve(sw.flow_along(sc.params, sc.coefficients, {{"sigma1": np.zeros(3)}}))
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
import tracemalloc
tracemalloc.start()
if {kind!r} == "map":
    r = sw.count_map(sc.params, sc.coefficients, "sigma1", np.linspace(-0.05, 0.15, {n}),
                     "sigma2", np.linspace(-0.08, 0.04, {n}))
    out = r.count.nbytes + r.stable.nbytes
else:
    r = sw.sweep(sc.params, sc.coefficients, "sigma1", np.linspace(-0.05, 0.15, {n}))
    st = r.states
    out = sum(np.asarray(getattr(st, f)).nbytes for f in ("a1", "a2", "theta1", "theta2",
              "stable", "marginal", "eigenvalues", "residual", "valid", "routh_hurwitz"))
heap = tracemalloc.get_traced_memory()[1]
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({{"before": before / 1024, "peak": after / 1024, "output": out / 2**20,
                  "heap": heap / 2**20}}))
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(res.stdout)


def main() -> None:
    from pendres.models.primary import steady
    from pendres import sweeps as sw
    from pendres.config import load_scene
    from pendres.models.primary.flow import SlowFlow

    sc = load_scene(FIG4)
    params, coef = sc.params, sc.coefficients
    values = np.linspace(-0.05, 0.15, 10_000)

    def per_point(vals):
        for v in vals:
            steady.solve(SlowFlow.from_params(params.replace(sigma1=float(v)), coef))

    sw.sweep(params, coef, "sigma1", values[:100])          # warm-up (imports, caches)
    t_sweep = benchlib.best_of(lambda: sw.sweep(params, coef, "sigma1", values), repeat=3)
    t_solve = benchlib.best_of(lambda: sw.solve_along(params, coef, "sigma1", values), repeat=3)
    result = sw.sweep(params, coef, "sigma1", values)
    n_base = 1_000
    t0 = time.perf_counter()
    per_point(values[:: values.size // n_base])
    t_point = (time.perf_counter() - t0) / n_base          # seconds per value

    xs = np.linspace(-0.05, 0.15, 400)
    ys = np.linspace(-0.08, 0.04, 400)
    t0 = time.perf_counter()
    m = sw.count_map(params, coef, "sigma1", xs, "sigma2", ys)
    t_map = time.perf_counter() - t0

    mem = [("map", n, _peak_rss_child("map", n)) for n in (100, 200, 400)]
    mem += [("sweep", n, _peak_rss_child("sweep", n)) for n in (10_000, 40_000)]

    lines = [
        "### `pendres sweep` / `pendres map` (Fig. 4 scene, `coefficients: "
        f"{coef}`)",
        "",
        "Baseline: a Python loop calling `steady.solve` on one parameter value at a time "
        f"(timed on {n_base:,} values: {t_point * 1e3:.2f} ms per value), scaled to the same "
        "number of values.",
        "",
        "| task | time | baseline (per-point loop) | speed-up |",
        "|---|---|---|---|",
        f"| sigma1 sweep, 10,000 values: states, stability, branches, {len(result.folds)} folds "
        f"refined, {len(result.changes)} stability changes | {t_sweep:.3f} s | "
        f"{t_point * values.size:.1f} s | {t_point * values.size / t_sweep:.0f}x |",
        f"| of which the vectorised solver alone | {t_solve:.3f} s | | |",
        f"| 400 x 400 map (sigma1 x sigma2): number of states and of stable ones | {t_map:.2f} s | "
        f"{t_point * xs.size * ys.size:.0f} s | {t_point * xs.size * ys.size / t_map:.0f}x |",
        "",
        f"Map counts over the 400 x 400 grid: {dict(zip(*[a.tolist() for a in np.unique(m.count, return_counts=True)]))} "
        "(number of states: grid points).",
        "",
        "Memory, each run in a fresh process (MiB): the result's arrays; the peak of the heap "
        "allocated during the call (tracemalloc, numpy arrays included); peak resident set size "
        "of the process (`ru_maxrss`, which already includes the imports: numpy, scipy, pendres).",
        "",
        "| run | result arrays | heap peak of the call | peak RSS of the process |",
        "|---|---|---|---|",
    ]
    for kind, n, d in mem:
        label = f"map {n} x {n}" if kind == "map" else f"sweep {n:,} values"
        lines.append(f"| {label} | {d['output']:.2f} | {d['heap']:.1f} | {d['peak']:.1f} |")
    lines += ["", "Commands: `python scripts/bench_sweep.py` (targets: sweep < 1 s, map < 30 s, "
              "memory proportional to the output)."]
    benchlib.write_section("sweep", "\n".join(lines))


if __name__ == "__main__":
    main()
