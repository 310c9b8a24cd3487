"""A population of robots: a case judged over the robots its `plant.uncertain` draws.

On the stochastic level (mujoco-field) a case with `plant.uncertain` and `plant.samples: N`
runs N robots (`harness.cases.uncertainty.robots`: a scrambled Sobol' design, robot i with
the noise seed i), each as the case with that robot's own `plant:` mapping, and is judged
over them: a criterion holds when it holds on at least ceil(sample_fraction x N) robots
(`metrics.population_criteria`, as for a population of seeds); each reports the share of the
robots it holds on and its worst robot (the least margin: its parameters, seed and margin).

Robots x seeds (`plant.seeds_per_robot: K`): what is not known (the robot) apart from what
varies run to run (the noise). Each robot runs on its K seeds (`cases.uncertainty.seed_of`)
as a population of seeds: a criterion holds on a robot when it holds on at least
ceil(seed_fraction x K) of its seeds (`expect.seed_fraction`, default all), and its share of
the seeds is that robot's criterion's `fraction`. The population's result is stated over both
(`nested`): the robots on which the rule holds, of N, and the runs on which the criterion holds,
of N x K, each share with its Clopper-Pearson interval (exact, 95 %: `INTERVAL`), which with
K = 1 is the robots' alone. `expect.robot_fraction` adds a criterion of its own, `all_criteria`:
the robots passing every criterion at once, beside the per-criterion counts of
`expect.sample_fraction`.
The run loop (`runner.run_case`) calls this module; nothing here runs a simulation.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from harness.cases.levels import is_stochastic
from harness.cases.loader import Case
from harness.cases.uncertainty import Robot, robots, uncertainty_of
from harness.core.metrics import Criterion, population_criteria

#: The confidence of the intervals a population states (Clopper-Pearson: exact, conservative).
INTERVAL = 0.95
#: The statistics the intervals are, as the tables and the JSON name them.
STATISTICS = f"Clopper-Pearson {round(100 * INTERVAL)} %"
#: The criterion `expect.robot_fraction` adds: the robots passing every criterion at once.
ALL_CRITERIA = "all_criteria"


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
            "seeds": list(self.robot.seeds) or [self.robot.seed],
            "params": dict(self.robot.params),
            "plant": dict(self.robot.plant),
            **self.result.member_dict(),
            "stopped": self.result.metrics.stop_reason,
            # on several seeds: each seed's own verdict, directions and criteria' verdicts
            "seed_runs": [
                {
                    "seed": seed,
                    "passed": run.passed,
                    "directions": [seg.direction for seg in run.metrics.segments],
                    "criteria": {c.name: c.passed for c in run.criteria},
                }
                for seed, run in self.result.population
            ],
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
    table of many robots: numbers as their range over the robots (over every run of them)."""
    expectation = case.expectation_for(fidelity)
    fraction = expectation.sample_fraction or 1.0
    per_robot = [s.result.criteria for s in samples]
    out = []
    for j, c in enumerate(population_criteria(per_robot, fraction)):
        actuals = [a for sample in samples for a in run_actuals(sample, j)]
        numbers = [a for a in actuals if isinstance(a, (int, float)) and not isinstance(a, bool)]
        actual = c.actual
        if len(numbers) == len(actuals) and len(set(numbers)) > 1:
            actual = f"{min(numbers):.6g} to {max(numbers):.6g}"
        out.append(dataclasses.replace(c, actual=actual))
    if expectation.robot_fraction is not None:
        out.append(all_criteria(samples, expectation.robot_fraction))
    return out


def least_share(sample: Sample) -> str:
    """'1/2 (direction[1])': the criterion a robot holds on the fewest of its seeds, and that share
    (as the robot re-run alone over its seeds gives it); '2/2 (every criterion)' when all hold on all."""
    k = len(sample.robot.seeds) or 1
    least = min(sample.result.criteria, key=lambda c: c.fraction if c.fraction is not None else float(c.passed))
    held = round((least.fraction if least.fraction is not None else float(least.passed)) * k)
    return f"{held}/{k} ({least.name if held < k else 'every criterion'})"


def run_actuals(sample: Sample, j: int) -> list[Any]:
    """What criterion j showed on each run of a robot: on each of its seeds, or its one run."""
    seeds = sample.result.population
    return [run.criteria[j].actual for _, run in seeds] if seeds else [sample.result.criteria[j].actual]


def all_criteria(samples: Sequence[Sample], fraction: float) -> Criterion:
    """`expect.robot_fraction`'s criterion: at least ceil(fraction x N) of the N robots pass every
    criterion at once. Its margin is a share of the robots, (passing - needed + 1/2) / N: its
    sign is the verdict, and one robot more or less moves it by 1/N."""
    n = len(samples)
    need = max(1, math.ceil(fraction * n - 1e-9))
    passing = sum(s.passed for s in samples)
    return Criterion(
        ALL_CRITERIA,
        f"every criterion on >= {need} of {n} robots",
        f"{passing} of {n} robots",
        passing >= need,
        (passing - need + 0.5) / n,
        fraction=passing / n,
    )


