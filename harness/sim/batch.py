"""The batch kinematic engine: the `kinematic` level over many cases in a few C calls.

The law, the supervisor and the unicycle step are the FMU's C core (`fmu/src/tfl_core.c`),
which agrees with the Python core bit for bit (the back-to-back tests); `tfl_batch.c` adds
the run loop of `harness.sim.runner.simulate` around it and the per-step reductions of
`metrics.reduce_run` (the same arithmetic, the same bits), a chunk of cases at a time
(`tfl_batch_chunk`: each run, then its reduction, while its rows are in the cache). The runs
are then judged by the same `evaluate` and `judge` as a scalar run, handed those reductions,
so a batch run's `RunResult` is the scalar one's (tests hold them equal step by step, and
the reductions equal bit for bit).

The C side takes structs: TflParams (`harness.fmu.core_structs`) per case, and a chunk's
arrays as a TflBatchRun and a TflBatchReduction (their Structures read here from tfl_batch.c's
text; tests/test_core_structs.py holds them to the compiler's layout).

`iter_batch` overlaps C and Python: a pool of C threads (`tfl_batch_pool_*`, not Python's:
a Python thread needs the GIL back after each C call, and waits for it while the caller
judges) runs the next chunks while this thread builds chunks and judges the finished ones,
and runs chunks itself when it has none to judge (one pool thread fewer than cores: no C
thread takes a core from the judging). Runs of a chunk that start alike (a corner map's: the
same start, parameters and first leg) share their steps up to the first switch, copied.
Measured per run of the bench's corner scenarios (about 2200 steps), in instructions
(callgrind): the C loop 660 k (the core's 350 a step, sin and cos 140 of them; 750 k
without the shared legs), the reductions 390 k, building the chunk 40 k, judging 280 k
(`runner.judged` 170 k of it); on 2 cores 1000 runs take about 100 ms, 185 ms on one.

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
from itertools import chain
from pathlib import Path

import numpy as np

from harness.cases.levels import control_steps
from harness.cases.loader import Case
from harness.core.controller import ControllerParams
from harness.core.metrics import RunSteps, SegmentSteps, Trajectory, advancing_window, steps_per_segment
from harness.errors import BackendError, SimulationDiverged
from harness.fmu.core_structs import (
    DEFINES,
    MAX_WAYPOINTS,
    NOT_TFL_PARAMS,
    STRUCTS,
    TFL_PARAMS_DTYPE,
    TflParams,
    structures,
    tfl_params_array,
)
from harness.paths import build_dir, data_path
from harness.plants.kinematic import MAX_POSE, MAX_TURN_PER_STEP, make_plant
from harness.sim.runner import RunResult, case_stop, judged, stop_message

#: The scenarios of one C call share arrays of (scenarios x steps); this bounds them (bytes). A
#: run is reduced right after it ran, so the size is not the cache's: large enough for huge
#: pages (`_Blocks`) and for a chunk's fixed cost in Python (100 us) to be small, small enough
#: for the threads to share the work evenly and the judging to start early.
CHUNK_BYTES = 8 * 2**20
_SOURCE = Path(__file__).resolve().parent / "tfl_batch.c"
#: The batch library's flags beyond C_FLAGS: -O3 (10 % fewer instructions a step than -O2, the
#: same bits: no fast-math), only the engine's functions exported, POSIX threads for the pool.
_EXTRA_FLAGS = "-O3 -fvisibility=hidden -pthread"
#: The most C threads (TFL_POOL_THREADS in tfl_batch.c).
MAX_THREADS = 128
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
    digest.update(f"{C_FLAGS} {_EXTRA_FLAGS} {sys.platform}".encode())
    return build_dir() / "batch" / f"libtflbatch-{digest.hexdigest()[:16]}.so"


def _build(target: Path) -> None:
    from harness.fmu.build import C_FLAGS

    _, core_h, batch_c = _core_sources()
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".so")
    os.close(fd)
    cmd = [_compiler(), *_EXTRA_FLAGS.split(), *C_FLAGS.split(), "-std=c99", "-fPIC", "-shared", f"-I{core_h.parent}"]
    cmd += [str(batch_c), "-lm", "-o", tmp]  # tfl_batch.c includes tfl_core.c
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
        run, reduction = ctypes.POINTER(TflBatchRun), ctypes.POINTER(TflBatchReduction)
        lib.tfl_batch_run.argtypes, lib.tfl_batch_run.restype = [run], None
        lib.tfl_batch_reduce.argtypes, lib.tfl_batch_reduce.restype = [reduction, ctypes.c_int, _LONGS], ctypes.c_int
        lib.tfl_batch_chunk.argtypes, lib.tfl_batch_chunk.restype = [run, reduction], ctypes.c_int
        lib.tfl_batch_sum.argtypes, lib.tfl_batch_sum.restype = [_DOUBLES, ctypes.c_long], ctypes.c_double
        lib.tfl_batch_pool_start.argtypes, lib.tfl_batch_pool_start.restype = [ctypes.c_int], ctypes.c_void_p
        lib.tfl_batch_pool_submit.argtypes = [ctypes.c_void_p, run, reduction]
        lib.tfl_batch_pool_submit.restype = ctypes.c_long
        lib.tfl_batch_pool_wait.argtypes, lib.tfl_batch_pool_wait.restype = [ctypes.c_void_p, ctypes.c_long], ctypes.c_int
        lib.tfl_batch_pool_done.argtypes, lib.tfl_batch_pool_done.restype = [ctypes.c_void_p, ctypes.c_long], ctypes.c_int
        lib.tfl_batch_pool_help.argtypes, lib.tfl_batch_pool_help.restype = [ctypes.c_void_p], ctypes.c_int
        lib.tfl_batch_pool_stop.argtypes, lib.tfl_batch_pool_stop.restype = [ctypes.c_void_p], None
        _library = lib
    return _library


def supports(case: Case, fidelity: str = "kinematic") -> bool:
    """True when the batch engine runs `case` exactly as the scalar engine would: the kinematic
    level, a path within the C core's capacity, and no controller setting beyond the law's
    (a setting a later core adds, e.g. a corner strategy, runs on the scalar engine until the C
    core has it)."""
    if fidelity != "kinematic" or len(case.path) > MAX_WAYPOINTS or case.contract is not None:
        return False
    if not _OTHER_SETTINGS:  # the C core has every setting (checked for each of a sweep's cases)
        return True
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
    none is past: the C reduction found the first that is, and where the robot keeps following
    the line away it stops there: asked first, without numpy)."""
    stop = case_stop(case)
    if start < len(x):
        reason = stop(int(active[start]), float(x[start]), float(y[start]), float(theta[start]))
        if reason is not None:
            return start, reason
        start += 1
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
    for k in np.sort(np.concatenate(past)):
        reason = stop(int(active[k]), float(x[k]), float(y[k]), float(theta[k]))
        if reason is not None:
            return start + int(k), reason
    return None


