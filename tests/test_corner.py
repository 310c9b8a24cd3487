"""Corner strategies (controller.corner): the turn's profile, its triggers, the loader, and the FMU side."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from harness.backends.python import PythonController
from harness.cases.loader import load_case, parse_case
from harness.core.controller import CORNER_STRATEGIES, DEG, ControllerParams, SupervisorState, control_step, corner_control_step
from harness.core.geometry import build_segments, wrap_angle
from harness.errors import CaseError
from harness.fmu.build import ensure_fmu
from harness.fmu.model import FMU_SOURCE_DIR, get_model
from harness.plants.kinematic import unicycle_step

ROOT = Path(__file__).resolve().parent.parent
AXIS = build_segments([[0, 0], [20, 0]])


def params(**kw) -> ControllerParams:
    base = dict(k1=2, k2=2.84, speed=0.2, switch_radius=0.05, corner="rotate")
    base.update(kw)
    return ControllerParams(**base)


def drive(ctrl: PythonController, pose, n: int, h: float = 0.01):
    """n closed-loop steps on the kinematic unicycle: rows (x, y, theta, v, omega, turning)."""
    rows = []
    for _ in range(n):
        v, w, _, goal, _ = ctrl.step(*pose)
        rows.append((*pose, v, w, ctrl.state.turning))
        if goal:
            break
        pose = unicycle_step(*pose, v, w, h)
    return np.array(rows)


@pytest.mark.parametrize("start_deg", [170.0, -120.0, 60.0, 180.0])
def test_rotate_turns_in_place_within_speed_and_acceleration_and_never_overshoots(start_deg):
    p = params()
    rows = drive(PythonController(AXIS, p), (0.0, 0.0, start_deg * DEG), 400)
    turning = rows[:, 5].astype(bool)
    first_after = int(np.argmin(turning))  # the first step of the law again
    assert turning[0] and not turning[first_after] and turning[:first_after].all()
    turn = rows[:first_after]
    assert (turn[:, 3] == 0.0).all()  # in place
    assert (turn[:, 0] == 0.0).all() and (turn[:, 1] == 0.0).all()
    w = turn[:, 4]
    assert np.abs(w).max() <= p.rotate_speed + 1e-12
    assert np.abs(np.diff(np.concatenate([[0.0], w]))).max() <= p.rotate_accel * 0.01 + 1e-12
    assert np.abs(w).max() == pytest.approx(p.rotate_speed)  # a long turn reaches the cruise speed
    errors = np.array([wrap_angle(0.0 - th) for th in turn[:, 2]])
    direction = np.sign(w[0])
    assert (np.sign(errors[1:]) == np.sign(errors[0])).all()  # the error never changes sign: no overshoot
    assert (np.sign(w) == direction).all()
    handover = abs(wrap_angle(rows[first_after, 2]))
    assert handover < p.rotate_until_deg * DEG
    assert handover > p.rotate_until_deg * DEG - p.rotate_speed * 0.01  # it stopped at the first step below


def test_no_overshoot_even_when_turning_all_the_way_to_the_target():
    """With rotate_until_deg tiny the turn decelerates onto e* and stops there, not past it."""
    p = params(rotate_until_deg=1e-6, rotate_above_deg=10)
    rows = drive(PythonController(AXIS, p), (0.0, 0.0, 2.0), 2000)
    turning = rows[:, 5].astype(bool)
    errors = np.array([wrap_angle(0.0 - th) for th in rows[turning, 2]])
    assert (errors < 0).all()  # the heading error to e* = 0 keeps its sign to the end
    assert abs(errors[-1]) < 0.02


def test_arc_drives_on_along_an_arc_of_half_the_switch_radius():
    p = params(corner="arc")
    rows = drive(PythonController(AXIS, p), (0.0, 0.0, 150 * DEG), 300)
    turn = rows[rows[:, 5].astype(bool)]
    assert (turn[1:, 3] > 0).all()
    assert np.allclose(turn[:, 3], np.minimum(np.abs(turn[:, 4]) * p.switch_radius / 2, p.speed))
    assert np.hypot(turn[:, 0], turn[:, 1]).max() <= p.switch_radius


def test_none_is_the_papers_supervisor():
    p = params(corner="none")
    ctrl = PythonController(AXIS, p)
    pose = (0.0, 0.3, 2.5)  # 143 deg off the line's direction: `rotate` would turn in place
    assert ctrl.step(*pose) == control_step(AXIS, p, SupervisorState(), *pose)
    assert ctrl.step(*pose)[0] == p.speed and PythonController(AXIS, params()).step(*pose)[0] == 0.0


@pytest.mark.parametrize("offset", [2.0, -2.0, 5.0])
@pytest.mark.parametrize("heading_deg", [0.0, 90.0, -90.0])
def test_far_from_the_line_the_turn_does_not_fight_the_saturated_law(offset, heading_deg):
    """2 m and 5 m off (beyond k2/k1 = 1.42 m): at most two turns, the activation's and one when
    the law leaves its 90-deg boundary into U-; the law alone would chatter there (README)."""
    ctrl = PythonController(AXIS, params())
    rows = drive(ctrl, (0.0, offset, heading_deg * DEG), 9000)
    turning = rows[:, 5].astype(bool)
    starts = int(turning[0]) + int(np.sum(turning[1:] & ~turning[:-1]))
    assert starts <= 2
    assert rows[-1, 0] > 10.0  # it got on and went forward: 90 s at 0.2 m/s
    assert abs(rows[-1, 1]) < 0.05


def test_the_u_minus_trigger_needs_the_law_turning_deeper():
    """A U- heading far from the line, where the law turns it back toward 90 deg, starts no turn;
    the same heading near the line, where the law would reverse, does."""
    p = params()
    for y, expect in ((3.0, False), (0.1, True)):
        # activation done (checked = 0) with no turn; heading 120 deg to the right of the line
        state = SupervisorState(checked=0)
        corner_control_step(AXIS, p, state, 0.0, y, -2.1, 0.01)
        assert state.turning is expect, y


def test_validation_of_the_corner_parameters():
    for bad, field in (
        (dict(corner="spin"), "corner"),
        (dict(rotate_above_deg=180), "rotate_above_deg"),
        (dict(rotate_until_deg=50), "rotate_until_deg"),  # above rotate_above_deg
        (dict(rotate_until_deg=0), "rotate_until_deg"),
        (dict(rotate_speed=0), "rotate_speed"),
        (dict(rotate_accel=math.inf), "rotate_accel"),
    ):
        with pytest.raises(ValueError, match=field):
            params(**bad)


@pytest.mark.parametrize(
    "changes,field",
    [
        ({"corner": "spin"}, "controller.corner"),
        ({"rotate_speed": -1}, "controller.rotate_speed"),
        ({"rotate_above_deg": 200}, "controller.rotate_above_deg"),
        ({"rotate_until_deg": 40, "rotate_above_deg": 30}, "controller.rotate_until_deg"),
        ({"rotate_speeed": 1}, "controller.rotate_speeed"),
    ],
)
def test_loader_names_the_bad_corner_field(changes, field):
    data = dict(
        name="c",
        description="d",
        path=[[0, 0], [1, 0]],
        initial_state=dict(x=0, y=0, heading=0),
        controller=dict(k1=2, k2=2.84, speed=0.2, switch_radius=0.05, **changes),
        duration=1,
        fidelity=["kinematic"],
        expect=dict(goal_reached=True),
    )
    with pytest.raises(CaseError) as info:
        parse_case(data, "x.yaml")
    assert f"x.yaml: {field}:" in str(info.value)


# ---------------------------------------------------------------- one source for the FMU side


def test_c_strategy_codes_python_names_and_model_description_agree():
    text = (FMU_SOURCE_DIR / "src" / "tfl_core.h").read_text()
    body = re.search(r"typedef enum \{(.*?)\} TflCorner;", text, re.S).group(1)
    codes = {name.lower(): int(v) for name, v in re.findall(r"TFL_CORNER_(\w+)\s*=\s*(\d+)", body)}
    assert codes.pop("count") == len(CORNER_STRATEGIES)
    assert codes == {name: i for i, name in enumerate(CORNER_STRATEGIES)}
    corner = next(v for v in get_model("TFLController").variables if v.name == "corner")
    assert (corner.min, corner.max, corner.start) == (0, len(CORNER_STRATEGIES) - 1, CORNER_STRATEGIES.index("none"))
    for i, name in enumerate(CORNER_STRATEGIES):
        assert f"{i} {name}" in corner.description


def test_python_defaults_are_the_model_description_start_values():
    """The C defaults equal the XML's (tests/test_fmu_build.py); the Python ones equal the XML's."""
    defaults = ControllerParams(k1=2, k2=2.84, speed=1, switch_radius=0.5)
    table = {v.name: v.start for v in get_model("TFLController").variables}
    for name in ("rotate_above_deg", "rotate_speed", "rotate_accel", "rotate_until_deg"):
        assert table[name] == getattr(defaults, name), name


def _slave(version: int):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    path = ensure_fmu(version)
    md = read_model_description(str(path))
    cls = FMU2Slave if version == 2 else FMU3Slave
    slave = cls(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="TFLController", instanceName="c")
    slave.instantiate()
    return slave, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("bad", ["code", "until_above_above"])
def test_fmu_refuses_a_bad_strategy(version, bad, fmu_dir):
    from fmpy.fmi1 import FMICallException

    slave, vr = _slave(version)
    set_int = slave.setInteger if version == 2 else slave.setInt32
    set_real = slave.setReal if version == 2 else slave.setFloat64
    try:
        if version == 2:
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
        else:
            slave.enterInitializationMode(startTime=0.0)
        if bad == "code":
            with pytest.raises(FMICallException):
                set_int([vr["corner"]], [len(CORNER_STRATEGIES)])
        else:
            set_int([vr["corner"]], [CORNER_STRATEGIES.index("rotate")])
            set_real([vr["rotate_until_deg"]], [60.0])  # above rotate_above_deg = 45: refused at exit
            with pytest.raises(FMICallException):
                slave.exitInitializationMode()
    finally:
        slave.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_state_holds_the_turn(version, fmu_dir):
    """Mid-turn, an FMU state saved (and serialized) and restored gives the same ramp again: the
    turn's flag and last omega are in the state."""
    from harness.backends.fmu import FMUController

    case = load_case(ROOT / "test_cases" / "turn_120_left.yaml").with_controller(corner="rotate")
    ctl = FMUController(case, version)
    try:
        pose = (1.5, 0.0, math.pi)  # at the corner, facing back: a long turn in place
        first = [ctl.step(*pose)[:2] for _ in range(10)]
        assert all(v == 0.0 for v, _ in first) and first[-1][1] < first[0][1] < 0  # ramping up to the right
        slave = ctl._slave
        get = slave.getFMUState if version == 3 else slave.getFMUstate
        set_ = slave.setFMUState if version == 3 else slave.setFMUstate
        state = get()
        blob = (slave.serializeFMUState if version == 3 else slave.serializeFMUstate)(state)
        k = ctl._k
        ahead = [ctl.step(*pose)[:2] for _ in range(20)]
        assert ahead[0][1] < first[-1][1]
        set_(state)
        ctl._k = k
        assert [ctl.step(*pose)[:2] for _ in range(20)] == ahead
        restored = (slave.deserializeFMUState if version == 3 else slave.deSerializeFMUstate)(blob)
        set_(restored)
        ctl._k = k
        assert [ctl.step(*pose)[:2] for _ in range(20)] == ahead
        free = slave.freeFMUState if version == 3 else slave.freeFMUstate
        free(state)
        free(restored)
    finally:
        ctl.close()


