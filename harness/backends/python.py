"""The Python back-end: `controller.stepper`'s step on its `SupervisorState`."""

from __future__ import annotations

from typing import TYPE_CHECKING

from harness.core.controller import ControllerParams, SupervisorState, stepper
from harness.core.geometry import Segment

if TYPE_CHECKING:
    from harness.cases.loader import Case


class PythonController:
    """The supervised TFL controller of `harness.core.controller` and its supervisor state.

    `step(x, y, theta)` is the core's step function bound to `state` (an attribute, not a method:
    a call less in the run loop)."""

    def __init__(self, segments: tuple[Segment, ...], params: ControllerParams, period: float | None = None) -> None:
        self.segments = segments
        self.params = params
        #: The loop's period (the corner strategies' acceleration limit counts in it).
        self.period = params.period if period is None else period
        self.state = SupervisorState()
        self.step = stepper(segments, params, self.state, self.period)

    def reset(self) -> None:
        self.state.reset()

    def close(self) -> None:
        pass


def make_controller(case: Case, period: float | None = None, fmu_directory=None) -> PythonController:
    return PythonController(case.segments, case.controller, period)  # no FMU: fmu_directory unused
