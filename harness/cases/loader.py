"""The YAML test-case library: loading, validation (JSON Schema) and the `Case` it yields.

Every problem is a `CaseError` naming the file and the field, e.g.
`test_cases/x.yaml: controller.k1: must be > 0, got -1`.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import importlib
import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np

from harness.cases.kinds import CASE, check_kind
from harness.cases.levels import (
    DEFAULT_LATENCY,
    MUJOCO_LEVELS,
    PHYSICS_STEP,
    STOCHASTIC_LEVELS,
    control_period,
    control_steps,
    is_stochastic,
    largest_wheel_radius,
    plant_without_effect,
    steps_in,
    top_speed,
    uncertain_spec,
    without_effect,
)
from harness.cases.overrides import Override, relabel
from harness.cases.overrides import apply as apply_overrides
from harness.cases.safe_yaml import Limits, check_numbers, field_name, show
from harness.cases.safe_yaml import read_yaml as safe_read_yaml
from harness.cases.uncertainty import check_population, population_size
from harness.core import metrics
from harness.core.controller import ControllerParams
from harness.core.geometry import Segment, build_segments
from harness.errors import CaseError, check_path
from harness.paths import data_path
from harness.requirements.stl import FormulaError, check_formula
from harness.requirements.vacuity import formula_variables, robustness_range

#: The corner strategy's keys under `controller:` (ControllerParams fields of the same names).
CORNER_KEYS = ("corner", "rotate_above_deg", "rotate_speed", "rotate_accel", "rotate_until_deg")
DIRECTIONS = (*metrics.DIRECTIONS, "any")
#: A run records every control step; beyond this many it would take minutes and gigabytes.
MAX_CONTROL_STEPS = 1_000_000
#: The MuJoCo levels' real work: physics steps per run (5000 s simulated, about 35 s of CPU).
MAX_PHYSICS_STEPS = 5_000_000
#: Longest path read (the schema's maxItems): beyond it a file takes long before anything is said.
MAX_WAYPOINTS = 10_000
#: Shortest segment, m: shorter ones are rounding noise against coordinates of up to 1e6 m.
MIN_SEGMENT_LENGTH = 1e-6
#: A case name is a safe file name (checked whole: a schema pattern's `$` also accepts a final newline).
NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
#: Limits of the reader for a case file.
CASE_LIMITS = Limits()
SCHEMA_RESOURCE = "schema/case.schema.json"
#: The shipped case library (the package is installed in place: `pip install -e .`).
SHIPPED_CASES = data_path("test_cases")


@functools.cache
def load_schema() -> dict:
    """The published JSON Schema of a case file (read once: the one object, not to be changed)."""
    return json.loads(resources.files("harness.cases").joinpath(SCHEMA_RESOURCE).read_text())


#: A validator per schema object (its id, the schema kept so the id is not reused): a campaign
#: checks every point's case, and building the validator was a third of that.
_VALIDATORS: dict[int, tuple[dict, jsonschema.Draft7Validator]] = {}


def _validator(schema: dict) -> jsonschema.Draft7Validator:
    kept = _VALIDATORS.get(id(schema))
    if kept is None or kept[0] is not schema:
        kept = _VALIDATORS[id(schema)] = (schema, jsonschema.Draft7Validator(schema))
    return kept[1]


@dataclass(frozen=True, slots=True)
class InitialState:
    x: float
    y: float
    heading: float


@dataclass(frozen=True, slots=True)
class Expectation:
    """What a run must show; None: not checked."""

    goal_reached: bool | None = None
    #: One per segment: a direction, "any", or a tuple of the directions allowed.
    directions: tuple[str | tuple[str, ...], ...] | None = None
    max_deviation: float | None = None
    time_to_goal_max: float | None = None
    #: STL requirements, (key, formula) in the file's order (harness.requirements.stl).
    stl: tuple[tuple[str, str], ...] | None = None
    #: "all", or the number of switch circles entered in order.
    waypoints: int | str | None = None
    max_path_distance: float | None = None
    #: m: the true distance from the last waypoint once the robot is at rest after the stop.
    goal_distance_at_rest: float | None = None
    #: Over a population of seeds: the least share on which each criterion must hold (None: all).
    seed_fraction: float | None = None
    #: Over a population of robots (plant.samples): the least share on which each criterion must hold (None: all).
    sample_fraction: float | None = None
    #: Over a population of robots: the least share passing every criterion at once (None: not asked).
    robot_fraction: float | None = None
    #: Fields an override sets to null: not checked on its level, whatever the base says.
    cleared: tuple[str, ...] = ()

    def merged(self, override: Expectation) -> Expectation:
        """This expectation with the fields `override` sets replaced (STL formulas key by key)."""
        stl = self.stl
        if override.stl is not None:  # a formula set to None (null in the file) is not judged on that level
            merged = {**dict(self.stl or ()), **dict(override.stl)}
            stl = tuple((key, formula) for key, formula in merged.items() if formula is not None)
        kept = {
            f.name: getattr(override, f.name) if getattr(override, f.name) is not None else getattr(self, f.name)
            for f in fields(Expectation)
            if f.name not in ("stl", "cleared")
        }
        kept.update(dict.fromkeys(override.cleared))
        return Expectation(**kept, stl=stl)


#: The levels whose base saturates the wheels: a bound on the speed whatever the controller commands.
MUJOCO_SATURATED = ("mujoco", "mujoco-field")
#: The contract's FMU variable names (a map's values; harness.backends.contract.FMU_FORM has their kinds).
FMU_VARIABLES = (
    "x",
    "y",
    "theta",
    "v",
    "omega",
    "active_segment",
    "reason",
    "n_waypoints",
    "wp_x",
    "wp_y",
    "switch_radius",
    "speed",
)
#: The keys under `controller:` that name a contract controller (the rest are TFL's, and speed,
#: switch_radius and period, which every controller shares).
CONTRACT_KEYS = ("python", "fmu", "map", "params")


@dataclass(frozen=True)
class ContractSpec:
    """A contract controller named by a case: a Python class (`kind` "python", `target`
    "package.module:Class") or an FMU (`kind` "fmu", `target` its file), with its own `params`
    and, for an FMU, the `map` of its variable names onto the contract's."""

    kind: str
    target: str
    params: Mapping[str, Any] = field(default_factory=dict)
    map: Mapping[str, str] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """How runs, tables and JSON name it: the class's "package.module:Class", the FMU's file name."""
        return self.target if self.kind == "python" else Path(self.target).name


