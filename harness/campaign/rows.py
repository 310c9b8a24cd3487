"""A campaign's rows: one per (scenario, level, controller) run, and the table they make.

A row is a JSON object: the scenario's `index` and `params`, `fidelity`, `controller`, `engine`,
`error` (a scenario the loader refused, or a run that diverged), the campaign's summary of the
run (`outcome`, `first_failure_segment`, `first_failure_kind`, `directions`, `predicted`,
`seed`, `min_margin`), `same_as` (below) and every field of `run --json` (`scenario`,
`goal_reached`, `segments`, `criteria`, ...). The table (CSV, Parquet) flattens the rows to
scalar columns, each criterion's margin a `margin.<criterion>` column.

A level without noise ignores the seed axis (`SEED_AXIS`): its run of a scenario at the other
seed values is not run again but rebuilt from the first's (`repeat_row`), and `same_as` names
the index of the row it repeats (None on a row that ran).
"""

from __future__ import annotations

import copy
import csv
import io
import json
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from harness.atomic import atomic_path
from harness.cases.levels import DEFAULT_SEED, FIDELITY_LEVELS, is_stochastic
from harness.sim.frames import margin_columns

#: The parameter whose values are noise seeds: only a stochastic level's run depends on it.
SEED_AXIS = "plant.seed"
#: Every parameter only a stochastic level's run reads: the seed, and a population of seeds.
SEED_AXES = (SEED_AXIS, "plant.seeds")

#: Columns of the table after the axes, in order.
COLUMNS = (
    "fidelity",
    "controller",
    "seed",
    "outcome",
    "goal_reached",
    "time_to_goal",
    "directions",
    "predicted",
    "first_failure_segment",
    "first_failure_kind",
    "max_deviation",
    "max_path_distance",
    "distance",
    "passed",
    "members",  # over a population ('2 of 2 seeds', '7 of 8 robots'): the members passing every criterion
    "min_margin",
    "error",
    "same_as",
)
#: After COLUMNS: `margin.<criterion>` for every criterion of any row, in natural order
#: (`direction[2]` before `direction[10]`), as the suite's and the robots' frames name them.


def outcome_of(directions: Sequence[str], goal_reached: bool) -> tuple[str, int | None, str | None]:
    """(outcome, first failure segment, its kind): `goal`; `reversed@k` / `missed@k` /
    `not_reached@k` at the first segment that is not `forward`; `timeout` when every segment
    went forward and the run ended before the goal."""
    if goal_reached:
        return "goal", None, None
    for k, direction in enumerate(directions):
        if direction != "forward":
            return f"{direction}@{k}", k, direction
    return "timeout", None, "timeout"


def run_row(
    index: int,
    params: Mapping[str, Any],
    level: str,
    controller: str,
    engine: str,
    run: Mapping[str, Any],
    plant: Mapping[str, Any],
) -> dict[str, Any]:
    """The row of a run, from its `run --json` object `run` (RunResult.as_dict())."""
    directions = [s["direction"] for s in run["segments"]]
    outcome, segment, kind = outcome_of(directions, bool(run["goal_reached"]))
    margins = {c["name"]: c["margin"] for c in run.get("criteria", ()) if c.get("margin") is not None}
    row = {
        "index": index,
        "params": dict(params),
        "fidelity": level,
        "controller": controller,
        "engine": engine,
        "error": None,
        "outcome": outcome,
        "first_failure_segment": segment,
        "first_failure_kind": kind,
        "directions": " ".join(directions),
        # condition (32) per segment: at the start (segment 0), then at each corner
        "predicted": _predicted(run["segments"]),
        "seed": _field_seed(plant) if is_stochastic(level) else None,
        "min_margin": min(margins.values()) if margins else None,
        "margins": margins,
    }
    row.update({k: v for k, v in run.items() if k not in row})
    return row


def _predicted(segments) -> str | None:
    """Condition (32)'s directions, one per segment (None: a run of a controller it says nothing of)."""
    if any(s["predicted_direction"] is None for s in segments):
        return None
    return " ".join(s["predicted_direction"] for s in segments)


def _field_seed(plant: Mapping[str, Any]) -> int:
    """The noise seed of a run on a stochastic level (mujoco-field) of a case with `plant` overrides."""

    return int(plant.get("seed", DEFAULT_SEED))


