"""``pendres verify``: the full equations as the judge of the slow flow's steady states."""

from __future__ import annotations

import contextlib
import math
import sys

import click

from . import common as options
from ..errors import SceneError
from ..exitcodes import EXIT_VERDICT

#: Exit code when a stable state inside the validity range is not confirmed (the verdict code).
EXIT_NOT_CONFIRMED = EXIT_VERDICT


def _number(key: str, text, kind, ok, expected: str):
    """Parse an option value; bad input is one line naming the option (exit 2)."""
    if text is None:
        return None
    try:
        value = kind(text)
    except ValueError:
        raise SceneError(key, text, expected) from None
    if kind is float and not math.isfinite(value) or not ok(value):
        raise SceneError(key, text, expected)
    return value


@contextlib.contextmanager
def _progress(quiet: bool):
    """``progress(done, total)`` drawing a bar on stderr when it is a terminal (the
    bar opens at the first report, when the number of runs is known)."""
    if quiet or not sys.stderr.isatty():
        yield None
        return
    state = {"bar": None, "n": 0}

    def progress(done, total):
        if state["bar"] is None:
            state["bar"] = click.progressbar(length=total, label="verify: full-ODE runs",
                                             file=sys.stderr)
            state["bar"].__enter__()
        state["bar"].update(done - state["n"])
        state["n"] = done

    try:
        yield progress
    finally:
        if state["bar"] is not None:
            state["bar"].__exit__(None, None, None)


@click.command("verify", cls=options.OneLineCommand)
@options.scene_argument
@click.option("--starts", "starts", default="8", show_default=True, metavar="N",
              help="Random initial states (inside the validity range) run besides rest.")
@click.option("--tol", "tol", default="0.02", show_default=True, metavar="T",
              help="Relative amplitude error up to which a state is confirmed.")
@click.option("--all-roots", "all_roots", is_flag=True, help="Also start the unstable states.")
@click.option("--seed", "seed", default="0", show_default=True, metavar="S",
              help="Seed of the random starts.")
@click.option("--t-max", "t_max", default=None, metavar="T",
              help="Time cap of each run (default: 800 periods of the slower excitation).")
@click.option("--jobs", "jobs", default=None, metavar="N",
              help="Local worker processes (default: the machine's cores; 1: serial).")
@click.option("--scheduler", "scheduler", default=None, metavar="tcp://HOST:PORT",
              help="Run on this Dask scheduler instead of local processes.")
@options.wait_workers_option
@options.set_option
@options.output_option(help_text="Write predictions, measurements and verdicts to this HDF5 file.")
@options.plot_option
@options.format_option
@options.quiet_option
@options.guarded
def command(scene, starts, tol, all_roots, seed, t_max, jobs, scheduler, wait_workers, overrides, output,
            plot, fmt, quiet):
    """Start every stable steady state of SCENE's slow flow in the full equations (13)-(14).

    Each run is integrated until it settles and classified; the verdict is
    confirmed (within --tol), moved, modulated, escaped or unsettled. Rest and
    --starts random states look for attractors the slow flow does not have.
    Exit code 0 when every stable state inside the validity range is
    confirmed, 1 otherwise.
    """
    from ..limits import MAX_STARTS, TIME_MAX
    n_starts = _number("--starts", starts, int, lambda v: 0 <= v <= MAX_STARTS,
                       f"a whole number in [0, {MAX_STARTS}] (limits.MAX_STARTS)")
    tol_v = _number("--tol", tol, float, lambda v: 0 < v < 1, "a number in (0, 1)")
    seed_v = _number("--seed", seed, int, lambda v: v >= 0, "a whole number >= 0")
    cap = _number("--t-max", t_max, float, lambda v: 0 < v <= TIME_MAX,
                  f"a time in (0, {TIME_MAX:g}] (limits.TIME_MAX, as time.end)")
    jobs_v = _number("--jobs", jobs, int, lambda v: v >= 1, "a whole number >= 1")
    options.check_outputs(output, plot)
    sc = options.load(scene, overrides)
    output = options.render_output(output, sc)
    from functools import partial

    from .. import verify as vf
    from ..attractor import Settle
    from ..executor import Executor
    executor = Executor(jobs=jobs_v, scheduler=scheduler, wait_workers=wait_workers,
                        warm=partial(vf.warm, sc.params, sc.solver.method))
    with _progress(quiet) as progress:
        result = vf.verify_scene(sc, starts=n_starts, tol=tol_v, all_roots=all_roots, seed=seed_v,
                                 settle=Settle(t_max=cap), executor=executor,
                                 progress=progress)
    if output:
        options.write_output(output, result, sc)
    if plot:
        from ..plots.verify import envelopes
        envelopes(result, plot, title=f"{sc.path or 'scene'}: full equations vs slow flow")
    options.echo_result(result, sc, fmt, indent=1)
    if not result.ok:
        raise SystemExit(EXIT_NOT_CONFIRMED)
