"""Benchmark of the full-ODE judge: settled runs per second, parallel speed-up of the
process pool, and the overhead per task of a local Dask cluster.

    python scripts/bench_verify.py              # writes the "verify" section of docs/benchmarks.md
    python scripts/bench_verify.py --precision  # only its measurement-precision part

Every figure is a ratio against a baseline timed in the same run:

* measurement overhead: ``attractor.measure`` (integration + demodulation + settling
  tests) against ``simulate`` of the same time span without output (the bare integrator);
* speed-up: the same task list on ``Executor(jobs=2)`` against ``Executor(jobs=1)``;
* Dask: the same tasks on a LocalCluster (1 worker process, 1 thread, loopback) against
  the serial run; the difference divided by the number of tasks is the overhead per task;
* ``pendres sweep configs/fig4.yaml --verify --verify-num 41`` (a subprocess, wall and
  CPU time) with ``--jobs 1`` and ``--jobs 2``, against the plain sweep;
* the adiabatic sweep (``--ode-sweep``) of Fig. 4 at the default rate, against the plain
  sweep, and how far its jumps move when the rate is halved (Fig. 4, and the phi
  resonance alone, where the slow flow is valid);
* measurement precision against long scipy references (DOP853, rtol 1e-11, demodulated by
  numpy's least squares written here): a steady state, a modulated response and a
  large-swing state; the spread over nine starts on one modulated attractor (Fig. 5,
  sigma2 = 0.005), and the cost of the measurement against the one before (``attractor.py``
  at commit ``BEFORE``, loaded from git), settled runs per CPU second in the same run.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchlib  # noqa: E402

from pendres import models  # noqa: E402
from pendres.attractor import Settle, measure  # noqa: E402
from pendres.config import load_scene  # noqa: E402
from pendres.executor import Executor  # noqa: E402
from pendres.params import Outputs, TimeGrid  # noqa: E402
from pendres.simulation import simulate  # noqa: E402
from pendres.verify import Task, random_starts, run_task, warm  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
N_RANDOM = 10
#: The ``verify`` command itself, measured by paired runs against the code before (the
#: commands are in the text); kept here so that a run of this script writes it again.
COMMAND_TEXT = (Path(__file__).resolve().parent / "bench_verify_command.md").read_text().rstrip()
REPEAT = 6
#: The commit whose attractor measurement is "before" (sliding windows a quarter of two
#: periods apart, the last modulation cycle only, no uncertainties).
BEFORE = "8264d99"


def measurement_before():
    """``pendres.attractor`` as it was at ``BEFORE`` (a module), or None without git."""
    import importlib.util
    try:
        text = subprocess.run(["git", "show", f"{BEFORE}:src/pendres/attractor.py"], cwd=ROOT,
                              capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    # the full ODE's driver has moved from integrate to ode since
    text = text.replace("STEP_TOO_SMALL, SUCCESS, Integrator\n",
                        "STEP_TOO_SMALL, SUCCESS\nfrom .ode import Integrator\n")
    spec = importlib.util.spec_from_loader("pendres._attractor_before", loader=None)
    module = importlib.util.module_from_spec(spec)
    module.__package__ = "pendres"
    sys.modules[spec.name] = module
    exec(compile(text, f"attractor.py@{BEFORE}", "exec"), module.__dict__)
    return module


def reference_rhs(params):
    """dy/dt of eqs. (13)-(14) for scipy, written from the paper (as tests/conftest.py)."""
    w, c1, c2, f1, f2 = params.w, params.c1, params.c2, params.f1, params.f2
    p1, p2, rx, px, ry, py = params.p1, params.p2, params.rx, params.px, params.ry, params.py

    def rhs(t, y):
        z, zd, ph, phd = y
        L = 1.0 + z
        zdd = (f1 * np.cos(p1 * t) - c1 * zd + L * phd ** 2 - z - w ** 2 * (1 - np.cos(ph))
               + rx * px ** 2 * np.cos(px * t) * np.cos(ph) + ry * py ** 2 * np.sin(py * t) * np.sin(ph))
        phdd = (f2 * np.cos(p2 * t) - (c2 + 2 * L * zd) * phd - w ** 2 * np.sin(ph) * L
                + ry * py ** 2 * L * np.sin(py * t) * np.cos(ph)
                - rx * px ** 2 * L * np.cos(px * t) * np.sin(ph)) / L ** 2
        return np.array([zd, zdd, phd, phdd])
    return rhs


def tones(p):
    """The tones of the envelope's definition (``attractor.harmonics`` at the resolution of
    its two-period window; the least squares below are numpy's own)."""
    from pendres.attractor import harmonics
    return harmonics(p, 0.5 * min(p.px, p.p2) / 2)


