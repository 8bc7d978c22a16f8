"""Figures of the slow flow: amplitudes and phases, the Fig. 2 overlay, energy transfer."""

from __future__ import annotations

import numpy as np

from . import pyplot, save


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


def plot_comparison(comparison, path=None):
    """The paper's Fig. 2: z and phi of the full ODE with the envelopes +-a1, +-a2."""
    from .trajectory import plot_trajectory
    mod = comparison.modulation
    title = (f"full ODE (13)-(14) and slow flow ({mod.coefficients} coefficients): "
             f"E1 = {comparison.E1:.4g}, E2 = {comparison.E2:.4g}")
    fig = plot_trajectory(comparison.trajectory, None,
                          envelopes={"z": (mod.t, mod.a1), "phi": (mod.t, mod.a2)}, title=title)
    fig.axes[0].title.set_fontsize(9)
    return _finish(fig, path)


def plot_energy(mod, path=None, trajectory=None):
    """Energy in each mode over tau, and the slow flow's power balance.

    Top: E_z, E_phi of the full motion (when ``trajectory`` holds all four
    series) with E_1 = a1^2/2, E_2 = w^2 a2^2/2 of the slow flow dashed. The
    full-motion energies are those of the state minus the non-resonant forced
    responses (``modulate.forced_response``), the part a1, a2 describe;
    otherwise the forced swing at py (phidot ~ ry py^3 / py^2) would dominate E_phi.
    Bottom: power drawn from the excitation and dissipated, per mode (slow flow).
    """
    from ..energy import modal_energy, slow_energy, slow_power
    from ..models.primary.flow import SlowFlow
    w = mod.params.w
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    if trajectory is not None and all(k in trajectory.series for k in ("z", "zdot", "phi", "phidot")):
        from ..models.firstorder import forced_response
        s = trajectory.series
        fz, fzd, fp, fpd = forced_response(mod.params, trajectory.t)
        ez, ep = modal_energy(w, s["z"] - fz, s["zdot"] - fzd, s["phi"] - fp, s["phidot"] - fpd)
        ax1.plot(trajectory.t, ez, lw=0.4, color="C0", alpha=0.7, label=r"$E_z$ full ODE")
        ax1.plot(trajectory.t, ep, lw=0.4, color="C1", alpha=0.7, label=r"$E_\varphi$ full ODE")
    e1, e2 = slow_energy(w, mod.a1, mod.a2)
    ax1.plot(mod.t, e1, "--", color="C3", lw=1.0, label=r"$E_1 = a_1^2/2$")
    ax1.plot(mod.t, e2, "--", color="C2", lw=1.0, label=r"$E_2 = w^2 a_2^2/2$")
    ax1.plot(mod.t, e1 + e2, ":", color="k", lw=1.0, label=r"$E_1 + E_2$")
    ax1.set_ylabel("energy")
    ax1.legend(loc="best", fontsize=7, ncol=2)
    flow = SlowFlow.from_params(mod.params, mod.coefficients)
    (in1, d1), (in2, d2) = slow_power(flow, w, mod.a1, mod.theta1, mod.a2, mod.theta2)
    ax2.plot(mod.t, in1, color="C3", lw=1.0, label="z: from the excitation")
    ax2.plot(mod.t, -d1, ":", color="C3", lw=1.0, label="z: damping")
    ax2.plot(mod.t, in2, color="C2", lw=1.0, label=r"$\varphi$: from the excitation")
    ax2.plot(mod.t, -d2, ":", color="C2", lw=1.0, label=r"$\varphi$: damping")
    ax2.axhline(0.0, color="0.5", lw=0.5)
    ax2.set_ylabel("power (slow flow)")
    ax2.set_xlabel(r"$\tau$")
    ax2.legend(loc="best", fontsize=7, ncol=2)
    for ax in (ax1, ax2):
        ax.grid(True, lw=0.3, alpha=0.6)
    ax1.set_title("energy in each mode and exchange with the excitation", fontsize=9)
    return _finish(fig, path)
