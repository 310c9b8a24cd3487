"""The HTML report of `tfl-harness sweep --report DIR` (see `output.html`): the campaign's expect
per level, the outcomes counted per level, the map (interactive: each cell's scenario, outcome
and least margin on hover; a click on a linked cell opens its run), the summary as tables, and
every run in a sortable, filterable table whose failing runs (up to RUN_PAGES) link to a page
of their own, run again here (the same run: the seed is in the row's parameters)."""

from __future__ import annotations

import json
from pathlib import Path

from harness.campaign.maps import OBSERVED, PREDICTED, _outcome_order, outcome_colour
from harness.campaign.sweep import campaign_inputs
from harness.errors import HarnessError
from harness.output.html import Page, ReportFolder, _num, _sort_key, build, run_view, safe_name
from harness.output.report import fmt
from harness.sim.diagnose import worst_moments
from harness.sim.engine import run as run_one

#: At most this many failing runs get a page of their own (those of least margin first): each is
#: run again to draw it.
RUN_PAGES = 12


def outcome_words(outcome: str) -> str:
    """'missed@1' as 'missed at segment 1', 'not_reached@2' as 'not reached at segment 2'."""
    kind, _, k = str(outcome).partition("@")
    kind = kind.replace("_", " ")
    return f"{kind} at segment {k}" if k else kind


def map_figures(rows, axes, levels, hrefs) -> list[tuple[str, dict]]:
    """One interactive map per level (plotly): the first two axes (or the first against the level),
    a square per run coloured by its outcome (the legend in words), each cell's scenario, outcome
    and least margin on hover; `hrefs[(index, level)]` the page a click opens."""
    figures = []
    x_name = axes[0] if axes else "index"
    y_name = axes[1] if len(axes) > 1 else None
    for level in levels:
        mine = [r for r in rows if r["fidelity"] == level]
        data = []
        for outcome in sorted({r["outcome"] for r in mine}, key=_outcome_order):
            cells = [r for r in mine if r["outcome"] == outcome]
            text, links = [], []
            for r in cells:
                params = "<br>".join(f"{a} = {fmt(r['params'].get(a))}" for a in axes)
                href = hrefs.get((r["index"], level))
                margin = r.get("min_margin")
                text.append(
                    f"scenario {r['index']}<br>{params}<br>outcome: {outcome_words(outcome)}"
                    f"<br>least margin: {'-' if margin is None else f'{margin:.4g}'}"
                    + (f"<br>error: {r['error']}" if r.get("error") else "")
                    + ("<br>click: open its run" if href else "")
                )
                links.append(href or "")
            data.append(
                {
                    "type": "scatter",
                    "mode": "markers",
                    "name": outcome_words(outcome),
                    "x": [_value(r["params"].get(x_name, r["index"])) for r in cells],
                    "y": [_value(r["params"].get(y_name)) if y_name else level for r in cells],
                    "marker": {
                        "symbol": "square",
                        "size": 11,
                        "color": _outcome_colour(outcome),
                        "line": {"width": 0.5, "color": "#555"},
                    },
                    "text": text,
                    "customdata": links,
                    "hovertemplate": "%{text}<extra></extra>",
                }
            )
        layout = {
            "title": {"text": f"outcome per scenario on {level}", "font": {"size": 14}, "x": 0.01, "xanchor": "left"},
            "xaxis": {"title": {"text": x_name}},
            "yaxis": {"title": {"text": y_name or "fidelity"}},
            "legend": {"orientation": "h", "y": -0.2},
            "hovermode": "closest",
            "height": 480,
            "margin": {"l": 80, "r": 20, "t": 50, "b": 90},
        }
        figures.append((level, {"data": data, "layout": layout}))
    return figures


def _value(v):
    return v if isinstance(v, (int, float)) and not isinstance(v, bool) else fmt(v)


def condition_tables(summary) -> list[dict]:
    """Condition (32) against the simulation, a table per level: predicted (rows) vs observed (columns)."""
    out = []
    for level, table in (summary.get("condition_32") or {}).items():
        total = sum(sum(row.values()) for row in table.values())
        agree = sum(table.get(p, {}).get(p, 0) for p in PREDICTED)
        out.append(
            {
                "level": level,
                "observed": [o.replace("_", " ") for o in OBSERVED],
                "rows": [{"predicted": p, "counts": [table.get(p, {}).get(o, 0) for o in OBSERVED]} for p in PREDICTED],
                "agreement": f"{agree} of {total} segments ({100 * agree / total:.1f} %)" if total else "no segment",
            }
        )
    return out


def versus_tables(summary) -> list[dict]:
    """Each level's outcome against kinematic's: how many agree, and what changed into what."""
    out = []
    for level, entry in (summary.get("versus_kinematic") or {}).items():
        out.append(
            {
                "level": level,
                "unit": entry["unit"],
                "compared": entry["compared"],
                "same": entry["same_outcome"],
                "changes": [
                    {"what": f"{a.replace('_', ' ')}, then {b.replace('_', ' ')}", "n": n}
                    for (a, b), n in ((k.split(" -> "), n) for k, n in entry["confusion"].items())
                    if a != b
                ],
            }
        )
    return out