def lsq_amplitude(t, x, freqs):
    """|A| of freqs[0] in x ~ Re(A e^{i f t}) + the other tones, by numpy's least squares."""
    cols = []
    for f in freqs:
        cols += [np.ones_like(t)] if f == 0 else [np.cos(f * t), np.sin(f * t)]
    c = np.linalg.lstsq(np.stack(cols, -1), x, rcond=None)[0]
    return float(np.hypot(c[0], c[1]))


def lattice_amplitude(t, x, p, target):
    """|A| of the lattice vector ``target`` in x fitted on the lattice m px + n p2, 0 <= m <= 3,
    |n| <= 12 (numpy's least squares; over a long window the tones are resolved)."""
    ks = [(a, b) for a in range(0, 4) for b in range(-12, 13) if (a, b) > (0, 0) or (a == 0 and b > 0)]
    cols = [np.ones_like(t)]
    for a, b in ks:
        cols += [np.cos((a * p.px + b * p.p2) * t), np.sin((a * p.px + b * p.p2) * t)]
    c = np.linalg.lstsq(np.stack(cols, -1), x, rcond=None)[0]
    j = 1 + 2 * ks.index(target)
    return float(np.hypot(c[j], c[j + 1]))


def vertex(x):
    """The largest sample of x refined by the parabola through it and its neighbours."""
    i = int(np.clip(np.argmax(x), 1, x.size - 2))
    a, b, c = x[i - 1], x[i], x[i + 1]
    d = 0.5 * (a - c) / (a - 2 * b + c)
    return float(b - 0.25 * (a - c) * d)


def reference(params, y0, t_end):
    from scipy.integrate import solve_ivp
    t0 = time.process_time()
    sol = solve_ivp(reference_rhs(params), (0.0, t_end), y0, method="DOP853", rtol=1e-11,
                    atol=1e-13, dense_output=True)
    assert sol.success, sol.message
    return sol, time.process_time() - t0


def steady_row(label, overrides, pick):
    """One steady state: measured (with uncertainty) against the reference run 4000 time units
    longer: its amplitudes fitted on the lattice (m <= 3, |n| <= 12) over its last 40 periods of
    the slower excitation, its extrema over its last 4000 time units (samples 0.01 apart,
    parabola-refined)."""
    sc = load_scene(ROOT / "configs" / "fig4.yaml", overrides)
    model = models.get(sc.model)
    st = model.solve(model.flow(sc.params, sc.coefficients))
    k = pick(st)
    y0 = np.array(model.reconstruct(sc.params, st.cartesian[k], 0.0))
    m = measure(sc.params, y0, solver=sc.solver)
    assert m.kind == "steady", m.reason
    sol, cpu = reference(sc.params, y0, m.t_end + 4000.0)
    p = sc.params
    period = 2 * np.pi / min(p.px, p.p2)
    t = sol.t[-1] - 40 * period + np.arange(40 * 64) * (period / 64)
    y = sol.sol(t)
    yy = sol.sol(np.arange(sol.t[-1] - 4000.0, sol.t[-1], 0.01))
    ref = {"a1": lattice_amplitude(t, y[0], p, (1, 0)), "a2": lattice_amplitude(t, y[2], p, (0, 1)),
           "z_min": -vertex(-yy[0]), "z_max": vertex(yy[0]), "phi_min": -vertex(-yy[2]),
           "phi_max": vertex(yy[2])}
    keys = ("a1", "a2", "z_min", "z_max", "phi_min", "phi_max")
    cells = [f"{k} {getattr(m, k):.6g}: {abs(getattr(m, k) / ref[k] - 1):.1e} "
             f"(± {m.unc(k) / abs(ref[k]):.1e}{'' if abs(getattr(m, k) - ref[k]) <= m.unc(k) else ', NOT covered'})"
             for k in keys]
    return (f"| {label} (`fig4.yaml {' '.join('--set ' + o for o in overrides)}`, t_end "
            f"{m.t_end:.0f}; reference to {sol.t[-1]:.0f}, {cpu:.0f} s) | " + " | ".join(cells) + " |")


