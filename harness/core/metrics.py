"""Metrics of a run and the verdict against a case's expectations: pure functions of arrays.

Per segment: `direction` (forward / reversed / not_reached), `max_deviation` (max |xi1|
while active), the turn of the corner entering it, and the direction that condition (32)
of the paper predicts. Per run: goal, time to goal, overall deviation, distance travelled.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.core.geometry import Segment, turn_angle, wrap_angle

#: Window at the end of a run over which "still advancing along the segment" is judged, s.
ADVANCING_WINDOW = 1.0


@dataclass(frozen=True)
class Trajectory:
    """A run, sampled at every control step k (t = k * period): true pose and the command given.

    `measured` is the pose the controller saw (an (n, 3) array of x, y, theta) where the
    level estimates it (None: it saw the true pose).
    """

    period: float
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    active: np.ndarray
    goal_step: int | None
    measured: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t)

    def seen(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The pose the controller saw at each step: the estimate where there is one, else the true pose."""
        if self.measured is None:
            return self.x, self.y, self.theta
        return self.measured[:, 0], self.measured[:, 1], self.measured[:, 2]

    def cross_track(self, segments: Sequence[Segment]) -> np.ndarray:
        """xi1 at each step: the signed distance of the pose the controller saw to its active
        segment's line. The same arithmetic as the controller's, so equal to its output bit for
        bit; computed here rather than recorded, which keeps the loop one list shorter."""
        vx = np.array([s.vx for s in segments])[self.active]
        vy = np.array([s.vy for s in segments])[self.active]
        d = np.array([s.d for s in segments])[self.active]
        x, y, _ = self.seen()
        return vx * x + vy * y + d

    def signals(self, segments: Sequence[Segment]) -> dict[str, np.ndarray]:
        """Every per-step signal by name (the columns of `run --trajectory`), in a fixed order."""
        out = {
            "t": self.t,
            "x": self.x,
            "y": self.y,
            "theta": self.theta,
            "v": self.v,
            "omega": self.omega,
            "active_segment": self.active,
            "xi1": self.cross_track(segments),
        }
        if self.measured is not None:
            out["x_measured"], out["y_measured"], out["theta_measured"] = self.measured.T
        return out


@dataclass(frozen=True)
class SegmentMetrics:
    index: int
    direction: str
    max_deviation: float | None
    turn_angle_deg: float | None
    predicted_direction: str
    activated_at: float | None

    def as_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "direction": self.direction,
            "turn_angle_deg": self.turn_angle_deg,
            "predicted_direction": self.predicted_direction,
            "max_deviation": self.max_deviation,
            "activated_at": self.activated_at,
        }


@dataclass(frozen=True)
class RunMetrics:
    segments: tuple[SegmentMetrics, ...]
    goal_reached: bool
    time_to_goal: float | None
    max_deviation: float | None
    distance: float
    duration: float


@dataclass(frozen=True)
class Criterion:
    """One expectation judged: `margin` is signed (>= 0: holds, by how much), None where not defined."""

    name: str
    expected: Any
    actual: Any
    passed: bool
    margin: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "expected": self.expected,
            "actual": self.actual,
            "passed": self.passed,
            "margin": self.margin,
        }


def predict_direction(heading: float, seg: Segment) -> str:
    """Condition (32): forward iff the heading lies within 90 deg of the segment's direction."""
    return "forward" if abs(wrap_angle(heading - seg.heading)) < 0.5 * math.pi else "reversed"


def evaluate(segments: Sequence[Segment], traj: Trajectory, switch_radius: float) -> RunMetrics:
    """The metrics of trajectory `traj` on the path of `segments`."""
    active = traj.active
    last_active = int(active[-1])
    goal = traj.goal_step is not None
    window = max(2, int(round(ADVANCING_WINDOW / traj.period)))
    out = []
    for seg in segments:
        i = seg.index
        turn = None if i == 0 else math.degrees(turn_angle(segments[i - 1], seg))
        idx = np.flatnonzero(active == i)
        if idx.size:
            xs, ys = traj.x[idx], traj.y[idx]
            max_dev = float(np.max(np.abs(seg.vx * xs + seg.vy * ys + seg.d)))
            k0 = int(idx[0])
            predicted = predict_direction(float(traj.theta[k0]), seg)
            activated_at = round(float(traj.t[k0]), 9)  # t = k * period: drop the last-bit noise
        else:
            max_dev = None
            activated_at = None
            # Never driven: the prediction for a robot settled on the previous segment.
            predicted = "forward" if turn is None or abs(turn) < 90.0 else "reversed"
            if i == 0:
                predicted = predict_direction(float(traj.theta[0]), seg)
        if i < last_active or (goal and i == last_active):
            direction = "forward"  # left through its end waypoint's switch circle
        elif i > last_active:
            direction = "not_reached"
        else:
            eta = seg.mx * traj.x[idx] + seg.my * traj.y[idx] + seg.n
            recent = eta[-1] - eta[max(0, eta.size - window)]
            if eta.size > 1 and recent > 0.0:
                direction = "forward"  # still advancing along it when the run ends
            elif eta[-1] - eta[0] < -switch_radius:
                direction = "reversed"
            else:
                direction = "not_reached"
        out.append(SegmentMetrics(i, direction, max_dev, turn, predicted, activated_at))
    forward_devs = [s.max_deviation for s in out if s.direction == "forward" and s.max_deviation is not None]
    distance = float(np.sum(np.hypot(np.diff(traj.x), np.diff(traj.y))))
    return RunMetrics(
        segments=tuple(out),
        goal_reached=goal,
        time_to_goal=round(float(traj.t[traj.goal_step]), 9) if goal else None,
        max_deviation=max(forward_devs) if forward_devs else None,
        distance=distance,
        duration=float(traj.t[-1]),
    )


def _at_most(name: str, bound: float, actual: float | None, holds_if_none: bool) -> Criterion:
    passed = holds_if_none if actual is None else actual <= bound
    return Criterion(name, f"<= {bound:g}", None if actual is None else round(actual, 6), passed)


def judge(expect, metrics: RunMetrics) -> list[Criterion]:
    """One criterion per expectation the case sets (`expect` is a cases.Expectation)."""
    criteria = []
    if expect.goal_reached is not None:
        criteria.append(
            Criterion("goal_reached", expect.goal_reached, metrics.goal_reached, expect.goal_reached == metrics.goal_reached)
        )
    if expect.directions is not None:
        for seg, wanted in zip(metrics.segments, expect.directions):
            criteria.append(Criterion(f"direction[{seg.index}]", wanted, seg.direction, wanted in ("any", seg.direction)))
    if expect.max_deviation is not None:
        # Over the forward segments: with none (every segment reversed or not reached) the
        # bound holds vacuously; the directions criteria are the ones that fail then.
        criteria.append(_at_most("max_deviation", expect.max_deviation, metrics.max_deviation, holds_if_none=True))
    if expect.time_to_goal_max is not None:
        criteria.append(_at_most("time_to_goal", expect.time_to_goal_max, metrics.time_to_goal, holds_if_none=False))
    return criteria
