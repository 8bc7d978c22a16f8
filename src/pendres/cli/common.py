"""What every command shares: options, output-path checks, error handling, exit codes,
the progress bar and the splitting of ``[NAMES...] SCENE`` arguments."""

from __future__ import annotations

import contextlib
import functools
import os
import sys
from pathlib import Path

import click

from ..errors import PendresError, SceneError

PLOT_SUFFIXES = (".png", ".pdf", ".svg")

#: Exit code of a failing verdict (``verify``: a state not confirmed; ``batch``: some runs failed).
EXIT_VERDICT = 1
#: Exit code of bad input (usage, scene keys, options, output paths): nothing was computed.
EXIT_USAGE = 2
#: Exit code of a run that stopped before time.end (what was computed is still written).
EXIT_INCOMPLETE = 3
#: Exit code after Ctrl-C (128 + SIGINT).
EXIT_INTERRUPTED = 130


class OneLineUsage:
    """Mixin for click commands and groups: usage errors are one line on stderr
    (``Error: ...``, exit code 2) without the usage text."""

    def make_context(self, info_name, args, parent=None, **extra):
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except click.UsageError as exc:
            exc.ctx = None
            raise

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except click.UsageError as exc:
            exc.ctx = None
            raise


class OneLineCommand(OneLineUsage, click.Command):
    """A click command with one-line usage errors."""


def scene_argument(f):
    return click.argument("scene", metavar="SCENE", type=click.Path(dir_okay=True))(f)


def set_option(f):
    return click.option(
        "--set", "overrides", multiple=True, metavar="KEY=VALUE",
        help="Override a scene key, e.g. --set params.c2=0.004 (repeatable).")(f)


def output_option(required: bool = False, help_text: str = "Write the result to this HDF5 file."):
    def deco(f):
        return click.option("-o", "--output", "output", type=click.Path(dir_okay=False),
                            required=required, help=help_text)(f)
    return deco


def plot_option(f):
    return click.option("--plot", "plot", type=click.Path(dir_okay=False), default=None,
                        help="Draw a figure to FILE (.png, .pdf or .svg).")(f)


def format_option(f):
    return click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
                        show_default=True, help="How to print the result on stdout.")(f)


def quiet_option(f):
    return click.option("-q", "--quiet", is_flag=True, help="No progress output.")(f)


def check_output_path(path: str | None, key: str, suffixes=None) -> None:
    """Refuse an output path before any work is done (one line, exit 2)."""
    if path is None:
        return
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise SceneError(key, path, "a file name ending in " + ", ".join(suffixes))
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise SceneError(key, path, f"a file in an existing folder ({str(parent)!r} does not exist)")
    if not os.access(parent, os.W_OK):
        raise SceneError(key, path, f"a file in a writable folder ({str(parent)!r} is not writable)")
    if p.is_dir():
        raise SceneError(key, path, "a file name, not a directory")


HDF5_SUFFIXES = (".h5", ".hdf5", ".nc")


def check_outputs(output=None, plot=None, **others):
    """Check -o/--output (HDF5), --plot and any other figure paths given as keywords.

    A templated -o (``{params.c2}``...) is checked by :func:`render_output`
    once the scene is read.
    """
    from ..templates import is_template
    if not is_template(output):
        check_output_path(output, "--output", HDF5_SUFFIXES)
    check_output_path(plot, "--plot", PLOT_SUFFIXES)
    for name, path in others.items():
        check_output_path(path, "--" + name.replace("_", "-"), PLOT_SUFFIXES)


def render_output(output, scene):
    """-o with its template fields filled from ``scene``, then checked (one line, exit 2)."""
    from ..templates import is_template, render
    if not is_template(output):
        return output
    output = render(output, scene, "--output")
    check_output_path(output, "--output", HDF5_SUFFIXES)
    return output


def command_line() -> str:
    return " ".join(["pendres", *sys.argv[1:]]) if sys.argv else "pendres"


def guarded(f):
    """Turn library errors into one line on stderr and exit code 2 (no traceback)."""

    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        try:
            return f(*args, **kwargs)
        except PendresError as exc:
            click.echo(f"Error: {exc}", err=True)
            raise SystemExit(EXIT_USAGE) from None
        except KeyboardInterrupt:
            click.echo("Interrupted; no output file was written.", err=True)
            raise SystemExit(EXIT_INTERRUPTED) from None

    return wrapper


def load(scene: str, overrides, warn_resonances: bool = False):
    """The scene; with ``warn_resonances`` one ``Warning:`` line on stderr per resonance the
    scene is near that its slow-flow model does not cover (``pendres.resonances``)."""
    from ..config import load_scene
    sc = load_scene(scene, overrides)
    if warn_resonances:
        from ..errors import PendresError
        from ..models import get
        from ..resonances import warning_lines
        try:
            get(sc.model).check(sc.params)
        except PendresError:
            return sc       # the command refuses the scene: its one error line, no warnings
        for line in warning_lines(sc.params, sc.model):
            click.echo(line, err=True)
    return sc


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


def echo_result(result, scene, fmt: str, indent=None, **options) -> None:
    """Print ``result`` as its JSON record or its text summary (:mod:`pendres.records`)."""
    import json

    from .. import records
    if fmt == "json":
        click.echo(json.dumps(records.record(result, scene, **options), indent=indent))
    else:
        click.echo(records.summary(result, scene, **options))


def write_output(path, result, scene) -> object:
    """``io_hdf5.write(path, result, scene, command line)`` when ``path`` is given."""
    if not path:
        return None
    from .. import io_hdf5
    return io_hdf5.write(path, result, scene, command_line())
