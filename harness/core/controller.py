"""The TFL law (paper eq. 20) and its switching supervisor (Sec. 4, Fig. 2), as pure functions.

omega = -(k1 xi1 + k2 xi2) / (V_i^T R_{pi/2} tau(theta)), xi2 = V_i^T tau(theta),
tau = (cos theta, sin theta). With e = theta - psi_i this is -(k1 xi1 + k2 sin e) / cos e,
singular at e = +-90 deg: a denominator below DENOMINATOR_FLOOR in magnitude is replaced by
+DENOMINATOR_FLOOR (the forward side) so that omega stays finite, then omega is saturated at
omega_max (None: unsaturated).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

from harness.core.geometry import Segment

#: |V_i^T R tau| below this is replaced by +DENOMINATOR_FLOOR, so omega is never inf or NaN.
DENOMINATOR_FLOOR = 1e-9
#: The Kobuki's maximum rotational speed, 180 deg/s.
KOBUKI_OMEGA_MAX = math.pi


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

    def __post_init__(self) -> None:
        for name in ("k1", "k2", "speed", "switch_radius", "period"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if self.omega_max is not None and not (math.isfinite(self.omega_max) and self.omega_max > 0.0):
            raise ValueError(f"omega_max must be a finite number > 0 or None, got {self.omega_max!r}")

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
    segments: Sequence[Segment],
    params: ControllerParams,
    active: int,
    goal_reached: bool,
    x: float,
    y: float,
    theta: float,
) -> tuple[float, float, int, bool, float]:
    """One step of the supervised controller: (v, omega, active, goal_reached, xi1).

    The goal, once reached, is kept: the robot stops (v = omega = 0).
    """
    if not goal_reached:
        active, goal_reached = supervise(segments, active, x, y, params.switch_radius)
    seg = segments[active]
    xi1 = seg.vx * x + seg.vy * y + seg.d
    if goal_reached:
        return 0.0, 0.0, active, True, xi1
    omega = tfl_omega(seg, x, y, theta, params.k1, params.k2, params.omega_max)
    return params.speed, omega, active, False, xi1
