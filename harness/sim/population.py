"""A population of robots: a case judged over the robots its `plant.uncertain` draws.

On the stochastic level (mujoco-field) a case with `plant.uncertain` and `plant.samples: N`
runs N robots (`harness.cases.uncertainty.robots`: a scrambled Sobol' design, robot i with
the noise seed i), each as the case with that robot's own `plant:` mapping, and is judged
over them: a criterion holds when it holds on at least ceil(sample_fraction x N) robots
(`metrics.population_criteria`, as for a population of seeds); each reports the share of the
robots it holds on and its worst robot (the least margin: its parameters, seed and margin).
The run loop (`runner.run_case`) calls this module; nothing here runs a simulation.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from harness.cases.levels import is_stochastic
from harness.cases.loader import Case
from harness.cases.uncertainty import Robot, robots, uncertainty_of
from harness.core.metrics import Criterion, population_criteria


@dataclass(frozen=True)
class Sample:
    """One robot of a population and its run (a runner.RunResult)."""

    robot: Robot
    result: Any

    @property
    def index(self) -> int:
        return self.robot.index

    @property
    def seed(self) -> int:
        return self.robot.seed

    @property
    def params(self) -> Mapping[str, Any]:
        """The robot's drawn parameters (`plant.uncertain`'s names)."""
        return self.robot.params

    @property
    def passed(self) -> bool:
        return self.result.passed

    @property
    def criteria(self) -> tuple[Criterion, ...]:
        """The robot's own criteria (its run judged alone)."""
        return self.result.criteria

    def __repr__(self) -> str:
        return f"Sample(robot {self.robot.index}, seed {self.robot.seed}, {'pass' if self.passed else 'FAIL'})"

    def as_dict(self) -> dict[str, Any]:
        return {
            "sample": self.robot.index,
            "seed": self.robot.seed,
            "params": dict(self.robot.params),
            "plant": dict(self.robot.plant),
            **self.result.member_dict(),
            "stopped": self.result.metrics.stop_reason,
        }


@dataclass(frozen=True, eq=False)
class Member:
    """One member of a population, as the tables name it: `label` ('robot 7' or 'seed 3'), `tag`
    (the JSON keys that name it: `sample` and `seed`, or `seed`) and its run (a runner.RunResult)."""

    label: str
    tag: Mapping[str, int]
    result: Any


def members(result) -> list[Member]:
    """The members of a population run (its robots, or its seeds), in order; [] for one run."""
    if result.samples:
        return [
            Member(f"robot {s.robot.index}", {"sample": s.robot.index, "seed": s.robot.seed}, s.result) for s in result.samples
        ]
    return [Member(f"seed {seed}", {"seed": seed}, run) for seed, run in result.population]


def members_text(result) -> str:
    """'7 of 8 robots' (or '2 of 2 seeds'): how many members of a population pass every
    criterion; '' for a single run."""
    group = members(result)
    if not group:
        return ""
    kind = "robots" if result.samples else "seeds"
    return f"{sum(m.result.passed for m in group)} of {len(group)} {kind}"


def worst_member(result, name: str) -> tuple[Member, Criterion] | None:
    """The member of least margin on criterion `name` (the first on a tie) and its criterion; None
    for a single run. A population's row names this one member for its worst robot (or seed),
    that member's margin and its worst moment."""
    best = None
    for m in members(result):
        c = next((x for x in m.result.criteria if x.name == name), None)
        if c is not None and (best is None or c.margin < best[1].margin):
            best = (m, c)
    return best


#: At most this many members of a population are drawn beside the first one in a report.
SHOWN_MEMBERS = 4


def shown_members(result, cap: int = SHOWN_MEMBERS) -> list[Member]:
    """The members a report draws beside the first: the worst member of each criterion that fails
    on some member, then the other failing members, in order, at most `cap` (the first member,
    always drawn, is not among them)."""
    group = members(result)
    if not group:
        return []
    chosen: dict[str, Member] = {}  # by label (a run is not compared by value)
    for c in result.criteria:
        w = worst_member(result, c.name)
        if w is not None and not w[1].passed:
            chosen.setdefault(w[0].label, w[0])
    for m in group:
        if not m.result.passed:
            chosen.setdefault(m.label, m)
    return [m for m in chosen.values() if m.label != group[0].label][:cap]


def robots_of(case: Case, fidelity: str) -> tuple[Robot, ...]:
    """The robots `case` is judged over on `fidelity`: those of `plant.uncertain` on the
    stochastic level, none elsewhere (one run, with the fixed values)."""
    if not is_stochastic(fidelity) or "uncertain" not in case.plant:
        return ()
    return robots(case.plant)


def robot_case(case: Case, robot: Robot) -> Case:
    """`case` as the run of one robot: its own `plant:` mapping (no population keys)."""
    return dataclasses.replace(case, plant=dict(robot.plant))


def population_of(case: Case, fidelity: str, samples: Sequence[Sample]) -> list[Criterion]:
    """The criteria of the case over its robots' runs (`expect.sample_fraction`, default all).

    As `metrics.population_criteria` judges them; what a criterion shows is summarised for a
    table of many robots: numbers as their range over the robots."""
    fraction = case.expectation_for(fidelity).sample_fraction or 1.0
    per_robot = [s.result.criteria for s in samples]
    out = []
    for j, c in enumerate(population_criteria(per_robot, fraction)):
        actuals = [run[j].actual for run in per_robot]
        numbers = [a for a in actuals if isinstance(a, (int, float)) and not isinstance(a, bool)]
        actual = c.actual
        if len(numbers) == len(actuals) and len(set(numbers)) > 1:
            actual = f"{min(numbers):.6g} to {max(numbers):.6g}"
        out.append(dataclasses.replace(c, actual=actual))
    return out


def worst(samples: Sequence[Sample]) -> dict[str, tuple[Sample, Criterion]]:
    """criterion name -> (the robot of least margin, its criterion); the first such robot on a tie."""
    out: dict[str, tuple[Sample, Criterion]] = {}
    for sample in samples:
        for c in sample.result.criteria:
            if c.name not in out or c.margin < out[c.name][1].margin:
                out[c.name] = (sample, c)
    return out


def criteria_dicts(criteria: Sequence[Criterion], samples: Sequence[Sample]) -> list[dict[str, Any]]:
    """The JSON form of a run's criteria; over robots, each with its `worst_robot` (sample,
    seed, params, margin)."""
    out = [c.as_dict() for c in criteria]
    if samples:
        worst_of = worst(samples)
        for c in out:
            sample, criterion = worst_of[c["name"]]
            c["worst_robot"] = {
                "sample": sample.robot.index,
                "seed": sample.robot.seed,
                "params": dict(sample.robot.params),
                "margin": criterion.margin,
                "actual": criterion.actual,
            }
    return out


def uncertainty_dict(case: Case, samples: Sequence[Sample]) -> Mapping[str, Any] | None:
    """The design a population's robots were drawn from (None: no population)."""
    if not samples:
        return None
    return uncertainty_of(case.plant).as_dict()
