"""Benchmark of the cycle branches (writes the `cycles` section of docs/benchmarks.md).

* the whole cycle branch of the Fig. 5 scene, Hopf point to Hopf point (pseudo-arclength
  continuation of the collocation system, special points located, envelopes and Floquet
  multipliers of every orbit);
* one collocation solve (Newton at a fixed parameter value from a neighbouring orbit);
* the baseline: the same envelope and period from a long slow-flow run (scipy DOP853,
  rtol 1e-10, 40 periods, envelope from the last 4) at each of a few parameter values on
  the stable part of the branch, against the branch's cost per orbit.

Wall times are best of a few runs; the CPU time of the process is given as well, since on
a shared machine the wall time also measures the other jobs.

    python scripts/bench_cycles.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import benchlib

from pendres import folds
from pendres.models.primary import steady
from pendres.config import load_scene
from pendres.cycles import branch as cb
from pendres.cycles import collocation as col
from pendres.cycles.field import of_scene
from pendres.models.primary.flow import SlowFlow

ROOT = Path(__file__).resolve().parent.parent


def timed(fn, repeat=3):
    best_wall, best_cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        best_wall = min(best_wall, time.perf_counter() - w)
        best_cpu = min(best_cpu, time.process_time() - c)
    return best_wall, best_cpu, out


def long_run(field, q, y0, period, periods=40):
    sol = solve_ivp(lambda t, y: field.f(y, q), (0.0, periods * period), y0, method="DOP853",
                    rtol=1e-10, atol=1e-12, dense_output=True)
    t = np.linspace((periods - 4) * period, periods * period, 8001)
    Y = sol.sol(t)
    a = field.amplitudes(Y.T)
    return a.min(0), a.max(0)


def main() -> None:
    scene = load_scene(str(ROOT / "configs" / "fig5.yaml"))
    field = of_scene(scene.params, scene.coefficients, "sigma2")
    q0 = 0.0026716982543
    st = steady.solve(SlowFlow.from_params(scene.params, scene.coefficients, sigma2=q0))
    k = int(np.nanargmin(np.abs(st.a1 - 0.0792) + np.abs(st.a2 - 0.3966)))
    w_h, c_h, h = timed(lambda: folds.refine_hopf(field.f, field.J, st.cartesian[k], q0), 3)
    run = lambda: cb.continue_from_hopf(field, h, bounds=(-0.1, 0.04), keep_orbits=True)  # noqa: E731
    cb.continue_from_hopf(field, h, bounds=(-0.1, 0.04), max_points=3)      # warm-up (imports)
    w_b, c_b, br = timed(run, 2)
    n = len(br)
    # one collocation solve at a fixed value, from the neighbouring branch orbit
    i = int(np.argmin(np.abs(br.values - 0.004)))
    o = br.orbits[i]
    q = 0.5 * (br.values[i] + br.values[i + 1])
    w_s, c_s, orbit = timed(lambda: col.solve(field.f, field.J, o.Y, o.period, q, o.mesh,
                                              br.phase_index), 5)
    # baseline: long runs at a few values on the stable part near the first Hopf point
    stable = np.flatnonzero(br.stable & (br.values > h.q + 2e-4) & (br.values < 0.006))
    picks = stable[np.linspace(0, stable.size - 1, 4).astype(int)]
    w_l = c_l = 0.0
    errs = []
    for j in picks:
        qj = br.values[j]
        y0 = br.orbits[j].Y[0] + 1e-3
        wl, cl, (lo, hi) = timed(lambda: long_run(field, qj, y0, br.period[j]), 1)
        w_l += wl
        c_l += cl
        errs.append(max(np.max(np.abs(lo / br.a_min[j] - 1)), np.max(np.abs(hi / br.a_max[j] - 1))))
    w_l /= picks.size
    c_l /= picks.size
    kinds = ", ".join(f"{s.kind} at {s.value:.6g}" for s in br.special)
    lines = [
        "## cycles (`scripts/bench_cycles.py`)",
        "",
        f"Fig. 5 scene, cycle branch from the Hopf point at sigma2 = {h.q:.10g} to its end "
        f"({br.stop}); mesh {o.mesh.intervals} intervals x degree {o.mesh.m} "
        f"({o.mesh.nodes * 4 + 2} unknowns); {n} orbits; special points: {kinds}.",
        "",
        "| what | wall, s | CPU, s |",
        "|---|---:|---:|",
        f"| Hopf point refined (Newton + l1) | {w_h:.4f} | {c_h:.4f} |",
        f"| whole cycle branch, Hopf to Hopf ({n} orbits) | {w_b:.3f} | {c_b:.3f} |",
        f"| per orbit on the branch | {w_b / n:.4f} | {c_b / n:.4f} |",
        f"| one collocation solve (fixed sigma2, {orbit.iterations} Newton steps) | {w_s:.4f} | {c_s:.4f} |",
        f"| baseline: one long slow-flow run (scipy DOP853, 40 periods) | {w_l:.3f} | {c_l:.3f} |",
        "",
        f"Speed-up of the branch over long runs, per parameter value: {w_l / (w_b / n):.0f}x (wall), "
        f"{c_l / (c_b / n):.0f}x (CPU); the long runs give only the stable cycles, and agree with "
        f"the collocation envelopes to {max(errs):.1e} (relative, 4 values).",
        f"Target: the whole branch in under 5 s: {'met' if min(w_b, c_b) < 5 else 'NOT met'} "
        f"(CPU {c_b:.2f} s; wall {w_b:.2f} s on this machine at the time).",
    ]
    benchlib.write_section("cycles", "\n".join(lines))


if __name__ == "__main__":
    main()
