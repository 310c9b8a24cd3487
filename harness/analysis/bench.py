"""`tfl-harness bench`: performance figures, each a ratio or a rate measured in one run.

Each benchmark is a function returning a list of `Figure`s; the parts of the project
register theirs in BENCHMARKS ("module:function"), imported only when the bench runs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from harness.cases.loader import SHIPPED_CASES, load_case
from harness.errors import HarnessError
from harness.registry import load

BENCHMARKS = (
    "harness.analysis.bench:bench_kinematic",
    "harness.analysis.bench_mujoco:bench_mujoco",
    "harness.fmu.check:bench_fmu",
    "harness.falsify.bench:bench_falsify",
    "harness.campaign.bench:bench_batch",
    "harness.campaign.bench:bench_dask",
    "harness.campaign.bench:bench_corner_map",
)


@dataclass(frozen=True)
class Figure:
    name: str
    value: float
    unit: str
    target: str = ""
    passed: bool | None = None  # None: reported only, no target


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


def bench_kinematic() -> list[Figure]:
    """Control periods per second of the kinematic level, metrics recorded (run_case whole)."""
    from harness.sim.runner import run_case

    case = shipped_case("paper_fig56_simulation_obtuse")
    steps = len(run_case(case).trajectory)
    per_run, _ = timed_runs(lambda: run_case(case))
    rate = steps / per_run
    return [
        Figure("kinematic control periods per second (run_case, metrics recorded)", rate, "1/s", ">= 300000", rate >= 300_000)
    ]


def collect_figures(on_skip=None) -> list[Figure]:
    """Every registered benchmark's figures; a benchmark that cannot run (no C compiler, say)
    is skipped and `on_skip(target, error)` told."""
    figures: list[Figure] = []
    for target in BENCHMARKS:
        try:
            figures.extend(load(target, f"benchmark {target}")())
        except HarnessError as exc:
            if on_skip is not None:
                on_skip(target, exc)
    return figures
