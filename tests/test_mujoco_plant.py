"""The MJCF Kobuki and its MuJoCo fidelity levels (harness/plants/mujoco.py, kobuki_model.py)."""

from __future__ import annotations

import math
import random
from pathlib import Path

import mujoco
import numpy as np
import pytest

import harness.plants.kobuki_model as km
from harness.cases.levels import FIELD_PERIOD
from harness.cases.loader import load_case, parse_case
from harness.errors import CaseError, SimulationDiverged
from harness.plants.mujoco import MujocoPlant, heading_of, level_params, make_plant
from harness.sim.runner import run_case

CASES = Path(__file__).resolve().parent.parent / "test_cases"


def small_case(**changes):
    data = {
        "name": "unit",
        "description": "a short corner",
        "path": [[0, 0], [0.6, 0], [0.6, 0.6]],
        "initial_state": {"x": 0, "y": 0, "heading": 0},
        "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
        "duration": 4,
        "fidelity": ["kinematic", "mujoco-ideal", "mujoco", "mujoco-field"],
        "expect": {},
    }
    for key, value in changes.items():
        data[key] = value
    return parse_case(data, "unit.yaml")


# --- the model ---------------------------------------------------------------------------


def test_model_loads_with_its_named_parts():
    model = km.build_model()
    for body in ("base", "wheel_left", "wheel_right"):
        assert model.body(body).id >= 0
    for joint in (km.BASE_JOINT, *km.WHEEL_JOINTS):
        assert model.joint(joint).id >= 0
    for geom in ("floor", *km.WHEEL_GEOMS, *km.CASTER_GEOMS, "base_collision", "heading_arrow_visual"):
        assert model.geom(geom).id >= 0
    assert model.site(km.IMU_SITE).id >= 0
    assert model.nu == 2
    assert model.body("base").mass[0] == pytest.approx(2.4)
    assert np.allclose(model.body("base").inertia, [0.019995, 0.019995, 0.03675])
    # Wheel geometry as published: separation 0.230 m, radius 0.035 m.
    left, right = (model.body(n).pos for n in ("wheel_left", "wheel_right"))
    assert left[1] - right[1] == pytest.approx(km.WHEEL_SEPARATION)
    assert model.geom("wheel_left_collision").size[0] == pytest.approx(km.WHEEL_RADIUS)
    assert model.geom("floor").size[0] == 0.0  # infinite plane


def test_variants_are_edits_of_the_one_file():
    base = km.build_model()
    ideal = km.build_model(km.ModelOptions(ideal=True))
    act = base.actuator("wheel_left_motor").id
    assert base.actuator_ctrllimited[act] and base.actuator_forcelimited[act]
    assert not ideal.actuator_ctrllimited[act] and not ideal.actuator_forcelimited[act]
    assert ideal.geom("wheel_left_collision").friction[0] == km.IDEAL_WHEEL_FRICTION
    # mu = 1.0: the Gazebo model's (yujinrobot/kobuki kobuki_description/urdf/kobuki_gazebo.urdf.xacro).
    assert base.geom("wheel_left_collision").friction[0] == base.geom("wheel_right_collision").friction[0] == 1.0
    heavy = km.build_model(km.ModelOptions(friction=0.3, payload=2.0))
    assert heavy.geom("wheel_right_collision").friction[0] == pytest.approx(0.3)
    assert heavy.body_subtreemass[heavy.body("base").id] == pytest.approx(base.body_subtreemass[base.body("base").id] + 2.0)


def test_robot_rests_on_its_wheels():
    model = km.build_model()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, 500)
    touching = {model.geom(data.contact[i].geom2).name for i in range(data.ncon)}
    assert set(km.WHEEL_GEOMS) <= touching


# --- the arithmetic ----------------------------------------------------------------------


