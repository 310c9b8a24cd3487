"""Back-to-back comparison: the FMU controller against the Python one, step by step.

Model-in-the-loop against software-in-the-loop on the kinematic level: the case run twice
through the run loop, once driven by `harness.core.controller` (Python), once by the FMU;
at every control step the poses, commands and active segments are compared, and the
outcome per segment (`metrics`) of the two runs.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from harness.analysis.bench import Figure, best_of, shipped_case, timed_runs
from harness.backends import make_controller
from harness.backends.fmu import FMUController
from harness.cases.loader import SHIPPED_CASES, case_files, load_case
from harness.core.controller import CORNER_STRATEGIES
from harness.errors import BackendError
from harness.plants import make_plant
from harness.sim.runner import run_case, simulate

if TYPE_CHECKING:
    from harness.cases.loader import Case


@dataclass(frozen=True)
class BackToBack:
    case: str
    fmi_version: int
    corner: str  # the corner strategy both controllers ran
    steps: int
    max_position_difference: float  # m, over every control step
    max_command_difference: float  # max |dv|, |domega| over every step
    same_active: bool  # same active segment and goal flag at every step
    same_outcome: bool  # same goal reached and direction per segment (run_case metrics)

    def ok(self, tolerance: float = 1e-9) -> bool:
        return self.max_position_difference <= tolerance and self.same_active and self.same_outcome


def back_to_back(case: Case, fmi_version: int, fmu_directory: Path | None = None) -> BackToBack:
    """The case on the kinematic level with the Python controller and with the FMU, compared
    step by step (both runs through the one run loop, `runner.run_case`)."""
    ra = run_case(case, "kinematic", "python")
    rb = run_case(case, "kinematic", f"fmu{fmi_version}", fmu_directory=fmu_directory)
    a, b = ra.trajectory, rb.trajectory
    n = min(len(a), len(b))
    dpos = float(np.max(np.hypot(a.x[:n] - b.x[:n], a.y[:n] - b.y[:n])))
    dcmd = float(max(np.max(np.abs(a.v[:n] - b.v[:n])), np.max(np.abs(a.omega[:n] - b.omega[:n]))))
    same_active = len(a) == len(b) and a.goal_step == b.goal_step and bool(np.array_equal(a.active, b.active))
    same_outcome = ra.metrics.goal_reached == rb.metrics.goal_reached and [seg.direction for seg in ra.metrics.segments] == [
        seg.direction for seg in rb.metrics.segments
    ]
    return BackToBack(case.name, fmi_version, case.controller.corner, n, dpos, dcmd, same_active, same_outcome)


def back_to_back_all(directory=None, versions=(2, 3), corners=CORNER_STRATEGIES) -> list[BackToBack]:
    """`back_to_back` for every case of `directory` (default: the shipped library), FMI version
    and corner strategy (each case run with its `controller.corner` set to each)."""
    cases = [load_case(f) for f in case_files(directory or SHIPPED_CASES)]
    return [back_to_back(case.with_controller(corner=c), v) for case in cases for c in corners for v in versions]


def bench_fmu() -> list:
    """Per-step cost of the Python controller, of the FMU controllers (through the C stepper, and
    FMI 2 through the pure-ctypes path it falls back to without a C compiler) and of the ctypes
    floor, the FMU-run / Python-run ratio, and the largest back-to-back difference (bench figures)."""
    case = shipped_case("paper_fig56_simulation_obtuse")
    figures = []

    def per_step(ctl, n=50_000):
        def steps():
            step = ctl.step
            for k in range(n):
                step(0.1, 1.0 + 1e-6 * k, 0.5)

        try:
            return best_of(steps) / n * 1e6
        finally:
            ctl.close()

    us_py = per_step(make_controller(case, "python"))
    costs = {}
    for version in (2, 3):
        ctl = FMUController(case, version)
        if ctl._stepper is None:  # no C compiler: the figure would be the fallback's
            ctl.close()
            raise BackendError("bench_fmu needs the C stepper (a C compiler)")
        costs[version] = per_step(ctl)
    us_ctypes = per_step(FMUController(case, 2, c_stepper=False))
    # The floor: three bare ctypes calls, prepared ctypes arrays, no argtypes conversion, into
    # a trivial C function of the same arity (the FMU's fmi2GetString of no variable).
    ctl = FMUController(case, 2)
    fn = ctl._slave.dll._FuncPtr(("fmi2GetString", ctl._slave.dll))
    fn.restype = ctypes.c_int
    args = (ctypes.c_void_p(ctl._slave.component), (ctypes.c_uint * 3)(), ctypes.c_size_t(0), (ctypes.c_double * 3)())
    n = 200_000

    def three_calls():
        for _ in range(n):
            fn(*args)
            fn(*args)
            fn(*args)

    floor = best_of(three_calls) / n * 1e6
    ctl.close()
    figures.append(Figure("Python controller: one control step (controller.step)", us_py, "us"))
    for version, us in costs.items():
        figures.append(
            Figure(
                f"FMU{version} controller: one co-simulation step, 5 FMI calls (set pose, doStep, get command, "
                "active segment, goal) in 1 ctypes call (the C stepper)",
                us,
                "us",
                "<= floor + 1 us",
                us <= floor + 1.0,
            )
        )
    without = "FMU2 controller without the C stepper (no C compiler): one co-simulation step, 5 bare ctypes calls"
    figures.append(Figure(without, us_ctypes, "us"))
    figures.append(Figure("floor: 3 bare ctypes calls into a trivial C function (fmi2GetString), prepared args", floor, "us"))

    def run(controller):
        ctl = make_controller(case, controller)
        plant = make_plant(case, "kinematic")
        try:
            return timed_runs(lambda: simulate(plant, ctl, case.duration), min_seconds=0.5)[0]
        finally:
            ctl.close()

    t_py = run("python")
    for controller in ("fmu2", "fmu3"):
        ratio = run(controller) / t_py
        figures.append(
            Figure(f"{controller} run / python run: whole simulate() (kinematic, {case.name})", ratio, "x", "<= 3", ratio <= 3.0)
        )
    worst = max(r.max_position_difference for r in back_to_back_all())
    figures.append(
        Figure(
            "largest back-to-back position difference, every shipped case and corner strategy, FMI 2 and 3",
            worst,
            "m",
            "<= 1e-9",
            worst <= 1e-9,
        )
    )
    return figures
