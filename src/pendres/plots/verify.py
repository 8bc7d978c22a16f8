"""The envelopes a1(t), a2(t) of every full-ODE run of ``pendres verify``, with the
slow flow's predicted amplitudes as dashed lines."""

from __future__ import annotations

from . import pyplot, save


def envelopes(result, path, title: str | None = None) -> None:
    """Two panels (a1, a2 against t): one line per run, predictions dashed."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    runs = [(f"state {i + 1} ({s['verdict']})", s["measured"], s) for i, s in enumerate(result.states)]
    runs += [("rest" if i == 0 else f"start {i}", s["measured"], None)
             for i, s in enumerate(result.starts)]
    for k, (label, m, pred) in enumerate(runs):
        colour = colours[k % len(colours)]
        t, a1, a2 = m.envelope
        style = "-" if pred is not None else ":"
        axes[0].plot(t, a1, style, color=colour, lw=1, label=f"{label}: {m.kind}")
        axes[1].plot(t, a2, style, color=colour, lw=1)
        if pred is not None:
            axes[0].axhline(pred["a1"], color=colour, ls="--", lw=0.8)
            axes[1].axhline(pred["a2"], color=colour, ls="--", lw=0.8)
    axes[0].set_ylabel("a1 (amplitude of z at px)")
    axes[1].set_ylabel("a2 (amplitude of phi at p2, rad)")
    axes[1].set_xlabel("tau")
    axes[0].legend(fontsize="x-small", ncol=2)
    if title:
        axes[0].set_title(title)
    save(fig, path)
