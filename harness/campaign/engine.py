"""Running a campaign: every job through `harness.sim.engine`, its scalar runs on Dask.

Every (scenario, level, controller) run is a job. `sim.engine` picks each job's engine: the
batch engine's run in this process, a chunk at a time; every scalar run is a task on a
`dask.distributed` cluster: a `LocalCluster` of one single-threaded worker process per core
(or `workers`), or the cluster at `scheduler` (``tcp://host:8786``). A task carries the
scenario's case mapping, so a worker parses it and builds its own plant (MuJoCo model) and
controller (FMU instance) there: nothing unpicklable crosses. Results stream back in the
order they complete.

A level without noise (not `levels.is_stochastic`) ignores the seed axis (`plant.seed`): its
run of a scenario at every seed value but the first is not a job. `plan` lists it as a repeat
of the first seed's job, and the table rebuilds its row from that job's row (`rows.repeat_row`,
`same_as` naming the row it repeats) when it is assembled, never in the journal: the journal
holds the runs, so its keys, the fingerprint and a resume are as they were, and a journal that
holds such repeats (an older sweep's) keeps its rows. A scenario the loader refuses is its own
error row at every seed value (its message names it).

Nothing is lost: each row is appended to `<out>/rows.jsonl` (flushed) as it arrives. A
rerun with the same `out` reads it, skips the jobs already there and runs the rest; the
table is written from the journal sorted by job, so it is the same table either way.
`<out>/campaign.json` holds the campaign's fingerprint: another campaign's rows are refused.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.atomic import write_text
from harness.campaign.rows import dumps, error_row, repeat_row, row_key, run_row, scenario_key, sort_rows
from harness.campaign.spec import Campaign
from harness.cases.levels import is_stochastic
from harness.cases.loader import parse_case
from harness.errors import CaseError, HarnessError
from harness.sim.cluster import dask_client
from harness.sim.engine import Run, run_cases
from harness.sim.runner import RunResult, run_case

JOURNAL = "rows.jsonl"
META = "campaign.json"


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
    order, and its repeats: the rest of the table, one row per point and level."""

    runs: list[tuple[Job, Any]]
    repeats: list[Repeat]

    @property
    def keys(self) -> set[tuple[int, str, str]]:
        """The key of every row of the table."""
        return {job.key for job, _ in self.runs} | {r.job.key for r in self.repeats}


def plan(campaign: Campaign, fidelity: Iterable[str] | None = None, controller: str | None = None) -> Plan:
    """Every job of the campaign: the runs, and the repeats of a level without noise at every
    seed value but the first (the first valid point of the same scenario up to the seed)."""
    levels = tuple(fidelity or campaign.fidelity)
    chosen = controller or campaign.controller
    runs, repeats = [], []
    first: dict[tuple, int] = {}  # scenario up to the seed -> its first valid point's index
    for index, params in enumerate(campaign.points()):
        scenario = campaign.scenario(index, params, levels)
        if scenario.ok:
            first.setdefault(scenario_key(scenario.params), index)
        of = first.get(scenario_key(scenario.params)) if scenario.ok else None
        for level in levels:
            source = f"{campaign.source}[{index}]"
            job = Job(index, scenario.params, level, chosen, scenario.data if scenario.ok else None, scenario.error, source)
            if of is not None and of != index and not is_stochastic(level):
                names = {"scenario": scenario.case.name, "source": source}
                repeats.append(Repeat(job, (of, level, chosen), names))
            else:
                runs.append((job, scenario.case))
    return Plan(runs, repeats)


def run_job(job: Job) -> dict[str, Any]:
    """One job on the scalar engine (what a Dask worker runs): parse the case, run it, the row."""
    try:
        case = parse_case(dict(job.data), job.source)
        result = run_case(case, job.fidelity, job.controller)
    except HarnessError as exc:  # a diverged simulation, an FMU that refused the scenario
        return error_row(job.index, job.params, job.fidelity, job.controller, str(exc))
    return run_row(job.index, job.params, job.fidelity, job.controller, "scalar", result.as_dict(), case.plant)


def read_journal(out: Path) -> dict[tuple[int, str, str], dict[str, Any]]:
    """The rows already written to `out`'s journal, by job key. A last line cut short by an
    interruption is dropped (its job runs again)."""
    rows: dict[tuple[int, str, str], dict[str, Any]] = {}
    path = out / JOURNAL
    if not path.is_file():
        return rows
    with open(path, encoding="utf-8") as handle:
        for line in handle:
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and "level" in row and "fidelity" not in row:
                row["fidelity"] = row.pop("level")  # a journal written before rows named it `fidelity`
            rows[row_key(row)] = row
    return rows