def interval(k: int, n: int) -> tuple[float, float]:
    """The Clopper-Pearson interval (INTERVAL) of a share k of n."""
    from scipy.stats import binomtest  # heavy: only a population states intervals

    ci = binomtest(k, n).proportion_ci(confidence_level=INTERVAL, method="exact")
    return float(ci.low), float(ci.high)


def seeds_per_robot(samples: Sequence[Sample]) -> int:
    """K: the seeds each robot of a population runs on (1: one each)."""
    return len(samples[0].robot.seeds) if samples and samples[0].robot.seeds else 1


def seed_rule(case: Case, fidelity: str, k: int) -> tuple[int, str]:
    """The least number of its k seeds a criterion must hold on for it to hold on a robot, and the
    rule in words ('holds on >= 2 of 4 seeds (expect.seed_fraction 0.5)')."""
    fraction = case.expectation_for(fidelity).seed_fraction
    need = max(1, math.ceil((fraction or 1.0) * k - 1e-9))
    said = f" (expect.seed_fraction {fraction:g})" if fraction is not None else ""
    return need, f"holds on >= {need} of {k} seeds{said}" if k > 1 else "holds on its seed"


def nested(case: Case, fidelity: str, samples: Sequence[Sample], name: str) -> dict[str, Any] | None:
    """Criterion `name` over robots x seeds: the robots on which it holds by the seed rule
    (`seed_rule`), of N, and the runs on which it holds, of N x K, each share with its interval;
    each robot's share of its seeds. None for a criterion the robots do not have (`all_criteria`)."""
    k = seeds_per_robot(samples)
    column = [next((c for c in s.result.criteria if c.name == name), None) for s in samples]
    if not samples or any(c is None for c in column):
        return None
    shares = [c.fraction if c.fraction is not None else float(c.passed) for c in column]
    held = [round(share * k) for share in shares]
    robots_holding = sum(c.passed for c in column)
    need, rule = seed_rule(case, fidelity, k)
    n = len(samples)
    return {
        "seeds_per_robot": k,
        "rule": rule,
        "seeds_needed": need,
        "robots": n,
        "robots_holding": robots_holding,
        "robots_share": robots_holding / n,
        "robots_interval": list(interval(robots_holding, n)),
        "runs": n * k,
        "runs_holding": sum(held),
        "runs_share": sum(held) / (n * k),
        "runs_interval": list(interval(sum(held), n * k)),
        "robot_shares": shares,
        "statistics": STATISTICS,
    }


def share_text(k: int, n: int, low: float, high: float, what: str) -> str:
    """'7/8 robots (88 %; 47-100 %)': a count, its share and its interval."""
    return f"{k}/{n} {what} ({100 * k / n:.0f} %; {100 * low:.0f}-{100 * high:.0f} %)"


def held_text(info: Mapping[str, Any] | None) -> str:
    """A criterion's count over robots (and runs, with several seeds per robot), each with its
    interval: '7/8 robots (88 %; 47-100 %); 27/32 runs (84 %; 67-95 %)'; '' for None."""
    if not info:
        return ""
    text = share_text(info["robots_holding"], info["robots"], *info["robots_interval"], "robots")
    if info["seeds_per_robot"] > 1:
        text += "; " + share_text(info["runs_holding"], info["runs"], *info["runs_interval"], "runs")
    return text


def nested_text(info: Mapping[str, Any] | None) -> str:
    """`nested`'s statement in words: 'holds on >= 2 of 4 seeds on 7/8 robots (88 %; 47-100 %);
    27/32 runs (84 %; 67-95 %)'; '' for None."""
    if not info:
        return ""
    return f"{info['rule']} on {held_text(info)}"


def rule_text(result) -> str:
    """The rule and the statistics of a population of robots' counts, for a table's caption; ''
    for any other run."""
    samples = result.samples
    if not samples:
        return ""
    k, n = seeds_per_robot(samples), len(samples)
    need, rule = seed_rule(result.case, result.fidelity, k)
    seeds = f"each robot i of {n} on the {k} seeds i + j x {n}; a criterion holds on a robot when it {rule}; " if k > 1 else ""
    passing = sum(s.passed for s in samples)
    every = share_text(passing, n, *interval(passing, n), "robots")
    return f"{seeds}robots passing every criterion: {every}; intervals: {STATISTICS}"


def population_dict(case: Case, fidelity: str, samples: Sequence[Sample]) -> dict[str, Any] | None:
    """A population of robots in the JSON: its robots, seeds per robot and seed rule, and the robots
    passing every criterion at once (with their interval); None: no population of robots."""
    if not samples:
        return None
    k = seeds_per_robot(samples)
    n = len(samples)
    passing = sum(s.passed for s in samples)
    need, rule = seed_rule(case, fidelity, k)
    return {
        "robots": n,
        "seeds_per_robot": k,
        "runs": n * k,
        "seed_rule": f"robot i of {n} runs on the seeds i + j x {n}, j = 0 .. {k - 1}",
        "criterion_rule": f"a criterion holds on a robot when it {rule}",
        "passing_every_criterion": passing,
        "passing_share": passing / n,
        "passing_interval": list(interval(passing, n)),
        "statistics": STATISTICS,
    }


