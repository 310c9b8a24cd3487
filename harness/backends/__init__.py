"""Controller back-ends: TFL as Python code or as an FMU, and any controller of the contract.

Each back-end is a factory `(case, period, fmu_directory) -> Controller`; the run loop only calls `reset`, `step`
and `close`, so a new back-end registers here by name and the core does not change.

A controller is named once, here (`resolve_controller`), for every command: the TFL back-ends
(`python`, `fmu2`, `fmu3`); the built-in contract controllers (`pure_pursuit`, `rpp` as Python
classes, `pure_pursuit-fmu2` ... as their FMUs); the names installed packages register in the
entry-point group `tfl_harness.controllers` (each a contract class); a case's own contract
controller (its `Case.controller_name`); and a class named as "package.module:Class".

The Kobuki plant FMU stands here too (`kobuki_fmu`, `make_fmu_plant`): a plant driven through
fmpy as the controller FMUs are, the MuJoCo levels' plant of `--plant fmu` / `--plant fmu3`.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from typing import Protocol

from harness.backends import contract
from harness.cases.loader import Case
from harness.errors import BackendError, CaseError
from harness.fmu.build import ensure_fmu, fmu_path
from harness.registry import resolve

#: TFL's back-ends: the Python core and its FMUs.
TFL_CONTROLLERS = ("python", "fmu2", "fmu3")
#: The entry-point group an installed package registers its contract controllers in (name -> "module:Class").
ENTRY_POINT_GROUP = "tfl_harness.controllers"
#: The plant implementations of the MuJoCo levels (`--plant`): the harness's own MuJoCo loop
#: (`python`), the Kobuki FMU of FMI 2.0 (`fmu`) or FMI 3.0 (`fmu3`); the kinematic level keeps its own.
PLANTS = ("python", "fmu", "fmu3")

_FACTORIES = {
    "python": "harness.backends.python:make_controller",
    "fmu2": "harness.backends.fmu:make_fmu2_controller",
    "fmu3": "harness.backends.fmu:make_fmu3_controller",
}
#: The built-in contract controllers as Python classes: name -> "module:Class".
CONTRACT_CLASSES = {
    "pure_pursuit": "harness.core.pursuit:PurePursuit",
    "rpp": "harness.core.pursuit:RegulatedPurePursuit",
}
#: The built-in contract controllers as FMUs: name -> (FMI version, model), built by `tfl-harness fmu build`.
CONTRACT_FMUS = {
    "pure_pursuit-fmu2": (2, "PurePursuit"),
    "pure_pursuit-fmu3": (3, "PurePursuit"),
    "rpp-fmu2": (2, "RegulatedPurePursuit"),
    "rpp-fmu3": (3, "RegulatedPurePursuit"),
}
#: Every built-in controller name, TFL's first.
CONTROLLER_BACKENDS = (*TFL_CONTROLLERS, *CONTRACT_CLASSES, *CONTRACT_FMUS)


class Controller(Protocol):
    """A controller in the run loop, stepped once per control period (TFL's supervisor, or a
    contract controller with the harness's segment tracking around it)."""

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


def registered() -> dict[str, str]:
    """The controllers installed packages register (entry-point group ENTRY_POINT_GROUP): name -> "module:Class"."""
    return {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}


def controller_names() -> tuple[str, ...]:
    """Every controller name `--controller` takes: the built-in ones, then the registered ones."""
    return (*CONTROLLER_BACKENDS, *(n for n in sorted(registered()) if n not in CONTROLLER_BACKENDS))


def is_class_target(name: str) -> bool:
    """True for a "package.module:Class" name (a class named directly)."""
    module, colon, attr = name.partition(":")
    return bool(colon) and all(part.isidentifier() for part in module.split(".")) and attr.isidentifier()


def check_controller_name(name: str) -> str:
    """`name` when it names a controller (argument check: no import yet), BackendError listing the choices otherwise."""
    if name in CONTROLLER_BACKENDS or is_class_target(name) or name in registered():
        return name
    raise BackendError(f"unknown controller {name!r}; expected one of {', '.join(controller_names())}, or package.module:Class")


def controller_of(case: Case, controller: str | None) -> str:
    """The name of the controller a run of `case` uses: `controller`, or the case's own (None)."""
    return case.controller_name if controller is None else controller


def is_tfl(case: Case, controller: str | None) -> bool:
    """True when the run of `case` with `controller` runs TFL (its supervisor's stop, condition (32))."""
    return controller_of(case, controller) in TFL_CONTROLLERS


@dataclass(frozen=True)
class _Named:
    """What a controller name resolves to: a TFL factory, a class, or an FMU."""

    kind: str  # "tfl", "class", "fmu", "case"
    target: str = ""
    version: int = 0


def _named(case: Case, name: str) -> _Named:
    if name in TFL_CONTROLLERS:
        return _Named("tfl", name)
    if case.contract is not None and name == case.contract.name:
        return _Named("case")
    if name in CONTRACT_CLASSES:
        return _Named("class", CONTRACT_CLASSES[name])
    if name in CONTRACT_FMUS:
        version, model = CONTRACT_FMUS[name]
        return _Named("fmu", model, version)
    entries = registered()
    if name in entries:
        return _Named("class", entries[name])
    if is_class_target(name):
        return _Named("class", name)
    raise BackendError(f"unknown controller {name!r}; expected one of {', '.join(controller_names())}, or package.module:Class")


def fmu_files(case: Case, controller: str | None = None, plant: str | None = None) -> tuple[Path, ...]:
    """The FMU files a run of `case` with `controller` (None: the case's own) and `--plant plant`
    loads, as `make_controller` and `make_fmu_plant` find them (built or not: a manifest hashes those there)."""
    files = []
    try:
        named = _named(case, controller_of(case, controller))
    except BackendError:
        named = _Named("class")
    if named.kind == "tfl" and named.target in ("fmu2", "fmu3"):
        files.append(fmu_path(int(named.target[-1]), "TFLController"))
    elif named.kind == "case" and case.contract is not None and case.contract.kind == "fmu":
        files.append(Path(case.contract.target))
    elif named.kind == "fmu":
        files.append(fmu_path(named.version, named.target))
    if plant in ("fmu", "fmu3"):
        files.append(fmu_path(3 if plant == "fmu3" else 2, "Kobuki"))
    return tuple(files)


def make_controller(
    case: Case, controller: str | None = None, period: float | None = None, fmu_directory: Path | None = None
) -> Controller:
    """The controller `controller` (a name, see the module; None: the case's own) for `case`, stepped
    every `period` s (default: the case's `controller.period`; the run loop passes its plant's,
    e.g. mujoco-field's 50 Hz). `fmu_directory`: where the FMU back-ends find (or build) their
    FMUs (default: `fmu_dir()`). A contract controller other than the case's own gets no params."""
    period = case.controller.period if period is None else period
    name = controller_of(case, controller)
    named = _named(case, name)
    if named.kind == "tfl":
        if not case.tfl_gains:
            raise CaseError(
                case.source,
                "controller.k1",
                f"--controller {name} runs TFL, which needs its gains k1 and k2; the case names {case.controller_name}",
            )
        factory = resolve(_FACTORIES, name, "controller back-end")
        return factory(case, period, fmu_directory)
    if named.kind == "case":
        return contract.make_spec_controller(case, case.contract, period)
    if named.kind == "class":
        try:
            cls = contract.python_class(named.target, case.source, "--controller")
        except CaseError as exc:
            raise BackendError(f"--controller {name}: {exc.message}") from None
        return contract.make_class_contract(case, cls, name, {}, period)
    return contract.make_fmu_contract(
        case, ensure_fmu(named.version, named.target, fmu_directory), {}, {}, period, name, "--controller"
    )
