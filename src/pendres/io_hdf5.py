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

import h5py
from functools import partial

import numpy as np

from . import __version__
from .files import atomic_path, ensure_room
from .kinds import (
    CHANGE_KINDS, CLASSES, FAILED, CURVE_KINDS, CYCLE_KEYS, CYCLE_KINDS as SPECIAL_KINDS, HOPF_KINDS,
    EXACT_KEYS, LABELS, POINT_KINDS as _POINTS, QUANTITIES, TORUS_KINDS, VERDICTS)
from .models import get
from .params import DEPENDENT, SERIES


@contextlib.contextmanager
def atomic_file(path, final=None, in_memory: bool = True, **h5py_options):
    """Yield an open, writable ``h5py.File`` that becomes ``path`` on success
    (:func:`pendres.files.atomic_path`).

    ``in_memory`` (the default, for results that are in memory anyway): the file is
    built in memory and its bytes are then written by Python, so that a full disk or
    another write error is one clean ``OSError`` (then :class:`pendres.files.WriteError`)
    rather than a failure inside HDF5's own flushing, which leaves h5py's objects broken
    (a flood of "Exception ignored" tracebacks, then a segmentation fault at exit).
    Otherwise (a file streamed chunk by chunk, larger than memory) HDF5 writes the
    temporary file itself; the command's free-space check before the run
    (``limits.estimate_output_bytes``, an upper bound) is what keeps that from a full disk.

    ``h5py_options`` go to ``h5py.File`` (e.g. ``rdcc_nbytes=0`` for files
    that are only appended to, so the chunk cache does not grow with them).
    ``final`` as in :func:`~pendres.files.atomic_path` (the name chosen at the end).
    """
    if not in_memory:
        with atomic_path(path, final) as tmp:
            with h5py.File(tmp, "w", **h5py_options) as f:
                yield f
        return
    import io
    buffer = io.BytesIO()
    with h5py.File(buffer, "w", **h5py_options) as f:
        yield f
    with atomic_path(path, final) as tmp:
        ensure_room(tmp, buffer.getbuffer().nbytes, reserve=0)   # Python's write fails cleanly anyway
        with open(tmp, "wb") as out:
            out.write(buffer.getbuffer())
            out.flush()
            os.fsync(out.fileno())   # a delayed write error (NFS, quotas) shows here, not after the rename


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


