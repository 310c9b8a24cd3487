"""A suite's scalar runs on the campaign engine's Dask workers: `tfl-harness suite --workers N`.

`sim.suite.run_suite` runs the batch engine's runs in this process and hands the others to
an executor; this one makes each a task on the cluster a sweep uses (`sim.cluster.dask_client`: a
`LocalCluster` of `workers` single-threaded processes, or the scheduler at an address). A
task carries the Case and returns the run's row (`sim.suite.run_job`), so the worker builds
its own plant and controller and only plain data comes back.
"""

from __future__ import annotations

from collections.abc import Sequence

from harness.cases.loader import Case
from harness.sim.cluster import DaskTasks
from harness.sim.suite import run_job


class SuiteWorkers(DaskTasks):
    """A `sim.engine.ScalarExecutor` over `jobs` ((case, level) pairs): each run a Dask task
    (`sim.suite.run_job`, which returns its row); the cluster starts on the first submitted run
    (none when every run is the batch engine's); `close` ends it. A context manager."""

    def __init__(
        self,
        jobs: Sequence[tuple[Case, str]],
        controller: str,
        workers: int | None,
        scheduler: str | None = None,
        plant: str = "python",
    ):
        jobs = list(jobs)
        super().__init__(lambda index: (run_job, (*jobs[index], controller, None, plant)), workers, scheduler)
