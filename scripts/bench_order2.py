"""Benchmark of the second order (``order: 2``) of the primary model: its error against the
exact response, and its cost.

    python scripts/bench_order2.py            # writes the "order2" section of docs/benchmarks.md
    python scripts/bench_order2.py --num 5    # fewer points per figure (quicker, coarser)

Error map: over the ranges of Fig. 4 (sigma1 in [-0.05, 0.15], sigma2 = -0.03) and Fig. 5
(sigma2 in [-0.1, 0.04], sigma1 = -0.005), at ``--num`` equally spaced points each, every
state of the first-order slow flow seeds the exact response of the full equations
(13)-(14) (``pendres.torus.exact_states``: invariant tori by harmonic balance, truncation
tolerance 1e-8, Floquet stability by the Hill method). For every exact state that is
stable, the amplitudes a1, a2 (its components at px and p2) are compared with the
first-order state it came from and with the nearest second-order state; the error of a
state is max(|a1 - a1_exact| / a1_exact, |a2 - a2_exact| / a2_exact). "Inside validity":
exact a1 <= 0.3 and a2 <= 0.5 (``models.base.VALID_MAX``).

Beyond validity (``--beyond``, section "order2-beyond"): the swing alone (rx = 0, so a1 = 0;
f2 = 0.001, c2 = 0.003, w = 0.23) at sigma2 = -gamma a^2 for a = 0.3 .. 1.1, where the stable
state rides the backbone with a2 ~ a: error of a2 at orders 1 and 2 against the exact
periodic response, i.e. how far past a2 = 0.5 each order stays within 2 %.

In a1 (``--a1``, section "order2-a1"): the spring's amplitude raised by the support motion,
rx = 0.001 .. 0.005 at sigma1 = -0.005 and sigma2 = -0.1, +0.04 (Fig. 5's ends, where the
swing is small), stable exact states against the nearest state of each order: how far in
a1 the second order stays within 2 %, and how the error scales with the forcing (the
residual error of order k should grow like the next power of the amplitudes).

Cost: steady states of the Fig. 5 sweep grid (2001 values of sigma2), order 2 against
order 1, best of three, same run.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

from pendres import models  # noqa: E402
from pendres.models.base import VALID_MAX  # noqa: E402
from pendres.params import Params  # noqa: E402
from pendres.torus.exact import exact_states  # noqa: E402

BASE = dict(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002)
FIGS = {"Fig. 4": ("sigma1", (-0.05, 0.15), {"sigma2": -0.03}),
        "Fig. 5": ("sigma2", (-0.1, 0.04), {"sigma1": -0.005})}


def params_at(fixed, name, value):
    d = dict(BASE, **fixed)
    d[name] = value
    return Params(w=d["w"], f2=d["f2"], c1=d["c1"], c2=d["c2"], rx=d["rx"],
                  px=1.0 + d["sigma1"], p2=d["w"] + d["sigma2"])


def error(a1, a2, e1, e2):
    return max(abs(a1 - e1) / e1, abs(a2 - e2) / e2)


def error_map(num: int):
    m1, m2 = models.get("primary", 1), models.get("primary", 2)
    rows = []
    for fig, (name, (lo, hi), fixed) in FIGS.items():
        for value in np.linspace(lo, hi, num):
            p = params_at(fixed, name, float(value))
            s1 = m1.solve(m1.flow(p, "derived"))
            s2 = m2.solve(m2.flow(p, "derived"))
            ex = exact_states(p, "primary", s1, "derived")
            n2 = int(s2.count)
            for r in ex.rows():
                if not r.get("stable", False) or r["a1"] <= 0 or r["a2"] <= 0:
                    continue
                e1, e2 = r["a1"], r["a2"]
                err1 = (error(r["slow_a1"], r["slow_a2"], e1, e2) if r["source"] >= 0 else math.nan)
                if n2:
                    d = [error(s2.a1[k], s2.a2[k], e1, e2) for k in range(n2)]
                    k = int(np.argmin(d))
                    err2, spur = d[k], bool(s2.spurious[k])
                else:
                    err2, spur = math.nan, False
                rows.append(dict(fig=fig, name=name, value=float(value), a1=e1, a2=e2,
                                 err1=err1, err2=err2, spurious=spur,
                                 valid=e1 <= VALID_MAX["a1"] and e2 <= VALID_MAX["a2"]))
            print(f"{fig} {name} = {value:+.4f}: {len(ex.tori)} exact states", flush=True)
    return rows


def cost():
    p = params_at({"sigma1": -0.005}, "sigma2", -0.03)
    grid = np.linspace(-0.1, 0.04, 2001)
    out = {}
    for order in (1, 2):
        m = models.get("primary", order)
        fl = m.flow(p, "derived", sigma2=grid)
        m.solve(fl)   # compile
        t = benchlib.best_of(lambda: m.solve(fl), 3)
        out[order] = (t, int(m.solve(fl).count.sum()))
    return out


def held(rows, amplitude, key, tol=0.02):
    """(largest amplitude up to which every row is within ``tol``, the first one beyond it or
    None): a row within tol past a failing one (a chance crossing of the exact value by a
    state the guard flags) does not extend the range."""
    rs = sorted(rows, key=lambda r: r[amplitude])
    ok, bad = math.nan, None
    for r in rs:
        if not r[key] <= tol:
            bad = r[amplitude]
            break
        ok = r[amplitude]
    return ok, bad


def scan_beyond():
    from pendres.models.primary.coefficients import DERIVED
    m1, m2 = models.get("primary", 1), models.get("primary", 2)
    w = 0.23
    gamma = float(DERIVED(w)[2])
    rows = []
    for a in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1):
        s2 = -gamma * a * a
        p = Params(w=w, f2=0.001, c1=0.002, c2=0.003, rx=0.0, px=1.0, p2=w + s2)
        st1 = m1.solve(m1.flow(p, "derived"))
        st2 = m2.solve(m2.flow(p, "derived"))
        ex = exact_states(p, "primary", st1, "derived")
        for r in ex.rows():
            if not r.get("stable", False) or r["a2"] < 0.2:
                continue
            e = r["a2"]
            n1, n2 = int(st1.count), int(st2.count)
            err1 = min(abs(st1.a2[k] - e) / e for k in range(n1)) if n1 else math.nan
            d = [abs(st2.a2[k] - e) / e for k in range(n2)]
            k = int(np.argmin(d)) if d else -1
            rows.append(dict(sigma2=s2, a2=e, err1=err1, err2=d[k] if d else math.nan,
                             spurious=bool(st2.spurious[k]) if d else False,
                             corr=float(st2.correction[k]) if d else math.nan))
        print(f"beyond: a = {a}: {len(ex.tori)} exact states", flush=True)
    lines = ["## order2-beyond: how far past a2 = 0.5 each order holds (`python scripts/bench_order2.py --beyond`)", "",
             "The swing alone (rx = 0, a1 = 0; w = 0.23, f2 = 0.001, c2 = 0.003) at sigma2 = -gamma a^2, "
             "stable states of large swing against the exact periodic response (`pendres.torus`, "
             "Floquet-stable); relative error of a2.", "",
             "| sigma2 | exact a2 | order 1 | order 2 | order-2 correction ratio | flagged |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['sigma2']:+.5f} | {r['a2']:.4f} | {100 * r['err1']:.2f} % | {100 * r['err2']:.2f} % | "
                     f"{r['corr']:.3f} | {'yes' if r['spurious'] else 'no'} |")
    for key, name in (("err1", "order 1"), ("err2", "order 2")):
        ok, bad = held(rows, "a2", key)
        lines.append("")
        lines.append(f"{name}: within 2 % up to exact a2 = {ok:.3g} rad"
                     + (f" (first beyond 2 %: a2 = {bad:.3g})" if bad else ""))
    benchlib.write_section("order2-beyond", "\n".join(x for x in lines))
    return 0


#: The a1 scan: forcing levels and the two values of sigma2 (sigma1 = -0.005).
A1_RX = (0.001, 0.002, 0.003, 0.004, 0.005)
A1_SIGMA2 = (-0.1, 0.04)


def scan_a1():
    m1, m2 = models.get("primary", 1), models.get("primary", 2)
    rows = []
    for s2v in A1_SIGMA2:
        for rx in A1_RX:
            p = Params(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=rx, px=0.995, p2=0.23 + s2v)
            st1 = m1.solve(m1.flow(p, "derived"))
            st2 = m2.solve(m2.flow(p, "derived"))
            ex = exact_states(p, "primary", st1, "derived")
            for r in ex.rows():
                if not r.get("stable", False) or r["a1"] <= 0 or r["a2"] <= 0 or r["a2"] > 0.5:
                    continue
                e1, e2 = r["a1"], r["a2"]
                row = dict(sigma2=s2v, rx=rx, a1=e1, a2=e2)
                for order, st in ((1, st1), (2, st2)):
                    n = int(st.count)
                    d = [error(st.a1[k], st.a2[k], e1, e2) for k in range(n)]
                    k = int(np.argmin(d))
                    row[f"d1_{order}"] = abs(st.a1[k] - e1) / e1
                    row[f"d2_{order}"] = abs(st.a2[k] - e2) / e2
                    row[f"err{order}"] = d[k]
                    if order == 2:
                        row["corr"], row["spurious"] = float(st.correction[k]), bool(st.spurious[k])
                rows.append(row)
            print(f"a1 scan: sigma2 = {s2v}, rx = {rx}: {len(ex.tori)} exact states", flush=True)
    lines = ["## order2-a1: how far in a1 each order holds (`python scripts/bench_order2.py --a1`)", "",
             "The spring's amplitude raised by the support motion rx at sigma1 = -0.005 (w = 0.23, "
             "f2 = 0.001, c1 = 0.002, c2 = 0.003), at Fig. 5's ends sigma2 = -0.1 and +0.04 (small "
             "swing); stable exact states (`pendres.torus`, Floquet-stable, a2 <= 0.5) against the "
             "nearest state of each order; relative errors of a1 and a2, and their maximum.", "",
             "| sigma2 | rx | exact a1 | exact a2 | order 1: a1, a2 | order 1 | order 2: a1, a2 | order 2 "
             "| correction ratio | flagged |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['sigma2']:+.2f} | {r['rx']:.3f} | {r['a1']:.4f} | {r['a2']:.4f} | "
                     f"{100 * r['d1_1']:.2f} %, {100 * r['d2_1']:.2f} % | {100 * r['err1']:.2f} % | "
                     f"{100 * r['d1_2']:.2f} %, {100 * r['d2_2']:.2f} % | {100 * r['err2']:.2f} % | "
                     f"{r['corr']:.3f} | {'yes' if r['spurious'] else 'no'} |")
    lines.append("")
    for s2v in A1_SIGMA2:
        rs = [r for r in rows if r["sigma2"] == s2v]
        for key, name in (("err1", "order 1"), ("err2", "order 2")):
            ok, bad = held(rs, "a1", key)
            lines.append(f"sigma2 = {s2v:+.2f}, {name}: within 2 % up to exact a1 = {ok:.3g}"
                         + (f" (first beyond 2 %: a1 = {bad:.3g})" if bad else "") + "  ")
        lo = [r for r in rs if r["rx"] == A1_RX[0]]
        hi = [r for r in rs if r["rx"] == A1_RX[1]]
        if lo and hi:
            lines.append(f"sigma2 = {s2v:+.2f}, error at rx = {A1_RX[1]} over rx = {A1_RX[0]} (a1 "
                         f"{hi[0]['a1'] / lo[0]['a1']:.2f} times): order 1 {hi[0]['err1'] / lo[0]['err1']:.2f}, "
                         f"order 2 {hi[0]['err2'] / lo[0]['err2']:.2f}  ")
    # the swing alone off resonance (rx = 0): its linear forced response, at two moments f2
    lines += ["", "The swing alone (rx = 0), its forced response to f2 off resonance: error of a2 "
              "against the exact response, and (sigma2 / 2w)^3, the remainder of a series in the "
              "detuning truncated after its square.", "",
              "| sigma2 | f2 | exact a2 | order 1 | order 2 | (sigma2/2w)^3 |", "|---|---|---|---|---|---|"]
    for s2v, f2 in ((-0.1, 0.001), (-0.1, 0.0005), (-0.05, 0.001)):
        p = Params(w=0.23, f2=f2, c1=0.002, c2=0.003, rx=0.0, px=0.995, p2=0.23 + s2v)
        st1, st2 = m1.solve(m1.flow(p, "derived")), m2.solve(m2.flow(p, "derived"))
        for r in exact_states(p, "primary", st1, "derived").rows():
            if not r.get("stable", False) or not 0 < r["a2"] <= 0.5:
                continue
            e = r["a2"]
            d1 = min(abs(st1.a2[k] - e) / e for k in range(int(st1.count)))
            d2 = min(abs(st2.a2[k] - e) / e for k in range(int(st2.count)))
            lines.append(f"| {s2v:+.2f} | {f2:g} | {e:.5f} | {100 * d1:.3f} % | {100 * d2:.3f} % | "
                         f"{100 * abs(s2v / (2 * 0.23)) ** 3:.3f} % |")
    benchlib.write_section("order2-a1", "\n".join(lines))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num", type=int, default=9, help="points per figure (default 9)")
    ap.add_argument("--beyond", action="store_true", help="only the beyond-validity scan")
    ap.add_argument("--a1", action="store_true", help="only the scan in a1 (the forcing rx)")
    args = ap.parse_args(argv)
    if args.beyond:
        return scan_beyond()
    if args.a1:
        return scan_a1()
    t0 = time.perf_counter()
    rows = error_map(args.num)
    c = cost()
    command = "python scripts/bench_order2.py" + (f" --num {args.num}" if args.num != 9 else "")
    lines = [f"## order2: the second order against the exact response (`{command}`)", "",
             "Stable exact states (tori of (13)-(14), `pendres.torus`, Floquet-stable) over the ranges "
             f"of Figs. 4 and 5 ({args.num} points each, w = 0.23, f2 = 0.001, c1 = 0.002, c2 = 0.003, "
             "rx = 0.002); error = max over a1, a2 of the relative difference to the slow flow's "
             "state (order 1: the state that seeded the torus; order 2: the nearest continued state).",
             "", "| figure | parameter | exact a1 | exact a2 | inside validity | order 1 | order 2 | order-2 root flagged |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['fig']} | {r['name']} = {r['value']:+.4f} | {r['a1']:.4g} | {r['a2']:.4g} | "
                     f"{'yes' if r['valid'] else 'no'} | {100 * r['err1']:.2f} % | {100 * r['err2']:.2f} % | "
                     f"{'yes' if r['spurious'] else 'no'} |")
    inside = [r for r in rows if r["valid"]]
    beyond = [r for r in rows if not r["valid"]]

    def stats(rs, key, tol):
        v = np.array([r[key] for r in rs], float)
        v = v[np.isfinite(v)]
        return (f"{(v <= tol).sum()} of {v.size} within {100 * tol:g} %, worst {100 * v.max():.2f} %"
                if v.size else "none")
    lines += ["", f"Inside validity ({len(inside)} stable states): order 1 {stats(inside, 'err1', 0.01)}; "
              f"order 2 {stats(inside, 'err2', 0.01)}.",
              f"Beyond validity ({len(beyond)} stable states): order 1 {stats(beyond, 'err1', 0.02)}; "
              f"order 2 {stats(beyond, 'err2', 0.02)}."]
    if beyond:
        ok = [r for r in beyond if r["err2"] <= 0.02]
        if ok:
            lines.append(f"Largest exact a2 with order 2 within 2 %: {max(r['a2'] for r in ok):.3g} rad; "
                         f"largest a1: {max(r['a1'] for r in ok):.3g}.")
    (t1, n1), (t2, n2) = c[1], c[2]
    lines += ["", f"Cost (the 2001 values of Fig. 5's sweep, one solve each, best of 3): order 1 "
              f"{n1 / t1:,.0f} states/s ({n1} states in {t1:.3f} s), order 2 {n2 / t2:,.0f} states/s "
              f"({n2} states in {t2:.3f} s): order 2 is {t2 / t1:.0f} times slower (the complete "
              "first-order solve plus the homotopy's Newton steps).",
              f"Whole run: {time.perf_counter() - t0:.0f} s."]
    benchlib.write_section("order2", "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