def standard_attrs(scene=None, command: str | None = None, coordinates=()) -> dict:
    """Provenance every pendres file carries. The scene's parameters are attributes
    except those among ``coordinates`` (the file's own variables: a swept parameter varies
    along its coordinate) and the parameter tied to one of them by eq. (35)."""
    attrs = {
        "pendres_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
    if command:
        attrs["command_line"] = command
    if scene is not None:
        params = scene.params.attrs()
        drop = set(coordinates) & set(params)
        drop |= {q for pair in DEPENDENT if pair & drop for q in pair}
        attrs.update({k: v for k, v in params.items() if k not in drop})
        attrs["coefficients"] = scene.coefficients
        attrs["order"] = int(getattr(scene, "order", 1))   # of the slow flow's expansion
        attrs["scene_yaml"] = scene.source or ""
        if scene.path:
            attrs["scene_path"] = str(scene.path)
    return attrs


# --------------------------------------------------------------------------- CF attributes

#: ``units`` and ``long_name`` (CF conventions) of every variable a file can hold, by its name
#: with prefixes and suffixes taken off (:func:`describe`). The equations are dimensionless:
#: time is tau = omega1 t, lengths are in units of L, so every quantity but an angle is "1".
VARIABLES = {
    # time and the full equations' state (13)-(14)
    "t": ("1", "dimensionless time tau"),
    "z": ("1", "spring elongation z = (Z - delta_st) / L"),
    "zdot": ("1", "rate of the spring elongation dz/dtau"),
    "phi": ("rad", "swing angle phi"),
    "phidot": ("rad", "swing rate dphi/dtau"),
    # the slow flow's state
    "a1": ("1", "amplitude a1 of the spring elongation z"),
    "a2": ("rad", "amplitude a2 of the swing angle phi"),
    "theta1": ("rad", "phase theta1 of the spring mode"),
    "theta2": ("rad", "phase theta2 of the swing mode"),
    # parameters (eqs. (11)-(14), (35)): coordinates of sweeps, maps and curves
    "w": ("1", "ratio of natural frequencies w = omega2 / omega1"),
    "c1": ("1", "damping of the spring c1"), "c2": ("1", "damping of the swing c2"),
    "f1": ("1", "amplitude of the force along the pendulum f1"),
    "f2": ("1", "amplitude of the moment f2"),
    "p1": ("1", "frequency of the force p1"), "p2": ("1", "frequency of the moment p2"),
    "rx": ("1", "amplitude of the vertical support motion rx"),
    "px": ("1", "frequency of the vertical support motion px"),
    "ry": ("1", "amplitude of the horizontal support motion ry"),
    "py": ("1", "frequency of the horizontal support motion py"),
    "sigma1": ("1", "detuning sigma1 = px - 1"), "sigma2": ("1", "detuning sigma2 = p2 - w"),
    # steady states and their stability
    "stable": ("1", "stable (1) or not"), "marginal": ("1", "marginal (1): largest Re lambda ~ 0"),
    "routh_hurwitz": ("1", "Routh-Hurwitz test of section 6 passed (1)"),
    "valid": ("1", "inside the validity range of the slow flow (1)"),
    "correction": ("1", "second-order terms over first-order terms of the slow flow at the root"),
    "spurious": ("1", "root an artefact of truncation (1): correction above the guard's ratio"),
    "residual": ("1", "scaled residual of the fixed-point equations"),
    "max_real": ("1", "largest real part of the Jacobian's eigenvalues"),
    "eigenvalue": ("1", "eigenvalue of the slow flow's Jacobian"),
    "count": ("1", "number of steady states"), "n_states": ("1", "number of steady states"),
    "n_stable": ("1", "number of stable steady states"),
    "n_marginal": ("1", "number of marginal steady states"),
    "n_invalid": ("1", "number of steady states outside the validity range"),
    "requested": ("1", "value of the requested grid (1) or inserted by refinement (0)"),
    "branch": ("1", "branch index"), "branch_curve": ("1", "curve of each branch"),
    "member": ("1", "family member index"), "curve": ("1", "curve index"),
    "curve_point": ("1", "point along the curves"), "point": ("1", "orbit index"),
    "root": ("1", "steady state, by a2 ascending"), "state": ("1", "predicted steady state"),
    "start": ("1", "start of a full-ODE run"), "fold": ("1", "fold index"),
    "change": ("1", "stability change index"), "hopf": ("1", "Hopf point index"),
    "special": ("1", "special point index"), "jump": ("1", "jump index"),
    "window": ("1", "demodulation window"), "run": ("1", "batch run"),
    "multiplier": ("1", "Floquet multiplier"), "branch_point": ("1", "branch point index"),
    "parent": ("1", "branch that goes on through it"), "child": ("1", "branch born there"),
    # folds, stability changes, Hopf points, cycles, curves
    "kind": ("1", "kind (flag codes)"), "side": ("1", "+1: branches exist above the value, -1: below"),
    "converged": ("1", "Newton iteration converged (1)"),
    "branch_0": ("1", "first branch meeting there"), "branch_1": ("1", "second branch meeting there"),
    "lyapunov": ("1", "first Lyapunov coefficient l1 (< 0: supercritical)"),
    "omega": ("1", "frequency of the critical eigenvalue pair"),
    "period": ("1", "period in dimensionless time"),
    "id": ("1", "curve of each point"), "length": ("1", "number of points of each curve"),
    "closed": ("1", "closed curve (1)"), "coefficient": ("1", "normal-form coefficient"),
    # verification against the full equations
    "verdict": ("1", "verdict (flag codes)"),
    "error": ("1", "relative amplitude error max_k |a_k - a_k,pred| / max(a_k, 1 % of the bound)"),
    "class": ("1", "what the full-ODE run settled on (flag codes)"),
    "t_end": ("1", "time at which the run was judged"),
    "nfev": ("1", "evaluations of the right-hand side"),
    "matches": ("1", "predicted state the start settled on (-1: none)"),
    "difference": ("1", "relative difference of the amplitudes, full equations vs slow flow"),
    "steady": ("1", "settled on a steady state (1)"),
    "direction": ("1", "0: sweep up, 1: sweep down"), "distance": ("1", "jump value minus fold value"),
    # batch collections
    "exit_code": ("1", "exit code of the run"), "failed": ("1", "1 where the run failed"),
    "complete": ("1", "run complete (1)"), "t_final": ("1", "time reached"),
    "steps": ("1", "accepted steps"), "extrema_z": ("1", "number of extrema of z"),
    "extrema_phi": ("1", "number of extrema of phi"),
    "E1": ("1", "error E1 of section 4"), "E2": ("1", "error E2 of section 4"),
    "E1_peaks": ("1", "error E1 over the half-cycle crests"), "E2_peaks": ("1", "error E2 over the half-cycle crests"),
    "n1": ("1", "extrema of z in E1"), "n2": ("1", "extrema of phi in E2"),
    "n_branches": ("1", "number of branches"), "n_folds": ("1", "number of folds"),
    "n_hopf": ("1", "number of Hopf points"), "n_changes": ("1", "number of stability changes"),
    "max_states": ("1", "largest number of steady states"), "max_count": ("1", "largest number of steady states"),
    "max_stable": ("1", "largest number of stable states"),
    "multistable_points": ("1", "grid points with more than one stable state"),
    "n_curves": ("1", "number of curves"), "n_fold_curves": ("1", "number of fold curves"),
    "n_hopf_curves": ("1", "number of Hopf curves"), "n_points": ("1", "number of special points"),
    "ok": ("1", "every stable state inside the validity range confirmed (1)"),
    "n_confirmed": ("1", "confirmed states"), "n_moved": ("1", "moved states"),
    "n_modulated": ("1", "modulated states"), "n_escaped": ("1", "escaped states"),
    "n_unsettled": ("1", "unsettled states"), "max_error": ("1", "largest verify error"),
    "cycle": ("1", "index of the slow-flow cycle"),
    "cycles": ("1", "modulation cycles measured"),
    "matches_cycle": ("1", "index of the slow-flow cycle the run settled on (-1: none)"),
    "rate_difference": ("1", "difference of the swept value between the rates R and R/2"),
    "flagged": ("1", "flag: quasi-static estimate moves more than --jump-tol"),
    "quasi_static": ("1", "quasi-static (Richardson) estimate of the swept value"),
    "source": ("1", "slow-flow state the exact state was reached from (-1: the forced response)"),
    "leading_exponent": ("1", "largest real part of the torus's Floquet exponents"),
    "exact": ("1", "exact state judged (torus of (13)-(14))"),
    # columns of the exact tori (steady --exact, sweep --exact)
    "H1": ("1", "box size in the first base frequency"),
    "H2": ("1", "box size in the second base frequency (0: one base frequency)"),
    "truncation": ("1", "largest outer-ring coefficient relative to its field's largest"),
    "leading": ("1", "largest real part of the torus's exponents"),
    "gained": ("1", "unstable exponents gained at the change (negative: lost)"),
    "z_mean": ("1", "mean of z"), "phi_mean": ("rad", "mean of phi"),
    "z_px": ("1", "amplitude of z at px"), "z_p2": ("1", "amplitude of z at p2"),
    "phi_px": ("rad", "amplitude of phi at px"), "phi_p2": ("rad", "amplitude of phi at p2"),
    "z_px_over_2": ("1", "amplitude of z at px/2"), "phi_px_over_2": ("rad", "amplitude of phi at px/2"),
}

#: Name prefixes (outermost first) and what they say about the variable.
_PREFIXES = (("start_", "random start:"), ("measured_", "measured in the full equations:"),
             ("initial_", "initial"), ("fold_", "at the fold:"), ("change_", "at the stability change:"),
             ("hopf_", "at the Hopf point:"), ("special_", "at the special point:"),
             ("curve_", "along the curve:"), ("jump_", "at the jump:"), ("up_", "sweep up:"),
             ("down_", "sweep down:"), ("slow_", "slow flow:"), ("full_", "full equations:"),
             ("params_", "scene key params."), ("verified_", "verified values of"),
             ("bp_", "at the branch point:"), ("cycle_", "slow-flow cycle:"),
             ("exact_", "exact state (torus of (13)-(14)):"))
#: Name suffixes and what they say.
_SUFFIXES = (("_extrema_t", "times of the extrema of"), ("_extrema", "extrema of"),
             ("_min", "minimum over the orbit of"), ("_max_stable", "largest over the stable states of"),
             ("_max", "maximum over the orbit of"), ("_real", "real part of"), ("_imag", "imaginary part of"),
             ("_before", "before the jump:"), ("_after", "after the jump:"), ("_final", "final"),
             ("_unc", "uncertainty of"), ("_half", "at the rate R/2:"))


def describe(name: str) -> dict:
    """``{"units", "long_name"}`` of a variable named ``name`` (CF conventions), from
    :data:`VARIABLES` with the prefixes and suffixes of :data:`_PREFIXES`/``_SUFFIXES``
    taken off; {} for a name the table does not know."""
    base = name.rsplit("/", 1)[-1]
    if base in VARIABLES:
        units, long_name = VARIABLES[base]
        return {"units": units, "long_name": long_name}
    for prefix, words in _PREFIXES:
        if base.startswith(prefix) and len(base) > len(prefix):
            inner = describe(base[len(prefix):])
            if inner:
                return {"units": inner["units"], "long_name": f"{words} {inner['long_name']}"}
    for suffix, words in _SUFFIXES:
        if base.endswith(suffix) and len(base) > len(suffix):
            inner = describe(base[:-len(suffix)])
            if inner:
                return {"units": inner["units"], "long_name": f"{words} {inner['long_name']}"}
    return {}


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
    # units from the one table; a layout's own long_name (more specific) is kept
    attrs = {**describe(name), **(attrs or {})}
    if "units" in describe(name):
        attrs["units"] = describe(name)["units"]
    if attrs:
        set_attrs(ds, attrs)
    return ds


def append(ds, values) -> None:
    """Append along the first axis of a chunked dataset, when the file system has room for
    it and for what closing the file still writes (:func:`pendres.files.ensure_room`):
    HDF5 must never meet a full disk itself."""
    values = np.asarray(values)
    ensure_room(ds.file.filename, 2 * values.nbytes)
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




# --------------------------------------------------------------------------- one writer per result

def write(path, result, scene=None, command: str | None = None, partial=None):
    """Write ``result`` to the HDF5 file ``path`` atomically, with the provenance of ``scene``.

    The one writer of every result type (the layout of each is below):
    :class:`~pendres.models.base.SteadyStates` (one parameter point),
    :class:`~pendres.sweeps.Sweep` / ``Family`` / ``CountMap``, :class:`~pendres.curves.Curves`,
    :class:`~pendres.modulation.Modulation` / ``Comparison``, the results of
    :mod:`pendres.verify` (``Verification``, ``SweepChecks``, ``ValidityMap``), and a
    :class:`~pendres.simulation.TrajectoryStream` (a run not yet made: it is driven
    here and streamed into the file chunk by chunk; the Trajectory it returns is
    returned). Returns None for the others.

    With ``partial`` (a path), a result that is not complete (a run stopped early) is
    written there instead of to ``path``, which then stays as it was.
    """
    kind = type(result).__name__
    if kind == "TrajectoryStream":
        return _write_stream(path, result, scene, command, partial)
    if partial is not None and not _complete(result):
        path = partial
    try:
        layout = _LAYOUTS[kind]
    except KeyError:
        raise TypeError(f"no HDF5 layout for a {kind}") from None
    scales, arrays, attrs = layout(result, scene)
    names = [x[0] for x in scales] + [x[0] for x in arrays]
    with atomic_file(path) as f:
        set_attrs(f, standard_attrs(scene, command, coordinates=[n for n in names if "/" not in n]))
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
    n = int(states.count)
    valid = get(getattr(scene, "model_ref", None)).valid_max
    attrs = {"kind": "steady_states", "continuum": bool(states.continuum),
             "valid_a1_max": valid["a1"], "valid_a2_max": valid["a2"]}
    scales = [("root", np.arange(n), {"long_name": "steady state, by a2 ascending"}),
              ("eigenvalue", np.arange(4), {"long_name": "by decreasing real part"})]
    arrays = [(name, getattr(states, name)[:n], ("root",), None)
              for name in ("a1", "a2", "theta1", "theta2")]
    arrays += [(name, getattr(states, name)[:n].astype(np.int8), ("root",), None)
               for name in ("stable", "marginal", "routh_hurwitz", "valid")]
    arrays += [("residual", states.residual[:n], ("root",), None),
               ("max_real", states.max_real[:n], ("root",), None),
               ("eigenvalue_real", states.eigenvalues[:n].real, ("root", "eigenvalue"), None),
               ("eigenvalue_imag", states.eigenvalues[:n].imag, ("root", "eigenvalue"), None)]
    if states.spurious is not None:   # second order: the guard's ratio and verdict per root
        arrays += [("correction", states.correction[:n], ("root",), None),
                   ("spurious", states.spurious[:n].astype(np.int8), ("root",), None)]
    return scales, arrays, attrs


def _sweep_layout(result, scene=None):
    """A Sweep or a Family. Dimensions: the swept parameter (its values), ``branch``,
    ``fold``, ``change`` and, for a family, the family parameter first. With a family the
    root attribute of the family parameter is the scene's value; the members' values
    are the family coordinate."""
    fam = result if type(result).__name__ == "Family" else None
    sweeps = fam.sweeps if fam else (result,)
    s0 = sweeps[0]
    p = s0.parameter
    lead = (fam.parameter,) if fam else ()
    nb = max(max(s.n_branches for s in sweeps), 0)
    nf = max(len(s.folds) for s in sweeps)
    nc = max(len(s.changes) for s in sweeps)
    nbp = max(len(s.branch_points) for s in sweeps)
    scales = [(fam.parameter, fam.values, None)] if fam else []
    scales += [(p, s0.values, None), ("branch", np.arange(nb), None), ("fold", np.arange(nf), None),
               ("change", np.arange(nc), None)]
    if nbp:
        scales.append(("branch_point", np.arange(nbp), None))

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
    if nbp:
        for name in ("value", "a1", "a2", "theta1", "theta2"):
            arrays.append((f"bp_{p}" if name == "value" else f"bp_{name}",
                           stack(lambda s: [getattr(b, name) for b in s.branch_points], (nbp,), np.nan),
                           lead + ("branch_point",), {"long_name": f"{name} at the branch point (BP)"}))
        for name, desc in (("parent", "branch that goes on through the branch point"),
                           ("child", "branch born at the branch point")):
            arrays.append((f"bp_{name}", stack(lambda s: [getattr(b, name) for b in s.branch_points],
                                               (nbp,), -1, np.int64), lead + ("branch_point",),
                           {"long_name": desc}))
        arrays.append(("bp_side", stack(lambda s: [b.side for b in s.branch_points], (nbp,), 0, np.int8),
                       lead + ("branch_point",),
                       {"long_name": "+1: the child exists above the branch point, -1: below"}))
        arrays.append(("bp_converged", stack(lambda s: [b.converged for b in s.branch_points], (nbp,), 0,
                                             np.int8), lead + ("branch_point",),
                       {**FLAG, "long_name": "bisection on det J along the parent reached rounding"}))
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
    arrays.append(("requested", stack(lambda s: (np.ones(s.values.size, bool) if s.requested is None
                                                 else s.requested), (n,), 0, np.int8),
                   lead + (p,), {**FLAG, "long_name": "value of the requested grid (1) or inserted "
                                 "where the grid did not resolve the steady states (0)"}))
    attrs = {"kind": "family sweep" if fam else "sweep", "sweep_parameter": p,
             "grid": "requested values plus refinement points (non-uniform where refined)"}
    if fam:
        attrs["family_parameter"] = fam.parameter
    if s0.hopf is not None:
        more_scales, more_arrays = _cycles_layout(sweeps, p)
        scales += more_scales
        arrays += more_arrays
    return scales, arrays, attrs


def _cycles_layout(sweeps, p):
    """Hopf points (root dimension ``hopf``) and the group ``cycles``: every orbit of every
    cycle branch (dimension ``cycles/point``, multipliers along ``cycles/multiplier``) and the
    branches' special points (``cycles/special``). For a family, ``member`` says which sweep."""
    hopf = [(j, h) for j, s in enumerate(sweeps) for h in s.hopf]
    pts = [(j, b, br, i) for j, s in enumerate(sweeps) for b, br in enumerate(s.cycles)
           for i in range(len(br))]
    special = [(j, b, sp) for j, s in enumerate(sweeps) for b, br in enumerate(s.cycles)
               for sp in br.special]
    n = max([len(br.multipliers[0]) for s in sweeps for br in s.cycles] or [0])
    scales = [("hopf", np.arange(len(hopf)), None), ("cycles/point", np.arange(len(pts)), None),
              ("cycles/multiplier", np.arange(n), {"long_name": "trivial first, then by decreasing modulus"}),
              ("cycles/special", np.arange(len(special)), None)]
    H = ("hopf",)
    arrays = [(f"hopf_{p}", np.array([h.q for _, h in hopf], float), H,
               {"long_name": "parameter value at the Hopf point (refined: f = 0, Re lambda = 0)"}),
              ("hopf_a1", np.array([np.hypot(h.y[0], h.y[1]) for _, h in hopf], float), H, None),
              ("hopf_a2", np.array([np.hypot(h.y[2], h.y[3]) for _, h in hopf], float), H, None),
              ("hopf_lyapunov", np.array([h.lyapunov for _, h in hopf], float), H,
               {"long_name": "first Lyapunov coefficient l1 (< 0: supercritical)"}),
              ("hopf_omega", np.array([h.omega for _, h in hopf], float), H,
               {"long_name": "imaginary part of the critical eigenvalue pair"}),
              ("hopf_kind", np.array([HOPF_KINDS.index(h.kind) for _, h in hopf], np.int8), H,
               {"flag_values": np.arange(len(HOPF_KINDS), dtype=np.int8),
                "flag_meanings": " ".join(HOPF_KINDS)})]
    P, S = ("cycles/point",), ("cycles/special",)
    arrays += [("cycles/branch", np.array([b for _, b, _, _ in pts], np.int64), P,
                {"long_name": "cycle branch of the orbit"}),
               (f"cycles/{p}", np.array([br.values[i] for _, _, br, i in pts], float), P, None),
               ("cycles/period", np.array([br.period[i] for _, _, br, i in pts], float), P, None),
               ("cycles/stable", np.array([br.stable[i] for _, _, br, i in pts], np.int8), P,
                {**FLAG, "long_name": "all nontrivial Floquet multipliers inside the unit circle"})]
    for k, name in enumerate(("a1", "a2")):
        for end, attr in (("min", "a_min"), ("max", "a_max")):
            arrays.append((f"cycles/{name}_{end}",
                           np.array([getattr(br, attr)[i][k] for _, _, br, i in pts], float), P,
                           {"long_name": f"{end} of {name} over the orbit"}))
    mu = np.array([br.multipliers[i] for _, _, br, i in pts], complex).reshape(len(pts), n)
    arrays += [("cycles/multiplier_real", mu.real, P + ("cycles/multiplier",), None),
               ("cycles/multiplier_imag", mu.imag, P + ("cycles/multiplier",), None),
               ("cycles/special_kind", np.array([SPECIAL_KINDS.index(sp.kind) for _, _, sp in special],
                                                np.int8), S,
                {"flag_values": np.arange(len(SPECIAL_KINDS), dtype=np.int8),
                 "flag_meanings": " ".join(SPECIAL_KINDS)}),
               ("cycles/special_branch", np.array([b for _, b, _ in special], np.int64), S, None),
               (f"cycles/special_{p}", np.array([sp.value for _, _, sp in special], float), S, None),
               ("cycles/special_period", np.array([sp.period for _, _, sp in special], float), S, None),
               ("cycles/special_converged", np.array([sp.converged for _, _, sp in special], np.int8), S,
                FLAG)]
    if len(sweeps) > 1:
        arrays += [("hopf_member", np.array([j for j, _ in hopf], np.int64), H, None),
                   ("cycles/member", np.array([j for j, _, _, _ in pts], np.int64), P, None),
                   ("cycles/special_member", np.array([j for j, _, _ in special], np.int64), S, None)]
    return scales, arrays


def _map_layout(m, scene=None):
    scales = [(m.y, m.y_values, None), (m.x, m.x_values, None)]
    arrays = [("count", m.count, (m.y, m.x), {"long_name": "number of steady states"}),
              ("n_stable", m.stable, (m.y, m.x), {"long_name": "number of stable steady states"})]
    attrs = {"kind": "map", "map_x": m.x, "map_y": m.y}
    if getattr(m, "note", ""):
        attrs["note"] = m.note
    return scales, arrays, attrs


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


def _curves_layout(c, scene=None):
    """Fold and Hopf curves (and the count map under them, if any).

    Dimensions ``curve_point`` (the points of all curves, curve after curve), ``curve``
    and ``special``. Per point ``curve_<x>``, ``curve_<y>``, the amplitudes and phases
    (``curve_a1``, ...) and ``curve_id``; per curve ``curve_kind`` (flags),
    ``curve_start``, ``curve_length``, ``curve_closed``; per special point
    ``special_kind`` (flags; AUTO's CP, BT, ZH, HH, GH), ``special_<x>``, ``special_<y>``,
    the amplitudes and phases, ``special_curve``, ``special_coefficient``,
    ``special_converged``. With a grid, ``count`` and ``n_stable`` as in a map.
    """
    POINT_KINDS = {k: LABELS[k] for k in _POINTS}
    x, y = c.parameters
    n_state = 2 * len(c.amplitudes)
    lengths = np.array([len(cv.q) for cv in c.curves], np.int64)
    q = np.concatenate([cv.q for cv in c.curves]) if c.curves else np.zeros((0, 2))
    ys = np.concatenate([cv.y for cv in c.curves]) if c.curves else np.zeros((0, n_state))
    scales, arrays = [], []
    attrs = {"kind": "curves", "curves_x": x, "curves_y": y,
             "box": np.array([c.box.lo[0], c.box.hi[0], c.box.lo[1], c.box.hi[1]])}
    if c.grid is not None:
        scales, arrays, grid_attrs = _map_layout(c.grid, scene)
        attrs.update({k: v for k, v in grid_attrs.items() if k != "kind"})
        attrs["kind"] = "map with curves"
    scales = scales + [("curve_point", np.arange(len(q)), None), ("curve", np.arange(len(c.curves)), None),
                       ("special", np.arange(len(c.points)), None)]
    arrays += [(f"curve_{x}", q[:, 0], ("curve_point",), {"long_name": f"{x} along the curves"}),
               (f"curve_{y}", q[:, 1], ("curve_point",), {"long_name": f"{y} along the curves"})]
    arrays += [(f"curve_{n}", v, ("curve_point",), {"long_name": f"{n} of the steady state on the curve"})
               for n, v in c.columns(ys).items()]
    arrays += [("curve_id", np.repeat(np.arange(len(c.curves)), lengths), ("curve_point",),
                {"long_name": "curve of each point"}),
               ("curve_kind", np.array([CURVE_KINDS.index(cv.kind) for cv in c.curves], np.int8), ("curve",),
                {"flag_values": np.arange(len(CURVE_KINDS), dtype=np.int8),
                 "flag_meanings": " ".join(CURVE_KINDS), "long_name": "kind of curve"}),
               ("curve_start", np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)[:len(lengths)],
                ("curve",), {"long_name": "index along curve_point of the curve's first point"}),
               ("curve_length", lengths, ("curve",), {"long_name": "number of points of the curve"}),
               ("curve_closed", np.array([cv.closed for cv in c.curves], np.int8), ("curve",),
                {**FLAG, "long_name": "the curve is closed"})]
    kinds = tuple(POINT_KINDS)
    pq = np.array([p.q for p in c.points], float).reshape(-1, 2)
    py = np.array([p.y for p in c.points], float).reshape(-1, n_state)
    arrays += [("special_kind", np.array([kinds.index(p.kind) for p in c.points], np.int8), ("special",),
                {"flag_values": np.arange(len(kinds), dtype=np.int8), "flag_meanings": " ".join(kinds),
                 "long_name": "kind of codimension-2 point (AUTO: "
                              + ", ".join(POINT_KINDS[k] for k in kinds) + ")"}),
               (f"special_{x}", pq[:, 0], ("special",), {"long_name": f"{x} at the special point"}),
               (f"special_{y}", pq[:, 1], ("special",), {"long_name": f"{y} at the special point"})]
    arrays += [(f"special_{n}", v, ("special",), {"long_name": f"{n} at the special point"})
               for n, v in c.columns(py).items()]
    arrays += [("special_curve", np.array([p.curve for p in c.points], np.int64), ("special",),
                {"long_name": "curve the point was found on"}),
               ("special_coefficient", np.array([p.coefficient for p in c.points], float), ("special",),
                {"long_name": "cusp: normal-form coefficient c; generalised Hopf: l1; "
                              "zero-Hopf, Hopf-Hopf: omega^2; Bogdanov-Takens: 0"}),
               ("special_converged", np.array([p.converged for p in c.points], np.int8), ("special",),
                {**FLAG, "long_name": "refined (else the secant estimate)"})]
    return scales, arrays, attrs
