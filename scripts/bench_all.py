"""Regenerate docs/benchmarks.md: run every scripts/bench_*.py, each writing its own section.

    python scripts/bench_all.py            # all of them, one after the other
    python scripts/bench_all.py steady     # only bench_steady.py (names without bench_ and .py)

Each script times its baseline in the same run and writes its section with the machine,
the versions and the date (``benchlib.write_section``); this one adds a section listing what
was run, how long each took and whether it succeeded. Scripts run one at a time in fresh
processes with this checkout's ``src`` first on PYTHONPATH, so no run shares a warm cache or
a core with another.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import benchlib  # noqa: E402


def scripts(only=()):
    found = sorted(p for p in HERE.glob("bench_*.py") if p.name != "bench_all.py")
    if only:
        found = [p for p in found if p.stem[len("bench_"):] in only]
    return found


def main(argv) -> int:
    env = dict(os.environ, PYTHONPATH=str(HERE.parent / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    rows, failed = [], 0
    for script in scripts(argv):
        print(f"== {script.name}", flush=True)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(script)], env=env)
        dt = time.perf_counter() - t0
        failed += proc.returncode != 0
        rows.append(f"| `{script.name}` | {dt:.0f} s | {'ok' if proc.returncode == 0 else f'exit {proc.returncode}'} |")
    body = ("## all (`python scripts/bench_all.py`)\n\n"
            "The scripts run for this file, one at a time, and their wall time.\n\n"
            "| script | wall time | result |\n|---|---|---|\n" + "\n".join(rows))
    if not argv:
        benchlib.write_section("all", body)
    else:
        print(body)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
