"""Two path followers besides TFL: pure pursuit (R. C. Coulter, "Implementation of the Pure
Pursuit Path Tracking Algorithm", CMU-RI-TR-92-01, 1992) and Nav2's Regulated Pure Pursuit with
rotate-to-heading (nav2_regulated_pure_pursuit_controller), as functions of numbers on a
piecewise-linear path, and the classes of the controller contract around them.

Both steer toward a goal point on the path ("carrot") at the lookahead distance L from the
robot: curvature k = 2 y_r / d^2 (y_r the goal point's lateral offset in the robot's frame, d its
distance; = 2 sin(alpha) / L on the path), omega = v k. On the polyline:

- the closest point is searched ahead of the previous one (never behind: progress never goes
  backward), over the segments that start within `SEARCH_WINDOW` lookahead distances of it along
  the path, so that a path coming back near itself is not skipped;
- the goal point is the first point beyond the closest point at distance L from the robot: on
  the first segment whose end is L or farther, where the circle of radius L crosses it; the
  closest point itself when that is L or farther; the last waypoint when no point of the rest
  of the path is that far (the final approach: the robot drives at the goal).
- the goal is reached (latched: v = omega = 0 from then on) once the closest point is on the
  last segment and the robot within `switch_radius` of the last waypoint: a path that ends
  near where it starts is followed first.

What a step remembers is a `PursuitState` (C's PursuitState, fmu/src/pursuit_core.h); the C
core does the same operations in the same order, so both agree bit for bit
(tests/test_pursuit.py). sqrt, not hypot, everywhere: Python's hypot is not the C library's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from math import atan2, cos, sin, sqrt

#: The closest point is searched over the segments starting within this many lookahead
#: distances (along the path) of the previous one.
SEARCH_WINDOW = 2.0
#: Nav2's calculateCurvature: a goal point closer than sqrt(this) (m) gives curvature 0.
MIN_CARROT_DIST2 = 0.001
#: Most waypoints of a path (the FMUs' arrays): C's PURSUIT_MAX_WAYPOINTS.
MAX_WAYPOINTS = 64
#: Reason codes of the controller contract.
REASON_NONE, REASON_GOAL, REASON_ROTATING = 0, 1, 2

#: A step's command: (v, omega, active segment (the closest point's, from 0), reason).
Command = tuple[float, float, int, int]


@dataclass(frozen=True, slots=True)
class Polyline:
    """The path: waypoints, and per segment its length and unit direction (C's PursuitPath)."""

    xs: tuple[float, ...]
    ys: tuple[float, ...]
    lengths: tuple[float, ...]
    ux: tuple[float, ...]
    uy: tuple[float, ...]

    @property
    def n_segments(self) -> int:
        return len(self.lengths)


def build_polyline(waypoints: Sequence[Sequence[float]]) -> Polyline:
    """The polyline through `waypoints` (pursuit_path_build); ValueError naming the waypoint
    (from 0) for fewer than 2 or more than MAX_WAYPOINTS, a coordinate not finite, two
    consecutive ones equal."""
    n = len(waypoints)
    if n < 2:
        raise ValueError(f"path: a path needs at least 2 waypoints, got {n}")
    if n > MAX_WAYPOINTS:
        raise ValueError(f"path: a path holds at most {MAX_WAYPOINTS} waypoints, got {n}")
    xs = tuple(float(p[0]) for p in waypoints)
    ys = tuple(float(p[1]) for p in waypoints)
    for i in range(n):
        if not (math.isfinite(xs[i]) and math.isfinite(ys[i])):
            raise ValueError(f"path: waypoint {i} ({xs[i]!r}, {ys[i]!r}) is not finite")
    lengths, ux, uy = [], [], []
    for i in range(n - 1):
        dx = xs[i + 1] - xs[i]
        dy = ys[i + 1] - ys[i]
        length = sqrt(dx * dx + dy * dy)
        if not (length > 0.0 and math.isfinite(length)):
            raise ValueError(f"path: waypoints {i} and {i + 1} coincide or are too far apart (segment length {length!r})")
        lengths.append(length)
        ux.append(dx / length)
        uy.append(dy / length)
    return Polyline(xs, ys, tuple(lengths), tuple(ux), tuple(uy))


@dataclass(slots=True)
class PursuitState:
    """What a pursuit step remembers: C's PursuitState, field for field."""

    #: the closest point's segment, from 0, and its distance from the segment's start (m)
    segment: int = 0
    along: float = 0.0
    #: latched once the last waypoint's switch circle is entered
    goal_reached: bool = False
    #: the previous command (Nav2's current speed: the velocity-scaled lookahead, the
    #: rotation's acceleration limit start from it)
    v: float = 0.0
    omega: float = 0.0

    def reset(self) -> None:
        self.segment = 0
        self.along = 0.0
        self.goal_reached = False
        self.v = 0.0
        self.omega = 0.0


def closest_point(path: Polyline, segment: int, along: float, x: float, y: float, window: float) -> tuple[int, float]:
    """(segment, along) of the point of the path closest to (x, y), at or ahead of (segment,
    along), among the segments that start within `window` (m, along the path) of it; the first
    of equally close ones (pursuit_closest_point)."""
    best_segment, best_along, best_d2 = segment, along, math.inf
    start = along
    travelled = 0.0
    j = segment
    last = path.n_segments
    while True:
        ax = path.xs[j]
        ay = path.ys[j]
        ux = path.ux[j]
        uy = path.uy[j]
        length = path.lengths[j]
        t = (x - ax) * ux + (y - ay) * uy
        if not t > start:  # NaN too: the start
            t = start
        elif t > length:
            t = length
        dx = x - (ax + t * ux)
        dy = y - (ay + t * uy)
        d2 = dx * dx + dy * dy
        if d2 < best_d2:
            best_segment, best_along, best_d2 = j, t, d2
        travelled = travelled + (length - start)
        j += 1
        if j == last or travelled > window:
            return best_segment, best_along
        start = 0.0


def goal_point(path: Polyline, segment: int, along: float, x: float, y: float, lookahead: float) -> tuple[float, float]:
    """The goal point for the robot at (x, y) whose closest point is (segment, along): the first
    point beyond it at distance `lookahead` from the robot (see the module's docstring)
    (pursuit_goal_point)."""
    l2 = lookahead * lookahead
    ax = path.xs[segment] + along * path.ux[segment]
    ay = path.ys[segment] + along * path.uy[segment]
    fx = ax - x
    fy = ay - y
    if not fx * fx + fy * fy < l2:  # as far as L or farther from the path (NaN too): aim at it
        return ax, ay
    j = segment
    last = path.n_segments
    while j < last:
        bx = path.xs[j + 1]
        by = path.ys[j + 1]
        ex = bx - x
        ey = by - y
        if ex * ex + ey * ey >= l2:
            # A inside the circle, B on or outside it: the larger root of |A - R + t (B - A)| = L
            fx = ax - x
            fy = ay - y
            gx = bx - ax
            gy = by - ay
            a = gx * gx + gy * gy
            b = fx * gx + fy * gy
            c = fx * fx + fy * fy - l2
            t = (-b + sqrt(b * b - a * c)) / a
            if t > 1.0:
                t = 1.0
            elif not t > 0.0:
                t = 0.0
            return ax + t * gx, ay + t * gy
        ax = bx
        ay = by
        j += 1
    return path.xs[last], path.ys[last]


def curvature_to(gx: float, gy: float, x: float, y: float, theta: float) -> tuple[float, float, float]:
    """(curvature, goal point's forward and lateral offsets in the robot's frame) of the arc from
    the pose to the goal point: 2 y_r / d^2, 0 when d^2 <= MIN_CARROT_DIST2 (Nav2's
    calculateCurvature) (pursuit_curvature)."""
    c = cos(theta)
    s = sin(theta)
    dx = gx - x
    dy = gy - y
    forward = c * dx + s * dy
    lateral = c * dy - s * dx
    d2 = forward * forward + lateral * lateral
    if d2 > MIN_CARROT_DIST2:
        return 2.0 * lateral / d2, forward, lateral
    return 0.0, forward, lateral


def _goal_reached(path: Polyline, segment: int, x: float, y: float, switch_radius: float) -> bool:
    last = path.n_segments
    if segment != last - 1:
        return False
    dx = x - path.xs[last]
    dy = y - path.ys[last]
    return not dx * dx + dy * dy > switch_radius * switch_radius  # NaN too, as TFL's supervisor


def _stopped(state: PursuitState) -> Command:
    state.v = 0.0
    state.omega = 0.0
    return 0.0, 0.0, state.segment, REASON_GOAL


# ---------------------------------------------------------------- the parameters


def _number(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be a number, got {value!r}")
    return float(value)


def _positive(name: str, value) -> float:
    value = _number(name, value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def _flag(name: str, value) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)) and value in (0, 1):
        return bool(value)
    raise ValueError(f"{name} must be true or false, got {value!r}")


@dataclass(frozen=True, slots=True)
class PurePursuitParams:
    """Pure pursuit's parameters (C's PpParams): the case's speed and switch radius, its lookahead."""

    speed: float
    switch_radius: float
    #: L (m); Nav2's lookahead_dist default
    lookahead_dist: float = 0.6

    def __post_init__(self) -> None:
        for name in ("speed", "switch_radius", "lookahead_dist"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))


