"""The exact states of one parameter point: each slow-flow state corrected onto a torus.

:func:`exact_states` seeds the harmonic balance (:mod:`pendres.torus.solve`) with the
first-order motion of every steady state of the slow flow, stable and unstable, and
with the small-amplitude forced response; tori reached from several seeds are listed
once. A seed from which Newton does not converge is tried again shifted by the correction
that took a neighbouring state's seed onto its torus
(:func:`~pendres.torus.solve.converge_near`); one that reaches no torus is kept with its
reason (never as a state).

The result, :class:`ExactStates`, carries its record and text table (used by
:mod:`pendres.records`) and its per-state columns (used by :mod:`pendres.io_hdf5`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .features import features
from .fourier import resample
from .solve import TOL, Problem, TorusError, converge, converge_near, forced_seed, seed_from_slow, _shape3
from ..models import get
from ..records import record, summary
from .stability import floquet

#: Two tori are one when their grid values differ by less than this (after resampling).
SAME = 1e-6


def same_torus(a, b, atol: float = SAME) -> bool:
    """Whether two tori of one frame are the same (max |U_a - U_b| on a common grid)."""
    shape = tuple(max(x, y) for x, y in zip(a.shape, b.shape))
    va, vb = resample(a.values, a.m, shape), resample(b.values, b.m, shape)
    return bool(np.max(np.abs(va - vb)) <= atol * (1.0 + np.max(np.abs(va))))


@dataclass(frozen=True)
class ExactStates:
    """The slow flow's states at one point (``states``) and the exact tori they lead to."""

    states: object              # the slow flow's SteadyStates (one parameter point)
    frame: object               # pendres.torus.pendulum.Frame
    tori: tuple                 # one Torus per exact state
    sources: tuple              # per exact state: the slow-flow state index, -1: forced response
    failures: tuple             # (source index, reason) of the seeds that gave no torus
    model: str
    tol: float
    stability: tuple | None = None   # per exact state, from pendres.torus.stability (None: not computed)

    def rows(self) -> list[dict]:
        """Per exact state its features, the slow-flow state it came from and the
        relative differences of the exact components to the slow flow's a1, a2."""
        st = self.states
        out = []
        for torus, src in zip(self.tori, self.sources):
            row = {"source": int(src), **features(torus, self.frame)}
            if src >= 0:
                for name in ("a1", "a2"):
                    slow = float(getattr(st, name)[src])
                    row[f"slow_{name}"] = slow
                    row[f"difference_{name}"] = ((row[name] - slow) / slow if slow > 0
                                                 else (0.0 if row[name] == 0 else math.inf))
                row["slow_stable"] = bool(st.stable[src])
            if self.stability is not None:
                s = self.stability[len(out)]
                row["stable"] = bool(s.stable)
                row["leading"] = float(s.leading)
                row["exponents"] = [[float(e.real), float(e.imag)] for e in s.exponents]
            out.append(row)
        return out

    def record(self, scene=None, only_stable: bool = False, cycles=None) -> dict:
        """The slow flow's record (``records``) with an ``exact`` list and the seeds that failed."""
        out = record(self.states, scene, only_stable=only_stable, cycles=cycles)
        out["exact"] = {"model": self.model, "tol": self.tol,
                        "base_frequencies": list(self.frame.names),
                        "states": [_state_record(r, self.frame) for r in self.rows()],
                        "failed": [{"source": _source(i), "reason": why} for i, why in self.failures]}
        return out

    def summary(self, scene=None, only_stable: bool = False, cycles=None) -> str:
        return summary(self.states, scene, only_stable=only_stable, cycles=cycles) + "\n" + self.table()

    def table(self) -> str:
        rows = self.rows()
        fr = self.frame
        names = list(fr.named)
        stab = self.stability is not None
        count = int(self.states.count)
        missed = sorted(i for i, _ in self.failures if i >= 0)
        reached = (f"{count - len(missed)} of the {count} slow-flow states reached"
                   + (f"; not found: {', '.join(f'slow {i}' for i in missed)} (reasons below)"
                      if missed else ""))
        lines = [f"exact states of the full equations (13)-(14): {len(rows)} (harmonic balance on the "
                 f"base frequencies {', '.join(fr.names)}, truncation tolerance {self.tol:g}; "
                 f"from every slow-flow state and the forced response; {reached})"]
        head = f"{'from':>8}"
        for n in names:
            head += f" {'z@' + n:>10} {'phi@' + n:>10}"
        head += (f" {'z mean':>10} {'phi mean':>10} {'z min':>9} {'z max':>9} {'phi min':>9} {'phi max':>9}"
                 + (f" {'stable':>7} {'leading':>10}" if stab else "")
                 + f" {'H':>8} {'residual':>9}   vs slow flow (a1, a2)")
        lines.append(head)
        for r in rows:
            src = "forced" if r["source"] < 0 else f"slow {r['source']}"
            line = f"{src:>8}"
            for n in names:
                line += f" {r['z_' + n]:10.5g} {r['phi_' + n]:10.5g}"
            H = f"{r['H1']}" + (f",{r['H2']}" if fr.m == 2 else "")
            line += (f" {r['z_mean']:10.3e} {r['phi_mean']:10.3e} {r['z_min']:9.5f} {r['z_max']:9.5f} "
                     f"{r['phi_min']:9.5f} {r['phi_max']:9.5f}")
            if stab:
                line += f" {'yes' if r['stable'] else 'no':>7} {r['leading']:10.3e}"
            line += f" {H:>8} {r['residual']:9.1e}"
            if r["source"] >= 0:
                line += f"   {_pct(r['difference_a1'])}, {_pct(r['difference_a2'])}"
            lines.append(line)
        for i, why in self.failures:
            lines.append(f"  no exact state from {_source(i)}: {why}")
        return "\n".join(lines)


