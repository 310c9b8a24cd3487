"""The MuJoCo Kobuki as a plant, at three fidelity levels.

- `mujoco-ideal`: the MJCF Kobuki with stiff wheel-speed servos and no limits; the command
  reaches the wheels at once and the controller sees the true pose.
- `mujoco`: the Kobuki as it is: the base's (speed, radius) command and its saturation at
  constant turning radius, wheel torque and speed limits, wheel and caster friction.
- `mujoco-field`: as the paper's experiment ran it: the controller at 50 Hz, its commands
  arriving `latency` s late (the base's measured dead time), the pose estimated from the
  wheel encoders and a gyro with the published rate-dependent scale error, its heading in
  0.01 deg steps, noise and a bias.

On every MuJoCo level a case may add to the command path (`plant:`): an acceleration limiter
on (v, omega) (`smoother`), a first-order lag of the wheel servos (`wheel_lag`), and wheels
that roll on radii other than the nominal one the base computes with (`wheel_radius`).
docs/field-model.md has each quantity's published value and source.

The loop is the same for all three and runs in C, one call per control period
(`harness.plants.kobuki_field`, the code the Kobuki FMU runs too): the command (limited, if a
smoother is set) becomes wheel speeds (inverse kinematics, saturated except at mujoco-ideal),
waits out the latency in whole physics steps, and the physics steps of the period follow; then
the divergence checks, the unwrapped heading and, at mujoco-field, the odometry and the gyro.
Time is the count of physics steps times the step. This module checks a case's `plant:`
mapping and words a divergence.

A process keeps what runs of the same model share (`ModelCache`): the compiled model of each
option set and the robot's pose at rest on its wheels (0.5 s of physics at the first reset), so
that a robot's runs over its noise seeds, or a repeated run, compile and settle it once. Both
are what a fresh compile and settle give, bit for bit (the settling starts from mj_resetData).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

import harness.plants.kobuki_field as kf
import harness.plants.kobuki_model as km
from harness.cases.levels import (
    DEFAULT_LATENCY,
    DEFAULT_SEED,
    FIELD_PERIOD,
    MAX_LATENCY,
    MAX_WHEEL_LAG,
    MAX_WHEEL_RADIUS_DELTA,
    MUJOCO_LEVELS,
    WHEEL_RADIUS,
    WHEEL_RADIUS_RANGE,
    steps_in,
    wheel_radii,
)
from harness.cases.loader import Case
from harness.cases.uncertainty import POPULATION_KEYS
from harness.errors import CaseError, HarnessError, SimulationDiverged
from harness.plants.coast import COAST_CAP, REST_SPEED, REST_TURN, coast_to_rest  # noqa: F401 (the loop's own names)
from harness.plants.mujoco_lib import MUJOCO_WARNINGS, import_mujoco

mujoco = import_mujoco()

LEVELS = MUJOCO_LEVELS

#: Gyro rate noise, rad/s, one standard deviation per 50 Hz sample (a choice: 0.15 deg/s,
#: a MEMS gyro's 0.03 deg/s/sqrt(Hz) over the 25 Hz band; the Kobuki's is not published).
GYRO_NOISE = 0.0026
#: Gyro bias, rad/s, one standard deviation, drawn once per run (a choice: about 1 deg/min
#: of drift left after the factory calibration; "a couple of degrees a minute at worst",
#: yujinrobot/kobuki issue #371).
GYRO_BIAS = 0.0003
#: The largest gyro noise and bias a case may give, rad/s (the schema's maxima).
MAX_GYRO_SIGMA = 1.0
#: `plant.gyro_scale_error`: the published scale error times this, within +-this bound.
MAX_GYRO_SCALE_ERROR = 10.0
#: The largest limits of a smoother of the user's numbers: m/s^2 or rad/s^2, and m/s or rad/s (the schema's maxima).
MAX_SMOOTHER_LIMIT = 1000.0
MAX_SMOOTHER_SPEED = 100.0
#: The robot has flipped over when its up axis is more than this far from the vertical.
FLIP_TILT = math.radians(60.0)

_WARNING_NAMES = {
    int(value): name.removeprefix("mjWARN_") for name, value in mujoco.mjtWarning.__members__.items() if name != "mjNWARNING"
}


@dataclass(frozen=True, slots=True)
class LevelParams:
    """What a MuJoCo level models, after the case's `plant:` overrides."""

    level: str
    friction: float | None = None
    payload: float = 0.0
    latency: float = 0.0
    seed: int = DEFAULT_SEED
    #: The acceleration limiter on (v, omega); None: none.
    smoother: km.Smoother | None = None
    #: Time constant, s, of the wheel servos' set speed after the command; 0: none.
    wheel_lag: float = 0.0
    #: (left, right) rolling radius, m, of the physics; the base and the odometry compute with WHEEL_RADIUS.
    wheel_radius: tuple[float, float] = (WHEEL_RADIUS, WHEEL_RADIUS)
    #: mujoco-field's gyro: the published scale error times this, the bias's and the noise's sigma (rad/s).
    gyro_scale_error: float = 1.0
    gyro_bias: float = GYRO_BIAS
    gyro_noise: float = GYRO_NOISE

    @property
    def saturated(self) -> bool:
        return self.level != "mujoco-ideal"

    @property
    def field(self) -> bool:
        return self.level == "mujoco-field"

    def model_options(self) -> km.ModelOptions:
        """What this level and the case change in the model file."""
        radius = None if self.wheel_radius == (WHEEL_RADIUS, WHEEL_RADIUS) else self.wheel_radius
        return km.ModelOptions(
            ideal=self.level == "mujoco-ideal",
            friction=self.friction,
            payload=self.payload,
            wheel_radius=radius,
            wheel_lag=self.wheel_lag,
        )