def _within_bounds(turn_min, turn_max, pose_min, pose_max):
    """Every step within the kinematic plant's bounds, given the extremes of omega * h and of
    x + y + theta (NaN fails the test); numbers or arrays of them."""
    return (-MAX_TURN_PER_STEP < turn_min) & (turn_max < MAX_TURN_PER_STEP) & (-MAX_POSE < pose_min) & (pose_max < MAX_POSE)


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


_P = ctypes.POINTER
_DOUBLES, _LONGS, _INTS = _P(ctypes.c_double), _P(ctypes.c_long), _P(ctypes.c_int)


#: tfl_batch.c's TflBatchRun (a chunk of scenarios to run) and TflBatchReduction (the arrays of
#: the reductions, in and out), read from its text as the core's structs are from tfl_core.h.
_BATCH_STRUCTS = structures(_SOURCE.read_text(encoding="utf-8"), DEFINES, STRUCTS, __name__)
TflBatchRun = _BATCH_STRUCTS["TflBatchRun"]
TflBatchReduction = _BATCH_STRUCTS["TflBatchReduction"]


def _rows(block: np.ndarray, ctype) -> list[int]:
    """The C addresses of `block`'s rows (block[j]), refused unless the block is C-contiguous
    `ctype`s: a pointer field of a struct takes an address, made by arithmetic (asking numpy
    for each array's address cost 2 us a pointer, 4 us a run)."""
    if not block.flags.c_contiguous or block.dtype != _DTYPES[ctype]:
        raise TypeError(f"a C-contiguous array of {ctype.__name__} needed, got {block.dtype} {block.flags}")
    base = block.ctypes.data
    return [base + j * block.strides[0] for j in range(len(block))] if block.ndim > 1 else [base]


