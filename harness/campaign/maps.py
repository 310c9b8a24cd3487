"""A campaign's map and summary: where the controller works, and how condition (32) and the levels agree.

`map.png`: the outcome of every run over the first two axes, a colour per outcome (goal,
reversed / missed / not reached at segment k, timeout, error), condition (32)'s boundary (the
line between scenarios it predicts forward on every segment and the others) drawn over it; one
column per level, one row per combination of the further axes (grid campaigns), and a last
column with the disagreements between each level and `kinematic`.

`summary`: condition (32) against the simulation, per level: every segment a run drove (it
was activated), its predicted direction (at activation) against the observed one; and each
level's outcomes against `kinematic`'s on the same scenarios.
"""

from __future__ import annotations

import itertools
import json
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from harness.campaign.spec import Campaign

#: Units of the parameters a campaign sweeps (by the last part of the dotted name).
UNITS = {
    "turn_deg": "deg",
    "leg_in": "m",
    "leg_out": "m",
    "leg": "m",
    "speed": "m/s",
    "switch_radius": "m",
    "period": "s",
    "omega_max": "rad/s",
    "k1": "1/m/s\u00b2 at 1 m/s",
    "k2": "1/s at 1 m/s",
    "heading": "rad",
    "x": "m",
    "y": "m",
    "duration": "s",
    "latency": "s",
    "payload": "kg",
}
OBSERVED = ("forward", "reversed", "missed", "not_reached")
PREDICTED = ("forward", "reversed")


def axis_label(name: str) -> str:
    unit = UNITS.get(name.rsplit(".", 1)[-1])
    return f"{name} ({unit})" if unit else name


def _short(name: str) -> str:
    return name.rsplit(".", 1)[-1]


def _value_text(name: str, value: Any) -> str:
    unit = UNITS.get(_short(name))
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return f"{text} {unit}" if unit and isinstance(value, (int, float)) else text


def outcome_colour(outcome: str):
    """A colour per outcome: green goal; reds reversed, blues missed, greys not reached, by segment."""
    import matplotlib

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


def _predicted_forward(row: Mapping[str, Any]) -> float:
    """1 when condition (32) predicts forward on every segment of the run, else 0 (nan: no run)."""
    if row.get("error") or not row.get("segments"):
        return math.nan
    return float(all(s["predicted_direction"] == "forward" for s in row["segments"]))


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


