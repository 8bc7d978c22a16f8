"""``pendres map``: number of steady states and of stable ones over a two-parameter grid."""

from __future__ import annotations

import click

from . import common
from .verify import exit_on_verdict
from ..errors import SceneError
from ..plots.verify import plot_validity_map


@click.command("map", cls=common.OneLineCommand)
@click.argument("args", nargs=-1, metavar="[X Y] SCENE")
@common.axis_options(with_num=True)
@click.option("--curves", "with_curves", is_flag=True,
              help="Also continue the fold and Hopf curves and their special points (cusp, "
                   "Bogdanov-Takens, ...) in the box and draw them over the counts.")
@click.option("--verify", "verify", is_flag=True,
              help="Instead of the counts: the relative difference between the slow flow's answer "
                   "and the full equations' attractor from the scene's initial state, per grid point.")
@common.executor_options
@common.set_option
@common.output_option(help_text="Write the counts (and the curves) to this HDF5 file.")
@common.plot_option
@common.format_option
@common.quiet_option
@common.max_output_option
@common.guarded
def command(args, x_from, x_to, x_num, y_from, y_to, y_num, with_curves, verify, jobs, scheduler,
            scheduler_file, wait_workers, overrides, output, plot, fmt, quiet, max_output_gb):
    """Number of steady states and of stable ones of SCENE over the grid X x Y.

    X, Y and their ranges default to the scene's map section. With --curves the exact
    boundaries too (`pendres curves` gives them without the grid).
    """
    (x, y), scene = common.split_arguments(args, ("X", "Y"), "[X Y] SCENE")
    common.number("--jobs", jobs, int, lambda v: v >= 1, "a whole number >= 1")
    if verify and with_curves:
        raise SceneError("--verify", "with --curves", "one of --verify, --curves")
    common.check_outputs(output, plot)
    sc = common.load(scene, overrides, warn_resonances=True)
    output = common.render_output(output, sc)
    # imported when run: numpy stays off `--help` and the option parsing
    from .. import sweeps
    from .axes import resolve_map
    ax, ay = resolve_map(sc, x, y, (x_from, x_to, x_num), (y_from, y_to, y_num))
    if verify:
        return _validity(sc, ax, ay, (jobs, scheduler, scheduler_file), output, plot, fmt, quiet,
                         common.plot_title(sc, overrides, "slow flow vs full equations"), wait_workers)
    import dataclasses
    common.check_output_size(dataclasses.replace(sc, map=(ax, ay)), "map", output, max_output_gb,
                             "map", f"{ax.num} x {ay.num} points")
    with common.progress_bar(ax.num * ay.num, f"map {ax.parameter} x {ay.parameter}", quiet) as advance:
        if with_curves:
            from ..curves import curves_scene
            result = curves_scene(sc, ax, ay, grid=True, progress=advance)
        else:
            result = sweeps.map_scene(sc, ax, ay, progress=advance)
    common.write_output(output, result, sc)
    if plot:
        from ..plots.sweep import plot_count_map
        title = common.plot_title(sc, overrides)
        if with_curves:
            plot_count_map(result.grid, plot, title=title, curves=result)
        else:
            plot_count_map(result, plot, title=title)
    common.echo_result(result, sc, fmt)


def _validity(sc, ax, ay, where, output, plot, fmt, quiet, title, wait_workers=None):
    """``map --verify``: :func:`pendres.verify.validity_map` written, drawn and printed."""
    from functools import partial

    # imported when run: numpy stays off `--help` and the option parsing
    from .. import verify as vf
    executor = common.make_executor(*where, quiet, warm=partial(vf.warm, sc.params, sc.solver.method),
                                    wait_workers=wait_workers)
    with common.runs_progress(quiet) as progress:
        result = vf.validity_map(sc, ax, ay, executor, progress=progress)
    common.write_output(output, result, sc)
    if plot:
        plot_validity_map(result, plot, title=title)
    common.echo_result(result, sc, fmt)
    exit_on_verdict(result)