#: The numpy element of each C type a pointer field points to.
_DTYPES = {ctype: np.dtype(ctype) for ctype in (ctypes.c_double, ctypes.c_long, ctypes.c_int)} | {TflParams: TFL_PARAMS_DTYPE}
_RECORDS: dict[type, np.dtype] = {}


def _record(struct: ctypes.Structure) -> np.ndarray:
    """A numpy record over `struct`'s memory: its fields by name, a pointer as its address."""
    kind = type(struct)
    dtype = _RECORDS.get(kind)
    if dtype is None:
        fields = kind._fields_
        formats = [np.uintp if issubclass(t, ctypes._Pointer) else np.dtype(t) for _, t in fields]
        offsets = [getattr(kind, name).offset for name, _ in fields]
        layout = {"names": [name for name, _ in fields], "formats": formats, "offsets": offsets}
        dtype = _RECORDS[kind] = np.dtype({**layout, "itemsize": ctypes.sizeof(kind)})
    return np.frombuffer(struct, dtype)


def _struct(struct_type: type[ctypes.Structure], values: dict) -> ctypes.Structure:
    """A `struct_type` with each field values[its name]: a number, or a pointer's address."""
    out = struct_type()
    _record(out)[0] = tuple(values[name] for name, _ in struct_type._fields_)
    return out


_HUGE_PAGE = 2**21


class _Blocks:
    """Memory for the C loop's output planes, recycled. A fresh block costs the kernel's
    zeroing of each page as the loop first writes it (measured on 1000 runs: 33 ms of the C
    threads' 170, with huge pages; four times that with 4 KB pages), so a block whose runs are
    all gone (only this cache still refers to it) is written over instead of a new one. The
    blocks start on a 2 MB boundary: numpy asks the kernel for huge pages for arrays of 4 MB
    and more, and this way each 2 MB of a block is one. At most `limit` bytes are kept."""

    def __init__(self, limit: int) -> None:
        self._limit = limit
        self._kept: list[np.ndarray] = []
        self._lock = threading.Lock()  # two sweeps on two threads must not take one block
        self._alone = self._references([np.empty(1)], 0)  # what a block only the cache holds counts

    @staticmethod
    def _references(kept: list[np.ndarray], i: int) -> int:
        return sys.getrefcount(kept[i])

    def planes(self, n: int, stride: int) -> np.ndarray:
        """Six (n x stride) planes of 8 bytes (x, y, theta, v, omega, and active's int64s), from
        a kept block no run uses, or a new one."""
        size = 6 * n * stride
        if size * 8 < _HUGE_PAGE:
            return np.empty((6, n, stride))
        need = size + _HUGE_PAGE // 8
        with self._lock:
            kept = self._kept
            free = [i for i in range(len(kept)) if kept[i].size >= need and self._references(kept, i) == self._alone]
            if free:
                raw = kept[min(free, key=lambda i: kept[i].size)]
            else:
                raw = np.empty(need)
                kept.append(raw)
                while sum(block.nbytes for block in kept) > self._limit:
                    kept.pop(0)  # the oldest: its runs keep it alive as long as they need it
            start = (-raw.ctypes.data % _HUGE_PAGE) // 8
            return raw[start : start + size].reshape(6, n, stride)


