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

The loop is the same for all three: the command (limited, if a smoother is set) becomes wheel
speeds (inverse kinematics), then one `mj_step(model, data, nstep)` call covers the control
period. Time is the count of physics steps times the step; state is read through views
resolved from names at construction, so a control step costs a few attribute reads beyond
the physics itself.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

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
_FLIP_COS = math.cos(FLIP_TILT)
#: Time allowed, s, for the robot to settle on its wheels when the model is built.
_SETTLE_TIME = 0.5
_HALF_BIAS = 0.5 * km.WHEEL_SEPARATION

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
    """The MJCF Kobuki driven one control period at a time (see the module's docstring)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        initial: tuple[float, float, float],
        control_period: float,
        params: LevelParams,
        case_name: str = "<case>",
        source: str = "<memory>",
    ) -> None:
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

        m, d = self.model, self.data
        # Views and indices, resolved from names once.
        base_adr = int(m.jnt_qposadr[m.joint(km.BASE_JOINT).id])
        self._base_qpos = d.qpos[base_adr : base_adr + 7]
        self._base_qvel_adr = int(m.jnt_dofadr[m.joint(km.BASE_JOINT).id])
        self._wheel_qpos_adr = tuple(int(m.jnt_qposadr[m.joint(n).id]) for n in km.WHEEL_JOINTS)
        self._ctrl = d.ctrl
        self._ctrl_left, self._ctrl_right = (int(m.actuator(n).id) for n in km.WHEEL_MOTORS)
        self._warnings = d.warning.number  # a live view of mjData.warning[:].number
        self._no_warnings = np.zeros_like(self._warnings).tobytes()
        self._saturated = params.saturated
        self._field = params.field
        self._smoother = params.smoother
        self.base_body_id = int(m.body(km.BASE_BODY).id)
        self._settled = self._settle()
        self.steps = 0
        self.reset()

    # --- set-up ------------------------------------------------------------------------

    def _settle(self) -> np.ndarray:
        """The base's qpos (x, y, z, quaternion) at rest on its wheels, started at the origin."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        mujoco.mj_step(m, d, round(_SETTLE_TIME / self.timestep))
        if self._warnings.any() or not np.isfinite(d.qpos).all():
            raise SimulationDiverged(self.case_name, 0.0, "the robot does not come to rest on its wheels", self.source)
        return self._base_qpos.copy()

    def reset(self) -> tuple[float, float, float]:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        MUJOCO_WARNINGS.clear()  # a diverged run quotes its own warning, not an earlier run's
        x0, y0, th0 = self.initial
        settled = self._settled
        tilt = settled[3:7]
        # Turn the settled attitude (pitch 0.25 deg onto the front caster, yaw about 1e-18)
        # to the initial heading: rotate by th0 minus the yaw it has.
        half = 0.5 * (th0 - heading_of(tilt))
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, np.array([math.cos(half), 0.0, 0.0, math.sin(half)]), tilt)
        self._base_qpos[:] = [x0, y0, settled[2], *quat]
        for adr in self._wheel_qpos_adr:
            d.qpos[adr] = 0.0
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        self.steps = 0
        self._heading = th0
        self._pose = (x0, y0, th0)
        self._pending: deque[tuple[int, float, float]] = deque()
        self._command = (0.0, 0.0)  # the last command out of the smoother: the robot starts at rest
        if self.params.field:
            self._rng = np.random.default_rng(self.params.seed)
            self._gyro_bias = float(self._rng.normal(0.0, self.params.gyro_bias))
            self._gyro_angle = 0.0  # the gyro's own integral since the start, unquantised
            self._ticks = [km.encoder_ticks(0.0), km.encoder_ticks(0.0)]
            self._estimate = (x0, y0, th0)
        return self._pose

    # --- the loop ----------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated time, s: the number of physics steps times the step."""
        return self.steps * self.timestep

    def measure(self) -> tuple[float, float, float]:
        return self._estimate if self.params.field else self._pose

    def step(self, v: float, omega: float) -> tuple[float, float, float]:
        if self._smoother is not None:
            last_v, last_omega = self._command
            self._command = v, omega = km.smooth(self._smoother, last_v, last_omega, v, omega, self.control_period)
        if self._saturated:
            left, right = km.saturated_wheel_speeds(v, omega)
        else:
            half = _HALF_BIAS * omega
            left = (v - half) / km.WHEEL_RADIUS
            right = (v + half) / km.WHEEL_RADIUS
        ctrl = self._ctrl
        if not self.latency_steps:
            ctrl[self._ctrl_left] = left
            ctrl[self._ctrl_right] = right
            mujoco.mj_step(self.model, self.data, self.nstep)
            self.steps += self.nstep
        else:
            self._advance_with_latency(left, right)
        # Divergence: MuJoCo counts a warning (and resets the state) on NaN, Inf or huge
        # values; a bytes comparison of the live counters is the cheapest test.
        if self._warnings.tobytes() != self._no_warnings:
            self._diverged()
        x, y, _, qw, qx, qy, qz = self._base_qpos.tolist()
        if 1.0 - 2.0 * (qx * qx + qy * qy) < _FLIP_COS:
            self._diverged(f"the robot has flipped over (tilt above {math.degrees(FLIP_TILT):.0f} deg)")
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        # Unwrapped like the kinematic plant's heading: continue from the previous one.
        previous = self._heading
        self._heading = heading = previous + math.remainder(yaw - previous, math.tau)
        if not -1e9 < x + y + heading < 1e9:  # False for NaN too; MuJoCo should have warned first
            seen = "not finite" if not math.isfinite(x + y + heading) else "beyond +-1e9"
            self._diverged(f"the pose is {seen} (x = {x:.3g} m, y = {y:.3g} m, heading = {heading:.3g} rad)")
        self._pose = pose = (x, y, heading)
        if self._field:
            self._odometry(heading - previous)
        return pose

    def _advance_with_latency(self, left: float, right: float) -> None:
        """One control period with the command queue: each command acts latency_steps after it was given."""
        ctrl = self._ctrl
        pending = self._pending
        pending.append((self.steps + self.latency_steps, left, right))
        end = self.steps + self.nstep
        while self.steps < end:
            while pending and pending[0][0] <= self.steps:
                _, cmd_left, cmd_right = pending.popleft()
                ctrl[self._ctrl_left] = cmd_left
                ctrl[self._ctrl_right] = cmd_right
            stop = min(pending[0][0], end) if pending else end
            mujoco.mj_step(self.model, self.data, stop - self.steps)
            self.steps = stop

    def _odometry(self, dtheta_true: float) -> None:
        """One 50 Hz sample: encoder ticks (distances with the nominal wheel radius, as kobuki_core's
        DiffDrive computes them) and the gyro's heading, integrated into the estimate.

        The gyro reports the true rate times (1 + its scale error at that rate), plus its bias and
        noise; the base integrates it and reports the heading in 0.01 deg steps."""
        qpos = self.data.qpos
        left = km.encoder_ticks(qpos[self._wheel_qpos_adr[0]])
        right = km.encoder_ticks(qpos[self._wheel_qpos_adr[1]])
        dl = (left - self._ticks[0]) * km.TICK_TO_RAD * km.WHEEL_RADIUS
        dr = (right - self._ticks[1]) * km.TICK_TO_RAD * km.WHEEL_RADIUS
        self._ticks = [left, right]
        period = self.control_period
        params = self.params
        true_rate = dtheta_true / period
        rate = true_rate * (1.0 + params.gyro_scale_error * km.gyro_scale_error(true_rate))
        rate += self._gyro_bias + float(self._rng.normal(0.0, params.gyro_noise))
        x, y, th = self._estimate
        self._gyro_angle += rate * period
        th_new = self.initial[2] + km.gyro_heading(self._gyro_angle)
        ds = 0.5 * (dl + dr)
        mid = 0.5 * (th + th_new)
        self._estimate = (x + ds * math.cos(mid), y + ds * math.sin(mid), th_new)

    def _diverged(self, reason: str | None = None) -> None:
        if reason is None:
            raised = [f"{_WARNING_NAMES.get(i, i)} x{n}" for i, n in enumerate(self._warnings.tolist()) if n]
            reason = "MuJoCo warning " + ", ".join(raised) if raised else "MuJoCo warning"
            if MUJOCO_WARNINGS:
                reason += f": {MUJOCO_WARNINGS[-1]}"
        raise SimulationDiverged(self.case_name, self.time, reason, self.source)

    def close(self) -> None:
        pass


def make_plant(case: Case, fidelity: str) -> MujocoPlant:
    """The plant of MuJoCo level `fidelity` for `case`."""
    params = level_params(fidelity, case.plant, case.source)
    model = km.build_model(params.model_options())
    period = FIELD_PERIOD if params.field else case.controller.period
    s = case.initial_state
    return MujocoPlant(model, (s.x, s.y, s.heading), period, params, case.name, case.source)
