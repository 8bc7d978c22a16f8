"""The Runge-Kutta core: one compiled adaptive stepper for every right-hand side.

Two embedded Dormand-Prince pairs (tables in :mod:`pendres.tableaus`), both
with scipy ``integrate._ivp``'s step control (error scaled by
``atol + rtol * max(|y_old|, |y_new|)``, RMS norm, safety factor 0.9, step
factors limited to [0.2, 10], no growth right after a rejection) and its
initial step selection (Hairer, Norsett & Wanner, Sec. II.4):

* ``dop853`` -- Dormand-Prince 8(5,3) with Hairer's coefficients and the
  7th-order dense output (3 extra stages, built only for steps that need it);
* ``dopri5`` -- Dormand-Prince 5(4) with its free 4th-order dense output.

The right-hand side is a compiled function ``rhs(t, y, p, out)`` over an
n-dimensional state (``y``, ``out`` shape (n,), ``p`` its parameter array):
the full ODE (13)-(14) (``ode.rhs_kernel``) or the slow flow (44)-(47)
(``models.primary.flow.slow_rhs``).
:func:`make_stepper` compiles one chunk kernel per (method, rhs, extrema
scanning, domain test). The stepper is assembled from helpers -- stage
input, error norm, dense output, extrema scanning -- so each piece is written
once for both methods and every right-hand side.

What is inlined and what is not is set by the compile time, which is numba's
(type inference, lowering and its own inlining, which copies the callee's IR
at each call site), not LLVM's: the helpers of every step are inlined
(``inline="always"``); the dense output's evaluation (:func:`_dense_comp`,
used at five places) and the helpers of the first step and of a located
extremum (:func:`_initial_h0`, :func:`_initial_h`, :func:`_root`) are compiled
once on their own, without the wrappers that would make them callable from
Python (``no_cpython_wrapper``, ``no_cfunc_wrapper``: most of a small
function's compile, and only compiled code calls them); and so is a
right-hand side that is not inlined itself (the full ODE's
``ode.rhs_kernel``, called at five places of the kernel: inlined, it made up
a fifth to a third of the kernel's compile; called, the warm integration is
about 3 % slower). ``min`` and ``max`` are written out as the comparisons
Python's builtins make (``b if b < a else a``), since numba compiles each of
its overloads of them as a function of its own. See ``docs/benchmarks.md``,
"First run and start-up".

Why the right-hand side is a global of the kernel and not an argument or a
closure variable: numba keys its on-disk cache on the kernel's signature and
the pickled closure cells, and a compiled function does not pickle to the same
bytes in two processes, so a kernel that receives or captures the right-hand
side recompiles at every start (measured: a miss on every warm start, seconds
each). :func:`make_stepper` therefore binds ``rhs`` as the global name ``RHS``
of a fresh copy of the kernel's Python function and puts a fingerprint of it
(source file hash, qualified name, closure constants) into the closure, which
separates the cache entries of different right-hand sides and invalidates them
when the right-hand side's source changes.

Output is never obtained by shortening steps: samples at the requested times
are evaluated on the dense interpolant of the step that covers them, and local
extrema of the pairs (y0, y1) and (y2, y3) -- z and phi of the full ODE -- are
the zero crossings of the velocity components y1 and y3 located on that
interpolant (Illinois regula falsi), with the interpolated y0 or y2 there.

The kernel works in chunks and can resume from its state vector, so long runs
keep memory flat: it returns when the sample buffer of the chunk is full, an
extrema buffer is nearly full, a step budget is spent, the end time is
reached, or the run fails (the domain test, non-finite values, step size
underflow, max_steps); the codes are :class:`pendres.status.Status`.
:class:`Stepper` is the Python driver, :func:`solve` samples a whole interval in one
call; the full ODE's driver (``ode.Integrator``, ``ode.get_kernel``) lives beside its
right-hand side, so this module imports only the tableaus and the status table.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import math
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .jit import njit, preload, resolve
from .status import Status, describe
from .tableaus import DOP853, DOPRI5, TABLEAUS

# --- status codes (one table: pendres.status) --------------------------------
SUCCESS = Status.SUCCESS
PAUSED = Status.PAUSED
DOMAIN = Status.DOMAIN
NONFINITE = Status.NONFINITE
MAX_STEPS = Status.MAX_STEPS
STEP_TOO_SMALL = Status.STEP_TOO_SMALL
# plain ints for the compiled code
_SUCCESS, _PAUSED, _DOMAIN = int(SUCCESS), int(PAUSED), int(DOMAIN)
_NONFINITE, _MAX_STEPS, _STEP_TOO_SMALL = int(NONFINITE), int(MAX_STEPS), int(STEP_TOO_SMALL)

METHOD_IDS = {name: i for i, name in enumerate(TABLEAUS)}
assert METHOD_IDS == {"dop853": 0, "dopri5": 1}

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0


def state_layout(n: int):
    """Offsets in the float state vector ``st`` of an n-dimensional system:
    (t, h, y, f, t_bad, sgn, size); ``sgn`` holds the two last velocity signs."""
    return 0, 1, 2, 2 + n, 2 + 2 * n, 3 + 2 * n, 5 + 2 * n


# layout of the float state vector st of the 4-dimensional systems, shape (ST_SIZE,)
ST_T, ST_H, ST_Y, ST_F, ST_TBAD, ST_SGN, ST_SIZE = state_layout(4)
# layout of the int counters cnt, shape (3,)
CNT_STEPS, CNT_REJECTED, CNT_NFEV = 0, 1, 2

# subintervals of a step scanned for sign changes of the velocity components
_NSCAN = 8

# the tables as module globals: numba freezes global arrays into the machine code
_A853, _B853, _C853, _E853, _D853 = DOP853.A, DOP853.b, DOP853.c, DOP853.error, DOP853.dense
_A5, _B5, _C5, _E5, _P5 = DOPRI5.A, DOPRI5.b, DOPRI5.c, DOPRI5.error, DOPRI5.dense
_NS853, _NS5 = DOP853.stages, DOPRI5.stages
_NK853 = DOP853.c.size       # all stages, dense output included
_NK5 = DOPRI5.stages + 1     # the FSAL row


# --- helpers of the stepper ---------------------------------------------------
#: the options of a helper compiled on its own and called only from compiled code
#: (no wrappers for Python callers: most of a small function's compile)
_CALLED = dict(cache=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)


@njit(**_CALLED)
def _dense_comp(method, F, Q, y0, i, x):
    """Component ``i`` of the dense interpolant at ``x = (t - t_old) / h``.

    dop853: ``F`` (7, n) in scipy's Dop853DenseOutput form; dopri5: ``Q``
    (n, 4) holds h * K.T @ P, polynomial in x without constant term.
    """
    if method == 0:
        # scipy's Dop853DenseOutput: rows 6, 4, 2, 0 times x, rows 5, 3, 1 times (1 - x)
        v = 0.0
        for k in range(6, 0, -2):
            v = (v + F[k, i]) * x
            v = (v + F[k - 1, i]) * (1.0 - x)
        return (v + F[0, i]) * x + y0[i]
    v = 0.0
    for k in range(3, -1, -1):
        v = (v + Q[i, k]) * x
    return v + y0[i]


@njit(**_CALLED)
def _root(method, F, Q, y0, i, a, b, ga, gb):
    """Zero of component ``i`` of the interpolant in [a, b] (x units).

    ``ga`` and ``gb`` lie on different sides of the test ``g > 0``. Illinois
    regula falsi down to a few ulps of x.
    """
    side = 0
    pa = ga > 0.0
    for _ in range(200):
        if b - a <= 4e-16:
            break
        if gb != ga:
            x = (a * gb - b * ga) / (gb - ga)
        else:
            x = 0.5 * (a + b)
        if not (a < x < b):
            x = 0.5 * (a + b)
        gx = _dense_comp(method, F, Q, y0, i, x)
        if gx == 0.0:
            return x
        if (gx > 0.0) == pa:
            a, ga = x, gx
            if side == -1:
                gb *= 0.5
            side = -1
        else:
            b, gb = x, gx
            if side == 1:
                ga *= 0.5
            side = 1
    # the point on the far side of the sign change ends the bracket
    return b


@njit(cache=True, inline="always")
def _rms(v, n):
    s = 0.0
    for i in range(n):
        s += v[i] * v[i]
    return math.sqrt(s / n)


@njit(cache=True, inline="always")
def _stage_input(A, s, h, y, K, out, n):
    """``out = y + h * sum_j A[s, j] K[j]`` (j < s): the state of stage ``s``."""
    for i in range(n):
        acc = 0.0
        for j in range(s):
            acc += A[s, j] * K[j, i]
        out[i] = y[i] + h * acc


@njit(**_CALLED)
def _initial_h0(t_span, y, f, rtol, atol, scale, tmp, err, n):
    """First guess of the initial step (scipy ``_ivp.common.select_initial_step``).

    Fills ``scale`` and ``tmp = y + h0 f`` (the state for the probe evaluation);
    returns (h0, d1).
    """
    for i in range(n):
        scale[i] = atol + abs(y[i]) * rtol
        tmp[i] = y[i] / scale[i]
        err[i] = f[i] / scale[i]
    d0 = _rms(tmp, n)
    d1 = _rms(err, n)
    if d0 < 1e-5 or d1 < 1e-5:
        h0 = 1e-6
    else:
        h0 = 0.01 * d0 / d1
    h0 = t_span if t_span < h0 else h0
    for i in range(n):
        tmp[i] = y[i] + h0 * f[i]
    return h0, d1


@njit(**_CALLED)
def _initial_h(t_span, h0, d1, f, f1, scale, err, est_order, n):
    """The initial step from the probe ``f1 = f(t + h0, y + h0 f)``."""
    for i in range(n):
        err[i] = (f1[i] - f[i]) / scale[i]
    d2 = _rms(err, n) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = h0 * 1e-3
        h1 = h1 if h1 > 1e-6 else 1e-6
    else:
        h1 = (0.01 / (d2 if d2 > d1 else d1)) ** (1.0 / (est_order + 1.0))
    h = 100.0 * h0
    h = h1 if h1 < h else h
    return t_span if t_span < h else h


@njit(cache=True, inline="always")
def _error_norm(method, K, h, y, y_new, rtol, atol, scale, err, n):
    """Scaled norm of the local error estimate of a step (< 1: accept).

    dopri5: RMS of h * E.K / scale; dop853: Hairer's combination of the 5th-
    and 3rd-order estimates, ``h e5 / sqrt((e5 + 0.01 e3) n)`` (scipy's form).
    """
    for i in range(n):
        a = abs(y[i])
        b = abs(y_new[i])
        scale[i] = atol + (b if b > a else a) * rtol
    if method == 0:
        e5 = 0.0
        e3 = 0.0
        for i in range(n):
            a5 = 0.0
            a3 = 0.0
            for j in range(_NS853 + 1):
                a5 += _E853[0, j] * K[j, i]
                a3 += _E853[1, j] * K[j, i]
            a5 /= scale[i]
            a3 /= scale[i]
            e5 += a5 * a5
            e3 += a3 * a3
        if e5 == 0.0 and e3 == 0.0:
            return 0.0
        return h * e5 / math.sqrt((e5 + 0.01 * e3) * float(n))
    for i in range(n):
        acc = 0.0
        for j in range(_NS5 + 1):
            acc += _E5[j] * K[j, i]
        err[i] = h * acc / scale[i]
    return _rms(err, n)


@njit(cache=True, inline="always")
def _dense_coefficients(method, K, h, y, y_new, F, Q, n):
    """The dense output of a step into ``F`` (dop853, after the extra stages
    are in ``K``) or ``Q`` (dopri5)."""
    if method == 0:
        ns = _NS853
        for i in range(n):
            dy = y_new[i] - y[i]
            F[0, i] = dy
            F[1, i] = h * K[0, i] - dy
            F[2, i] = 2.0 * dy - h * (K[ns, i] + K[0, i])
            for r in range(4):
                acc = 0.0
                for j in range(_NK853):
                    acc += _D853[r, j] * K[j, i]
                F[3 + r, i] = h * acc
    else:
        for i in range(n):
            for r in range(4):
                acc = 0.0
                for j in range(_NS5 + 1):
                    acc += K[j, i] * _P5[j, r]
                Q[i, r] = h * acc


@njit(cache=True, inline="always")
def _sign(v):
    return 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)


@njit(cache=True, inline="always")
def _may_turn(a, b, fa, fb, sp):
    """Can the velocity component go from ``a`` to ``b`` over the step through a
    zero? ``fa``, ``fb`` its derivatives at the ends, ``sp`` its last non-zero sign."""
    sb = _sign(b)
    if sp == 0.0 or (sb != 0.0 and sb != sp):
        return True   # a sign change, or no sign yet (start at rest)
    return a * fa < 0.0 and b * fb > 0.0   # |velocity| has an interior minimum


@njit(cache=True, inline="always")
def _scan_extrema(method, F, Q, y, y_new, t, h, iv, sp, ext_t, ext_v, ext_n, k):
    """Append the extrema of component ``iv - 1`` in the step (zeros of the
    velocity component ``iv``) to row ``k`` of ``ext_t``, ``ext_v``; returns
    the last non-zero sign of the velocity.

    A crossing is a change between non-zero signs, so a start at rest
    (velocity 0 at t0) is not an extremum.
    """
    xa = 0.0
    ga = y[iv]
    for q in range(1, _NSCAN + 1):
        xb = q / _NSCAN
        if q == _NSCAN:
            gb = y_new[iv]
        else:
            gb = _dense_comp(method, F, Q, y, iv, xb)
        sb = _sign(gb)
        if sb != 0.0:
            if sp != 0.0 and sb != sp:
                if ga == 0.0:
                    xr = xa
                else:
                    xr = _root(method, F, Q, y, iv, xa, xb, ga, gb)
                ext_t[k, ext_n[k]] = t + xr * h
                ext_v[k, ext_n[k]] = _dense_comp(method, F, Q, y, iv - 1, xr)
                ext_n[k] += 1
            sp = sb
        xa = xb
        ga = gb
    return sp


@njit(cache=True, inline="always")
def anywhere(y):
    """The domain test of a system defined everywhere."""
    return True


# --- the stepper ---------------------------------------------------------------
def _stepper_template(METHOD, N, EXTREMA, KEY):
    """The chunk kernel's Python function; ``RHS`` and ``INSIDE`` are globals
    bound by :func:`make_stepper`, the arguments closure constants."""

    def advance(p, rtol, atol, t_end, st, cnt, max_steps, steps_limit,
                sample_t, samples, want_ext, ext_t, ext_v, ext_n, F, Q, dmeta):
        """Integrate from the state ``st`` until the chunk is done.

        p parameters of RHS; st (5 + 2n,) float state (:func:`state_layout`):
        t, h_abs (0 = choose), y (n), f = dy/dt at (t, y) (n), t_bad, and the
        last non-zero sign of y1 and of y3 (0 = none yet); cnt (3,) steps,
        rejected, nfev (nfev == 0 means "not started"); sample_t (m,)
        increasing times >= t to sample; samples (m, n) output; want_ext (2,)
        booleans for extrema of y0 / y2; ext_t, ext_v (2, K) output and ext_n
        (2,) their fill counts; F (7, n), Q (n, 4) and dmeta (3 + n,) = t_old,
        h, y_old (n), valid hold the dense output of the last step, so that a
        chunk of samples may end inside a step. Returns (status, samples
        written).
        """
        KEY  # noqa: B018  (a closure constant: numba's cache key of this specialisation)
        if METHOD == 0:
            A = _A853
            B = _B853
            C = _C853
            NS = _NS853
            NK = _NK853
            exponent = -1.0 / 8.0
            est_order = 7.0
        else:
            A = _A5
            B = _B5
            C = _C5
            NS = _NS5
            NK = _NK5
            exponent = -1.0 / 5.0
            est_order = 4.0
        SY = 2
        SF = 2 + N
        STBAD = 2 + 2 * N
        SSGN = 3 + 2 * N
        VALID = 2 + N
        K = np.empty((NK, N))
        y = np.empty(N)
        y_old = np.empty(N)
        f = np.empty(N)
        y_new = np.empty(N)
        tmp = np.empty(N)
        scale = np.empty(N)
        err = np.empty(N)
        t = st[0]
        h_abs = st[1]
        for i in range(N):
            y[i] = st[SY + i]
            f[i] = st[SF + i]
        m = sample_t.shape[0]
        kmax = ext_t.shape[1]
        n_done = 0

        if cnt[CNT_NFEV] == 0:
            RHS(t, y, p, f)
            cnt[CNT_NFEV] += 1
            for i in range(N):
                if not (math.isfinite(y[i]) and math.isfinite(f[i])):
                    st[STBAD] = t
                    return _NONFINITE, 0
        if h_abs <= 0.0:
            h0, d1 = _initial_h0(t_end - t, y, f, rtol, atol, scale, tmp, err, N)
            RHS(t + h0, tmp, p, K[1])
            cnt[CNT_NFEV] += 1
            h_abs = _initial_h(t_end - t, h0, d1, f, K[1], scale, err, est_order, N)

        # samples inside the last step of the previous call
        if dmeta[VALID] == 1.0:
            for i in range(N):
                y_old[i] = dmeta[2 + i]
            while n_done < m and sample_t[n_done] <= t:
                x = (sample_t[n_done] - dmeta[0]) / dmeta[1]
                for i in range(N):
                    samples[n_done, i] = _dense_comp(METHOD, F, Q, y_old, i, x)
                n_done += 1

        status = _PAUSED
        steps_here = 0
        while True:
            if t >= t_end:
                status = _SUCCESS
                break
            if m > 0 and n_done >= m:
                break
            if steps_here >= steps_limit:
                break
            if EXTREMA:
                if (want_ext[0] and ext_n[0] + 2 * _NSCAN > kmax) or \
                   (want_ext[1] and ext_n[1] + 2 * _NSCAN > kmax):
                    break
            if cnt[CNT_STEPS] >= max_steps:
                status = _MAX_STEPS
                break
            min_step = 10.0 * abs(math.nextafter(t, math.inf) - t)
            if h_abs < min_step:
                h_abs = min_step
            rejected = False
            nonfinite = False
            failed = False
            h = 0.0
            t_new = t
            while True:
                if h_abs < min_step:
                    failed = True
                    break
                t_new = t + h_abs
                if t_new > t_end:
                    t_new = t_end
                h = t_new - t
                h_abs = h
                for i in range(N):
                    K[0, i] = f[i]
                for s in range(1, NS):
                    _stage_input(A, s, h, y, K, tmp, N)
                    RHS(t + C[s] * h, tmp, p, K[s])
                for i in range(N):
                    acc = 0.0
                    for j in range(NS):
                        acc += B[j] * K[j, i]
                    y_new[i] = y[i] + h * acc
                RHS(t_new, y_new, p, K[NS])
                cnt[CNT_NFEV] += NS
                finite = True
                for i in range(N):
                    if not (math.isfinite(y_new[i]) and math.isfinite(K[NS, i])):
                        finite = False
                if not finite:
                    nonfinite = True
                    h_abs *= MIN_FACTOR
                    rejected = True
                    cnt[CNT_REJECTED] += 1
                    continue
                nonfinite = False
                error_norm = _error_norm(METHOD, K, h, y, y_new, rtol, atol, scale, err, N)
                if error_norm < 1.0:
                    if error_norm == 0.0:
                        factor = MAX_FACTOR
                    else:
                        factor = SAFETY * error_norm ** exponent
                        factor = factor if factor < MAX_FACTOR else MAX_FACTOR
                    if rejected:
                        factor = factor if factor < 1.0 else 1.0
                    h_abs *= factor
                    break
                factor = SAFETY * error_norm ** exponent
                h_abs *= factor if factor > MIN_FACTOR else MIN_FACTOR
                rejected = True
                cnt[CNT_REJECTED] += 1
            if failed:
                st[STBAD] = t
                status = _NONFINITE if nonfinite else _STEP_TOO_SMALL
                break
            cnt[CNT_STEPS] += 1
            steps_here += 1
            if not INSIDE(y_new):
                st[STBAD] = t_new
                status = _DOMAIN
                break

            # dense output, built only when a sample or an extremum needs it
            need = m > 0 and n_done < m and sample_t[n_done] <= t_new
            if EXTREMA and not need:
                for k in range(2):
                    if want_ext[k] and _may_turn(y[2 * k + 1], y_new[2 * k + 1], f[2 * k + 1],
                                                 K[NS, 2 * k + 1], st[SSGN + k]):
                        need = True
            dmeta[VALID] = 0.0
            if need:
                dmeta[0] = t
                dmeta[1] = h
                for i in range(N):
                    dmeta[2 + i] = y[i]
                dmeta[VALID] = 1.0
                if METHOD == 0:
                    for s in range(NS + 1, NK):
                        _stage_input(A, s, h, y, K, tmp, N)
                        RHS(t + C[s] * h, tmp, p, K[s])
                    cnt[CNT_NFEV] += NK - NS - 1
                _dense_coefficients(METHOD, K, h, y, y_new, F, Q, N)
                while n_done < m and sample_t[n_done] <= t_new:
                    x = (sample_t[n_done] - t) / h
                    for i in range(N):
                        samples[n_done, i] = _dense_comp(METHOD, F, Q, y, i, x)
                    n_done += 1
                if EXTREMA:
                    for k in range(2):
                        if want_ext[k]:
                            st[SSGN + k] = _scan_extrema(METHOD, F, Q, y, y_new, t, h, 2 * k + 1,
                                                         st[SSGN + k], ext_t, ext_v, ext_n, k)
            if EXTREMA and not need:
                for k in range(2):
                    b = y_new[2 * k + 1]
                    if b != 0.0:
                        st[SSGN + k] = 1.0 if b > 0.0 else -1.0
            t = t_new
            for i in range(N):
                y[i] = y_new[i]
                f[i] = K[NS, i]

        st[0] = t
        st[1] = h_abs
        for i in range(N):
            st[SY + i] = y[i]
            st[SF + i] = f[i]
        return status, n_done

    return advance


@functools.lru_cache(maxsize=None)
def fingerprint(fn) -> str:
    """A key of a compiled function that is the same in every process: its
    module, qualified name, closure constants and the hash of its source file
    (memoised: the file is read once per function and process)."""
    py = getattr(fn, "py_func", fn)
    cells = tuple(c.cell_contents for c in (py.__closure__ or ()))
    try:
        digest = hashlib.sha256(Path(inspect.getsourcefile(py)).read_bytes()).hexdigest()[:16]
    except (OSError, TypeError):
        digest = "nosource"
    return f"{py.__module__}.{py.__qualname__}{cells!r}@{digest}"


_STEPPERS: dict = {}


def make_stepper(rhs, n: int, method: str = "dop853", extrema: bool = False, inside=anywhere):
    """The compiled chunk kernel of ``rhs`` (memoised; cached on disk by numba).

    ``rhs(t, y, p, out)`` a compiled (numba) right-hand side over states of
    dimension ``n``; ``method`` a key of :data:`tableaus.TABLEAUS`;
    ``extrema`` compiles the scanning for extrema of (y0, y2) in;
    ``inside(y) -> bool`` the compiled domain test (failing it ends the run
    with ``Status.DOMAIN``). Other constructions of the same right-hand side
    (same :func:`fingerprint`) share the kernel.
    """
    if method not in METHOD_IDS:
        raise ValueError(f"method: got {method!r}, expected one of {', '.join(METHOD_IDS)}")
    n = int(n)
    if extrema and n < 4:
        raise ValueError(f"extrema: need a state of dimension >= 4 (y0..y3), got {n}")
    key = (METHOD_IDS[method], n, bool(extrema), fingerprint(rhs) + "|" + fingerprint(inside))
    kern = _STEPPERS.get(key)
    if kern is None:
        proto = _stepper_template(*key)
        # numba is loaded here at the latest: the globals then hold dispatchers, not stand-ins
        rhs, inside = resolve(rhs), resolve(inside)
        scope = dict(globals())
        scope["RHS"] = rhs
        scope["INSIDE"] = inside
        fn = types.FunctionType(proto.__code__, scope, proto.__name__, None, proto.__closure__)
        fn.__qualname__ = proto.__qualname__
        fn.__doc__ = proto.__doc__
        kern = _STEPPERS[key] = preload(njit(cache=True)(fn))
    return kern


class Stepper:
    """Resumable driver of a compiled chunk kernel (see :func:`make_stepper`).

    ``kernel`` from :func:`make_stepper` for states of dimension ``n``; ``p``
    the parameter array of its right-hand side; ``y0`` (n,) at ``t0``;
    integrates forward to ``t_end``. Call :meth:`run` repeatedly with chunks of
    sample times; the state (t, y, step size, counters) carries over.
    """

    def __init__(self, kernel, p, y0, t0: float, t_end: float, rtol: float = 1e-9,
                 atol: float = 1e-12, max_steps: int = 50_000_000, extrema=(False, False),
                 extrema_buffer: int = 4096, steps_per_call: int = 200_000):
        y0 = np.asarray(y0, dtype=float)
        n = self.n = y0.shape[0]
        self.kernel = kernel
        self.p = np.ascontiguousarray(p, dtype=float)
        self.rtol, self.atol = float(rtol), float(atol)
        self.t_end = float(t_end)
        self.max_steps = int(max_steps)
        self.steps_per_call = int(steps_per_call)
        _, _, sy, _, stbad, ssgn, size = state_layout(n)
        self._sy, self._stbad = sy, stbad
        self.st = np.zeros(size)
        self.st[0] = float(t0)
        self.st[sy:sy + n] = y0
        self.st[stbad] = np.nan
        if n >= 4:
            self.st[ssgn:ssgn + 2] = np.sign(self.st[[sy + 1, sy + 3]])
        self.cnt = np.zeros(3, dtype=np.int64)
        self.want_ext = np.array([bool(extrema[0]), bool(extrema[1])])
        k = max(int(extrema_buffer), 4 * _NSCAN) if self.want_ext.any() else 1
        self.ext_t = np.empty((2, k))
        self.ext_v = np.empty((2, k))
        self.ext_n = np.zeros(2, dtype=np.int64)
        self.dense_F = np.zeros((7, n))
        self.dense_Q = np.zeros((n, 4))
        self.dense_meta = np.zeros(3 + n)
        self.status = PAUSED

    @property
    def t(self) -> float:
        return float(self.st[0])

    @property
    def y(self) -> np.ndarray:
        return self.st[self._sy:self._sy + self.n].copy()

    @property
    def t_bad(self) -> float:
        """End of the failed step (NaN while nothing failed)."""
        return float(self.st[self._stbad])

    @property
    def done(self) -> bool:
        return self.status != PAUSED

    def run(self, sample_t=None):
        """Advance until all of ``sample_t`` (increasing, within [t, t_end]) are
        sampled, the extrema buffers fill, the step budget of one call is spent,
        or the run ends.

        Returns ``(samples (k, n), extrema)`` where ``samples`` covers the first
        ``k`` of ``sample_t`` and ``extrema`` is ``[(times, values) of y0,
        (times, values) of y2]`` found in this call.
        """
        if sample_t is None:
            sample_t = np.empty(0)
        sample_t = np.ascontiguousarray(sample_t, dtype=float)
        samples = np.empty((sample_t.shape[0], self.n))
        self.ext_n[:] = 0
        status, n = self.kernel(self.p, self.rtol, self.atol, self.t_end, self.st, self.cnt,
                                self.max_steps, self.steps_per_call, sample_t, samples,
                                self.want_ext, self.ext_t, self.ext_v, self.ext_n,
                                self.dense_F, self.dense_Q, self.dense_meta)
        self.status = Status(int(status))
        ext = [(self.ext_t[k, :self.ext_n[k]].copy(), self.ext_v[k, :self.ext_n[k]].copy())
               for k in range(2)]
        return samples[:n], ext

    def stats(self) -> dict:
        return {"steps": int(self.cnt[CNT_STEPS]), "rejected": int(self.cnt[CNT_REJECTED]),
                "nfev": int(self.cnt[CNT_NFEV]), "status": int(self.status),
                "message": self.message()}

    def _note(self) -> str:
        """What a message adds for this system (hook for subclasses)."""
        return ""

    def message(self) -> str:
        return describe(self.status, t=self.t, t_bad=self.t_bad, t_end=self.t_end,
                        max_steps=self.max_steps, note=self._note())


@dataclass(frozen=True)
class Solution:
    """A run of :func:`solve`: ``y`` (m, n) at the asked times (NaN after a
    failure), how it ended (``status``, ``message``), ``t_final`` the time
    reached, and the counters."""

    y: np.ndarray
    status: Status
    message: str
    t_final: float
    nfev: int
    nsteps: int
    nrejected: int


def solve(kernel, p, y0, t_eval, rtol: float = 1e-9, atol: float = 1e-12,
          max_steps: int = 50_000_000) -> Solution:
    """Integrate from ``t_eval[0]`` to ``t_eval[-1]`` with ``kernel`` (from
    :func:`make_stepper`), sampled at ``t_eval`` (m,) increasing; ``y0`` (n,)."""
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    y0 = np.asarray(y0, dtype=float)
    run = Stepper(kernel, p, y0, float(t_eval[0]), float(t_eval[-1]), rtol=rtol, atol=atol,
                  max_steps=max_steps, steps_per_call=max(1, int(max_steps)))
    Y = np.full((t_eval.size, y0.size), np.nan)
    done = 0
    while True:
        samples, _ = run.run(t_eval[done:])
        Y[done:done + len(samples)] = samples
        done += len(samples)
        if run.done:
            break
    return Solution(y=Y, status=run.status, message=run.message(), t_final=run.t,
                    nfev=int(run.cnt[CNT_NFEV]), nsteps=int(run.cnt[CNT_STEPS]),
                    nrejected=int(run.cnt[CNT_REJECTED]))
