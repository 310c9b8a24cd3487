"""The kinematic unicycle of eq. (1), integrated exactly over each control period.

With (v, omega) held for h seconds the robot moves along a circular arc; its chord has
length v h sinc(omega h / 2) and points along theta + omega h / 2, which is exact and,
unlike the textbook v/omega form, has no cancellation as omega -> 0.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from harness.cases.loader import Case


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

    def __init__(self, x0: float, y0: float, theta0: float, control_period: float) -> None:
        self.initial = (x0, y0, theta0)
        self.control_period = control_period
        self.reset()

    def reset(self) -> tuple[float, float, float]:
        self.pose = self.initial
        return self.pose

    def measure(self) -> tuple[float, float, float]:
        return self.pose

    def step(self, v: float, omega: float) -> tuple[float, float, float]:
        x, y, theta = self.pose
        self.pose = unicycle_step(x, y, theta, v, omega, self.control_period)
        return self.pose

    def close(self) -> None:
        pass


def make_plant(case: Case, fidelity: str = "kinematic") -> KinematicPlant:
    s = case.initial_state
    return KinematicPlant(s.x, s.y, s.heading, case.controller.period)
