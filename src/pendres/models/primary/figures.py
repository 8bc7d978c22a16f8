"""The figures of the primary model (44)-(47), its ``figures`` hook.

* ``steady`` -- Fig. 3: the curves (48) (dashed) and (49) (solid) in the (a1, a2) plane with
  their intersections, the steady states, filled when stable and open when not;
* ``energy`` -- the energy in each mode and the power balance of the slow flow (each mode's
  input from its own excitation and its damping: (44)-(47) exchange no energy between the
  modes, so this is the whole balance).
"""

from __future__ import annotations

import numpy as np

from .energy import modal_energy, slow_energy, slow_power
from ...plots import pyplot, save
from ..base import VALID_MAX
from ..firstorder import forced_response
from .flow import SlowFlow

#: Bounds drawn on Fig. 3 (the model's valid_max).
VALID_A1_MAX, VALID_A2_MAX = VALID_MAX["a1"], VALID_MAX["a2"]


def _extent(flow, states, which):
    """Upper end of the a_i axis: the damping bound a_i <= F_i / h_i, or past the states."""
    F = float(getattr(flow, f"F{which}"))
    h = 0.5 * float(getattr(flow, f"c{which}"))
    a = getattr(states, f"a{which}")
    top = np.nanmax(a) if np.any(np.isfinite(a)) else 0.0
    bound = F / h if h > 0 else np.inf
    ext = min(bound * 1.05, 1.3 * top) if top > 0 else bound * 1.05
    if not np.isfinite(ext) or ext <= 0:
        ext = 1.0
    return max(ext, 1.15 * top)


def implicit_curves(flow, a1, a2):
    """The left-hand sides of (48) and (49) on a grid (their zero sets are the curves)."""
    A1, A2 = np.meshgrid(a1, a2)
    X, Y = A1**2, A2**2
    nu1 = flow.sigma1 + flow.alpha * Y
    nu2 = flow.sigma2 + flow.beta * X + flow.gamma * Y
    f48 = X * (nu1**2 + flow.c1**2 / 4) - flow.F1**2
    f49 = Y * (nu2**2 + flow.c2**2 / 4) - flow.F2**2
    return A1, A2, f48, f49


def plot_steady(flow, states, path, title: str | None = None, n: int = 600, cycles=None) -> None:
    """Draw Fig. 3 for one parameter point (``flow`` scalar, ``states`` of that point); with
    ``cycles`` (:class:`pendres.cycles.PointCycles`) each periodic orbit of the slow flow as
    its closed curve (a1(t), a2(t)), stable solid, unstable dashed."""
    plt = pyplot()
    a1 = np.linspace(0.0, _extent(flow, states, 1), n)
    a2 = np.linspace(0.0, _extent(flow, states, 2), n)
    A1, A2, f48, f49 = implicit_curves(flow, a1, a2)
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.contour(A1, A2, f48, levels=[0.0], colors="k", linestyles="dashed", linewidths=1.0)
    ax.contour(A1, A2, f49, levels=[0.0], colors="k", linestyles="solid", linewidths=1.0)
    top1, top2 = a1[-1], a2[-1]
    for o in (cycles.orbits if cycles is not None else ()):
        _, Y = o.sample()
        c1, c2 = np.hypot(Y[:, 0], Y[:, 1]), np.hypot(Y[:, 2], Y[:, 3])
        c1, c2 = np.append(c1, c1[:1]), np.append(c2, c2[:1])
        ax.plot(c1, c2, color="tab:orange", lw=1.4 if o.stable else 1.0, ls="-" if o.stable else "--",
                label=f"{'stable' if o.stable else 'unstable'} limit cycle, period {o.period:.4g}")
        top1, top2 = max(top1, 1.05 * c1.max()), max(top2, 1.05 * c2.max())
    found = np.isfinite(states.a2)
    st = found & states.stable
    un = found & ~states.stable
    ax.plot(states.a1[st], states.a2[st], "o", color="k", ms=7, label="stable")
    ax.plot(states.a1[un], states.a2[un], "o", mfc="white", mec="k", ms=7, label="unstable")
    if a2[-1] > VALID_A2_MAX:
        ax.axhline(VALID_A2_MAX, color="0.6", ls=":", lw=1.0, label="validity bound")
    if a1[-1] > VALID_A1_MAX:
        ax.axvline(VALID_A1_MAX, color="0.6", ls=":", lw=1.0,
                   label=None if a2[-1] > VALID_A2_MAX else "validity bound")
    ax.plot([], [], "k--", lw=1.0, label="(48)")
    ax.plot([], [], "k-", lw=1.0, label="(49)")
    ax.set_xlabel("$a_1$ (z)")
    ax.set_ylabel(r"$a_2$ ($\varphi$)")
    ax.set_xlim(a1[0], top1)
    ax.set_ylim(a2[0], top2)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    if title:
        ax.set_title(title, fontsize=9)
    save(fig, path)


def plot_energy(mod, path=None, trajectory=None, scene_title: str | None = None):
    """Energy in each mode over tau, and the slow flow's power balance.

    Top: E_z, E_phi of the full motion (when ``trajectory`` holds all four
    series) with E_1 = a1^2/2, E_2 = w^2 a2^2/2 of the slow flow dashed. The
    full-motion energies are those of the state minus the non-resonant forced
    responses (``models.firstorder.forced_response``), the part a1, a2 describe;
    otherwise the forced swing at py (phidot ~ ry py^3 / py^2) would dominate E_phi.
    Bottom: power drawn from the excitation and dissipated, per mode (slow flow).
    """
    w = mod.params.w
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    if trajectory is not None and all(k in trajectory.series for k in ("z", "zdot", "phi", "phidot")):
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
    ax1.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    flow = SlowFlow.from_params(mod.params, mod.coefficients)
    (in1, d1), (in2, d2) = slow_power(flow, w, mod.a1, mod.theta1, mod.a2, mod.theta2)
    ax2.plot(mod.t, in1, color="C3", lw=1.0, label="z: from the excitation")
    ax2.plot(mod.t, -d1, ":", color="C3", lw=1.0, label="z: damping")
    ax2.plot(mod.t, in2, color="C2", lw=1.0, label=r"$\varphi$: from the excitation")
    ax2.plot(mod.t, -d2, ":", color="C2", lw=1.0, label=r"$\varphi$: damping")
    ax2.axhline(0.0, color="0.5", lw=0.5)
    ax2.set_ylabel("power (slow flow)")
    ax2.set_xlabel(r"$\tau$")
    ax2.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, frameon=False)
    for ax in (ax1, ax2):
        ax.grid(True, lw=0.3, alpha=0.6)
    full = trajectory is not None and all(k in trajectory.series for k in ("z", "zdot", "phi", "phidot"))
    ax1.set_title("energy in each mode and exchange with the excitation"
                  + ("" if full else " (slow flow only: --compare adds the full equations)")
                  + (f"\n{scene_title}" if scene_title else ""), fontsize=9)
    fig.tight_layout()
    if path is None:
        return fig
    save(fig, path)
    return None


#: name -> figure (``Model.figures``).
FIGURES = {"steady": plot_steady, "energy": plot_energy}
