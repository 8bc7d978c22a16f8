"""The full-equation checks of ``pendres sweep``: ``--verify`` and ``--ode-sweep``.

Options and their parsing live here so that ``cli/sweep.py`` only adds the
decorator and two calls.
"""

from __future__ import annotations

import click

from ..errors import SceneError
from .common import executor_options, make_executor, number as _number, runs_progress
from .verify import exit_on_verdict as _exit
from ..limits import MAX_STARTS, TIME_MAX
from ..plots.verify import sweep_overlay


def options(f):
    """Options --verify, --verify-num, --ode-sweep, --rate, --jump-tol, --jobs, --scheduler(-file) of `sweep`."""
    f = executor_options(f)
    for opt in reversed([
        click.option("--verify", "verify", is_flag=True,
                     help="Start the stable states at --verify-num of the swept values in the full "
                          "equations (13)-(14) (with --exact, the stable exact states there too) and "
                          "mark the verdicts on the plot."),
        click.option("--verify-num", "verify_num", default="21", show_default=True, metavar="M",
                     help="Number of swept values verified (evenly spread)."),
        click.option("--ode-sweep", "ode_sweep", is_flag=True,
                     help="Also ramp the swept frequency (sigma1 or sigma2) slowly up and down in the "
                          "full equations: envelopes and jumps."),
        click.option("--rate", "rate", default=None, metavar="R",
                     help="Ramp rate of --ode-sweep, detuning per unit time (default 1e-6); it is "
                          "run at R and R/2 and each jump gets its quasi-static estimate."),
        click.option("--jump-tol", "jump_tol", default=None, metavar="D",
                     help="Flag a jump of --ode-sweep whose quasi-static estimate moves more than D "
                          "from the R/2 run (default 1e-4)."),
    ]):
        f = opt(f)
    return f


def parse(verify, verify_num, ode_sweep, rate, jobs, scheduler, scheduler_file=None,
          jump_tol=None, wait_workers=None) -> dict:
    """Checked option values (bad input: one line, exit 2, before any work)."""
    # imported when run: numpy stays off `--help` and the option parsing
    from ..ode_sweep import DEFAULT_JUMP_TOL, DEFAULT_RATE
    # an option of a check that was not asked for would be ignored without a word: the
    # likely mistake is the missing --verify or --ode-sweep, so say so before any work
    ctx = click.get_current_context(silent=True)
    given_num = (ctx is not None and ctx.get_parameter_source("verify_num")
                 is click.core.ParameterSource.COMMANDLINE)
    for key, value, needs, flag in (("--verify-num", verify_num if given_num else None, "--verify", verify),
                                    ("--rate", rate, "--ode-sweep", ode_sweep),
                                    ("--jump-tol", jump_tol, "--ode-sweep", ode_sweep)):
        if value is not None and not flag:
            raise SceneError(key, value, f"{needs} with it ({key} applies only to {needs})")
    return {"verify": bool(verify),
            "verify_num": _number("--verify-num", verify_num, int, lambda v: 1 <= v <= MAX_STARTS,
                                  f"a whole number in [1, {MAX_STARTS}] (limits.MAX_STARTS)"),
            "ode_sweep": bool(ode_sweep),
            "rate": _number("--rate", rate, float, lambda v: 0 < v < 1, "a number in (0, 1)") or DEFAULT_RATE,
            "jump_tol": _number("--jump-tol", jump_tol, float, lambda v: v > 0, "a number > 0")
            or DEFAULT_JUMP_TOL,
            "jobs": _number("--jobs", jobs, int, lambda v: v >= 1, "a whole number >= 1"),
            "scheduler": scheduler, "scheduler_file": scheduler_file, "wait_workers": wait_workers}


def single_curve(given: bool) -> str:
    """What a command that takes no family expects, and how to get it: a family of the
    scene's is left out with --no-family, one of --family by not giving it."""
    return "a single curve (" + ("leave out --family" if given else "add --no-family") + ")"


def check_axis(opts: dict, axis, family, given: bool = False) -> None:
    """Refuse what the checks cannot do (a family, ``given`` by --family or the scene's; a
    ramp of anything but sigma1, sigma2)."""
    if not (opts["verify"] or opts["ode_sweep"]):
        return
    if family:
        raise SceneError("--verify/--ode-sweep", f"a family over {family[0]}", single_curve(given))
    if opts["ode_sweep"]:
        # imported when run: numpy stays off `--help` and the option parsing
        from ..ode_sweep import RAMPED
        if axis.parameter not in RAMPED:
            raise SceneError("--ode-sweep", f"sweep of {axis.parameter}",
                             "a sweep of " + " or ".join(RAMPED) + " (a ramped excitation frequency)")
        span = abs(axis.stop - axis.start)
        if span / opts["rate"] > TIME_MAX:   # the samples are bounded again once dt is known
            raise SceneError("--rate", opts["rate"], f"a rate >= {span / TIME_MAX:.3g} (a ramp over "
                             f"{span:g} may last at most limits.TIME_MAX = {TIME_MAX:g})")


def run(sc, result, opts: dict, quiet: bool):
    """The sweep ``result`` with the asked checks (:class:`pendres.verify.SweepChecks`), or itself."""
    if not (opts["verify"] or opts["ode_sweep"]):
        return result
    from functools import partial

    # imported when run: numpy stays off `--help` and the option parsing
    from .. import verify as vf
    verification = ode = None
    if opts["verify"]:
        executor = make_executor(opts["jobs"], opts["scheduler"], opts["scheduler_file"], quiet,
                                 warm=partial(vf.warm, sc.params, sc.solver.method),
                                 wait_workers=opts["wait_workers"])
        with runs_progress(quiet) as progress:
            verification = vf.verify_sweep(result, sc, vf.sweep_values(result, opts["verify_num"]),
                                           executor, progress=progress)
    if opts["ode_sweep"]:
        from ..ode_sweep import ode_sweep_scene
        v = result.values
        ode = ode_sweep_scene(sc, result.parameter, float(v[0]), float(v[-1]), opts["rate"],
                              jump_tol=opts["jump_tol"])
    return vf.SweepChecks(result, verification, ode)


def for_plot(result):
    """(the sweep to draw, overlay or None)."""
    if type(result).__name__ != "SweepChecks":
        return result, None
    return result.sweep, sweep_overlay(result)


def verify_exact(sc, result, exact, opts: dict, quiet: bool):
    """``sweep --verify --exact``: the checks ``result`` (a SweepChecks) with the stable exact
    states at the verified values judged too (:func:`pendres.verify.verify_exact_sweep`)."""
    if getattr(result, "verification", None) is None:
        return result
    import dataclasses
    from functools import partial

    # imported when run: numpy stays off `--help` and the option parsing
    from .. import verify as vf
    executor = make_executor(opts["jobs"], opts["scheduler"], opts["scheduler_file"], quiet,
                             warm=partial(vf.warm, sc.params, sc.solver.method),
                             wait_workers=opts["wait_workers"])
    with runs_progress(quiet) as progress:
        v = vf.verify_exact_sweep(result.verification, exact, sc, executor, progress=progress)
    return dataclasses.replace(result, verification=v)


def exit_on_verdict(result) -> None:
    """Exit code 1 when ``--verify`` found a stable prediction inside the validity range
    (or, with --exact, a stable exact state) not confirmed (the rule of ``pendres verify``)."""
    result = getattr(result, "base", result)        # an ExactSweep holds the checks in base
    verification = getattr(result, "verification", None)
    if verification is not None:
        _exit(verification)