def _measured_names() -> tuple:
    """Measured quantities of an attractor stored per run (``measured_<name>``): each of
    attractor.QUANTITIES and its uncertainty ``<name>_unc``, then ``t_end``."""
    return tuple(n for q in QUANTITIES for n in (q, f"{q}_unc")) + ("t_end",)


def _measured_value(m, name: str) -> float:
    return m.unc(name[:-4]) if name.endswith("_unc") else getattr(m, name)


def _measured_attrs(name: str):
    if name.endswith("_unc"):
        return {"long_name": f"estimated uncertainty of measured_{name[:-4]}"}
    return None


def _codes(name, values, names, dim):
    return (name, np.array([names.index(v) for v in values], dtype=np.int8), (dim,),
            {"flag_values": np.arange(len(names), dtype=np.int8), "flag_meanings": " ".join(names)})


def _runs(prefix: str, runs, initials, dim: str) -> list:
    """Initial states and measured attractors of full-ODE runs along ``dim``."""
    arrays = [(f"{prefix}initial_{k}", np.array([y[k] for y in initials], dtype=float), (dim,), None)
              for k in SERIES]
    arrays.append(_codes(f"{prefix}measured_class", [m.kind for m in runs], CLASSES, dim))
    arrays += [(f"{prefix}measured_{name}", np.array([_measured_value(m, name) for m in runs], dtype=float),
                (dim,), _measured_attrs(name)) for name in _measured_names()]
    arrays.append((f"{prefix}measured_cycles", np.array([m.cycles for m in runs], dtype=np.int64),
                   (dim,), {"long_name": "modulation cycles measured"}))
    arrays.append((f"{prefix}nfev", np.array([m.stats.get("nfev", 0) for m in runs], dtype=np.int64),
                   (dim,), None))
    return arrays


