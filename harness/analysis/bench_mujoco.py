"""Benchmarks of the MuJoCo levels, registered in harness.cli.bench.BENCHMARKS.

- The harness's overhead: the closed loop at the `mujoco` level (runner.simulate with the
  Python controller) against a bare `for _ in range(n): mujoco.mj_step(model, data)` over
  the same model and the same number of physics steps, in the same process. Target <= 1.10.
- The real-time factor of each level: simulated seconds per wall-clock second of run_case.
- The Kobuki FMU's doStep against the bare loop: the FMU (FMI 2.0, `mujoco` level) stepped by
  bare ctypes calls of fmi2DoStep, a constant command, against `mujoco.mj_step(model, data, n)`
  over the same compiled model, the same physics steps in the same chunks, the wheels at the
  command's speed, in the same process. Target <= 1.05.
- A population's throughput on all cores: physics steps per wall-clock second of a population
  run on a local Dask cluster of one worker per core (run_case with its executor: the robots'
  runs, model builds, settling, judging and the rows' trip back included; the cluster started
  and warm, its start a figure of its own) against bare `mj_step` on the same workers at once,
  the same number of steps in the control period's chunks. Measured in turns, the best of
  POPULATION_REPEATS each, so that another program's load on a shared machine weighs on both.
  Target >= 0.85.
"""

from __future__ import annotations

import dataclasses
import time

import harness.plants.kobuki_model as km
from harness.analysis.bench import Figure, best_of, shipped_case
from harness.backends import make_controller
from harness.backends.kobuki_fmu import KobukiFmuPlant
from harness.cases.levels import FIDELITY_LEVELS, FIELD_PERIOD
from harness.plants.mujoco import make_plant
from harness.plants.mujoco_lib import import_mujoco
from harness.sim import population
from harness.sim.runner import run_case, simulate

mujoco = import_mujoco()

OVERHEAD_CASE = "paper_fig7_kobuki_obtuse"
RATIO_TARGET = 1.10
REPEATS = 5
#: The Kobuki FMU's doStep over the bare chunked mj_step loop.
FMU_RATIO_TARGET = 1.05
#: Its run: this many doSteps of the case's period (10 physics steps each), best of FMU_REPEATS
#: (more than the others': the two loops differ by a few per cent, the load of a shared machine by more).
FMU_STEPS = 2000
FMU_REPEATS = 9


def overhead_ratio(case_name: str = OVERHEAD_CASE, repeats: int = REPEATS) -> tuple[float, float, float, int]:
    """(ratio, harness s, bare s, physics steps): the best of `repeats` interleaved timings."""
    case = shipped_case(case_name)
    plant = make_plant(case, "mujoco")
    controller = make_controller(case, "python")
    simulate(plant, controller, case.duration)  # warm-up, and the number of steps
    n_steps = plant.steps
    model = plant.model
    bare = mujoco.MjData(model)
    best_harness = best_bare = float("inf")
    try:
        for _ in range(repeats):
            t0 = time.perf_counter()
            simulate(plant, controller, case.duration)
            best_harness = min(best_harness, time.perf_counter() - t0)

            plant.reset()
            bare.qpos[:] = plant.data.qpos
            bare.qvel[:] = 0.0
            bare.ctrl[:] = case.controller.speed / km.WHEEL_RADIUS
            step = mujoco.mj_step
            t0 = time.perf_counter()
            for _ in range(n_steps):
                step(model, bare)
            best_bare = min(best_bare, time.perf_counter() - t0)
            mujoco.mj_resetData(model, bare)
    finally:
        controller.close()
        plant.close()
    return best_harness / best_bare, best_harness, best_bare, n_steps


