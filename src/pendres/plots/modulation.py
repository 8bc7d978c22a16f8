"""Figures of the slow flow in time: amplitudes and phases, the Fig. 2 overlay (any model).

The energy balance of (44)-(47) is the primary model's figure (``models/primary/figures.py``)."""

from __future__ import annotations

import numpy as np

from . import pyplot, save
from .trajectory import plot_trajectory


def _finish(fig, path):
    fig.tight_layout()
    if path is None:
        return fig
    save(fig, path)
    return None


def plot_modulation(mod, path=None, title: str | None = None):
    """Amplitudes a1, a2 (top) and modified phases theta1, theta2 (bottom) over tau."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    ax1.plot(mod.t, mod.a1, color="C0", label=r"$a_1$ (z)")
    ax1.plot(mod.t, mod.a2, color="C1", label=r"$a_2$ ($\varphi$)")
    ax1.set_ylabel("amplitude")
    ax1.legend(loc="best", fontsize=8)
    ax2.plot(mod.t, mod.theta1, ".", ms=1, color="C0", label=r"$\theta_1$")
    ax2.plot(mod.t, mod.theta2, ".", ms=1, color="C1", label=r"$\theta_2$")
    ax2.set_ylabel("modified phase [rad]")
    ax2.set_ylim(-np.pi, np.pi)
    ax2.set_xlabel(r"$\tau$")
    ax2.legend(loc="best", fontsize=8, markerscale=8)
    for ax in (ax1, ax2):
        ax.grid(True, lw=0.3, alpha=0.6)
    ax1.set_title(title or f"slow flow (44)-(47), coefficients: {mod.coefficients}", fontsize=9)
    return _finish(fig, path)


def plot_comparison(comparison, path=None, scene_title: str | None = None):
    """The paper's Fig. 2: z and phi of the full ODE with the envelopes +-a1, +-a2."""
    mod = comparison.modulation
    title = (f"full ODE (13)-(14) and slow flow ({mod.coefficients} coefficients): "
             f"E1 = {comparison.E1:.4g}, E2 = {comparison.E2:.4g}")
    if scene_title:
        title = f"{scene_title}\n{title}"
    fig = plot_trajectory(comparison.trajectory, None,
                          envelopes={"z": (mod.t, mod.a1), "phi": (mod.t, mod.a2)}, title=title)
    fig.axes[0].title.set_fontsize(9)
    return _finish(fig, path)
