"""A suite's scalar runs on the campaign engine's Dask workers: `tfl-harness suite --workers N`.

`sim.suite.run_suite` runs the batch engine's runs in this process and hands the others to
an executor; this one makes each a task on the cluster a sweep uses (`engine._client`: a
`LocalCluster` of `workers` single-threaded processes, or the scheduler at an address). A
task carries the Case and returns the run's row (`sim.suite.run_job`), so the worker builds
its own plant and controller and only plain data comes back.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

from harness.campaign.engine import _client
from harness.cases.loader import Case
from harness.sim.suite import run_job


class SuiteWorkers:
    """A `sim.engine.ScalarExecutor` over `jobs` ((case, level) pairs): the cluster starts on the
    first submitted run (none when every run is the batch engine's); `close` ends it. A context manager."""

    def __init__(self, jobs: Sequence[tuple[Case, str]], controller: str, workers: int | None, scheduler: str | None = None):
        self.jobs, self.controller, self.workers, self.scheduler = list(jobs), controller, workers, scheduler
        self.client = self.cluster = None
        self.futures: dict[Any, int] = {}

    def submit(self, index: int, run) -> None:
        """Start run `index` of the suite's jobs on the cluster (started on the first)."""
        if self.client is None:
            self.client, self.cluster = _client(self.workers, self.scheduler)
        case, level = self.jobs[index]
        self.futures[self.client.submit(run_job, case, level, self.controller, pure=False)] = index

    def ready(self) -> Iterator[tuple[int, dict[str, Any]]]:
        for future in [f for f in self.futures if f.done()]:
            yield self.futures.pop(future), future.result()

    def rest(self) -> Iterator[tuple[int, dict[str, Any]]]:
        from distributed import as_completed  # heavy (about 1 s): only a suite with --workers needs it

        if self.futures:
            for future in as_completed(list(self.futures)):
                yield self.futures.pop(future), future.result()

    def close(self) -> None:
        if self.futures:
            self.client.cancel(list(self.futures))
            self.futures.clear()
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None

    def __enter__(self) -> SuiteWorkers:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
