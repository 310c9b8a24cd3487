"""The Python back-end: `controller.control_step` with its supervisor state."""

from __future__ import annotations

from typing import TYPE_CHECKING

from harness.core.controller import ControllerParams, control_step
from harness.core.geometry import Segment

if TYPE_CHECKING:
    from harness.cases.loader import Case


class PythonController:
    """The supervised TFL controller of `harness.core.controller`, holding the active segment."""

    def __init__(self, segments: tuple[Segment, ...], params: ControllerParams, period: float | None = None) -> None:
        self.segments = segments
        self.params = params
        #: The law is memoryless within a segment: the period is only the loop's, checked by it.
        self.period = params.period if period is None else period
        self.reset()

    def reset(self) -> None:
        self.active = 0
        self.goal_reached = False

    def step(self, x: float, y: float, theta: float) -> tuple[float, float, int, bool, float]:
        out = control_step(self.segments, self.params, self.active, self.goal_reached, x, y, theta)
        self.active = out[2]
        self.goal_reached = out[3]
        return out

    def close(self) -> None:
        pass


def make_controller(case: Case, period: float | None = None, fmu_directory=None) -> PythonController:
    return PythonController(case.segments, case.controller, period)  # no FMU: fmu_directory unused