def test_heading_from_quaternion():
    for angle in (0.0, 0.3, -2.0, math.pi - 1e-9, 3.0):
        q = [math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)]
        assert heading_of(q) == pytest.approx(math.remainder(angle, math.tau), abs=1e-12)
    # A tilted body keeps its heading: yaw 0.7 then pitch 10 deg about its own y axis.
    yaw = np.array([math.cos(0.35), 0, 0, math.sin(0.35)])
    pitch = np.array([math.cos(0.0873), 0, math.sin(0.0873), 0])
    q = np.empty(4)
    mujoco.mju_mulQuat(q, yaw, pitch)
    assert heading_of(q) == pytest.approx(0.7, abs=1e-12)


def test_inverse_kinematics():
    left, right = km.wheel_speeds(0.2, 0.0)
    assert left == right == pytest.approx(0.2 / 0.035)
    left, right = km.wheel_speeds(0.0, 1.0)
    assert right == pytest.approx(0.115 / 0.035) and left == pytest.approx(-right)
    for v, w in ((0.3, -1.2), (-0.1, 2.0)):
        assert km.body_velocity(*km.wheel_speeds(v, w)) == pytest.approx((v, w))


def test_base_command_is_kobuki_cores():
    assert km.base_command(0.2, 0.0) == (200, 0)  # straight
    assert km.base_command(0.0, 1.0) == (115, 1)  # pure rotation: 1000 * 0.23 * 1 / 2
    speed, radius = km.base_command(0.2, 0.5)  # radius 400 mm, outer wheel (400 + 115) * 0.5
    assert (speed, radius) == (257, 400)
    assert km.base_command(0.2, 0.001)[1] == km.SHRT_MAX  # 200 m: beyond a short, bounded


def _reference_saturation(v, w):
    speed, radius = km.base_command(v, w)
    vl, vr = km.base_wheel_speeds(speed, radius)
    scale = min(1.0, km.MAX_SPEED / max(abs(vl), abs(vr), 1e-300))
    w_out = (vr - vl) / km.WHEEL_SEPARATION * scale
    if abs(w_out) > km.MAX_OMEGA:
        scale *= km.MAX_OMEGA / abs(w_out)
    return vl * scale / km.WHEEL_RADIUS, vr * scale / km.WHEEL_RADIUS


def test_saturation_keeps_the_turning_radius():
    rng = random.Random(3)
    for _ in range(500):
        v, w = rng.uniform(-1.5, 1.5), rng.uniform(-6, 6)
        left, right = km.saturated_wheel_speeds(v, w)
        assert (left, right) == pytest.approx(_reference_saturation(v, w), rel=1e-12, abs=1e-12)
        assert max(abs(left), abs(right)) * km.WHEEL_RADIUS <= km.MAX_SPEED + 1e-12
        v_out, w_out = km.body_velocity(left, right)
        assert abs(w_out) <= km.MAX_OMEGA + 1e-12
        speed, radius = km.base_command(v, w)
        if radius not in (0, 1):
            assert v_out / w_out == pytest.approx(radius / 1000.0, rel=1e-9)  # the radius sent is kept
    # A fast command is scaled, not clipped per wheel: 1 m/s at 2 rad/s keeps radius 0.5 m.
    v_out, w_out = km.saturate(1.0, 2.0)
    assert v_out / w_out == pytest.approx(0.5)
    assert v_out + w_out * km.WHEEL_SEPARATION / 2 == pytest.approx(km.MAX_SPEED)


def test_encoder_resolution():
    assert km.TICKS_PER_WHEEL_REV == pytest.approx(2578.33, abs=0.01)
    assert km.encoder_ticks(2 * math.pi) in (2578, 2577)
    assert km.encoder_ticks(-km.TICK_TO_RAD / 2) == -1


# --- the loop ------------------------------------------------------------------------------


