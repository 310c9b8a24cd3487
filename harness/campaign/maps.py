"""A campaign's map and summary: where the controller works, and how condition (32) and the levels agree.

`map.png`: the outcome of every run over the first two axes, a colour per outcome (goal,
reversed / missed / not reached at segment k, timeout, error), and condition (32)'s boundary
dashed over it: the zero of its margin for the scenario as specified (the robot at its start
heading, then settled on each incoming leg), interpolated between cells, so a corner's line lies
on 90 deg and a start heading's on +-90 deg. One panel per level and per combination of the
further axes of a grid, a last column with the cells where a level's outcome differs from
`kinematic`'s. Noise seeds (`plant.seed` as a further axis) share a cell: it shows most seeds'
outcome, hatched where they disagree; a level without noise is drawn once (see `plan_map`).

`summary`: condition (32) against the simulation, per level: every segment a run drove (it
was activated), its predicted direction (at activation) against the observed one; and each
level's outcomes against `kinematic`'s on the same scenarios. With a seed axis, a level without
noise counts each scenario once (its runs at each seed value are one run repeated), the seeded
level each run (one per seed), compared with kinematic seed by seed (see `summarize`).
"""

from __future__ import annotations

import itertools
import json
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness.atomic import atomic_path, write_text

# SEED_AXIS: when it is a further axis of a grid, its runs of one scenario share a cell (see `plan_map`)
from harness.campaign.rows import SEED_AXIS, scenario_key
from harness.campaign.spec import Campaign
from harness.cases.parameters import UNITS as PARAMETER_UNITS
from harness.cases.parameters import label as parameter_label
from harness.cases.parameters import words
from harness.core.geometry import wrap_angle

#: Units of the parameters a campaign sweeps (by the last part of the dotted name).
UNITS = PARAMETER_UNITS
OBSERVED = ("forward", "reversed", "missed", "not_reached")
PREDICTED = ("forward", "reversed")


def axis_label(name: str) -> str:
    """'turn at the corner (deg)': the parameter in words and its unit (`cases.parameters`)."""
    return parameter_label(name)


def _short(name: str) -> str:
    return name.rsplit(".", 1)[-1]


def _value_text(name: str, value: Any) -> str:
    unit = UNITS.get(_short(name))
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return f"{text} {unit}" if unit and isinstance(value, (int, float)) else text


def outcome_colour(outcome: str):
    """A colour per outcome: green goal; reds reversed, blues missed, greys not reached, by segment."""
    import matplotlib  # heavy (0.3-0.5 s): imported only when a figure is drawn

    if outcome == "goal":
        return "#2ca02c"
    if outcome == "timeout":
        return "#f0c419"
    if outcome == "error":
        return "#000000"
    kind, _, k = outcome.partition("@")
    shade = min(int(k or 0), 5) / 6.0
    cmap = {"reversed": "Reds_r", "missed": "Blues_r", "not_reached": "Greys_r"}.get(kind, "Purples_r")
    return matplotlib.colormaps[cmap](0.15 + 0.5 * shade)


def _outcome_order(outcome: str) -> tuple:
    kind, _, k = outcome.partition("@")
    order = {"goal": 0, "timeout": 1, "missed": 2, "reversed": 3, "not_reached": 4, "error": 5}
    return order.get(kind, 6), int(k or 0)


def _positions(values: Sequence[Any]) -> tuple[np.ndarray, list[Any], bool]:
    """Plot coordinates of an axis's values: the numbers themselves, or indices for other values."""
    distinct = list(dict.fromkeys(values))
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in distinct)
    if numeric:
        return np.array(sorted(distinct), dtype=float), sorted(distinct), True
    return np.arange(len(distinct), dtype=float), distinct, False


def _edges(centres: np.ndarray) -> np.ndarray:
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


#: Colours of the disagreement panel (none of them an outcome's): the levels agree, then one per
#: set of levels that differ from the reference, in the order the sets occur.
AGREE_COLOUR = "#f2f2f2"
DIFFER_COLOURS = ("#ff9f1c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")
SEEDS_HATCH = "xxx"


@dataclass(frozen=True)
class Panel:
    """One panel of a map: `column` (a level, or "disagreement") over the scenarios of `facet`
    (the values of the plan's facet axes), at `row`, `col` of the figure."""

    row: int
    col: int
    column: str
    facet: tuple[Any, ...]


