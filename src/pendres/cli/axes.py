"""Sweep and map axes from the command line and the scene (options first, then the scene).

Parsing: values (ranges, family members) are checked once, by the library entry points
(:func:`pendres.sweeps.sweep`, ``family_sweep``, ``count_map``), before any work. Only the
parameter names are looked at here, with the same checks (``sweeps.check_parameter``,
``check_distinct``), because which section of the scene applies depends on them.
"""

from __future__ import annotations

import math

from ..errors import MISSING, SceneError
from ..params import Axis
from ..sweeps import check_distinct, check_parameter, check_range


def resolve_axis(scene_axis, parameter=None, start=None, stop=None, num=None, key="sweep",
                 option_prefix="--", params=None, model=None):
    """The swept axis: command-line values first, then the scene's section for that parameter.

    The scene's from/to/num are used only when the scene sweeps the same
    parameter (they mean nothing for another one). With ``params`` the end
    values are checked as values of that parameter (e.g. c2 >= 0) by the same
    check the sweep makes (``sweeps.check_range``); the commands leave that to it.
    """
    if parameter is None:
        if scene_axis is None:
            raise SceneError(f"{key}.parameter", MISSING,
                             "a parameter to sweep (on the command line or in the scene)")
        parameter = scene_axis.parameter
    check_parameter(parameter, f"{key}.parameter", model=model)
    same = scene_axis is not None and scene_axis.parameter == parameter
    chosen = {}
    for name, value, attr in (("from", start, "start"), ("to", stop, "stop"), ("num", num, "num")):
        if value is None and same:
            value = getattr(scene_axis, attr)
        if value is None:
            why = (f"the scene's {key} is for {scene_axis.parameter}" if scene_axis is not None
                   else f"the scene has no {key} section")
            raise SceneError(f"{option_prefix}{name}", MISSING, f"a value for {parameter} ({why})")
        chosen[name] = value
    axis = Axis(parameter, chosen["from"], chosen["to"], chosen["num"], key=key)
    if params is not None:
        check_range(params, parameter, [axis.start, axis.stop], key)
    return axis


def resolve_map(scene, x=None, y=None, x_range=(None, None, None), y_range=(None, None, None)):
    """The two axes of a map: command-line values first, then the scene's map section."""
    sx, sy = scene.map if scene.map else (None, None)
    x_name = x or (sx.parameter if sx else None)
    y_name = y or (sy.parameter if sy else None)
    if x_name is not None:
        check_distinct(x_name, y_name)   # before the ranges: which section applies depends on it
    ax = resolve_axis(sx, x, *x_range, key="map.x", option_prefix="--x-", model=scene.model_ref)
    ay = resolve_axis(sy, y, *y_range, key="map.y", option_prefix="--y-", model=scene.model_ref)
    return ax, ay


def one_family(texts) -> str | None:
    """The one ``--family`` given (repeating it would silently drop all but the last)."""
    texts = tuple(texts or ())
    if len(texts) > 1:
        raise SceneError("--family", texts[1], f"--family given once (got {len(texts)}: "
                         + " and ".join(texts) + ")")
    return texts[0] if texts else None


def parse_family(text: str, model=None) -> tuple[str, tuple[float, ...]]:
    """``PARAM=v1,v2,...`` -> (PARAM, values); the values are checked by the sweep."""
    if "=" not in text:
        raise SceneError("--family", text, "PARAM=v1,v2,... e.g. c2=0.002,0.004")
    name, _, rest = text.partition("=")
    name = name.strip()
    try:
        values = tuple(float(v) for v in rest.split(","))
    except ValueError:
        raise SceneError("--family", text, "PARAM=v1,v2,... with numbers after '='") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise SceneError("--family", text, "PARAM=v1,v2,... with finite numbers")
    check_parameter(name, "--family", model=model)
    return name, values
