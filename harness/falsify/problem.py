"""Falsification files: the scenario space, the requirement, the optimizer and its budget.

A falsification names a base case (relative to the file), an optional path family, fixed
parameters, the searched box (dotted parameter -> [low, high]), one requirement, the
optimizer, the budget of simulations, the seed and the level. The JSON Schema
`schema/falsify.schema.json` checks the file; every problem is a CaseError naming the file and
the field (exit 2 in the CLI).

The requirement is one of: a key of the base case's `expect.stl`; a criterion the base case
expects (`goal_reached`, `max_deviation`, `max_path_distance`, `time_to_goal`, `waypoints`: its
margin is the robustness); an inline formula (named `requirement`); or `{key: formula}`. Its robustness is the quantity the
search minimises; negative is a counterexample.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from harness.cases.kinds import FALSIFICATION, check_kind
from harness.cases.loader import read_yaml, validate
from harness.cases.space import family_key_problem, read_base
from harness.errors import CaseError
from harness.requirements.stl import CRITERION_PREFIX, FormulaError, check_formula

SCHEMA_RESOURCE = "schema/falsify.schema.json"
#: Criteria of a base case a requirement may name, and the `expect` key that sets each.
CRITERION_FIELDS = {
    "goal_reached": "goal_reached",
    "max_deviation": "max_deviation",
    "max_path_distance": "max_path_distance",
    "time_to_goal": "time_to_goal_max",
    "waypoints": "waypoints",
}
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def load_schema() -> dict:
    """The published JSON Schema of a falsification file."""
    return json.loads(resources.files("harness.falsify").joinpath(SCHEMA_RESOURCE).read_text())


@dataclass(frozen=True)
class Requirement:
    """What is falsified: the criterion's name in a run, and the `expect` mapping that makes it."""

    key: str
    criterion: str  # the name of the criterion in a run's criteria (stl.KEY, or goal_reached ...)
    expect: Mapping[str, Any]
    formula: str | None  # None for a criterion of the base case

    def as_dict(self) -> dict[str, Any]:
        return {"key": self.key, "criterion": self.criterion, "formula": self.formula, "expect": dict(self.expect)}


@dataclass(frozen=True)
class Problem:
    name: str
    source: str
    base: Mapping[str, Any]
    base_file: str
    space: tuple[tuple[str, float, float], ...]  # (dotted name, low, high)
    requirement: Requirement
    optimizer: str
    budget: int
    seed: int
    fidelity: str
    controller: str = "python"
    path: Mapping[str, Mapping[str, Any]] | None = None
    fixed: Mapping[str, Any] | None = None
    sigma0: float = 0.3
    description: str = ""

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _, _ in self.space)

    def params(self, u) -> dict[str, float]:
        """The scenario parameters at point `u` of the unit box (fixed ones included)."""
        out = dict(self.fixed or {})
        for (name, low, high), x in zip(self.space, u):
            out[name] = float(low + float(x) * (high - low))
        return out


def _requirement(raw: Any, base: Mapping[str, Any], source: str, period: float) -> Requirement:
    base_stl = (base.get("expect") or {}).get("stl") or {}
    if isinstance(raw, Mapping):
        ((key, formula),) = raw.items()
    elif _IDENTIFIER.match(raw) and raw in base_stl:
        key, formula = raw, base_stl[raw]
    elif raw in CRITERION_FIELDS:
        field = CRITERION_FIELDS[raw]
        if field not in (base.get("expect") or {}):
            raise CaseError(source, "requirement", f"the base case does not expect {field}")
        return Requirement(raw, raw, {field: base["expect"][field]}, None)
    elif _IDENTIFIER.match(raw):
        known = list(base_stl) + list(CRITERION_FIELDS)
        raise CaseError(
            source,
            "requirement",
            f"{raw!r} is neither a requirement of the base case's expect.stl nor a criterion; expected one of: "
            f"{', '.join(known)} (or an inline formula)",
        )
    else:
        key, formula = "requirement", raw
    try:
        check_formula(formula, period)
    except FormulaError as exc:
        raise CaseError(source, "requirement", str(exc)) from None
    return Requirement(key, CRITERION_PREFIX + key, {"stl": {key: formula}}, formula)


def parse_problem(data: Any, source: str, base_dir: Path) -> Problem:
    """A validated Problem from parsed YAML `data`; CaseError naming `source` and the field."""
    if not isinstance(data, dict):
        raise CaseError(source, None, f"must hold a mapping of keys, got {type(data).__name__}")
    validate(data, load_schema(), source, one_of={"requirement": "must be a formula, a key or {key: formula}"})
    space = []
    for name, (low, high) in data["space"].items():
        if not low < high:
            raise CaseError(
                source, f"space.{name}", f"needs low < high, got [{low!r}, {high!r}] (a single value goes under fixed)"
            )
        problem = family_key_problem(name)
        if problem:
            raise CaseError(source, f"space.{name}", problem)
        space.append((name, float(low), float(high)))
    base_name = data["base"]
    if isinstance(base_name, str):
        if not base_name.strip():
            raise CaseError(source, "base", "is empty: name the base case file, relative to this file")
        if (Path(base_dir) / base_name).is_dir():
            raise CaseError(source, "base", f"{base_name!r} is a folder: name the base case file, relative to this file")
    base_file = str(Path(base_dir) / data["base"])
    base = read_base(data["base"], base_dir)
    period = float((base.get("controller") or {}).get("period", 0.01))
    fixed = dict(data.get("fixed") or {})
    if "controller.period" in fixed:
        period = float(fixed["controller.period"])
    return Problem(
        name=data["name"],
        description=data.get("description", ""),
        source=source,
        base=base,
        base_file=base_file,
        space=tuple(space),
        requirement=_requirement(data["requirement"], base, source, period),
        optimizer=data["optimizer"],
        budget=int(data["budget"]),
        seed=int(data["seed"]),
        fidelity=data["fidelity"],
        controller=data.get("controller", "python"),
        path=data.get("path"),
        fixed=fixed,
        sigma0=float(data.get("sigma0", 0.3)),
    )


def load_problem(path: str | Path) -> Problem:
    """Read and validate a falsification file."""
    path = Path(path)
    data = read_yaml(path)
    check_kind(data, str(path), FALSIFICATION)
    return parse_problem(data, str(path), path.parent)
