"""The same question asked of the asymptotic answer and of the full equations.

    python scripts/bench_answers.py        # writes the "answers" section of docs/benchmarks.md

Question: the amplitudes a1, a2 of every stable steady state of the Fig. 3-5 scenes
(Fig. 3: its point; Figs. 4 and 5: three points of their sweeps). Asked of the slow flow
(44)-(47): ``model.solve`` (every steady state with its stability). Asked of the full
equations (13)-(14): a run started on the first-order solution of that state
(``model.reconstruct``), integrated until it settles and demodulated
(``pendres.attractor.measure``). Reported: the wall time of each (the steady solve is the
baseline, timed in the same run: the ratio is what the full answer costs more) and the
relative difference of the amplitudes, i.e. the error of the first-order answer.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import benchlib  # noqa: E402

from pendres import models  # noqa: E402
from pendres.attractor import measure  # noqa: E402
from pendres.config import load_scene  # noqa: E402

ROOT = HERE.parent
#: (scene, swept parameter or None, values)
POINTS = [("fig3", None, (None,)),
          ("fig4", "sigma1", (0.0, 0.06, 0.1)),
          ("fig5", "sigma2", (-0.05, -0.02, 0.02))]


def _num(x, fmt):
    return format(x, fmt) if np.isfinite(x) else "—"


def _pct(x):
    return f"{100 * x:.2f} %" if np.isfinite(x) else "—"


def rows():
    for name, parameter, values in POINTS:
        sc = load_scene(ROOT / "configs" / f"{name}.yaml")
        model = models.get(sc.model)
        for v in values:
            params = sc.params if parameter is None else sc.params.replace(**{parameter: v})
            flow = model.flow(params, sc.coefficients)
            model.solve(flow)                                   # warm
            t_steady = benchlib.best_of(lambda: model.solve(flow), 5)
            st = model.solve(flow)
            for k in range(int(st.count)):
                if not st.stable[k]:
                    continue
                y0 = np.array(model.reconstruct(params, st.cartesian[k], 0.0))
                t0 = time.perf_counter()
                att = measure(params, y0, solver=sc.solver)
                t_full = time.perf_counter() - t0
                a1, a2 = float(st.a1[k]), float(st.a2[k])
                d1 = abs(att.a1 - a1) / a1 if a1 > 0 else float("nan")
                d2 = abs(att.a2 - a2) / a2 if a2 > 0 else float("nan")
                where = name if parameter is None else f"{name}, {parameter} = {v:g}"
                if att.kind == "modulated":   # the envelope's range over the last cycle
                    f1 = f"{att.a1_min:.5f}-{att.a1_max:.5f}"
                    f2 = f"{att.a2_min:.5f}-{att.a2_max:.5f}"
                else:
                    f1, f2 = _num(att.a1, ".5f"), _num(att.a2, ".5f")
                yield (where, a1, a2, att.kind, f1, f2, _pct(d1), _pct(d2), t_steady, t_full,
                       att.t_end)


def main():
    list(rows())   # warm every compiled kernel once (numba cache), then measure
    lines = []
    for (where, a1, a2, kind, f1, f2, d1, d2, ts, tf, tend) in rows():
        lines.append(f"| {where} | {a1:.5f} | {a2:.5f} | {kind} | {f1} | {f2} | "
                     f"{d1} | {d2} | {1e3 * ts:.2f} ms | {tf:.2f} s | "
                     f"{tf / ts:,.0f} | {tend:.0f} |")
    body = (
        "## answers: slow flow against full equations (`python scripts/bench_answers.py`)\n\n"
        "Stable steady amplitudes from `steady` (the slow flow (44)-(47)) against runs of the full "
        "equations (13)-(14) started on each state's first-order solution and integrated until "
        "settled (`pendres.attractor.measure`, default settling criterion, the scene's solver "
        "tolerances). Difference = |full - slow| / slow. Ratio = full-ODE time / steady time (the "
        "steady solve of all states of the point is the baseline, best of 5, same run). "
        "`t settled` is the integrated time. A modulated run gives the envelope's range over its "
        "last cycle; unsettled means no criterion was met before the time cap. The largest "
        "differences are on the states with a2 of about 1-1.4 rad, where the first-order "
        "expansion (small a2) is least accurate.\n\n"
        "| point | a1 slow | a2 slow | full ODE | a1 full | a2 full | diff a1 | diff a2 | "
        "steady | full ODE | ratio | t settled |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n" + "\n".join(lines))
    benchlib.write_section("answers", body)


if __name__ == "__main__":
    main()
