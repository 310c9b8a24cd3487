"""The Kobuki's MJCF model, its fidelity variants, and the base's own arithmetic.

`mjcf/kobuki.xml` is the robot as it is (the `mujoco` level). Every variant is made here
by editing that model in code through `mujoco.MjSpec`, never by copying the file:

- `mujoco-ideal`: stiff wheel servos without torque or speed limits, a grip the wheels never
  slip on (mu = 10), casters frictionless (the Gazebo model's);
- `mujoco`, `mujoco-field`: the file unchanged;
- per case: the wheel-floor friction, a payload on the top plate, each wheel's rolling
  radius, and a first-order lag of the wheel servos' set speed.

The rest of this module is pure arithmetic of the Kobuki's base and its software, the same
for every level that uses it: differential-drive inverse kinematics, the (speed, radius)
command that kobuki_core's `DiffDrive::velocityCommands` sends and its saturation, the
encoders, the acceleration limiters of kobuki_core and of the TurtleBot (`Smoother`), and
the gyro's published rate-dependent scale error. These functions are the definitions: the
control loop runs the same arithmetic in C (fmu/src/kobuki_field.c, through
harness.plants.kobuki_field), held equal to them by tests/test_kobuki_field.py.
docs/field-model.md lists every number with its source.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from pathlib import Path

from harness.cases.levels import MAX_SPEED, WHEEL_RADIUS, WHEEL_SEPARATION
from harness.paths import data_path
from harness.plants.mujoco_lib import import_mujoco

mujoco = import_mujoco()

#: The model file, at the repository's top level.
KOBUKI_XML = data_path("mjcf") / "kobuki.xml"

# Published parameters. WHEEL_RADIUS (0.035 m) and WHEEL_SEPARATION (0.230 m) are
# kobuki-base/kobuki_core src/driver/diff_drive.cpp's, MAX_SPEED (0.70 m/s) the Kobuki
# specification's: harness.cases.levels holds them for the loader.
MAX_OMEGA = math.pi  # rad/s, 180 deg/s, Kobuki specification
# 52 ticks per motor revolution, a 6545/132 = 49.583:1 gearbox: 2578.33 ticks per wheel
# revolution (kobuki-base/kobuki_documentation doc/conversions.rst).
TICKS_PER_WHEEL_REV = 52 * 6545 / 132
TICK_TO_RAD = 2.0 * math.pi / TICKS_PER_WHEEL_REV  # 0.002436917, as in diff_drive.cpp
SHRT_MAX = 32767  # the base's command fields are 16-bit signed (mm/s and mm)
SHRT_MIN = -32768
_HALF_BIAS = WHEEL_SEPARATION / 2.0
_HALF_BIAS_MM = 1000.0 * WHEEL_SEPARATION / 2.0

# Names: the interface between this code and the model file.
BASE_BODY = "base"
BASE_JOINT = "base_free"
WHEEL_JOINTS = ("wheel_left_joint", "wheel_right_joint")
WHEEL_MOTORS = ("wheel_left_motor", "wheel_right_motor")
WHEEL_GEOMS = ("wheel_left_collision", "wheel_right_collision")
CASTER_GEOMS = ("caster_front", "caster_back")
IMU_SITE = "imu"

#: mujoco-ideal's wheel servo gain, N m s/rad: with the 3.5e-3 kg m^2 one wheel drives, a
#: time constant of 1.8 ms. Stiffer makes no difference to the path but, with MuJoCo's soft
#: contacts, lets a wheel that spins up against its friction limit launch the robot.
IDEAL_KV = 2.0
#: mujoco-ideal's wheel-floor friction: a grip its wheels never slip on (a choice). The Gazebo
#: model had mu = 10 until June 2013 and has mu = 1.0 since (yujinrobot/kobuki
#: kobuki_description/urdf/kobuki_gazebo.urdf.xacro); 1.0 is the other levels' (mjcf/kobuki.xml).
IDEAL_WHEEL_FRICTION = 10.0
#: The MJCF's wheel axle height above base_link, m (kobuki.urdf.xacro's z = 0.025).
WHEEL_AXLE_Z = 0.025


@dataclass(frozen=True, slots=True)
class ModelOptions:
    """What a level and a case change in the model file."""

    ideal: bool = False
    friction: float | None = None  # wheel-floor sliding friction; None: the level's own
    payload: float = 0.0  # kg on the top plate
    #: (left, right) rolling radius, m; None: the file's, the nominal WHEEL_RADIUS.
    wheel_radius: tuple[float, float] | None = None
    #: Time constant, s, of a first-order lag between the commanded and the servo-set wheel speed; 0: none.
    wheel_lag: float = 0.0


def load_spec(path: str | Path = KOBUKI_XML) -> mujoco.MjSpec:
    return mujoco.MjSpec.from_file(str(path))


def edit_spec(spec: mujoco.MjSpec, options: ModelOptions) -> mujoco.MjSpec:
    """Apply `options` to `spec` in place and return it."""
    if options.ideal:
        for name in WHEEL_MOTORS:
            act = spec.actuator(name)
            act.set_to_velocity(kv=IDEAL_KV)
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
        for name in WHEEL_GEOMS:
            spec.geom(name).friction[0] = IDEAL_WHEEL_FRICTION
        for name in CASTER_GEOMS:
            spec.geom(name).condim = 1  # frictionless, as in the Gazebo model
    if options.friction is not None:
        for name in WHEEL_GEOMS:
            spec.geom(name).friction[0] = options.friction
    if options.payload > 0.0:
        # A box of the payload's mass on the top plate (0.1176 + 0.003 m above base_link),
        # 0.2 x 0.2 x 0.05 m, centred on the axle: what a TurtleBot's deck would carry.
        body = spec.body(BASE_BODY).add_body(name="payload", pos=[0.0, 0.0, 0.1206 + 0.025])
        body.add_geom(
            name="payload_box",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.1, 0.1, 0.025],
            mass=options.payload,
            rgba=[0.55, 0.42, 0.25, 1.0],
            group=1,
        )
    if options.wheel_radius is not None:
        for side, radius in zip(("left", "right"), options.wheel_radius):
            # The contact sphere is the rolling radius. The axle moves with it so that the base
            # stays at its height and level (a choice: the real wheels are sprung, and the
            # casters keep their 0.5 mm clearance), and only the distance per turn changes.
            spec.geom(f"wheel_{side}_collision").size[0] = radius
            spec.geom(f"wheel_{side}_tyre_visual").size[0] = radius
            spec.body(f"wheel_{side}").pos[2] = WHEEL_AXLE_Z + (radius - WHEEL_RADIUS)
    if options.wheel_lag > 0.0:
        for name in WHEEL_MOTORS:
            # The servo drives toward a state that follows the command as a first-order lag,
            # integrated exactly (MuJoCo's filterexact), the force from the state after this step.
            act = spec.actuator(name)
            act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
            act.dynprm[0] = options.wheel_lag
            act.actearly = True
    return spec


def build_model(options: ModelOptions = ModelOptions(), path: str | Path = KOBUKI_XML) -> mujoco.MjModel:
    """The compiled Kobuki with `options` applied."""
    return edit_spec(load_spec(path), options).compile()


# --- The base's arithmetic -------------------------------------------------------------


def wheel_speeds(v: float, omega: float) -> tuple[float, float]:
    """Differential-drive inverse kinematics: (left, right) wheel speeds in rad/s."""
    half = 0.5 * WHEEL_SEPARATION * omega
    return (v - half) / WHEEL_RADIUS, (v + half) / WHEEL_RADIUS


def body_velocity(left: float, right: float) -> tuple[float, float]:
    """Forward kinematics: (v, omega) from (left, right) wheel speeds in rad/s."""
    vl = left * WHEEL_RADIUS
    vr = right * WHEEL_RADIUS
    return 0.5 * (vl + vr), (vr - vl) / WHEEL_SEPARATION


def _bound(value: float) -> int:
    # DiffDrive::bound: clamp to a short, then static_cast (truncation toward zero).
    if value > SHRT_MAX:
        return SHRT_MAX
    if value < SHRT_MIN:
        return SHRT_MIN
    return int(value)


def base_command(v: float, omega: float) -> tuple[int, int]:
    """(speed mm/s, radius mm) that kobuki_core's DiffDrive::velocityCommands sends for (v, omega).

    radius 0 is a straight run, radius 1 a pure rotation; otherwise `speed` is the speed of
    the outer wheel, so that (speed, radius) fixes both wheels.
    """
    epsilon = 0.0001
    bias_mm = 1000.0 * WHEEL_SEPARATION
    if abs(omega) < epsilon:
        return _bound(1000.0 * v), 0
    radius = v * 1000.0 / omega
    if abs(v) < epsilon or abs(radius) <= 1.0:
        return _bound(bias_mm * omega / 2.0), 1
    if radius > 0.0:
        speed = (radius + bias_mm / 2.0) * omega
    else:
        speed = (radius - bias_mm / 2.0) * omega
    return _bound(speed), _bound(radius)


def base_wheel_speeds(speed: float, radius: float) -> tuple[float, float]:
    """(left, right) wheel speeds in m/s that a (speed mm/s, radius mm) command asks for."""
    s = speed / 1000.0
    if radius == 0:
        return s, s
    if radius == 1:
        return -s, s
    r = radius / 1000.0
    half = WHEEL_SEPARATION / 2.0
    omega = s / (r + half) if r > 0.0 else s / (r - half)
    return omega * (r - half), omega * (r + half)


def saturated_wheel_speeds(v: float, omega: float) -> tuple[float, float]:
    """(left, right) wheel speeds in rad/s that the Kobuki drives for the command (v, omega).

    The command becomes the base's (speed, radius) (`base_command`: quantised to mm/s and mm,
    16-bit), then is scaled at constant turning radius until no wheel exceeds MAX_SPEED and
    |omega| stays within MAX_OMEGA. How the firmware limits a command is not published;
    keeping the radius is what the (speed, radius) interface implies: the base can only
    change the speed along the arc. Written out (not composed of the functions above) because
    it runs once per control step.
    """
    # base_command, inlined.
    if -0.0001 < omega < 0.0001:
        speed = _bound(1000.0 * v)
        vl = vr = speed * 0.001
    else:
        radius = v * 1000.0 / omega
        if -0.0001 < v < 0.0001 or -1.0 <= radius <= 1.0:
            speed = _bound(_HALF_BIAS_MM * omega) * 0.001
            vl, vr = -speed, speed
        else:
            r_mm = _bound(radius)
            if radius > 0.0:
                speed = _bound((radius + _HALF_BIAS_MM) * omega)
            else:
                speed = _bound((radius - _HALF_BIAS_MM) * omega)
            # base_wheel_speeds, inlined (radius is neither 0 nor 1 here).
            r = r_mm * 0.001
            w = speed * 0.001 / (r + _HALF_BIAS) if r > 0.0 else speed * 0.001 / (r - _HALF_BIAS)
            vl = w * (r - _HALF_BIAS)
            vr = w * (r + _HALF_BIAS)
    fastest = vl if vl > -vl else -vl
    if vr > fastest or -vr > fastest:
        fastest = vr if vr > -vr else -vr
    scale = MAX_SPEED / fastest if fastest > MAX_SPEED else 1.0
    w = (vr - vl) * scale / WHEEL_SEPARATION
    if w > MAX_OMEGA or w < -MAX_OMEGA:
        scale *= MAX_OMEGA / (w if w > 0.0 else -w)
    scale /= WHEEL_RADIUS
    return vl * scale, vr * scale


def saturate(v: float, omega: float) -> tuple[float, float]:
    """(v, omega) as the Kobuki executes the command (v, omega): see saturated_wheel_speeds."""
    return body_velocity(*saturated_wheel_speeds(v, omega))


def encoder_ticks(wheel_angle: float) -> int:
    """The encoder count of a wheel turned by `wheel_angle` rad from zero (a counter: floor)."""
    return math.floor(wheel_angle / TICK_TO_RAD)


# --- Acceleration limiters on the (v, omega) command ---------------------------------------


@dataclass(frozen=True, slots=True)
class Smoother:
    """An acceleration limiter on the (v, omega) command, applied once per control period.

    Limits in m/s^2 (v) and rad/s^2 (omega). `form` says how they act, after the software
    each preset comes from:

    - `kobuki_core` (kobuki-base/kobuki_core include/kobuki_core/modules/acceleration_limiter.hpp,
      `AccelerationLimiter::limit`): v and omega each on its own; `accel` bounds an increase of
      the command and `decel` a decrease, whatever its sign;
    - `turtlebot` (yujinrobot/yujin_ocs yocs_velocity_smoother, `VelocitySmoother::spin`, as
      turtlebot/turtlebot turtlebot_bringup/param/defaults/smoother.yaml configures it): the
      target first clipped to +-speed_limit, +-angular_speed_limit; `accel` while the target
      and the change have the same sign (speeding up), `decel` otherwise; when a change exceeds
      its limit both are scaled by one factor, so that the command moves along the line to the
      target (the smoother's "overconstrain" step, written as the factor it amounts to).
    """

    form: str
    accel: float
    decel: float
    angular_accel: float
    angular_decel: float
    speed_limit: float = math.inf
    angular_speed_limit: float = math.inf


SMOOTHER_FORMS = ("kobuki_core", "turtlebot")
#: Presets by name. kobuki_core's defaults: 0.5 m/s^2 and 3.5 rad/s^2 up, x1.2 down
#: (acceleration_limiter.hpp, `init`; kobuki_node ships it disabled). The TurtleBot 2's:
#: accel_lim_v 1.0 m/s^2 ("maximum is actually 2.0, but we push it down to be smooth"),
#: accel_lim_w 2.0 rad/s^2, decel_factor 1.5, speed_lim_v 0.8 m/s, speed_lim_w 5.4 rad/s
#: (smoother.yaml). Its `frequency: 20.0` is not modelled: the limiter acts once per control period.
SMOOTHERS = {
    "kobuki_core": Smoother("kobuki_core", 0.5, 0.5 * 1.2, 3.5, 3.5 * 1.2),
    "turtlebot": Smoother("turtlebot", 1.0, 1.0 * 1.5, 2.0, 2.0 * 1.5, 0.8, 5.4),
}


def smooth(s: Smoother, last_v: float, last_omega: float, v: float, omega: float, h: float) -> tuple[float, float]:
    """The command (v, omega) after the limiter `s`, which sent (last_v, last_omega) h seconds ago."""
    if s.form == "kobuki_core":
        # AccelerationLimiter::limit: the acceleration asked, then the command at the limit.
        linear = (v - last_v) / h
        if linear > s.accel:
            v = last_v + s.accel * h
        elif linear < -s.decel:
            v = last_v - s.decel * h
        angular = (omega - last_omega) / h
        if angular > s.angular_accel:
            omega = last_omega + s.angular_accel * h
        elif angular < -s.angular_decel:
            omega = last_omega - s.angular_decel * h
        return v, omega
    v = min(max(v, -s.speed_limit), s.speed_limit)
    omega = min(max(omega, -s.angular_speed_limit), s.angular_speed_limit)
    dv = v - last_v
    dw = omega - last_omega
    max_dv = (s.accel if dv * v > 0.0 else s.decel) * h
    max_dw = (s.angular_accel if dw * omega > 0.0 else s.angular_decel) * h
    scale = 1.0
    if abs(dv) > max_dv:
        scale = max_dv / abs(dv)
    if abs(dw) > max_dw:
        scale = min(scale, max_dw / abs(dw))
    if scale == 1.0:
        return v, omega
    return last_v + dv * scale, last_omega + dw * scale


# --- The gyro --------------------------------------------------------------------------------

#: The gyro's heading error per revolution, deg, against the rate it turns at, deg/s: the
#: Kobuki documentation's in-place rotation test (kobuki-base/kobuki_documentation
#: doc/anatomy.rst, "Gyro / Performance", the graph images/anatomy/gyro_in_place_rotation.jpg),
#: its 60 points read off the published image to +-0.03 deg/rev. Positive rates turn the robot
#: left. The graph's sign convention is not stated; read as the gyro's heading minus the true one
#: (a choice), it says the gyro under-reports its turn in both directions, most (2.3 deg/rev)
#: at 20 deg/s to the left, by 1 deg/rev near 50 deg/s, within 0.25 deg/rev from 90 deg/s to
#: the graph's end at 150 deg/s (the yaw axis is "factory calibrated within the range of
#: +-20 deg/s to +-100 deg/s"). The points at 5 and 10 deg/s take 36-72 s a revolution, so
#: they also hold the test's drift. Between points the model interpolates linearly, beyond
#: +-150 deg/s (the Kobuki turns at up to 180) it holds the end value: both choices.
GYRO_ERROR_PER_REV = (
    (-150, -0.24), (-145, -0.09), (-140, -0.02), (-135, 0.02), (-130, 0.13), (-125, 0.21),
    (-120, 0.19), (-115, 0.18), (-110, 0.14), (-105, 0.22), (-100, 0.02), (-95, -0.04),
    (-90, 0.01), (-85, 0.21), (-80, 0.38), (-75, 0.47), (-70, 0.61), (-65, 0.66),
    (-60, 0.82), (-55, 0.92), (-50, 1.00), (-45, 0.89), (-40, 0.91), (-35, 1.05),
    (-30, 1.47), (-25, 1.65), (-20, 1.79), (-15, 1.59), (-10, 0.98), (-5, -0.95),
    (5, -1.47), (10, -1.32), (15, -1.72), (20, -2.29), (25, -1.99), (30, -1.96),
    (35, -1.87), (40, -1.66), (45, -1.29), (50, -1.13), (55, -0.99), (60, -0.82),
    (65, -0.65), (70, -0.60), (75, -0.56), (80, -0.34), (85, -0.21), (90, -0.02),
    (95, -0.01), (100, 0.02), (105, 0.05), (110, 0.02), (115, 0.03), (120, 0.02),
    (125, 0.05), (130, 0.08), (135, 0.04), (140, 0.11), (145, 0.03), (150, 0.07),
)  # fmt: skip
_GYRO_RATES = tuple(math.radians(rate) for rate, _ in GYRO_ERROR_PER_REV)
# Relative: a revolution turns 360 deg to the left (positive rates) or to the right.
_GYRO_ERRORS = tuple(error / math.copysign(360.0, rate) for rate, error in GYRO_ERROR_PER_REV)
#: The heading's resolution, rad: the base reports it in hundredths of a degree (kobuki-base/
#: kobuki_core src/driver/kobuki.cpp, `Kobuki::getHeading`: "raw data angles are in hundredths
#: of a degree"). The firmware is not public: rounding to the nearest step is a choice.
GYRO_HEADING_STEP = math.radians(0.01)


def gyro_scale_error(rate: float) -> float:
    """The gyro's relative scale error at the true turn rate `rate` (rad/s): it reports
    rate * (1 + this). Linear between GYRO_ERROR_PER_REV's points, their end values beyond."""
    i = bisect_right(_GYRO_RATES, rate)
    if i == 0:
        return _GYRO_ERRORS[0]
    if i == len(_GYRO_RATES):
        return _GYRO_ERRORS[-1]
    r0, r1 = _GYRO_RATES[i - 1], _GYRO_RATES[i]
    e0, e1 = _GYRO_ERRORS[i - 1], _GYRO_ERRORS[i]
    return e0 + (e1 - e0) * (rate - r0) / (r1 - r0)


def gyro_heading(angle: float) -> float:
    """The heading the base reports for the gyro's integrated `angle` (rad): in 0.01 deg steps."""
    return round(angle / GYRO_HEADING_STEP) * GYRO_HEADING_STEP
