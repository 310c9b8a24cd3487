"""The batch kinematic engine: the `kinematic` level over many cases in a few C calls.

The law, the supervisor and the unicycle step are the FMU's C core (`fmu/src/tfl_core.c`),
which agrees with the Python core bit for bit (the back-to-back tests); `tfl_batch.c` adds
the run loop of `harness.sim.runner.simulate` around it (`tfl_batch_run`) and the per-step
reductions of `metrics.reduce_run` (`tfl_batch_reduce`: the same arithmetic, the same bits).
The runs are then judged by the same `evaluate` and `judge` as a scalar run, handed those
reductions, so a batch run's `RunResult` is the scalar one's (tests hold them equal step by
step, and the reductions equal bit for bit).

Why C rather than numpy in lock-step: measured on this 2-core machine, a numpy lock-step of
the law and the unicycle alone (no supervisor, no recording) reaches about 10 M control
periods per second at 1000 scenarios; the C loop 16-22 M/s (three sin/cos per step bound it),
its reductions add ~20 ns a step, the Python judging ~40 us a run. `iter_batch` overlaps them:
worker threads run the C calls of the next chunks (ctypes releases the GIL) while the
caller's thread judges.

The shared library is compiled on first use with the C compiler the FMUs need (flags of
`harness.fmu.build.C_FLAGS`), into `<build>/batch/`, keyed by a hash of its sources.
"""

from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from collections import deque
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from harness.cases.levels import control_steps
from harness.cases.loader import Case
from harness.core.controller import ControllerParams
from harness.core.metrics import RunSteps, SegmentSteps, Trajectory, advancing_window, steps_per_segment
from harness.errors import BackendError, SimulationDiverged
from harness.fmu.core_structs import MAX_WAYPOINTS, NOT_TFL_PARAMS, TflParams, tfl_params_array
from harness.paths import build_dir, data_path
from harness.plants.kinematic import MAX_POSE, MAX_TURN_PER_STEP, make_plant
from harness.sim.runner import RunResult, case_stop, judged, stop_message

#: The scenarios of one C call share arrays of (scenarios x steps); this bounds them (bytes): small
#: enough to stay in cache (measured: 64 MB chunks ran at 7 M steps/s, 2-4 MB at 10-11 M/s).
CHUNK_BYTES = 4 * 2**20
_SOURCE = Path(__file__).resolve().parent / "tfl_batch.c"
_OPT_FLAGS = "-O2"
_library = None
_DEFAULT_PARAMS = {f.name: f.default for f in dataclasses.fields(ControllerParams) if f.default is not dataclasses.MISSING}
#: The settings the C core takes: TflParams' fields, and the period (the step of every call).
_LAW_FIELDS = frozenset(name for name, _ in TflParams._fields_) | set(NOT_TFL_PARAMS)
#: (name, default) of the settings beyond the law's; a field without a default gets a value
#: no setting equals.
_OTHER_SETTINGS = tuple(
    (f.name, _DEFAULT_PARAMS.get(f.name, object())) for f in dataclasses.fields(ControllerParams) if f.name not in _LAW_FIELDS
)


def _core_sources() -> tuple[Path, Path, Path]:
    src = data_path("fmu") / "src"
    return src / "tfl_core.c", src / "tfl_core.h", _SOURCE


def _compiler() -> str:
    for cc in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cc and shutil.which(cc):
            return cc
    raise BackendError("cannot build the batch engine: no C compiler found (install gcc or clang, or set CC)")


def library_path() -> Path:
    """Where the compiled engine lives: one file per version of its sources and flags."""
    from harness.fmu.build import C_FLAGS

    digest = hashlib.sha256()
    for path in _core_sources():
        digest.update(path.read_bytes())
    digest.update(f"{C_FLAGS} {_OPT_FLAGS} {sys.platform}".encode())
    return build_dir() / "batch" / f"libtflbatch-{digest.hexdigest()[:16]}.so"


