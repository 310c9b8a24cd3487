"""Campaign files: what to sweep, and the scenarios that makes.

A campaign names a base case (a file relative to the campaign file, or inline), an optional
path family, axes (dotted parameter -> values), a sampling (grid, random, Latin hypercube),
the levels and the controller back-end. The JSON Schema `schema/campaign.schema.json` checks
the file; every problem is a CaseError naming the file and the field (exit 2 in the CLI).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from harness._version import __version__
from harness.backends import check_controller_name
from harness.cases.kinds import CAMPAIGN, check_kind
from harness.cases.levels import uncertain_spec
from harness.cases.loader import own_controller, read_yaml, validate
from harness.cases.overrides import Override, check_not_varied
from harness.cases.space import (
    CONTROLLER_AXIS,
    MAX_MAGNITUDE,
    PATH_FAMILIES,
    Scenario,
    family_key_problem,
    make_scenario,
    overridden_base,
    read_base,
)
from harness.errors import CaseError, HarnessError, check_path

SCHEMA_RESOURCE = "schema/campaign.schema.json"
#: What a campaign's scenarios expect unless the file says otherwise: the goal (so that every
#: row has a criterion, a verdict and its margin).
DEFAULT_EXPECT: Mapping[str, Any] = {"goal_reached": True}
#: More runs than this (scenarios x levels) is a typo in a linspace count, not a campaign for one
#: machine: the table holds every row in memory (50,000 corner runs: 330 MB at most) and a
#: scenario is planned in about 1 ms, so this many take some minutes to plan and 1-2 GB.
MAX_RUNS = 200_000
#: The same bound on the scenarios alone (a campaign of one level).
MAX_SCENARIOS = MAX_RUNS
#: The largest magnitude of a number on an axis (cases.space.MAX_MAGNITUDE: what every output holds).
MAX_AXIS_MAGNITUDE = MAX_MAGNITUDE
#: The fields of a campaign whose change changes a row (the fingerprint hashes them); the rest
#: (`description`) can change between a sweep and its resume.
FINGERPRINTED = ("name", "base", "axes", "sample", "path", "fidelity", "expect")
#: The journal format (engine.py): a folder of another format is not resumed.
FOLDER_FORMAT = 2


def repeated_values(values) -> list[Any]:
    """The values of an axis's list that equal an earlier one, as a scenario sees them: numbers by
    value (0, 0.0 and -0.0 are one; true is not 1), anything else by its JSON."""

    def key(v: Any) -> tuple[str, Any]:
        if isinstance(v, bool):
            return ("bool", v)
        if isinstance(v, (int, float)):
            return ("number", float(v) if abs(v) <= MAX_MAGNITUDE else v)
        return ("other", json.dumps(v, sort_keys=True, default=repr))

    seen, out = set(), []
    for v in values:
        k = key(v)
        if k in seen:
            out.append(v)
        seen.add(k)
    return out


def load_schema() -> dict:
    """The published JSON Schema of a campaign file."""
    return json.loads(resources.files("harness.campaign").joinpath(SCHEMA_RESOURCE).read_text())


@dataclass(frozen=True)
class Axis:
    """One swept parameter: a list of values, or an interval [start, stop] with a grid count."""

    name: str
    values: tuple[Any, ...] | None = None
    linspace: tuple[float, float, int] | None = None

    def grid(self) -> list[Any]:
        """The axis's values on a grid."""
        if self.values is not None:
            return list(self.values)
        start, stop, count = self.linspace
        return [float(v) for v in np.linspace(start, stop, count)]

    def draw(self, u: np.ndarray) -> list[Any]:
        """Values for numbers u in [0, 1): uniform over the interval, or an index into the values."""
        if self.values is not None:
            return [self.values[min(int(x * len(self.values)), len(self.values) - 1)] for x in u]
        start, stop, _ = self.linspace
        return [float(start + x * (stop - start)) for x in u]


