"""The TFL law (paper eq. 20) and its switching supervisor (Sec. 4, Fig. 2): functions of
numbers; what the supervisor remembers between steps is a `SupervisorState` (C's
`TflSupervisor`), which the step functions update.

omega = -(k1 xi1 + k2 xi2) / (V_i^T R_{pi/2} tau(theta)), xi2 = V_i^T tau(theta),
tau = (cos theta, sin theta). With e = theta - psi_i this is -(k1 xi1 + k2 sin e) / cos e,
singular at e = +-90 deg: a denominator below DENOMINATOR_FLOOR in magnitude is replaced by
+DENOMINATOR_FLOOR (the forward side) so that omega stays finite, then omega is saturated at
omega_max (None: unsaturated).

Beyond the paper, `ControllerParams.corner` chooses what the supervisor does when the heading
is far from where the law wants it (at a corner of more than 45 deg, a start heading in U-):
`none` (the paper: the law alone), `rotate` (stop and turn in place, as Nav2's Regulated Pure
Pursuit `use_rotate_to_heading` and its Rotation Shim controller do) or `arc` (the same turn
made while driving on at `speed`). See `corner_control_step`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from math import cos, sin

from harness.core.geometry import Segment, wrap_angle

#: |V_i^T R tau| below this is replaced by +DENOMINATOR_FLOOR, so omega is never inf or NaN.
DENOMINATOR_FLOOR = 1e-9
_MINUS_FLOOR = -DENOMINATOR_FLOOR  # bound once: the stepper compares against it every step
#: The Kobuki's maximum rotational speed, 180 deg/s.
KOBUKI_OMEGA_MAX = math.pi
#: Corner strategies; the index is the code of the FMU parameter `corner` (TFL_CORNER_* in C).
CORNER_STRATEGIES = ("none", "rotate", "arc")
#: Degrees to radians, written as the C core writes it (bit-equal constants).
DEG = math.pi / 180.0


class GainWarning(UserWarning):
    """The gains break condition (22) of the paper, k2 > 2 sqrt(k1)."""


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """Gains and settings of the TFL supervisor."""

    k1: float
    k2: float
    speed: float
    switch_radius: float
    period: float = 0.01
    omega_max: float | None = KOBUKI_OMEGA_MAX
    #: Corner strategy, one of CORNER_STRATEGIES. The rest is theirs (Nav2's defaults):
    corner: str = "none"
    #: Turn when the heading error to the law's rest heading exceeds this at a segment's
    #: activation, or in U- (Nav2 rotate_to_heading_min_angle 0.785 rad).
    rotate_above_deg: float = 45.0
    rotate_speed: float = 1.8  # rad/s (Nav2 rotate_to_heading_angular_vel)
    rotate_accel: float = 3.2  # rad/s^2 (Nav2 max_angular_accel)
    #: Hand back to the law below this error (the Rotation Shim's 0.3925 rad hysteresis).
    rotate_until_deg: float = 22.5

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "speed", "switch_radius", "period", "rotate_speed", "rotate_accel"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if self.omega_max is not None and not (math.isfinite(self.omega_max) and self.omega_max > 0.0):
            raise ValueError(f"omega_max must be a finite number > 0 or None, got {self.omega_max!r}")
        if self.corner not in CORNER_STRATEGIES:
            raise ValueError(f"corner must be one of {', '.join(CORNER_STRATEGIES)}, got {self.corner!r}")
        if not (0.0 < self.rotate_above_deg < 180.0):
            raise ValueError(f"rotate_above_deg must be in (0, 180), got {self.rotate_above_deg!r}")
        if not (0.0 < self.rotate_until_deg < 90.0 and self.rotate_until_deg <= self.rotate_above_deg):
            raise ValueError(
                f"rotate_until_deg must be in (0, 90) and at most rotate_above_deg ({self.rotate_above_deg!r}), "
                f"got {self.rotate_until_deg!r}"
            )

    @property
    def meets_condition_22(self) -> bool:
        """Condition (22): k2 > 2 sqrt(k1), under which U+ is positively invariant."""
        return self.k2 > 2.0 * math.sqrt(self.k1)

    def condition_22_violation(self) -> str | None:
        """What is wrong with the gains under condition (22), or None when it holds."""
        if self.meets_condition_22:
            return None
        return (
            f"k1 = {self.k1:g}, k2 = {self.k2:g} breaks condition (22) k2 > 2*sqrt(k1) = "
            f"{2.0 * math.sqrt(self.k1):.4g}: U+ is not guaranteed to be invariant"
        )

    def warn_if_gains_break_condition_22(self) -> None:
        problem = self.condition_22_violation()
        if problem:
            warnings.warn(problem, GainWarning, stacklevel=2)


#: A step's command: (v, omega, active segment, goal reached, xi1), C's TflOutput.
Command = tuple[float, float, int, bool, float]


@dataclass(slots=True)
class SupervisorState:
    """What the supervisor remembers between steps: C's `TflSupervisor` (fmu/src/tfl_core.h),
    field for field; a new one, or `reset`, has `tfl_supervisor_reset`'s values."""

    #: the active segment, from 0
    active: int = 0
    #: latched once the last waypoint's switch circle is entered
    goal_reached: bool = False
    #: corner strategies only: the last segment whose activation was looked at (-1: none yet)
    checked: int = -1
    #: corner strategies only: a turn is under way
    turning: bool = False
    #: corner strategies only: the previous command's omega (the acceleration limit starts from it)
    omega: float = 0.0

    def reset(self) -> None:
        """Back to the first segment, goal not reached (tfl_supervisor_reset)."""
        self.active = 0
        self.goal_reached = False
        self.checked = -1
        self.turning = False
        self.omega = 0.0