def _build(target: Path) -> None:
    from harness.fmu.build import C_FLAGS

    core_c, core_h, batch_c = _core_sources()
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".so")
    os.close(fd)
    cmd = [_compiler(), *_OPT_FLAGS.split(), *C_FLAGS.split(), "-std=c99", "-fPIC", "-shared", f"-I{core_h.parent}"]
    cmd += [str(batch_c), str(core_c), "-lm", "-o", tmp]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        os.unlink(tmp)
        first = (proc.stderr.strip().splitlines() or ["(no output)"])[0]
        raise BackendError(f"cannot build the batch engine: {' '.join(cmd[:1])} failed: {first}")
    os.replace(tmp, target)  # whole or not at all, whoever else builds it at the same time


def load_library() -> ctypes.CDLL:
    """The compiled batch engine, built first when missing."""
    global _library
    if _library is None:
        path = library_path()
        if not path.is_file():
            _build(path)
        lib = ctypes.CDLL(str(path))
        ptr = np.ctypeslib.ndpointer
        f64, i32, i64 = (ptr(t, flags="C_CONTIGUOUS") for t in (np.float64, np.int32, np.int64))
        lib.tfl_batch_run.restype = None
        lib.tfl_batch_run.argtypes = [ctypes.c_int, i32, f64, f64, ctypes.POINTER(TflParams), f64, f64, i64, ctypes.c_long]
        lib.tfl_batch_run.argtypes += [f64, f64, f64, f64, f64, i64, i64, i64, i32]
        lib.tfl_batch_reduce.restype = None
        lib.tfl_batch_reduce.argtypes = [ctypes.POINTER(TflBatchReduction), ctypes.c_int, i64]
        _library = lib
    return _library


def supports(case: Case, fidelity: str = "kinematic") -> bool:
    """True when the batch engine runs `case` exactly as the scalar engine would: the kinematic
    level, a path within the C core's capacity, and no controller setting beyond the law's
    (a setting a later core adds, e.g. a corner strategy, runs on the scalar engine until the C
    core has it)."""
    if fidelity != "kinematic" or len(case.path) > MAX_WAYPOINTS:
        return False
    params = case.controller
    return all(getattr(params, name) == default for name, default in _OTHER_SETTINGS)


def _first_stop(
    case: Case, x: np.ndarray, y: np.ndarray, theta: np.ndarray, active: np.ndarray, start: int = 0
) -> tuple[int, str] | None:
    """(step, reason) of the first step where the scalar loop's stop predicate ends the run, or None.

    The predicate itself (`runner.case_stop`) decides, called in step order; numpy only skips
    the steps where it cannot hold: it needs the robot past its active segment's end circle
    (eta > l + r, `metrics.waypoint_unreachable`), here with a margin of 1e-9 m to spare;
    segment by segment, over the steps each was active at, from step `start` on (before it
    none is past: the C reduction found the first that is)."""
    r = case.controller.switch_radius
    x, y, theta, active = x[start:], y[start:], theta[start:], active[start:]
    past = []
    for seg, (steps, idx) in zip(case.segments, steps_per_segment(active, len(case.segments))):
        eta = seg.mx * x[steps] + seg.my * y[steps] + seg.n
        if eta.size and eta.max() > seg.length + r - 1e-9:
            hits = np.flatnonzero(eta > seg.length + r - 1e-9)
            past.append(hits + idx.start if isinstance(idx, range) else idx[hits])
    if not past:
        return None
    stop = case_stop(case)
    for k in np.sort(np.concatenate(past)):
        reason = stop(int(active[k]), float(x[k]), float(y[k]), float(theta[k]))
        if reason is not None:
            return start + int(k), reason
    return None


def _within_bounds(turn_min: float, turn_max: float, pose_min: float, pose_max: float) -> bool:
    """Every step within the kinematic plant's bounds, given the extremes of omega * h and of
    x + y + theta (NaN fails the test)."""
    return -MAX_TURN_PER_STEP < turn_min and turn_max < MAX_TURN_PER_STEP and -MAX_POSE < pose_min and pose_max < MAX_POSE


