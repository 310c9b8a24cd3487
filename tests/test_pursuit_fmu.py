"""The pursuit FMUs (PurePursuit, RegulatedPurePursuit; FMI 2.0 and 3.0): the controller
contract's variables, their Python twins' commands bit for bit over whole closed-loop runs,
fmpy's own simulation, refused parameters, saved states."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import pytest

from harness.backends.fmu import load_fmu, open_slave
from harness.cases.loader import load_case
from harness.core.pursuit import REASON_GOAL, REASON_ROTATING, PurePursuit, RegulatedPurePursuit
from harness.fmu.build import ensure_fmu
from harness.fmu.model import follower_parameters
from harness.plants.kinematic import unicycle_step

ROOT = Path(__file__).resolve().parent.parent
MODELS = {"PurePursuit": PurePursuit, "RegulatedPurePursuit": RegulatedPurePursuit}


class Follower:
    """One pursuit FMU instance through fmpy, set up for a path and parameters, stepped by hand."""

    def __init__(self, model: str, version: int, waypoints, speed, switch_radius, own=None) -> None:
        md, unzipdir = load_fmu(ensure_fmu(version, model))
        self.version, self.log = version, []
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.type = {v.name: v.type for v in md.modelVariables}
        self.s = open_slave(version, unzipdir, md, lambda status, message: self.log.append(message.decode()), "pursuit")
        self.s.instantiate_again()
        self.params = follower_parameters(model, waypoints, speed, switch_radius, own, version)

    def initialize(self) -> None:
        s, two = self.s, self.version == 2
        if two:
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
        else:
            s.enterInitializationMode(startTime=0.0)
        for name, value in self.params.items():
            kind = self.type[name]
            if kind in ("Real", "Float64"):
                (s.setReal if two else s.setFloat64)([self.vr[name]], value if isinstance(value, list) else [value])
            elif kind in ("Integer", "Int32"):
                (s.setInteger if two else s.setInt32)([self.vr[name]], [value])
            else:
                s.setBoolean([self.vr[name]], [value])
        s.exitInitializationMode()
        self.t = 0.0

    def step(self, x, y, theta, h):
        s, two = self.s, self.version == 2
        (s.setReal if two else s.setFloat64)([self.vr["x"], self.vr["y"], self.vr["theta"]], [x, y, theta])
        s.doStep(self.t, h)
        self.t += h
        v, omega = (s.getReal if two else s.getFloat64)([self.vr["v"], self.vr["omega"]])
        segment, reason = (s.getInteger if two else s.getInt32)([self.vr["active_segment"], self.vr["reason"]])
        return v, omega, segment, reason

    def free(self) -> None:
        (self.s.fmi2FreeInstance if self.version == 2 else self.s.fmi3FreeInstance)(self.s.component)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", sorted(MODELS))
def test_the_fmu_meets_the_controller_contract(model, version):
    from fmpy import read_model_description

    md = read_model_description(str(ensure_fmu(version, model)))
    by = {v.name: v for v in md.modelVariables}
    real, integer = ("Real", "Integer") if version == 2 else ("Float64", "Int32")
    for name, unit in (("x", "m"), ("y", "m"), ("theta", "rad")):
        assert (by[name].causality, by[name].type, by[name].unit) == ("input", real, unit)
    for name, unit in (("v", "m/s"), ("omega", "rad/s")):
        assert (by[name].causality, by[name].type, by[name].unit) == ("output", real, unit)
    for name in ("active_segment", "reason"):
        assert (by[name].causality, by[name].type) == ("output", integer)
    assert (by["n_waypoints"].causality, by["n_waypoints"].type) == ("parameter", integer)
    for name in ("speed", "switch_radius", "lookahead_dist"):
        assert (by[name].causality, by[name].type) == ("parameter", real)
    if version == 2:
        assert "wp_x[1]" in by and "wp_y[64]" in by
    else:
        assert [int(d.start) for d in by["wp_x"].dimensions] == [64]
    if model == "RegulatedPurePursuit":
        assert by["use_rotate_to_heading"].type == "Boolean" and by["use_rotate_to_heading"].start == "true"
        assert by["rotate_to_heading_min_angle"].start == "0.785"


def closed_loop(step, case, h):
    """The kinematic unicycle driven by `step(x, y, theta)` from the case's start to the goal or
    the case's duration: the commands."""
    x, y, theta = case.initial_state.x, case.initial_state.y, case.initial_state.heading
    commands = []
    for _ in range(int(round(case.duration / h))):
        command = step(x, y, theta)
        commands.append(command)
        if command[3] == REASON_GOAL:
            break
        x, y, theta = unicycle_step(x, y, theta, command[0], command[1], h)
    return commands


