"""Output files and printed records (reliability issue, items 4, 9, 10, 14): bit-identical
datasets for the same scene, strict JSON, the permissions of a replaced file, partial
results beside an existing target."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"


def pendres(*args, timeout=300):
    env = subprocess_env()
    return subprocess.run([sys.executable, "-m", "pendres.cli.main", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env)


def _contents(path):
    """Every dataset (bytes, dtype, shape) and every attribute but the run's clock and command."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                a = obj[()]
                out[name] = (a.dtype.str, a.shape, np.ascontiguousarray(a).tobytes())
                out[name + "@attrs"] = sorted((k, repr(v)) for k, v in obj.attrs.items()
                                              if k not in ("DIMENSION_LIST", "REFERENCE_LIST"))
        f.visititems(visit)
        out["@attrs"] = sorted((k, repr(v)) for k, v in f.attrs.items()
                               if k not in ("created", "command_line"))
    return out


RUNS = [("simulate", "fig2.yaml", ("--set", "time.end=500")),
        ("modulate", "fig2.yaml", ()),
        ("steady", "fig3.yaml", ()),
        ("sweep", "fig5.yaml", ("--num", "41")),
        ("map", "fig6.yaml", ("--x-num", "21", "--y-num", "11"))]


@pytest.mark.slow
@pytest.mark.parametrize("command,scene,extra", RUNS, ids=[r[0] for r in RUNS])
def test_same_scene_gives_bit_identical_datasets(tmp_path, command, scene, extra):
    """Item 4 (reproducibility): two runs of one scene, in two processes, on this machine."""
    files = []
    for k in range(2):
        out = tmp_path / f"{k}.h5"
        r = pendres(command, CONFIGS / scene, "-o", out, *extra)
        assert r.returncode == 0, r.stderr
        files.append(_contents(out))
    assert files[0].keys() == files[1].keys() and len(files[0]) > 3
    for name in files[0]:
        assert files[0][name] == files[1][name], name


def _strict_loads(text):
    def refuse(const):
        raise ValueError(f"non-standard JSON constant {const}")
    return json.loads(text, parse_constant=refuse)


def test_modulate_json_after_an_early_stop_is_strict_and_ends_where_it_stopped():
    """Item 9: max_steps stops the slow flow early; the JSON has no NaN and its final state
    is the last state reached (the series are NaN after the stop)."""
    r = pendres("modulate", CONFIGS / "fig2.yaml", "--set", "solver.max_steps=20", "--format", "json")
    assert r.returncode == 3, r.stderr
    d = _strict_loads(r.stdout)
    final = d["slow_final"]
    assert all(isinstance(final[k], float) and np.isfinite(final[k]) for k in final)
    assert d["slow_flow"]["status"] == -3 and d["t_start"] < d["t_final"] < d["t_end"]
    # the last sample reached lies at or before the stop time of the message ("stopped at t = ...")
    import re
    stop = float(re.search(r"stopped at t = ([-+0-9.eE]+)", d["slow_flow"]["message"]).group(1))
    assert d["t_final"] <= stop * (1 + 1e-12)


def test_every_json_record_is_strict():
    from pendres.records import strict, to_json
    obj = {"a": float("nan"), "b": [np.inf, -np.inf, 1.5], "c": np.array([np.nan, 2.0]),
           "d": np.float32("nan"), "e": np.int64(3)}
    assert _strict_loads(to_json(obj)) == {"a": None, "b": [None, None, 1.5], "c": [None, 2.0],
                                           "d": None, "e": 3}
    assert strict({"x": (1, float("nan"))}) == {"x": [1, None]}


def test_replacing_a_private_file_keeps_it_private(tmp_path):
    """Item 10: a 0600 target stays 0600 when replaced (and a new file gets the umask's mode)."""
    out = tmp_path / "t.h5"
    r = pendres("steady", CONFIGS / "fig3.yaml", "-o", out)
    assert r.returncode == 0, r.stderr
    mask = os.umask(0); os.umask(mask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~mask
    os.chmod(out, 0o600)
    before = out.stat().st_ino
    r = pendres("steady", CONFIGS / "fig3.yaml", "-o", out)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_ino != before            # really replaced
    assert out.stat().st_mode & 0o777 == 0o600


def test_partial_result_goes_beside_an_existing_target(tmp_path):
    """Item 14: an incomplete run does not replace a complete file."""
    out = tmp_path / "t.h5"
    r = pendres("simulate", CONFIGS / "fig2.yaml", "--set", "time.end=50", "-o", out, "-q")
    assert r.returncode == 0, r.stderr
    good = out.read_bytes()
    r = pendres("simulate", CONFIGS / "fig2.yaml", "--set", "solver.max_steps=30", "-o", out)
    assert r.returncode == 3
    partial = tmp_path / "t.partial.h5"
    assert out.read_bytes() == good
    assert str(partial) in r.stderr
    with h5py.File(partial, "r") as f:
        assert f.attrs["complete"] == 0 and f.attrs["status"] == -3
    r = pendres("modulate", CONFIGS / "fig2.yaml", "-o", out, "--set", "solver.max_steps=20")
    assert r.returncode == 3 and out.read_bytes() == good and str(partial) in r.stderr
