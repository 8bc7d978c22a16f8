"""The resonance conditions of the spring pendulum, and which slow-flow model covers each.

One source of truth for resonance conditions.  The list is what the multiple-scale
expansion reveals (``scripts/derive_slowflow.py``, ``denominators()``): expanding eqs.
(13)-(14) with the paper's orderings to eps^3 and every excitation frequency generic, the
particular solutions carry denominators natural^2 - frequency^2, whose linear factors that can
vanish for positive frequencies are exactly

    px - 1, p1 - 1, p2 - w          primary (an excitation at a natural frequency)
    py - w, px - 2w                 kinematic (horizontal support motion at the swing's
                                    frequency; vertical support motion at twice it:
                                    principal parametric resonance of the swing)
    2w - 1                          internal (the spring's frequency twice the swing's)
    py - (1 + w), py - |1 - w|      combination (py - w + 1 and py + w - 1 are the two signs
                                    of |1 - w|)

(tests/test_resonances.py re-derives the list and compares).  No other condition appears to
this order; in particular w = 1 and 1 = 3w do not (their would-be resonant terms have zero
coefficient at eps^3).

A condition *matters* for a scene only when its excitation is on (rx > 0 for px, f1 > 0 for
p1, f2 > 0 for p2, ry > 0 for py; the internal resonance always).  ``distance`` is the signed
difference of the two sides (e.g. px - 2w), in units of the dimensionless frequency.
"""

from __future__ import annotations

from dataclasses import dataclass

from .models import MODELS

#: A scene is *near* a resonance when |distance| is below this (the bands the models use).
NEAR = 0.05


@dataclass(frozen=True)
class Condition:
    key: str            # e.g. "px~2w"
    kind: str           # primary | kinematic | internal | combination
    text: str           # e.g. "px = 2w"
    excitation: str     # scene parameter that must be nonzero for it to matter ("" = always)
    what: str           # one line

    def distance(self, params) -> float:
        return _DISTANCE[self.key](params)

    def matters(self, params) -> bool:
        return not self.excitation or getattr(params, self.excitation) > 0


_DISTANCE = {
    "px~1": lambda p: p.px - 1.0,
    "p1~1": lambda p: p.p1 - 1.0,
    "p2~w": lambda p: p.p2 - p.w,
    "py~w": lambda p: p.py - p.w,
    "px~2w": lambda p: p.px - 2.0 * p.w,
    "1~2w": lambda p: 1.0 - 2.0 * p.w,
    "py~1+w": lambda p: p.py - (1.0 + p.w),
    "py~|1-w|": lambda p: p.py - abs(1.0 - p.w),
}

CONDITIONS = (
    Condition("px~1", "primary", "px = 1", "rx",
              "vertical support motion at the spring's natural frequency"),
    Condition("p1~1", "primary", "p1 = 1", "f1", "force f1 at the spring's natural frequency"),
    Condition("p2~w", "primary", "p2 = w", "f2", "moment f2 at the swing's natural frequency"),
    Condition("py~w", "kinematic", "py = w", "ry",
              "horizontal support motion at the swing's natural frequency"),
    Condition("px~2w", "kinematic", "px = 2w", "rx",
              "vertical support motion at twice the swing's frequency (parametric resonance)"),
    Condition("1~2w", "internal", "1 = 2w", "",
              "the spring's frequency twice the swing's (autoparametric energy exchange)"),
    Condition("py~1+w", "combination", "py = 1 + w", "ry",
              "horizontal support motion at the sum of the natural frequencies"),
    Condition("py~|1-w|", "combination", "py = |1 - w|", "ry",
              "horizontal support motion at the difference of the natural frequencies"),
)

BY_KEY = {c.key: c for c in CONDITIONS}

#: The resonance conditions each slow-flow model is derived for: its ``covers``.
COVERED_BY = {name: model.covers for name, model in MODELS.items()}

#: Which model to use for a condition when a scene sits near it: the first model of the
#: registry that covers it.
MODEL_FOR = {c.key: next(n for n, keys in COVERED_BY.items() if c.key in keys)
             for c in CONDITIONS if any(c.key in keys for keys in COVERED_BY.values())}


def table(params, near: float = NEAR) -> list[dict]:
    """Every condition with the scene's distance from it (JSON-ready dicts).

    Keys: key, kind, condition, distance, near (|distance| < near and the excitation is on),
    excitation, matters, covered_by (models deriving it, [] = none), description.
    """
    out = []
    for c in CONDITIONS:
        d = float(c.distance(params))
        out.append({
            "key": c.key, "kind": c.kind, "condition": c.text, "distance": d,
            "near": bool(abs(d) < near and c.matters(params)),
            "excitation": c.excitation or None, "matters": bool(c.matters(params)),
            "covered_by": [m for m, keys in COVERED_BY.items() if c.key in keys],
            "description": c.what,
        })
    return out


@dataclass(frozen=True)
class ResonanceTable:
    """Every resonance condition with a scene's distance from it (see :func:`table`)."""

    model: str                  # the scene's slow-flow model
    near_width: float           # |distance| below which a condition counts as near
    parameters: dict            # the frequencies and amplitudes the distances depend on
    rows: tuple                 # the dicts of :func:`table`


def resonance_table(params, model: str, near: float = NEAR) -> ResonanceTable:
    """The :class:`ResonanceTable` of ``params`` for a scene on ``model``."""
    shown = ("w", "px", "py", "p1", "p2", "rx", "ry", "f1", "f2")
    return ResonanceTable(model=model, near_width=near,
                          parameters={k: getattr(params, k) for k in shown},
                          rows=tuple(table(params, near)))


def uncovered_near(params, model: str, near: float = NEAR) -> list[dict]:
    """The conditions a scene is near (excitation on) that ``model`` does not cover.

    What commands warn about on stderr (they refuse only where a coefficient is singular).
    """
    covered = COVERED_BY.get(model, ())
    return [r for r in table(params, near) if r["near"] and r["key"] not in covered]


def warning_lines(params, model: str, near: float = NEAR) -> list[str]:
    """One ``Warning: ...`` line per uncovered nearby resonance (for stderr)."""
    lines = []
    for r in uncovered_near(params, model, near):
        other = [m for m in r["covered_by"] if m != model]
        hint = f"; model {other[0]} covers it" if other else "; no model covers it"
        lines.append(f"Warning: the scene is near the {r['kind']} resonance {r['condition']} "
                     f"(distance {r['distance']:+.3g}), which model {model} does not "
                     f"describe{hint}")
    return lines
