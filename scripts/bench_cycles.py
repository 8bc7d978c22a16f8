"""Benchmark of the cycle branches (writes the `cycles` section of docs/benchmarks.md).

* the whole cycle branch of the Fig. 5 scene, Hopf point to Hopf point (pseudo-arclength
  continuation of the collocation system, special points located, envelopes and Floquet
  multipliers of every orbit);
* one collocation solve (Newton at a fixed parameter value from a neighbouring orbit);
* the baseline: the same envelope and period from a long slow-flow run (scipy DOP853,
  rtol 1e-10, 40 periods, envelope from the last 4) at each of a few parameter values on
  the stable part of the branch, against the branch's cost per orbit;
* the compiled collocation path (``cycles.compiled``, the default) against the numpy/SuperLU
  reference (``compiled=False``), in the same run: the Fig. 5 branch and every branch of the
  401-point sweep in sigma1 of the Fig. 3 parameter set at sigma2 = -0.01 (library calls),
  and that sweep as a command with and without ``--cycles`` (warm processes).

Wall times are best of a few runs; the CPU time of the process is given as well, since on
a shared machine the wall time also measures the other jobs.

Before and after (``--before REV``, default :data:`BEFORE`; ``--before none`` skips it): the
sources of REV (``git archive``) and of this checkout, each in processes of its own with its own
numba cache, alternated round by round, CPU times (best of the rounds): that sweep as a command
with and without ``--cycles`` (the cost of one orbit: the difference over the orbits), its
cycle branches as library calls, and the cold compile of the cycle kernels (a fresh
``NUMBA_CACHE_DIR``, after numba's own set-up).

    python scripts/bench_cycles.py [--before REV] [--rounds 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

import benchlib

from pendres import cycles, folds, sweeps
from pendres.models.primary import steady
from pendres.config import load_scene
from pendres.cycles import branch as cb
from pendres.cycles import collocation as col
from pendres.cycles.field import of_scene
from pendres.models.primary.flow import SlowFlow

ROOT = Path(__file__).resolve().parent.parent

#: The revision the paired section compares against: the cycle solver before its evaluation
#: kernel called the right-hand side at one place, before its kernels allocated with np.empty
#: only and before the multipliers were taken from numpy's eigenvalue gufunc directly. (The
#: previous comparison, against bf9b62b: the events located by inverse quadratic interpolation,
#: the banded elimination made once per Jacobian, the Hopf points' differences as stacks.)
BEFORE = "40ea007"

#: The sweep of the per-orbit figure, as a command (``pendres`` arguments).
SWEEP_ARGS = ["sweep", "sigma1", "configs/fig4.yaml", "--set", "params.sigma2=-0.01", "--num", "401",
              "-q"]

#: In a process of one version: the cycle branches of that sweep (the command's refined sweep)
#: as library calls, best CPU of 3 after a first call; prints JSON.
_LIBRARY = r"""
import json, time
from pendres import cycles, models, sweeps
from pendres.cli import axes, common
sc = common.load("configs/fig4.yaml", ("params.sigma2=-0.01",), warn_resonances=False)
axis = axes.resolve_axis(sc.sweep, "sigma1", None, None, 401, model=sc.model_ref)
sw = sweeps.sweep_scene(sc, axis, None)
m = models.get(sc.model_ref)
run = lambda: cycles.along_sweep(sw, sc.params, sc.coefficients, m)
_, branches = run()
best = 1e9
for _ in range(3):
    t = time.process_time(); run(); best = min(best, time.process_time() - t)
print(json.dumps({"cpu": best, "orbits": sum(len(b) for b in branches),
                  "special": [[(s.kind, float(s.value), float(s.period),
                                [[float(m.real), float(m.imag)] for m in s.multipliers]) for s in b.special]
                              for b in branches]}))
"""

#: In a process of one version on an empty numba cache: the compile of the cycle kernels (the
#: warm-up's step), after numba's set-up (its first compile, of a one-line function); JSON.
_COMPILE = r"""
import json, time
import numpy as np
import numba
numba.njit(lambda a: a[0] + 1.0)(np.ones(2))
from pendres import warmup
t = time.process_time()
warmup._cycles("primary", warmup._params(**warmup._FULL))
print(json.dumps({"cpu": time.process_time() - t}))
"""


def _child(args, env):
    """(CPU s of the child process, its stdout)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(args, env=env, check=True, cwd=ROOT, capture_output=True, text=True).stdout
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime, out


def _orbits(stdout: str) -> int:
    d = json.loads(stdout)
    return sum(len(m.get("cycles", [])) for m in d.get("members", [d]))