def _check_meta(campaign: Campaign, out: Path) -> None:
    meta = {"name": campaign.name, "source": campaign.source, "fingerprint": campaign.fingerprint()}
    path = out / META
    if path.is_file():
        try:
            old = json.loads(path.read_text())
        except json.JSONDecodeError:
            old = {}
        if old.get("fingerprint") != meta["fingerprint"]:
            raise CaseError(
                str(out),
                None,
                f"holds the rows of another campaign ({old.get('name')!r} from {old.get('source')}); choose another --out",
            )
        return
    write_text(path, json.dumps(meta, indent=2) + "\n")


def _client(workers: int | None, scheduler: str | None):
    """A dask.distributed Client: on the cluster at `scheduler`, or on a new LocalCluster (sim.cluster)."""
    return dask_client(workers, scheduler)


class _DaskExecutor:
    """The scalar runs of a campaign as Dask tasks (`run_job`, which returns the row): the
    cluster starts on the first call (none when every run is the batch engine's)."""

    def __init__(self, jobs: list[Job], workers: int | None, scheduler: str | None) -> None:
        self.jobs, self.workers, self.scheduler = jobs, workers, scheduler
        self.client = self.cluster = None
        self.futures: dict[Any, int] = {}

    def __call__(self, indices: list[int]):
        self.client, self.cluster = _client(self.workers, self.scheduler)
        self.futures = {self.client.submit(run_job, self.jobs[i], pure=False): i for i in indices}
        return self._finished()

    def _finished(self):
        from distributed import as_completed  # see _client

        for future in as_completed(list(self.futures)):
            yield self.futures[future], future.result()

    def close(self) -> None:
        if self.futures:
            self.client.cancel(list(self.futures))
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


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
    on_plan: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
) -> list[dict[str, Any]]:
    """Run every job of `campaign` not yet in `out`'s journal; return all its rows, sorted.

    `workers`: the local Dask worker processes of the scalar runs (default one per core);
    `threads`: the batch engine's C threads (default one per core).
    `on_plan(total, done)` is called once the jobs are known, `on_row(row)` for each new row.
    `stop_after` ends the sweep after that many new rows (an interruption, for tests)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _check_meta(campaign, out)
    jobs = plan(campaign, fidelity, controller)
    done = read_journal(out)
    todo = [(job, case) for job, case in jobs.runs if job.key not in done]
    if on_plan:
        on_plan(len(jobs.runs), len(jobs.runs) - len(todo))
    new = 0

    with open(out / JOURNAL, "a", encoding="utf-8") as journal:

        def record(row: dict[str, Any]) -> bool:
            """Write a row; False once `stop_after` rows were written."""
            nonlocal new
            journal.write(dumps(row) + "\n")
            journal.flush()
            done[row_key(row)] = row
            new += 1
            if on_row:
                on_row(row)
            return stop_after is None or new < stop_after

        runnable = []
        for job, case in todo:
            if job.error is not None:
                if not record(error_row(job.index, job.params, job.fidelity, job.controller, job.error)):
                    return _rows(done, jobs)
            else:
                runnable.append((job, case))
        executor = _DaskExecutor([job for job, _ in runnable], workers, scheduler)
        runs = run_cases([Run(case, job.fidelity, job.controller) for job, case in runnable], threads=threads, scalar=executor)
        try:
            for i, engine, outcome in runs:
                job, case = runnable[i]
                if isinstance(outcome, RunResult):
                    row = run_row(job.index, job.params, job.fidelity, job.controller, engine, outcome.as_dict(), case.plant)
                elif isinstance(outcome, HarnessError):  # diverged, as the scalar engine's run would
                    row = error_row(job.index, job.params, job.fidelity, job.controller, str(outcome))
                else:  # a Dask worker's row
                    row = outcome
                if not record(row):
                    return _rows(done, jobs)
        finally:
            runs.close()
            executor.close()
    return _rows(done, jobs)


def _rows(done: Mapping[tuple[int, str, str], dict[str, Any]], jobs: Plan) -> list[dict[str, Any]]:
    """The table's rows: each job's row in the journal, a repeat's rebuilt from the row it
    repeats (a journal's own row of it, from a sweep that ran it, is kept); `same_as` on every row."""
    wanted = jobs.keys
    rows = {key: row for key, row in done.items() if key in wanted}
    for repeat in jobs.repeats:
        if repeat.job.key not in rows and repeat.of in done:
            rows[repeat.job.key] = repeat_row(done[repeat.of], repeat.job.index, repeat.job.params, repeat.names)
    return sort_rows({**row, "same_as": row.get("same_as")} for row in rows.values())
