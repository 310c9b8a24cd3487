"""The MuJoCo Kobuki checked against the robot's published measurements (docs/field-model.md).

Every dynamic quantity is measured from the TRUE pose the plant returns (or the trajectory a
run records), never from the plant's own variables: what a motion-capture system would see.
Sampling is the plant's control period (mujoco-field: 50 Hz, mujoco: the case's 0.01 s).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import harness.plants.kobuki_model as km
from harness.cases.levels import (
    DEFAULT_LATENCY,
    FIELD_PERIOD,
    MAX_LATENCY,
    MAX_SPEED,
    MAX_WHEEL_LAG,
    WHEEL_RADIUS,
    WHEEL_RADIUS_RANGE,
    WHEEL_SEPARATION,
    top_speed,
)
from harness.cases.loader import bound_ceiling, load_case, load_schema, parse_case
from harness.cases.uncertainty import fixed_plant
from harness.cli.main import main
from harness.errors import CaseError
from harness.plants import mujoco as mp
from harness.plants.mujoco import level_params, make_plant
from harness.sim.runner import run_case

CASES = Path(__file__).resolve().parent.parent / "test_cases"
BASE = {
    "name": "field",
    "description": "a probe of the field model",
    "path": [[0, 0], [1, 0]],
    "initial_state": {"x": 0, "y": 0, "heading": 0},
    "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
    "duration": 10,
    "fidelity": ["mujoco-field"],
    "expect": {},
}


def a_case(plant=None, level="mujoco-field", **changes):
    data = {**json.loads(json.dumps(BASE)), "fidelity": [level], "plant": plant or {}, **changes}
    return parse_case(data, "field.yaml")


def drive(plant, commands):
    """The true poses (x, y, heading) at the start and after each command, one control period each."""
    poses = [plant.reset()]
    poses += [plant.step(v, omega) for v, omega in commands]
    return np.array(poses)


def speeds(poses, period):
    return np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1])) / period


def turn_rates(poses, period):
    return np.diff(poses[:, 2]) / period


def ramp_slope(t, y):
    """The slope of a monotone step response y(t) between 10 % and 90 % of its change: the
    rate a limiter ramps at, without the servo's lag at either end."""
    f = (y - y[0]) / (y[-1] - y[0])

    def crossing(level):
        i = int(np.argmax(f >= level))
        return t[i - 1] + (level - f[i - 1]) / (f[i] - f[i - 1]) * (t[i] - t[i - 1])

    return 0.8 * (y[-1] - y[0]) / (crossing(0.9) - crossing(0.1))


# --- the published limits: 0.70 m/s, 180 deg/s (Kobuki specification) ------------------------

# The steady speed is the servo's, at its speed limit (ctrlrange 20 rad/s x 0.035 m): within
# 0.5 % (the specification gives two digits, 0.70, so +-0.7 % is its own precision; the model's
# residue is the wheels' contact softness, 1.4 um of sink, and the casters' drag on the servo).
LIMIT_TOLERANCE = 0.005


def test_top_speed_is_the_published_0_70_m_per_s():
    plant = make_plant(a_case({"latency": 0}), "mujoco-field")
    steady = speeds(drive(plant, [(1.0, 0.0)] * 100), plant.control_period)[-25:]  # the last 0.5 s of 2 s
    assert steady.mean() == pytest.approx(MAX_SPEED, rel=LIMIT_TOLERANCE)
    assert np.ptp(steady) < 0.002


def test_top_turn_rate_is_the_published_180_deg_per_s():
    plant = make_plant(a_case({"latency": 0}), "mujoco-field")
    for sign in (1.0, -1.0):
        steady = turn_rates(drive(plant, [(0.0, sign * 5.0)] * 100), plant.control_period)[-25:]
        assert steady.mean() == pytest.approx(sign * math.pi, rel=LIMIT_TOLERANCE)


# --- the acceleration limiters ------------------------------------------------------------------

