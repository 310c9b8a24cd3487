"""The fidelity levels: their names, their timing and the published numbers of the Kobuki's
base that bound a run's reach, as plain numbers (no plant model, no MuJoCo).

The loader checks cases against them and the plants run at them, so they live here, below
both: `harness.plants` (the plant models) imports this module, never the other way round.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from harness.errors import CaseError

#: The levels simulated by MuJoCo (harness.plants.mujoco), one physics step at a time; the
#: ones a video can show.
MUJOCO_LEVELS = ("mujoco-ideal", "mujoco", "mujoco-field")
#: Fidelity levels, from the ideal model to the robot as the paper's experiment ran it.
FIDELITY_LEVELS = ("kinematic", *MUJOCO_LEVELS)
#: The levels with noise: a run depends on the plant's seed (`plant.seed`, `plant.seeds`). Every
#: other level ignores the seed, and a run of it repeats to the bit.
STOCHASTIC_LEVELS = ("mujoco-field",)

#: The MJCF Kobuki's physics time step, s (mjcf/kobuki.xml's <option timestep>; a test keeps them equal).
PHYSICS_STEP = 0.001
#: The Kobuki's sensor rate, 50 Hz: mujoco-field's control period whatever the case says.
FIELD_PERIOD = 0.02
#: The noise seed of a stochastic level's run when the case names none (`plant.seed`).
DEFAULT_SEED = 0
#: mujoco-field's default command latency, s: the Kobuki's own dead time, "approximately 200
#: milliseconds" from a velocity command sent to the base to the first change of its odometry,
#: measured on firmware 1.2.0 (yujinrobot/kobuki issue #389, "Command - reaction latency").
#: The paper's controller ran on a second computer over Wi-Fi, which adds an unpublished delay:
#: 0.2 s is the least the experiment had. Only mujoco-field models timing; `mujoco` is the
#: robot's mechanics at the case's own period, with no delay.
DEFAULT_LATENCY = 0.2
#: The longest latency a case may give, s (the schema's maximum).
MAX_LATENCY = 10.0
# Published parameters of the Kobuki's base (docs/field-model.md has the sources), here
# rather than in kobuki_model (which imports MuJoCo) so that the loader can bound a run's reach.
WHEEL_SEPARATION = 0.230  # m, "bias" in kobuki-base/kobuki_core src/driver/diff_drive.cpp
#: The nominal wheel radius, m (kobuki-base/kobuki_core src/driver/diff_drive.cpp): what the
#: base's firmware and kobuki_core's odometry compute with. The real rolling radius and its
#: left/right asymmetry are not published; `plant.wheel_radius` sets the one the physics rolls on.
WHEEL_RADIUS = 0.035
#: The rolling radii a case may give (`plant.wheel_radius.left`/`.right`), m: +-43 % of nominal,
#: far beyond any tyre's wear or load, yet a wheel that still fits under the base.
WHEEL_RADIUS_RANGE = (0.02, 0.05)
#: The longest wheel-speed lag a case may give (`plant.wheel_lag`, a time constant), s.
MAX_WHEEL_LAG = 1.0
MAX_SPEED = 0.70  # m/s, Kobuki specification; taken as the limit of each wheel's speed
#: How much faster than its fastest wheel's rim the base may move on a MuJoCo level, for
#: `top_speed`. With no slip the base moves at the mean of its wheels' rim speeds, and a
#: slipping wheel's friction pulls the base toward its rim speed, never beyond; MuJoCo's soft
#: contacts are not exact, so a factor of 2 (measured over the shipped library: at most
#: 1.107 x `speed` over one control period on mujoco-ideal, 1.016 x on mujoco, 1.004 x on mujoco-field).
MUJOCO_SPEED_SLACK = 2.0


#: The largest |`plant.wheel_radius_delta`| (right minus left, m): 0.035 -+ 0.015 keeps both wheels
#: within WHEEL_RADIUS_RANGE (the schema's bounds; a test keeps them equal).
MAX_WHEEL_RADIUS_DELTA = 0.03

#: What is not known of the Kobuki, as `plant.uncertain: default` draws it (docs/uncertainty.md):
#: plant key -> [low, high] (uniform) or a list of names (each equally likely). Each range is a
#: choice resting on what is (not) published (docs/field-model.md):
FIELD_UNCERTAINTY: Mapping[str, Any] = {
    # s: "approximately 200 milliseconds" from command to odometry, one measurement (firmware
    # 1.2.0, yujinrobot/kobuki issue #389); half of it to 0.35 s, the base's plus 150 ms of the
    # paper's unpublished Wi-Fi link and host.
    "latency": [0.1, 0.35],
    # the paper does not say whether its commands passed a smoother; kobuki_node ships its own disabled
    "smoother": ["none", "kobuki_core", "turtlebot"],
    # m, right minus left: no rolling radius is published, nor a difference; +-0.2 mm is 0.6 % of
    # the radius, the order of a tyre's wear or load
    "wheel_radius_delta": [-0.0002, 0.0002],
    # s: the wheel-speed step response is not published (the servo's own 7 ms remain)
    "wheel_lag": [0.0, 0.1],
    # the published unit's curve times this: 0 an exact gyro, 2.2 the other unit reported
    # (2 deg/rev at 57 deg/s where the graph gives 0.9, yujinrobot/kobuki issue #371)
    "gyro_scale_error": [0.0, 2.2],
}


def uncertain_spec(plant: Mapping[str, Any]) -> Mapping[str, Any] | None:
    """The `uncertain` mapping of a `plant:` mapping, `default` resolved (FIELD_UNCERTAINTY);
    None without one."""
    spec = plant.get("uncertain")
    if spec is None:
        return None
    return FIELD_UNCERTAINTY if spec == "default" else spec


def wheel_radii(plant: Mapping[str, Any]) -> tuple[float, float]:
    """(left, right) rolling radius, m, of a case's (validated) `plant:` mapping: `wheel_radius`'s
    {left, right} (a wheel it leaves out: WHEEL_RADIUS), or `wheel_radius_delta` (right minus
    left) around WHEEL_RADIUS, else WHEEL_RADIUS each."""
    if "wheel_radius_delta" in plant:
        half = 0.5 * float(plant["wheel_radius_delta"])
        return WHEEL_RADIUS - half, WHEEL_RADIUS + half
    radius = plant.get("wheel_radius") or {}
    return float(radius.get("left", WHEEL_RADIUS)), float(radius.get("right", WHEEL_RADIUS))


def largest_wheel_radius(plant: Mapping[str, Any]) -> float:
    """m: the larger rolling radius of a case's (validated) `plant:` mapping (`wheel_radii`), and of
    every robot its `uncertain` ranges can draw (`wheel_radius_delta`); WHEEL_RADIUS for a wheel it does not set."""
    largest = max(wheel_radii(plant))
    uncertain = uncertain_spec(plant)
    if isinstance(uncertain, Mapping) and "wheel_radius_delta" in uncertain:
        spec = uncertain["wheel_radius_delta"]
        values = spec["values"] if isinstance(spec, Mapping) else spec
        largest = max(largest, WHEEL_RADIUS + 0.5 * max(abs(float(v)) for v in values))
    return largest


def is_stochastic(level: str) -> bool:
    """True for a level whose runs depend on the plant's noise seed (see STOCHASTIC_LEVELS)."""
    return level in STOCHASTIC_LEVELS