@dataclass(frozen=True, slots=True)
class RppParams:
    """Regulated Pure Pursuit's parameters (C's RppParams), named and defaulted as Nav2's
    (docs.nav2.org, Configuration Guide, Regulated Pure Pursuit); `speed` is Nav2's max_linear_vel."""

    speed: float
    switch_radius: float
    lookahead_dist: float = 0.6
    min_lookahead_dist: float = 0.3
    max_lookahead_dist: float = 0.9
    lookahead_time: float = 1.5
    use_velocity_scaled_lookahead_dist: bool = False
    use_regulated_linear_velocity_scaling: bool = True
    regulated_linear_scaling_min_radius: float = 0.9
    regulated_linear_scaling_min_speed: float = 0.25
    min_approach_linear_velocity: float = 0.05
    approach_velocity_scaling_dist: float = 0.6
    use_rotate_to_heading: bool = True
    rotate_to_heading_min_angle: float = 0.785
    rotate_to_heading_angular_vel: float = 1.8
    max_angular_accel: float = 3.2

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.startswith("use_"):
                value = _flag(f.name, value)
            elif f.name == "regulated_linear_scaling_min_speed":
                value = _number(f.name, value)
                if not (math.isfinite(value) and value >= 0.0):
                    raise ValueError(f"{f.name} must be a finite number >= 0, got {value!r}")
            else:
                value = _positive(f.name, value)
            object.__setattr__(self, f.name, value)
        if self.min_lookahead_dist > self.max_lookahead_dist:
            raise ValueError(
                f"min_lookahead_dist must be at most max_lookahead_dist ({self.max_lookahead_dist!r}), "
                f"got {self.min_lookahead_dist!r}"
            )
        if not self.rotate_to_heading_min_angle < math.pi:
            raise ValueError(f"rotate_to_heading_min_angle must be in (0, pi), got {self.rotate_to_heading_min_angle!r}")


