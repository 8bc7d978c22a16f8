"""What the full equations do where an exact branch gives no stable state.

Past a period doubling or a torus (Neimark-Sacker) change an exact branch goes on unstable,
and where its truncation stops converging it ends; in both places the branch says nothing of
the motion the pendulum settles on. :func:`probe` asks the full equations (13)-(14) (the
compiled DOP853 core, rtol 1e-11): started on the branch's torus at that point with a small
kick ``KICK`` in phi, integrated ``SETTLE``, then followed over ``SPAN`` beside a neighbour
started ``D0`` away and renormalised every period of the slower base frequency (the largest
Lyapunov exponent, Benettin's method). On the way the state is sampled once per period of a
base frequency omega_j (a stroboscopic section; omega_1 = px unless a period doubling names
another): a torus of the base frequencies crosses the section on one smooth closed curve, on
which each crossing advances the other angle by 2 pi omega_2 / omega_j, and the samples are
fitted by least squares with ``HARMONICS`` harmonics of that known angle. A torus of the
doubled lattice (omega_j / 2, omega_2) crosses it on two curves, the even and the odd
crossings, each fitted on its own. The verdict, only what the run establishes:

* ``torus``: the crossings fit one curve to ``FIT_TOL`` (rms, relative to the largest |value|
  of each component): a torus of the branch's own frequencies, the start's own if the run
  stays within ``SAME`` of it, else another;
* ``period-doubled torus``: the even and the odd crossings each fit a curve and all of them
  do not: a torus of (omega_j / 2, omega_2); :func:`doubled_torus` solves it by harmonic
  balance on that lattice (:func:`doubled_frame`) from a fit to the run;
* ``chaotic``: neither fits, the largest Lyapunov exponent is positive by more than three
  times its uncertainty (the difference of its slopes over the two halves of the span plus
  1 / span), and the slope over the second half exceeds ``POLY`` ln 2 / (span / 2), faster
  than the polynomial separation a torus of three frequencies shears neighbours apart by: no
  torus and no periodic motion has a positive exponent;
* ``unresolved``: neither fits and the exponent is not positive beyond its uncertainty (a
  third frequency, weak chaos, a slow transient: not established); where it is positive but
  within its uncertainty, the neighbours are first followed for up to ``EXTEND`` more spans
  and the exponent taken over the whole record (a chaotic motion's finite-time exponent
  fluctuates with the start: a rounding-level change of it can move one span's estimate by
  its uncertainty);
* ``failed``: the run did not reach its end (the spring's length through zero, ...).

:func:`probe_branches` runs the probes along the exact branches of a sweep (``sweep --exact``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .. import interrupt
from ..ode import Integrator
from . import sampled
from .pendulum import Frame

#: The run: settled for SETTLE, then the two neighbours over SPAN; the fits over the first
#: WINDOW of the span, sampled every DT.
SETTLE, SPAN = 40000.0, 20000.0
#: Where neither lattice fits and the exponent is positive but within its uncertainty, the
#: neighbours are followed for up to EXTEND more spans (the sections stay those of the first).
EXTEND = 3
#: Growth faster than t^POLY over the span's second half is asked of a chaotic verdict (a
#: torus of three frequencies separates neighbours polynomially, by its shear: by at most 2^p
#: over the second half for growth like t^p, a slope of p ln 2 / (span / 2)).
POLY = 4
#: The kick of the start (phi, rad) and the neighbour's distance.
KICK, D0 = 1e-4, 1e-8
RTOL, ATOL = 1e-11, 1e-13
#: The section's invariant circle: harmonics of the other base frequency's angle, at least
#: HARMONICS and the start torus's own box along that angle plus HARMONICS_MORE.
HARMONICS, HARMONICS_MORE = 8, 4
#: A fit whose rms residual is below this fraction of the largest |value| is a torus.
FIT_TOL = 1e-6
#: A run that stays within this (relative) of its start's torus stays on it.
SAME = 1e-4
#: The box (harmonics of px/2, of p2) of the least-squares seed of :func:`doubled_torus`.
DOUBLED_BOX = (40, 6)
#: The grid values per field the harmonic balance of a doubled torus may use (the spring's
#: 1 / (1 + z) harmonics of px at a1 ~ 0.65 take H ~ 60 harmonics of px/2).
DOUBLED_N_MAX = 2400

VERDICTS = ("torus", "period-doubled torus", "chaotic", "unresolved", "failed")


@dataclass(frozen=True)
class Probe:
    """A full-ODE run at ``value`` of ``parameter`` started on an exact torus (module doc)."""

    parameter: str
    value: float
    verdict: str
    lyapunov: float             # largest Lyapunov exponent over the span (NaN: failed)
    uncertainty: float          # its uncertainty (module doc)
    fits: dict                  # lattice name -> relative rms residual (max over z, phi)
    lattices: dict              # lattice name -> base frequencies
    message: str = ""
    distance: float = float("nan")   # from the start's torus over the section, relative
    crossings: dict = field(default_factory=dict)   # largest |z|, |phi| at the section's crossings
    from_torus: bool = True          # started on the torus (False: from another run's state)
    settled: tuple | None = field(default=None, repr=False, compare=False)   # (t, state (4,))

    def describe(self) -> str:
        p = f"{self.parameter} = {self.value:.6g}"
        if self.verdict == "failed":
            return f"the full equations at {p}: the run failed ({self.message})"
        lat = " or ".join(f"({k})" for k in self.fits)
        fits = ", ".join(f"({k}) {v:.0e}" for k, v in self.fits.items())
        facts = f"section fit residual {fits}; largest Lyapunov exponent {self.lyapunov:+.1e} +- {self.uncertainty:.0e}"
        on = "stay on the torus they start on" if self.from_torus else "settle on the branch's torus there"
        what = {"torus": (on if self.distance <= SAME else
                          f"settle on another torus of ({next(iter(self.fits))})"),
                "period-doubled torus": f"settle on a period-doubled torus of ({list(self.fits)[-1]})",
                "chaotic": f"settle on a chaotic motion (no torus of {lat})",
                "unresolved": f"settle on no torus of {lat}; what they do is not established"}[self.verdict]
        return f"the full equations at {p} {what} ({facts})"

    def record(self) -> dict:
        return {"value": self.value, "verdict": self.verdict, "lyapunov": self.lyapunov,
                "lyapunov_uncertainty": self.uncertainty, "fit_residual": dict(self.fits),
                "distance_from_start": self.distance, "message": self.message}


def doubled_axis(torus, exponent, kmax: int = 16) -> int | None:
    """The axis j of a period doubling along omega_j: twice the exponent's imaginary part is a
    lattice frequency m . omega (to 1e-6 relative; the shortest such m) whose only odd
    component is m_j; None otherwise (no half-lattice frequency, or one of two odd components)."""
    om = np.asarray(torus.omega, float)
    tol = 1e-6 * (1.0 + np.max(np.abs(om)))
    ms = np.stack(np.meshgrid(*[np.arange(-kmax, kmax + 1)] * om.size, indexing="ij")).reshape(om.size, -1).T
    hit = np.abs(np.abs(ms @ om) - 2 * abs(exponent.imag)) <= 2 * tol
    if not hit.any():
        return None
    m = ms[hit][np.argmin(np.abs(ms[hit]).sum(axis=1))]
    odd = np.flatnonzero(m % 2)
    return int(odd[0]) if odd.size == 1 else None


def doubled_frame(fr: Frame, axis: int) -> Frame:
    """``fr`` with base frequency ``axis`` halved: every lattice vector's component along it
    doubled, the half named (``px/2``)."""
    def dbl(k):
        if k is None:
            return None
        k = list(k)
        k[axis] *= 2
        return tuple(k)
    half = fr.names[axis] + "/2"
    if fr.names[axis] != "px":
        raise ValueError(f"a doubled lattice along {fr.names[axis]}: only px is halved (px/2)")
    names = tuple(half if j == axis else n for j, n in enumerate(fr.names))
    named = {n: dbl(k) for n, k in fr.named.items()}
    unit = tuple(1 if j == axis else 0 for j in range(fr.m))
    named[half] = unit
    return Frame(fr.model, names, dbl(fr.kx), dbl(fr.k2), named,
                 tuple((f, dbl(k)) for f, k in fr.slow))


def _circle_residual(psi, Y, harmonics):
    """Relative rms residual of the samples ``Y (C, N)`` against a trigonometric polynomial of
    ``harmonics`` harmonics in the angles ``psi (N,)``, max over the components (each relative
    to its largest |value| over the samples)."""
    k = np.arange(1, harmonics + 1)
    A = np.hstack([np.ones((psi.size, 1)), np.cos(np.outer(psi, k)), np.sin(np.outer(psi, k))])
    coef, *_ = np.linalg.lstsq(A, Y.T, rcond=None)
    res = np.sqrt(np.mean((A @ coef - Y.T) ** 2, axis=0))
    top = np.maximum(np.max(np.abs(Y), axis=1), 1e-300)
    return float(np.max(res / top))


def _run(p, y0, t0, t1, times=None):
    interrupt.check()
    if times is None:
        times = np.array([t1])
    run = Integrator(p, y0, t0, t1, rtol=RTOL, atol=ATOL)
    out, done = np.empty((times.size, 4)), 0
    while not run.done:
        s, _ = run.run(times[done:])
        out[done:done + len(s)] = s
        done += len(s)
        interrupt.check()
    if done < times.size:
        raise RuntimeError(run.message())
    return out


def probe(torus, parameter: str, value: float, axis: int | None = None, fr: Frame | None = None,
          settle: float = SETTLE, span: float = SPAN, start=None) -> Probe:
    """The full equations at ``parameter = value`` started on ``torus`` (module doc).
    ``axis``: the base frequency halved for the doubled lattice (None: no doubled fit);
    ``fr``: the torus's frame (its names label the lattices); ``start``: (t0, state (4,)) to
    start from instead (another probe's settled state; the settling then runs from t0)."""
    p = torus.params.replace(**{parameter: float(value)})
    om = np.array(fr.omega(p) if fr is not None else torus.omega, float)
    names = list(fr.names) if fr is not None else [f"w{j + 1}" for j in range(om.size)]
    j = 0 if axis is None else int(axis)
    strobe = 2 * np.pi / om[j]                   # the section: every period of omega_j
    turn = 2 * np.pi * np.delete(om, j) / om[j]  # the other angles' advance per section
    t_0, y0 = (0.0, torus.state([0.0])[:, 0] + np.array([0.0, 0.0, KICK, 0.0])) if start is None \
        else (float(start[0]), np.asarray(start[1], float))
    settle = t_0 + settle
    tau = 2 * np.pi / float(np.min(np.abs(om)))
    n = max(4, int(np.ceil(span / tau)))
    ts = settle + strobe * np.arange(1, int((n * tau) // strobe) + 1)
    lattices = {", ".join(names): om.tolist()}
    if axis is not None:
        dn = [nm + "/2" if k == axis else nm for k, nm in enumerate(names)]
        lattices[", ".join(dn)] = [w * (0.5 if k == axis else 1.0) for k, w in enumerate(om)]
    try:
        y = _run(p, y0, t_0, settle)[-1]
        settled = y.copy()
        t, got = settle, 0
        sec = np.empty((ts.size, 4))
        d = np.random.default_rng(7).standard_normal(4)
        d *= D0 / np.linalg.norm(d)
        logs, acc = [], 0.0

        def follow(count, sample):
            # the two neighbours over ``count`` periods tau (the sections sampled on the first span)
            nonlocal y, t, d, acc, got
            for _ in range(count):
                t1 = t + tau
                if sample:
                    take = ts[(ts > t) & (ts <= t1)]
                    a = _run(p, y, t, t1, np.append(take, t1))
                    sec[got:got + take.size] = a[:-1]
                    got += take.size
                    end = a[-1]
                else:
                    end = _run(p, y, t, t1)[-1]
                dd = _run(p, y + d, t, t1)[-1] - end
                g = float(np.linalg.norm(dd))
                acc += np.log(g / D0)
                logs.append(acc)
                d, y, t = dd * (D0 / g), end, t1

        follow(n, True)
        fitted = _fits(torus, turn, sec[:got].T, got, j, list(lattices))
        ex = _exponent(np.array(logs), tau)
        more = 0
        # neither lattice fits and the exponent is positive but not yet beyond its uncertainty:
        # the neighbours are followed further (the finite-time exponent of a chaotic motion
        # fluctuates with its start; a longer record decides it), up to EXTEND more spans
        while min(fitted.values()) > FIT_TOL and more < EXTEND and ex[0] > 0.0 and not _chaotic(*ex):
            follow(n, False)
            ex = _exponent(np.array(logs), tau)
            more += 1
    except RuntimeError as exc:
        return Probe(parameter, float(value), "failed", float("nan"), float("nan"), {},
                     lattices, str(exc))
    le, unc = ex[0], ex[1]
    sec = sec[:got].T                                        # (4, N)
    fits = fitted
    on = torus.state(ts[:got])                               # the start's torus at those times
    dist = float(np.max(np.abs(sec - on)) / max(float(np.max(np.abs(on))), 1e-300))
    keys = list(fits)
    if fits[keys[0]] <= FIT_TOL:
        verdict = "torus"
    elif len(keys) > 1 and fits[keys[1]] <= FIT_TOL:
        verdict = "period-doubled torus"
    elif _chaotic(*ex):
        verdict = "chaotic"
    else:
        verdict = "unresolved"
    return Probe(parameter, float(value), verdict, le, float(unc), fits, lattices,
                 distance=dist, from_torus=start is None, crossings={"z": float(np.max(np.abs(sec[0]))),
                                           "phi": float(np.max(np.abs(sec[2])))},
                 settled=(settle, settled))


def _fits(torus, turn, sec, got, j, keys):
    """Relative rms residuals of the section ``sec (4, got)`` against one invariant curve (the
    torus's lattice, ``keys[0]``) and, with a second key, against two (the even and the odd
    crossings: the lattice with the section's base frequency halved); keyed by ``keys``."""
    idx = np.arange(1, got + 1)
    psi = np.outer(turn, idx)[0] if turn.size else np.zeros(got)
    nh = 0
    if turn.size:
        shape = np.shape(torus.values)[1:]
        nh = max(HARMONICS, (shape[1 - j] - 1) // 2 + HARMONICS_MORE)
        nh = min(nh, max(1, got // 8 - 1))                  # 4 samples per unknown on each half
    fits = {keys[0]: _circle_residual(psi, sec, nh)}
    if len(keys) > 1:
        fits[keys[1]] = max(_circle_residual(psi[r::2], sec[:, r::2], nh) for r in (0, 1))
    return fits


def _exponent(logs, tau):
    """The largest Lyapunov exponent of the accumulated logarithms ``logs`` (one every
    ``tau``): (exponent, uncertainty, slope over the second half, length of the second half)."""
    n = logs.size
    T = tau * np.arange(1, n + 1)
    half = n // 2
    s1 = float(np.polyfit(T[:half], logs[:half], 1)[0])
    s2 = float(np.polyfit(T[half:], logs[half:], 1)[0])
    return float(logs[-1] / T[-1]), abs(s1 - s2) + 1.0 / T[-1], s2, float(T[-1] - T[half])


def _chaotic(le, unc, s2, second):
    """The chaotic verdict's test (module doc)."""
    return le - 3.0 * unc > 0.0 and s2 > POLY * np.log(2.0) / second


def doubled_torus(pr: Probe, params, fr: Frame, axis: int, tol: float | None = None,
                  box=DOUBLED_BOX, window: float = 2000.0, dt: float = 0.25):
    """The period-doubled torus that ``pr`` (a ``period-doubled torus`` verdict) settled on,
    solved by harmonic balance on the doubled lattice (:func:`doubled_frame`): seeded by a
    least-squares fit (:func:`pendres.torus.sampled.fit`, ``box`` harmonics) to a further run
    of ``window`` from the probe's settled state, then Newton with the adaptive box (grid
    values per field up to :data:`DOUBLED_N_MAX`). Raises
    :class:`~pendres.torus.solve.TorusError` where there is none to the tolerance."""
    from . import solve as S
    dfr = doubled_frame(fr, axis)
    p = params.replace(**{pr.parameter: pr.value})
    t0, y0 = pr.settled
    tt = t0 + dt * np.arange(1, int(round(window / dt)) + 1)
    Y = _run(p, y0, t0, tt[-1], tt)
    vals, _ = sampled.fit(tt, Y[:, [0, 2]].T, dfr.omega(p), tuple(2 * h + 1 for h in box))
    problem = S.Problem(p, fr=dfr)
    kw = {} if tol is None else {"tol": tol}
    X, info = S.converge(problem, S._shape3(vals), n_max=DOUBLED_N_MAX, **kw)
    return problem.torus(X, info)


def doubled_steps(torus, parameter: str, values, fr: Frame, axis: int, tol: float | None = None):
    """A period-doubled torus (base frequencies ``doubled_frame(fr, axis).omega``) followed in
    natural-parameter steps through ``values``: at each value Newton with the adaptive box from
    the torus of the step before. Returns [(value, Torus or the reason of the first failure)];
    stops at the first failure (a fold or a loss of the torus, or a step too long for Newton:
    not told apart)."""
    from . import solve as S
    dfr = doubled_frame(fr, axis)
    out = []
    X = S._shape3(torus.values)
    kw = {} if tol is None else {"tol": tol}
    for v in values:
        interrupt.check()
        p = torus.params.replace(**{parameter: float(v)})
        problem = S.Problem(p, fr=dfr)
        try:
            X, info = S.converge(problem, X, n_max=DOUBLED_N_MAX, **kw)
        except S.TorusError as exc:
            out.append((float(v), str(exc)))
            break
        out.append((float(v), problem.torus(X, info)))
    return out


# --------------------------------------------------------------------------- along branches

#: End reasons of a branch that a probe explains (the truncation's failures).
_TRUNCATION = ("the truncation does not converge", "the box the truncation needs exceeds")


def _stretch(b, c):
    """The unstable side of change ``c`` of branch ``b``: (nearest index, farthest index)."""
    n = len(b)
    if c.gained > 0:
        nxt = [d.index for d in b.changes if d.index > c.index]
        return c.index + 1, (min(nxt) if nxt else n - 1)
    prv = [d.index + 1 for d in b.changes if d.index < c.index]
    return c.index, (max(prv) if prv else 0)


def probe_branches(ex, kinds=("period-doubling", "torus"), **kw):
    """The full equations where the exact branches of ``ex`` (an ExactBranches, stability
    computed) say nothing of the pendulum's motion: on the unstable side of every change of
    ``kinds`` where a branch loses stability (at the unstable point nearest the change and at
    the far end of the unstable stretch), and at every end where the truncation failed. Sets
    each such change's ``beyond`` (a tuple of :class:`Probe`) and appends the finding to the end
    reason; where a period-doubled torus is found, also the change's ``stable_side``: a probe at
    the stable point nearest the change started from that torus's settled state (whether the
    doubled torus coexists there with the branch's stable torus); returns ``ex``."""
    fr = ex.frame
    for b in ex.branches:
        done = {}

        def at(i, axis=None):
            if (i, axis) not in done:
                done[(i, axis)] = probe(b.tori[i], ex.parameter, float(b.values[i]), axis, fr, **kw)
            return done[(i, axis)]

        out = []
        for c in b.changes:
            if c.kind not in kinds or b.stable is None:
                out.append(c)
                continue
            near, far = _stretch(b, c)
            axis = doubled_axis(b.tori[near], c.exponent) if c.kind == "period-doubling" else None
            if axis is not None and fr.names[axis] != "px":
                axis = None
            picks = [near] + ([far] if far != near else [])
            found = tuple(at(i, axis) for i in picks)
            dbl = next((pr for pr in found if pr.verdict == "period-doubled torus"), None)
            if dbl is not None:
                # does the doubled torus outlast the change? From its settled state, at the
                # stable point nearest the change
                i = c.index if c.gained > 0 else c.index + 1
                side = probe(b.tori[i], ex.parameter, float(b.values[i]), axis, fr,
                             start=dbl.settled, **kw)
                out.append(replace(c, beyond=found, stable_side=side))
            else:
                out.append(replace(c, beyond=found))
        b.changes = tuple(out)
        stop = list(b.stop)
        for end, i in ((0, 0), (1, len(b) - 1)):
            if stop[end].startswith(_TRUNCATION):
                axis = next((k for (j, k) in done if j == i), None)
                stop[end] = f"{stop[end]}; there {at(i, axis).describe()}"
        b.stop = tuple(stop)
    return ex