# (preset, (v up, v down, omega up, omega down)): the published limits. 10-90 % slopes of the
# true pose's speed and turn rate agree to 1 % (measured: 0.6 %): the base's command is whole
# mm/s (and 1/115 rad/s in place), which makes a 20 ms ramp step 4 or 5 quanta, and the servo
# lags the ramp by 7 ms without changing its slope.
RAMP_TOLERANCE = 0.01
PRESETS = {"kobuki_core": (0.5, 0.6, 3.5, 4.2), "turtlebot": (1.0, 1.5, 2.0, 3.0)}


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_smoother_ramps_at_the_published_limits(preset):
    v_up, v_down, w_up, w_down = PRESETS[preset]
    plant = make_plant(a_case({"latency": 0, "smoother": preset}), "mujoco-field")
    h = plant.control_period
    n = 50  # 1 s each way: long enough for each ramp
    t = (np.arange(n) + 0.5) * h
    s = speeds(drive(plant, [(0.3, 0.0)] * n + [(0.0, 0.0)] * n), h)
    assert ramp_slope(t, s[:n]) == pytest.approx(v_up, rel=RAMP_TOLERANCE)
    assert ramp_slope(t, s[n:]) == pytest.approx(-v_down, rel=RAMP_TOLERANCE)
    w = turn_rates(drive(plant, [(0.0, 1.5)] * n + [(0.0, 0.0)] * n), h)
    assert ramp_slope(t, w[:n]) == pytest.approx(w_up, rel=RAMP_TOLERANCE)
    assert ramp_slope(t, w[n:]) == pytest.approx(-w_down, rel=RAMP_TOLERANCE)
    # To the right: kobuki_core bounds the decrease of omega (its decel) and the increase
    # (accel), whatever the sign; the TurtleBot's smoother speeds up with accel either way.
    w = turn_rates(drive(plant, [(0.0, -1.5)] * n + [(0.0, 0.0)] * n), h)
    right_up, right_down = (w_down, w_up) if preset == "kobuki_core" else (w_up, w_down)
    assert ramp_slope(t, w[:n]) == pytest.approx(-right_up, rel=RAMP_TOLERANCE)
    assert ramp_slope(t, w[n:]) == pytest.approx(right_down, rel=RAMP_TOLERANCE)


def _yaw_accelerations(name, smoother):
    """(yaw accelerations of the true pose, whether |turn rate| grows there) of shipped case `name` on mujoco-field."""
    case = load_case(CASES / f"{name}.yaml")
    plant = {k: v for k, v in fixed_plant(case.plant).items() if k != "seeds"}  # the nominal robot, one run
    case = dataclasses.replace(case, plant={**plant, "smoother": smoother}, fidelity=("mujoco-field",))
    t = run_case(case, "mujoco-field").trajectory
    w = np.diff(t.theta) / t.period
    return np.diff(w) / t.period, np.abs(w[1:]) > np.abs(w[:-1])


@pytest.mark.parametrize("name", ["paper_fig7_kobuki_obtuse", "paper_fig8_kobuki_acute"])
def test_turtlebot_smoother_bounds_the_yaw_acceleration_of_a_run(name):
    """The paper's Kobuki runs on mujoco-field: with the TurtleBot's smoother the true pose's yaw
    acceleration stays below 2.5 rad/s^2 wherever the turn speeds up (its limit 2.0; measured
    at most 2.19 and 2.14, the base's 1/115 rad/s command steps and the servo), and below
    1.25 x 3.0 where it slows (2.0 x its decel_factor 1.5; measured 3.16, 3.09); without a
    smoother the TFL law's jumps of omega show as far above 20 rad/s^2."""
    accel, speeding_up = _yaw_accelerations(name, "turtlebot")
    assert np.abs(accel[speeding_up]).max() < 2.5
    assert np.abs(accel).max() < 1.25 * 3.0
    accel, _ = _yaw_accelerations(name, "none")
    assert np.abs(accel).max() > 20.0


