"""A full disk and targets that may not be replaced (reliability issue, second pass, item 4
and the class "a full disk under --plot, --collect, or an immutable target"): every write
(HDF5 file, figure, batch collection, streamed run) that meets ENOSPC gives one ``Error:``
line and exit code 4, the target stays as it was and no temporary file is left; size
estimates are upper bounds of the files written.

Two ways: pure-Python fault injection (a write that raises OSError(ENOSPC): runs
everywhere) and, where mounting is allowed, a real 1 MiB tmpfs filled to the last kilobytes.
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from pendres.cli.main import cli
from conftest import subprocess_env

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
PREVIOUS = b"previous result, not HDF5"
EXIT_WRITE = 4


def _enospc(*_args, **_kw):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def _leftovers(folder: Path):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


def _one_error_line(result, target):
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0] == (f"Error: {target}: not written (No space left on device); "
                                            "an existing file of that name was left as it was"), result.output


def _run(*args):
    return CliRunner().invoke(cli, [*map(str, args)])


# ------------------------------------------------------------------ fault injection
def test_enospc_while_writing_an_hdf5_file(tmp_path, monkeypatch):
    out = tmp_path / "st.h5"
    out.write_bytes(PREVIOUS)
    monkeypatch.setattr(os, "fsync", _enospc)
    r = _run("steady", CONFIGS / "fig6.yaml", "-o", out, "-q")
    assert r.exit_code == EXIT_WRITE
    _one_error_line(r, out)
    assert out.read_bytes() == PREVIOUS and _leftovers(tmp_path) == []


def test_enospc_while_writing_a_figure(tmp_path, monkeypatch):
    import matplotlib.figure
    out, fig = tmp_path / "st.h5", tmp_path / "st.png"
    fig.write_bytes(PREVIOUS)
    real = matplotlib.figure.Figure.savefig

    def half_then_full(self, fname, *a, **kw):
        Path(fname).write_bytes(b"\x89PNG half")   # some bytes went out, then the disk filled
        _enospc()

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", half_then_full)
    r = _run("simulate", CONFIGS / "fig2.yaml", "--set", "time.end=20", "-o", out, "--plot", fig, "-q")
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", real)
    assert r.exit_code == EXIT_WRITE
    _one_error_line(r, fig)
    assert fig.read_bytes() == PREVIOUS and _leftovers(tmp_path) == []
    assert out.is_file()      # written before the figure, complete


def test_enospc_while_writing_a_collection(tmp_path, monkeypatch):
    m = tmp_path / "m.yaml"
    m.write_text(f"scene: {CONFIGS / 'fig6.yaml'}\ncommand: steady\ngrid:\n  params.c2: [0.002, 0.016]\n"
                 "output: 'c2={params.c2}.h5'\n")
    cube = tmp_path / "cube.h5"
    cube.write_bytes(PREVIOUS)
    monkeypatch.setattr(os, "fsync", _enospc)   # the points' files are built in memory too:
    r = _run("batch", m, "--folder", tmp_path / "out", "-j", 1, "-q", "--collect", cube)
    # every point fails to write its file (exit 4 each), then the collection fails likewise
    assert r.exit_code == EXIT_WRITE
    _one_error_line(r, cube)
    assert cube.read_bytes() == PREVIOUS and _leftovers(tmp_path) == []
    assert not list((tmp_path / "out").glob("*.h5*"))


def test_disk_filling_up_during_a_streamed_run(tmp_path, monkeypatch):
    """The streamed writer checks the room before each chunk: a disk that fills up during the
    run (another process) stops it with one line before HDF5 itself meets ENOSPC."""
    from pendres import files
    out = tmp_path / "sim.h5"
    out.write_bytes(PREVIOUS)
    calls = []

    def free(path):
        calls.append(path)
        return 10 ** 12 if len(calls) <= 2 else 1000   # room for the check before the run only

    monkeypatch.setattr(files, "free_bytes", free)
    r = _run("simulate", CONFIGS / "fig2.yaml", "--set", "time.end=2000", "-o", out, "-q")
    assert r.exit_code == EXIT_WRITE
    _one_error_line(r, out)
    assert out.read_bytes() == PREVIOUS and _leftovers(tmp_path) == []


def test_a_target_that_may_not_be_replaced(tmp_path, monkeypatch):
    out = tmp_path / "st.h5"
    out.write_bytes(PREVIOUS)
    real = os.replace

    def refuse(src, dst, *a, **kw):
        if Path(dst) == out:
            raise PermissionError(errno.EPERM, os.strerror(errno.EPERM))
        return real(src, dst, *a, **kw)

    monkeypatch.setattr(os, "replace", refuse)
    r = _run("steady", CONFIGS / "fig6.yaml", "-o", out, "-q")
    assert r.exit_code == EXIT_WRITE and r.output.count("\n") == 1
    assert "Operation not permitted" in r.output and "Traceback" not in r.output
    assert out.read_bytes() == PREVIOUS and _leftovers(tmp_path) == []


@pytest.mark.skipif(shutil.which("chattr") is None or os.geteuid() != 0, reason="needs chattr as root")
def test_an_immutable_target_is_refused_before_any_work(tmp_path):
    out = tmp_path / "st.h5"
    out.write_bytes(PREVIOUS)
    if subprocess.run(["chattr", "+i", str(out)], capture_output=True).returncode:
        pytest.skip("this file system has no immutable flag")
    try:
        for args in (["steady", CONFIGS / "fig6.yaml", "-o", out], ["steady", CONFIGS / "fig6.yaml", "--plot",
                                                                    out.with_suffix(".png")]):
            if args[-1] != out:
                out.with_suffix(".png").write_bytes(PREVIOUS)
                subprocess.run(["chattr", "+i", str(args[-1])], check=True)
            r = _run(*args, "-q")
            assert r.exit_code == 2 and r.output.count("\n") == 1, r.output
            assert "immutable" in r.output
    finally:
        for p in (out, out.with_suffix(".png")):
            if p.exists():
                subprocess.run(["chattr", "-i", str(p)])
    assert out.read_bytes() == PREVIOUS


# ------------------------------------------------------------------ estimates are upper bounds
@pytest.mark.parametrize("command, scene, extra", [
    ("steady", "fig6.yaml", ["--all-roots"]),
    ("steady", "fig3.yaml", []),
    ("simulate", "fig2.yaml", []),
    ("simulate", "fig2.yaml", ["--set", "time.end=50", "--set", "outputs.series=[z]"]),
    ("modulate", "fig2.yaml", []),
    ("sweep", "fig6.yaml", ["--no-cycles", "--no-family", "--set", "sweep.num=41"]),
    ("map", "fig6.yaml", ["--set", "map.x.num=21", "--set", "map.y.num=11"]),
])
def test_size_estimates_are_upper_bounds(tmp_path, command, scene, extra):
    """The estimate a command compares with the free space (limits.estimate_output_bytes)
    against the size of the file it then writes."""
    from pendres.config import load_scene
    from pendres.limits import estimate_output_bytes
    sets = [extra[i + 1] for i in range(len(extra)) if extra[i] == "--set"]
    est = estimate_output_bytes(load_scene(CONFIGS / scene, sets), command)
    out = tmp_path / "o.h5"
    r = _run(command, CONFIGS / scene, *extra, "-o", out, "-q")
    assert r.exit_code in (0, 3), r.output
    assert out.stat().st_size <= est, (out.stat().st_size, est)


# ------------------------------------------------------------------ a real full disk
@pytest.fixture
def tiny_disk(tmp_path):
    """A 1 MiB tmpfs (root only; skipped where mounting is not allowed)."""
    mnt = tmp_path / "full"
    mnt.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)],
                                           capture_output=True).returncode:
        pytest.skip("mounting a tmpfs is not allowed here")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def _fill(mnt: Path, leave: int):
    (mnt / "fill").unlink(missing_ok=True)
    free = shutil.disk_usage(mnt).free
    with open(mnt / "fill", "wb") as f:
        f.write(b"\0" * max(0, free - leave))


def _pendres(*args):
    env = subprocess_env()
    return subprocess.run([sys.executable, "-X", "faulthandler", "-m", "pendres.cli.main", *map(str, args)],
                          capture_output=True, text=True, timeout=300, env=env)


@pytest.mark.slow
def test_the_reproduction_on_a_full_tmpfs(tiny_disk):
    """steady -o on a 1 MiB tmpfs with a few kB free: was ~40 h5py tracebacks and SIGSEGV."""
    results = []
    for leave in (4096, 8192, 12288, 16384, 65536):
        _fill(tiny_disk, leave)
        r = _pendres("steady", CONFIGS / "fig6.yaml", "--set", "params.c2=0.008", "-o", tiny_disk / "st.h5", "-q")
        results.append(r.returncode)
        assert r.returncode in (0, 2, EXIT_WRITE), r.stderr
        assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) <= 1, r.stderr
        assert _leftovers(tiny_disk) == []
        (tiny_disk / "st.h5").unlink(missing_ok=True)
    assert 2 in results      # refused before any work where the estimate does not fit
    # a figure and a collection on the full disk, after the work
    _fill(tiny_disk, 120_000)
    r = _pendres("steady", CONFIGS / "fig6.yaml", "-o", tiny_disk / "st.h5", "--plot", tiny_disk / "st.png", "-q")
    assert r.returncode in (0, EXIT_WRITE) and "Traceback" not in r.stderr, r.stderr
    if r.returncode == EXIT_WRITE:
        assert r.stderr.startswith(f"Error: {tiny_disk / 'st.png'}: not written") and r.stderr.count("\n") == 1
    assert _leftovers(tiny_disk) == []
