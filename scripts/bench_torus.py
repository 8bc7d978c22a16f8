"""The exact response (invariant tori by harmonic balance) against the full equations.

    python scripts/bench_torus.py            # writes the "torus" section of docs/benchmarks.md
    python scripts/bench_torus.py --quick    # fewer points, shorter runs (a smoke test)
    python scripts/bench_torus.py --speed    # only the speed subsection (the others' text kept)
    python scripts/bench_torus.py --gaps     # only the subsection on where the branches give no
                                             # stable state (the others' text kept)
    python scripts/bench_torus.py --speed --against DIR   # and the exact branches of another
                                             # checkout (e.g. a git worktree of main), paired

Measured, each against an independent reference timed or computed in the same run:

* states: every stable exact state of the Fig. 4 and Fig. 5 scenes at a few values of the
  swept detuning (the exact branches of ``pendres.torus.branch.exact_branches``, each
  torus re-solved at the value, stability by ``pendres.torus.stability.floquet``) against
  a run of the full equations (13)-(14) started on the torus (the compiled DOP853 core,
  rtol 1e-11), integrated ``SETTLE`` and then fitted over ``WINDOW`` (amplitudes at px
  and p2 by least squares on the torus's box, ``pendres.torus.sampled``; extrema of z and
  phi from the run's own extremum search): relative differences, and the slow flow's
  nearest stable state beside them;
* the Fig. 5 large branch below sigma2 = -0.04, each state checked the same way, and its
  distance to the slow flow's large state;
* spectral convergence: the amplitude and the grid values on a fixed box H against the
  torus on the largest box, for one small and one large state;
* Lyapunov exponents (``stability.lyapunov``) and the decay rate of a perturbation along
  the leading Hill mode measured from a scipy DOP853 run (rtol 1e-10), against the Hill
  exponents;
* gaps: where the exact branches give no stable state (past Fig. 4's period doublings, at
  the branches' ends), the full equations probed (``pendres.torus.beyond``: section fits
  and the largest Lyapunov exponent), the period-doubled tori by harmonic balance on
  (px/2, p2) against full-ODE runs started on them;
* speed: the exact branches of Fig. 4 over the scene's whole sigma1 range (every branch),
  and the Hill stability of every point of them, against the slow-flow sweep of the same
  range (``sweeps.sweep_scene``), timed in the same run.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# One BLAS thread unless the caller says otherwise (before numpy loads it): the dense
# factorisations of the harmonic balance are a few hundred unknowns, where OpenBLAS's
# threads gain little on an idle machine and lose up to 20x on a shared one (threads
# spinning against other processes); the slow-flow baseline runs under the same setting.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import benchlib  # noqa: E402

from pendres import models  # noqa: E402
from pendres.config import load_scene  # noqa: E402
from pendres.ode import Integrator  # noqa: E402
from pendres.torus import Torus, sampled  # noqa: E402
from pendres.torus import stability as S  # noqa: E402

ROOT = HERE.parent
#: (scene, swept parameter, values at which the stable exact states are checked)
POINTS = [("fig4", "sigma1", (-0.005, 0.03, 0.09)),
          ("fig5", "sigma2", (-0.05, -0.03, -0.01))]
#: The Fig. 5 large branch below sigma2 = -0.04.
LARGE5 = (-0.042, -0.05, -0.06, -0.07, -0.08)
#: Full-ODE run started on a torus: integrated SETTLE, then fitted over WINDOW.
SETTLE, WINDOW, DT = 4000.0, 4000.0, 0.25
#: Length of the Lyapunov runs: the two pairs of the large state differ by ~1.3e-4 in real
#: part, so the columns align over a few 1 / 1.3e-4 ~ 1e4 before the fitted second half.
LYAPUNOV_T = 120000.0
RTOL = 1e-11


def run_on(torus, settle=SETTLE, window=WINDOW):
    """The full equations started on ``torus`` at t = 0: (fitted torus over the window,
    extrema {z_min, z_max, phi_min, phi_max} seen in the window, final status)."""
    p = torus.params
    tt = np.arange(settle, settle + window, DT)
    run = Integrator(p, torus.state([0.0])[:, 0], 0.0, tt[-1], rtol=RTOL, atol=1e-13,
                     extrema=(True, True), extrema_buffer=1 << 15)
    Y, done = np.empty((tt.size, 4)), 0
    ext = [[], []]
    while not run.done:
        s, e = run.run(tt[done:])
        Y[done:done + len(s)] = s
        done += len(s)
        for k in range(2):
            keep = e[k][0] >= settle
            ext[k].append(e[k][1][keep])
    if done < tt.size:
        return None, None, run.message()
    vals, _ = sampled.fit(tt, Y[:, [0, 2]].T, torus.omega, torus.shape)
    fit = Torus(torus.omega, vals, p)
    ez, ep = np.concatenate(ext[0]), np.concatenate(ext[1])
    extrema = {"z_min": ez.min(), "z_max": ez.max(), "phi_min": ep.min(), "phi_max": ep.max()}
    return fit, extrema, run.message()


def describe(torus, fr):
    """Amplitudes of z at px and of phi at p2, extrema (``pendres.torus.features.extrema``)."""
    from pendres.torus.features import extrema
    hx = torus.harmonic(fr.named["px"]) if "px" in fr.named else np.zeros(2)
    h2 = torus.harmonic(fr.named["p2"]) if "p2" in fr.named else np.zeros(2)
    out = {"z_px": abs(hx[0]), "phi_p2": abs(h2[1])}
    out.update(extrema(torus))
    return out


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def at_value(ex, value):
    """Every exact torus of the branches ``ex`` at ``value``: re-solved there from the
    nearest point of each segment that brackets it."""
    from pendres.torus.exact import same_torus
    from pendres.torus.pendulum import frame
    from pendres.torus.solve import TorusError, solve_torus
    out = []
    for b in ex.branches:
        v = np.asarray(b.values)
        for i in range(len(v) - 1):
            if not (min(v[i], v[i + 1]) <= value <= max(v[i], v[i + 1])):
                continue
            j = i if abs(v[i] - value) <= abs(v[i + 1] - value) else i + 1
            seed = b.tori[j]
            params = seed.params.replace(**{ex.parameter: value})
            omega = frame(params, ex.model, varying=(ex.parameter,)).omega(params)
            try:
                tor = solve_torus(params, Torus(omega, seed.values, params), ex.model,
                                  varying=(ex.parameter,))
            except TorusError:
                continue
            if not any(same_torus(tor, o) for o in out):
                out.append(tor)
    return out


def slow_states(sc, parameter, value):
    model = models.get(sc.model)
    params = sc.params.replace(**{parameter: value})
    st = model.solve(model.flow(params, sc.coefficients))
    return [(float(st.a1[k]), float(st.a2[k])) for k in range(int(st.count)) if st.stable[k]]


def nearest_slow(slow, a2):
    if not slow:
        return (float("nan"), float("nan"))
    return min(slow, key=lambda s: abs(s[1] - a2))


def branches_of(sc, parameter, quick):
    from pendres.torus.branch import exact_branches
    ax = sc.sweep
    return exact_branches(sc.params, parameter, ax.start, ax.stop, sc.model)


def states_section(exs, quick):
    lines = []
    worst = 0.0
    for name, parameter, values in POINTS:
        sc = load_scene(ROOT / "configs" / f"{name}.yaml")
        ex = exs[name]
        for v in values[:2] if quick else values:
            slow = slow_states(sc, parameter, v)
            for tor in at_value(ex, v):
                st = S.floquet(tor)
                if not st.stable:
                    continue
                d = describe(tor, ex.frame)
                fit, ext, msg = run_on(tor, *( (1000.0, 1000.0) if quick else ()))
                if fit is None:
                    lines.append(f"| {name}, {parameter} = {v:g} | — | {d['z_px']:.5f} | "
                                 f"{d['phi_p2']:.5f} | run failed: {msg} |")
                    continue
                o = describe(fit, ex.frame)
                o.update(ext)
                diffs = {k: rel(o[k], d[k]) for k in ("z_px", "phi_p2", "z_max", "z_min",
                                                      "phi_max", "phi_min")}
                worst = max(worst, max(diffs.values()))
                a1s, a2s = nearest_slow(slow, d["phi_p2"])
                lines.append(
                    f"| {name}, {parameter} = {v:g} | {a1s:.5f}, {a2s:.5f} | "
                    f"{d['z_px']:.5f}, {d['phi_p2']:.5f} | {o['z_px']:.5f}, {o['phi_p2']:.5f} | "
                    f"{d['z_min']:.5f}…{d['z_max']:.5f} | {d['phi_min']:.4f}…{d['phi_max']:.4f} | "
                    f"{st.leading:.3e} | {100 * max(diffs.values()):.4f} % |")
    head = ("| point | slow flow a1, a2 | exact: z at px, phi at p2 | full ODE: z at px, phi at p2 "
            "| exact z min…max | exact phi min…max | leading exponent | largest difference |\n"
            "|---|---|---|---|---|---|---|---|\n")
    return head + "\n".join(lines), worst


def large5_section(ex, quick=False):
    sc = load_scene(ROOT / "configs" / "fig5.yaml")
    lines = []
    for v in LARGE5[:2] if quick else LARGE5:
        slow = slow_states(sc, "sigma2", v)
        big = [s for s in slow if s[1] > 0.5]
        for tor in at_value(ex, v):
            d = describe(tor, ex.frame)
            if d["phi_p2"] < 0.5:
                continue
            st = S.floquet(tor)
            fit, ext, msg = run_on(tor, *((1000.0, 1000.0) if quick else ()))
            if fit is None:
                check = f"run failed: {msg}"
            else:
                o = describe(fit, ex.frame)
                o.update(ext)
                diff = max(rel(o[k], d[k]) for k in ("z_px", "phi_p2", "z_max", "phi_max"))
                check = (f"stays: {o['z_px']:.5f}, {o['phi_p2']:.5f} ({100 * diff:.4f} %)"
                         if diff < 1e-3 else f"leaves: {o['z_px']:.5f}, {o['phi_p2']:.5f}")
            a1s, a2s = nearest_slow(big, d["phi_p2"])
            away = (f"{100 * rel(d['phi_p2'], a2s):.1f} %" if np.isfinite(a2s) else "no large state")
            lines.append(f"| {v:g} | {d['z_px']:.5f}, {d['phi_p2']:.5f} | {d['phi_max']:.4f} | "
                         f"{'stable' if st.stable else 'unstable'} ({st.leading:.2e}) | {check} | "
                         f"{a1s:.5f}, {a2s:.5f} | {away} |")
    head = ("| sigma2 | exact: z at px, phi at p2 | max phi | Hill | full ODE started on the torus "
            "| slow flow large state a1, a2 | phi at p2: exact vs slow |\n"
            "|---|---|---|---|---|---|---|\n")
    return head + "\n".join(lines)


def convergence_section(exs):
    from pendres.torus import hb
    from pendres.torus.solve import Problem, newton, _shape3
    sc = load_scene(ROOT / "configs" / "fig4.yaml")
    ex = exs["fig4"]
    tori = at_value(ex, -0.005)
    small = min(tori, key=lambda t: describe(t, ex.frame)["phi_p2"])
    large = max(tori, key=lambda t: describe(t, ex.frame)["phi_p2"])
    lines = []
    for label, tor in (("small", small), ("large", large)):
        ref_shape = tuple(2 * n - 1 for n in tor.shape)       # about twice the converged box
        pr = Problem(tor.params, sc.model)
        X = hb.resample_grid(_shape3(tor.values), ref_shape)
        Xr, ok, _, _ = newton(pr.system(X.shape), X)
        ref = pr.torus(Xr)
        dref = describe(ref, ex.frame)
        H0 = [(n - 1) // 2 for n in ref_shape]
        for frac in (0.2, 0.3, 0.4, 0.5, 0.6, 0.8):
            H = [max(1, int(round(frac * h))) for h in H0]
            shape = tuple(2 * h + 1 for h in H)
            X = hb.resample_grid(Xr, shape)
            Xh, ok, _, _ = newton(pr.system(X.shape), X)
            t = pr.torus(Xh)
            err = np.max(np.abs(hb.resample_grid(Xh, ref_shape) - Xr)) / np.max(np.abs(Xr))
            d = describe(t, ex.frame)
            lines.append(f"| {label} | ({H[0]}, {H[1]}) | {'yes' if ok else 'no'} | {err:.1e} | "
                         f"{rel(d['z_px'], dref['z_px']):.1e} | {rel(d['phi_p2'], dref['phi_p2']):.1e} |")
    head = ("| state | box (H1, H2) | Newton converged | max grid error / max | z at px | phi at p2 |\n"
            "|---|---|---|---|---|---|\n")
    return head + "\n".join(lines)


def settled_tori(quick):
    """The stable states of the Fig. 3 point (the scene point of Figs. 4 and 5) as tori
    fitted to settled full-ODE runs (no harmonic balance involved): started on the slow
    flow's first-order solution, integrated 20000 (transients ~ exp(-0.001 t)), fitted
    over the next 6000 on the box |k1| <= 5, |k2| <= 10."""
    sc = load_scene(ROOT / "configs" / "fig4.yaml")
    p = sc.params
    model = models.get(sc.model)
    st = model.solve(model.flow(p, sc.coefficients))
    omega = np.array([p.px, p.p2])
    out = []
    for k in range(int(st.count)):
        if not st.stable[k]:
            continue
        y0 = np.array(model.reconstruct(p, st.cartesian[k], 0.0))
        tt = np.arange(20000.0, 26000.0, DT)
        run = Integrator(p, y0, 0.0, tt[-1], rtol=RTOL, atol=1e-13)
        Y, done = np.empty((tt.size, 4)), 0
        while not run.done:
            s_, _ = run.run(tt[done:])
            Y[done:done + len(s_)] = s_
            done += len(s_)
        vals, res = sampled.fit(tt, Y[:, [0, 2]].T, omega, (11, 21))
        out.append((Torus(omega, vals, p), float(np.max(res))))
    return out


def lyapunov_section(quick):
    from scipy.integrate import solve_ivp
    sys.path.insert(0, str(ROOT / "tests"))
    from conftest import full_ode_rhs
    lines = []
    tori = settled_tori(quick)
    warm = tori[0][0]                    # compile (or load) every kernel before timing
    S.floquet(warm), S.floquet(warm, method="map"), S.lyapunov(warm, t_end=200.0)
    for tor, res in tori:
        hill = S.floquet(tor)
        hill_full = S.floquet(tor, grid=None)
        mp = S.floquet(tor, method="map")
        t0 = time.perf_counter()
        ly = S.lyapunov(tor, t_end=LYAPUNOV_T / 10 if quick else LYAPUNOV_T)
        t_ly = time.perf_counter() - t0
        f = full_ode_rhs(tor.params)
        y0 = tor.state([0.0])[:, 0]
        mode = hill.modes[:, 0].real
        dy = 1e-5 * mode / np.linalg.norm(mode)
        T = 1500.0
        t = np.linspace(0.0, T, 3001)
        kw = dict(method="DOP853", rtol=1e-10, atol=1e-14, t_eval=t)
        a = solve_ivp(f, (0, T), y0, **kw).y
        b = solve_ivp(f, (0, T), y0 + dy, **kw).y
        dist = np.linalg.norm(b - a, axis=0)
        keep = t >= 0.2 * T
        rate = np.polyfit(t[keep], np.log(dist[keep]), 1)[0]
        re = np.sort(hill.exponents.real)[::-1]
        rm = np.sort(mp.exponents.real)[::-1]
        rf = np.sort(hill_full.exponents.real)[::-1]
        hx, h2 = tor.harmonic((1, 0)), tor.harmonic((0, 1))
        lines.append(
            f"| {abs(hx[0]):.4f}, {abs(h2[1]):.4f} (fit residual {res:.0e}) | "
            f"{', '.join(f'{x:.6f}' for x in re)} | {np.max(np.abs(rf / re - 1)):.0e} | "
            f"{np.max(np.abs(rm / re - 1)):.0e} | {', '.join(f'{x:.6f}' for x in ly)} | "
            f"{100 * np.max(np.abs(ly / re - 1)):.2f} % | {rate:.6f} | "
            f"{100 * rel(rate, hill.leading):.2f} % | {1e3 * hill.seconds:.0f} ms {hill.grid} / "
            f"{1e3 * hill_full.seconds:.0f} ms {hill_full.grid} / {1e3 * mp.seconds:.0f} ms | "
            f"{t_ly:.1f} s |")
    head = ("| state: z at px, phi at p2 | Hill real parts (automatic grid) | Hill on the full "
            "grid vs automatic | period map vs Hill | Lyapunov exponents | Lyapunov vs Hill | "
            "decay rate of a perturbed run | vs leading | time: Hill auto / Hill full / map | "
            "Lyapunov time |\n|---|---|---|---|---|---|---|---|---|---|\n")
    return head + "\n".join(lines)


def _timed(fn, *args, **kw):
    """(result, wall seconds, CPU seconds of this process)."""
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args, **kw)
    return out, time.perf_counter() - w0, time.process_time() - c0


def speed_section():
    """Fig. 4 over its whole sigma1 range: (exact branches, timings {row: (wall, cpu)}, Hill
    grids {method: sizes}, points). The slow-flow sweep is warmed first (its compiled kernels
    loaded), then timed as the baseline."""
    from pendres.sweeps import sweep
    from pendres.torus.branch import exact_branches, stability_along
    sc = load_scene(ROOT / "configs" / "fig4.yaml")
    ax = sc.sweep
    values = np.linspace(ax.start, ax.stop, ax.num)
    sweep(sc.params, sc.coefficients, ax.parameter, values, model=sc.model, refine=True)  # warm
    t = {}
    _, *t["slow"] = _timed(sweep, sc.params, sc.coefficients, ax.parameter, values, model=sc.model,
                           refine=True)
    ex, *t["exact"] = _timed(exact_branches, sc.params, ax.parameter, ax.start, ax.stop, sc.model,
                             stability=False)
    n = sum(len(b) for b in ex.branches)
    _, *t["table"] = _timed(lambda: [b.table(ex.frame) for b in ex.branches])
    grids = {}
    every = [tor for b in ex.branches for tor in b.tori]
    # the map at every point; the full Hill problem at every 10th (it costs ~10x more)
    for method, tori in (("map", every), ("hill", every[::10])):
        grids[method], *t[method] = _timed(
            lambda tori=tori, method=method: [int(np.prod(S.floquet(tor, method=method).grid))
                                              for tor in tori])
    _, *t["along"] = _timed(lambda: [stability_along(b) for b in ex.branches])
    t["profile"] = exact_profile(sc, ax)
    return ex, t, grids, n


#: The parts of exact_branches' time named in the speed subsection: (label, function).
PARTS = (("new factorisations of the bordered Jacobian (and the Jacobian)", "continuation.py", "_kept_factor"),
         ("chord corrections on the kept factor", "continuation.py", "_chord"),
         ("the tangent's refinement", "continuation.py", "_refined_tangent"),
         ("the start of each segment on a new box (its factorisation counted above too)",
          "continuation.py", "_kept_start"),
         ("the truncation verdict and the grown box at a box change", "solve.py", "judge"),
         ("the truncation checks of every point", "branch.py", "box_check"))


def exact_profile(sc, ax):
    """Where exact_branches' time goes: a second run under cProfile (its own, inflated
    timing is not reported), each part's share of the whole and its number of calls."""
    import cProfile
    import pstats
    from pendres.torus.branch import exact_branches
    prof = cProfile.Profile()
    prof.runcall(exact_branches, sc.params, ax.parameter, ax.start, ax.stop, sc.model,
                 stability=False)
    stats = pstats.Stats(prof).stats
    total = next(v[3] for k, v in stats.items() if k[2] == "exact_branches")
    out = []
    for label, fname, func in PARTS:
        hit = [v for k, v in stats.items() if k[0].endswith(fname) and k[2] == func]
        calls = sum(v[1] for v in hit)
        out.append((label, sum(v[3] for v in hit) / total, calls))
    return out