def modulated_rows():
    """Fig. 5 at sigma2 = 0.005, started on the slow-flow cycle: the measurement against a
    reference from the same start to 12000, demodulated over [5000, 12000] every T_s / 32."""
    from pendres.cycles.point import at_point
    sc = load_scene(ROOT / "configs" / "fig5.yaml", ("params.sigma2=0.005",))
    p = sc.params
    pc = at_point(sc)
    o = [o for o in pc.orbits if o.stable][0]
    y0 = np.array(models.get(sc.model).reconstruct(p, o.Y[0], 0.0))
    m = measure(p, y0, solver=sc.solver)
    assert m.kind == "modulated", m.reason
    sol, cpu = reference(p, y0, 12000.0)
    period = 2 * np.pi / min(p.px, p.p2)
    fz, fp = tones(p)
    s = (np.arange(128) + 0.5) / 128 * 2 * period - period
    tc = np.arange(5000.0 + period, 12000.0 - period, period / 32)
    a1 = np.array([lsq_amplitude(s, sol.sol(c + s)[0], fz) for c in tc])
    a2 = np.array([lsq_amplitude(s, sol.sol(c + s)[2], fp) for c in tc])
    lead = a2 - 0.5 * (a2.min() + a2.max())
    up = np.flatnonzero((lead[:-1] < 0) & (lead[1:] >= 0))
    cross = tc[up] - lead[up] / (lead[up + 1] - lead[up]) * (tc[up + 1] - tc[up])
    yy = sol.sol(np.linspace(5000.0, 12000.0, 700001))
    ref = {"a1_min": a1.min(), "a1_max": a1.max(), "a2_min": a2.min(), "a2_max": a2.max(),
           "period": float(np.mean(np.diff(cross))), "z_max": yy[0].max(), "phi_max": yy[2].max()}
    scale = {"a1_min": a1.max(), "a1_max": a1.max(), "a2_min": a2.max(), "a2_max": a2.max()}
    rows = []
    for k in ("a1_min", "a1_max", "a2_min", "a2_max", "period", "z_max", "phi_max"):
        sc_k = scale.get(k, abs(ref[k]))
        rows.append(f"| {k} | {ref[k]:.5g} | {getattr(m, k):.5g} ± {m.unc(k):.1g} | "
                    f"{(getattr(m, k) - ref[k]) / sc_k:+.2e} | {m.unc(k) / sc_k:.1e} |")
    head = (f"Modulated (Fig. 5, sigma2 = 0.005, started on the slow-flow cycle: {m.cycles} cycles "
            f"measured, t_end {m.t_end:.0f}; reference {cpu:.0f} s of CPU, {len(cross)} crossings):\n\n"
            "| quantity | reference | measured ± uncertainty | difference / scale | uncertainty / scale |\n"
            "|---|---|---|---|---|\n")
    return head + "\n".join(rows) + ("\n\n(scale: the mode's largest envelope amplitude for the "
                                     "envelope extrema, the value itself otherwise)")


def exact_rows():
    """The exact states of Fig. 4 at sigma1 = 0.03 (pendres.torus), each started on its torus:
    verify --exact's error and uncertainty, and the measured extrema against the torus's."""
    from pendres.torus import exact_states
    from pendres.verify import verify
    sc = load_scene(ROOT / "configs" / "fig4.yaml", ("params.sigma1=0.03",))
    ex = exact_states(sc.params, sc.model)
    t0 = time.process_time()
    r = verify(sc.params, sc.coefficients, starts=0, all_roots=True, solver=sc.solver, exact=ex)
    cpu = time.process_time() - t0
    rows = []
    for e in r.exact:
        m = e["measured"]
        rows.append(f"| {'forced' if e['source'] < 0 else 'slow ' + str(e['source'])} | "
                    f"{'yes' if e['stable'] else 'no'} | {e['a1']:.6g} | {e['a2']:.6g} | "
                    f"{e['z_max']:.6g} / {m.z_max:.6g} ± {m.unc('z_max'):.1g} | "
                    f"{e['phi_max']:.6g} / {m.phi_max:.6g} ± {m.unc('phi_max'):.1g} | "
                    f"{e['verdict']} | {e['error']:.1e} ± {e['error_unc']:.1e} |")
    slow = ", ".join(f"a2 = {s['a2']:.4g}: {s['verdict']}" for s in r.states)
    return ("Exact states (`verify configs/fig4.yaml --set params.sigma1=0.03 --exact --all-roots`: "
            f"every torus started on itself at t = 0, judged at {r.exact_tol:g}; the slow flow's "
            f"states there: {slow}; {len(r.states) + len(r.exact)} runs in {cpu:.1f} s of CPU):\n\n"
            "| from | stable | a1 | a2 | max z: torus / measured | max phi: torus / measured | verdict | error |\n"
            "|---|---|---|---|---|---|---|---|\n" + "\n".join(rows))


