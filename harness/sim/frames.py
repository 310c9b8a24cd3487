"""Results as pandas DataFrames, and as a notebook shows them.

- `run_frame(result)`: one row per control step of a run (`RunResult.to_dataframe()`): the
  true pose, the command, the active segment and every STL signal (`core.signals.SIGNALS`:
  what a requirement of the case speaks about), and on a level that estimates the pose
  (mujoco-field) the pose the controller saw.
- `suite_frame(rows)`: one row per run of a suite (`SuiteResult.to_dataframe()`): the run's
  scalar fields, its directions and each criterion's margin (`margin.<criterion>`).
- `robots_frame(result)`: one row per member of a population (`RunResult.robots_dataframe()`):
  its parameters, seed, verdict, outcome and each criterion's margin.

Columns are named alike in every frame: `margin.<criterion>` in the criteria's natural order
(`direction[2]` before `direction[10]`), lists (directions) as lists.

pandas is imported by these functions only (about 1 s after numpy), so that nothing else pays for it.
Results are taken as they come (duck-typed): this module imports no engine.
"""

from __future__ import annotations

import html
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from harness.core.signals import run_signals
from harness.sim import population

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
    "members",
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
    `scenario`, `fidelity`, `controller`, `engine` and `passed`. A population gives every
    member's steps, indexed by (`robot`, `step`) or (`seed`, `step`)."""
    pd = _pandas()
    group = population.members(result)
    if group:
        level = "robot" if result.samples else "seed"
        parts = {m.tag["sample" if result.samples else "seed"]: pd.DataFrame(run_columns(m.result)) for m in group}
        frame = pd.concat(parts, names=[level, "step"])
    else:
        frame = pd.DataFrame(run_columns(result))
        frame.index.name = "step"
    frame.attrs.update(
        scenario=result.case.name,
        fidelity=result.fidelity,
        controller=result.controller,
        engine=getattr(result, "engine", "scalar"),
        passed=result.passed,
    )
    if group:
        frame.attrs["members"] = population.members_text(result)
    return frame


def natural_key(name: str) -> tuple:
    """A sort key that orders the numbers inside a name by value: `direction[2]` before `direction[10]`."""
    return tuple((0, int(part), "") if part.isdigit() else (1, 0, part) for part in re.split(r"(\d+)", name))


def margin_columns(names: Iterable[str]) -> list[str]:
    """`margin.<criterion>` for each name, in natural order, each once."""
    return [f"margin.{n}" for n in sorted(set(names), key=natural_key)]


def robots_frame(result: Any):
    """One row per member of a population (a robot of `plant.uncertain`, or a seed of
    `plant.seeds`; empty for one run): `robot` (None for a seed), `seed`, each drawn parameter
    (its name), `passed`, `goal_reached`, `directions` (a list), `max_path_distance`, `stopped`,
    `tightest` (the criterion of least margin), `min_margin`, then `margin.<criterion>`; robots
    on several seeds each (`plant.seeds_per_robot`) add `seeds` (a list) and, per criterion,
    `share.<criterion>`: the share of the robot's seeds it holds on."""
    pd = _pandas()
    rows, names = [], []
    nested = population.seeds_per_robot(result.samples) > 1
    for m in population.members(result):
        r = m.result
        margins = {f"margin.{c.name}": c.margin for c in r.criteria}
        if nested:
            margins.update({f"share.{c.name}": c.fraction for c in r.criteria})
            margins["seeds"] = list(result.samples[m.tag["sample"]].robot.seeds)
        names += [c.name for c in r.criteria]
        tight = min(r.criteria, key=lambda c: c.margin, default=None)
        params = dict(result.samples[m.tag["sample"]].robot.params) if "sample" in m.tag else {}
        rows.append(
            {
                "robot": m.tag.get("sample"),
                "seed": m.tag["seed"],
                **params,
                "passed": r.passed,
                "goal_reached": r.metrics.goal_reached,
                "directions": [s.direction for s in r.metrics.segments],
                "max_path_distance": r.metrics.max_path_distance,
                "stopped": r.metrics.stop_reason,
                "tightest": tight.name if tight else None,
                "min_margin": tight.margin if tight else None,
                **margins,
            }
        )
    params = list(result.samples[0].robot.params) if result.samples else []
    columns = ["robot", "seed", *params, "passed", "goal_reached", "directions", "max_path_distance", "stopped"]
    shares = ["seeds", *(f"share.{n}" for n in sorted(set(names), key=natural_key))] if nested else []
    frame = pd.DataFrame(rows, columns=[*columns, "tightest", "min_margin", *margin_columns(names), *shares])
    frame.attrs.update(scenario=result.case.name, fidelity=result.fidelity, controller=result.controller)
    return frame


def suite_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """One suite row (`sim.suite.job_row`) as flat columns: SUITE_COLUMNS and `margin.<criterion>`."""
    segments = row.get("segments") or []
    criteria = row.get("criteria") or []
    margins = {f"margin.{c['name']}": c["margin"] for c in criteria}
    out = {name: row.get(name) for name in SUITE_COLUMNS}
    out["directions"] = [s["direction"] for s in segments] or None
    predicted = [s["predicted_direction"] for s in segments]
    out["predicted"] = None if None in predicted else predicted or None
    out["min_margin"] = min(margins.values(), default=None)
    out["failed"] = row.get("failed") or None
    return {**out, **margins}


def suite_frame(rows: Iterable[Mapping[str, Any]]):
    """One row per run of a suite: SUITE_COLUMNS, then a `margin.<criterion>` column for every
    criterion of any run (empty where a run does not have it). A BAD INPUT row has its
    `scenario`, `source`, `result` and `failed` (the error line)."""
    pd = _pandas()
    flat = [suite_row(r) for r in rows]
    names = {k[len("margin.") :] for r in flat for k in r if k.startswith("margin.")}
    return pd.DataFrame(flat, columns=[*SUITE_COLUMNS, *margin_columns(names)])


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
    members = population.members_text(result)
    over = f"; {members}" if members else ""
    n = len(result.criteria)
    return (
        f"{result.case.name} on {result.fidelity} with {result.controller}: {verdict}; {goal}; "
        f"directions {directions}; {n} criteri{'on' if n == 1 else 'a'}{margin}{over}"
    )


def run_html(result: Any) -> str:
    """A run as a notebook shows it: its summary line and its criteria table."""
    rows = [(c.name, c.expected, c.actual, c.margin, "pass" if c.passed else "FAIL") for c in result.criteria]
    return html_summary(run_summary(result), table=html_table(("criterion", "expected", "actual", "margin", "result"), rows))