def speed_text(ex4, t, grids, npts, load0, load1, alone: bool = False, more=()) -> str:
    """The speed subsection (markdown) from :func:`speed_section`'s results; ``more``: the CPU
    times of further runs of this tree's exact branches in the same run (the paired ones), with
    which the target is judged on the median of all."""
    nbr = len(ex4.branches)
    slow, slow_cpu = t["slow"]

    def row(what, key, extra=""):
        wall, cpu = t[key]
        return (f"| {what} | {wall:.2f} s{extra} | {cpu:.2f} s | {wall / slow:.1f} | "
                f"{cpu / slow_cpu:.1f} |\n")

    per = {m: f" ({1e3 * t[m][0] / max(len(g), 1):.0f} ms per point)" for m, g in grids.items()}
    cpu = t["exact"][1]
    boxes = {tuple(tor.info["H"]) for b in ex4.branches for tor in b.tori}
    big = max(((H, int(np.prod([2 * h + 1 for h in H]))) for H in boxes), key=lambda x: x[1])
    big = (", ".join(str(h) for h in big[0]).join("()"), big[1])
    parts = "; ".join(f"{label} {100 * share:.0f} % ({calls} calls)"
                      for label, share, calls in t["profile"])
    return (
        "### Speed: the exact branches of Fig. 4 over the whole sigma1 range\n\n"
        "| what | wall time | CPU time | against the slow-flow sweep: wall | CPU |\n"
        "|---|---|---|---|---|\n"
        + row(f"slow-flow sweep (`sweeps.sweep`, {ex4_num()} values, refined; the baseline)", "slow")
        + row(f"exact branches without stability (`exact_branches(..., stability=False)`: {nbr} "
              f"branches, {npts} points)", "exact")
        + row("the feature table of every point (`ExactBranch.table`: amplitudes, means, extrema; "
              "what the record and the figure read)", "table")
        + "".join(row(f"`floquet(method=\"{m}\")` at {'every' if m == 'map' else 'every 10th'} point "
                      f"({len(g)}; Hill grid: median {int(np.median(g))}, largest {max(g)} points)",
                      m, per[m]) for m, g in grids.items())
        + row(f"`stability_along` of every branch (what `sweep --exact` does: the period map at "
              f"every {STABILITY_EVERY()}th point, at folds and ends, at every point between "
              "disagreeing ones, the Hill problem beside each change)", "along")
        + "\n"
        "The exact branches: pseudo-arclength continuation with the bordered factor kept across "
        "points (`continuation.follow(jvp=...)`: single precision; the chord corrections, from the "
        "quadratic predictor, and the tangent's refinement Anderson-accelerated; the factor renewed "
        "only where they stop contracting), every point checked against the truncation tolerance "
        "(outer ring and residual on the twice finer grid).\n\n"
        + target_text(cpu, t["exact"][0], load1, more)
        + f"Where the time of the exact branches goes (a second run under cProfile, shares of its "
        f"total): {parts}; the rest is the seeds and the bookkeeping. The dense systems are "
        f"of up to {big[1]} unknowns in the symmetric subspace (the largest box H = "
        f"{big[0]}).\n\n"
        f"BLAS threads: OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')} (the "
        "script's default; both the baseline and the exact branches run under it). "
        + ("Measured on its own (`--speed`, the other subsections from an earlier run). " if alone else "")
        + f"Load average {load0:.1f} at the start of these timings, {load1:.1f} at their end (2 cores: above 2 "
        "other processes compete and the wall times are inflated; the CPU times less so).")


