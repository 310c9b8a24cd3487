"""The HTML report of `tfl-harness sweep --report DIR` (see `output.html`): the campaign's expect
per level, the outcomes counted per level, the map, the summary and every run in a sortable,
filterable table."""

from __future__ import annotations

import json
from pathlib import Path

from harness.campaign.maps import _outcome_order, outcome_colour
from harness.output.html import Page, ReportFolder, _num, _sort_key, build
from harness.output.report import fmt


def _outcome_colour(outcome: str) -> str:
    from matplotlib.colors import to_hex  # heavy (0.3-0.5 s): imported with the map's colours, only for a report

    return to_hex(outcome_colour(outcome))


def write_sweep_report(target: str | Path, campaign, result, out: str | Path, command: str) -> Path:
    """The report of `sweep`: the expect's verdict per level, the outcomes counted per level, the
    map (out/map.png), the summary, and every run in a sortable, filterable table."""
    rows = result.rows
    levels = list(result.levels)
    counts = result.summary["expectation"]
    fails = sum(c["fails"] + c["errors"] for c in counts.values())
    runs = sum(c["runs"] for c in counts.values())
    outcomes = sorted({r["outcome"] for r in rows}, key=_outcome_order)

    def fill(folder: ReportFolder) -> None:
        page = Page()
        table = []
        for r in rows:
            failed = ", ".join(f"{c['name']} ({c['margin']:.3g})" for c in r.get("criteria", []) if not c.get("passed"))
            table.append(
                {
                    "index": r["index"],
                    "params": [fmt(r["params"].get(a)) for a in campaign.axis_names],
                    "fidelity": r["fidelity"],
                    "seed": "" if r.get("seed") is None else r["seed"],
                    "outcome": r["outcome"],
                    "passed": bool(r.get("passed")) and not r.get("error"),
                    "result": "error" if r.get("error") else ("holds" if r.get("passed") else "FAILS"),
                    "directions": r.get("directions", ""),
                    "predicted": r.get("predicted", ""),
                    "time_to_goal": _num(r.get("time_to_goal")),
                    "min_margin": _num(r.get("min_margin")),
                    "min_margin_raw": _sort_key(r.get("min_margin")),
                    "failed": r.get("error") or failed,
                }
            )
        map_src = None
        if (Path(out) / "map.png").is_file():
            map_src = folder.copy(Path(out) / "map.png", "map.png")
        expect = ", ".join(f"{k}: {json.dumps(v)}" for k, v in (campaign.expect or {}).items())
        folder.render(
            "sweep.html",
            "index.html",
            page,
            title=f"sweep {campaign.name}",
            command=command,
            verdict=fails == 0,
            headline=f"{runs} runs: the campaign's expect holds on {runs - fails}, fails on {fails}",
            description=getattr(campaign, "description", "") or "",
            expect="{" + expect + "}",
            expectation=[{"level": lv, **c} for lv, c in counts.items()],
            levels=levels,
            outcome_counts=[
                {
                    "outcome": o.replace("@", " at segment "),
                    "colour": _outcome_colour(o),
                    "counts": [sum(1 for r in rows if r["fidelity"] == lv and r["outcome"] == o) for lv in levels],
                }
                for o in outcomes
            ],
            map=map_src,
            summary_text=result.summary_text,
            axes=list(campaign.axis_names),
            rows=table,
        )

    return build(target, fill)