@dataclass(frozen=True)
class MapPlan:
    """The panels of a map.

    Several levels: a row of panels per combination of `facet_axes` (the further axes of a grid
    with more than one value), a column per level and a last one of disagreements with
    `reference`. One level: its panels wrapped, a column per value of the last facet axis.
    Further axes of one value are no facet: `constants` names them (the figure's title).
    `pooled_axis` (the seed axis, a further axis of a grid) is no facet either: a cell of a level's
    panel holds every seed's run of its scenario, coloured by most seeds' outcome and hatched
    where the seeds disagree. A level that takes no seed (kinematic, mujoco) has the same run for
    every seed: one panel, not one per seed.
    """

    facet_axes: tuple[str, ...]
    constants: tuple[tuple[str, Any], ...]
    pooled_axis: str | None
    reference: str | None
    panels: tuple[Panel, ...]

    @property
    def shape(self) -> tuple[int, int]:
        return max(p.row for p in self.panels) + 1, max(p.col for p in self.panels) + 1


def plan_map(campaign: Campaign, levels: Sequence[str]) -> MapPlan:
    """The panels `draw_map` draws for `campaign` run on `levels` (see MapPlan)."""
    names = campaign.axis_names
    further = names[2:] if campaign.sample == "grid" else ()
    pooled = SEED_AXIS if SEED_AXIS in further else None
    grids = {n: campaign.axes[names.index(n)].grid() for n in further if n != pooled}
    facet_axes = tuple(n for n, values in grids.items() if len(values) > 1)
    constants = tuple((n, values[0]) for n, values in grids.items() if len(values) == 1)
    facets = list(itertools.product(*(grids[n] for n in facet_axes))) or [()]
    if len(levels) > 1:
        reference = "kinematic" if "kinematic" in levels else levels[0]
        columns = (*levels, "disagreement")
        panels = [Panel(r, c, column, facet) for r, facet in enumerate(facets) for c, column in enumerate(columns)]
    else:
        reference = None
        width = len(grids[facet_axes[-1]]) if facet_axes else 1
        width = width if width <= 4 else min(3, len(facets))
        panels = [Panel(k // width, k % width, levels[0], facet) for k, facet in enumerate(facets)]
    return MapPlan(facet_axes, constants, pooled, reference, tuple(panels))


def settled_margin_deg(case: Any) -> float:
    """Condition (32)'s margin (deg) on the worst segment of `case`, for a robot that starts at its
    initial heading and arrives settled on each incoming leg: 90 minus the heading error at each
    activation (`metrics.evaluate`'s heading_margin_deg), positive exactly where
    `metrics.predict_direction` says forward on every segment. It is linear in a turn angle and
    in the start heading, so where it crosses zero between two cells is the boundary itself
    (90 deg for a corner), not the midpoint between the cells."""
    heading = case.initial_state.heading
    worst = math.inf
    for seg in case.segments:
        worst = min(worst, 90.0 - abs(math.degrees(wrap_angle(heading - seg.heading))))
        heading = seg.heading
    return worst


def scenario_margins(campaign: Campaign, params: Mapping[int, Mapping[str, Any]]) -> dict[int, float]:
    """`settled_margin_deg` of each scenario (index -> params), nan for one the loader refuses."""
    out = {}
    for index, values in params.items():
        scenario = campaign.scenario(index, values)
        out[index] = settled_margin_deg(scenario.case) if scenario.ok else math.nan
    return out


def condition_boundary(xs: np.ndarray, ys: np.ndarray, margin: np.ndarray) -> list[np.ndarray]:
    """The lines (arrays of x, y points) where condition (32) changes its prediction: the zero
    level of `margin` (deg, shape len(ys) x len(xs), nan where unknown) over the cell centres xs,
    ys, linearly interpolated, carried straight out to the cells' outer edges."""
    import contourpy  # matplotlib's own contouring library: imported with it, only when a map is drawn

    ex, ey = _edges(xs), _edges(ys)
    cx = np.concatenate([[ex[0]], xs, [ex[-1]]])
    cy = np.concatenate([[ey[0]], ys, [ey[-1]]])
    padded = np.ma.masked_invalid(np.pad(np.asarray(margin, dtype=float), 1, mode="edge"))
    if padded.count() == 0:
        return []
    lines = contourpy.contour_generator(cx, cy, padded, line_type="Separate").lines(0.0)
    return [np.asarray(line) for line in lines if len(line) > 1]


#: At most this many round-angle ticks on an axis (beyond: matplotlib's own).
MAX_ANGLE_TICKS = 24


def _angle_ticks(axis: Any, name: str, values: np.ndarray) -> None:
    """Ticks of an angle axis at round angles (90 deg, pi/2 among them: condition (32)'s)."""
    unit = UNITS.get(_short(name))
    span = float(values.max() - values.min()) if len(values) else 0.0
    if span > MAX_ANGLE_TICKS * (30.0 if unit == "deg" else 0.5 * math.pi):
        return  # more round angles than a figure shows: matplotlib's own ticks
    if unit == "deg" and span >= 120.0:
        axis.set_ticks(np.arange(math.ceil(values.min() / 30.0), math.floor(values.max() / 30.0) + 1) * 30.0)
    elif unit == "rad" and span >= math.pi:
        low, high = values.min() / (0.5 * math.pi), values.max() / (0.5 * math.pi)
        quarters = np.arange(math.ceil(low - 1e-9), math.floor(high + 1e-9) + 1)
        names = {-2: "-\u03c0", -1: "-\u03c0/2", 0: "0", 1: "\u03c0/2", 2: "\u03c0"}
        axis.set_ticks(quarters * 0.5 * math.pi, [names.get(int(q), f"{q:g}\u03c0/2") for q in quarters])


def _cell(outcomes: Sequence[str]) -> tuple[str, bool]:
    """The outcome a cell shows for the runs of one scenario (one per seed), and whether they
    disagree: most runs' outcome; on a tie the worse (a seed that fails is not hidden)."""
    counts = Counter(outcomes)
    top = max(counts.values())
    shown = max((o for o, n in counts.items() if n == top), key=_outcome_order)
    return shown, len(counts) > 1


def _seeds_text(seeds: Sequence[Any]) -> str:
    seeds = [str(s) for s in sorted(set(seeds))]
    return "seed " + seeds[0] if len(seeds) == 1 else "seeds " + ", ".join(seeds[:-1]) + " and " + seeds[-1]


def map_figure(campaign: Campaign, rows: Sequence[Mapping[str, Any]], levels: Sequence[str]):
    """The campaign's map (see the module's docstring) as a matplotlib figure."""
    import matplotlib  # heavy (0.3-0.5 s): imported only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy (0.3-0.5 s): imported only when a figure is drawn
    from matplotlib.colors import ListedColormap  # heavy (0.3-0.5 s): imported only when a figure is drawn
    from matplotlib.patches import Patch, Rectangle  # heavy (0.3-0.5 s): imported only when a figure is drawn

    plan = plan_map(campaign, levels)
    names = campaign.axis_names
    xname = names[0]
    yname = names[1] if len(names) > 1 else None
    grid = campaign.sample == "grid"
    by_key = {(r["index"], r["fidelity"]): r for r in rows}
    indices = sorted({r["index"] for r in rows})
    params = {r["index"]: r["params"] for r in rows}
    margins = scenario_margins(campaign, params)
    outcomes = sorted({r["outcome"] for r in rows}, key=_outcome_order)
    code = {o: i for i, o in enumerate(outcomes)}
    cmap = ListedColormap([outcome_colour(o) for o in outcomes])

    # scenarios up to the pooled (seed) axis: the runs one cell holds
    groups: dict[tuple, list[int]] = {}
    for i in indices:
        key = tuple((n, params[i].get(n)) for n in names if n != plan.pooled_axis)
        groups.setdefault(key, []).append(i)
    cells = list(groups.values())

    xpos, xvals, xnum = _positions([params[g[0]][xname] for g in cells])
    ypos, yvals, ynum = _positions([params[g[0]][yname] for g in cells] if yname else [0.0] * len(cells))
    xmap = dict(zip(xvals, xpos))
    ymap = dict(zip(yvals, ypos))

    differ_sets: list[frozenset] = []
    hatched_any = False
    rows_n, cols_n = plan.shape
    fig, axes = plt.subplots(
        rows_n, cols_n, figsize=(4.2 * cols_n + 0.8, 3.3 * rows_n + 1.0), squeeze=False, layout="constrained"
    )
    for ax in axes.flat[len(plan.panels) :]:  # a wrapped single level's last row may be short
        ax.set_visible(False)
    for panel in plan.panels:
        column, facet = panel.column, panel.facet
        ax = axes[panel.row][panel.col]
        members = [g for g in cells if all(params[g[0]].get(n) == v for n, v in zip(plan.facet_axes, facet))]
        px = np.array([xmap[params[g[0]][xname]] for g in members])
        py = np.array([ymap[params[g[0]][yname]] for g in members]) if yname else np.zeros(len(members))
        values, hatched = [], []
        if column == "disagreement":
            others = [lv for lv in levels if lv != plan.reference]
            for g in members:
                every, some = set(), set()
                for lv in others:
                    pairs = [(by_key.get((i, plan.reference)), by_key.get((i, lv))) for i in g]
                    diff = [a["outcome"] != b["outcome"] for a, b in pairs if a and b]
                    if any(diff):
                        some.add(lv)
                    if diff and all(diff):
                        every.add(lv)
                found = frozenset(some)
                if found and found not in differ_sets:
                    differ_sets.append(found)
                values.append(float(differ_sets.index(found) + 1) if found else 0.0)
                hatched.append(some != every)
            title = f"levels whose outcome differs from {plan.reference}'s"
            if plan.pooled_axis:
                title += "\n(seed by seed; hatched: on some seeds only)"
            colour, vmax = ListedColormap([AGREE_COLOUR, *DIFFER_COLOURS]), len(DIFFER_COLOURS)
        else:
            seeds, n_split = set(), 0
            for g in members:
                runs = [by_key[(i, column)] for i in g if (i, column) in by_key]
                seeds.update(run.get("seed") for run in runs if run.get("seed") is not None)
                if not runs:
                    values.append(math.nan)
                    hatched.append(False)
                    continue
                shown, split = _cell([run["outcome"] for run in runs])
                values.append(float(code[shown]))
                hatched.append(split)
                n_split += split
            title = column
            if seeds:
                title += f", {_seeds_text(seeds)}"
            if plan.pooled_axis and (seeds or n_split):
                title += f"\nseeds disagree on {n_split} of {len(members)} scenarios (hatched)"
            colour, vmax = cmap, len(outcomes) - 1
        hatched_any = hatched_any or any(hatched)
        pred = np.array([margins.get(g[0], math.nan) for g in members])
        if grid:
            image = np.full((len(ypos), len(xpos)), np.nan)
            margin = np.full((len(ypos), len(xpos)), np.nan)
            xi = {v: k for k, v in enumerate(xpos)}
            yi = {v: k for k, v in enumerate(ypos)}
            ex, ey = _edges(xpos), _edges(ypos)
            for x, y, v, m, h in zip(px, py, values, pred, hatched):
                image[yi[y], xi[x]] = v
                margin[yi[y], xi[x]] = m
                if h:
                    k, j = xi[x], yi[y]
                    box = Rectangle((ex[k], ey[j]), ex[k + 1] - ex[k], ey[j + 1] - ey[j], fill=False, lw=0.8, ec="k")
                    box.set(hatch=SEEDS_HATCH, zorder=3)  # over the mesh and the boundary
                    ax.add_patch(box)
            ax.pcolormesh(ex, ey, np.ma.masked_invalid(image), cmap=colour, vmin=-0.5, vmax=vmax + 0.5)
            for line in condition_boundary(xpos, ypos, margin):
                ax.plot(line[:, 0], line[:, 1], color="k", lw=1.6, ls="--")
        else:
            ax.scatter(px, py, c=values, cmap=colour, vmin=-0.5, vmax=vmax + 0.5, s=14, marker="s", linewidths=0)
            ok = np.isfinite(pred)
            if ok.sum() > 3 and np.nanmin(pred) < 0.0 < np.nanmax(pred):
                try:
                    ax.tricontour(px[ok], py[ok], pred[ok], levels=[0.0], colors="k", linewidths=1.6, linestyles="--")
                except (ValueError, RuntimeError):  # collinear points: no triangulation
                    pass
        facet_text = ", ".join(f"{words(n)} = {_value_text(n, v)}" for n, v in zip(plan.facet_axes, facet))
        if column != "disagreement":
            shown = Counter(outcomes[int(v)] for v in values if not math.isnan(v))
            tally = ", ".join(f"{o.replace('@', ' at seg. ')}: {shown[o]}" for o in outcomes if shown[o])
            title += f"\n{tally} scenarios" if tally else ""
        ax.set_title(title + (f"\n{facet_text}" if facet_text else ""), fontsize=9)
        ax.set_xlabel(axis_label(xname), fontsize=8)
        ax.set_ylabel(axis_label(yname) if yname else "", fontsize=8)
        if not xnum:
            ax.set_xticks(xpos, [str(v) for v in xvals], fontsize=7)
            ax.set_xlim(-0.5, len(xpos) - 0.5)
        if yname and not ynum:
            ax.set_ylim(-0.5, len(ypos) - 0.5)
        if yname and not ynum or (yname and len(ypos) <= 8):
            ax.set_yticks(ypos, [f"{v:g}" if isinstance(v, float) else str(v) for v in yvals], fontsize=7)
        if not yname:
            ax.set_yticks([])
        if xnum:
            _angle_ticks(ax.xaxis, xname, xpos)
        if yname and ynum and len(ypos) > 8:
            _angle_ticks(ax.yaxis, yname, ypos)
        ax.tick_params(labelsize=7)
    totals = Counter(r["outcome"] for r in rows)
    handles = [Patch(color=outcome_colour(o), label=f"{o.replace('@', ' at segment ')} ({totals[o]} runs)") for o in outcomes]
    handles.append(
        plt.Line2D(
            [],
            [],
            color="k",
            ls="--",
            lw=1.6,
            label="condition (32)'s boundary (from the start heading, then settled on each leg)",
        )
    )
    if hatched_any:
        label = "seeds disagree (colour: most seeds' outcome, a tie the worse)"
        handles.append(Patch(fc="white", ec="k", hatch=SEEDS_HATCH, label=label))
    if plan.reference:
        handles.append(Patch(color=AGREE_COLOUR, label=f"same outcome as {plan.reference}"))
        handles += [
            Patch(color=DIFFER_COLOURS[k], label="differs: " + ", ".join(lv for lv in levels if lv in found))
            for k, found in enumerate(differ_sets)
        ]
    constants = ", ".join(f"{words(n)} = {_value_text(n, v)}" for n, v in plan.constants)
    settings = [] if "controller" in names else [f"controller {campaign.controller}"]
    if CORNER_AXIS not in names:
        settings.append(f"corner strategy {(campaign.base.get('controller') or {}).get('corner') or 'none'}")
    if constants:
        settings.append(constants)
    fig.suptitle(f"campaign {campaign.name}: outcome per scenario ({', '.join(settings)})", fontsize=11)
    fig.legend(
        handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=min(3, len(handles)), fontsize=8, frameon=False
    )
    return fig


def draw_map(campaign: Campaign, rows: Sequence[Mapping[str, Any]], levels: Sequence[str], path: Path) -> None:
    """Write the campaign's map (see the module's docstring) to `path`."""
    import matplotlib.pyplot as plt  # heavy (0.3-0.5 s): imported only when a figure is drawn

    fig = map_figure(campaign, rows, levels)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)


def _scenario_of(row: Mapping[str, Any]) -> tuple:
    """The scenario a row ran, up to the seed: its parameters other than `SEED_AXIS`."""
    return scenario_key(row["params"])


def _seed_of(row: Mapping[str, Any]) -> Any:
    """The noise seed of a run of a seeded level (an error row has none: its seed axis value)."""
    return row["seed"] if row.get("seed") is not None else row["params"].get(SEED_AXIS)


def _same_run(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    return (a["outcome"], a.get("directions"), a.get("predicted")) == (b["outcome"], b.get("directions"), b.get("predicted"))


def counted_runs(rows: Sequence[Mapping[str, Any]], level: str, seeded: bool) -> tuple[list[Mapping[str, Any]], int]:
    """The runs of `level` the summary counts, and how many scenarios' repeats differ.

    A seeded level (its rows carry a `seed`: mujoco-field) counts every run, one per seed. A level
    without noise ignores the seed axis: its runs of one scenario at each seed value are the same
    run, counted once (the first, by index); the second number counts the scenarios whose
    repeats differ all the same (outcome, directions or prediction), which would be a bug."""
    runs = [r for r in rows if r["fidelity"] == level]
    if seeded:
        return runs, 0
    first: dict[tuple, Mapping[str, Any]] = {}
    differ: set[tuple] = set()
    for r in sorted(runs, key=lambda r: r["index"]):
        key = _scenario_of(r)
        if key not in first:
            first[key] = r
        elif not _same_run(first[key], r):
            differ.add(key)
    return list(first.values()), len(differ)


CORNER_AXIS = "controller.corner"


def _strategy(row: Mapping[str, Any], default: str) -> str:
    """The corner strategy a row ran with: its axis value, else the campaign's base case's."""
    return str(row.get("params", {}).get(CORNER_AXIS, default) or "none")


def expectation_counts(rows: Sequence[Mapping[str, Any]], levels: Sequence[str]) -> dict[str, dict[str, int]]:
    """Per level: the runs whose campaign `expect` holds, fails, or that ended with an error."""
    out = {}
    for level in levels:
        mine = [r for r in rows if r["fidelity"] == level]
        errors = sum(1 for r in mine if r.get("error"))
        holds = sum(1 for r in mine if not r.get("error") and r.get("passed") is True)
        out[level] = {"runs": len(mine), "holds": holds, "fails": len(mine) - errors - holds, "errors": errors}
    return out


def summarize(
    rows: Sequence[Mapping[str, Any]],
    levels: Sequence[str],
    expect: Mapping[str, Any] | None = None,
    corner: str = "none",
) -> dict[str, Any]:
    """Condition (32) against the simulation per level, and each level against kinematic; the
    runs that hold and fail the campaign's `expect` per level (every row of the table).

    What is counted: a scenario is a point of the campaign up to the seed axis (`plant.seed`).
    A level without noise counts each scenario once whatever the seed axis (see
    `counted_runs`); the seeded level counts its runs, one per seed. Against kinematic, a level
    without noise is compared scenario by scenario, the seeded one run by run: each seed's run
    against kinematic's run of the same scenario (as the map's disagreement panel)."""
    seeded = {r["fidelity"] for r in rows if r.get("seed") is not None}
    scenarios = {_scenario_of(r) for r in rows}
    seed_values = sorted({r["params"][SEED_AXIS] for r in rows if SEED_AXIS in r["params"]})
    counting: dict[str, dict[str, Any]] = {}
    counted: dict[str, list[Mapping[str, Any]]] = {}
    for level in levels:
        runs, differ = counted_runs(rows, level, level in seeded)
        counted[level] = runs
        counting[level] = {
            "seeded": level in seeded,
            "unit": "run" if level in seeded else "scenario",
            "rows": sum(1 for r in rows if r["fidelity"] == level),
            "counted": len(runs),
            "scenarios": len({_scenario_of(r) for r in runs}),
            "seeds": sorted({_seed_of(r) for r in runs if _seed_of(r) is not None}) if level in seeded else [],
            "repeats_differ": differ,
        }
    condition: dict[str, dict[str, dict[str, int]]] = {}
    by_strategy: dict[str, dict[str, dict[str, dict[str, int]]]] = {}
    strategy_runs: dict[str, dict[str, int]] = {}
    strategies = sorted({_strategy(r, corner) for r in rows}, key=lambda s: (s != "none", s))
    for level in levels:
        counts = Counter()
        per: dict[str, Counter] = {s: Counter() for s in strategies}
        for r in counted[level]:
            if r.get("error"):
                continue
            for s in r["segments"]:
                if s.get("activated_at") is not None and s.get("predicted_direction") is not None:
                    counts[(s["predicted_direction"], s["direction"])] += 1
                    per[_strategy(r, corner)][(s["predicted_direction"], s["direction"])] += 1
        condition[level] = {p: {o: counts[(p, o)] for o in OBSERVED} for p in PREDICTED}
        by_strategy[level] = {k: {p: {o: c[(p, o)] for o in OBSERVED} for p in PREDICTED} for k, c in per.items()}
        strategy_runs[level] = dict(Counter(_strategy(r, corner) for r in counted[level] if not r.get("error")))
    versus: dict[str, dict[str, Any]] = {}
    ref = {r["index"]: r for r in rows if r["fidelity"] == "kinematic"}
    for level in levels:
        if level == "kinematic" or not ref:
            continue
        by_run = level in seeded or "kinematic" in seeded
        pairs = [(ref[r["index"]], r) for r in counted[level] if r["index"] in ref]
        same = sum(a["outcome"] == b["outcome"] for a, b in pairs)
        table = Counter((a["outcome"].partition("@")[0], b["outcome"].partition("@")[0]) for a, b in pairs)
        entry: dict[str, Any] = {
            "unit": "run" if by_run else "scenario",
            "compared": len(pairs),
            "scenarios": len({_scenario_of(b) for _, b in pairs}),
            "same_outcome": same,
            "confusion": {f"{a} -> {b}": n for (a, b), n in sorted(table.items())},
        }
        if by_run:
            per_seed: dict[str, dict[str, int]] = {}
            differs: dict[tuple, list[bool]] = {}
            for a, b in pairs:
                seed = per_seed.setdefault(str(_seed_of(b)), {"compared": 0, "same_outcome": 0})
                seed["compared"] += 1
                seed["same_outcome"] += a["outcome"] == b["outcome"]
                differs.setdefault(_scenario_of(b), []).append(a["outcome"] != b["outcome"])
            entry["per_seed"] = per_seed
            entry["scenarios_differing"] = {
                "on_some_seed": sum(any(d) for d in differs.values()),
                "on_every_seed": sum(all(d) for d in differs.values()),
            }
        versus[level] = entry
    errors = sum(1 for r in rows if r.get("error"))
    return {
        "runs": len(rows),
        "errors": errors,
        "scenarios": len(scenarios),
        "seed_axis": SEED_AXIS if seed_values else None,
        "seed_values": seed_values,
        "counting": counting,
        "condition_32": condition,
        "condition_32_by_corner": by_strategy,
        "corner_runs": strategy_runs,
        "corner_strategies": strategies,
        "versus_kinematic": versus,
        "expect": dict(expect) if expect is not None else None,
        "expectation": expectation_counts(rows, levels),
    }


def _count_text(n: int, one: str) -> str:
    return f"{n} {one}" + ("" if n == 1 else "s")


def _what_counted(c: Mapping[str, Any]) -> str:
    """How a level's table counts: 'over seeds 0 and 1: 296 runs of 148 scenarios', '148 scenarios'."""
    if c["seeded"]:
        seeds = f"over {_seeds_text(c['seeds'])}: " if c["seeds"] else ""
        return f"{seeds}{_count_text(c['counted'], 'run')} of {_count_text(c['scenarios'], 'scenario')}"
    return _count_text(c["counted"], "scenario")


def summary_text(summary: Mapping[str, Any]) -> str:
    """The summary as plain text tables, each saying what it counts."""
    lines = [f"{summary['runs']} runs, {summary['errors']} errors (scenarios refused or diverged)"]
    counting = summary["counting"]
    if summary["seed_values"]:
        values = summary["seed_values"]
        shown = ", ".join(str(v) for v in values) if len(values) <= 6 else f"{values[0]} to {values[-1]}"
        lines.append(
            f"{_count_text(summary['scenarios'], 'scenario')} (the campaign's points up to {summary['seed_axis']}), "
            f"{summary['seed_axis']} taking {len(values)} values ({shown})."
        )
        repeated = [lv for lv, c in counting.items() if not c["seeded"] and c["rows"] > c["counted"]]
        if repeated:
            one = len(repeated) == 1
            lines.append(
                f"{' and '.join(repeated)} take{'s' if one else ''} no seed: {'its' if one else 'their'} runs of a "
                "scenario at each seed value are one run repeated, counted once below."
            )
        noisy = [lv for lv, c in counting.items() if c["seeded"]]
        if noisy:
            lines.append(f"{' and '.join(noisy)}: every run counted, one per seed.")
        for level, c in counting.items():
            if c["repeats_differ"]:
                lines.append(
                    f"WARNING: {level}'s runs differ between seed values on "
                    f"{_count_text(c['repeats_differ'], 'scenario')} although it takes no seed."
                )
    lines.append("")
    lines += expectation_lines(summary)
    lines.append("")
    strategies = summary.get("corner_strategies") or ["none"]
    by_corner = summary.get("condition_32_by_corner") or {}
    lines.append(
        "Condition (32) is the paper's prediction for its supervisor with no corner strategy: a segment is driven "
        "forward iff the heading, when the segment becomes active, lies within 90 deg of it."
    )
    if strategies != ["none"]:
        lines.append(
            "A corner strategy (rotate, arc) turns the robot toward the new segment before the law drives it, so a "
            "segment predicted reversed that goes forward is the strategy working, not a disagreement: each strategy "
            "gets its own table below."
        )
    lines.append("")
    for level, table in summary["condition_32"].items():
        tables = [(None, table)] if strategies == ["none"] else [(k, by_corner[level][k]) for k in strategies]
        for strategy, t in tables:
            what = "" if strategy is None else f", corner strategy {strategy}"
            counted_text = _what_counted(counting[level])
            if strategy is not None:
                n = (summary.get("corner_runs") or {}).get(level, {}).get(strategy, 0)
                counted_text = f"{_count_text(n, counting[level]['unit'])} with {strategy}, of {counted_text}"
            lines.append(
                f"condition (32) against {level}{what} ({counted_text}): segments driven, predicted (rows) vs observed (columns)"
            )
            lines.append(f"{'':>18}" + "".join(f"{o:>13}" for o in OBSERVED))
            for p in PREDICTED:
                lines.append(f"{'predicted ' + p:>18}" + "".join(f"{t[p][o]:>13}" for o in OBSERVED))
            lines.append(_agreement_line(t, strategy))
            lines.append("")
    for level, v in summary["versus_kinematic"].items():
        n = v["compared"]
        pct = f" ({100.0 * v['same_outcome'] / n:.1f} %)" if n else ""
        if v["unit"] == "run":
            lines.append(
                f"{level} against kinematic, seed by seed (each run against kinematic's run of its scenario): "
                f"same outcome on {v['same_outcome']} of {n} runs{pct}"
            )
            seeds = "; ".join(f"seed {s}: {c['same_outcome']} of {c['compared']}" for s, c in v["per_seed"].items())
            differing = v["scenarios_differing"]
            lines.append(f"    {seeds}")
            lines.append(
                f"    differs on some seed in {differing['on_some_seed']} of {_count_text(v['scenarios'], 'scenario')}, "
                f"on every seed in {differing['on_every_seed']}"
            )
        else:
            lines.append(f"{level} against kinematic: same outcome on {v['same_outcome']} of {n} scenarios{pct}")
        for pair, count in v["confusion"].items():
            lines.append(f"    kinematic {pair}: {count}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def _agreement_line(table: Mapping[str, Mapping[str, int]], strategy: str | None) -> str:
    agree = table["forward"]["forward"] + table["reversed"]["reversed"]
    total = sum(sum(v.values()) for v in table.values())
    pct = f" ({100.0 * agree / total:.1f} %)" if total else ""
    if strategy in (None, "none"):
        return f"agreement: {agree} of {total} segments{pct}"
    turned = table["reversed"]["forward"]
    failed = total - table["forward"]["forward"] - turned
    return (
        f"with {strategy}: {turned} segments predicted reversed went forward (the strategy turned the robot first); "
        f"{table['forward']['forward']} predicted forward went forward; {failed} segments not driven forward"
    )


def expectation_lines(summary: Mapping[str, Any]) -> list[str]:
    """'expect {goal_reached: true}: kinematic: holds on 285 of 584 runs, fails on 299 (0 errors)'."""
    counts = summary.get("expectation") or {}
    if not counts:
        return []
    expect = summary.get("expect")
    shown = ", ".join(f"{k}: {json.dumps(v)}" for k, v in expect.items()) if expect else "the scenarios' expect"
    lines = [f"the campaign's expect ({{{shown}}}), per level (every run of the table):"]
    for level, c in counts.items():
        verdict = "all hold" if c["fails"] == 0 and c["errors"] == 0 else "FAILS"
        lines.append(
            f"    {level}: holds on {c['holds']} of {c['runs']} runs, fails on {c['fails']}, {c['errors']} errors: {verdict}"
        )
    return lines


def write_summary(summary: Mapping[str, Any], out: Path) -> str:
    text = summary_text(summary)

    write_text(out / "summary.txt", text)
    write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return text
