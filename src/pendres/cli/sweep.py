"""``pendres sweep``: frequency-response curves with branches, stability and folds (Figs. 4-6)."""

from __future__ import annotations

import click

from . import checks, common
from ..errors import SceneError


@click.command("sweep", cls=common.OneLineCommand)
@click.argument("args", nargs=-1, metavar="[PARAM] SCENE")
@click.option("--from", "start", type=common.FLOAT, default=None,
              help="First value of PARAM (default: the scene's sweep.from).")
@click.option("--to", "stop", type=common.FLOAT, default=None,
              help="Last value of PARAM (default: the scene's sweep.to).")
@click.option("--num", "num", type=common.INT, default=None,
              help="Number of values (default: the scene's sweep.num).")
@click.option("--family", "family", multiple=True, metavar="PARAM=v1,v2,...",
              help="One curve per value of a second parameter (default: the scene's sweep.family); "
                   "at most once.")
@click.option("--no-family", is_flag=True, help="Ignore the scene's sweep.family.")
@click.option("--cycles/--no-cycles", "cycles", default=False,
              help="Also refine the Hopf points (with l1) and continue the branches of periodic "
                   "orbits born there (default: not; the summary says when there are Hopf points).")
@click.option("--exact", "exact", is_flag=True,
              help="Also continue the exact response of the full equations (13)-(14) over the "
                   "range: invariant tori by harmonic balance, seeded by the slow flow's states, "
                   "drawn over the slow-flow branches.")
@checks.options
@common.set_option
@common.output_option(help_text="Write branches, stability and folds to this HDF5 file.")
@common.plot_option
@common.format_option
@common.quiet_option
@common.max_output_option
@common.guarded
def command(args, start, stop, num, family, no_family, cycles, exact, overrides, output, plot,
            fmt, quiet, max_output_gb, **check_options):
    """Steady states of SCENE along PARAM: branches, stability, folds (Figs. 4-6).

    PARAM (e.g. sigma1, sigma2, c2, w) and its range default to the scene's
    sweep section; `pendres sweep SCENE` sweeps what the scene says. With
    --cycles, Hopf points are refined (with their first Lyapunov coefficient)
    and the branches of periodic orbits of the slow flow born there (modulated
    responses) are continued with their Floquet stability; without it (the
    default: they cost several times the sweep) the summary counts the Hopf
    points and names the option.
    """
    (parameter,), scene = common.split_arguments(args, ("PARAM",), "[PARAM] SCENE")
    check_opts = checks.parse(**check_options)
    common.check_outputs(output, plot)
    sc = common.load(scene, overrides, warn_resonances=True)
    output = common.render_output(output, sc)
    # imported when run: scipy (and numpy) stay off the start-up path
    from .. import sweeps
    from .axes import one_family, parse_family, resolve_axis
    family = one_family(family)
    axis = resolve_axis(sc.sweep, parameter, start, stop, num, model=sc.model_ref)
    fam = None if no_family else (parse_family(family, sc.model_ref) if family else sc.family)
    if fam is sc.family and fam and fam[0] == axis.parameter:
        # the scene's family belongs to the scene's sweep: sweeping its parameter itself
        # (`pendres sweep c2 SCENE`) leaves no family, as another parameter leaves no range
        fam = None
    members = len(fam[1]) if fam else 1
    import dataclasses
    common.check_output_size(dataclasses.replace(sc, sweep=axis, family=fam), "sweep", output,
                             max_output_gb, "--num" if num is not None else "sweep.num", axis.num)
    checks.check_axis(check_opts, axis, fam, given=bool(family))
    if exact:       # refused before any work where the harmonic balance does not apply
        if fam:
            raise SceneError("--exact", f"a family over {fam[0]}", checks.single_curve(bool(family)))
        from ..torus.pendulum import frame
        frame(sc.params, sc.model_ref, varying=(axis.parameter,))
    with common.progress_bar(axis.num * members, f"sweep {axis.parameter}", quiet) as advance:
        result = sweeps.sweep_scene(sc, axis, fam, progress=advance, cycles=cycles)
    result = checks.run(sc, result, check_opts, quiet)
    if exact:
        from ..torus.branch import ExactSweep, exact_branches
        slow = result.sweep if type(result).__name__ == "SweepChecks" else result
        values = axis.values()
        ex = exact_branches(sc.params, axis.parameter, float(values[0]), float(values[-1]),
                            model=sc.model_ref, sweep=slow)
        from ..torus.beyond import probe_branches
        probe_branches(ex)      # the full equations past the changes and at the failed ends
        if check_opts["verify"]:
            result = checks.verify_exact(sc, result, ex, check_opts, quiet)
        result = ExactSweep(result, ex)
    common.write_output(output, result, sc)
    if plot:
        from ..plots.sweep import exact_overlay, plot_response
        drawn, overlay = checks.for_plot(result.base if exact else result)
        if exact:
            overlay = exact_overlay(result.exact, overlay)
        plot_response(drawn, plot, title=common.plot_title(sc, overrides),
                      overlay=overlay)
    common.echo_result(result, sc, fmt)
    checks.exit_on_verdict(result)