def make_params(cls, path, params: Mapping | None):
    """`cls` (PurePursuitParams or RppParams) from the case's path (its speed and switch radius)
    and the controller's own `params`; ValueError naming an unknown or bad parameter."""
    own = dict(params or {})
    known = {f.name for f in fields(cls)} - {"speed", "switch_radius"}
    for name in own:
        if name not in known:
            raise ValueError(f"{name}: not a parameter of {cls.__name__} (expected one of {', '.join(sorted(known))})")
    return cls(speed=path.speed, switch_radius=path.switch_radius, **own)


# ---------------------------------------------------------------- one step of each law


def pure_pursuit_step(
    path: Polyline, params: PurePursuitParams, state: PursuitState, x: float, y: float, theta: float
) -> Command:
    """One step of pure pursuit (Coulter 1992): v = speed, omega = v k toward the goal point at
    lookahead_dist; updates `state` (pp_step)."""
    if state.goal_reached:
        return _stopped(state)
    lookahead = params.lookahead_dist
    state.segment, state.along = closest_point(path, state.segment, state.along, x, y, SEARCH_WINDOW * lookahead)
    if _goal_reached(path, state.segment, x, y, params.switch_radius):
        state.goal_reached = True
        return _stopped(state)
    gx, gy = goal_point(path, state.segment, state.along, x, y, lookahead)
    k, _, _ = curvature_to(gx, gy, x, y, theta)
    v = params.speed
    omega = v * k
    state.v = v
    state.omega = omega
    return v, omega, state.segment, REASON_NONE