def _outcome_colour(outcome: str) -> str:
    from matplotlib.colors import to_hex  # heavy (0.3-0.5 s): imported with the map's colours, only for a report

    return to_hex(outcome_colour(outcome))


def write_sweep_report(target: str | Path, campaign, result, out: str | Path, command: str) -> Path:
    """The report of `sweep`: the expect's verdict per level, the outcomes counted per level, the
    interactive map, the summary as tables, and every run in a sortable, filterable table (the
    failing runs of least margin, up to RUN_PAGES, linked to a page each). `out` is the sweep's folder."""
    rows = result.rows
    levels = list(result.levels)
    counts = result.summary["expectation"]
    fails = sum(c["fails"] + c["errors"] for c in counts.values())
    runs = sum(c["runs"] for c in counts.values())
    outcomes = sorted({r["outcome"] for r in rows}, key=_outcome_order)

    failing = sorted(
        (r for r in rows if not r.get("passed") and not r.get("error")),
        key=lambda r: (r.get("min_margin") if r.get("min_margin") is not None else 0.0, r["index"]),
    )
    paged = failing[:RUN_PAGES]

    def fill(folder: ReportFolder) -> None:
        page = Page()
        hrefs = {}
        for r in paged:  # each failing run of least margin, run again and drawn on its own page
            scenario = campaign.scenario(r["index"], r["params"], (r["fidelity"],))
            if scenario.case is None:
                continue
            try:
                again = run_one(scenario.case, r["fidelity"], r["controller"])
            except HarnessError:
                continue
            name = "runs/" + safe_name(f"{r['index']}__{r['fidelity']}__{r['controller']}") + ".html"
            run_page = Page()
            view = run_view(again, worst_moments(again), run_page, media={})
            folder.render(
                "run.html",
                name,
                run_page,
                title=f"{campaign.name} scenario {r['index']} · fidelity {r['fidelity']} · controller {r['controller']}",
                command=command,
                verdict=again.passed,
                run=view,
            )
            hrefs[(r["index"], r["fidelity"])] = name
        table = []
        for r in rows:
            failed = ", ".join(f"{c['name']} ({c['margin']:.3g})" for c in r.get("criteria", []) if not c.get("passed"))
            table.append(
                {
                    "index": r["index"],
                    "href": hrefs.get((r["index"], r["fidelity"])),
                    "params": [fmt(r["params"].get(a)) for a in campaign.axis_names],
                    "fidelity": r["fidelity"],
                    "seed": "" if r.get("seed") is None else r["seed"],
                    "outcome": outcome_words(r["outcome"]),
                    "passed": bool(r.get("passed")) and not r.get("error"),
                    "result": "error" if r.get("error") else ("holds" if r.get("passed") else "FAILS"),
                    "directions": ", ".join(str(r.get("directions", "")).split()),
                    "predicted": ", ".join(str(r.get("predicted", "")).split()),
                    "time_to_goal": _num(r.get("time_to_goal")),
                    "min_margin": _num(r.get("min_margin")),
                    "min_margin_raw": _sort_key(r.get("min_margin")),
                    "failed": r.get("error") or failed,
                }
            )
        map_src = None
        if (Path(out) / "map.png").is_file():  # the static map too (as in the sweep's folder), to save or print
            map_src = folder.copy(Path(out) / "map.png", "map.png")
        figures = map_figures(rows, list(campaign.axis_names), levels, hrefs)
        maps = [{"level": lv, "id": page.add(f"map-{lv}", fig)} for lv, fig in figures]
        expect = ", ".join(f"{k}: {json.dumps(v)}" for k, v in (campaign.expect or {}).items())
        folder.render(
            "sweep.html",
            "index.html",
            page,
            title=f"sweep {campaign.name}",
            command=command,
            verdict=fails == 0,
            headline=f"the campaign's expect holds on {runs - fails} of {runs} runs, fails on {fails}",
            description=getattr(campaign, "description", "") or "",
            expect="{" + expect + "}",
            expectation=[{"level": lv, **c} for lv, c in counts.items()],
            levels=levels,
            outcome_counts=[
                {
                    "outcome": outcome_words(o),
                    "colour": _outcome_colour(o),
                    "counts": [sum(1 for r in rows if r["fidelity"] == lv and r["outcome"] == o) for lv in levels],
                }
                for o in outcomes
            ],
            maps=maps,
            map=map_src,
            condition=condition_tables(result.summary),
            versus=versus_tables(result.summary),
            summary_text=result.summary_text,
            axes=list(campaign.axis_names),
            seeds=any(r.get("seed") is not None for r in rows),
            rows=table,
            paged=len(hrefs),
            failing=len(failing),
            run_pages=RUN_PAGES,
        )

    controllers = sorted({str(r["controller"]) for r in result.rows})
    return build(target, fill, campaign_inputs(campaign, result.levels, controllers))
