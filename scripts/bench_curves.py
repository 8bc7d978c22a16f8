"""Benchmark of the fold and Hopf curves (section "curves" of docs/benchmarks.md).

All fold and Hopf curves of the Fig. 6 scene's (sigma2, c2) box with their special
points (seeding lines, continuation, codimension-2 detection), against the 400 x 400
count map of the same box, the grid picture of the same boundaries, timed in the same run.
The agreement is measured too: the largest distance (in cells) from a count change of
the 400 x 400 map to a continued fold curve.

Run: python scripts/bench_curves.py
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FIG6 = ROOT / "configs" / "fig6.yaml"
BOX = ((-0.1, 0.0), (0.0005, 0.03))


def _worst_cell_distance(curves, m) -> tuple[int, float]:
    from scipy.spatial import cKDTree
    dx, dy = np.diff(m.x_values).mean(), np.diff(m.y_values).mean()
    dense = []
    for c in curves.curves:
        if c.kind != "fold":
            continue
        p = np.column_stack([(c.q[:, 0] - m.x_values[0]) / dx, (c.q[:, 1] - m.y_values[0]) / dy])
        for a, b in zip(p[:-1], p[1:]):
            k = int(np.ceil(np.linalg.norm(b - a) * 10)) + 1
            dense.append(a + np.linspace(0, 1, k)[:, None] * (b - a))
    ii, jj = np.nonzero(m.count[:, 1:] != m.count[:, :-1])
    mids = [(j + 0.5, i) for i, j in zip(ii, jj)]
    ii, jj = np.nonzero(m.count[1:, :] != m.count[:-1, :])
    mids += [(j, i + 0.5) for i, j in zip(ii, jj)]
    dist, _ = cKDTree(np.concatenate(dense)).query(np.array(mids, float))
    return len(mids), float(dist.max())


def main() -> None:
    from pendres import curves as C
    from pendres import sweeps as sw
    from pendres.config import load_scene

    sc = load_scene(FIG6)
    params, coef = sc.params, sc.coefficients

    def curves():
        return C.find_curves(params, coef, "sigma2", BOX[0], "c2", BOX[1])

    def count_map():
        return sw.count_map(params, coef, "sigma2", np.linspace(*BOX[0], 400), "c2", np.linspace(*BOX[1], 400))

    sw.count_map(params, coef, "sigma2", np.linspace(*BOX[0], 5), "c2", np.linspace(*BOX[1], 5))   # warm-up
    result = curves()
    t_curves = benchlib.best_of(curves, repeat=3)
    t_map = benchlib.best_of(count_map, repeat=1)
    m = count_map()
    n_changes, worst = _worst_cell_distance(result, m)

    def paper():        # the printed coefficients: 3 fold curves, 2 Hopf curves, CP, BT, ZH points
        return C.find_curves(params, "paper", "sigma2", BOX[0], "c2", BOX[1])

    rich = paper()
    t_paper = benchlib.best_of(paper, repeat=1)
    load = os.getloadavg()[0]

    def found(res):
        kinds = ", ".join(f"{sum(c.kind == k for c in res.curves)} {k}" for k in C.CURVE_KINDS)
        labels = [p.label for p in res.points]
        pts = ", ".join(f"{labels.count(k)} {k}" for k in dict.fromkeys(labels)) or "none"
        return f"{kinds} curve(s) ({sum(len(c.q) for c in res.curves)} points); special points: {pts}"

    body = f"""## curves

`python scripts/bench_curves.py`: the Fig. 6 scene (`configs/fig6.yaml`), box sigma2 in
[-0.1, 0] x c2 in [0.0005, 0.03]; every time is the best of the runs made, all in the same
process (load average {load:.1f} during the run: the ratios, not the seconds, carry over).

| computation | time | ratio |
|---|---|---|
| all fold and Hopf curves with their special points (`pendres.curves.find_curves`), derived coefficients | {t_curves:.3f} s | 1 |
| 400 x 400 count map of the same box (`pendres.sweeps.count_map`), derived coefficients | {t_map:.3f} s | {t_map / t_curves:.1f} |
| all curves and special points, printed coefficients (`coefficients: paper`, up to 7 states) | {t_paper:.3f} s | {t_paper / t_curves:.1f} |

Derived coefficients: {found(result)}; the cusp at (sigma2, c2) =
({result.points[0].q[0]:.8g}, {result.points[0].q[1]:.8g}). Every one of the {n_changes} count
changes between neighbouring cells of the 400 x 400 map lies within {worst:.2f} cells of a
continued fold curve. Printed coefficients: {found(rich)}; in a profile about half of that
time goes to the test functions along the curves (a quarter to the first Lyapunov coefficient
of the generalised-Hopf test) and to locating the special points.
"""
    benchlib.write_section("curves", body)


if __name__ == "__main__":
    main()
