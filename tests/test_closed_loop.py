"""The run loop in C for the built-in TFL on the MuJoCo levels (harness.sim.closed_loop): the
same trajectories as the Python loop, bit for bit, over goals, ends, unreachable stops, corner
strategies, a plant that diverges, and every shipped case (all of them behind TFL_CLOSED_LOOP_FULL=1)."""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
import pytest

from harness.backends import make_controller
from harness.cases.loader import load_case
from harness.errors import SimulationDiverged
from harness.plants import make_plant
from harness.plants import mujoco as mujoco_plants
from harness.sim import closed_loop, runner

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "test_cases"
LEVELS = ("mujoco-ideal", "mujoco", "mujoco-field")
FULL = os.environ.get("TFL_CLOSED_LOOP_FULL") == "1"
FIELDS = ("t", "x", "y", "theta", "v", "omega", "active", "measured", "rest")


def _run(case, level, in_c: bool, monkeypatch, used: list, edit=None):
    """The run of `case` on `level` by the C loop (`in_c`) or the Python loop; `used` counts the C
    ones; `edit(plant)` changes the plant first."""
    real = closed_loop.run_rows

    def counted(*args):
        used.append(1)
        return real(*args)

    with monkeypatch.context() as m:
        m.setattr(closed_loop, "run_rows", counted)
        if not in_c:
            m.setattr(closed_loop, "runs_in_c", lambda *args: False)
        if edit is not None:  # a model of its own: the process's cache keeps its models unedited
            m.setattr(mujoco_plants, "MODELS", mujoco_plants.ModelCache())
        plant = make_plant(case, level)
        if edit is not None:
            edit(plant)
        controller = make_controller(case, None, plant.control_period)
        try:
            return runner.simulate(plant, controller, case.duration, (), runner.case_stop(case)), controller.state
        except SimulationDiverged as exc:
            return str(exc), controller.state


def _same(a, b) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if (x is None) != (y is None):
            return False
        if x is not None and (x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes()):
            return False
    return (a.goal_step, a.stop_reason, a.at_rest, a.period) == (b.goal_step, b.stop_reason, b.at_rest, b.period)


def _scenarios(n: int, seed: int = 5):
    """Random corners after a short leg, start headings, switch radii and corner strategies on the
    MuJoCo levels: goals, ends and unreachable stops."""
    from harness.cases.space import make_scenario, read_base

    base = read_base(CASES / "turn_045_short_leg_missed.yaml")
    base.pop("plant")
    base["fidelity"] = list(LEVELS)
    base["duration"] = 12.0
    rng = np.random.default_rng(seed)
    for i in range(n):
        params = {
            "path.corner.turn_deg": float(rng.uniform(-170, 170)),
            "controller.speed": float(rng.choice([0.2, 0.3])),
            "controller.switch_radius": float(rng.choice([0.02, 0.05, 0.2])),
            "controller.corner": str(rng.choice(["none", "none", "rotate", "arc"])),
            "initial_state.heading": float(rng.uniform(-3, 3)),
        }
        path = {"corner": {"turn_deg": 0.0, "leg_in": float(rng.uniform(0.2, 1.0)), "leg_out": float(rng.uniform(0.2, 1.0))}}
        yield make_scenario(base, params, path=path, expect={"goal_reached": True}, name=f"loop.{i}").case


def test_the_c_loop_runs_the_python_loops_rows_over_goals_ends_and_stops(monkeypatch):
    used: list = []
    outcomes = {"goal": 0, "stop": 0, "end": 0}
    for case in _scenarios(40 if FULL else 10):
        for level in LEVELS:
            (c, c_state), (py, py_state) = _run(case, level, True, monkeypatch, used), _run(case, level, False, monkeypatch, [])
            assert _same(c, py), (case.name, level)
            assert dataclasses.asdict(c_state) == dataclasses.asdict(py_state), (case.name, level)
            if not isinstance(c, str):
                outcomes["goal" if c.goal_step is not None else "stop" if c.stop_reason else "end"] += 1
    assert len(used) == (40 if FULL else 10) * len(LEVELS)  # every run was the C loop's
    assert outcomes["stop"] >= 2 and outcomes["goal"] >= 5, outcomes


