"""Running a campaign: every job through `harness.sim.engine`, its scalar runs on Dask.

Every (scenario, level, controller) run is a job. The jobs are planned lazily, one scenario at
a time as the engines take them (`iter_plan`): the first rows come within a second whatever
the campaign's size, and no scenario's case is held longer than its run. `sim.engine` picks
each job's engine: the batch engine's runs in this process, a block at a time; every scalar run
is a task on a `dask.distributed` cluster: a `LocalCluster` of one single-threaded worker
process per core (or `workers`), or the cluster at `scheduler` (``tcp://host:8786``). A task
carries the scenario's case mapping and the Case the plan parsed from it (its numbers), so a
worker builds its own plant (MuJoCo model) and controller (FMU instance) there: nothing
unpicklable crosses. Results stream back in the order they complete.

A job's case is the scenario on the campaign's own levels and the job's level
(`Campaign.fidelity` and `--fidelity`'s level), checked as `run` checks a case file, claims
included (an `expect` that cannot fail there is the scenario's error): so a job's row depends
on the campaign and its key (index, level, controller) alone, whatever else the sweep runs.

A level without noise (not `levels.is_stochastic`) ignores the seed axes (`rows.SEED_AXES`:
`plant.seed`, `plant.seeds`): its run of a scenario at every seed value but the first is not a
job. The plan lists it as a repeat of the first seed's job, and the table rebuilds its row from
that job's row (`rows.repeat_row`, `same_as` naming the row it repeats) when it is assembled,
never in the journal: the journal holds the runs. A scenario the loader refuses is its own
error row at every seed value (its message names it).

Nothing is lost: each row is appended to the folder's journal (`folder.Folder`, flushed) as it
arrives. A rerun with the same `out` reads it, skips the jobs already there and runs the rest;
the table is assembled from the journal sorted by job, so it is the same table either way. What
the folder must prove before its rows are reused is `folder`'s. An error that is the
scenario's own (the loader's refusal, a diverged run, a formula its run cannot judge) is a row
like any other; any other error (an FMU that could not be loaded, a lost Dask worker) is a row
of this sweep's table but not of the journal: the next resume runs it again.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.campaign.folder import JOURNAL, META, Folder
from harness.campaign.folder import read_journal as folder_journal
from harness.campaign.rows import SEED_AXES, error_row, repeat_row, row_key, run_row, scenario_key, sort_rows
from harness.campaign.spec import Campaign, check_size
from harness.cases.levels import FIDELITY_LEVELS, is_stochastic
from harness.cases.loader import Case, check_claims, parse_case
from harness.cases.space import CONTROLLER_AXIS, Scenario
from harness.errors import CaseError, HarnessError, SimulationDiverged, one_line
from harness.sim.cluster import DaskSession, DaskTasks
from harness.sim.engine import Run, run_cases
from harness.sim.runner import RunResult, run_case

#: An error row's error is the scenario's own (a resume keeps it) for these; any other is retried.
OWN_ERRORS = (CaseError, SimulationDiverged)
__all__ = ["JOURNAL", "META", "Job", "Plan", "Repeat", "iter_plan", "plan", "read_journal", "run_campaign", "run_job"]


@dataclass(frozen=True)
class Job:
    index: int
    params: Mapping[str, Any]
    fidelity: str
    controller: str
    data: Mapping[str, Any] | None  # the case mapping (None: the scenario is invalid)
    error: str | None
    source: str = ""  # the scenario's source (`campaign.yaml[index]`), in its errors and rows

    @property
    def key(self) -> tuple[int, str, str]:
        return self.index, self.fidelity, self.controller


@dataclass(frozen=True)
class Repeat:
    """A job not run: the same run as job `of` (a level without noise, another seed value).
    `names` are its own values of the row's fields that name the scenario."""

    job: Job
    of: tuple[int, str, str]
    names: Mapping[str, str]


@dataclass(frozen=True)
class Plan:
    """A campaign's jobs to run, each with its Case (None for an invalid scenario), in table
    order, and its repeats: the rest of the table, one row per point and level (`plan`: the
    whole of `iter_plan`, for a look at a campaign's jobs)."""

    runs: list[tuple[Job, Any]]
    repeats: list[Repeat]

    @property
    def keys(self) -> set[tuple[int, str, str]]:
        """The key of every row of the table."""
        return {job.key for job, _ in self.runs} | {r.job.key for r in self.repeats}


def job_levels(campaign: Campaign, levels: Iterable[str]) -> dict[str, tuple[str, ...]]:
    """Each level's case levels: the campaign's own and that level, in FIDELITY_LEVELS order."""
    return {level: tuple(f for f in FIDELITY_LEVELS if f in campaign.fidelity or f == level) for level in levels}


