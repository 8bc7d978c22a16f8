"""Figs. 4-6: amplitudes a1 and a2 against the swept parameter (stable branches solid,
unstable dashed, folds, branch points and Hopf points marked; cycle branches as the band between the
min and max amplitude over the orbit, special points marked), families overlaid, and the
two-parameter maps of the number of steady and stable states."""

from __future__ import annotations

import numpy as np

from . import parameter_label as _label
from . import pyplot, save
from ..models import get
from .curves import draw
from ..sweeps import Family


def _runs(stable: np.ndarray):
    """(start, stop_inclusive, stable) runs; consecutive runs share their boundary point."""
    if stable.size == 0:
        return []
    edges = np.flatnonzero(stable[1:] != stable[:-1]) + 1
    starts = np.concatenate([[0], edges])
    stops = np.concatenate([edges, [stable.size - 1]])
    return [(int(a), int(b), bool(stable[a])) for a, b in zip(starts, stops)]


#: Drawing order: cycle bands under the branches, cycle markers above them, folds and Hopf
#: points on top (a Hopf point is where a cycle branch starts: its marker must stay visible).
Z_BAND, Z_BRANCH, Z_CYCLE_MARK, Z_FOLD, Z_HOPF = 1, 2, 3, 4, 5


def _draw_sweep(axes, s, color, label=None):
    for v, a1, a2, st in s.polylines():
        for a, b, stable in _runs(st.astype(bool)):
            for ax, amp in zip(axes, (a1, a2)):
                # unstable: dashes with white gaps, so that two unstable branches drawn
                # nearly on top of each other still read as dashed, not as one solid line
                ax.plot(v[a:b + 1], amp[a:b + 1], color=color, lw=1.4 if stable else 1.0,
                        ls="-" if stable else (0, (4, 3)), gapcolor=None if stable else "white",
                        label=label, zorder=Z_BRANCH)
            label = None
    if s.folds:
        fv = [f.value for f in s.folds]
        for ax, name in zip(axes, ("a1", "a2")):
            ax.plot(fv, [getattr(f, name) for f in s.folds], "o", mfc="white", mec=color, ms=5,
                    zorder=Z_FOLD)
    if s.branch_points:     # AUTO's BP, where a branch leaves its parent
        for ax, name in zip(axes, ("a1", "a2")):
            ax.plot([b.value for b in s.branch_points], [getattr(b, name) for b in s.branch_points],
                    "v", mfc="white", mec=color, ms=6, zorder=Z_FOLD)
    hopf = [c for c in s.changes if c.kind == "hopf"]
    if hopf:
        for ax, name in zip(axes, ("a1", "a2")):
            ax.plot([c.value for c in hopf], [getattr(c, name) for c in hopf], "^", color=color, ms=6,
                    mec="white", mew=0.6, zorder=Z_HOPF)


#: Marker of each special point of a cycle branch (AUTO's LP, PD, TR; Hopf as on the branches).
_CYCLE_MARKERS = {"fold": "s", "period-doubling": "D", "torus": "P", "homoclinic": "X", "hopf": "^"}


def _draw_cycles(axes, s, color):
    """Each cycle branch as its envelope: min and max of a1 and a2 over the orbit, lines
    stable solid / unstable dashed, the band between them shaded; special points marked."""
    for br in s.cycles or ():
        st = np.asarray(br.stable, bool)
        for k, ax in enumerate(axes):
            lo, hi = br.a_min[:, k], br.a_max[:, k]
            ax.fill_between(br.values, lo, hi, color="tab:orange", alpha=0.12, lw=0, zorder=Z_BAND)
            for a, b, stable in _runs(st):
                for edge in (lo, hi):
                    ax.plot(br.values[a:b + 1], edge[a:b + 1], color="tab:orange",
                            lw=1.3 if stable else 0.9, ls="-" if stable else (0, (4, 3)),
                            gapcolor=None if stable else "white", zorder=Z_BRANCH)
            for sp in br.special:
                if sp.kind == "hopf":
                    continue
                m = _CYCLE_MARKERS[sp.kind]
                ax.plot([sp.value, sp.value], [sp.a_min[k], sp.a_max[k]], m, color="tab:orange",
                        mec=color, ms=4, ls="", zorder=Z_CYCLE_MARK)


