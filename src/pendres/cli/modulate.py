"""``pendres modulate``: integrate the slow flow (44)-(47); ``--compare`` measures E_j."""

from __future__ import annotations

import click

from . import common


@click.command("modulate", cls=common.OneLineCommand)
@common.scene_argument
@common.output_option(help_text="Write t, a1, a2, theta1, theta2 to this HDF5 file.")
@common.plot_option
@click.option("--compare", is_flag=True,
              help="Also integrate the full ODE (13)-(14) and measure the error E_j of section 4.")
@click.option("--energy-plot", "energy_plot", type=click.Path(dir_okay=False), default=None,
              help="Draw the energy in each mode and the power balance to FILE.")
@common.set_option
@common.format_option
@common.quiet_option
@common.max_output_option
@common.guarded
def command(scene, output, plot, compare, energy_plot, overrides, fmt, quiet, max_output_gb):
    """Integrate the slow flow (44)-(47) of SCENE over time.start..time.end.

    Initial amplitudes and phases come from the scene's initial state (first-
    order solution, after the non-resonant forced responses to f1 and ry are
    taken out). With --compare the full equations are integrated too, --plot
    draws the paper's Fig. 2 (time histories with the envelopes +-a1, +-a2)
    and E1, E2 are printed.
    """
    common.check_outputs(output, plot)
    common.check_outputs(energy_plot=energy_plot)
    sc = common.load(scene, overrides, warn_resonances=True)
    output = common.render_output(output, sc)
    common.check_output_size(sc, "modulate", output, max_output_gb,
                             *common.time_size_key(sc))
    draw_energy = common.model_figure(sc, "energy", "--energy-plot", energy_plot)
    # imported when run: numpy stays off `--help` and the option parsing
    from ..modulation import compare_scene, modulate_scene

    if compare:
        want = ("z", "zdot", "phi", "phidot") if energy_plot else ("z", "phi") if plot else ()
        comparison = compare_scene(sc, series=want)
        mod = comparison.modulation
    else:
        comparison, mod = None, modulate_scene(sc)
    result = comparison if comparison is not None else mod
    partial = common.partial_target(output)
    common.write_output(output, result, sc, partial)
    if plot:
        from ..plots import modulation as figs
        if comparison is not None:
            figs.plot_comparison(comparison, plot, scene_title=common.plot_title(sc, overrides))
        else:
            figs.plot_modulation(mod, plot, title=common.plot_title(sc, overrides, "slow flow (44)-(47)"))
    if draw_energy is not None:
        if comparison is None and not quiet:
            click.echo("Note: --energy-plot without --compare draws the slow flow's energies only; "
                       "--compare integrates the full equations and adds theirs.", err=True)
        draw_energy(mod, energy_plot, comparison.trajectory if comparison else None,
                    scene_title=common.plot_title(sc, overrides))
    if fmt == "json":
        common.echo_result(result, sc, fmt)
    else:
        from .. import records
        complete = mod.complete and (comparison is None or comparison.trajectory.complete)
        click.echo(records.summary(result, sc, wrote=common.written_path(output, complete, partial)))
    problems = [] if mod.complete else [f"slow flow {mod.message}"]
    if comparison is not None and not comparison.trajectory.complete:
        problems.append(f"full ODE {comparison.trajectory.message}")
    if problems:
        if output:
            problems.append(f"partial result written to {common.written_path(output, False, partial)}")
        click.echo("Error: " + "; ".join(problems), err=True)
        raise SystemExit(common.EXIT_INCOMPLETE)