def _verify_layout(result, scene=None):
    """A :class:`pendres.verify.Verification`. Dimensions ``state`` (the predicted
    states), ``cycle`` (the stable slow-flow cycles) and ``start`` (rest, then the
    random starts). Per state: ``a1, a2, theta1, theta2`` (predicted), ``stable,
    valid``, ``verdict`` (codes, names in ``flag_meanings``), ``error``, ``error_unc``;
    per cycle ``cycle_period, cycle_a1_min, ... cycle_a2_max`` (predicted),
    ``cycle_valid``, ``cycle_verdict``, ``cycle_error``, ``cycle_error_unc``; per start
    ``start_matches``, ``start_matches_cycle`` (-1: none); for all three
    ``[cycle_|start_]initial_<z|zdot|phi|phidot>``, ``[..._]measured_class`` (codes),
    ``[..._]measured_<a1, a2, theta1, theta2, a1_min, ..., period, z_min, ..., phi_max>``
    each with ``..._unc`` (its uncertainty; NaN where they do not apply),
    ``[..._]measured_t_end``, ``[..._]measured_cycles`` and ``[..._]nfev``. Root
    attributes ``tol``, ``seed``, ``ok`` and ``count_<verdict>``."""
    states, starts, cycles = result.states, result.starts, result.cycles
    scales = [("state", np.arange(len(states)), {"long_name": "predicted steady state"}),
              ("cycle", np.arange(len(cycles)), {"long_name": "predicted stable slow-flow cycle"}),
              ("start", np.arange(len(starts)), {"long_name": "start: 0 = rest, then random"})]
    arrays = [(name, np.array([s[name] for s in states], dtype=float), ("state",), None)
              for name in ("a1", "a2", "theta1", "theta2", "error", "error_unc")]
    arrays += [(name, np.array([s[name] for s in states], dtype=np.int8), ("state",), FLAG)
               for name in ("stable", "valid")]
    arrays.append(_codes("verdict", [s["verdict"] for s in states], VERDICTS, "state"))
    arrays += [(f"cycle_{name}", np.array([c[name] for c in cycles], dtype=float), ("cycle",), None)
               for name in CYCLE_KEYS + ("error", "error_unc")]
    arrays.append(("cycle_valid", np.array([c["valid"] for c in cycles], dtype=np.int8), ("cycle",), FLAG))
    arrays.append(_codes("cycle_verdict", [c["verdict"] for c in cycles], VERDICTS, "cycle"))
    arrays.append(("start_matches",
                   np.array([-1 if s["matches"] is None else s["matches"] for s in starts], dtype=np.int64),
                   ("start",), {"long_name": "predicted state the start settled on (-1: none)"}))
    arrays.append(("start_matches_cycle",
                   np.array([-1 if s.get("matches_cycle") is None else s["matches_cycle"] for s in starts],
                            dtype=np.int64),
                   ("start",), {"long_name": "predicted cycle the start settled on (-1: none)"}))
    arrays += _runs("", [s["measured"] for s in states], [s["initial"] for s in states], "state")
    arrays += _runs("cycle_", [c["measured"] for c in cycles], [c["initial"] for c in cycles], "cycle")
    arrays += _runs("start_", [s["measured"] for s in starts], [s["initial"] for s in starts], "start")
    attrs = {"kind": "verify", "tol": result.tol, "seed": result.seed, "ok": result.ok}
    if getattr(result, "exact", None) is not None:
        sc, ar = _verify_exact_arrays(result.exact)
        scales, arrays = scales + sc, arrays + ar
        attrs["exact_tol"] = result.exact_tol
    attrs.update({f"count_{v}": n for v, n in result.counts.items()})
    return scales, arrays, attrs


