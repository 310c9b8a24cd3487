"""The Kobuki's MJCF model, its fidelity variants, and the base's own arithmetic.

`mjcf/kobuki.xml` is the robot as it is (the `mujoco` level). Every variant is made here
by editing that model in code through `mujoco.MjSpec`, never by copying the file:

- `mujoco-ideal`: stiff wheel servos without torque or speed limits, the Gazebo model's
  friction (wheels mu = 10, casters frictionless);
- `mujoco`, `mujoco-field`: the file unchanged;
- per case: the wheel-floor friction and a payload on the top plate.

The rest of this module is pure arithmetic of the Kobuki's base, the same for every level
that uses it: differential-drive inverse kinematics, the (speed, radius) command that
kobuki_core's `DiffDrive::velocityCommands` sends and its saturation, the encoders.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from harness.cases.levels import MAX_SPEED, WHEEL_SEPARATION
from harness.paths import data_path
from harness.plants.mujoco_lib import import_mujoco

mujoco = import_mujoco()

#: The model file, at the repository's top level.
KOBUKI_XML = data_path("mjcf") / "kobuki.xml"

# Published parameters (../shared/notes/kobuki.md has the sources).
WHEEL_RADIUS = 0.035  # m, kobuki_core diff_drive.cpp
MAX_OMEGA = math.pi  # rad/s, 180 deg/s, Kobuki specification
TICKS_PER_WHEEL_REV = 52 * 6545 / 132  # 2578.33: 52 per motor revolution, 49.583:1 gearbox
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
#: mujoco-ideal's wheel-floor friction: the Gazebo model's mu = 10 (kobuki_gazebo.urdf.xacro).
IDEAL_WHEEL_FRICTION = 10.0


@dataclass(frozen=True, slots=True)
class ModelOptions:
    """What a level and a case change in the model file."""

    ideal: bool = False
    friction: float | None = None  # wheel-floor sliding friction; None: the level's own
    payload: float = 0.0  # kg on the top plate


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
