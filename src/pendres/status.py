"""How an integration ended: one status table for every integrator result.

Every result (``Trajectory.stats``, ``Modulation``, :class:`~pendres.integrate.Solution`)
and every output file carries ``status`` (the integer of :class:`Status`) and
``message`` (the text made by :func:`describe`, which starts from
:data:`MESSAGES` and adds where it happened). Negative values are failures,
as in scipy's ``solve_ivp`` (``MESSAGES``) and diffrax's ``RESULTS``. The
integers are those the full-ODE integrator has always written; the slow flow
used others before (-1 max steps, -2 step too small, -3 non-finite) and now
uses these.
"""

from __future__ import annotations

import math
from enum import IntEnum


class Status(IntEnum):
    """The end of a run of the Runge-Kutta core (``integrate.py``)."""

    SUCCESS = 0          #: t_end reached
    PAUSED = 1           #: a chunk finished; call again to continue (never in a file)
    DOMAIN = -1          #: the state left the domain of the equations (full ODE: 1 + z <= 0)
    NONFINITE = -2       #: non-finite values that no step size could avoid
    MAX_STEPS = -3       #: solver.max_steps accepted steps taken
    STEP_TOO_SMALL = -4  #: the step size fell below the floating-point resolution of t


#: One line per status: the README's table and the start of every message.
MESSAGES = {
    Status.SUCCESS: "reached t_end",
    Status.PAUSED: "running",
    Status.DOMAIN: "the spring length 1 + z reached <= 0",
    Status.NONFINITE: "non-finite values appeared",
    Status.MAX_STEPS: "max_steps steps taken",
    Status.STEP_TOO_SMALL: "the step size fell below the resolution of t",
}

# what is added to MESSAGES[s]: where and why (fields of describe())
_WHERE = {
    Status.SUCCESS: " = {t_end:g}",
    Status.PAUSED: " (t = {t:.6g})",
    Status.DOMAIN: (" in the step from t = {t:.10g} to t = {t_bad:.10g}; the equations "
                    "(13)-(14) are singular there"),
    Status.NONFINITE: " after t = {t_bad:.10g}",
    Status.MAX_STEPS: "; stopped at t = {t:.10g}",
    Status.STEP_TOO_SMALL: " at t = {t_bad:.10g}",
}


def describe(status, *, t: float = math.nan, t_bad: float = math.nan, t_end: float = math.nan,
             max_steps: int | None = None, note: str = "") -> str:
    """The message of a result: ``MESSAGES[status]``, where it happened, and ``note``.

    ``t`` the time reached, ``t_bad`` the end of the failed step, ``t_end`` the
    end asked for, ``max_steps`` the step budget; ``note`` is appended as it is.
    """
    try:
        s = Status(int(status))
    except ValueError:
        return f"unknown status {status}"
    head = MESSAGES[s]
    if s is Status.MAX_STEPS and max_steps is not None:
        head = f"max_steps = {max_steps} steps taken"
    return head + _WHERE[s].format(t=t, t_bad=t_bad, t_end=t_end) + note