def nine_starts():
    """Rest and 8 random starts (seed 0) of the Fig. 5 sigma2 = 0.005 scene, measured now and
    before: spread of each number, and settled runs per CPU second (same run)."""
    sc = load_scene(ROOT / "configs" / "fig5.yaml", ("params.sigma2=0.005",))
    ys = [np.zeros(4), *random_starts(sc.params, 8, 0)]
    keys = ("a1_min", "a1_max", "a2_min", "a2_max", "period", "z_max", "phi_max")
    out = {}
    before = measurement_before()
    kinds = [("now", measure, Settle())]
    if before is not None:
        kinds.append(("before", before.measure, before.Settle()))
    from pendres.cycles.point import at_point
    from pendres.records import summary
    from pendres.verify import verify
    cycles = at_point(sc)
    verdicts = ""
    for name, fn, settle in kinds:
        fn(sc.params, ys[0], settle=settle, solver=sc.solver)      # warm
        t0 = time.process_time()
        if name == "now":       # what `pendres verify` runs: the starts and the slow-flow cycle
            result = verify(sc.params, sc.coefficients, starts=8, seed=0, solver=sc.solver,
                            cycles=cycles)
            runs = [r["measured"] for r in result.starts]
            extra = [r["measured"] for r in result.states + result.cycles]
            lines = summary(result).splitlines()
            verdicts = "\n".join("    " + ln for ln in lines if ln.startswith(("  period", "verdicts")))
        else:
            runs, extra = [fn(sc.params, y, settle=settle, solver=sc.solver) for y in ys], []
        out[name] = (runs, time.process_time() - t0, len(runs) + len(extra))
    rows = []
    for k in keys:
        cells = []
        for name, (runs, _, _) in out.items():
            v = np.array([getattr(r, k, np.nan) for r in runs])
            if not np.all(np.isfinite(v)):
                cells.append("-")
                continue
            scale = (max(r.a1_max for r in runs) if k.startswith("a1") else
                     max(r.a2_max for r in runs) if k.startswith("a2") else abs(v.mean()))
            cells.append(f"{np.ptp(v) / scale * 100:.3f} %")
        unc = max(r.unc(k) for r in out["now"][0])
        scale = (max(r.a1_max for r in out["now"][0]) if k.startswith("a1") else
                 max(r.a2_max for r in out["now"][0]) if k.startswith("a2") else
                 abs(np.mean([getattr(r, k) for r in out["now"][0]])))
        rows.append(f"| {k} | {np.mean([getattr(r, k) for r in out['now'][0]]):.5g} | "
                    + " | ".join(cells) + f" | {unc / scale * 100:.3f} % |")
    classes = {n: sorted({r.kind for r in runs}) for n, (runs, _, _) in out.items()}
    cost = " ".join(f"{n}: {k / cpu:.2f} settled runs per CPU second ({k} runs, {cpu:.1f} s, "
                    f"starts: {sum(r.t_end for r in runs):.0f} time units, classes {', '.join(classes[n])});"
                    for n, (runs, cpu, k) in out.items())
    names = " | ".join(f"spread ({n})" for n in out)
    z = [r.z_max for r in out["now"][0]]
    return (f"| quantity | mean (now) | {names} | largest uncertainty (now) |\n"
            f"|---|---|{'---|' * len(out)}---|\n" + "\n".join(rows) + "\n\n" + cost
            + f"\n\nThe same run as `pendres verify` reports it (raw extrema of every start, e.g. max z "
            f"{min(z):.5g}..{max(z):.5g}; the slow-flow cycle compared):\n\n" + verdicts)


def cost_fig4(tasks):
    """Settled runs per CPU second of the Fig. 4 task list, now and before (same run)."""
    before = measurement_before()
    if before is None:
        return "the measurement before: not available (no git), not measured."
    before.measure(tasks[0].params, np.asarray(tasks[0].y0), settle=before.Settle(), solver=tasks[0].solver)
    t0 = time.process_time()
    old = [before.measure(t.params, np.asarray(t.y0), settle=before.Settle(), solver=t.solver)
           for t in tasks]
    c_old = time.process_time() - t0
    t0 = time.process_time()
    new = [run_task(t) for t in tasks]
    c_new = time.process_time() - t0

    def kinds(runs):
        return ", ".join(f"{sum(r.kind == k for r in runs)} {k}" for k in
                         ("steady", "modulated", "escaped", "unsettled") if any(r.kind == k for r in runs))
    return (f"the same {len(tasks)} Fig. 4 runs, measured now: {len(tasks) / c_new:.2f} settled runs per "
            f"CPU second ({c_new:.1f} s; {kinds(new)}; {sum(r.t_end for r in new):.0f} time units); "
            f"before ({BEFORE}): {len(tasks) / c_old:.2f} ({c_old:.1f} s; {kinds(old)}; "
            f"{sum(r.t_end for r in old):.0f} time units): ratio now / before {c_old / c_new:.2f}.")