def _divergence(case: Case, x, y, theta, v, omega) -> SimulationDiverged | None:
    """The SimulationDiverged the scalar engine raises for this run, or None.

    The kinematic plant refuses a step that turns the robot absurdly far or leaves the pose's
    range (`plants.kinematic`); numpy finds the first step that can, and the plant itself,
    put at that step's state, decides and words it."""
    h = case.controller.period
    turn = omega[:-1] * h
    after = x[1:] + y[1:] + theta[1:]
    if not turn.size:
        return None
    # every step within both bounds (the extremes are): nothing to find
    if _within_bounds(turn.min(), turn.max(), after.min(), after.max()):
        return None
    with np.errstate(invalid="ignore"):
        bad = ~((-MAX_TURN_PER_STEP < turn) & (turn < MAX_TURN_PER_STEP)) | ~((-MAX_POSE < after) & (after < MAX_POSE))
    if not bad.any():
        return None
    k = int(np.argmax(bad))
    plant = make_plant(case)
    plant.pose, plant.steps = (float(x[k]), float(y[k]), float(theta[k])), k
    try:
        plant.step(float(v[k]), float(omega[k]))
    except SimulationDiverged as exc:
        return exc
    return None


@dataclasses.dataclass
class _Chunk:
    """The C loop's output for a chunk of cases (rows of (scenarios x steps) arrays) and its
    reduction over the whole runs."""

    cases: Sequence[Case]
    xs: np.ndarray
    ys: np.ndarray
    ths: np.ndarray
    vs: np.ndarray
    ws: np.ndarray
    act: np.ndarray
    length: np.ndarray
    goal: np.ndarray
    reduced: _Reduction | None


def _simulate(cases: Sequence[Case], reduce: bool = True) -> _Chunk:
    """The runs of `cases` in one C call, and (`reduce`) their reductions in another. Only
    numpy and ctypes, which releases the GIL during the calls: a worker thread runs it while
    the caller's thread judges the previous chunk."""
    lib = load_library()
    n = len(cases)
    n_wp = np.array([len(c.path) for c in cases], dtype=np.int32)
    wp_x = np.zeros((n, MAX_WAYPOINTS))
    wp_y = np.zeros((n, MAX_WAYPOINTS))
    for i, c in enumerate(cases):
        pts = np.asarray(c.path, dtype=np.float64)
        wp_x[i, : len(pts)] = pts[:, 0]
        wp_y[i, : len(pts)] = pts[:, 1]
    params = tfl_params_array([c.controller for c in cases])
    pose = np.array([[c.initial_state.x, c.initial_state.y, c.initial_state.heading] for c in cases])
    period = np.array([c.controller.period for c in cases])
    n_steps = np.array([control_steps(c.duration, c.controller.period) for c in cases], dtype=np.int64)
    stride = int(n_steps.max()) + 1
    xs, ys, ths, vs, ws = (np.empty((n, stride)) for _ in range(5))
    act = np.empty((n, stride), dtype=np.int64)
    length = np.empty(n, dtype=np.int64)
    goal = np.empty(n, dtype=np.int64)
    status = np.empty(n, dtype=np.int32)
    lib.tfl_batch_run(n, n_wp, wp_x, wp_y, params, pose, period, n_steps, stride, xs, ys, ths, vs, ws, act, length, goal, status)
    for i, case in enumerate(cases):
        if status[i] != 0:  # the loader refuses what the C core refuses: this is a bug, not an input
            raise BackendError(f"case {case.name!r}: the batch engine refused it (tfl_core error {int(status[i])})")
    reduced = _Reduction(lib, cases, (xs, ys, ths, ws, act), length) if reduce else None
    return _Chunk(cases, xs, ys, ths, vs, ws, act, length, goal, reduced)