def rpp_step(path: Polyline, params: RppParams, state: PursuitState, x: float, y: float, theta: float, period: float) -> Command:
    """One step of Nav2's Regulated Pure Pursuit (computeVelocityCommands without the costmap),
    `period` s after the previous one; updates `state` (rpp_step).

    Lookahead: lookahead_dist, or |previous v| * lookahead_time clamped to
    [min_lookahead_dist, max_lookahead_dist]. Rotate to heading (shouldRotateToPath): when the
    goal point's angle from the heading exceeds rotate_to_heading_min_angle, turn in place
    (v = 0, reason 2) toward it at rotate_to_heading_angular_vel, within max_angular_accel *
    period of the previous omega, and at most sqrt(2 max_angular_accel |angle|) (rotateToHeading).
    Otherwise (applyConstraints): v = speed, scaled by radius / regulated_linear_scaling_min_radius
    below that radius, at least regulated_linear_scaling_min_speed; within
    approach_velocity_scaling_dist of the path's end (the path length left from the closest
    point) scaled by the distance to the last waypoint over it, down to
    min_approach_linear_velocity; at most speed; omega = v k.
    """
    if state.goal_reached:
        return _stopped(state)
    lookahead = params.lookahead_dist
    if params.use_velocity_scaled_lookahead_dist:
        lookahead = abs(state.v) * params.lookahead_time
        if lookahead < params.min_lookahead_dist:
            lookahead = params.min_lookahead_dist
        elif lookahead > params.max_lookahead_dist:
            lookahead = params.max_lookahead_dist
    state.segment, state.along = closest_point(path, state.segment, state.along, x, y, SEARCH_WINDOW * lookahead)
    if _goal_reached(path, state.segment, x, y, params.switch_radius):
        state.goal_reached = True
        return _stopped(state)
    gx, gy = goal_point(path, state.segment, state.along, x, y, lookahead)
    k, forward, lateral = curvature_to(gx, gy, x, y, theta)
    angle = atan2(lateral, forward)
    if params.use_rotate_to_heading and abs(angle) > params.rotate_to_heading_min_angle:
        sign = 1.0 if angle > 0.0 else -1.0
        omega = sign * params.rotate_to_heading_angular_vel
        step = params.max_angular_accel * period
        low = state.omega - step
        high = state.omega + step
        if omega < low:
            omega = low
        elif omega > high:
            omega = high
        stop = sqrt(2.0 * params.max_angular_accel * abs(angle))
        if abs(omega) > stop:
            omega = sign * stop
        state.v = 0.0
        state.omega = omega
        return 0.0, omega, state.segment, REASON_ROTATING
    v = params.speed
    if params.use_regulated_linear_velocity_scaling:
        radius = abs(1.0 / k) if k != 0.0 else math.inf
        min_radius = params.regulated_linear_scaling_min_radius
        if radius < min_radius:
            v = v * (1.0 - abs(radius - min_radius) / min_radius)
    if v < params.regulated_linear_scaling_min_speed:
        v = params.regulated_linear_scaling_min_speed
    # approachVelocityConstraint: the path length left from the closest point, in segment order
    remaining = path.lengths[state.segment] - state.along
    for j in range(state.segment + 1, path.n_segments):
        remaining = remaining + path.lengths[j]
    if remaining < params.approach_velocity_scaling_dist:
        last = path.n_segments
        dx = path.xs[last] - x
        dy = path.ys[last] - y
        approach = v * (sqrt(dx * dx + dy * dy) / params.approach_velocity_scaling_dist)
        if approach < params.min_approach_linear_velocity:
            approach = params.min_approach_linear_velocity
        if approach < v:
            v = approach
    if v > params.speed:
        v = params.speed
    omega = v * k
    state.v = v
    state.omega = omega
    return v, omega, state.segment, REASON_NONE


# ---------------------------------------------------------------- the controller contract's Python form


class PurePursuit:
    """Pure pursuit as a controller of the contract: `path` has .waypoints, .switch_radius and
    .speed; `params` its own (`lookahead_dist`); `period` the control period (s)."""

    def __init__(self, path, params: Mapping | None = None, period: float = 0.01) -> None:
        self.polyline = build_polyline(path.waypoints)
        self.params = make_params(PurePursuitParams, path, params)
        self.period = _positive("period", period)
        self.state = PursuitState()

    def reset(self) -> None:
        self.state.reset()

    def step(self, t: float, x: float, y: float, theta: float) -> Command:
        return pure_pursuit_step(self.polyline, self.params, self.state, x, y, theta)


class RegulatedPurePursuit:
    """Nav2's Regulated Pure Pursuit with rotate-to-heading as a controller of the contract;
    `params` any of RppParams' fields but speed and switch_radius (the case's)."""

    def __init__(self, path, params: Mapping | None = None, period: float = 0.01) -> None:
        self.polyline = build_polyline(path.waypoints)
        self.params = make_params(RppParams, path, params)
        self.period = _positive("period", period)
        self.state = PursuitState()

    def reset(self) -> None:
        self.state.reset()

    def step(self, t: float, x: float, y: float, theta: float) -> Command:
        return rpp_step(self.polyline, self.params, self.state, x, y, theta, self.period)