def _verify_exact_arrays(exact) -> tuple[list, list]:
    """The exact states judged by ``verify --exact``: dimension ``exact``; per state
    ``exact_source`` (-1: the forced response), the prediction ``exact_a1, exact_a2,
    exact_z_min ... exact_phi_max``, ``exact_truncation``, ``exact_stable``,
    ``exact_leading_exponent``, ``exact_verdict`` (codes), ``exact_error``,
    ``exact_error_unc`` and the runs with the prefix ``exact_``."""
    scales = [("exact", np.arange(len(exact)), {"long_name": "exact state judged (torus of (13)-(14))"})]
    arrays = [("exact_source", np.array([e["source"] for e in exact], np.int64), ("exact",), None)]
    arrays += [(f"exact_{k}", np.array([e[k] for e in exact], float), ("exact",), None)
               for k in EXACT_KEYS + ("leading_exponent",)]
    arrays.append(("exact_truncation", np.array([e["truncation"] for e in exact], float), ("exact",),
                   {"units": "1", "long_name": "exact state: largest outer-ring coefficient relative "
                                               "to its field's largest"}))
    arrays.append(("exact_stable", np.array([e["stable"] for e in exact], np.int8), ("exact",), FLAG))
    arrays.append(_codes("exact_verdict", [e["verdict"] for e in exact], VERDICTS, "exact"))
    arrays += [("exact_error", np.array([e["error"] for e in exact], float), ("exact",),
                {"long_name": "exact state: largest relative difference of the amplitudes and "
                              "extrema, full-ODE run vs torus"}),
               ("exact_error_unc", np.array([e["error_unc"] for e in exact], float), ("exact",),
                {"long_name": "exact state: uncertainty of exact_error"})]
    arrays += _runs("exact_", [e["measured"] for e in exact], [e["initial"] for e in exact], "exact")
    return scales, arrays


def _run_grid(runs, shape, get, fill, dtype=float) -> np.ndarray:
    """``shape`` (values, width) array of ``get(run)`` over the judged runs ``runs[i][j]``
    (a list of runs per verified value), ``fill`` where a value has fewer runs."""
    out = np.full(shape, fill, dtype=dtype)
    for i, at in enumerate(runs):
        for j, r in enumerate(at):
            out[i, j] = get(r)
    return out


def _flags(names) -> dict:
    """CF flag attributes of an int8 code array indexing ``names``."""
    return {"flag_values": np.arange(len(names), dtype=np.int8), "flag_meanings": " ".join(names)}


def _judged_run_arrays(prefix: str, grid, dims) -> list:
    """What every judged full-ODE run of a sweep's verification carries: ``<prefix>initial_*``
    (its start), ``<prefix>measured_class`` (codes) and ``<prefix>measured_*``."""
    arrays = [(prefix + f"initial_{k}", grid(lambda r, k=k: r["initial"][k], np.nan), dims, None)
              for k in SERIES]
    arrays.append((prefix + "measured_class", grid(lambda r: CLASSES.index(r["measured"].kind), -1, np.int8),
                   dims, _flags(CLASSES)))
    arrays += [(prefix + f"measured_{k}", grid(lambda r, k=k: _measured_value(r["measured"], k), np.nan),
                dims, _measured_attrs(k)) for k in _measured_names()]
    return arrays


def _sweep_verify_arrays(vs, group: str = "verify") -> tuple[list, list]:
    """A :class:`pendres.verify.SweepVerification` in the group ``verify``: dimensions
    ``verify/verified_<parameter>`` (the verified values) and ``verify/start`` (the stable
    states at a value, by a2 ascending; padded). Per (value, start): ``branch``
    (-1: no run), the prediction ``a1, a2, theta1, theta2``, ``valid``, ``verdict``
    (codes, -1: no run), ``error``, ``initial_<z|zdot|phi|phidot>``, ``measured_class``
    (codes, -1: no run), ``measured_<a1 ... period, t_end>`` and ``nfev``."""
    m, w = len(vs.values), vs.width
    # not ``verify/<parameter>``: a group's dimension named like one of the root's but of
    # another length would not open as an xarray DataTree (groups align with their parents)
    dims = (f"{group}/verified_{vs.parameter}", f"{group}/start")
    scales = [(dims[0], np.asarray(vs.values, float), {"long_name": f"verified values of {vs.parameter}"}),
              (dims[1], np.arange(w), {"long_name": "stable steady state at the value, by a2 ascending"})]

    grid = partial(_run_grid, vs.runs, (m, w))

    arrays = [(f"{group}/branch", grid(lambda r: r["branch"], -1, np.int64), dims,
               {"long_name": "branch of the sweep (-1: no run)"})]
    arrays += [(f"{group}/{k}", grid(lambda r, k=k: r[k], np.nan), dims, {"long_name": f"predicted {k}"})
               for k in ("a1", "a2", "theta1", "theta2")]
    arrays += [(f"{group}/valid", grid(lambda r: r["valid"], 0, np.int8), dims, FLAG),
               (f"{group}/verdict", grid(lambda r: VERDICTS.index(r["verdict"]), -1, np.int8), dims,
                _flags(VERDICTS)),
               (f"{group}/error", grid(lambda r: r["error"], np.nan), dims,
                {"long_name": "relative amplitude error (steady runs)"})]
    arrays += _judged_run_arrays(f"{group}/", grid, dims)
    arrays.append((f"{group}/nfev", grid(lambda r: r["measured"].stats.get("nfev", 0), 0, np.int64), dims,
                   None))
    arrays.append((f"{group}/error_unc", grid(lambda r: r["error_unc"], np.nan), dims,
                   {"long_name": "uncertainty of error"}))
    if vs.cycle_width:
        sc, ar = _sweep_cycle_arrays(vs, group)
        scales, arrays = scales + sc, arrays + ar
    if vs.exact_width:
        sc, ar = _sweep_exact_arrays(vs, group)
        scales, arrays = scales + sc, arrays + ar
    return scales, arrays


def _sweep_exact_arrays(vs, group: str) -> tuple[list, list]:
    """The exact states judged along a sweep (``sweep --verify --exact``): dimensions
    ``<group>/verified_<parameter>`` and ``<group>/exact`` (padded); ``exact_branch`` (-1: no
    run), ``exact_<parameter>`` (the state's own value), ``exact_a1 ... exact_phi_max``,
    ``exact_verdict`` (codes, -1: no run), ``exact_error``, ``exact_error_unc``,
    ``exact_initial_*``, ``exact_measured_*``."""
    m, w = len(vs.values), vs.exact_width
    dims = (f"{group}/verified_{vs.parameter}", f"{group}/exact")
    scales = [(dims[1], np.arange(w), {"long_name": "stable exact state at the value"})]

    grid = partial(_run_grid, vs.exact_runs, (m, w))

    g = f"{group}/exact_"
    arrays = [(g + "branch", grid(lambda r: r["branch"], -1, np.int64), dims,
               {"long_name": "exact branch of the state (-1: no run)"}),
              (g + vs.parameter, grid(lambda r: r["value"], np.nan), dims,
               {"long_name": f"{vs.parameter} of the exact state (its branch point nearest the value)"})]
    arrays += [(g + k, grid(lambda r, k=k: r[k], np.nan), dims, None) for k in EXACT_KEYS]
    arrays += [(g + "verdict", grid(lambda r: VERDICTS.index(r["verdict"]), -1, np.int8), dims,
                _flags(VERDICTS)),
               (g + "error", grid(lambda r: r["error"], np.nan), dims,
                {"long_name": "exact state: largest relative difference of the amplitudes and "
                              "extrema, full-ODE run vs torus"}),
               (g + "error_unc", grid(lambda r: r["error_unc"], np.nan), dims,
                {"long_name": "exact state: uncertainty of exact_error"})]
    arrays += _judged_run_arrays(g, grid, dims)
    return scales, arrays