def paired(before: str, rounds: int) -> list:
    """The lines of the before/after section (module doc)."""
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "before"
        old.mkdir()
        arch = subprocess.run(["git", "archive", before, "src"], cwd=ROOT, check=True,
                              capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old)], input=arch, check=True)
        versions = {"before": old / "src", "after": ROOT / "src"}
        base = dict(os.environ, OPENBLAS_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
        envs = {k: dict(base, PYTHONPATH=str(v)) for k, v in versions.items()}
        cli = [sys.executable, "-m", "pendres.cli.main"] + SWEEP_ARGS
        for env in envs.values():       # each version's kernels into its own cache first
            _child(cli + ["--cycles"], env)
        best = {k: {"plain": 1e9, "cycles": 1e9, "library": 1e9, "compile": 1e9} for k in envs}
        info = {}
        for r in range(rounds):
            for k, env in envs.items():
                b = best[k]
                b["plain"] = min(b["plain"], _child(cli, env)[0])
                cpu, out = _child(cli + ["--cycles", "--format", "json"], env)
                b["cycles"] = min(b["cycles"], cpu)
                b["orbits"] = _orbits(out)
                lib = json.loads(_child([sys.executable, "-c", _LIBRARY], env)[1].strip().splitlines()[-1])
                b["library"] = min(b["library"], lib["cpu"])
                info[k] = lib
                if r < 2:       # the compile: two rounds (a fresh cache each)
                    cache = Path(tmp) / f"cache-{k}-{r}"
                    cache.mkdir()
                    out = _child([sys.executable, "-c", _COMPILE], dict(env, NUMBA_CACHE_DIR=str(cache), PENDRES_INSTALLED_KERNELS="0"))[1]
                    b["compile"] = min(b["compile"], json.loads(out.strip().splitlines()[-1])["cpu"])
    kinds = {k: [[s[0] for s in br] for br in v["special"]] for k, v in info.items()}
    same = kinds["before"] == kinds["after"]
    dv = max((abs(a[1] - b[1]) for x, y in zip(info["before"]["special"], info["after"]["special"])
              for a, b in zip(x, y) if a[0] != "homoclinic"), default=float("nan"))
    dT = max((abs(a[2] / b[2] - 1) for x, y in zip(info["before"]["special"], info["after"]["special"])
              for a, b in zip(x, y) if a[0] != "homoclinic"), default=float("nan"))
    pairs = [(a, b) for x, y in zip(info["before"]["special"], info["after"]["special"])
             for a, b in zip(x, y) if a[0] not in ("homoclinic", "hopf")]
    dmu = {fold: max((float(np.max(np.abs(np.array(a[3]) - np.array(b[3])))) for a, b in pairs
                      if (a[0] == "fold") == fold), default=float("nan")) for fold in (False, True)}
    rows = []
    for k in ("before", "after"):
        b = best[k]
        per = (b["cycles"] - b["plain"]) / b["orbits"] * 1e3
        rows.append(f"| {k} | {b['plain']:.2f} s | {b['cycles']:.2f} s | {b['orbits']} | {per:.1f} ms | "
                    f"{b['library']:.3f} s ({b['library'] / info[k]['orbits'] * 1e3:.1f} ms) | "
                    f"{b['compile']:.1f} s |")
    return [
        "",
        f"### Before and after (same run: `{before}` against this checkout, alternated, CPU)",
        "",
        f"`pendres {' '.join(SWEEP_ARGS)}` without and with `--cycles` (best of {rounds}; per orbit: "
        "the difference over the orbits of the JSON output), its cycle branches as library calls "
        "(`cycles.along_sweep` on the command's refined sweep: best of 3 per process), and the cold "
        "compile of the cycle kernels (`warmup._cycles` on an empty `NUMBA_CACHE_DIR`, after numba's "
        "set-up, best of 2):",
        "",
        "| version | command | with `--cycles` | orbits | per orbit | library: branches (per orbit) | "
        "cold compile of the cycle kernels |",
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Special points: {'the same kinds in the same order' if same else 'DIFFERENT kinds'}, values "
        f"within {dv:.1e} and periods within {dT:.1e} (relative) of each other (homoclinic stops "
        "excepted: where a branch is stopped); their Floquet multipliers within "
        f"{dmu[False]:.1e}, at the folds within {dmu[True]:.1e} (where two meet at 1 they move as "
        "the square root of the fold's location error). Target of the per-orbit cost: 3 ms.",
    ]


def timed(fn, repeat=3):
    best_wall, best_cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        best_wall = min(best_wall, time.perf_counter() - w)
        best_cpu = min(best_cpu, time.process_time() - c)
    return best_wall, best_cpu, out


def _wall(args) -> float:
    t0 = time.perf_counter()
    subprocess.run(args, capture_output=True, check=True)
    return time.perf_counter() - t0


def long_run(field, q, y0, period, periods=40):
    sol = solve_ivp(lambda t, y: field.f(y, q), (0.0, periods * period), y0, method="DOP853",
                    rtol=1e-10, atol=1e-12, dense_output=True)
    t = np.linspace((periods - 4) * period, periods * period, 8001)
    Y = sol.sol(t)
    a = field.amplitudes(Y.T)
    return a.min(0), a.max(0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default=BEFORE, help="revision to compare against ('none': skip)")
    ap.add_argument("--rounds", type=int, default=3)
    opts = ap.parse_args()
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
    w_r, c_r, ref = timed(lambda: cb.continue_from_hopf(field, h, bounds=(-0.1, 0.04), compiled=False), 1)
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
    same = [s.kind for s in br.special] == [s.kind for s in ref.special]
    dv = max(abs(a.value - b.value) for a, b in zip(br.special, ref.special)) if same else float("nan")
    # the Fig. 3 set at sigma2 = -0.01, 401 values of sigma1 (library calls, same run)
    sc4 = load_scene(str(ROOT / "configs" / "fig4.yaml"))
    p3 = dataclasses.replace(sc4.params, p2=sc4.params.w - 0.01)
    values = np.linspace(sc4.sweep.start, sc4.sweep.stop, 401)
    sw = sweeps.sweep(p3, sc4.coefficients, "sigma1", values)
    w_sf, c_sf, (_, bf) = timed(lambda: cycles.along_sweep(sw, p3, sc4.coefficients), 2)
    w_sr, c_sr, (_, bref) = timed(lambda: cycles.along_sweep(sw, p3, sc4.coefficients, compiled=False), 1)
    nf, nr = sum(len(b) for b in bf), sum(len(b) for b in bref)
    kinds_f = [[s.kind for s in b.special] for b in bf]
    kinds_r = [[s.kind for s in b.special] for b in bref]
    dv3 = max((abs(a.value - b.value) for x, y in zip(bf, bref) for a, b in zip(x.special, y.special)
               if a.kind != "homoclinic"), default=float("nan"))
    # the same sweep as a command, warm (the kernels in numba's cache), with and without --cycles
    args = [sys.executable, "-m", "pendres.cli.main", "sweep", "sigma1", str(ROOT / "configs" / "fig4.yaml"),
            "--set", "params.sigma2=-0.01", "--num", "401", "-q"]
    subprocess.run(args + ["--cycles"], capture_output=True, check=True)
    cli = {}
    for label, extra in (("plain", []), ("cycles", ["--cycles"])):
        cli[label] = min(_wall(args + extra) for _ in range(2))
    load = os.getloadavg()[0]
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
        "",
        "### The compiled collocation path against the numpy reference (same run)",
        "",
        "Default path: `cycles.compiled` (compiled residual and Jacobian blocks, per-interval "
        "condensation, banded solve, the previous point's Jacobian reused by each corrector). "
        "Reference: the same code with `compiled=False` (numpy field, a flow object per "
        "parameter value, SuperLU on the whole sparse Jacobian, plain Newton). Orbits: points "
        "of the branches (the compiled path's step control takes fewer of them for the same "
        "curve).",
        "",
        "| what | reference: orbits, CPU s | compiled: orbits, CPU s | speed-up (whole) | special points |",
        "|---|---|---|---|---|",
        f"| Fig. 5 branch (sigma2) | {len(ref)}, {c_r:.3f} | {n}, {c_b:.3f} | {c_r / c_b:.1f}x | "
        f"{'same kinds' if same else 'DIFFERENT kinds'}, values within {dv:.1e} |",
        f"| sweep sigma1, 401 values, Fig. 3 set at sigma2 = -0.01: {len(bf)} branches | {nr}, {c_sr:.2f} | "
        f"{nf}, {c_sf:.2f} | {c_sr / c_sf:.1f}x | "
        f"{'same kinds' if kinds_f == kinds_r else 'DIFFERENT kinds'}, values within {dv3:.1e} "
        "(homoclinic stops excepted: where a branch is stopped) |",
        "",
        f"Per orbit of that sweep: reference {c_sr / nr * 1e3:.1f} ms (CPU), compiled "
        f"{c_sf / nf * 1e3:.1f} ms (the library's branches only; the 3 ms target is the command's cost "
        "per orbit, (with - without cycles) / orbits: the before-and-after table below).",
        f"The command, warm, best of 2 (wall): `pendres sweep sigma1 configs/fig4.yaml --set "
        f"params.sigma2=-0.01 --num 401 -q` {cli['plain']:.2f} s, with `--cycles` {cli['cycles']:.2f} s "
        f"({cli['cycles'] / cli['plain']:.2f}x; before: 14.9 s against 2.5 s, 6x). Load average "
        f"{load:.1f} on {os.cpu_count()} cores during the run.",
    ]
    if opts.before != "none":
        lines += paired(opts.before, opts.rounds)
    benchlib.write_section("cycles", "\n".join(lines))


if __name__ == "__main__":
    main()
