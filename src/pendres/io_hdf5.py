"""HDF5 output: the only module that imports h5py.

Files are written atomically: everything goes to a temporary file in the
target's folder, which replaces the target only when writing succeeded. A
failure or Ctrl-C leaves the target as it was (absent or the previous file).
Coordinates are stored as HDF5 dimension scales so that both h5py and
``xarray.open_dataset(path, engine="h5netcdf")`` read the file.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import tempfile
from pathlib import Path

import h5py
import numpy as np

from . import __version__


@contextlib.contextmanager
def atomic_file(path, **h5py_options):
    """Yield an open, writable ``h5py.File`` that becomes ``path`` on success.

    ``h5py_options`` go to ``h5py.File`` (e.g. ``rdcc_nbytes=0`` for files
    that are only appended to, so the chunk cache does not grow with them).
    """
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent or ".")
    os.close(fd)
    os.chmod(tmp, _umask_mode())  # mkstemp makes 0600; give the file the usual permissions
    try:
        with h5py.File(tmp, "w", **h5py_options) as f:
            yield f
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _attr_value(v):
    if v is None:
        return "none"
    if isinstance(v, (bool, np.bool_)):
        return np.int8(bool(v))
    if isinstance(v, (list, tuple)):
        if all(isinstance(x, str) for x in v):
            return ",".join(v)
        return np.asarray(v, dtype=float)
    return v


def set_attrs(obj, attrs: dict) -> None:
    for k, v in attrs.items():
        obj.attrs[k] = _attr_value(v)


def standard_attrs(scene=None, command: str | None = None) -> dict:
    """Provenance every pendres file carries."""
    attrs = {
        "pendres_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
    if command:
        attrs["command_line"] = command
    if scene is not None:
        attrs.update(scene.params.attrs())
        attrs["coefficients"] = scene.coefficients
        attrs["scene_yaml"] = scene.source or ""
        if scene.path:
            attrs["scene_path"] = str(scene.path)
    return attrs


def add_scale(f, name: str, data, chunked: bool = False, attrs: dict | None = None):
    """A 1-D coordinate stored as a dimension scale."""
    ds = add_array(f, name, data, chunked=chunked, attrs=attrs)
    ds.make_scale(name)
    return ds


def add_array(f, name: str, data, dims=(), chunked: bool = False, attrs: dict | None = None):
    """A dataset whose axes are attached to the named scales (already in ``f``)."""
    data = np.asarray(data)
    kw = {}
    if chunked:
        kw = dict(maxshape=(None,) + data.shape[1:], chunks=True)
    ds = f.create_dataset(name, data=data, **kw)
    for axis, dim in enumerate(dims):
        ds.dims[axis].attach_scale(f[dim])
    if attrs:
        set_attrs(ds, attrs)
    return ds


def append(ds, values) -> None:
    """Append along the first axis of a chunked dataset."""
    values = np.asarray(values)
    n = ds.shape[0]
    ds.resize(n + values.shape[0], axis=0)
    ds[n:] = values


def read(path) -> dict:
    """Every dataset and the root attributes of a pendres file (small files)."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
        f.visititems(visit)
        out["attrs"] = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    return out


def read_attr(path, name: str, default=None):
    """One root attribute of a file (``default`` when absent); OSError if not HDF5."""
    with h5py.File(path, "r") as f:
        v = f.attrs.get(name, default)
    return v.decode() if isinstance(v, bytes) else v


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask
