"""``pendres batch``: run one command over the points of a manifest, resumably, in parallel.

Each point is an ordinary run of ``pendres COMMAND ... --format json -q``,
executed in a worker process by :func:`invoke` (the click command itself,
stdout and stderr captured, exit codes as the shell would see them): a batch
point and a shell run write the same file and print the same JSON. Workers
come from :class:`pendres.executor.Executor` (this process, a local pool, or
Dask), each importing pendres and loading the kernels once (:func:`warm`).
Manifest, resume and collection are :mod:`pendres.batch`.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import os
import sys
import time
from importlib import import_module

import click

from . import common
from .. import interrupt
from .main import COMMANDS
from ..errors import PendresError, SceneError
from ..executor import in_worker
from ..interrupt import SIGNALS, handled, received
from ..limits import estimate_output_bytes


def _command(name: str):
    return getattr(import_module(f".{COMMANDS[name][0]}", __package__), "command")


def invoke(name: str, args: list[str]) -> tuple[int, str, str]:
    """Run ``pendres NAME ARGS`` in this process: ``(exit code, stdout, stderr)``.

    Exit codes are those of the shell run: 0, 1, 2 (usage or scene), 3
    (stopped early), 130 (interrupted). ``sys.argv`` is set to the equivalent
    command line for the duration, so the file's ``command_line`` attribute
    is the one a shell run would record. Not thread-safe (it redirects the
    process's stdout and stderr): one task per worker process at a time.
    """
    out, err = io.StringIO(), io.StringIO()
    argv = sys.argv
    sys.argv = ["pendres", name, *args]
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                _command(name).main(list(args), prog_name=f"pendres {name}", standalone_mode=False)
                code = 0
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except click.exceptions.Exit as exc:
                code = exc.exit_code
            except click.ClickException as exc:
                click.echo(f"Error: {exc.format_message()}", err=True)
                code = exc.exit_code
            except click.exceptions.Abort:
                code = common.EXIT_INTERRUPTED
            except Exception as exc:  # a bug in one run must not stop the others
                click.echo(f"Error: internal error: {exc.__class__.__name__}: {exc}", err=True)
                code = 1
    finally:
        sys.argv = argv
    return code, out.getvalue(), err.getvalue()


def _message(stderr: str) -> str:
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    errors = [ln[len("Error: "):] for ln in lines if ln.startswith("Error: ")]
    return errors[-1] if errors else (lines[-1] if lines else "")


def run_task(task) -> dict:
    """One point of a batch (top-level and picklable: runs in a worker).

    Returns its record; when the run succeeded the record is also stored next
    to the output (:func:`pendres.batch.write_record`) so that a re-run of an
    interrupted batch skips it.
    """
    # imported when run: numpy stays off `--help` and the option parsing
    from .. import batch
    t0 = time.perf_counter()
    record = {"index": task.index, "overrides": task.overrides, "output": task.output,
              "args": task.args, "key": task.key}
    if task.message:  # refused before running (a value of this point)
        return {**record, "status": batch.FAILED, "exit_code": 2, "seconds": 0.0,
                "results": {}, "message": task.message}
    code, out, err = invoke(task.command, task.args)
    if code in [128 + int(sig) for sig in SIGNALS] or received() is not None:
        if in_worker():   # ended by the parent (or by its death): the run cleaned up, so go
            os._exit(code)
        raise KeyboardInterrupt  # Ctrl-C stops the batch, not only this run
    results, message = {}, _message(err)
    if out.strip():
        try:
            results = batch.digest(task.command, json.loads(out), task.args)
        except (ValueError, KeyError, TypeError) as exc:
            code, message = code or 1, f"unreadable JSON from {task.command}: {exc}"
    ok = code == 0 or (code == batch.EXIT_VERDICT and bool(results))
    record.update(status=batch.DONE if ok else batch.FAILED, exit_code=code,
                  seconds=time.perf_counter() - t0, results=results, message=message)
    if ok and task.output:
        batch.write_record(task.output, record)
    return record


def warm(command: str, scene: str) -> None:
    """Once per worker: import the command and its library, load the steady-state kernels."""
    _command(command)
    from .. import io_hdf5, records  # noqa: F401  (imports are the point)
    from ..config import load_scene
    from ..models import get
    sc = load_scene(scene)
    model = get(sc.model_ref)
    model.solve(model.flow(sc.params, sc.coefficients))


RESUME_MESSAGE = "Interrupted; completed runs are kept, run the same command again to resume."


@contextlib.contextmanager
def _progress(total: int, quiet: bool):
    if quiet or not sys.stderr.isatty():
        yield None
        return
    with click.progressbar(length=total, label="batch", file=sys.stderr) as bar:
        last = [0]

        def advance(done, _total):
            bar.update(done - last[0])
            last[0] = done
        yield advance


#: Rough seconds of one point of a command whose points take milliseconds (the steady states
#: at one point): on Dask such points are sent in chunks whose work dwarfs the per-task cost.
TASK_SECONDS = {"steady": 0.005}


def _check_batch_size(m, todo, max_gb: float) -> None:
    """Every point gets ``--max-output-gb`` (each run refuses its own output above it), and
    the batch as a whole is refused when its points together would exceed it: the number
    of points times the estimate at the manifest's scene with its common overrides."""
    for t in todo:
        if t.output:
            t.args += ["--max-output-gb", repr(float(max_gb))]
    # imported when run: numpy stays off `--help` and the option parsing
    from ..config import load_scene
    try:
        per_point = estimate_output_bytes(load_scene(str(m.scene), list(m.fixed)), m.command)
    except PendresError:   # the scene is checked again, point by point, by each run
        return
    total = per_point * len(todo)
    if total > max_gb * 1e9:
        raise SceneError("points", f"{len(todo)} points", f"a batch whose outputs total at most "
                         f"--max-output-gb = {max_gb:g} GB (these are estimated at {total / 1e9:.3g} GB)")


@click.command("batch", cls=common.OneLineCommand)
@click.argument("manifest", metavar="MANIFEST", type=click.Path(dir_okay=False))
@common.executor_options
@click.option("--folder", default=None, type=click.Path(file_okay=False),
              help="Folder of the outputs (default: the manifest's folder key, else batch-out).")
@click.option("--collect", default=None, type=click.Path(dir_okay=False),
              help="Gather every run's scalar results into this HDF5 file (grid keys as dimensions).")
@click.option("--redo", is_flag=True, help="Recompute every point, even those already complete.")
@common.format_option
@common.quiet_option
@common.max_output_option
@common.guarded
def command(manifest, jobs, scheduler, scheduler_file, wait_workers, folder, collect, redo, fmt, quiet,
            max_output_gb):
    """Run the manifest's command at every point of its grid or list.

    Outputs that exist and are complete are skipped (a re-run resumes an
    interrupted batch); a failing point does not stop the others. A summary
    goes to stderr; --format json prints {"runs": [one record per run], ...}.
    Exit code 0 when every run succeeded, 1 when some failed (or, for verify,
    gave a failing verdict).
    """
    from pathlib import Path
    # imported when run: h5py (and numpy) stay off the start-up path
    from .. import batch
    if collect:
        common.check_output_path(collect, "--collect", common.HDF5_SUFFIXES)
    m = batch.load_manifest(manifest, folder)
    ex = common.make_executor(jobs, scheduler, scheduler_file, quiet,
                              task_seconds=TASK_SECONDS.get(m.command), wait_workers=wait_workers)
    todo = batch.tasks(m)
    _check_batch_size(m, todo, max_output_gb)      # before anything is created
    try:
        m.folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SceneError("folder", str(m.folder), f"a folder that can be created ({exc.strerror})") from None
    if collect:
        batch.check_collect_target(collect, todo)
    for t in todo:
        if t.output:
            Path(t.output).parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    records, pending = [None] * len(todo), []
    for t in todo:
        rec = None if redo else batch.completed_record(t)
        if rec is not None:
            records[t.index] = {**rec, "status": batch.SKIPPED, "seconds": 0.0}
        else:
            pending.append(t)
    ex.warm = functools.partial(warm, m.command, str(m.scene))
    if not quiet:
        click.echo(f"batch: {len(todo)} points of `pendres {m.command}`, {len(todo) - len(pending)} already "
                   f"complete; running {len(pending)} on {ex.describe()}", err=True)
    interrupt.stop_message = RESUME_MESSAGE   # also if the process must end at once
    try:
        # a signal is recorded even where its KeyboardInterrupt gets swallowed (h5py
        # callbacks): the batch then stops after the current run at the latest
        with handled(), _progress(len(pending), quiet) as advance:
            for rec in ex.run(pending, run_task, progress=advance):
                records[rec["index"]] = rec
    except KeyboardInterrupt as exc:
        click.echo(RESUME_MESSAGE, err=True)
        raise SystemExit(getattr(exc, "exit_code", common.EXIT_INTERRUPTED)) from None
    if received() is not None:  # pragma: no cover - the signal came after the last run
        raise SystemExit(128 + received())
    seconds = time.perf_counter() - t0
    for r in records:
        r.pop("args", None)
        r.pop("key", None)
    if collect:
        from .. import io_hdf5   # h5py: only when a collection is written
        io_hdf5.write_collection(collect, m, records, batch.base_scene(m), common.command_line())
    if not quiet:
        click.echo(batch.summary_table(records, seconds), err=True)
    counts = batch.summary_counts(records)
    if fmt == "json":
        from ..records import to_json   # the strict encoder every printed record goes through
        click.echo(to_json({"manifest": str(manifest), "command": m.command, "folder": str(m.folder),
                            "counts": counts, "seconds": seconds, "collect": collect,
                            "runs": records}))
    verdicts = sum(r["status"] != batch.FAILED and r["exit_code"] == batch.EXIT_VERDICT for r in records)
    if counts[batch.FAILED] or verdicts:
        if quiet:
            click.echo("Error: " + "; ".join(
                ([f"{counts[batch.FAILED]} of {len(records)} runs failed"] if counts[batch.FAILED] else [])
                + ([f"{verdicts} of {len(records)} runs gave a failing verdict"] if verdicts else [])), err=True)
        raise SystemExit(common.EXIT_VERDICT)
