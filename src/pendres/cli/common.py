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
from ..exitcodes import (EXIT_INCOMPLETE, EXIT_INTERRUPTED, EXIT_USAGE, EXIT_VERDICT,  # noqa: F401
                         EXIT_WRITE)
from .. import files, interrupt, jit
from ..executor import Executor, scheduler_address
from ..files import WriteError, cannot_replace, name_problem, partial_path, probe_writable, size_text
from ..limits import MAX_OUTPUT_GB, WAIT_WORKERS_S, estimate_output_bytes
from ..templates import is_template, render

PLOT_SUFFIXES = (".png", ".pdf", ".svg")


class OneLineUsage:
    """Mixin for click commands and groups: usage errors are one line on stderr
    (``Error: ...``, exit code 2) without the usage text."""

    def make_context(self, info_name, args, parent=None, **extra):
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except click.exceptions.NoArgsIsHelpError as exc:
            # `pendres` alone: the help, not an error (its ctx is needed to format it)
            click.echo(exc.ctx.get_help())
            raise SystemExit(0) from None
        except click.UsageError as exc:
            exc.ctx = None
            raise

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except click.UsageError as exc:
            exc.ctx = None
            raise


def _option_name(param) -> str:
    """The name an option is known by in messages: its long form (``--jobs``, not ``-j``)."""
    opts = list(getattr(param, "opts", None) or ())
    longs = [o for o in opts if o.startswith("--")]
    return (longs or opts or [getattr(param, "name", None) or "value"])[0]


class _OneLineType:
    """Mixin for click's parameter types: a value they refuse is the one line of every other
    bad input (``--num: got 'abc', expected a whole number``), not click's own sentence."""

    def expected(self) -> str:
        raise NotImplementedError

    def convert(self, value, param, ctx):
        try:
            return super().convert(value, param, ctx)
        except click.BadParameter:
            # raised while click parses the command line, before any handler of ours: a
            # UsageError (one line, exit code 2) carrying the SceneError's wording
            raise click.UsageError(str(SceneError(_option_name(param), value, self.expected()))) from None


class _Int(_OneLineType, click.types.IntParamType):
    def expected(self):
        return "a whole number"


class _Float(_OneLineType, click.types.FloatParamType):
    def expected(self):
        return "a number"


class Choice(_OneLineType, click.Choice):
    def expected(self):
        return "one of " + ", ".join(map(str, self.choices))


class FloatRange(_OneLineType, click.FloatRange):
    def expected(self):
        lo = "" if self.min is None else f"{'(' if self.min_open else '['}{self.min:g}, "
        hi = "" if self.max is None else f"{self.max:g}{')' if self.max_open else ']'}"
        if lo and hi:
            return f"a number in {lo}{hi}"
        if lo:
            return f"a number {'>' if self.min_open else '>='} {self.min:g}"
        return f"a number {'<' if self.max_open else '<='} {self.max:g}" if hi else "a number"


INT, FLOAT = _Int(), _Float()


class OneLineCommand(OneLineUsage, click.Command):
    """A click command with one-line usage errors."""


def scene_argument(f):
    return click.argument("scene", metavar="SCENE", type=click.Path(dir_okay=True))(f)


def axis_options(with_num: bool = True):
    """``--x-from/--x-to[/--x-num]`` and the same for Y: the two axes of a map or a box
    (defaults: the scene's ``map`` section)."""
    def deco(f):
        for axis in ("y", "x"):
            if with_num:
                f = click.option(f"--{axis}-num", f"{axis}_num", type=INT, default=None,
                                 help=f"Number of values of {axis.upper()} (default: map.{axis}.num).")(f)
            f = click.option(f"--{axis}-to", f"{axis}_to", type=FLOAT, default=None,
                             help=f"Last value of {axis.upper()} (default: map.{axis}.to).")(f)
            f = click.option(f"--{axis}-from", f"{axis}_from", type=FLOAT, default=None,
                             help=f"First value of {axis.upper()} (default: map.{axis}.from).")(f)
        return f
    return deco


def set_option(f):
    return click.option(
        "--set", "overrides", multiple=True, metavar="KEY=VALUE",
        help="Override a scene key, e.g. --set params.c2=0.004 (repeatable).")(f)


