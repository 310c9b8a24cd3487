"""The batch kinematic engine: the `kinematic` level over many cases in one C call.

The law, the supervisor and the unicycle step are the FMU's C core (`fmu/src/tfl_core.c`),
which agrees with the Python core bit for bit (the back-to-back tests); `tfl_batch.c` adds
only the run loop of `harness.sim.runner.simulate` around it. The trajectories come back as
arrays and are judged by the same `evaluate` and `judge` as a scalar run, so a batch run's
`RunResult` is the scalar one's (a test holds them equal step by step).

Why C rather than numpy in lock-step: measured on this 2-core machine, a numpy lock-step
of the law and the unicycle alone (no supervisor, no recording) reaches about 10 M control
periods per second at 1000 scenarios, 14 times the scalar engine; the C loop reaches about 100
M/s, and the run's cost is then the metrics (the same per-run `evaluate` as the scalar engine).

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
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from harness.cases.loader import Case
from harness.core.controller import CORNER_STRATEGIES, ControllerParams
from harness.core.metrics import Trajectory, steps_per_segment
from harness.errors import BackendError, SimulationDiverged
from harness.paths import build_dir, data_path
from harness.plants import control_steps
from harness.plants.kinematic import MAX_POSE, MAX_TURN_PER_STEP, make_plant
from harness.sim.runner import RunResult, case_stop, judged, stop_message

#: The C core's fixed path capacity (TFL_MAX_WAYPOINTS in tfl_core.h).
MAX_WAYPOINTS = 64
#: The scenarios of one C call share arrays of (scenarios x steps); this bounds them (bytes): small
#: enough to stay in cache (measured: 64 MB chunks ran at 7 M steps/s, 2-4 MB at 10-11 M/s).
CHUNK_BYTES = 4 * 2**20
_SOURCE = Path(__file__).resolve().parent / "tfl_batch.c"
_OPT_FLAGS = "-O2"
_library = None
_DEFAULT_PARAMS = {f.name: f.default for f in dataclasses.fields(ControllerParams) if f.default is not dataclasses.MISSING}
_LAW_FIELDS = ("k1", "k2", "speed", "switch_radius", "period", "omega_max", "corner")
_LAW_FIELDS += ("rotate_above_deg", "rotate_speed", "rotate_accel", "rotate_until_deg")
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
        lib.tfl_batch_run.argtypes = [ctypes.c_int, i32, f64, f64, f64, f64, f64, i64, ctypes.c_long]
        lib.tfl_batch_run.argtypes += [f64, f64, f64, f64, f64, i64, i64, i64, i32]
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


def _first_stop(case: Case, x: np.ndarray, y: np.ndarray, theta: np.ndarray, active: np.ndarray) -> tuple[int, str] | None:
    """(step, reason) of the first step where the scalar loop's stop predicate ends the run, or None.

    The predicate itself (`runner.case_stop`) decides, called in step order; numpy only skips
    the steps where it cannot hold: it needs the robot past its active segment's end circle
    (eta > l + r, `metrics.waypoint_unreachable`), here with a margin of 1e-9 m to spare;
    segment by segment, over the steps each was active at."""
    r = case.controller.switch_radius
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
            return int(k), reason
    return None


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
    # every step within both bounds (the extremes are; NaN fails the test): nothing to find
    if -MAX_TURN_PER_STEP < turn.min() and turn.max() < MAX_TURN_PER_STEP and -MAX_POSE < after.min() and after.max() < MAX_POSE:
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


def _run_chunk(cases: Sequence[Case], judge: bool = True) -> list[RunResult | SimulationDiverged]:
    """The runs of `cases` in one C call; `judge=False` stops after the loop (for the bench)."""
    lib = load_library()
    n = len(cases)
    n_wp = np.array([len(c.path) for c in cases], dtype=np.int32)
    wp_x = np.zeros((n, MAX_WAYPOINTS))
    wp_y = np.zeros((n, MAX_WAYPOINTS))
    for i, c in enumerate(cases):
        pts = np.asarray(c.path, dtype=np.float64)
        wp_x[i, : len(pts)] = pts[:, 0]
        wp_y[i, : len(pts)] = pts[:, 1]
    params = np.array(
        [
            [
                c.controller.k1,
                c.controller.k2,
                c.controller.speed,
                c.controller.switch_radius,
                c.controller.omega_max or 0.0,
                CORNER_STRATEGIES.index(c.controller.corner),  # TFL_BATCH_PARAMS (10) per scenario
                c.controller.rotate_above_deg,
                c.controller.rotate_speed,
                c.controller.rotate_accel,
                c.controller.rotate_until_deg,
            ]
            for c in cases
        ]
    )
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
    results = []
    if not judge:
        return results
    for i, case in enumerate(cases):
        if status[i] != 0:  # the loader refuses what the C core refuses: this is a bug, not an input
            raise BackendError(f"case {case.name!r}: the batch engine refused it (tfl_core error {int(status[i])})")
        m = int(length[i])
        stop_reason = None
        if goal[i] < 0:
            stop = _first_stop(case, xs[i, :m], ys[i, :m], ths[i, :m], act[i, :m])
            if stop is not None:
                m = stop[0] + 1  # the scalar loop ends after recording the step that stops it
                stop_reason = stop_message(stop[0], case.controller.period, stop[1])
        # before the stop (the loop checks it before it advances), the plant may have refused a step
        diverged = _divergence(case, xs[i, :m], ys[i, :m], ths[i, :m], vs[i, :m], ws[i, :m])
        if diverged is not None:
            results.append(diverged)
            continue
        traj = Trajectory(
            period=case.controller.period,
            t=np.arange(m) * case.controller.period,
            x=xs[i, :m].copy(),
            y=ys[i, :m].copy(),
            theta=ths[i, :m].copy(),
            v=vs[i, :m].copy(),
            omega=ws[i, :m].copy(),
            active=act[i, :m].copy(),
            goal_step=None if goal[i] < 0 else int(goal[i]),
            stop_reason=stop_reason,
        )
        results.append(judged(case, "kinematic", "batch", traj))
    return results


def run_batch(cases: Sequence[Case], keep_diverged: bool = False) -> list[RunResult | SimulationDiverged]:
    """The `kinematic` runs of `cases` (each `supports`-ed), in order, as the scalar engine's.

    A run the scalar engine stops with SimulationDiverged raises it, as `run_case` would; with
    `keep_diverged` the exception takes the run's place in the list and the others go on."""
    for case in cases:
        if not supports(case):
            raise BackendError(f"case {case.name!r}: not a batch-engine case (see harness.campaign.batch.supports)")
    results: list[RunResult | SimulationDiverged] = []
    start = 0
    while start < len(cases):
        # as many scenarios as fit CHUNK_BYTES at the longest run among them (6 arrays of 8 bytes)
        stop = start + 1
        longest = control_steps(cases[start].duration, cases[start].controller.period) + 1
        while stop < len(cases):
            steps = max(longest, control_steps(cases[stop].duration, cases[stop].controller.period) + 1)
            if (stop - start + 1) * steps * 48 > CHUNK_BYTES:
                break
            longest = steps
            stop += 1
        chunk = _run_chunk(cases[start:stop])
        if not keep_diverged:
            for result in chunk:
                if isinstance(result, SimulationDiverged):
                    raise result
        results.extend(chunk)
        start = stop
    return results
