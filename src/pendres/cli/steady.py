"""``pendres steady``: every steady state of the slow flow and its stability (Fig. 3)."""

from __future__ import annotations

import json

import click

from . import options


@click.command("steady", cls=options.OneLineCommand)
@options.scene_argument
@click.option("--all-roots", "all_roots", is_flag=True,
              help="List every steady state, unstable ones included "
                   "(without it only the stable states are printed; -o and --plot always hold all).")
@options.set_option
@options.output_option()
@options.plot_option
@options.format_option
@options.quiet_option
@options.guarded
def command(scene, all_roots, overrides, output, plot, fmt, quiet):
    """Every steady state of the slow flow (48)-(49) for SCENE, with its stability."""
    options.check_outputs(output, plot)
    sc = options.load(scene, overrides)
    output = options.render_output(output, sc)
    from .. import slowflow, steady
    flow = slowflow.SlowFlow.from_params(sc.params, sc.coefficients)
    states = steady.solve(flow)
    if output:
        steady.write_hdf5(output, sc, states, options.command_line())
    if plot:
        from ..plots.steady import fig3
        fig3(flow, states, plot, title=f"{sc.path or 'scene'} ({sc.coefficients} coefficients)")
    if fmt == "json":
        click.echo(json.dumps(steady.report(sc, states, only_stable=not all_roots), indent=1))
    else:
        click.echo(steady.table(sc, states, only_stable=not all_roots))
