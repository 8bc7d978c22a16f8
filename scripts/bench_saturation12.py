"""The saturated spring amplitude of the internal resonance 1 = 2w: first order, second order,
full equations (docs/benchmarks.md, "internal12 at second order").

Case: w = 0.49, px = 1, c1 = c2 = 0.004, f2 = 0, rx = 0.0005 .. 0.004 (above the swing's
threshold, rx ~ 1.1e-4: the spring's amplitude a1 saturates while the swing's grows).

* Full equations (13)-(14), right-hand side written here (independent of pendres.ode),
  scipy DOP853 rtol 1e-11, atol 1e-13, from z = 0, phi = 0.01 at rest, in segments of
  10000 (20 damping times 2/c) until a1, a2 change by less than 1e-9 from one segment's end
  to the next's (the approach to the saturated state is slow near rx = 0.004: 1e-5 over the
  segment ending at t = 40000); a1, a2 are the Fourier amplitudes of z at px and of phi at
  px/2 over the last 20 whole periods 4 pi/px (256 samples per period of the dense output,
  exact for the harmonics of px/2).
* First order: the stable state of ``pendres.models.internal12`` (complete solver).
* Second order: the stable state of ``pendres.models.internal12.steady2`` (seeded from
  the first order, Newton on the second-order equations).

* Cost: steady states with stability per second, first order (complete solver) against
  second order (continuation + scan), one point and a sweep of 2001 points in sigma1, same
  run (``--cost``; ``--rx ''`` skips the full equations).

* Another case (``--case w,c1,c2``): how far in a2 the second order holds; with
  c1 = c2 = 0.02, w = 0.48 the saturated state stays stable to a2 ~ 0.45 (the segments of
  the full-ODE runs scale with the damping, 40 / min(c1, c2)). A row whose full equations do
  not settle, or where an order has no stable state with the swing excited, says so.

    python scripts/bench_saturation12.py [--rx 0.001,0.002,0.004] [--cost] [--case 0.48,0.02,0.02]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from pendres.models.internal12 import flow as flow1
from pendres.models.internal12 import flow2
from pendres.models.internal12 import steady as steady1
from pendres.models.internal12 import steady2
from pendres.params import Params

BASE = dict(w=0.49, px=1.0, c1=0.004, c2=0.004)
SEGMENT = 10000.0     # 20 damping times 2/c (scaled with the damping: ``--c``)
T_MAX = 200000.0      # 20 segments
SETTLED = 1e-9        # absolute change of a1, a2 over one segment
PERIODS = 20


def full_rhs(w, px, rx, c1, c2):
    """(13)-(14) with f1 = f2 = ry = 0, solved for z'' and phi''."""
    def rhs(t, y):
        z, zd, ph, phd = y
        L = 1.0 + z
        cp = np.cos(px * t)
        zdd = (-c1 * zd + L * phd ** 2 - z - w ** 2 * (1 - np.cos(ph))
               + rx * px ** 2 * cp * np.cos(ph))
        phdd = (-(c2 + 2 * L * zd) * phd - w ** 2 * np.sin(ph) * L
                - rx * px ** 2 * L * cp * np.sin(ph)) / L ** 2
        return [zd, zdd, phd, phdd]
    return rhs


def fourier_amplitudes(sol, px, t_end, periods=PERIODS):
    """|2 mean(z e^{-i px t})|, |2 mean(phi e^{-i px t/2})| over whole periods 4 pi / px."""
    T = 4 * np.pi / px
    t = t_end - periods * T + np.arange(periods * 256) * (T / 256)
    y = sol.sol(t)
    return (2 * abs(np.mean(y[0] * np.exp(-1j * px * t))),
            2 * abs(np.mean(y[2] * np.exp(-0.5j * px * t))))


def full_equations(rx):
    """Settled a1, a2 of the full equations, the time it took and the change of the
    amplitudes over the last SEGMENT (integrated in segments of SEGMENT until that change
    is below SETTLED, at most T_MAX)."""
    P = dict(BASE, rx=rx)
    rhs = full_rhs(P["w"], P["px"], rx, P["c1"], P["c2"])
    segment = 40.0 / min(P["c1"], P["c2"])
    t_max = 20 * segment
    y, t, prev = [0.0, 0.0, 0.01, 0.0], 0.0, None
    while True:
        sol = solve_ivp(rhs, (t, t + segment), y, method="DOP853", rtol=1e-11, atol=1e-13,
                        dense_output=True)
        if sol.status != 0:
            raise RuntimeError(sol.message)
        t, y = sol.t[-1], sol.y[:, -1]
        amps = fourier_amplitudes(sol, P["px"], t)
        if prev is not None:
            drift = max(abs(a - b) for a, b in zip(amps, prev))
            if drift <= SETTLED or t >= t_max:
                return amps, t, drift
        prev = amps


def stable_state(st):
    """(a1, a2, slot) of the one stable state with the swing excited (a2 > 0), or None."""
    k = np.nonzero(np.asarray(st.stable) & (np.nan_to_num(np.asarray(st.a2, float)) > 0))[0]
    if len(k) != 1:
        return None
    return float(st.a1[k[0]]), float(st.a2[k[0]]), int(k[0])


def _best(f, repeat):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def cost():
    """Time per point of the two solvers, one point and vectorised (best of a few)."""
    P = Params(**BASE, rx=0.002)
    sig = np.linspace(-0.05, 0.05, 2001)
    f1, f2 = flow1.from_params(P), flow2.from_params(P)
    s1, s2 = flow1.from_params(P, sigma1=sig), flow2.from_params(P, sigma1=sig)
    steady1.solve(f1), steady2.solve(f2)                  # compile / load the kernels
    rows = [("order 1, one point", _best(lambda: steady1.solve(f1), 20), 1),
            ("order 2, one point", _best(lambda: steady2.solve(f2), 5), 1),
            ("order 1, 2001 points", _best(lambda: steady1.solve(s1), 3), len(sig)),
            ("order 2, 2001 points", _best(lambda: steady2.solve(s2), 1), len(sig))]
    print(f"cost (load average {os.getloadavg()[0]:.1f}):")
    for what, t, n in rows:
        print(f"  {what:22s} {1e3 * t:9.1f} ms  {1e6 * t / n:9.0f} us/point  {n / t:9.0f} points/s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rx", default="0.0005,0.001,0.002,0.004")
    ap.add_argument("--cost", action="store_true")
    ap.add_argument("--case", default="",
                    help="w,c1,c2 of another case (default 0.49,0.004,0.004); the full equations' "
                         "segments scale as 40 / min(c1, c2)")
    args = ap.parse_args(argv)
    if args.case:
        w, c1, c2 = (float(x) for x in args.case.split(","))
        BASE.update(w=w, c1=c1, c2=c2)
    if args.cost:
        cost()
    print(f"case {BASE}, f2 = 0")
    print(f"{'rx':>7} {'a1 full':>9} {'a1 ord1':>9} {'err1':>7} {'a1 ord2':>9} {'err2':>7}"
          f" {'a2 full':>8} {'err1':>7} {'err2':>7} {'2nd/1st':>7} {'t end':>7} {'change':>8} {'s':>5}")
    for rx in (float(x) for x in args.rx.split(",") if x):
        P = Params(**BASE, rx=rx)
        t0 = time.perf_counter()
        (A1, A2), t_end, drift = full_equations(rx)
        dt = time.perf_counter() - t0
        s1 = stable_state(steady1.solve(flow1.from_params(P)))
        fl2 = flow2.from_params(P)
        st2 = steady2.solve(fl2)
        s2 = stable_state(st2)
        settled = "" if drift <= SETTLED else "  (not settled by the time cap)"
        if s1 is None or s2 is None:
            print(f"{rx:7.4f} {A1:9.6f} {A2:8.5f} stable coupled state at order 1: {s1 is not None},"
                  f" order 2: {s2 is not None}; t {t_end:.0f}, change {drift:.1e}{settled}", flush=True)
            continue
        (a1_1, a2_1, _), (a1_2, a2_2, k) = s1, s2
        ratio = float(st2.correction[k])
        print(f"{rx:7.4f} {A1:9.6f} {a1_1:9.6f} {100 * (a1_1 / A1 - 1):+6.2f}% {a1_2:9.6f}"
              f" {100 * (a1_2 / A1 - 1):+6.2f}% {A2:8.5f} {100 * (a2_1 / A2 - 1):+6.2f}%"
              f" {100 * (a2_2 / A2 - 1):+6.2f}% {ratio:7.3f} {t_end:7.0f} {drift:8.1e} {dt:5.0f}"
              f"{settled}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
