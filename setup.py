"""setuptools' build of pendres (the metadata are in pyproject.toml), with its compiled
kernels for the building machine.

After the sources are copied into the build folder, ``python -m pendres.warmup`` runs there
(in as many processes as there are cores, up to 4) so that numba compiles the kernels into
its cache beside those sources (``__pycache__``), and the wheel carries them: on the machine
that built it (``pip install .``), no command compiles on its first run. numba's own keys
decide whether a kernel is used: its version, the source's content and the machine (CPU
name and features); a kernel built elsewhere or by another numba is ignored and compiled on
first use, as without it.

``PENDRES_BUILD_KERNELS`` chooses: ``default`` (unset: the groups of kernels of the
commands the README shows on the shipped scenes, ``pendres.warmup.DEFAULT``), ``all`` (the
exact response's stability also needs scipy in the build environment, e.g. with pip's
``--no-build-isolation``), ``none``, or keys of ``pendres.warmup`` separated by commas (an unknown one stops the build with a
line naming it). An editable install compiles nothing
here (its kernels compile on first use, or with ``pendres warmup``); a failed compile only
leaves those kernels out of the wheel.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

#: numba's cache files (index, compiled overloads, pendres's runtime object code)
_CACHE_SUFFIXES = (".nbi", ".nbc", ".nbo")


def compile_kernels(build_lib: Path, which: str, log=print) -> bool:
    """Compile the kernels ``which`` names into numba's cache beside the sources in
    ``build_lib``; True when done. Cache files already there (an earlier build) are removed
    first, so the wheel carries only this build's."""
    package = build_lib / "pendres"
    for path in package.rglob("__pycache__/*"):
        if path.suffix in _CACHE_SUFFIXES:
            path.unlink()
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:   # not on Linux
        cores = os.cpu_count() or 1
    # the build folder first on the path (pip's isolated build environment is the rest of it)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=os.pathsep.join(p for p in (str(build_lib), env.get("PYTHONPATH")) if p),
               PYTHONDONTWRITEBYTECODE="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "pendres.warmup", "--only", which, "--jobs", str(max(1, min(4, cores)))]
    t0 = time.perf_counter()
    try:
        done = subprocess.run(cmd, cwd=build_lib, env=env, capture_output=True, text=True,
                              timeout=3600)
    except (OSError, subprocess.SubprocessError) as e:
        log(f"pendres: the kernels were not compiled at build time ({e}); they compile on first use")
        return False
    if done.returncode == 2:    # the groups asked for are not known: say so, build nothing
        said = (done.stderr.strip().splitlines() or ["?"])[-1].split("error: ", 1)[-1]
        raise SystemExit(f"PENDRES_BUILD_KERNELS={which!r}: {said}")
    if done.returncode != 0:
        tail = (done.stdout + done.stderr).strip().splitlines()[-12:]
        log("pendres: not every kernel was compiled at build time (those left compile on first "
            "use):\n  " + "\n  ".join(tail))
        return False
    log(f"pendres: kernels ({which}) compiled for this machine in {time.perf_counter() - t0:.0f} s")
    return True


class build_py_with_kernels(build_py):
    """``build_py``, then :func:`compile_kernels` into the build folder (not for an
    editable install)."""

    def run(self):
        super().run()
        which = os.environ.get("PENDRES_BUILD_KERNELS", "default").strip() or "default"
        if getattr(self, "editable_mode", False) or which == "none" or self.dry_run:
            return
        compile_kernels(Path(self.build_lib).resolve(), which,
                        log=lambda line: print(line, file=sys.stderr, flush=True))


if __name__ == "__main__":     # as setuptools runs it (``tests/test_first_run.py`` imports it)
    setup(cmdclass={"build_py": build_py_with_kernels})
