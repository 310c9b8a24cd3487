"""Tables for the terminal (rich) and the JSON form of runs."""

from __future__ import annotations

import csv
import errno
import json
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table
from rich.text import Text

from harness.analysis.compare import REFERENCE_LEVEL
from harness.atomic import atomic_path, write_text
from harness.core.signals import run_signals
from harness.errors import HarnessError
from harness.sim import population


class _Console(Console):
    """rich's Console, but a closed pipe is a BrokenPipeError for the command to handle
    (rich's own exits with status 1, which means "an expectation failed" here)."""

    def on_broken_pipe(self) -> None:
        self.quiet = True
        raise BrokenPipeError(errno.EPIPE, "standard output is closed")


def console(stderr: bool = False) -> Console:
    """A console that keeps tables readable when output goes to a file or a CI log."""
    stream = sys.stderr if stderr else sys.stdout
    probe = _Console(file=stream)
    return probe if probe.is_terminal else _Console(file=stream, width=160, no_color=True)


def fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "true" if value else "false"  # as the YAML says it
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(fmt(v) for v in value) + "]"
    return str(value)


def run_label(result) -> str:
    """'paper_fig7_kobuki_obtuse, fidelity mujoco, controller python' (and the seeds of a population)."""
    seeds = [seed for seed, _ in result.population]
    samples = result.samples
    over = f", {population.seeds_text(seeds)}" if seeds else ""
    over += f", {len(samples)} robots" if samples else ""
    return f"{result.case.name}, fidelity {result.fidelity}{over}, controller {result.controller}"


def result_text(result) -> str:
    """'pass', 'FAIL', or over a population 'pass (7 of 8 robots)': a run's verdict in a table."""
    members = population.members_text(result)
    verdict = "pass" if result.passed else "FAIL"
    return f"{verdict} ({members})" if members else verdict


def row_result(row: dict[str, Any]) -> str:
    """A suite row's verdict as `result_text` gives it: 'pass (7 of 8 robots)' over a population."""
    members = row.get("members")
    return f"{row['result']} ({members})" if members else row["result"]


def plain(text: str) -> Text:
    """`text` as rich shows it, word for word: no markup read in it (`[kinematic]` stays)."""
    return Text(text)


def shown_member(result) -> str:
    """'robot 0' or 'seed 3': the member of a population whose run the segments, trajectory and
    plots show (its first); '' for a single run."""
    if result.samples:
        return f"robot {result.samples[0].robot.index}"
    if result.population:
        return f"seed {result.population[0][0]}"
    return ""


def member_text(worst: dict[str, Any] | None) -> str:
    """'robot 3, seed 3' (a robot of `plant.uncertain`) or 'seed 2' (a seed of `plant.seeds`): the
    member of a population a worst moment is of; '' for a single run's."""
    if not worst:
        return ""
    parts = [f"robot {worst['sample']}"] if worst.get("sample") is not None else []
    parts += [f"seed {worst['seed']}"] if worst.get("seed") is not None else []
    return ", ".join(parts)


def worst_text(worst: dict[str, Any] | None) -> str:
    """A worst moment (`sim.diagnose.worst_moments`) in a table cell."""
    if not worst:
        return "-"
    member = member_text(worst)
    prefix = f"{member}, " if member else ""
    return f"{prefix}t = {worst['t']:.4g} s, segment {worst['segment']}, ({worst['x']:.3g}, {worst['y']:.3g}) m: {worst['what']}"


