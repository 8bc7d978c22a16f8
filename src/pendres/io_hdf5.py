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


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


# --------------------------------------------------------------------------- one writer per result

def write(path, result, scene=None, command: str | None = None):
    """Write ``result`` to the HDF5 file ``path`` atomically, with the provenance of ``scene``.

    The one writer of every result type (the layout of each is below):
    :class:`~pendres.steady.SteadyStates` (one parameter point),
    :class:`~pendres.sweeps.Sweep` / ``Family`` / ``CountMap``,
    :class:`~pendres.modulation.Modulation` / ``Comparison``, and a
    :class:`~pendres.simulation.TrajectoryStream` (a run not yet made: it is driven
    here and streamed into the file chunk by chunk; the Trajectory it returns is
    returned). Returns None for the others.
    """
    kind = type(result).__name__
    if kind == "TrajectoryStream":
        return _write_stream(path, result, scene, command)
    try:
        layout = _LAYOUTS[kind]
    except KeyError:
        raise TypeError(f"no HDF5 layout for a {kind}") from None
    scales, arrays, attrs = layout(result, scene)
    with atomic_file(path) as f:
        set_attrs(f, standard_attrs(scene, command))
        set_attrs(f, attrs)
        for name, data, scale_attrs in scales:
            add_scale(f, name, data, attrs=scale_attrs)
        for name, data, dims, a in arrays:
            add_array(f, name, data, dims=dims, attrs=a)
    return None


