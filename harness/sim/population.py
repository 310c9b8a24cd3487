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

    def as_dict(self) -> dict[str, Any]:
        return {
            "sample": self.robot.index,
            "seed": self.robot.seed,
            "params": dict(self.robot.params),
            "plant": dict(self.robot.plant),
            **self.result.member_dict(),
            "stopped": self.result.metrics.stop_reason,
        }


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
