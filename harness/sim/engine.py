"""The simulation API: run cases, each on the engine it needs, chosen once, here.

Two engines close the same loop. The scalar engine (`runner.run_case` around
`runner.simulate`) runs any level with any controller back-end and observers. The batch
engine (`batch`) runs the `kinematic` level with the Python controller, many runs in a few
C calls, equal to the scalar run step by step (the batch-equals-scalar tests). `engine_for`
is the only place that picks between them: campaigns, the falsifier and benchmarks call
`run` or `run_cases` and never choose.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from harness.backends import controller_of
from harness.cases.loader import Case
from harness.errors import BackendError, HarnessError
from harness.sim import batch
from harness.sim.runner import Observer, RunResult, run_case

ENGINES = ("batch", "scalar")


@dataclass(frozen=True)
class Run:
    """One run to make: a case on a fidelity level with a controller (None: the case's own)."""

    case: Case
    fidelity: str = "kinematic"
    controller: str | None = None
    #: The MuJoCo levels' plant: the harness's own loop, or the Kobuki FMU (`fmu`, `fmu3`).
    plant: str = "python"


_batch_available: bool | None = None


def batch_available() -> bool:
    """True once the batch engine's library is built and loaded (first call: built now);
    False where it cannot be (no C compiler): every run then goes to the scalar engine, the
    same results a little slower."""
    global _batch_available
    if _batch_available is None:
        try:
            batch.load_library()
            _batch_available = True
        except BackendError:
            _batch_available = False
    return _batch_available


def engine_for(case: Case, fidelity: str = "kinematic", controller: str | None = None, observers: Sequence[Observer] = ()) -> str:
    """`batch` when the batch engine runs `case` exactly as the scalar one would (the kinematic
    level, TFL's Python controller, nothing watching the steps, a path the C core holds) and its
    library could be built here, else `scalar` (every other controller: a contract controller too)."""
    if controller_of(case, controller) == "python" and not observers and batch.supports(case, fidelity) and batch_available():
        return "batch"
    return "scalar"


def run(
    case: Case,
    fidelity: str = "kinematic",
    controller: str | None = None,
    observers: Sequence[Observer] = (),
    fmu_directory: Path | None = None,
) -> RunResult:
    """One run of `case`, judged, on the engine `engine_for` picks (the same result on either)."""
    if engine_for(case, fidelity, controller, observers) == "batch":
        (result,) = batch.run_batch([case], threads=1)
        return result
    return run_case(case, fidelity, controller, observers, fmu_directory)


class ScalarExecutor(Protocol):
    """Runs the scalar runs of `run_cases` elsewhere (a Dask cluster, say): each is handed over
    as it is planned, and its outcome comes back whenever it is done."""

    def submit(self, index: int, run: Run) -> None:
        """Start run `index` (a position in the runs given to `run_cases`)."""

    def ready(self) -> Iterable[tuple[int, Any]]:
        """(index, outcome) of the runs finished since the last call, without waiting."""

    def rest(self) -> Iterable[tuple[int, Any]]:
        """(index, outcome) of every run not yet given, as each finishes."""


#: The batch runs are run in blocks of consecutive runs as they are planned: the first block
#: this small (a first row a fraction of a second after a sweep starts), each next one eight
#: times the last (few restarts of the engine's pipeline), up to LAST_BLOCK (the memory of a
#: block's cases, a few MB, stays flat).
FIRST_BLOCK = 32
LAST_BLOCK = 4096
#: After a batch run raised, its neighbours run in groups from one run up, doubling while they
#: hold; at this many the engine streams again (many bad runs in a row cost a run each, not a block each).
STREAM_AGAIN = 256


def run_cases(
    runs: Iterable[Run], *, threads: int | None = None, scalar: ScalarExecutor | None = None
) -> Iterator[tuple[int, str, Any]]:
    """Every run of `runs`, taken one at a time (an iterator is planned as the runs go): (index
    in `runs`, engine, outcome) as each finishes. An outcome is the RunResult, or the HarnessError
    that ended that run alone (a diverged simulation, a formula its run cannot judge, an FMU that
    refused it): one run's error never stops the others, on either engine.

    The batch runs go through the batch engine in blocks (FIRST_BLOCK up to LAST_BLOCK); the
    scalar ones, with `scalar`, are handed to it as they come and their outcomes yielded
    between blocks and at the end; without it they run here, in order. `threads`: the batch
    engine's C threads (default one per core)."""
    block: list[tuple[int, Case]] = []
    size = FIRST_BLOCK
    for i, r in enumerate(runs):
        if engine_for(r.case, r.fidelity, r.controller) == "batch":
            block.append((i, r.case))
            if len(block) < size:
                continue
            yield from _batch_block(block, threads)
            block, size = [], min(8 * size, LAST_BLOCK)
            if scalar is not None:
                yield from ((j, "scalar", outcome) for j, outcome in scalar.ready())
        elif scalar is not None:
            scalar.submit(i, r)
        else:
            try:
                outcome = run_case(r.case, r.fidelity, r.controller, plant=r.plant)
            except HarnessError as exc:
                outcome = exc
            yield i, "scalar", outcome
    if block:
        yield from _batch_block(block, threads)
    if scalar is not None:
        yield from ((j, "scalar", outcome) for j, outcome in scalar.rest())


def _batch_block(block: list[tuple[int, Case]], threads: int | None) -> Iterator[tuple[int, str, Any]]:
    """The batch engine's outcomes of `block` ((index, case) pairs), in order. A run whose
    judging raises a HarnessError takes the batch engine's chunk with it (`batch.iter_batch`
    raises): the runs from there on are run again, in growing groups, until the one that raised
    is alone and that error is its outcome (`_isolate`); then the engine streams again."""
    batch.load_library()  # an engine that cannot be built is no one run's error: it raises here
    cases = [case for _, case in block]
    start = 0
    while start < len(cases):
        results = batch.iter_batch(cases[start:], keep_diverged=True, threads=threads)
        try:
            for outcome in results:
                yield block[start][0], "batch", outcome
                start += 1
            return
        except HarnessError:
            pass
        finally:
            results.close()
        for j, outcome in _isolate(cases, start):
            yield block[j][0], "batch", outcome
            start = j + 1


def _isolate(cases: Sequence[Case], start: int) -> Iterator[tuple[int, Any]]:
    """(position, outcome) from `start` on, run in groups of 1, 2, 4, ... while they hold (a group
    that raises is run again in halves), up to STREAM_AGAIN runs in a group or the end."""
    size = 1
    while start < len(cases) and size < STREAM_AGAIN:
        group = cases[start : start + size]
        try:
            outcomes, held = batch.run_batch(group, keep_diverged=True, threads=1), True
        except HarnessError as exc:
            if size > 1:
                size //= 2
                continue
            outcomes, held = [exc], False
        for k, outcome in enumerate(outcomes):
            yield start + k, outcome
        start += len(group)
        size = 2 * size if held else 1