def output_option(required: bool = False, help_text: str | None = None):
    """``-o/--output FILE``: the one HDF5 output, with one meaning everywhere (``help_text``,
    what a command puts in it, is kept for the reader of the code only)."""
    def deco(f):
        return click.option("-o", "--output", "output", type=click.Path(dir_okay=False),
                            required=required, help="Write the result to this HDF5 file (the layout: "
                            "the command's section of the README; may be templated from the scene).")(f)
    return deco


def plot_option(f):
    return click.option("--plot", "plot", type=click.Path(dir_okay=False), default=None,
                        help="Draw a figure to FILE (.png, .pdf or .svg).")(f)


def format_option(f):
    return click.option("--format", "fmt", type=Choice(["text", "json"]), default="text",
                        show_default=True, help="How to print the result on stdout.")(f)


def quiet_option(f):
    return click.option("-q", "--quiet", is_flag=True, callback=_quiet,
                        help="No progress output and no numerical warnings.")(f)


def _quiet(ctx, param, value):
    """-q silences RuntimeWarnings (numpy's floating-point ones: a NaN where no state exists
    is an answer, not news), in this process and in the pool workers forked from it."""
    if value:
        import warnings
        warnings.filterwarnings("ignore", category=RuntimeWarning)
    return value


def number(key: str, text, kind, ok, expected: str):
    """Parse an option value given as text; bad input is one line naming the option (exit 2)."""
    if text is None:
        return None
    import math
    try:
        value = kind(text)
    except ValueError:
        raise SceneError(key, text, expected) from None
    if kind is float and not math.isfinite(value) or not ok(value):
        raise SceneError(key, text, expected)
    return value


def executor_options(f):
    """``--jobs/-j N``, ``--scheduler ADDRESS``, ``--scheduler-file FILE``, ``--wait-workers S``: where the
    independent runs of a command go (local processes or a Dask cluster; see
    :func:`make_executor`). The same three options, with the same meaning, everywhere."""
    f = click.option("--scheduler-file", "scheduler_file", default=None, metavar="FILE",
                     type=click.Path(dir_okay=False),
                     help="Send the runs to the Dask scheduler named in this file (written by "
                          "dask scheduler --scheduler-file FILE).")(f)
    f = click.option("--scheduler", "scheduler", default=None, metavar="ADDRESS",
                     help="Send the runs to this Dask scheduler, e.g. tcp://127.0.0.1:8786 "
                          "(default: $DASK_SCHEDULER_ADDRESS unless --jobs is given).")(f)
    f = click.option("--wait-workers", "wait_workers", type=FloatRange(min=0, min_open=True, max=86400),
                     default=WAIT_WORKERS_S, show_default=True, metavar="SECONDS",
                     help="With a Dask scheduler: give up when the cluster has had no worker for "
                          "this long.")(f)
    f = click.option("--jobs", "-j", "jobs", default=None, metavar="N",
                     help="Local worker processes for the independent runs (full-ODE runs, batch "
                          "points); default: the cores available, 1: in this process.")(f)
    return f


def make_executor(jobs, scheduler, scheduler_file, quiet: bool, warm=None, task_seconds=None,
                  wait_workers=None, **kwargs):
    """The :class:`pendres.executor.Executor` the options of :func:`executor_options` ask
    for; it prints the Dask dashboard's link on stderr when it connects (not with -q)."""
    jobs = number("--jobs", jobs, int, lambda v: v >= 1, "a whole number >= 1")
    address = scheduler_address(scheduler, scheduler_file, jobs)
    ex = Executor(jobs=jobs, scheduler=address, warm=warm, wait_workers=wait_workers, **kwargs)
    ex.task_seconds = task_seconds
    if not quiet:
        ex.announce = lambda line: click.echo(line, err=True)
    return ex


