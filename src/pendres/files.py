"""Atomic file writing, shared by every writer (``io_hdf5``, ``plots``).

Everything goes to a temporary file ``.NAME.PID.RANDOM.part`` in the target's
folder (PID: the writing process), which replaces the target only when writing
succeeded (``os.replace``, atomic on one file system). A failure, Ctrl-C, SIGTERM
or SIGHUP leaves the target as it was (absent or the previous file, with its
permissions) and no temporary file behind. A process killed with SIGKILL cannot
clean up; the next writer to the same target removes the ``.NAME.*.part`` files
whose PID is no longer alive.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import stat
from pathlib import Path

from . import interrupt, limits
from .errors import PendresError, shorten


def _folder(target: Path) -> Path:
    return target.parent if str(target.parent) else Path(".")


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:   # exists, owned by someone else
        return True
    return True


def remove_stale_parts(path) -> list[Path]:
    """Remove the temporary files ``.NAME.PID.*.part`` of ``path`` left by dead processes.

    Returns the removed paths. Files of live processes (a concurrent writer) and
    files not of this pattern are left alone.
    """
    target = Path(path)
    pattern = re.compile(r"^\." + re.escape(target.name) + r"\.(\d+)\.[^.]+\.part$")
    removed = []
    try:
        entries = list(_folder(target).iterdir())
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if m and int(m.group(1)) != os.getpid() and not _pid_alive(int(m.group(1))):
            with contextlib.suppress(OSError):
                entry.unlink()
                removed.append(entry)
    return removed


def _mode_for(target: Path) -> int:
    """The permissions the new file gets: those of the file it replaces, else the umask's."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except OSError:
        return _umask_mode()


@contextlib.contextmanager
def atomic_path(path, final=None):
    """Yield the name of a temporary file that becomes ``path`` when the block succeeds.

    ``final``, if given, is called when the block has succeeded and returns the path
    the file becomes instead (e.g. a partial result's name, known only at the end).

    The rename is skipped (and the temporary file removed) when a signal was received
    during the block (:func:`pendres.interrupt.check`), even if its exception was
    swallowed somewhere inside.
    """
    import tempfile   # (and random) only when a file is written: `--help` stays as light as click
    target = Path(path)
    remove_stale_parts(target)
    dest, tmp = target, None
    try:
        # the temporary file is created and noted (removed if the process must end at once)
        # with signals held: a signal in between would leave it behind
        with interrupt.held():
            try:
                fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.", suffix=".part",
                                           dir=_folder(target))
            except OSError as exc:    # no room even for an empty file (inodes), a folder gone read-only
                if exc.errno in WRITE_ERRNOS:
                    raise WriteError(target, exc) from None
                raise
            interrupt.temporary(tmp, True)
            os.close(fd)
        os.chmod(tmp, _mode_for(target))  # mkstemp makes 0600
        yield tmp
        interrupt.check()
        dest = Path(final()) if final is not None else target
        if dest != target and dest.exists():   # else keep the target's mode (a private file's
            os.chmod(tmp, _mode_for(dest))      # partial result stays private)
        with interrupt.held():   # a signal between the rename and its note: the file is complete
            os.replace(tmp, dest)
            interrupt.note_written(dest)
    except BaseException as exc:
        if tmp is None:
            raise
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.errno in WRITE_ERRNOS:
            raise WriteError(dest, exc) from None
        if isinstance(exc, WriteError) and exc.path != str(dest):   # named after the temporary file
            raise WriteError(dest, exc.os_error) from None
        raise
    finally:
        if tmp is not None:
            interrupt.temporary(tmp, False)


#: Errors of writing a file that are the file system's, not the program's: full disk, quota,
#: file too large, I/O error, read-only file system, a target that may not be replaced.
WRITE_ERRNOS = frozenset(getattr(errno, n) for n in ("ENOSPC", "EDQUOT", "EFBIG", "EIO", "EROFS", "EPERM",
                                                     "EACCES", "ENAMETOOLONG") if hasattr(errno, n))


