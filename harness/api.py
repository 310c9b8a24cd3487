"""The Python API's entry points that gather several layers: a folder of cases, and a campaign.

They are what `harness.run_suite` and `harness.run_campaign` name (the package's facade,
`harness/__init__.py`, imports them on first use); `tfl-harness suite` and `tfl-harness
sweep` do the same with a progress bar. The other entry points are the layers' own:
`harness.load_case` (`harness.cases.loader`), `harness.run_case` (`harness.sim.runner`),
`harness.falsify` (`harness.falsify.facade`).
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

from harness.campaign.spec import Campaign, load_campaign
from harness.campaign.sweep import SweepResult, sweep
from harness.campaign.workers import SuiteWorkers
from harness.cases.keywords import ExpressionError
from harness.cases.loader import SHIPPED_CASES
from harness.errors import CaseError
from harness.sim.suite import SuiteResult, load_suite, suite_jobs
from harness.sim.suite import run_suite as run_jobs


def run_suite(
    directory: str | Path | None = None,
    *,
    fidelity: str | None = None,
    controller: str | None = None,
    keyword: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
) -> SuiteResult:
    """Every case of `directory` (default: the shipped library) on each level it lists, or on
    `fidelity` alone, with controller `controller` (a name as `--controller` takes; None: each case's own): what
    `tfl-harness suite` runs.

    `keyword` selects runs as `pytest -k` does, by the run's id `name[level]`, the file's name
    and the level's marker (`"turn and not 095"`, `"kinematic"`). The kinematic runs of the
    Python controller go to the batch engine (`threads` C threads, default one per core); the
    others run in this process, or with `workers` on that many local Dask worker processes.
    A campaign or a falsification spec in the folder is skipped; a file that does not load
    is a BAD INPUT row. Returns the `SuiteResult` (`rows`, `passed`, `to_dataframe()`)."""
    suite = load_suite(SHIPPED_CASES if directory is None else directory)
    try:
        jobs = suite_jobs(suite, fidelity, keyword)
    except ExpressionError as exc:
        raise CaseError("keyword", None, f"{keyword!r}: {exc}") from None
    if keyword is not None and not jobs:
        raise CaseError(str(suite.directory), None, f"keyword {keyword!r} selects none of its runs")
    if workers is None:
        return run_jobs(suite, controller=controller, jobs=jobs, threads=threads)
    with SuiteWorkers(jobs, controller, workers) as executor:
        return run_jobs(suite, controller=controller, jobs=jobs, scalar=executor, threads=threads)


def run_campaign(
    campaign: str | Path | Campaign,
    out: str | Path | None = None,
    *,
    fidelity: Iterable[str] | None = None,
    controller: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    scheduler: str | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> SweepResult:
    """Run a campaign (a file, or a `Campaign` from `harness.load_campaign`): what `tfl-harness
    sweep` runs.

    With `out`, the sweep's folder: its journal (a rerun resumes), `table.csv`,
    `table.parquet`, `map.png` and the summary, as `sweep --out`. Without, it runs in a
    temporary folder removed on return, and draws no map. `fidelity` and `controller` override
    the campaign's; `workers` (local Dask processes), `threads` (the batch engine's C threads)
    and `scheduler` (an existing Dask cluster's address) as for `sweep`. `on_row(row)` is
    called as each run ends.

    Returns the `SweepResult`: `rows`, `summary`, `summary_text`, `to_dataframe()` (the
    table). A campaign none of whose scenarios runs (an axis misspelled, a value out of range)
    raises CaseError, as `sweep` exits 2."""
    if not isinstance(campaign, Campaign):
        campaign = load_campaign(campaign)
    options = dict(fidelity=fidelity, controller=controller, workers=workers, threads=threads, scheduler=scheduler, on_row=on_row)
    if out is not None:
        result = sweep(campaign, Path(out), **options)
    else:
        with tempfile.TemporaryDirectory(prefix="tfl-harness-campaign-") as folder:
            result = replace(sweep(campaign, Path(folder), draw=False, **options), files=())
    errors = result.errors
    if result.rows and len(errors) == len(result.rows):
        raise CaseError(campaign.source, None, f"every scenario was refused; the first: {errors[0]['error']}")
    return result
