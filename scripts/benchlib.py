"""Shared plumbing of the benchmark scripts: machine description and the
section of docs/benchmarks.md that each script owns."""

from __future__ import annotations

import os
import platform
import re
import time
from pathlib import Path

DOC = Path(__file__).resolve().parent.parent / "docs" / "benchmarks.md"
HEADER = """# Benchmarks

Each section is written by the script named in it (`python scripts/bench_*.py`);
speeds are given as ratios against a baseline timed in the same run.
"""


def machine() -> str:
    import numpy
    import scipy
    try:
        import numba
        nb = numba.__version__
    except ImportError:  # pragma: no cover
        nb = "absent"
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        load = os.getloadavg()[0]
        # the benchmark itself keeps about one core busy; beyond one load unit per core other
        # processes compete, which slows the compiled code less than scipy's Python loops
        busy = f"; load average {load:.1f} when written" + (
            " (busy machine: times are inflated, ratios to scipy too high)"
            if load > (os.cpu_count() or 1) else "")
    except OSError:  # pragma: no cover
        busy = ""
    return (f"{cpu}, {os.cpu_count()} cores; Python {platform.python_version()}, "
            f"numpy {numpy.__version__}, scipy {scipy.__version__}, numba {nb}; "
            f"measured {time.strftime('%Y-%m-%d')}{busy}")


def best_of(fn, repeat: int = 3) -> float:
    """Best wall time of ``repeat`` calls, seconds."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def write_section(name: str, body: str) -> None:
    """Replace (or add) the section ``name`` of docs/benchmarks.md."""
    DOC.parent.mkdir(parents=True, exist_ok=True)
    text = DOC.read_text() if DOC.exists() else HEADER
    block = f"<!-- bench:{name} -->\n{body.rstrip()}\n\nMachine: {machine()}.\n<!-- /bench:{name} -->"
    pattern = re.compile(rf"<!-- bench:{name} -->.*?<!-- /bench:{name} -->", re.S)
    text = pattern.sub(lambda _: block, text) if pattern.search(text) else text.rstrip() + "\n\n" + block + "\n"
    DOC.write_text(text)
    print(body)
