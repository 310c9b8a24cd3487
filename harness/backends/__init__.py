"""Controller back-ends: the same TFL supervisor as Python code or as an FMU.

Each back-end is a factory `(case, period, fmu_directory) -> Controller`; the run loop only calls `reset`, `step`
and `close`, so a new back-end registers here by name and the core does not change.

The Kobuki plant FMU stands here too (`kobuki_fmu`, `make_fmu_plant`): a plant driven through
fmpy as the controller FMUs are, the MuJoCo levels' plant of `--plant fmu` / `--plant fmu3`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

from harness.cases.loader import Case
from harness.registry import resolve

CONTROLLER_BACKENDS = ("python", "fmu2", "fmu3")
#: The plant implementations of the MuJoCo levels (`--plant`): the harness's own MuJoCo loop
#: (`python`), the Kobuki FMU of FMI 2.0 (`fmu`) or FMI 3.0 (`fmu3`); the kinematic level keeps its own.
PLANTS = ("python", "fmu", "fmu3")

_FACTORIES = {
    "python": "harness.backends.python:make_controller",
    "fmu2": "harness.backends.fmu:make_fmu2_controller",
    "fmu3": "harness.backends.fmu:make_fmu3_controller",
}


class Controller(Protocol):
    """The supervised TFL controller, stepped once per control period."""

    #: Seconds between steps (the run loop's period); a controller with no clock may omit it.
    period: float

    def reset(self) -> None:
        """Back to the first segment, goal not reached."""

    def step(self, x: float, y: float, theta: float) -> tuple[float, float, int, bool, float]:
        """(v, omega, active segment index from 0, goal reached, cross-track error xi1)."""

    def close(self) -> None:
        """Release what the back-end holds (an FMU instance, a library)."""


_PLANT_FACTORIES = {
    "fmu": "harness.backends.kobuki_fmu:make_plant",
    "fmu3": "harness.backends.kobuki_fmu:make_plant",
}


def make_fmu_plant(case: Case, fidelity: str, plant: str, fmu_directory: Path | None = None):
    """The Kobuki FMU (plant implementation `plant`: `fmu` or `fmu3`) as the plant of MuJoCo level `fidelity`."""
    return resolve(_PLANT_FACTORIES, plant, "plant")(case, fidelity, plant, fmu_directory)


def make_controller(case: Case, controller: str, period: float | None = None, fmu_directory: Path | None = None) -> Controller:
    """The controller of back-end `controller` for `case`, stepped every `period` s (default: the
    case's `controller.period`; the run loop passes its plant's, e.g. mujoco-field's 50 Hz).
    `fmu_directory`: where the FMU back-ends find (or build) their FMUs (default: `fmu_dir()`)."""
    factory = resolve(_FACTORIES, controller, "controller back-end")
    return factory(case, case.controller.period if period is None else period, fmu_directory)
