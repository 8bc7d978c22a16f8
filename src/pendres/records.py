"""JSON-ready records and text summaries of every result type (what a command prints).

One output convention for every result: :func:`record` (a dict that ``json.dumps``
takes as it is), :func:`summary` (the text a command prints) and
:func:`pendres.io_hdf5.write` (the file). Each takes the result first and the scene it
came from second; ``options`` are the few per-type choices (``only_stable`` for steady
states, ``wrote`` to mention an output file).

Result types: :class:`~pendres.simulation.Trajectory`,
:class:`~pendres.modulation.Modulation`, :class:`~pendres.modulation.Comparison`,
:class:`~pendres.models.base.SteadyStates` (one parameter point),
:class:`~pendres.sweeps.Sweep`, :class:`~pendres.sweeps.Family`,
:class:`~pendres.sweeps.CountMap`, :class:`~pendres.curves.Curves`, :class:`~pendres.verify.Verification`.
"""

from __future__ import annotations

import math

import numpy as np

from .params import SERIES


def _kind(result) -> str:
    """The result type's name, dispatched on without importing every result module."""
    return type(result).__name__


def record(result, scene=None, **options) -> dict:
    """JSON-ready description of ``result`` (see the module docstring)."""
    try:
        make = _RECORDS[_kind(result)]
    except KeyError:
        raise TypeError(f"no record for a {_kind(result)}") from None
    return make(result, scene, **options)


def strict(obj):
    """``obj`` with every non-finite float (NaN, +-inf; numpy scalars and arrays too)
    replaced by None, so that it is valid JSON (RFC 8259 has no NaN)."""
    if isinstance(obj, dict):
        return {k: strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return strict(obj.tolist())
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def to_json(obj, indent=None) -> str:
    """The one JSON encoder of every printed record: strict JSON (non-finite -> null)."""
    import json
    return json.dumps(strict(obj), indent=indent, allow_nan=False)


def summary(result, scene=None, **options) -> str:
    """Plain-text report of ``result`` (see the module docstring)."""
    try:
        make = _SUMMARIES[_kind(result)]
    except KeyError:
        raise TypeError(f"no summary for a {_kind(result)}") from None
    return make(result, scene, **options)


# --------------------------------------------------------------------------- full ODE

def _trajectory_summary(traj, scene=None, wrote=None) -> str:
    s = traj.stats
    found = s.get("extrema_found") or {k: len(v[0]) for k, v in traj.extrema.items()}
    ext = ", ".join(f"{n} extrema of {k}" for k, n in found.items())
    return (f"t_final = {traj.t_final:.10g}; {s['steps']} steps ({s['rejected']} rejected), "
            f"{s['nfev']} evaluations" + (f"; {ext}" if ext else "")
            + (f"; wrote {wrote}" if wrote else ""))


def _trajectory_record(traj, scene=None) -> dict:
    found = traj.stats.get("extrema_found") or {k: len(v[0]) for k, v in traj.extrema.items()}
    return {"complete": bool(traj.complete), "t_final": float(traj.t_final),
            "stats": {k: (v if isinstance(v, (int, str)) else float(v))
                      for k, v in traj.stats.items() if k != "extrema_found"},
            "extrema_found": dict(found)}


# --------------------------------------------------------------------------- slow flow in time

def _jsonable(d: dict) -> dict:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def _modulation_record(result, scene) -> dict:
    comparison = result if _kind(result) == "Comparison" else None
    mod = comparison.modulation if comparison is not None else result
    last = _last_reached(mod)
    out = {
        "coefficients": mod.coefficients,
        "order": int(getattr(scene, "order", 1)),
        "parameters": mod.params.attrs(),
        "initial": {"z": scene.initial.z, "zdot": scene.initial.zdot, "phi": scene.initial.phi,
                    "phidot": scene.initial.phidot},
        "slow_initial": {"a1": float(mod.a1[0]), "theta1": float(mod.theta1[0]),
                         "a2": float(mod.a2[0]), "theta2": float(mod.theta2[0])},
        "slow_final": {"a1": float(mod.a1[last]), "theta1": float(mod.theta1[last]),
                       "a2": float(mod.a2[last]), "theta2": float(mod.theta2[last])},
        "t_final": float(mod.t[last]),
        "t_start": float(mod.t[0]), "t_end": float(mod.t[-1]), "samples": int(mod.t.size),
        "slow_flow": {"status": mod.status, "message": mod.message, "steps": mod.nsteps,
                      "nfev": mod.nfev},
    }
    if comparison is not None:
        out = {**_jsonable(comparison.as_dict()), **out}
        tr = comparison.trajectory
        out["full_ode"] = {k: (v if isinstance(v, (int, str)) else float(v)) for k, v in tr.stats.items()}
        out["full_ode"]["complete"] = bool(tr.complete)
    return out


def _last_reached(mod) -> int:
    """Index of the last sample the slow flow reached (the series are NaN after an early stop)."""
    ok = np.flatnonzero(np.isfinite(np.asarray(mod.a1)) & np.isfinite(np.asarray(mod.a2)))
    return int(ok[-1]) if ok.size else 0


def _modulation_summary(result, scene, wrote=None) -> str:
    comparison = result if _kind(result) == "Comparison" else None
    mod = comparison.modulation if comparison is not None else result
    order = int(getattr(scene, "order", 1))
    lines = [f"slow flow ({mod.coefficients} coefficients{', order 2' if order == 2 else ''}), "
             f"t = {mod.t[0]:g}..{mod.t[-1]:g}: "
             f"a1 {mod.a1[0]:.6g} -> {mod.a1[_last_reached(mod)]:.6g}, "
             f"a2 {mod.a2[0]:.6g} -> {mod.a2[_last_reached(mod)]:.6g}; "
             f"{mod.nsteps} steps" + (f"; wrote {wrote}" if wrote else "")]
    if comparison is not None:
        c = comparison
        lines.append(f"E1 = {c.E1:.4g} over {c.n1} extrema of z, E2 = {c.E2:.4g} over {c.n2} "
                     f"extrema of phi (half-cycle crests only: E1 = {c.E1_peaks:.4g}, "
                     f"E2 = {c.E2_peaks:.4g})")
    return "\n".join(lines)


# --------------------------------------------------------------------------- steady states

def state_records(states, only_stable: bool = False) -> list[dict]:
    """The states of one parameter point as plain dicts (JSON-ready)."""
    if states.count.ndim:
        raise ValueError("state_records() takes the states of one parameter point")
    out = []
    for k in range(int(states.count)):
        if only_stable and not states.stable[k]:
            continue
        out.append({
            "a1": float(states.a1[k]), "a2": float(states.a2[k]),
            "theta1": float(states.theta1[k]), "theta2": float(states.theta2[k]),
            "stable": bool(states.stable[k]), "marginal": bool(states.marginal[k]),
            "routh_hurwitz": bool(states.routh_hurwitz[k]),
            "max_real": float(states.max_real[k]),
            "eigenvalues": [[float(z.real), float(z.imag)] for z in states.eigenvalues[k]],
            "residual": float(states.residual[k]), "valid": bool(states.valid[k]),
        })
        if states.spurious is not None:   # second order: the guard against truncation artefacts
            out[-1]["correction"] = float(states.correction[k])
            out[-1]["spurious"] = bool(states.spurious[k])
    return out


def _steady_record(states, scene, only_stable: bool = False, cycles=None) -> dict:
    """``{"parameters", "coefficients", "continuum", "roots"}`` for ``--format json``;
    with ``cycles`` (a :class:`pendres.cycles.PointCycles`) also ``"cycles"``."""
    out = {"parameters": scene.params.attrs(), "coefficients": scene.coefficients,
           "continuum": bool(states.continuum), "roots": state_records(states, only_stable)}
    if states.note:
        out["note"] = states.note
    out["order"] = int(getattr(scene, "order", 1))
    if cycles is not None:
        out["cycles"] = point_cycles_record(cycles, only_stable)
    return out


def _steady_summary(states, scene, only_stable: bool = False, cycles=None) -> str:
    """A plain-text table of the states of one parameter point (and of its cycles)."""
    if cycles is not None:
        return (_steady_summary(states, scene, only_stable) + "\n"
                + point_cycles_summary(cycles, only_stable))
    rows = state_records(states, only_stable)
    # each state is named by its index among all the states (by a2 ascending), also when only
    # the stable ones are printed: the index `--exact`'s "slow k", `verify` and -o use
    index = [k for k in range(int(states.count)) if not only_stable or states.stable[k]]
    which = "stable steady states" if only_stable else "steady states"
    head = (f"{len(rows)} {which} of {int(states.count)} "
            f"(coefficients: {scene.coefficients}; sigma1 = {scene.params.sigma1:g}, "
            f"sigma2 = {scene.params.sigma2:g})")
    lines = [head]
    if bool(states.continuum):
        lines.append("note: a continuum of fixed points also exists (F_i = 0 and c_i = 0 "
                     "for an undamped, unforced mode); only isolated states are listed")
    guarded = states.spurious is not None
    lines.append(f"{'state':>5} {'a1':>12} {'a2':>12} {'theta1':>10} {'theta2':>10} {'stable':>8} "
                 f"{'max Re lam':>12} {'residual':>10} {'valid':>6}"
                 + (f" {'2nd/1st':>9}" if guarded else ""))
    for k, r in zip(index, rows):
        verdict = "marginal" if r["marginal"] else ("yes" if r["stable"] else "no")
        lines.append(f"{k:>5} {r['a1']:12.6g} {r['a2']:12.6g} {r['theta1']:10.5f} {r['theta2']:10.5f} "
                     f"{verdict:>8} {r['max_real'] + 0.0:12.4e} {r['residual']:10.2e} "
                     f"{'yes' if r['valid'] else 'no':>6}"
                     + (f" {r['correction']:9.3f}" + ("  SPURIOUS: second-order terms not small, "
                                                     "the truncated expansion does not decide this root" if r["spurious"] else "")
                        if guarded else ""))
    if states.note:
        lines.append(f"note: {states.note}")
    return "\n".join(lines).rstrip()


# --------------------------------------------------------------------------- sweeps and maps

def _fold_record(f) -> dict:
    return {"value": f.value, "a1": f.a1, "a2": f.a2,
            "theta1": f.theta1, "theta2": f.theta2, "branches": list(f.branches),
            "exists": "above" if f.side > 0 else "below", "converged": f.converged,
            "residual": f.residual}


def _change_record(c) -> dict:
    return {"value": c.value, "a1": c.a1, "a2": c.a2, "branch": c.branch,
            "other": c.other, "kind": c.kind, "stable_before": c.stable_before,
            "stable_after": c.stable_after, "refined": c.refined}


def _branch_point_record(b) -> dict:
    return {"value": b.value, "a1": b.a1, "a2": b.a2, "theta1": b.theta1, "theta2": b.theta2,
            "label": b.label, "parent": b.parent, "child": b.child, "side": b.side,
            "converged": b.converged, "residual": b.residual}


def _sweep_record(s, scene=None) -> dict:
    """Every requested point with its roots (the points a refined grid inserted are in the
    HDF5 file, flagged ``requested = 0``), folds and stability changes (found on the
    refined grid), and ``refined_points``, how many were inserted."""
    st = s.states
    a1, a2 = np.asarray(st.a1), np.asarray(st.a2)
    th1, th2 = np.asarray(st.theta1), np.asarray(st.theta2)
    stable = np.asarray(st.stable, bool)
    points = []
    requested = np.ones(s.values.size, bool) if s.requested is None else np.asarray(s.requested)
    for i, v in enumerate(s.values):
        if not requested[i]:
            continue
        roots = [{"a1": float(a1[i, k]), "a2": float(a2[i, k]), "theta1": float(th1[i, k]),
                  "theta2": float(th2[i, k]), "stable": bool(stable[i, k]),
                  "branch": (s.branches_of_root(i, k) or [-1])[0]}
                 for k in np.flatnonzero(np.isfinite(a1[i]))]
        points.append({"value": float(v), "roots": roots})
    out = {"parameter": s.parameter, **{k: v for k, v in s.fixed.items()},
           "n_branches": s.n_branches, "refined_points": int(np.sum(~requested)), "points": points,
           "folds": [_fold_record(f) for f in s.folds],
           "branch_points": [_branch_point_record(b) for b in s.branch_points],
           "stability_changes": [_change_record(c) for c in s.changes]}
    if s.states.note:       # what the solver could not guarantee (order 2: completeness)
        out["note"] = s.states.note
    if s.hopf is not None:
        out.update(_cycles_record(s))
    return out


def _multipliers(mu) -> list:
    return [[float(m.real), float(m.imag)] for m in mu]


def hopf_record(h) -> dict:
    """A refined Hopf point: value, amplitudes, first Lyapunov coefficient, criticality."""
    return {"value": float(h.q), "a1": float(math.hypot(h.y[0], h.y[1])),
            "a2": float(math.hypot(h.y[2], h.y[3])), "lyapunov": float(h.lyapunov), "kind": h.kind,
            "omega": float(h.omega), "period": float(h.period), "converged": bool(h.converged),
            "residual": float(h.residual)}


def cycle_record(lo, hi, period, stable, mu) -> dict:
    """One periodic orbit: period, envelope (min and max of a1, a2), stability, multipliers."""
    return {"period": float(period), "a1_min": float(lo[0]), "a1_max": float(hi[0]),
            "a2_min": float(lo[1]), "a2_max": float(hi[1]), "stable": bool(stable),
            "multipliers": _multipliers(mu)}


def _cycles_record(s) -> dict:
    """Hopf points, every point of every cycle branch, and the branches' special points."""
    cycles, branches = [], []
    for b, br in enumerate(s.cycles):
        for i in range(len(br)):
            cycles.append({"branch": b, "value": float(br.values[i]),
                           **cycle_record(br.a_min[i], br.a_max[i], br.period[i], br.stable[i],
                                          br.multipliers[i])})
        branches.append({"branch": b, "hopf": float(br.hopf.q), "stop": br.stop,
                         "special": [sp.as_dict() for sp in br.special]})
    return {"hopf": [hopf_record(h) for h in s.hopf], "cycles": cycles, "cycle_branches": branches}


def _family_record(fam, scene=None) -> dict:
    members = [_sweep_record(s) for s in fam.sweeps]
    return {"parameter": fam.sweeps[0].parameter if fam.sweeps else None,
            "family": {"parameter": fam.parameter, "values": [float(v) for v in fam.values]},
            "members": members}


def _map_record(m, scene=None) -> dict:
    return {"x": {"parameter": m.x, "values": m.x_values.tolist()},
            "y": {"parameter": m.y, "values": m.y_values.tolist()},
            "count": m.count.tolist(), "stable": m.stable.tolist(),
            **({"note": m.note} if getattr(m, "note", "") else {})}


def _sweep_summary(result, scene=None) -> str:
    """Roots per value, branches, folds and stability changes."""
    sweeps = result.sweeps if _kind(result) == "Family" else (result,)
    lines = []
    for s in sweeps:
        p = s.parameter
        count = np.asarray(s.states.count)
        inserted = 0 if s.requested is None else int(np.sum(~np.asarray(s.requested)))
        head = f"{p} from {s.values[0]:g} to {s.values[-1]:g}, {s.values.size - inserted} values"
        if inserted:
            head += f" (+ {inserted} inserted by refinement)"
        if s.fixed:
            head = ", ".join(f"{k} = {v:g}" for k, v in s.fixed.items()) + ": " + head
        lines.append(head)
        lines.append(f"  steady states per value: {count.min()} to {count.max()}; "
                     f"{s.n_branches} branch{'es' if s.n_branches != 1 else ''} in "
                     f"{len(s.curves())} curve{'s' if len(s.curves()) != 1 else ''}")
        lines.append(f"  folds: {len(s.folds)}")
        for f in s.folds:
            lines.append(f"    {p} = {f.value:.10g}  a1 = {f.a1:.6g}  a2 = {f.a2:.6g}  "
                         f"branches {f.branches[0]}, {f.branches[1]} (exist {'above' if f.side > 0 else 'below'})"
                         + ("" if f.converged else "  [not refined]"))
        if s.branch_points:
            lines.append(f"  branch points (BP): {len(s.branch_points)}")
        for b in s.branch_points:
            lines.append(f"    {p} = {b.value:.10g}  a1 = {b.a1:.6g}  a2 = {b.a2:.6g}  branch {b.child} "
                         f"leaves branch {b.parent} (exists {'above' if b.side > 0 else 'below'})"
                         + ("" if b.converged else "  [not refined]"))
        lines.append(f"  stability changes: {len(s.changes)}")
        for c in s.changes:
            if c.kind == "fold":
                what = f"stable branch {c.branch} meets unstable branch {c.other}"
            elif c.kind == "branch-point" and c.other >= 0:
                what = (f"branch {c.branch}: {'stable' if c.stable_before else 'unstable'} -> "
                        f"{'stable' if c.stable_after else 'unstable'}; branch {c.other} branches off")
            else:
                what = (f"branch {c.branch}: {'stable' if c.stable_before else 'unstable'} -> "
                        f"{'stable' if c.stable_after else 'unstable'}")
            lines.append(f"    {p} = {c.value:.10g}  {c.kind:<12}  a1 = {c.a1:.6g}  a2 = {c.a2:.6g}  {what}")
        if s.hopf is not None:
            lines += _cycles_summary(s)
        else:
            n_hopf = sum(c.kind == "hopf" for c in s.changes)
            if n_hopf:
                lines.append(f"  Hopf points: {n_hopf}; the cycle branches born there were not "
                             f"computed (sweep --cycles)")
        if s.states.note:
            lines.append(f"  note: {s.states.note}")
    return "\n".join(lines)


def _cycles_summary(s) -> list:
    p = s.parameter
    lines = [f"  Hopf points: {len(s.hopf)}"]
    for h in s.hopf:
        r = hopf_record(h)
        lines.append(f"    {p} = {r['value']:.12g}  a1 = {r['a1']:.6g}  a2 = {r['a2']:.6g}  "
                     f"l1 = {r['lyapunov']:.6g} ({r['kind']}), period {r['period']:.6g}")
    lines.append(f"  cycle branches (periodic orbits of the slow flow: modulated responses): "
                 f"{len(s.cycles)}")
    for b, br in enumerate(s.cycles):
        st = np.asarray(br.stable, bool)
        lines.append(f"    branch {b} from the Hopf point at {p} = {br.hopf.q:.10g}: {len(br)} orbits, "
                     f"{p} in [{br.values.min():.6g}, {br.values.max():.6g}], period "
                     f"{br.period.min():.6g} to {br.period.max():.6g}; "
                     f"{int(st.sum())} stable; ends: {br.stop}")
        for ranges in _stable_ranges(br.values, st):
            lines.append(f"      stable cycles for {p} from {ranges[0]:.6g} to {ranges[1]:.6g}")
        for sp in br.special:
            lines.append(f"      {sp.kind:<16} {p} = {sp.value:.10g}  period {sp.period:.6g}  "
                         f"a1 {sp.a_min[0]:.4g}..{sp.a_max[0]:.4g}  a2 {sp.a_min[1]:.4g}..{sp.a_max[1]:.4g}")
    return lines


def point_cycles_record(found, only_stable: bool = False) -> list:
    """The cycles at one parameter point (:class:`pendres.cycles.PointCycles`)."""
    return [cycle_record(lo, hi, o.period, o.stable, o.multipliers)
            for o, lo, hi in zip(found.orbits, found.a_min, found.a_max)
            if o.stable or not only_stable]


def point_cycles_summary(found, only_stable: bool = False) -> str:
    rows = point_cycles_record(found, only_stable)
    what = "stable periodic orbits" if only_stable else "periodic orbits"
    lines = [f"{what} of the slow flow (modulated responses): {len(rows)} (from {found.source})"]
    if rows:
        lines.append(f"{'period':>12} {'a1_min':>10} {'a1_max':>10} {'a2_min':>10} {'a2_max':>10} "
                     f"{'stable':>7} {'max |mu|':>10}")
    for r in rows:
        mu = max(math.hypot(*m) for m in r["multipliers"][1:]) if len(r["multipliers"]) > 1 else float("nan")
        lines.append(f"{r['period']:12.6g} {r['a1_min']:10.5g} {r['a1_max']:10.5g} {r['a2_min']:10.5g} "
                     f"{r['a2_max']:10.5g} {'yes' if r['stable'] else 'no':>7} {mu:10.4g}")
    return "\n".join(lines)


def _stable_ranges(values, stable) -> list:
    out, start = [], None
    for i, st in enumerate(stable):
        if st and start is None:
            start = i
        if start is not None and (not st or i == len(stable) - 1):
            stop = i if st else i - 1
            out.append((float(values[start]), float(values[stop])))
            start = None
    return out


def _map_summary(m, scene=None) -> str:
    lines = [f"{m.x} from {m.x_values[0]:g} to {m.x_values[-1]:g} ({m.x_values.size}) x "
             f"{m.y} from {m.y_values[0]:g} to {m.y_values[-1]:g} ({m.y_values.size})"]
    for n, k in zip(*np.unique(m.count, return_counts=True)):
        lines.append(f"  {int(n)} steady states: {int(k)} grid points")
    for n, k in zip(*np.unique(m.stable, return_counts=True)):
        lines.append(f"  {int(n)} stable: {int(k)} grid points")
    if getattr(m, "note", ""):
        lines.append(f"  note: {m.note}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- fold and Hopf curves

def _curves_record(c, scene=None) -> dict:
    """The two axes, each curve (kind, x, y, its amplitudes and phases, stop, closed), each
    special point (kind, AUTO label, x, y, amplitudes, phases, curve, coefficient,
    converged); with a grid, also its values and counts (as the map's record)."""
    x, y = c.parameters
    out = {"x": {"parameter": x, "from": float(c.box.lo[0]), "to": float(c.box.hi[0])},
           "y": {"parameter": y, "from": float(c.box.lo[1]), "to": float(c.box.hi[1])}}
    if c.grid is not None:
        grid = _map_record(c.grid)
        out["x"]["values"], out["y"]["values"] = grid["x"]["values"], grid["y"]["values"]
        out["count"], out["stable"] = grid["count"], grid["stable"]
    out["curves"] = [{"kind": cv.kind, "x": cv.q[:, 0].tolist(), "y": cv.q[:, 1].tolist(),
                      **{n: v.tolist() for n, v in c.columns(cv.y).items()},
                      "stop": list(cv.stop), "closed": bool(cv.closed)} for cv in c.curves]
    out["points"] = [{"kind": p.kind, "label": p.label, "x": float(p.q[0]), "y": float(p.q[1]),
                      **{n: float(v) for n, v in c.columns(p.y).items()}, "curve": int(p.curve),
                      "coefficient": float(p.coefficient), "converged": bool(p.converged)}
                     for p in c.points]
    return out


def _curves_summary(c, scene=None) -> str:
    x, y = c.parameters
    kinds = ("fold", "hopf")
    lines = [f"curves in {x} [{c.box.lo[0]:g}, {c.box.hi[0]:g}] x {y} [{c.box.lo[1]:g}, {c.box.hi[1]:g}]: "
             + ", ".join(f"{sum(cv.kind == k for cv in c.curves)} {k}" for k in kinds)]
    for k, cv in enumerate(c.curves):
        end = "closed" if cv.closed else " / ".join(cv.stop)
        lines.append(f"  curve {k}: {cv.kind}, {len(cv.q)} points, {x} {cv.q[:, 0].min():.6g} .. "
                     f"{cv.q[:, 0].max():.6g}, {y} {cv.q[:, 1].min():.6g} .. {cv.q[:, 1].max():.6g} ({end})")
    lines.append(f"  special points: {len(c.points)}")
    for p in c.points:
        amps = "  ".join(f"{n} = {v:.6g}" for n, v in c.columns(p.y).items() if n in c.amplitudes)
        extra = f"  c = {p.coefficient:.6g}" if p.kind == "cusp" else ""
        lines.append(f"    {p.label}  {p.kind:<16}  {x} = {p.q[0]:.10g}  {y} = {p.q[1]:.10g}  {amps}"
                     f"  (curve {p.curve}){extra}" + ("" if p.converged else "  [not refined]"))
    if c.grid is not None:
        lines.append(_map_summary(c.grid))
    return "\n".join(lines)
# --------------------------------------------------------------------------- verify

def _verify_record(result, scene=None) -> dict:
    return result.record()          # defined with the result (pendres.verify.Verification)


# --------------------------------------------------------------------------- the judge's reports

def _pm(m, name: str, spec: str = ".5g") -> str:
    """``value +- uncertainty`` of a measured quantity."""
    u = m.unc(name)
    return f"{format(getattr(m, name), spec)}" + (f" +- {u:.1g}" if math.isfinite(u) else "")


def _measured_text(m) -> str:
    if m.kind == "steady":
        return (f"steady a1 = {_pm(m, 'a1')}, a2 = {_pm(m, 'a2')}; max z {_pm(m, 'z_max', '.4g')}, "
                f"max phi {_pm(m, 'phi_max', '.4g')}")
    if m.kind == "modulated":
        return (f"modulated a1 {m.a1_min:.4g}..{_pm(m, 'a1_max', '.4g')}, "
                f"a2 {m.a2_min:.4g}..{_pm(m, 'a2_max', '.4g')}, period {_pm(m, 'period', '.5g')} "
                f"({m.cycles} cycles); max z {_pm(m, 'z_max', '.4g')}, "
                f"max phi {_pm(m, 'phi_max', '.4g')}")
    return f"{m.kind}: {m.reason}"


def _verify_text(result) -> str:
    """Plain-text report: one line per predicted state, cycle and start, and the verdict counts."""
    p = result.params
    n_exact = "" if result.exact is None else f"{len(result.exact)} exact state(s), "
    lines = [f"verify: {len(result.states)} slow-flow state(s), {len(result.cycles)} stable "
             f"slow-flow cycle(s), {n_exact}{len(result.starts)} start(s) "
             f"(coefficients: {result.coefficients}; sigma1 = {p.sigma1:g}, sigma2 = {p.sigma2:g}; "
             f"tol = {result.tol:g})",
             f"{'state':>5} {'a1':>10} {'a2':>10} {'stable':>6} {'valid':>5} {'verdict':>10} "
             f"{'error':>17} {'t_end':>8}  measured"]
    # a state is named by its index among all the slow flow's states (by a2 ascending, as
    # in `steady`'s output), the index the exact states' "slow k" and the starts refer to
    for s in result.states:
        m = s["measured"]
        lines.append(f"{s['root']:>5} {s['a1']:10.5g} {s['a2']:10.5g} {'yes' if s['stable'] else 'no':>6} "
                     f"{'yes' if s['valid'] else 'no':>5} {s['verdict']:>10} "
                     f"{_err_text(s):>17} {m.t_end:8.0f}  {_measured_text(m)}")
    if result.cycles:
        lines.append("cycles (slow flow: period, a1 range, a2 range):")
        for i, c in enumerate(result.cycles):
            m = c["measured"]
            lines.append(f"  cycle {i}: period {c['period']:.5g}, a1 {c['a1_min']:.4g}..{c['a1_max']:.4g}, "
                         f"a2 {c['a2_min']:.4g}..{c['a2_max']:.4g}"
                         f"{'' if c['valid'] else ' (outside validity)'}: {c['verdict']}, "
                         f"error {_err_text(c)}; full equations: {_measured_text(m)} "
                         f"(t_end {m.t_end:.0f})")
    if result.exact is not None:
        lines.append(f"exact states (tori of the full equations, started on the torus at t = 0; "
                     f"tol = {result.exact_tol:g}):")
        lines.append(f"  {'from':>8} {'stable':>6} {'a1':>10} {'a2':>10} {'z max':>9} {'phi max':>9} "
                     f"{'verdict':>10} {'error':>17}  measured")
        for e in result.exact:
            src = "forced" if e["source"] < 0 else f"slow {e['source']}"
            lines.append(f"  {src:>8} {'yes' if e['stable'] else 'no':>6} {e['a1']:10.5g} "
                         f"{e['a2']:10.5g} {e['z_max']:9.5g} {e['phi_max']:9.5g} {e['verdict']:>10} "
                         f"{_err_text(e):>17}  {_measured_text(e['measured'])} "
                         f"(t_end {e['measured'].t_end:.0f})")
        for k, why in result.exact_failed:
            lines.append(f"  no exact state from {'the forced response' if k < 0 else f'slow-flow state {k}'}: {why}")
    lines.append("starts:")
    for i, s in enumerate(result.starts):
        m = s["measured"]
        y = s["initial"]
        where = (f" = state {result.states[s['matches']]['root']}" if s["matches"] is not None else
                 f" = cycle {s['matches_cycle']}" if s.get("matches_cycle") is not None else "")
        label = "rest" if i == 0 else f"random {i}"
        lines.append(f"  {label:>9} (z {y['z']:+.3g}, phi {y['phi']:+.3g}): "
                     f"{_measured_text(m)}{where} (t_end {m.t_end:.0f})")
    lines.append(verdict_line(result.counts, result.counting))
    lines.append("every stable prediction inside the validity range is confirmed" if result.ok
                 else "NOT every stable prediction inside the validity range is confirmed")
    return "\n".join(lines)


def _err_text(s) -> str:
    e, u = s.get("error", math.nan), s.get("error_unc", math.nan)
    if e is None or not math.isfinite(e):
        return "-"
    return f"{e:.2e} +- {u:.1e}" if u is not None and math.isfinite(u) else f"{e:.2e}"


def verdict_line(all_counts: dict, counting: dict | None = None) -> str:
    """The summary line counting each verdict (and those that decide the exit code)."""
    text = "verdicts: " + ", ".join(f"{n} {v}" for v, n in all_counts.items())
    if counting is not None:
        text += ("; stable inside the validity range (deciding the exit code): "
                 + ", ".join(f"{n} {v}" for v, n in counting.items() if n) if sum(counting.values())
                 else "; no stable prediction inside the validity range")
    return text


def _sweep_checks_text(checks) -> str:
    """Text lines of the verification and the adiabatic sweep (after the sweep's summary)."""
    lines = []
    vs = checks.verification
    if vs is not None:
        n_cyc = sum(len(c) for c in vs.cycle_runs)
        n_st = sum(len(r) for r in vs.runs)
        n_ex = sum(len(e) for e in vs.exact_runs)
        lines.append(f"verify: {n_st} stable state(s) and {n_cyc} stable cycle(s) at "
                     f"{vs.values.size} value(s) of {vs.parameter} (tol = {vs.tol:g})"
                     + (f", {n_ex} stable exact state(s) (tol = {vs.exact_tol:g})" if vs.exact_runs else ""))
        lines.append(verdict_line(vs.counts, vs.counting))
        cyc = vs.cycle_runs or tuple([] for _ in vs.runs)
        exa = vs.exact_runs or tuple(() for _ in vs.runs)
        for v, runs, cycles, exact in zip(vs.values, vs.runs, cyc, exa):
            for r in runs:
                if r["verdict"] != "confirmed":
                    lines.append(f"  {vs.parameter} = {v:.6g}: a1 = {r['a1']:.4g}, a2 = {r['a2']:.4g} "
                                 f"(branch {r['branch']}{'' if r['valid'] else ', outside validity'}): "
                                 f"{r['verdict']}, {_measured_text(r['measured'])}")
            for e in exact:
                if e["verdict"] != "confirmed":
                    lines.append(f"  {vs.parameter} = {e['value']:.6g}: exact state a1 = {e['a1']:.4g}, "
                                 f"a2 = {e['a2']:.4g} (exact branch {e['branch']}): {e['verdict']}, "
                                 f"{_measured_text(e['measured'])}")
            for c in cycles:
                if c["verdict"] != "confirmed":
                    lines.append(f"  {vs.parameter} = {v:.6g}: cycle period {c['period']:.5g}, a1 "
                                 f"{c['a1_min']:.4g}..{c['a1_max']:.4g}, a2 {c['a2_min']:.4g}.."
                                 f"{c['a2_max']:.4g} (cycle branch {c['branch']}"
                                 f"{'' if c['valid'] else ', outside validity'}): {c['verdict']}, "
                                 f"{_measured_text(c['measured'])}")
    o = checks.ode
    if o is not None:
        lines.append(o.summary([f.value for f in checks.sweep.folds]))
    return "\n".join(lines)


def _validity_text(vm) -> str:
    d = vm.difference
    ok = np.isfinite(d)
    lines = [f"validity map: {vm.x} from {vm.x_values[0]:g} to {vm.x_values[-1]:g} ({vm.x_values.size}) x "
             f"{vm.y} from {vm.y_values[0]:g} to {vm.y_values[-1]:g} ({vm.y_values.size}), start "
             + ", ".join(f"{k} = {v:g}" for k, v in zip(SERIES, vm.start)),
             f"  relative difference slow flow vs full equations: < 1 %: {int(np.sum(d[ok] < 0.01))}, "
             f"1-5 %: {int(np.sum((d[ok] >= 0.01) & (d[ok] < 0.05)))}, >= 5 %: {int(np.sum(d[ok] >= 0.05))}, "
             f"not compared (not both steady): {int(np.sum(~ok))} grid points"]
    if ok.any():
        lines.append(f"  largest difference {np.nanmax(d):.3g}, median {np.nanmedian(d):.3g}")
    lines.append(f"  {verdict_line(vm.counts, vm.counting)} (tol = {vm.tol:g}; "
                 f"{int(np.sum(vm.verdict < 0))} grid point(s) without a steady slow-flow answer)")
    return "\n".join(lines)


def _verify_summary(result, scene=None) -> str:
    return _verify_text(result)


# --------------------------------------------------------------------------- resonances

def _resonances_record(r, scene=None) -> dict:
    return {"model": r.model, "near_width": r.near_width, "parameters": dict(r.parameters),
            "resonances": [dict(row) for row in r.rows]}


def _resonances_summary(r, scene=None) -> str:
    lines = [f"model: {r.model}",
             f"{'condition':14s} {'kind':12s} {'distance':>10s}  {'near':4s}  covered by"]
    for row in r.rows:
        near = "yes" if row["near"] else ("-" if not row["matters"] else "no")
        cov = ", ".join(row["covered_by"]) or "none"
        lines.append(f"{row['condition']:14s} {row['kind']:12s} {row['distance']:+10.4f}  "
                     f"{near:4s}  {cov}")
    lines.append(f"near: |distance| < {r.near_width:g} with its excitation on "
                 "('-': excitation off)")
    return "\n".join(lines)


def _sweep_checks_record(checks, scene=None) -> dict:
    """The sweep's record with ``verify`` and ``ode_sweep`` added (:class:`pendres.verify.SweepChecks`)."""
    return checks.record(_sweep_record(checks.sweep, scene))


def _sweep_checks_summary(checks, scene=None) -> str:
    return "\n".join(x for x in (_sweep_summary(checks.sweep, scene), _sweep_checks_text(checks)) if x)


_RECORDS = {"Trajectory": _trajectory_record, "Modulation": _modulation_record,
            "Comparison": _modulation_record, "SteadyStates": _steady_record,
            "Sweep": _sweep_record, "Family": _family_record, "CountMap": _map_record,
            "Curves": _curves_record, "Verification": _verify_record,
            "ResonanceTable": _resonances_record}
_RECORDS["SweepChecks"] = _sweep_checks_record
_RECORDS["ValidityMap"] = lambda vm, scene=None: vm.record()      # pendres.verify.ValidityMap
_SUMMARIES = {"Trajectory": _trajectory_summary, "Modulation": _modulation_summary,
              "Comparison": _modulation_summary, "SteadyStates": _steady_summary,
              "Sweep": _sweep_summary, "Family": _sweep_summary, "CountMap": _map_summary,
              "Curves": _curves_summary, "Verification": _verify_summary,
              "ResonanceTable": _resonances_summary}
_SUMMARIES["SweepChecks"] = _sweep_checks_summary


def _validity_summary(vm, scene=None) -> str:
    return _validity_text(vm)


_SUMMARIES["ValidityMap"] = _validity_summary


# --------------------------------------------------------------------------- exact response

def _exact_record(result, scene=None, **options) -> dict:
    return result.record(scene, **options)      # pendres.torus: ExactStates, ExactSweep


def _exact_summary(result, scene=None, **options) -> str:
    return result.summary(scene, **options)


for _kind_name in ("ExactStates", "ExactSweep"):
    _RECORDS[_kind_name] = _exact_record
    _SUMMARIES[_kind_name] = _exact_summary