class WriteError(PendresError):
    """An output could not be written (full disk, ...): one line; the target is as it was."""

    def __init__(self, path, exc: OSError):
        self.path, self.os_error = str(path), exc
        reason = os.strerror(exc.errno) if exc.errno else str(exc).splitlines()[0]
        super().__init__(f"{shorten(self.path)}: not written ({reason}); "
                         "an existing file of that name was left as it was")


def probe_writable(path) -> None:
    """Create and remove a temporary file beside ``path``; raises OSError if that fails."""
    import tempfile   # as in atomic_path
    target = Path(path)
    with interrupt.held():   # a signal between creating and removing it would leave it behind
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.{os.getpid()}.", suffix=".part",
                                   dir=_folder(target))
        os.close(fd)
        os.unlink(tmp)


def free_bytes(path) -> int:
    """Free bytes on the file system that would hold ``path``."""
    import shutil
    return int(shutil.disk_usage(_folder(Path(path))).free)


#: Room kept free beside a file being written: what HDF5 writes when it closes the file
#: (metadata, the chunk index), with a wide margin.
RESERVE_BYTES = 1 << 20


def ensure_room(path, nbytes: int, reserve: int = RESERVE_BYTES) -> None:
    """Raise :class:`WriteError` (ENOSPC) unless the file system of ``path`` has room for
    ``nbytes`` more and ``reserve`` besides (checked before writing, so that a full disk
    is met here and not in the middle of a library's write)."""
    try:
        free = free_bytes(path)
    except OSError:
        return      # cannot tell: the write itself will say
    if free < nbytes + reserve:
        raise WriteError(path, OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))


def size_text(nbytes: int) -> str:
    """``1536`` -> ``'1.5 kB'``: a size as a person reads it (powers of 10)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{int(nbytes)} bytes"


def partial_path(path) -> Path:
    """Where a partial result for ``path`` goes: ``t.h5`` -> ``t.partial.h5``."""
    p = Path(path)
    return p.with_name(p.stem + ".partial" + p.suffix)


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def name_problem(path) -> str | None:
    """Why ``path`` cannot name an output file here, or None: a component longer than
    ``limits.MAX_NAME_BYTES`` or a path longer than ``limits.MAX_PATH_BYTES`` (UTF-8 bytes),
    a name that is not UTF-8 (HDF5 stores names and attributes as UTF-8) or holds a NUL.
    Checked before any work, so that a run never fails only when it writes."""
    text = os.fspath(path)
    if "\0" in text:
        return "a name without NUL characters"
    try:
        data = text.encode("utf-8")
    except UnicodeEncodeError:
        return "a UTF-8 file name"
    if len(data) > limits.MAX_PATH_BYTES:
        return f"a path of at most {limits.MAX_PATH_BYTES} bytes (this one has {len(data)})"
    longest = max((len(part.encode("utf-8")) for part in Path(text).parts), default=0)
    if longest > limits.MAX_NAME_BYTES:
        return (f"file and folder names of at most {limits.MAX_NAME_BYTES} bytes "
                f"(one has {longest})")
    return None


_FS_IOC_GETFLAGS = 0x80086601
_FS_IMMUTABLE_FL, _FS_APPEND_FL = 0x10, 0x20


def cannot_replace(path) -> bool:
    """True when ``path`` is a file marked immutable or append-only (Linux ``chattr +i``/``+a``):
    renaming onto it fails (EPERM) even for its owner, so the run is refused before any work."""
    import fcntl
    import struct
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return False
    try:
        flags = struct.unpack("i", fcntl.ioctl(fd, _FS_IOC_GETFLAGS, struct.pack("i", 0)))[0]
    except OSError:   # a file system without these flags
        return False
    finally:
        os.close(fd)
    return bool(flags & (_FS_IMMUTABLE_FL | _FS_APPEND_FL))