#: The recycled blocks of this process's jobs (built on the caller's thread only): up to 256 MB,
#: a sweep of about 1000 runs of 30 s (measured on the bench's: 96 ms a sweep kept, 106 fresh).
_BLOCKS = _Blocks(limit=32 * CHUNK_BYTES)


class _Job:
    """A chunk of cases for one C call: its inputs and outputs in a few numpy blocks, and the
    TflBatchRun and TflBatchReduction structs that point into them. Built on the caller's
    thread (Python), computed by `compute` or a pool's thread (C only), judged by `_judge`."""

    def __init__(self, cases: Sequence[Case]) -> None:
        n = len(cases)
        self.cases = cases
        controllers = [c.controller for c in cases]
        periods = [p.period for p in controllers]
        n_steps = [_control_steps(c.duration, h) for c, h in zip(cases, periods)]
        self.stride = stride = max(n_steps) + 1
        n_wp = [len(c.path) for c in cases]
        n_seg = [k - 1 for k in n_wp]
        max_seg = max(n_seg)
        # per scenario: in n_steps, window; out length, goal_step, first_past
        longs = np.zeros((5, n), dtype=np.int64)
        longs[0], longs[1] = n_steps, [_advancing_window(h) for h in periods]
        self.length, self.goal, self.first_past = longs[2:]
        ints = np.zeros((4, n), dtype=np.int32)  # in n_wp, n_seg; out status, ok
        ints[0], ints[1] = n_wp, n_seg
        self.n_seg, self.status, self.ok = ints[1:]
        reals = np.zeros((4, n))  # in period, radius; out path_max, distance
        reals[0], reals[1] = periods, [p.switch_radius for p in controllers]
        self.path_max, self.distance = reals[2:]
        pose = np.array([(c.initial_state.x, c.initial_state.y, c.initial_state.heading) for c in cases])
        self.eta, self.bounds = np.zeros((n, 4)), np.zeros((n, 4))
        # the waypoints, into the first n_wp[i] places of rows of MAX_WAYPOINTS (a mask, in row order)
        wp = np.zeros((2, n, MAX_WAYPOINTS))
        held = np.arange(MAX_WAYPOINTS) < ints[0][:, None]
        points = np.fromiter(chain.from_iterable(chain.from_iterable(c.path for c in cases)), np.float64, 2 * sum(n_wp))
        wp[0][held], wp[1][held] = points[0::2], points[1::2]
        # per segment: out first, count, after, closest_step; in geometry's segment lengths (math.hypot:
        # the reductions make the rest of each segment of it in build_segments' arithmetic, the bits of
        # metrics' Segments), out max_dev, closest
        seg_longs = np.zeros((4, n, max_seg), dtype=np.int64)
        self.first, self.count, self.after, self.closest_step = seg_longs
        seg_reals = np.zeros((3, n, max_seg))
        seg_reals[0][np.arange(max_seg) < ints[1][:, None]] = [g.length for c in cases for g in c.segments]
        self.max_dev, self.closest = seg_reals[1:]
        self.planes = planes = _BLOCKS.planes(n, stride)
        self.xs, self.ys, self.ths, self.vs, self.ws = planes[:5]
        self.act = planes[5].view(np.int64)
        params = tfl_params_array(controllers)
        n_steps_, window, length, goal, first_past = _rows(longs, ctypes.c_long)
        n_wp_, n_seg_, status, ok = _rows(ints, ctypes.c_int)
        period, radius, path_max, distance = _rows(reals, ctypes.c_double)
        wp_x, wp_y = _rows(wp, ctypes.c_double)
        first, count, after, closest_step = _rows(seg_longs, ctypes.c_long)
        seg_length, max_dev, closest = _rows(seg_reals, ctypes.c_double)
        x, y, theta, v, omega, active = _rows(planes, ctypes.c_double)
        self._blocks = (longs, ints, reals, pose, self.eta, self.bounds, wp, seg_longs, seg_reals, planes, params)
        values = {
            "n": n, "n_wp": n_wp_, "wp_x": wp_x, "wp_y": wp_y, "params": _rows(params, TflParams)[0],
            "pose": _rows(pose, ctypes.c_double)[0], "period": period, "n_steps": n_steps_, "stride": stride,
            "x": x, "y": y, "theta": theta, "v": v, "omega": omega, "active": active,
            "length": length, "goal_step": goal, "status": status,
            "radius": radius, "window": window, "max_seg": max_seg, "n_seg": n_seg_, "seg_length": seg_length,
            "first": first, "count": count, "after": after, "max_dev": max_dev, "closest_step": closest_step,
            "closest": closest, "eta": _rows(self.eta, ctypes.c_double)[0], "path_max": path_max, "distance": distance,
            "first_past": first_past, "bounds": _rows(self.bounds, ctypes.c_double)[0], "ok": ok,
        }  # fmt: skip
        self.run = _struct(TflBatchRun, values)
        self.reduction = _struct(TflBatchReduction, values)

    def compute(self, lib: ctypes.CDLL, reduce: bool = True) -> None:
        """Run the chunk (and reduce it) on this thread."""
        if not reduce:
            lib.tfl_batch_run(ctypes.byref(self.run))
        elif lib.tfl_batch_chunk(ctypes.byref(self.run), ctypes.byref(self.reduction)) != 0:
            raise MemoryError("the batch engine ran out of memory")

    def reduce(self, lib: ctypes.CDLL, length: np.ndarray, which: Sequence[int]) -> None:
        """Reduce the runs `which` again, over their first `length[i]` steps (those a stop cut short)."""
        length = np.ascontiguousarray(length, dtype=np.int64)
        which = np.ascontiguousarray(which, dtype=np.int64)
        self._blocks += (length,)  # alive while the struct points to it
        _record(self.reduction)["length"] = _rows(length, ctypes.c_long)[0]
        if lib.tfl_batch_reduce(ctypes.byref(self.reduction), len(which), which.ctypes.data_as(_LONGS)) != 0:
            raise MemoryError("the batch engine ran out of memory")

    def run_steps(self, i: int) -> RunSteps | None:
        """Run i's RunSteps (over the length it was reduced at), or None where C could not stand for numpy."""
        return _RunSteps(self).of(i)


