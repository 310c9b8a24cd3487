"""Controller back-ends: the same TFL supervisor as Python code or as an FMU.

Each back-end is a factory `(case) -> Controller`; the run loop only calls `reset`, `step`
and `close`, so a new back-end registers here by name and the core does not change.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from harness.registry import resolve

if TYPE_CHECKING:
    from harness.cases.loader import Case

CONTROLLER_BACKENDS = ("python", "fmu2", "fmu3")

_FACTORIES = {
    "python": "harness.backends.python:make_controller",
    "fmu2": "harness.backends.fmu:make_fmu2_controller",
    "fmu3": "harness.backends.fmu:make_fmu3_controller",
}


class Controller(Protocol):
    """The supervised TFL controller, stepped once per control period."""

    def reset(self) -> None:
        """Back to the first segment, goal not reached."""

    def step(self, x: float, y: float, theta: float) -> tuple[float, float, int, bool, float]:
        """(v, omega, active segment index from 0, goal reached, cross-track error xi1)."""

    def close(self) -> None:
        """Release what the back-end holds (an FMU instance, a library)."""


def make_controller(backend: str, case: Case) -> Controller:
    """The controller of back-end `backend` for `case`."""
    return resolve(_FACTORIES, backend, "controller back-end")(case)