def error_row(
    index: int, params: Mapping[str, Any], level: str, controller: str, error: str, engine: str | None = None
) -> dict[str, Any]:
    """The row of a scenario that could not run (`engine` None: the loader refused it) or whose
    run ended in an error on `engine`: the rest of the campaign goes on."""
    return {
        "index": index,
        "params": dict(params),
        "fidelity": level,
        "controller": controller,
        "engine": engine,
        "error": error,
        "outcome": "error",
    }


def scenario_key(params: Mapping[str, Any]) -> tuple:
    """A point's parameters up to the seed axes: the scenario a level without noise runs."""
    return tuple(sorted(((k, v) for k, v in params.items() if k not in SEED_AXES), key=lambda kv: kv[0]))


def repeat_row(row: Mapping[str, Any], index: int, params: Mapping[str, Any], names: Mapping[str, str]) -> dict[str, Any]:
    """Row `row` of a level without noise as the run of scenario `index` at `params` (the same
    scenario at another seed value), which would repeat it to the bit: its outcome, fields and
    error (a run that diverged diverges again) are the same; its own `index`, `params` and
    names (`names`: `scenario`, `source`, the fields that name the scenario) and `same_as`, the
    index of the row it repeats."""
    repeat = copy.deepcopy(dict(row))
    repeat.update(index=index, params=dict(params), same_as=int(row["index"]))
    repeat.update({k: v for k, v in names.items() if k in row})
    return repeat


def row_key(row: Mapping[str, Any]) -> tuple[int, str, str]:
    return int(row["index"]), str(row["fidelity"]), str(row["controller"])


def sort_rows(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Rows in table order: scenario, then level from kinematic up, then controller."""
    order = {name: i for i, name in enumerate(FIDELITY_LEVELS)}
    return sorted((dict(r) for r in rows), key=lambda r: (int(r["index"]), order.get(r["fidelity"], 99), r["controller"]))


def table_axes(axes: Sequence[str]) -> list[str]:
    """The axes that are columns of their own: an axis of controllers is the `controller` column."""
    return [name for name in axes if name != "controller"]


def margin_names(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """The criteria of any row, in natural order: the table's `margin.<criterion>` columns."""
    names = {n for r in rows for n in (r.get("margins") or {})}
    return [c[len("margin.") :] for c in margin_columns(names)]


def table_columns(rows: Sequence[Mapping[str, Any]], axes: Sequence[str]) -> list[str]:
    """The table's columns: index, the axes, COLUMNS, then `margin.<criterion>` (natural order)."""
    return ["index", *table_axes(axes), *COLUMNS, *(f"margin.{n}" for n in margin_names(rows))]


def flat(row: Mapping[str, Any], axes: Sequence[str], names: Sequence[str] = ()) -> dict[str, Any]:
    """The table's columns of a row: index, the axes, COLUMNS, then `margin.<name>` for each of
    `names` (None where the row has no such criterion)."""
    out: dict[str, Any] = {"index": row["index"]}
    for name in table_axes(axes):
        out[name] = row["params"].get(name)
    for name in COLUMNS:
        out[name] = row.get(name)
    margins = row.get("margins") or {}
    for name in names:
        out[f"margin.{name}"] = margins.get(name)
    return out


def to_csv(rows: Sequence[Mapping[str, Any]], axes: Sequence[str]) -> str:
    """The table as CSV text (numbers in repr, so they read back exactly; empty for none)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    names = margin_names(rows)
    writer.writerow(table_columns(rows, axes))
    for row in rows:
        writer.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in flat(row, axes, names).values()])
    return buffer.getvalue()


def write_parquet(rows: Sequence[Mapping[str, Any]], axes: Sequence[str], path) -> bool:
    """Write the table as Parquet; False when pyarrow is not installed."""
    try:
        import pyarrow as pa  # heavy (about 0.2 s): only a Parquet output needs it
        import pyarrow.parquet as pq
    except ImportError:
        return False
    names = margin_names(rows)
    table = [flat(r, axes, names) for r in rows]
    columns = {name: [t[name] for t in table] for name in table_columns(rows, axes)}
    arrays = {}
    for name, values in columns.items():
        try:
            arrays[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError, OverflowError):  # mixed types (numbers and strings), or beyond int64
            arrays[name] = pa.array([None if v is None else str(v) for v in values])

    with atomic_path(path) as tmp:
        pq.write_table(pa.table(arrays), tmp)
    return True


def dumps(row: Mapping[str, Any]) -> str:
    """One journal line."""
    return json.dumps(row, sort_keys=True, default=float)
