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



#: Measured quantities of an attractor stored per run (``measured_<name>``).
_MEASURED = ("a1", "a2", "theta1", "theta2", "a1_min", "a1_max", "a2_min", "a2_max", "period",
             "t_end")


def _codes(f, name, values, names, dim):
    add_array(f, name, np.array([names.index(v) for v in values], dtype=np.int8), dims=(dim,),
              attrs={"flag_values": np.arange(len(names), dtype=np.int8),
                     "flag_meanings": " ".join(names)})


def _runs(f, prefix: str, runs, initials, dim: str) -> None:
    """Initial states and measured attractors of runs along ``dim``."""
    from .attractor import CLASSES
    from .params import SERIES
    for k in SERIES:
        add_array(f, f"{prefix}initial_{k}", np.array([y[k] for y in initials], dtype=float), dims=(dim,))
    _codes(f, f"{prefix}measured_class", [m.kind for m in runs], CLASSES, dim)
    for name in _MEASURED:
        add_array(f, f"{prefix}measured_{name}", np.array([getattr(m, name) for m in runs], dtype=float),
                  dims=(dim,))
    add_array(f, f"{prefix}nfev", np.array([m.stats.get("nfev", 0) for m in runs], dtype=np.int64),
              dims=(dim,))


def write_verify(path, result, scene, command: str | None = None) -> None:
    """A :class:`pendres.verify.Verification` to HDF5, atomically (xarray-openable).

    Dimensions ``state`` (the predicted states) and ``start`` (rest, then the
    random starts). Per state: ``a1, a2, theta1, theta2`` (predicted),
    ``stable, valid``, ``verdict`` (codes, names in ``flag_meanings``),
    ``error``; per start ``start_matches`` (-1: none); for both
    ``[start_]initial_<z|zdot|phi|phidot>``, ``[start_]measured_class`` (codes)
    and ``[start_]measured_<a1, a2, theta1, theta2, a1_min, ..., period, t_end>``
    (NaN where they do not apply) and ``[start_]nfev``. Root attributes: the
    standard ones plus ``tol``, ``seed``, ``ok``.
    """
    from .verify import VERDICTS
    states, starts = result.states, result.starts
    with atomic_file(path) as f:
        set_attrs(f, standard_attrs(scene, command))
        set_attrs(f, {"kind": "verify", "tol": result.tol, "seed": result.seed, "ok": result.ok})
        add_scale(f, "state", np.arange(len(states)), attrs={"long_name": "predicted steady state"})
        add_scale(f, "start", np.arange(len(starts)), attrs={"long_name": "start: 0 = rest, then random"})
        for name in ("a1", "a2", "theta1", "theta2", "error"):
            add_array(f, name, np.array([s[name] for s in states], dtype=float), dims=("state",))
        for name in ("stable", "valid"):
            add_array(f, name, np.array([s[name] for s in states], dtype=np.int8), dims=("state",))
        _codes(f, "verdict", [s["verdict"] for s in states], VERDICTS, "state")
        add_array(f, "start_matches",
                  np.array([-1 if s["matches"] is None else s["matches"] for s in starts], dtype=np.int64),
                  dims=("start",))
        _runs(f, "", [s["measured"] for s in states], [s["initial"] for s in states], "state")
        _runs(f, "start_", [s["measured"] for s in starts], [s["initial"] for s in starts], "start")