#: Attributes of a 0/1 flag variable (CF conventions).
FLAG = {"flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "no yes"}


def _steady_layout(states, scene=None):
    """Every state of one parameter point: dimensions ``root`` (by a2 ascending), ``eigenvalue``."""
    from .models import get
    n = int(states.count)
    valid = get(getattr(scene, "model", None)).valid_max
    attrs = {"kind": "steady_states", "continuum": bool(states.continuum),
             "valid_a1_max": valid["a1"], "valid_a2_max": valid["a2"]}
    scales = [("root", np.arange(n), {"long_name": "steady state, by a2 ascending"}),
              ("eigenvalue", np.arange(4), {"long_name": "by decreasing real part"})]
    arrays = [(name, getattr(states, name)[:n], ("root",), {"units": units})
              for name, units in (("a1", "1"), ("a2", "rad"), ("theta1", "rad"), ("theta2", "rad"))]
    arrays += [(name, getattr(states, name)[:n].astype(np.int8), ("root",), None)
               for name in ("stable", "marginal", "routh_hurwitz", "valid")]
    arrays += [("residual", states.residual[:n], ("root",), None),
               ("max_real", states.max_real[:n], ("root",), None),
               ("eigenvalue_real", states.eigenvalues[:n].real, ("root", "eigenvalue"), None),
               ("eigenvalue_imag", states.eigenvalues[:n].imag, ("root", "eigenvalue"), None)]
    return scales, arrays, attrs


def _sweep_layout(result, scene=None):
    """A Sweep or a Family. Dimensions: the swept parameter (its values), ``branch``,
    ``fold``, ``change`` and, for a family, the family parameter first. With a family the
    root attribute of the family parameter is the scene's value; the members' values
    are the family coordinate."""
    from .folds import CHANGE_KINDS
    fam = result if type(result).__name__ == "Family" else None
    sweeps = fam.sweeps if fam else (result,)
    s0 = sweeps[0]
    p = s0.parameter
    lead = (fam.parameter,) if fam else ()
    nb = max(max(s.n_branches for s in sweeps), 0)
    nf = max(len(s.folds) for s in sweeps)
    nc = max(len(s.changes) for s in sweeps)
    scales = [(fam.parameter, fam.values, None)] if fam else []
    scales += [(p, s0.values, None), ("branch", np.arange(nb), None), ("fold", np.arange(nf), None),
               ("change", np.arange(nc), None)]

    def stack(fn, shape, fill, dtype=float):
        out = np.full((len(sweeps),) + shape, fill, dtype=dtype)
        for j, s in enumerate(sweeps):
            a = np.asarray(fn(s))
            out[(j,) + tuple(slice(0, n) for n in a.shape)] = a
        return out if fam else out[0]

    arrays = []
    units = {"a1": "amplitude of z (eq. 48)", "a2": "amplitude of phi (eq. 49)",
             "theta1": "modified phase theta1, rad", "theta2": "modified phase theta2, rad"}
    n = s0.values.size
    lookup = {id(s): s.branch_arrays() for s in sweeps}
    for name, desc in units.items():
        arrays.append((name, stack(lambda s: lookup[id(s)][name], (n, nb), np.nan),
                       lead + (p, "branch"), {"long_name": desc + ", per branch; NaN where absent"}))
    for name in ("stable", "marginal"):
        arrays.append((name, stack(lambda s: lookup[id(s)][name], (n, nb), 0, np.int8),
                       lead + (p, "branch"), {**FLAG, "long_name": f"{name} steady state (1) or not"}))
    arrays.append(("count", stack(lambda s: np.asarray(s.states.count), (n,), 0, np.int16),
                   lead + (p,), {"long_name": "number of steady states"}))
    arrays.append(("n_stable", stack(lambda s: np.asarray(s.states.stable, bool).sum(-1), (n,), 0,
                                     np.int16), lead + (p,), {"long_name": "number of stable steady states"}))
    arrays.append(("branch_curve", stack(lambda s: s.curve_of_branch(), (nb,), -1, np.int64),
                   lead + ("branch",), {"long_name": "curve (branches joined through folds) of each branch"}))
    for name in ("value", "a1", "a2", "theta1", "theta2"):
        out_name = f"fold_{p}" if name == "value" else f"fold_{name}"
        arrays.append((out_name, stack(lambda s: [getattr(f, name) for f in s.folds], (nf,), np.nan),
                       lead + ("fold",), {"long_name": f"{name} at the fold (saddle-node)"}))
    for j in (0, 1):
        arrays.append((f"fold_branch_{j}", stack(lambda s: [f.branches[j] for f in s.folds], (nf,), -1,
                                                   np.int64), lead + ("fold",),
                       {"long_name": "one of the two branches that meet at the fold"}))
    arrays.append(("fold_side", stack(lambda s: [f.side for f in s.folds], (nf,), 0, np.int8),
                   lead + ("fold",), {"long_name": "+1: the branches exist above the fold value, -1: below"}))
    arrays.append(("fold_converged", stack(lambda s: [f.converged for f in s.folds], (nf,), 0, np.int8),
                   lead + ("fold",), {**FLAG, "long_name": "Newton on (f = 0, det J = 0) converged"}))
    arrays.append((f"change_{p}", stack(lambda s: [c.value for c in s.changes], (nc,), np.nan),
                   lead + ("change",), {"long_name": "parameter value of a stability change"}))
    for name in ("a1", "a2"):
        arrays.append((f"change_{name}", stack(lambda s: [getattr(c, name) for c in s.changes], (nc,), np.nan),
                       lead + ("change",), {"long_name": f"{name} at the stability change"}))
    arrays.append(("change_branch", stack(lambda s: [c.branch for c in s.changes], (nc,), -1, np.int64),
                   lead + ("change",), {"long_name": "branch whose stability changes"}))
    arrays.append(("change_kind", stack(lambda s: [CHANGE_KINDS.index(c.kind) for c in s.changes],
                                        (nc,), -1, np.int8), lead + ("change",),
                   {"flag_values": np.arange(len(CHANGE_KINDS), dtype=np.int8),
                    "flag_meanings": " ".join(CHANGE_KINDS), "long_name": "kind of stability change"}))
    attrs = {"kind": "family sweep" if fam else "sweep", "sweep_parameter": p}
    if fam:
        attrs["family_parameter"] = fam.parameter
    return scales, arrays, attrs


def _map_layout(m, scene=None):
    scales = [(m.y, m.y_values, None), (m.x, m.x_values, None)]
    arrays = [("count", m.count, (m.y, m.x), {"long_name": "number of steady states"}),
              ("n_stable", m.stable, (m.y, m.x), {"long_name": "number of stable steady states"})]
    return scales, arrays, {"kind": "map", "map_x": m.x, "map_y": m.y}


def _modulation_layout(result, scene):
    """A Modulation (or a Comparison: its modulation, and the errors E_j as attributes)."""
    comparison = result if type(result).__name__ == "Comparison" else None
    mod = comparison.modulation if comparison is not None else result
    attrs = {f"initial_{k}": getattr(scene.initial, k) for k in ("z", "zdot", "phi", "phidot")}
    attrs.update({"kind": "modulation", "complete": mod.complete, "status": mod.status,
                  "message": mod.message, "steps": mod.nsteps, "nfev": mod.nfev,
                  "rtol": scene.solver.rtol, "atol": scene.solver.atol,
                  "subtract_forced": mod.subtract_forced})
    if comparison is not None:
        attrs.update(comparison.as_dict())
    scales = [("t", mod.t, {"long_name": "dimensionless time tau"})]
    arrays = [(name, getattr(mod, name), ("t",), {"long_name": long_name})
              for name, long_name in (("a1", "amplitude of z (slow flow)"),
                                      ("a2", "amplitude of phi (slow flow)"),
                                      ("theta1", "modified phase of z, eq. (41), rad in (-pi, pi]"),
                                      ("theta2", "modified phase of phi, eq. (41), rad in (-pi, pi]"))]
    return scales, arrays, attrs


_LAYOUTS = {"SteadyStates": _steady_layout, "Sweep": _sweep_layout, "Family": _sweep_layout,
            "CountMap": _map_layout, "Modulation": _modulation_layout,
            "Comparison": _modulation_layout}


def _write_stream(path, stream, scene, command):
    """Drive a TrajectoryStream into ``path``: ``t`` (a dimension scale) and the asked series
    over it; for each asked extremum ``<name>_extrema_t`` (a dimension scale) and
    ``<name>_extrema`` over it; the run's statistics as root attributes at the end."""
    outputs = scene.outputs
    # append-only file: no raw-data chunk cache, which would otherwise keep
    # growing with the file and make memory depend on the run length
    with atomic_file(path, rdcc_nbytes=0) as f:
        attrs = standard_attrs(scene, command)
        attrs.update(stream.initial_attrs())
        set_attrs(f, attrs)
        ds = {}
        if outputs.series:
            ds["t"] = add_scale(f, "t", np.empty(0), chunked=True,
                                attrs={"long_name": "dimensionless time tau"})
            for name in outputs.series:
                ds[name] = add_array(f, name, np.empty(0), dims=("t",), chunked=True)
        for name in outputs.extrema:
            ds[f"{name}_extrema_t"] = add_scale(
                f, f"{name}_extrema_t", np.empty(0), chunked=True,
                attrs={"long_name": f"times of the local maxima and minima of {name}"})
            ds[f"{name}_extrema"] = add_array(
                f, f"{name}_extrema", np.empty(0), dims=(f"{name}_extrema_t",), chunked=True,
                attrs={"long_name": f"{name} at its local maxima and minima"})

        def on_series(t, columns):
            append(ds["t"], t)
            for name, values in columns.items():
                append(ds[name], values)

        def on_extrema(name, times, values):
            append(ds[f"{name}_extrema_t"], times)
            append(ds[f"{name}_extrema"], values)

        traj = stream.run(on_series, on_extrema)
        set_attrs(f, stream.run_attrs(traj))
    return traj
