"""Back-to-back comparison: the FMU controller against the Python one, step by step.

Model-in-the-loop against software-in-the-loop on the kinematic level: two kinematic
plants, one driven by `harness.core.controller` (Python), one by the FMU, stepped in lockstep;
at every control step the poses, commands and active segments are compared, and the
outcome per segment (`metrics`) of the two runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from harness.cases.loader import Case


@dataclass(frozen=True)
class BackToBack:
    case: str
    fmi_version: int
    steps: int
    max_position_difference: float  # m, over every control step
    max_command_difference: float  # max |dv|, |domega| over every step
    same_active: bool  # same active segment and goal flag at every step
    same_outcome: bool  # same goal reached and direction per segment (run_case metrics)

    def ok(self, tolerance: float = 1e-9) -> bool:
        return self.max_position_difference <= tolerance and self.same_active and self.same_outcome


def back_to_back(case: Case, fmi_version: int) -> BackToBack:
    from harness.backends.fmu import FMUController
    from harness.backends.python import PythonController
    from harness.plants.kinematic import KinematicPlant
    from harness.sim.runner import run_case

    s, period = case.initial_state, case.controller.period
    plants = [KinematicPlant(s.x, s.y, s.heading, period) for _ in range(2)]
    py = PythonController(case.segments, case.controller)
    fmu = FMUController(case, fmi_version)
    n_steps = int(math.floor(case.duration / period + 1e-9))
    dpos = dcmd = 0.0
    same_active = True
    steps = 0
    try:
        poses = [p.reset() for p in plants]
        for _ in range(n_steps + 1):
            a = py.step(*poses[0])
            b = fmu.step(*poses[1])
            steps += 1
            dpos = max(dpos, math.hypot(poses[0][0] - poses[1][0], poses[0][1] - poses[1][1]))
            dcmd = max(dcmd, abs(a[0] - b[0]), abs(a[1] - b[1]))
            same_active = same_active and a[2] == b[2] and a[3] == b[3]
            if a[3] and b[3]:
                break
            poses = [plants[0].step(a[0], a[1]), plants[1].step(b[0], b[1])]
    finally:
        fmu.close()
    ra = run_case(case, "kinematic", "python")
    rb = run_case(case, "kinematic", f"fmu{fmi_version}")
    same_outcome = ra.metrics.goal_reached == rb.metrics.goal_reached and [seg.direction for seg in ra.metrics.segments] == [
        seg.direction for seg in rb.metrics.segments
    ]
    return BackToBack(case.name, fmi_version, steps, dpos, dcmd, same_active, same_outcome)


def back_to_back_all(directory=None, versions=(2, 3)) -> list[BackToBack]:
    """`back_to_back` for every case of `directory` (default: the shipped library) and FMI version."""
    from harness.cases.loader import SHIPPED_CASES, case_files, load_case

    cases = [load_case(f) for f in case_files(directory or SHIPPED_CASES)]
    return [back_to_back(case, v) for case in cases for v in versions]


def bench_fmu() -> list:
    """Per-step cost of the FMU controller, the Python controller and the ctypes floor,
    the FMU-run / Python-run ratio, and the largest back-to-back difference (bench figures)."""
    import ctypes

    from harness.analysis.bench import Figure, best_of, shipped_case, timed_runs
    from harness.backends import make_controller
    from harness.plants import make_plant
    from harness.sim.runner import simulate

    case = shipped_case("paper_fig56_simulation_obtuse")
    figures = []

    def per_step(ctl, n=50_000):
        def steps():
            step = ctl.step
            for k in range(n):
                step(0.1, 1.0 + 1e-6 * k, 0.5)

        return best_of(steps) / n * 1e6

    us_py = per_step(make_controller("python", case))
    costs = {}
    for backend in ("fmu2", "fmu3"):
        ctl = make_controller(backend, case)
        costs[backend] = per_step(ctl)
        ctl.close()
    # The floor: three bare ctypes calls, prepared ctypes arrays, no argtypes conversion, into
    # a trivial C function of the same arity (the FMU's fmi2GetString of no variable).
    from harness.backends.fmu import FMUController

    ctl = FMUController(case, 2)
    fn = ctl._slave.dll._FuncPtr(("fmi2GetString", ctl._slave.dll))
    fn.restype = ctypes.c_int
    args = (ctl._comp, ctl._in_vr, ctypes.c_size_t(0), ctl._in)
    n = 200_000

    def three_calls():
        for _ in range(n):
            fn(*args)
            fn(*args)
            fn(*args)

    floor = best_of(three_calls) / n * 1e6
    ctl.close()
    figures.append(Figure("Python controller, one step", us_py, "us"))
    for backend, us in costs.items():
        figures.append(Figure(f"{backend.upper()} controller, one co-simulation step (set, doStep, 3 gets)", us, "us"))
    figures.append(Figure("floor: 3 bare ctypes calls into a trivial C function, prepared args", floor, "us"))

    def run(backend):
        ctl = make_controller(backend, case)
        plant = make_plant("kinematic", case)
        try:
            return timed_runs(lambda: simulate(plant, ctl, case.duration), min_seconds=0.5)[0]
        finally:
            ctl.close()

    t_py = run("python")
    for backend in ("fmu2", "fmu3"):
        ratio = run(backend) / t_py
        figures.append(Figure(f"{backend} run / python run (kinematic, {case.name})", ratio, "x", "<= 3", ratio <= 3.0))
    worst = max(r.max_position_difference for r in back_to_back_all())
    figures.append(
        Figure("largest back-to-back position difference, every shipped case, FMI 2 and 3", worst, "m", "<= 1e-9", worst <= 1e-9)
    )
    return figures
