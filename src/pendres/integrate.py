"""Adaptive explicit Runge-Kutta integration of eqs. (13)-(14), compiled with numba.

Two methods, both with scipy ``integrate._ivp``'s step control (error scaled by
``atol + rtol * max(|y_old|, |y_new|)``, RMS norm, safety factor 0.9, step
factors limited to [0.2, 10], no growth right after a rejection) and its
initial step selection (Hairer, Norsett & Wanner, Sec. II.4):

* ``dop853`` -- Dormand-Prince 8(5,3) with Hairer's coefficients and the
  7th-order dense output (3 extra stages, built only for steps that need it);
* ``dopri5`` -- Dormand-Prince 5(4) with its free 4th-order dense output.

The Butcher tables below are data (the double values of scipy's tables, which
reproduce Hairer's DOP853 and Dormand & Prince (1980)).

Output is never obtained by shortening steps: samples at the requested times
are evaluated on the dense interpolant of the step that covers them, and local
extrema of z and phi are the zero crossings of zdot and phidot located on that
interpolant (Illinois regula falsi), with the interpolated z or phi there.

The compiled kernel :func:`advance` works in chunks and can resume from its
state vector, so long runs keep memory flat: it returns when the sample buffer
of the chunk is full, an extrema buffer is nearly full, a step budget is spent,
the end time is reached, or the run fails (1 + z <= 0, non-finite values, step
size underflow, max_steps). :class:`Integrator` is the Python driver.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import ode

# --- status codes (returned by the kernel and stored in result files) -------
SUCCESS = 0          #: t_end reached
PAUSED = 1           #: chunk finished; call again to continue
DOMAIN = -1          #: the spring length 1 + z reached <= 0
NONFINITE = -2       #: non-finite values that no step size could avoid
MAX_STEPS = -3       #: solver.max_steps accepted steps taken
STEP_TOO_SMALL = -4  #: the step size fell below the floating-point resolution of t

METHOD_IDS = {"dop853": 0, "dopri5": 1}

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0

# layout of the float state vector st, shape (ST_SIZE,)
ST_T, ST_H, ST_Y, ST_F, ST_TBAD, ST_SGN = 0, 1, 2, 6, 10, 11
ST_SIZE = 13
# layout of the int counters cnt, shape (3,)
CNT_STEPS, CNT_REJECTED, CNT_NFEV = 0, 1, 2

# subintervals of a step scanned for sign changes of zdot / phidot
_NSCAN = 8

# --- Butcher tables ----------------------------------------------------------
_DOP853_C = np.array([0.0, 0.05260015195876773, 0.0789002279381516, 0.1183503419072274, 0.2816496580927726, 0.3333333333333333, 0.25, 0.3076923076923077, 0.6512820512820513, 0.6, 0.8571428571428571, 1.0, 1.0, 0.1, 0.2, 0.7777777777777778])

_DOP853_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.05260015195876773, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0197250569845379, 0.0591751709536137, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.02958758547680685, 0.0, 0.08876275643042054, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.03709200011850479, 0.0, 0.0, 0.17038392571223998, 0.10726203044637328, -0.015319437748624402, 0.008273789163814023, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.6241109587160757, 0.0, 0.0, -3.3608926294469414, -0.868219346841726, 27.59209969944671, 20.154067550477894, -43.48988418106996, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.47766253643826434, 0.0, 0.0, -2.4881146199716677, -0.590290826836843, 21.230051448181193, 15.279233632882423, -33.28821096898486, -0.020331201708508627, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [-0.9371424300859873, 0.0, 0.0, 5.186372428844064, 1.0914373489967295, -8.149787010746927, -18.52006565999696, 22.739487099350505, 2.4936055526796523, -3.0467644718982196, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [2.273310147516538, 0.0, 0.0, -10.53449546673725, -2.0008720582248625, -17.9589318631188, 27.94888452941996, -2.8589982771350235, -8.87285693353063, 12.360567175794303, 0.6433927460157636, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259, 0.0, 0.0, 0.0, 0.0],
    [0.056167502283047954, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25350021021662483, -0.2462390374708025, -0.12419142326381637, 0.15329179827876568, 0.00820105229563469, 0.007567897660545699, -0.008298, 0.0, 0.0, 0.0],
    [0.03183464816350214, 0.0, 0.0, 0.0, 0.0, 0.028300909672366776, 0.053541988307438566, -0.05492374857139099, 0.0, 0.0, -0.00010834732869724932, 0.0003825710908356584, -0.00034046500868740456, 0.1413124436746325, 0.0, 0.0],
    [-0.42889630158379194, 0.0, 0.0, 0.0, 0.0, -4.697621415361164, 7.683421196062599, 4.06898981839711, 0.3567271874552811, 0.0, 0.0, 0.0, -0.0013990241651590145, 2.9475147891527724, -9.15095847217987, 0.0],
])

_DOP853_B = np.array([0.054293734116568765, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, 0.3111643669578199, -0.1521609496625161, 0.20136540080403034, 0.04471061572777259])

_DOP853_E3 = np.array([-0.18980075407240762, 0.0, 0.0, 0.0, 0.0, 4.450312892752409, 1.8915178993145003, -5.801203960010585, -0.4226823213237919, -0.1521609496625161, 0.20136540080403034, 0.02265179219836082, 0.0])

_DOP853_E5 = np.array([0.01312004499419488, 0.0, 0.0, 0.0, 0.0, -1.2251564463762044, -0.4957589496572502, 1.6643771824549864, -0.35032884874997366, 0.3341791187130175, 0.08192320648511571, -0.022355307863886294, 0.0])

_DOP853_D = np.array([
    [-8.428938276109013, 0.0, 0.0, 0.0, 0.0, 0.5667149535193777, -3.0689499459498917, 2.38466765651207, 2.117034582445028, -0.871391583777973, 2.2404374302607883, 0.6315787787694688, -0.08899033645133331, 18.148505520854727, -9.194632392478356, -4.436036387594894],
    [10.427508642579134, 0.0, 0.0, 0.0, 0.0, 242.28349177525817, 165.20045171727028, -374.5467547226902, -22.113666853125306, 7.733432668472264, -30.674084731089398, -9.332130526430229, 15.697238121770845, -31.139403219565178, -9.35292435884448, 35.81684148639408],
    [19.985053242002433, 0.0, 0.0, 0.0, 0.0, -387.0373087493518, -189.17813819516758, 527.8081592054236, -11.57390253995963, 6.8812326946963, -1.0006050966910838, 0.7777137798053443, -2.778205752353508, -60.19669523126412, 84.32040550667716, 11.99229113618279],
    [-25.69393346270375, 0.0, 0.0, 0.0, 0.0, -154.18974869023643, -231.5293791760455, 357.6391179106141, 93.40532418362432, -37.45832313645163, 104.0996495089623, 29.8402934266605, -43.53345659001114, 96.32455395918828, -39.17726167561544, -149.72683625798564],
])

_DOPRI5_C = np.array([0.0, 0.2, 0.3, 0.8, 0.8888888888888888, 1.0])

_DOPRI5_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [0.2, 0.0, 0.0, 0.0, 0.0],
    [0.075, 0.225, 0.0, 0.0, 0.0],
    [0.9777777777777777, -3.7333333333333334, 3.5555555555555554, 0.0, 0.0],
    [2.9525986892242035, -11.595793324188385, 9.822892851699436, -0.2908093278463649, 0.0],
    [2.8462752525252526, -10.757575757575758, 8.906422717743473, 0.2784090909090909, -0.2735313036020583],
])

_DOPRI5_B = np.array([0.09114583333333333, 0.0, 0.44923629829290207, 0.6510416666666666, -0.322376179245283, 0.13095238095238096])

_DOPRI5_E = np.array([-0.0012326388888888888, 0.0, 0.0042527702905061394, -0.03697916666666667, 0.05086379716981132, -0.0419047619047619, 0.025])

_DOPRI5_P = np.array([
    [1.0, -2.8535800653862835, 3.0717434641059005, -1.1270175653862835],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 4.023133379230305, -6.249321565289, 2.675424484351598],
    [0.0, -3.7324019615885042, 10.068970589843675, -5.685526961588504],
    [0.0, 2.5548038301849423, -6.399112377351017, 3.5219323679207912],
    [0.0, -1.3744241142186024, 3.272657752246729, -1.7672812570757455],
    [0.0, 1.3824689317781436, -3.764937863556287, 2.382468931778144],
])

_DOP853_NS = 12      # stages of the 8th-order step (K has one more row: f_new)
_DOPRI5_NS = 6


# --- small compiled helpers --------------------------------------------------
@njit(cache=True, inline="always")
def _dense_comp(method, F, Q, y0, i, x):
    """Component ``i`` of the dense interpolant at ``x = (t - t_old) / h``.

    dop853: ``F`` (7, 4) in scipy's Dop853DenseOutput form; dopri5: ``Q``
    (4, 4) holds h * K.T @ P, polynomial in x without constant term.
    """
    if method == 0:
        v = 0.0
        for k in range(6, -1, -1):
            v += F[k, i]
            if (6 - k) % 2 == 0:
                v *= x
            else:
                v *= 1.0 - x
        return v + y0[i]
    v = 0.0
    for k in range(3, -1, -1):
        v = (v + Q[i, k]) * x
    return v + y0[i]


@njit(cache=True, inline="always")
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


def _make_advance(method_id: int, flags: tuple):
    """The compiled chunk kernel for one method and one set of present terms.

    ``method_id`` and the six term flags are closure constants: numba folds
    the branches on them, and caches each combination on disk.
    """
    METHOD = int(method_id)
    has_rx, has_ry, has_f1, has_f2, has_c1, has_c2 = (bool(f) for f in flags)

    @njit(cache=True)
    def advance(p, rtol, atol, t_end, st, cnt, max_steps, steps_limit,
                sample_t, samples, want_ext, ext_t, ext_v, ext_n, F, Q, dmeta):
        """Integrate from the state ``st`` until the chunk is done.

        p (11,) parameters (ode.PARAM_ORDER); st (ST_SIZE,) float state:
        t, h_abs (0 = choose), y (4), f = dy/dt at (t, y) (4), t_bad, and
        the last non-zero sign of zdot and of phidot (0 = none yet); cnt (3,)
        steps, rejected, nfev (nfev == 0 means "not started"); sample_t (m,)
        increasing times >= t to sample; samples (m, 4) output; want_ext (2,)
        booleans for z / phi extrema; ext_t, ext_v (2, K) output and ext_n (2,)
        their fill counts; F (7, 4), Q (4, 4) and dmeta (7,) = t_old, h,
        y_old (4), valid hold the dense output of the last step, so that a
        chunk of samples may end inside a step. Returns (status, samples
        written).
        """
        if METHOD == 0:
            A = _DOP853_A
            B = _DOP853_B
            C = _DOP853_C
            NS = _DOP853_NS
            NK = 16
            exponent = -1.0 / 8.0
            est_order = 7.0
        else:
            A = _DOPRI5_A
            B = _DOPRI5_B
            C = _DOPRI5_C
            NS = _DOPRI5_NS
            NK = 7
            exponent = -1.0 / 5.0
            est_order = 4.0
        K = np.empty((NK, 4))
        y = np.empty(4)
        y_old = np.empty(4)
        f = np.empty(4)
        y_new = np.empty(4)
        tmp = np.empty(4)
        scale = np.empty(4)
        err = np.empty(4)
        t = st[ST_T]
        h_abs = st[ST_H]
        for i in range(4):
            y[i] = st[ST_Y + i]
            f[i] = st[ST_F + i]
        m = sample_t.shape[0]
        kmax = ext_t.shape[1]
        n_done = 0

        if cnt[CNT_NFEV] == 0:
            ode.accel(t, y, p, f, has_rx, has_ry, has_f1, has_f2, has_c1, has_c2)
            cnt[CNT_NFEV] += 1
            for i in range(4):
                if not (math.isfinite(y[i]) and math.isfinite(f[i])):
                    st[ST_TBAD] = t
                    return NONFINITE, 0
        if h_abs <= 0.0:
            # initial step (scipy _ivp.common.select_initial_step)
            for i in range(4):
                scale[i] = atol + abs(y[i]) * rtol
                tmp[i] = y[i] / scale[i]
                err[i] = f[i] / scale[i]
            d0 = _rms(tmp, 4)
            d1 = _rms(err, 4)
            if d0 < 1e-5 or d1 < 1e-5:
                h0 = 1e-6
            else:
                h0 = 0.01 * d0 / d1
            h0 = min(h0, t_end - t)
            for i in range(4):
                tmp[i] = y[i] + h0 * f[i]
            ode.accel(t + h0, tmp, p, K[1], has_rx, has_ry, has_f1, has_f2, has_c1, has_c2)
            cnt[CNT_NFEV] += 1
            for i in range(4):
                err[i] = (K[1, i] - f[i]) / scale[i]
            d2 = _rms(err, 4) / h0
            if d1 <= 1e-15 and d2 <= 1e-15:
                h1 = max(1e-6, h0 * 1e-3)
            else:
                h1 = (0.01 / max(d1, d2)) ** (1.0 / (est_order + 1.0))
            h_abs = min(100.0 * h0, h1, t_end - t)

        # samples inside the last step of the previous call
        if dmeta[6] == 1.0:
            for i in range(4):
                y_old[i] = dmeta[2 + i]
            while n_done < m and sample_t[n_done] <= t:
                x = (sample_t[n_done] - dmeta[0]) / dmeta[1]
                for i in range(4):
                    samples[n_done, i] = _dense_comp(METHOD, F, Q, y_old, i, x)
                n_done += 1

        status = PAUSED
        steps_here = 0
        while True:
            if t >= t_end:
                status = SUCCESS
                break
            if m > 0 and n_done >= m:
                break
            if steps_here >= steps_limit:
                break
            if (want_ext[0] and ext_n[0] + 2 * _NSCAN > kmax) or \
               (want_ext[1] and ext_n[1] + 2 * _NSCAN > kmax):
                break
            if cnt[CNT_STEPS] >= max_steps:
                status = MAX_STEPS
                break
            min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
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
                # stages
                for i in range(4):
                    K[0, i] = f[i]
                for s in range(1, NS):
                    for i in range(4):
                        acc = 0.0
                        for j in range(s):
                            acc += A[s, j] * K[j, i]
                        tmp[i] = y[i] + h * acc
                    ode.accel(t + C[s] * h, tmp, p, K[s], has_rx, has_ry, has_f1, has_f2,
                              has_c1, has_c2)
                for i in range(4):
                    acc = 0.0
                    for j in range(NS):
                        acc += B[j] * K[j, i]
                    y_new[i] = y[i] + h * acc
                ode.accel(t_new, y_new, p, K[NS], has_rx, has_ry, has_f1, has_f2, has_c1, has_c2)
                cnt[CNT_NFEV] += NS
                finite = True
                for i in range(4):
                    if not (math.isfinite(y_new[i]) and math.isfinite(K[NS, i])):
                        finite = False
                if not finite:
                    nonfinite = True
                    h_abs *= MIN_FACTOR
                    rejected = True
                    cnt[CNT_REJECTED] += 1
                    continue
                nonfinite = False
                for i in range(4):
                    scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                if METHOD == 0:
                    e5 = 0.0
                    e3 = 0.0
                    for i in range(4):
                        a5 = 0.0
                        a3 = 0.0
                        for j in range(NS + 1):
                            a5 += _DOP853_E5[j] * K[j, i]
                            a3 += _DOP853_E3[j] * K[j, i]
                        a5 /= scale[i]
                        a3 /= scale[i]
                        e5 += a5 * a5
                        e3 += a3 * a3
                    if e5 == 0.0 and e3 == 0.0:
                        error_norm = 0.0
                    else:
                        error_norm = h * e5 / math.sqrt((e5 + 0.01 * e3) * 4.0)
                else:
                    for i in range(4):
                        acc = 0.0
                        for j in range(NS + 1):
                            acc += _DOPRI5_E[j] * K[j, i]
                        err[i] = h * acc / scale[i]
                    error_norm = _rms(err, 4)
                if error_norm < 1.0:
                    if error_norm == 0.0:
                        factor = MAX_FACTOR
                    else:
                        factor = min(MAX_FACTOR, SAFETY * error_norm ** exponent)
                    if rejected:
                        factor = min(1.0, factor)
                    h_abs *= factor
                    break
                h_abs *= max(MIN_FACTOR, SAFETY * error_norm ** exponent)
                rejected = True
                cnt[CNT_REJECTED] += 1
            if failed:
                st[ST_TBAD] = t
                status = NONFINITE if nonfinite else STEP_TOO_SMALL
                break
            cnt[CNT_STEPS] += 1
            steps_here += 1
            if not (1.0 + y_new[0] > 0.0):
                st[ST_TBAD] = t_new
                status = DOMAIN
                break

            # dense output, built only when a sample or an extremum needs it
            dense = False
            need = m > 0 and n_done < m and sample_t[n_done] <= t_new
            if not need:
                for k in range(2):
                    if want_ext[k]:
                        iv = 2 * k + 1
                        a = y[iv]
                        b = y_new[iv]
                        sp = st[ST_SGN + k]
                        sb = 1.0 if b > 0.0 else (-1.0 if b < 0.0 else 0.0)
                        if sp == 0.0 or (sb != 0.0 and sb != sp):
                            need = True  # a sign change, or no sign yet (start at rest)
                        elif a * f[iv] < 0.0 and b * K[NS, iv] > 0.0:
                            need = True  # |velocity| has an interior minimum
            dmeta[6] = 0.0
            if need:
                dense = True
                dmeta[0] = t
                dmeta[1] = h
                for i in range(4):
                    dmeta[2 + i] = y[i]
                dmeta[6] = 1.0
                if METHOD == 0:
                    for s in range(NS + 1, 16):
                        for i in range(4):
                            acc = 0.0
                            for j in range(s):
                                acc += A[s, j] * K[j, i]
                            tmp[i] = y[i] + h * acc
                        ode.accel(t + C[s] * h, tmp, p, K[s], has_rx, has_ry, has_f1, has_f2,
                                  has_c1, has_c2)
                    cnt[CNT_NFEV] += 3
                    for i in range(4):
                        dy = y_new[i] - y[i]
                        F[0, i] = dy
                        F[1, i] = h * K[0, i] - dy
                        F[2, i] = 2.0 * dy - h * (K[NS, i] + K[0, i])
                        for r in range(4):
                            acc = 0.0
                            for j in range(16):
                                acc += _DOP853_D[r, j] * K[j, i]
                            F[3 + r, i] = h * acc
                else:
                    for i in range(4):
                        for r in range(4):
                            acc = 0.0
                            for j in range(NS + 1):
                                acc += K[j, i] * _DOPRI5_P[j, r]
                            Q[i, r] = h * acc

            if dense:
                while n_done < m and sample_t[n_done] <= t_new:
                    x = (sample_t[n_done] - t) / h
                    for i in range(4):
                        samples[n_done, i] = _dense_comp(METHOD, F, Q, y, i, x)
                    n_done += 1
                for k in range(2):
                    if not want_ext[k]:
                        continue
                    # a crossing is a change between non-zero signs, so a start
                    # at rest (zdot = 0 at t0) is not an extremum
                    iv = 2 * k + 1
                    sp = st[ST_SGN + k]
                    xa = 0.0
                    ga = y[iv]
                    for q in range(1, _NSCAN + 1):
                        xb = q / _NSCAN
                        if q == _NSCAN:
                            gb = y_new[iv]
                        else:
                            gb = _dense_comp(METHOD, F, Q, y, iv, xb)
                        sb = 1.0 if gb > 0.0 else (-1.0 if gb < 0.0 else 0.0)
                        if sb != 0.0:
                            if sp != 0.0 and sb != sp:
                                if ga == 0.0:
                                    xr = xa
                                else:
                                    xr = _root(METHOD, F, Q, y, iv, xa, xb, ga, gb)
                                ext_t[k, ext_n[k]] = t + xr * h
                                ext_v[k, ext_n[k]] = _dense_comp(METHOD, F, Q, y, iv - 1, xr)
                                ext_n[k] += 1
                            sp = sb
                        xa = xb
                        ga = gb
                    st[ST_SGN + k] = sp

            if not dense:
                for k in range(2):
                    b = y_new[2 * k + 1]
                    if b != 0.0:
                        st[ST_SGN + k] = 1.0 if b > 0.0 else -1.0
            t = t_new
            for i in range(4):
                y[i] = y_new[i]
                f[i] = K[NS, i]

        st[ST_T] = t
        st[ST_H] = h_abs
        for i in range(4):
            st[ST_Y + i] = y[i]
            st[ST_F + i] = f[i]
        return status, n_done

    return advance


_ADVANCE: dict = {}


def get_kernel(method: str, flags: tuple):
    """The compiled chunk kernel for ``method`` and the term flags (memoised)."""
    key = (METHOD_IDS[method], tuple(bool(x) for x in flags))
    kern = _ADVANCE.get(key)
    if kern is None:
        kern = _ADVANCE[key] = _make_advance(*key)
    return kern


class Integrator:
    """Resumable driver of the compiled kernel for one parameter set.

    ``params`` a ``Params``; ``y0`` shape (4,) at ``t0``; integrates forward to
    ``t_end``. Call :meth:`run` repeatedly with chunks of sample times; the
    state (t, y, step size, counters) carries over between calls.
    """

    def __init__(self, params, y0, t0: float, t_end: float, rtol: float = 1e-9,
                 atol: float = 1e-12, method: str = "dop853", max_steps: int = 50_000_000,
                 extrema=(False, False), extrema_buffer: int = 4096, steps_per_call: int = 200_000):
        if method not in METHOD_IDS:
            raise ValueError(f"method: got {method!r}, expected one of {', '.join(METHOD_IDS)}")
        self.kernel = get_kernel(method, ode.term_flags(params))
        self.p = ode.param_array(params)
        self.rtol, self.atol = float(rtol), float(atol)
        self.t_end = float(t_end)
        self.max_steps = int(max_steps)
        self.steps_per_call = int(steps_per_call)
        self.st = np.zeros(ST_SIZE)
        self.st[ST_T] = float(t0)
        self.st[ST_Y:ST_Y + 4] = np.asarray(y0, dtype=float)
        self.st[ST_TBAD] = np.nan
        self.st[ST_SGN:ST_SGN + 2] = np.sign(self.st[[ST_Y + 1, ST_Y + 3]])
        self.cnt = np.zeros(3, dtype=np.int64)
        self.want_ext = np.array([bool(extrema[0]), bool(extrema[1])])
        k = max(int(extrema_buffer), 4 * _NSCAN) if self.want_ext.any() else 1
        self.ext_t = np.empty((2, k))
        self.ext_v = np.empty((2, k))
        self.ext_n = np.zeros(2, dtype=np.int64)
        self.dense_F = np.zeros((7, 4))
        self.dense_Q = np.zeros((4, 4))
        self.dense_meta = np.zeros(7)
        self.status = PAUSED

    @property
    def t(self) -> float:
        return float(self.st[ST_T])

    @property
    def y(self) -> np.ndarray:
        return self.st[ST_Y:ST_Y + 4].copy()

    @property
    def done(self) -> bool:
        return self.status != PAUSED

    def run(self, sample_t=None):
        """Advance until all of ``sample_t`` (increasing, within [t, t_end]) are
        sampled, the extrema buffers fill, the step budget of one call is spent,
        or the run ends.

        Returns ``(samples (k, 4), extrema)`` where ``samples`` covers the first
        ``k`` of ``sample_t`` and ``extrema`` is ``[(times, values) of z,
        (times, values) of phi]`` found in this call.
        """
        if sample_t is None:
            sample_t = np.empty(0)
        sample_t = np.ascontiguousarray(sample_t, dtype=float)
        samples = np.empty((sample_t.shape[0], 4))
        self.ext_n[:] = 0
        status, n = self.kernel(self.p, self.rtol, self.atol, self.t_end, self.st, self.cnt,
                                self.max_steps, self.steps_per_call, sample_t, samples,
                                self.want_ext, self.ext_t, self.ext_v, self.ext_n,
                                self.dense_F, self.dense_Q, self.dense_meta)
        self.status = int(status)
        ext = [(self.ext_t[k, :self.ext_n[k]].copy(), self.ext_v[k, :self.ext_n[k]].copy())
               for k in range(2)]
        return samples[:n], ext

    def stats(self) -> dict:
        return {"steps": int(self.cnt[CNT_STEPS]), "rejected": int(self.cnt[CNT_REJECTED]),
                "nfev": int(self.cnt[CNT_NFEV]), "status": int(self.status),
                "message": self.message()}

    def message(self) -> str:
        s, t, tb = self.status, self.t, float(self.st[ST_TBAD])
        if s == SUCCESS:
            return f"reached t_end = {self.t_end:g}"
        if s == PAUSED:
            return f"running (t = {t:.6g})"
        if s == DOMAIN:
            return (f"the spring length 1 + z reached <= 0 in the step from t = {t:.10g} "
                    f"to t = {tb:.10g}; the equations (13)-(14) are singular there")
        if s == NONFINITE:
            return f"non-finite values appeared after t = {tb:.10g}"
        if s == MAX_STEPS:
            return f"max_steps = {self.max_steps} steps taken; stopped at t = {t:.10g}"
        if s == STEP_TOO_SMALL:
            return (f"the step size fell below the resolution of t at t = {tb:.10g}, where the "
                    f"spring length 1 + z = {1.0 + self.st[ST_Y]:.3g} (eqs. (13)-(14) are singular "
                    f"at 1 + z = 0)")
        return f"unknown status {s}"
