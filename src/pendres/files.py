"""Atomic file writing, shared by every writer (``io_hdf5``, ``plots``).

Everything goes to a temporary file in the target's folder, which replaces the
target only when writing succeeded (``os.replace``, atomic on one file system). A
failure or Ctrl-C leaves the target as it was (absent or the previous file) and
no temporary file behind.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path):
    """Yield the name of a temporary file that becomes ``path`` when the block succeeds."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent or ".")
    os.close(fd)
    os.chmod(tmp, _umask_mode())  # mkstemp makes 0600; give the file the usual permissions
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask
