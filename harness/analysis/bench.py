"""`tfl-harness bench`: performance figures, each a ratio or a rate measured in one run.

Each benchmark is a function returning a list of `Figure`s; the command line names them
(`harness.cli.bench.BENCHMARKS`, "module:function") and `collect_figures` runs them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

from harness.cases.loader import SHIPPED_CASES, load_case
from harness.errors import HarnessError
from harness.registry import load
from harness.sim.runner import run_case


@dataclass(frozen=True)
class Figure:
    name: str
    value: float
    unit: str
    target: str = ""
    passed: bool | None = None  # None: reported only, no target
    #: the target needs a second core that nothing else uses (a 2-worker or 2-thread speed-up)
    needs_free_core: bool = False
    #: this figure is the machine's own 2-process / 1-process ratio now (`busy_skip` reads it)
    machine_ceiling: bool = False
    #: why the target was not judged (passed is None then), e.g. "machine busy (...)"
    skipped: str | None = None


#: A second core that gives less than this over one (2 processes / 1 process of pure arithmetic,
#: measured in the same run) cannot show a 2-core target: 1.6 is the lowest such target (Dask 2 / 1).
BUSY_CEILING = 1.6


def is_busy(ceiling: float | None, threshold: float = BUSY_CEILING) -> bool:
    """True when the machine's measured 2-process / 1-process ratio leaves no free core."""
    return ceiling is not None and ceiling < threshold


def busy_skip(figures: list[Figure], threshold: float = BUSY_CEILING) -> list[Figure]:
    """The figures with each target that needs a free core and failed marked skipped (passed None)
    when the run's own machine check says the machine is busy; a target met stays met, and
    without a machine check nothing changes."""
    ceiling = next((f.value for f in figures if f.machine_ceiling), None)
    if not is_busy(ceiling, threshold):
        return list(figures)
    out = []
    for f in figures:
        if f.needs_free_core and f.passed is False:
            f = replace(f, passed=None, skipped=f"machine busy (2 processes / 1 process {ceiling:.2f}x < {threshold:g}x)")
        out.append(f)
    return out


def shipped_case(name: str):
    return load_case(SHIPPED_CASES / f"{name}.yaml")


def best_of(fn, repeats: int = 3) -> float:
    """The fastest of `repeats` calls of `fn`, s: the least disturbed measurement."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def timed_runs(fn, min_seconds: float = 1.0, min_runs: int = 3) -> tuple[float, int]:
    """(seconds per call, number of calls) of `fn`, called until `min_seconds` have passed."""
    runs, start = 0, time.perf_counter()
    while True:
        fn()
        runs += 1
        elapsed = time.perf_counter() - start
        if runs >= min_runs and elapsed >= min_seconds:
            return elapsed / runs, runs


#: Control periods per second `bench_kinematic` asks of the scalar kinematic run.
KINEMATIC_TARGET = 700_000


def bench_kinematic() -> list[Figure]:
    """Control periods per second of a scalar kinematic run, whole: `run_case` of the shipped
    paper_fig56_simulation_obtuse (80 s, 8001 steps: the loop, the metrics, the criteria), in
    its fastest of 50 runs (each ~12 ms: the least disturbed on a shared machine)."""
    case = shipped_case("paper_fig56_simulation_obtuse")
    steps = len(run_case(case).trajectory)
    rate = steps / best_of(lambda: run_case(case), repeats=50)
    return [
        Figure(
            "kinematic control periods per second (run_case whole: loop, metrics, criteria)",
            rate,
            "1/s",
            f">= {KINEMATIC_TARGET}",
            rate >= KINEMATIC_TARGET,
        )
    ]


def collect_figures(benchmarks, on_skip=None, on_start=None) -> list[Figure]:
    """The figures of every benchmark of `benchmarks` ("module:function"); a benchmark that cannot run (no C compiler, say)
    is skipped and `on_skip(target, error)` told; `on_start(index, target)` before each. Targets that need a
    free core are judged against the run's own machine check (`busy_skip`)."""
    figures: list[Figure] = []
    for i, target in enumerate(benchmarks):
        if on_start is not None:
            on_start(i, target)
        try:
            figures.extend(load(target, f"benchmark {target}")())
        except HarnessError as exc:
            if on_skip is not None:
                on_skip(target, exc)
    return busy_skip(figures)
