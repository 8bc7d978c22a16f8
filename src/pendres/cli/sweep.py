"""``pendres sweep``: frequency-response curves with branches, stability and folds (Figs. 4-6)."""

from __future__ import annotations

import contextlib
import json
import sys

import click

from . import options


@contextlib.contextmanager
def progress_bar(total: int, label: str, quiet: bool):
    """A progress callback ``advance(n)``: a bar on stderr when it is a terminal, else silent."""
    if quiet or total <= 0 or not sys.stderr.isatty():
        yield None
        return
    with click.progressbar(length=total, label=label, file=sys.stderr) as bar:
        yield bar.update


def split_arguments(args, names: tuple[str, ...], usage: str):
    """``[NAMES...] SCENE`` -> (names or Nones, scene)."""
    if len(args) == 1:
        return (None,) * len(names), args[0]
    if len(args) == len(names) + 1:
        return tuple(args[:-1]), args[-1]
    raise click.UsageError(f"expected {usage}, got {len(args)} argument(s)")


@click.command("sweep", cls=options.OneLineCommand)
@click.argument("args", nargs=-1, metavar="[PARAM] SCENE")
@click.option("--from", "start", type=float, default=None,
              help="First value of PARAM (default: the scene's sweep.from).")
@click.option("--to", "stop", type=float, default=None,
              help="Last value of PARAM (default: the scene's sweep.to).")
@click.option("--num", "num", type=int, default=None,
              help="Number of values (default: the scene's sweep.num).")
@click.option("--family", "family", default=None, metavar="PARAM=v1,v2,...",
              help="One curve per value of a second parameter (default: the scene's sweep.family).")
@click.option("--no-family", is_flag=True, help="Ignore the scene's sweep.family.")
@options.set_option
@options.output_option(help_text="Write branches, stability and folds to this HDF5 file.")
@options.plot_option
@options.format_option
@options.quiet_option
@options.guarded
def command(args, start, stop, num, family, no_family, overrides, output, plot, fmt, quiet):
    """Steady states of SCENE along PARAM: branches, stability, folds (Figs. 4-6).

    PARAM (e.g. sigma1, sigma2, c2, w) and its range default to the scene's
    sweep section; `pendres sweep SCENE` sweeps what the scene says.
    """
    (parameter,), scene = split_arguments(args, ("PARAM",), "[PARAM] SCENE")
    options.check_outputs(output, plot)
    sc = options.load(scene, overrides)
    output = options.render_output(output, sc)
    from .. import sweeps as sw
    axis = sw.resolve_axis(sc.sweep, parameter, start, stop, num, params=sc.params)
    fam = None if no_family else (sw.parse_family(family) if family else sc.family)
    members = len(fam[1]) if fam else 1
    with progress_bar(axis.num * members, f"sweep {axis.parameter}", quiet) as advance:
        result = sw.run(sc, axis, fam, progress=advance)
    if output:
        sw.write_hdf5(output, sw.sweep_layout(result), sc, options.command_line())
    if plot:
        from ..plots.sweep import response
        response(result, plot, title=f"{sc.path or 'scene'} ({sc.coefficients} coefficients)")
    record = sw.family_record(result) if fam else sw.sweep_record(result)
    click.echo(json.dumps(record) if fmt == "json" else sw.summary(result))
