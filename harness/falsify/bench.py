"""`tfl-harness bench`: simulations per second of the falsification loop at `kinematic`."""

from __future__ import annotations

import dataclasses
import time

from harness.analysis.bench import Figure
from harness.cases.loader import SHIPPED_CASES, Expectation
from harness.falsify.problem import parse_problem
from harness.falsify.search import Objective, falsify
from harness.sim import engine

#: The box of the shipped holding space (falsification/corner_holds_below_60.yaml) with an STL
#: goal requirement (so the rtamt monitor is in the loop), inline so that the bench runs from an
#: installed package too: it is never falsified, so every search spends its budget.
PROBLEM = {
    "name": "bench_corner",
    "base": "turn_060_left.yaml",
    "path": {"corner": {"leg_in": 1.5, "leg_out": 1.5}},
    "fixed": {"controller.switch_radius": 0.5},
    "space": {"path.corner.turn_deg": [0, 60], "controller.speed": [0.1, 0.2]},
    "requirement": {"reaches_goal": "eventually ((segments_left < 0.5) and (goal_distance <= 0.5))"},
    "optimizer": "random",
    "budget": 20,
    "seed": 0,
    "fidelity": "kinematic",
}


def bench_falsify() -> list[Figure]:
    """Simulations per second of `falsify` (scenario, run, rtamt, search), and the share of a
    simulation's time that the STL monitor takes (the same scenarios run with no requirement)."""
    problem = parse_problem(PROBLEM, "<bench>", SHIPPED_CASES)
    falsify(problem, 0, 2)  # imports, rtamt's parse
    t0 = time.perf_counter()
    outcome = falsify(problem)
    loop = time.perf_counter() - t0
    # a search keeps only its best scenario: each one is built again from its parameters
    objective = Objective(problem, 0)
    cases = [objective.scenario(e.params, e.index).case for e in outcome.history]
    bare = [dataclasses.replace(c, expect=Expectation()) for c in cases]
    t0 = time.perf_counter()
    for c in bare:
        engine.run(c)  # the engine the search runs them on
    runs = time.perf_counter() - t0
    rate = outcome.evaluations / loop
    return [
        Figure("falsify: simulations per second (kinematic, corner space, random search)", rate, "1/s"),
        Figure("falsify: share of the loop outside the bare run (STL monitor, scenario, search)", 1.0 - runs / loop, ""),
    ]