def precision_text(tasks) -> str:
    load0 = os.getloadavg()[0]
    steady = [steady_row("steady, inside validity", ("params.sigma1=-0.03",),
                         lambda st: next(k for k in range(int(st.count))
                                         if st.stable[k] and st.valid[k])),
              steady_row("large swing (a2 ~ 1.23 rad)", (),
                         lambda st: max((k for k in range(int(st.count)) if st.stable[k]),
                                        key=lambda k: float(st.a2[k])))]
    mod = modulated_rows()
    exact = exact_rows()
    nine = nine_starts()
    cost = cost_fig4(tasks)
    load1 = os.getloadavg()[0]
    return f"""### Measurement precision (1-minute load average {load0:.1f} before, {load1:.1f} after, {os.cpu_count()} cores)

References: scipy DOP853 at rtol 1e-11, atol 1e-13 (the NumPy right-hand side of the paper's
(13)-(14), as in the tests), from the same initial state, demodulated by numpy's least squares
over windows of whole periods of the slower excitation T_s with the same tones (the envelope's
definition: the amplitude at px of z, at p2 of phi, of a fit over two periods T_s).

Steady states: |measured / reference - 1| (± the measurement's own uncertainty, relative;
"NOT covered" where the difference exceeds it); the reference's amplitudes fitted on the
lattice m px + n p2 (m <= 3, |n| <= 12) over its last 40 periods T_s, its extrema the extreme
samples (0.01 apart, parabola-refined) of its last 4000 time units (target <= 5e-4):

| state | a1 | a2 | min z | max z | min phi | max phi |
|---|---|---|---|---|---|---|
""" + "\n".join(steady) + f"""

{exact}

{mod}

Spread over nine starts on one attractor (Fig. 5, sigma2 = 0.005: rest and 8 random starts,
seed 0; `pendres verify configs/fig5.yaml --set params.sigma2=0.005`), max - min over the starts
relative to the mode's largest envelope amplitude (envelope extrema) or the value (period, raw
extrema); target 0.3 %:

{nine}

Cost: {cost}
"""


def burn(n: int) -> int:
    """CPU-bound pure Python with no shared state: the speed-up the machine allows."""
    s = 0
    for i in range(n):
        s += i * i
    return s


