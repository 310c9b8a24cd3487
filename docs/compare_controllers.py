"""The controller comparison of docs/findings.md: TFL (its supervisor, and with the corner strategies
rotate and arc), pure pursuit and Regulated Pure Pursuit on the shipped library (`kinematic`, and
`mujoco-field` across its default uncertainty) and on the corner map of
`campaigns/compare_corner_map.yaml` (kinematic): who reverses, who misses (cuts) a waypoint and
by how much, time to goal. Reports outcomes, not case verdicts (every case's `expect` is TFL's).

    tfl-harness sweep campaigns/compare_corner_map.yaml --out sweep-compare_corner_map
    nice python docs/compare_controllers.py --sweep sweep-compare_corner_map --out compare-out

writes `compare-out/runs.json` (one record per run, per robot of a population), prints the
Markdown tables and draws `docs/images/compare_corner_map.png` and `compare_turn_120.png`.
`--from compare-out` redraws from the records without running; `--samples N` sets the robots
per `mujoco-field` run (default 2), `--field-cases all` runs every case there (default: the
left-hand ones, without the two longest, `FIELD_SKIP`).
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from harness.atomic import atomic_path, write_text  # noqa: E402
from harness.cases.loader import SHIPPED_CASES, case_files, parse_case, read_yaml  # noqa: E402
from harness.sim.runner import run_case  # noqa: E402

#: (label, controller name, TFL's corner strategy or None)
CONTROLLERS = [
    ("TFL", "python", "none"),
    ("TFL rotate", "python", "rotate"),
    ("TFL arc", "python", "arc"),
    ("pure pursuit", "pure_pursuit", None),
    ("RPP", "rpp", None),
]
#: Not run on mujoco-field by default: the 80 m run at 1 m/s and the 60-waypoint path (the longest).
FIELD_SKIP = ("paper_fig56_simulation_obtuse", "long_path_60_waypoints")
IMAGES = ROOT / "docs" / "images"


def library() -> list[tuple[str, Path]]:
    """The library's scenarios once each: every case but the _rotate / _arc copies (the strategy is
    the comparison's axis), and the 2-m start, shipped only with a strategy, from its _rotate file."""
    out = []
    for path in case_files(SHIPPED_CASES):
        stem = path.stem
        if stem.endswith("_arc") or (stem.endswith("_rotate") and not stem.startswith("start_2m")):
            continue
        out.append((stem.removesuffix("_rotate"), path))
    return out


def variant(path: Path, corner: str | None, level: str, samples: int):
    data = read_yaml(path)
    if corner is not None:
        ctrl = data["controller"]
        for key in ("rotate_above_deg", "rotate_speed", "rotate_accel", "rotate_until_deg"):
            ctrl.pop(key, None)  # the strategies' defaults, the same on every case
        ctrl["corner"] = corner
    data["fidelity"] = [level]
    data.pop("plant", None)
    data["expect"] = {"goal_reached": True}  # measured, not judged
    if level == "mujoco-field":
        data["plant"] = {"uncertain": "default", "samples": samples}
    return parse_case(data, str(path))


def records(name: str, level: str, label: str, result) -> list[dict]:
    runs = [s.result for s in result.samples] if result.samples else [result]
    out = []
    for robot, run in enumerate(runs):
        m = run.metrics
        directions = [s.direction for s in m.segments]
        # by how much it cut: the closest the robot came to each waypoint it missed, over the whole run
        tr = run.trajectory
        ends = [run.case.path[s.index + 1] for s in m.segments if s.direction == "missed"]
        cuts = [float(np.min(np.hypot(tr.x - ex, tr.y - ey))) for ex, ey in ends]
        out.append(
            {
                "case": name,
                "level": level,
                "controller": label,
                "robot": robot,
                "goal": bool(m.goal_reached),
                "directions": directions,
                "reversed": "reversed" in directions,
                "missed": directions.count("missed"),
                "cut": max(cuts) if cuts else None,
                "max_path_distance": float(m.max_path_distance),
                "time_to_goal": m.time_to_goal,
            }
        )
    return out


def run_all(samples: int, field_cases: str, levels=("kinematic", "mujoco-field")) -> list[dict]:
    rows = []
    for name, path in library():
        for level in levels:
            if level == "mujoco-field" and field_cases != "all" and (name.endswith("_right") or name in FIELD_SKIP):
                continue
            for label, controller, corner in CONTROLLERS:
                case = variant(path, corner, level, samples)
                rows += records(name, level, label, run_case(case, level, controller))
            print(f"{name} {level}", file=sys.stderr, flush=True)
    return rows


def fmt(value, spec=".2f", none="-"):
    return none if value is None else format(value, spec)