def test_kobuki_core_limits_each_axis_by_the_sign_of_its_change():
    s = km.SMOOTHERS["kobuki_core"]
    h = 0.02
    assert km.smooth(s, 0.0, 0.0, 1.0, 1.0, h) == pytest.approx((0.5 * h, 3.5 * h))
    assert km.smooth(s, 0.0, 0.0, -1.0, -1.0, h) == pytest.approx((-0.6 * h, -4.2 * h))  # a decrease: decel
    assert km.smooth(s, 0.2, 0.5, 0.2 + 0.005, 0.5 - 0.05, h) == pytest.approx((0.205, 0.45))  # within the limits
    assert km.smooth(s, 0.2, 0.5, 0.0, 0.5, h) == pytest.approx((0.2 - 0.6 * h, 0.5))  # omega unchanged


def test_turtlebot_smoother_keeps_the_direction_of_the_change():
    s = km.SMOOTHERS["turtlebot"]
    h = 0.05  # its 20 Hz
    v, w = km.smooth(s, 0.0, 0.0, 0.3, 1.5, h)
    # omega binds (2.0 x 0.05 = 0.1 of 1.5), v follows in proportion: the target's radius.
    assert w == pytest.approx(0.1)
    assert v / w == pytest.approx(0.3 / 1.5)
    assert km.smooth(s, 0.5, 0.0, 0.0, 0.0, h) == pytest.approx((0.5 - 1.5 * h, 0.0))  # stopping: decel
    assert km.smooth(s, 0.0, 0.0, 2.0, 9.0, 10.0) == pytest.approx((0.8, 5.4))  # its speed limits
    assert km.smooth(s, 0.4, 1.0, 0.4, 1.0, h) == (0.4, 1.0)


def test_a_smoother_of_the_users_numbers_is_a_preset_spelt_out():
    spelt = {"form": "turtlebot", "accel": 1.0, "decel": 1.5, "angular_accel": 2.0, "angular_decel": 3.0}
    spelt |= {"speed_limit": 0.8, "angular_speed_limit": 5.4}
    assert level_params("mujoco", {"smoother": spelt}).smoother == km.SMOOTHERS["turtlebot"]
    own = level_params("mujoco", {"smoother": {"accel": 0.5, "decel": 0.6, "angular_accel": 3.5, "angular_decel": 4.2}})
    assert own.smoother == km.SMOOTHERS["kobuki_core"]  # the default form
    assert level_params("mujoco", {"smoother": "none"}).smoother is None
    assert level_params("mujoco").smoother is None  # the default: kobuki_node ships kobuki_core's limiter disabled


# --- the latency: about 200 ms from command to odometry (yujinrobot/kobuki issue #389) -----------


def _first_motion(case):
    """The first sampled time at which the true pose of a run of `case` on mujoco-field has left its start."""
    t = run_case(case, "mujoco-field").trajectory
    moved = (np.hypot(t.x - t.x[0], t.y - t.y[0]) > 1e-6) | (np.abs(t.theta - t.theta[0]) > 1e-6)
    return float(t.t[np.argmax(moved)]), t


def test_default_latency_is_the_measured_dead_time():
    assert DEFAULT_LATENCY == 0.2
    assert level_params("mujoco-field").latency == DEFAULT_LATENCY
    assert level_params("mujoco").latency == 0.0  # timing is the field level's
    first, t = _first_motion(a_case())
    assert t.v[0] > 0  # the controller's first command, at t = 0, drives
    # The robot rests until the command arrives at 0.2 s; the sample after shows it moving.
    assert first == pytest.approx(DEFAULT_LATENCY + FIELD_PERIOD)


def test_latency_025_moves_the_robot_no_earlier_than_025_s():
    first, t = _first_motion(a_case({"latency": 0.25}))
    at_rest = t.t < 0.25 + 1e-9
    assert np.hypot(t.x[at_rest] - t.x[0], t.y[at_rest] - t.y[0]).max() < 1e-9
    assert 0.25 < first <= 0.25 + FIELD_PERIOD + 1e-9  # ... and moves in the period the command arrived in


def test_mujoco_level_has_no_latency():
    plant = make_plant(a_case({"latency": 0.25}, level="mujoco"), "mujoco")
    poses = drive(plant, [(0.2, 0.0)] * 2)
    assert poses[1, 0] - poses[0, 0] > 1e-4


# --- the wheel-speed lag -----------------------------------------------------------------------


