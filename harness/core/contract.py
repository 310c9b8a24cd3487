"""The controller contract's pure part: what any path follower is given once (`ContractPath`), what
its step may return (`step_output`), and the reason codes it may report.

A contract controller reads (t, x, y, theta) each control period and writes (v, omega), and may
report its own active segment and a reason; the harness tracks the segments itself
(`track`: TFL's supervisor, and a later waypoint's circle entered moves it on past the waypoints
the robot cut). The adapter that closes the loop around one is
`harness.backends.contract`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from harness.core.controller import supervise
from harness.core.geometry import Segment

#: Reason codes a controller may report; 3 and up are its own.
REASONS = {0: "nothing to report", 1: "at goal / stopped", 2: "rotating in place"}
#: What the trajectory records for a step whose controller reported no active segment (or was not asked).
NO_SEGMENT = -1


@dataclass(frozen=True, slots=True)
class ContractPath:
    """The path a contract controller follows, given once at the start: its waypoints ((x, y) in m,
    at least 2), the case's switch radius (m) and nominal speed (m/s)."""

    waypoints: tuple[tuple[float, float], ...]
    switch_radius: float
    speed: float


class OutputError(ValueError):
    """A controller's step returned something that is not (v, omega[, active_segment[, reason]])."""


def step_output(out: object) -> tuple[float, float, int, int]:
    """(v, omega, active_segment, reason) of a step's return value `out`: (v, omega),
    (v, omega, active_segment) or (v, omega, active_segment, reason); v and omega finite numbers,
    active_segment and reason whole numbers (None: -1 and 0). OutputError saying what is wrong."""
    if not isinstance(out, (tuple, list)) or not 2 <= len(out) <= 4:
        kind = f"a sequence of {len(out)}" if isinstance(out, (tuple, list)) else type(out).__name__
        raise OutputError(
            f"step must return (v, omega), (v, omega, active_segment) or (v, omega, active_segment, reason), got {kind}"
        )
    values = list(out) + [None] * (4 - len(out))
    numbers = []
    for name, value in zip(("v", "omega"), values[:2]):
        if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
            raise OutputError(f"step returned {name} = {value!r}, not a number")
        number = float(value)
        if not math.isfinite(number):
            raise OutputError(f"step returned {name} = {number!r}, not a finite number")
        numbers.append(number)
    whole = []
    for name, value, default in zip(("active_segment", "reason"), values[2:], (NO_SEGMENT, 0)):
        if value is None:
            whole.append(default)
            continue
        if isinstance(value, bool) or not hasattr(value, "__index__") and not (isinstance(value, float) and value.is_integer()):
            raise OutputError(f"step returned {name} = {value!r}, not a whole number")
        whole.append(int(value))
    return numbers[0], numbers[1], whole[0], whole[1]


def track(
    segments: Sequence[Segment],
    active: int,
    x: float,
    y: float,
    switch_radius: float,
    previous: tuple[float, float] | None = None,
) -> tuple[int, bool]:
    """The harness's segment tracking for any controller: (active segment, goal reached) for the
    pose (x, y) seen, from the segment active before.

    TFL's supervisor (`supervise`: segment i is active until the pose enters the circle of radius
    `switch_radius` around its end), and one rule more: a pose in the circle of a later segment's
    end moves the tracking on to it, past the waypoints between, which the robot cut (the metrics
    call them missed). A controller that follows the path as TFL does never meets the second rule
    first: for TFL both give the supervisor's segment (tests/test_controller_contract.py).

    The second rule counts a circle the pose enters: `previous`, the pose seen the step before
    (None at the first step), was outside it. A circle the robot starts in (a path that ends
    where it starts: a closed polygon, a hairpin back to the start) counts once the robot has
    left it and comes back, not at the first step."""
    active, goal = supervise(segments, active, x, y, switch_radius)
    if goal or previous is None:
        return active, goal
    r2 = switch_radius * switch_radius
    px, py = previous
    for j in range(active + 1, len(segments)):
        ex, ey = segments[j].end
        dx = x - ex
        dy = y - ey
        if not dx * dx + dy * dy > r2 and (px - ex) * (px - ex) + (py - ey) * (py - ey) > r2:
            return supervise(segments, j, x, y, switch_radius)
    return active, False