def job_scenario(campaign: Campaign, index: int, params: Mapping[str, Any], levels: tuple[str, ...]) -> Scenario:
    """Scenario `index` at `params` on `levels`, checked as a case file is by `run`: its claims
    too (`loader.check_claims`: an `expect` that cannot fail there is the scenario's error)."""
    scenario = campaign.scenario(index, params, levels)
    if scenario.ok:
        try:
            check_claims(scenario.case)
        except CaseError as exc:
            return Scenario(scenario.params, scenario.data, None, str(exc))
    return scenario


def _refused(row: Mapping[str, Any]) -> bool:
    """A row of a scenario the loader refused (no engine ran it)."""
    return row.get("engine") is None and row.get("error") is not None


def iter_plan(
    campaign: Campaign,
    fidelity: Iterable[str] | None = None,
    controller: str | None = None,
    known: Mapping[tuple[int, str, str], Mapping[str, Any]] | None = None,
) -> Iterator[tuple[Job, Any] | Repeat]:
    """The campaign's jobs in table order, one scenario at a time: (job, its Case or None) for a
    run, a `Repeat` for a run of a level without noise at a seed value but the first (the first
    valid point of the same scenario up to the seed axes). A scenario whose every row is in
    `known` (the journal's rows) is not built again: its jobs come with no data and no case."""
    levels = tuple(fidelity or campaign.fidelity)
    default = controller or campaign.controller
    case_levels = job_levels(campaign, levels)
    seeded = any(name in SEED_AXES for name in campaign.axis_names)
    known = known or {}
    first: dict[tuple, int] = {}  # (level, scenario up to the seed axes) -> its first valid point's index
    for index, params in enumerate(campaign.iter_points()):
        source = f"{campaign.source}[{index}]"
        chosen = params.get(CONTROLLER_AXIS, default)  # an axis of controllers: the point's
        keys = [(index, level, chosen) for level in levels]
        if known and all(key in known for key in keys):
            for level, key in zip(levels, keys):
                if seeded and not is_stochastic(level) and not _refused(known[key]):
                    first.setdefault((level, scenario_key(params)), index)
                yield Job(index, params, level, chosen, None, None, source), None
            continue
        built: dict[tuple[str, ...], Scenario] = {}
        for level in levels:
            wanted = case_levels[level]
            if wanted not in built:
                built[wanted] = job_scenario(campaign, index, params, wanted)
            scenario = built[wanted]
            job = Job(index, scenario.params, level, chosen, scenario.data if scenario.ok else None, scenario.error, source)
            if seeded and scenario.ok and not is_stochastic(level):
                of = first.setdefault((level, scenario_key(scenario.params)), index)
                if of != index:
                    yield Repeat(job, (of, level, chosen), {"scenario": scenario.case.name, "source": source})
                    continue
            yield job, scenario.case


def plan(campaign: Campaign, fidelity: Iterable[str] | None = None, controller: str | None = None) -> Plan:
    """Every job of the campaign (`iter_plan`), held: the runs and the repeats."""
    runs, repeats = [], []
    for item in iter_plan(campaign, fidelity, controller):
        (repeats if isinstance(item, Repeat) else runs).append(item)
    return Plan(runs, repeats)


def run_job(job: Job, case: Case | None = None) -> dict[str, Any]:
    """One job on the scalar engine (what a Dask worker runs): parse the case (or take `case`, the
    one the plan parsed from the job's data: a Case pickles as its numbers, and parsing it again
    would cost a worker some 2 % of a MuJoCo run), run it, the row. An error of the scenario's own
    (`OWN_ERRORS`) is its row; any other is raised (it is retried)."""
    try:
        case = case if case is not None else parse_case(dict(job.data), job.source)
        result = run_case(case, job.fidelity, job.controller)
    except OWN_ERRORS as exc:  # a diverged simulation, a formula the run cannot judge
        return error_row(job.index, job.params, job.fidelity, job.controller, str(exc), engine="scalar")
    return run_row(job.index, job.params, job.fidelity, job.controller, "scalar", result.as_dict(), case.plant)


def read_journal(out: Path, campaign: Campaign) -> dict[tuple[int, str, str], dict[str, Any]]:
    """The rows of `out`'s journal by job key, each proved to be `campaign`'s (`folder.read_journal`)."""
    return folder_journal(Path(out) / JOURNAL, campaign.fingerprint())


class _Stop(Exception):
    """`stop_after` rows were written: the sweep ends here, as if interrupted."""


def _outcome_row(job: Job, engine: str, outcome: Any, case: Any) -> tuple[dict[str, Any], bool]:
    """The row of a run's outcome, and whether the journal keeps it (an error of the scenario's
    own, or none: the rest is retried by the next resume)."""
    if isinstance(outcome, RunResult):
        return run_row(job.index, job.params, job.fidelity, job.controller, engine, outcome.as_dict(), case.plant), True
    if isinstance(outcome, Mapping):  # a Dask worker's row
        return dict(outcome), True
    message = str(outcome) if isinstance(outcome, HarnessError) else f"{type(outcome).__name__}: {outcome}"
    row = error_row(job.index, job.params, job.fidelity, job.controller, one_line(message), engine=engine)
    return row, isinstance(outcome, OWN_ERRORS)