def _sweep_cycle_arrays(vs, group: str) -> tuple[list, list]:
    """The cycle predictions of a SweepVerification: dimensions ``<group>/verified_<parameter>`` and
    ``<group>/cycle`` (padded); ``cycle_branch`` (-1: no run), ``cycle_<period, a1_min ...
    a2_max>`` (predicted), ``cycle_valid``, ``cycle_verdict`` (codes, -1: no run),
    ``cycle_error``, ``cycle_error_unc``, ``cycle_initial_*``, ``cycle_measured_*``."""
    m, w = len(vs.values), vs.cycle_width
    dims = (f"{group}/verified_{vs.parameter}", f"{group}/cycle")
    scales = [(dims[1], np.arange(w), {"long_name": "stable slow-flow cycle at the value"})]

    grid = partial(_run_grid, vs.cycle_runs, (m, w))

    g = f"{group}/cycle_"
    arrays = [(g + "branch", grid(lambda r: r["branch"], -1, np.int64), dims,
               {"long_name": "cycle branch of the sweep (-1: no run)"})]
    arrays += [(g + k, grid(lambda r, k=k: r[k], np.nan), dims, {"long_name": f"predicted {k}"})
               for k in CYCLE_KEYS]
    arrays += [(g + "valid", grid(lambda r: r["valid"], 0, np.int8), dims, FLAG),
               (g + "verdict", grid(lambda r: VERDICTS.index(r["verdict"]), -1, np.int8), dims,
                _flags(VERDICTS)),
               (g + "error", grid(lambda r: r["error"], np.nan), dims, None),
               (g + "error_unc", grid(lambda r: r["error_unc"], np.nan), dims, None)]
    arrays += _judged_run_arrays(g, grid, dims)
    return scales, arrays


def _ode_sweep_arrays(o, folds, group: str = "ode_sweep") -> tuple[list, list, dict]:
    """A :class:`pendres.ode_sweep.OdeSweep` in the group ``ode_sweep``: dimensions
    ``ode_sweep/up_window``, ``ode_sweep/down_window`` (the envelope windows of each
    direction) with ``<dir>_<parameter>``, ``<dir>_t``, ``<dir>_a1``, ``<dir>_a2``; and
    ``ode_sweep/jump`` with ``jump_direction`` (0 up, 1 down), ``jump_<parameter>``,
    ``jump_a1_before`` ... ``jump_a2_after``, ``jump_fold`` (nearest refined fold, NaN:
    none) and ``jump_distance``. Root attributes ``ode_sweep_rate``, ``_status``,
    ``_message``, ``_nfev``."""
    p = o.parameter
    scales, arrays = [], []
    for d in ("up", "down"):
        leg = getattr(o, d)
        dim = f"{group}/{d}_window"
        scales.append((dim, np.arange(len(leg["value"])), {"long_name": f"envelope window, sweep {d}"}))
        arrays += [(f"{group}/{d}_{p}", leg["value"], (dim,), {"long_name": f"{p} at the window centre"}),
                   (f"{group}/{d}_t", leg["t"], (dim,), {"long_name": "time at the window centre"}),
                   (f"{group}/{d}_a1", leg["a1"], (dim,), {"long_name": "amplitude of z at px (full ODE)"}),
                   (f"{group}/{d}_a2", leg["a2"], (dim,), {"long_name": "amplitude of phi at p2 (full ODE)"})]
    jumps = o.jumps
    dim = f"{group}/jump"
    scales.append((dim, np.arange(len(jumps)), {"long_name": "jump of the envelope"}))
    near = o.nearest_folds(folds)
    arrays.append((f"{group}/jump_direction", np.array([0 if d == "up" else 1 for d, _ in jumps], np.int8),
                   (dim,), {"flag_values": np.array([0, 1], np.int8), "flag_meanings": "up down"}))
    arrays.append((f"{group}/jump_{p}", np.array([j["value"] for _, j in jumps], float), (dim,), None))
    for k in ("a1_before", "a2_before", "a1_after", "a2_after"):
        arrays.append((f"{group}/jump_{k}", np.array([j[k] for _, j in jumps], float), (dim,), None))
    arrays.append((f"{group}/jump_fold", np.array([np.nan if n["fold"] is None else n["fold"] for n in near],
                                                  float), (dim,), {"long_name": "nearest refined fold"}))
    arrays.append((f"{group}/jump_distance",
                   np.array([np.nan if n["fold"] is None else n["distance"] for n in near], float), (dim,),
                   {"long_name": "jump minus nearest refined fold"}))
    attrs = {"ode_sweep_rate": o.rate, "ode_sweep_from": o.start, "ode_sweep_to": o.stop,
             "ode_sweep_status": o.status, "ode_sweep_message": o.message, "ode_sweep_nfev": o.nfev,
             "ode_sweep_resolution": o.resolution}
    if o.half is not None:
        conv = {(c["direction"], c["value"]): c for c in o.convergence}
        rows = [conv.get((d, j["value"]), {}) for d, j in jumps]

        def col(key):
            return np.array([np.nan if r.get(key) is None else r[key] for r in rows], float)
        arrays += [(f"{group}/jump_{p}_half", col("value_half"), (dim,),
                    {"long_name": f"the jump at rate {o.half.rate:g} (NaN: no partner)"}),
                   (f"{group}/jump_rate_difference", col("rate_difference"), (dim,),
                    {"long_name": "jump at the rate minus jump at half the rate"}),
                   (f"{group}/jump_quasi_static", col("quasi_static"), (dim,),
                    {"long_name": "Richardson estimate of the quasi-static jump (delay ~ rate^(2/3))"}),
                   (f"{group}/jump_quasi_static_unc", col("quasi_static_unc"), (dim,),
                    {"long_name": "uncertainty of jump_quasi_static (location resolution)"}),
                   (f"{group}/jump_flagged", np.array([bool(r.get("flagged", True)) for r in rows], np.int8),
                    (dim,), {**FLAG, "long_name": "estimate moves more than jump_tol (or no partner)"})]
        attrs.update({"ode_sweep_rate_half": o.half.rate, "ode_sweep_jump_tol": o.jump_tol,
                      "ode_sweep_flagged": o.flagged, "ode_sweep_status_half": o.half.status,
                      "ode_sweep_nfev_half": o.half.nfev})
    return scales, arrays, attrs


def _sweep_checks_layout(checks, scene=None):
    """A :class:`pendres.verify.SweepChecks`: the sweep's layout, plus the groups
    ``verify`` (:func:`_sweep_verify_arrays`) and ``ode_sweep`` (:func:`_ode_sweep_arrays`)."""
    scales, arrays, attrs = _sweep_layout(checks.sweep, scene)
    if checks.verification is not None:
        sc, ar = _sweep_verify_arrays(checks.verification)
        scales, arrays = scales + sc, arrays + ar
        attrs["verify_tol"] = checks.verification.tol
        attrs["verify_ok"] = checks.verification.ok
        attrs.update({f"verify_count_{v}": n for v, n in checks.verification.counts.items()})
    if checks.ode is not None:
        sc, ar, at = _ode_sweep_arrays(checks.ode, [f.value for f in checks.sweep.folds])
        scales, arrays = scales + sc, arrays + ar
        attrs.update(at)
    return scales, arrays, attrs


_LAYOUTS = {"SteadyStates": _steady_layout, "Sweep": _sweep_layout, "Family": _sweep_layout,
            "CountMap": _map_layout, "Modulation": _modulation_layout,
            "Comparison": _modulation_layout, "Curves": _curves_layout, "Verification": _verify_layout}
_LAYOUTS["SweepChecks"] = _sweep_checks_layout