def summary_table(rows: list[dict]) -> str:
    """Per level and controller: runs, goals, runs reversing, runs missing a waypoint, the cut and
    the path distance (median, largest), time to goal against TFL's on the runs both reach."""
    lines = [
        "| level | controller | runs | goal reached | reverses | misses a waypoint"
        " | passes a missed waypoint at (median, largest) | largest distance to the path (median, largest)"
        " | time to goal vs TFL (median) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    tfl = {(r["case"], r["level"], r["robot"]): r["time_to_goal"] for r in rows if r["controller"] == "TFL"}
    for level in ("kinematic", "mujoco-field"):
        for label, _, _ in CONTROLLERS:
            mine = [r for r in rows if r["level"] == level and r["controller"] == label]
            if not mine:
                continue
            cuts = [r["cut"] for r in mine if r["cut"] is not None]
            dist = [r["max_path_distance"] for r in mine]
            ratios = [
                r["time_to_goal"] / tfl[k]
                for r in mine
                if r["time_to_goal"] is not None and (k := (r["case"], r["level"], r["robot"])) in tfl and tfl[k]
            ]
            cut = f"{statistics.median(cuts):.2f} m, {max(cuts):.2f} m" if cuts else "-"
            ratio = f"{statistics.median(ratios):.2f} ({len(ratios)} runs)" if ratios else "-"
            lines.append(
                f"| `{level}` | {label} | {len(mine)} | {sum(r['goal'] for r in mine)} | {sum(r['reversed'] for r in mine)}"
                f" | {sum(r['missed'] > 0 for r in mine)} | {cut}"
                f" | {statistics.median(dist):.2f} m, {max(dist):.2f} m | {ratio} |"
            )
    return "\n".join(lines)


def outcome(r: dict) -> str:
    """A run in a word: reversed, not reached (the goal), cut (reached, a waypoint missed), goal."""
    if r["reversed"]:
        return "reversed"
    if not r["goal"]:
        return "no goal"
    return "cut" if r["missed"] else "goal"


def case_table(rows: list[dict], cases: list[str]) -> str:
    """Per case, level and controller: the outcome (over the robots), time to goal, the cut, the path distance."""
    head = "| case | level | " + " | ".join(label for label, _, _ in CONTROLLERS) + " |"
    lines = [head, "|---|---|" + "---|" * len(CONTROLLERS)]
    for case in cases:
        for level in ("kinematic", "mujoco-field"):
            cells = []
            for label, _, _ in CONTROLLERS:
                mine = [r for r in rows if r["case"] == case and r["level"] == level and r["controller"] == label]
                if not mine:
                    cells = []
                    break
                words = sorted({outcome(r) for r in mine})
                times = [r["time_to_goal"] for r in mine if r["time_to_goal"] is not None]
                cut = max((r["cut"] for r in mine if r["cut"] is not None), default=None)
                cell = "/".join(words)
                if times:
                    cell += f" {max(times):.1f} s"
                if cut is not None:
                    cell += f", passes {cut:.2f} m"
                cell += f", {max(r['max_path_distance'] for r in mine):.2f} m off"
                cells.append(cell)
            if cells:
                lines.append(f"| `{case}` | `{level}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ---------------------------------------------------------------- the corner map (the sweep's table)


def sweep_rows(folder: Path) -> list[dict]:
    with open(folder / "table.csv", newline="") as f:
        table = list(csv.DictReader(f))
    out = []
    for row in table:
        corner = row["controller.corner"]
        label = {"none": "TFL", "rotate": "TFL rotate", "arc": "TFL arc"}[corner] if row["controller"] == "python" else None
        if label is None:
            if corner != "none":
                continue  # the corner axis is TFL's: the pursuit runs at rotate and arc repeat those at none
            label = {"pure_pursuit": "pure pursuit", "rpp": "RPP"}[row["controller"]]
        directions = row["directions"].split()
        out.append(
            {
                "turn": float(row["path.corner.turn_deg"]),
                "speed": float(row["controller.speed"]),
                "controller": label,
                "goal": row["goal_reached"] == "True",
                "reversed": "reversed" in directions,
                "missed": directions.count("missed"),
                "max_path_distance": float(row["max_path_distance"]),
                "time_to_goal": float(row["time_to_goal"]) if row["time_to_goal"] else None,
            }
        )
    return out


COLOURS = {"goal": "#2ca02c", "cut": "#98df8a", "no goal": "#303030", "reversed": "#d62728"}
LEGEND = {
    "goal": "goal, every waypoint entered",
    "cut": "goal, a waypoint missed (corner cut)",
    "no goal": "goal not reached",
    "reversed": "reversed on a segment",
}


def draw_map(cells: list[dict], target: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    turns = sorted({c["turn"] for c in cells})
    speeds = sorted({c["speed"] for c in cells})
    step = turns[1] - turns[0]
    fig, axes = plt.subplots(len(CONTROLLERS), 1, figsize=(9, 1.3 + 1.15 * len(CONTROLLERS) * len(speeds) / 2), sharex=True)
    for ax, (label, _, _) in zip(axes, CONTROLLERS):
        for c in (c for c in cells if c["controller"] == label):
            j = speeds.index(c["speed"])
            ax.add_patch(plt.Rectangle((c["turn"] - step / 2, j - 0.5), step, 1, color=COLOURS[outcome(c)], ec="white", lw=0.5))
            dark = outcome(c) in ("no goal", "reversed")
            colour = "white" if dark else "black"
            ax.text(c["turn"], j, f"{c['max_path_distance']:.2f}", ha="center", va="center", fontsize=6, color=colour)
        ax.set_xlim(turns[0] - step / 2, turns[-1] + step / 2)
        ax.set_ylim(-0.5, len(speeds) - 0.5)
        ax.set_yticks(range(len(speeds)), [f"{s:g} m/s" for s in speeds])
        ax.axvline(90, color="black", ls="--", lw=1)
        ax.set_title(label, fontsize=10, loc="left")
    axes[-1].set_xlabel("turn at the corner (deg); in each cell the largest distance to the path (m)")
    fig.legend(handles=[Patch(color=COLOURS[k], label=v) for k, v in LEGEND.items()], loc="lower center", ncol=2, fontsize=8)
    fig.suptitle("One corner (1.5 m legs, r = 0.05 m), kinematic: outcome per controller", fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 0.97))
    with atomic_path(target) as tmp:  # whole or not at all
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def map_summary(cells: list[dict]) -> str:
    lines = [
        "| controller | speed | goal, every waypoint | goal, a waypoint cut | goal not reached | reverses"
        " | from which turn it cuts | reverses from |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, _, _ in CONTROLLERS:
        for speed in sorted({c["speed"] for c in cells}):
            mine = sorted((c for c in cells if c["controller"] == label and c["speed"] == speed), key=lambda c: c["turn"])
            kinds = [outcome(c) for c in mine]
            cut_from = next((c["turn"] for c, k in zip(mine, kinds) if k == "cut"), None)
            rev_from = next((c["turn"] for c, k in zip(mine, kinds) if k == "reversed"), None)
            lines.append(
                f"| {label} | {speed:g} m/s | {kinds.count('goal')} | {kinds.count('cut')} | {kinds.count('no goal')}"
                f" | {kinds.count('reversed')} | {fmt(cut_from, 'g')} | {fmt(rev_from, 'g')} |"
            )
    return "\n".join(lines)


def draw_turn(target: Path, samples: int) -> None:
    """turn_120_left, one panel per controller: the path, its switch circles and the runs, at
    kinematic (top) and on mujoco-field for `samples` robots of its default uncertainty (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = SHIPPED_CASES / "turn_120_left.yaml"
    levels = ("kinematic", "mujoco-field")
    fig, axes = plt.subplots(len(levels), len(CONTROLLERS), figsize=(2.7 * len(CONTROLLERS), 6.4))
    for row, level in zip(axes, levels):
        for ax, (label, controller, corner) in zip(row, CONTROLLERS):
            case = variant(path, corner, level, samples)
            result = run_case(case, level, controller)
            runs = [s.result for s in result.samples] if result.samples else [result]
            px, py = zip(*case.path)
            ax.plot(px, py, color="0.6", lw=1)
            for x, y in case.path[1:]:
                ax.add_patch(plt.Circle((x, y), case.controller.switch_radius, fill=False, color="0.3", lw=0.8))
            for run in runs:
                ax.plot(run.trajectory.x, run.trajectory.y, color="#1f77b4", lw=1.0, alpha=0.8)
            goals = sum(r.metrics.goal_reached for r in runs)
            words = sorted({" ".join(s.direction for s in r.metrics.segments) for r in runs})
            ax.set_title(f"{label}, {level}\n{'; '.join(words)}\ngoal: {goals} of {len(runs)}", fontsize=8)
            ax.set_xlim(-0.2, 2.0)
            ax.set_ylim(-0.6, 1.6)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=7)
    fig.suptitle(
        f"turn_120_left (120 deg, 0.2 m/s, r = 0.05 m): kinematic, and {samples} robots on mujoco-field"
        " (a reversing run leaves the panel)",
        fontsize=10,
    )
    fig.tight_layout()
    with atomic_path(target) as tmp:  # whole or not at all
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sweep", type=Path, help="the output folder of tfl-harness sweep campaigns/compare_corner_map.yaml")
    parser.add_argument("--out", type=Path, default=Path("compare-out"), help="where runs.json goes")
    parser.add_argument("--from", dest="source", type=Path, help="a folder with runs.json: redraw without running")
    parser.add_argument("--samples", type=int, default=2, help="robots per mujoco-field run (default 2)")
    parser.add_argument("--field-cases", choices=["left", "all"], default="left")
    args = parser.parse_args(argv)
    if args.source:
        rows = json.loads((args.source / "runs.json").read_text())
    else:
        rows = run_all(args.samples, args.field_cases)
        args.out.mkdir(parents=True, exist_ok=True)
        write_text(args.out / "runs.json", json.dumps(rows, indent=0))
    print(summary_table(rows))
    print()
    shown = [n for n, _ in library() if not n.endswith("_right") and n not in ("turn_030_left", "turn_089_left", "turn_091_left")]
    print(case_table(rows, shown))
    if args.sweep:
        cells = sweep_rows(args.sweep)
        print()
        print(map_summary(cells))
        draw_map(cells, IMAGES / "compare_corner_map.png")
    draw_turn(IMAGES / "compare_turn_120.png", args.samples)
    return 0


if __name__ == "__main__":
    sys.exit(main())
