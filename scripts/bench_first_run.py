"""First run and start-up (writes the "first-run" section of docs/benchmarks.md).

Every command of the table runs as a new process, the way a user meets it:

0. after ``pip install .`` of this checkout into a fresh virtual environment (the kernels
   compiled by the build, ``setup.py``): the install timed against one with
   ``PENDRES_BUILD_KERNELS=none``, then the commands' first runs (numba's own cache, and each
   alone on a fresh ``NUMBA_CACHE_DIR``) and warm runs there;

then, without kernels compiled at install (this checkout, ``PENDRES_INSTALLED_KERNELS=0``):

1. first runs, in the order of the table, in a fresh numba cache (``NUMBA_CACHE_DIR`` a new
   empty folder): each compiles what the commands before it did not (the kernels are
   shared between commands); whether it printed the compile line is recorded;
2. the same commands again, warm (best of ``--repeat``);
3. in the same run, the cost of cycle branches: ``sweep`` of the Fig. 4 scene and a 401-point
   ``sweep sigma1`` of the Fig. 3 parameter set at sigma2 = -0.01, each with and without
   ``--cycles``, and the number of orbits, hence the cost per orbit;
4. optionally (``--warmup``) ``pendres warmup`` in another fresh cache.

Wall time and the CPU time of the process (user + system) are both given: on a shared machine
the wall time also measures the other jobs, the CPU time much less so. Figures are the minimum
over the runs.

    python scripts/bench_first_run.py [--repeat 3] [--warmup]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import benchlib
from pendres.cycles.compiled import FALLBACK

#: the commands (labels) whose periodic orbits left the compiled path for the numpy one
FELL_BACK: set = set()

ROOT = Path(__file__).resolve().parent.parent
CFG = ROOT / "configs"

#: (label, arguments after `pendres`, previous first run s, previous warm s); previous figures
#: as measured before the kernels were shared, cycles made opt-in and the compile line added
COMMANDS = [
    ("simulate fig2 -o", ["simulate", str(CFG / "fig2.yaml"), "-o", "{tmp}/a.h5"], 14.4, 1.7),
    ("modulate fig2 -o", ["modulate", str(CFG / "fig2.yaml"), "-o", "{tmp}/m.h5"], 6.7, None),
    ("steady fig3", ["steady", str(CFG / "fig3.yaml")], 7.4, 1.1),
    ("sweep fig5", ["sweep", str(CFG / "fig5.yaml")], 4.9, None),
    ("sweep fig5 --cycles", ["sweep", str(CFG / "fig5.yaml"), "--cycles"], None, None),
    ("verify fig4 sigma1=0.03", ["verify", str(CFG / "fig4.yaml"), "--set", "params.sigma1=0.03"],
     23.0, None),
    # before: the compiled 1:2 steady-state solver (STEADY12_NUMPY), its own fresh cache
    ("sweep internal12", ["sweep", str(CFG / "internal12_sweep.yaml")], 15.6, 1.04),
]

#: (label, arguments, previous default s, previous --no-cycles s)
SWEEPS = [
    ("sweep fig4", ["sweep", str(CFG / "fig4.yaml")], "14.9-16.7", "2.0-2.3"),
    ("sweep sigma1, 401 values, Fig. 3 set at sigma2 = -0.01",
     ["sweep", "sigma1", str(CFG / "fig4.yaml"), "--set", "params.sigma2=-0.01", "--num", "401"],
     "14.9", "2.5"),
]

#: What was measured when the primary model's steady-state solver lost its kernels (paired
#: runs, not this script's: the figures of the two codes side by side).
STEADY_NUMPY = (
    "The primary model's steady-state solver has no compiled kernel: its row loops (the "
    "polynomial's coefficients, the degrees, the companion matrices, the crowded rows, "
    "the seeds, Newton in Y, the states of the roots) are numpy over all rows at once. "
    "Compiled, they were seven kernels that a first `sweep configs/fig5.yaml` compiled "
    "(on a fresh cache, CPU, load about 2: 1.1 s for the first, numba's set-up included, "
    "then 0.4, 0.6, 0.4, 0.2, 0.6, 0.4 s; 3.7 s of the command's 5.2 s), and that every "
    "warm run loaded with numba (about half a second). Alternating the two codes, each on"
    " a fresh cache (3 rounds, CPU, load 2 to 7): a first `sweep configs/fig5.yaml` "
    "5.71-7.25 s before, 1.00-1.35 s after; warm, best of 3 per round, 1.28-1.41 s "
    "before, 0.93-1.42 s after (best of 4 alternating runs on warm caches: 1.24 s against"
    " 1.03 s); a `map configs/fig5.yaml` of 201 x 201 points 2.30-2.82 s before, "
    "1.92-2.53 s after (best of 4 alternating: 2.35 s against 2.25 s); the same results "
    "bitwise (the sweep's and the map's output, and `steady.solve` of 105 single points "
    "of every kind, as a batch and on two batches of 20000 random points: each row's "
    "arithmetic is the same sequence of IEEE operations as the loop's). In the commands "
    "of the table in order on one fresh cache (2 rounds), `sweep configs/fig5.yaml` took "
    "6.42-6.61 s before and 1.03-1.22 s after; the `sweep --cycles` after it, which now "
    "pays numba's set-up itself, was the same within the noise (16.0-17.8 s and 14.8-15.7"
    " s; after the first `sweep` alone, 13.8-14.8 s and 15.5-17.5 s), and so was `verify`"
    " (5.9-8.4 s, 7.7-8.4 s; warm, best of 4 alternating runs, CPU of the process and its"
    " workers, 5.82 s against 5.90 s). One point alone costs more in numpy than compiled (0.74-0.89 ms compiled, "
    "1.12-1.28 ms in numpy, best of 5 per round, 3 rounds; a library loop over single "
    "points in one process), 10000 points the same (27.0-28.2 us against 27.0-29.9 us a "
    "point).")

#: The same for the internal-1:2 model's solver (paired runs of
#: ``scripts/bench_internal12.py --commands --against DIR``, not this script's).
STEADY12_NUMPY = (
    "The internal-1:2 model's steady-state solver has no compiled kernel either: its loop "
    "over the parameter points (the closed forms of its three cases, the companion matrices "
    "of the degree-5 polynomial, Newton on the Cartesian equations, the duplicates and the "
    "ordering) is numpy over all points at once. Compiled, it was a kernel with five helpers "
    "and the model's field, which a first `sweep configs/internal12_sweep.yaml` compiled: "
    "one by one in one process on a fresh cache (CPU, load about 2), the field 0.86 s "
    "(numba's set-up included), the helpers 0.13, 0.59, 0.29 and 0.16 s, Newton's step "
    "6.0 s (numba's bindings of LAPACK's `det` and `solve`), the loop itself 6.7 s (with "
    "`eigvals`); 16.7 s all at once. Alternating the two codes, each command on a fresh cache"
    " (`python scripts/bench_internal12.py --commands --against DIR`, DIR a checkout of the "
    "compiled solver; 3 rounds, CPU, load 3.5 to 6.7): a first `sweep "
    "configs/internal12_sweep.yaml` 15.6-20.1 s before, 0.68-0.95 s after; warm (best of 3 "
    "per round) 1.04-1.13 s before, 0.62-0.71 s after; `sweep configs/internal12_saturation.yaml`"
    " 15.5-18.3 s and 0.50-0.56 s first, 0.86-1.08 s and 0.47-0.71 s warm; `steady "
    "configs/internal12_sweep.yaml` 15.2-20.8 s and 0.29-0.43 s first, 0.78-0.93 s and "
    "0.30-0.31 s warm; `modulate configs/internal12_exchange.yaml`, which compiles the "
    "integrator on the model's field, the same within the noise (4.7-5.1 s and 4.1-4.8 s "
    "first, 0.66-0.69 s and 0.57-0.91 s warm). The same results bitwise: the `--format json` "
    "output of both sweeps, of `steady --all-roots` and of a sweep with f2 = 2e-4; "
    "`steady.solve` on 20000 random points each of the generic case, of f2 = 0 and of a mix "
    "of the degenerate ones (sigma1 = c1 = 0, c1 = 0, rx = 0, c2 = f2 = 0, nu = 0), two seeds;"
    " single points of every case (continua included); the two scenes' sweeps and one with f2"
    " > 0 at 40001 points each, through their folds and branch points; with and without "
    "`NPY_DISABLE_CPU_FEATURES=X86_V4`; and the second order's states, which start from the "
    "first order's (300 random points). Each point's arithmetic is the same sequence of IEEE "
    "operations as the compiled loop's: Python's complex product and quotient written out in "
    "real arithmetic (numpy's complex multiply fuses its products where the CPU has FMA, and "
    "its complex abs and quotient round otherwise), LAPACK's eigenvalues and solves per "
    "matrix. One point costs more in numpy (1.2-1.9 ms against 0.34-0.41 ms compiled, "
    "section internal12), a whole command less.")

#: What was measured when a warm start stopped compiling numba's runtime, importing numba's
#: library modules for the kernels' environments and typing the first call's arguments in
#: Python, and when numba's compiler set-up stopped importing scipy.linalg (paired runs of
#: ``scripts/ab_timing.py``, not this script's: the figures of the two codes side by side).
WARM_LOAD = (
    "Three more things numba does at a warm start pendres does not do either: numba "
    "compiles its runtime's few functions (reference counts, atomics, the data of a memory "
    "block) with LLVM in every process, which pendres loads as object code from a file "
    "beside the kernels' cache (`jit._initialize_runtime`: written once, named by a hash "
    "of their LLVM IR, the machine and the versions); it imports the module of each of its "
    "library functions compiled into a kernel (`np.empty`'s, `numba.np.arrayobj`, with "
    "numba's string and hashing implementations) to rebuild that function's environment, "
    "whose names machine code never reads (they are filled in before anything compiles); "
    "and on a kernel's first call it types the arguments in Python, importing `numpy.ma` "
    "for its test of masked arrays, before it looks in the cache: the kernel's one "
    "overload is loaded by the signature in the cache's index when the kernel is made "
    "(`jit.preload`), and plain arrays are typed without that test (the same types: "
    "`tests/test_startup.py`). Alternating this code and the one before it (40ea007) in "
    "one run (`python scripts/ab_timing.py OLD_SRC NEW_SRC --rounds 10 --cold 3`, CPU, "
    "best of 10 and median, load 2.3 to 4): the first kernel's load from the cache with "
    "its first call 92 ms before, 31 ms after (medians 101 and 34 ms); a whole warm "
    "`simulate configs/fig2.yaml -o` 0.766 s before, 0.682 s after (medians 0.802 and "
    "0.748 s), `modulate configs/fig2.yaml -o` 0.570 and 0.536 s; numba's import the same "
    "(0.204 and 0.207 s), the integration the same (the Fig. 2 scene with every output "
    "0.151 and 0.149 s, without outputs 0.103 and 0.104 s); results bitwise the same (the "
    "Fig. 2 scene with both methods, `modulate`, the ramped kernels of `sweep "
    "configs/fig5.yaml --ode-sweep`). The warm `simulate -o` row of the table's previous "
    "run (1.04 s CPU on a quieter machine) less those 0.084 s is about 0.96 s: the 1 s "
    "target, by a few hundredths. What remains of it is numba's import (0.2-0.25 s), "
    "numpy, click, yaml, pendres's modules and h5py (0.2-0.25 s together), the "
    "integration (0.15-0.17 s), starting Python and writing the file.")

COLD_SETUP = (
    "numba's compiler set-up imports its NumPy functions' module (`numba.np.arraymath`), "
    "which at its import asks whether scipy's BLAS is there by importing "
    "`scipy.linalg.cython_blas`, and with it all of scipy.linalg; pendres answers that "
    "question during that import by whether that extension module is installed (found "
    "on scipy's path, not imported) and by numba's own test of its integer width "
    "(`jit._import_arraymath_without_scipy_linalg`; a kernel that uses BLAS or LAPACK "
    "imports scipy's modules when it compiles, as before). In the paired run above, on "
    "fresh caches (3 rounds): numba's compiler set-up as pendres meets it (the first "
    "compile of a one-line kernel, numba's import excluded) 0.71 s before, 0.31 s after "
    "(medians 0.81 and 0.46 s); a whole first `simulate configs/fig2.yaml -o` 7.8 s "
    "before, 6.2 s after (medians 8.3 and 7.7 s; the compile's own spread under that "
    "load is a second). Tried and not kept: numba's `error_model=\"numpy\"` for the "
    "kernel (no zero-division checks; bitwise the same results, since no reachable "
    "division has a zero divisor) gave no shorter compile (the kernel's compile with a "
    "short run after numba's set-up, 3 rounds, CPU: 5.8-6.1 s, against 4.4-6.9 s with "
    "numba's default). Without kernels compiled at install the 5 s target stays out of "
    "reach: the dop853 kernel's own compile is most of that first run, and Fig. 2's "
    "`simulate` uses every part of it (samples, dense output, extrema), so no part of it "
    "can move to a kernel of its own for the commands that need it; hence the build's "
    "compile.")

COMPILE_LINE = "compiling "

#: The warm start-up targets (issue 20 item 3): label of COMMANDS -> wall seconds.
STARTUP_TARGETS = {"steady fig3": 0.5, "simulate fig2 -o": 1.0}

#: Where a warm start of ``simulate fig2 -o`` goes, measured inside one process (CPU s of
#: each step, in the order the command meets them); and what ``steady fig3`` loads.
_PHASES = r"""
import json, sys, time
marks = [("start", time.process_time())]
def mark(name):
    marks.append((name, time.process_time()))
