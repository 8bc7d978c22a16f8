"""Benchmark of the internal-1:2 model's steady states (models/internal12/): every state
with stability, one point and vectorised over 10,000 points, against the primary model's
`steady.solve` and a many-start scipy fsolve timed in the same run.

    python scripts/bench_internal12.py      # writes the "internal12" section of docs/benchmarks.md

Targets (issue): under 1 ms per point with stability; 10,000 points under 1 s.
"""

from __future__ import annotations

import sys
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
"""
    benchlib.write_section("internal12", body)


if __name__ == "__main__":
    main()
