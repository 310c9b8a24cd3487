"""The Python API's entry points that gather several layers: one case's runs, a folder of
cases, and a campaign.

They are what `harness.run_case`, `harness.run_suite` and `harness.run_campaign` name (the
package's facade, `harness/__init__.py`, imports them on first use); `tfl-harness run`,
`suite` and `sweep` do the same with a progress bar. The other entry points are the layers'
own: `harness.load_case` (`harness.cases.loader`), `harness.falsify`
(`harness.falsify.facade`), `harness.load_campaign`, `harness.load_falsification`.

Every entry point checks its arguments before anything runs, as the command line checks its
options: a wrong type, a value out of bounds, a path that is empty or holds a NUL byte raise
`harness.errors.ArgumentError` (a TypeError and a ValueError) naming the function and the
argument; a file that is missing or invalid raises `CaseError` (a ValueError) naming the file
and the field; both are `HarnessError`s, whose message is the line the command line prints.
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
from harness.cases.levels import FIDELITY_LEVELS
from harness.cases.loader import SHIPPED_CASES, Case, load_case
from harness.cases.safe_yaml import show
from harness.errors import ArgumentError, CaseError, check_callable, check_name, check_output_folder, check_path, check_whole
from harness.sim import runner
from harness.sim.runner import RunResult
from harness.sim.suite import SuiteResult, load_suite, suite_jobs
from harness.sim.suite import run_suite as run_jobs

#: The most local processes (workers) or C threads (threads) a call starts, as the command line's bound.
MAX_PARALLEL = 256


def _levels(function: str, fidelity, optional: bool = True) -> str | None:
    return check_name(function, "fidelity", fidelity, FIDELITY_LEVELS, optional=optional)


def _controller(function: str, controller):
    # a name only (None: each case's own): which names resolve (the built-in back-ends,
    # registered ones) is the back-ends' registry's to say, with its own error
    return check_name(function, "controller", controller, optional=True)


def run_case(
    case: Case | str | Path,
    fidelity: str = "kinematic",
    controller: str | None = None,
    observers=(),
    fmu_directory: str | Path | None = None,
    executor=None,
) -> RunResult:
    """Run `case` (a `Case` from `harness.load_case`, or the path of a case file, a str or a
    `pathlib.Path`) on fidelity level `fidelity` with controller `controller` (a name as
`--controller` takes; None: the case's own), and judge it:
    `harness.run_case("test_cases/turn_060_left.yaml")` is its kinematic run.

    The controller steps at the plant's control period (mujoco-field's 50 Hz, say), not
    necessarily the case's `controller.period`. `observers`: run-loop observers (a sequence);
    `fmu_directory`: where the FMU back-ends find their FMUs (default:
    `harness.fmu.build.fmu_dir()`). A case with `plant.seeds` runs each seed on mujoco-field
    and is judged over them; one with `plant.uncertain` each of its robots (on `executor`, a
    callable `(cases, fidelity, controller) -> results`, where given).

    Raises ArgumentError for an argument of the wrong type or value (a level not in
    `harness.FIDELITY_LEVELS`), CaseError for a case file that is missing or invalid or a
    case that cannot run on the level; returns the `RunResult`."""
    f = "run_case"
    if not isinstance(case, Case):
        if not isinstance(case, (str, Path)) and not hasattr(case, "__fspath__"):
            raise ArgumentError(
                f, "case", f"expected a Case (harness.load_case) or a case file's path, got {type(case).__name__}"
            )
        case = load_case(check_path(f, "case", case, "case file"))
    _levels(f, fidelity, optional=False)
    _controller(f, controller)
    if isinstance(observers, (str, bytes)) or not hasattr(observers, "__iter__"):
        raise ArgumentError(f, "observers", f"expected a sequence of observers, got {type(observers).__name__}")
    observers = tuple(observers)
    if fmu_directory is not None:
        check_path(f, "fmu_directory", fmu_directory, "folder")
        if not Path(fmu_directory).is_dir():
            raise ArgumentError(f, "fmu_directory", f"{fmu_directory}: no such folder")
        fmu_directory = Path(fmu_directory)
    check_callable(f, "executor", executor)
    return runner.run_case(case, fidelity, controller, observers, fmu_directory, executor)


def run_suite(
    directory: str | Path | None = None,
    *,
    fidelity: str | None = None,
    controller: str | None = None,
    keyword: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    keep: bool = False,
) -> SuiteResult:
    """Every case of `directory` (default: the shipped library) on each level it lists, or on
    `fidelity` alone, with controller `controller` (a name as `--controller` takes; None: each case's own): what
    `tfl-harness suite` runs.

    `keyword` selects runs as `pytest -k` does, by the run's id `name[level]`, the file's name
    and the level's marker (`"turn and not 095"`, `"kinematic"`). The kinematic runs of the
    Python controller go to the batch engine (`threads` C threads, default one per core); the
    others run in this process, or with `workers` on that many local Dask worker processes.
    A campaign or a falsification spec in the folder is skipped; a file that does not load
    is a BAD INPUT row. Returns the `SuiteResult` (`rows`, `passed`, `to_dataframe()`); with
    `keep`, also each run's RunResult made in this process (`results`: what `write_report` draws).

    Raises ArgumentError for an argument of the wrong type or value (a keyword expression that
    does not parse or nests too deep, `workers=0`), CaseError for a folder that is missing."""
    f = "run_suite"
    if directory is not None:
        check_path(f, "directory", directory, "folder")
    _levels(f, fidelity)
    _controller(f, controller)
    if keyword is not None and not isinstance(keyword, str):
        raise ArgumentError(f, "keyword", f"expected a keyword expression (a str), got {type(keyword).__name__}")
    check_whole(f, "workers", workers, 1, MAX_PARALLEL)
    check_whole(f, "threads", threads, 1, MAX_PARALLEL)
    suite = load_suite(SHIPPED_CASES if directory is None else directory)
    try:
        jobs = suite_jobs(suite, fidelity, keyword)
    except ExpressionError as exc:
        raise ArgumentError(f, "keyword", f"{show(keyword)}: {exc}") from None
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
    raises CaseError, as `sweep` exits 2, as does a campaign file that is missing or invalid;
    an argument of the wrong type or value (`threads=0`, `out` an existing file, a level not
    in `harness.FIDELITY_LEVELS`) raises ArgumentError."""
    f = "run_campaign"
    if not isinstance(campaign, Campaign):
        if not isinstance(campaign, (str, Path)) and not hasattr(campaign, "__fspath__"):
            raise ArgumentError(
                f,
                "campaign",
                f"expected a Campaign (harness.load_campaign) or a campaign file's path, got {type(campaign).__name__}",
            )
        check_path(f, "campaign", campaign, "campaign file")
    if out is not None:
        check_output_folder(f, "out", out)
    if fidelity is not None:
        fidelity = (fidelity,) if isinstance(fidelity, str) else fidelity
        if not hasattr(fidelity, "__iter__"):
            raise ArgumentError(f, "fidelity", f"expected a level or a sequence of levels, got {type(fidelity).__name__}")
        fidelity = tuple(fidelity)
        if not fidelity:
            raise ArgumentError(f, "fidelity", "an empty sequence; name a level (or give None: the campaign's)")
        for level in fidelity:
            _levels(f, level, optional=False)
    _controller(f, controller)
    check_whole(f, "workers", workers, 1, MAX_PARALLEL)
    check_whole(f, "threads", threads, 1, MAX_PARALLEL)
    check_name(f, "scheduler", scheduler, optional=True)
    check_callable(f, "on_row", on_row)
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
    controller: str | None = None,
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