import click, yaml; mark("click, yaml")
import numpy as np; mark("numpy")
from pendres import config, jit, simulation, records; from pendres.cli import common; mark("pendres's modules")
scene = config.load_scene(sys.argv[1]); mark("reading the scene")
jit._numba_njit_loaded(); mark("import numba")
from pendres import ode
from pendres.integrate import Stepper
kernel = ode.get_kernel(scene.solver.method)
Stepper(kernel, ode.param_array(scene.params), np.full(4, 0.01), 0.0, 1e-3).run(np.array([1e-3]))
mark("the kernel from numba's cache (runtime set-up, object code)")
simulation.simulate_scene(scene); mark("the integration itself")
import h5py; from pendres import io_hdf5; mark("h5py (for -o)")
print(json.dumps([(b[0], b[1] - a[1]) for a, b in zip(marks, marks[1:])]))
"""

_STEADY_LOADS = r"""
import json, sys
from click.testing import CliRunner
from pendres.cli.main import cli
r = CliRunner().invoke(cli, ["steady", sys.argv[1]])
assert r.exit_code == 0, r.output
print(json.dumps({m: m in sys.modules for m in ("numba", "scipy", "scipy.linalg", "h5py", "matplotlib")}))
"""


def startup(cache, tmp, warm) -> list:
    """The warm start-up section's lines: the two targets against the warm rows, the
    floors of a process (python alone, with numpy), where a warm `simulate -o` spends its
    CPU, and what `steady` loads."""
    env = _env(cache, tmp)
    py = [sys.executable, "-c"]

    def floor(code):
        rows = []
        for _ in range(5):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(py + [code], check=True, env=env, cwd=tmp)
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            rows.append((wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)))
        return min(r[0] for r in rows), min(r[1] for r in rows)

    floors = [("`python -c pass`", floor("pass")), ("`python -c 'import numpy'`", floor("import numpy")),
              ("`python -c 'import numba'`", floor("import numba"))]
    phases = json.loads(subprocess.run(py + [_PHASES, str(CFG / "fig2.yaml")], check=True, env=env,
                                       cwd=tmp, capture_output=True, text=True).stdout)
    loads = json.loads(subprocess.run(py + [_STEADY_LOADS, str(CFG / "fig3.yaml")], check=True,
                                      env=env, cwd=tmp, capture_output=True, text=True).stdout)
    by_label = {label: w for (label, *_), w in zip(COMMANDS, warm)}
    lines = ["", "Warm start-up against its targets (the warm rows above, best of the runs) and the "
             "floors of any process on this machine:", "",
             "| | warm wall | warm CPU | target (wall, quiet machine) |", "|---|---|---|---|"]
    for label, target in STARTUP_TARGETS.items():
        w, c = by_label[label]
        lines.append(f"| `{label}` | {w:.2f} s | {c:.2f} s | ≤ {target:g} s |")
    for label, (w, c) in floors:
        lines.append(f"| {label} | {w:.2f} s | {c:.2f} s | |")
    total = sum(t for _, t in phases)
    lines += ["", "Where a warm `simulate configs/fig2.yaml -o` spends its CPU, step by step in one "
              f"process ({total:.2f} s in all, besides starting Python and writing the file): "
              + "; ".join(f"{name} {t:.3f} s" for name, t in phases) + ". "
              "`steady configs/fig3.yaml` of one scene loads "
              + (", ".join(m for m, on in loads.items() if on) or "none") + " of "
              + ", ".join(loads) + ": the primary model's steady states are numpy, with no "
              "kernel (importing numba and loading cached kernels would cost about three times "
              "the whole command)."]
    return lines


def _env(cache, tmp, installed=False):
    """The processes' environment: the fresh numba cache (None: numba's own, beside the
    installed sources), and Python's bytecode cached beside the sources, as an installed
    package has it (an environment that forbids writing bytecode would otherwise recompile
    every module of pendres in every process; a separate bytecode folder,
    ``PYTHONPYCACHEPREFIX``, would make the first process byte-compile numba, numpy, scipy
    and the rest again, seconds that no first run after ``pip install`` pays). Unless
    ``installed``, the kernels compiled with an install are ignored
    (``PENDRES_INSTALLED_KERNELS=0``): this checkout's own ``__pycache__`` holds whatever
    ran here without ``NUMBA_CACHE_DIR``."""
    env = dict(os.environ)
    for name in ("PYTHONDONTWRITEBYTECODE", "PYTHONPYCACHEPREFIX", "NUMBA_CACHE_DIR",
                 "PENDRES_INSTALLED_KERNELS"):
        env.pop(name, None)
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    if not installed:
        env["PENDRES_INSTALLED_KERNELS"] = "0"
    else:
        env.pop("PYTHONPATH", None)     # the environment's own pendres
    return env


def byte_compile() -> None:
    """pendres's own modules byte-compiled ahead, as ``pip install`` leaves them."""
    import compileall
    import pendres
    compileall.compile_dir(str(Path(pendres.__file__).parent), quiet=1)


