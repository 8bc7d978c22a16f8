"""``pendres warmup``: compile every kernel now (CI images, clusters, a fresh install)."""

from __future__ import annotations

import click

from . import common


@click.command("warmup", cls=common.OneLineCommand)
@common.format_option
@common.quiet_option
@common.guarded
def command(fmt, quiet):
    """Compile every kernel into numba's disk cache (or check that it is there).

    Afterwards no command compiles, and no pool or Dask worker either: run it once in a
    CI image, on each machine of a cluster (or once on its shared file system), or after
    installing. The cache is NUMBA_CACHE_DIR when set, else __pycache__ beside the
    installed sources.
    """
    # imported when run: numpy stays off `--help` and the option parsing
    from .. import jit, warmup
    jit.set_notifier(None)   # each step says itself whether it compiled

    def before(what):
        if not quiet:
            click.echo(f"{what} …", err=True, nl=False)

    def after(what, seconds, compiled):
        if not quiet:
            click.echo(f" {'compiled' if compiled else 'in the cache'} ({seconds:.1f} s)", err=True)

    rows = warmup.run(before, after)
    if fmt == "json":
        from ..records import to_json
        click.echo(to_json({"steps": [{"what": w, "seconds": s, "compiled": c} for w, s, c in rows]}))
    elif not quiet:
        n = sum(c for _, _, c in rows)
        click.echo(f"{len(rows)} groups of kernels ready in {sum(s for _, s, _ in rows):.1f} s "
                   f"({n} compiled, {len(rows) - n} already in the cache)")