def _mean_delay(lag):
    """s: the area between a 0.2 m/s step and the true speed that follows it, over 1.5 s (mujoco)."""
    plant = make_plant(a_case({"wheel_lag": lag}, level="mujoco"), "mujoco")
    n = 150
    poses = drive(plant, [(0.2, 0.0)] * n)
    return (0.2 * n * plant.control_period - (poses[-1, 0] - poses[0, 0])) / 0.2


@pytest.mark.parametrize("lag", [0.1, 0.2])
def test_wheel_lag_adds_its_time_constant_to_the_step_response(lag):
    """A first-order lag of time constant tau delays a step's response by tau on average: the
    true pose falls behind by tau x the speed. Within 10 ms: without the lag the servo starts
    against its 1 N m torque limit, which costs it 5 ms more than a lagged start does."""
    assert _mean_delay(lag) - _mean_delay(0.0) == pytest.approx(lag, abs=0.01)


def test_no_lag_leaves_the_model_unchanged():
    assert make_plant(a_case(level="mujoco"), "mujoco").model.na == 0
    lagged = make_plant(a_case({"wheel_lag": 0.05}, level="mujoco"), "mujoco").model
    assert lagged.na == 2 and lagged.actuator_dynprm[0, 0] == 0.05


# --- the rolling radius -------------------------------------------------------------------------


def test_a_larger_rolling_radius_drives_further_than_the_odometry_counts():
    radius = 0.0355
    plant = make_plant(a_case({"latency": 0, "wheel_radius": {"left": radius, "right": radius}}), "mujoco-field")
    poses = drive(plant, [(0.2, 0.0)] * 250)
    true_distance = poses[-1, 0] - poses[0, 0]
    estimated = plant.measure()[0] - poses[0, 0]
    assert true_distance / estimated == pytest.approx(radius / WHEEL_RADIUS, rel=1e-3)
    assert speeds(poses, plant.control_period)[-1] == pytest.approx(0.2 * radius / WHEEL_RADIUS, rel=2e-3)


def test_unequal_radii_curve_a_straight_command_and_the_estimate_drifts():
    left, right = WHEEL_RADIUS, 0.0352
    plant = make_plant(a_case({"latency": 0, "wheel_radius": {"right": right}, "gyro_noise": 0, "gyro_bias": 0}), "mujoco-field")
    n = 250  # 5 s at 0.2 m/s
    poses = drive(plant, [(0.2, 0.0)] * n)
    expected_rate = 0.2 * (right - left) / WHEEL_RADIUS / WHEEL_SEPARATION  # the right rim runs faster
    assert turn_rates(poses, plant.control_period)[50:].mean() == pytest.approx(expected_rate, rel=0.02)
    estimate = plant.measure()
    # The gyro follows the turn; the encoders, at the nominal radius, count the distance short.
    assert estimate[2] == pytest.approx(poses[-1, 2], abs=0.002)
    travelled = math.dist(poses[-1, :2], poses[0, :2])
    assert math.dist(estimate[:2], poses[0, :2]) == pytest.approx(travelled * 2 * WHEEL_RADIUS / (left + right), rel=2e-3)


def test_the_radius_moves_the_axle_not_the_base():
    model = km.build_model(km.ModelOptions(wheel_radius=(0.03, 0.04)))
    assert model.geom("wheel_left_collision").size[0] == 0.03
    assert model.body("wheel_right").pos[2] == pytest.approx(km.WHEEL_AXLE_Z + 0.005)
    nominal, changed = make_plant(a_case(), "mujoco-field"), make_plant(a_case({"wheel_radius": {"left": 0.03}}), "mujoco-field")
    assert changed._settled[2] == pytest.approx(nominal._settled[2], abs=1e-4)  # the base rests at its height