def run(args, cache, tmp, python=None):
    """(wall s, cpu s, stdout, stderr) of one `pendres ARGS` process (this checkout's, or with
    ``python`` an environment's own pendres and its kernels compiled at install); a fallback
    of the cycles to the numpy path (the line ``FALLBACK`` on stderr) is recorded in
    :data:`FELL_BACK`."""
    args = [a.format(tmp=tmp) for a in args]
    for a in args:
        if a.endswith(".h5") and os.path.exists(a):
            os.remove(a)
    env = _env(cache, tmp, installed=python is not None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run([python or sys.executable, "-m", "pendres.cli.main", *args],
                       capture_output=True, text=True, env=env, cwd=tmp)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    ok = (0, 1) if args[0] == "verify" else (0,)   # verify: 1 is a verdict, not a failure
    if r.returncode not in ok or "Traceback" in r.stderr:
        raise SystemExit(f"pendres {' '.join(args)} failed ({r.returncode}): {r.stderr}")
    if FALLBACK in r.stderr:
        FELL_BACK.add(" ".join(args))
    return wall, cpu, r.stdout, r.stderr


#: the compile of the first commands' kernels, piece by piece, in one process on a fresh cache
#: (prints one JSON object): numba's set-up (its import and first compile, of a one-line
#: function made by ``pendres.jit.njit`` as every kernel of pendres is), the
#: full ODE's right-hand side, the dop853 kernel (with numba's passes' shares of its compile),
#: the collocation kernels of the cycles (warm-up's step for the primary model)
BREAKDOWN = r"""
import json, time
import numpy as np
out = {}
t = time.process_time()
from pendres import jit
jit.njit(lambda a: a[0] + 1.0)(np.ones(2))    # as pendres's kernels meet it (jit's set-up)
out["numba set-up"] = time.process_time() - t
from pendres import jit, ode, warmup
t = time.process_time()
ode.rhs_kernel(0.0, np.zeros(4), np.zeros(11), np.zeros(4))
out["right-hand side"] = time.process_time() - t
t = time.process_time()
warmup._full_ode("dop853")
out["dop853 kernel"] = time.process_time() - t
k = ode.get_kernel("dop853")
times = k.get_metadata(k.signatures[0])["pipeline_times"]["nopython"]
total = sum(v.init + v.run + v.finalize for v in times.values())
out["passes"] = sorted(((name.split("_", 1)[1], (v.init + v.run + v.finalize) / total)
                        for name, v in times.items()), key=lambda r: -r[1])[:5]
n0 = len(jit.compiled)
t = time.process_time()
warmup._cycles("primary", warmup._params(**warmup._FULL))
out["cycles"] = time.process_time() - t
wall = jit.compiled[n0:]
out["cycle kernels"] = [(q.split(".")[-1], s / sum(w for _, _, w in wall)) for _, q, s in wall]
print(json.dumps(out))
"""


def breakdown(tmp):
    cache = Path(tmp) / "numba-cache-breakdown"
    cache.mkdir()
    r = subprocess.run([sys.executable, "-c", BREAKDOWN], capture_output=True, text=True,
                       env=_env(cache, tmp), cwd=tmp)
    if r.returncode != 0:
        raise SystemExit(f"compile breakdown failed: {r.stderr}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def best(args, cache, tmp, repeat, python=None):
    rows = [run(args, cache, tmp, python) for _ in range(repeat)]
    return min(r[0] for r in rows), min(r[1] for r in rows), rows[-1]


def after_install(tmp, repeat):
    """The user's way: this checkout's files (``git ls-files``) installed by ``pip install .``
    into fresh virtual environments, once as it is (the kernels of ``pendres.warmup.DEFAULT``
    compiled by the build, ``setup.py``) and once with ``PENDRES_BUILD_KERNELS=none`` (the
    dependencies from pip's cache either way); then the table's commands in the first one:
    first runs in numba's own cache (beside the installed sources, as after ``pip install``),
    the same with ``NUMBA_CACHE_DIR`` a fresh folder (a cluster's or CI's setting: the
    installed kernels are read where they are), and warm runs. Returns a dict."""
    checkout = Path(tmp) / "checkout"
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, check=True,
                            capture_output=True, text=True).stdout.splitlines()
    for name in listed:
        if (ROOT / name).is_file():
            (checkout / name).parent.mkdir(parents=True, exist_ok=True)
            (checkout / name).write_bytes((ROOT / name).read_bytes())
    installs = {}
    for which in ("none", "default"):
        venv = Path(tmp) / f"venv-{which}"
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        env = _env(None, tmp, installed=True)
        env["PENDRES_BUILD_KERNELS"] = which
        env.pop("VIRTUAL_ENV", None)
        subprocess.run(["rm", "-rf", str(checkout / "build")], check=True)
        t0 = time.perf_counter()
        r = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", str(checkout)],
                           env=env, cwd=tmp, capture_output=True, text=True)
        installs[which] = time.perf_counter() - t0
        if r.returncode != 0:
            raise SystemExit(f"pip install ({which}) failed: {r.stderr[-2000:]}")
        print(f"pip install . (PENDRES_BUILD_KERNELS={which}): {installs[which]:.1f} s", flush=True)
    python = str(Path(tmp) / "venv-default" / "bin" / "python")
    out = {"install": installs, "first": [], "fresh": [], "warm": []}
    for label, args, *_ in COMMANDS:
        wall, cpu, _, err = run(args, None, tmp, python)
        said = any(line.startswith(COMPILE_LINE) for line in err.splitlines())
        out["first"].append((wall, cpu, said))
        print(f"installed, first {label}: {wall:.1f} s wall, {cpu:.1f} s cpu, compile line: {said}",
              flush=True)
    for label, args, *_ in COMMANDS:
        cache = Path(tmp) / f"numba-cache-installed-{len(out['fresh'])}"
        cache.mkdir()
        wall, cpu, _, err = run(args, cache, tmp, python)
        out["fresh"].append((wall, cpu, any(line.startswith(COMPILE_LINE) for line in err.splitlines())))
    for label, args, *_ in COMMANDS:
        w, c, _ = best(args, None, tmp, repeat, python)
        out["warm"].append((w, c))
        print(f"installed, warm {label}: {w:.2f} s wall, {c:.2f} s cpu", flush=True)
    return out


