"""Running a campaign: the batch engine for `kinematic` with the Python controller, Dask for the rest.

Every (scenario, level, controller) run is a job. Jobs the batch engine can run exactly
(`batch.supports`) run in this process, a chunk at a time; every other job is a task on a
`dask.distributed` cluster: a `LocalCluster` of one single-threaded worker process per core
(or `workers`), or the cluster at `scheduler` (``tcp://host:8786``). A task carries the
scenario's case mapping, so a worker parses it and builds its own plant (MuJoCo model) and
controller (FMU instance) there: nothing unpicklable crosses. Results stream back in the
order they complete.

Nothing is lost: each row is appended to `<out>/rows.jsonl` (flushed) as it arrives. A
rerun with the same `out` reads it, skips the jobs already there and runs the rest; the
table is written from the journal sorted by job, so it is the same table either way.
`<out>/campaign.json` holds the campaign's fingerprint: another campaign's rows are refused.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.campaign import batch
from harness.campaign.rows import dumps, error_row, row_key, run_row, sort_rows
from harness.campaign.spec import Campaign
from harness.errors import CaseError, HarnessError

JOURNAL = "rows.jsonl"
META = "campaign.json"


@dataclass(frozen=True)
class Job:
    index: int
    params: Mapping[str, Any]
    level: str
    controller: str
    data: Mapping[str, Any] | None  # the case mapping (None: the scenario is invalid)
    error: str | None

    @property
    def key(self) -> tuple[int, str, str]:
        return self.index, self.level, self.controller


def plan(campaign: Campaign, fidelity: Iterable[str] | None = None, controller: str | None = None) -> list[tuple[Job, Any]]:
    """Every job of the campaign with its Case (None for an invalid scenario), in table order."""
    levels = tuple(fidelity or campaign.fidelity)
    backend = controller or campaign.controller
    jobs = []
    for index, params in enumerate(campaign.points()):
        scenario = campaign.scenario(index, params, levels)
        for level in levels:
            job = Job(index, scenario.params, level, backend, scenario.data if scenario.ok else None, scenario.error)
            jobs.append((job, scenario.case))
    return jobs


def run_job(job: Job) -> dict[str, Any]:
    """One job on the scalar engine (what a Dask worker runs): parse the case, run it, the row."""
    from harness.cases.loader import parse_case
    from harness.sim.runner import run_case

    try:
        case = parse_case(dict(job.data), f"scenario {job.index}")
        result = run_case(case, job.level, job.controller)
    except HarnessError as exc:  # a diverged simulation, an FMU that refused the scenario
        return error_row(job.index, job.params, job.level, job.controller, str(exc))
    return run_row(job.index, job.params, job.level, job.controller, "scalar", result.as_dict(), case.plant)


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
    from harness.atomic import write_text

    write_text(path, json.dumps(meta, indent=2) + "\n")


def _client(workers: int | None, scheduler: str | None):
    """A dask.distributed Client: on the cluster at `scheduler`, or on a new LocalCluster."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as exc:
            raise CaseError("--scheduler", None, f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_campaign(
    campaign: Campaign,
    out: Path,
    *,
    fidelity: Iterable[str] | None = None,
    controller: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    on_plan: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
) -> list[dict[str, Any]]:
    """Run every job of `campaign` not yet in `out`'s journal; return all its rows, sorted.

    `on_plan(total, done)` is called once the jobs are known, `on_row(row)` for each new row.
    `stop_after` ends the sweep after that many new rows (an interruption, for tests)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _check_meta(campaign, out)
    jobs = plan(campaign, fidelity, controller)
    done = read_journal(out)
    wanted = {job.key for job, _ in jobs}
    todo = [(job, case) for job, case in jobs if job.key not in done]
    if on_plan:
        on_plan(len(jobs), len(jobs) - len(todo))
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

        batched, remote = [], []
        for job, case in todo:
            if job.error is not None:
                if not record(error_row(job.index, job.params, job.level, job.controller, job.error)):
                    return _rows(done, wanted)
            elif job.controller == "python" and batch.supports(case, job.level):
                batched.append((job, case))
            else:
                remote.append(job)

        client = cluster = futures = None
        try:
            if remote:
                client, cluster = _client(workers, scheduler)
                futures = [client.submit(run_job, job, pure=False) for job in remote]
            # results stream in as the C threads finish their chunks, and each row is written then
            results = batch.iter_batch([c for _, c in batched], keep_diverged=True)
            try:
                for (job, case), result in zip(batched, results):
                    if isinstance(result, HarnessError):  # diverged, as the scalar engine's run would
                        row = error_row(job.index, job.params, job.level, job.controller, str(result))
                    else:
                        row = run_row(job.index, job.params, job.level, job.controller, "batch", result.as_dict(), case.plant)
                    if not record(row):
                        return _rows(done, wanted)
            finally:
                results.close()
            if futures:
                from distributed import as_completed

                for future in as_completed(futures):
                    if not record(future.result()):
                        return _rows(done, wanted)
        finally:
            if futures:
                client.cancel(futures)
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
    return _rows(done, wanted)


def _rows(done: Mapping[tuple[int, str, str], dict[str, Any]], wanted: set) -> list[dict[str, Any]]:
    return sort_rows(row for key, row in done.items() if key in wanted)
