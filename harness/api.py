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
    controller: str = "python",
    keyword: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    keep: bool = False,
) -> SuiteResult:
    """Every case of `directory` (default: the shipped library) on each level it lists, or on
    `fidelity` alone, with controller `controller` (`python`, `fmu2`, `fmu3`): what
    `tfl-harness suite` runs.

    `keyword` selects runs as `pytest -k` does, by the run's id `name[level]`, the file's name
    and the level's marker (`"turn and not 095"`, `"kinematic"`). The kinematic runs of the
    Python controller go to the batch engine (`threads` C threads, default one per core); the
    others run in this process, or with `workers` on that many local Dask worker processes.
    A campaign or a falsification spec in the folder is skipped; a file that does not load
    is a BAD INPUT row. Returns the `SuiteResult` (`rows`, `passed`, `to_dataframe()`); with
    `keep`, also each run's RunResult made in this process (`results`: what `write_report` draws)."""
    suite = load_suite(SHIPPED_CASES if directory is None else directory)
    try:
        jobs = suite_jobs(suite, fidelity, keyword)
    except ExpressionError as exc:
        raise CaseError("keyword", None, f"{keyword!r}: {exc}") from None
    if keyword is not None and not jobs:
        raise CaseError(str(suite.directory), None, f"keyword {keyword!r} selects none of its runs")
    if workers is None:
        return run_jobs(suite, controller=controller, jobs=jobs, threads=threads, keep=keep)
    with SuiteWorkers(jobs, controller, workers) as executor:
        return run_jobs(suite, controller=controller, jobs=jobs, scalar=executor, threads=threads, keep=keep)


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


def sensitivity(
    file: str | Path,
    out: str | Path | None = None,
    *,
    fidelity: str = "mujoco-field",
    controller: str = "python",
    method: str = "sobol",
    samples: int | None = None,
    workers: int | None = None,
    on_progress: Callable[[int, int], None] | None = None,
):
    """Which uncertain plant parameter (`plant.uncertain`) decides each criterion of the case in
    `file` (a file or a shipped case's name): what `tfl-harness sensitivity` runs. `method`
    `sobol` (Sobol' indices, N (d + 2) runs; `samples` N, default 64) or `morris` (elementary
    effects, r (d + 1) runs). With `out`, the design's folder (a rerun resumes); without, a
    temporary one removed on return. `on_progress(done, total)` is called as the runs end.
    Returns the `Analysis`: `indices` (criterion -> margin and verdict indices), `holding`,
    `rows`, `as_dict()`."""
    from harness.cases import library
    from harness.uncertainty.sensitivity import sensitivity as analyse

    options = dict(
        fidelity=fidelity, controller=controller, method=method, samples=samples, workers=workers, on_progress=on_progress
    )
    file = library.resolve(str(file), "case")
    if out is not None:
        return analyse(file, Path(out), **options)
    with tempfile.TemporaryDirectory(prefix="tfl-harness-sensitivity-") as folder:
        return analyse(file, Path(folder), **options)


def write_report(target: str | Path, results: Any, *, title: str | None = None) -> Path:
    """Write the HTML report of runs into folder `target` (`target/index.html`, as `run --report`):
    `results` is a RunResult (`harness.run_case`), a sequence of them, or a SuiteResult made with
    its runs kept. Each run's criteria with their worst moments, its segments, path and signals;
    a population's failing robots beside its first. Returns the folder."""
    from harness.output.html import write_runs_report
    from harness.sim.diagnose import worst_moments
    from harness.sim.runner import RunResult

    if isinstance(results, RunResult):
        runs = [results]
    elif isinstance(results, SuiteResult):
        runs = list(results.results)
        if not runs and results.rows:
            raise CaseError("results", None, "the SuiteResult holds rows only: its runs were made elsewhere (workers)")
    else:
        runs = list(results)
    if not runs or not all(isinstance(r, RunResult) for r in runs):
        raise CaseError("results", None, "expected a RunResult, a sequence of them, or a SuiteResult with its runs")
    names = sorted({r.case.name for r in runs})
    return write_runs_report(
        target,
        runs,
        [worst_moments(r) for r in runs],
        title=title or f"runs of {', '.join(names[:3])}{' ...' if len(names) > 3 else ''}",
        command="harness.write_report(...)",
        inline=len(runs) <= 6,
    )
