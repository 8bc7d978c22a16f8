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
@click.option("--exact", "exact", is_flag=True,
              help="Also solve the full equations (13)-(14) for each state: its invariant torus by "
                   "harmonic balance (amplitudes at each excitation frequency, means, extrema, "
                   "truncation, difference to the slow flow).")
@common.set_option
@common.output_option()
@common.plot_option
@common.format_option
@common.quiet_option
@common.max_output_option
@common.guarded
def command(scene, all_roots, cycles, exact, overrides, output, plot, fmt, quiet, max_output_gb):
    """Every steady state of the slow flow (48)-(49) for SCENE, with its stability.

    With --exact, each state is also solved in the full equations (13)-(14): the torus
    of harmonic balance it leads to, truncated to a relative tolerance of 1e-8.
    """
    common.check_outputs(output, plot)
    sc = common.load(scene, overrides, warn_resonances=True)
    output = common.render_output(output, sc)
    common.check_output_size(sc, "steady", output, max_output_gb, "--output", output)
    draw = common.model_figure(sc, "steady", "--plot", plot)
    # imported when run: scipy (and numpy) stay off the start-up path
    from ..models import get
    model = get(sc.model_ref)
    if exact:       # what the harmonic balance cannot carry is refused before any work
        from ..torus.pendulum import frame
        frame(sc.params, sc.model_ref)
    flow = model.flow(sc.params, sc.coefficients)
    states = model.solve(flow)
    result = states
    if exact:
        from ..torus import exact_states
        result = exact_states(sc.params, sc.model_ref, states, sc.coefficients)
    common.write_output(output, result, sc)
    found = None
    if cycles:
        from ..cycles.point import at_point
        found = at_point(sc)
    if draw is not None:
        draw(flow, states, plot, title=common.plot_title(sc, overrides), cycles=found)
    common.echo_result(result, sc, fmt, indent=1 if fmt == "json" else None,
                       only_stable=not all_roots, cycles=found)
