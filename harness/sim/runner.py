"""The run loop: one plant, one controller back-end, one case; and the result it judges.

Per control step k (t = k * period): the controller sees the plant's measured pose, the
true pose and the command are recorded, the plant advances one period. The run ends at
the case's duration or when the goal is reached.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.backends import Controller, make_controller
from harness.cases.loader import Case
from harness.core.metrics import Criterion, RunMetrics, Trajectory, evaluate, judge
from harness.plants import Plant, make_plant


@dataclass(frozen=True)
class RunResult:
    case: Case
    fidelity: str
    backend: str
    trajectory: Trajectory
    metrics: RunMetrics
    criteria: tuple[Criterion, ...]

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.criteria)

    def as_dict(self) -> dict[str, Any]:
        m = self.metrics
        return {
            "scenario": self.case.name,
            "source": self.case.source,
            "fidelity": self.fidelity,
            "controller": self.backend,
            "passed": self.passed,
            "goal_reached": m.goal_reached,
            "time_to_goal": m.time_to_goal,
            "max_deviation": m.max_deviation,
            "distance": m.distance,
            "duration": m.duration,
            "segments": [s.as_dict() for s in m.segments],
            "criteria": [c.as_dict() for c in self.criteria],
        }


def simulate(plant: Plant, controller: Controller, duration: float) -> Trajectory:
    """Close the loop for `duration` seconds (or until the goal), recording every control step."""
    period = plant.control_period
    n_steps = int(math.floor(duration / period + 1e-9))
    x, y, th = plant.reset()
    controller.reset()
    measure, control, advance = plant.measure, controller.step, plant.step
    xs, ys, ths, vs, ws, acts = [], [], [], [], [], []
    goal_step = None
    for k in range(n_steps + 1):
        mx, my, mth = measure()
        v, w, act, goal, _ = control(mx, my, mth)
        xs.append(x)
        ys.append(y)
        ths.append(th)
        vs.append(v)
        ws.append(w)
        acts.append(act)
        if goal:
            goal_step = k
            break
        if k < n_steps:
            x, y, th = advance(v, w)
    n = len(xs)
    return Trajectory(
        period=period,
        t=np.arange(n) * period,
        x=np.array(xs),
        y=np.array(ys),
        theta=np.array(ths),
        v=np.array(vs),
        omega=np.array(ws),
        active=np.array(acts, dtype=np.int64),
        goal_step=goal_step,
    )


def run_case(case: Case, fidelity: str = "kinematic", backend: str = "python") -> RunResult:
    """Run `case` on fidelity level `fidelity` with controller back-end `backend`, and judge it."""
    plant = make_plant(fidelity, case)
    try:
        controller = make_controller(backend, case)
        try:
            traj = simulate(plant, controller, case.duration)
        finally:
            controller.close()
    finally:
        plant.close()
    metrics = evaluate(case.segments, traj, case.controller.switch_radius)
    criteria = judge(case.expectation_for(fidelity), metrics)
    return RunResult(case, fidelity, backend, traj, metrics, tuple(criteria))