def tfl_omega(seg: Segment, x: float, y: float, theta: float, k1: float, k2: float, omega_max: float | None) -> float:
    """Angular velocity of law (20) for segment `seg`, always finite."""
    c = math.cos(theta)
    s = math.sin(theta)
    xi1 = seg.vx * x + seg.vy * y + seg.d
    xi2 = seg.vx * c + seg.vy * s
    den = seg.vy * c - seg.vx * s  # V^T R_{pi/2} tau
    if -DENOMINATOR_FLOOR < den < DENOMINATOR_FLOOR:
        # Perpendicular to within rounding: take the U+ side (cos e > 0), so the singular
        # heading steers forward whichever side of 90 deg noise put it on.
        den = DENOMINATOR_FLOOR
    omega = -(k1 * xi1 + k2 * xi2) / den
    if omega_max is not None:
        if omega > omega_max:
            return omega_max
        if omega < -omega_max:
            return -omega_max
    return omega


def supervise(segments: Sequence[Segment], active: int, x: float, y: float, switch_radius: float) -> tuple[int, bool]:
    """The supervisor of Fig. 2: (active segment, goal reached) for the robot at (x, y).

    Segment i stays active until the robot is within `switch_radius` of its end p_{i+1};
    within it of the last waypoint the goal is reached. Several switches may happen at once
    when waypoints lie closer together than the radius.
    """
    r2 = switch_radius * switch_radius
    last = len(segments) - 1
    while True:
        ex, ey = segments[active].end
        dx = x - ex
        dy = y - ey
        if dx * dx + dy * dy > r2:
            return active, False
        if active == last:
            return active, True
        active += 1


def control_step(
    segments: Sequence[Segment], params: ControllerParams, state: SupervisorState, x: float, y: float, theta: float
) -> Command:
    """One step of the supervised controller (the paper's: no corner strategy): updates `state`
    (active segment, goal reached) and returns the command (v, omega, active, goal_reached, xi1).

    The goal, once reached, is kept: the robot stops (v = omega = 0). A back-end steps
    `stepper`'s function, the same arithmetic made cheaper per call.
    """
    if not state.goal_reached:
        state.active, state.goal_reached = supervise(segments, state.active, x, y, params.switch_radius)
    active = state.active
    seg = segments[active]
    xi1 = seg.vx * x + seg.vy * y + seg.d
    if state.goal_reached:
        return 0.0, 0.0, active, True, xi1
    omega = tfl_omega(seg, x, y, theta, params.k1, params.k2, params.omega_max)
    return params.speed, omega, active, False, xi1


def stepper(
    segments: Sequence[Segment], params: ControllerParams, state: SupervisorState, period: float
) -> Callable[[float, float, float], Command]:
    """The supervisor's step as a function of the pose alone, updating `state`: `control_step`,
    or with a corner strategy `corner_control_step` (`period` s between steps).

    For the paper's supervisor it is the run loop's hottest call, so `control_step` is written
    out over a per-segment table, with the parameters bound: the same operations in the same
    order (tests/test_controller.py checks the bits), 40 % cheaper a step than calling
    `control_step` (which calls `supervise` and `tfl_omega`).
    `supervise` is only called within the active end's switch circle, by its own first test
    (`not d2 > r2`, true for NaN as there).
    """
    if params.corner != "none":

        def corner(x: float, y: float, theta: float) -> Command:
            return corner_control_step(segments, params, state, x, y, theta, period)

        return corner

    table = [(seg.end[0], seg.end[1], seg.vx, seg.vy, seg.d) for seg in segments]
    k1, k2, speed, r = params.k1, params.k2, params.speed, params.switch_radius
    r2 = r * r
    # Unsaturated: no omega is beyond +-inf (NaN neither), so the test changes nothing.
    high = math.inf if params.omega_max is None else params.omega_max
    low = -high

    def step(x: float, y: float, theta: float) -> Command:
        active = state.active
        ex, ey, vx, vy, d = table[active]
        if state.goal_reached:
            return 0.0, 0.0, active, True, vx * x + vy * y + d
        dx = x - ex
        dy = y - ey
        if not dx * dx + dy * dy > r2:
            state.active, state.goal_reached = active, goal = supervise(segments, active, x, y, r)
            ex, ey, vx, vy, d = table[active]
            if goal:
                return 0.0, 0.0, active, True, vx * x + vy * y + d
        xi1 = vx * x + vy * y + d
        # tfl_omega(segments[active], x, y, theta, k1, k2, omega_max)
        c = cos(theta)
        s = sin(theta)
        den = vy * c - vx * s
        if _MINUS_FLOOR < den < DENOMINATOR_FLOOR:
            den = DENOMINATOR_FLOOR
        omega = -(k1 * xi1 + k2 * (vx * c + vy * s)) / den
        if omega > high:
            omega = high
        elif omega < low:
            omega = low
        return speed, omega, active, False, xi1

    return step


