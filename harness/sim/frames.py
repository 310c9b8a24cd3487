"""Results as pandas DataFrames, and as a notebook shows them.

- `run_frame(result)`: one row per control step of a run (`RunResult.to_dataframe()`): the
  true pose, the command, the active segment and every STL signal (`core.signals.SIGNALS`:
  what a requirement of the case speaks about), and on a level that estimates the pose
  (mujoco-field) the pose the controller saw.
- `suite_frame(rows)`: one row per run of a suite (`SuiteResult.to_dataframe()`): the run's
  scalar fields, its directions and each criterion's margin (`margin.<criterion>`).

pandas is imported by these functions only (about 1 s after numpy), so that nothing else pays for it.
Results are taken as they come (duck-typed): this module imports no engine.
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from harness.core.signals import run_signals

#: A run frame's columns, in order, after which come the pose seen (where the level estimates it).
RUN_COLUMNS = (
    "t",
    "x",
    "y",
    "theta",
    "v",
    "omega",
    "active_segment",
    "xi1",
    "heading_error",
    "path_distance",
    "goal_distance",
    "progress",
    "progress_rate",
    "segments_left",
)
#: The pose the controller saw and its cross-track error, on a level that estimates the pose.
MEASURED_COLUMNS = ("x_measured", "y_measured", "theta_measured", "xi1_measured")
#: What a contract controller reported at each step (harness.core.contract): its own active segment and reason code.
REPORTED_COLUMNS = ("reported_segment", "reason")
#: A suite frame's columns (then `margin.<criterion>`, one per criterion any run has).
SUITE_COLUMNS = (
    "scenario",
    "source",
    "fidelity",
    "controller",
    "engine",
    "result",
    "passed",
    "goal_reached",
    "time_to_goal",
    "directions",
    "predicted",
    "max_deviation",
    "max_path_distance",
    "waypoints_entered",
    "first_waypoint_not_entered",
    "stopped",
    "distance",
    "duration",
    "min_margin",
    "failed",
)


def _pandas():
    import pandas  # heavy (about 1 s after numpy): only a DataFrame needs it

    return pandas


def run_columns(result: Any) -> dict[str, Any]:
    """The columns of `run_frame` as numpy arrays, by name."""
    traj, segments = result.trajectory, result.case.segments
    signals = run_signals(segments, traj)
    columns = {name: signals[name] for name in RUN_COLUMNS}
    columns["active_segment"] = traj.active  # whole numbers (the STL signal is its float copy)
    if traj.measured is not None:
        columns["x_measured"], columns["y_measured"], columns["theta_measured"] = traj.measured.T
        columns["xi1_measured"] = traj.cross_track(segments)
    if traj.reported_segment is not None:
        columns["reported_segment"], columns["reason"] = traj.reported_segment, traj.reason
    return columns


def run_frame(result: Any):
    """One row per control step k of `result` (a RunResult; index `step`), columns RUN_COLUMNS:
    `t` (s), the true pose `x`, `y` (m), `theta` (rad), the command `v` (m/s), `omega`
    (rad/s), `active_segment` (0-based), then the STL signals of `core.signals.SIGNALS`
    (`xi1` of the true pose, `heading_error`, `path_distance`, `goal_distance`, `progress`,
    `progress_rate`, `segments_left`); on a level that estimates the pose (mujoco-field) also
    MEASURED_COLUMNS, the pose the controller saw and its own xi1 (the `--trajectory` file's
    `xi1`); for a contract controller REPORTED_COLUMNS, what it reported. `attrs` holds
    `scenario`, `fidelity`, `controller` and `passed`. A population of
    seeds gives its first seed's run."""
    pd = _pandas()
    frame = pd.DataFrame(run_columns(result))
    frame.index.name = "step"
    frame.attrs.update(scenario=result.case.name, fidelity=result.fidelity, controller=result.controller, passed=result.passed)
    return frame


def suite_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """One suite row (`sim.suite.job_row`) as flat columns: SUITE_COLUMNS and `margin.<criterion>`."""
    segments = row.get("segments") or []
    criteria = row.get("criteria") or []
    margins = {f"margin.{c['name']}": c["margin"] for c in criteria}
    out = {name: row.get(name) for name in SUITE_COLUMNS}
    out["directions"] = " ".join(s["direction"] for s in segments) or None
    predicted = [s["predicted_direction"] for s in segments]
    out["predicted"] = None if None in predicted else " ".join(predicted) or None
    out["min_margin"] = min(margins.values(), default=None)
    out["failed"] = row.get("failed") or None
    return {**out, **margins}


def suite_frame(rows: Iterable[Mapping[str, Any]]):
    """One row per run of a suite: SUITE_COLUMNS, then a `margin.<criterion>` column for every
    criterion of any run (empty where a run does not have it). A BAD INPUT row has its
    `scenario`, `source`, `result` and `failed` (the error line)."""
    pd = _pandas()
    flat = [suite_row(r) for r in rows]
    margins = sorted({k for r in flat for k in r if k.startswith("margin.")})
    return pd.DataFrame(flat, columns=[*SUITE_COLUMNS, *margins])


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return html.escape("-" if value is None else str(value))


def html_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A small HTML table (a notebook's view of a result)."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_cell(v)}</td>" for v in row) + "</tr>" for row in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def html_summary(title: str, frame: Any = None, table: str = "") -> str:
    """A title line over a table: an HTML table, or a DataFrame's own view."""
    below = frame._repr_html_() if frame is not None else table
    return f"<p><code>{html.escape(title)}</code></p>{below}"


def run_summary(result: Any) -> str:
    """A run in one line: the case, level and controller, its verdict, goal and directions, its least margin."""
    m = result.metrics
    verdict = "pass" if result.passed else "FAIL"
    goal = f"goal at t = {m.time_to_goal:.4g} s" if m.goal_reached else "goal not reached"
    directions = " ".join(s.direction for s in m.segments)
    least = min(result.criteria, key=lambda c: c.margin, default=None)
    margin = f"; least margin {least.margin:.4g} ({least.name})" if least is not None else ""
    seeds = f"; {len(result.population)} seeds" if result.population else ""
    return (
        f"{result.case.name} on {result.fidelity} with {result.controller}: {verdict}; {goal}; "
        f"directions {directions}; {len(result.criteria)} criteria{margin}{seeds}"
    )


def run_html(result: Any) -> str:
    """A run as a notebook shows it: its summary line and its criteria table."""
    rows = [(c.name, c.expected, c.actual, c.margin, "pass" if c.passed else "FAIL") for c in result.criteria]
    return html_summary(run_summary(result), table=html_table(("criterion", "expected", "actual", "margin", "result"), rows))
