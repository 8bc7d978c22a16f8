"""``pendres verify``: the full equations as the judge of the slow flow's steady states."""

from __future__ import annotations

import click

from . import common as options
from ..errors import SceneError
from ..exitcodes import EXIT_VERDICT
from ..limits import MAX_STARTS, TIME_MAX
from ..plots.verify import envelopes

#: Exit code when a stable prediction inside the validity range is not confirmed (the verdict code).
EXIT_NOT_CONFIRMED = EXIT_VERDICT


def exit_on_verdict(result) -> None:
    """The one exit rule of verify, sweep --verify and map --verify: exit code 1 when
    the result is not ``ok`` (a stable prediction inside the validity range is not
    confirmed, :func:`pendres.verify.passed`)."""
    if getattr(result, "ok", True) is False:
        raise SystemExit(EXIT_NOT_CONFIRMED)


#: Kept for the modules that imported them from here.
_number = options.number
_progress = options.runs_progress


@click.command("verify", cls=options.OneLineCommand)
@options.scene_argument
@click.option("--starts", "starts", default="8", show_default=True, metavar="N",
              help="Random initial states (inside the validity range) run besides rest.")
@click.option("--tol", "tol", default="0.02", show_default=True, metavar="T",
              help="Relative amplitude error up to which a state is confirmed.")
@click.option("--all-roots", "all_roots", is_flag=True, help="Also start the unstable states.")
@click.option("--no-cycles", "no_cycles", is_flag=True,
              help="Do not look for the slow flow's stable cycles (modulated responses) nor judge them.")
@click.option("--seed", "seed", default="0", show_default=True, metavar="S",
              help="Seed of the random starts.")
@click.option("--t-max", "t_max", default=None, metavar="T",
              help="Time cap of each run (default: 800 periods of the slower excitation).")
@options.executor_options
@options.set_option
@options.output_option(help_text="Write predictions, measurements and verdicts to this HDF5 file.")
@options.plot_option
@options.format_option
@options.quiet_option
@options.max_output_option
@options.guarded
def command(scene, starts, tol, all_roots, no_cycles, seed, t_max, jobs, scheduler, scheduler_file,
            wait_workers, overrides, output, plot, fmt, quiet, max_output_gb):
    """Start every stable steady state and cycle of SCENE's slow flow in the full equations (13)-(14).

    Each run is integrated until it settles, classified and measured (with
    uncertainties); the verdict is confirmed (within --tol beyond the
    uncertainty), moved, undecided, steady, modulated, escaped or unsettled.
    Rest and --starts random states look for attractors the slow flow does not
    have. Exit code 0 when every stable prediction inside the validity range is
    confirmed, 1 otherwise.
    """
    n_starts = _number("--starts", starts, int, lambda v: 0 <= v <= MAX_STARTS,
                       f"a whole number in [0, {MAX_STARTS}] (limits.MAX_STARTS)")
    tol_v = _number("--tol", tol, float, lambda v: 0 < v < 1, "a number in (0, 1)")
    seed_v = _number("--seed", seed, int, lambda v: v >= 0, "a whole number >= 0")
    cap = _number("--t-max", t_max, float, lambda v: 0 < v <= TIME_MAX,
                  f"a time in (0, {TIME_MAX:g}] (limits.TIME_MAX, as time.end)")
    options.check_outputs(output, plot)
    sc = options.load(scene, overrides)
    output = options.render_output(output, sc)
    options.check_output_size(sc, "verify", output, max_output_gb, "--starts", n_starts, starts=n_starts)
    from functools import partial

    # imported when run: numpy stays off `--help` and the option parsing
    from .. import verify as vf
    from ..attractor import Settle
    executor = options.make_executor(jobs, scheduler, scheduler_file, quiet,
                                     warm=partial(vf.warm, sc.params, sc.solver.method),
                                     wait_workers=wait_workers)
    with _progress(quiet) as progress:
        result = vf.verify_scene(sc, with_cycles=not no_cycles, starts=n_starts, tol=tol_v,
                                 all_roots=all_roots, seed=seed_v,
                                 settle=Settle(t_max=cap), executor=executor,
                                 progress=progress)
    if output:
        options.write_output(output, result, sc)
    if plot:
        envelopes(result, plot, title=options.plot_title(sc, overrides, "full equations vs slow flow"),
                  cycles=_slow_cycles(sc, result))
    options.echo_result(result, sc, fmt, indent=1)
    exit_on_verdict(result)


def _slow_cycles(sc, result):
    """The slow flow's periodic orbits at the scene's point, for the plot, where a run of the
    full equations ended modulated (there the slow flow's answer is a limit cycle, when it
    has one); None elsewhere (and for a model without cycles)."""
    runs = [s["measured"] for s in result.states] + [s["measured"] for s in result.starts]
    if not any(m.kind == "modulated" for m in runs):
        return None
    # imported when run: scipy (and numpy) stay off the start-up path
    from ..cycles.point import at_point
    try:
        return at_point(sc)
    except (ValueError, NotImplementedError):   # pragma: no cover - a model without a cycle field
        return None
