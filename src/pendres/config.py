"""YAML scene -> validated :class:`~pendres.params.Scene`.

The only YAML reader. Validation happens here, before any work: unknown keys
(with a did-you-mean), wrong types and non-finite numbers are caught against
the schema below; physical ranges are checked by the records in ``params``.
Every failure is a :class:`~pendres.errors.SceneError` whose one-line message
names the key, the value and what was expected.
"""

from __future__ import annotations

import copy
import difflib
import math
import os
import re
import sys
from pathlib import Path

import yaml

from . import limits, models
from .errors import BROKEN_YAML, MISSING, UNKNOWN, Missing, SceneError
from .params import (Axis, Initial, Outputs, Params, Scene, SolverOptions,
                     TimeGrid, SWEEPABLE)

class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):
    """Safe YAML loader that also reads 1e-9 (no dot) as a number, as users write it.

    Built on libyaml's parser where PyYAML has it (eight times faster on a scene, which
    matters for batch runs of thousands of points), on the pure-Python one otherwise.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def _check_nodes(root, where: str) -> None:
    """Refuse a composed YAML document that is too deep, expands to too many nodes once
    aliases are followed (an alias bomb), or repeats a key within one mapping.

    Iterative, so that a deep document cannot exhaust the interpreter's stack; the
    expanded size is counted per distinct node (memoised), so the count itself is cheap.
    """
    size: dict[int, int] = {}
    # (node, dotted path, depth, children done?)
    stack = [(root, "", 0, False)]
    while stack:
        node, path, depth, done = stack.pop()
        if id(node) in size and not done:
            continue
        children = ([v for kv in node.value for v in kv] if isinstance(node, yaml.MappingNode)
                    else list(node.value) if isinstance(node, yaml.SequenceNode) else [])
        if done:
            total = 1 + sum(size[id(c)] for c in children)
            if total > limits.MAX_YAML_NODES:
                raise SceneError(path or where, Missing(f"a document that expands to more than "
                                 f"{limits.MAX_YAML_NODES} YAML nodes (aliases followed)"),
                                 f"at most {limits.MAX_YAML_NODES} (pendres.limits.MAX_YAML_NODES)")
            size[id(node)] = total
            continue
        if depth > limits.MAX_YAML_DEPTH:
            raise SceneError(path or where, Missing(f"collections nested more than "
                             f"{limits.MAX_YAML_DEPTH} levels deep"),
                             f"at most {limits.MAX_YAML_DEPTH} levels (a scene needs 3)")
        if isinstance(node, yaml.ScalarNode):
            _check_number_text(node, path or where)
        size[id(node)] = 0   # being visited: a recursive alias counts as nothing more
        stack.append((node, path, depth, True))
        if isinstance(node, yaml.MappingNode):
            first: dict = {}
            for k, v in node.value:
                name = k.value if isinstance(k, yaml.ScalarNode) else "?"
                dotted = f"{path}.{name}" if path else str(name)
                if isinstance(k, yaml.ScalarNode) and k.tag != "tag:yaml.org,2002:merge":
                    if name in first:
                        raise SceneError(dotted, Missing(
                            f"the key twice (lines {first[name]} and {k.start_mark.line + 1})"),
                            "each key once in a mapping")
                    first[name] = k.start_mark.line + 1
                stack.append((k, dotted, depth + 1, False))
                stack.append((v, dotted, depth + 1, False))
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                stack.append((v, f"{path}[{i}]", depth + 1, False))


#: Plain scalars YAML 1.1 reads as numbers that nobody writing a scene means as such:
#: base-60 (``1:30`` is 90), hexadecimal, octal (``017`` is 15) and binary integers.
_SURPRISING_NUMBER = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?::[0-5]?[0-9])+(?:\.[0-9_]*)?"
                                r"|0x[0-9a-fA-F_]+|0o?[0-7_]+|0b[01_]+)$")


def _same_in_octal(text: str) -> bool:
    """``0``, ``00``, ``07``: octal and decimal readings agree, nothing to refuse."""
    digits = text.lstrip("+-").replace("_", "")
    return digits.isdigit() and int(digits, 8 if len(digits) > 1 and set(digits) <= set("01234567")
                                    else 10) == int(digits)


def _check_number_text(node, where: str) -> None:
    """Refuse a plain scalar that YAML 1.1 turns into a number the text does not show."""
    if not node.style and node.tag in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float") \
            and _SURPRISING_NUMBER.match(node.value) and not _same_in_octal(node.value):
        raise SceneError(where, node.value, "a decimal number (YAML 1.1 reads this text as a "
                         "base-60, hexadecimal, octal or binary number; quote it if it is a string)")


def yaml_load(text: str, where: str = "scene"):
    """Parse YAML text with the checks of :func:`_check_nodes` applied before construction."""
    loader = _Loader(text)
    try:
        try:
            node = loader.get_single_node()
        except RecursionError:      # the pure-Python parser
            raise SceneError(where, Missing("collections nested too deeply to read"),
                             f"at most {limits.MAX_YAML_DEPTH} levels (a scene needs 3)") from None
        except yaml.YAMLError as exc:   # libyaml refuses beyond its own nesting limit
            if "nesting depth" not in str(getattr(exc, "problem", "") or ""):
                raise
            raise SceneError(where, Missing("collections nested too deeply to read"),
                             f"at most {limits.MAX_YAML_DEPTH} levels (a scene needs 3)") from None
        if node is None:
            return None
        _check_nodes(node, where)
        try:
            return loader.construct_document(node)
        except ValueError as exc:   # an integer beyond Python's digit limit for int(str)
            raise SceneError(where, Missing("a number too long to read"),
                             f"a number of at most {sys.get_int_max_str_digits() or 4300} digits") from exc
    finally:
        loader.dispose()


NUMBER, INT, STR, LIST, SECTION = "a number", "an integer", "a string", "a list", "a mapping"

_AXIS = {"parameter": STR, "from": NUMBER, "to": NUMBER, "num": INT}

#: The scene vocabulary: section -> key -> kind. One source of truth for what
#: a scene may contain (documented in the README's scene reference).
SCHEMA: dict = {
    "params": {k: NUMBER for k in ("w", "c1", "c2", "f1", "f2", "p1", "p2", "sigma2",
                                   "rx", "px", "sigma1", "ry", "py")},
    "initial": {k: NUMBER for k in ("z", "zdot", "phi", "phidot")},
    "time": {"start": NUMBER, "end": NUMBER, "samples": INT, "dt": NUMBER},
    "solver": {"rtol": NUMBER, "atol": NUMBER, "max_steps": INT, "method": STR},
    "coefficients": STR,
    "model": STR,
    "order": INT,
    "outputs": {"series": LIST, "extrema": LIST},
    "sweep": {**_AXIS, "family": SECTION},
    "map": {"x": _AXIS, "y": _AXIS},
}


def _did_you_mean(word: str, choices) -> str:
    if not isinstance(word, str):
        return ""
    same = [c for c in choices if c.lower() == word.lower()]
    if same:
        return f"did you mean '{same[0]}'?"
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'?" if close else ""


def _unknown(key: str, choices) -> SceneError:
    leaf = key.rsplit(".", 1)[-1]
    return SceneError(key, UNKNOWN, "one of " + ", ".join(choices),
                      _did_you_mean(leaf, choices))


def finite(value) -> bool:
    """A finite number, also for integers too large for a float (``math.isfinite`` raises)."""
    return abs(value) <= 1e300 if isinstance(value, int) else math.isfinite(value)


def _check_types(data, schema, prefix: str = "") -> None:
    if not isinstance(data, dict):
        raise SceneError(prefix.rstrip(".") or "scene", data, SECTION)
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if not isinstance(key, str) or key not in schema:
            raise _unknown(dotted, schema)
        kind = schema[key]
        if isinstance(kind, dict):
            _check_types(value, kind, dotted + ".")
        elif kind == NUMBER:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise SceneError(dotted, value, NUMBER)
            if not finite(value):
                raise SceneError(dotted, value, "a finite number")
        elif kind == INT:
            if isinstance(value, float) and value.is_integer():
                continue  # 1e6 in YAML is a float; a whole value is accepted
            if isinstance(value, bool) or not isinstance(value, int):
                raise SceneError(dotted, value, INT)
        elif kind == STR and not isinstance(value, str):
            raise SceneError(dotted, value, STR)
        elif kind == LIST and not isinstance(value, list):
            raise SceneError(dotted, value, LIST)
        elif kind == SECTION and not isinstance(value, dict):
            raise SceneError(dotted, value, SECTION)


def _ints(section: dict, *keys) -> dict:
    out = dict(section)
    for k in keys:
        if isinstance(out.get(k), float):
            out[k] = int(out[k])
    return out


def _params(d: dict) -> Params:
    d = dict(d)
    if "w" not in d:
        raise SceneError("params.w", MISSING, "a positive number (the key is required)")
    for a, b in (("px", "sigma1"), ("p2", "sigma2")):
        if a in d and b in d:
            raise SceneError(f"params.{b}", d[b], f"either params.{a} or params.{b}, not both")
    if "sigma1" in d:
        d["px"] = 1.0 + d.pop("sigma1")
    if "sigma2" in d:
        d["p2"] = d["w"] + d.pop("sigma2")
    return Params(**d)


def _axis(d: dict, key: str) -> Axis:
    for k in ("parameter", "from", "to", "num"):
        if k not in d:
            raise SceneError(f"{key}.{k}", MISSING, "a value (from, to, num and parameter are required)")
    d = _ints(d, "num")
    return Axis(d["parameter"], d["from"], d["to"], d["num"], key=key)


def _family(d: dict) -> tuple[str, tuple[float, ...]]:
    if len(d) != 1:
        raise SceneError("sweep.family", d, "one parameter mapped to a list of values")
    (name, values), = d.items()
    if name not in SWEEPABLE:
        raise SceneError(f"sweep.family.{name}", UNKNOWN,
                         "one of " + ", ".join(SWEEPABLE), _did_you_mean(name, SWEEPABLE))
    if not isinstance(values, list) or not values or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and finite(v) for v in values):
        raise SceneError(f"sweep.family.{name}", values, "a non-empty list of finite numbers")
    return name, tuple(float(v) for v in values)


def build_scene(data: dict, source: str = "", path: str | None = None) -> Scene:
    """Validate a scene given as a mapping (what the YAML file holds)."""
    if data is None:
        data = {}
    _check_types(data, SCHEMA)
    if "params" not in data:
        raise SceneError("params", MISSING, "a mapping of the system parameters (at least w)")
    sweep = data.get("sweep") or {}
    family = _family(sweep["family"]) if "family" in sweep else None
    sweep_axis = {k: v for k, v in sweep.items() if k != "family"}
    m = data.get("map")
    if "time" in data and "end" not in data["time"]:
        # TimeGrid's one required field: named here, as params.w is, not a TypeError
        raise SceneError("time.end", MISSING, "a final time > time.start (the key is required)")
    scene = Scene(
        params=_params(data["params"]),
        initial=Initial(**data.get("initial", {})),
        time=TimeGrid(**_ints(data["time"], "samples")) if "time" in data else None,
        solver=SolverOptions(**_ints(data.get("solver", {}), "max_steps")),
        coefficients=data.get("coefficients", "derived"),
        model=data.get("model", "primary"),
        order=int(data.get("order", 1)),
        outputs=Outputs(**data.get("outputs", {})),
        sweep=_axis(sweep_axis, "sweep") if sweep_axis else None,
        family=family,
        map=(_axis(m.get("x", {}), "map.x"), _axis(m.get("y", {}), "map.y")) if m else None,
        source=source,
        path=path,
    )
    models.check_scene(scene)
    return scene


def _parse_value(text: str, key: str):
    try:
        return yaml_load(text, where=f"--set {key}") if text.strip() else None
    except yaml.YAMLError:
        return text


def apply_overrides(data: dict, overrides) -> dict:
    """Apply ``dotted.key=VALUE`` strings to a scene mapping (VALUE is read as YAML).

    A VALUE of ``null`` (or nothing) removes the key, so that e.g. ``time.dt=null``
    lets ``time.samples`` define the grid.
    """
    data = copy.deepcopy(data) if data else {}
    for item in overrides or ():
        if "=" not in item:
            raise SceneError("--set", item, "dotted.key=VALUE, e.g. params.c2=0.004")
        dotted, text = item.split("=", 1)
        dotted = dotted.strip()
        if not dotted or "" in dotted.split("."):
            raise SceneError("--set", item, "dotted.key=VALUE with a key before '=', e.g. params.c2=0.004")
        parts = dotted.split(".")
        schema, node = SCHEMA, data
        for i, part in enumerate(parts):
            here = ".".join(parts[: i + 1])
            if not isinstance(schema, dict) or part not in schema:
                raise _unknown(here, schema if isinstance(schema, dict) else {})
            if i == len(parts) - 1:
                if isinstance(schema[part], dict):
                    raise SceneError(f"--set {dotted}", text, f"a leaf key below '{dotted}'")
                value = _parse_value(text, dotted)
                if value is None:
                    node.pop(part, None)
                else:
                    node[part] = value
            else:
                node = node.setdefault(part, {})
                if not isinstance(node, dict):
                    raise SceneError(here, node, SECTION)
                schema = schema[part]
    return data


def scene_mapping(text: str, where: str = "scene") -> dict:
    """The mapping a scene's YAML text holds (empty for an empty file); broken YAML or a
    document that is not a mapping is a :class:`SceneError` naming ``where``."""
    try:
        data = yaml_load(text, where)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise SceneError(where, BROKEN_YAML, f"valid YAML: {problem}{at}") from None
    if data is not None and not isinstance(data, dict):
        raise SceneError(where, data, "a YAML mapping with sections such as params, time")
    return data or {}


def parse_scene(text: str, overrides=(), path: str | None = None) -> Scene:
    """Scene from YAML text, with optional ``dotted.key=VALUE`` overrides."""
    data = apply_overrides(scene_mapping(text, path or "scene"), overrides)
    return build_scene(data, source=text, path=path)


def read_text(path, key: str = "SCENE", what: str = "scene file") -> str:
    """The text of a scene-like file (scenes, batch manifests): a regular file (a FIFO or a
    device is refused before it is opened) of at most ``limits.MAX_SCENE_BYTES``, UTF-8.
    Anything else is a :class:`SceneError` on ``key``."""
    import stat
    p = Path(path)
    cap = limits.MAX_SCENE_BYTES
    try:
        mode = os.stat(p).st_mode   # before opening: opening a FIFO would block
        if stat.S_ISDIR(mode):
            raise IsADirectoryError
        if not stat.S_ISREG(mode):
            raise SceneError(key, str(path), "a regular file (not a device, pipe or socket)")
        with open(p, "rb") as fh:
            raw = fh.read(cap + 1)
        if len(raw) > cap:
            raise SceneError(key, str(path), f"a {what} of at most {cap} bytes "
                             "(pendres.limits.MAX_SCENE_BYTES)")
        return raw.decode("utf-8")
    except FileNotFoundError:
        raise SceneError(key, str(path), f"an existing {what}") from None
    except IsADirectoryError:
        raise SceneError(key, str(path), "a file, not a directory") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        if isinstance(exc, SceneError):
            raise
        raise SceneError(key, str(path), f"a readable UTF-8 file ({exc.__class__.__name__})") from None


def load_scene(path, overrides=()) -> Scene:
    """Read and validate a scene file (:func:`read_text`)."""
    return parse_scene(read_text(path), overrides, path=str(path))