@dataclass(frozen=True)
class Campaign:
    name: str
    source: str
    base: Mapping[str, Any]
    base_dir: Path
    axes: tuple[Axis, ...]
    sample: Any = "grid"
    path: Mapping[str, Mapping[str, Any]] | None = None
    fidelity: tuple[str, ...] = ("kinematic",)
    controller: str = "python"
    expect: Mapping[str, Any] = field(default_factory=lambda: dict(DEFAULT_EXPECT))
    description: str = ""
    base_file: Path | None = None  # the base case's file (None: inline)

    @property
    def axis_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.axes)

    @property
    def n_scenarios(self) -> int:
        """How many scenarios `iter_points` gives."""
        return _n_scenarios(self.axes, self.sample)

    def iter_points(self) -> Iterator[dict[str, Any]]:
        """The parameters of every scenario, in order (index = scenario number), one at a time: a
        grid is never held whole; a sample holds its numbers (8 bytes per axis and scenario)."""
        names = self.axis_names
        if self.sample == "grid":
            for combo in itertools.product(*(a.grid() for a in self.axes)):
                yield dict(zip(names, combo))
            return
        kind = "random" if "random" in self.sample else "lhs"
        n = int(self.sample[kind])
        rng = np.random.default_rng(int(self.sample.get("seed", 0)))
        columns = []
        for _ in self.axes:
            if kind == "random":
                u = rng.random(n)
            else:  # one draw in each of n equal strata, strata shuffled per axis
                u = (rng.permutation(n) + rng.random(n)) / n
            columns.append(u)
        for k in range(n):
            yield {name: axis.draw(column[k : k + 1])[0] for name, axis, column in zip(names, self.axes, columns)}

    def points(self) -> list[dict[str, Any]]:
        """`iter_points` as a list."""
        return list(self.iter_points())

    def scenario(self, index: int, params: Mapping[str, Any], fidelity: tuple[str, ...] | None = None) -> Scenario:
        """Scenario `index` at `params` (an error value when the case loader refuses it)."""
        return make_scenario(
            self.base,
            params,
            path=self.path,
            name=f"{self.name}.{index}",
            expect=self.expect,
            fidelity=list(fidelity or self.fidelity),
            source=f"{self.source}[{index}]",
        )

    def decides_rows(self) -> dict[str, Any]:
        """Everything of the campaign that decides a row (`FINGERPRINTED`): its name, the base case
        as read, the axes and the sample, the path family, the levels and the expectation."""
        return {
            "name": self.name,
            "base": self.base,
            "axes": [[a.name, a.values, a.linspace] for a in self.axes],
            "sample": self.sample,
            "path": self.path,
            "fidelity": list(self.fidelity),
            "expect": self.expect,
        }

    def fingerprint(self) -> str:
        """A hash of `decides_rows`, the journal's format and the harness's version: a resumed
        sweep must have the same."""
        spec = {**self.decides_rows(), "format": FOLDER_FORMAT, "harness": __version__}
        return hashlib.sha256(json.dumps(spec, sort_keys=True, default=repr).encode()).hexdigest()[:16]


def check_size(n_scenarios: int, levels: tuple[str, ...], source: str, field: str | None) -> None:
    """CaseError when `n_scenarios` on `levels` is more than MAX_RUNS runs."""
    runs = n_scenarios * len(levels)
    if runs > MAX_RUNS:
        on = f" x {len(levels)} levels = {runs:,} runs" if len(levels) > 1 else ""
        raise CaseError(source, field, f"makes {n_scenarios:,} scenarios{on}; at most {MAX_RUNS:,} runs")


def _n_scenarios(axes: tuple[Axis, ...], sample: Any) -> int:
    if sample == "grid":
        return math.prod(len(a.grid()) if a.values is not None else a.linspace[2] for a in axes)
    return int(sample.get("random", sample.get("lhs", 0)))


def check_uncertain_axes(base: Any, names: list[str], source: str) -> None:
    """CaseError when an axis sweeps a plant key the base case leaves uncertain (`plant.uncertain`):
    every scenario would give it twice, fixed and uncertain (a falsification instead searches one
    robot at a time)."""
    plant = base.get("plant") if isinstance(base, Mapping) else None
    uncertain = uncertain_spec(plant) if isinstance(plant, Mapping) else None
    if not isinstance(uncertain, Mapping):
        return
    for name in names:
        head, _, key = name.partition(".")
        if head == "plant" and key in uncertain:
            raise CaseError(
                source,
                f"axes.{name}",
                f"the base case leaves plant.{key} uncertain (plant.uncertain.{key}); sweep it over a base that fixes "
                "it, or take it out of the base's plant.uncertain",
            )


