"""Frozen, validated parameter records.

Every record checks its own values on construction, so a record that exists is
a record that is physically meaningful. The names are the paper's symbols
(eqs. (11)-(12), (15), (35)); they are the public vocabulary of scenes, output
files and docs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from . import limits as L
from .errors import MISSING_SECTION, SceneError

SERIES = ("z", "zdot", "phi", "phidot")
EXTREMA_SERIES = ("z", "phi")
METHODS = ("dop853", "dopri5")

#: Sane ranges of the solver tolerances (inclusive).
RTOL_RANGE = (1e-14, 1e-2)
ATOL_RANGE = (1e-18, 1e-2)


def _check(key: str, value, ok: bool, expected: str) -> None:
    if not ok:
        raise SceneError(key, value, expected)


def _finite(key: str, value) -> float:
    _check(key, value, isinstance(value, (int, float)) and not isinstance(value, bool),
           "a number")
    _check(key, value, math.isfinite(value), "a finite number")
    return float(value)


@dataclass(frozen=True)
class Params:
    """Dimensionless system parameters of eqs. (13)-(14).

    ``px = 1 + sigma1`` and ``p2 = w + sigma2`` (eq. (35)); the detunings are
    derived properties so that each fact lives in one place.
    """

    w: float
    c1: float = 0.0
    c2: float = 0.0
    f1: float = 0.0
    f2: float = 0.0
    p1: float = 0.0
    p2: float | None = None
    rx: float = 0.0
    px: float = 1.0
    ry: float = 0.0
    py: float = 0.0

    def __post_init__(self):
        if self.p2 is None:
            object.__setattr__(self, "p2", self.w)
        for f in fields(self):
            object.__setattr__(self, f.name, _finite(f"params.{f.name}", getattr(self, f.name)))
        _check("params.w", self.w, self.w > 0, "w > 0 (ratio of natural frequencies)")
        for name in ("c1", "c2"):
            v = getattr(self, name)
            _check(f"params.{name}", v, v >= 0, f"{name} >= 0 (damping cannot be negative)")
        for name in ("rx", "ry"):
            v = getattr(self, name)
            _check(f"params.{name}", v, v >= 0, f"{name} >= 0 (an amplitude)")
        for name in ("p1", "p2", "px", "py"):
            v = getattr(self, name)
            _check(f"params.{name}", v, v >= 0, f"{name} >= 0 (a frequency)")
        for f in fields(self):
            v = getattr(self, f.name)
            _check(f"params.{f.name}", v, L.param_ok(f.name, v),
                   L.param_expected(f.name) + " (the range over which pendres is checked)")

    @property
    def sigma1(self) -> float:
        return self.px - 1.0

    @property
    def sigma2(self) -> float:
        return self.p2 - self.w

    def replace(self, **changes) -> "Params":
        """A copy with some values changed; ``sigma1``/``sigma2`` set px/p2."""
        values = self.as_dict()
        if "sigma1" in changes:
            changes["px"] = 1.0 + changes.pop("sigma1")
        if "sigma2" in changes:
            w = changes.get("w", self.w)
            changes["p2"] = w + changes.pop("sigma2")
        elif "w" in changes and "p2" not in changes:
            # keep the detuning, which is what a user sweeping w means
            changes["p2"] = changes["w"] + self.sigma2
        values.update(changes)
        return Params(**values)

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def attrs(self) -> dict[str, float]:
        """Every parameter, detunings included (for output-file attributes), as the scene
        said them: the detunings are the shortest decimals that give px and p2 (a scene's
        ``sigma1: -0.005`` is stored as -0.005, not px - 1 = -0.0050000000000000044)."""
        d = self.as_dict()
        d["sigma1"] = _shortest_offset(self.px, 1.0)
        d["sigma2"] = _shortest_offset(self.p2, self.w)
        return d


def _shortest_offset(total: float, base: float) -> float:
    """The shortest decimal d with ``base + d == total`` in floating point: the offset a
    scene gave when it set ``total`` through it (eq. (35): px = 1 + sigma1, p2 = w + sigma2)."""
    raw = total - base
    for digits in range(1, 18):
        d = float(f"{raw:.{digits}g}")
        if base + d == total:
            return d
    return raw


@dataclass(frozen=True)
class Initial:
    """Initial state of eq. (15): z(0), z'(0), phi(0), phi'(0)."""

    z: float = 0.0
    zdot: float = 0.0
    phi: float = 0.0
    phidot: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, _finite(f"initial.{f.name}", getattr(self, f.name)))
        _check("initial.z", self.z, 1.0 + self.z > 0, "z > -1 (the spring length 1 + z must be positive)")
        for f in fields(self):
            v = getattr(self, f.name)
            _check(f"initial.{f.name}", v, abs(v) <= L.INITIAL_MAX,
                   f"a value in [-{L.INITIAL_MAX:g}, {L.INITIAL_MAX:g}]")

    def as_array(self):
        import numpy as np
        return np.array([self.z, self.zdot, self.phi, self.phidot], dtype=float)


@dataclass(frozen=True)
class TimeGrid:
    """Integration interval and output sampling.

    Exactly one of ``samples`` (number of equally spaced output times, ends
    included) and ``dt`` (output spacing) defines the grid.
    """

    end: float
    start: float = 0.0
    samples: int | None = None
    dt: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "start", _finite("time.start", self.start))
        object.__setattr__(self, "end", _finite("time.end", self.end))
        for name in ("start", "end"):
            v = getattr(self, name)
            _check(f"time.{name}", v, abs(v) <= L.TIME_MAX, f"a time in [-{L.TIME_MAX:g}, {L.TIME_MAX:g}]")
        _check("time.end", self.end, self.end > self.start, f"end > start (start = {self.start:g})")
        if self.samples is not None and self.dt is not None:
            raise SceneError("time.dt", self.dt, "only one of time.samples and time.dt")
        if self.samples is not None:
            _check("time.samples", self.samples,
                   isinstance(self.samples, int) and not isinstance(self.samples, bool),
                   "an integer")
            _check("time.samples", self.samples, 2 <= self.samples <= L.MAX_SAMPLES,
                   f"an integer >= 2 and <= {L.MAX_SAMPLES} (pendres.limits.MAX_SAMPLES)")
        else:
            dt = 0.1 if self.dt is None else self.dt
            dt = _finite("time.dt", dt)
            _check("time.dt", dt, dt > 0, "dt > 0")
            _check("time.dt", dt, dt <= self.end - self.start,
                   f"dt <= end - start ({self.end - self.start:g})")
            n = (self.end - self.start) / dt + 1
            _check("time.dt", dt, n <= L.MAX_SAMPLES,
                   f"dt >= {(self.end - self.start) / (L.MAX_SAMPLES - 1):.6g}: (end - start) / dt + 1 = "
                   f"{n:.3g} samples, more than the limit {L.MAX_SAMPLES} (pendres.limits.MAX_SAMPLES)")
            object.__setattr__(self, "dt", dt)

    @property
    def n_samples(self) -> int:
        if self.samples is not None:
            return self.samples
        return int(math.floor((self.end - self.start) / self.dt * (1 + 1e-12))) + 1

    def sample_time(self, i):
        """Time of sample ``i`` (array-friendly)."""
        if self.samples is not None:
            return self.start + (self.end - self.start) * (i / (self.samples - 1))
        return self.start + self.dt * i


@dataclass(frozen=True)
class SolverOptions:
    """Options of the adaptive integrator used by ``simulate``."""

    rtol: float = 1e-9
    atol: float = 1e-12
    max_steps: int = 50_000_000
    method: str = "dop853"

    def __post_init__(self):
        for name, (lo, hi) in (("rtol", RTOL_RANGE), ("atol", ATOL_RANGE)):
            v = _finite(f"solver.{name}", getattr(self, name))
            _check(f"solver.{name}", v, lo <= v <= hi, f"a tolerance in [{lo:g}, {hi:g}]")
            object.__setattr__(self, name, v)
        _check("solver.max_steps", self.max_steps,
               isinstance(self.max_steps, int) and not isinstance(self.max_steps, bool)
               and 1 <= self.max_steps <= L.MAX_STEPS, f"an integer >= 1 and <= {L.MAX_STEPS}")
        _check("solver.method", self.method, self.method in METHODS, "one of " + ", ".join(METHODS))


@dataclass(frozen=True)
class Outputs:
    """What a scene wants out. What is not asked for is neither computed nor stored."""

    series: tuple[str, ...] = SERIES
    extrema: tuple[str, ...] = ()

    def __post_init__(self):
        for name, allowed in (("series", SERIES), ("extrema", EXTREMA_SERIES)):
            v = getattr(self, name)
            _check(f"outputs.{name}", v, isinstance(v, (list, tuple)), "a list")
            for item in v:
                _check(f"outputs.{name}", item, item in allowed, "names from " + ", ".join(allowed))
            _check(f"outputs.{name}", list(v), len(set(v)) == len(v), "names without repeats")
            object.__setattr__(self, name, tuple(v))


#: Orders of the expansion a scene may ask for (scene key ``order``).
ORDERS = (1, 2)


def model_ident(name: str, order: int = 1) -> str:
    """The one spelling of a model variant: ``name`` at order 1, ``name@order`` otherwise."""
    return name if order == 1 else f"{name}@{order}"


def split_ident(ident: str) -> tuple[str, int]:
    """(name, order) of a :func:`model_ident` (an unknown order suffix is kept in the name)."""
    name, sep, order = str(ident).rpartition("@")
    if sep and order.isdigit():
        return name, int(order)
    return str(ident), 1


@dataclass(frozen=True)
class Scene:
    """One validated scene: the parameters plus what the commands need."""

    params: Params
    initial: Initial = field(default_factory=Initial)
    time: TimeGrid | None = None
    solver: SolverOptions = field(default_factory=SolverOptions)
    coefficients: str = "derived"
    model: str = "primary"      # the slow-flow model (pendres.models.MODELS; checked by config)
    order: int = 1              # order of the expansion (ORDERS; the variant is checked by config)
    outputs: Outputs = field(default_factory=Outputs)
    sweep: "Axis | None" = None
    family: "tuple[str, tuple[float, ...]] | None" = None
    map: "tuple[Axis, Axis] | None" = None
    source: str = ""
    path: str | None = None

    def __post_init__(self):
        if self.map is not None:
            x, y = self.map
            _check("map.y.num", y.num, x.num * y.num <= L.MAX_MAP_POINTS,
                   f"map.x.num * map.y.num <= {L.MAX_MAP_POINTS} (got {x.num} * {y.num} = "
                   f"{x.num * y.num} points)")
        if self.family is not None:
            name, values = self.family
            _check(f"sweep.family.{name}", len(values), len(values) <= L.MAX_FAMILY,
                   f"at most {L.MAX_FAMILY} values")
            for v in values:
                _check(f"sweep.family.{name}", v, L.param_ok(name, v), L.param_expected(name))

    @property
    def model_ref(self) -> str:
        """The scene's model variant (case and order) as ``pendres.models.get`` takes it."""
        return model_ident(self.model, self.order)

    def require_time(self, command: str) -> "TimeGrid":
        """The time section, which ``command`` needs (the one check of its presence)."""
        if self.time is None:
            raise SceneError("time", MISSING_SECTION,
                             f"a mapping with at least 'end' ({command} integrates over a time interval)")
        return self.time


