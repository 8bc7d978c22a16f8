"""Time histories of the full equations of motion (13)-(14).

Library functions on plain data: :func:`simulate` (parameters, initial state,
time grid, solver options, outputs -> :class:`Trajectory` in memory),
:func:`simulate_scene` (the same from a ``Scene``) and :class:`TrajectoryStream`
(a scene's run that ``io_hdf5.write`` streams into an HDF5 file chunk by chunk, so
that memory stays flat however long the run). What ``outputs`` does not ask for is neither
computed nor stored: without series no dense output is evaluated for samples,
without extrema no crossings are searched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import interrupt
from .integrate import SUCCESS
from .ode import Integrator
from .params import SERIES, Initial, Outputs, Scene, SolverOptions, TimeGrid

#: Samples evaluated per call of the compiled kernel (4 floats each).
CHUNK = 1 << 16


@dataclass
class Trajectory:
    """One run of eqs. (13)-(14).

    ``t`` (n,) sample times actually reached; ``series`` name -> (n,) for the
    names asked in ``outputs.series`` (z, zdot, phi, phidot); ``extrema`` name
    -> (times, values) of all local maxima and minima of z / phi in
    (t_start, t_final), for the names asked in ``outputs.extrema``; ``final``
    (4,) state (z, zdot, phi, phidot) at ``t_final``; ``stats`` steps,
    rejected, nfev, status (0 = success, negative = failure, see
    ``pendres.status``), message; ``complete`` is True when t_end was reached.
    """

    t: np.ndarray
    series: dict = field(default_factory=dict)
    extrema: dict = field(default_factory=dict)
    final: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    t_final: float = math.nan
    stats: dict = field(default_factory=dict)
    complete: bool = False

    @property
    def status(self) -> int:
        return int(self.stats.get("status", SUCCESS))

    @property
    def message(self) -> str:
        return str(self.stats.get("message", ""))


def _initial_array(initial) -> np.ndarray:
    if isinstance(initial, Initial):
        return initial.as_array()
    y0 = np.asarray(initial, dtype=float)
    if y0.shape != (4,):
        raise ValueError(f"initial: expected shape (4,) (z, zdot, phi, phidot), got {y0.shape}")
    return y0


def _sample_chunks(time: TimeGrid):
    """Yield (first index, sample times) in chunks of at most CHUNK."""
    n = time.n_samples
    for i0 in range(0, n, CHUNK):
        idx = np.arange(i0, min(n, i0 + CHUNK))
        # the last grid time may exceed `end` by rounding; integration stops at end
        yield i0, np.minimum(time.sample_time(idx), time.end)


def _runner(params, initial, time: TimeGrid, solver: SolverOptions, outputs: Outputs) -> Integrator:
    want = ("z" in outputs.extrema, "phi" in outputs.extrema)
    return Integrator(params, _initial_array(initial), time.start, time.end, rtol=solver.rtol,
                      atol=solver.atol, method=solver.method, max_steps=solver.max_steps,
                      extrema=want)


def _drive(integ: Integrator, time: TimeGrid, want_series: bool, on_samples, on_extrema):
    """Run to the end, handing every chunk of samples and extrema to the callbacks."""
    chunks = _sample_chunks(time) if want_series else iter(())
    pending = None  # (index of first sample, sample times) not yet reached
    while True:
        interrupt.check()   # a signal stops the run between chunks, even if its exception was swallowed
        if pending is None:
            pending = next(chunks, None)
        times = pending[1] if pending is not None else None
        samples, ext = integ.run(times)
        if len(samples):
            on_samples(times[:len(samples)], samples)
        on_extrema(ext)
        if pending is not None:
            rest = pending[1][len(samples):]
            pending = (pending[0] + len(samples), rest) if len(rest) else None
        if integ.done:
            return


def simulate(params, initial, time: TimeGrid, solver: SolverOptions = SolverOptions(),
             outputs: Outputs = Outputs()) -> Trajectory:
    """Integrate eqs. (13)-(14) over ``time`` and return the asked outputs in memory.

    ``params`` a ``Params``; ``initial`` an ``Initial`` or (4,) array
    (z, zdot, phi, phidot). A run that stops early (1 + z <= 0, non-finite
    values, max_steps) returns what was computed, with ``complete=False`` and
    the reason in ``stats``.
    """
    integ = _runner(params, initial, time, solver, outputs)
    ts, blocks = [], []
    ext = {"z": ([], []), "phi": ([], [])}

    def on_samples(t, s):
        ts.append(t)
        blocks.append(s)

    def on_extrema(found):
        for name, (et, ev) in zip(("z", "phi"), found):
            if len(et):
                ext[name][0].append(et)
                ext[name][1].append(ev)

    _drive(integ, time, bool(outputs.series), on_samples, on_extrema)
    t = np.concatenate(ts) if ts else np.empty(0)
    data = np.concatenate(blocks) if blocks else np.empty((0, 4))
    series = {name: data[:, SERIES.index(name)].copy() for name in outputs.series}
    extrema = {name: (np.concatenate(ext[name][0]) if ext[name][0] else np.empty(0),
                      np.concatenate(ext[name][1]) if ext[name][1] else np.empty(0))
               for name in outputs.extrema}
    return Trajectory(t=t, series=series, extrema=extrema, final=integ.y, t_final=integ.t,
                      stats=integ.stats(), complete=integ.status == SUCCESS)


def _require_time(scene) -> TimeGrid:
    return scene.require_time("simulate")


def simulate_scene(scene) -> Trajectory:
    """:func:`simulate` with everything taken from a validated ``Scene``."""
    return simulate(scene.params, scene.initial, _require_time(scene), scene.solver, scene.outputs)


def run_attrs(stats: dict, complete: bool, t_final: float, final, solver) -> dict:
    """Attributes describing how a run went (for output files)."""
    s = stats
    return {"complete": bool(complete), "status": int(s["status"]), "message": str(s["message"]),
            "steps": int(s["steps"]), "rejected": int(s["rejected"]), "nfev": int(s["nfev"]),
            "t_final": float(t_final), "final_state": np.asarray(final, dtype=float),
            "method": solver.method, "rtol": solver.rtol, "atol": solver.atol,
            "max_steps": solver.max_steps}


@dataclass(frozen=True)
class TrajectoryStream:
    """A run of a scene, to be streamed into a file: ``io_hdf5.write(path, stream, scene, command)``.

    :meth:`run` integrates the scene and hands every chunk of samples and of extrema
    to the writer's callbacks as they come, so that memory stays flat however long the
    run. It returns a Trajectory with the statistics (``stats["extrema_found"]`` counts
    the extrema written per name), the extrema when ``keep_extrema``, and the series
    decimated to at most ``keep_points`` samples (none when 0), enough for a plot
    without holding a long run in memory.
    """

    scene: Scene                # with a time section
    keep_points: int = 0
    keep_extrema: bool = True

    def initial_attrs(self) -> dict:
        return {f"initial_{k}": v for k, v in zip(SERIES, _initial_array(self.scene.initial))}

    def run_attrs(self, traj: "Trajectory") -> dict:
        return run_attrs(traj.stats, traj.complete, traj.t_final, traj.final, self.scene.solver)

    def run(self, on_series, on_extrema) -> "Trajectory":
        """Integrate; ``on_series(t, {name: values})`` per chunk of samples of the asked
        series, ``on_extrema(name, times, values)`` per chunk of asked extrema."""
        scene = self.scene
        time = _require_time(scene)
        outputs = scene.outputs
        integ = _runner(scene.params, scene.initial, time, scene.solver, outputs)
        stride = max(1, math.ceil(time.n_samples / self.keep_points)) if self.keep_points else 0
        kept_t, kept = [], []
        ext = {"z": ([], []), "phi": ([], [])}
        counter = {"n": 0}
        found_n = {name: 0 for name in outputs.extrema}

        def on_samples(t, s):
            on_series(t, {name: s[:, SERIES.index(name)] for name in outputs.series})
            if stride:
                i0 = counter["n"]
                sel = np.arange((-i0) % stride, len(t), stride)
                kept_t.append(t[sel])
                kept.append(s[sel])
            counter["n"] += len(t)

        def on_found(found):
            for name, (et, ev) in zip(("z", "phi"), found):
                if name in outputs.extrema and len(et):
                    on_extrema(name, et, ev)
                    found_n[name] += len(et)
                    if self.keep_extrema:
                        ext[name][0].append(et)
                        ext[name][1].append(ev)

        _drive(integ, time, bool(outputs.series), on_samples, on_found)
        stats = integ.stats()
        stats["extrema_found"] = dict(found_n)
        data = np.concatenate(kept) if kept else np.empty((0, 4))
        return Trajectory(
            t=np.concatenate(kept_t) if kept_t else np.empty(0),
            series={name: data[:, SERIES.index(name)].copy() for name in outputs.series} if stride else {},
            extrema={name: (np.concatenate(ext[name][0]) if ext[name][0] else np.empty(0),
                            np.concatenate(ext[name][1]) if ext[name][1] else np.empty(0))
                     for name in outputs.extrema},
            final=integ.y, t_final=integ.t, stats=stats, complete=integ.status == SUCCESS)