def test_a_diverging_plant_raises_from_the_c_loop_as_from_the_python_loop(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to MUJOCO_LOG.TXT in the working directory
    case = load_case(CASES / "turn_060_left.yaml")

    def heavy(plant):  # a gravity no contact holds: the simulation blows up after the settling
        plant.model.opt.gravity[:] = (0.0, 0.0, -1e12)

    for level in LEVELS:
        used: list = []
        (c, _), (py, _) = _run(case, level, True, monkeypatch, used, heavy), _run(case, level, False, monkeypatch, [], heavy)
        assert isinstance(c, str) and c == py and used, (level, c, py)
        assert "diverged at t = " in c


def test_what_the_c_loop_does_not_run_stays_on_the_python_loop():
    case = load_case(CASES / "turn_060_left.yaml")
    plant = make_plant(case, "mujoco")
    assert closed_loop.runs_in_c(plant, make_controller(case, None, plant.control_period), ())
    assert not closed_loop.runs_in_c(plant, make_controller(case, None, plant.control_period), (runner.Observer(),))
    assert not closed_loop.runs_in_c(make_plant(case, "kinematic"), make_controller(case, None, 0.01), ())
    assert not closed_loop.runs_in_c(plant, make_controller(case, "pure_pursuit", plant.control_period), ())
    # a stop predicate of the caller's own, without the table of its first test: asked in Python
    assert closed_loop.runs_in_c(plant, make_controller(case, None, plant.control_period), (), runner.case_stop(case))
    assert not closed_loop.runs_in_c(plant, make_controller(case, None, plant.control_period), (), lambda *a: None)


def test_a_callers_own_stop_predicate_runs_on_the_python_loop(monkeypatch):
    case = load_case(CASES / "turn_060_left.yaml")
    plant = make_plant(case, "mujoco")
    controller = make_controller(case, None, plant.control_period)
    asked = []

    def enough(active, x, y, theta):
        asked.append(x)
        return "far enough" if x > 0.5 else None

    traj = runner.simulate(plant, controller, case.duration, (), enough)
    assert traj.stop_reason.endswith("far enough") and len(asked) == len(traj.t)


SHIPPED = sorted(p.stem for p in CASES.glob("*.yaml")) if FULL else ["paper_fig7_kobuki_obtuse", "turn_120_left"]


@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_case_runs_the_same_in_c(name, monkeypatch):
    case = load_case(CASES / f"{name}.yaml")
    plant = {k: v for k, v in case.plant.items() if k not in ("uncertain", "samples", "seeds_per_robot")}
    case = dataclasses.replace(case, plant=plant)
    for level in LEVELS:
        used: list = []
        (c, _), (py, _) = _run(case, level, True, monkeypatch, used), _run(case, level, False, monkeypatch, [])
        assert _same(c, py), level
        assert used or not math.isfinite(case.duration)


def test_the_loops_struct_is_the_c_compilers(tmp_path):
    import ctypes
    import subprocess

    from harness.clib import C_FLAGS, c_compiler
    from harness.plants import kobuki_field as kf

    struct = closed_loop.KobukiTflLoop
    lines = ['    printf("size %zu\\n", sizeof(KobukiTflLoop));']
    lines += [f'    printf("{f} %zu\\n", offsetof(KobukiTflLoop, {f}));' for f, _ in struct._fields_]
    probe = tmp_path / "probe.c"
    probe.write_text(
        '#include <stddef.h>\n#include <stdio.h>\n#include "kobuki_loop.h"\nint main(void) {\n' + "\n".join(lines) + "\n}\n",
        encoding="utf-8",
    )
    include = kf.mujoco_library().parent / "include"
    cmd = [c_compiler("the probe"), *C_FLAGS.split(), "-std=c99", f"-I{closed_loop.HEADER.parent}", f"-I{include}", str(probe)]
    subprocess.run([*cmd, "-o", str(tmp_path / "probe")], check=True, capture_output=True, text=True)
    printed = subprocess.run([str(tmp_path / "probe")], check=True, capture_output=True, text=True).stdout
    ours = {"size": str(ctypes.sizeof(struct)), **{f: str(getattr(struct, f).offset) for f, _ in struct._fields_}}
    assert dict(line.split() for line in printed.splitlines()) == ours


@pytest.mark.parametrize("rows", [1, 2, 7])
def test_pausing_every_few_rows_changes_nothing(rows, monkeypatch):
    """The loop returns every ROWS_PER_CALL rows (so that Ctrl-C is seen): the same runs at any
    pause, also where a pause meets a stop candidate or the goal."""
    cases = list(_scenarios(4, seed=9))
    for case in cases:
        for level in ("mujoco", "mujoco-field"):
            (whole, _) = _run(case, level, True, monkeypatch, [])
            with monkeypatch.context() as m:
                m.setattr(closed_loop, "ROWS_PER_CALL", rows)
                (paused, _) = _run(case, level, True, monkeypatch, [])
            assert _same(whole, paused), (case.name, level)


def test_the_json_says_which_plant_ran():
    from harness.sim.runner import run_case

    case = load_case(CASES / "turn_060_left.yaml")
    assert run_case(case, "mujoco").as_dict()["plant_backend"] == "python"
    assert run_case(case, "kinematic", plant="fmu").as_dict()["plant_backend"] == "python"  # the kinematic plant is its own
    assert run_case(case, "mujoco", plant="fmu").as_dict()["plant_backend"] == "fmu"