def top_speed(fidelity: str, speed: float, omega_max: float | None, wheel_radius: float = WHEEL_RADIUS) -> float | None:
    """m/s: a speed the robot's reference point (the middle of its wheel axle) never exceeds on
    level `fidelity` under a controller whose forward command is within [0, `speed`] and whose
    turn rate is within +-`omega_max` (None: unbounded), with wheels that roll on at most
    `wheel_radius` m (`largest_wheel_radius`), or None where nothing bounds it.

    - `kinematic`: `speed`, proved: a control step moves the robot along a chord of an arc of
      length v h, v <= speed (the TFL law commands `speed`, `rotate` 0, `arc` at most `speed`,
      a reached goal 0), with a relative 1e-9 for the rounding of the chord and its sum;
    - `mujoco-ideal`: its wheels have no limits, so the fastest rim goes at most
      speed + omega_max * WHEEL_SEPARATION / 2 (none with omega_max unbounded), times
      MUJOCO_SPEED_SLACK;
    - `mujoco`, `mujoco-field`: each wheel's servo is limited to MAX_SPEED (the MJCF's
      ctrlrange), times MUJOCO_SPEED_SLACK.
    On the MuJoCo levels the wheel speeds are computed with the nominal WHEEL_RADIUS, so a
    wheel that rolls on a larger one moves its rim faster by wheel_radius / WHEEL_RADIUS: the
    bound scales with it. The command path keeps the bound: the acceleration limiter
    (`plant.smoother`) moves each command from the last one toward the controller's, the
    wheel lag filters the wheel speeds (both stay within the range of what was asked), the
    latency only delays. A physical bound on the MuJoCo levels, not a proof (see
    MUJOCO_SPEED_SLACK); an unknown level has none."""
    if fidelity == "kinematic":
        return speed * (1.0 + 1e-9)
    rim = max(wheel_radius, WHEEL_RADIUS) / WHEEL_RADIUS
    if fidelity == "mujoco-ideal":
        if omega_max is None:
            return None
        return MUJOCO_SPEED_SLACK * (speed + 0.5 * WHEEL_SEPARATION * omega_max) * rim
    if fidelity in ("mujoco", "mujoco-field"):
        return MUJOCO_SPEED_SLACK * MAX_SPEED * rim
    return None


def control_steps(duration: float, period: float) -> int:
    """The control steps of a run of `duration` s at `period` s after its first (the run loop,
    harness.sim.runner.simulate, samples t = k * period for k = 0 .. this)."""
    return int(math.floor(duration / period + 1e-9))