def target_text(cpu, wall, load1, more=()) -> str:
    """The verdict on the 5 s target: from the one run, or with ``more`` runs from the median of
    all of them (their spread said: single CPU times vary by a third on this machine)."""
    head = f"Target: at most 5 s on this machine. Here {cpu:.1f} s CPU ({wall:.1f} s wall)"
    if more:
        allc = [cpu, *more]
        med = float(np.median(allc))
        return (head + f"; with the {len(more)} paired runs below, {len(allc)} runs of this tree: "
                f"median {med:.2f} s CPU, {min(allc):.2f}-{max(allc):.2f} s: "
                + ("reached (the median). " if med <= 5.0 else "not reached (the median). "))
    return head + ": " + ("reached. " if max(cpu, wall) <= 5.0 else
                          f"reached in CPU time, not in wall time (load average {load1:.1f} on 2 "
                          "cores: the process had the CPU for part of the time only). "
                          if cpu <= 5.0 else "not reached. ")


def speed_only(against=None, pairs=2):
    """``--speed``: measure the speed subsection and put it in place of the one in
    docs/benchmarks.md, every other part of the torus section kept as it was."""
    import re
    load0 = os.getloadavg()[0]
    note("Fig. 4: slow-flow sweep, exact branches, stability")
    ex4, t, grids, npts = speed_section()
    load1 = os.getloadavg()[0]
    paired, more = "", ()
    if against is not None:
        note(f"Fig. 4: exact branches, this tree against {against}, {pairs} alternating pairs")
        paired, more = paired_text(against, pairs)
    text = speed_text(ex4, t, grids, npts, load0, load1, alone=True, more=more)
    if paired:
        text += "\n\n" + paired
    doc = benchlib.DOC.read_text() if benchlib.DOC.exists() else ""
    m = re.search(r"<!-- bench:torus -->\n(.*?)\n\nMachine: [^\n]*\n<!-- /bench:torus -->", doc, re.S)
    body = m.group(1) if m else "## torus: the exact response against the full equations " \
        "(`python scripts/bench_torus.py`)"
    pat = re.compile(r"### Speed: .*?(?=\n\n(?:### |Load average )|\Z)", re.S)
    body = pat.sub(lambda _: text, body) if pat.search(body) else body + "\n\n" + text
    benchlib.write_section("torus", body)



