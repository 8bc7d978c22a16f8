"""Benchmark of `steady.solve`: all steady states with stability, one point and
vectorised, against scipy.optimize.fsolve from a grid of starting points.

    python scripts/bench_steady.py          # writes the "steady" section of docs/benchmarks.md
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import fsolve

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

from pendres.models.primary import flow as slowflow  # noqa: E402
from pendres.models.primary import steady  # noqa: E402
from pendres.config import load_scene  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
N_VECTOR = 10_000
N_FSOLVE = 20
# starts: a1 x a2 x theta1 x theta2 (a single phase choice is theta1 = theta2 = 0.5)
GRIDS = ((6, 6, 2, 2), (3, 3, 2, 2), (2, 2, 2, 2), (4, 4, 1, 1), (2, 2, 1, 1))


def fsolve_all_roots(flow, grid):
    """What a user would write: fsolve on the four Cartesian equations from a grid of
    starting points, deduplicated, then eigenvalues of the Jacobian at each root."""
    a1max = flow.F1 / (flow.c1 / 2)
    a2max = flow.F2 / (flow.c2 / 2)
    roots = []
    for a1 in np.linspace(0.05, 1.0, grid[0]) * a1max:
        for a2 in np.linspace(0.05, 1.0, grid[1]) * a2max:
            for t1 in np.linspace(0.5, 2.5, grid[2]):
                for t2 in np.linspace(0.5, 2.5, grid[3]):
                    y0 = slowflow.to_cartesian(np.array([a1, t1, a2, t2]))
                    y, info, ier, _ = fsolve(slowflow.rhs_cartesian, y0, args=(flow,), full_output=True)
                    if ier == 1 and not any(np.allclose(y, r, rtol=1e-6, atol=1e-9) for r in roots):
                        roots.append(y)
    return roots, [np.linalg.eigvals(slowflow.jacobian_cartesian(r, flow)) for r in roots]


def main():
    scene = load_scene(ROOT / "configs" / "fig3.yaml", ["coefficients=paper"])
    rng = np.random.default_rng(0)
    s1 = rng.uniform(-0.03, 0.03, N_VECTOR)
    s2 = rng.uniform(-0.06, 0.03, N_VECTOR)
    many = slowflow.SlowFlow.from_params(scene.params, "paper", sigma1=s1, sigma2=s2)
    one = slowflow.SlowFlow.from_params(scene.params.replace(sigma2=-0.027), "paper")
    n_one = int(steady.solve(one).count)
    for _ in range(1000):   # warm-up: the first ~second of calls runs measurably slower
        steady.solve(one)

    # with and without certifying doubtful rows (steady.CERTIFY), interleaved so that a
    # change of machine load affects both alike; best of the repeats
    default, best = steady.CERTIFY, {}
    for _ in range(5):
        for mode in (default, "off"):
            steady.CERTIFY = mode
            t1 = benchlib.best_of(lambda: [steady.solve(one) for _ in range(200)], repeat=1) / 200
            tv = benchlib.best_of(lambda: steady.solve(many), repeat=1) / N_VECTOR
            o, v = best.get(mode, (np.inf, np.inf))
            best[mode] = (min(o, t1), min(v, tv))
    steady.CERTIFY = default
    (t_one, t_vec), (t_one_off, t_vec_off) = best[default], best["off"]
    res = steady.solve(many)

    # fsolve on a sample of points that have 3 or more states (where missing one matters)
    idx = np.concatenate([np.nonzero(res.count == 7)[0][: N_FSOLVE // 2],
                          np.nonzero((res.count == 3) | (res.count == 5))[0][: N_FSOLVE // 2]])
    rows = []
    for grid in GRIDS:
        missed = total = 0
        t0 = time.perf_counter()
        for i in idx:
            roots, _ = fsolve_all_roots(many.take(i), grid)
            ours = res.take(i)
            n = int(ours.count)
            total += n
            got = [slowflow.to_polar(r) for r in roots]
            for k in range(n):
                if not any(abs(g[0] - ours.a1[k]) <= 1e-6 * max(ours.a1[k], 1e-12)
                           and abs(g[2] - ours.a2[k]) <= 1e-6 * ours.a2[k] for g in got):
                    missed += 1
        rows.append((int(np.prod(grid)), (time.perf_counter() - t0) / len(idx), missed, total))
    t_fs = rows[0][1]
    fs_lines = "\n".join(
        f"| `scipy.optimize.fsolve` from {n} starts ({' x '.join(map(str, g))}) + eigvals "
        f"| {t * 1e3:.1f} ms | {t_fs / t:.2g} | {t / t_one:.0f}x | {t / t_vec:.0f}x | {m} of {tot} |"
        for g, (n, t, m, tot) in zip(GRIDS, rows))

    body = f"""## steady: all steady states with stability (`scripts/bench_steady.py`)

Fig. 3 parameters (paper coefficients); the single point is sigma2 = -0.027 ({n_one} states);
the vectorised run draws sigma1 in [-0.03, 0.03], sigma2 in [-0.06, 0.03] ({N_VECTOR} points,
{int(res.count.sum())} states, states per point: {', '.join(f'{k}: {int(v)}' for k, v in enumerate(np.bincount(res.count)) if v)}).

| method | time per parameter point | speed-up over the {rows[0][0]}-start fsolve grid |
| --- | --- | --- |
| `steady.solve`, one point (roots, polish, eigenvalues, Routh-Hurwitz) | {t_one * 1e6:.0f} us | {t_fs / t_one:.0f}x faster |
| `steady.solve`, vectorised over {N_VECTOR} points | {t_vec * 1e6:.1f} us | {t_fs / t_vec:.0f}x faster |
| the same two without certifying doubtful rows (`steady.CERTIFY = "off"`) | {t_one_off * 1e6:.0f} us, {t_vec_off * 1e6:.1f} us | certification costs {t_one / t_one_off:.2f}x, {t_vec / t_vec_off:.2f}x |

fsolve on the four Cartesian equations from a grid of starts (a1 x a2 x theta1 x theta2,
a1, a2 from 5 % to 100 % of F_i / h_i, phases in [0.5, 2.5]; one phase value means 0.5),
on {len(idx)} of those points, half with 7 states and half with 3 or 5 (mean time per point;
a state of `steady.solve` counts as found when a converged start lands within 1e-6 relative
in a1 and a2):

| fsolve grid | time per point | faster than the {rows[0][0]}-start grid by | `steady.solve` one point is faster by | vectorised is faster by | states missed |
| --- | --- | --- | --- | --- | --- |
{fs_lines}
"""
    benchlib.write_section("steady", body)


if __name__ == "__main__":
    main()