#: `plant:` keys, each a number: (least, least allowed, largest), the least excluded when allowed is False.
_NUMBERS = {
    "latency": (0.0, True, MAX_LATENCY),
    "wheel_lag": (0.0, True, MAX_WHEEL_LAG),
    "gyro_scale_error": (-MAX_GYRO_SCALE_ERROR, True, MAX_GYRO_SCALE_ERROR),
    "gyro_bias": (0.0, True, MAX_GYRO_SIGMA),
    "gyro_noise": (0.0, True, MAX_GYRO_SIGMA),
}
#: `plant.wheel_radius_delta` (right minus left, m): both wheels within WHEEL_RADIUS_RANGE.
_DELTA = (-MAX_WHEEL_RADIUS_DELTA, True, MAX_WHEEL_RADIUS_DELTA)
_SMOOTHER_LIMITS = ("accel", "decel", "angular_accel", "angular_decel")
_SMOOTHER_SPEEDS = ("speed_limit", "angular_speed_limit")
_SMOOTHER_KEYS = ("form", *_SMOOTHER_LIMITS, *_SMOOTHER_SPEEDS)
_SMOOTHER_WANTED = (
    f"expected one of: none, {', '.join(km.SMOOTHERS)}, or a mapping {{{', '.join(_SMOOTHER_LIMITS)}"
    f"[, {', '.join(('form', *_SMOOTHER_SPEEDS))}]}}"
)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _number(source: str, field: str, value: Any, low: float, low_allowed: bool, high: float) -> float:
    """`value` as a float within [low, high] (low excluded unless `low_allowed`); CaseError naming `field` otherwise."""
    sign = ">=" if low_allowed else ">"
    if not _is_number(value) or value < low or (value == low and not low_allowed) or value > high:
        raise CaseError(source, field, f"must be a number {sign} {low:g} and <= {high:g}, got {value!r}")
    return float(value)


def _smoother(value: Any, source: str) -> km.Smoother | None:
    """`plant.smoother` (a preset's name or a mapping of limits) as a Smoother; None for `none`."""
    if isinstance(value, str):
        if value == "none":
            return None
        if value in km.SMOOTHERS:
            return km.SMOOTHERS[value]
        raise CaseError(source, "plant.smoother", f"unknown preset {value!r}; {_SMOOTHER_WANTED}")
    if not isinstance(value, Mapping):
        raise CaseError(source, "plant.smoother", f"got {value!r}; {_SMOOTHER_WANTED}")
    for key in value:
        if key not in _SMOOTHER_KEYS:
            raise CaseError(source, f"plant.smoother.{key}", f"unknown key; expected one of: {', '.join(_SMOOTHER_KEYS)}")
    for key in _SMOOTHER_LIMITS:
        if key not in value:
            raise CaseError(source, f"plant.smoother.{key}", "is required but missing")
    form = value.get("form", "kobuki_core")
    if form not in km.SMOOTHER_FORMS:
        raise CaseError(source, "plant.smoother.form", f"must be one of {', '.join(km.SMOOTHER_FORMS)}, got {form!r}")
    limits = {
        key: _number(source, f"plant.smoother.{key}", value[key], 0.0, False, MAX_SMOOTHER_LIMIT) for key in _SMOOTHER_LIMITS
    }
    speeds = {
        key: _number(source, f"plant.smoother.{key}", value[key], 0.0, False, MAX_SMOOTHER_SPEED)
        for key in _SMOOTHER_SPEEDS
        if key in value
    }
    return km.Smoother(form, **limits, **speeds)


