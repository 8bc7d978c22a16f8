"""Benchmark of `pendres modulate` on configs/fig2.yaml (t in [0, 5000]).

Times, best of a few runs after one warm-up call (numba kernels loaded):

* the library call ``modulate_scene`` (target: under 50 ms);
* baselines in the same run: scipy ``solve_ivp`` on the polar form (44)-(47)
  and on the Cartesian form, same tolerances, same output times;
* ``compare_scene`` (slow flow + full ODE + E_j) and the share of it taken by
  the full ODE (``pendres.simulate``).

Run: ``python scripts/bench_modulate.py`` (writes its section of docs/benchmarks.md).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from benchlib import best_of, write_section  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "configs" / "fig2.yaml"


def main() -> None:
    import numpy as np
    from scipy.integrate import solve_ivp

    from pendres.models.primary import coefficients
    from pendres.config import load_scene
    from pendres.modulation import compare, modulate_scene
    from pendres.simulation import simulate
    from pendres.models.primary.flow import SlowFlow, rhs_cartesian, rhs_polar

    overrides = [] if "derived" in coefficients.SETS else ["coefficients=paper"]
    sc = load_scene(SCENE, overrides)
    mod = modulate_scene(sc)                      # warm-up (loads the compiled kernel)
    t_mod = best_of(lambda: modulate_scene(sc), repeat=20)

    flow = SlowFlow.from_params(sc.params, sc.coefficients)
    y0p = np.array([mod.a1[0], mod.theta1[0], mod.a2[0], mod.theta2[0]])
    span = (mod.t[0], mod.t[-1])
    kw = dict(rtol=sc.solver.rtol, atol=sc.solver.atol, t_eval=mod.t)

    def polar():
        return solve_ivp(lambda t, y: rhs_polar(y, flow), span, y0p, method="RK45", **kw)

    def cartesian():
        return solve_ivp(lambda t, y: rhs_cartesian(y, flow), span, mod.cartesian[0],
                         method="DOP853", **kw)

    t_polar = best_of(polar, repeat=3)
    t_cart = best_of(cartesian, repeat=3)
    ref = cartesian()
    dev = float(np.max(np.abs(ref.y.T - mod.cartesian)) / np.max(np.abs(mod.cartesian)))

    outputs = sc.outputs.__class__(series=(), extrema=("z", "phi"))
    simulate(sc.params, sc.initial, sc.time, sc.solver, outputs)       # warm-up
    timings = []
    for _ in range(3):
        t0 = time.perf_counter()
        m = modulate_scene(sc)
        t1 = time.perf_counter()
        traj = simulate(sc.params, sc.initial, sc.time, sc.solver, outputs)
        t2 = time.perf_counter()
        c = compare(m, traj)
        t3 = time.perf_counter()
        timings.append((t3 - t0, t2 - t1))
    t_cmp, t_ode = min(timings)

    import subprocess
    import tempfile
    exe = [sys.executable, "-m", "pendres.cli.main", "modulate", str(SCENE),
           *[a for o in overrides for a in ("--set", o)]]
    with tempfile.TemporaryDirectory() as tmp:
        run = lambda *extra: subprocess.run([*exe, *extra], check=True, capture_output=True)
        run("-o", f"{tmp}/m.h5")                                  # warm the disk cache
        t_cli = best_of(lambda: run("-o", f"{tmp}/m.h5"), repeat=3)
        t_cli_cmp = best_of(lambda: run("--compare", "--format", "json"), repeat=3)

    body = f"""## modulate

`python scripts/bench_modulate.py` — configs/fig2.yaml ({sc.coefficients} coefficients),
t in [0, 5000], rtol = {sc.solver.rtol:g}, atol = {sc.solver.atol:g}, {mod.t.size} output times
(spacing 1), {mod.nsteps} accepted steps, {mod.nfev} evaluations of the slow flow.

| run | time | ratio to `modulate_scene` |
|---|---|---|
| `modulate_scene` (compiled DOPRI5, Cartesian form) | {t_mod * 1e3:.2f} ms | 1 |
| scipy `solve_ivp` RK45, polar form (44)-(47) | {t_polar * 1e3:.1f} ms | {t_polar / t_mod:.0f} |
| scipy `solve_ivp` DOP853, Cartesian form | {t_cart * 1e3:.1f} ms | {t_cart / t_mod:.0f} |
| `--compare` library work (slow flow + full ODE + E_j) | {t_cmp * 1e3:.0f} ms | {t_cmp / t_mod:.0f} |
| of which the full ODE (`simulate`, extrema only) | {t_ode * 1e3:.0f} ms | {t_ode / t_mod:.0f} |
| command `pendres modulate fig2.yaml -o m.h5` (new process) | {t_cli * 1e3:.0f} ms | {t_cli / t_mod:.0f} |
| command `pendres modulate fig2.yaml --compare --format json` | {t_cli_cmp * 1e3:.0f} ms | {t_cli_cmp / t_mod:.0f} |

Target `modulate_scene` < 50 ms: {"met" if t_mod < 0.05 else "NOT met"}. The full ODE takes
{100 * t_ode / t_cmp:.1f} % of `--compare`. Largest deviation of `modulate_scene` from the
DOP853 run, relative to max |y|: {dev:.1e}. E1 = {c.E1:.4g}, E2 = {c.E2:.4g}.
A new process spends most of its time importing numpy, scipy, numba and h5py and
loading the cached compiled kernels.
"""
    write_section("modulate", body)


if __name__ == "__main__":
    main()
