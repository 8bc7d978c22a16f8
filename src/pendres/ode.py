"""The full equations of motion (13)-(14) of the paper, exact trigonometry.

State ``y = (z, zdot, phi, phidot)``, shape ``(4,)``; dimensionless time ``t``
(the paper's tau). Eq. (13) gives z'' directly; eq. (14) is divided by the
squared spring length ``(1 + z)**2`` to give phi''::

    z''   = f1 cos(p1 t) - c1 z' + (1+z) phi'^2 - z - w^2 (1 - cos phi)
            + rx px^2 cos(px t) cos phi + ry py^2 sin(py t) sin phi            (13)
    phi'' = [f2 cos(p2 t) - (c2 + 2 (1+z) z') phi' - w^2 (1+z) sin phi
             + ry py^2 (1+z) sin(py t) cos phi
             - rx px^2 (1+z) cos(px t) sin phi] / (1+z)^2                      (14)

No Taylor expansion is made (that is the slow flow's business). The equations
are singular where the spring length ``1 + z`` vanishes; the integrator stops
there.

Parameters travel as one float array ``p`` of shape ``(11,)`` in the order of
:data:`PARAM_ORDER`. A term whose amplitude is zero (rx, ry, f1, f2, c1, c2) is
skipped at run time: its trigonometric call is never made, and the sums are the
same, operation for operation, as without the term. One compiled right-hand side
(:func:`rhs_kernel`, integrated by the Runge-Kutta core in ``integrate.py``) so
serves every scene: one kernel per method to compile and cache, shared by every
command. (The branches are taken the same way at every step and cost less than
the timing noise next to the four sines and cosines; compiling one specialisation
per combination of present terms cost a compile of several seconds per scene
with another set of terms.) The full ODE's driver of that core, :class:`Integrator`
(kernels from :func:`get_kernel`), is the last section here.
"""

from __future__ import annotations

import math

import numpy as np

from .integrate import METHOD_IDS, ST_Y, STEP_TOO_SMALL, Stepper, make_stepper
from .jit import njit

#: Order of the parameter array ``p`` used by every kernel.
PARAM_ORDER = ("w", "c1", "c2", "f1", "p1", "f2", "p2", "rx", "px", "ry", "py")
#: The terms skipped when their amplitude is zero.
TERMS = ("rx", "ry", "f1", "f2", "c1", "c2")

W, C1, C2, F1, P1, F2, P2, RX, PX, RY, PY = range(11)


def param_array(params) -> np.ndarray:
    """``Params`` -> float array of shape (11,) in :data:`PARAM_ORDER`."""
    return np.array([float(getattr(params, name)) for name in PARAM_ORDER])


@njit(cache=True, inline="always")
def accel(t, y, p, out, with_rx, with_f2):
    """Write dy/dt of eqs. (13)-(14) into ``out`` (shape (4,)).

    ``t`` float, ``y`` (4,), ``p`` (11,) in PARAM_ORDER. Terms with a zero
    amplitude are skipped; ``with_rx`` / ``with_f2`` False leave out the support
    motion rx / the moment f2 whatever their amplitude (the ramped kernels of
    ``ode_sweep`` put their own). Returns nothing; ``out`` may not alias ``y``.
    """
    z = y[0]
    zd = y[1]
    phi = y[2]
    phid = y[3]
    w2 = p[W] * p[W]
    # half-angle forms: two trigonometric calls, and 1 - cos(phi) = 2 sin^2(phi/2)
    # without cancellation for small phi
    sh = math.sin(0.5 * phi)
    ch = math.cos(0.5 * phi)
    one_minus_c = 2.0 * sh * sh
    s = 2.0 * sh * ch
    c = 1.0 - one_minus_c
    length = 1.0 + z
    zdd = length * phid * phid - z - w2 * one_minus_c
    # phi'' * (1+z): the terms of (14) that carry one factor (1+z)
    pl = -2.0 * zd * phid - w2 * s
    # phi'' * (1+z)^2: the terms of (14) without that factor
    pl2 = 0.0
    if with_rx and p[RX] != 0.0:
        ax = p[RX] * p[PX] * p[PX] * math.cos(p[PX] * t)
        zdd += ax * c
        pl -= ax * s
    if p[RY] != 0.0:
        ay = p[RY] * p[PY] * p[PY] * math.sin(p[PY] * t)
        zdd += ay * s
        pl += ay * c
    if p[F1] != 0.0:
        zdd += p[F1] * math.cos(p[P1] * t)
    if p[C1] != 0.0:
        zdd -= p[C1] * zd
    if with_f2 and p[F2] != 0.0:
        pl2 += p[F2] * math.cos(p[P2] * t)
    if p[C2] != 0.0:
        pl2 -= p[C2] * phid
    out[0] = zd
    out[1] = zdd
    out[2] = phid
    out[3] = (pl + pl2 / length) / length