def _wheel_radius(value: Any, source: str) -> tuple[float, float]:
    """`plant.wheel_radius` ({left, right}, either may be left out: the nominal one) as (left, right)."""
    if not isinstance(value, Mapping):
        raise CaseError(source, "plant.wheel_radius", f"must be a mapping {{left, right}} of radii in m, got {value!r}")
    for key in value:
        if key not in ("left", "right"):
            raise CaseError(source, f"plant.wheel_radius.{key}", "unknown key; expected one of: left, right")
    low, high = WHEEL_RADIUS_RANGE
    left, right = (
        _number(source, f"plant.wheel_radius.{side}", value.get(side, WHEEL_RADIUS), low, True, high)
        for side in ("left", "right")
    )
    return left, right


def level_params(level: str, overrides: Mapping[str, Any] | None = None, source: str = "<memory>") -> LevelParams:
    """The parameters of `level` with a case's `plant:` mapping applied.

    The schema validates the case file; this re-checks a mapping built in code (a campaign's
    axes, a population's draws), with the same bounds."""
    if level not in LEVELS:
        raise HarnessError(f"{level!r} is not a MuJoCo level; expected one of {', '.join(LEVELS)}")
    overrides = dict(overrides or {})
    # seeds and a population's keys (uncertain, samples, sample_seed): the run loop's, which runs each robot with its own mapping
    known = {"friction", "payload", "seed", "seeds", "smoother", "wheel_radius", "wheel_radius_delta", *POPULATION_KEYS}
    known.update(_NUMBERS)
    for key in overrides:
        if key not in known:
            raise CaseError(source, f"plant.{key}", f"unknown key; expected one of: {', '.join(sorted(known))}")
    friction = overrides.get("friction")
    if friction is not None and not (_is_number(friction) and friction > 0):
        raise CaseError(source, "plant.friction", f"must be a number > 0, got {friction!r}")
    payload = overrides.get("payload", 0.0)
    if not (_is_number(payload) and payload >= 0):
        raise CaseError(source, "plant.payload", f"must be a number >= 0, got {payload!r}")
    seed = overrides.get("seed", DEFAULT_SEED)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CaseError(source, "plant.seed", f"must be an integer >= 0, got {seed!r}")
    defaults = {
        "latency": DEFAULT_LATENCY,  # the base's measured dead time (levels.DEFAULT_LATENCY)
        "wheel_lag": 0.0,  # the wheel-speed step response is not published: the servo's own 7 ms alone
        "gyro_scale_error": 1.0,  # the published unit's curve (km.GYRO_ERROR_PER_REV)
        "gyro_bias": GYRO_BIAS,  # choices, see above
        "gyro_noise": GYRO_NOISE,
    }
    numbers = {
        key: _number(source, f"plant.{key}", overrides.get(key, defaults[key]), low, allowed, high)
        for key, (low, allowed, high) in _NUMBERS.items()
    }
    if "wheel_radius_delta" in overrides:
        if "wheel_radius" in overrides:
            raise CaseError(source, "plant.wheel_radius_delta", "not with plant.wheel_radius: give one of them")
        delta = _number(source, "plant.wheel_radius_delta", overrides["wheel_radius_delta"], *_DELTA)
        radius = wheel_radii({"wheel_radius_delta": delta})
    elif "wheel_radius" in overrides:
        radius = _wheel_radius(overrides["wheel_radius"], source)
    else:
        radius = (WHEEL_RADIUS, WHEEL_RADIUS)
    field = level == "mujoco-field"
    return LevelParams(
        level=level,
        friction=None if friction is None else float(friction),
        payload=float(payload),
        latency=numbers["latency"] if field else 0.0,  # timing is the field level's (levels.DEFAULT_LATENCY)
        seed=seed,
        smoother=_smoother(overrides.get("smoother", "none"), source),
        wheel_lag=numbers["wheel_lag"],
        wheel_radius=radius,
        gyro_scale_error=numbers["gyro_scale_error"],
        gyro_bias=numbers["gyro_bias"],
        gyro_noise=numbers["gyro_noise"],
    )