def kobuki_fmu_ratio(case_name: str = OVERHEAD_CASE, repeats: int = FMU_REPEATS) -> tuple[float, float, float, int]:
    """(ratio, FMU s, bare s, physics steps): FMU_STEPS doSteps of the Kobuki FMU at the `mujoco`
    level against the same physics steps of mj_step in the same chunks; best of `repeats`, interleaved."""
    from ctypes import c_double, c_int, c_void_p  # the bare calls of the FMU's step, as its plant makes them

    case = shipped_case(case_name)
    plant = KobukiFmuPlant(case, "mujoco", 2)
    v = case.controller.speed
    model = km.build_model(km.ModelOptions())  # the FMU's compiled model (tests/test_kobuki_fmu.py)
    nstep = round(plant.control_period / model.opt.timestep)
    bare = mujoco.MjData(model)
    do_step = plant._slave.dll._FuncPtr(("fmi2DoStep", plant._slave.dll))
    do_step.restype = c_int
    component, h, t, no = c_void_p(plant._slave.component), c_double(plant.control_period), c_double(0.0), c_int(1)
    best_fmu = best_bare = float("inf")
    try:
        for _ in range(repeats):
            plant.reset()
            plant.step(v, 0.0)  # the command set, one step made
            start = plant._k
            t0 = time.perf_counter()
            for k in range(start, start + FMU_STEPS):
                t.value = k * plant.control_period
                if do_step(component, t, h, no) > 1:
                    raise RuntimeError(plant._failure("the Kobuki FMU failed in the bench"))
            best_fmu = min(best_fmu, time.perf_counter() - t0)
            plant._k = start + FMU_STEPS

            mujoco.mj_resetData(model, bare)
            mujoco.mj_step(model, bare, round(0.5 / model.opt.timestep))  # at rest on its wheels, as the FMU starts
            bare.ctrl[:] = v / km.WHEEL_RADIUS
            step = mujoco.mj_step
            t0 = time.perf_counter()
            for _ in range(FMU_STEPS):
                step(model, bare, nstep)
            best_bare = min(best_bare, time.perf_counter() - t0)
    finally:
        plant.close()
    return best_fmu / best_bare, best_fmu, best_bare, FMU_STEPS * nstep


def bench_kobuki_fmu() -> list[Figure]:
    ratio, fmu_s, bare_s, n = kobuki_fmu_ratio()
    return [
        Figure(
            f"Kobuki FMU doStep / bare mj_step loop (mujoco level, {n} steps of 1 ms in {FMU_STEPS} doSteps; "
            f"{fmu_s * 1e3:.1f} ms / {bare_s * 1e3:.1f} ms)",
            ratio,
            "x",
            f"<= {FMU_RATIO_TARGET}",
            ratio <= FMU_RATIO_TARGET,
        )
    ]


#: The population's throughput over bare mj_step on every core.
POPULATION_TARGET = 0.85
#: Its population: Fig. 7's robots, this many (about 0.35 s of one core each).
POPULATION_ROBOTS = 24
POPULATION_REPEATS = 3