def draw_map(campaign: Campaign, rows: Sequence[Mapping[str, Any]], levels: Sequence[str], path: Path) -> None:
    """Write the campaign's map (see the module's docstring) to `path`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    names = campaign.axis_names
    xname = names[0]
    yname = names[1] if len(names) > 1 else None
    grid = campaign.sample == "grid"
    extra = names[2:] if grid else ()
    facets = list(itertools.product(*(campaign.axes[names.index(n)].grid() for n in extra))) or [()]
    columns = list(levels) + (["disagreement"] if len(levels) > 1 else [])
    by_key = {(r["index"], r["level"]): r for r in rows}
    indices = sorted({r["index"] for r in rows})
    params = {r["index"]: r["params"] for r in rows}
    outcomes = sorted({r["outcome"] for r in rows}, key=_outcome_order)
    code = {o: i for i, o in enumerate(outcomes)}
    cmap = ListedColormap([outcome_colour(o) for o in outcomes])

    xs_all = [params[i][xname] for i in indices]
    ys_all = [params[i][yname] for i in indices] if yname else [0.0] * len(indices)
    xpos, xvals, xnum = _positions(xs_all)
    ypos, yvals, ynum = _positions(ys_all)
    xmap = dict(zip(xvals, xpos))
    ymap = dict(zip(yvals, ypos))

    fig, axes = plt.subplots(
        len(facets), len(columns), figsize=(4.2 * len(columns) + 0.8, 3.3 * len(facets) + 1.4), squeeze=False
    )
    for r, facet in enumerate(facets):
        members = [i for i in indices if all(params[i].get(n) == v for n, v in zip(extra, facet))]
        for c, column in enumerate(columns):
            ax = axes[r][c]
            if column == "disagreement":
                values = []
                for i in members:
                    ref = by_key.get((i, "kinematic"))
                    others = [by_key.get((i, lv)) for lv in levels if lv != "kinematic"]
                    n_diff = sum(1 for o in others if o and ref and o["outcome"] != ref["outcome"])
                    values.append(float(n_diff))
                title = "levels differing from kinematic"
                colour = ListedColormap(["#f2f2f2", "#ff9f1c", "#d62728", "#6a0dad"][: max(2, len(levels))])
                vmax = max(1, len(levels) - 1)
            else:
                values = [float(code[by_key[(i, column)]["outcome"]]) if (i, column) in by_key else math.nan for i in members]
                title = column
                colour, vmax = cmap, len(outcomes) - 1
            px = np.array([xmap[params[i][xname]] for i in members])
            py = np.array([ymap[params[i][yname]] for i in members]) if yname else np.zeros(len(members))
            if grid:
                image = np.full((len(ypos), len(xpos)), np.nan)
                pred = np.full((len(ypos), len(xpos)), np.nan)
                xi = {v: k for k, v in enumerate(xpos)}
                yi = {v: k for k, v in enumerate(ypos)}
                for i, x, y, v in zip(members, px, py, values):
                    image[yi[y], xi[x]] = v
                    ref = by_key.get((i, "kinematic")) or by_key.get((i, column)) or by_key.get((i, levels[0]))
                    pred[yi[y], xi[x]] = _predicted_forward(ref) if ref else math.nan
                ax.pcolormesh(_edges(xpos), _edges(ypos), np.ma.masked_invalid(image), cmap=colour, vmin=-0.5, vmax=vmax + 0.5)
                if np.nanmin(pred, initial=1) < 0.5 < np.nanmax(pred, initial=0) and len(xpos) > 1 and len(ypos) > 1:
                    # cell centres plus the outer edges (values repeated), so the line spans the panel
                    ex, ey = _edges(xpos), _edges(ypos)
                    cx = np.concatenate([[ex[0]], xpos, [ex[-1]]])
                    cy = np.concatenate([[ey[0]], ypos, [ey[-1]]])
                    padded = np.pad(pred, 1, mode="edge")
                    ax.contour(cx, cy, padded, levels=[0.5], colors="k", linewidths=1.6, linestyles="--")
                elif np.nanmin(pred, initial=1) < 0.5 < np.nanmax(pred, initial=0):
                    # one row: the boundary is where the prediction changes along x
                    row_pred = pred[0]
                    for k in range(len(xpos) - 1):
                        if row_pred[k] != row_pred[k + 1]:
                            ax.axvline(0.5 * (xpos[k] + xpos[k + 1]), color="k", lw=1.6, ls="--")
            else:
                ax.scatter(px, py, c=values, cmap=colour, vmin=-0.5, vmax=vmax + 0.5, s=14, marker="s", linewidths=0)
                pred = np.array(
                    [_predicted_forward(by_key.get((i, "kinematic")) or by_key.get((i, column)) or {}) for i in members]
                )
                ok = np.isfinite(pred)
                if ok.sum() > 3 and 0 < np.nansum(pred) < ok.sum():
                    try:
                        ax.tricontour(px[ok], py[ok], pred[ok], levels=[0.5], colors="k", linewidths=1.6, linestyles="--")
                    except (ValueError, RuntimeError):  # collinear points: no triangulation
                        pass
            facet_text = ", ".join(f"{_short(n)} = {_value_text(n, v)}" for n, v in zip(extra, facet))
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
            ax.tick_params(labelsize=7)
    handles = [Patch(color=outcome_colour(o), label=o.replace("@", " at segment ")) for o in outcomes]
    handles.append(plt.Line2D([], [], color="k", ls="--", lw=1.6, label="condition (32) boundary"))
    if len(levels) > 1:
        handles += [Patch(color="#f2f2f2", label="levels agree"), Patch(color="#ff9f1c", label="1 level differs")]
        if len(levels) > 2:
            handles.append(Patch(color="#d62728", label="2 levels differ"))
    fig.suptitle(f"campaign {campaign.name}: outcome per scenario", fontsize=11)
    fig.tight_layout()
    fig.legend(
        handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=min(4, len(handles)), fontsize=8, frameon=False
    )
    from harness.atomic import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)


def summarise(rows: Sequence[Mapping[str, Any]], levels: Sequence[str]) -> dict[str, Any]:
    """Condition (32) against the simulation per level, and each level against kinematic."""
    condition: dict[str, dict[str, dict[str, int]]] = {}
    for level in levels:
        counts = Counter()
        for r in rows:
            if r["level"] != level or r.get("error"):
                continue
            for s in r["segments"]:
                if s.get("activated_at") is not None:
                    counts[(s["predicted_direction"], s["direction"])] += 1
        condition[level] = {p: {o: counts[(p, o)] for o in OBSERVED} for p in PREDICTED}
    versus: dict[str, dict[str, Any]] = {}
    ref = {r["index"]: r for r in rows if r["level"] == "kinematic"}
    for level in levels:
        if level == "kinematic" or not ref:
            continue
        pairs = [(ref[r["index"]]["outcome"], r["outcome"]) for r in rows if r["level"] == level and r["index"] in ref]
        same = sum(a == b for a, b in pairs)
        table = Counter((a.partition("@")[0], b.partition("@")[0]) for a, b in pairs)
        versus[level] = {
            "scenarios": len(pairs),
            "same_outcome": same,
            "confusion": {f"{a} -> {b}": n for (a, b), n in sorted(table.items())},
        }
    errors = sum(1 for r in rows if r.get("error"))
    return {"runs": len(rows), "errors": errors, "condition_32": condition, "versus_kinematic": versus}


def summary_text(summary: Mapping[str, Any]) -> str:
    """The summary as plain text tables."""
    lines = [f"{summary['runs']} runs, {summary['errors']} errors (scenarios refused or diverged)", ""]
    for level, table in summary["condition_32"].items():
        lines.append(f"condition (32) against {level}: segments driven, predicted (rows) vs observed (columns)")
        lines.append(f"{'':>18}" + "".join(f"{o:>13}" for o in OBSERVED))
        for p in PREDICTED:
            lines.append(f"{'predicted ' + p:>18}" + "".join(f"{table[p][o]:>13}" for o in OBSERVED))
        agree = table["forward"]["forward"] + table["reversed"]["reversed"]
        total = sum(sum(v.values()) for v in table.values())
        lines.append(f"agreement: {agree} of {total}" + (f" ({100.0 * agree / total:.1f} %)" if total else ""))
        lines.append("")
    for level, v in summary["versus_kinematic"].items():
        n = v["scenarios"]
        pct = f" ({100.0 * v['same_outcome'] / n:.1f} %)" if n else ""
        lines.append(f"{level} against kinematic: same outcome on {v['same_outcome']} of {n} scenarios{pct}")
        for pair, count in v["confusion"].items():
            lines.append(f"    kinematic {pair}: {count}")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def write_summary(summary: Mapping[str, Any], out: Path) -> str:
    text = summary_text(summary)
    from harness.atomic import write_text

    write_text(out / "summary.txt", text)
    write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return text
