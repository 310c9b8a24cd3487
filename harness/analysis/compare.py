"""One case on every fidelity level, side by side (`tfl-harness compare`).

Pure functions of trajectories (metrics.Trajectory): the distance between two runs at equal
time and at equal arc length, and each level's outcome against the reference's
(`compare_results`). The table is `output.report.comparison_table`, the overlay plot
`output.plots.plot_overlay`, the command `cli.main.cmd_compare`.
A level whose outcome differs from `kinematic`'s is a finding: the table says so, and the
case records that level's outcome under `expect.per_fidelity.<level>`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harness.cases.levels import FIDELITY_LEVELS
from harness.core.metrics import Trajectory
from harness.sim.runner import run_case

REFERENCE_LEVEL = "kinematic"


def common_times(a: Trajectory, b: Trajectory) -> np.ndarray:
    """The sample times of the coarser of two runs, within the span both cover."""
    coarse, fine = (a, b) if a.period >= b.period else (b, a)
    end = min(float(a.t[-1]), float(b.t[-1]))
    t = coarse.t[coarse.t <= end + 1e-9 * max(1.0, end)]
    return t


def distance_at_equal_time(a: Trajectory, b: Trajectory) -> np.ndarray:
    """|p_a(t) - p_b(t)| at the samples of the coarser run, over the time both cover.

    The finer run is interpolated linearly; with equal periods the samples coincide
    (t = k * period in both) and nothing is interpolated.
    """
    t = common_times(a, b)
    if t.size == 0:
        return np.zeros(0)
    ax, ay = _at_times(a, t)
    bx, by = _at_times(b, t)
    return np.hypot(ax - bx, ay - by)


def _at_times(tr: Trajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    if tr.t.size == t.size and np.array_equal(tr.t, t):
        return tr.x, tr.y
    return np.interp(t, tr.t, tr.x), np.interp(t, tr.t, tr.y)


def arc_length(tr: Trajectory) -> np.ndarray:
    """Distance travelled from the start at each sample, m."""
    steps = np.hypot(np.diff(tr.x), np.diff(tr.y))
    return np.concatenate(([0.0], np.cumsum(steps)))


def distance_at_equal_arc_length(a: Trajectory, b: Trajectory, spacing: float = 0.005) -> np.ndarray:
    """|p_a(s) - p_b(s)| at arc lengths s every `spacing` m over the length both travelled.

    This separates the shape of the path from the timing along it: a run that lags behind
    another on the same curve is close at equal arc length and far at equal time.
    """
    sa, sb = arc_length(a), arc_length(b)
    end = min(float(sa[-1]), float(sb[-1]))
    if end <= 0.0:
        return np.hypot(a.x[:1] - b.x[:1], a.y[:1] - b.y[:1])
    s = np.linspace(0.0, end, max(2, int(np.ceil(end / spacing)) + 1))
    ax, ay = _at_arc(a, sa, s)
    bx, by = _at_arc(b, sb, s)
    return np.hypot(ax - bx, ay - by)


def _at_arc(tr: Trajectory, s_of: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # Where the robot stands still, s repeats: keep the first sample of each run of equal s.
    keep = np.concatenate(([True], np.diff(s_of) > 0.0))
    return np.interp(s, s_of[keep], tr.x[keep]), np.interp(s, s_of[keep], tr.y[keep])


@dataclass(frozen=True)
class LevelComparison:
    """One level's run of a case, against the reference level's."""

    fidelity: str
    directions: tuple[str, ...]
    goal_reached: bool
    time_to_goal: float | None
    max_deviation: float | None
    passed: bool
    distance_time: float | None  # max distance to the reference at equal time, m
    distance_arc: float | None  # ... at equal arc length, m
    changes_outcome: bool  # directions or goal differ from the reference's

    def as_dict(self) -> dict:
        return {
            "fidelity": self.fidelity,
            "directions": list(self.directions),
            "goal_reached": self.goal_reached,
            "time_to_goal": self.time_to_goal,
            "max_deviation": self.max_deviation,
            "passed": self.passed,
            "distance_to_kinematic_equal_time": self.distance_time,
            "distance_to_kinematic_equal_arc": self.distance_arc,
            "changes_outcome": self.changes_outcome,
        }


def compare_results(results: Sequence) -> list[LevelComparison]:
    """Comparisons of runner.RunResults of one case; the reference is the `kinematic` run."""
    ref = next((r for r in results if r.fidelity == REFERENCE_LEVEL), None)
    out = []
    for r in results:
        m = r.metrics
        directions = tuple(s.direction for s in m.segments)
        if ref is None:
            d_t = d_s = None
            changes = False
        else:
            d_t = float(distance_at_equal_time(r.trajectory, ref.trajectory).max(initial=0.0))
            d_s = float(distance_at_equal_arc_length(r.trajectory, ref.trajectory).max(initial=0.0))
            ref_dirs = tuple(s.direction for s in ref.metrics.segments)
            changes = directions != ref_dirs or m.goal_reached != ref.metrics.goal_reached
        out.append(
            LevelComparison(
                fidelity=r.fidelity,
                directions=directions,
                goal_reached=m.goal_reached,
                time_to_goal=m.time_to_goal,
                max_deviation=m.max_deviation,
                passed=r.passed,
                distance_time=d_t,
                distance_arc=d_s,
                changes_outcome=changes,
            )
        )
    return out


def run_levels(case, levels: Sequence[str] | None = None, controller: str | None = None) -> list:
    """`case` run on each of `levels` (default: all four), as runner.RunResults."""
    return [run_case(case, level, controller) for level in (levels or FIDELITY_LEVELS)]
