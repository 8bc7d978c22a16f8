"""``pendres modulate``: integrate the slow flow (44)-(47); ``--compare`` measures E_j."""

from __future__ import annotations

import json
import math

import click

from . import options


def _jsonable(d: dict) -> dict:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def _summary(sc, mod, comparison) -> dict:
    p = sc.params
    out = {
        "coefficients": mod.coefficients,
        "parameters": p.attrs(),
        "initial": {"z": sc.initial.z, "zdot": sc.initial.zdot, "phi": sc.initial.phi,
                    "phidot": sc.initial.phidot},
        "slow_initial": {"a1": float(mod.a1[0]), "theta1": float(mod.theta1[0]),
                         "a2": float(mod.a2[0]), "theta2": float(mod.theta2[0])},
        "slow_final": {"a1": float(mod.a1[-1]), "theta1": float(mod.theta1[-1]),
                       "a2": float(mod.a2[-1]), "theta2": float(mod.theta2[-1])},
        "t_start": float(mod.t[0]), "t_end": float(mod.t[-1]), "samples": int(mod.t.size),
        "slow_flow": {"status": mod.status, "message": mod.message, "steps": mod.nsteps,
                      "nfev": mod.nfev},
    }
    if comparison is not None:
        out = {**_jsonable(comparison.as_dict()), **out}
        tr = comparison.trajectory
        out["full_ode"] = {k: (v if isinstance(v, (int, str)) else float(v)) for k, v in tr.stats.items()}
        out["full_ode"]["complete"] = bool(tr.complete)
    return out


def _write(path, sc, mod, comparison, command):
    from .. import io_hdf5
    with io_hdf5.atomic_file(path) as f:
        attrs = io_hdf5.standard_attrs(sc, command)
        attrs.update({f"initial_{k}": getattr(sc.initial, k) for k in ("z", "zdot", "phi", "phidot")})
        attrs.update({"kind": "modulation", "complete": mod.complete, "status": mod.status,
                      "message": mod.message, "steps": mod.nsteps, "nfev": mod.nfev,
                      "rtol": sc.solver.rtol, "atol": sc.solver.atol,
                      "subtract_forced": mod.subtract_forced})
        if comparison is not None:
            attrs.update(comparison.as_dict())
        io_hdf5.set_attrs(f, attrs)
        io_hdf5.add_scale(f, "t", mod.t, attrs={"long_name": "dimensionless time tau"})
        for name, long_name in (("a1", "amplitude of z (slow flow)"),
                                ("a2", "amplitude of phi (slow flow)"),
                                ("theta1", "modified phase of z, eq. (41), rad in (-pi, pi]"),
                                ("theta2", "modified phase of phi, eq. (41), rad in (-pi, pi]")):
            io_hdf5.add_array(f, name, getattr(mod, name), dims=("t",), attrs={"long_name": long_name})


@click.command("modulate", cls=options.OneLineCommand)
@options.scene_argument
@options.output_option(help_text="Write t, a1, a2, theta1, theta2 to this HDF5 file.")
@options.plot_option
@click.option("--compare", is_flag=True,
              help="Also integrate the full ODE (13)-(14) and measure the error E_j of section 4.")
@click.option("--energy-plot", "energy_plot", type=click.Path(dir_okay=False), default=None,
              help="Draw the energy in each mode and the power balance to FILE.")
@options.set_option
@options.format_option
@options.quiet_option
@options.guarded
def command(scene, output, plot, compare, energy_plot, overrides, fmt, quiet):
    """Integrate the slow flow (44)-(47) of SCENE over time.start..time.end.

    Initial amplitudes and phases come from the scene's initial state (first-
    order solution, after the non-resonant forced responses to f1 and ry are
    taken out). With --compare the full equations are integrated too, --plot
    draws the paper's Fig. 2 (time histories with the envelopes +-a1, +-a2)
    and E1, E2 are printed.
    """
    options.check_outputs(output, plot)
    options.check_outputs(energy_plot=energy_plot)
    sc = options.load(scene, overrides)
    output = options.render_output(output, sc)
    from ..modulation import compare_scene, modulate_scene

    if compare:
        want = ("z", "zdot", "phi", "phidot") if energy_plot else ("z", "phi") if plot else ()
        comparison = compare_scene(sc, series=want)
        mod = comparison.modulation
    else:
        comparison, mod = None, modulate_scene(sc)
    if output:
        _write(output, sc, mod, comparison, options.command_line())
    if plot:
        from ..plots import modulation as figs
        if comparison is not None:
            figs.plot_comparison(comparison, plot)
        else:
            figs.plot_modulation(mod, plot)
    if energy_plot:
        from ..plots.modulation import plot_energy
        plot_energy(mod, energy_plot, comparison.trajectory if comparison else None)
    summary = _summary(sc, mod, comparison)
    if fmt == "json":
        click.echo(json.dumps(summary))
    else:
        s0, s1 = summary["slow_initial"], summary["slow_final"]
        click.echo(f"slow flow ({mod.coefficients} coefficients), t = {mod.t[0]:g}..{mod.t[-1]:g}: "
                   f"a1 {s0['a1']:.6g} -> {s1['a1']:.6g}, a2 {s0['a2']:.6g} -> {s1['a2']:.6g}; "
                   f"{mod.nsteps} steps" + (f"; wrote {output}" if output else ""))
        if comparison is not None:
            c = comparison
            click.echo(f"E1 = {c.E1:.4g} over {c.n1} extrema of z, E2 = {c.E2:.4g} over {c.n2} "
                       f"extrema of phi (half-cycle crests only: E1 = {c.E1_peaks:.4g}, "
                       f"E2 = {c.E2_peaks:.4g})")
    problems = [] if mod.complete else [f"slow flow {mod.message}"]
    if comparison is not None and not comparison.trajectory.complete:
        problems.append(f"full ODE {comparison.trajectory.message}")
    if problems:
        click.echo("Error: " + "; ".join(problems), err=True)
        raise SystemExit(3)
