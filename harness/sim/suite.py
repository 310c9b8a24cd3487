"""The suite: every case of a folder, on each level it lists (or one level), one row per run.

`load_suite(folder)` loads the case files (a file that does not load, or repeats another's
name, becomes a BAD INPUT row; the others still run), `suite_jobs` lists the (case, level) runs, `run_job` makes one run's
row and `run_suite` collects them. `tfl-harness suite` only adds the progress bar and the
table; campaigns and other callers get the same rows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.cases.loader import Case, case_files, check_unique_names, load_case
from harness.errors import CaseError, HarnessError
from harness.sim.diagnose import run_dict
from harness.sim.runner import RunResult, run_case

Row = dict[str, Any]


@dataclass(frozen=True)
class Suite:
    """The cases of one folder, and a BAD INPUT row for each file that did not load."""

    directory: Path
    cases: tuple[Case, ...]
    bad_rows: tuple[Row, ...] = ()


@dataclass
class SuiteResult:
    """One row per run (`result`: pass, FAIL, or BAD INPUT for a run that cannot be made) and
    one per file that did not load (BAD INPUT); `bad` holds the error lines of the BAD INPUT rows."""

    directory: Path
    rows: list[Row] = field(default_factory=list)
    #: with `run_suite(..., keep=True)`: each run's RunResult (a report draws them), in row order
    results: list[RunResult] = field(default_factory=list)

    @property
    def bad(self) -> list[str]:
        return [r["failed"] for r in self.rows if r["result"] == BAD_INPUT]

    @property
    def n_passed(self) -> int:
        return sum(r["result"] == "pass" for r in self.rows)

    @property
    def n_failed(self) -> int:
        return sum(r["result"] == "FAIL" for r in self.rows)


BAD_INPUT = "BAD INPUT"


def load_suite(directory: str | Path) -> Suite:
    """The case files of `directory`; CaseError when it holds none. A file that does not load,
    or a case whose name an earlier file already has, is a BAD INPUT row and does not run."""
    directory = Path(directory)
    files = case_files(directory)
    if not files:
        raise CaseError(str(directory), None, "holds no case files (*.yaml)")
    cases, bad = [], []
    for f in files:
        try:
            cases.append(load_case(f))
        except CaseError as exc:
            bad.append({"scenario": f.stem, "source": str(f), "result": BAD_INPUT, "failed": str(exc)})
    duplicates = check_unique_names(cases)
    for exc in duplicates:
        bad.append({"scenario": exc.source, "source": exc.source, "result": BAD_INPUT, "failed": str(exc)})
    duplicated = {exc.source for exc in duplicates}
    return Suite(directory, tuple(c for c in cases if c.source not in duplicated), tuple(bad))


def levels_of(case: Case, fidelity: str | None = None) -> tuple[str, ...]:
    """The levels a case runs on: the one asked for, else every level it lists."""
    return case.fidelity if fidelity is None else (fidelity,)


def suite_jobs(suite: Suite, fidelity: str | None = None) -> list[tuple[Case, str]]:
    """(case, level) for every run of the suite, in file order."""
    return [(case, level) for case in suite.cases for level in levels_of(case, fidelity)]


def run_job(
    case: Case, level: str, controller: str = "python", fmu_directory: Path | None = None, keep: list | None = None
) -> Row:
    """One run's row: the run's JSON form (with each criterion's worst moment) with `result`
    (pass / FAIL) and `failed` (what did not hold). A run that cannot be made (it diverged, an FMU
    limit) is bad input found by running, as for `run`: a BAD INPUT row naming the file.
    `keep`: a list the RunResult is appended to (nothing for a BAD INPUT row)."""
    try:
        result = run_case(case, level, controller, fmu_directory=fmu_directory)
    except HarnessError as exc:
        named = isinstance(exc, CaseError) or str(exc).startswith(f"{case.source}: ")
        message = str(exc) if named else f"{case.source}: {exc}"
        return {
            "scenario": case.name,
            "source": case.source,
            "fidelity": level,
            "controller": controller,
            "result": BAD_INPUT,
            "failed": message,
        }
    row = run_dict(result)
    if keep is not None:
        keep.append(result)
    row["result"] = "pass" if result.passed else "FAIL"
    row["failed"] = ", ".join(f"{c.name}: expected {c.expected}, got {c.actual}" for c in result.criteria if not c.passed)
    return row


def run_suite(
    suite: Suite,
    fidelity: str | None = None,
    controller: str = "python",
    on_job: Callable[[int, Case, str], None] | None = None,
    jobs: Sequence[tuple[Case, str]] | None = None,
    keep: bool = False,
) -> SuiteResult:
    """Every run of the suite (or `jobs`); `on_job(runs done, case, level)` is called before each.
    `keep`: also keep each run's RunResult (`SuiteResult.results`)."""
    result = SuiteResult(suite.directory, list(suite.bad_rows))
    for done, (case, level) in enumerate(suite_jobs(suite, fidelity) if jobs is None else jobs):
        if on_job is not None:
            on_job(done, case, level)
        result.rows.append(run_job(case, level, controller, keep=result.results if keep else None))
    return result