def criteria_table(result, worst: dict[str, Any] | None = None) -> Table:
    """criterion | expected | actual | margin | result (| worst moment), for one run (a
    runner.RunResult); over a population, the seeds (or robots) each criterion holds on, and its
    worst member (the least margin: `population.worst_member`) with that member's margin; the
    worst moment is that same member's. `worst`: per criterion name, its worst moment
    (`sim.diagnose.worst_moments`)."""
    members = population.members_text(result)
    verdict = "PASS" if result.passed else "FAIL"
    verdict += f" ({members} pass every criterion)" if members else ""
    group = population.members(result)
    kind = "robot" if result.samples else "seed"
    table = Table(title=plain(f"{run_label(result)}: {verdict}"))
    extra = (f"{kind}s holding", f"worst {kind} (its margin)") if group else ()
    columns = ("criterion", "expected", "actual", "share's margin" if group else "margin", *extra, "result")
    columns += ("worst moment" + (f" (of the worst {kind})" if group else ""),) if worst is not None else ()
    for col in columns:
        table.add_column(col)
    n = len(group)
    for c in result.criteria:
        held: tuple = ()
        if n:
            w = population.worst_member(result, c.name)
            over = population.held_text(population.nested(result.case, result.fidelity, result.samples, c.name))
            held = (over or f"{round(c.fraction * n)}/{n} ({c.fraction:.0%})", f"{w[0].label} ({fmt(w[1].margin)})" if w else "-")
        where = (plain(worst_text(worst.get(c.name))),) if worst is not None else ()
        cells = (plain(c.name), plain(fmt(c.expected)), plain(fmt(c.actual)), fmt(c.margin), *held)
        table.add_row(*cells, "pass" if c.passed else "FAIL", *where)
    notes = [result.metrics.stop_reason] if result.metrics.stop_reason else []
    if group:
        notes.append(
            f"share's margin: the margin of the {kind} ranked at the case's share from the best (its sign is the "
            f"verdict); the worst {kind} is the one of least margin, and the worst moment is its own"
        )
    if result.samples:
        notes.append(population.rule_text(result))
    if notes:
        table.caption = "; ".join(notes)
    return table