@contextlib.contextmanager
def runs_progress(quiet: bool, label: str = "verify: full-ODE runs"):
    """``progress(done, total)`` drawing a bar on stderr when it is a terminal (the
    bar opens at the first report, when the number of runs is known)."""
    if quiet or not sys.stderr.isatty():
        yield None
        return
    state = {"bar": None, "n": 0}

    def progress(done, total):
        if state["bar"] is None:
            state["bar"] = click.progressbar(length=total, label=label, file=sys.stderr)
            state["bar"].__enter__()
        state["bar"].update(done - state["n"])
        state["n"] = done

    try:
        yield progress
    finally:
        if state["bar"] is not None:
            state["bar"].__exit__(None, None, None)


def plot_title(scene, overrides=(), what: str | None = None) -> str:
    """A figure's title: the scene file, every ``--set`` override (two figures of different
    parameters never look the same), the coefficient set and the order of the slow flow
    when it is not the first; ``what`` first when given."""
    head = f"{what}: " if what else ""
    sets = "".join(f", {o}" for o in overrides or ())
    said = any(str(o).replace(" ", "").startswith("order=") for o in overrides or ())
    order = "" if scene.order == 1 or said else f", order {scene.order}"
    return f"{head}{scene.path or 'scene'}{sets} ({scene.coefficients} coefficients{order})"


def check_output_path(path: str | None, key: str, suffixes=None) -> None:
    """Refuse an output path before any work is done (one line, exit 2)."""
    if path is None:
        return
    problem = name_problem(path)
    if problem:
        raise SceneError(key, path, problem)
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
    if p.is_file() and cannot_replace(p):
        raise SceneError(key, path, "a file that may be replaced (this one is immutable or append-only)")
    try:   # what the writer will do, done now: /proc, /sys, read-only mounts fail here
        probe_writable(p)
    except OSError as exc:
        raise SceneError(key, path, f"a file in a writable folder ({exc.strerror or exc})") from None


HDF5_SUFFIXES = (".h5", ".hdf5", ".nc")


def check_outputs(output=None, plot=None, **others):
    """Check -o/--output (HDF5), --plot and any other figure paths given as keywords.

    A templated -o (``{params.c2}``...) is checked by :func:`render_output`
    once the scene is read.
    """
    if not is_template(output):
        check_output_path(output, "--output", HDF5_SUFFIXES)
    check_output_path(plot, "--plot", PLOT_SUFFIXES)
    for name, path in others.items():
        check_output_path(path, "--" + name.replace("_", "-"), PLOT_SUFFIXES)


def render_output(output, scene):
    """-o with its template fields filled from ``scene``, then checked (one line, exit 2)."""
    if not is_template(output):
        return output
    output = render(output, scene, "--output")
    check_output_path(output, "--output", HDF5_SUFFIXES)
    return output


def command_line() -> str:
    return " ".join(["pendres", *sys.argv[1:]]) if sys.argv else "pendres"


def max_output_option(f):
    return click.option(
        "--max-output-gb", "max_output_gb", type=FloatRange(min=0, min_open=True),
        default=MAX_OUTPUT_GB, show_default=True, metavar="GB",
        help="Refuse a run whose estimated output (file or memory) is larger than this.")(f)


def check_output_size(scene, command: str, output, max_gb: float, key: str, value, **estimate) -> None:
    """Refuse, before any work, a run whose output (``limits.estimate_output_bytes``) exceeds
    ``max_gb`` gigabytes, or, with ``-o``, the free space of the target's file system.
    ``key`` and ``value`` name the scene key or option that sets the size (e.g.
    ``time.samples``, 1e12)."""
    est = estimate_output_bytes(scene, command, **estimate)
    if est > max_gb * 1e9:
        raise SceneError(key, value,
                         f"an output of at most --max-output-gb = {max_gb:g} GB "
                         f"(this one is estimated at {est / 1e9:.3g} GB)")
    if output:
        free = files.free_bytes(output)   # through the module: a stand-in full disk replaces it
        if est > free:
            raise SceneError("--output", output, f"a folder with room for the estimated "
                             f"{size_text(est)} ({size_text(free)} free)")


def time_size_key(scene) -> tuple[str, object]:
    """The scene key that sets the number of samples, and its value."""
    t = scene.time
    if t is None:
        return "time", None
    return ("time.samples", t.samples) if t.samples is not None else ("time.dt", t.dt)


def _say(line: str) -> None:
    click.echo(line, err=True)


