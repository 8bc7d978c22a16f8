"""Documented limits of what a scene may ask for, and the size of what it makes.

One place for every bound that keeps a scene from asking for unbounded memory,
disk or time, and for the ranges within which the numerics are checked to be
right (tests/stress/). The README's scene tables quote these values; a value
outside them is refused with one line naming the key, the value and the range.

:func:`estimate_output_bytes` is what a command compares with its output-size
limit before any work is done.
"""

from __future__ import annotations

import math

# --------------------------------------------------------------------------- scene files

#: Largest scene file read (bytes). A scene is a few hundred bytes; this leaves room for
#: long comments and family lists while refusing /dev/zero-like inputs.
MAX_SCENE_BYTES = 1_000_000

#: Largest number of YAML nodes a scene may expand to once aliases are followed.
#: A scene holds a few dozen; an alias bomb ("billion laughs") expands to 10^9.
MAX_YAML_NODES = 100_000

#: Deepest nesting of YAML collections (the scene vocabulary needs 3: map.x.num).
MAX_YAML_DEPTH = 20

#: Longest rendering of a user's value echoed in a message (characters).
MAX_ECHO_CHARS = 120

#: Target spacing of the output grid of the slow flow (dimensionless time; ``modulate``
#: thins the scene's grid to it, ``modulation.slow_times``).
#: The fast periods are 2 pi and 2 pi / w; the envelopes change on the scale
#: 1 / |nu_i| (~ 50 for the paper's scenes), so a spacing of 1 resolves them
#: with cubic interpolation to ~1e-7 relative, at 1/20 of the samples of a
#: full-ODE grid with dt = 0.05.
SLOW_SPACING = 1.0

# --------------------------------------------------------------------------- numbers

#: Largest magnitude of any system parameter (frequencies, amplitudes, damping).
#: The steady solver is checked over the whole range (tests/stress/test_steady_range.py).
PARAM_MAX = 1e4

#: Smallest non-zero magnitude of an amplitude or a damping coefficient (c1, c2, f1, f2,
#: rx, ry); zero itself is allowed. Below it the forcing F_i underflows in the squared
#: terms of the eliminated polynomial and a state could be lost.
PARAM_MIN_NONZERO = 1e-12

#: Smallest frequency ratio w (w -> 0 is checked down to this value).
W_MIN = 1e-3

#: Largest magnitude of an initial value z(0), z'(0), phi(0), phi'(0).
INITIAL_MAX = 1e3

#: Largest magnitude of time.start and time.end.
TIME_MAX = 1e7

#: Largest number of output samples of a time grid (samples, or (end - start) / dt + 1).
MAX_SAMPLES = 10_000_000

#: Largest step budget solver.max_steps.
MAX_STEPS = 10_000_000_000

#: Largest number of points of one sweep axis, of a whole map, and of a family.
MAX_AXIS_NUM = 1_000_000
MAX_MAP_POINTS = 4_000_000

#: Largest map of a model whose solver is not certified complete (the second orders): its
#: states are continued over the whole grid (``sweeps.count_map``), so they are held for
#: every point, about 0.5 kB each (some 50 MB here; the solve itself, a few ms per point,
#: takes minutes).
MAX_CONTINUED_MAP_POINTS = 100_000
MAX_FAMILY = 1_000

#: Amplitudes and damping (the keys for which PARAM_MIN_NONZERO holds).
SMALL_OR_ZERO = ("c1", "c2", "f1", "f2", "rx", "ry")


def param_range(name: str) -> tuple[float, float]:
    """(lowest, highest) allowed value of a scene parameter (sigma1, sigma2 included)."""
    if name in ("sigma1", "sigma2"):
        return -PARAM_MAX, PARAM_MAX
    if name == "w":
        return W_MIN, PARAM_MAX
    return 0.0, PARAM_MAX


def param_expected(name: str) -> str:
    """Human wording of :func:`param_range` (with the non-zero floor where it applies)."""
    lo, hi = param_range(name)
    text = f"a value in [{lo:g}, {hi:g}]"
    if name in SMALL_OR_ZERO:
        text = f"0 or a value in [{PARAM_MIN_NONZERO:g}, {hi:g}]"
    return text


def param_ok(name: str, value: float) -> bool:
    lo, hi = param_range(name)
    if not (lo <= value <= hi):
        return False
    return not (name in SMALL_OR_ZERO and 0 < value < PARAM_MIN_NONZERO)


# --------------------------------------------------------------------------- names, batches, workers

#: Longest file name (one path component, UTF-8 bytes) an output may have: the file
#: systems' 255 less room for the temporary name ``.NAME.PID.RANDOM.part`` written first.
MAX_NAME_BYTES = 200

#: Longest output path (UTF-8 bytes), under Linux's PATH_MAX of 4096.
MAX_PATH_BYTES = 4000

