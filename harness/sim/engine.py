"""The simulation API: run cases, each on the engine it needs, chosen once, here.

Two engines close the same loop. The scalar engine (`runner.run_case` around
`runner.simulate`) runs any level with any controller back-end and observers. The batch
engine (`batch`) runs the `kinematic` level with the Python controller, many runs in a few
C calls, equal to the scalar run step by step (the batch-equals-scalar tests). `engine_for`
is the only place that picks between them: campaigns, the falsifier and benchmarks call
`run` or `run_cases` and never choose.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.cases.loader import Case
from harness.errors import BackendError, HarnessError
from harness.sim import batch
from harness.sim.runner import Observer, RunResult, run_case

ENGINES = ("batch", "scalar")


@dataclass(frozen=True)
class Run:
    """One run to make: a case on a fidelity level with a controller back-end."""

    case: Case
    fidelity: str = "kinematic"
    controller: str = "python"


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


def engine_for(case: Case, fidelity: str = "kinematic", controller: str = "python", observers: Sequence[Observer] = ()) -> str:
    """`batch` when the batch engine runs `case` exactly as the scalar one would (the kinematic
    level, the Python controller, nothing watching the steps, a path the C core holds) and its
    library could be built here, else `scalar`."""
    if controller == "python" and not observers and batch.supports(case, fidelity) and batch_available():
        return "batch"
    return "scalar"


def run(
    case: Case,
    fidelity: str = "kinematic",
    controller: str = "python",
    observers: Sequence[Observer] = (),
    fmu_directory: Path | None = None,
) -> RunResult:
    """One run of `case`, judged, on the engine `engine_for` picks (the same result on either)."""
    if engine_for(case, fidelity, controller, observers) == "batch":
        (result,) = batch.run_batch([case], threads=1)
        return result
    return run_case(case, fidelity, controller, observers, fmu_directory)


#: Runs the scalar runs of `run_cases` elsewhere (a Dask cluster, say): given their indices,
#: it yields (index, outcome) as each finishes. It is called before the batch runs start,
#: so that its runs overlap them.
ScalarExecutor = Callable[[list[int]], Iterable[tuple[int, Any]]]


def run_cases(
    runs: Sequence[Run], *, threads: int | None = None, scalar: ScalarExecutor | None = None
) -> Iterator[tuple[int, str, Any]]:
    """Every run of `runs`: (index in `runs`, engine, outcome), the batch runs first (in order,
    as the C threads finish their chunks), then the scalar ones. An outcome is the RunResult,
    or the HarnessError that ended the run (a diverged simulation, an FMU that refused it);
    `scalar`, where given, yields its own outcomes for the scalar runs (default: `run_case`
    here, in order). `threads`: the batch engine's C threads (default one per core)."""
    batched, scalars = [], []
    for i, r in enumerate(runs):
        (batched if engine_for(r.case, r.fidelity, r.controller) == "batch" else scalars).append(i)
    elsewhere = scalar(scalars) if (scalar is not None and scalars) else None
    if batched:
        results = batch.iter_batch([runs[i].case for i in batched], keep_diverged=True, threads=threads)
        try:
            for i, outcome in zip(batched, results):
                yield i, "batch", outcome
        finally:
            results.close()
    if elsewhere is not None:
        for i, outcome in elsewhere:
            yield i, "scalar", outcome
        return
    for i in scalars:
        r = runs[i]
        try:
            outcome = run_case(r.case, r.fidelity, r.controller)
        except HarnessError as exc:
            outcome = exc
        yield i, "scalar", outcome