class _RunSteps:
    """The RunSteps of a job's runs, from Python lists of its reductions made once (indexing
    lists is cheaper than numpy scalars, run by run)."""

    def __init__(self, job: _Job) -> None:
        self.ok = job.ok.tolist()
        self.first, self.count, self.after = job.first.tolist(), job.count.tolist(), job.after.tolist()
        self.max_dev, self.closest_step, self.closest = job.max_dev.tolist(), job.closest_step.tolist(), job.closest.tolist()
        self.n_seg, self.eta = job.n_seg.tolist(), job.eta.tolist()
        self.path_max, self.distance = job.path_max.tolist(), job.distance.tolist()

    def of(self, i: int) -> RunSteps | None:
        if not self.ok[i]:
            return None
        ns = self.n_seg[i]
        first, count, dev, cst, gap = self.first[i], self.count[i], self.max_dev[i], self.closest_step[i], self.closest[i]
        # eta's numbers: of the segment active at the end only (the last one active: active never decreases)
        last = ns - 1
        while first[last] < 0:
            last -= 1
        eta = self.eta[i]
        segments = tuple(
            None if first[s] < 0 else SegmentSteps(first[s], count[s], dev[s], cst[s], gap[s], *(eta if s == last else _NO_ETA))
            for s in range(ns)
        )
        return RunSteps(segments, tuple(self.after[i][:ns]), self.path_max[i], self.distance[i])


_NO_ETA = (None, None, None, None)
_CONTROL_STEPS: dict[tuple[float, float], int] = {}
_WINDOWS: dict[float, int] = {}


