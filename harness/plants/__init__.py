"""Plants: what the controller drives. Each fidelity level is a factory `(case, fidelity) -> Plant`.

A plant owns the robot's state and its timing; the run loop asks it for the pose the
controller sees (`measure`), hands it the command, and records the true pose it returns.
New levels register here by name (their names and timing are `harness.cases.levels`); the
core does not change.
"""

from __future__ import annotations

from typing import Protocol

from harness.cases.loader import Case
from harness.registry import resolve

_FACTORIES = {
    "kinematic": "harness.plants.kinematic:make_plant",
    "mujoco-ideal": "harness.plants.mujoco:make_plant",
    "mujoco": "harness.plants.mujoco:make_plant",
    "mujoco-field": "harness.plants.mujoco:make_plant",
}


class Plant(Protocol):
    """A robot the run loop can drive, one control period at a time."""

    #: Seconds between controller calls at this level (the case's period, or the level's own).
    control_period: float
    #: True when `measure` returns an estimate (the run loop then records it beside the true pose).
    estimates_pose: bool

    def reset(self) -> tuple[float, float, float]:
        """Put the robot in the case's initial state; return its true pose (x, y, heading)."""

    def measure(self) -> tuple[float, float, float]:
        """The pose the controller sees now (the true pose, or an estimate of it)."""

    def step(self, v: float, omega: float) -> tuple[float, float, float]:
        """Apply the command for one control period; return the true pose at its end."""

    def close(self) -> None:
        """Release what the plant holds."""


def make_plant(case: Case, fidelity: str, physics_step: float | None = None) -> Plant:
    """The plant of fidelity level `fidelity` for `case`; `physics_step` (MuJoCo levels only):
    the physics time step in place of the model's."""
    factory = resolve(_FACTORIES, fidelity, "fidelity level")
    return factory(case, fidelity) if physics_step is None else factory(case, fidelity, physics_step)
