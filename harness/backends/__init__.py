"""Controller back-ends: the same TFL supervisor as Python code or as an FMU.

Each back-end is a factory `(case) -> Controller`; the run loop only calls `reset`, `step`
and `close`, so a new back-end registers here by name and the core does not change.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Protocol

from ..errors import BackendError

if TYPE_CHECKING:
    from ..cases import Case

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


def make_controller(backend: str, case: "Case") -> Controller:
    """The controller of back-end `backend` for `case`."""
    try:
        target = _FACTORIES[backend]
    except KeyError:
        raise BackendError(
            f"unknown controller back-end {backend!r}; expected one of {', '.join(CONTROLLER_BACKENDS)}"
        ) from None
    module_name, _, attr = target.partition(":")
    try:
        factory = getattr(importlib.import_module(module_name), attr)
    except ImportError as exc:
        raise BackendError(f"controller back-end {backend!r} is not available: {exc}") from exc
    return factory(case)