@pytest.mark.parametrize("level", ["mujoco", "mujoco-field"])
def test_the_reach_bound_grows_with_the_rolling_radius(level):
    """Wheels of 0.05 m at their speed limit drive the base at 0.7 x 0.05 / 0.035 = 1.0 m/s,
    beyond MAX_SPEED: top_speed scales with the largest radius and still bounds the run."""
    radius = WHEEL_RADIUS_RANGE[1]
    plant_keys = {"latency": 0, "wheel_radius": {"left": radius, "right": radius}}
    case = a_case(plant_keys, level=level, controller={**BASE["controller"], "speed": 1.0})
    plant = make_plant(case, level)
    peak = speeds(drive(plant, [(1.0, 0.0)] * (2 * round(1 / plant.control_period))), plant.control_period).max()
    assert peak > MAX_SPEED * 1.3
    assert peak == pytest.approx(MAX_SPEED * radius / WHEEL_RADIUS, rel=0.01)
    assert peak <= top_speed(level, 1.0, case.controller.omega_max, radius)
    nominal = a_case(level=level, controller={**BASE["controller"], "speed": 1.0})
    ratio = bound_ceiling(case, level, "max_path_distance")[0] / bound_ceiling(nominal, level, "max_path_distance")[0]
    assert ratio == pytest.approx(radius / WHEEL_RADIUS)


# --- the gyro: kobuki_documentation doc/anatomy.rst -------------------------------------------------


def _spin(rate_deg, revolutions=1.0, **plant):
    """(heading error per revolution, deg, the true rate, deg/s): the estimate's heading change minus
    the true one over `revolutions` turns in place at `rate_deg`, without noise or bias."""
    case = a_case({"latency": 0, "gyro_noise": 0, "gyro_bias": 0, **plant}, duration=100)
    p = make_plant(case, "mujoco-field")
    start = p.reset()
    rate = math.radians(rate_deg)
    spin_up = 10  # 0.2 s to reach the rate: outside the measurement
    for _ in range(spin_up):
        p.step(0.0, rate)
    before_true, before_estimate = p._pose[2], p.measure()[2]
    n = round(revolutions * math.tau / abs(rate) / p.control_period)
    for _ in range(n):
        true = p.step(0.0, rate)
    turned = true[2] - before_true
    error = (p.measure()[2] - before_estimate) - turned
    assert start[2] == 0.0
    return math.degrees(error) / (abs(turned) / math.tau), math.degrees(turned / (n * p.control_period))


@pytest.mark.parametrize("rate", [-120, -50, -20, 20, 50, 90, 120])
def test_in_place_rotation_error_is_the_published_curve(rate):
    """The in-place rotation test's graph, point by point: within 0.05 deg/rev of the value read
    off it (+-0.03) at the rate the robot turns (the base's whole mm/s make 20 deg/s 19.93)."""
    error, true_rate = _spin(rate)
    published = np.interp(true_rate, *zip(*km.GYRO_ERROR_PER_REV))
    assert error == pytest.approx(published, abs=0.05)
    assert abs(_spin(rate, gyro_scale_error=0.0)[0]) < 0.02  # the heading's 0.01 deg steps only


#: The square path test: 0.1 m/s on the sides, 30 deg/s at the corners, to the right (the
#: published plot: a 1.8 m square from the origin along +x, then down); the heading error when
#: the robot reaches the corner diagonally opposite the start after 0.5, 1.5 and 2.5 laps.
SQUARE_ERRORS = {0.5: 0.47, 1.5: 1.99, 2.5: 3.18}


def test_square_test_heading_error():
    """The model reproduces the table within 0.2 deg. What it can claim: the in-place graph gives
    1.47 +- 0.03 deg/rev at -30 deg/s, so 0.37 / 1.84 / 3.31 deg after the 1 / 5 / 9 corners
    (+-0.01 / 0.04 / 0.07); the published run also holds that robot's own drift and noise, which
    the test sets to 0: the table's 0.10-0.15 deg from the prediction is 0.04 deg/min over the
    3.5 min run, within what a calibrated gyro drifts ("a couple of degrees a minute at worst",
    yujinrobot/kobuki issue #371). A closer match would be a fit to one run."""
    case = a_case({"gyro_noise": 0, "gyro_bias": 0}, duration=300, controller={**BASE["controller"], "speed": 0.1})
    plant = make_plant(case, "mujoco-field")
    plant.reset()
    h = plant.control_period
    side, speed, rate = 1.8, 0.1, -math.radians(30.0)
    leg, corner = round(side / speed / h), round(math.pi / 2 / abs(rate) / h)
    errors = {}
    for k in range(10):  # sides 1 .. 10; the diagonal corner after sides 2, 6, 10
        for _ in range(leg):
            true = plant.step(speed, 0.0)
        if k % 4 == 1:
            errors[(k + 1) / 4] = math.degrees(plant.measure()[2] - true[2])
        for _ in range(corner):
            plant.step(0.0, rate)
    for laps, published in SQUARE_ERRORS.items():
        assert errors[laps] == pytest.approx(published, abs=0.2), (laps, errors)


