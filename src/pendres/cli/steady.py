"""``pendres steady``: every steady state of the slow flow and its stability (Fig. 3)."""

from __future__ import annotations

import click

from . import common


@click.command("steady", cls=common.OneLineCommand)
@common.scene_argument
@click.option("--all-roots", "all_roots", is_flag=True,
              help="List every steady state, unstable ones included "
                   "(without it only the stable states are printed; -o and --plot always hold all).")
@click.option("--cycles", "cycles", is_flag=True,
              help="Also report the periodic orbits of the slow flow (modulated responses) at this "
                   "point, with their Floquet stability (only the stable ones without --all-roots).")
@common.set_option
@common.output_option()
@common.plot_option
@common.format_option
@common.quiet_option
@common.max_output_option
@common.guarded
def command(scene, all_roots, cycles, overrides, output, plot, fmt, quiet, max_output_gb):
    """Every steady state of the slow flow (48)-(49) for SCENE, with its stability."""
    common.check_outputs(output, plot)
    sc = common.load(scene, overrides, warn_resonances=True)
    output = common.render_output(output, sc)
    common.check_output_size(sc, "steady", output, max_output_gb, "--output", output)
    draw = common.model_figure(sc, "steady", "--plot", plot)
    from ..models import get
    model = get(sc.model)
    flow = model.flow(sc.params, sc.coefficients)
    states = model.solve(flow)
    common.write_output(output, states, sc)
    found = None
    if cycles:
        from ..cycles.point import at_point
        found = at_point(sc)
    if draw is not None:
        draw(flow, states, plot, title=common.plot_title(sc, overrides), cycles=found)
    common.echo_result(states, sc, fmt, indent=1 if fmt == "json" else None,
                       only_stable=not all_roots, cycles=found)