def heading_of(quat) -> float:
    """Yaw, rad in (-pi, pi], of a unit quaternion (w, x, y, z): the heading of the body's x axis."""
    w, x, y, z = quat
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class MujocoPlant:
    """The MJCF Kobuki driven one control period at a time (see the module's docstring); each
    period is one call of the field model in C (harness.plants.kobuki_field)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        initial: tuple[float, float, float],
        control_period: float,
        params: LevelParams,
        case_name: str = "<case>",
        source: str = "<memory>",
        rest: tuple[float, ...] | None = None,
    ) -> None:
        """`rest`: the base's qpos at rest on its wheels (`_settled`) of an earlier plant of this
        very model, in place of settling again at the first reset; None: settled there."""
        self.model = model
        self.data = mujoco.MjData(model)
        self.params = params
        self.level = params.level
        self.estimates_pose = params.field  # odometry and gyro; the other levels see the true pose
        self.case_name = case_name
        self.source = source
        self.initial = tuple(float(v) for v in initial)
        self.timestep = float(model.opt.timestep)
        field = "controller.period" if not params.field else None
        what = "control period" if not params.field else "mujoco-field's control period"
        self.nstep = steps_in(control_period, self.timestep, what, source, field)
        self.control_period = control_period
        self.latency_steps = (
            steps_in(params.latency, self.timestep, "latency", source, "plant.latency") if params.latency > 0 else 0
        )
        if params.seed > kf.MAX_SEED:
            raise CaseError(source, "plant.seed", f"must be an integer >= 0 and <= 2**64 - 1, got {params.seed!r}")
        self.base_body_id = int(model.body(km.BASE_BODY).id)
        self._warnings = self.data.warning.number  # a live view of mjData.warning[:].number
        self._lib = lib = kf.library()
        self._state = state = kf.KobukiFieldState()
        self._out = kf.KobukiFieldOutput()
        c_params = kf.field_params(
            params.level,
            control_period,
            params.latency,
            params.smoother,
            params.gyro_scale_error,
            params.gyro_bias,
            params.gyro_noise,
            params.seed,
        )
        message = ctypes.create_string_buffer(kf.DEFINES["KOBUKI_FIELD_MESSAGE_SIZE"])
        if lib.kobuki_field_init(state, c_params, model._address, message, len(message)) != kf.OK:
            raise CaseError(source, "plant", message.value.decode())
        self.latency_steps = state.latency_steps  # the C side's: latency acts at mujoco-field only
        # The call's arguments, bound once: a control period costs one foreign call.
        self._args = (ctypes.byref(state), ctypes.c_void_p(model._address), ctypes.c_void_p(self.data._address))
        self._period = lib.kobuki_field_period
        self._out_ref = ctypes.byref(self._out)
        if rest is not None:
            state.rest[:] = rest
            state.settled = 1
        self.reset()

    def reset(self) -> tuple[float, float, float]:
        MUJOCO_WARNINGS.clear()  # a diverged run quotes its own warning, not an earlier run's
        x0, y0, th0 = self.initial
        # The first reset settles the robot on its wheels (0.5 s from the origin), every one
        # places it at the initial pose with that attitude turned to th0.
        if self._lib.kobuki_field_reset(*self._args, x0, y0, th0) != kf.OK:
            raise SimulationDiverged(self.case_name, 0.0, "the robot does not come to rest on its wheels", self.source)
        self._pose = (x0, y0, th0)
        self._measured = self._pose
        return self._pose

    # --- the loop ----------------------------------------------------------------------

    @property
    def _settled(self) -> tuple[float, ...]:
        """The base's qpos (x, y, z, quaternion) at rest on its wheels, started at the origin."""
        return tuple(self._state.rest)

    @property
    def steps(self) -> int:
        """Physics steps since the reset."""
        return self._state.steps

    @property
    def time(self) -> float:
        """Simulated time, s: the number of physics steps times the step."""
        return self._state.steps * self.timestep

    def measure(self) -> tuple[float, float, float]:
        return self._measured

    def step(self, v: float, omega: float) -> tuple[float, float, float]:
        status = self._period(*self._args, v, omega, self._out_ref)
        out = self._out
        if status:
            self._diverged(status)
        self._pose = pose = (out.x, out.y, out.theta)
        self._measured = (out.x_measured, out.y_measured, out.theta_measured) if self.estimates_pose else pose
        return pose

    def coast(self, start: float) -> tuple[np.ndarray, bool]:
        """After the stop command at time `start`: the coast to rest (`coast_to_rest`)."""
        out = self._out
        return coast_to_rest(self.step, lambda: (out.v, out.omega), start, self.control_period, self.nstep, self.latency_steps)

    def _diverged(self, status: int) -> None:
        out = self._out
        if status == kf.FLIPPED:
            reason = f"the robot has flipped over (tilt above {math.degrees(FLIP_TILT):.0f} deg)"
        elif status in (kf.NOT_FINITE, kf.BEYOND):
            seen = "not finite" if status == kf.NOT_FINITE else "beyond +-1e9"
            reason = f"the pose is {seen} (x = {out.x:.3g} m, y = {out.y:.3g} m, heading = {out.theta:.3g} rad)"
        elif status == kf.WARNING:
            raised = [f"{_WARNING_NAMES.get(i, i)} x{n}" for i, n in enumerate(self._warnings.tolist()) if n]
            reason = "MuJoCo warning " + ", ".join(raised) if raised else "MuJoCo warning"
            if MUJOCO_WARNINGS:
                reason += f": {MUJOCO_WARNINGS[-1]}"
        else:
            reason = self._lib.kobuki_field_status_text(status).decode()
        raise SimulationDiverged(self.case_name, self.time, reason, self.source)

    def close(self) -> None:
        pass


