"""The one time integration of a slow flow, for every model.

The model's compiled kernel ``f(t, y, p, out)`` (:attr:`~pendres.models.base.Model.kernel`)
is integrated by the one Runge-Kutta core (``integrate.make_stepper``) with the
Dormand-Prince 5(4) pair and its 4th-order dense output (the tables of Dormand & Prince
1980 / Shampine 1986, the same as scipy's ``RK45``). The state moves on the slow time
scale, so steps are of order one and a whole run of fig2.yaml (t in [0, 5000]) costs a
few milliseconds. ``pendres.modulation`` (the ``modulate`` command), ``verify`` (the slow
answer of a validity map) and the tests integrate through :func:`integrate`.
"""

from __future__ import annotations

import numpy as np

from .. import integrate as _rk

#: The Runge-Kutta method of the slow flows (a key of ``tableaus.TABLEAUS``).
SLOW_METHOD = "dopri5"


def integrate(model, flow, y0, t, rtol: float = 1e-9, atol: float = 1e-12,
              max_steps: int = 50_000_000) -> _rk.Solution:
    """Integrate ``model``'s slow flow ``flow`` (one parameter point) from ``y0`` (n,) at
    ``t[0]``, sampled at the increasing times ``t`` (m,).

    Returns an ``integrate.Solution``: ``y`` (m, n), NaN after the last reached time on
    failure, ``status`` a :class:`~pendres.status.Status`.
    """
    t = np.ascontiguousarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
        raise ValueError("t must be an increasing 1-D array of at least two times")
    kernel = _rk.make_stepper(model.kernel, len(model.state_names), SLOW_METHOD)
    return _rk.solve(kernel, model.parameter_vector(flow), np.asarray(y0, float), t,
                     rtol=float(rtol), atol=float(atol), max_steps=int(max_steps))
