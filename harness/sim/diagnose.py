"""The worst moment of every criterion of a run, computed after it from its trajectory.

`worst_moments(result)` gives, per criterion name, where the run is worst for it: a metric
criterion's moment from `core.diagnosis`, an STL requirement's from `requirements.explain`
(its deciding comparison, time and failing stretches). Over a population (seeds or robots), the
moment is its worst member's (the least margin). `run_dict` is the run's
JSON (`RunResult.as_dict`) with a `worst` object in each criterion.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from harness.core.diagnosis import Worst, moment, worst_moment
from harness.core.signals import run_signals
from harness.requirements.explain import Explanation, explain
from harness.requirements.stl import CRITERION_PREFIX, FormulaError, UndefinedRobustness
from harness.sim import population

T = TypeVar("T")


def per_formula(result, compute: Callable[[str, dict, float], T]) -> dict[str, T]:
    """`compute(formula, signals, period)` for each STL requirement of `result` (a RunResult of
    one run) on its run's signals, by the requirement's key; a formula the monitor refuses is
    left out (its criterion was refused already: nothing to compute)."""
    formulas = dict(result.case.expectation_for(result.fidelity).stl or ())
    if not formulas:
        return {}
    signals = run_signals(result.case.segments, result.trajectory)
    out = {}
    for key, formula in formulas.items():
        try:
            out[key] = compute(formula, signals, result.trajectory.period)
        except (FormulaError, UndefinedRobustness):  # a part of it without a value on this run: no worst moment to show
            continue
    return out


def stl_explanations(result) -> dict[str, Explanation]:
    """Each STL criterion of `result` (a runner.RunResult of one run) explained, by criterion name."""
    return {CRITERION_PREFIX + key: e for key, e in per_formula(result, explain).items()}


def _single(result) -> dict[str, dict[str, Any] | None]:
    case, traj, metrics = result.case, result.trajectory, result.metrics
    explained = stl_explanations(result)
    out: dict[str, dict[str, Any] | None] = {}
    for c in result.criteria:
        if c.name in explained:
            e = explained[c.name]
            w = moment(traj, e.step, e.text())
            out[c.name] = {**w.as_dict(), "stl": e.as_dict()}
            continue
        w: Worst | None = worst_moment(c.name, case.segments, traj, metrics, case.controller.switch_radius)
        out[c.name] = None if w is None else w.as_dict()
    return out


def worst_moments(result) -> dict[str, dict[str, Any] | None]:
    """Per criterion name of `result`, its worst moment: {t, segment, x, y, what} (and, for an STL
    requirement, `stl`: the comparison that decides it, its window and failing stretches), None
    where no moment decides it. A population: each criterion's worst member's (the seed or robot of
    least margin, `population.worst_member`: the one its row names), with `seed`, and over robots
    (`plant.uncertain`) `sample`."""
    group = population.members(result)
    if not group:
        return _single(result)
    own = {m.label: _single(m.result) for m in group}
    out: dict[str, dict[str, Any] | None] = {}
    for c in result.criteria:
        chosen = population.worst_member(result, c.name)
        moment_of = own[chosen[0].label].get(c.name) if chosen else None
        out[c.name] = {**moment_of, **chosen[0].tag} if moment_of is not None else None
    return out


def run_dict(result, worst: dict[str, dict[str, Any] | None] | None = None) -> dict[str, Any]:
    """`result.as_dict()` with `worst` in each criterion (see `worst_moments`), and in each
    robot's own criteria its run's (so a robot re-run alone gives the same JSON criteria)."""
    worst = worst_moments(result) if worst is None else worst
    data = result.as_dict()
    for c in data["criteria"]:
        c["worst"] = worst.get(c["name"])
    for sample, row in zip(result.samples, data.get("samples", [])):
        own = _single(sample.result)
        for c in row["criteria"]:
            c["worst"] = own.get(c["name"])
    return data
