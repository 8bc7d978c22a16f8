"""``pendres resonances``: every resonance condition, the scene's distance from it, and the
slow-flow model that covers it (``pendres.resonances``)."""

from __future__ import annotations

import json

import click

from . import common


@click.command("resonances", cls=common.OneLineCommand)
@common.scene_argument
@common.set_option
@common.format_option
@common.guarded
def command(scene, overrides, fmt):
    """Every resonance condition of eqs. (13)-(14) with SCENE's distance from it."""
    sc = common.load(scene, overrides)
    from .. import resonances
    model = sc.model
    rows = resonances.table(sc.params)
    if fmt == "json":
        click.echo(json.dumps({"model": model, "near_width": resonances.NEAR,
                               "parameters": {k: getattr(sc.params, k) for k in
                                              ("w", "px", "py", "p1", "p2", "rx", "ry", "f1", "f2")},
                               "resonances": rows}, indent=1))
        return
    head = f"{'condition':14s} {'kind':12s} {'distance':>10s}  {'near':4s}  covered by"
    lines = [f"model: {model}", head]
    for r in rows:
        near = "yes" if r["near"] else ("-" if not r["matters"] else "no")
        cov = ", ".join(r["covered_by"]) or "none"
        lines.append(f"{r['condition']:14s} {r['kind']:12s} {r['distance']:+10.4f}  {near:4s}  {cov}")
    lines.append(f"near: |distance| < {resonances.NEAR:g} with its excitation on "
                 "('-': excitation off)")
    click.echo("\n".join(lines))
