"""Metrics of a run and the verdict against a case's expectations: pure functions of arrays.

Per segment: `direction` (forward / reversed / missed / not_reached), `max_deviation` (max
|xi1| while active), the closest approach to its end waypoint, the turn of the corner
entering it, and the direction that condition (32) of the paper predicts. Per run: goal,
time to goal, overall deviation, the largest distance to the planned path, the waypoints
entered in order, distance travelled.

Every criterion carries a signed `margin`: positive when it holds, negative when it fails,
zero only on its boundary (`Criterion` refuses a margin whose sign contradicts the result).
What decides the switch circles (closest approach, missed, directions) is computed on the
pose the controller saw (`Trajectory.seen`: the estimate where the level makes one);
deviations and the distance to the path on the true pose.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.core.geometry import Segment, turn_angle, wrap_angle

#: Window at the end of a run over which "still advancing along the segment" is judged, s.
ADVANCING_WINDOW = 1.0
#: The directions a segment can be travelled in.
DIRECTIONS = ("forward", "reversed", "missed", "not_reached")


@dataclass(frozen=True)
class Trajectory:
    """A run, sampled at every control step k (t = k * period): true pose and the command given.

    `measured` is the pose the controller saw (an (n, 3) array of x, y, theta) where the
    level estimates it (None: it saw the true pose). `stop_reason`: why the run ended before
    its duration without reaching the goal (None: it did not).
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
    stop_reason: str | None = None
    #: A contract controller's own report at each step: its active segment (-1: none) and its
    #: reason code (`harness.core.contract`); None for TFL (its active segment is `active`).
    reported_segment: np.ndarray | None = None
    reason: np.ndarray | None = None
    #: After the stop at the goal, the coast to rest (the MuJoCo levels: the command still in
    #: flight, the smoother, the wheels' inertia): an (m, 6) array of t, x, y, theta (the true
    #: pose) and the true v, omega, one row per control period after the goal step; None: not
    #: simulated (the kinematic level stops at once; a run that did not reach the goal).
    rest: np.ndarray | None = None
    #: Whether the coast ended at rest (False: it was cut at the cap, `plants.mujoco.COAST_CAP`).
    at_rest: bool | None = None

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
        if self.reported_segment is not None:
            out["reported_segment"] = self.reported_segment
        if self.reason is not None:
            out["reason"] = self.reason
        return out


@dataclass(frozen=True)
class SegmentMetrics:
    index: int
    direction: str
    max_deviation: float | None
    turn_angle_deg: float | None
    #: Condition (32)'s prediction, a statement about TFL: None for another controller's run.
    predicted_direction: str | None
    activated_at: float | None
    #: m: the closest the robot came to the segment's end waypoint while the segment was active.
    closest_approach: float | None = None
    #: s: when it came closest.
    closest_at: float | None = None
    #: m: where (x, y) it came closest, as the controller saw it.
    closest_point: tuple[float, float] | None = None
    #: deg: 90 minus the heading error when the segment became active: condition (32)'s
    #: margin (positive: predicts forward); None if never active.
    heading_margin_deg: float | None = None
    #: m, >= 0: how far the run was from another direction (see `evaluate`).
    direction_margin: float = 0.0
    switch_radius: float | None = None

    def as_dict(self) -> dict[str, Any]:
        radii = None
        if self.closest_approach is not None and self.switch_radius:
            radii = round(self.closest_approach / self.switch_radius, 6)
        return {
            "index": self.index,
            "direction": self.direction,
            "turn_angle_deg": self.turn_angle_deg,
            "predicted_direction": self.predicted_direction,
            "max_deviation": self.max_deviation,
            "activated_at": self.activated_at,
            "closest_approach": self.closest_approach,
            "closest_approach_radii": radii,
            "closest_at": self.closest_at,
            "closest_point": None if self.closest_point is None else list(self.closest_point),
            "heading_margin_deg": self.heading_margin_deg,
            "direction_margin": self.direction_margin,
        }