def test_the_falsifier_still_finds_a_missed_goal_with_rotate(tmp_path):
    """The finding of README "Beyond the paper": above its 45-deg threshold, with Nav2's 22.5-deg
    hand-back, rotate still misses goals at speed on short legs; the search finds one."""
    from harness.cli.main import main

    assert (
        main(["falsify", str(ROOT / "falsification" / "corner_rotate_above_45.yaml"), "--budget", "60", "--out", str(tmp_path)])
        == 1
    )
    written = sorted(tmp_path.glob("*.yaml"))
    assert written and main(["run", str(written[0]), "--fidelity", "kinematic"]) == 1


def test_the_strategies_corner_map_reaches_every_goal_where_none_fails():
    """README "Beyond the paper", at a coarser grid (every 10 deg, the corner map's speeds, r = 0.05):
    rotate and arc reach the goal in every scenario; none reverses from 100 deg and misses some."""
    from harness.cases.space import make_scenario
    from harness.sim.batch import run_batch

    outcomes = {}
    for corner in CORNER_STRATEGIES:
        cases = []
        for turn in range(0, 181, 10):
            for speed in (0.1, 0.2, 0.3, 0.5):
                params = {"path.corner.turn_deg": turn, "controller.speed": speed, "controller.corner": corner, "duration": 40}
                path = {"corner": {"turn_deg": 0, "leg_in": 1.5, "leg_out": 1.5}}
                scenario = make_scenario(
                    ROOT / "test_cases" / "turn_085_left.yaml", params, path=path, expect={"goal_reached": True}
                )
                cases.append(scenario.case)
        outcomes[corner] = [r.metrics.goal_reached for r in run_batch(cases)]
    assert all(outcomes["rotate"]) and all(outcomes["arc"])
    assert sum(outcomes["none"]) < len(outcomes["none"]) * 0.6
