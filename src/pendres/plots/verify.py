"""The envelopes a1(t), a2(t) of every full-ODE run of ``pendres verify``, with the
slow flow's predicted amplitudes as dashed lines."""

from __future__ import annotations

from . import parameter_label as _label, pyplot, save


def envelopes(result, path, title: str | None = None, cycles=None) -> None:
    """Two panels (a1, a2 against t): one line per run, predictions dashed; with
    ``cycles`` (:class:`pendres.cycles.PointCycles`) each stable limit cycle of the slow
    flow as the band between the min and max of its amplitudes (the slow flow's answer where
    the full equations are modulated)."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for i, o in enumerate(cycles.orbits if cycles is not None else ()):
        if not o.stable:
            continue
        for k, ax in enumerate(axes):
            ax.axhspan(cycles.a_min[i, k], cycles.a_max[i, k], color="tab:orange", alpha=0.18, lw=0,
                       label=f"slow-flow limit cycle (period {o.period:.4g}): min..max" if k == 0 else None)
    # orange is the slow flow's cycles in every figure: the runs take the other colours
    from matplotlib.colors import to_hex
    colours = [c for c in plt.rcParams["axes.prop_cycle"].by_key()["color"]
               if to_hex(c) != to_hex("tab:orange")]
    runs = [(f"state {i + 1} ({s['verdict']})", s["measured"], s) for i, s in enumerate(result.states)]
    runs += [(f"cycle {i + 1} ({c['verdict']})", c["measured"], c)
             for i, c in enumerate(getattr(result, "cycles", []))]
    runs += [("rest" if i == 0 else f"start {i}", s["measured"], None)
             for i, s in enumerate(result.starts)]
    for k, (label, m, pred) in enumerate(runs):
        colour = colours[k % len(colours)]
        t, a1, a2 = m.envelope
        style = "-" if pred is not None else ":"
        axes[0].plot(t, a1, style, color=colour, lw=1, label=f"{label}: {m.kind}")
        axes[1].plot(t, a2, style, color=colour, lw=1)
        if pred is not None and "a1" in pred:      # a state (a cycle is drawn as its band)
            axes[0].axhline(pred["a1"], color=colour, ls="--", lw=0.8)
            axes[1].axhline(pred["a2"], color=colour, ls="--", lw=0.8)
    if result.states:
        axes[0].plot([], [], "k--", lw=0.8, label="slow flow: predicted state")
    axes[0].set_ylabel(r"$a_1$ (amplitude of $z$ at $p_x$)")
    axes[1].set_ylabel(r"$a_2$ (amplitude of $\varphi$ at $p_2$, rad)")
    axes[1].set_xlabel(r"$\tau$")
    axes[0].legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    for ax in axes:
        ax.grid(alpha=0.3)
    if title:
        axes[0].set_title(title, fontsize=9)
    save(fig, path)


def sweep_overlay(checks):
    """``overlay(axes)`` for :func:`pendres.plots.sweep.plot_response` drawing what the full
    equations did along a sweep (:class:`pendres.verify.SweepChecks`): per verified state a
    filled circle at the measured amplitudes when confirmed, a cross when not (at the
    measured amplitudes when it settled steady, else at the prediction), a vertical bar
    from the envelope's min to its max when modulated; the adiabatic sweep's envelopes
    (up and down) as thin lines and its jumps as vertical dotted lines."""
    def overlay(axes):
        vs, o = checks.verification, checks.ode
        if o is not None:
            for d, colour in (("up", "tab:red"), ("down", "tab:blue")):
                leg = getattr(o, d)
                for ax, k in zip(axes, ("a1", "a2")):
                    ax.plot(leg["value"], leg[k], color=colour, lw=0.7, alpha=0.8,
                            label=f"full ODE, sweep {d} (rate {o.rate:g})" if k == "a1" else None)
            for d, j in o.jumps:
                for ax in axes:
                    ax.axvline(j["value"], color="tab:red" if d == "up" else "tab:blue", lw=0.6, ls=":")
        if vs is not None:
            first = {"confirmed": True, "other": True, "modulated": True}
            for v, runs in zip(vs.values, vs.runs):
                for r in runs:
                    m = r["measured"]
                    for ax, k in zip(axes, ("a1", "a2")):
                        top = ax is axes[0]
                        if r["verdict"] == "confirmed":
                            ax.plot(v, getattr(m, k), "o", color="tab:green", ms=4,
                                    label="full ODE: confirmed" if top and first["confirmed"] else None)
                            first["confirmed"] &= not top
                        elif r["verdict"] == "modulated":
                            ax.vlines(v, getattr(m, f"{k}_min"), getattr(m, f"{k}_max"), color="tab:purple",
                                      lw=1.5, label="full ODE: modulated (min..max)"
                                      if top and first["modulated"] else None)
                            first["modulated"] &= not top
                        else:
                            y = getattr(m, k) if m.kind == "steady" else r[k]
                            ax.plot(v, y, "x", color="tab:red", ms=5,
                                    label="full ODE: not confirmed" if top and first["other"] else None)
                            first["other"] &= not top
            first_cycle = True
            for v, cycles in zip(vs.values, vs.cycle_runs):
                for c in cycles:
                    m = c["measured"]
                    colour = "tab:green" if c["verdict"] == "confirmed" else "tab:red"
                    for ax, k in zip(axes, ("a1", "a2")):
                        top = ax is axes[0]
                        ax.vlines(v, c[f"{k}_min"], c[f"{k}_max"], color="0.5", lw=3, alpha=0.4)
                        if m.kind == "modulated":
                            ax.vlines(v, getattr(m, f"{k}_min"), getattr(m, f"{k}_max"), color=colour,
                                      lw=1.2, label=f"full ODE from a slow-flow cycle (grey: predicted)"
                                      if top and first_cycle else None)
                    first_cycle = False
    return overlay


def plot_validity_map(vm, path, title: str | None = None) -> None:
    """The relative difference slow flow vs full equations over the grid (log colour scale),
    contours at 1 % and 5 %; grid points not compared (not both steady) grey."""
    import numpy as np
    from matplotlib.colors import LogNorm
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 5.5))
    d = np.asarray(vm.difference, float)
    ax.set_facecolor("0.85")
    pos = d[np.isfinite(d) & (d > 0)]
    lo = max(float(pos.min()), 1e-5) if pos.size else 1e-4
    hi = max(float(pos.max()), 0.1) if pos.size else 1.0
    mesh = ax.pcolormesh(vm.x_values, vm.y_values, np.ma.masked_invalid(np.maximum(d, lo)), shading="nearest",
                         norm=LogNorm(vmin=lo, vmax=hi), cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=r"relative difference $|a_{\rm slow} - a_{\rm full}|\,/\,a$")
    if min(d.shape) >= 2 and np.isfinite(d).sum() >= 4:
        cs = ax.contour(vm.x_values, vm.y_values, np.nan_to_num(d, nan=np.nan), levels=[0.01, 0.05],
                        colors=["white", "red"], linewidths=1.2)
        ax.clabel(cs, fmt={0.01: "1 %", 0.05: "5 %"}, fontsize=8)
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(5))      # detunings have long tick labels
    ax.set_xlabel(_label(vm.x))
    ax.set_ylabel(_label(vm.y))
    if title:
        ax.set_title(title, fontsize=9)
    save(fig, path)