def test_period_not_a_multiple_of_the_step_is_a_value_error_naming_both():
    with pytest.raises(ValueError, match=r"0\.0125.*0\.001"):  # at load (the case lists mujoco), or else here
        make_plant(small_case(controller={"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05, "period": 0.0125}), "mujoco")


def test_latency_not_a_multiple_of_the_step_is_refused():
    with pytest.raises(CaseError, match=r"plant\.latency.*0\.0305.*physics time step 0\.001"):
        make_plant(small_case(plant={"latency": 0.0305}), "mujoco-field")


def test_time_is_counted_in_steps():
    plant = make_plant(small_case(), "mujoco")
    for _ in range(7):
        plant.step(0.2, 0.1)
    assert plant.steps == 70
    assert plant.time == 70 * plant.timestep


def _shipped_for_ideal():
    for path in sorted(CASES.glob("*.yaml")):
        case = load_case(path)
        if "mujoco-ideal" not in case.fidelity:
            continue
        yield pytest.param(path.stem, id=path.stem)


@pytest.mark.parametrize("name", list(_shipped_for_ideal()))
def test_ideal_agrees_with_kinematic_within_2_cm(name):
    case = load_case(CASES / f"{name}.yaml")
    ref = run_case(case, "kinematic")
    ideal = run_case(case, "mujoco-ideal")
    n = min(len(ref.trajectory), len(ideal.trajectory))
    dist = np.hypot(ideal.trajectory.x[:n] - ref.trajectory.x[:n], ideal.trajectory.y[:n] - ref.trajectory.y[:n])
    assert dist.max() < 0.02
    assert [s.direction for s in ideal.metrics.segments] == [s.direction for s in ref.metrics.segments]
    assert ideal.metrics.goal_reached == ref.metrics.goal_reached


def test_field_level_runs_at_50_hz_and_sees_an_estimate():
    plant = make_plant(small_case(), "mujoco-field")
    assert plant.control_period == FIELD_PERIOD
    plant.reset()
    for _ in range(100):
        true = plant.step(0.2, 0.4)
    estimate = plant.measure()
    assert estimate != true
    assert math.dist(estimate[:2], true[:2]) < 0.02  # two seconds of odometry


def test_latency_delays_the_command():
    plant = make_plant(small_case(plant={"latency": 0.1}), "mujoco-field")
    start = plant.reset()
    for _ in range(4):  # 0.08 s: nothing has arrived yet
        pose = plant.step(0.2, 0.0)
    assert math.dist(pose[:2], start[:2]) < 1e-4
    for _ in range(10):
        pose = plant.step(0.2, 0.0)
    assert pose[0] - start[0] > 0.02


def _field_run(seed):
    case = small_case(plant={"seed": seed})
    result = run_case(case, "mujoco-field")
    return result.trajectory


def test_field_level_is_repeatable_to_the_bit():
    a, b = _field_run(5), _field_run(5)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.omega, b.omega)
    c = _field_run(6)
    assert not np.array_equal(a.omega, c.omega)


def test_divergence_names_case_and_time(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to MUJOCO_LOG.TXT in the working directory
    plant = make_plant(small_case(), "mujoco")
    plant.reset()
    for _ in range(3):
        plant.step(0.2, 0.0)
    plant.data.qvel[:] = np.nan
    with pytest.raises(SimulationDiverged, match=r"case 'unit' diverged at t = 0\.0400 s: MuJoCo warning BADQVEL"):
        plant.step(0.2, 0.0)


def test_flipping_over_is_divergence():
    plant = make_plant(small_case(), "mujoco")
    plant.reset()
    adr = plant.model.jnt_qposadr[plant.model.joint(km.BASE_JOINT).id]
    plant.data.qpos[adr + 2] = 0.3
    plant.data.qpos[adr + 3 : adr + 7] = [0.0, 1.0, 0.0, 0.0]  # upside down, in the air
    with pytest.raises(SimulationDiverged, match=r"case 'unit' diverged at t = 0\.0100 s: the robot has flipped over"):
        plant.step(0.0, 0.0)


def test_plant_overrides_are_honoured():
    case = small_case(plant={"friction": 0.05, "payload": 3.0, "latency": 0.04, "seed": 9})
    plant = make_plant(case, "mujoco-field")
    assert plant.model.geom("wheel_left_collision").friction[0] == pytest.approx(0.05)
    assert plant.model.body("payload").mass[0] == pytest.approx(3.0)
    assert plant.latency_steps == 40
    assert plant.params.seed == 9
    # Slippery wheels: a hard pure rotation at full torque slips; the robot turns less than asked.
    slippery = make_plant(small_case(plant={"friction": 0.02}), "mujoco")
    grippy = make_plant(small_case(), "mujoco")
    for p in (slippery, grippy):
        p.reset()
        for _ in range(100):
            pose = p.step(0.0, math.pi)
        p.final = pose[2]
    assert grippy.final > slippery.final + 0.1


def test_unknown_plant_key_is_rejected():
    with pytest.raises(CaseError, match=r"plant\.frictoin: unknown key \(did you mean 'friction'\?\)"):
        small_case(plant={"frictoin": 1.0})
    with pytest.raises(CaseError, match=r"plant\.colour: unknown key"):
        level_params("mujoco", {"colour": 1})


def test_levels_differ_where_they_should():
    case = small_case(controller={"k1": 2, "k2": 2.84, "speed": 1.0, "switch_radius": 0.05})
    ideal = make_plant(case, "mujoco-ideal")
    real = make_plant(case, "mujoco")
    for p in (ideal, real):
        p.reset()
        xs = [p.step(1.0, 0.0)[0] for _ in range(100)]
        p.speed = (xs[-1] - xs[49]) / 0.5  # over the second half second
        p.final = xs[-1]
    assert ideal.final == pytest.approx(1.0, abs=0.01)  # 1 m/s held for 1 s
    assert ideal.speed == pytest.approx(1.0, abs=1e-3)
    assert real.speed == pytest.approx(0.7, abs=1e-3)  # the Kobuki's 0.7 m/s
    # ... reached through the torque limit: 1 N m per wheel is about 10 m/s^2, 2-3 cm behind.
    assert 0.01 < 0.7 - real.final < 0.04


def test_plant_is_a_mujoco_plant():
    assert isinstance(make_plant(small_case(), "mujoco-ideal"), MujocoPlant)


# --- the reach the loader bounds with ---------------------------------------------------------


def test_the_reach_constants_are_the_models_wheel_limits():
    """harness.plants holds the base's numbers for the loader (which must not import MuJoCo)."""
    from harness.cases.levels import MAX_SPEED, WHEEL_SEPARATION

    model = km.build_model()
    for name in km.WHEEL_MOTORS:
        assert tuple(model.actuator(name).ctrlrange) == pytest.approx((-MAX_SPEED / km.WHEEL_RADIUS, MAX_SPEED / km.WHEEL_RADIUS))
    left, right = (model.body(n).pos[1] for n in ("wheel_left", "wheel_right"))
    assert left - right == pytest.approx(WHEEL_SEPARATION)


@pytest.mark.parametrize("level", ["mujoco-ideal", "mujoco", "mujoco-field"])
def test_a_mujoco_run_stays_within_the_reach_the_loader_bounds_with(level):
    """A start heading away from the path at 0.5 m/s: the robot turns and drives back, its
    base never faster than harness.cases.levels.top_speed (nor than 1.2 x the command: the factor 2
    of MUJOCO_SPEED_SLACK is ample), its distance to the path within the loader's ceiling."""
    from harness.cases.levels import top_speed
    from harness.cases.loader import bound_ceiling

    case = small_case(
        initial_state={"x": 0, "y": 0.3, "heading": 2.5},
        controller={"k1": 2, "k2": 2.84, "speed": 0.5, "switch_radius": 0.05},
        duration=3,
        fidelity=[level],
    )
    result = run_case(case, level)
    t = result.trajectory
    peak = float((np.hypot(np.diff(t.x), np.diff(t.y)) / t.period).max())
    assert peak <= top_speed(level, 0.5, case.controller.omega_max)
    assert peak <= 1.2 * 0.5
    assert result.metrics.max_path_distance <= bound_ceiling(case, level, "max_path_distance")[0]
