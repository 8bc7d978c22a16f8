"""Run the shipped scenes into a folder of HDF5 files, and compare two such folders.

Used to check that a refactoring leaves the numbers alone::

    # outputs of the code before the change (e.g. the main checkout)
    PYTHONPATH=/path/to/old/src python3 scripts/compare_outputs.py make /tmp/ref
    # outputs of the code after it
    PYTHONPATH=$PWD/src python3 scripts/compare_outputs.py make /tmp/new
    python3 scripts/compare_outputs.py compare /tmp/ref /tmp/new [--rtol 0] [--ignore-attr status ...]

``make`` runs each command of :data:`RUNS` with the interpreter running this
script (``python -m pendres.cli.main``), so ``PYTHONPATH`` chooses the code.
``compare`` walks every file present in both folders, dataset by dataset and
attribute by attribute, and prints one line per difference: identical
(bitwise), equal within ``--rtol`` (relative to the largest magnitude of the
dataset), or different. Attributes that record when and how a file was made
(``created``, ``command_line``, ``pendres_version``) are ignored. Exit code 0
when nothing differs beyond the tolerance, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

#: output file -> command-line arguments of ``pendres``
RUNS = {
    "simulate-fig2.h5": ["simulate", "configs/fig2.yaml"],
    "simulate-fig2-dopri5.h5": ["simulate", "configs/fig2.yaml", "--set", "solver.method=dopri5"],
    "modulate-fig2.h5": ["modulate", "configs/fig2.yaml"],
    "modulate-fig2-compare.h5": ["modulate", "configs/fig2.yaml", "--compare"],
    "modulate-fig2-paper.h5": ["modulate", "configs/fig2.yaml", "--set", "coefficients=paper"],
    "steady-fig3.h5": ["steady", "configs/fig3.yaml"],
    "sweep-fig4.h5": ["sweep", "configs/fig4.yaml"],
    "sweep-fig5.h5": ["sweep", "configs/fig5.yaml"],
    "sweep-fig6.h5": ["sweep", "configs/fig6.yaml"],
    "map-fig6.h5": ["map", "configs/fig6.yaml", "--x-num", "41", "--y-num", "31"],
}

#: attributes that say when and how a file was made, not what it holds
IGNORED_ATTRS = {"created", "command_line", "pendres_version"}

ROOT = Path(__file__).resolve().parent.parent


def make(folder: Path, only=None) -> int:
    folder.mkdir(parents=True, exist_ok=True)
    bad = 0
    for name, args in RUNS.items():
        if only and name not in only:
            continue
        quiet = ["-q"] if args[0] in ("simulate", "sweep", "map") else []
        cmd = [sys.executable, "-m", "pendres.cli.main", *args, "-o", str(folder / name), *quiet]
        r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=os.environ.copy())
        if r.returncode not in (0, 3):
            bad += 1
            print(f"{name}: exit {r.returncode}: {r.stderr.strip()}")
        else:
            print(f"{name}: written (exit {r.returncode})")
    return 1 if bad else 0


def _walk(group, prefix=""):
    import h5py
    out = {}
    for key, obj in group.items():
        path = f"{prefix}/{key}"
        if isinstance(obj, h5py.Dataset):
            out[path] = obj
        else:
            out[path + "/"] = obj
            out.update(_walk(obj, path))
    return out


def _same_value(a, b, rtol):
    import numpy as np
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return "different", f"shapes {a.shape} vs {b.shape}"
    if a.dtype.kind in "fc" and b.dtype.kind in "fc":
        if np.array_equal(a, b, equal_nan=True):
            return "identical", ""
        if not np.array_equal(np.isnan(a), np.isnan(b)):
            return "different", "NaN pattern differs"
        fin = np.isfinite(a) & np.isfinite(b)
        if not np.array_equal(a[~fin], b[~fin], equal_nan=True):
            return "different", "infinite values differ"
        scale = float(np.max(np.abs(a[fin]))) if fin.any() else 0.0
        dev = float(np.max(np.abs(a[fin] - b[fin]))) if fin.any() else 0.0
        rel = dev / scale if scale > 0 else dev
        return ("equal" if rel <= rtol else "different"), f"max |diff| / max |a| = {rel:.2e}"
    return ("identical", "") if np.array_equal(a, b) else ("different", f"{a!r} vs {b!r}")


def compare(ref: Path, new: Path, rtol: float, ignore_attrs=()) -> int:
    import h5py
    ignored = IGNORED_ATTRS | set(ignore_attrs)
    n_diff = 0
    names = sorted(p.name for p in ref.glob("*.h5"))
    missing = sorted({p.name for p in new.glob("*.h5")} ^ set(names))
    for name in missing:
        print(f"{name}: only in one folder")
        n_diff += 1
    counts = {"identical": 0, "equal": 0, "different": 0}
    for name in names:
        if not (new / name).exists():
            continue
        with h5py.File(ref / name, "r") as fa, h5py.File(new / name, "r") as fb:
            ia, ib = {"/": fa, **_walk(fa)}, {"/": fb, **_walk(fb)}
            for path in sorted(set(ia) | set(ib)):
                if path not in ia or path not in ib:
                    print(f"{name}:{path}: only in one file")
                    n_diff += 1
                    continue
                oa, ob = ia[path], ib[path]
                items = []
                if isinstance(oa, h5py.Dataset):
                    items.append((path, oa[()], ob[()]))
                keys = (set(oa.attrs) | set(ob.attrs)) - ignored
                for k in sorted(keys):
                    if k.startswith("DIMENSION_") or k in ("REFERENCE_LIST", "CLASS", "NAME"):
                        continue  # dimension-scale bookkeeping of h5py
                    if k not in oa.attrs or k not in ob.attrs:
                        print(f"{name}:{path}@{k}: only in one file")
                        n_diff += 1
                        continue
                    items.append((f"{path}@{k}", oa.attrs[k], ob.attrs[k]))
                for label, a, b in items:
                    verdict, note = _same_value(a, b, rtol)
                    counts[verdict] += 1
                    if verdict != "identical":
                        print(f"{name}:{label}: {verdict} {note}")
                    if verdict == "different":
                        n_diff += 1
    print(f"{len(names)} files: {counts['identical']} items identical, {counts['equal']} equal "
          f"within rtol {rtol:g}, {counts['different']} different; {len(missing)} unmatched files")
    return 1 if n_diff else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="what", required=True)
    m = sub.add_parser("make", help="run the shipped scenes into FOLDER")
    m.add_argument("folder", type=Path)
    m.add_argument("--only", nargs="*", help="file names of RUNS to make")
    c = sub.add_parser("compare", help="compare two folders made by `make`")
    c.add_argument("ref", type=Path)
    c.add_argument("new", type=Path)
    c.add_argument("--rtol", type=float, default=0.0,
                   help="tolerated max |diff| / max |ref| per float item (default 0: bitwise)")
    c.add_argument("--ignore-attr", nargs="*", default=(), help="further attributes to skip")
    a = ap.parse_args(argv)
    if a.what == "make":
        return make(a.folder, a.only)
    return compare(a.ref, a.new, a.rtol, a.ignore_attr)


if __name__ == "__main__":
    sys.exit(main())