# --------------------------------------------------------------------------- --gaps
#: Fig. 4: values of sigma1 probed on the small branches' unstable stretches and beyond their
#: ends (started from the nearest point of the branch: the end torus beyond the ends).
GAPS4 = (-0.00125, -0.00114, -0.0011, -0.001, -0.0009, -0.0008, -0.0005, 0.0, 0.0005, 0.0008,
         0.0009, 0.001, 0.0011, 0.00115, 0.00125)
#: The longer probe of the weakest case (just past the left doubling).
GAPS4_LONG, GAPS4_LONG_SPAN = -0.00114, 200000.0
#: Doubled tori solved by harmonic balance on (px/2, p2).
GAPS4_DOUBLED = (0.0009, 0.0011)
#: The doubled branch by harmonic balance, from the torus at GAPS4_DOUBLED[0] up and down.
GAPS4_UP = (0.001, 0.0011, 0.0012, 0.0013, 0.0015, 0.0018, 0.0022, 0.0027, 0.0035, 0.005, 0.0065,
            0.008, 0.01, 0.0125, 0.015)
GAPS4_DOWN = (0.0008, 0.0007, 0.0006, 0.0005, 0.0004, 0.0003, 0.00025, 0.0002, 0.0001)
#: Fig. 5: the large-swing branch continued from sigma2 = -0.05 downwards, probed at its end
#: and, started from its end torus, further down.
GAPS5_FROM, GAPS5_BEYOND = -0.05, (-0.065, -0.07)
GAPS_HEAD = "### Where the exact branches give no stable state (`python scripts/bench_torus.py --gaps`)"


