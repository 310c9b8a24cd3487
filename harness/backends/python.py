"""The Python back-end: `controller.control_step` with its supervisor state."""

from __future__ import annotations

from typing import TYPE_CHECKING

from harness.core.controller import ControllerParams, control_step, corner_control_step
from harness.core.geometry import Segment

if TYPE_CHECKING:
    from harness.cases.loader import Case


class PythonController:
    """The supervised TFL controller of `harness.core.controller`, holding the active segment."""

    def __init__(self, segments: tuple[Segment, ...], params: ControllerParams, period: float | None = None) -> None:
        self.segments = segments
        self.params = params
        #: The loop's period (the corner strategies' acceleration limit counts in it).
        self.period = params.period if period is None else period
        if params.corner != "none":
            self.step = self._corner_step
        self.reset()

    def reset(self) -> None:
        self.active = 0
        self.goal_reached = False
        self.checked = -1  # corner strategies: the last segment whose activation was looked at
        self.turning = False
        self.omega = 0.0

    def step(self, x: float, y: float, theta: float) -> tuple[float, float, int, bool, float]:
        out = control_step(self.segments, self.params, self.active, self.goal_reached, x, y, theta)
        self.active = out[2]
        self.goal_reached = out[3]
        return out

    def _corner_step(self, x: float, y: float, theta: float) -> tuple[float, float, int, bool, float]:
        v, w, self.active, self.goal_reached, xi1, self.checked, self.turning = corner_control_step(
            self.segments,
            self.params,
            self.active,
            self.goal_reached,
            self.checked,
            self.turning,
            self.omega,
            x,
            y,
            theta,
            self.period,
        )
        self.omega = w
        return v, w, self.active, self.goal_reached, xi1

    def close(self) -> None:
        pass


def make_controller(case: Case, period: float | None = None, fmu_directory=None) -> PythonController:
    return PythonController(case.segments, case.controller, period)  # no FMU: fmu_directory unused