@dataclass(frozen=True)
class RunMetrics:
    segments: tuple[SegmentMetrics, ...]
    goal_reached: bool
    time_to_goal: float | None
    max_deviation: float | None
    distance: float
    duration: float
    #: m: the largest distance from the robot to the planned polyline, over the whole run.
    max_path_distance: float = 0.0
    #: Switch circles entered, in order (the last waypoint's is the goal's).
    waypoints_entered: int = 0
    #: m: goal reached: r - |xi1| at the goal; not reached: minus the path left to the goal circle.
    goal_margin: float = 0.0
    #: m: the path left to the goal circle at the closest approach (0 when reached).
    distance_left: float = 0.0
    stop_reason: str | None = None
    #: After the stop at the goal: the distance travelled to rest (m), the time it took (s), and
    #: the true distance from the last waypoint at rest (m); None where the goal was not reached.
    #: On the kinematic level the robot stops at once: 0, 0 and the distance at the goal step.
    coast_distance: float | None = None
    coast_duration: float | None = None
    goal_distance_at_rest: float | None = None

    @property
    def first_waypoint_not_entered(self) -> int | None:
        """Index (into the path) of the first waypoint whose switch circle was not entered."""
        return None if self.goal_reached else self.waypoints_entered + 1


@dataclass(frozen=True)
class Criterion:
    """One expectation checked: `margin` > 0 holds, < 0 fails, 0 only on the boundary.

    The margin is in the criterion's own unit (m, s, a fraction, a robustness), finite.
    """

    name: str
    expected: Any
    actual: Any
    passed: bool
    margin: float
    #: Over a population of seeds: the share of them on which the criterion holds (None: one run).
    fraction: float | None = None

    def __post_init__(self) -> None:
        m = self.margin
        if not (isinstance(m, (int, float)) and not isinstance(m, bool) and math.isfinite(m)):
            raise ValueError(f"criterion {self.name}: margin must be a finite number, got {m!r}")
        if (m > 0 and not self.passed) or (m < 0 and self.passed):
            raise ValueError(f"criterion {self.name}: margin {m!r} contradicts passed={self.passed}")

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "expected": self.expected,
            "actual": self.actual,
            "passed": self.passed,
            "margin": self.margin,
            "fraction": self.fraction,
        }


def predict_direction(heading: float, seg: Segment) -> str:
    """Condition (32): forward iff the heading lies within 90 deg of the segment's direction."""
    return "forward" if abs(wrap_angle(heading - seg.heading)) < 0.5 * math.pi else "reversed"


def waypoint_unreachable(seg: Segment, x: float, y: float, theta: float, switch_radius: float, band: float) -> bool:
    """True when the robot, driven by the TFL law on `seg`, can no longer enter its end circle.

    It is past the circle (eta > l + r), heading away from it (|e| < 90 deg, so eta grows),
    and within `band` = k2 / k1 of the line, where the law turns a heading at e = +-90 deg
    back into U+ (omega = -(k1 xi1 + k2 sin e) / cos e points inward there): it follows the
    line away for ever.
    """
    eta = seg.mx * x + seg.my * y + seg.n
    if eta <= seg.length + switch_radius:
        return False
    if seg.mx * math.cos(theta) + seg.my * math.sin(theta) <= 0.0:
        return False
    return abs(seg.vx * x + seg.vy * y + seg.d) < band


