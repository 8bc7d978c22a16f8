"""Benchmarks of ``pendres simulate`` (writes the "simulate" section of docs/benchmarks.md).

1. Fig. 2 scene on [0, 5000] at rtol 1e-9, atol 1e-12: pendres's compiled DOP853
   against scipy's ``solve_ivp(method="DOP853")`` with the same tolerances,
   both timed here; end-state error against a tight reference (pendres at
   rtol 1e-14, atol 1e-17, checked against scipy at rtol 1e-13).
2. Work-precision (rtol 1e-6 ... 1e-11, atol = rtol / 1000) on the Fig. 2
   scene: pendres dop853 / dopri5 against solve_ivp RK45, DOP853, LSODA;
   plot in docs/img/work_precision.png.
3. End to end: a warm-cache ``pendres simulate configs/fig2.yaml -o out.h5``
   and ``pendres --help`` (wall time of subprocesses).
4. Memory: t_end = 1e6 with sampled output streamed to HDF5; peak RSS of the
   subprocess against a short run of the same scene.

    python scripts/bench_simulate.py [--quick]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FIG2 = ROOT / "configs" / "fig2.yaml"
sys.path.insert(0, str(ROOT / "tests"))
from conftest import full_ode_rhs  # noqa: E402  (the independent NumPy right-hand side)

from pendres.config import load_scene  # noqa: E402
from pendres.params import Outputs, SolverOptions, TimeGrid  # noqa: E402
from pendres.simulation import simulate  # noqa: E402


def end_state(params, y0, end, rtol, atol, method="dop853"):
    tr = simulate(params, y0, TimeGrid(end=end, samples=2), SolverOptions(rtol=rtol, atol=atol, method=method),
                  Outputs(series=()))
    assert tr.complete, tr.message
    return tr


def scipy_end(params, y0, end, rtol, atol, method):
    from scipy.integrate import solve_ivp
    r = solve_ivp(full_ode_rhs(params), (0.0, end), y0, method=method, rtol=rtol, atol=atol)
    assert r.success, r.message
    return r


def err_norm(y, ref):
    return float(np.max(np.abs(np.asarray(y) - ref)))


def speed(scene, end, repeat):
    p, y0 = scene.params, scene.initial.as_array()
    rtol, atol = 1e-9, 1e-12
    end_state(p, y0, 1.0, rtol, atol)  # compile / load the cache outside the timing
    ref = end_state(p, y0, end, 1e-14, 1e-17).final
    t_pen = benchlib.best_of(lambda: end_state(p, y0, end, rtol, atol), repeat)
    tr = end_state(p, y0, end, rtol, atol)
    t0 = time.perf_counter()
    r = scipy_end(p, y0, end, rtol, atol, "DOP853")
    t_sci = time.perf_counter() - t0
    e_pen, e_sci = err_norm(tr.final, ref), err_norm(r.y[:, -1], ref)
    # the tight reference checked against an independent one (scipy, NumPy rhs)
    ref_gap = err_norm(scipy_end(p, y0, end, 1e-13, 1e-16, "DOP853").y[:, -1], ref)
    # same method and controller: the errors agree up to how rounding steers the
    # step sequence, so also time pendres at the tolerance that matches or beats
    # scipy's error, which makes "equal or smaller error" hold by construction
    match = None
    for k in range(8):
        rt = rtol * 0.7 ** k
        trk = end_state(p, y0, end, rt, atol * 0.7 ** k)
        if err_norm(trk.final, ref) <= e_sci:
            tk = benchlib.best_of(lambda: end_state(p, y0, end, rt, atol * 0.7 ** k), repeat)
            match = (rt, atol * 0.7 ** k, trk, tk, err_norm(trk.final, ref))
            break
    md = [f"### Fig. 2 scene, t in [0, {end:g}], rtol 1e-9, atol 1e-12", "",
          "| integrator | steps | nfev | wall time (s) | end-state error |", "|---|---|---|---|---|",
          f"| pendres dop853 (numba) | {tr.stats['steps']} | {tr.stats['nfev']} | {t_pen:.3f} | {e_pen:.2e} |",
          f"| scipy solve_ivp DOP853 | {len(r.t) - 1} | {r.nfev} | {t_sci:.3f} | {e_sci:.2e} |"]
    if match:
        rt, at, trk, tk, ek = match
        md.append(f"| pendres dop853, rtol {rt:.2g}, atol {at:.2g} | {trk.stats['steps']} | "
                  f"{trk.stats['nfev']} | {tk:.3f} | {ek:.2e} |")
    md += ["", f"**Speed-up at the same tolerances: {t_sci / t_pen:.0f}x** (end-state errors "
           f"{e_pen:.1e} and {e_sci:.1e}; the end states of the two are {err_norm(tr.final, r.y[:, -1]):.1e} apart)."]
    if match:
        md.append(f"**Speed-up at equal or smaller end-state error: {t_sci / match[3]:.0f}x** "
                  f"(pendres at rtol {match[0]:.2g}, the first of rtol 1e-9 x 0.7^k whose error "
                  "is <= scipy's). Target >= 50x.")
    else:
        md.append("pendres did not reach scipy's end-state error within rtol 1e-9 x 0.7^7.")
    md += ["", "End-state error: max over (z, zdot, phi, phidot) of the difference to pendres dop853 at "
           f"rtol 1e-14, atol 1e-17, which differs from scipy DOP853 at rtol 1e-13, atol 1e-16 (NumPy "
           f"right-hand side) by {ref_gap:.1e}. pendres best of {repeat}, scipy one run, same process.", ""]
    return md


def work_precision(scene, end, rtols):
    p, y0 = scene.params, scene.initial.as_array()
    ref = end_state(p, y0, end, 1e-14, 1e-17).final
    rows, curves = [], {}
    for name, kind, method in (("pendres dop853", "pendres", "dop853"), ("pendres dopri5", "pendres", "dopri5"),
                               ("scipy RK45", "scipy", "RK45"), ("scipy DOP853", "scipy", "DOP853"),
                               ("scipy LSODA", "scipy", "LSODA")):
        if kind == "pendres":
            end_state(p, y0, 1.0, 1e-6, 1e-9, method)  # compile / load cache
        for rtol in rtols:
            atol = rtol * 1e-3
            if kind == "pendres":
                dt = benchlib.best_of(lambda: end_state(p, y0, end, rtol, atol, method), 3)
                y = end_state(p, y0, end, rtol, atol, method).final
            else:
                t0 = time.perf_counter()
                y = scipy_end(p, y0, end, rtol, atol, method).y[:, -1]
                dt = time.perf_counter() - t0
            e = err_norm(y, ref)
            rows.append(f"| {name} | {rtol:.0e} | {dt:.4f} | {e:.2e} |")
            curves.setdefault(name, []).append((dt, e))
    md = [f"### Work-precision, Fig. 2 scene, t in [0, {end:g}], atol = rtol / 1000", "",
          "| integrator | rtol | wall time (s) | end-state error |", "|---|---|---|---|", *rows, "",
          "![work-precision](img/work_precision.png)", ""]
    return md, curves


def plot_curves(curves, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for name, pts in curves.items():
        t, e = zip(*pts)
        ax.loglog(t, np.maximum(e, 1e-17), "o-" if name.startswith("pendres") else "s--", label=name)
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("end-state error")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)


def wall(cmd, repeat=3):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        best = min(best, time.perf_counter() - t0)
    return best


def peak_rss_mb(cmd) -> float:
    """Peak RSS of one child process (ru_maxrss of a fresh measuring Python)."""
    code = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, capture_output=True); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    out = subprocess.run([sys.executable, "-c", code, *cmd], check=True, capture_output=True, text=True)
    return int(out.stdout.strip()) / 1024.0


def end_to_end(tmp: Path):
    pendres = [sys.executable, "-m", "pendres.cli.main"]
    out = tmp / "out.h5"
    cmd = [*pendres, "simulate", str(FIG2), "-o", str(out)]
    subprocess.run(cmd, check=True, capture_output=True)  # warms the numba cache
    t_sim = wall(cmd)
    t_help = wall([*pendres, "--help"])
    return [f"### End to end (warm numba cache, best of 3 subprocess runs)", "",
            "| command | wall time (s) | target |", "|---|---|---|",
            f"| `pendres simulate configs/fig2.yaml -o out.h5` | {t_sim:.2f} | < 2 |",
            f"| `pendres --help` | {t_help:.2f} | < 0.5 |", ""]


def memory(tmp: Path, t_end: float):
    pendres = [sys.executable, "-m", "pendres.cli.main"]
    base = ["simulate", str(FIG2), "--set", "time.dt=1.0", "-q"]
    short = peak_rss_mb([*pendres, *base, "--set", "time.end=100", "-o", str(tmp / "short.h5")])
    t0 = time.perf_counter()
    long = peak_rss_mb([*pendres, *base, "--set", f"time.end={t_end:g}", "-o", str(tmp / "long.h5")])
    dt = time.perf_counter() - t0
    size = (tmp / "long.h5").stat().st_size / 2 ** 20
    return [f"### Memory: t_end = {t_end:g}, dt = 1 (all four series and both extrema streamed to HDF5)", "",
            "| run | peak RSS (MB) |", "|---|---|",
            f"| t_end = 100 (baseline: interpreter, numpy, numba, h5py) | {short:.0f} |",
            f"| t_end = {t_end:g} ({size:.0f} MB file, {dt:.0f} s) | {long:.0f} |", "",
            f"Target < 300 MB. Peak RSS from `resource.getrusage(RUSAGE_CHILDREN).ru_maxrss`.", ""]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (t_end 1000 / 200 / 1e5)")
    args = ap.parse_args()
    scene = load_scene(FIG2)
    end = 1000.0 if args.quick else 5000.0
    md = ["## simulate (`python scripts/bench_simulate.py" + (" --quick" if args.quick else "") + "`)", ""]
    md += speed(scene, end, repeat=5)
    wp, curves = work_precision(scene, 200.0 if args.quick else 500.0, [10.0 ** -k for k in range(6, 12)])
    md += wp
    plot_curves(curves, ROOT / "docs" / "img" / "work_precision.png")
    with tempfile.TemporaryDirectory() as tmp:
        md += end_to_end(Path(tmp))
        md += memory(Path(tmp), 1e5 if args.quick else 1e6)
    benchlib.write_section("simulate", "\n".join(md))


if __name__ == "__main__":
    main()