def own_controller(ctrl: Any) -> str:
    """The name of the controller a case's `controller:` mapping `ctrl` names: `python` (TFL), or
    its contract controller's (`ContractSpec.name`); what a campaign or a search runs by default."""
    if isinstance(ctrl, Mapping):
        if isinstance(ctrl.get("python"), str):
            return ctrl["python"]
        if isinstance(ctrl.get("fmu"), str):
            return Path(ctrl["fmu"]).name
    return "python"


def contract_spec(ctrl: Mapping[str, Any], source: str) -> ContractSpec | None:
    """The contract controller `controller:` (the mapping `ctrl`) names, or None for TFL; CaseError
    naming the field when the keys do not go together or the class or the FMU cannot be found."""
    python, fmu = ctrl.get("python"), ctrl.get("fmu")
    if python is not None and fmu is not None:
        raise CaseError(source, "controller", "give python (a class) or fmu (an FMU), not both")
    if python is None and fmu is None:
        for key in ("params", "map"):
            if key in ctrl:
                raise CaseError(
                    source,
                    f"controller.{key}",
                    "needs controller.python or controller.fmu (TFL's settings are keys of controller)",
                )
        for key in ("k1", "k2"):
            if key not in ctrl:
                raise CaseError(
                    source,
                    f"controller.{key}",
                    "is required (TFL's gain), unless controller.python or controller.fmu names another controller",
                )
        return None
    params = dict(ctrl.get("params") or {})
    if python is not None:
        if "map" in ctrl:
            raise CaseError(source, "controller.map", "renames an FMU's variables: it needs controller.fmu, not python")
        check_python_target(python, source, "controller.python")
        return ContractSpec("python", python, params)
    file = Path(fmu)
    if not file.is_absolute():
        file = (Path(source).parent if source != "<memory>" else Path.cwd()) / file
    if not file.is_file():
        raise CaseError(source, "controller.fmu", f"no such FMU file: {file}")
    mapping = dict(ctrl.get("map") or {})
    for theirs, contract in mapping.items():
        if contract not in FMU_VARIABLES:
            raise CaseError(
                source,
                f"controller.map.{theirs}",
                f"{contract!r} is not a contract name; expected one of {', '.join(FMU_VARIABLES)}",
            )
    return ContractSpec("fmu", str(file), params, mapping)


def check_python_target(target: str, source: str, field: str) -> None:
    """CaseError naming `field` unless "package.module:Class" `target` imports as a class with a `step` method."""
    module_name, _, attr = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # any error of the user's module (ImportError, SyntaxError, ...) is the case's bad input
        raise CaseError(source, field, f"cannot import module {module_name!r}: {type(exc).__name__}: {exc}") from None
    cls = getattr(module, attr, None)
    if cls is None:
        raise CaseError(source, field, f"module {module_name!r} has no attribute {attr!r}")
    if not isinstance(cls, type):
        raise CaseError(source, field, f"{target} is a {type(cls).__name__}, not a class")
    if not callable(getattr(cls, "step", None)):
        raise CaseError(source, field, f"class {target} has no step method (step(t, x, y, theta) -> (v, omega))")


@dataclass(frozen=True)
class Case:
    """One scenario of the library."""

    name: str
    description: str
    path: tuple[tuple[float, float], ...]
    initial_state: InitialState
    controller: ControllerParams
    duration: float
    fidelity: tuple[str, ...]
    expect: Expectation
    expect_per_fidelity: Mapping[str, Expectation] = field(default_factory=dict)
    plant: Mapping[str, Any] = field(default_factory=dict)
    reference: str | None = None
    source: str = "<memory>"
    #: The keys the file gave under `controller:` (for `ignored_settings`; empty for a case built in code).
    controller_keys: tuple[str, ...] = ()
    #: The contract controller the case names (`controller.python` or `controller.fmu`); None: TFL.
    contract: ContractSpec | None = None

    @property
    def controller_name(self) -> str:
        """The controller the case's own runs use: `python` (TFL), or its contract controller's name."""
        return "python" if self.contract is None else self.contract.name

    @property
    def tfl_gains(self) -> bool:
        """True when the case gives TFL's gains (a case naming a contract controller may leave them out)."""
        return self.contract is None or ("k1" in self.controller_keys and "k2" in self.controller_keys)

    @cached_property
    def segments(self) -> tuple[Segment, ...]:
        return build_segments(self.path)

    def with_controller(self, **changes: Any) -> Case:
        """This case with controller settings replaced (e.g. `corner="rotate"`), validated."""
        return dataclasses.replace(self, controller=dataclasses.replace(self.controller, **changes))

    def expectation_for(self, fidelity: str) -> Expectation:
        override = self.expect_per_fidelity.get(fidelity)
        return self.expect if override is None else self.expect.merged(override)

    def reported_for(self, fidelity: str) -> Expectation | None:
        """The case's own criteria that `fidelity`'s `per_fidelity` clears (sets to null), as an
        Expectation of those alone: judged there and reported, not asserted (None: it clears none)."""
        override = self.expect_per_fidelity.get(fidelity)
        if override is None:
            return None
        base = self.expect
        kept = {name: getattr(base, name) for name in override.cleared if name in _REPORTABLE and getattr(base, name) is not None}
        nulled = {key for key, formula in (override.stl or ()) if formula is None}
        stl = tuple((key, formula) for key, formula in (base.stl or ()) if key in nulled)
        if not kept and not stl:
            return None
        return Expectation(**kept, stl=stl or None)

    def __repr__(self) -> str:
        return (
            f"Case({self.name!r}: {len(self.path)} waypoints, {self.duration:g} s, "
            f"on {', '.join(self.fidelity)}; from {self.source})"
        )