def control_period(fidelity: str, case_period: float) -> float:
    """Seconds between controller calls on level `fidelity` for a case whose period is `case_period`."""
    return FIELD_PERIOD if fidelity == "mujoco-field" else case_period


class PeriodError(CaseError, ValueError):
    """A time that must be a whole multiple of the physics step is not (also a ValueError)."""


def steps_in(duration: float, timestep: float, what: str, source: str = "<memory>", field: str | None = None) -> int:
    """`duration` as a whole number of physics steps; PeriodError (a ValueError) naming both otherwise."""
    n = round(duration / timestep)
    if n < 1 or abs(n * timestep - duration) > 1e-9 * max(duration, timestep):
        raise PeriodError(
            source,
            field,
            f"{what} {duration!r} s is not a whole multiple of the physics time step {timestep!r} s",
        )
    return n


#: Which levels honour each `plant:` key: a key no level of a run honours has no effect on it.
#: The one source of the loader's warnings, the commands' (run, suite, compare, sweep, falsify,
#: sensitivity) and the table of docs/reference/levels.md (docs/generate.py). `kinematic` is eq.
#: (1), with no robot: it honours none. The body and the wheels are every MuJoCo level's; timing,
#: sensing and their noise (with its seeds and the population of robots drawn) `mujoco-field`'s.
PLANT_KEY_LEVELS: Mapping[str, tuple[str, ...]] = {
    "friction": MUJOCO_LEVELS,
    "payload": MUJOCO_LEVELS,
    "smoother": MUJOCO_LEVELS,
    "wheel_lag": MUJOCO_LEVELS,
    "wheel_radius": MUJOCO_LEVELS,
    "wheel_radius_delta": MUJOCO_LEVELS,
    "latency": STOCHASTIC_LEVELS,
    "gyro_scale_error": STOCHASTIC_LEVELS,
    "gyro_bias": STOCHASTIC_LEVELS,
    "gyro_noise": STOCHASTIC_LEVELS,
    "seed": STOCHASTIC_LEVELS,
    "seeds": STOCHASTIC_LEVELS,
    "uncertain": STOCHASTIC_LEVELS,
    "samples": STOCHASTIC_LEVELS,
    "sample_seed": STOCHASTIC_LEVELS,
    "seeds_per_robot": STOCHASTIC_LEVELS,
}


#: The controller keys some level ignores, and the levels that honour each: mujoco-field runs the
#: controller at the Kobuki's 50 Hz (FIELD_PERIOD) whatever `controller.period` says.
CONTROLLER_KEY_LEVELS: Mapping[str, tuple[str, ...]] = {"period": ("kinematic", "mujoco-ideal", "mujoco")}


def _levels_text(levels) -> str:
    levels = tuple(levels)
    return " and ".join(levels) if len(levels) <= 2 else f"{', '.join(levels[:-1])} and {levels[-1]}"


def without_effect(name: str, levels) -> str | None:
    """Why the dotted setting `name` (`plant.latency`, `plant.uncertain.latency`,
    `controller.period`) has no effect on runs on `levels`, or None when one of them honours it
    (or the tables do not know its key).
    "plant.latency has no effect at kinematic (only mujoco-field models it)"."""
    head, _, rest = name.partition(".")
    levels = tuple(dict.fromkeys(levels))
    if head == "controller" and rest in CONTROLLER_KEY_LEVELS:
        if not levels or any(level in CONTROLLER_KEY_LEVELS[rest] for level in levels):
            return None
        return f"{name} has no effect at {_levels_text(levels)} (it runs the controller at {1 / FIELD_PERIOD:g} Hz)"
    if head != "plant" or not rest:
        return None
    key = rest.split(".")[-1] if rest.startswith("uncertain.") else rest.split(".")[0]
    honoured = PLANT_KEY_LEVELS.get(key)
    if honoured is None or not levels or any(level in honoured for level in levels):
        return None
    models = "models it" if len(honoured) == 1 else "model it"
    return f"{name} has no effect at {_levels_text(levels)} (only {_levels_text(honoured)} {models})"


def plant_without_effect(plant: Mapping[str, Any] | None, levels, field: str = "plant") -> list[str]:
    """`without_effect` of every key of a `plant:` mapping (and of its `uncertain:` keys) over runs
    on `levels`, one line each; the mapping's keys are named under `field`."""
    if not isinstance(plant, Mapping):
        return []
    out = []
    for key in plant:
        line = without_effect(f"plant.{key}", levels)
        if line:
            out.append(line.replace("plant.", f"{field}.", 1))
        elif key == "uncertain" and isinstance(spec := uncertain_spec(plant), Mapping):
            out += [
                line.replace("plant.", f"{field}.", 1) for k in spec if (line := without_effect(f"plant.uncertain.{k}", levels))
            ]
    return out