def _judge(chunk: _Chunk) -> list[RunResult | SimulationDiverged]:
    """The results of a simulated chunk, as the scalar engine's runs: the unreachable stop,
    the plant's refusals, then `runner.judged` with the C reductions."""
    cases, xs, ys, ths, vs, ws, act = chunk.cases, chunk.xs, chunk.ys, chunk.ths, chunk.vs, chunk.ws, chunk.act
    length, goal, reduced = chunk.length, chunk.goal, chunk.reduced
    # the unreachable stop ends some runs early: reduce those again over the steps they keep
    stops: dict[int, tuple[int, str]] = {}
    for i, case in enumerate(cases):
        past = reduced.first_past[i]
        if goal[i] < 0 and past >= 0:
            m = int(length[i])
            stop = _first_stop(case, xs[i, :m], ys[i, :m], ths[i, :m], act[i, :m], start=past)
            if stop is not None:
                stops[i] = stop
    if stops:
        kept = length.copy()
        for i, (k, _) in stops.items():
            kept[i] = k + 1  # the scalar loop ends after recording the step that stops it
        reduced.reduce(kept, which=sorted(stops))
        length = kept
    stride = xs.shape[1]
    times: dict[float, np.ndarray] = {}
    results: list[RunResult | SimulationDiverged] = []
    for i, case in enumerate(cases):
        m = int(length[i])
        stop_reason = None
        if i in stops:
            stop_reason = stop_message(stops[i][0], case.controller.period, stops[i][1])
        # before the stop (the loop checks it before it advances), the plant may have refused a step
        if not reduced.ok[i] or not _within_bounds(*reduced.bounds[i]):
            diverged = _divergence(case, xs[i, :m], ys[i, :m], ths[i, :m], vs[i, :m], ws[i, :m])
            if diverged is not None:
                results.append(diverged)
                continue
        h = case.controller.period
        if h not in times:
            times[h] = np.arange(stride) * h  # the scalar loop's t = k * period, for every run at h
        # views into the chunk's arrays (each row is contiguous), which the runs then own:
        # copying them cost a third of the judging
        traj = Trajectory(
            period=h,
            t=times[h][:m],
            x=xs[i, :m],
            y=ys[i, :m],
            theta=ths[i, :m],
            v=vs[i, :m],
            omega=ws[i, :m],
            active=act[i, :m],
            goal_step=None if goal[i] < 0 else int(goal[i]),
            stop_reason=stop_reason,
        )
        results.append(judged(case, "kinematic", "batch", traj, steps=reduced.run_steps(i)))
    return results


_NO_ETA = (None, None, None, None)


_thread_buffers = threading.local()


def _scratch(name: str, size: int) -> np.ndarray:
    """A work array of `size` doubles for this thread, reused from chunk to chunk (fresh pages
    cost a tenth of the reduction)."""
    buffer = getattr(_thread_buffers, name, None)
    if buffer is None or buffer.size < size:
        buffer = np.empty(size)
        setattr(_thread_buffers, name, buffer)
    return buffer[:size]


_P = ctypes.POINTER
_DOUBLES, _LONGS, _INTS = _P(ctypes.c_double), _P(ctypes.c_long), _P(ctypes.c_int)


class TflBatchReduction(ctypes.Structure):
    """tfl_batch.c's TflBatchReduction: the arrays of `tfl_batch_reduce`, in and out (see there)."""

    _fields_ = [
        ("stride", ctypes.c_long),
        ("length", _LONGS),
        ("x", _DOUBLES),
        ("y", _DOUBLES),
        ("theta", _DOUBLES),
        ("omega", _DOUBLES),
        ("active", _LONGS),
        ("period", _DOUBLES),
        ("radius", _DOUBLES),
        ("window", _LONGS),
        ("max_seg", ctypes.c_int),
        ("n_seg", _INTS),
        ("seg", _DOUBLES),
        ("first", _LONGS),
        ("count", _LONGS),
        ("after", _LONGS),
        ("max_dev", _DOUBLES),
        ("closest_step", _LONGS),
        ("closest", _DOUBLES),
        ("eta", _DOUBLES),
        ("path_max", _DOUBLES),
        ("step_len", _DOUBLES),
        ("first_past", _LONGS),
        ("bounds", _DOUBLES),
        ("ok", _INTS),
        ("scratch", _DOUBLES),
    ]


def _pointer(array: np.ndarray, pointer_type) -> ctypes._Pointer:
    """`array`'s data as a C pointer of `pointer_type`, refused unless it is C-contiguous and of
    that element type (what ndpointer argtypes would check)."""
    if not array.flags.c_contiguous or np.ctypeslib.as_ctypes_type(array.dtype) != pointer_type._type_:
        raise TypeError(f"a C-contiguous array of {pointer_type._type_.__name__} needed, got {array.dtype} {array.flags}")
    return array.ctypes.data_as(pointer_type)