def criteria_text(rows: Iterable[tuple[str, Any, Any, float, bool]]) -> str:
    """A plain-text criteria table (for pytest's failure report): (name, expected, actual, margin, passed) rows."""
    lines = [("criterion", "expected", "actual", "margin", "result")]
    lines += [(name, fmt(exp), fmt(act), fmt(margin), "pass" if ok else "FAIL") for name, exp, act, margin, ok in rows]
    widths = [max(len(row[i]) for row in lines) for i in range(len(lines[0]))]
    out = []
    for j, row in enumerate(lines):
        out.append(" | ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip())
        if j == 0:
            out.append("-+-".join("-" * w for w in widths))
    return "\n".join(out)


def seeds_table(result) -> Table:
    """One row per seed of a population run: its own verdict, outcome and tightest criterion."""
    table = Table(title=plain(f"seeds of {run_label(result)}"))
    for col in ("seed", "result", "goal", "directions", "path distance (m)", "tightest criterion (margin)"):
        table.add_column(col)
    for seed, r in result.population:
        table.add_row(
            str(seed),
            "pass" if r.passed else "FAIL",
            fmt(r.metrics.goal_reached),
            run_lengths([s.direction for s in r.metrics.segments]),
            fmt(r.metrics.max_path_distance),
            tightest([c.as_dict() for c in r.criteria]),
        )
    return table


def value_text(value: Any) -> str:
    """A robot's parameter as drawn (6 significant digits: the value run, see cases.uncertainty)."""
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def samples_table(result) -> Table:
    """One row per robot of a population (`plant.uncertain`): its parameters, noise seed, own
    verdict, outcome and tightest criterion."""
    samples = result.samples
    names = list(samples[0].robot.params) if samples else []
    table = Table(title=plain(f"robots of {run_label(result)} (drawn by a scrambled Sobol' sequence)"))
    k = population.seeds_per_robot(samples)
    nested = ("least share of its seeds (criterion)",) if k > 1 else ()
    columns = (
        "robot",
        "seeds" if k > 1 else "seed",
        *names,
        "result",
        *nested,
        "goal",
        "directions",
        "tightest criterion (margin)",
    )
    for col in columns:
        table.add_column(col)
    for s in samples:
        r = s.result
        share = (population.least_share(s),) if k > 1 else ()
        table.add_row(
            str(s.robot.index),
            ", ".join(map(str, s.robot.seeds or (s.robot.seed,))),
            *(value_text(s.robot.params[n]) for n in names),
            "pass" if r.passed else "FAIL",
            *share,
            fmt(r.metrics.goal_reached),
            run_lengths([seg.direction for seg in r.metrics.segments]),
            tightest([c.as_dict() for c in r.criteria]),
        )
    held = sum(s.result.passed for s in samples)
    table.caption = (
        f"{held} of {len(samples)} robots pass every criterion; a robot runs alone with its JSON `plant` as the case's plant."
    )
    return table


def reported_table(result) -> Table | None:
    """The case's own criteria its level clears (`RunResult.reported`): the robots on which each
    holds, and all at once; reported, not asserted. None when there are none."""
    info = result.reported
    if not info:
        return None
    table = Table(title=plain(f"the case's own criteria on {info['level']}: reported, not asserted ({info['why']})"))
    for col in ("criterion", "expected", "robots on which it holds"):
        table.add_column(col)
    rows, caption = population.reported_rows(info)
    for name, expected, held in rows:
        table.add_row(plain(name), plain(fmt(expected)), plain(held))
    table.caption = caption
    return table


def reported_segments(traj) -> dict[int, str] | None:
    """For a contract controller's run: per segment (as the harness tracked it), the segments and
    reason codes the controller reported meanwhile ("1; reasons 0, 2"); None for TFL's."""
    if traj.reported_segment is None:
        return None
    out = {}
    for i in np.unique(traj.active).tolist():
        at = traj.active == i
        segments = sorted(set(traj.reported_segment[at].tolist()) - {-1})
        reasons = sorted(set(traj.reason[at].tolist()) - {0})
        text = ", ".join(map(str, segments)) or "none"
        out[i] = text + (f"; reasons {', '.join(map(str, reasons))}" if reasons else "")
    return out


def segments_table(result) -> Table:
    m = result.metrics
    shown = shown_member(result)
    first = f" ({shown})" if shown else ""
    label = f"{result.case.name}, fidelity {result.fidelity}, controller {result.controller}"
    table = Table(title=plain(f"segments of {label}{first}"))
    columns = (
        "segment",
        "turn in (deg)",
        "predicted (32)",
        "direction",
        "max |xi1| (m)",
        "active from (s)",
        "closest to its waypoint (m, radii)",
    )
    reported = reported_segments(result.trajectory)
    for col in columns + (("controller reported",) if reported is not None else ()):
        table.add_column(col)
    for s in m.segments:
        closest = "-"
        if s.closest_approach is not None:
            closest = f"{s.closest_approach:.4g} ({s.closest_approach / s.switch_radius:.3g} r) at {s.closest_at:g} s"
        row = [
            str(s.index),
            fmt(s.turn_angle_deg),
            s.predicted_direction or "-",
            s.direction,
            fmt(s.max_deviation),
            fmt(s.activated_at),
            closest,
        ]
        if reported is not None:
            row.append(reported.get(s.index, "-"))
        table.add_row(*row)
    lines = [f"waypoints entered in order: {m.waypoints_entered} of {len(m.segments)}"]
    if m.first_waypoint_not_entered is not None:
        lines[0] += f" (first not entered: waypoint {m.first_waypoint_not_entered})"
    lines.append(f"largest distance to the path: {m.max_path_distance:.4g} m")
    rest = result.trajectory.rest
    if rest is not None:
        cut = "" if result.trajectory.at_rest else " (cut before rest)"
        lines.append(
            f"after the stop: {m.coast_distance:.4g} m in {m.coast_duration:.3g} s to rest{cut}, "
            f"{m.goal_distance_at_rest:.4g} m from the goal"
        )
    table.caption = "; ".join(lines)
    return table


def run_lengths(words: Sequence[str]) -> str:
    """'forward forward reversed' as 'forward x2, reversed': long paths stay one line."""
    groups: list[list] = []
    for w in words:
        if groups and groups[-1][0] == w:
            groups[-1][1] += 1
        else:
            groups.append([w, 1])
    return ", ".join(w if n == 1 else f"{w} x{n}" for w, n in groups)


def tightest(criteria: Sequence[dict[str, Any]]) -> str:
    """'name (margin)' of the criterion with the smallest margin: the one nearest to flipping."""
    if not criteria:
        return "-"
    c = min(criteria, key=lambda c: c["margin"])
    return f"{c['name']} ({fmt(c['margin'])})"


def summary_table(rows: Sequence[dict[str, Any]], title: str = "suite") -> Table:
    table = Table(title=plain(title))
    for col in (
        "case",
        "fidelity",
        "controller",
        "result",
        "goal",
        "time to goal (s)",
        "max dev (m)",
        "directions",
        "min margin",
        "failed criteria",
    ):
        table.add_column(col, no_wrap=col in ("case", "fidelity"))
    for r in rows:
        table.add_row(
            plain(r["scenario"]),
            r.get("fidelity", "-"),
            r.get("controller", "-"),
            row_result(r),
            fmt(r.get("goal_reached")),
            fmt(r.get("time_to_goal")),
            fmt(r.get("max_deviation")),
            run_lengths([s["direction"] for s in r.get("segments", [])]),
            fmt(min((c["margin"] for c in r.get("criteria", [])), default=None)),
            plain(r.get("failed", "")),
        )
    return table


def closing_lines(results) -> list[str]:
    """One line per run ('PASS  NAME, fidelity F, controller C' with its failing criteria), then the count."""
    lines = []
    for r in results:
        failed = [c.name for c in r.criteria if not c.passed]
        tail = f": failed {', '.join(failed)}" if failed else ""
        members = population.members_text(r)
        tail += f" ({members} pass every criterion)" if members else ""
        lines.append(f"{'PASS' if r.passed else 'FAIL'}  {run_label(r)}{tail}")
    n_pass = sum(r.passed for r in results)
    lines.append(f"{len(results)} run{'s' if len(results) != 1 else ''}, {n_pass} passed, {len(results) - n_pass} failed")
    return lines


def write_json(data: Any, target: str) -> None:
    """Write `data` as JSON to the file `target`, or to standard output for '-'."""
    text = json.dumps(data, indent=2, default=float) + "\n"
    if target == "-":
        try:
            sys.stdout.write(text)
            sys.stdout.flush()  # a full device says so here, where the output is known
        except BrokenPipeError:
            raise  # a closed pipe: the command's rule (exit 141)
        except OSError as exc:
            raise HarnessError(f"--json -: standard output: cannot write: {exc.strerror or exc}") from None
    else:
        write_text(target, text)


TRAJECTORY_SUFFIXES = (".csv", ".parquet")


def trajectory_columns(results: Sequence) -> dict[str, list]:
    """Every control step of each run (runner.RunResults) as columns: `fidelity`, `controller`,
    `phase` (`run`; `coast`: a row of the coast to rest after the stop at the goal, which has
    its time and true pose only), then Trajectory.signals (t, x, y, theta, v, omega, active_segment, xi1 and, where a run's
    level estimates the pose, x_measured, y_measured, theta_measured; where a contract controller
    ran, what it reported, reported_segment and reason; empty for the others),
    then every signal STL requirements speak about that is not among them (`core.signals`:
    heading_error, path_distance, goal_distance, progress, progress_rate, segments_left)."""
    per_run = []
    for r in results:
        signals = r.trajectory.signals(r.case.segments)
        for name, values in run_signals(r.case.segments, r.trajectory).items():
            signals.setdefault(name, values)
        per_run.append((r, signals))
    names: list[str] = []
    for _, signals in per_run:
        names += [n for n in signals if n not in names]
    columns: dict[str, list] = {"fidelity": [], "controller": [], "phase": [], **{n: [] for n in names}}
    pose = ("t", "x", "y", "theta")
    for r, signals in per_run:
        n = len(r.trajectory)
        rest = r.trajectory.rest
        m = 0 if rest is None else len(rest)
        columns["fidelity"] += [r.fidelity] * (n + m)
        columns["controller"] += [r.controller] * (n + m)
        columns["phase"] += ["run"] * n + ["coast"] * m
        for name in names:
            values = signals.get(name)
            columns[name] += [None] * n if values is None else values.tolist()
            # the coast to rest after the stop: the true pose alone (the controller was done)
            columns[name] += rest[:, pose.index(name)].tolist() if m and name in pose else [None] * m
    return columns


def write_trajectory(results: Sequence, target: str | Path) -> Path:
    """Write every control step of `results` to `target`: CSV (floats in full precision, an
    empty cell where a run has no such signal) or Parquet (by its suffix)."""
    target = Path(target)
    columns = trajectory_columns(results)
    with atomic_path(target) as tmp:  # a reader never sees half a file
        if target.suffix.lower() == ".parquet":
            import pyarrow as pa  # heavy (about 0.2 s): only a Parquet output needs it
            import pyarrow.parquet as pq

            pq.write_table(pa.table(columns), tmp)
        else:
            with open(tmp, "w", newline="", encoding="utf-8") as f:
                writer = csv.writer(f)
                writer.writerow(columns)
                for row in zip(*columns.values()):
                    writer.writerow("" if v is None else repr(v) if isinstance(v, float) else v for v in row)
    return target


def comparison_table(case, rows: Sequence):
    """A rich Table: one row per level (analysis.compare.LevelComparison)."""
    table = Table(title=plain(f"{case.name}: fidelity levels against {REFERENCE_LEVEL}"))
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