def fig4_tasks():
    """The Fig. 4 scene (the Fig. 3 point): its stable states, rest and N_RANDOM random starts."""
    sc = load_scene(ROOT / "configs" / "fig4.yaml")
    model = models.get(sc.model)
    st = model.solve(model.flow(sc.params, sc.coefficients))
    ys = [np.array(model.reconstruct(sc.params, st.cartesian[k], 0.0))
          for k in range(int(st.count)) if st.stable[k]]
    ys += [np.zeros(4), *random_starts(sc.params, N_RANDOM, seed=0)]
    return sc, [Task(sc.params, tuple(float(v) for v in y), Settle(), sc.solver) for y in ys]


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def cpu_timed(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


#: Short runs for the Dask overhead: the run itself is ~1 ms, so the difference is Dask's.
N_SHORT = 200
SHORT = Settle(window=20.0, t_max=40.0)


def run_cli(*args):
    """(wall s, CPU s of the child) of ``pendres *args`` in a subprocess (this checkout)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "pendres.cli.main", *args], check=False, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def jumps_at(scene, parameter, start, stop, rate):
    from pendres.ode_sweep import ode_sweep_scene
    r = ode_sweep_scene(scene, parameter, start, stop, rate, two_rates=False)
    return r, {d: [j["value"] for j in getattr(r, d)["jumps"]] for d in ("up", "down")}


def shift_text(a, b):
    """Largest move of matched jumps (same direction, in order) between two runs."""
    moves = [abs(x - y) for d in ("up", "down") for x, y in zip(a[d], b[d])]
    same = all(len(a[d]) == len(b[d]) for d in ("up", "down"))
    return (f"{max(moves):.2e}" if moves else "-") + ("" if same else " (different numbers of jumps)")


def sweep_checks() -> str:
    from pendres import sweeps
    from pendres.ode_sweep import DEFAULT_RATE, DELAY_EXPONENT
    from pendres.params import Axis
    fig4 = str(ROOT / "configs" / "fig4.yaml")
    run_cli("sweep", fig4, "--verify", "--verify-num", "2", "--jobs", "1")       # compile caches warm
    t_plain, c_plain = run_cli("sweep", fig4)
    load0 = os.getloadavg()[0]
    t_v1, c_v1 = run_cli("sweep", fig4, "--verify", "--verify-num", "41", "--jobs", "1")
    t_v2, c_v2 = run_cli("sweep", fig4, "--verify", "--verify-num", "41", "--jobs", "2")
    load1 = os.getloadavg()[0]
    run_cli("sweep", fig4, "--ode-sweep", "--rate", "0.01")                      # compile
    t_o, c_o = run_cli("sweep", fig4, "--ode-sweep")
    sc4 = load_scene(fig4)
    s4 = sweeps.sweep_scene(sc4, sc4.sweep)
    folds4 = ", ".join(f"{f.value:.5f}" for f in s4.folds)
    from pendres.ode_sweep import ode_sweep_scene
    pair = ode_sweep_scene(sc4, "sigma1", sc4.sweep.start, sc4.sweep.stop, DEFAULT_RATE)
    j4a = {d: [j["value"] for j in getattr(pair, d)["jumps"]] for d in ("up", "down")}
    j4b = {d: [j["value"] for j in getattr(pair.half, d)["jumps"]] for d in ("up", "down")}
    conv4 = pair.summary([f.value for f in s4.folds])
    phi = load_scene(ROOT / "configs" / "fig5.yaml", ("params.rx=0", "params.f2=0.0003"))
    s5 = sweeps.sweep_scene(phi, Axis("sigma2", -0.012, 0.004, 801))
    folds5 = sorted(f.value for f in s5.folds)
    rows5 = []
    prev = None
    for rate in (4e-7, 2e-7, 1e-7):
        _, j = jumps_at(phi, "sigma2", -0.008, 0.0, rate)
        up = j["up"][0] - folds5[1] if j["up"] else float("nan")
        down = folds5[0] - j["down"][0] if j["down"] else float("nan")
        rich = "-"
        if prev and all(len(prev[d]) == len(j[d]) == 1 for d in ("up", "down")):
            # Richardson from this rate and the one before (twice as fast): delay ~ rate^(2/3)
            c = 2.0 ** DELAY_EXPONENT - 1.0
            q_up = j["up"][0] + (j["up"][0] - prev["up"][0]) / c
            q_down = j["down"][0] + (j["down"][0] - prev["down"][0]) / c
            rich = f"{q_up - folds5[1]:+.1e} / {folds5[0] - q_down:+.1e}"
        rows5.append(f"| {rate:g} | {', '.join(f'{v:.5f}' for v in j['up']) or '-'} | {up:.2e} | "
                     f"{', '.join(f'{v:.5f}' for v in j['down']) or '-'} | {down:.2e} | "
                     f"{shift_text(prev, j) if prev else '-'} | {rich} |")
        prev = j
    fmt = lambda js: ", ".join(f"{v:.5f}" for v in js) or "-"  # noqa: E731
    speed = t_v1 / t_v2
    return f"""`pendres sweep configs/fig4.yaml --verify --verify-num 41` (subprocess, compiled caches warm;
1-minute load average {load0:.1f} before, {load1:.1f} after, on {os.cpu_count()} cores):

| run | wall time | CPU time | ratio (wall) |
|---|---|---|---|
| `pendres sweep configs/fig4.yaml` (baseline) | {t_plain:.2f} s | {c_plain:.2f} s | 1 |
| `... --verify --verify-num 41 --jobs 1` | {t_v1:.2f} s | {c_v1:.2f} s | {t_v1 / t_plain:.2f} |
| `... --verify --verify-num 41 --jobs 2` | {t_v2:.2f} s | {c_v2:.2f} s | {t_v2 / t_plain:.2f} |
| `pendres sweep configs/fig4.yaml --ode-sweep` (rates {DEFAULT_RATE:g} and {DEFAULT_RATE / 2:g}, up and down) | {t_o:.2f} s | {c_o:.2f} s | {t_o / t_plain:.2f} |

Target < 60 s for `--verify --verify-num 41`: {'met' if min(t_v1, t_v2) < 60 else 'NOT met'}
({min(t_v1, t_v2):.1f} s); speed-up of `--jobs 2` against `--jobs 1`: {speed:.2f}x (target >= 1.7x:
{'met' if speed >= 1.7 else 'NOT met'} at this load; the verification alone, the time beyond the
baseline sweep: {(t_v1 - t_plain) / max(t_v2 - t_plain, 1e-9):.2f}x; the pure-Python control above gives the
most 2 processes gave at the time). Adiabatic sweep of Fig. 4, both directions,
target < 60 s: {'met' if t_o < 60 else 'NOT met'} ({t_o:.1f} s).

Jumps of the adiabatic sweep of Fig. 4 (sigma1 from {sc4.sweep.start:g} to {sc4.sweep.stop:g} and back;
refined folds of the slow flow at {folds4}): rate {DEFAULT_RATE:g}: up {fmt(j4a['up'])}, down {fmt(j4a['down'])};
rate {DEFAULT_RATE / 2:g}: up {fmt(j4b['up'])}, down {fmt(j4b['down'])}; halving the rate moves them by at most
{shift_text(j4a, j4b)}. (Fig. 4's resonance lies outside the slow flow's validity range, a2 > 0.5:
the full equations' branches are not the slow flow's; see the verify counts of the same sweep.)
What `sweep --ode-sweep` reports of its own convergence (rates {DEFAULT_RATE:g} and {DEFAULT_RATE / 2:g}, jump
tolerance {pair.jump_tol:g}):

```
{conv4}
```

The phi resonance alone (configs/fig5.yaml with rx = 0, f2 = 0.0003: a2 <= 0.44), sigma2 from
-0.008 to 0 and back; refined folds {folds5[0]:.5f} (upper branch ends) and {folds5[1]:.5f} (lower
branch ends):

| rate | jump up | minus fold {folds5[1]:.5f} | jump down | fold {folds5[0]:.5f} minus it | move from the rate before | Richardson estimate from this rate and the one before, minus the fold (up / down) |
|---|---|---|---|---|---|---|
""" + "\n".join(rows5)


def precision_only():
    """``--precision``: re-measure only the measurement-precision part of the section (the rest
    of the section stays as its last full run wrote it)."""
    import re
    sc, tasks = fig4_tasks()
    warm(sc.params)
    text = precision_text(tasks).rstrip() + f"\n\n(This part: `python scripts/bench_verify.py --precision`; machine: {benchlib.machine()}.)\n"
    doc = benchlib.DOC.read_text()
    section = re.search(r"<!-- bench:verify -->.*?<!-- /bench:verify -->", doc, re.S)
    body = section.group(0)
    body = re.sub(r"\n### Measurement precision.*?(?=\n<!-- /bench:verify -->)", "", body, flags=re.S)
    body = body.replace("<!-- /bench:verify -->", text + "<!-- /bench:verify -->")
    benchlib.DOC.write_text(doc[:section.start()] + body + doc[section.end():])
    print(text)


def main():
    if "--precision" in sys.argv[1:]:
        return precision_only()
    checks_text = sweep_checks()
    sc, tasks = fig4_tasks()
    warm(sc.params)
    precision = precision_text(tasks)
    t_serial, serial = timed(lambda: Executor(jobs=1).run(tasks, run_task))
    c_serial, _ = cpu_timed(lambda: Executor(jobs=1).run(tasks, run_task))
    t_int = sum(r.t_end for r in serial)
    kinds = {k: sum(r.kind == k for r in serial) for k in ("steady", "modulated", "escaped", "unsettled")}
    # bare integrator over the same spans (no samples, no extrema)
    t_bare, _ = timed(lambda: [simulate(t.params, np.asarray(t.y0), TimeGrid(end=r.t_end, samples=2),
                                        t.solver, Outputs(series=(), extrema=()))
                               for t, r in zip(tasks, serial)])
    ex2 = Executor(jobs=2, warm=partial(warm, sc.params))
    t_pool, pooled = timed(lambda: ex2.run(tasks, run_task))
    same_pool = [a.as_dict() for a in pooled] == [a.as_dict() for a in serial]
    # speed-up on a longer list (pool start-up and warm-up, ~0.5 s, amortised)
    many = tasks * REPEAT
    t_many1, _ = timed(lambda: Executor(jobs=1).run(many, run_task))
    t_many2, _ = timed(lambda: ex2.run(many, run_task))
    burns = [2_000_000] * 8
    t_burn1, _ = timed(lambda: Executor(jobs=1).run(burns, burn))
    t_burn2, _ = timed(lambda: Executor(jobs=2).run(burns, burn))

    dask_rows = ""
    try:
        import distributed
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                      host="127.0.0.1", dashboard_address=None) as cluster:
            exd = Executor(scheduler=cluster.scheduler_address, warm=partial(warm, sc.params))
            exd.run(tasks[:1], run_task)             # connect once, warm the worker
            t_dask, viad = timed(lambda: exd.run(tasks, run_task))
            short = [Task(t.params, t.y0, SHORT, t.solver) for t in (tasks * N_SHORT)[:N_SHORT]]
            t_short_dask, _ = timed(lambda: exd.run(short, run_task))
        t_short, _ = timed(lambda: Executor(jobs=1).run(short, run_task))
        same_dask = [a.as_dict() for a in viad] == [a.as_dict() for a in serial]
        over = (t_short_dask - t_short) / N_SHORT
        dask_rows = (f"| same tasks on a Dask LocalCluster (1 worker, 1 thread, loopback) | "
                     f"{t_dask:.2f} s | {t_dask / t_serial:.2f} |\n")
        dask_rows += (f"| {N_SHORT} short runs (t_max = {SHORT.t_max:g}) serially | {t_short:.2f} s | "
                      f"{t_short / t_serial:.2f} |\n"
                      f"| the same {N_SHORT} short runs on the Dask LocalCluster | {t_short_dask:.2f} s | "
                      f"{t_short_dask / t_serial:.2f} |\n")
        dask_text = (f"Dask overhead per task beyond the run itself (the {N_SHORT} short runs on Dask "
                     f"minus serially, per task): {1e3 * over:.1f} ms "
                     f"(target < 20 ms: {'met' if over < 0.020 else 'NOT met'}); "
                     f"results identical to the serial run: {same_dask}.")
    except ImportError:
        dask_text = "Dask: not installed (pip install '.[cluster]'), not measured."

    load = os.getloadavg()[0]
    speedup = t_many1 / t_many2
    body = f"""## verify (`python scripts/bench_verify.py`)

Fig. 4 scene at the Fig. 3 point (sigma1 = -0.005, sigma2 = -0.03, derived coefficients):
{len(tasks)} full-ODE runs (its {len(tasks) - 1 - N_RANDOM} stable states, rest, {N_RANDOM} random starts),
each integrated until settled (default `Settle`, rtol 1e-9): {kinds['steady']} steady,
{kinds['modulated']} modulated, {kinds['unsettled']} unsettled, {kinds['escaped']} escaped;
{t_int:.0f} time units in all.

| run | wall time | ratio |
|---|---|---|
| `Executor(jobs=1)`: measure every run, serially | {t_serial:.2f} s | 1 |
| bare integrator (`simulate`, no output) over the same spans | {t_bare:.2f} s | {t_bare / t_serial:.2f} |
| `Executor(jobs=2)`: local process pool | {t_pool:.2f} s | {t_pool / t_serial:.2f} |
{dask_rows}| the task list {REPEAT} times, `Executor(jobs=1)` | {t_many1:.2f} s | {t_many1 / t_serial:.2f} |
| the task list {REPEAT} times, `Executor(jobs=2)` | {t_many2:.2f} s | {t_many2 / t_serial:.2f} |

Settled full-ODE runs per second per core: {len(tasks) / c_serial:.2f} by CPU time
({len(tasks) / t_serial:.2f} by wall time; {t_int / c_serial:.0f} time units per CPU second). The demodulation and settling tests cost
{100 * (t_serial - t_bare) / t_serial:.0f} % of a run.

Parallel speed-up on 2 processes against 1 ({len(many)} runs, pool start-up included):
{speedup:.2f}x (target >= 1.7x:
{'met' if speedup >= 1.7 else 'NOT met'}; 1-minute load average during the run {load:.1f} on
{os.cpu_count()} cores: other processes share the cores; a control, 8 pure-Python loops with
nothing shared, ran {t_burn1 / t_burn2:.2f}x faster on 2 processes than on 1 in the same run,
the most this machine gave at the time). Results identical to the serial
run: {same_pool}. {dask_text}

{COMMAND_TEXT}

""" + "\n\n" + checks_text + "\n\n" + precision
    benchlib.write_section("verify", body)


if __name__ == "__main__":
    main()