def bare_steps(n: int, chunk: int) -> float:
    """`n` physics steps of the nominal `mujoco-field` Kobuki driven straight, by mj_step in chunks
    of `chunk` (what a worker runs for the bare figure); the CPU seconds they took."""
    model = km.build_model(km.ModelOptions())
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, round(0.5 / model.opt.timestep))  # at rest on its wheels, as a run starts
    data.ctrl[:] = 0.3 / km.WHEEL_RADIUS
    step = mujoco.mj_step
    t0 = time.process_time()
    for _ in range(n // chunk):
        step(model, data, chunk)
    return time.process_time() - t0


def cpu_seconds(client) -> float:
    """The CPU seconds used so far by this process (the client, the local scheduler) and every worker."""
    return time.process_time() + sum(client.run(time.process_time).values())


def bare_on_workers(client, workers: list, steps: int, nstep: int) -> tuple[float, float]:
    """(wall s, CPU s): `steps` bare physics steps split over `workers`, all at once."""
    from distributed import wait

    share = -(-steps // (len(workers) * nstep)) * nstep  # each worker's, whole chunks
    t0 = time.perf_counter()
    futures = [client.submit(bare_steps, share, nstep, pure=False, workers=[w]) for w in workers]
    wait(futures)
    return time.perf_counter() - t0, sum(f.result() for f in futures)


def run_physics_steps(result, nstep: int) -> int:
    """The physics steps a run's trajectories cover (their control periods and their coasts to
    rest): every noise seed's of a robot run on several (`plant.seeds_per_robot`)."""
    members = [r for _, r in result.population] or [result]
    total = 0
    for member in members:
        traj = member.trajectory
        coast = 0 if traj.rest is None else len(traj.rest)
        total += (len(traj.t) - 1 + coast) * nstep
    return total


def population_ratio(
    case_name: str = OVERHEAD_CASE, robots: int = POPULATION_ROBOTS, repeats: int = POPULATION_REPEATS
) -> tuple[float, float, float, float, int, int, float]:
    """(wall ratio, CPU ratio, population s, bare s, physics steps, workers, cluster start s): the
    population of `robots` robots of `case_name` on mujoco-field through run_case on a local Dask
    cluster against bare mj_step of the same steps on the same workers at once; best of `repeats`,
    in turns. The CPU ratio: the bare steps' CPU seconds over every process's during the population."""
    from distributed import wait

    from harness.sim.cluster import DaskRuns

    case = shipped_case(case_name)
    case = dataclasses.replace(case, plant={**case.plant, "samples": robots})
    nstep = round(FIELD_PERIOD / km.build_model(km.ModelOptions()).opt.timestep)
    t0 = time.perf_counter()
    runs = DaskRuns()
    client = runs.start()
    started = time.perf_counter() - t0
    try:
        workers = list(client.scheduler_info()["workers"])
        wait([client.submit(bare_steps, nstep, nstep, pure=False, workers=[w]) for w in workers])  # imports, the model
        first = run_case(case, "mujoco-field", executor=runs)  # every worker warm, and the steps
        steps = sum(run_physics_steps(s.result, nstep) for s in first.samples)
        best_pop = best_bare = best_cpu = best_bare_cpu = float("inf")
        for _ in range(repeats):
            c0, t0 = cpu_seconds(client), time.perf_counter()
            run_case(case, "mujoco-field", executor=runs)
            best_pop = min(best_pop, time.perf_counter() - t0)
            best_cpu = min(best_cpu, cpu_seconds(client) - c0)
            wall, cpu = bare_on_workers(client, workers, steps, nstep)
            best_bare, best_bare_cpu = min(best_bare, wall), min(best_bare_cpu, cpu)
    finally:
        runs.close()
    return best_bare / best_pop, best_bare_cpu / best_cpu, best_pop, best_bare, steps, len(workers), started


def throughput_figures(what: str, ratio: float, cpu_ratio: float, detail: str, workers: int) -> list[Figure]:
    """The wall-clock figure (its target needs the cores free) and the CPU-time one (what the
    harness adds to the physics whatever else runs on the machine)."""
    return [
        Figure(
            f"{what} throughput / bare mj_step throughput on all cores ({detail})",
            ratio,
            "x",
            f">= {POPULATION_TARGET}",
            ratio >= POPULATION_TARGET,
            needs_free_core=workers > 1,
        ),
        Figure(f"{what}: bare mj_step CPU time / CPU time of every process (the same steps)", cpu_ratio, "x"),
    ]


def bench_population() -> list[Figure]:
    ratio, cpu_ratio, pop_s, bare_s, steps, workers, started = population_ratio()
    detail = (
        f"{POPULATION_ROBOTS} robots of {OVERHEAD_CASE} on mujoco-field, {steps} steps of 1 ms on {workers} Dask workers; "
        f"{pop_s:.2f} s / {bare_s:.2f} s"
    )
    return [
        *throughput_figures("population", ratio, cpu_ratio, detail, workers),
        Figure(f"local Dask cluster start, {workers} workers (once per command)", started, "s"),
    ]


def real_time_factor(level: str, case_name: str = OVERHEAD_CASE) -> float:
    """Simulated seconds per wall-clock second of run_case (model build and metrics included), of
    one robot: where the case is judged over a population (plant.uncertain), its first robot alone."""
    case = shipped_case(case_name)
    robots = population.robots_of(case, level)
    if robots:
        case = population.robot_case(case, robots[0])
    simulated = float(run_case(case, level).trajectory.t[-1])  # also the warm-up
    return simulated / best_of(lambda: run_case(case, level))


def bench_mujoco() -> list[Figure]:
    ratio, harness_s, bare_s, n = overhead_ratio()
    figures = [
        Figure(
            f"mujoco level: harness loop / bare mj_step loop ({OVERHEAD_CASE}, {n} steps of 1 ms; "
            f"{harness_s * 1e3:.1f} ms / {bare_s * 1e3:.1f} ms)",
            ratio,
            "x",
            f"<= {RATIO_TARGET}",
            ratio <= RATIO_TARGET,
        )
    ]
    for level in FIDELITY_LEVELS:
        label = f"real-time factor, {level} ({OVERHEAD_CASE}, one robot, run_case whole)"
        figures.append(Figure(label, real_time_factor(level), "x"))
    return figures
