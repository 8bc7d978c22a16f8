"""Accuracy of the polynomial route of `steady.solve` over the documented parameter range,
and the cost of certifying the number of states.

Reference: the exact polynomial p(Y) built in rational arithmetic from the same double
parameters, its real roots in [0, Y_CEILING] counted by a Sturm sequence and located by
arb's certified isolation (`pendres.certify`, python-flint) -- independent of the
floating-point expansion, companion eigenvalues and polishing being measured.

    python scripts/bench_roots.py          # writes the "roots" section of docs/benchmarks.md
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

from pendres import certify, limits  # noqa: E402
from pendres.models.primary import flow as slowflow  # noqa: E402
from pendres.models.primary import steady  # noqa: E402
from pendres.config import load_scene  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
N = int(sys.argv[1]) if len(sys.argv) > 1 else 1500
KEYS = ("c1", "c2", "sigma1", "sigma2", "F1", "F2", "alpha", "beta", "gamma")


def loguniform(rng, lo, hi, n):
    return np.exp(rng.uniform(np.log(lo), np.log(hi), n))


def regimes(rng):
    """name -> SlowFlow over N points."""
    fig3 = load_scene(ROOT / "configs" / "fig3.yaml", ["coefficients=paper"]).params
    out = {}
    out["ordinary: Fig. 3, sigma1 in [-0.03, 0.03], sigma2 in [-0.06, 0.03]"] = slowflow.SlowFlow.from_params(
        fig3, "paper", sigma1=rng.uniform(-0.03, 0.03, N), sigma2=rng.uniform(-0.06, 0.03, N))
    out["clustered: as ordinary with c1, c2 in [1e-9, 1e-5] (roots crowd at nu1 = 0)"] = (
        slowflow.SlowFlow.from_params(fig3, "paper", sigma1=rng.uniform(-0.03, 0.03, N),
                                      sigma2=rng.uniform(-0.06, 0.03, N),
                                      c1=loguniform(rng, 1e-9, 1e-5, N), c2=loguniform(rng, 1e-9, 1e-5, N)))
    w = loguniform(rng, limits.W_MIN, 1e2, N)
    w = np.where(np.abs(w - 0.5) < 0.06, w + 0.2, w)
    sgn = lambda: np.where(rng.uniform(size=N) < 0.5, -1.0, 1.0)   # noqa: E731
    out["spread: w, c_i, rx, f2, abs(sigma_i) log-uniform over the documented range"] = (
        slowflow.SlowFlow.from_params(
            fig3, "derived", w=w, c1=loguniform(rng, 1e-12, 1e4, N), c2=loguniform(rng, 1e-12, 1e4, N),
            rx=loguniform(rng, 1e-12, 1e4, N), f2=loguniform(rng, 1e-12, 1e4, N),
            sigma1=np.maximum(sgn() * loguniform(rng, 1e-12, 1e3, N), -1.0),
            sigma2=np.maximum(sgn() * loguniform(rng, 1e-12, 1e3, N), -w)))
    return out


def measure(flow):
    flat, _ = steady._flat_flow(flow)
    n = flat.c1.shape[0]
    times, states = {}, {}
    for mode in ("off", "doubtful", "all"):
        steady.CERTIFY = mode
        steady.solve(steady._subset(flat, np.arange(min(n, 50))))   # warm-up
        t0 = time.perf_counter()
        states[mode] = steady.solve(flat)
        times[mode] = (time.perf_counter() - t0) / n
    steady.CERTIFY = "doubtful"
    doubtful = np.zeros(n, bool)
    Y = steady._real_roots(steady._polynomial_flat(flat), flat)
    steady._states_table(flat, Y, doubtful)
    exact_count = np.empty(n, int)
    worst = np.zeros(n)
    merged_count = np.empty(n, int)
    t0 = time.perf_counter()
    for r in range(n):
        p = certify.exact_polynomial(*(float(getattr(flat, k)[r]) for k in KEYS))
        exact_count[r] = certify.count_real_roots(p, steady.Y_CEILING)
    t_count = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for r in range(n):
        p = certify.exact_polynomial(*(float(getattr(flat, k)[r]) for k in KEYS))
        balls = certify.real_root_balls(p, steady.Y_CEILING)
        merged_count[r] = len(steady._merged(balls))
        ex = np.array([float(b.mid()) for b in balls])
        Ys = states["off"].a2[r] ** 2
        Ys = Ys[np.isfinite(Ys) & (Ys <= steady.Y_CEILING)]
        if ex.size and Ys.size:
            err = np.abs(Ys[:, None] - ex[None, :]).min(axis=1) / np.maximum(np.abs(Ys), 1e-300)
            worst[r] = err.max()
    t_roots = (time.perf_counter() - t0) / n

    def mismatch(st):
        numeric = np.sum(np.nan_to_num(st.a2, nan=np.inf) ** 2 <= steady.Y_CEILING, axis=1)
        return int(np.sum(numeric != merged_count))

    return dict(close=int(np.sum(merged_count != exact_count)), n=n, times=times, doubtful=int(doubtful.sum()), t_count=t_count, t_roots=t_roots,
                mismatch={m: mismatch(s) for m, s in states.items()}, worst=worst)


def main():
    rng = np.random.default_rng(1)
    rows = []
    for name, flow in regimes(rng).items():
        m = measure(flow)
        t = m["times"]
        rows.append(
            f"| {name} | {m['n']} | {m['mismatch']['off']} | {np.median(m['worst']):.1e} / "
            f"{np.max(m['worst']):.1e} | {100 * m['doubtful'] / m['n']:.1f} % | {m['mismatch']['doubtful']} | "
            f"{m['mismatch']['all']} | {m['close']} | {t['off'] * 1e6:.0f} us | {t['doubtful'] / t['off']:.2f} | "
            f"{t['all'] / t['off']:.1f} | {m['t_count'] * 1e3:.2f} ms | {m['t_roots'] * 1e3:.2f} ms |")
    body = f"""## roots: accuracy of the polynomial route and the cost of certification (`scripts/bench_roots.py`)

Reference: p(Y) in exact rational arithmetic from the same double parameters; its distinct
real roots in [0, Y_CEILING] counted by a Sturm sequence and located by arb
(`pendres.certify`, python-flint). "Count wrong" compares the number of states with
a2^2 <= Y_CEILING with the number of exact roots once those closer than DEDUPE_RTOL
(1e-7 relative) are merged, the solver's contract (a fold's double root is one state); "relative error" is |Y - Y_exact| / Y over the
states (median of the per-point worst / worst). Times per point of `steady.solve` on the
whole batch; the ratios are against CERTIFY = "off" in the same run.

| regime | points | count wrong, uncertified | relative error of Y (median / max) | rows doubtful | count wrong, CERTIFY = "doubtful" (default) | count wrong, "all" | rows with roots closer than DEDUPE_RTOL | time per point, "off" | "doubtful" / "off" | "all" / "off" | exact count per row | certified roots per row |
| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |
{chr(10).join(rows)}

Doubtful rows (`steady.CERTIFY`): a candidate that failed the residual test, two
candidates merged into one state, an even number of states (p(0) < 0 and a positive
leading coefficient make the number of positive roots odd), or a mode damped below
WEAK_DAMPING_RTOL of the detunings and coefficients. Certifying every row ("all") costs
the exact count on each; "doubtful" keeps ordinary points at the uncertified cost.
"""
    benchlib.write_section("roots", body)


if __name__ == "__main__":
    main()