def guarded(f):
    """Run a command with the signal handlers of :mod:`pendres.interrupt` installed; turn
    library errors into one line on stderr and exit code 2 (no traceback), and a signal
    (SIGINT, SIGTERM, SIGHUP) into exit code 128 + its number (130 for Ctrl-C)."""

    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        # the one line before numba compiles a kernel that is not in its cache (not under -q)
        jit.set_notifier(None if kwargs.get("quiet") else _say)
        try:
            with interrupt.handled():
                try:
                    out = f(*args, **kwargs)
                except SystemExit as exc:
                    # a signal whose exception was swallowed wins over another exit code
                    # (a command that reported the signal itself exits 128 + N already)
                    if interrupt.received() is not None and exc.code != 128 + interrupt.received():
                        interrupt.check()
                    raise
                interrupt.check()
                return out
        except PendresError as exc:
            click.echo(f"Error: {exc}", err=True)
            raise SystemExit(EXIT_WRITE if isinstance(exc, WriteError) else EXIT_USAGE) from None
        except KeyboardInterrupt as exc:
            code = getattr(exc, "exit_code", EXIT_INTERRUPTED)
            click.echo(interrupt.message(), err=True)
            raise SystemExit(code) from None

    return wrapper


def load(scene: str, overrides, warn_resonances: bool = False):
    """The scene; with ``warn_resonances`` one ``Warning:`` line on stderr per resonance the
    scene is near that its slow-flow model does not cover (``pendres.resonances``)."""
    # imported when run: numpy stays off `--help` and the option parsing
    from ..config import load_scene
    sc = load_scene(scene, overrides)
    if warn_resonances:
        from ..models import get
        from ..resonances import warning_lines
        try:
            get(sc.model_ref).check(sc.params)
        except PendresError:
            return sc       # the command refuses the scene: its one error line, no warnings
        for line in warning_lines(sc.params, sc.model):
            click.echo(line, err=True)
    return sc


#: What each model figure (``Model.figures``) draws, for the refusal where a model has none.
FIGURE_TEXT = {"steady": "steady-state figure (Fig. 3: the curves (48)-(49) of the first-order (44)-(47))",
               "energy": "energy-balance figure (the per-mode balance of (44)-(47))"}


def model_figure(scene, name: str, key: str, path):
    """The scene's model's figure ``name`` when ``path`` asks for one (None when not asked);
    refuses in one line, before any work, where the model has none."""
    if path is None:
        return None
    # imported when run: numpy stays off `--help` and the option parsing
    from ..models import get
    model = get(scene.model_ref)
    draw = model.figure(name)
    if draw is None:
        which = model.name if model.order == 1 else f"{model.name} at order {model.order}"
        raise SceneError(key, path, f"no {key} for model {which}: it has no "
                                    f"{FIGURE_TEXT.get(name, name + ' figure')}")
    return draw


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
    # imported when run: numpy stays off `--help` and the option parsing
    from .. import records
    if fmt == "json":
        click.echo(records.to_json(records.record(result, scene, **options), indent=indent))
    else:
        click.echo(records.summary(result, scene, **options))


def partial_target(path):
    """Where a partial result (a run that stopped early) for ``path`` goes: beside it,
    ``files.partial_path(path)`` (``t.h5`` -> ``t.partial.h5``), when ``path`` exists, so
    that an existing file is never replaced by an incomplete one; else None (``path``
    itself). Decided before the run."""
    if not path or not Path(path).exists():
        return None
    return partial_path(path)


_AUTO = object()


def write_output(path, result, scene, partial=_AUTO) -> object:
    """``io_hdf5.write(path, result, scene, command line)`` when ``path`` is given;
    an incomplete result goes to ``partial`` (default :func:`partial_target`)."""
    if not path:
        return None
    # imported when run: h5py (and numpy) stay off the start-up path
    from .. import io_hdf5
    if partial is _AUTO:
        partial = partial_target(path)
    return io_hdf5.write(path, result, scene, command_line(), partial=partial)


def written_path(path, complete: bool, partial):
    """Where :func:`write_output` put a result (``partial`` as given to it)."""
    if not path:
        return None
    return str(path) if complete or partial is None else str(partial)
