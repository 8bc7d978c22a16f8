"""``pendres resonances``: every resonance condition, the scene's distance from it, and the
slow-flow model that covers it (``pendres.resonances``)."""

from __future__ import annotations

import click

from . import common


@click.command("resonances", cls=common.OneLineCommand)
@common.scene_argument
@common.set_option
@common.format_option
@common.quiet_option
@common.guarded
def command(scene, overrides, fmt, quiet):
    """Every resonance condition of eqs. (13)-(14) with SCENE's distance from it."""
    sc = common.load(scene, overrides)
    # imported when run: numpy stays off `--help` and the option parsing
    from .. import resonances
    common.echo_result(resonances.resonance_table(sc.params, sc.model), sc, fmt,
                       indent=1 if fmt == "json" else None)
