"""A whole sweep: run the campaign's jobs (engine), then write the table, the map and the summary.

Files in the output folder (`OUTPUTS`): `campaign.json` (the fingerprint a resume checks) and
`rows.jsonl` (the journal, one row per run as it arrived; see `folder`), `table.csv` and
`table.parquet` (one row per run, sorted), `summary.txt`, `summary.json`, `map.png`, and last
`manifest.json` (`harness.provenance`: each of these files' SHA-256, the campaign's inputs', the
versions, the time), rewritten whole when a sweep resumes.
"""

from __future__ import annotations

import html
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.atomic import write_text
from harness.backends import fmu_files
from harness.campaign.engine import JOURNAL, META, run_campaign
from harness.campaign.maps import draw_map, summarize, write_summary
from harness.campaign.rows import flat, margin_names, table_columns, to_csv, write_parquet
from harness.campaign.spec import Campaign
from harness.cases.levels import MUJOCO_LEVELS
from harness.provenance import MANIFEST, mjcf_model, write_manifest
from harness.provenance import inputs as provenance_inputs

#: Every file a sweep writes in its folder (each whole or not at all; the journal line by line).
OUTPUTS = (META, JOURNAL, "table.csv", "table.parquet", "summary.txt", "summary.json", "map.png", MANIFEST)


def campaign_inputs(campaign: Campaign, levels: Iterable[str], controllers: Iterable[str] = (), plant: str | None = None):
    """The (role, path) inputs of `campaign`'s runs on `levels` with `controllers` for a manifest:
    the campaign file, its base case, the MJCF model when a MuJoCo level ran, the FMUs loaded."""
    levels = tuple(levels)
    out = [("campaign", campaign.source), ("base case", campaign.base_file)]
    mujoco = any(level in MUJOCO_LEVELS for level in levels)
    if mujoco:
        out.append(("mjcf", mjcf_model()))
    first = next(campaign.iter_points(), None)
    case = campaign.scenario(0, first, levels).case if first is not None else None
    if case is not None:
        for name in dict.fromkeys(controllers or (campaign.controller,)):
            out += [("fmu", p) for p in fmu_files(case, name, plant if mujoco else None)]
    return out


@dataclass(frozen=True)
class SweepResult:
    """A sweep's rows (one per run, sorted: see `harness.campaign.rows`), its levels, its
    summary (`summary_text`: what `summary.txt` says) and the files written."""

    rows: list[dict[str, Any]]
    levels: tuple[str, ...]
    summary: dict[str, Any]
    summary_text: str
    files: tuple[Path, ...]
    #: The campaign's name and its axes (the table's columns after `index`).
    name: str = ""
    axes: tuple[str, ...] = ()

    @property
    def errors(self) -> list[dict[str, Any]]:
        """The rows of scenarios the loader refused or runs that diverged (`error` set)."""
        return [r for r in self.rows if r.get("error")]

    def to_dataframe(self):
        """The table as a pandas DataFrame: one row per run, the columns of `table.csv` and
        `table.parquet` (`index`, the axes, `harness.campaign.rows.COLUMNS`, then
        `margin.<criterion>`)."""
        import pandas as pd  # heavy (about 1 s after numpy): only a DataFrame needs it

        names = margin_names(self.rows)
        return pd.DataFrame([flat(r, self.axes, names) for r in self.rows], columns=table_columns(self.rows, self.axes))

    def __repr__(self) -> str:
        errors = f", {len(self.errors)} with an error" if self.errors else ""
        return f"SweepResult({self.name}: {len(self.rows)} rows on {', '.join(self.levels)}{errors})"

    def _repr_html_(self) -> str:
        return f"<p><code>{html.escape(repr(self))}</code></p><pre>{html.escape(self.summary_text)}</pre>"


def sweep(campaign: Campaign, out: Path, *, fidelity: Iterable[str] | None = None, draw: bool = True, **options) -> SweepResult:
    """Run `campaign` into folder `out` (resuming what is there) and write its outputs.

    `options` go to `engine.run_campaign` (controller, workers, threads, scheduler, on_row, on_progress)."""
    out = Path(out)
    levels = tuple(fidelity or campaign.fidelity)
    rows = run_campaign(campaign, out, fidelity=levels, **options)
    files = [out / "table.csv"]
    write_text(out / "table.csv", to_csv(rows, campaign.axis_names))
    if write_parquet(rows, campaign.axis_names, out / "table.parquet"):
        files.append(out / "table.parquet")
    corner = str((campaign.base.get("controller") or {}).get("corner") or "none")
    summary = summarize(rows, levels, campaign.expect, corner)
    text = write_summary(summary, out)
    files += [out / "summary.txt", out / "summary.json"]
    if draw:
        draw_map(campaign, rows, levels, out / "map.png")
        files.append(out / "map.png")
    controllers = sorted({str(r["controller"]) for r in rows}) or [options.get("controller") or campaign.controller]
    files.append(write_manifest(out, OUTPUTS, provenance_inputs(campaign_inputs(campaign, levels, controllers))))
    return SweepResult(rows, levels, summary, text, tuple(files), campaign.name, campaign.axis_names)
