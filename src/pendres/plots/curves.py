"""Fold and Hopf curves with their codimension-2 points, alone or over a count map."""

from __future__ import annotations

from . import parameter_label as _label
from . import pyplot, save

_STYLE = {"fold": dict(color="crimson", lw=1.4, ls="-"), "hopf": dict(color="royalblue", lw=1.4, ls="--")}
_MARK = {"cusp": "^", "bogdanov-takens": "s", "zero-hopf": "D", "hopf-hopf": "P", "generalised-hopf": "o"}


def draw(ax, curves, legend: bool = True) -> None:
    """The curves (fold solid, Hopf dashed) and special points (labelled as in AUTO) on ``ax``."""
    seen = set()
    for cv in curves.curves:
        label = cv.kind if cv.kind not in seen else None
        seen.add(cv.kind)
        ax.plot(cv.q[:, 0], cv.q[:, 1], label=label, **_STYLE[cv.kind])
    for p in curves.points:
        label = f"{p.label} {p.kind}" if p.kind not in seen else None
        seen.add(p.kind)
        ax.plot([p.q[0]], [p.q[1]], _MARK[p.kind], color="black", mfc="white", ms=6, label=label)
    ax.set_xlim(curves.box.lo[0], curves.box.hi[0])
    ax.set_ylim(curves.box.lo[1], curves.box.hi[1])
    if legend and seen:
        # below the axes (the x label above it): a legend never covers a curve
        ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.14), fontsize=8, ncol=3, frameon=False)


def plot_curves(curves, path, title: str | None = None) -> None:
    """The curves alone in the box of their two parameters."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.6))
    draw(ax, curves)
    ax.set_xlabel(_label(curves.parameters[0]))
    ax.set_ylabel(_label(curves.parameters[1]))
    if title:
        ax.set_title(title, fontsize=9)
    save(fig, path)