def test_heading_is_reported_in_hundredths_of_a_degree():
    case = a_case({"latency": 0}, initial_state={"x": 0, "y": 0, "heading": 0.3})
    plant = make_plant(case, "mujoco-field")
    plant.reset()
    for _ in range(37):
        plant.step(0.1, 0.7)
        steps = math.degrees(plant.measure()[2] - 0.3) / 0.01
        assert steps == pytest.approx(round(steps), abs=1e-6)


def test_gyro_scale_error_sign_and_size():
    assert km.gyro_scale_error(math.radians(20)) == pytest.approx(-2.29 / 360)  # under-reports to the left
    assert km.gyro_scale_error(math.radians(-20)) == pytest.approx(-1.79 / 360)  # ... and to the right
    assert km.gyro_scale_error(math.radians(180)) == km.gyro_scale_error(math.radians(150))  # held beyond the graph
    error, _ = _spin(50, gyro_scale_error=-1.0)
    assert error == pytest.approx(1.13, abs=0.05)  # -1: the opposite sign


# --- validation: the new plant keys ------------------------------------------------------------------

BAD_PLANT = {
    "unknown preset": ({"smoother": "smooth"}, "plant.smoother", "expected one of: none, kobuki_core, turtlebot, or a mapping"),
    "smoother a number": ({"smoother": 5}, "plant.smoother", "or a mapping"),
    "smoother unknown key": (
        {"smoother": {"acel": 1, "decel": 1, "angular_accel": 1, "angular_decel": 1}},
        "plant.smoother.acel",
        "did you mean 'accel'",
    ),
    "smoother missing limit": (
        {"smoother": {"accel": 1, "decel": 1, "angular_accel": 1}},
        "plant.smoother.angular_decel",
        "required",
    ),
    "smoother zero limit": (
        {"smoother": {"accel": 0, "decel": 1, "angular_accel": 1, "angular_decel": 1}},
        "plant.smoother.accel",
        "> 0",
    ),
    "smoother unknown form": (
        {"smoother": {"form": "ros2", "accel": 1, "decel": 1, "angular_accel": 1, "angular_decel": 1}},
        "plant.smoother.form",
        "kobuki_core, turtlebot",
    ),
    "smoother limit a word": (
        {"smoother": {"accel": "fast", "decel": 1, "angular_accel": 1, "angular_decel": 1}},
        "plant.smoother.accel",
        "number",
    ),
    "negative lag": ({"wheel_lag": -0.1}, "plant.wheel_lag", ">= 0"),
    "long lag": ({"wheel_lag": 2}, "plant.wheel_lag", "<= 1"),
    "lag a word": ({"wheel_lag": "slow"}, "plant.wheel_lag", "number"),
    "radius a number": ({"wheel_radius": 0.035}, "plant.wheel_radius", "object"),
    "radius too small": ({"wheel_radius": {"left": 0.01}}, "plant.wheel_radius.left", ">= 0.02"),
    "radius too large": ({"wheel_radius": {"right": 0.2}}, "plant.wheel_radius.right", "<= 0.05"),
    "radius unknown wheel": ({"wheel_radius": {"centre": 0.035}}, "plant.wheel_radius.centre", "unknown key"),
    "scale error too large": ({"gyro_scale_error": 11}, "plant.gyro_scale_error", "<= 10"),
    "negative bias": ({"gyro_bias": -0.001}, "plant.gyro_bias", ">= 0"),
    "noise a bool": ({"gyro_noise": True}, "plant.gyro_noise", "number"),
    "latency too long": ({"latency": 11}, "plant.latency", "<= 10"),
}


