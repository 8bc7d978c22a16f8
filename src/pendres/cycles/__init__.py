"""Periodic orbits of the slow flow (modulated responses) and their branches.

* :mod:`.collocation` -- one periodic orbit by orthogonal collocation, its Floquet multipliers;
* :mod:`.branch` -- a branch of orbits from a Hopf point, continued in one parameter, with its
  special points (fold, period doubling, torus, homoclinic approach, Hopf);
* :mod:`.field` -- the model's vector field as the callables the two use.

:func:`along_sweep` ties them to a sweep: it refines the sweep's Hopf points (with their first
Lyapunov coefficient) and continues a cycle branch from each one that no earlier branch
reached. :func:`at_point` gives the stable cycles at one parameter point (``steady --cycles``).
"""

from __future__ import annotations

import numpy as np

from .. import folds as _folds
from .. import models as _models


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
        from ..models.base import cartesian
        out.append((c.value, cartesian(polar)))
    return out


def along_sweep(sweep, params, coefficients: str, model=None, **options):
    """Refined Hopf points and the cycle branches born there, along ``sweep``'s parameter.

    Returns ``(hopf_points, branches)``: a tuple of :class:`~pendres.folds.HopfPoint`
    ordered by value, and a tuple of :class:`~.branch.CycleBranch`, each continued
    within the sweep's range. ``options`` go to :func:`.branch.continue_from_hopf`.
    """
    from . import branch as _branch
    from .field import of_scene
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
            from ..continuation import ContinuationError
            if not isinstance(exc, (ContinuationError, np.linalg.LinAlgError)):
                raise
            continue
        branches.append(br)
        reached += [s.value for s in br.special if s.kind == "hopf"]
    return tuple(points), tuple(branches)


