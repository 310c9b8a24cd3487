"""Falsification files: the scenario space, the requirement, the optimizer and its budget.

A falsification names a base case (relative to the file), an optional path family, fixed
parameters, the searched box (dotted parameter -> [low, high], or a list of names, each an
equal share of the axis: `plant.smoother: [none, kobuki_core, turtlebot]`), one requirement,
the optimizer, the budget of simulations, the seed and the level. A box over `plant.*`
searches the robots: a base case judged over a population (`plant.uncertain`) is searched
one robot at a time (its population keys dropped, `cases.uncertainty.robot_data`; with
`plant.seeds_per_robot: K` each candidate on the seeds 0 .. K - 1, `noise_seeds`), and a
drawn latency is rounded to whole physics steps as a population's is. The JSON Schema
`schema/falsify.schema.json` checks the file; every problem is a CaseError naming the file and
the field (exit 2 in the CLI).

The requirement is one of: a key of the base case's `expect.stl`; a criterion the base case
expects (`goal_reached`, `max_deviation`, `max_path_distance`, `time_to_goal`, `waypoints`, or
`direction[k]`, segment k's direction: its margin is the robustness); an inline formula (named
`requirement`); or `{key: formula}`. Its robustness is the quantity the search minimises;
negative is a counterexample.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from harness.backends import check_controller_name
from harness.cases.kinds import FALSIFICATION, check_kind
from harness.cases.levels import without_effect
from harness.cases.loader import own_controller, read_yaml, validate
from harness.cases.overrides import Override, check_not_varied
from harness.cases.space import MAX_MAGNITUDE, family_key_problem, overridden_base, read_base
from harness.cases.uncertainty import NUMBER_KEYS, robot_data, robot_value
from harness.errors import CaseError, HarnessError, check_path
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
_DIRECTION = re.compile(r"^direction\[(\d+)\]$")


def load_schema() -> dict:
    """The published JSON Schema of a falsification file."""
    return json.loads(resources.files("harness.falsify").joinpath(SCHEMA_RESOURCE).read_text())


def param_text(value: Any, digits: int = 4) -> str:
    """A searched parameter's value in text: a number to `digits` significant digits, a
    categorical one (a smoother's name) as it is."""
    return f"{value:.{digits}g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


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
    #: A categorical axis's names (its `space` entry is (name, 0, 1): each name an equal share).
    choices: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _, _ in self.space)

    def params(self, u) -> dict[str, Any]:
        """The scenario parameters at point `u` of the unit box (fixed ones included); a plant
        parameter as a population draws it (`cases.uncertainty.robot_value`)."""
        out = dict(self.fixed or {})
        for (name, low, high), x in zip(self.space, u):
            if name in self.choices:
                values = self.choices[name]
                out[name] = values[min(int(float(x) * len(values)), len(values) - 1)]
                continue
            value = float(low + float(x) * (high - low))
            head, _, key = name.partition(".")
            out[name] = robot_value(key, value) if head == "plant" and key in NUMBER_KEYS else value
        return out

    def space_text(self) -> str:
        """The box, as the file gives it: `name in [low, high]`, `name in {a, b}`."""
        return ", ".join(
            f"{n} in {{{', '.join(self.choices[n])}}}" if n in self.choices else f"{n} in [{lo:g}, {hi:g}]"
            for n, lo, hi in self.space
        )

    def fingerprint(self) -> str:
        """A hash of everything that decides a search's evaluations (a journal's are reused only under it)."""
        spec = [self.base, self.space, dict(self.choices), self.requirement.as_dict(), self.fidelity, self.controller]
        spec += [self.path, self.fixed, self.sigma0]
        return hashlib.sha256(json.dumps(spec, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _requirement(raw: Any, base: Mapping[str, Any], source: str, period: float) -> Requirement:
    base_stl = (base.get("expect") or {}).get("stl") or {}
    if isinstance(raw, Mapping):
        ((key, formula),) = raw.items()
    elif _IDENTIFIER.match(raw) and raw in base_stl:
        key, formula = raw, base_stl[raw]
    elif isinstance(raw, str) and (match := _DIRECTION.match(raw)):
        wanted = (base.get("expect") or {}).get("directions")
        k = int(match.group(1))
        if not wanted or k >= len(wanted) or wanted[k] == "any":
            raise CaseError(source, "requirement", f"the base case expects no direction of segment {k}")
        return Requirement(raw, raw, {"directions": ["any"] * k + [wanted[k]] + ["any"] * (len(wanted) - k - 1)}, None)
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


def parse_problem(data: Any, source: str, base_dir: Path, overrides: Sequence[Override] = ()) -> Problem:
    """A validated Problem from parsed YAML `data`; CaseError naming `source` and the field.
    `overrides` (`--set`) change its base case, never a key its space or fixed values set."""
    if not isinstance(data, dict):
        raise CaseError(source, None, f"must hold a mapping of keys, got {type(data).__name__}")
    validate(data, load_schema(), source, one_of={"requirement": "must be a formula, a key or {key: formula}"})
    space, choices = [], {}
    for name, bounds in data["space"].items():
        problem = family_key_problem(name)
        if problem:
            raise CaseError(source, f"space.{name}", problem)
        names = [v for v in bounds if isinstance(v, str)]
        if names and len(names) < len(bounds) or not names and len(bounds) != 2:
            raise CaseError(source, f"space.{name}", f"must be [low, high] or a list of names, got {bounds!r}")
        if names:
            if len(names) < 2 or len(set(names)) < len(names):
                raise CaseError(source, f"space.{name}", f"needs two or more different names, got {bounds!r} (one: fixed)")
            choices[name] = tuple(names)
            space.append((name, 0.0, 1.0))
            continue
        low, high = bounds
        for i, v in enumerate(bounds):
            if not abs(v) <= MAX_MAGNITUDE:  # beyond it a drawn point (a latency in physics steps) overflows
                raise CaseError(source, f"space.{name}[{i}]", f"{v!r} is beyond +-{MAX_MAGNITUDE:g}, the most every output holds")
        if not low < high:
            raise CaseError(
                source, f"space.{name}", f"needs low < high, got [{low!r}, {high!r}] (a single value goes under fixed)"
            )
        space.append((name, float(low), float(high)))
    base_name = data["base"]
    if isinstance(base_name, str):
        if not base_name.strip():
            raise CaseError(source, "base", "is empty: name the base case file, relative to this file")
        if (Path(base_dir) / base_name).is_dir():
            raise CaseError(source, "base", f"{base_name!r} is a folder: name the base case file, relative to this file")
    if "controller" in data:
        try:
            check_controller_name(data["controller"])
        except HarnessError as exc:
            raise CaseError(source, "controller", str(exc)) from None
    base_file = str(Path(base_dir) / data["base"])
    check_not_varied(overrides, [*data["space"], *(data.get("fixed") or {})], source)
    # one robot per scenario: a population's keys dropped
    raw = overridden_base(read_base(data["base"], base_dir, referrer=source), overrides, f"{source}: base")
    base = robot_data(raw)
    seeds = noise_seeds(raw, [*data["space"], *(data.get("fixed") or {})])
    if seeds:
        base["plant"] = {**base.get("plant", {}), "seeds": seeds}
    period = float((base.get("controller") or {}).get("period", 0.01))
    fixed = dict(data.get("fixed") or {})
    for name, _, _ in space:
        if name in fixed:
            raise CaseError(source, f"fixed.{name}", f"is also searched (space.{name}); give it in one of them")
        if line := without_effect(name, (data["fidelity"],)):
            raise CaseError(
                source,
                f"space.{name}",
                f"{line.removeprefix(name + ' ')}: the search would vary nothing; "
                "search it on a level that models it, or remove it",
            )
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
        controller=data.get("controller") or own_controller(base.get("controller") if isinstance(base, dict) else None),
        path=data.get("path"),
        fixed=fixed,
        sigma0=float(data.get("sigma0", 0.3)),
        choices=choices,
    )


def noise_seeds(base: Mapping[str, Any], named: Sequence[str]) -> list[int]:
    """The seeds every candidate robot runs on: 0 .. K - 1 for a base with `plant.seeds_per_robot: K`
    (common random numbers, as a sensitivity design's points: the candidates differ only in what
    is not known, and a requirement's robustness is the least over the seeds, a counterexample a
    robot and a seed); none for K = 1 or where the search or `fixed` names a seed itself."""
    plant = base.get("plant") if isinstance(base.get("plant"), Mapping) else {}
    k = plant.get("seeds_per_robot", 1)
    if not isinstance(k, int) or k <= 1 or any(n in ("plant.seed", "plant.seeds") for n in named):
        return []
    return list(range(k))


def load_problem(path: str | Path, overrides: Sequence[Override] = ()) -> Problem:
    """Read and validate a falsification file (`harness.load_falsification`; `overrides`: `--set`
    settings of its base case): CaseError (a ValueError) naming the file and the field;
    ArgumentError when `path` is not a path."""
    path = Path(check_path("load_falsification", "path", path, "falsification file"))
    data = read_yaml(path)
    check_kind(data, str(path), FALSIFICATION)
    return parse_problem(data, str(path), path.parent, overrides)