def _pct(x) -> str:
    return "n/a" if not math.isfinite(x) else f"{100 * x:+.2f} %"


def _source(i) -> str:
    return "the small-amplitude forced response" if i < 0 else f"slow-flow state {i}"


def _state_record(row, fr) -> dict:
    out = {"source": _source(row["source"]), "slow_state": None if row["source"] < 0 else row["source"]}
    if "stable" in row:
        out["stable"] = row["stable"]
        out["leading_exponent"] = row["leading"]
        out["exponents"] = row["exponents"]
    out["amplitudes"] = {n: {"z": row[f"z_{n}"], "phi": row[f"phi_{n}"]} for n in fr.named}
    out["means"] = {"z": row["z_mean"], "phi": row["phi_mean"]}
    out["extrema"] = {k: row[k] for k in ("z_min", "z_max", "phi_min", "phi_max")}
    out["a1"], out["theta1"], out["a2"], out["theta2"] = row["a1"], row["theta1"], row["a2"], row["theta2"]
    out["H"] = [row["H1"]] + ([row["H2"]] if fr.m == 2 else [])
    out["residual"], out["truncation"] = row["residual"], row["truncation"]
    if row["source"] >= 0:
        out["slow_flow"] = {"a1": row["slow_a1"], "a2": row["slow_a2"], "stable": row["slow_stable"]}
        out["difference"] = {"a1": row["difference_a1"], "a2": row["difference_a2"]}
    return out


def exact_states(params, model: str = "primary", states=None, coefficients: str = "derived",
                 tol: float = TOL, stability: bool = True) -> ExactStates:
    """Every exact state reached from the slow flow's states of ``params`` (module doc).

    ``states``: the slow flow's :class:`~pendres.steady.SteadyStates` of this point
    (solved when None); ``stability``: the Floquet exponents of each torus by the Hill
    method (:func:`pendres.torus.stability.floquet`).
    """
    if states is None:
        m = get(model)
        states = m.solve(m.flow(params, coefficients))
    problem = Problem(params, model)
    seeds = [(k, seed_from_slow(problem, states.a1[k], states.theta1[k], states.a2[k],
                                states.theta2[k])) for k in range(int(states.count))]
    seeds.append((-1, forced_seed(problem)))
    tori, sources, failures = [], [], []
    solved, failed = [], []
    for k, seed in seeds:
        try:
            X, info = converge(problem, _shape3(seed.values), tol)
        except TorusError as exc:
            failed.append((k, seed, str(exc)))
            continue
        solved.append((k, seed, problem.torus(X, info)))
    for k, seed, why in failed:      # again, from the corrections of the solved neighbours
        near = sorted((s for s in solved if s[0] >= 0),
                      key=lambda s: abs(float(states.a2[s[0]]) - float(states.a2[k])) if k >= 0 else 0)
        try:
            X, info = converge_near(problem, seed, [(sd, t) for _, sd, t in near], tol)
        except TorusError:
            failures.append((k, why))
            continue
        solved.append((k, seed, problem.torus(X, info)))
    for k, _, torus in sorted(solved, key=lambda s: (s[0] < 0, s[0])):
        if any(same_torus(torus, t) for t in tori):
            continue
        tori.append(torus)
        sources.append(k)
    stab = None
    if stability:
        stab = tuple(floquet(t) for t in tori)
    return ExactStates(states, problem.frame, tuple(tori), tuple(sources), tuple(failures),
                       model, float(tol), stab)
