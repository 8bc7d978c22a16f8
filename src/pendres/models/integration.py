"""Time integration of a slow-flow model given through the model interface.

Used by ``pendres.modulation.modulate_scene`` for models other than the primary one: the
model's compiled kernel ``f(t, y, p, out)`` is integrated by the one Runge-Kutta core
(``integrate.make_stepper``, Dormand-Prince 5(4) as for the primary model) with the scene's
tolerances, and the result is the same :class:`~pendres.modulation.Modulation` record, so
plots, files, ``compare`` and E_j work unchanged.
"""

from __future__ import annotations

import numpy as np


def modulate(model, params, initial, time, coefficients: str = "derived", solver=None,
             max_spacing: float | None = None, subtract_forced: bool = True):
    """Integrate ``model``'s slow flow over ``time`` from the full state ``initial``.

    Returns a :class:`~pendres.modulation.Modulation` sampled at the scene's times thinned to
    a spacing of at most ``max_spacing`` (``modulation.SLOW_SPACING`` by default).
    """
    from .. import integrate as _rk
    from ..modulation import SLOW_METHOD, SLOW_SPACING, Modulation, slow_times
    from ..params import SolverOptions
    solver = solver or SolverOptions()
    fl = model.flow(params, coefficients)
    t = slow_times(time, SLOW_SPACING if max_spacing is None else max_spacing)
    y0 = model.initial_state(params, initial, float(t[0]), subtract_forced=subtract_forced)
    kernel = _rk.make_stepper(model.kernel, len(model.state_names), SLOW_METHOD)
    sol = _rk.solve(kernel, model.parameter_vector(fl), np.asarray(y0, float), t,
                    rtol=float(solver.rtol), atol=float(solver.atol), max_steps=int(solver.max_steps))
    return Modulation(t=t, cartesian=sol.y, params=params, coefficients=coefficients,
                      status=int(sol.status), nfev=int(sol.nfev), nsteps=int(sol.nsteps),
                      subtract_forced=subtract_forced)