def _validity_layout(vm, scene=None):
    """A :class:`pendres.verify.ValidityMap`, like the other maps: dimensions y, x (the two
    parameters); ``difference`` (relative, NaN where not both steady), ``slow_a1``,
    ``slow_a2``, ``slow_steady``, ``full_a1``, ``full_a2``, ``full_class`` (codes),
    ``nfev``, ``difference_unc``, ``valid``, ``verdict`` (codes, -1: no steady slow-flow
    answer); root attributes ``kind`` = validity map, ``map_x``, ``map_y``, ``tol``, ``ok``,
    ``count_<verdict>``, ``start_<z|...>``."""
    dims = (vm.y, vm.x)
    scales = [(vm.y, vm.y_values, None), (vm.x, vm.x_values, None)]
    arrays = [("difference", vm.difference, dims,
               {"long_name": "relative amplitude difference, slow flow vs full equations, same start"}),
              ("slow_a1", vm.slow_a1, dims, {"long_name": "a1 where the slow flow settles"}),
              ("slow_a2", vm.slow_a2, dims, {"long_name": "a2 where the slow flow settles"}),
              ("slow_steady", vm.slow_steady.astype(np.int8), dims, FLAG),
              ("full_a1", vm.full_a1, dims, {"long_name": "a1 of the full equations' attractor (steady)"}),
              ("full_a2", vm.full_a2, dims, {"long_name": "a2 of the full equations' attractor (steady)"}),
              ("full_class", vm.full_class, dims, {"flag_values": np.arange(len(CLASSES), dtype=np.int8),
                                                   "flag_meanings": " ".join(CLASSES)}),
              ("nfev", vm.nfev, dims, None),
              ("difference_unc", vm.error_unc, dims, {"long_name": "uncertainty of difference"}),
              ("valid", vm.valid.astype(np.int8), dims,
               {**FLAG, "long_name": "slow-flow answer inside the validity range"}),
              ("verdict", vm.verdict, dims, {"flag_values": np.arange(len(VERDICTS), dtype=np.int8),
                                             "flag_meanings": " ".join(VERDICTS),
                                             "long_name": "verdict of the slow-flow answer (-1: none)"})]
    attrs = {"kind": "validity map", "map_x": vm.x, "map_y": vm.y, "tol": vm.tol, "ok": vm.ok}
    attrs.update({f"count_{v}": n for v, n in vm.counts.items()})
    attrs.update({f"start_{k}": v for k, v in zip(SERIES, vm.start)})
    return scales, arrays, attrs


_LAYOUTS["ValidityMap"] = _validity_layout


#: Columns of an exact state (pendres.torus.features), with their descriptions.
_EXACT_LONG = {"a1": "amplitude of z at the slow flow's a1 frequency (full equations)",
               "theta1": "phase of that component, rad",
               "a2": "amplitude of phi at the slow flow's a2 frequency (full equations)",
               "theta2": "phase of that component, rad",
               "z_mean": "mean of z", "phi_mean": "mean of phi, rad",
               "z_min": "minimum of z over the torus", "z_max": "maximum of z over the torus",
               "phi_min": "minimum of phi over the torus, rad", "phi_max": "maximum of phi over the torus, rad",
               "residual": "pointwise residual on a twice finer grid, relative to the equations' terms",
               "truncation": "largest outer-ring coefficient relative to its field's largest",
               "H1": "box size in the first base frequency", "H2": "box size in the second (0: one base frequency)",
               "difference_a1": "relative difference of a1 to the slow flow's",
               "difference_a2": "relative difference of a2 to the slow flow's",
               "leading": "largest real part of the torus's exponents", "stable": "stable torus (1) or not"}


def _exact_columns(rows, fr, dim: str) -> list:
    """Per-row columns of exact states or branch points along ``dim`` (group of ``dim``)."""
    group = dim.rsplit("/", 1)[0]
    names = [f"{f}_{n}" for n in fr.named for f in ("z", "phi")] + list(_EXACT_LONG)
    arrays = []
    for name in names:
        if not rows or name not in rows[0]:
            continue
        values = np.array([r[name] for r in rows])
        dtype = np.int8 if name == "stable" else (np.int64 if name in ("H1", "H2") else float)
        long = _EXACT_LONG.get(name) or f"amplitude of {name.replace('_', ' at ', 1)} (full equations)"
        # a frequency's name may hold a slash (internal-1:2's "px/2"), which HDF5 would read as
        # a group: the variable is named z_px_over_2, its long_name keeps "px/2"
        arrays.append((f"{group}/{name.replace('/', '_over_')}", values.astype(dtype), (dim,),
                       {**(FLAG if name == "stable" else {}), "long_name": long}))
    return arrays


def _exact_states_layout(result, scene=None):
    """:class:`pendres.torus.exact.ExactStates`: the steady states' layout, plus the group
    ``exact``: dimension ``exact/state`` with ``source`` (the slow-flow root, -1: the forced
    response) and the columns of :func:`_exact_columns`, and the tori themselves,
    ``exact/values`` (state, field z/phi, theta1[, theta2]: grid values on the largest box,
    trigonometric interpolation; angles ``exact/angle<j>``), with root attributes ``exact_base_frequencies``,
    ``exact_omega``, ``exact_tol``."""
    # imported on first use: scipy stays off the start-up path
    from .torus.fourier import resample
    scales, arrays, attrs = _steady_layout(result.states, scene)
    rows = result.rows()
    n = len(rows)
    scales.append(("exact/state", np.arange(n), {"long_name": "exact state (torus of (13)-(14))"}))
    arrays.append(("exact/source", np.array([r["source"] for r in rows], np.int64), ("exact/state",),
                   {"long_name": "slow-flow root the seed came from (-1: the forced response)"}))
    arrays += _exact_columns(rows, result.frame, "exact/state")
    if result.stability is not None:
        scales.append(("exact/exponent", np.arange(4), {"long_name": "Floquet exponent, by real part descending"}))
        ex = np.array([s.exponents for s in result.stability], complex).reshape(n, 4)
        for part, values in (("real", ex.real), ("imag", ex.imag)):
            arrays.append((f"exact/exponent_{part}", values, ("exact/state", "exact/exponent"),
                           {"long_name": f"{part} part of the torus's Floquet exponents (Hill method)"}))
    if n:
        m = result.frame.m
        shape = tuple(max(t.shape[j] for t in result.tori) for j in range(m))
        values = np.stack([resample(t.values, m, shape) for t in result.tori])
        scales.append(("exact/field", np.arange(2), {"long_name": "0: z, 1: phi"}))
        dims = ["exact/state", "exact/field"]
        for j in range(m):
            name = f"exact/angle{j + 1}"
            scales.append((name, 2 * np.pi * np.arange(shape[j]) / shape[j],
                           {"long_name": f"torus angle of {result.frame.names[j]}", "units": "rad"}))
            dims.append(name)
        arrays.append(("exact/values", values, tuple(dims),
                       {"long_name": "z and phi on the torus grid (angles omega_j t)"}))
        attrs["exact_omega"] = [float(w) for w in result.tori[0].omega]
    attrs["exact_base_frequencies"] = ",".join(result.frame.names)
    attrs["exact_tol"] = result.tol
    return scales, arrays, attrs


_LAYOUTS["ExactStates"] = _exact_states_layout


