"""The suite: every case of a folder, on each level it lists (or one level), one row per run.

`load_suite(folder)` loads the case files (a file that does not load, or repeats another's
name, becomes a BAD INPUT row; the others still run; a campaign or a falsification spec is
skipped, with the command that runs it), `suite_jobs` lists the (case, level) runs (those a
keyword expression selects, as `pytest -k`), `run_suite` runs them through `sim.engine`
(the batch engine where it can, the scalar runs here or on an executor: a campaign's Dask
workers) and collects one row per run. `tfl-harness suite` only adds the progress bar and
the table; campaigns and other callers get the same rows.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.backends import controller_of
from harness.cases.keywords import Expression
from harness.cases.kinds import KINDS, WrongKind, kind_of
from harness.cases.loader import Case, case_files, check_unique_names, load_case, read_yaml
from harness.errors import CaseError, HarnessError
from harness.sim import frames
from harness.sim.diagnose import run_dict
from harness.sim.engine import Run, ScalarExecutor, run_cases
from harness.sim.runner import RunResult, run_case

Row = dict[str, Any]


@dataclass(frozen=True)
class Suite:
    """The cases of one folder, a BAD INPUT row for each file that did not load, and the files
    of another kind (campaigns, falsification specs), which do not run."""

    directory: Path
    cases: tuple[Case, ...]
    bad_rows: tuple[Row, ...] = ()
    skipped: tuple[WrongKind, ...] = ()

    def __repr__(self) -> str:
        extra = f", {len(self.bad_rows)} that do not load" if self.bad_rows else ""
        extra += f", {len(self.skipped)} skipped (not cases)" if self.skipped else ""
        return f"Suite({str(self.directory)!r}: {len(self.cases)} cases{extra})"


@dataclass
class SuiteResult:
    """One row per run (`result`: pass, FAIL, or BAD INPUT for a run that cannot be made) and
    one per file that did not load (BAD INPUT); `bad` holds the error lines of the BAD INPUT rows.

    A row is a run's JSON object (`run --json`: `scenario`, `fidelity`, `controller`,
    `passed`, `goal_reached`, `segments`, `criteria`, ...) with `result`, `failed` (the
    criteria that did not hold) and `engine` (batch or scalar); `to_dataframe()` flattens them."""

    directory: Path
    rows: list[Row] = field(default_factory=list)
    #: with `run_suite(..., keep=True)`: each run's RunResult made in this process (a report
    #: draws them), in row order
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

    @property
    def passed(self) -> bool:
        """True when every run passed and every file loaded."""
        return all(r["result"] == "pass" for r in self.rows)

    def to_dataframe(self):
        """The rows as a pandas DataFrame, one row per run (the columns: `harness.sim.frames.suite_frame`)."""
        return frames.suite_frame(self.rows)

    def __repr__(self) -> str:
        return (
            f"SuiteResult({str(self.directory)!r}: {len(self.rows)} rows, {self.n_passed} passed, "
            f"{self.n_failed} failed, {len(self.bad)} bad input)"
        )

    def _repr_html_(self) -> str:
        return frames.html_summary(repr(self), self.to_dataframe())


BAD_INPUT = "BAD INPUT"


def load_suite(directory: str | Path) -> Suite:
    """The case files of `directory`; CaseError when it holds none. A file that does not load,
    or a case whose name an earlier file already has, is a BAD INPUT row and does not run; a
    campaign or a falsification spec is skipped (`Suite.skipped`: the command that runs it).
    A folder with no case but files of another kind: CaseError naming their command."""
    directory = Path(directory)
    if directory.is_file():
        raise CaseError(str(directory), None, f"is {_what_file(directory)}")
    files = case_files(directory)
    if not files:
        raise CaseError(str(directory), None, "holds no case files (*.yaml)")
    cases, bad, skipped = [], [], []
    for f in files:
        try:
            cases.append(load_case(f))
        except WrongKind as exc:
            skipped.append(exc)
        except CaseError as exc:
            bad.append({"scenario": f.stem, "source": str(f), "result": BAD_INPUT, "failed": str(exc)})
    if skipped and not cases and not bad:
        raise CaseError(str(directory), None, f"holds no case files, only {_kinds_of(skipped)}")
    duplicates = check_unique_names(cases)
    for exc in duplicates:
        bad.append({"scenario": exc.source, "source": exc.source, "result": BAD_INPUT, "failed": str(exc)})
    duplicated = {exc.source for exc in duplicates}
    return Suite(directory, tuple(c for c in cases if c.source not in duplicated), tuple(bad), tuple(skipped))


def _what_file(path: Path) -> str:
    """'a campaign, not a folder of cases: run it with tfl-harness sweep PATH', for a message."""
    try:
        kind = kind_of(read_yaml(path))
    except CaseError:  # not YAML the reader takes: a file, whatever it holds
        kind = None
    if kind is None:
        return "a file, not a folder of cases"
    what, command = KINDS[kind]
    return f"{what}, not a folder of cases: run it with {command.replace('FILE', str(path))}"


def _kinds_of(skipped: Sequence[WrongKind]) -> str:
    """'7 campaigns (run each with tfl-harness sweep FILE)', and the other kinds, for a message."""
    parts = []
    for kind, (what, command) in KINDS.items():
        n = sum(exc.kind == kind for exc in skipped)
        if n:
            noun = what.split(" ", 1)[1]
            parts.append(f"{n} {noun}{'s' if n > 1 else ''} (run each with {command})")
    return " and ".join(parts)


def skip_note(skipped: WrongKind) -> str:
    """The one line that says a file of the folder was skipped, what it is and what runs it."""
    return f"{skipped.source}: skipped: {skipped.what}, not a case (run it with {skipped.command})"


def levels_of(case: Case, fidelity: str | None = None) -> tuple[str, ...]:
    """The levels a case runs on: the one asked for, else every level it lists."""
    return case.fidelity if fidelity is None else (fidelity,)


def job_names(case: Case, level: str) -> tuple[str, ...]:
    """The names a keyword expression matches a run against: its id `name[level]` (the pytest
    plugin's item), the case file's name and the level's pytest marker (`mujoco_ideal`)."""
    return f"{case.name}[{level}]", Path(case.source).name, level.replace("-", "_")


def suite_jobs(suite: Suite, fidelity: str | None = None, keyword: Expression | str | None = None) -> list[tuple[Case, str]]:
    """(case, level) for every run of the suite, in file order; with `keyword`, those it selects
    (`pytest -k` semantics, see `harness.cases.keywords`; a string is parsed: ExpressionError)."""
    if isinstance(keyword, str):
        keyword = Expression.parse(keyword)
    jobs = [(case, level) for case in suite.cases for level in levels_of(case, fidelity)]
    if keyword is not None:
        jobs = [(case, level) for case, level in jobs if keyword.matches(job_names(case, level))]
    return jobs


def job_row(case: Case, level: str, controller: str | None, engine: str, outcome: RunResult | HarnessError) -> Row:
    """One run's row: the run's JSON form with `result` (pass / FAIL), `failed` (what did not
    hold) and `engine`. A run that cannot be made (it diverged, an FMU limit) is bad input found
    by running, as for `run`: a BAD INPUT row naming the file. `controller` None: the case's own."""
    controller = controller_of(case, controller)
    if isinstance(outcome, HarnessError):
        named = isinstance(outcome, CaseError) or str(outcome).startswith(f"{case.source}: ")
        message = str(outcome) if named else f"{case.source}: {outcome}"
        return {
            "scenario": case.name,
            "source": case.source,
            "fidelity": level,
            "controller": controller,
            "engine": engine,
            "result": BAD_INPUT,
            "failed": message,
        }
    row = run_dict(outcome)
    row["controller"] = controller  # the batch engine's run is the Python controller's, step by step
    row["engine"] = engine
    row["result"] = "pass" if outcome.passed else "FAIL"
    row["failed"] = ", ".join(f"{c.name}: expected {c.expected}, got {c.actual}" for c in outcome.criteria if not c.passed)
    return row


def run_job(
    case: Case, level: str, controller: str | None = None, fmu_directory: Path | None = None, plant: str = "python"
) -> Row:
    """One run on the scalar engine and its row (what an executor's worker runs)."""
    try:
        outcome: RunResult | HarnessError = run_case(case, level, controller, fmu_directory=fmu_directory, plant=plant)
    except HarnessError as exc:
        outcome = exc
    return job_row(case, level, controller, "scalar", outcome)


def run_suite(
    suite: Suite,
    fidelity: str | None = None,
    controller: str | None = None,
    on_job: Callable[[int, Case, str], None] | None = None,
    jobs: Sequence[tuple[Case, str]] | None = None,
    *,
    scalar: ScalarExecutor | None = None,
    threads: int | None = None,
    keep: bool = False,
    plant: str = "python",
) -> SuiteResult:
    """Every run of the suite (or `jobs`), through `sim.engine.run_cases`: the batch engine's
    runs here on `threads` C threads, the scalar ones here or on `scalar` (an executor that
    yields each run's row, `run_job`'s). `on_job(runs done, case, level)` is called as each
    run ends. The rows are in job order, after the BAD INPUT rows of the files that did not load.
    `keep`: also keep each RunResult made here (`SuiteResult.results`; a worker's run sends its row only).
    `plant`: the MuJoCo levels' plant (`runner.run_case`'s)."""
    jobs = list(suite_jobs(suite, fidelity) if jobs is None else jobs)
    rows: list[Row | None] = [None] * len(jobs)
    runs = [Run(case, level, controller, plant) for case, level in jobs]
    kept: dict[int, RunResult] = {}
    outcomes = run_cases(runs, threads=threads, scalar=scalar)
    try:
        for done, (i, engine, outcome) in enumerate(outcomes, 1):
            case, level = jobs[i]
            rows[i] = outcome if isinstance(outcome, dict) else job_row(case, level, controller, engine, outcome)
            if keep and isinstance(outcome, RunResult):
                kept[i] = outcome
            if on_job is not None:
                on_job(done, case, level)
    finally:
        outcomes.close()
    return SuiteResult(suite.directory, [*suite.bad_rows, *rows], [kept[i] for i in sorted(kept)])
