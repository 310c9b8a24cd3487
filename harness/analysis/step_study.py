"""Calculation verification: the verdicts of the MuJoCo levels at other physics steps
(`tfl-harness step-study`).

The MuJoCo model steps at 1 ms (mjcf/kobuki.xml). Each case of a folder runs on each MuJoCo level
it lists at every step of `STEPS` (0.5, 1 and 2 ms by default), its nominal robot once (a case's
`plant.uncertain` population is left out: a drawn latency is whole milliseconds, not always whole
2 ms steps; the robots' spread is the uncertainty study's, not the discretisation's). Against the
model's own step, per run: whether every criterion has the same verdict, the largest change of a
criterion's margin, and the largest distance between the two trajectories at equal times. The
command's table is the evidence of docs/field-model.md's step study; its cost is the runs' cost
(the 0.5 ms runs take twice the physics steps of the 1 ms ones).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.analysis.compare import distance_at_equal_time
from harness.cases.levels import MUJOCO_LEVELS, PHYSICS_STEP
from harness.cases.loader import Case
from harness.cases.uncertainty import POPULATION_KEYS
from harness.sim.runner import RunResult, run_case

#: The physics steps studied, s; PHYSICS_STEP (1 ms, the model's) is the reference.
STEPS = (0.0005, 0.001, 0.002)


@dataclass(frozen=True)
class StepRow:
    """One case on one level at one physics step, against the model's own step."""

    case: str
    fidelity: str
    step: float
    passed: bool | None
    #: every criterion has the reference's verdict (None: the run or the reference is an error)
    same_verdicts: bool | None
    #: the criteria whose verdict differs from the reference's
    changed: tuple[str, ...] = ()
    #: the largest |margin - the reference's margin| over the criteria, and which
    margin_change: float | None = None
    margin_criterion: str | None = None
    #: m: the largest distance to the reference's trajectory at equal times
    distance: float | None = None
    directions: tuple[str, ...] = ()
    error: str | None = None

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def nominal(case: Case) -> Case:
    """`case` with its nominal robot: the population keys dropped (one run), seeds too."""
    plant = {k: v for k, v in case.plant.items() if k not in (*POPULATION_KEYS, "seeds")}
    return dataclasses.replace(case, plant=plant)


def _compare(case: Case, fidelity: str, step: float, run: RunResult | str, ref: RunResult | str) -> StepRow:
    if isinstance(run, str) or isinstance(ref, str):
        error = run if isinstance(run, str) else f"at {PHYSICS_STEP:g} s: {ref}"
        return StepRow(case.name, fidelity, step, None, None, error=error)
    ref_by = {c.name: c for c in ref.criteria}
    changed = tuple(c.name for c in run.criteria if c.name in ref_by and c.passed != ref_by[c.name].passed)
    moves = [(abs(c.margin - ref_by[c.name].margin), c.name) for c in run.criteria if c.name in ref_by]
    move, which = max(moves) if moves else (0.0, None)
    gap = distance_at_equal_time(run.trajectory, ref.trajectory)
    return StepRow(
        case.name,
        fidelity,
        step,
        run.passed,
        not changed and {c.name for c in run.criteria} == set(ref_by),
        changed,
        float(move),
        which,
        float(np.max(gap)) if gap.size else 0.0,
        tuple(s.direction for s in run.metrics.segments),
    )


def _run(case: Case, fidelity: str, step: float) -> RunResult | str:
    """The run, or its error's one line (a step the case's timing is not a whole number of)."""
    from harness.errors import HarnessError

    try:
        return run_case(case, fidelity, physics_step=None if step == PHYSICS_STEP else step)
    except (HarnessError, ValueError) as exc:
        return str(exc)


def study_case(case: Case, steps: Sequence[float] = STEPS, levels: Iterable[str] | None = None) -> list[StepRow]:
    """Every MuJoCo level `case` lists (or those of `levels` it lists) at every step of `steps`."""
    case = nominal(case)
    wanted = tuple(levels) if levels is not None else MUJOCO_LEVELS
    rows = []
    for fidelity in (f for f in case.fidelity if f in MUJOCO_LEVELS and f in wanted):
        ref = _run(case, fidelity, PHYSICS_STEP)
        for step in steps:
            run = ref if step == PHYSICS_STEP else _run(case, fidelity, step)
            rows.append(_compare(case, fidelity, step, run, ref))
    return rows


def summary(rows: Sequence[StepRow]) -> dict[float, dict[str, Any]]:
    """Per step: the runs, those whose every verdict is the reference's, the largest margin change
    and trajectory distance, and the runs that changed a verdict."""
    out: dict[float, dict[str, Any]] = {}
    for step in sorted({r.step for r in rows}):
        at = [r for r in rows if r.step == step]
        good = [r for r in at if r.error is None]
        largest = max(good, key=lambda r: r.margin_change, default=None)
        out[step] = {
            "runs": len(at),
            "errors": len(at) - len(good),
            "same_verdicts": sum(bool(r.same_verdicts) for r in good),
            "largest_margin_change": largest.margin_change if largest else 0.0,
            "largest_margin_change_at": f"{largest.case} [{largest.fidelity}] {largest.margin_criterion}"
            if largest and largest.margin_change
            else None,
            "largest_distance": max((r.distance for r in good), default=0.0),
            "changed": [f"{r.case} [{r.fidelity}]: {changed_text(r.changed)}" for r in good if r.changed],
        }
    return out


def changed_text(names: Sequence[str], shown: int = 3) -> str:
    """The criteria whose verdict changed, the first `shown` of them by name and the rest counted."""
    if len(names) <= shown:
        return ", ".join(names)
    return f"{', '.join(names[:shown])} and {len(names) - shown} more"
