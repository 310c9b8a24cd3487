"""The YAML test-case library: loading, validation (JSON Schema) and the `Case` it yields.

Every problem is a `CaseError` naming the file and the field, e.g.
`test_cases/x.yaml: controller.k1: must be > 0, got -1`.
"""

from __future__ import annotations

import difflib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from harness.core import metrics
from harness.core.controller import KOBUKI_OMEGA_MAX, ControllerParams
from harness.core.geometry import Segment, build_segments
from harness.errors import CaseError
from harness.paths import data_path

DIRECTIONS = (*metrics.DIRECTIONS, "any")
#: A run records every control step; beyond this many it would take minutes and gigabytes.
MAX_CONTROL_STEPS = 1_000_000
SCHEMA_RESOURCE = "schema/case.schema.json"
#: The shipped case library (the package is installed in place: `pip install -e .`).
SHIPPED_CASES = data_path("test_cases")


def load_schema() -> dict:
    """The published JSON Schema of a case file."""
    return json.loads(resources.files("harness.cases").joinpath(SCHEMA_RESOURCE).read_text())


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

    def merged(self, override: Expectation) -> Expectation:
        """This expectation with the fields `override` sets replaced (STL formulas key by key)."""
        stl = self.stl
        if override.stl is not None:
            stl = tuple({**dict(self.stl or ()), **dict(override.stl)}.items())
        return Expectation(
            **{
                f.name: getattr(override, f.name) if getattr(override, f.name) is not None else getattr(self, f.name)
                for f in fields(Expectation)
                if f.name != "stl"
            },
            stl=stl,
        )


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

    @cached_property
    def segments(self) -> tuple[Segment, ...]:
        return build_segments(self.path)

    def expectation_for(self, fidelity: str) -> Expectation:
        override = self.expect_per_fidelity.get(fidelity)
        return self.expect if override is None else self.expect.merged(override)


def _field_name(path) -> str:
    parts: list[str] = []
    for p in path:
        if isinstance(p, int):
            parts.append(f"[{p}]")
        else:
            parts.append(("." if parts else "") + str(p))
    return "".join(parts) or "(top level)"


def _check_finite(node: Any, path: list) -> None:
    if isinstance(node, bool):
        return
    if isinstance(node, float) and not math.isfinite(node):
        raise ValueError(_field_name(path))
    if isinstance(node, dict):
        for key, value in node.items():
            _check_finite(value, path + [key])
    elif isinstance(node, list):
        for i, value in enumerate(node):
            _check_finite(value, path + [i])


def _schema_at(schema: dict, root: dict, path) -> dict:
    """The subschema that describes the object at `path` (following $ref), for key suggestions."""
    node = schema
    for p in path:
        while "$ref" in node:
            node = root["definitions"][node["$ref"].rsplit("/", 1)[-1]]
        if isinstance(p, int):
            node = node.get("items", {})
        else:
            node = node.get("properties", {}).get(p, {})
    while "$ref" in node:
        node = root["definitions"][node["$ref"].rsplit("/", 1)[-1]]
    return node


def _describe(error: jsonschema.ValidationError, schema: dict) -> tuple[str, str]:
    """(field, message) for a schema violation, in the words of this project."""
    path = list(error.absolute_path)
    where = _field_name(path)
    v = error.validator
    if v == "anyOf" and error.context:
        # One of several forms: the deepest problem of a form the value has, else the forms.
        depth = max(len(e.absolute_path) for e in error.context)
        fitting = [e for e in error.context if len(e.absolute_path) == depth and e.validator not in ("type", "const")]
        if fitting:
            return _describe(fitting[0], schema)
        wanted = error.schema.get("description", "another form")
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
        return where, f"must be of type {expected}, got {type(error.instance).__name__} {error.instance!r}"
    if v == "exclusiveMinimum":
        return where, f"must be > {error.validator_value}, got {error.instance!r}"
    if v == "minimum":
        return where, f"must be >= {error.validator_value}, got {error.instance!r}"
    if v == "minItems":
        return where, f"needs at least {error.validator_value} items, got {len(error.instance)}"
    if v == "maxItems":
        return where, f"needs at most {error.validator_value} items, got {len(error.instance)}"
    if v == "enum":
        return where, f"must be one of {', '.join(map(str, error.validator_value))}, got {error.instance!r}"
    if v == "uniqueItems":
        return where, f"has repeated items: {error.instance!r}"
    if v == "pattern":
        return where, f"must match {error.validator_value!r}, got {error.instance!r}"
    return where, error.message