def _control_steps(duration: float, period: float) -> int:
    """`levels.control_steps`, remembered: a campaign's runs share a few durations and periods."""
    key = (duration, period)
    steps = _CONTROL_STEPS.get(key)
    if steps is None:
        steps = _CONTROL_STEPS[key] = control_steps(duration, period)
    return steps


def _advancing_window(period: float) -> int:
    """`metrics.advancing_window`, remembered."""
    window = _WINDOWS.get(period)
    if window is None:
        window = _WINDOWS[period] = advancing_window(period)
    return window


def _simulate(cases: Sequence[Case], reduce: bool = True) -> _Job:
    """The runs of `cases` in one C call on this thread, and (`reduce`) their reductions."""
    job = _Job(cases)
    job.compute(load_library(), reduce)
    return job


def _judge(job: _Job) -> list[RunResult | SimulationDiverged]:
    """The results of a computed job, as the scalar engine's runs: the unreachable stop, the
    plant's refusals, then `runner.judged` with the C reductions."""
    cases, xs, ys, ths, vs, ws, act = job.cases, job.xs, job.ys, job.ths, job.vs, job.ws, job.act
    for i in np.flatnonzero(job.status).tolist():  # the loader refuses what the C core refuses: a bug, not an input
        raise BackendError(f"case {cases[i].name!r}: the batch engine refused it (tfl_core error {int(job.status[i])})")
    length, goal, first_past = job.length.tolist(), job.goal.tolist(), job.first_past.tolist()
    # the unreachable stop ends some runs early: reduce those again over the steps they keep
    stops: dict[int, tuple[int, str]] = {}
    for i in np.flatnonzero((job.goal < 0) & (job.first_past >= 0)).tolist():
        m = length[i]
        stop = _first_stop(cases[i], xs[i, :m], ys[i, :m], ths[i, :m], act[i, :m], start=first_past[i])
        if stop is not None:
            stops[i] = stop
    if stops:
        kept = job.length.copy()
        for i, (k, _) in stops.items():
            kept[i] = k + 1  # the scalar loop ends after recording the step that stops it
        job.reduce(load_library(), kept, sorted(stops))
        length = kept.tolist()
    reduced = _RunSteps(job)
    # where the plant may have refused a step: a run C could not reduce, or beyond the bounds
    suspect = ((job.ok == 0) | ~_within_bounds(*job.bounds.T)).tolist()
    times: dict[float, np.ndarray] = {}
    results: list[RunResult | SimulationDiverged] = []
    # a run's rows as slices of the flat planes: cheaper than 2-D indexing, the same views
    x, y, theta, v, omega, active = (plane.reshape(-1) for plane in (xs, ys, ths, vs, ws, act))
    stride = job.stride
    for i, case in enumerate(cases):
        m = length[i]
        h = case.controller.period
        stop_reason = None
        if i in stops:
            stop_reason = stop_message(stops[i][0], h, stops[i][1])
        # before the stop (the loop checks it before it advances), the plant may have refused a step
        if suspect[i]:
            diverged = _divergence(case, xs[i, :m], ys[i, :m], ths[i, :m], vs[i, :m], ws[i, :m])
            if diverged is not None:
                results.append(diverged)
                continue
        t = times.get(h)
        if t is None:
            t = times[h] = np.arange(stride) * h  # the scalar loop's t = k * period, for every run at h
        # views into the job's arrays (each row is contiguous), which the runs then own:
        # copying them cost a third of the judging
        a, b = i * stride, i * stride + m
        traj = Trajectory(
            period=h,
            t=t[:m],
            x=x[a:b],
            y=y[a:b],
            theta=theta[a:b],
            v=v[a:b],
            omega=omega[a:b],
            active=active[a:b],
            goal_step=None if goal[i] < 0 else goal[i],
            stop_reason=stop_reason,
        )
        results.append(judged(case, "kinematic", "python", traj, steps=reduced.of(i), engine="batch"))
    return results