def _struct(struct_type: type[ctypes.Structure], values: dict) -> ctypes.Structure:
    """A `struct_type` with each field set from values[field name]: numbers as they are, arrays
    as pointers to their data (the caller keeps the arrays alive)."""
    out = struct_type()
    for name, ctype in struct_type._fields_:
        value = values[name]
        setattr(out, name, _pointer(value, ctype) if isinstance(value, np.ndarray) else value)
    return out


class _Reduction:
    """`metrics.reduce_run` of the chunk's runs (`which`: their indices, default all), by
    `tfl_batch_reduce` in C over the arrays of the C loop. The batch engine's runs have no
    pose estimate, so the pose the controller saw is the true one (`Trajectory.seen`).
    `reduce` does it again for some runs over other lengths (those a stop cut short)."""

    def __init__(self, lib, cases: Sequence[Case], arrays, length: np.ndarray, which=None) -> None:
        n = len(cases)
        xs, ys, ths, ws, act = arrays
        stride = xs.shape[1]
        self._lib = lib
        max_seg = max(len(c.segments) for c in cases)
        self.max_seg = max_seg
        self.n_seg = np.array([len(c.segments) for c in cases], dtype=np.int32)
        table = np.zeros((n, max_seg, 11))
        for i, case in enumerate(cases):
            table[i, : len(case.segments)] = [
                (g.vx, g.vy, g.d, g.mx, g.my, g.n, g.length, g.start[0], g.start[1], g.end[0], g.end[1]) for g in case.segments
            ]  # TFL_BATCH_SEG per segment, in tfl_batch_reduce's order
        shape = (n, max_seg)
        self.first, self.count, self.after, self.closest_step = (np.zeros(shape, dtype=np.int64) for _ in range(4))
        self.max_dev, self.closest = np.zeros(shape), np.zeros(shape)
        self.eta = np.zeros((n, 4))
        self.path_max = np.zeros(n)
        self.first_past_arr = np.zeros(n, dtype=np.int64)
        self.bounds_arr = np.zeros((n, 4))
        self.ok_arr = np.zeros(n, dtype=np.int32)
        # the arrays the C struct points to, by its field names, kept alive with it
        self._arrays = {
            "stride": stride,
            "x": xs, "y": ys, "theta": ths, "omega": ws, "active": act,
            "period": np.array([c.controller.period for c in cases]),
            "radius": np.array([c.controller.switch_radius for c in cases]),
            "window": np.array([advancing_window(c.controller.period) for c in cases], dtype=np.int64),
            "max_seg": max_seg, "n_seg": self.n_seg, "seg": table,
            "first": self.first, "count": self.count, "after": self.after, "max_dev": self.max_dev,
            "closest_step": self.closest_step, "closest": self.closest, "eta": self.eta, "path_max": self.path_max,
            "first_past": self.first_past_arr, "bounds": self.bounds_arr, "ok": self.ok_arr,
        }  # fmt: skip
        self._struct = _struct(TflBatchReduction, {**self._arrays, "length": None, "step_len": None, "scratch": None})
        self.distance = [0.0] * n
        self.reduce(length, which)

    def reduce(self, length: np.ndarray, which=None) -> None:
        """Reduce the runs `which` (default all) over their first `length[i]` steps."""
        n = len(self.n_seg)
        which = np.arange(n, dtype=np.int64) if which is None else np.asarray(which, dtype=np.int64)
        length = np.ascontiguousarray(length, dtype=np.int64)
        stride = self._arrays["stride"]
        # this thread's work arrays (a chunk is reduced again by the judging thread)
        step_len = _scratch("step_len", n * stride).reshape(n, stride)
        struct = self._struct
        struct.length, struct.step_len = _pointer(length, _LONGS), _pointer(step_len, _DOUBLES)
        struct.scratch = _pointer(_scratch("rows", 2 * stride), _DOUBLES)
        self._lib.tfl_batch_reduce(ctypes.byref(struct), len(which), which)
        for i, m in zip(which.tolist(), length[which].tolist()):
            self.distance[i] = float(step_len[i, : m - 1].sum())  # numpy's summation, as reduce_run's
        # Python numbers once per reduction: indexing lists is cheaper than numpy scalars per run
        self.first_past = self.first_past_arr.tolist()
        self.ok = self.ok_arr.tolist()
        self.bounds = self.bounds_arr.tolist()
        self._lists = None

    def run_steps(self, i: int) -> RunSteps | None:
        """Run i's RunSteps (over the length it was reduced at), or None where C could not stand for numpy."""
        if not self.ok[i]:
            return None
        if self._lists is None:
            per_segment = (self.first, self.count, self.after, self.max_dev, self.closest_step, self.closest)
            self._lists = tuple(a.tolist() for a in per_segment)
            self._eta = self.eta.tolist()
            self._path = self.path_max.tolist()
        first, count, after, dev, cst, gap = (a[i] for a in self._lists)
        ns = int(self.n_seg[i])
        # eta's numbers: of the segment active at the end only (the last one active: active never decreases)
        last = max(s for s in range(ns) if first[s] >= 0)
        segments: list[SegmentSteps | None] = [None] * ns
        for s in range(ns):
            if first[s] >= 0:
                eta = self._eta[i] if s == last else _NO_ETA
                segments[s] = SegmentSteps(first[s], count[s], dev[s], cst[s], gap[s], *eta)
        return RunSteps(tuple(segments), tuple(after[:ns]), self._path[i], self.distance[i])


