"""The test suite's time as CI meets it (writes the "suite" section of docs/benchmarks.md).

A clean clone of this repository's HEAD in a temporary folder, then exactly the steps of
``.ci/run``, each timed as a whole process (wall, and the CPU of the process and its children):

1. a new virtual environment and the README's install of the test extras (``pip install '.[test]'``),
   whose build compiles the default groups of kernels (``setup.py``);
2. the README's test command ``python3 -m pytest -q`` on that fresh install's numba cache (the
   other kernels are compiled by the suite's warm-up, once, before its workers start);
3. the same command again, warm: the difference to 2 is what compiling costs the suite;
4. the fast part under ``NPY_DISABLE_CPU_FEATURES=X86_V4`` (numpy dispatching as on an AVX2-only CPU).

Any failing step stops the script with its output (nothing is written then).

    python scripts/bench_suite.py
"""

from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import benchlib

ROOT = Path(__file__).resolve().parent.parent
#: the previous clean-clone run of this script (bf9b62b: the same steps, two pytest-xdist workers)
BEFORE = ("7fb79cc, the same steps, before the build compiled any kernel: the install 89 s (1.5 min) "
          "wall; `python3 -m pytest -q` on a cold cache 310 s (5.2 min) wall, 592 s CPU, 1143 passed, "
          "1 xfailed in 275.33 s by pytest's count; warm 265 s (4.4 min) wall, 504 s CPU; the fast part "
          "under X86_V4 107 s (1.8 min), 1024 passed, 1 xfailed")


def timed(cmd: str, cwd: Path, env: dict) -> tuple[float, float, str]:
    """(wall s, CPU s of the children, output) of ``cmd`` run by bash in ``cwd``; exits on failure."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(["bash", "-c", cmd], cwd=cwd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    out = p.stdout + p.stderr
    if p.returncode != 0:
        sys.exit(f"`{cmd}` failed (exit {p.returncode}):\n{out[-4000:]}")
    return wall, cpu, out


def summary(out: str) -> str:
    """pytest's last line (counts and its own time)."""
    lines = [ln.strip() for ln in out.splitlines() if re.search(r"\b(passed|failed)\b", ln)]
    return lines[-1] if lines else "?"


def main() -> int:
    loads = [os.getloadavg()[0]]
    with tempfile.TemporaryDirectory(prefix="pendres-suite-") as tmp:
        clone = Path(tmp) / "p"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=clone, check=True,
                              capture_output=True, text=True).stdout.strip()
        env = {k: v for k, v in os.environ.items()
               if k not in ("VIRTUAL_ENV", "PYTHONPATH", "NUMBA_CACHE_DIR", "NPY_DISABLE_CPU_FEATURES")}
        venv = Path(tmp) / "venv"
        env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
        rows = []
        # the venv first, in a process of its own: a later `python3` must be looked up anew on PATH
        w0, c0, _ = timed(f"python3 -m venv {venv}", clone, env)
        w, c, _ = timed("python3 -m pip install -q '.[test]'", clone, env)
        w, c = w + w0, c + c0
        rows.append(("install: `python3 -m venv` and `python3 -m pip install '.[test]'`", w, c, ""))
        loads.append(os.getloadavg()[0])
        w, c, out = timed("python3 -m pytest -q", clone, env)
        rows.append(("`python3 -m pytest -q`, cold numba cache (what CI runs)", w, c, summary(out)))
        loads.append(os.getloadavg()[0])
        cold = w
        w, c, out = timed("python3 -m pytest -q", clone, env)
        rows.append(("the same again, warm cache", w, c, summary(out)))
        loads.append(os.getloadavg()[0])
        warm = w
        x86 = dict(env, NPY_DISABLE_CPU_FEATURES="X86_V4")
        w, c, out = timed('python3 -m pytest -q -m "not slow"', clone, x86)
        rows.append(('`NPY_DISABLE_CPU_FEATURES=X86_V4 python3 -m pytest -q -m "not slow"`', w, c, summary(out)))
        loads.append(os.getloadavg()[0])
    lines = [
        "## suite: the tests as CI runs them (`python scripts/bench_suite.py`)",
        "",
        f"A clean clone of {head} in a temporary folder, then the steps of `.ci/run`, each a whole "
        "process (CPU: user + system of it and its children). The suite runs on two pytest-xdist "
        "workers (`addopts` in pyproject.toml). The install's build compiles the default groups of "
        "kernels (`setup.py`, `pendres.warmup.DEFAULT`); the suite's warm-up compiles the others "
        "once, shared between one process per worker, before the workers start.",
        "",
        "| step | wall | CPU | pytest's summary |",
        "|---|---|---|---|",
    ]
    for what, w, c, s in rows:
        lines.append(f"| {what} | {w:.0f} s ({w / 60:.1f} min) | {c:.0f} s | {s} |")
    lines += [
        "",
        f"Compiling what the install did not costs the suite about {cold - warm:.0f} s of wall time "
        f"(cold − warm). Target: the suite ≤ 5 min on a cold cache on this machine (2 cores): "
        f"{cold / 60:.1f} min after the install, {(cold + rows[0][1]) / 60:.1f} min with it.",
        "",
        f"Before (the previous round's clean-clone run): {BEFORE}.",
        "",
        "Load average at the start and after each step: " + ", ".join(f"{x:.1f}" for x in loads) + ".",
    ]
    benchlib.write_section("suite", "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