def _chunks(cases: Sequence[Case], limit: int = CHUNK_BYTES) -> Iterator[Sequence[Case]]:
    """Consecutive chunks of `cases`, each as many as fit `limit` bytes at its longest run (6
    arrays of 8 bytes per step)."""
    rows = [_control_steps(c.duration, c.controller.period) + 1 for c in cases]
    start = 0
    while start < len(cases):
        stop, longest = start + 1, rows[start]
        while stop < len(cases) and (stop - start + 1) * max(longest, rows[stop]) * 48 <= limit:
            longest = max(longest, rows[stop])
            stop += 1
        yield cases[start:stop]
        start = stop


def _schedule(cases: Sequence[Case], threads: int) -> list[Sequence[Case]]:
    """The chunks of `cases` for `threads` C threads: of CHUNK_BYTES, the last `threads` of them
    cut in quarters, so that the threads finish about together and little is left to judge
    after the last."""
    parts = list(_chunks(cases))
    if threads == 1 or len(parts) <= threads:
        return parts
    start = sum(len(part) for part in parts[:-threads])
    return parts[:-threads] + list(_chunks(cases[start:], CHUNK_BYTES // 4))


def default_threads() -> int:
    """The C threads of the batch engine: one per core this process may use (at most MAX_THREADS)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return min(cores, MAX_THREADS)


def iter_batch(
    cases: Sequence[Case], keep_diverged: bool = False, threads: int | None = None
) -> Iterator[RunResult | SimulationDiverged]:
    """The `kinematic` runs of `cases` (each `supports`-ed), in order, as the scalar engine's.

    `threads` C threads (default: one per core, at most MAX_THREADS) run the loop and the
    reductions: this thread, which also builds the chunks and judges them in Python, and a pool
    of `threads - 1` more; the results do not depend on it (each run is computed alone). A run
    the scalar engine stops with SimulationDiverged raises it, as `run_case` would; with
    `keep_diverged` the exception takes the run's place."""
    for case in cases:
        if not supports(case):
            raise BackendError(f"case {case.name!r}: not a batch-engine case (see harness.sim.batch.supports)")
    threads = default_threads() if threads is None else threads
    if not 1 <= threads <= MAX_THREADS:
        raise ValueError(f"threads must be in 1 .. {MAX_THREADS}, got {threads}")
    lib = load_library()
    parts = _schedule(cases, threads)
    if threads == 1 or len(parts) == 1:  # nothing to overlap (a falsifier's single run): no pool
        for part in parts:
            yield from _results(_judge(_simulate(part)), keep_diverged)
        return
    pool = lib.tfl_batch_pool_start(threads - 1)
    if not pool:
        raise BackendError(f"the batch engine could not start {threads - 1} threads")
    pending: deque[tuple[_Job, int]] = deque()
    try:
        for part in parts:
            job = _Job(part)
            ticket = lib.tfl_batch_pool_submit(pool, ctypes.byref(job.run), ctypes.byref(job.reduction))
            if ticket < 0:
                raise BackendError("the batch engine's pool refused a chunk (too many queued)")
            pending.append((job, ticket))
            # two chunks queued for each thread: none waits while this one judges
            while len(pending) >= 2 * threads:
                yield from _results(_judge(_oldest(lib, pool, pending)), keep_diverged)
        while pending:
            yield from _results(_judge(_oldest(lib, pool, pending)), keep_diverged)
    finally:
        lib.tfl_batch_pool_stop(pool)  # the chunks under way finish (their arrays are still alive), no other starts


def _oldest(lib: ctypes.CDLL, pool: int, pending: deque[tuple[_Job, int]]) -> _Job:
    """The oldest pending job, once computed: until it is, this thread computes the chunks no
    pool thread has started (each call releases the GIL)."""
    job, ticket = pending[0]
    while not lib.tfl_batch_pool_done(pool, ticket) and lib.tfl_batch_pool_help(pool):
        pass
    result = lib.tfl_batch_pool_wait(pool, ticket)
    pending.popleft()  # only now: a chunk's arrays live while C may write them
    if result != 0:
        raise MemoryError("the batch engine ran out of memory")
    return job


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
