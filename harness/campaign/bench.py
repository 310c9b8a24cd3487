"""Benchmarks of the campaign engines (in `tfl-harness bench`), each a ratio measured in one run.

- batch / scalar kinematic: control periods per second of `batch.run_batch` over 1000 random
  corner scenarios against `runner.run_case` over 100 of them (the same work per run: the
  loop, the metrics, the criteria), with the engine's C threads (one per core) and with one,
  and of the loops alone (the C loop against `simulate`, one thread each);
- Dask 2 workers / 1 worker: scenarios per second of a `mujoco` sweep (40 runs of 20 s) on a 2-worker
  `LocalCluster` over a 1-worker one (workers warmed up first: imports and model build);
- the shipped corner map's wall time, whole (`sweep`: plan, runs, table, summary, map).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from harness.analysis.bench import Figure, best_of


def _random_corners(n: int, seed: int, duration: float = 30.0) -> list:
    """n scenarios (space.Scenario) of one corner: turn 0-180 deg, the corner map's speeds and radii."""
    from harness.cases.loader import SHIPPED_CASES
    from harness.cases.space import make_scenario, read_base

    base = read_base(SHIPPED_CASES / "turn_085_left.yaml")
    base["duration"] = duration
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(n):
        params = {
            "path.corner.turn_deg": rng.uniform(0, 180),
            "controller.speed": rng.choice([0.1, 0.2, 0.3, 0.5]),
            "controller.switch_radius": rng.choice([0.05, 0.5]),
        }
        path = {"corner": {"turn_deg": 0.0, "leg_in": 1.5, "leg_out": 1.5}}
        cases.append(make_scenario(base, params, path=path, expect={"goal_reached": True}, name=f"bench.{i}"))
    return cases


def bench_batch() -> list[Figure]:
    from harness.backends import make_controller
    from harness.plants import make_plant
    from harness.sim import batch as engine
    from harness.sim.runner import case_stop, run_case, simulate

    cases = [s.case for s in _random_corners(1000, seed=1)]
    scalar_cases = cases[:100]
    threads = engine.default_threads()
    engine.run_batch(cases[:10])  # compile and load the library outside the timing
    runs = engine.run_batch(cases)
    batch_steps = sum(len(r.trajectory) for r in runs)
    scalar_steps = sum(len(r.trajectory) for r in runs[:100])
    del runs  # the timed runs allocate their own

    def loops():
        for case in scalar_cases:
            simulate(make_plant(case, "kinematic"), make_controller(case, "python"), case.duration, (), case_stop(case))

    timed = {
        "batch": lambda: engine.run_batch(cases),
        "single": lambda: engine.run_batch(cases, threads=1),
        "scalar": lambda: [run_case(c) for c in scalar_cases],
        "loop": loops,
        "c": lambda: [engine._simulate(chunk, reduce=False) for chunk in engine._chunks(cases)],
    }
    best = dict.fromkeys(timed, float("inf"))
    for _ in range(5):  # each the best of 5, taken in turn: on a shared machine the ratios compare like with like
        for name, fn in timed.items():
            best[name] = min(best[name], best_of(fn, repeats=1))
    batch_time, single_time, scalar_time, loop_time, c_time = (best[k] for k in ("batch", "single", "scalar", "loop", "c"))
    batch_rate, scalar_rate = batch_steps / batch_time, scalar_steps / scalar_time
    ratio = batch_rate / scalar_rate
    single = (batch_steps / single_time) / scalar_rate
    loop_ratio = (batch_steps / c_time) / (scalar_steps / loop_time)
    return [
        Figure(f"sweep: batch kinematic control periods per second (1000 runs judged, {threads} C threads)", batch_rate, "1/s"),
        Figure("sweep: scalar kinematic control periods per second (run_case)", scalar_rate, "1/s"),
        Figure(
            f"sweep: batch kinematic / scalar kinematic (runs judged, {threads} C threads)",
            ratio,
            "x",
            ">= 30",
            ratio >= 30,
            needs_free_core=threads > 1,
        ),
        Figure("sweep: batch kinematic / scalar kinematic (runs judged, 1 C thread)", single, "x"),
        Figure("sweep: batch C loop / scalar simulate loop (no metrics, one thread each)", loop_ratio, "x"),
    ]


def bench_dask() -> list[Figure]:
    from distributed import wait

    from harness.campaign.engine import Job, run_job
    from harness.sim.cluster import dask_client

    scenarios = _random_corners(40, seed=2, duration=20.0)
    jobs = [Job(i, s.params, "mujoco", "python", s.data, None) for i, s in enumerate(scenarios)]
    rates = {}
    for n in (1, 2):
        client, cluster = dask_client(n, None)
        try:
            # warm up every worker: imports, the MJCF model, the first run
            wait(
                [
                    client.submit(run_job, jobs[k], pure=False, workers=[w])
                    for k, w in enumerate(client.scheduler_info()["workers"])
                ]
            )
            start = time.perf_counter()
            futures = [client.submit(run_job, job, pure=False) for job in jobs]
            wait(futures)
            rates[n] = len(jobs) / (time.perf_counter() - start)
        finally:
            client.close()
            cluster.close()
    ratio = rates[2] / rates[1]
    return [
        Figure("sweep: dask mujoco scenarios per second, 1 worker (40 runs of 20 s)", rates[1], "1/s"),
        Figure("sweep: dask 2 workers / 1 worker", ratio, "x", ">= 1.6", ratio >= 1.6, needs_free_core=True),
        Figure(
            "machine: 2 processes / 1 process on pure Python arithmetic (what the other load leaves)",
            _cpu_ceiling(),
            "x",
            machine_ceiling=True,
        ),
    ]


def _count(n: int) -> int:
    total = 0
    for i in range(n):
        total += i
    return total


def _cpu_ceiling() -> float:
    """Throughput of 2 processes over 1 on the same pure-CPU work, now: the ceiling of any
    2-worker speed-up on this machine while others use it (2.0 on an idle 2-core machine)."""
    import multiprocessing

    times = {}
    for n in (1, 2):
        with multiprocessing.get_context("spawn").Pool(n) as pool:
            pool.map(_count, [1000] * n)  # started and warm
            start = time.perf_counter()
            pool.map(_count, [3_000_000] * 4)
            times[n] = time.perf_counter() - start
    return times[1] / times[2]


def bench_corner_map() -> list[Figure]:
    from harness.campaign.spec import load_campaign
    from harness.campaign.sweep import sweep
    from harness.paths import data_path

    campaign = load_campaign(data_path("campaigns") / "corner_map.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        result = sweep(campaign, Path(tmp) / "out")
        wall = time.perf_counter() - start
    return [
        Figure(
            f"sweep: corner map wall time ({len(result.rows)} kinematic runs of 30 s, table and map)", wall, "s", "< 5", wall < 5
        )
    ]
