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
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from harness.cases.loader import Case
from harness.errors import CaseError, HarnessError
from harness.sim.runner import RunResult, run_case

#: A worker process's preload (the text of a script, as dask.distributed takes one): Ctrl-C
#: reaches every process of the terminal's group, and the command's own process handles it
#: (closes the cluster, keeps the journal, exits 130 with one line); a worker that took it too
#: would print its traceback on the way out.
IGNORE_CTRL_C = "import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"


#: The local cluster's housekeeping, slowed: an idle 2-worker cluster's event-loop ticks (every 20
#: ms), system monitors (500 ms) and the workers' statistical profilers (10 ms) took 0.64 s of CPU
#: in 5 s (6 % of a 2-core machine, taken from the runs); with these, 0.23 s. They feed the
#: dashboard, which a local cluster here does not serve; the memory monitor is left as it is.
QUIET_CLUSTER = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.profile.enabled": False,
}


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
    import dask

    with dask.config.set(QUIET_CLUSTER):  # read as the scheduler, the workers and the client start
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            # no dashboard; its HTTP server (health routes) on a free port, not 8787: two
            # commands at once would warn "Port 8787 is already in use"
            scheduler_kwargs={"dashboard_address": ":0"},
            silence_logs=logging.CRITICAL,
            preload=[IGNORE_CTRL_C],
        )
        return Client(cluster), cluster


def run_or_error(case: Case, fidelity: str, controller: str) -> Any:
    """One run (what a worker does): its RunResult, or the HarnessError that ended it."""
    try:
        return run_case(case, fidelity, controller)
    except HarnessError as exc:
        return exc


class DaskSession:
    """A Dask client (and the LocalCluster it started) for one command: started on first use,
    ended by `close`, which cancels what is still pending. A context manager.

    With `shared` (another session), it runs on that session's client, started there on first
    use and left running by `close` (which still cancels this one's pending work): a command
    that runs several campaigns in a row (a design that grows) starts its cluster once, not
    once per campaign (about 2 s of a 2-core machine each, the workers' imports and models)."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None, shared: DaskSession | None = None) -> None:
        self.workers, self.scheduler, self.shared = workers, scheduler, shared
        self.client = self.cluster = None

    def start(self):
        """The client, the cluster started on the first call (the shared session's, with `shared`)."""
        if self.client is None:
            if self.shared is not None:
                self.client = self.shared.start()
            else:
                self.client, self.cluster = dask_client(self.workers, self.scheduler)
        return self.client

    def pending(self) -> list[Any]:
        """The futures `close` cancels (a subclass's own)."""
        return []

    def close(self) -> None:
        futures = self.pending()
        if futures and self.client is not None:
            self.client.cancel(futures)
        if self.client is not None and self.shared is None:  # a shared client is its owner's to close
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class DaskTasks(DaskSession):
    """A scalar executor of `engine.run_cases` (submit / ready / rest): run `index` becomes the
    Dask task `task(index)` = (function, arguments), submitted as the runs are planned (the
    cluster starts on the first; none when every run is the batch engine's). With `catch`, an
    exception a task raised (or a lost worker) is returned as that run's outcome, not raised."""

    def __init__(
        self,
        task: Callable[[int], tuple[Callable[..., Any], tuple[Any, ...]]],
        workers: int | None = None,
        scheduler: str | None = None,
        catch: bool = False,
        shared: DaskSession | None = None,
    ) -> None:
        super().__init__(workers, scheduler, shared)
        self.task, self.catch = task, catch
        self.futures: dict[Any, int] = {}

    def submit(self, index: int, run: Any) -> None:
        function, arguments = self.task(index)
        self.futures[self.start().submit(function, *arguments, pure=False)] = index

    def _take(self, future) -> tuple[int, Any]:
        index = self.futures.pop(future)
        if not self.catch:
            return index, future.result()
        try:
            return index, future.result()
        except Exception as exc:  # raised by the task (not the scenario's own error), or a worker lost
            return index, exc

    def ready(self) -> Iterator[tuple[int, Any]]:
        for future in [f for f in self.futures if f.done()]:
            yield self._take(future)

    def rest(self) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed  # see dask_client

        if self.futures:
            for future in as_completed(list(self.futures)):
                yield self._take(future)

    def pending(self) -> list[Any]:
        futures = list(self.futures)
        self.futures.clear()
        return futures


class DaskRuns(DaskSession):
    """Cases run on a Dask cluster, started on the first call and kept until `close`.

    Called with (cases, fidelity, controller): their RunResults in order, the first error
    raised (a population's robot that diverged ends the population's run, as it would here)."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        super().__init__(workers, scheduler)
        self._pending: list[Any] = []

    def submit(self, cases: Sequence[Case], fidelity: str, controller: str) -> list[Any]:
        """Futures of the runs of `cases` (each a RunResult or a HarnessError when done)."""
        client = self.start()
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
        done = set(futures)
        self._pending = [f for f in self._pending if f not in done]
        for outcome in outcomes:
            if isinstance(outcome, HarnessError):
                raise outcome
        return outcomes

    def pending(self) -> list[Any]:
        futures, self._pending = self._pending, []
        return futures
