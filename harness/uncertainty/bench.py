"""Benchmark of a sensitivity design's runs, registered in harness.cli.bench.BENCHMARKS.

- A design's throughput on all cores: physics steps per wall-clock second of the runs of a
  Sobol' design over Fig. 7's uncertain parameters on mujoco-field, as `tfl-harness sensitivity`
  runs them (a campaign on a local Dask cluster of one worker per core: the planning, the
  workers' parsing, model builds, settling and judging, the rows' journal), against bare
  `mj_step` on the same workers at once, the same number of steps in the control period's
  chunks. The cluster started and warm (its start is `bench_population`'s figure); measured in
  turns, the best of DESIGN_REPEATS each. Target >= 0.85.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from harness.analysis.bench import Figure
from harness.analysis.bench_mujoco import OVERHEAD_CASE, bare_on_workers, bare_steps, cpu_seconds, throughput_figures
from harness.campaign.engine import run_campaign
from harness.cases.levels import FIELD_PERIOD
from harness.cases.loader import SHIPPED_CASES
from harness.cases.overrides import parse_override
from harness.sim.cluster import DaskSession
from harness.uncertainty.sensitivity import design_campaign

#: The design: Sobol' base sample N (N (d + 2) runs: 56 over Fig. 7's five parameters).
DESIGN_SAMPLES = 8
DESIGN_REPEATS = 3
#: The model file's physics step, s.
PHYSICS_STEP = 0.001


def row_steps(row) -> int:
    """The physics steps of a design row's run: its control periods and its coast to rest."""
    coast = row.get("coast") or {}
    return round(row["duration"] / PHYSICS_STEP) + round((coast.get("duration") or 0.0) / PHYSICS_STEP)


def design_ratio(
    samples: int = DESIGN_SAMPLES, repeats: int = DESIGN_REPEATS
) -> tuple[float, float, float, float, int, int, int]:
    """(wall ratio, CPU ratio, design s, bare s, physics steps, runs, workers): the design's runs as
    a campaign on a warm local Dask cluster against bare mj_step of the same steps on the same
    workers at once (`bench_mujoco.population_ratio`'s two ratios)."""
    from distributed import wait

    fidelity = "mujoco-field"
    # one noise seed a point: a row's duration is then its one run's (the case runs 2 a robot)
    one_seed = (parse_override("plant.seeds_per_robot=1"),)
    _, _, _, campaign = design_campaign(SHIPPED_CASES / f"{OVERHEAD_CASE}.yaml", fidelity, None, "sobol", samples, one_seed)
    nstep = round(FIELD_PERIOD / PHYSICS_STEP)
    with DaskSession() as session, tempfile.TemporaryDirectory() as tmp:
        client = session.start()
        workers = list(client.scheduler_info()["workers"])

        def design(name: str) -> list:
            return run_campaign(campaign, Path(tmp) / name, fidelity=(fidelity,), controller=campaign.controller, session=session)

        wait([client.submit(bare_steps, nstep, nstep, pure=False, workers=[w]) for w in workers])
        rows = design("warm")  # every worker's imports, and the steps
        steps = sum(row_steps(r) for r in rows)
        best_design = best_bare = best_cpu = best_bare_cpu = float("inf")
        for i in range(repeats):
            c0, t0 = cpu_seconds(client), time.perf_counter()
            design(f"run{i}")
            best_design = min(best_design, time.perf_counter() - t0)
            best_cpu = min(best_cpu, cpu_seconds(client) - c0)
            wall, cpu = bare_on_workers(client, workers, steps, nstep)
            best_bare, best_bare_cpu = min(best_bare, wall), min(best_bare_cpu, cpu)
    return best_bare / best_design, best_bare_cpu / best_cpu, best_design, best_bare, steps, len(rows), len(workers)


def bench_design() -> list[Figure]:
    ratio, cpu_ratio, design_s, bare_s, steps, runs, workers = design_ratio()
    detail = (
        f"{runs} runs of {OVERHEAD_CASE} on mujoco-field as a campaign, {steps} steps of 1 ms on {workers} Dask workers; "
        f"{design_s:.2f} s / {bare_s:.2f} s"
    )
    return throughput_figures("sensitivity design", ratio, cpu_ratio, detail, workers)
