"""``pendres map``: number of steady states and of stable ones over a two-parameter grid."""

from __future__ import annotations

import json

import click

from . import options
from .sweep import progress_bar, split_arguments


def _axis_options(f):
    for axis in ("y", "x"):
        f = click.option(f"--{axis}-num", f"{axis}_num", type=int, default=None,
                         help=f"Number of values of {axis.upper()} (default: map.{axis}.num).")(f)
        f = click.option(f"--{axis}-to", f"{axis}_to", type=float, default=None,
                         help=f"Last value of {axis.upper()} (default: map.{axis}.to).")(f)
        f = click.option(f"--{axis}-from", f"{axis}_from", type=float, default=None,
                         help=f"First value of {axis.upper()} (default: map.{axis}.from).")(f)
    return f


@click.command("map", cls=options.OneLineCommand)
@click.argument("args", nargs=-1, metavar="[X Y] SCENE")
@_axis_options
@options.set_option
@options.output_option(help_text="Write the counts to this HDF5 file.")
@options.plot_option
@options.format_option
@options.quiet_option
@options.guarded
def command(args, x_from, x_to, x_num, y_from, y_to, y_num, overrides, output, plot, fmt, quiet):
    """Number of steady states and of stable ones of SCENE over the grid X x Y.

    X, Y and their ranges default to the scene's map section.
    """
    (x, y), scene = split_arguments(args, ("X", "Y"), "[X Y] SCENE")
    options.check_outputs(output, plot)
    sc = options.load(scene, overrides)
    output = options.render_output(output, sc)
    from .. import sweeps as sw
    ax, ay = sw.resolve_map(sc, x, y, (x_from, x_to, x_num), (y_from, y_to, y_num))
    with progress_bar(ax.num * ay.num, f"map {ax.parameter} x {ay.parameter}", quiet) as advance:
        result = sw.count_map(sc.params, sc.coefficients, ax.parameter, ax.values(),
                              ay.parameter, ay.values(), progress=advance)
    if output:
        sw.write_hdf5(output, sw.map_layout(result), sc, options.command_line())
    if plot:
        from ..plots.sweep import count_map
        count_map(result, plot, title=f"{sc.path or 'scene'} ({sc.coefficients} coefficients)")
    click.echo(json.dumps(sw.map_record(result)) if fmt == "json" else sw.map_summary(result))
