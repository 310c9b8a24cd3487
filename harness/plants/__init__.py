"""Plants: what the controller drives. Each fidelity level is a factory `(case, fidelity) -> Plant`.

A plant owns the robot's state and its timing; the run loop asks it for the pose the
controller sees (`measure`), hands it the command, and records the true pose it returns.
New levels register here by name; the core does not change.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from harness.errors import BackendError, CaseError
from harness.registry import resolve

if TYPE_CHECKING:
    from harness.cases.loader import Case

#: The levels simulated by MuJoCo (harness.plants.mujoco), one physics step at a time; the
#: ones a video can show.
MUJOCO_LEVELS = ("mujoco-ideal", "mujoco", "mujoco-field")
#: Fidelity levels, from the ideal model to the robot as the paper's experiment ran it.
FIDELITY_LEVELS = ("kinematic", *MUJOCO_LEVELS)

#: The MJCF Kobuki's physics time step, s (mjcf/kobuki.xml's <option timestep>; a test keeps them equal).
PHYSICS_STEP = 0.001
#: The Kobuki's sensor rate, 50 Hz: mujoco-field's control period whatever the case says.
FIELD_PERIOD = 0.02
#: mujoco-field's default command latency, s (the paper's controller ran over Wi-Fi).
DEFAULT_LATENCY = 0.1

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


def make_plant(fidelity: str, case: Case) -> Plant:
    """The plant of fidelity level `fidelity` for `case`."""
    return resolve(_FACTORIES, fidelity, "fidelity level")(case, fidelity)


#: MuJoCo's warnings of this process, newest last (a few kept): captured by the handler
#: `import_mujoco` installs, so that none is printed and no MUJOCO_LOG.TXT is written in the
#: user's folder; a diverged run quotes the last one in its one line.
MUJOCO_WARNINGS: list[str] = []


def _on_mujoco_warning(message: str) -> None:
    MUJOCO_WARNINGS.append(" ".join(str(message).split()))
    del MUJOCO_WARNINGS[:-8]


def import_mujoco():
    """The `mujoco` module with its warnings captured (MUJOCO_WARNINGS); BackendError in one
    line when MuJoCo cannot start: MUJOCO_GL set to a value it rejects, or to osmesa or egl
    where that library is missing."""
    import os

    try:
        import mujoco
    except Exception as exc:  # RuntimeError (a bad value), AttributeError/ImportError (a missing GL library)
        gl = os.environ.get("MUJOCO_GL")
        where = f"with MUJOCO_GL={gl!r}" if gl is not None else "here"
        first = (str(exc).strip().splitlines() or [""])[0]
        raise BackendError(
            f"MuJoCo cannot start {where}: {type(exc).__name__}: {first} (MUJOCO_GL: egl, osmesa, glfw or unset)"
        ) from None
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_on_mujoco_warning)
    return mujoco


def control_period(fidelity: str, case_period: float) -> float:
    """Seconds between controller calls on level `fidelity` for a case whose period is `case_period`."""
    return FIELD_PERIOD if fidelity == "mujoco-field" else case_period


class PeriodError(CaseError, ValueError):
    """A time that must be a whole multiple of the physics step is not (also a ValueError)."""


def steps_in(duration: float, timestep: float, what: str, source: str = "<memory>", field: str | None = None) -> int:
    """`duration` as a whole number of physics steps; PeriodError (a ValueError) naming both otherwise."""
    n = round(duration / timestep)
    if n < 1 or abs(n * timestep - duration) > 1e-9 * max(duration, timestep):
        raise PeriodError(
            source,
            field,
            f"{what} {duration!r} s is not a whole multiple of the physics time step {timestep!r} s",
        )
    return n
