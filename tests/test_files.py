"""The one atomic-write helper behind io_hdf5 and plots (pendres.files.atomic_path)."""

from __future__ import annotations

import os

import pytest

from pendres.files import atomic_path


def test_success_replaces_the_target_with_usual_permissions(tmp_path):
    target = tmp_path / "out.h5"
    target.write_text("old")
    with atomic_path(target) as tmp:
        assert os.path.dirname(tmp) == str(tmp_path) and not os.path.samefile(tmp, tmp_path)
        with open(tmp, "w") as f:
            f.write("new")
        assert target.read_text() == "old"          # nothing replaced before the end
    assert target.read_text() == "new"
    mask = os.umask(0)
    os.umask(mask)
    assert (target.stat().st_mode & 0o777) == (0o666 & ~mask)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.h5"]


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_failure_keeps_the_target_and_leaves_no_temporary(tmp_path, error):
    target = tmp_path / "fig.png"
    target.write_text("previous")
    with pytest.raises(error):
        with atomic_path(target) as tmp:
            with open(tmp, "w") as f:
                f.write("half")
            raise error()
    assert target.read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]


def test_both_writers_use_it():
    # one helper: neither writer keeps a copy of the temporary-file logic
    import inspect

    from pendres import io_hdf5, plots
    for module in (io_hdf5, plots):
        src = inspect.getsource(module)
        assert "atomic_path" in src and "mkstemp" not in src and "os.replace" not in src