_field_name = field_name
#: The criteria a level's `per_fidelity` may clear that `Case.reported_for` still judges: every
#: expectation field but the population's shares (which are rules, not criteria).
_SHARES = {"seed_fraction", "sample_fraction", "robot_fraction"}
_REPORTABLE = frozenset(f.name for f in fields(Expectation)) - {"stl", "cleared", *_SHARES}


def _schema_at(schema: dict, root: dict, path) -> dict:
    """The subschema that describes the object at `path` (following $ref, and into the mapping
    form of a value that may also be a name, e.g. plant.smoother), for key suggestions."""

    def resolved(node: dict) -> dict:
        while "$ref" in node:
            node = root["definitions"][node["$ref"].rsplit("/", 1)[-1]]
        return next((form for form in node.get("anyOf", ()) if "properties" in form), node)

    node = schema
    for p in path:
        node = resolved(node)
        if isinstance(p, int):
            node = node.get("items", {})
        else:
            node = node.get("properties", {}).get(p, {})
    return resolved(node)


def _describe(error: jsonschema.ValidationError, schema: dict) -> tuple[str, str]:
    """(field, message) for a schema violation, in the words of this project."""
    path = list(error.absolute_path)
    where = _field_name(path)
    v = error.validator
    if v == "anyOf" and error.context:
        # One of several forms: the deepest problem of a form the value has, else the forms.
        # A wrong type inside the value (a mapping's field) is such a problem; at the value
        # itself it only says which form the value is not.
        depth = max(len(e.absolute_path) for e in error.context)
        deepest = [e for e in error.context if len(e.absolute_path) == depth]
        fitting = [e for e in deepest if e.validator not in ("type", "const")]
        if not fitting and depth > len(error.absolute_path):
            fitting = deepest
        if fitting:
            return _describe(fitting[0], schema)
        wanted = error.schema.get("description", "another form")
        if isinstance(error.instance, str) and "x-name" in error.schema:
            # A name among the forms (plant.smoother's presets): say what kind of name it is not.
            return where, f"unknown {error.schema['x-name']} {error.instance!r}; expected {wanted}"
        return where, f"got {error.instance!r}; expected {wanted}"
    if v == "additionalProperties":
        allowed = sorted(_schema_at(schema, schema, path).get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        key = extra[0] if extra else "?"
        hint = difflib.get_close_matches(key, allowed, n=1)
        suggestion = f" (did you mean {hint[0]!r}?)" if hint else ""
        return _field_name(path + [key]), f"unknown key{suggestion}; expected one of: {', '.join(allowed)}"
    if v == "required":
        missing = error.message.split("'")[1] if "'" in error.message else error.message
        return _field_name(path + [missing]), "is required but missing"
    if v == "type":
        expected = error.validator_value
        expected = " or ".join(expected) if isinstance(expected, list) else expected
        return where, f"must be of type {expected}, got {type(error.instance).__name__} {show(error.instance)}"
    if v == "exclusiveMinimum":
        return where, f"must be > {error.validator_value:g}, got {show(error.instance)}"
    if v == "exclusiveMaximum":
        return where, f"must be < {error.validator_value:g}, got {show(error.instance)}"
    if v == "minimum":
        return where, f"must be >= {error.validator_value:g}, got {show(error.instance)}"
    if v == "maximum":
        return where, f"must be <= {error.validator_value:g}, got {show(error.instance)}"
    if v == "minItems":
        return where, f"needs at least {error.validator_value} items, got {len(error.instance)}"
    if v == "maxItems":
        return where, f"needs at most {error.validator_value} items, got {len(error.instance)}"
    if v == "minProperties":
        return where, f"needs at least {error.validator_value} key{'s' if error.validator_value != 1 else ''}, got none"
    if v == "enum":
        return where, f"must be one of {', '.join(map(str, error.validator_value))}, got {show(error.instance)}"
    if v == "uniqueItems":
        return where, f"has repeated items: {show(error.instance)}"
    if v == "pattern":
        return where, f"must match {error.validator_value!r}, got {show(error.instance)}"
    return where, show(error.message, 200)


def _first_error(errors) -> jsonschema.ValidationError:
    # Report the deepest problem of the earliest field: it is the one a person fixes first.
    return sorted(errors, key=lambda e: (list(map(str, e.absolute_path)), -len(e.absolute_path)))[0]


def validate(data: Any, schema: dict, source: str, one_of: Mapping[str, str] | None = None) -> None:
    """CaseError naming `source` and the field of the first violation of the JSON Schema `schema`.

    `one_of`: for a top-level key whose value is one of several forms (a JSON Schema oneOf),
    what to say instead of the validator's words ("must be ..."), followed by what was given."""
    check_numbers(data, source)
    errors = list(_validator(schema).iter_errors(data))
    if not errors:
        return
    error = _first_error(errors)
    path = list(error.absolute_path)
    if error.validator == "oneOf" and one_of and path[:1] and path[0] in one_of:
        raise CaseError(source, ".".join(map(str, path)), f"{one_of[path[0]]}, got {error.instance!r}")
    field_name, message = _describe(error, schema)
    raise CaseError(source, field_name, message)


def _allowed(direction) -> set[str]:
    """The directions an entry of `expect.directions` admits ("any": all of them)."""
    if direction == "any":
        return set(metrics.DIRECTIONS)
    return {direction} if isinstance(direction, str) else set(direction)


#: Criteria an expectation sets: (field, holds a claim), so that an `expect` that checks
#: nothing is refused. A new field of Expectation adds a line here.
_CLAIMS = {
    "goal_reached": lambda value: value is not None,
    "directions": lambda value: value is not None and any(_allowed(d) != set(metrics.DIRECTIONS) for d in value),
    "max_deviation": lambda value: value is not None,
    "time_to_goal_max": lambda value: value is not None,
    "stl": lambda value: bool(value),
    "waypoints": lambda value: value is not None,
    "max_path_distance": lambda value: value is not None,
    "goal_distance_at_rest": lambda value: value is not None,
}


def check_expectation(expect: Expectation, where: str, source: str, n_segments: int) -> None:
    """CaseError for an expectation that can never fail (no criterion) or never hold.

    Never hold: a time-to-goal bound, or every waypoint entered, with goal_reached false;
    a segment whose allowed directions exclude forward, or fewer waypoints than the path has,
    together with the goal reached (or a time-to-goal bound, or every waypoint): a robot that
    reaches the goal has entered every switch circle, and left every segment through its end's
    circle, so every segment is forward (metrics.evaluate).
    """
    if not any(claim(getattr(expect, name, None)) for name, claim in _CLAIMS.items()):
        raise CaseError(
            source,
            where,
            f"sets no criterion that can fail (give one of {', '.join(_CLAIMS)}, directions other than 'any'): "
            "a case must claim something",
        )
    waypoints = getattr(expect, "waypoints", None)
    every_waypoint = waypoints == "all" or waypoints == n_segments
    if expect.goal_reached is False:
        for name, set_ in (("time_to_goal_max", expect.time_to_goal_max is not None), ("waypoints", every_waypoint)):
            if set_:
                raise CaseError(source, f"{where}.{name}", "can never hold together with goal_reached: false")
    reasons = [
        ("goal_reached: true", expect.goal_reached is True),
        ("time_to_goal_max", expect.time_to_goal_max is not None),
        ("waypoints: all", every_waypoint),
    ]
    why = next((text for text, holds in reasons if holds), None)
    if why is None:
        return
    for i, d in enumerate(expect.directions or ()):
        if "forward" not in _allowed(d):
            raise CaseError(
                source,
                f"{where}.directions[{i}]",
                f"{show(d)} can never hold together with {why}: a robot that reaches the goal has driven every segment forward",
            )
    if isinstance(waypoints, int) and not every_waypoint:
        raise CaseError(
            source,
            f"{where}.waypoints",
            f"{waypoints} of {n_segments} can never hold together with {why}: the goal is the last circle entered",
        )


def check_level(case: Case, fidelity: str) -> None:
    """CaseError unless `case` makes a meaningful run of bounded work on level `fidelity`:
    at least one control step, at most MAX_CONTROL_STEPS of them and (MuJoCo levels) at most
    MAX_PHYSICS_STEPS physics steps over all its runs (plant.seeds, plant.samples), times that are whole
    multiples of the physics step, and
    (mujoco-field) a latency that some command outlives."""
    source = case.source
    period = control_period(fidelity, case.controller.period)
    at = f" on {fidelity}" if period == case.controller.period else f" on {fidelity} (period {period:g} s)"
    n_control = case.duration / period
    if n_control < 1.0:
        raise CaseError(
            source, "duration", f"{case.duration!r} s is shorter than one control period ({period!r} s){at}: nothing would run"
        )
    if n_control > MAX_CONTROL_STEPS:
        raise CaseError(
            source,
            "duration",
            f"{case.duration!r} s at a period of {period!r} s is {n_control:.3g} control steps{at}; "
            f"at most {MAX_CONTROL_STEPS:,}",
        )
    if fidelity not in MUJOCO_LEVELS:
        return
    runs = population_size(case.plant, fidelity)  # a population: one run per seed or robot
    n_physics = runs * case.duration / PHYSICS_STEP
    if n_physics > MAX_PHYSICS_STEPS:
        times = f"{runs} {'robots' if 'samples' in case.plant else 'seeds'} x " if runs > 1 else ""
        raise CaseError(
            source,
            "duration",
            f"{times}{case.duration!r} s is {n_physics:.3g} physics steps of {PHYSICS_STEP:g} s on {fidelity}; "
            f"at most {MAX_PHYSICS_STEPS:,}",
        )
    if fidelity != "mujoco-field":
        steps_in(case.controller.period, PHYSICS_STEP, f"control period (for {fidelity})", source, "controller.period")
        return
    if "latency" in (uncertain_spec(case.plant) or {}):
        return  # each robot's own latency: check_population checked the range against the duration
    latency = case.plant.get("latency", DEFAULT_LATENCY)
    if latency > 0:
        steps_in(latency, PHYSICS_STEP, "latency", source, "plant.latency")
    if latency >= case.duration:
        field = "plant.latency" if "latency" in case.plant else "duration"
        raise CaseError(
            source,
            field,
            f"latency {latency!r} s is not shorter than the duration {case.duration!r} s: no command would act (mujoco-field)",
        )


def parse_case(data: Any, source: str = "<memory>") -> Case:
    """A validated `Case` from the parsed YAML `data`; CaseError naming `source` and the field."""
    if not isinstance(data, dict):
        raise CaseError(source, None, f"must hold a mapping of keys, got {type(data).__name__}")
    for key in data:
        if not isinstance(key, str):
            raise CaseError(source, field_name([key]), "keys must be strings")
    raw_path = data.get("path")
    if isinstance(raw_path, list) and len(raw_path) > MAX_WAYPOINTS:  # before the schema walks them all
        raise CaseError(source, "path", f"needs at most {MAX_WAYPOINTS:,} items, got {len(raw_path):,}")
    validate(data, load_schema(), source)
    if not NAME.fullmatch(data["name"]):
        raise CaseError(
            source,
            "name",
            f"must be a safe file name (letters, digits, _ . -, not starting with . or -), got {show(data['name'])}",
        )

    path = tuple((float(p[0]), float(p[1])) for p in data["path"])
    for i in range(len(path) - 1):
        if path[i] == path[i + 1]:
            raise CaseError(source, f"path[{i + 1}]", f"repeats waypoint {i} {list(path[i])}: consecutive waypoints must differ")
        gap = ((path[i + 1][0] - path[i][0]) ** 2 + (path[i + 1][1] - path[i][1]) ** 2) ** 0.5
        if gap < MIN_SEGMENT_LENGTH:
            raise CaseError(
                source,
                f"path[{i + 1}]",
                f"is {gap:.3g} m from waypoint {i}: consecutive waypoints must be >= {MIN_SEGMENT_LENGTH:g} m apart",
            )
    n_segments = len(path) - 1

    def expectation(raw: Mapping[str, Any], where: str) -> Expectation:
        directions = raw.get("directions")
        if directions is not None and len(directions) != n_segments:
            raise CaseError(
                source, f"{where}.directions", f"needs one entry per segment: {n_segments} expected, got {len(directions)}"
            )
        stl = raw.get("stl")
        if stl is not None:
            for key, formula in stl.items():
                if formula is None:
                    if where == "expect":
                        raise CaseError(
                            source, f"{where}.stl.{key}", "null clears a formula on one level: only under expect.per_fidelity"
                        )
                    if key not in (raw_expect.get("stl") or {}):
                        raise CaseError(source, f"{where}.stl.{key}", "clears a formula expect.stl does not have")
                    continue
                try:
                    check_formula(formula, float(data["controller"].get("period", 0.01)))
                except FormulaError as exc:
                    raise CaseError(source, f"{where}.stl.{key}", str(exc)) from None
        waypoints = raw.get("waypoints")
        if isinstance(waypoints, int) and waypoints > n_segments:
            raise CaseError(source, f"{where}.waypoints", f"the path has {n_segments} waypoints after the start, got {waypoints}")
        return Expectation(
            goal_reached=raw.get("goal_reached"),
            directions=tuple(d if isinstance(d, str) else tuple(d) for d in directions) if directions is not None else None,
            max_deviation=raw.get("max_deviation"),
            time_to_goal_max=raw.get("time_to_goal_max"),
            stl=tuple(stl.items()) if stl is not None else None,
            waypoints=waypoints,
            max_path_distance=raw.get("max_path_distance"),
            goal_distance_at_rest=raw.get("goal_distance_at_rest"),
            seed_fraction=raw.get("seed_fraction"),
            sample_fraction=raw.get("sample_fraction"),
            robot_fraction=raw.get("robot_fraction"),
            cleared=tuple(key for key, value in raw.items() if value is None),
        )

    plant = data.get("plant", {})
    raw_expect = data["expect"]
    expect = expectation(raw_expect, "expect")
    per_fidelity = {
        level: expectation(raw, f"expect.per_fidelity.{level}") for level, raw in raw_expect.get("per_fidelity", {}).items()
    }
    if "seeds" not in plant and "seeds_per_robot" not in plant:
        for where, e in [("expect", expect)] + [(f"expect.per_fidelity.{k}", v) for k, v in per_fidelity.items()]:
            if e.seed_fraction is not None:
                raise CaseError(source, f"{where}.seed_fraction", "needs a population: plant.seeds or plant.seeds_per_robot")
    for level in per_fidelity:
        if level not in data["fidelity"]:
            raise CaseError(
                source, f"expect.per_fidelity.{level}", f"names a level the case does not run on ({', '.join(data['fidelity'])})"
            )

    for level, e in per_fidelity.items():
        # A share of a population, on a level that runs one robot, would be a setting without effect.
        for key in ("sample_fraction", "robot_fraction", "seed_fraction"):
            if getattr(e, key) is not None and not is_stochastic(level):
                only = " and ".join(STOCHASTIC_LEVELS)
                raise CaseError(
                    source, f"expect.per_fidelity.{level}.{key}", f"{level} runs one robot once; a population runs on {only} only"
                )
    expectations = [("expect", expect)] + [(f"expect.per_fidelity.{k}", v) for k, v in per_fidelity.items()]
    fractions = [(f"{w}.{key}", getattr(e, key)) for w, e in expectations for key in ("sample_fraction", "robot_fraction")]
    check_population(plant, data["fidelity"], float(data["duration"]), source, fractions)
    if "seeds" in plant:
        if "seed" in plant:
            raise CaseError(source, "plant.seeds", "give seed (one run) or seeds (the seeds 0 .. N-1), not both")
        if not any(is_stochastic(level) for level in data["fidelity"]):
            only = " and ".join(STOCHASTIC_LEVELS)
            raise CaseError(source, "plant.seeds", f"only {only} is stochastic, and the case does not run on it")

    ctrl = data["controller"]
    contract = contract_spec(ctrl, source)
    tfl = {k: v for k, v in ctrl.items() if k not in CONTRACT_KEYS}
    if contract is not None:
        # No TFL gains: placeholders a TFL run refuses (Case.tfl_gains), so TFL never runs on them.
        tfl.setdefault("k1", 1.0)
        tfl.setdefault("k2", 3.0)
    try:
        # Each key (the schema allows no other) is the ControllerParams field of its name: a number
        # as a float, the strategy's name and omega_max's null as they are; a key not given keeps
        # the field's default.
        params = ControllerParams(**{k: v if v is None or isinstance(v, str) else float(v) for k, v in tfl.items()})
    except ValueError as exc:
        # The message starts with the field's name (ControllerParams' checks).
        name = str(exc).split(" ", 1)[0]
        raise CaseError(source, f"controller.{name}" if name in ctrl else "controller", str(exc)) from None
    init = data["initial_state"]
    case = Case(
        name=data["name"],
        description=data["description"],
        reference=data.get("reference"),
        path=path,
        initial_state=InitialState(float(init["x"]), float(init["y"]), float(init["heading"])),
        controller=params,
        duration=float(data["duration"]),
        fidelity=tuple(data["fidelity"]),
        expect=expect,
        expect_per_fidelity=per_fidelity,
        plant=dict(data.get("plant", {})),
        source=source,
        controller_keys=tuple(ctrl),
        contract=contract,
    )
    for level in case.fidelity:
        check_level(case, level)
    return case


def ignored_settings(case: Case) -> list[str]:
    """Warnings (field: message) for settings the file gives that have no effect on its runs:
    the corner strategy's keys under `corner: none` (the default), and the `plant:` keys no
    level the case lists honours (`levels.PLANT_KEY_LEVELS`: `plant.latency` on a case of
    `kinematic` alone). A warning, not a refusal: the values are valid, and a file may keep
    them for a level it adds later (or to switch the strategy on by one key)."""
    controller = [line for key in case.controller_keys if (line := without_effect(f"controller.{key}", case.fidelity))]
    return (
        settings_without_effect(case.controller_keys, (case.controller.corner,))
        + plant_without_effect(case.plant, case.fidelity)
        + controller
    )


def settings_without_effect(keys: Iterable[str], corners: Iterable[Any], field: str = "controller") -> list[str]:
    """`ignored_settings` of the controller keys `keys` (named under `field`) over runs whose
    corner strategies are `corners` (a sweep's axis of them, a search's fixed value): the keys
    of the rotate and arc strategies have an effect when one run takes one of them."""
    if any(corner != "none" for corner in corners):
        return []
    keys = tuple(keys)
    given = [k for k in CORNER_KEYS if k != "corner" and k in keys]
    if not given:
        return []
    return [
        f"{field}.{f', {field}.'.join(given)}: no effect with corner: none"
        " (they set the rotate and arc corner strategies; set corner: rotate or arc, or remove them)"
    ]


def check_claims(case: Case) -> None:
    """CaseError unless the case's expectation, on each level it runs on, can both fail and hold."""
    for level in case.fidelity:
        where = f"expect.per_fidelity.{level}" if level in case.expect_per_fidelity else "expect"
        check_expectation(case.expectation_for(level), where, case.source, len(case.path) - 1)
    check_bounds(case)
    check_stl(case)


@dataclass(frozen=True, slots=True)
class Reach:
    """The most a run of a case on one level can show: its last sampled time, s, and how far
    the robot can get from where it starts, m (None: nothing bounds it on that level)."""

    level: str
    last_time: float
    travel: float | None
    top_speed: float | None


def run_reach(case: Case, fidelity: str) -> Reach:
    """The `Reach` of a run of `case` on `fidelity`: at most top_speed x the run's time
    (harness.cases.levels.top_speed, with the case's largest wheel radius; the run ends at its
    last control step, or earlier)."""
    period = control_period(fidelity, case.controller.period)
    steps = control_steps(case.duration, period)
    speed = top_speed(fidelity, case.controller.speed, case.controller.omega_max, largest_wheel_radius(case.plant))
    if case.contract is not None and fidelity not in MUJOCO_SATURATED:
        speed = None  # a contract controller's commands are its own: only the base's saturation bounds them
    last = round(steps * period, 9)  # time_to_goal's arithmetic (metrics.evaluate)
    return Reach(fidelity, last, None if speed is None else speed * steps * period, speed)


def _start_distance(case: Case, name: str) -> tuple[float, str]:
    """(m, what) for a distance bound `name`: how far the start is from what it bounds.

    The distance to the path (or to a line) is 1-Lipschitz in the robot's position, so it
    never exceeds its value at the start plus the travel: for max_path_distance the start's
    distance to the polyline, for max_deviation (|xi1| on the true pose, each segment's
    line while it is active) the start's largest distance to any segment's line."""
    x, y = case.initial_state.x, case.initial_state.y
    if name == "max_path_distance":
        gap = float(metrics.distance_to_polyline(case.segments, np.array([x]), np.array([y]))[0])
        return gap, "from the path"
    gap = max(abs(s.vx * x + s.vy * y + s.d) for s in case.segments)
    return gap, "from the farthest segment's line"


def _goal_asserted(expect: Expectation, n_segments: int) -> str | None:
    """What in `expect` asserts the goal reached (waypoints: all enters the goal's circle last), or None."""
    if expect.goal_reached is True:
        return "goal_reached: true"
    if expect.waypoints == "all" or expect.waypoints == n_segments:
        return "waypoints: all"
    return None


def bound_ceiling(case: Case, fidelity: str, name: str) -> tuple[float, str] | None:
    """(the largest value the bound `name` (one of BOUNDS) can be asked to exceed on `fidelity`, why),
    or None where nothing caps it so that the bound could never fail.

    time_to_goal_max: a goal is reached at the latest at the run's last sample, so a bound at
    or above it fails only when the goal is not reached: it asserts the goal and nothing more.
    That is a claim (it can fail) unless the level's expectation also asserts the goal
    (goal_reached: true, or every waypoint): only then can the bound never fail."""
    reach = run_reach(case, fidelity)
    if name == "time_to_goal_max":
        why = _goal_asserted(case.expectation_for(fidelity), len(case.path) - 1)
        if why is None:
            return None
        last = reach.last_time
        return last, f"{last:g} s on {reach.level}: a goal is reached by the run's last sample, and {why} already asserts it"
    if reach.travel is None:
        return None
    start, what = _start_distance(case, name)
    top = start + reach.travel
    return top, (
        f"{top:.6g} m on {reach.level}: {start:.6g} m {what} at the start + {reach.travel:.6g} m of travel "
        f"(at most {reach.top_speed:.6g} m/s for {reach.last_time:g} s)"
    )


#: The bounds checked against what a run can reach (an upper bound each, in its unit).
BOUNDS = {"max_path_distance": "m", "max_deviation": "m", "time_to_goal_max": "s"}


def check_bounds(case: Case) -> None:
    """CaseError for a bound that cannot fail: at or above the largest value the run can reach
    on every level the value is judged on.

    A value in `expect` is judged on the levels whose `per_fidelity` does not set (or clear)
    that field; a value in `expect.per_fidelity.LEVEL` on LEVEL. The distance bounds use the
    start's distance plus the travel (`run_reach`, `_start_distance`); `time_to_goal_max`
    the run's last time when the goal is asserted too (`bound_ceiling`). STL formulas: `check_stl`."""
    overrides = case.expect_per_fidelity
    for name, unit in BOUNDS.items():
        places = []
        base_levels = [
            level
            for level in case.fidelity
            if level not in overrides or (getattr(overrides[level], name) is None and name not in overrides[level].cleared)
        ]
        if getattr(case.expect, name) is not None and base_levels:
            places.append(("expect", getattr(case.expect, name), base_levels))
        for level, override in overrides.items():
            if getattr(override, name) is not None:
                places.append((f"expect.per_fidelity.{level}", getattr(override, name), [level]))
        for where, bound, levels in places:
            ceilings = [bound_ceiling(case, level, name) for level in levels]
            if any(c is None for c in ceilings):
                continue
            top, why = max(ceilings, key=lambda c: c[0])
            if bound >= top:
                raise CaseError(
                    case.source,
                    f"{where}.{name}",
                    f"{bound:g} {unit} can never fail: it is at or above the largest value the run can reach, {why}",
                )


#: The signals whose range rests on the reach (the travel, or the top speed).
TRAVEL_SIGNALS = ("x", "y", "xi1", "path_distance", "goal_distance", "progress", "progress_rate")
#: How much each signal range is widened beyond the reach's arithmetic: relatively, and in
#: ulps of the largest coordinate, for the rounding of the signals' own arithmetic (a
#: distance of points 1e6 m from the origin is exact to about 1e-10 m).
RANGE_SLACK = 1e-9
COORDINATE_ULPS = 64


def signal_ranges(case: Case, fidelity: str) -> dict[str, tuple[float, float]]:
    """name -> (low, high): an interval holding each signal of harness.core.signals at every
    sample of every run of `case` on `fidelity` (a signal not listed: any value).

    From the commands (the controller's forward command is within [0, speed], its turn rate
    within +-omega_max when saturated: control_step, corner_control_step), the run's time
    (t in [0, its last sample]), the path (heading_error in [-pi, pi], the segment indices),
    and the reach (`run_reach`): every distance to a fixed line, point or the path is
    1-Lipschitz in the position, so within its value at the start +- the travel (x, y,
    xi1 on every segment's line, path_distance, goal_distance, progress), and a step moves at
    most top_speed x period (progress_rate). On kinematic the heading integrates the turn rate
    (theta within the start's +- omega_max x the run's time). On the MuJoCo levels the reach is
    the physical bound of harness.cases.levels.top_speed, as for the distance bounds."""
    reach = run_reach(case, fidelity)
    ctrl = case.controller
    n = len(case.segments)
    x0, y0 = case.initial_state.x, case.initial_state.y
    travel = reach.travel
    scale = max(abs(v) for p in ((x0, y0), *case.path) for v in p) + (travel or 0.0)
    ulps = COORDINATE_ULPS * np.finfo(float).eps * scale
    # The controller's own values, exact: its commands are the speed, 0, or clamped to them.
    tfl = case.contract is None  # TFL's commands are known; a contract controller's are its own
    exact: dict[str, tuple[float, float]] = {
        "heading_error": (-math.pi, math.pi),
        "active_segment": (0.0, n - 1.0),
        "segments_left": (0.0, n - 1.0),
    }
    if tfl:
        exact["v"] = (0.0, ctrl.speed)
    if ctrl.omega_max is not None and tfl:
        exact["omega"] = (-ctrl.omega_max, ctrl.omega_max)
    # Computed from the recorded pose and time: widened for their rounding.
    computed: dict[str, tuple[float, float]] = {"t": (0.0, reach.last_time)}
    if ctrl.omega_max is not None and fidelity == "kinematic" and tfl:
        turn = ctrl.omega_max * reach.last_time
        theta0 = case.initial_state.heading
        computed["theta"] = (theta0 - turn, theta0 + turn)
    if reach.top_speed is not None:
        rate = reach.top_speed + ulps / control_period(fidelity, ctrl.period)
        computed["progress_rate"] = (-rate, rate)
    if travel is not None:
        at_start = np.array([x0]), np.array([y0])
        gx, gy = case.segments[-1].end
        lines = [s.vx * x0 + s.vy * y0 + s.d for s in case.segments]
        along = [s.mx * x0 + s.my * y0 + s.n for s in case.segments]
        path0 = float(metrics.distance_to_polyline(case.segments, *at_start)[0])
        goal0 = math.hypot(x0 - gx, y0 - gy)
        computed.update(
            x=(x0 - travel, x0 + travel),
            y=(y0 - travel, y0 + travel),
            xi1=(min(lines) - travel, max(lines) + travel),
            path_distance=(0.0, path0 + travel),
            goal_distance=(goal0 - travel, goal0 + travel),
            progress=(min(along) - travel, max(along) + travel),
        )

    def widen(value: float, sign: float) -> float:
        return value + sign * (RANGE_SLACK * (abs(value) + 1.0) + ulps)

    ranges = {"path_distance": (0.0, math.inf), "goal_distance": (0.0, math.inf)}
    for name, (lo, hi) in computed.items():
        ranges[name] = (widen(lo, -1.0), widen(hi, 1.0))
    for name in ("t", "path_distance", "goal_distance"):  # never below 0
        ranges[name] = (max(0.0, ranges[name][0]), ranges[name][1])
    return ranges | exact


def _stl_places(case: Case) -> list[tuple[str, str, str, list[str]]]:
    """(field, key, formula, the levels it is judged on) for each STL formula of the case."""
    overrides = case.expect_per_fidelity
    places = []
    for key, formula in case.expect.stl or ():
        levels = [
            level
            for level in case.fidelity
            if dict(case.expectation_for(level).stl or ()).get(key) == formula
            and key not in dict((overrides[level].stl if level in overrides else None) or ())
        ]
        if levels:
            places.append(("expect", key, formula, levels))
    for level, override in overrides.items():
        for key, formula in override.stl or ():
            if formula is None:  # cleared on that level
                continue
            places.append((f"expect.per_fidelity.{level}", key, formula, [level]))
    return places


def check_stl(case: Case) -> None:
    """CaseError for an STL requirement that cannot fail: whose robustness at t = 0 is >= 0 on
    every run of every level it is judged on, whatever the robot does within `signal_ranges`
    (harness.requirements.vacuity: a proof from the ranges, never a guess; a formula that can
    never hold is a claim, and stays)."""
    for where, key, formula, levels in _stl_places(case):
        lows = []
        for level in levels:
            ranges = signal_ranges(case, level)
            try:
                low = robustness_range(formula, ranges, case.controller.period)[0]
            except FormulaError:
                low = -math.inf  # the loader reports the formula itself
            lows.append((low, level, ranges))
        low, level, ranges = min(lows, key=lambda item: item[0])
        if not low >= 0.0:
            continue
        used = [name for name in formula_variables(formula, case.controller.period) if name in ranges]
        within = ", ".join(f"{name} in [{float(ranges[name][0]):.6g}, {float(ranges[name][1]):.6g}]" for name in used)
        reach = run_reach(case, level)
        how = ""
        if reach.travel is not None and set(used) & set(TRAVEL_SIGNALS):
            how = f" ({reach.travel:.6g} m of travel at most: {reach.top_speed:.6g} m/s for {reach.last_time:g} s)"
        raise CaseError(
            case.source,
            f"{where}.stl.{key}",
            f"{show(formula, 80)} can never fail: its robustness is at least {low:.6g} on every run on {level}"
            + (f", where {within}{how}" if within else " (it reads no signal)"),
        )


def read_yaml(path: str | Path) -> Any:
    """The parsed YAML of a file (YAML 1.2, bounded: `safe_yaml.read_yaml`); CaseError naming the file."""
    return safe_read_yaml(path, CASE_LIMITS, what="YAML file")


def load_case(path: str | Path, overrides: Sequence[Override] = ()) -> Case:
    """Read and validate one case file: a file must also claim something that can fail and hold
    (a case built in code with `parse_case` may leave `expect` empty, e.g. to measure).
    `overrides`: `--set KEY=VALUE` settings applied before it is validated (`cases.overrides`);
    an error about one names it.

    Raises CaseError (a ValueError) naming the file and the field; ArgumentError when `path`
    is not a path (a str or pathlib.Path, not empty, without a NUL byte)."""
    check_path("load_case", "path", path, "case file")
    data = safe_read_yaml(path, CASE_LIMITS, what="case file")
    check_kind(data, str(path), CASE)
    data = apply_overrides(data, overrides, str(path))
    try:
        case = parse_case(data, str(path))
        check_claims(case)
    except CaseError as exc:
        raise relabel(exc, overrides) from None
    return case


def case_files(directory: str | Path) -> list[Path]:
    """The case files of a directory, sorted by name: every entry named *.yaml or *.yml that is
    not a folder, so that a dangling link or an unreadable file is reported, not skipped."""
    directory = Path(directory)
    if not directory.is_dir():
        raise CaseError(str(directory), None, "no such directory")
    try:
        entries = list(directory.iterdir())
    except OSError as exc:
        raise CaseError(str(directory), None, f"cannot be listed: {exc.strerror or exc}") from None
    return sorted(p for p in entries if p.suffix in (".yaml", ".yml") and not p.is_dir())


def check_unique_names(cases: list[Case]) -> list[CaseError]:
    """A CaseError for each case whose name an earlier one already has (names are test ids and file names)."""
    first: dict[str, Case] = {}
    errors = []
    for case in cases:
        if case.name in first:
            errors.append(CaseError(case.source, "name", f"{case.name!r} is also the name of {first[case.name].source}"))
        else:
            first[case.name] = case
    return errors
