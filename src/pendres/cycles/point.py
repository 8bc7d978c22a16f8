"""The periodic orbits of the slow flow at one parameter point of a scene (``steady --cycles``).

Apart from :mod:`pendres.cycles` because it runs a sweep (:mod:`pendres.sweeps`), which in
turn continues cycle branches along its parameter with :func:`pendres.cycles.along_sweep`.
"""

from __future__ import annotations

import numpy as np

from .. import models as _models
from .. import sweeps
from . import PointCycles, _by_integration, _pack, along_sweep
from . import branch as _branch
from .field import of_scene


def at_point(scene, *, starts: int = 6, sweep_num: int = 301) -> PointCycles:
    """The cycles at the scene's parameters.

    When the scene has a ``sweep`` section whose range holds the scene's value of
    that parameter, the cycle branches along it are continued and every orbit of a
    branch at that value is solved for (stable and unstable). Otherwise (or when no
    branch passes there) the slow flow is integrated from ``starts`` points -- the
    unstable steady states, perturbed, and points on a ring of amplitudes -- and
    every run that does not settle on a steady state seeds a collocation solve.
    """
    model = _models.get(scene.model_ref)
    ax = scene.sweep
    if ax is not None and ax.parameter in model.parameters:
        value = float(getattr(scene.params, ax.parameter))
        lo, hi = sorted((ax.start, ax.stop))
        if lo <= value <= hi:
            values = np.linspace(ax.start, ax.stop, min(ax.num, sweep_num))
            s = sweeps.sweep(scene.params, scene.coefficients, ax.parameter, values, model=model)
            _, branches = along_sweep(s, scene.params, scene.coefficients, model, keep_orbits=True)
            field = of_scene(scene.params, scene.coefficients, ax.parameter, model)
            found = []
            for br in branches:
                for o in _branch.cycles_at(field, br, value):
                    if not any(_branch._same_orbit(o, p) for p in found):
                        found.append(o)
            if found:
                return _pack(field, found, f"cycle branches along {ax.parameter}")
    return _by_integration(scene, model, starts)
