"""``pendres simulate``: integrate the full equations of motion (13)-(14)."""

from __future__ import annotations

import click

from . import common

#: Samples kept in memory for --plot when streaming to a file.
PLOT_POINTS = 200_000


@click.command("simulate", cls=common.OneLineCommand)
@common.scene_argument
@common.output_option(help_text="Write t, the asked series and extrema to this HDF5 file.")
@common.plot_option
@common.set_option
@common.format_option
@common.quiet_option
@common.max_output_option
@common.guarded
def command(scene, output, plot, overrides, fmt, quiet, max_output_gb):
    """Integrate eqs. (13)-(14) of SCENE over time.start..time.end.

    Samples the series of outputs.series on the time grid and locates the
    local extrema of outputs.extrema. A run that stops early (1 + z <= 0,
    non-finite values, solver.max_steps) still writes what it computed, marked
    complete = 0 (beside an existing target: t.h5 -> t.partial.h5), and exits with status 3.
    """
    common.check_outputs(output, plot)
    sc = common.load(scene, overrides)
    output = common.render_output(output, sc)
    common.check_output_size(sc, "simulate", output, max_output_gb, *common.time_size_key(sc))
    # imported when run: numpy stays off `--help` and the option parsing
    from .. import records
    from ..simulation import TrajectoryStream, simulate_scene

    partial = common.partial_target(output)
    if output:
        stream = TrajectoryStream(sc, keep_points=PLOT_POINTS if plot else 0, keep_extrema=False)
        traj = common.write_output(output, stream, sc, partial)
    else:
        traj = simulate_scene(sc)
    if plot:
        from ..plots.trajectory import plot_trajectory
        plot_trajectory(traj, plot, title=common.plot_title(sc, overrides, "full equations (13)-(14)"))
    wrote = common.written_path(output, traj.complete, partial)
    if fmt == "json":
        common.echo_result(traj, sc, fmt)
    elif not quiet:
        click.echo(records.summary(traj, sc, wrote=wrote))
    if not traj.complete:
        click.echo(f"Error: integration stopped: {traj.message}"
                   + (f" (partial result written to {wrote}, complete = 0)" if output else ""), err=True)
        raise SystemExit(common.EXIT_INCOMPLETE)
