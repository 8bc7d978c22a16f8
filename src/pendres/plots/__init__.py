"""Figures. The only package that imports matplotlib, and only when a plot is asked for.

Each module draws one kind of figure from a result object; :func:`save` writes
it atomically in the format the file name asks for.
"""

from __future__ import annotations

from pathlib import Path

from ..files import atomic_path


_LABELS = {"sigma1": r"$\sigma_1$", "sigma2": r"$\sigma_2$", "c1": "$c_1$", "c2": "$c_2$",
           "w": "$w$", "rx": "$r_x$", "f2": "$f_2$", "px": "$p_x$", "p2": "$p_2$"}


def parameter_label(name: str) -> str:
    """The axis label of a scene parameter (TeX for the paper's symbols)."""
    return _LABELS.get(name, name)


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


#: Resolution of raster figures (dots per inch); scripts/gallery.py lowers it for small PNGs.
DPI = 150


def save(fig, path) -> None:
    """Save ``fig`` to ``path`` (.png, .pdf, .svg) atomically (:func:`pendres.files.atomic_path`),
    then close it."""
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=DPI, bbox_inches="tight", format=Path(path).suffix.lstrip(".").lower())
    finally:
        pyplot().close(fig)
