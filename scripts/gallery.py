"""The gallery: every figure the README's commands draw, for every shipped scene, as small
PNGs in docs/img/gallery/ (and docs/img/gallery.md, which shows them), so that a change
that makes a figure worse shows in review.

    python scripts/gallery.py            # all figures (a few minutes of CPU)
    python scripts/gallery.py fig4 fig5  # only the figures whose name starts so

Each figure is made by the command line listed in FIGURES, run in this process (the
compiled kernels load once) exactly as from the shell, at a lower resolution
(``pendres.plots.DPI``) to keep the files small.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "img" / "gallery"
DPI = 60

#: figure file -> command line (after ``pendres``; the figure's option comes last)
FIGURES = {
    "fig2.png": "simulate configs/fig2.yaml --set time.end=1500 --plot",
    "fig2-compare.png": "modulate configs/fig2.yaml --compare --plot",
    "fig2-energy.png": "modulate configs/fig2.yaml --compare --set time.end=2000 --energy-plot",
    "fig3.png": "steady configs/fig3.yaml --all-roots --plot",
    "fig4.png": "sweep configs/fig4.yaml --cycles --plot",
    "fig4-verify.png": "sweep configs/fig4.yaml --no-cycles --verify --verify-num 7 --plot",
    "fig4-map.png": "map configs/fig4.yaml --x-num 101 --y-num 71 --plot",
    "fig5.png": "sweep configs/fig5.yaml --cycles --plot",
    "fig5-cycle.png": "steady configs/fig5.yaml --set params.sigma2=0.004 --cycles --all-roots --plot",
    "fig5-envelopes.png": "verify configs/fig5.yaml --set params.sigma2=0.004 --starts 2 --plot",
    "fig5-validity.png": ("map sigma2 f2 configs/fig5.yaml --set params.rx=0.0005 --x-from -0.012 "
                          "--x-to 0.004 --x-num 5 --y-from 0.0002 --y-to 0.0006 --y-num 3 --verify --plot"),
    "fig6.png": "sweep configs/fig6.yaml --plot",
    "fig6-c2.png": "steady configs/fig6.yaml --all-roots --set params.c2=0.002 --plot",
    "fig6-map.png": "map configs/fig6.yaml --curves --plot",
    "fig6-curves.png": "curves configs/fig6.yaml --plot",
    "internal12_sweep.png": "sweep configs/internal12_sweep.yaml --plot",
    "internal12_saturation.png": "sweep configs/internal12_saturation.yaml --plot",
    "internal12_exchange.png": "modulate configs/internal12_exchange.yaml --compare --plot",
}


def main(argv) -> int:
    import os

    from click.testing import CliRunner

    import pendres.plots
    from pendres.cli.main import cli
    pendres.plots.DPI = DPI
    OUT.mkdir(parents=True, exist_ok=True)
    os.chdir(ROOT)              # the scenes' paths as the README writes them
    chosen = [n for n in FIGURES if not argv or any(n.startswith(a) for a in argv)]
    failed = 0
    for name in chosen:
        args = shlex.split(FIGURES[name]) + [str(OUT / name), "-q"]
        t0 = time.perf_counter()
        r = CliRunner().invoke(cli, args)
        ok = r.exit_code in (0, 1) and (OUT / name).is_file()   # verify: 1 is a verdict
        failed += not ok
        print(f"{'ok ' if ok else 'FAILED'} {name:28s} {time.perf_counter() - t0:6.1f} s  pendres {FIGURES[name]}",
              file=sys.stderr)
        if not ok:
            print(r.output[-2000:], file=sys.stderr)
    lines = ["# Gallery", "",
             "Every figure of the README's commands, made by `python scripts/gallery.py` "
             "(the command under each).", ""]
    for name, cmd in FIGURES.items():
        if (OUT / name).is_file():
            lines += [f"### {name}", "", f"`pendres {cmd} {name}`", "", f"![{name}](gallery/{name})", ""]
    (OUT.parent / "gallery.md").write_text("\n".join(lines), encoding="utf-8")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