def plot_response(result, path, title: str | None = None, overlay=None) -> None:
    """a1 (top) and a2 (bottom) against the swept parameter, for a Sweep or a Family.

    ``overlay(axes)`` draws more on the two axes (labelled artists join the legend)."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7.0, 7.0), sharex=True)
    sweeps = result.sweeps if isinstance(result, Family) else (result,)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, s in enumerate(sweeps):
        label = ", ".join(f"{_label(k)} = {v:g}" for k, v in s.fixed.items()) or None
        _draw_cycles(axes, s, "black" if len(sweeps) == 1 else colors[j % len(colors)])
        _draw_sweep(axes, s, "black" if len(sweeps) == 1 else colors[j % len(colors)], label)
    p = sweeps[0].parameter
    axes[0].set_ylabel("$a_1$ (z)")
    axes[1].set_ylabel(r"$a_2$ ($\varphi$)")
    axes[1].set_xlabel(_label(p))
    if overlay is not None:
        overlay(axes)
    from matplotlib.lines import Line2D
    keys = [Line2D([], [], color="gray", ls="-", label="stable"),
            Line2D([], [], color="gray", ls=(0, (4, 3)), label="unstable"),
            Line2D([], [], color="gray", ls="", marker="o", mfc="white", label="fold"),
            Line2D([], [], color="gray", ls="", marker="^", label="Hopf")]
    if any(s.branch_points for s in sweeps):
        keys.append(Line2D([], [], color="gray", ls="", marker="v", mfc="white", label="branch point"))
    if any(s.cycles for s in sweeps):
        keys.append(Line2D([], [], color="tab:orange", ls="-", label="cycle: min/max amplitude"))
        kinds = {sp.kind for s in sweeps for br in s.cycles for sp in br.special} - {"hopf"}
        keys += [Line2D([], [], color="tab:orange", mec="black", ls="", marker=_CYCLE_MARKERS[k],
                        label=f"cycle {k}") for k in ("fold", "period-doubling", "torus", "homoclinic")
                 if k in kinds]
    handles, labels = axes[0].get_legend_handles_labels()
    # outside the axes: a legend never covers data
    axes[0].legend(handles=handles + keys, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                   frameon=False)
    valid = get(sweeps[0].model).valid_max
    for ax, bound in zip(axes, (valid["a1"], valid["a2"])):
        ax.set_ylim(bottom=0)
        if bound < ax.get_ylim()[1]:   # the amplitude up to which the slow flow is trusted
            ax.axhline(bound, color="gray", lw=0.8, ls=":")
            ax.annotate("validity bound", (1.0, bound), xycoords=("axes fraction", "data"),
                        ha="right", va="bottom", fontsize=7, color="gray")
        ax.grid(alpha=0.3)
    if title:
        axes[0].set_title(title, fontsize=9)
    save(fig, path)


def plot_count_map(m, path, title: str | None = None, curves=None) -> None:
    """Number of steady states (left) and of stable ones (right) over the grid; the
    boundaries where the numbers change (fold curves) are drawn as black lines, and the
    continued fold and Hopf curves (:mod:`pendres.curves`) over them when given."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.6), sharey=True)
    top = int(max(m.count.max(), 1))
    cmap = plt.get_cmap("viridis", top + 1)
    for ax, data, name in zip(axes, (m.count, m.stable), ("steady states", "stable steady states")):
        mesh = ax.pcolormesh(m.x_values, m.y_values, data, cmap=cmap, vmin=-0.5, vmax=top + 0.5,
                             shading="nearest")
        values = np.unique(data)
        if values.size > 1 and min(data.shape) > 1:   # one line between neighbouring numbers
            ax.contour(m.x_values, m.y_values, data, levels=0.5 * (values[1:] + values[:-1]),
                       colors="black", linewidths=0.6)
        fig.colorbar(mesh, ax=ax, ticks=range(top + 1), label=f"number of {name}")
        if curves is not None:
            draw(ax, curves, legend=ax is axes[0])
        ax.set_xlabel(_label(m.x))
    axes[0].set_ylabel(_label(m.y))
    if title:
        fig.suptitle(title, fontsize=9)
    save(fig, path)


#: Style of the exact branches (full equations), distinct from the slow flow's black lines.
EXACT_COLOR = "tab:red"


def exact_overlay(exact, previous=None):
    """``overlay(axes)`` drawing the exact branches (:class:`pendres.torus.ExactBranches`):
    a1, a2 (the components the slow flow's amplitudes describe) in red, stable solid and
    unstable dotted when their stability is known, else one thin solid style; their folds
    as open red squares. ``previous``: an overlay drawn first (e.g. --verify's)."""
    def draw(axes):
        if previous is not None:
            previous(axes)
        seen = set()
        for b in exact.branches:
            tab = b.table(exact.frame)
            runs = ([(0, len(b) - 1, None)] if b.stable is None
                    else _runs(np.asarray(b.stable, bool)))
            for a, c, stable in runs:
                name = ("exact (stability not computed)" if stable is None
                        else "exact: stable" if stable else "exact: unstable")
                for ax, key in zip(axes, ("a1", "a2")):
                    ax.plot(b.values[a:c + 1], tab[key][a:c + 1], color=EXACT_COLOR,
                            lw=1.0 if stable is False else 1.5,
                            ls=(0, (1.5, 1.5)) if stable is False else "-",
                            label=None if name in seen or ax is not axes[0] else name)
                seen.add(name)
            if b.folds:
                # imported on first use: scipy stays off the start-up path
                from ..torus.features import features
                ft = [features(f.torus, exact.frame) for f in b.folds]
                for ax, key in zip(axes, ("a1", "a2")):
                    ax.plot([f.value for f in b.folds], [t[key] for t in ft], "s", mfc="white",
                            mec=EXACT_COLOR, ms=5, ls="",
                            label=None if "fold" in seen or ax is not axes[0] else "exact: fold")
                seen.add("fold")
            for marker, name, kinds in (("^", "exact: torus / doubling bifurcation",
                                         ("torus", "period-doubling")),
                                        ("D", "exact: branch point", ("branch-point",))):
                pts = [c for c in b.changes if c.kind in kinds]
                if not pts:
                    continue
                for ax, key in zip(axes, ("a1", "a2")):
                    ys = [np.interp(c.value, sorted(b.values[c.index:c.index + 2]),
                                    tab[key][c.index:c.index + 2] if b.values[c.index] <= b.values[c.index + 1]
                                    else tab[key][c.index:c.index + 2][::-1]) for c in pts]
                    ax.plot([c.value for c in pts], ys, marker, color=EXACT_COLOR, ms=5, ls="",
                            label=None if name in seen or ax is not axes[0] else name)
                seen.add(name)
    return draw