def unreachable_stop(
    segments: Sequence[Segment], switch_radius: float, k1: float, k2: float
) -> Callable[[int, float, float, float], str | None]:
    """A stop predicate for the run loop: (active, x, y, theta seen) -> why to stop, or None.

    Its first test, eta > l + r (`waypoint_unreachable`'s), is made from a per-segment table;
    `stop.candidates(active, x, y)` makes it over arrays of steps (numpy, the same operations,
    so exactly the steps that pass it), for a loop that asks about many steps at once;
    `stop.beyond` is its table, (mx, my, n, length + switch_radius) per segment."""
    band = k2 / k1
    beyond = [(s.mx, s.my, s.n, s.length + switch_radius) for s in segments]

    def stop(active: int, x: float, y: float, theta: float) -> str | None:
        mx, my, n, far = beyond[active]
        if mx * x + my * y + n <= far or not waypoint_unreachable(segments[active], x, y, theta, switch_radius, band):
            return None
        return f"waypoint {active + 1} unreachable: past its switch circle and following the line away from it"

    def candidates(active: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The indexes, in order, of the steps at which `stop` may give a reason (NaN included)."""
        edges = [0, *(np.flatnonzero(active[1:] != active[:-1]) + 1).tolist(), active.size]
        found = []
        for lo, hi in zip(edges, edges[1:]):  # runs of one active segment: its numbers broadcast
            mx, my, n, far = beyond[active[lo]]
            eta = x[lo:hi] * mx
            eta += y[lo:hi] * my
            eta += n
            within = eta <= far
            if not within.all():
                found.append(np.flatnonzero(~within) + lo)
        return np.concatenate(found) if found else np.empty(0, dtype=np.intp)

    stop.candidates = candidates  # type: ignore[attr-defined]
    # the first test's table, for a loop in C that makes it itself (harness.sim.closed_loop)
    stop.beyond = tuple(beyond)  # type: ignore[attr-defined]
    return stop


#: Relative slack between a squared distance dx*dx + dy*dy and the square of np.hypot(dx, dy):
#: both are within a few ulps (1e-15) of the exact value; 1e-9 is a million times that.
_SQUARE_SLACK = 1e-9
#: Below this squared distance (m^2), dx*dx may lose its relative precision (subnormals):
#: the pruned searches then take every point.
_SQUARE_FLOOR = 1e-200


def distance_to_polyline(segments: Sequence[Segment], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance of each point to the path (the union of the segments, ends included)."""
    best = np.full(x.shape, np.inf)
    for seg in segments:
        along = np.clip(seg.mx * x + seg.my * y + seg.n, 0.0, seg.length)
        px = seg.start[0] + along * seg.mx
        py = seg.start[1] + along * seg.my
        np.minimum(best, np.hypot(x - px, y - py), out=best)
    return best


def max_distance_to_polyline(segments: Sequence[Segment], x: np.ndarray, y: np.ndarray) -> float:
    """max(distance_to_polyline(segments, x, y)), the same bits, without a hypot per point.

    np.hypot costs ten times a multiply: the squared distances (of the same offsets from each
    segment's nearest point) pick the few points that can be the farthest, within
    `_SQUARE_SLACK` of the largest, and only those get np.hypot of their offsets, as
    `distance_to_polyline` computes them. Where the squares cannot be trusted (not finite,
    or tiny), every point does."""
    offsets = []
    square = None
    for seg in segments:
        along = seg.mx * x + seg.my * y + seg.n
        np.minimum(np.maximum(along, 0.0, out=along), seg.length, out=along)  # np.clip's arithmetic
        dx = x - (seg.start[0] + along * seg.mx)
        dy = y - (seg.start[1] + along * seg.my)
        offsets.append((dx, dy))
        here = dx * dx
        here += dy * dy
        square = here if square is None else np.minimum(square, here, out=square)
    top = square.max()
    near = slice(None)
    if np.isfinite(top) and top > _SQUARE_FLOOR:
        near = np.flatnonzero(square >= top * (1.0 - _SQUARE_SLACK))
    best = None
    for dx, dy in offsets:
        here = np.hypot(dx[near], dy[near])
        best = here if best is None else np.minimum(best, here, out=best)
    return float(best.max())


def _closest(dx: np.ndarray, dy: np.ndarray) -> tuple[int, float]:
    """(j, np.hypot(dx[j], dy[j])) of the first j where np.hypot(dx, dy) is smallest (np.argmin),
    the same bits, computing np.hypot only where the squared distance can be the smallest."""
    square = dx * dx + dy * dy
    low = square.min()
    if np.isfinite(low) and low > _SQUARE_FLOOR:
        near = np.flatnonzero(square <= low * (1.0 + _SQUARE_SLACK))
    else:
        near = np.arange(dx.size)
    gap = np.hypot(dx[near], dy[near])
    j = int(gap.argmin())
    return int(near[j]), float(gap[j])


def steps_per_segment(active: np.ndarray, n_segments: int) -> list[tuple[slice | np.ndarray, range | np.ndarray]]:
    """For each segment, the steps it was active at: (what indexes a per-step array, their numbers).

    Where `active` never decreases (the supervisor only moves on: every run of the harness),
    slices and ranges, so the per-segment arrays are views rather than gathered copies; else
    index arrays (np.flatnonzero). Either way the same steps in the same order."""
    if (active[1:] >= active[:-1]).all():
        bounds = np.searchsorted(active, np.arange(n_segments + 1)).tolist()
        steps = range(active.size)
        return [(slice(a, b), steps[a:b]) for a, b in zip(bounds, bounds[1:])]
    out = []
    for i in range(n_segments):
        idx = np.flatnonzero(active == i)
        out.append((idx, idx))
    return out


def advancing_window(period: float) -> int:
    """Samples over which "still advancing along the segment" is judged (`ADVANCING_WINDOW`)."""
    return max(2, int(round(ADVANCING_WINDOW / period)))


@dataclass(frozen=True)
class SegmentSteps:
    """What the steps one segment was active at reduce to: every per-step number `evaluate`
    uses of it. xi1 on the true pose; eta (progress along it) and the distance to its end
    waypoint on the pose the controller saw."""

    #: the step it became active at, and how many steps it was active
    first: int
    count: int
    #: max |xi1| over its steps
    max_deviation: float
    #: the first of its steps at the smallest distance to its end waypoint, and that distance (np.hypot)
    closest_step: int
    closest: float
    #: eta: its largest, at its first step, at its last, and `advancing_window` samples before
    #: the last (or the first); needed of the segment active at the end only (None elsewhere)
    eta_max: float | None
    eta_first: float | None
    eta_last: float | None
    eta_back: float | None


@dataclass(frozen=True)
class RunSteps:
    """A run reduced to the numbers `evaluate` needs: per segment (None: never active), the
    largest distance to the path (true pose) and the distance travelled (sum of np.hypot of
    the steps). `reduce_run` computes it; an engine may compute the same numbers its own way
    (the batch engine: in C) and hand them to `evaluate`."""

    segments: tuple[SegmentSteps | None, ...]
    #: per segment, the first step at which a later one was active (the run's length if none)
    after: tuple[int, ...]
    max_path_distance: float
    distance: float


def reduce_run(segments: Sequence[Segment], traj: Trajectory) -> RunSteps:
    """The per-step reductions of `traj` on the path of `segments` (see `RunSteps`)."""
    active = traj.active
    sx, sy, _ = traj.seen()
    window = advancing_window(traj.period)
    last = int(active[-1])
    out, after = [], []
    for seg, (steps, idx) in zip(segments, steps_per_segment(active, len(segments))):
        if isinstance(idx, range):
            after.append(idx.stop)
        else:
            later = np.flatnonzero(active > seg.index)
            after.append(int(later[0]) if later.size else active.size)
        if not len(idx):
            out.append(None)
            continue
        xi1 = seg.vx * traj.x[steps] + seg.vy * traj.y[steps] + seg.d
        ex, ey = seg.end
        j, closest = _closest(sx[steps] - ex, sy[steps] - ey)
        eta_max = eta_first = eta_last = eta_back = None
        if seg.index == last:  # only the segment active at the end is judged by its progress
            eta = seg.mx * sx[steps] + seg.my * sy[steps] + seg.n
            eta_max, eta_first, eta_last = float(eta.max()), float(eta[0]), float(eta[-1])
            eta_back = float(eta[max(0, eta.size - window)])
        out.append(
            SegmentSteps(
                first=int(idx[0]),
                count=len(idx),
                max_deviation=float(np.abs(xi1, out=xi1).max()),
                closest_step=int(idx[j]),
                closest=closest,
                eta_max=eta_max,
                eta_first=eta_first,
                eta_last=eta_last,
                eta_back=eta_back,
            )
        )
    x, y = traj.x, traj.y
    return RunSteps(
        segments=tuple(out),
        after=tuple(after),
        max_path_distance=max_distance_to_polyline(segments, x, y),
        distance=float(np.hypot(x[1:] - x[:-1], y[1:] - y[:-1]).sum()),  # np.diff's arithmetic
    )


def evaluate(
    segments: Sequence[Segment], traj: Trajectory, switch_radius: float, steps: RunSteps | None = None, tfl: bool = True
) -> RunMetrics:
    """The metrics of trajectory `traj` on the path of `segments` (`steps`: its reductions,
    `reduce_run(segments, traj)` when not given). `tfl`: the run is TFL's; condition (32) (the
    segments' `predicted_direction` and `heading_margin_deg`) is about TFL alone, None otherwise.

    Direction of segment i (eta: progress along it, l: its length, r: the switch radius):
    - `forward`: left through its end waypoint's switch circle (margin r - |xi1| at the switch:
      how far sideways from passing beside the circle), or, active at the end of the run,
      still advancing over the last second and never past l + r (margin: the smaller of the
      last second's progress and l + r - max eta);
    - `missed`: left for a later waypoint's circle without entering its own (a contract
      controller that cut the corner: `harness.core.contract.track`), or active at the end and
      eta went beyond l + r: the robot passed its end waypoint without entering the circle
      (margin: closest approach - r; for a run that was not stopped
      as unreachable, at most max eta - l - r too);
    - `reversed`: active at the end, not advancing, net progress below -r (margin: the smallest
      slack of the three conditions);
    - `not_reached`: never active, or active and standing (margin: for a later segment, the
      closest approach to the active segment's waypoint minus r).
    """
    if steps is None:
        steps = reduce_run(segments, traj)
    r = switch_radius
    sx, sy, sth = traj.seen()
    t = traj.t
    last_active = int(traj.active[-1])
    goal = traj.goal_step is not None
    entered = last_active + (1 if goal else 0)
    in_order = entered  # switch circles entered in order, up to the first one cut
    out = []
    later_margin = 0.0
    for seg, reduced in zip(segments, steps.segments):
        i = seg.index
        turn = None if i == 0 else math.degrees(turn_angle(segments[i - 1], seg))
        closest = closest_at = kc = None
        heading_margin = None
        if reduced is not None:
            max_dev = reduced.max_deviation
            k0 = reduced.first
            # Judged on the heading the controller saw: it is the one the law acts on (on
            # mujoco-field the estimate's sign decides a 90 deg corner, the true heading's does not).
            predicted = predict_direction(float(sth[k0]), seg)
            heading_margin = 90.0 - abs(math.degrees(wrap_angle(float(sth[k0]) - seg.heading)))
            activated_at = round(float(t[k0]), 9)  # t = k * period: drop the last-bit noise
            kc, closest = reduced.closest_step, reduced.closest
            closest_at = round(float(t[kc]), 9)
        else:
            max_dev = None
            activated_at = None
            # Never driven: the prediction for a robot settled on the previous segment.
            predicted = "forward" if turn is None or abs(turn) < 90.0 else "reversed"
            if i == 0:
                predicted = predict_direction(float(sth[0]), seg)
        if i < entered:
            # Left through its end waypoint's switch circle: the step where the switch happened.
            k = traj.goal_step if goal and i == last_active else steps.after[i]
            ex, ey = seg.end
            dx, dy = float(sx[k]) - ex, float(sy[k]) - ey
            at_switch = float(math.hypot(dx, dy))
            if not tfl and dx * dx + dy * dy > r * r:
                # Left for a later waypoint's circle (the harness's tracking of a contract
                # controller, harness.core.contract.track): this one was cut, never entered.
                # TFL's switches are its supervisor's (a co-simulation records the pose a
                # step apart from them): they are the circles entered.
                direction = "missed"
                if closest is None or at_switch < closest:
                    kc = k
                    closest, closest_at = at_switch, round(float(t[k]), 9)
                margin = closest - r
                in_order = min(in_order, i)
            else:
                direction = "forward"
                margin = r - abs(seg.vx * sx[k] + seg.vy * sy[k] + seg.d)
                if closest is None or at_switch <= closest:
                    kc = k
                    closest, closest_at = at_switch, round(float(t[k]), 9)
        elif i > last_active:
            direction = "not_reached"
            margin = later_margin
        else:
            beyond = reduced.eta_max - (seg.length + r)
            recent = reduced.eta_last - reduced.eta_back
            net = reduced.eta_last - reduced.eta_first
            if beyond > 0.0:
                direction = "missed"
                # A run stopped as unreachable has proved the miss: only the circle counts.
                margin = closest - r if traj.stop_reason else min(beyond, closest - r)
            elif reduced.count > 1 and recent > 0.0:
                direction = "forward"  # still advancing along it when the run ends
                margin = min(recent, -beyond)
            elif net < -r:
                direction = "reversed"
                margin = min(-net - r, -recent, -beyond)
            else:
                direction = "not_reached"
                margin = min(-recent, net + r, -beyond)
            later_margin = closest - r
        if not tfl:
            predicted = heading_margin = None
        out.append(
            SegmentMetrics(
                i,
                direction,
                max_dev,
                turn,
                predicted,
                activated_at,
                closest_approach=closest,
                closest_at=closest_at,
                closest_point=None if kc is None else (float(sx[kc]), float(sy[kc])),
                heading_margin_deg=heading_margin,
                direction_margin=float(margin),
                switch_radius=r,
            )
        )
    forward_devs = [s.max_deviation for s in out if s.direction == "forward" and s.max_deviation is not None]
    if goal:
        goal_margin, left = out[-1].direction_margin, 0.0
    else:
        left = (out[last_active].closest_approach - r) + sum(s.length for s in segments[last_active + 1 :])
        goal_margin = -left
    coast = coast_of(segments, traj) if goal else (None, None, None)
    return RunMetrics(
        segments=tuple(out),
        goal_reached=goal,
        time_to_goal=round(float(t[traj.goal_step]), 9) if goal else None,
        max_deviation=max(forward_devs) if forward_devs else None,
        distance=steps.distance,
        duration=float(t[-1]),
        max_path_distance=steps.max_path_distance,
        waypoints_entered=in_order,
        goal_margin=float(goal_margin),
        distance_left=float(left),
        stop_reason=traj.stop_reason,
        coast_distance=coast[0],
        coast_duration=coast[1],
        goal_distance_at_rest=coast[2],
    )


def coast_of(segments: Sequence[Segment], traj: Trajectory) -> tuple[float, float, float]:
    """(distance travelled after the goal step, its duration, the true distance from the last
    waypoint at rest) of a run that reached the goal: from `traj.rest`, or, where no coast was
    simulated, the goal step's pose (the robot stops at once)."""
    ex, ey = segments[-1].end
    k = traj.goal_step
    x0, y0 = float(traj.x[k]), float(traj.y[k])
    if traj.rest is None or not len(traj.rest):
        return 0.0, 0.0, float(math.hypot(x0 - ex, y0 - ey))
    xs = np.concatenate([[x0], traj.rest[:, 1]])
    ys = np.concatenate([[y0], traj.rest[:, 2]])
    distance = float(np.hypot(np.diff(xs), np.diff(ys)).sum())
    duration = float(traj.rest[-1, 0] - traj.t[k])
    return distance, round(duration, 9), float(math.hypot(xs[-1] - ex, ys[-1] - ey))


def _at_most(name: str, bound: float, actual: float) -> Criterion:
    return Criterion(name, f"<= {bound:g}", round(actual, 6), actual <= bound, bound - actual)


def _one_of(wanted) -> tuple[str, ...]:
    return (wanted,) if isinstance(wanted, str) else tuple(wanted)


def _waypoints_criterion(wanted: int, metrics: RunMetrics) -> Criterion:
    """Exactly `wanted` switch circles entered in order; margin: how firm the count entered is."""
    segs = metrics.segments
    got = metrics.waypoints_entered
    slacks = []
    slacks += [s.direction_margin for s in segs[:got]]  # r - |xi1| where each was entered
    if got < len(segs):
        slacks.append(segs[got].closest_approach - segs[got].switch_radius)  # the next one, not entered
    slack = min(slacks)
    passed = got == wanted
    actual = got if got == len(segs) else f"{got} (waypoint {got + 1} not entered)"
    return Criterion("waypoints", wanted, actual, passed, slack if passed else -slack)


def judge(expect, metrics: RunMetrics, speed: float | None = None) -> list[Criterion]:
    """One criterion per expectation the case sets (`expect` is a cases.Expectation).

    Margins (positive: holds): goal: `goal_margin` (m), its negative when the goal must not be
    reached; a direction: the segment's `direction_margin` (m), negative when the direction
    is not one of those wanted; a bound: bound minus actual; time to goal not reached: minus
    the path left over `speed` (s); waypoints: see `_waypoints_criterion`. A direction of
    `any` asserts nothing and makes no criterion.
    """
    criteria = []
    if expect.goal_reached is not None:
        m = metrics.goal_margin if expect.goal_reached else -metrics.goal_margin
        criteria.append(
            Criterion("goal_reached", expect.goal_reached, metrics.goal_reached, expect.goal_reached == metrics.goal_reached, m)
        )
    if expect.directions is not None:
        for seg, wanted in zip(metrics.segments, expect.directions):
            if wanted == "any":
                continue
            allowed = _one_of(wanted)
            ok = seg.direction in allowed
            shown = allowed[0] if len(allowed) == 1 else " or ".join(allowed)
            m = seg.direction_margin if ok else -seg.direction_margin
            criteria.append(Criterion(f"direction[{seg.index}]", shown, seg.direction, ok, m))
    if getattr(expect, "waypoints", None) is not None:
        wanted = len(metrics.segments) if expect.waypoints == "all" else int(expect.waypoints)
        criteria.append(_waypoints_criterion(wanted, metrics))
    if expect.max_deviation is not None:
        if metrics.max_deviation is None:
            # Over the forward segments: with none (every segment reversed, missed or not
            # reached) the bound holds vacuously, as for a deviation of 0; the directions
            # and max_path_distance are the criteria that speak then.
            criteria.append(Criterion("max_deviation", f"<= {expect.max_deviation:g}", None, True, expect.max_deviation))
        else:
            criteria.append(_at_most("max_deviation", expect.max_deviation, metrics.max_deviation))
    if getattr(expect, "max_path_distance", None) is not None:
        criteria.append(_at_most("max_path_distance", expect.max_path_distance, metrics.max_path_distance))
    if getattr(expect, "goal_distance_at_rest", None) is not None:
        bound = expect.goal_distance_at_rest
        if metrics.goal_distance_at_rest is None:  # never stopped at the goal: nothing came to rest there
            criteria.append(Criterion("goal_distance_at_rest", f"<= {bound:g}", None, False, metrics.goal_margin))
        else:
            criteria.append(_at_most("goal_distance_at_rest", bound, metrics.goal_distance_at_rest))
    if expect.time_to_goal_max is not None:
        bound = expect.time_to_goal_max
        if metrics.time_to_goal is None:
            if speed is None:
                raise ValueError("judge: time_to_goal_max needs the controller's speed for its margin")
            criteria.append(Criterion("time_to_goal", f"<= {bound:g}", None, False, -metrics.distance_left / speed))
        else:
            criteria.append(_at_most("time_to_goal", bound, metrics.time_to_goal))
    return criteria


def _text(value: Any) -> str:
    """A criterion's actual value as a population's table joins them: a yes/no as the case file
    writes it (`true`, not `True`)."""
    return ("true" if value else "false") if isinstance(value, bool) else str(value)


def population_criteria(per_seed: Sequence[Sequence[Criterion]], fraction: float = 1.0) -> list[Criterion]:
    """The criteria of a population of runs (one list per seed, the same names in each).

    A criterion holds when it holds on at least ceil(fraction * N) of the N seeds; its margin
    is the margin of the seed ranked ceil(fraction * N) from the best (fraction 1: the worst
    seed's), so its sign is the population's result whenever each seed's sign is its own.
    """
    if not per_seed:
        raise ValueError("a population needs at least one run")
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction!r}")
    n = len(per_seed)
    need = max(1, math.ceil(fraction * n - 1e-9))
    names = [c.name for c in per_seed[0]]
    out = []
    for j, name in enumerate(names):
        column = [run[j] for run in per_seed]
        if any(c.name != name for c in column) or any(len(run) != len(names) for run in per_seed):
            raise ValueError(f"the seeds' runs have different criteria (at {name})")
        holding = sum(c.passed for c in column)
        margin = sorted((c.margin for c in column), reverse=True)[need - 1]
        actuals = sorted({_text(c.actual) for c in column})
        actual = column[0].actual if len(actuals) == 1 else " | ".join(actuals)
        expected = column[0].expected if need == n else f"{_text(column[0].expected)} (on >= {need} of {n})"
        out.append(Criterion(name, expected, actual, holding >= need, margin, fraction=holding / n))
    return out