def run_campaign(
    campaign: Campaign,
    out: Path,
    *,
    fidelity: Iterable[str] | None = None,
    controller: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    scheduler: str | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
    session: DaskSession | None = None,
) -> list[dict[str, Any]]:
    """Run every job of `campaign` not yet in `out`'s journal; return all its rows, sorted.

    `workers`: the local Dask worker processes of the scalar runs (default one per core);
    `threads`: the batch engine's C threads (default one per core).
    `on_progress(completed, total)` is called at the start and as each row of the table is
    known (total: every row, a run or a repeat), `on_row(row)` for each new row.
    `stop_after` ends the sweep after that many new rows (an interruption, for tests).
    `session`: the Dask session whose cluster runs the scalar runs (left running: a command that
    runs campaigns in a row starts one); None: one started for this campaign, closed at its end."""
    levels = tuple(fidelity or campaign.fidelity)
    chosen = controller or campaign.controller
    check_size(campaign.n_scenarios, levels, campaign.source if fidelity is None else "--fidelity", None)
    total = campaign.n_scenarios * len(levels)
    with Folder(campaign, Path(out)) as folder:
        known = folder.rows
        table: dict[tuple[int, str, str], dict[str, Any]] = {}
        repeats: list[Repeat] = []
        pending: dict[int, tuple[Job, Any]] = {}  # a run's index in run_cases -> its job and case
        axis = CONTROLLER_AXIS in campaign.axis_names  # then each point names its own
        completed = sum(1 for key in known if key[0] < campaign.n_scenarios and key[1] in levels and (axis or key[2] == chosen))
        new = 0
        if on_progress:
            on_progress(completed, total)

        def record(row: dict[str, Any], keep: bool = True) -> None:
            """A new row of the table (and of the journal, with `keep`); _Stop after `stop_after`."""
            nonlocal new, completed
            if keep:
                folder.append(row)
            table[row_key(row)] = row
            new += 1
            completed += 1
            if on_row:
                on_row(row)
            if on_progress:
                on_progress(completed, total)
            if stop_after is not None and new >= stop_after:
                raise _Stop

        def runs() -> Iterator[Run]:
            """The runs still to make, planned as run_cases takes them."""
            nonlocal completed
            position = 0
            for item in iter_plan(campaign, levels, chosen, known):
                if isinstance(item, Repeat):
                    repeats.append(item)
                    completed += 1
                    continue
                job, case = item
                if job.key in known:
                    row = known[job.key]
                    if row["params"] != dict(job.params):
                        raise CaseError(
                            str(folder.out / JOURNAL), None, f"the row of run {job.key} is not this campaign's point {job.index}"
                        )
                    table[job.key] = row
                elif job.error is not None:
                    record(error_row(job.index, job.params, job.fidelity, job.controller, job.error))
                else:
                    pending[position] = (job, case)
                    position += 1
                    yield Run(case, job.fidelity, job.controller)

        executor = DaskTasks(lambda index: (run_job, pending[index]), workers, scheduler, catch=True, shared=session)
        outcomes = run_cases(runs(), threads=threads, scalar=executor)
        try:
            for i, engine, outcome in outcomes:
                job, case = pending.pop(i)
                record(*_outcome_row(job, engine, outcome, case))
        except _Stop:
            pass
        finally:
            outcomes.close()  # the batch engine's threads, now rather than when collected
            executor.close()
        if on_progress:
            on_progress(completed, total)
    return assemble(table, repeats)


def assemble(rows: Mapping[tuple[int, str, str], dict[str, Any]], repeats: Iterable[Repeat]) -> list[dict[str, Any]]:
    """The table's rows, sorted: each job's row, a repeat's rebuilt from the row it repeats (a
    row of its own in `rows` is kept); `same_as` on every row."""
    rows = dict(rows)
    for repeat in repeats:
        if repeat.job.key not in rows and repeat.of in rows:
            rows[repeat.job.key] = repeat_row(rows[repeat.of], repeat.job.index, repeat.job.params, repeat.names)
    return sort_rows({**row, "same_as": row.get("same_as")} for row in rows.values())


def _rows(done: Mapping[tuple[int, str, str], dict[str, Any]], jobs: Plan) -> list[dict[str, Any]]:
    """`assemble` of the rows of `done` that are `jobs`'s."""
    wanted = jobs.keys
    return assemble({key: row for key, row in done.items() if key in wanted}, jobs.repeats)