def _small_branches(sc):
    """Fig. 4's small branches around the spring's resonance: from the forced response at
    sigma1 = -+0.0026 towards zero (each ends on the box limits near -+0.00077)."""
    from pendres.torus.branch import continue_torus, stability_along
    from pendres.torus.solve import solve_torus
    out = []
    for a, lo, hi in ((-0.0026, -0.0026, -0.0007), (0.0026, 0.0007, 0.0026)):
        p = sc.params.replace(sigma1=a)
        b = continue_torus(p, solve_torus(p, model=sc.model, varying=("sigma1",)), "sigma1", lo, hi,
                           sc.model)
        out.append(stability_along(b))
    return out


def _probe_row(pr, start_value, start_stable):
    fits = ", ".join(f"{v:.0e}" for v in pr.fits.values())
    return (f"| {pr.value:+.5f} | {start_value:+.5f} ({'stable' if start_stable else 'unstable'}) | "
            f"{fits} | {pr.lyapunov:+.2e} +- {pr.uncertainty:.0e} | {pr.verdict} |")


def gaps_section(quick=False):
    from pendres.torus import beyond as B
    from pendres.torus.exact import exact_states
    from pendres.torus.branch import continue_torus
    from pendres.torus.pendulum import frame
    t_start, load0 = time.time(), os.getloadavg()[0]
    sc = load_scene(ROOT / "configs" / "fig4.yaml")
    fr = frame(sc.params, sc.model, varying=("sigma1",))
    note("gaps: Fig. 4 small branches")
    left, right = _small_branches(sc)
    out = [GAPS_HEAD, ""]
    ch = [(b, c) for b in (left, right) for c in b.changes]
    out.append("Fig. 4's small branches near the spring's resonance, continued from the forced response at "
               "sigma1 = -+0.0026 (`continue_torus`, `stability_along`): "
               + "; ".join(f"{c.kind} at sigma1 = {c.value:+.7f} (exponent {c.exponent.real:+.3e}"
                           f"{c.exponent.imag:+.4f}i, px/2 = {0.5 * b.tori[c.index].omega[0]:.4f})"
                           for b, c in ch)
               + f"; the branches end on the box limits at sigma1 = {left.values.max():+.6f} and "
               f"{right.values.min():+.6f}.")
    out.append("")
    out.append("The full equations at each value (`pendres.torus.beyond.probe`: compiled DOP853 rtol 1e-11, "
               f"started on the branch's torus nearest the value with a kick of {B.KICK:g} rad in phi, settled "
               f"{B.SETTLE:g}, then {B.SPAN:g} beside a neighbour {B.D0:g} away for the largest Lyapunov exponent; "
               "the crossings of the section every 2 pi / px fitted as one curve, the torus of (px, p2), and as "
               "two, the even and the odd crossings, the torus of (px/2, p2); relative rms residuals; a torus "
               f"below {B.FIT_TOL:g}):")
    out.append("")
    out.append("| sigma1 | started from (its stability by the period map) | section fit: (px, p2), (px/2, p2) "
               "| largest Lyapunov exponent | verdict |")
    out.append("|---|---|---|---|---|")
    note("gaps: Fig. 4 probes")
    for v in GAPS4[::3] if quick else GAPS4:
        b = left if v < 0 else right
        i = int(np.argmin(np.abs(b.values - v)))
        pr = B.probe(b.tori[i], "sigma1", v, 0, fr)
        out.append(_probe_row(pr, float(b.values[i]), bool(b.stable[i])))
    i = int(np.argmin(np.abs(left.values - GAPS4_LONG)))
    span = 20000.0 if quick else GAPS4_LONG_SPAN
    pr = B.probe(left.tori[i], "sigma1", GAPS4_LONG, 0, fr, span=span)
    out.append("")
    out.append(f"The weakest case again with a span of {span:g}: sigma1 = {GAPS4_LONG:+.5f}: largest Lyapunov "
               f"exponent {pr.lyapunov:+.2e} +- {pr.uncertainty:.0e}, section fits "
               + ", ".join(f"({k}) {v:.0e}" for k, v in pr.fits.items()) + f": {pr.verdict}.")
    out.append("")
    note("gaps: doubled tori")
    out.append("The period-doubled tori by harmonic balance on (px/2, p2) (`beyond.doubled_torus`: seeded by a "
               "least-squares fit to the probe's run, Newton with the adaptive box, up to "
               f"{B.DOUBLED_N_MAX} grid values per field), each against a full-ODE run started on it (compiled "
               "DOP853 rtol 1e-11, 2000 time units, largest deviation relative to the largest value):")
    out.append("")
    out.append("| sigma1 | box H | residual | phi at px/2 | z at px | phi at p2 | period map: leading exponent "
               "| full ODE deviation | time |")
    out.append("|---|---|---|---|---|---|---|---|---|")
    doubled = []
    for v in GAPS4_DOUBLED[:1] if quick else GAPS4_DOUBLED:
        i = int(np.argmin(np.abs(right.values - v)))
        pr = B.probe(right.tori[i], "sigma1", v, 0, fr)
        t0 = time.process_time()
        T = B.doubled_torus(pr, right.tori[i].params, fr, 0)
        el = time.process_time() - t0
        doubled.append((v, T))
        st = S.floquet(T, method="map")
        tt = np.arange(0.0, 2000.0, 0.5)
        run = Integrator(T.params, T.state([0.0])[:, 0], 0.0, tt[-1], rtol=RTOL, atol=1e-13)
        Y, done = np.empty((tt.size, 4)), 0
        while not run.done:
            s_, _ = run.run(tt[done:])
            Y[done:done + len(s_)] = s_
            done += len(s_)
        dev = float(np.max(np.abs(Y[:done].T - T.state(tt[:done]))) / np.max(np.abs(Y[:done])))
        out.append(f"| {v:+.5f} | {tuple(T.info['H'])} | {T.info['residual']:.1e} | "
                   f"{abs(T.harmonic((1, 0))[1]):.5f} | {abs(T.harmonic((2, 0))[0]):.5f} | "
                   f"{abs(T.harmonic((0, 1))[1]):.5f} | {st.leading:+.3e} | {dev:.1e} | {el:.1f} s CPU |")
    out.append("")
    note("gaps: the doubled branch")
    out.append(f"The period-doubled branch by harmonic balance on (px/2, p2) (`beyond.doubled_steps`: "
               f"natural-parameter steps, Newton from the torus of the step before), from the torus at "
               f"sigma1 = {doubled[0][0]:+.4f} up and down; stability by the period map; beside it, past the "
               "doubling, the small branch's torus of (px, p2) at the nearest point (its stability):")
    out.append("")
    out.append("| sigma1 | box H | residual | phi at px/2 | z at px | leading exponent | doubled torus "
               "| small torus of (px, p2) |")
    out.append("|---|---|---|---|---|---|---|---|")
    T0 = doubled[0][1]
    rows = []
    for vals in (GAPS4_UP[:3] if quick else GAPS4_UP, GAPS4_DOWN[:3] if quick else GAPS4_DOWN):
        rows += B.doubled_steps(T0, "sigma1", vals, fr, 0)
    for v, r in sorted(rows, key=lambda x: x[0]):
        if isinstance(r, str):
            out.append(f"| {v:+.5f} | not solved: {r.split(':')[0]} | | | | | | |")
            continue
        st = S.floquet(r, method="map")
        small = ""
        if v > right.values.min():
            i = int(np.argmin(np.abs(right.values - v)))
            if abs(right.values[i] - v) < 2e-4:
                small = f"{right.values[i]:+.5f}: {'stable' if right.stable[i] else 'unstable'}"
        out.append(f"| {v:+.5f} | {tuple(r.info['H'])} | {r.info['residual']:.1e} | "
                   f"{abs(r.harmonic((1, 0))[1]):.4f} | {abs(r.harmonic((2, 0))[0]):.4f} | {st.leading:+.2e} | "
                   f"{'stable' if st.stable else 'unstable'} | {small} |")
    out.append("")
    note("gaps: Fig. 5 large branch")
    sc5 = load_scene(ROOT / "configs" / "fig5.yaml")
    p5 = sc5.params.replace(sigma2=GAPS5_FROM)
    ex5 = exact_states(p5, sc5.model)
    big = [t for t, st in zip(ex5.tori, ex5.stability) if st.stable and abs(t.harmonic((0, 1))[1]) > 1]
    fr5 = ex5.frame
    if not big:
        out.append(f"Fig. 5: no stable large-swing torus at sigma2 = {GAPS5_FROM:g} to start from.")
    else:
        b5 = continue_torus(p5, big[0], "sigma2", -0.08, GAPS5_FROM, sc5.model)
        i = int(np.argmin(b5.values))
        end = b5.stop[0] if b5.values[0] <= b5.values[-1] else b5.stop[1]
        rows = [B.probe(b5.tori[i], "sigma2", float(b5.values[i]), None, fr5)]
        rows += [B.probe(b5.tori[i], "sigma2", v, None, fr5) for v in GAPS5_BEYOND]
        out.append(f"Fig. 5's stable large-swing branch, continued from sigma2 = {GAPS5_FROM:g} downwards, "
                   f"ends at sigma2 = {b5.values[i]:.6f}: {end.split(': it asks')[0]}. Its end torus: "
                   f"phi at p2 {abs(b5.tori[i].harmonic((0, 1))[1]):.4f} rad. The full equations started "
                   "on it, at its end and further down (largest |phi| at the section's crossings: which "
                   "state they settle on):")
        out.append("")
        out.append("| sigma2 | section fit (px, p2) | distance from the start torus | largest |phi| at the "
                   "crossings | largest Lyapunov exponent | verdict |")
        out.append("|---|---|---|---|---|---|")
        for pr in rows:
            what = pr.verdict + (" (its start torus)" if pr.verdict == "torus" and pr.distance <= B.SAME
                                 else " (another)" if pr.verdict == "torus" else "")
            out.append(f"| {pr.value:.5f} | {next(iter(pr.fits.values())):.0e} | {pr.distance:.1e} | "
                       f"{pr.crossings['phi']:.4f} | {pr.lyapunov:+.2e} +- {pr.uncertainty:.0e} | {what} |")
    out.append("")
    out.append(f"Whole subsection: {time.time() - t_start:.0f} s wall (load average {load0:.1f} at its start, "
               f"{os.getloadavg()[0]:.1f} at its end; 2 cores). `pendres sweep SCENE --exact` runs the "
               "same probes on the unstable side of every period-doubling and torus change (the point nearest "
               "the change and the far end of the unstable stretch) and at every end where the truncation "
               "failed, and prints the verdicts under the change and after the end reason.")
    return "\n".join(out)