#: Scene parameters a sweep or map may vary (the detunings included).
#: Pairs of parameters that are one degree of freedom: px = 1 + sigma1, p2 = w + sigma2
#: (eq. (35)). Setting one sets the other, so they cannot be two axes of a map or a
#: sweep and its family.
DEPENDENT = (frozenset({"sigma1", "px"}), frozenset({"sigma2", "p2"}))

SWEEPABLE = ("w", "c1", "c2", "f1", "f2", "p1", "p2", "rx", "px", "ry", "py", "sigma1", "sigma2")


@dataclass(frozen=True)
class Axis:
    """One swept parameter: ``num`` equally spaced values from ``start`` to ``stop``."""

    parameter: str
    start: float
    stop: float
    num: int
    key: str = "sweep"

    def __post_init__(self):
        _check(f"{self.key}.parameter", self.parameter, self.parameter in SWEEPABLE,
               "one of " + ", ".join(SWEEPABLE))
        object.__setattr__(self, "start", _finite(f"{self.key}.from", self.start))
        object.__setattr__(self, "stop", _finite(f"{self.key}.to", self.stop))
        _check(f"{self.key}.to", self.stop, self.stop != self.start, "a value different from 'from'")
        _check(f"{self.key}.num", self.num,
               isinstance(self.num, int) and not isinstance(self.num, bool)
               and 2 <= self.num <= L.MAX_AXIS_NUM, f"an integer >= 2 and <= {L.MAX_AXIS_NUM}")
        if self.parameter in SWEEPABLE:
            # magnitudes only: the sign of each value is checked by the Params it makes
            lo, hi = L.param_range(self.parameter)
            for name, v in (("from", self.start), ("to", self.stop)):
                _check(f"{self.key}.{name}", v, v < lo or L.param_ok(self.parameter, v),
                       f"{L.param_expected(self.parameter)} (the range of {self.parameter})")

    def values(self):
        import numpy as np
        return np.linspace(self.start, self.stop, self.num)
