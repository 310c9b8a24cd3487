"""Runs on a Dask cluster: the client every command that spreads scalar runs uses.

`dask_client(workers, scheduler)`: a `dask.distributed` client on the cluster at `scheduler`
(``tcp://host:8786``), or on a new `LocalCluster` of `workers` single-threaded worker
processes (default one per core). `DaskRuns` runs cases there with `runner.run_case` (each
worker builds its own plant and controller; a Case pickles as its numbers), as the
population of a case's robots needs it (`runner.RunsElsewhere`) and as `engine.run_cases`'s
`scalar` executor. The campaign engine, the falsifier and the sensitivity analysis start
their clusters here.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator, Sequence
from typing import Any

from harness.cases.loader import Case
from harness.errors import CaseError, HarnessError
from harness.sim.runner import RunResult, run_case


def dask_client(workers: int | None = None, scheduler: str | None = None):
    """(client, cluster): a dask.distributed Client on the cluster at `scheduler`, or on a new
    LocalCluster of `workers` processes (cluster None when the scheduler was given)."""
    from distributed import Client, LocalCluster  # heavy (about 1 s): only runs spread over processes need it

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as exc:
            raise CaseError("--scheduler", None, f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    n = workers or os.cpu_count() or 1
    # Workers' own log lines off (a heartbeat that times out as the cluster closes is not the
    # user's concern); a task's error still reaches the caller through its future.
    cluster = LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.CRITICAL
    )
    return Client(cluster), cluster


def run_or_error(case: Case, fidelity: str, controller: str) -> Any:
    """One run (what a worker does): its RunResult, or the HarnessError that ended it."""
    try:
        return run_case(case, fidelity, controller)
    except HarnessError as exc:
        return exc


class DaskRuns:
    """Cases run on a Dask cluster, started on the first call and kept until `close`.

    Called with (cases, fidelity, controller): their RunResults in order, the first error
    raised (a population's robot that diverged ends the population's run, as it would here)."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        self.workers, self.scheduler = workers, scheduler
        self.client = self.cluster = None
        self._pending: list[Any] = []

    def _start(self):
        if self.client is None:
            self.client, self.cluster = dask_client(self.workers, self.scheduler)
        return self.client

    def submit(self, cases: Sequence[Case], fidelity: str, controller: str) -> list[Any]:
        """Futures of the runs of `cases` (each a RunResult or a HarnessError when done)."""
        client = self._start()
        futures = [client.submit(run_or_error, c, fidelity, controller, pure=False) for c in cases]
        self._pending += futures
        return futures

    def each(self, futures: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """(index, outcome) of each future, as they finish."""
        from distributed import as_completed  # see dask_client

        index = {f.key: i for i, f in enumerate(futures)}
        for future in as_completed(list(futures)):
            yield index[future.key], future.result()

    def __call__(self, cases: Sequence[Case], fidelity: str, controller: str) -> list[RunResult]:
        futures = self.submit(cases, fidelity, controller)
        outcomes: list[Any] = [None] * len(futures)
        for i, outcome in self.each(futures):
            outcomes[i] = outcome
        for outcome in outcomes:
            if isinstance(outcome, HarnessError):
                raise outcome
        return outcomes

    def close(self) -> None:
        if self._pending and self.client is not None:
            self.client.cancel(self._pending)
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None

    def __enter__(self) -> DaskRuns:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