def _exact_sweep_layout(result, scene=None):
    """:class:`pendres.torus.branch.ExactSweep`: the layout of its slow-flow sweep (with its
    checks), plus the group ``exact``: every point of every exact branch along
    ``exact/point`` (``branch``, the parameter, the columns of :func:`_exact_columns`),
    the folds along ``exact/fold`` (``fold_branch``, ``fold_<parameter>``, ``fold_a1``,
    ``fold_a2``, ``fold_converged``, ``fold_kind``), root attributes ``exact_base_frequencies``, ``exact_tol``."""
    # imported on first use: scipy stays off the start-up path
    from .torus.features import features
    base = result.base
    scales, arrays, attrs = _LAYOUTS[type(base).__name__](base, scene)
    ex = result.exact
    p = ex.parameter
    rows, which, values = [], [], []
    for k, (b, tab) in enumerate(zip(ex.branches, result.branch_rows())):
        cols = dict(tab)
        if b.stable is not None:
            cols["stable"], cols["leading"] = np.asarray(b.stable, bool), np.asarray(b.leading, float)
        for i in range(len(b)):
            rows.append({name: v[i] for name, v in cols.items()})
            which.append(k)
            values.append(b.values[i])
    scales.append(("exact/point", np.arange(len(rows)), {"long_name": "point of an exact branch"}))
    arrays.append(("exact/branch", np.array(which, np.int64), ("exact/point",),
                   {"long_name": "exact branch of the point (in arclength order within it)"}))
    arrays.append((f"exact/{p}", np.array(values, float), ("exact/point",), None))
    arrays += _exact_columns(rows, ex.frame, "exact/point")
    folds = [(k, f) for k, b in enumerate(ex.branches) for f in b.folds]
    scales.append(("exact/fold", np.arange(len(folds)), {"long_name": "fold of an exact branch"}))
    ft = [features(f.torus, ex.frame) for _, f in folds]
    F = ("exact/fold",)
    arrays += [("exact/fold_branch", np.array([k for k, _ in folds], np.int64), F, None),
               (f"exact/fold_{p}", np.array([f.value for _, f in folds], float), F, None),
               ("exact/fold_a1", np.array([t["a1"] for t in ft], float), F, None),
               ("exact/fold_a2", np.array([t["a2"] for t in ft], float), F, None),
               ("exact/fold_converged", np.array([f.converged for _, f in folds], np.int8), F, FLAG)]
    kinds = TORUS_KINDS
    arrays.append(("exact/fold_kind", np.array([kinds.index(f.kind) for _, f in folds], np.int8), F,
                   {"flag_values": np.arange(len(kinds), dtype=np.int8), "flag_meanings": " ".join(kinds),
                    "long_name": "fold, or a branch point where the turn lies on another branch"}))
    changes = [(k, c) for k, b in enumerate(ex.branches) for c in b.changes]
    C = ("exact/change",)
    scales.append(("exact/change", np.arange(len(changes)), {"long_name": "stability change of an exact branch"}))
    arrays += [("exact/change_branch", np.array([k for k, _ in changes], np.int64), C, None),
               (f"exact/change_{p}", np.array([c.value for _, c in changes], float), C, None),
               ("exact/change_kind", np.array([kinds.index(c.kind) for _, c in changes], np.int8), C,
                {"flag_values": np.arange(len(kinds), dtype=np.int8), "flag_meanings": " ".join(kinds)}),
               ("exact/change_gained", np.array([c.gained for _, c in changes], np.int8), C,
                {"long_name": "exponents that became unstable (negative: stabilised)"})]
    from .torus.beyond import VERDICTS
    for w, j in (("near", 0), ("far", -1)):     # the full equations on the unstable side
        got = [c.beyond[j] if c.beyond else None for _, c in changes]
        what = f"the full equations on the unstable side, {'nearest the change' if j == 0 else 'at the far end of the stretch'}"
        arrays += [(f"exact/change_beyond_{w}_verdict",
                    np.array([VERDICTS.index(g.verdict) if g else -1 for g in got], np.int8), C,
                    {"flag_values": np.arange(len(VERDICTS), dtype=np.int8),
                     "flag_meanings": " ".join(v.replace(" ", "_") for v in VERDICTS),
                     "units": "1", "long_name": f"{what}: verdict (-1: not probed)"}),
                   (f"exact/change_beyond_{w}_{p}", np.array([g.value if g else np.nan for g in got], float), C,
                    {"units": "1", "long_name": f"{what}: parameter value"}),
                   (f"exact/change_beyond_{w}_lyapunov", np.array([g.lyapunov if g else np.nan for g in got], float),
                    C, {"units": "1", "long_name": f"{what}: largest Lyapunov exponent (per unit time)"})]
    arrays.append(("exact/change_stable_side_verdict",
                   np.array([VERDICTS.index(c.stable_side.verdict) if c.stable_side is not None else -1
                             for _, c in changes], np.int8), C,
                   {"flag_values": np.arange(len(VERDICTS), dtype=np.int8),
                    "flag_meanings": " ".join(v.replace(" ", "_") for v in VERDICTS),
                    "units": "1", "long_name": "the full equations on the stable side, started from the period-doubled "
                                 "torus found beyond the change: verdict (-1: not probed)"}))
    attrs["exact_base_frequencies"] = ",".join(ex.frame.names)
    attrs["exact_tol"] = ex.tol
    return scales, arrays, attrs


_LAYOUTS["ExactSweep"] = _exact_sweep_layout


def _complete(result) -> bool:
    """False for a Modulation or Comparison whose integrations stopped early."""
    if type(result).__name__ == "ExactSweep":
        return _complete(result.base)
    if type(result).__name__ == "Comparison":
        return bool(result.modulation.complete and result.trajectory.complete)
    return bool(getattr(result, "complete", True))


def _write_stream(path, stream, scene, command, partial=None):
    """Drive a TrajectoryStream into ``path``: ``t`` (a dimension scale) and the asked series
    over it; for each asked extremum ``<name>_extrema_t`` (a dimension scale) and
    ``<name>_extrema`` over it; the run's statistics as root attributes at the end."""
    outputs = scene.outputs
    # append-only file: no raw-data chunk cache, which would otherwise keep
    # growing with the file and make memory depend on the run length
    done = {}

    def final():
        return path if partial is None or done["traj"].complete else partial

    with atomic_file(path, final=final, in_memory=False, rdcc_nbytes=0) as f:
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

        traj = done["traj"] = stream.run(on_series, on_extrema)
        set_attrs(f, stream.run_attrs(traj))
    return traj


# --------------------------------------------------------------------------- a batch's collection

def batch_dimension_names(keys) -> list[str]:
    """Grid keys -> dimension names: the last part (``params.c2`` -> ``c2``) unless two clash."""
    short = [k.split(".")[-1] for k in keys]
    return [s if short.count(s) == 1 else k.replace(".", "_") for s, k in zip(short, keys)]


def _grid_coordinate(values):
    """Grid values as a coordinate: float64 for numbers, byte strings otherwise (coefficients)."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=float)
    return np.asarray([str(v).encode() for v in values])


def write_collection(path, manifest, records, scene, command_line: str | None = None) -> None:
    """Every run of a batch (``batch.Manifest``, the runs' records) with its scalar results in
    one HDF5 file (xarray-openable); ``scene`` is the manifest's scene with its common
    overrides (``batch.base_scene``).

    A grid gives one dimension per grid key (its values as the coordinate, in
    the manifest's order), an explicit list one dimension ``run`` with every
    override key as a variable along it. Each numeric result is one float64
    variable (NaN where a run failed or did not report it; booleans as 0/1);
    ``exit_code`` and ``failed`` say how each run went. Root attribute
    ``complete`` is 1 when every run succeeded.
    """
    recs = sorted(records, key=lambda r: r["index"])
    names = []
    for r in recs:
        for k, v in (r.get("results") or {}).items():
            if k not in names and (v is None or isinstance(v, (int, float, bool))):
                names.append(k)
    if manifest.grid is not None:
        keys = [k for k, _ in manifest.grid]
        dims = batch_dimension_names(keys)
        shape = tuple(len(v) for _, v in manifest.grid)
        coords = {d: _grid_coordinate(v) for d, (_, v) in zip(dims, manifest.grid)}
    else:
        keys = list(dict.fromkeys(k for p in manifest.points for k in p))
        dims, shape = ["run"], (len(recs),)
        coords = {"run": np.arange(len(recs))}

    def cube(values, dtype=float, fill=np.nan):
        a = np.full(len(recs), fill, dtype=dtype)
        for i, v in enumerate(values):
            if v is not None:
                a[i] = v
        return a.reshape(shape)

    with atomic_file(path) as f:
        # the parameters and coefficient set of the manifest's scene with its common
        # overrides; those the points vary are coordinates or variables, not attributes
        attrs = standard_attrs(scene, command_line,
                                       coordinates=[k.split(".")[-1] for k in keys if k.startswith("params.")])
        attrs.pop("scene_path", None)
        attrs.update({"kind": "batch_collection", "command": manifest.command,
                      "options": " ".join(manifest.options), "set": " ".join(manifest.fixed),
                      "manifest_yaml": manifest.source, "scene_path": str(manifest.scene),
                      "scene_yaml": manifest.scene.read_text(encoding="utf-8"),
                      "grid_keys": ",".join(keys),
                      "complete": all(r["status"] != FAILED for r in recs)})
        set_attrs(f, attrs)
        for d, c in coords.items():
            add_scale(f, d, c)
        if manifest.grid is not None:
            for d, k in zip(dims, keys):
                f[d].attrs["scene_key"] = k
        else:
            for k in keys:
                vals = [r["overrides"].get(k) for r in recs]
                if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals if v is not None):
                    add_array(f, k.replace(".", "_"), cube(vals), dims=dims,
                                      attrs={"scene_key": k})
        for n in names:
            vals = [(r.get("results") or {}).get(n) for r in recs]
            vals = [float(v) if v is not None else None for v in vals]
            add_array(f, n, cube(vals), dims=dims)
        add_array(f, "exit_code", cube([r["exit_code"] for r in recs], np.int16, -1), dims=dims)
        add_array(f, "failed", cube([r["status"] == FAILED for r in recs], np.int8, 1), dims=dims,
                          attrs={"long_name": "1 where the run failed (its results are NaN)"})
