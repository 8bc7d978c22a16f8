"""``pendres curves``: fold and Hopf curves in two parameters with their special points."""

from __future__ import annotations

import click

from . import common
from ..plots.curves import plot_curves


@click.command("curves", cls=common.OneLineCommand)
@click.argument("args", nargs=-1, metavar="[X Y] SCENE")
@common.axis_options(with_num=False)
@common.set_option
@common.output_option(help_text="Write the curves and special points to this HDF5 file.")
@common.plot_option
@common.format_option
@common.quiet_option
@common.max_output_option
@common.guarded
def command(args, x_from, x_to, y_from, y_to, overrides, output, plot, fmt, quiet, max_output_gb):
    """Fold and Hopf curves of SCENE in the box X x Y, continued exactly, with their cusp,
    Bogdanov-Takens, zero-Hopf, Hopf-Hopf and generalised-Hopf points (AUTO's CP, BT, ZH,
    HH, GH).

    X, Y and the box default to the scene's map section (its num is not used: the curves
    do not depend on a grid; `pendres map --curves` draws them over the counts).
    """
    (x, y), scene = common.split_arguments(args, ("X", "Y"), "[X Y] SCENE")
    common.check_outputs(output, plot)
    sc = common.load(scene, overrides)
    output = common.render_output(output, sc)
    # imported when run: numpy stays off `--help` and the option parsing
    from ..curves import curves_scene
    from .axes import resolve_map
    sx, sy = sc.map if sc.map else (None, None)

    def num(axis, name):     # the grid size is irrelevant; take the scene's when it applies
        same = axis is not None and (name is None or axis.parameter == name)
        return None if same else 2

    ax, ay = resolve_map(sc, x, y, (x_from, x_to, num(sx, x)), (y_from, y_to, num(sy, y)))
    common.check_output_size(sc, "curves", output, max_output_gb, "map",
                             f"the box {ax.parameter} x {ay.parameter}")
    result = curves_scene(sc, ax, ay)
    common.write_output(output, result, sc)
    if plot:
        plot_curves(result, plot, title=common.plot_title(sc, overrides))
    common.echo_result(result, sc, fmt)