@njit(cache=True, inline="always")
def inside(y):
    """The domain of eqs. (13)-(14): a positive spring length 1 + z (``y`` (4,))."""
    return 1.0 + y[0] > 0.0


@njit(cache=True)
def rhs_kernel(t, y, p, out):
    """The compiled right-hand side ``rhs(t, y, p, out)`` of eqs. (13)-(14) that the
    Runge-Kutta core integrates: ``y``, ``out`` (4,), ``p`` (11,) in PARAM_ORDER.

    Not inlined into the integrator's kernels: compiled once and called (see
    ``integrate``'s module doc: inlined at each of its five call sites it was a fifth to a
    third of the kernel's compile, for a warm integration about 3 % faster)."""
    accel(t, y, p, out, True, True)


def rhs(t, y, params) -> np.ndarray:
    """dy/dt of eqs. (13)-(14) at one point (plain-Python convenience).

    ``params`` is a ``Params``; ``y`` has shape (4,); returns shape (4,).
    """
    out = np.empty(4)
    rhs_kernel(float(t), np.asarray(y, dtype=float), param_array(params), out)
    return out


@njit(cache=True, inline="always")
def jacobian_at(y, ax, ay, g2, p, out):
    """d(dy/dt)/dy of eqs. (13)-(14) into ``out`` (shape (4, 4)).

    ``y`` (4,) the state; the excitations enter through their values at that
    time: ``ax = rx px^2 cos(px t)``, ``ay = ry py^2 sin(py t)``,
    ``g2 = f2 cos(p2 t)`` (f1 cos(p1 t) does not depend on the state); ``p``
    (11,) in PARAM_ORDER for w, c1, c2. Rows are those of :func:`accel`:
    (z', z'', phi', phi'').
    """
    z = y[0]
    zd = y[1]
    phi = y[2]
    phid = y[3]
    w2 = p[W] * p[W]
    s = math.sin(phi)
    c = math.cos(phi)
    length = 1.0 + z
    inv = 1.0 / length
    # phi'' = pl / L + pl2 / L^2 with pl free of z (see accel)
    pl = -2.0 * zd * phid - w2 * s - ax * s + ay * c
    pl2 = g2 - p[C2] * phid
    for i in range(4):
        for j in range(4):
            out[i, j] = 0.0
    out[0, 1] = 1.0
    out[1, 0] = phid * phid - 1.0
    out[1, 1] = -p[C1]
    out[1, 2] = -(w2 + ax) * s + ay * c
    out[1, 3] = 2.0 * length * phid
    out[2, 3] = 1.0
    out[3, 0] = -(pl + 2.0 * pl2 * inv) * inv * inv
    out[3, 1] = -2.0 * phid * inv
    out[3, 2] = (-(w2 + ax) * c - ay * s) * inv
    out[3, 3] = -2.0 * zd * inv - p[C2] * inv * inv


def jacobian(t, y, params) -> np.ndarray:
    """d(dy/dt)/dy of eqs. (13)-(14) at one point (plain-Python convenience): (4, 4)."""
    p = param_array(params)
    ax = p[RX] * p[PX] ** 2 * math.cos(p[PX] * t)
    ay = p[RY] * p[PY] ** 2 * math.sin(p[PY] * t)
    g2 = p[F2] * math.cos(p[P2] * t)
    out = np.empty((4, 4))
    jacobian_at(np.asarray(y, dtype=float), ax, ay, g2, p, out)
    return out


# --------------------------------------------------------------------------- the integrator

def get_kernel(method: str):
    """The full ODE's chunk kernel for ``method`` (memoised; one for every scene)."""
    return make_stepper(rhs_kernel, 4, method, extrema=True, inside=inside)


class Integrator(Stepper):
    """Resumable driver of the compiled kernel of the full ODE (13)-(14) for one
    parameter set.

    ``params`` a ``Params``; ``y0`` shape (4,) at ``t0``; integrates forward to
    ``t_end``. Call :meth:`run` repeatedly with chunks of sample times; the
    state (t, y, step size, counters) carries over between calls. Extrema are
    those of z and phi.
    """

    def __init__(self, params, y0, t0: float, t_end: float, rtol: float = 1e-9,
                 atol: float = 1e-12, method: str = "dop853", max_steps: int = 50_000_000,
                 extrema=(False, False), extrema_buffer: int = 4096, steps_per_call: int = 200_000):
        if method not in METHOD_IDS:
            raise ValueError(f"method: got {method!r}, expected one of {', '.join(METHOD_IDS)}")
        super().__init__(get_kernel(method), param_array(params), y0,
                         t0, t_end, rtol=rtol, atol=atol, max_steps=max_steps, extrema=extrema,
                         extrema_buffer=extrema_buffer, steps_per_call=steps_per_call)

    def _note(self) -> str:
        if self.status == STEP_TOO_SMALL:
            return (f", where the spring length 1 + z = {1.0 + self.st[ST_Y]:.3g} (eqs. (13)-(14) "
                    f"are singular at 1 + z = 0)")
        return ""