CASES = ["turn_120_left", "zigzag_60deg", "paper_fig8_kobuki_acute"]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("name", CASES)
def test_the_fmu_gives_its_python_twins_commands_bit_for_bit(model, version, name):
    """Each closing its own loop on the kinematic unicycle from the case's start, with the same
    parameters: the same (v, omega, active_segment, reason) at every step, to the goal."""
    case = load_case(ROOT / "test_cases" / f"{name}.yaml")
    h = case.controller.period
    own = {"use_velocity_scaled_lookahead_dist": True} if model == "RegulatedPurePursuit" and name == "zigzag_60deg" else {}
    path = SimpleNamespace(waypoints=case.path, speed=case.controller.speed, switch_radius=case.controller.switch_radius)
    twin = MODELS[model](path, own, h)
    fmu = Follower(model, version, case.path, case.controller.speed, case.controller.switch_radius, own)
    fmu.initialize()
    try:
        mine = closed_loop(lambda x, y, theta: twin.step(0.0, x, y, theta), case, h)
        theirs = closed_loop(lambda x, y, theta: fmu.step(x, y, theta, h), case, h)
    finally:
        fmu.free()
    assert mine[-1][3] == REASON_GOAL and len(mine) > 100
    assert repr(mine) == repr(theirs)
    if model == "RegulatedPurePursuit" and name == "turn_120_left":
        assert any(c[3] == REASON_ROTATING for c in theirs)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", sorted(MODELS))
def test_fmpy_simulates_the_fmu(model, version):
    """fmpy's own simulate_fmu with its defaults (the path (0, 0) to (10, 0), the robot held at the
    origin facing along it): the nominal speed, no turn, the first segment."""
    from fmpy import simulate_fmu

    result = simulate_fmu(str(ensure_fmu(version, model)), stop_time=0.5, output_interval=0.01)
    assert len(result) > 10
    assert all(v == 0.5 for v in result["v"][1:]) and all(w == 0.0 for w in result["omega"])
    assert set(result["active_segment"]) == {0} and set(result["reason"]) == {0}


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize(
    "model,own,name",
    [
        ("PurePursuit", {"lookahead_dist": -1.0}, "lookahead_dist"),
        ("RegulatedPurePursuit", {"min_lookahead_dist": 2.0}, "min_lookahead_dist"),
        ("RegulatedPurePursuit", {"rotate_to_heading_min_angle": 3.5}, "rotate_to_heading_min_angle"),
    ],
)
def test_a_bad_parameter_is_refused_with_a_message_naming_it(model, version, own, name):
    from fmpy.fmi1 import FMICallException

    fmu = Follower(model, version, [(0, 0), (1, 0)], 0.3, 0.05)
    fmu.params.update(own)  # past the Python check: the FMU's own
    try:
        with pytest.raises(FMICallException):
            fmu.initialize()
        assert any(line.startswith(f"invalid parameter: {name}") for line in fmu.log), fmu.log
    finally:
        fmu.free()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", sorted(MODELS))
def test_a_saved_state_continues_the_run_and_a_corrupt_one_is_refused(model, version):
    import struct

    from fmpy.fmi1 import FMICallException

    fmu = Follower(model, version, [(0, 0), (1.5, 0), (0.75, 1.3)], 0.2, 0.05)
    fmu.initialize()
    s, two = fmu.s, version == 2
    try:
        pose = (0.0, 0.0, 0.0)
        for _ in range(300):
            v, omega, *_ = fmu.step(*pose, 0.01)
            pose = unicycle_step(*pose, v, omega, 0.01)
        data = (s.serializeFMUstate if two else s.serializeFMUState)((s.getFMUstate if two else s.getFMUState)())
        t = fmu.t
        ahead = [fmu.step(*pose, 0.01) for _ in range(20)]
        (s.setFMUstate if two else s.setFMUState)((s.deSerializeFMUstate if two else s.deserializeFMUState)(data))
        fmu.t = t
        assert [fmu.step(*pose, 0.01) for _ in range(20)] == ahead
        # the closest point's segment, past the path's last (the state's PursuitState.segment)
        tail = 40 + 24  # ModelData ends with PursuitState (40 bytes, segment first) and PursuitOutput (24)
        at = len(data) - tail
        bad = data[:at] + struct.pack("<i", 7) + data[at + 4 :]
        fmu.log.clear()
        with pytest.raises(FMICallException):
            (s.deSerializeFMUstate if two else s.deserializeFMUState)(bad)
        assert any("FMU state" in line for line in fmu.log), fmu.log
        assert not math.isnan(ahead[-1][1])
    finally:
        fmu.free()


def test_every_fmu_folder_goes_into_the_wheel():
    import tomllib

    from harness.fmu.model import MODELS as ALL

    force = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["hatch"]["build"]["targets"]["wheel"]["force-include"]
    assert {f"fmu/{m}" for m in ALL} <= set(force), sorted({f"fmu/{m}" for m in ALL} - set(force))
    assert all(force[f"fmu/{m}"] == f"harness/_data/fmu/{m}" for m in ALL)


def test_fmu_build_writes_the_pursuit_fmus(tmp_path, capsys):
    from harness.cli.main import main

    assert main(["fmu", "build", "--fmi", "3", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    for model in MODELS:
        assert (tmp_path / "fmi3" / f"{model}.fmu").is_file() and str(tmp_path / "fmi3" / f"{model}.fmu") in printed