class ModelCache:
    """Compiled models by (options, physics step) and their poses at rest, the last `size` of them.

    A model is shared by the plants made from it: nothing changes a compiled model after
    `make_plant` (the field model takes it `const`). A population's robots each have their own
    options; what is shared is a robot's runs (its seeds) and repeated runs."""

    def __init__(self, size: int = 32) -> None:
        self.size = size
        self._models: dict[tuple[km.ModelOptions, float | None], mujoco.MjModel] = {}
        self._rests: dict[tuple[km.ModelOptions, float | None], tuple[float, ...]] = {}

    def model(self, options: km.ModelOptions, physics_step: float | None) -> mujoco.MjModel:
        key = (options, physics_step)
        model = self._models.pop(key, None)
        if model is None:
            model = km.build_model(options)
            if physics_step is not None:
                model.opt.timestep = physics_step
        self._models[key] = model  # the newest last
        while len(self._models) > self.size:
            old = next(iter(self._models))
            del self._models[old]
            self._rests.pop(old, None)
        return model

    def rest(self, options: km.ModelOptions, physics_step: float | None) -> tuple[float, ...] | None:
        return self._rests.get((options, physics_step))

    def keep_rest(self, options: km.ModelOptions, physics_step: float | None, rest: tuple[float, ...]) -> None:
        if (options, physics_step) in self._models:
            self._rests[(options, physics_step)] = rest


#: This process's models (a Dask worker's own).
MODELS = ModelCache()


def make_plant(case: Case, fidelity: str, physics_step: float | None = None) -> MujocoPlant:
    """The plant of MuJoCo level `fidelity` for `case`; `physics_step`: MuJoCo's time step, s, in
    place of the model file's 1 ms (the calculation verification, `tfl-harness step-study`)."""
    params = level_params(fidelity, case.plant, case.source)
    options = params.model_options()
    model = MODELS.model(options, physics_step)
    period = FIELD_PERIOD if params.field else case.controller.period
    s = case.initial_state
    plant = MujocoPlant(model, (s.x, s.y, s.heading), period, params, case.name, case.source, MODELS.rest(options, physics_step))
    MODELS.keep_rest(options, physics_step, plant._settled)
    return plant
