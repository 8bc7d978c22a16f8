"""Periodic orbits of the slow flow (modulated responses) and their branches.

* :mod:`.collocation` -- one periodic orbit by orthogonal collocation, its Floquet multipliers;
* :mod:`.branch` -- a branch of orbits from a Hopf point, continued in one parameter, with its
  special points (fold, period doubling, torus, homoclinic approach, Hopf);
* :mod:`.field` -- the model's vector field as the callables the two use.

:func:`along_sweep` ties them to a sweep: it refines the sweep's Hopf points (with their first
Lyapunov coefficient) and continues a cycle branch from each one that no earlier branch
reached. :func:`.point.at_point` gives the cycles at one parameter point (``steady --cycles``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import folds as _folds
from .. import models as _models
from ..continuation import ContinuationError
from .field import of_scene
from ..models.base import cartesian


def _hopf_guesses(sweep):
    """(value, Cartesian state) near each Hopf stability change of ``sweep``."""
    arrays = sweep.branch_arrays()
    out = []
    for c in sweep.changes:
        if c.kind != "hopf":
            continue
        col = arrays["a1"][:, c.branch]
        ok = np.flatnonzero(np.isfinite(col))
        if ok.size == 0:
            continue
        i = ok[np.argmin(np.abs(sweep.values[ok] - c.value))]
        polar = np.array([arrays["a1"][i, c.branch], arrays["theta1"][i, c.branch],
                          arrays["a2"][i, c.branch], arrays["theta2"][i, c.branch]])
        out.append((c.value, cartesian(polar)))
    return out


def along_sweep(sweep, params, coefficients: str, model=None, **options):
    """Refined Hopf points and the cycle branches born there, along ``sweep``'s parameter.

    Returns ``(hopf_points, branches)``: a tuple of :class:`~pendres.folds.HopfPoint`
    ordered by value, and a tuple of :class:`~.branch.CycleBranch`, each continued
    within the sweep's range. ``options`` go to :func:`.branch.continue_from_hopf`.
    """
    # imported on first use: scipy stays off the start-up path
    from . import branch as _branch
    field = of_scene(params, coefficients, sweep.parameter, model)
    points = []
    for value, y in _hopf_guesses(sweep):
        h = _folds.refine_hopf(field.f, field.J, y, value)
        if h.converged and not any(abs(h.q - p.q) < 1e-9 * max(1.0, abs(h.q)) for p in points):
            points.append(h)
    points.sort(key=lambda h: h.q)
    lo, hi = float(np.min(sweep.values)), float(np.max(sweep.values))
    branches, reached = [], []
    for h in points:
        if any(abs(h.q - r) < 1e-7 * max(1.0, abs(h.q)) for r in reached):
            continue
        try:
            br = _branch.continue_from_hopf(field, h, bounds=(lo, hi), **options)
        except Exception as exc:     # noqa: BLE001 -- one failed branch must not end the sweep
            if not isinstance(exc, (ContinuationError, np.linalg.LinAlgError)):
                raise
            continue
        branches.append(br)
        reached += [s.value for s in br.special if s.kind == "hopf"]
    return tuple(points), tuple(branches)


@dataclass(frozen=True)
class PointCycles:
    """Periodic orbits of the slow flow at one parameter point (``steady --cycles``)."""

    orbits: tuple               # collocation.Orbit
    a_min: np.ndarray           # (k, 2) envelope minima of a1, a2
    a_max: np.ndarray           # (k, 2)
    source: str                 # how they were found


def _pack(field, orbits, source) -> PointCycles:
    # imported on first use: scipy stays off the start-up path
    from . import branch as _branch
    env = [_branch.envelope(field, o) for o in orbits]
    return PointCycles(orbits=tuple(orbits), a_min=np.array([e[0] for e in env]).reshape(-1, 2),
                       a_max=np.array([e[1] for e in env]).reshape(-1, 2), source=source)


def _by_integration(scene, model, starts: int) -> PointCycles:
    """Long slow-flow runs from a few starts; a run that keeps moving seeds a cycle.

    The runs are the one slow-flow integration (:func:`pendres.models.integration.integrate`,
    the compiled Dormand-Prince 5(4) core at rtol 1e-9, atol 1e-12), sampled on the second
    half of each run (to find the period from upward crossings), and one period from the
    last crossing sampled at the mesh's nodes (rtol 1e-10) is the guess of the collocation
    solve: the runs only seed Newton, whose converged orbit does not depend on them."""
    # imported on first use: scipy stays off the start-up path
    from . import collocation as col
    from ..models.integration import integrate
    name = model.parameters[0]
    field = of_scene(scene.params, scene.coefficients, name, model)
    q = float(getattr(scene.params, name))
    flow = model.flow(scene.params, scene.coefficients)
    states = model.solve(flow)
    y_eq = np.asarray(states.cartesian)
    y_eq = y_eq[np.all(np.isfinite(y_eq), axis=-1)]
    J0 = model.jacobian(y_eq, flow) if y_eq.size else np.zeros((0, 4, 4))
    rate = max(float(np.max(np.abs(J0))) if J0.size else 0.0, 1e-3)
    t_end = 400.0 / rate
    scale = max(float(np.max(np.abs(y_eq))) if y_eq.size else 0.1, 0.05)
    seeds = [y + 0.05 * scale * np.eye(y.size)[0] for y, st in zip(y_eq, np.asarray(states.stable)[:len(y_eq)])
             if not st]
    ring = np.linspace(0, 2 * np.pi, max(starts - len(seeds), 1), endpoint=False)
    seeds += [scale * np.array([np.cos(a), np.sin(a), np.sin(a), np.cos(a)]) for a in ring]
    found = []
    t = np.linspace(0.5 * t_end, t_end, 20001)
    for y0 in seeds[:max(starts, 1)]:
        sol = integrate(model, flow, y0, np.concatenate([[0.0], t]), rtol=1e-9, atol=1e-12)
        Y = sol.y[1:].T
        if not np.all(np.isfinite(Y)):
            continue                                  # the run failed: no seed
        y_end = Y[:, -1]
        if y_eq.size and np.min(np.linalg.norm(y_eq - y_end, axis=1)) < 1e-6 * scale:
            continue                                  # settled on a steady state
        u = Y[0] - Y[0].mean()
        up = np.flatnonzero((u[:-1] < 0) & (u[1:] >= 0))
        if up.size < 3:
            continue
        T = float(np.median(np.diff(t[up])))
        k = int(np.argmax(np.ptp(Y, axis=1)))
        mesh = col.Mesh.uniform(24, 4)
        # one period from the last whole crossing, sampled at the mesh's nodes: Newton's guess
        guess = integrate(model, flow, Y[:, up[-2]], T * mesh.times(), rtol=1e-10, atol=1e-12).y
        if not np.all(np.isfinite(guess)):
            continue
        try:
            o = col.solve(field.f, field.J, guess, T, q, mesh, k)
        except np.linalg.LinAlgError:
            continue
        from . import branch as _branch
        if o.converged and not any(_branch._same_orbit(o, p) for p in found):
            found.append(o)
    return _pack(field, found, "slow-flow runs from a few starts")