def _first_error(errors) -> jsonschema.ValidationError:
    # Report the deepest problem of the earliest field: it is the one a person fixes first.
    return sorted(errors, key=lambda e: (list(map(str, e.absolute_path)), -len(e.absolute_path)))[0]


def parse_case(data: Any, source: str = "<memory>") -> Case:
    """A validated `Case` from the parsed YAML `data`; CaseError naming `source` and the field."""
    if not isinstance(data, dict):
        raise CaseError(source, None, f"must hold a mapping of keys, got {type(data).__name__}")
    for key in data:
        if not isinstance(key, str):
            raise CaseError(source, str(key), "keys must be strings")
    try:
        _check_finite(data, [])
    except ValueError as exc:
        raise CaseError(source, str(exc), "must be a finite number") from None
    schema = load_schema()
    validator = jsonschema.Draft7Validator(schema)
    errors = list(validator.iter_errors(data))
    if errors:
        field_name, message = _describe(_first_error(errors), schema)
        raise CaseError(source, field_name, message)

    path = tuple((float(p[0]), float(p[1])) for p in data["path"])
    for i in range(len(path) - 1):
        if path[i] == path[i + 1]:
            raise CaseError(source, f"path[{i + 1}]", f"repeats waypoint {i} {list(path[i])}: consecutive waypoints must differ")
    n_segments = len(path) - 1

    def expectation(raw: Mapping[str, Any], where: str) -> Expectation:
        directions = raw.get("directions")
        if directions is not None and len(directions) != n_segments:
            raise CaseError(
                source, f"{where}.directions", f"needs one entry per segment: {n_segments} expected, got {len(directions)}"
            )
        stl = raw.get("stl")
        if stl is not None:
            from harness.requirements.stl import FormulaError, check_formula

            for key, formula in stl.items():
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
        )

    raw_expect = data["expect"]
    expect = expectation(raw_expect, "expect")
    per_fidelity = {
        level: expectation(raw, f"expect.per_fidelity.{level}") for level, raw in raw_expect.get("per_fidelity", {}).items()
    }
    for level in per_fidelity:
        if level not in data["fidelity"]:
            raise CaseError(
                source, f"expect.per_fidelity.{level}", f"names a level the case does not run on ({', '.join(data['fidelity'])})"
            )

    ctrl = data["controller"]
    omega_max = ctrl.get("omega_max", KOBUKI_OMEGA_MAX)
    try:
        params = ControllerParams(
            k1=float(ctrl["k1"]),
            k2=float(ctrl["k2"]),
            speed=float(ctrl["speed"]),
            switch_radius=float(ctrl["switch_radius"]),
            period=float(ctrl.get("period", 0.01)),
            omega_max=None if omega_max is None else float(omega_max),
        )
    except ValueError as exc:
        raise CaseError(source, "controller", str(exc)) from None
    n_steps = float(data["duration"]) / params.period
    if n_steps > MAX_CONTROL_STEPS:
        raise CaseError(
            source,
            "duration",
            f"{data['duration']!r} s at a period of {params.period!r} s is {n_steps:.3g} control steps; "
            f"at most {MAX_CONTROL_STEPS:,}",
        )
    init = data["initial_state"]
    return Case(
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
    )


class _UniqueKeyLoader(yaml.SafeLoader):
    """A SafeLoader that refuses a key given twice in one mapping (PyYAML keeps the last silently)."""


def _construct_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(None, None, f"key {key!r} appears twice", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml(path: str | Path) -> Any:
    """The parsed YAML of a file (a key given twice is refused); CaseError naming the file."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CaseError(source, None, "no such file") from None
    except IsADirectoryError:
        raise CaseError(source, None, "is a directory, not a YAML file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CaseError(source, None, f"cannot be read: {exc}") from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else None
        problem = getattr(exc, "problem", None) or str(exc)
        raise CaseError(source, where, f"malformed YAML: {problem}") from None


def load_case(path: str | Path) -> Case:
    """Read and validate one case file."""
    return parse_case(read_yaml(path), str(Path(path)))


def case_files(directory: str | Path) -> list[Path]:
    """The case files of a directory, sorted by name."""
    directory = Path(directory)
    if not directory.is_dir():
        raise CaseError(str(directory), None, "no such directory")
    return sorted(p for p in directory.iterdir() if p.suffix in (".yaml", ".yml") and p.is_file())
