"""Time integration of a slow-flow model given through the model interface.

Used by ``pendres.modulation.modulate_scene`` for models other than the primary one (whose
own compiled integrator lives in ``pendres.modulation``): the model's Cartesian vector field
``rhs(y, flow)`` is integrated by scipy's DOP853 with the scene's tolerances, and the result
is the same :class:`~pendres.modulation.Modulation` record, so plots, files, ``compare`` and
E_j work unchanged.
"""

from __future__ import annotations

import numpy as np


def modulate(model, params, initial, time, coefficients: str = "derived", solver=None,
             max_spacing: float | None = None, subtract_forced: bool = True):
    """Integrate ``model``'s slow flow over ``time`` from the full state ``initial``.

    Returns a :class:`~pendres.modulation.Modulation` sampled at the scene's times thinned to
    a spacing of at most ``max_spacing`` (``modulation.SLOW_SPACING`` by default).
    """
    from scipy.integrate import solve_ivp

    from ..modulation import SLOW_SPACING, Modulation, slow_times
    from ..params import SolverOptions
    solver = solver or SolverOptions()
    fl = model.flow(params, coefficients)
    t = slow_times(time, SLOW_SPACING if max_spacing is None else max_spacing)
    y0 = model.initial_state(params, initial, float(t[0]), subtract_forced=subtract_forced)
    sol = solve_ivp(lambda _t, y: model.rhs(y, fl), (float(t[0]), float(t[-1])), y0,
                    method="DOP853", t_eval=t, rtol=solver.rtol, atol=solver.atol)
    Y = np.full((t.size, y0.size), np.nan)
    Y[: sol.y.shape[1]] = sol.y.T
    status = 0 if sol.status == 0 else (-3 if not np.all(np.isfinite(sol.y)) else -2)
    return Modulation(t=t, cartesian=Y, params=params, coefficients=coefficients, status=status,
                      nfev=int(sol.nfev), nsteps=int(sol.t.size), subtract_forced=subtract_forced)