def gaps_only(quick=False):
    """``--gaps``: measure the gaps subsection and put it in place of the one in
    docs/benchmarks.md (or after the last subsection), the rest of the section kept."""
    import re
    text = gaps_section(quick)
    doc = benchlib.DOC.read_text() if benchlib.DOC.exists() else ""
    m = re.search(r"<!-- bench:torus -->\n(.*?)\n\nMachine: [^\n]*\n<!-- /bench:torus -->", doc, re.S)
    body = m.group(1) if m else "## torus: the exact response against the full equations " \
        "(`python scripts/bench_torus.py`)"
    pat = re.compile(re.escape(GAPS_HEAD) + r".*?(?=\n\n(?:### |Load average )|\Z)", re.S)
    if pat.search(body):
        body = pat.sub(lambda _: text, body)
    else:
        load = re.search(r"\n\nLoad average [^\n]* at the start of the run", body)
        body = body[:load.start()] + "\n\n" + text + body[load.start():] if load else body + "\n\n" + text
    benchlib.write_section("torus", body)
#: One timed run of exact_branches (Fig. 4, stability=False) in a process of its own with the
#: source tree argv[1]/src first on sys.path: JSON of its times and of what the comparison reads.
_CHILD = r"""
import json, os, sys, time
from pathlib import Path
root = Path(sys.argv[1]).resolve()
sys.path.insert(0, str(root / "src"))
import pendres
assert Path(pendres.__file__).resolve().is_relative_to(root), pendres.__file__
from pendres.config import load_scene
from pendres.torus.branch import exact_branches
sc = load_scene(Path(sys.argv[2]) / "configs" / "fig4.yaml")
ax = sc.sweep
exact_branches(sc.params, ax.parameter, ax.start, ax.start + 0.001, sc.model, stability=False)  # warm
l0, w0, c0 = os.getloadavg()[0], time.perf_counter(), time.process_time()
ex = exact_branches(sc.params, ax.parameter, ax.start, ax.stop, sc.model, stability=False)
cpu, wall = time.process_time() - c0, time.perf_counter() - w0
out = {"cpu": cpu, "wall": wall, "load": [l0, os.getloadavg()[0]], "branches": []}
for b in ex.branches:
    k = b.keys(ex.frame)
    out["branches"].append({"values": b.values.tolist(), "a1": k["a1"].tolist(), "a2": k["a2"].tolist(),
                            "z_mean": k["z_mean"].tolist(), "stop": list(b.stop),
                            "folds": [[f.value, bool(f.converged), f.kind] for f in b.folds],
                            "worst": max(max(max(t.info["truncation"]), t.info["residual"]) for t in b.tori)})
print(json.dumps(out))
"""


