"""Time histories of z and phi (the paper's Fig. 2 layout: two panels over tau)."""

from __future__ import annotations

import numpy as np

from . import pyplot, save


def _envelope(ax, env, color):
    """Draw +-a(tau) dashed; ``env`` is ``(tau, a)`` with arrays of one length."""
    tau, a = (np.asarray(v, dtype=float) for v in env)
    ax.plot(tau, a, "--", color=color, lw=1.0)
    ax.plot(tau, -a, "--", color=color, lw=1.0)


def plot_trajectory(traj, path=None, envelopes=None, title: str | None = None):
    """Two panels: z(tau) above, phi(tau) below.

    ``traj`` a ``Trajectory`` holding series 'z' and/or 'phi' (a missing one
    leaves its panel empty, with a note). ``envelopes`` optionally maps 'z'
    and/or 'phi' to ``(tau, a)``: the amplitude a1 (for z) or a2 (for phi) of
    the slow flow, drawn as dashed lines at +-a. With ``path`` the figure is
    saved there (.png, .pdf, .svg) and closed; otherwise it is returned.
    """
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    labels = {"z": r"$z$", "phi": r"$\varphi$"}
    for ax, name in zip(axes, ("z", "phi")):
        if name in traj.series:
            ax.plot(traj.t, traj.series[name], lw=0.6, color="C0", label=labels[name])
        else:
            ax.text(0.5, 0.5, f"{name} not in outputs.series", transform=ax.transAxes,
                    ha="center", va="center", color="0.4")
        if envelopes and name in envelopes:
            _envelope(ax, envelopes[name], "C3")
        ax.set_ylabel(labels[name])
        ax.grid(True, lw=0.3, alpha=0.6)
    axes[-1].set_xlabel(r"$\tau$")
    if title:
        axes[0].set_title(title, fontsize=9)
    if not traj.complete:
        axes[0].set_title((title + "\n" if title else "") + "incomplete: " + traj.message, fontsize=8)
    fig.tight_layout()
    if path is None:
        return fig
    save(fig, path)
    return None
