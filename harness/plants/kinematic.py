"""The kinematic unicycle of eq. (1), integrated exactly over each control period.

With (v, omega) held for h seconds the robot moves along a circular arc; its chord has
length v h sinc(omega h / 2) and points along theta + omega h / 2, which is exact and,
unlike the textbook v/omega form, has no cancellation as omega -> 0.
"""

from __future__ import annotations

import math
from math import cos, sin
from typing import TYPE_CHECKING

from harness.errors import SimulationDiverged

if TYPE_CHECKING:
    from harness.cases.loader import Case

#: A run has diverged when one step turns the robot by more than this (rad): sin and cos of the
#: half-angle lose all their digits (math.sin raises beyond 1e308), the run means nothing.
MAX_TURN_PER_STEP = 1e12
#: ... or when the pose leaves this range (m, rad): the loader admits coordinates up to 1e6 m.
MAX_POSE = 1e15
_LOW_TURN, _LOW_POSE = -MAX_TURN_PER_STEP, -MAX_POSE  # bound once: the step is the loop's second hottest call


def unicycle_step(x: float, y: float, theta: float, v: float, omega: float, h: float) -> tuple[float, float, float]:
    """The exact solution of eq. (1) after h seconds with (v, omega) held."""
    half = 0.5 * omega * h
    if -1e-4 < half < 1e-4:
        chord = v * h * (1.0 - half * half / 6.0)  # sinc to O(half^4), below double precision here
    else:
        chord = v * h * math.sin(half) / half
    mid = theta + half
    return x + chord * math.cos(mid), y + chord * math.sin(mid), theta + omega * h


class KinematicPlant:
    """Eq. (1): the pose is known exactly and the command acts at once."""

    estimates_pose = False

    def __init__(
        self, x0: float, y0: float, theta0: float, control_period: float, case_name: str = "<case>", source: str | None = None
    ) -> None:
        self.case_name = case_name
        self.source = source
        self.initial = (x0, y0, theta0)
        self.control_period = control_period
        self.reset()

    def reset(self) -> tuple[float, float, float]:
        self.steps = 0
        self.pose = self.initial
        return self.pose

    def measure(self) -> tuple[float, float, float]:
        return self.pose

    def step(self, v: float, omega: float) -> tuple[float, float, float]:
        # unicycle_step written out, a call less (tests/test_kinematic.py checks the bits).
        x, y, theta = self.pose
        h = self.control_period
        turn = omega * h
        half = 0.5 * omega * h
        if -1e-4 < half < 1e-4:  # then |turn| < 2.1e-4: no need to look at it
            chord = v * h * (1.0 - half * half / 6.0)
        else:
            if not _LOW_TURN < turn < MAX_TURN_PER_STEP:  # False for NaN too
                self._diverged(f"omega = {omega:.3g} rad/s turns the robot {turn:.3g} rad in one step")
            chord = v * h * sin(half) / half
        mid = theta + half
        x += chord * cos(mid)
        y += chord * sin(mid)
        theta += turn
        self.pose = pose = (x, y, theta)
        if not _LOW_POSE < x + y + theta < MAX_POSE:
            self._diverged(f"the pose left the range +-{MAX_POSE:g} (x = {x:.3g} m, y = {y:.3g} m, heading = {theta:.3g} rad)")
        self.steps += 1
        return pose

    def _diverged(self, reason: str) -> None:
        raise SimulationDiverged(self.case_name, self.steps * self.control_period, reason, self.source)

    def close(self) -> None:
        pass


def make_plant(case: Case, fidelity: str = "kinematic") -> KinematicPlant:
    s = case.initial_state
    return KinematicPlant(s.x, s.y, s.heading, case.controller.period, case.name, case.source)
