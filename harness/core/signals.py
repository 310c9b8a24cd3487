"""The signals of a run that requirements (STL formulas) speak about: one sample per control step.

Pure functions of the recorded trajectory and the path: numbers in, arrays out. Every signal
is sampled at t = k * period, the instants at which the controller acted; the pose is the
true one (what the robot did, not what it saw), `active_segment` the segment the supervisor
had active at that step (0-based, as in the report's `segments`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from harness.core.geometry import Segment
from harness.core.metrics import Trajectory, distance_to_polyline

#: Every signal by name, with its unit and meaning (the README's table is this one).
SIGNALS: dict[str, str] = {
    "t": "s: time of the control step, k * period",
    "x": "m: true position, x",
    "y": "m: true position, y",
    "theta": "rad: true heading (unwrapped, as the plant integrates it)",
    "v": "m/s: commanded forward speed (0 once the goal is reached)",
    "omega": "rad/s: commanded turn rate",
    "xi1": "m: signed distance to the active segment's line, positive on its left",
    "heading_error": "rad: heading minus the active segment's direction, in (-pi, pi]",
    "path_distance": "m: distance to the planned path (the polyline, every segment)",
    "goal_distance": "m: distance to the last waypoint",
    "progress": "m: position along the active segment's line, 0 at its start, its length at its end",
    "progress_rate": "m/s: rate of `progress` over the step that follows the sample "
    "(the last sample repeats the one before, or is 0 at the goal, where the robot stops)",
    "active_segment": "index of the active segment, 0-based",
    "segments_left": "segments after the active one (0 on the last): with goal_distance, the goal as the "
    "supervisor sees it (a path may end near where it passes earlier)",
}

#: Each signal's physical unit, as its SIGNALS text opens it ("m: ..."); the two counts
#: (active_segment, segments_left) have none.
UNITS: dict[str, str] = {name: text.split(":", 1)[0] for name, text in SIGNALS.items() if text.split(" ", 1)[0].endswith(":")}


def _segment_arrays(segments: Sequence[Segment]) -> dict[str, np.ndarray]:
    fields = ("mx", "my", "vx", "vy", "d", "n", "heading", "length")
    out = {f: np.array([getattr(s, f) for s in segments]) for f in fields}
    out["x0"] = np.array([s.start[0] for s in segments])
    out["y0"] = np.array([s.start[1] for s in segments])
    return out


def run_signals(segments: Sequence[Segment], traj: Trajectory) -> dict[str, np.ndarray]:
    """Every signal of SIGNALS for trajectory `traj` on the path of `segments`, as float arrays."""
    s = _segment_arrays(segments)
    a = traj.active
    x, y, theta = traj.x, traj.y, traj.theta
    mx, my = s["mx"][a], s["my"][a]
    progress = mx * x + my * y + s["n"][a]
    # Advance over step k measured along the segment active at step k (a switch at k + 1
    # does not make the rate jump by the new segment's offset).
    rate = np.empty_like(progress)
    if len(traj) > 1:
        rate[:-1] = (mx[:-1] * np.diff(x) + my[:-1] * np.diff(y)) / traj.period
        rate[-1] = 0.0 if traj.goal_step is not None else rate[-2]
    else:
        rate[:] = 0.0
    heading_error = np.remainder(theta - s["heading"][a] + math.pi, 2.0 * math.pi) - math.pi
    heading_error[heading_error == -math.pi] = math.pi  # (-pi, pi], as geometry.wrap_angle
    gx, gy = segments[-1].end
    return {
        "t": np.asarray(traj.t, dtype=float),
        "x": np.asarray(x, dtype=float),
        "y": np.asarray(y, dtype=float),
        "theta": np.asarray(theta, dtype=float),
        "v": np.asarray(traj.v, dtype=float),
        "omega": np.asarray(traj.omega, dtype=float),
        "xi1": s["vx"][a] * x + s["vy"][a] * y + s["d"][a],
        "heading_error": heading_error,
        "path_distance": distance_to_polyline(segments, x, y),
        "goal_distance": np.hypot(x - gx, y - gy),
        "progress": progress,
        "progress_rate": rate,
        "active_segment": a.astype(float),
        "segments_left": (len(segments) - 1 - a).astype(float),
    }