@pytest.mark.parametrize("label", sorted(BAD_PLANT))
def test_bad_plant_key_exits_2_naming_file_and_field(tmp_path, capsys, label):
    plant, field, words = BAD_PLANT[label]
    data = {**BASE, "fidelity": ["mujoco", "mujoco-field"], "plant": plant, "expect": {"goal_reached": True}}
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    code = main(["run", str(f)])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    assert str(f) in lines[0] and f"{field}:" in lines[0] and words in lines[0], lines[0]


@pytest.mark.parametrize("label", sorted(BAD_PLANT))
def test_bad_plant_key_in_code_is_a_case_error_naming_the_field(label):
    plant, field, _ = BAD_PLANT[label]
    with pytest.raises(CaseError) as info:
        level_params("mujoco-field", plant, "code.yaml")
    assert str(info.value).startswith(f"code.yaml: {field}: ")


def test_unknown_preset_says_the_same_in_a_file_and_in_code():
    expected = (
        "c.yaml: plant.smoother: unknown preset 'x'; expected one of: none, kobuki_core, turtlebot, "
        "or a mapping {accel, decel, angular_accel, angular_decel[, form, speed_limit, angular_speed_limit]}"
    )
    with pytest.raises(CaseError) as in_code:
        level_params("mujoco", {"smoother": "x"}, "c.yaml")
    with pytest.raises(CaseError) as in_file:
        parse_case({**BASE, "fidelity": ["mujoco"], "plant": {"smoother": "x"}}, "c.yaml")
    assert str(in_code.value) == str(in_file.value) == expected


def test_schema_bounds_are_the_code_bounds():
    schema = load_schema()
    plant = schema["properties"]["plant"]["properties"]
    assert plant["latency"]["maximum"] == MAX_LATENCY
    assert plant["wheel_lag"]["maximum"] == MAX_WHEEL_LAG
    for side in ("left", "right"):
        radius = plant["wheel_radius"]["properties"][side]
        assert (radius["minimum"], radius["maximum"]) == WHEEL_RADIUS_RANGE
    assert plant["gyro_scale_error"]["maximum"] == mp.MAX_GYRO_SCALE_ERROR == -plant["gyro_scale_error"]["minimum"]
    assert plant["gyro_bias"]["maximum"] == plant["gyro_noise"]["maximum"] == mp.MAX_GYRO_SIGMA
    smoother = schema["definitions"]["smoother"]
    assert plant["smoother"] == {"$ref": "#/definitions/smoother"}
    presets = [form["const"] for form in smoother["anyOf"] if "const" in form]
    assert presets == ["none", *km.SMOOTHERS]
    mapping = next(form for form in smoother["anyOf"] if "properties" in form)
    assert set(mapping["properties"]) == set(mp._SMOOTHER_KEYS)
    assert mapping["properties"]["form"]["enum"] == list(km.SMOOTHER_FORMS)
    assert mapping["required"] == list(mp._SMOOTHER_LIMITS)
    for key in mp._SMOOTHER_LIMITS:
        assert mapping["properties"][key]["maximum"] == mp.MAX_SMOOTHER_LIMIT
    for key in mp._SMOOTHER_SPEEDS:
        assert mapping["properties"][key]["maximum"] == mp.MAX_SMOOTHER_SPEED


@pytest.mark.parametrize("level", ["mujoco-ideal", "mujoco", "mujoco-field"])
def test_the_nominal_command_path_is_the_default_to_the_bit(level):
    """smoother none, no lag and the nominal radii, said out loud, change nothing: the same model, the same run."""
    nominal = {"smoother": "none", "wheel_lag": 0, "wheel_radius": {"left": WHEEL_RADIUS, "right": WHEEL_RADIUS}}
    runs = [run_case(a_case(plant, level=level, duration=3), level).trajectory for plant in ({}, nominal)]
    for name in ("x", "y", "theta"):
        np.testing.assert_array_equal(getattr(runs[0], name), getattr(runs[1], name))