#: Most points of one batch (grid or list), checked before the grid is expanded (preparing
#: the points, each scene validated and its name rendered, takes about 0.5 ms per point).
MAX_BATCH_POINTS = 50_000

#: Most worker processes per core available (``--jobs``): beyond it processes only compete.
MAX_JOBS_PER_CORE = 4

#: Most random starts of ``verify --starts`` and verified values of ``sweep --verify-num``
#: (each one a full-ODE run of up to ``--t-max``).
MAX_STARTS = 10_000

#: Default of ``--wait-workers``: seconds a run on a Dask cluster waits while the cluster
#: has no worker (at the start, or after every worker left) before it gives up.
WAIT_WORKERS_S = 60.0

#: Seconds to reach a Dask scheduler before an address is refused.
CONNECT_S = 3.0

# --------------------------------------------------------------------------- output size

#: Default of ``--max-output-gb``: the largest estimated output (file, or memory without
#: one) a command starts to make, in gigabytes (10^9 bytes). Overridable per run.
MAX_OUTPUT_GB = 4.0

_F8 = 8


#: Points per direction of one fold or Hopf curve before it is given up (``curves.MAX_POINTS``).
CURVE_MAX_POINTS = 2000
#: Seeding lines of the curves across the box, along each axis (``curves.SEED_LINES``).
CURVE_SEED_LINES = (8, 8)

#: Columns of one verify run in a file (prediction, initial state, measurement, verdict, ...).
_VERIFY_COLUMNS = 48
#: Envelope samples a verify run keeps (t, a1, a2): at most one per period of the slower
#: excitation over the default cap of 800 periods (``attractor.Settle``).
_VERIFY_ENVELOPE = 800


#: What an HDF5 file holds besides its arrays, at most: superblock, groups, a header of a
#: few hundred bytes per dataset and its attributes (a pendres file has a few dozen datasets
#: and attributes; the scene's text, stored as an attribute, is counted separately).
FILE_OVERHEAD_BYTES = 96 * 1024

#: Growth of a chunked (streamed) dataset over its data: the chunk index and the last,
#: partly filled chunk (measured: 4.5 % for a 5e5-sample run; bounded here by 10 %).
CHUNKED_FACTOR = 1.1


def estimate_output_bytes(scene, command: str, starts: int = 8) -> int:
    """An upper bound, in bytes, of what ``command`` stores for ``scene`` (an HDF5 file or,
    without one, memory), before any work is done: the arrays plus
    :data:`FILE_OVERHEAD_BYTES` and the scene's text.

    ``simulate``: the sampled series and t, chunked (:data:`CHUNKED_FACTOR`); the extrema
    are not known before the run (a few per period): the streaming writer checks the room
    left before each chunk instead. ``modulate``: t, a1, a2, theta1, theta2 on the thinned
    slow-flow grid. ``verify``: one row per run (seven states, rest and ``starts`` random
    starts) with the envelope each run keeps. ``curves``: one curve per seeding line and kind,
    each of ``CURVE_MAX_POINTS`` points both ways. ``steady``: seven states. ``sweep``: seven branches of four
    amplitudes/phases and two flags per point of the requested grid, per family member
    (refinement points, more branches and cycle branches are known only after the run; the
    file is built in memory and its exact size is checked against the free space before
    it is written). ``map``: two small-integer counts per point.
    """
    extra = FILE_OVERHEAD_BYTES + 2 * len((getattr(scene, "source", "") or "").encode("utf-8"))
    if command in ("simulate", "modulate"):
        time = scene.time
        if time is None:
            return 0
        n = time.n_samples
        if command == "simulate":
            return int(math.ceil(CHUNKED_FACTOR * n * (len(scene.outputs.series) + 1) * _F8)) + extra
        span = time.end - time.start
        spacing = span / (n - 1) if time.samples is not None else time.dt
        stride = max(1, int(math.floor(SLOW_SPACING / spacing * (1 + 1e-12))))
        return (-(-n // stride) + 1) * 5 * _F8 + extra
    if command == "verify":
        runs = 7 + 1 + int(starts)
        return runs * (_VERIFY_COLUMNS + 3 * _VERIFY_ENVELOPE) * _F8 + extra
    if command == "curves":
        return sum(CURVE_SEED_LINES) * 2 * (2 * CURVE_MAX_POINTS) * 9 * _F8 + extra
    if command == "steady":
        return 7 * (4 + 4 + 2 * 4) * _F8 + extra
    if command == "sweep":
        if scene.sweep is None:
            return 0
        members = len(scene.family[1]) if scene.family else 1
        per_point = 7 * (4 * _F8 + 2) + 4
        return members * scene.sweep.num * per_point + extra
    if command == "map":
        if scene.map is None:
            return 0
        return scene.map[0].num * scene.map[1].num * 4 + extra
    raise ValueError(f"unknown command {command!r}")
