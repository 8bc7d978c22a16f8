"""``pendres simulate``: integrate the full equations of motion (13)-(14)."""

from __future__ import annotations

import json

import click

from . import options

#: Exit code of a run that stopped before time.end (file still written, complete = 0).
EXIT_INCOMPLETE = 3
#: Samples kept in memory for --plot when streaming to a file.
PLOT_POINTS = 200_000


def _record(sc, traj, found, output) -> dict:
    """The JSON document of ``--format json``: how the run went and what it found."""
    from ..simulation import run_attrs
    rec = run_attrs(traj.stats, traj.complete, traj.t_final, traj.final, sc.solver)
    rec["final_state"] = [float(x) if x == x else None for x in rec["final_state"]]
    return {**rec, "extrema_found": dict(found), "output": output,
            "coefficients": sc.coefficients, "parameters": sc.params.attrs()}


@click.command("simulate", cls=options.OneLineCommand)
@options.scene_argument
@options.output_option(help_text="Write t, the asked series and extrema to this HDF5 file.")
@options.plot_option
@options.set_option
@options.format_option
@options.quiet_option
@options.guarded
def command(scene, output, plot, overrides, fmt, quiet):
    """Integrate eqs. (13)-(14) of SCENE over time.start..time.end.

    Samples the series of outputs.series on the time grid and locates the
    local extrema of outputs.extrema. A run that stops early (1 + z <= 0,
    non-finite values, solver.max_steps) still writes what it computed, marked
    complete = 0, and exits with status 3.
    """
    options.check_outputs(output, plot)
    sc = options.load(scene, overrides)
    output = options.render_output(output, sc)
    from ..simulation import simulate_scene, simulate_to_file

    if output:
        traj = simulate_to_file(sc, output, options.command_line(),
                                keep_points=PLOT_POINTS if plot else 0, keep_extrema=False)
        found = traj.stats["extrema_found"]
    else:
        traj = simulate_scene(sc)
        found = {k: len(v[0]) for k, v in traj.extrema.items()}
    if plot:
        from ..plots.trajectory import plot_trajectory
        plot_trajectory(traj, plot)
    if fmt == "json":
        click.echo(json.dumps(_record(sc, traj, found, output)))
    elif not quiet:
        s = traj.stats
        ext = ", ".join(f"{n} extrema of {k}" for k, n in found.items())
        click.echo(f"t_final = {traj.t_final:.10g}; {s['steps']} steps ({s['rejected']} rejected), "
                   f"{s['nfev']} evaluations" + (f"; {ext}" if ext else "")
                   + (f"; wrote {output}" if output else ""))
    if not traj.complete:
        click.echo(f"Error: integration stopped: {traj.message}"
                   + (f" (partial result written to {output}, complete = 0)" if output else ""), err=True)
        raise SystemExit(EXIT_INCOMPLETE)
