"""Figures. The only package that imports matplotlib, and only when a plot is asked for.

Each module draws one kind of figure from a result object; :func:`save` writes
it atomically in the format the file name asks for.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path) -> None:
    """Save ``fig`` to ``path`` (.png, .pdf, .svg) via a temporary file, then close it."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=target.parent or ".")
    os.close(fd)
    os.chmod(tmp, _umask_mode())  # mkstemp makes 0600; give the file the usual permissions
    try:
        fig.savefig(tmp, dpi=150, bbox_inches="tight", format=target.suffix.lstrip(".").lower())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    finally:
        pyplot().close(fig)


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask
