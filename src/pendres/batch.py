"""Parameter studies as batches of ordinary command runs: manifest, points, resume, collect.

A manifest (YAML, read by :func:`load_manifest`) names a base scene, the
command to run at each point with its options, an output-name template
(:mod:`pendres.templates`) and the points: a ``grid`` (Cartesian product of
lists or ``{from, to, num}`` ranges of scene keys, first key slowest) or an
explicit list of ``points`` (mappings of scene keys to values)::

    scene: fig6.yaml               # relative to the manifest's folder
    command: steady
    options: [--all-roots]
    set: [coefficients=derived]    # overrides common to every point
    grid:
      params.c2: {from: 0.001, to: 0.025, num: 10}
      params.sigma2: [-0.06, -0.04, -0.02]
    output: "c2={params.c2:.5f}_sigma2={params.sigma2:.5f}.h5"
    folder: batch-out              # outputs go below it (default: batch-out)

Each point becomes one run of ``pendres COMMAND [ARGS] SCENE OPTIONS --set
... -o OUTPUT --format json -q``; ``pendres.cli.batch`` executes them. A run
that succeeded leaves its output file and, next to it, ``OUTPUT.json``: its
record (overrides, status, exit code, seconds, key results), written after the
output file was renamed into place. A re-run skips a point whose output and
record both exist, whose record says done with the same command line and
whose file is not marked ``complete = 0``: atomic writes make that
trustworthy, and a run killed half-way leaves neither.

:func:`digest` reduces a command's JSON document to the scalar results kept
in the record; ``io_hdf5.write_collection`` gathers them into one HDF5 file whose
dimensions are the grid's keys (xarray opens it as a labelled cube).

No function here prints; only :func:`write_record` writes files.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

from .config import (
    SCHEMA, _check_types, _did_you_mean, apply_overrides, build_scene, finite, load_scene,
    read_text, scene_mapping, yaml_load)
from .exitcodes import EXIT_VERDICT
from .errors import BROKEN_YAML, MISSING, UNKNOWN, PendresError, SceneError
from .limits import MAX_BATCH_POINTS
from .files import atomic_path, name_problem
from .kinds import DONE, FAILED, SKIPPED, VERDICTS  # noqa: F401  (the run statuses, batch.DONE ...)
from .templates import render

#: Commands a batch may run, with the positional arguments they take before SCENE.
COMMANDS = ("steady", "simulate", "modulate", "sweep", "map", "curves", "verify")
#: A run that exits with ``EXIT_VERDICT`` (``verify``: a state not confirmed) completed: its
#: record is ``done`` (a re-run gives the same verdict); the batch as a whole exits with it.
#: Options the batch sets itself (refused in a manifest's ``options``).
RESERVED_OPTIONS = ("-o", "--output", "--format", "--set", "-q", "--quiet", "--plot",
                    "--energy-plot", "-h", "--help")
MANIFEST_KEYS = ("scene", "command", "arguments", "options", "set", "grid", "points",
                 "output", "folder")
#: Status of a run in its record (``kinds.DONE``, ``SKIPPED``, ``FAILED``).
RECORD_SUFFIX = ".json"


@dataclass(frozen=True)
class Manifest:
    """A validated manifest. ``points`` are mappings scene key -> value, in run order;
    ``grid`` is ``((key, values), ...)`` for a grid and ``None`` for an explicit list."""

    scene: Path
    command: str
    arguments: tuple[str, ...]
    options: tuple[str, ...]
    fixed: tuple[str, ...]
    points: tuple[dict, ...]
    grid: tuple[tuple[str, tuple], ...] | None
    output: str
    folder: Path
    source: str = ""
    path: str | None = None
    scene_text: str = ""


@dataclass
class Task:
    """One run: everything a worker needs (plain data, picklable)."""

    index: int
    command: str
    args: list[str]
    overrides: dict
    output: str | None
    key: dict | None = None     # what the result depends on (point_key)
    message: str = ""           # set when the point is refused before running


def _strings(value, key: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if not isinstance(value, list) or not all(isinstance(v, (str, int, float)) for v in value):
        raise SceneError(key, value, "a list of strings")
    return tuple(str(v) for v in value)


def _axis_values(key: str, spec) -> tuple:
    where = f"grid.{key}"
    if isinstance(spec, list):
        if not spec:
            raise SceneError(where, spec, "a non-empty list of values or {from, to, num}")
        return tuple(spec)
    if isinstance(spec, dict):
        if set(spec) != {"from", "to", "num"}:
            raise SceneError(where, spec, "a list of values or a mapping with exactly from, to, num")
        a, b, n = spec["from"], spec["to"], spec["num"]
        for k, v in (("from", a), ("to", b)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not finite(v):
                raise SceneError(f"{where}.{k}", v, "a finite number")
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_BATCH_POINTS:
            raise SceneError(f"{where}.num", n, f"an integer in [1, {MAX_BATCH_POINTS}] "
                             "(limits.MAX_BATCH_POINTS)")
        import numpy as np
        return tuple(np.linspace(float(a), float(b), n).tolist())
    raise SceneError(where, spec, "a list of values or {from, to, num}")


def _too_many(count: int, key: str, value) -> None:
    if count > MAX_BATCH_POINTS:
        raise SceneError(key, value, f"at most {MAX_BATCH_POINTS} points (limits.MAX_BATCH_POINTS; "
                         f"this one has {count})")


def parse_manifest(text: str, path: str | None = None, folder: str | None = None) -> Manifest:
    """Validate a manifest given as YAML text (``folder`` overrides the manifest's).

    Its scene gets every check a scene file gets (:func:`pendres.config.read_text`: a
    regular UTF-8 file of bounded size; a YAML mapping of the scene vocabulary); the
    number of points is bounded (``limits.MAX_BATCH_POINTS``) before a grid is expanded.
    """
    import yaml
    where = path or "manifest"
    try:
        data = yaml_load(text, where)
    except yaml.YAMLError as exc:
        raise SceneError(where, BROKEN_YAML, f"valid YAML: {getattr(exc, 'problem', exc)}") from None
    if not isinstance(data, dict):
        raise SceneError(where, data, "a YAML mapping with scene, command, grid or points, output")
    for k in data:
        if k not in MANIFEST_KEYS:
            # a scene given where a manifest belongs is the likely mistake: say so
            hint = ("this looks like a scene, not a manifest: run `pendres COMMAND SCENE`, "
                    "or name it in a manifest's scene key" if k in SCHEMA
                    else _did_you_mean(str(k), MANIFEST_KEYS))
            raise SceneError(str(k), UNKNOWN, "one of " + ", ".join(MANIFEST_KEYS), hint)
    for k in ("scene", "command", "output"):
        if not isinstance(data.get(k), str) or not data[k]:
            raise SceneError(k, data.get(k, MISSING), "a string" if k in data else "this key")
    if data["command"] not in COMMANDS:
        raise SceneError("command", data["command"], "one of " + ", ".join(COMMANDS))
    base = Path(path).parent if path else Path(".")
    scene = Path(data["scene"])
    scene = scene if scene.is_absolute() else base / scene
    scene_text = read_text(scene, "scene")
    _check_types(scene_mapping(scene_text, f"scene {data['scene']}"), SCHEMA)
    options = _strings(data.get("options"), "options")
    for opt in options:
        if opt.split("=", 1)[0] in RESERVED_OPTIONS:
            raise SceneError("options", opt, "options of the command other than "
                             + ", ".join(RESERVED_OPTIONS) + " (the batch sets those)")
    fixed = _strings(data.get("set"), "set")
    if ("grid" in data) == ("points" in data):
        raise SceneError("grid", data.get("grid", "nothing"), "either grid or points (exactly one)")
    if "grid" in data:
        g = data["grid"]
        if not isinstance(g, dict) or not g:
            raise SceneError("grid", g, "a mapping scene key -> list of values or {from, to, num}")
        grid = tuple((str(k), _axis_values(str(k), v)) for k, v in g.items())
        _too_many(math.prod(len(v) for _, v in grid), "grid", "a grid of " + " x ".join(
            str(len(v)) for _, v in grid) + " values")
        keys = [k for k, _ in grid]
        points = tuple(dict(zip(keys, combo)) for combo in itertools.product(*(v for _, v in grid)))
    else:
        pts = data["points"]
        if not isinstance(pts, list) or not pts or not all(isinstance(p, dict) for p in pts):
            raise SceneError("points", pts, "a non-empty list of mappings scene key -> value")
        _too_many(len(pts), "points", f"a list of {len(pts)} points")
        grid, points = None, tuple({str(k): v for k, v in p.items()} for p in pts)
    out_folder = folder if folder is not None else data.get("folder", "batch-out")
    if not isinstance(out_folder, str) or not out_folder:
        raise SceneError("folder", out_folder, "a folder name")
    return Manifest(scene=scene, command=data["command"],
                    arguments=_strings(data.get("arguments"), "arguments"), options=options,
                    fixed=fixed, points=points, grid=grid, output=data["output"],
                    folder=Path(out_folder), source=text, path=path, scene_text=scene_text)


def load_manifest(path, folder: str | None = None) -> Manifest:
    """Read (as a scene file is read: :func:`pendres.config.read_text`) and validate a manifest."""
    return parse_manifest(read_text(path, "MANIFEST", "manifest file"), str(path), folder)


def override_text(key: str, value) -> str:
    """``key=value`` as ``--set`` reads it back to the same value (YAML)."""
    if isinstance(value, float):
        text = repr(value)
    elif isinstance(value, (bool, int, str)) or value is None:
        text = json.dumps(value) if not isinstance(value, str) else value
    else:
        text = json.dumps(value)
    return f"{key}={text}"


def _escape(name: str) -> str:
    """A rendered name as ``-o`` takes it literally: the command renders ``-o`` itself, so a
    brace in a rendered name (``{{`` in the template, a brace in the folder) is doubled."""
    return name.replace("{", "{{").replace("}", "}}")


def point_key(manifest: Manifest, sets, output: str | None) -> dict:
    """What a run's result depends on, independent of how paths were spelled or where the
    batch was started from: the command, its arguments and options, the point's overrides,
    the scene's text (by its digest) and the output's absolute, normalised path. A record
    is reused only when its key equals the point's (:func:`completed_record`)."""
    return {"command": manifest.command, "arguments": list(manifest.arguments),
            "options": list(manifest.options), "set": list(sets),
            "scene_sha256": _digest(manifest.scene_text),
            "output": _absolute(output) if output else None}


def _digest(text: str) -> str:
    import hashlib
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _absolute(path) -> str:
    """``path`` absolute and normalised (``out``, ``./out/``, ``/here/out`` agree), without a
    system call per point; the folder itself is resolved once (:func:`tasks`)."""
    return os.path.normpath(os.path.join(os.getcwd(), os.fspath(path)))


def tasks(manifest: Manifest) -> list[Task]:
    """One :class:`Task` per point, its output name rendered from its own scene.

    Raises SceneError for what would fail at every point (an unknown scene key
    in the grid, a broken template) and for outputs that are not each a file of
    their own inside the folder (two points on one file after the paths are
    resolved, a name leading out of the folder, a name too long) and for a value that every
    point refuses alike (one of ``set``); a value refused at one point makes that point's
    task carry the message instead (it fails, the others run).
    """
    text = manifest.scene_text or manifest.scene.read_text(encoding="utf-8")
    raw = scene_mapping(text, str(manifest.scene))
    keys = {k for p in manifest.points for k in p}
    # key errors are the same at every point: refuse the manifest
    apply_overrides(raw, list(manifest.fixed) + [override_text(k, 0) for k in sorted(keys)])
    folder = _absolute(manifest.folder)
    out = []
    seen = {}
    refusals = []
    for i, point in enumerate(manifest.points):
        sets = list(manifest.fixed) + [override_text(k, v) for k, v in point.items()]
        args = [*manifest.arguments, str(manifest.scene), *manifest.options]
        for s in sets:
            args += ["--set", s]
        task = Task(index=i, command=manifest.command, args=args, overrides=dict(point), output=None,
                    key=point_key(manifest, sets, None))
        try:
            scene = build_scene(apply_overrides(raw, sets), source=text, path=str(manifest.scene))
        except PendresError as exc:
            task.message = str(exc)
            refusals.append(exc)
            out.append(task)
            continue
        name = render(manifest.output, scene, "output")
        problem = name_problem(name)
        if problem:
            raise SceneError("output", manifest.output, problem, hint=f"point {i} gives {name!r}")
        task.output = str(manifest.folder / name)
        resolved = _absolute(task.output)
        if not resolved.startswith(folder.rstrip(os.sep) + os.sep):
            raise SceneError("output", manifest.output, f"a name inside the folder {str(manifest.folder)!r} "
                             f"(point {i} gives {task.output!r})")
        if resolved in seen:
            raise SceneError("output", manifest.output, "a template that gives every point its own file "
                             f"(points {seen[resolved]} and {i} both give {resolved!r})")
        seen[resolved] = i
        task.key = point_key(manifest, sets, task.output)
        task.args += ["-o", _escape(task.output), "--format", "json", "-q"]
        if manifest.command == "verify" and not {"--jobs", "--scheduler"} & {
                o.split("=", 1)[0] for o in manifest.options}:
            task.args += ["--jobs", "1"]  # the batch's workers are the parallelism
        out.append(task)
    if len(refusals) == len(out) and len({str(e) for e in refusals}) == 1:
        # every point refused alike (a value of the manifest's `set`, such as order: 3): the
        # manifest is refused, nothing runs
        raise refusals[0]
    return out


def check_collect_target(collect, todo) -> None:
    """Refuse a ``--collect`` file that is one of the batch's own outputs or records."""
    target = _absolute(collect)
    for t in todo:
        if t.output and target in (_absolute(t.output), _absolute(record_path(t.output))):
            raise SceneError("--collect", str(collect), "a file other than the batch's own outputs "
                             f"and records (point {t.index} writes it)")


def record_path(output: str) -> str:
    return output + RECORD_SUFFIX


def write_record(output: str, record: dict) -> None:
    """The run's record next to its output, atomically (:func:`pendres.files.atomic_path`)."""
    with atomic_path(record_path(output)) as tmp:
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(record, f)


def completed_record(task: Task) -> dict | None:
    """The stored record of ``task`` when its output is there and complete, else None.

    The record must be a record of this very point (its ``key``, :func:`point_key`): a
    record that is not a JSON object, of another point or of an older format is treated
    as missing, and the point is redone. What is returned carries the task's own index,
    overrides and output, never the stored ones (a reordered grid keeps its labels).
    """
    if not task.output:
        return None
    try:
        with open(record_path(task.output), encoding="utf-8") as f:
            rec = json.load(f)
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(rec, dict) or rec.get("status") != DONE or rec.get("key") != task.key \
            or not isinstance(rec.get("results", {}), dict) or not os.path.isfile(task.output):
        return None
    # imported on first use: h5py stays off the start-up path
    from . import io_hdf5
    try:
        complete = io_hdf5.read_attr(task.output, "complete", default=1)
    except (OSError, ValueError):  # not an HDF5 file (replaced by something else): redo
        return None
    if complete in (0, False):
        return None
    return {**rec, "index": task.index, "overrides": task.overrides, "output": task.output,
            "args": task.args, "key": task.key}


def _scalar(v):
    if isinstance(v, bool):
        return v
    if isinstance(v, (int, float)):
        return v if not (isinstance(v, float) and not math.isfinite(v)) else None
    if isinstance(v, str):
        return v
    return None


def _steady(doc: dict, options) -> dict:
    roots = doc.get("roots", [])
    stable = [r for r in roots if r.get("stable")]
    out = {"n_stable": len(stable), "n_marginal": sum(bool(r.get("marginal")) for r in roots),
           "a1_max_stable": max((r["a1"] for r in stable), default=None),
           "a2_max_stable": max((r["a2"] for r in stable), default=None)}
    if "--all-roots" in options:  # otherwise the document lists the stable states only
        out["n_states"] = len(roots)
        out["n_invalid"] = sum(not r.get("valid", True) for r in roots)
    return out


def _sweep_member(doc: dict) -> dict:
    changes = doc.get("stability_changes", [])
    return {"n_branches": doc.get("n_branches"), "n_folds": len(doc.get("folds", [])),
            "n_hopf": sum(c.get("kind") == "hopf" for c in changes), "n_changes": len(changes),
            "max_states": max((len(p["roots"]) for p in doc.get("points", [])), default=0)}


def _sweep(doc: dict, options) -> dict:
    members = doc.get("members")
    if members is None:
        out = _sweep_member(doc)
        if "verify" in doc:                      # sweep --verify: the verdicts too
            out.update(ok=bool(doc["verify"].get("ok")), **_verdict_counts(doc["verify"]))
        return out
    parts = [_sweep_member(m) for m in members]
    return {k: sum(p[k] or 0 for p in parts) if k != "max_states" else max(p[k] for p in parts)
            for k in parts[0]} if parts else {}


def _map(doc: dict, options) -> dict:
    if "verdict" in doc:                         # map --verify
        return {"ok": bool(doc.get("ok")), **_verdict_counts(doc)}
    counts = [c for row in doc.get("count", []) for c in row]
    stable = [c for row in doc.get("stable", []) for c in row]
    return {"max_count": max(counts, default=None), "max_stable": max(stable, default=None),
            "multistable_points": sum(s > 1 for s in stable)}


def _simulate(doc: dict, options) -> dict:
    stats = doc.get("stats") or {}
    out = {"complete": bool(doc.get("complete")), "t_final": _scalar(doc.get("t_final"))}
    out.update({k: _scalar(stats.get(k)) for k in ("status", "steps", "rejected", "nfev")})
    out.update({f"extrema_{k}": v for k, v in (doc.get("extrema_found") or {}).items()})
    return out


def _modulate(doc: dict, options) -> dict:
    out = {k: _scalar(v) for k, v in doc.items() if _scalar(v) is not None and not isinstance(v, str)}
    for end in ("slow_final",):
        for k, v in (doc.get(end) or {}).items():
            out[f"{k}_final"] = _scalar(v)
    if "full_ode" in doc:
        out["full_ode_complete"] = bool(doc["full_ode"].get("complete"))
    return out


def _verdict_counts(doc: dict) -> dict:
    """``n_<verdict>`` for every word of the one vocabulary (pendres.kinds.VERDICTS)."""
    counts = doc.get("counts") or {}
    return {f"n_{v}": int(counts.get(v, 0)) for v in VERDICTS}


def _verify(doc: dict, options) -> dict:
    states = doc.get("states", [])
    out = {"ok": bool(doc.get("ok")), "n_states": len(states),
           "n_stable": sum(bool(s.get("stable")) for s in states),
           "n_cycles": len(doc.get("cycles", [])), "n_starts": len(doc.get("starts", []))}
    out.update(_verdict_counts(doc))
    errors = [s["error"] for s in states + doc.get("cycles", [])
              if isinstance(s.get("error"), (int, float))]
    out["max_error"] = max(errors, default=None)
    return out


def _curves(doc: dict, options) -> dict:
    kinds = [c.get("kind") for c in doc.get("curves", [])]
    out = {"n_curves": len(kinds), "n_fold_curves": kinds.count("fold"),
           "n_hopf_curves": kinds.count("hopf"), "n_points": len(doc.get("points", []))}
    return out


_DIGESTS = {"curves": _curves, "verify": _verify, "steady": _steady, "sweep": _sweep, "map": _map, "simulate": _simulate, "modulate": _modulate}


def digest(command: str, doc: dict, options=()) -> dict:
    """The scalar key results of one command's ``--format json`` document."""
    return _DIGESTS[command](doc, tuple(options))


def summary_counts(records) -> dict:
    counts = {DONE: 0, SKIPPED: 0, FAILED: 0}
    for r in records:
        counts[r["status"]] += 1
    return counts


def summary_table(records, seconds: float) -> str:
    """Plain text for stderr: counts, then one line per failed run with its message."""
    c = summary_counts(records)
    lines = [f"batch: {len(records)} runs: {c[DONE]} done, {c[SKIPPED]} skipped (already complete), "
             f"{c[FAILED]} failed; {seconds:.2f} s"]
    verdicts = [r for r in records if r["status"] != FAILED and r["exit_code"] == EXIT_VERDICT]
    if verdicts:
        lines[0] += f"; {len(verdicts)} with a failing verdict (exit code {EXIT_VERDICT}): runs " + \
            ", ".join(str(r["index"]) for r in verdicts)
    judged = [r["results"] for r in records if "n_confirmed" in (r.get("results") or {})]
    if judged:
        lines.append(f"verdicts over {len(judged)} run(s): "
                     + ", ".join(f"{sum(j.get(f'n_{v}', 0) for j in judged)} {v}" for v in VERDICTS))
    failed = [r for r in records if r["status"] == FAILED]
    if failed:
        lines.append(f"{'run':>5} {'exit':>4}  overrides -> message")
        for r in failed:
            over = ", ".join(f"{k}={v}" for k, v in r["overrides"].items())
            lines.append(f"{r['index']:>5} {r['exit_code']:>4}  {over} -> {r['message']}")
    return "\n".join(lines)


def base_scene(manifest: Manifest):
    """The manifest's scene with its common overrides (``set``): the parameters and
    coefficient set the collection's attributes describe."""
    return load_scene(str(manifest.scene), list(manifest.fixed))
