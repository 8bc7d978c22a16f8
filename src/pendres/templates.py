"""Output names templated from the scene: ``-o 'out/c2={params.c2}_s1={params.sigma1}.h5'``.

One function, :func:`render`, used by the shared output option of every
command and by ``pendres batch``, so that a batch point and a shell run name
their files the same way. Fields are the scene's vocabulary:

- ``{params.NAME}`` for every parameter of ``Params.attrs()`` (``w, c1, ...,
  sigma1, sigma2``), with an optional format spec: ``{params.c2:.4f}``;
- ``{coefficients}``, the coefficient set;
- ``{scene}``, the scene file's name without its suffix (``scene`` when the
  scene was not read from a file).

A width or precision beyond the longest file name (``limits.MAX_NAME_BYTES``), an
unknown field, a broken template or a bad format spec is a usage error
(:class:`~pendres.errors.SceneError`, one line, exit code 2).
"""

from __future__ import annotations

import re
import string
from pathlib import Path

from .errors import SceneError
from .limits import MAX_NAME_BYTES

#: The numbers in a format spec (width, precision): bounded before formatting, since
#: ``{params.c2:>999999999}`` would build a gigabyte-long string.
_SPEC_NUMBERS = re.compile(r"\d+")


def fields(scene) -> dict:
    """Template field name -> value for ``scene`` (a :class:`~pendres.params.Scene`)."""
    out = {f"params.{k}": v for k, v in scene.params.attrs().items()}
    out["coefficients"] = scene.coefficients
    out["scene"] = Path(scene.path).stem if scene.path else "scene"
    return out


def is_template(text: str | None) -> bool:
    """True when ``text`` has a brace: a replacement field (``{...}``) or an escaped brace
    (``{{``, ``}}``), which :func:`render` turns into the literal one."""
    return bool(text) and ("{" in text or "}" in text)


def render(template: str | None, scene, key: str = "--output") -> str | None:
    """``template`` with its ``{field[:spec]}`` replaced by the scene's values.

    ``None`` and names without fields are returned unchanged.
    """
    if template is None or not is_template(template):
        return template
    values = fields(scene)
    expected = "a name whose {fields} are among " + ", ".join("{" + k + "}" for k in values)
    out = []
    try:
        parsed = list(string.Formatter().parse(template))
    except ValueError as exc:
        raise SceneError(key, template, f"a valid template ({exc})") from None
    for literal, name, spec, conversion in parsed:
        out.append(literal)
        if name is None:
            continue
        if name not in values or conversion:
            raise SceneError(key, template, expected, hint=f"unknown field {{{name}}}"
                             if name not in values else "no !conversion allowed")
        wide = _SPEC_NUMBERS.findall(spec or "")
        if any(len(n) > 3 or int(n) > MAX_NAME_BYTES for n in wide):
            raise SceneError(key, template, f"a format for {{{name}}} whose width and precision are at "
                             f"most {MAX_NAME_BYTES} (the longest file name, limits.MAX_NAME_BYTES)")
        try:
            out.append(format(values[name], spec or ""))
        except ValueError as exc:
            raise SceneError(key, template, f"a valid format for {{{name}}} ({exc})") from None
    return "".join(out)