def parse_campaign(data: Any, source: str, base_dir: Path, overrides: Sequence[Override] = ()) -> Campaign:
    """A validated Campaign from parsed YAML `data`; CaseError naming `source` and the field.
    `overrides` (`--set`) change its base case, never a key its axes sweep."""
    if not isinstance(data, dict):
        raise CaseError(source, None, f"must hold a mapping of keys, got {type(data).__name__}")
    validate(
        data,
        load_schema(),
        source,
        one_of={
            "sample": "must be grid, {random: N, seed: S} or {lhs: N, seed: S}",
            "axes": "must be {values: [...]} or {linspace: [start, stop, count]}",
        },
    )
    axes = []
    for name, spec in data["axes"].items():
        problem = family_key_problem(name)
        if problem:
            raise CaseError(source, f"axes.{name}", problem)
        head, _, rest = name.partition(".")
        family = rest.partition(".")[0]
        if head == "path" and family in PATH_FAMILIES and data.get("path") and family not in data["path"]:
            raise CaseError(source, f"axes.{name}", f"the campaign's path family is {next(iter(data['path']))}, not {family}")
        kind = "values" if "values" in spec else "linspace"
        if name == CONTROLLER_AXIS:
            check_controller_axis(spec, source)
        for i, value in enumerate(spec[kind] if kind == "values" else spec[kind][:2]):  # a linspace's count: the size's
            if isinstance(value, (int, float)) and not isinstance(value, bool) and not abs(value) <= MAX_AXIS_MAGNITUDE:
                raise CaseError(
                    source,
                    f"axes.{name}.{kind}[{i}]",
                    f"{value!r} is beyond +-{MAX_AXIS_MAGNITUDE:g}, the most every output holds",
                )
        if kind == "values":
            repeated = repeated_values(spec["values"])
            if repeated:
                raise CaseError(
                    source, f"axes.{name}.values", f"has repeated values: {', '.join(map(repr, repeated))} (each is one scenario)"
                )
            axes.append(Axis(name, values=tuple(spec["values"])))
        else:
            start, stop, count = spec["linspace"]
            axes.append(Axis(name, linspace=(float(start), float(stop), int(count))))
    if "controller" in data:
        try:
            check_controller_name(data["controller"])
        except HarnessError as exc:
            raise CaseError(source, "controller", str(exc)) from None
    sample = data.get("sample", "grid")
    levels = tuple(data.get("fidelity", ("kinematic",)))
    check_size(_n_scenarios(tuple(axes), sample), levels, source, "axes" if sample == "grid" else "sample")
    check_not_varied(overrides, [a.name for a in axes], source)
    base = overridden_base(read_base(data["base"], base_dir, referrer=source), overrides, f"{source}: base")
    check_uncertain_axes(base, [a.name for a in axes], source)
    return Campaign(
        name=data["name"],
        description=data.get("description", ""),
        source=source,
        base=base,
        base_dir=base_dir,
        axes=tuple(axes),
        sample=sample,
        path=data.get("path"),
        fidelity=levels,
        controller=data.get("controller") or own_controller(base.get("controller")),
        expect=data.get("expect", dict(DEFAULT_EXPECT)),
        base_file=Path(base_dir) / data["base"] if isinstance(data["base"], str) else None,
    )


def check_controller_axis(spec: Mapping[str, Any], source: str) -> None:
    """CaseError naming the field unless the axis of controllers lists controller names (`values`)."""
    if "values" not in spec:
        raise CaseError(source, f"axes.{CONTROLLER_AXIS}", "lists controller names under values (a linspace is of numbers)")
    for i, value in enumerate(spec["values"]):
        if not isinstance(value, str):
            raise CaseError(source, f"axes.{CONTROLLER_AXIS}.values[{i}]", f"must be a controller name, got {value!r}")
        try:
            check_controller_name(value)
        except HarnessError as exc:
            raise CaseError(source, f"axes.{CONTROLLER_AXIS}.values[{i}]", str(exc)) from None


def load_campaign(path: str | Path, overrides: Sequence[Override] = ()) -> Campaign:
    """Read and validate a campaign file (`overrides`: `--set` settings of its base case): CaseError
    (a ValueError) naming the file and the field; ArgumentError when `path` is not a path."""
    path = Path(check_path("load_campaign", "path", path, "campaign file"))
    data = read_yaml(path)
    check_kind(data, str(path), CAMPAIGN)
    return parse_campaign(data, str(path), path.parent, overrides)
