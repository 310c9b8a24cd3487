"""Where a run is worst for each criterion, and the moments a reader looks for on a plot.

Pure functions of the recorded trajectory, the path and the metrics (numbers in, numbers out),
computed after the run, never per step. For each criterion of `metrics.judge` the moment that
decides its margin (`worst_moment`): the step of the largest deviation, of the closest approach
to a waypoint, of the switch that fixed a margin, of the start of a reversal. `events` lists the
switches, the start of each reversal, the rotations in place and the end of a run, for plots.
What concerns the switch circles is found on the pose the controller saw (as `metrics.evaluate`
judges it); the position reported is the true one, where the robot was.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.core.geometry import Segment
from harness.core.metrics import RunMetrics, Trajectory, distance_to_polyline


@dataclass(frozen=True)
class Worst:
    """A moment of a run: control step `step` at time `t` (s), the segment active then, the true
    position (m), and what happened there (a short phrase for tables and plot markers)."""

    step: int
    t: float
    segment: int
    x: float
    y: float
    what: str

    def as_dict(self) -> dict[str, Any]:
        return {"t": self.t, "segment": self.segment, "x": self.x, "y": self.y, "what": self.what}

    def text(self) -> str:
        """'t = 7.27 s, segment 1 at (0.49, 0.02) m: began reversing'."""
        return f"t = {self.t:.4g} s, segment {self.segment} at ({self.x:.3g}, {self.y:.3g}) m: {self.what}"


def moment(traj: Trajectory, step: int, what: str) -> Worst:
    """The Worst of step `step` of `traj` (clipped to the run)."""
    k = int(min(max(step, 0), len(traj) - 1))
    return Worst(k, round(float(traj.t[k]), 9), int(traj.active[k]), float(traj.x[k]), float(traj.y[k]), what)


def _steps_of(traj: Trajectory, index: int) -> np.ndarray:
    return np.flatnonzero(traj.active == index)


def _closest_step(traj: Trajectory, seg: Segment) -> int | None:
    """The first step, while `seg` was active, at the least distance (pose seen) to its end waypoint."""
    steps = _steps_of(traj, seg.index)
    if not steps.size:
        return None
    sx, sy, _ = traj.seen()
    gap = np.hypot(sx[steps] - seg.end[0], sy[steps] - seg.end[1])
    return int(steps[int(np.argmin(gap))])


def _switch_step(traj: Trajectory, index: int) -> int | None:
    """The step at which the robot left segment `index` through its end circle (the goal's at the end)."""
    later = np.flatnonzero(traj.active > index)
    if later.size:
        return int(later[0])
    if traj.goal_step is not None and int(traj.active[-1]) == index:
        return int(traj.goal_step)
    return None


def reversal_start(segments: Sequence[Segment], traj: Trajectory, index: int) -> int | None:
    """The step at which the robot began moving back along segment `index`: where its progress
    along the segment (pose seen) peaked, the last step it went forward."""
    steps = _steps_of(traj, index)
    if not steps.size:
        return None
    seg = segments[index]
    sx, sy, _ = traj.seen()
    eta = seg.mx * sx[steps] + seg.my * sy[steps] + seg.n
    return int(steps[int(np.argmax(eta))])


def _goal_side(segments: Sequence[Segment], traj: Trajectory, metrics: RunMetrics) -> Worst:
    if metrics.goal_reached:
        return moment(traj, int(traj.goal_step), "entered the goal circle")
    last = int(traj.active[-1])
    k = _closest_step(traj, segments[last])
    return moment(traj, k if k is not None else len(traj) - 1, f"closest to waypoint {last + 1}, its circle not entered")


def _direction(segments: Sequence[Segment], traj: Trajectory, metrics: RunMetrics, index: int) -> Worst:
    seg_m = metrics.segments[index]
    last = int(traj.active[-1])
    entered = metrics.waypoints_entered
    if index < entered:
        k = _switch_step(traj, index)
        return moment(traj, k if k is not None else len(traj) - 1, f"switched at waypoint {index + 1}")
    if index > last:
        k = _closest_step(traj, segments[last])
        where = k if k is not None else len(traj) - 1
        return moment(traj, where, f"never reached; closest to waypoint {last + 1}")
    direction = seg_m.direction
    if direction == "missed":
        k = _closest_step(traj, segments[index])
        if k is None:  # never active: the tracking moved on past it from an earlier segment
            k = _switch_step(traj, index)
        return moment(traj, k if k is not None else len(traj) - 1, f"passed waypoint {index + 1} outside its circle")
    if direction == "reversed":
        k = reversal_start(segments, traj, index)
        return moment(traj, k, "began reversing")
    if direction == "forward":
        return moment(traj, len(traj) - 1, "still advancing when the run ended")
    return moment(traj, len(traj) - 1, "standing when the run ended")


def _waypoints(segments: Sequence[Segment], traj: Trajectory, metrics: RunMetrics, switch_radius: float) -> Worst:
    """The smallest slack of the waypoint count: an entry (r - |xi1|) or the closest approach to the next."""
    sx, sy, _ = traj.seen()
    best: tuple[float, int, str] | None = None
    for i in range(metrics.waypoints_entered):
        k = _switch_step(traj, i)
        if k is None:
            continue
        seg = segments[i]
        slack = switch_radius - abs(seg.vx * sx[k] + seg.vy * sy[k] + seg.d)
        if best is None or slack < best[0]:
            best = (slack, k, f"entered waypoint {i + 1}'s circle")
    got = metrics.waypoints_entered
    if got < len(segments):
        k = _closest_step(traj, segments[got])
        if k is not None:
            slack = float(metrics.segments[got].closest_approach or 0.0) - switch_radius
            if best is None or slack < best[0]:
                best = (slack, k, f"closest to waypoint {got + 1}, its circle not entered")
    if best is None:
        return moment(traj, len(traj) - 1, "end of the run")
    return moment(traj, best[1], best[2])


def worst_moment(
    name: str, segments: Sequence[Segment], traj: Trajectory, metrics: RunMetrics, switch_radius: float
) -> Worst | None:
    """Where the run is worst for the metric criterion `name` (a name `metrics.judge` gives), or
    None where no moment decides it (`max_deviation` with no forward segment holds vacuously)."""
    if len(traj) == 0:
        return None
    if name == "goal_reached":
        return _goal_side(segments, traj, metrics)
    if name.startswith("direction[") and name.endswith("]"):
        return _direction(segments, traj, metrics, int(name[len("direction[") : -1]))
    if name == "waypoints":
        return _waypoints(segments, traj, metrics, switch_radius)
    if name == "max_deviation":
        forward = [s.index for s in metrics.segments if s.direction == "forward" and s.max_deviation is not None]
        if not forward:
            return None
        steps = np.flatnonzero(np.isin(traj.active, forward))
        vx = np.array([s.vx for s in segments])[traj.active[steps]]
        vy = np.array([s.vy for s in segments])[traj.active[steps]]
        d = np.array([s.d for s in segments])[traj.active[steps]]
        xi1 = np.abs(vx * traj.x[steps] + vy * traj.y[steps] + d)
        return moment(traj, int(steps[int(np.argmax(xi1))]), "largest |xi1| on a forward segment")
    if name == "max_path_distance":
        k = int(np.argmax(distance_to_polyline(segments, traj.x, traj.y)))
        return moment(traj, k, "farthest from the planned path")
    if name == "time_to_goal":
        if metrics.goal_reached:
            return moment(traj, int(traj.goal_step), "reached the goal")
        return _goal_side(segments, traj, metrics)
    return None


@dataclass(frozen=True)
class Event:
    """Something a plot of a run marks: `kind` is switch | reversal | rotation | goal | stop."""

    kind: str
    at: Worst
    #: s: when a rotation in place ends (None for the other kinds)
    until: float | None = None


def rotations(traj: Trajectory) -> list[tuple[int, int]]:
    """(first, last) steps of each rotation in place: v = 0 with omega != 0 (a corner strategy's turn)."""
    turning = (np.asarray(traj.v) == 0.0) & (np.asarray(traj.omega) != 0.0)
    if not turning.any():
        return []
    edges = np.diff(np.concatenate(([0], turning.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    return [(int(a), int(b)) for a, b in zip(starts, ends)]


def events(segments: Sequence[Segment], traj: Trajectory, metrics: RunMetrics) -> list[Event]:
    """The moments a reader looks for, in time order: each switch to a new segment, the start of
    each reversal, each rotation in place (start, and when it ends), the goal, an early stop."""
    out: list[Event] = []
    if len(traj) == 0:
        return out
    changes = np.flatnonzero(np.diff(traj.active) != 0) + 1
    for k in changes:
        out.append(Event("switch", moment(traj, int(k), f"switched to segment {int(traj.active[k])}")))
    for s in metrics.segments:
        if s.direction == "reversed":
            k = reversal_start(segments, traj, s.index)
            if k is not None:
                out.append(Event("reversal", moment(traj, k, f"began reversing on segment {s.index}")))
    for a, b in rotations(traj):
        duration = (b - a + 1) * traj.period
        at = moment(traj, a, f"rotation in place, {duration:.3g} s")
        out.append(Event("rotation", at, until=round(float(traj.t[b]), 9)))
    if traj.goal_step is not None:
        out.append(Event("goal", moment(traj, int(traj.goal_step), "reached the goal")))
    elif traj.stop_reason:
        out.append(Event("stop", moment(traj, len(traj) - 1, traj.stop_reason)))
    out.sort(key=lambda e: (e.at.step, e.kind))
    return out


def violation_runs(t: np.ndarray, values: np.ndarray, limit: int = 5) -> tuple[list[tuple[float, float, int]], int]:
    """The stretches where `values` < 0: ((t first, t last, samples), ...) for the first `limit`,
    and how many stretches there are in all."""
    bad = np.asarray(values, dtype=float) < 0.0
    if not bad.any():
        return [], 0
    edges = np.diff(np.concatenate(([0], bad.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    runs = [(round(float(t[a]), 9), round(float(t[b]), 9), int(b - a + 1)) for a, b in zip(starts, ends)]
    return runs[:limit], len(runs)