def _chunks(cases: Sequence[Case]) -> Iterator[Sequence[Case]]:
    """Consecutive chunks of `cases`, each as many as fit CHUNK_BYTES at its longest run (6
    arrays of 8 bytes per step)."""
    start = 0
    while start < len(cases):
        stop = start + 1
        longest = control_steps(cases[start].duration, cases[start].controller.period) + 1
        while stop < len(cases):
            steps = max(longest, control_steps(cases[stop].duration, cases[stop].controller.period) + 1)
            if (stop - start + 1) * steps * 48 > CHUNK_BYTES:
                break
            longest = steps
            stop += 1
        yield cases[start:stop]
        start = stop


def default_threads() -> int:
    """The C threads of the batch engine: one per core this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def iter_batch(
    cases: Sequence[Case], keep_diverged: bool = False, threads: int | None = None
) -> Iterator[RunResult | SimulationDiverged]:
    """The `kinematic` runs of `cases` (each `supports`-ed), in order, as the scalar engine's.

    `threads` worker threads (default: one per core) run the C loop and reductions of the next
    chunks while this thread judges the finished ones in Python; the results do not depend on
    it (each run is computed alone). A run the scalar engine stops with SimulationDiverged
    raises it, as `run_case` would; with `keep_diverged` the exception takes the run's place."""
    for case in cases:
        if not supports(case):
            raise BackendError(f"case {case.name!r}: not a batch-engine case (see harness.sim.batch.supports)")
    threads = default_threads() if threads is None else threads
    if threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    load_library()  # built once, here, rather than by several threads at once
    parts = list(_chunks(cases))
    if threads == 1 or len(parts) == 1:  # nothing to overlap (a falsifier's single run): no pool
        for part in parts:
            yield from _results(_judge(_simulate(part)), keep_diverged)
        return
    with ThreadPoolExecutor(max_workers=threads, thread_name_prefix="tfl-batch") as pool:
        pending: deque = deque()
        try:
            for chunk in parts:
                pending.append(pool.submit(_simulate, chunk))
                if len(pending) > threads:  # this many run while the oldest is judged
                    yield from _results(_judge(pending.popleft().result()), keep_diverged)
            while pending:
                yield from _results(_judge(pending.popleft().result()), keep_diverged)
        finally:
            for future in pending:
                future.cancel()


def _results(chunk: list[RunResult | SimulationDiverged], keep_diverged: bool) -> Iterator[RunResult | SimulationDiverged]:
    for result in chunk:
        if isinstance(result, SimulationDiverged) and not keep_diverged:
            raise result
        yield result


def run_batch(
    cases: Sequence[Case], keep_diverged: bool = False, threads: int | None = None
) -> list[RunResult | SimulationDiverged]:
    """`iter_batch`'s results as a list."""
    return list(iter_batch(cases, keep_diverged, threads))
