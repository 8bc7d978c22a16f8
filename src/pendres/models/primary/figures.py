"""Fig. 3: the curves (48) (dashed) and (49) (solid) in the (a1, a2) plane with
their intersections, the steady states, filled when stable and open when not."""

from __future__ import annotations

import numpy as np

from ...plots import pyplot, save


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


def plot_steady(flow, states, path, title: str | None = None, n: int = 600) -> None:
    """Draw Fig. 3 for one parameter point (``flow`` scalar, ``states`` of that point)."""
    plt = pyplot()
    a1 = np.linspace(0.0, _extent(flow, states, 1), n)
    a2 = np.linspace(0.0, _extent(flow, states, 2), n)
    A1, A2, f48, f49 = implicit_curves(flow, a1, a2)
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.contour(A1, A2, f48, levels=[0.0], colors="k", linestyles="dashed", linewidths=1.0)
    ax.contour(A1, A2, f49, levels=[0.0], colors="k", linestyles="solid", linewidths=1.0)
    found = np.isfinite(states.a2)
    st = found & states.stable
    un = found & ~states.stable
    ax.plot(states.a1[st], states.a2[st], "o", color="k", ms=7, label="stable")
    ax.plot(states.a1[un], states.a2[un], "o", mfc="white", mec="k", ms=7, label="unstable")
    from .steady import VALID_A1_MAX, VALID_A2_MAX
    if a2[-1] > VALID_A2_MAX:
        ax.axhline(VALID_A2_MAX, color="0.6", ls=":", lw=1.0, label="validity bound")
    if a1[-1] > VALID_A1_MAX:
        ax.axvline(VALID_A1_MAX, color="0.6", ls=":", lw=1.0,
                   label=None if a2[-1] > VALID_A2_MAX else "validity bound")
    ax.plot([], [], "k--", lw=1.0, label="(48)")
    ax.plot([], [], "k-", lw=1.0, label="(49)")
    ax.set_xlabel("$a_1$ (z)")
    ax.set_ylabel(r"$a_2$ ($\varphi$)")
    ax.set_xlim(a1[0], a1[-1])
    ax.set_ylim(a2[0], a2[-1])
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title, fontsize=9)
    save(fig, path)