def n_orbits(stdout: str) -> int:
    d = json.loads(stdout)
    members = d.get("members", [d])
    return sum(len(m.get("cycles", [])) for m in members)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--warmup", action="store_true", help="also time `pendres warmup` on a cold cache")
    opts = ap.parse_args()
    loads = [os.getloadavg()[0]]
    with tempfile.TemporaryDirectory(prefix="pendres-first-") as tmp:
        installed = after_install(tmp, opts.repeat)
        loads.append(os.getloadavg()[0])
        cache = Path(tmp) / "numba-cache"
        cache.mkdir()
        byte_compile()
        first = []
        for label, args, prev_cold, prev_warm in COMMANDS:
            wall, cpu, out, err = run(args, cache, tmp)
            said = any(line.startswith(COMPILE_LINE) for line in err.splitlines())
            first.append((wall, cpu, said))
            print(f"first {label}: {wall:.1f} s wall, {cpu:.1f} s cpu, compile line: {said}", flush=True)
        loads.append(os.getloadavg()[0])
        warm = []
        for label, args, *_ in COMMANDS:
            w, c, _ = best(args, cache, tmp, opts.repeat)
            warm.append((w, c))
            print(f"warm {label}: {w:.2f} s wall, {c:.2f} s cpu", flush=True)
        loads.append(os.getloadavg()[0])
        started = startup(cache, tmp, warm)
        sweeps = []
        for label, args, *_ in SWEEPS:
            # not -q: it would silence the line of a fallback to the numpy path
            plain = best(args, cache, tmp, max(2, opts.repeat - 1))
            with_cycles = best(args + ["--cycles", "--format", "json"], cache, tmp,
                               max(2, opts.repeat - 1))
            orbits = n_orbits(with_cycles[2][2])
            sweeps.append((plain, with_cycles, orbits))
            print(f"{label}: default {plain[0]:.2f} s, --cycles {with_cycles[0]:.2f} s, "
                  f"{orbits} orbits", flush=True)
        loads.append(os.getloadavg()[0])
        parts = breakdown(tmp)
        print(f"compile breakdown: {parts}", flush=True)
        warmup = None
        if opts.warmup:
            cache2 = Path(tmp) / "numba-cache-2"
            cache2.mkdir()
            cold = run(["warmup", "-q"], cache2, tmp)
            again = run(["warmup", "-q"], cache2, tmp)
            warmup = (cold, again)
            loads.append(os.getloadavg()[0])

    from pendres import warmup as _warmup
    inst = installed["install"]
    lines = ["## First run and start-up", "",
             "Written by `python scripts/bench_first_run.py"
             + (" --warmup" if opts.warmup else "") + "`: every figure is a whole `pendres` "
             "process (or a whole `pip install`). CPU = user + system time of the process.", "",
             "**After `pip install .`**, the README's quick start: the build compiles the "
             "kernels of the commands the README shows on the shipped scenes (`setup.py`; the "
             "groups " + ", ".join(f"`{k}`" for k in _warmup.DEFAULT) + " of `pendres.warmup`, "
             "in as many processes as there are cores, up to 4) into numba's cache beside the "
             "sources, and the wheel carries them; numba's own keys (its version, the source's "
             "content, the CPU's name and features) decide that they are used, and `pendres` "
             "reads them where they are when `NUMBA_CACHE_DIR` points elsewhere "
             "(`jit._load_installed`). Here this checkout was installed into fresh virtual "
             "environments, the dependencies from pip's cache: `pip install .` took "
             f"{inst['default']:.0f} s, against {inst['none']:.0f} s with "
             "`PENDRES_BUILD_KERNELS=none` (the difference: numpy and numba in pip's build "
             "environment, and the compile). Then the commands in that environment, in this "
             "order (*first run*: numba's own cache, as a user has it; *fresh cache*: each "
             "command alone with `NUMBA_CACHE_DIR` an empty folder, as on a cluster or in CI; "
             f"*warm*: best of {opts.repeat}):", "",
             "| command | first run wall | first run CPU | compile line | fresh cache: wall "
             "| warm wall | warm CPU | target: first run ≤ 5 s |", "|---|---|---|---|---|---|---|---|"]
    for (label, args, *_), (fw, fc, said), (nw, _, nsaid), (ww, wc) in zip(
            COMMANDS, installed["first"], installed["fresh"], installed["warm"]):
        shown = " ".join(a.replace("{tmp}/", "") for a in args).replace(str(CFG) + "/", "configs/")
        lines.append(f"| `pendres {shown}` | {fw:.1f} s | {fc:.1f} s | {'yes' if said else 'no'} | "
                     f"{nw:.1f} s{' (compiled)' if nsaid else ''} | {ww:.2f} s | {wc:.2f} s | "
                     f"{'met' if max(fw, nw) <= 5 else 'not met'} |")
    lines += ["", "**Without kernels compiled at install** (an editable install, "
              "`PENDRES_BUILD_KERNELS=none`, a wheel built on another machine or by another "
              "numba, or a kernel outside the default groups), a first run compiles: "
              "*first run*: the commands in this order in a fresh numba cache "
             "(`NUMBA_CACHE_DIR` an empty folder, `PENDRES_INSTALLED_KERNELS=0`), so each "
             "compiles what the ones before it did not; *warm*: the same again, best of "
             f"{opts.repeat}. *Before*: the figures "
             "measured before the full equations had one kernel per method for every scene, "
             "before the compile line and before cycles became opt-in (a quieter machine); "
             "for the internal-1:2 sweep, with the model's compiled steady-state solver, "
             "alone on a fresh cache (below).", "",
             "| command | first run wall | first run CPU | compile line | warm wall | warm CPU "
             "| before: first run | before: warm |", "|---|---|---|---|---|---|---|---|"]
    for (label, args, prev_cold, prev_warm), (fw, fc, said), (ww, wc) in zip(COMMANDS, first, warm):
        shown = " ".join(a.replace("{tmp}/", "") for a in args).replace(str(CFG) + "/", "configs/")
        lines.append(f"| `pendres {shown}` | {fw:.1f} s | {fc:.1f} s | {'yes' if said else 'no'} | "
                     f"{ww:.2f} s | {wc:.2f} s | "
                     + (f"{prev_cold:g} s | " if prev_cold is not None else "— | ")
                     + (f"{prev_warm:g} s |" if prev_warm is not None else "— |"))
    lines += started
    lines += ["", "Cycle branches, warm, best of the runs: the sweep as it now runs by default "
              "(no cycles), with `--cycles`, and the cost of one periodic orbit "
              "((with − without) / orbits; the difference includes numba's import and the cycle "
              "kernels' load from the cache, about half a second, which the default no longer "
              "pays since its steady states need no kernel: `python scripts/bench_cycles.py` "
              "measures the cost per orbit in one process):", "",
              "| sweep | default (no cycles) | `--cycles` | orbits | per orbit | ratio | "
              "before: default (cycles) | before: `--no-cycles` |", "|---|---|---|---|---|---|---|---|"]
    for (label, args, prev_def, prev_no), (plain, cyc, orbits) in zip(SWEEPS, sweeps):
        per = (cyc[0] - plain[0]) / orbits * 1e3 if orbits else float("nan")
        lines.append(f"| {label} | {plain[0]:.2f} s | {cyc[0]:.2f} s | {orbits} | {per:.1f} ms | "
                     f"{cyc[0] / plain[0]:.1f}× | {prev_def} s | {prev_no} s |")
    lines += ["", "Compiled periodic-orbit solver: "
              + ("**fell back to the numpy path** (its check against the model's field failed) in "
                 + "; ".join(f"`pendres {a.replace(str(CFG) + '/', 'configs/')}`" for a in sorted(FELL_BACK))
                 + ": the cycle figures above are the numpy path's."
                 if FELL_BACK else "used in every run above (no fallback to the numpy path).")]
    if warmup is not None:
        (cw, cc, _, _), (aw, ac, _, _) = warmup
        lines += ["", f"`pendres warmup` (every kernel) on a fresh cache: {cw:.1f} s wall, {cc:.1f} s "
                  f"CPU; run again (everything in the cache): {aw:.1f} s wall, {ac:.1f} s CPU."]
    shares = ", ".join(f"{name.replace('_', ' ')} {share:.0%}" for name, share in parts["passes"])
    kernels = ", ".join(f"`{name}` {share:.0%}" for name, share in parts["cycle kernels"])
    lines += ["", "Where the time goes. A cold first run is numba compiling, and the compile is "
              "numba's own work (type inference, lowering to LLVM IR, and its inlining, which "
              "copies the callee's IR into every call site), little of it LLVM's. Measured piece "
              "by piece in one process on another fresh cache (same run, CPU): numba's set-up, "
              f"i.e. its first compile of anything, {parts['numba set-up']:.1f} s; the full "
              f"equations' right-hand side {parts['right-hand side']:.1f} s; the dop853 kernel "
              f"{parts['dop853 kernel']:.1f} s (numba's passes: {shares}); that is the whole "
              "compile of `simulate`. The kernel is one function: the step with its rejection "
              "loop (the 12 stages are a loop whose body is one stage input and one call of the "
              "right-hand side, not unrolled), the dense output and sampling, the extrema "
              "scanning; its helpers of every step are inlined, while the right-hand side "
              "(called at five places), the dense output's evaluation (five places) and the "
              "helpers of the first step and of a located extremum are compiled once and "
              "called, the helpers without the wrappers that would make them callable from "
              "Python (`no_cpython_wrapper`, `no_cfunc_wrapper`: most of a small function's "
              "compile; only compiled code calls them), and `min`/`max` are written out as the "
              "comparisons Python's make (numba compiles each overload of them as a function "
              "of its own). Those last three changes, alternating the old and the new code in "
              "one run (fresh caches, 3 rounds each, load 9 to 11, CPU): the dop853 kernel's "
              "compile 4.10-4.29 s before, 3.40-3.49 s after; a whole first `simulate "
              "configs/fig2.yaml -o` 5.87-6.68 s before, 5.49-5.67 s after, the `modulate` "
              "after it 3.86-4.29 s before, 3.70-3.92 s after; results bitwise the same (the "
              "Fig. 2 scene with both methods, the sweeps' ramped kernels, `modulate`), the "
              "warm integration of the Fig. 2 scene the same or faster (best of 4 rounds: "
              "139.4 ms against 142.2 ms with every output, 99.1 against 100.0 ms without). "
              "Inlined, the right-hand side was a fifth to a "
              "third of the kernel's compile; called, the integration of the Fig. 2 scene is about "
              "3 % slower (0.136 s against 0.133 s in one process, best of 5, alternating the "
              "two codes; 4 ms of the warm command), a warm `verify` the same within the noise. "
              "Tried and not kept (same kind of paired runs): the dense output with its "
              "sampling and the extrema scanning as functions called once per accepted step "
              "cut the kernel's own compile (2.5 s from 3.1 s) but cost as much in the new "
              "functions (numba's typing and lowering go about linearly with the statements "
              "compiled, plus a fixed cost per function), and the warm run was 2-5 % slower; "
              "the error norm or the stage input as calls, 1-2 % and 6-10 % slower warm; the "
              "kernel's scratch arrays passed in instead of allocated (saves numba's compile of "
              "`np.empty`, about 0.1 s), 2 % slower warm; the first step's helpers inlined, no "
              "gain; `NUMBA_OPT` 2 or 1 instead of 3, no gain (LLVM's optimisation is a small "
              "part). Nothing is compiled twice for `simulate` (one signature per kernel and "
              "helper; numba types a callee with the literal values of its arguments, the "
              "method and the dimension, so helpers are specialised per kernel, and a helper "
              "called once with a literal and once with a variable would be compiled twice). "
              "One kernel per method serves every "
              "scene and every command (absent terms are skipped at run time), and `pendres "
              "warmup` compiles them all ahead. The previous run of this script, before the "
              "right-hand side was called instead of inlined and before the cycle solve was split "
              "(load 7.8 to 11.7), had these first runs at 18.8 s CPU (`simulate`) and 30.0 s "
              "CPU (`sweep configs/fig5.yaml --cycles`); CPU times under such loads do not "
              "compare across runs, but alternating the old and the new code in one run (the "
              "dop853 kernel's compile alone, fresh caches, load 5 to 9) gave 10.3-13.3 s "
              "against 6.6-8.3 s CPU, and the cycle kernels 23.1 s against 14.1 s.", "",
              f"Without the kernels compiled at install, the 5 s target of a first run is not "
              f"reached on this machine: `simulate` took "
              f"{first[0][1]:.1f} s CPU, against {parts['numba set-up']:.1f} + "
              f"{parts['right-hand side']:.1f} + {parts['dop853 kernel']:.1f} s of compile "
              f"measured above in another process (the rest: importing, the run, the file); "
              f"`sweep configs/fig5.yaml --cycles` {first[4][1]:.1f} s CPU, against "
              f"{parts['cycles']:.1f} s for the cycle kernels alone in that measurement (below; "
              "this process also pays numba's set-up, since the `sweep` before it compiles "
              "nothing). The dop853 kernel's compile is now numba's typing "
              "and lowering of one function of about 1500 IR statements after inlining (its "
              "step, dense output and extrema scanning) and of its small helpers; a shorter "
              "compile needs fewer statements in all, not fewer specialisations (one per "
              "method already) nor the same statements in more functions. " + COLD_SETUP, "",
              "A warm start that runs a kernel is numba's import and the kernel's "
              "load from the cache (numba's runtime set-up, the object code), the table "
              "above; numba itself would first set up its whole compiler before loading a "
              "cached kernel (importing its implementation library, and scipy.linalg for a "
              "BLAS check: about 0.4 s of CPU on this machine), which pendres skips "
              "(`jit._load_cached_without_refresh`; a compile still sets it up), and makes "
              "the dispatchers of the kernels it uses only. Commands and code paths without "
              "kernels do not import numba: among them `steady`, `map` and `sweep` without "
              "`--cycles` of both models at first order. " + WARM_LOAD, "",
              STEADY_NUMPY, "",
              STEADY12_NUMPY, "",
              "The compiled cycle solver (`cycles.compiled`) compiles once per machine on the "
              "first `--cycles` (the `sweep configs/fig5.yaml --cycles` row): "
              f"{parts['cycles']:.1f} s CPU for its kernels in the measurement above, shared as "
              f"{kernels} (of their wall time). "
              "The banded elimination is two kernels of their own called from Python: the elimination once per Jacobian (`_chain`) and its replay by every solve at that Jacobian (`_chain_solve`), not linked into the bordered solve and optimised a second time there; what remains of them is mostly numba's lowering and LLVM's optimisation of their loop nests. "
              'The evaluation kernel is the model\'s right-hand side in complex arithmetic (complex-step derivatives), inlined (the slow flows\' kernels are `inline="always"`) at one call site: one loop over the Gauss points and the phase condition\'s point, and in it over the complex-step directions; it was inlined at six (with and without the Jacobian, at the Gauss points and at the phase condition\'s point), then about 30 % of the cycle kernels\' compile. '
              "The kernels allocate with `np.empty` only (each signature of numba's `np.zeros` is a compile of its own; the zeros are written where they are read), and the small LU helpers are compiled without the wrappers that would make them callable from Python. "
              "Those changes, alternating the old (`40ea007`) and the new code in one run on fresh caches (load 4 to 6 on 2 cores, CPU): the cycle kernels' compile 11.8 s against 8.6 s (`python scripts/bench_cycles.py --before 40ea007 --rounds 6`, best of 2; one more pair, per kernel: 13.0 s against 10.1 s, `evaluate` 4.0 s against 1.8 s, `condense` 2.0 against 1.6 s, `_chain` 2.0 against 1.7 s, the others the same); a whole cold `sweep configs/fig5.yaml --cycles -q` 16.1 and 18.2 s before, 14.4 and 15.3 s after (2 rounds each); results bitwise the same (the orbits' residuals, Jacobian blocks, solves and monodromy matrices of both models, and the special points, periods and multipliers of the Fig. 3-set sweep). "
              'Warm, the evaluation kernel at one call site is 5 to 15 % slower (best of 6 alternating processes: 68 against 63 us with the Jacobian, 29 against 25 us without, on the default mesh), a solve no slower (81 against 85 us), the branches of the Fig. 3-set sweep as library calls the same within the noise (0.52 against 0.54 s). '
              "Tried and not kept: the three kernels of one solve (`_condensed_border`, `_chain_solve`, `_expand`) inlined into one (one call from Python per solve instead of three): its compile 6.2 and 7.0 s against 4.1 and 4.2 s for the three (same run, CPU): LLVM's optimisation grows faster than the function. "
              "Not done: compiling half of the kernels in a second process on a cold cache. That process's own start (Python, numpy, numba, numba's set-up, pendres) is 1.3 s of CPU on this machine, and its half could at best be the four kernels after `condense` in the order of first use (about 5 s); it would save up to about 4 s of wall time on an idle 2-core machine and cost 1.3 s more CPU on a loaded one, for a second process that must be waited for before the kernels it compiles are called, stopped with the command (Ctrl-C, SIGTERM, a killed parent), silent under `-q`, and useless with a read-only cache. "
              "`pendres warmup` compiles the cycle kernels with the rest; `verify` compiles them when the scene's sweep has Hopf points (it continues their branches)."
              " Its run at a point with no cycle on the branches (the table's row, sigma1 = 0.03) then runs the slow flow from a few starts with the compiled slow-flow integration (the dopri5 kernel `modulate` compiles, 2-3 ms a run) and judges with pendres's own `find_peaks` (scipy.signal, a second of import, is not loaded): paired with the code before, warm, 2.9-4.5 s of CPU against 6.2-9.6 s (load 2.7 to 5.6), and as the first run after the commands above 3.4-4.4 s against 7.1-7.7 s (the verify section's table).", "",
              "Compiled at install time, but not ahead of time in numba's sense: numba's AOT "
              "module (`numba.pycc`) is pending deprecation with no released replacement, needs "
              "a C compiler on the installing machine (the package is pure Python, built by "
              "setuptools, with no compiled extension) and compiles for a generic CPU instead "
              "of the machine's own. The build runs numba's JIT on the building machine instead "
              "and ships its ordinary cache: portable in that a wheel taken to another CPU, "
              "Python or numba carries kernels that numba's keys reject, and that machine "
              "compiles on first use as without them. `pendres warmup` compiles every group "
              "afterwards (`PENDRES_BUILD_KERNELS=all` at the build needs scipy in its "
              "environment, for the exact response's stability)."]
    lines += ["", f"Load average during the run: {min(loads):.1f} to {max(loads):.1f} on "
              f"{os.cpu_count()} cores: the machine was shared with other jobs, so wall times "
              "are inflated by about the load over the core count and vary between runs; "
              "CPU times, and ratios within one run, are the figures to compare."]
    benchlib.write_section("first-run", "\n".join(lines))


if __name__ == "__main__":
    main()
