"""`tfl-harness compare`: one case on every fidelity level, side by side.

Pure functions of trajectories (metrics.Trajectory): the distance between two runs at equal
time and at equal arc length, a table of outcomes, and an overlay plot (matplotlib Agg).
A level whose outcome differs from `kinematic`'s is a finding: the table says so, and the
case records that level's outcome under `expect.per_fidelity.<level>`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.core.metrics import Trajectory
from harness.plants import FIDELITY_LEVELS

REFERENCE_LEVEL = "kinematic"


def _common_times(a: Trajectory, b: Trajectory) -> np.ndarray:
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
    t = _common_times(a, b)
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


def run_levels(case, levels: Sequence[str] | None = None, backend: str = "python") -> list:
    """`case` run on each of `levels` (default: all four), as runner.RunResults."""
    from harness.sim.runner import run_case

    return [run_case(case, level, backend) for level in (levels or FIDELITY_LEVELS)]


def comparison_table(case, rows: Sequence[LevelComparison]):
    """A rich Table: one row per level."""
    from rich.table import Table

    from harness.output.report import fmt, run_lengths

    table = Table(title=f"{case.name}: fidelity levels against {REFERENCE_LEVEL}")
    for col in (
        "fidelity",
        "directions",
        "goal",
        "time to goal (s)",
        "max dev (m)",
        "dist @ equal t (m)",
        "dist @ equal s (m)",
        "outcome",
        "expectation",
    ):
        table.add_column(col, no_wrap=col == "fidelity")
    for row in rows:
        outcome = "-" if row.fidelity == REFERENCE_LEVEL else ("CHANGED" if row.changes_outcome else "same")
        table.add_row(
            row.fidelity,
            run_lengths(row.directions),
            fmt(row.goal_reached),
            fmt(row.time_to_goal),
            fmt(row.max_deviation),
            fmt(row.distance_time),
            fmt(row.distance_arc),
            outcome,
            "pass" if row.passed else "FAIL",
        )
    return table


def plot_overlay(case, results: Sequence, target: str | Path) -> Path:
    """The path and every level's trajectory in one figure (PNG), plus distance to kinematic over time."""
    import matplotlib.pyplot as plt

    from harness.output.plots import directions_label, draw_path, draw_trajectory, finish_path_axes, save

    fig, (ax, ax_d) = plt.subplots(1, 2, figsize=(12, 5.5), dpi=120, gridspec_kw={"width_ratios": [1.3, 1]})
    draw_path(ax, case)
    styles = {
        "kinematic": ("tab:blue", "-", 2.4),
        "mujoco-ideal": ("tab:orange", "--", 1.6),
        "mujoco": ("tab:green", "-", 1.3),
        "mujoco-field": ("tab:red", "-.", 1.3),
    }
    ref = next((r for r in results if r.fidelity == REFERENCE_LEVEL), None)
    for r in results:
        color, ls, lw = styles.get(r.fidelity, ("tab:purple", "-", 1.2))
        draw_trajectory(ax, r, f"{r.fidelity}: {directions_label(r)}", color, ls, lw)
        if ref is not None and r is not ref:
            t = _common_times(r.trajectory, ref.trajectory)
            ax_d.semilogy(
                t,
                np.maximum(distance_at_equal_time(r.trajectory, ref.trajectory), 1e-6),
                color=color,
                ls=ls,
                label=r.fidelity,
            )
    finish_path_axes(ax, case)
    ax_d.set_xlabel("t (s)")
    ax_d.set_ylabel(f"distance to {REFERENCE_LEVEL} at equal time (m)")
    ax_d.axhline(0.02, color="0.5", lw=0.8, ls=":", label="2 cm")
    ax_d.grid(True, which="both", lw=0.4, alpha=0.5)
    ax_d.legend(loc="best", fontsize=7)
    return save(fig, target)


def cmd_compare(args) -> int:
    """`tfl-harness compare FILE [--plot PATH.png] [--json PATH]`: exit 0 when every level meets its expectation."""
    from harness.cases.loader import load_case
    from harness.output.report import console, write_json

    case = load_case(args.file)
    out = console(stderr=args.json == "-")
    results = run_levels(case, FIDELITY_LEVELS, args.controller)
    rows = compare_results(results)
    out.print(comparison_table(case, rows))
    for row in rows:
        if row.changes_outcome:
            recorded = row.fidelity in case.expect_per_fidelity
            note = "recorded in the case's expect.per_fidelity" if recorded else "not recorded in the case: a finding"
            out.print(f"{row.fidelity} changes the outcome ({', '.join(row.directions)}; goal {row.goal_reached}): {note}")
    if args.json:
        write_json({"scenario": case.name, "source": case.source, "levels": [r.as_dict() for r in rows]}, args.json)
    if args.plot:
        plot_overlay(case, results, args.plot)
        out.print(f"plot written to {args.plot}")
    return 0 if all(r.passed for r in rows) else 1