def reported_dict(
    case: Case,
    fidelity: str,
    samples: Sequence[Sample],
    judge_run: Callable[[Any, Any], tuple[Sequence[Criterion], Mapping[str, str]]],
) -> dict[str, Any] | None:
    """The case's own criteria that `fidelity` clears (`Case.reported_for`), judged on every run of
    every robot by `judge_run(run, expectation)` (its criteria, and why a criterion it could not
    judge was not): per criterion the robots on which it holds (by the seed rule) and their
    interval, and the robots on which all of them hold at once. Reported, never asserted: a share
    of the box the case does not claim. A criterion not judged on some run is left out of the
    counts, with the first reason (`not_judged`). None when the level clears none."""
    expectation = case.reported_for(fidelity)
    if expectation is None or not samples:
        return None
    k = seeds_per_robot(samples)
    need, rule = seed_rule(case, fidelity, k)
    names: dict[str, Any] = {}  # name -> expected, in the order judged
    not_judged: dict[str, str] = {}
    held_runs = []  # per robot: per criterion name, the runs on which it holds
    for s in samples:
        held: dict[str, int] = {}
        for run in [r for _, r in s.result.population] or [s.result]:
            criteria, errors = judge_run(run, expectation)
            for name, why in errors.items():
                not_judged.setdefault(name, why)
            for c in criteria:
                names.setdefault(c.name, c.expected)
                held[c.name] = held.get(c.name, 0) + bool(c.passed)
        held_runs.append(held)
    judged = [name for name in names if name not in not_judged]
    holds = [{name: held.get(name, 0) >= need for name in judged} for held in held_runs]
    n = len(samples)
    criteria = []
    for name in judged:
        count = sum(robot[name] for robot in holds)
        criteria.append(
            {
                "name": name,
                "expected": names[name],
                "robots_holding": count,
                "robots": n,
                "share": count / n,
                "interval": list(interval(count, n)),
            }
        )
    every = [s.robot.index for s, robot in zip(samples, holds) if judged and all(robot.values())]
    return {
        "level": fidelity,
        "why": f"expect.per_fidelity.{fidelity} clears them",
        "criterion_rule": f"a criterion holds on a robot when it {rule}",
        "criteria": criteria,
        "not_judged": not_judged,
        "robots": n,
        "robots_holding_all": len(every),
        "share_all": len(every) / n,
        "interval_all": list(interval(len(every), n)),
        "holding_all": every,
        "statistics": STATISTICS,
    }


def reported_rows(info: Mapping[str, Any]) -> tuple[list[tuple[str, Any, str]], str]:
    """`reported_dict`'s table, for the terminal and the HTML report: (criterion, expected, the
    robots on which it holds) rows, those not judged last, and its caption."""
    rows = [
        (c["name"], c["expected"], share_text(c["robots_holding"], c["robots"], *c["interval"], "robots"))
        for c in info["criteria"]
    ]
    rows += [(name, "-", f"not judged: {why}") for name, why in info.get("not_judged", {}).items()]
    every = share_text(info["robots_holding_all"], info["robots"], *info["interval_all"], "robots")
    return rows, f"all of them at once: {every}; {info['criterion_rule']}; intervals: {info['statistics']}"


def seeds_text(seeds: Sequence[int]) -> str:
    """'seeds 0-7' (a run of seeds) or 'seeds 3, 11' (one robot's)."""
    seeds = list(seeds)
    if seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"seeds {seeds[0]}-{seeds[-1]}"
    return "seeds " + ", ".join(map(str, seeds))


def worst(samples: Sequence[Sample]) -> dict[str, tuple[Sample, Criterion]]:
    """criterion name -> (the robot of least margin, its criterion); the first such robot on a tie."""
    out: dict[str, tuple[Sample, Criterion]] = {}
    for sample in samples:
        for c in sample.result.criteria:
            if c.name not in out or c.margin < out[c.name][1].margin:
                out[c.name] = (sample, c)
    return out


def criteria_dicts(
    criteria: Sequence[Criterion], samples: Sequence[Sample], case: Case | None = None, fidelity: str = ""
) -> list[dict[str, Any]]:
    """The JSON form of a run's criteria; over robots, each with its `worst_robot` (sample,
    seed, params, margin) and (given the case) its statement over robots x seeds (`nested`)."""
    out = [c.as_dict() for c in criteria]
    if samples:
        worst_of = worst(samples)
        for c in out:
            if case is not None:
                c["robots"] = nested(case, fidelity, samples, c["name"])
            if c["name"] not in worst_of:  # all_criteria: of the population, not of a robot
                continue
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
    return {**uncertainty_of(case.plant).as_dict(), "seeds_per_robot": seeds_per_robot(samples)}