def corner_control_step(
    segments: Sequence[Segment],
    params: ControllerParams,
    state: SupervisorState,
    x: float,
    y: float,
    theta: float,
    period: float,
) -> Command:
    """One step of the supervisor with a corner strategy (`rotate` or `arc`), `period` s after
    the previous one: updates `state` and returns the command (v, omega, active, goal_reached, xi1).

    The state beyond `control_step`'s: `checked`, the last segment whose activation was
    looked at (-1 before the first step); `turning`, a turn is under way; `omega`, the
    previous command's omega (the acceleration limit starts from it).

    The reference heading is the law's rest heading, where its numerator vanishes:
    sin e* = -k1 xi1 / k2 (e = heading error to the segment), clipped to within
    90 deg - rotate_until_deg of the segment's direction. On the line it is the segment's
    direction; far from it (|xi1| >= k2 / k1) it points at the line as steeply as a turn may
    end inside U+, so a turn never fights the saturated law's approach at 90 deg.
    A turn starts when a segment becomes active (the first step, every switch) with the
    error to e* above rotate_above_deg, or when the law sees the robot in U- (cos e below
    -DENOMINATOR_FLOOR, where the law itself takes the reverse side) with that error above
    rotate_above_deg, while the law turns it deeper into U- (its omega, of the sign of
    k1 xi1 + k2 sin e there, has the sign of sin e): far from the line the saturated law
    turns a U- heading back toward 90 deg, and a turn would fight it.
    The turn goes toward e* the short way at up to rotate_speed (and omega_max), omega
    changing by at most rotate_accel * period a step, and never faster than it can still
    stop at e*: |omega| <= -a h + sqrt((a h)^2 + 2 a |error|), which leaves an error of at
    least omega^2 / (2 a) after the step (no overshoot). It ends when the error is below
    rotate_until_deg; the law resumes in that step. `rotate` stands still while turning
    (v = 0); `arc` drives on along an arc of radius switch_radius / 2 (v = |omega| r / 2, at
    most `speed`), so that it ends within switch_radius of where it began.
    """
    active, goal_reached = state.active, state.goal_reached
    if not goal_reached:
        state.active, state.goal_reached = active, goal_reached = supervise(segments, active, x, y, params.switch_radius)
    seg = segments[active]
    xi1 = seg.vx * x + seg.vy * y + seg.d
    if goal_reached:
        state.turning = False
        state.omega = 0.0
        return 0.0, 0.0, active, True, xi1
    c = math.cos(theta)
    s = math.sin(theta)
    sin_e = seg.vx * c + seg.vy * s
    cos_e = seg.vy * c - seg.vx * s
    e = math.atan2(sin_e, cos_e)
    q = -(params.k1 * xi1) / params.k2
    limit = math.pi / 2.0 - params.rotate_until_deg * DEG
    rest = math.asin(q) if -1.0 < q < 1.0 else (math.pi / 2.0 if q >= 1.0 else -math.pi / 2.0)
    if rest > limit:
        rest = limit
    elif rest < -limit:
        rest = -limit
    error = wrap_angle(rest - e)
    size = abs(error)
    above = params.rotate_above_deg * DEG
    turning = state.turning
    if active != state.checked:
        state.checked = active
        if size > above:
            turning = True
    elif not turning and cos_e <= -DENOMINATOR_FLOOR and (params.k1 * xi1 + params.k2 * sin_e) * sin_e > 0.0 and size > above:
        turning = True
    if turning and size < params.rotate_until_deg * DEG:
        turning = False
    state.turning = turning
    if not turning:
        state.omega = omega = tfl_omega(seg, x, y, theta, params.k1, params.k2, params.omega_max)
        return params.speed, omega, active, False, xi1
    a = params.rotate_accel
    ah = a * period
    stop = -ah + math.sqrt(ah * ah + 2.0 * a * size)
    want = params.rotate_speed
    if params.omega_max is not None and params.omega_max < want:
        want = params.omega_max
    if stop < want:
        want = stop
    if error < 0.0:
        want = -want
    omega = want
    last_omega = state.omega
    if omega > last_omega + ah:
        omega = last_omega + ah
    elif omega < last_omega - ah:
        omega = last_omega - ah
    # Never faster toward e* than it can still stop there (this wins over the acceleration limit).
    if error >= 0.0:
        if omega > stop:
            omega = stop
    elif omega < -stop:
        omega = -stop
    if params.corner == "rotate":
        v = 0.0
    else:  # an arc of radius switch_radius / 2: it ends within switch_radius of where it began
        v = abs(omega) * (0.5 * params.switch_radius)
        if v > params.speed:
            v = params.speed
    state.omega = omega
    return v, omega, active, False, xi1