def _run_tree(root: Path) -> dict:
    import json
    import subprocess
    env = dict(os.environ, OPENBLAS_NUM_THREADS=os.environ.get("OPENBLAS_NUM_THREADS", "1"),
               NUMBA_NUM_THREADS=os.environ.get("NUMBA_NUM_THREADS", "1"))
    out = subprocess.run([sys.executable, "-c", _CHILD, str(root), str(ROOT)], capture_output=True,
                         text=True, env=env, timeout=1800, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _kind(stop: str) -> str:
    """An end reason without its numbers (the words before the first parenthesis or colon)."""
    return stop.split(" (")[0].split(":")[0].strip()


def _polyline_distance(P, Q) -> float:
    """The largest distance of the points P (k, d) to the polyline Q (l, d), over the points
    that project inside one of its segments (the others lie beyond its ends)."""
    worst = 0.0
    q0, d = Q[:-1], np.diff(Q, axis=0)
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    for p in P:
        s = np.einsum("ij,ij->i", p - q0, d) / dd
        inside = (s >= -1e-9) & (s <= 1 + 1e-9)
        if inside.any():
            dist = np.linalg.norm(p - q0[inside] - s[inside, None] * d[inside], axis=1)
            worst = max(worst, float(dist.min()))
    return worst


def compare_branches(ref: dict, new: dict) -> list:
    """Per branch (in the order traced): points, end reasons (without numbers) equal, the
    largest fold difference, the largest distance of the reference's points to the new curve
    and of the new points to the reference's (in the arclength's units: the range for sigma1,
    AMPLITUDE_UNITS for a1 and a2, 0.05 for z's mean), each end's parameter value."""
    from pendres.torus.branch import AMPLITUDE_UNITS
    span = 0.2
    rows = []
    for a, b in zip(ref["branches"], new["branches"]):
        def pts(x):
            return np.c_[np.array(x["values"]) / span, np.array(x["a1"]) / AMPLITUDE_UNITS[0],
                         np.array(x["a2"]) / AMPLITUDE_UNITS[1], np.array(x["z_mean"]) / AMPLITUDE_UNITS[0]]
        fa, fb = a["folds"], b["folds"]
        fold = (max(abs(x[0] - y[0]) for x, y in zip(fa, fb)) if fa and len(fa) == len(fb)
                else (0.0 if not fa and not fb else float("nan")))
        rows.append({"points": (len(a["values"]), len(b["values"])),
                     "ends": [_kind(s) for s in a["stop"]] == [_kind(s) for s in b["stop"]],
                     "kinds": [_kind(s) for s in b["stop"]],
                     "folds": (len(fa), len(fb)), "fold_diff": fold,
                     "ref_to_new": _polyline_distance(pts(a), pts(b)),
                     "new_to_ref": _polyline_distance(pts(b), pts(a)),
                     "range": ((min(a["values"]), max(a["values"])), (min(b["values"]), max(b["values"]))),
                     "worst": (a["worst"], b["worst"])})
    return rows


def paired_text(against: Path, pairs: int) -> tuple:
    """The exact branches of ``against`` (the code before) and of this tree, timed alternating
    in processes of their own in the same run, and compared (:func:`compare_branches`).
    Returns the text and the CPU times of this tree's runs."""
    runs = {"before": [], "after": []}
    for _ in range(pairs):
        runs["before"].append(_run_tree(against))
        runs["after"].append(_run_tree(ROOT))
    lines = ["#### Before and after, paired (`--speed --against DIR`)\n",
             f"The exact branches of Fig. 4 (`exact_branches(..., stability=False)`) of `{against.name}` "
             "(before) and of this tree (after), each in a process of its own, alternating, "
             f"{pairs} pairs in this run:\n",
             "| run | code | CPU time | wall time | load average (start, end) | points |",
             "|---|---|---|---|---|---|"]
    for i in range(pairs):
        for code in ("before", "after"):
            r = runs[code][i]
            lines.append(f"| {i + 1} | {code} | {r['cpu']:.2f} s | {r['wall']:.2f} s | "
                         f"{r['load'][0]:.1f}, {r['load'][1]:.1f} | "
                         f"{sum(len(b['values']) for b in r['branches'])} |")
    cb = [r["cpu"] for r in runs["before"]]
    ca = [r["cpu"] for r in runs["after"]]
    lines.append(f"\nCPU time, median of the runs: before {np.median(cb):.2f} s, after {np.median(ca):.2f} s "
                 f"({np.median(cb) / np.median(ca):.2f} times faster).\n")
    ref, new = runs["before"][0], runs["after"][0]
    lines += ["The branches compared (first pair; distances in the arclength's units: the sigma1 range for "
              "sigma1, 0.05 for a1 and z's mean, 0.5 for a2; each only over the points that project "
              "inside the other curve):\n",
              "| branch | points before / after | end reasons (after) | same end reasons | folds | "
              "largest fold difference | before's points to after's curve | after's to before's | "
              "sigma1 range before | after | largest truncation or residual (after) |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for k, c in enumerate(compare_branches(ref, new)):
        (a0, a1), (b0, b1) = c["range"]
        lines.append(f"| {k} | {c['points'][0]} / {c['points'][1]} | {' / '.join(c['kinds'])} | "
                     f"{'yes' if c['ends'] else 'no'} | {c['folds'][0]} / {c['folds'][1]} | "
                     f"{c['fold_diff']:.1e} | {c['ref_to_new']:.1e} | {c['new_to_ref']:.1e} | "
                     f"{a0:.5f}…{a1:.5f} | {b0:.5f}…{b1:.5f} | {c['worst'][1]:.1e} |")
    if len(ref["branches"]) != len(new["branches"]):
        lines.append(f"\nBranches: before {len(ref['branches'])}, after {len(new['branches'])}.")
    return "\n".join(lines), ca


def ex4_num() -> int:
    return load_scene(ROOT / "configs" / "fig4.yaml").sweep.num


def STABILITY_EVERY() -> int:  # noqa: N802  (pendres.torus.branch's constant, read at run time)
    from pendres.torus.branch import STABILITY_EVERY as every
    return every


def note(text: str) -> None:
    """Progress on stderr (the section itself is printed at the end)."""
    print(f"[{time.strftime('%H:%M:%S')}] {text}", file=sys.stderr, flush=True)


def guarded(fn, *args):
    """``fn(*args)``, or the one-line reason it could not be measured (reported as such)."""
    try:
        return fn(*args), None
    except Exception as exc:  # noqa: BLE001  (a benchmark reports what failed and goes on)
        return None, f"not measured: {type(exc).__name__}: {exc}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer points, shorter runs")
    ap.add_argument("--no-solver", action="store_true",
                    help="only what needs no harmonic balance (the stability section)")
    ap.add_argument("--speed", action="store_true",
                    help="only the speed subsection (the rest of the section kept as written)")
    ap.add_argument("--gaps", action="store_true",
                    help="only the subsection on where the exact branches give no stable state "
                         "(full-ODE probes, doubled tori; the rest of the section kept as written)")
    ap.add_argument("--against", metavar="DIR", type=Path,
                    help="with --speed: a checkout of the project (its src/) whose exact branches "
                         "are timed in the same run, alternating with this one's, and compared")
    ap.add_argument("--pairs", type=int, default=2, help="with --against: alternating pairs (default 2)")
    args = ap.parse_args()
    if args.against is not None and not (args.against / "src" / "pendres").is_dir():
        print(f"bench_torus: --against {args.against}: expected a checkout with src/pendres", file=sys.stderr)
        sys.exit(2)
    if args.pairs < 1:
        print(f"bench_torus: --pairs {args.pairs}: expected an integer >= 1", file=sys.stderr)
        sys.exit(2)
    if args.speed:
        speed_only(args.against, args.pairs)
        return
    if args.gaps:
        gaps_only(args.quick)
        return
    quick = args.quick
    load0 = os.getloadavg()[0]
    note("stability of the settled tori")
    lyap = lyapunov_section(quick)       # needs no harmonic balance: first
    parts = ["## torus: the exact response against the full equations "
             "(`python scripts/bench_torus.py`)\n",
             "### Stability: Hill, period map, Lyapunov exponents, decay of a perturbed run\n\n"
             "The stable states of the Fig. 3 point as tori fitted to settled full-ODE runs (no "
             "harmonic balance: `settled_tori` in the script). Hill: `floquet` (automatic grid, and "
             "the torus's whole 11 x 21 grid); map: `floquet(method=\"map\")`; Lyapunov: "
             f"`lyapunov` (t_end {LYAPUNOV_T:g}, QR every period of p2, slopes fitted over the second half); "
             "decay: a perturbation of 1e-5 along the leading Hill mode, scipy DOP853 rtol 1e-10 "
             "over 1500 time units, slope of log |distance| after the first fifth.\n\n" + lyap]
    if args.no_solver:
        parts.append("The exact states, the Fig. 5 large branch, spectral convergence and speed: "
                     "not measured in this run (`--no-solver`).")
    else:
        parts += solver_parts(quick)
        note("where the exact branches give no stable state")
        gaps, why = guarded(gaps_section, quick)
        parts.append(gaps or f"{GAPS_HEAD}\n\n{why}")
    parts.append(f"Load average {load0:.1f} at the start of the run, {os.getloadavg()[0]:.1f} "
                 "at its end.")
    benchlib.write_section("torus", "\n\n".join(parts))


def solver_parts(quick):
    out = []
    note("Fig. 4: slow-flow sweep, exact branches, stability")
    load0 = os.getloadavg()[0]
    speed, why = guarded(speed_section)
    if speed is None:
        return [f"### Exact branches\n\n{why}"]
    ex4, timings, grids, npts = speed
    load1 = os.getloadavg()[0]
    sc5 = load_scene(ROOT / "configs" / "fig5.yaml")
    note("Fig. 5: exact branches")
    ex5, why5 = guarded(branches_of, sc5, "sigma2", quick)
    note("stable exact states against full-ODE runs")
    exs = {"fig4": ex4, "fig5": ex5}
    res, why = guarded(states_section, exs, quick) if ex5 is not None else (None, why5)
    out.append("### Stable exact states of Figs. 4 and 5\n\n"
               "Each started in the full equations (compiled DOP853, rtol 1e-11), integrated "
               f"{SETTLE:g} and fitted over the next {WINDOW:g} (amplitudes by least squares on the "
               "torus's box, extrema from the run's own extremum search); the largest relative "
               "difference over amplitudes and extrema.\n\n"
               + (why if res is None else
                  f"Largest relative difference over every stable state: {100 * res[1]:.4f} %.\n\n"
                  + res[0]))
    large, why = guarded(large5_section, ex5) if ex5 is not None else (None, why5)
    out.append("### The Fig. 5 large branch below sigma2 = -0.04\n\n" + (large or why))
    note("spectral convergence")
    conv, why = guarded(convergence_section, exs)
    out.append("### Spectral convergence (Fig. 4, sigma1 = -0.005)\n\n"
               "Newton on a fixed box against the torus on about twice the converged box.\n\n"
               + (conv or why))
    out.append(speed_text(ex4, timings, grids, npts, load0, load1))
    return out


if __name__ == "__main__":
    main()
