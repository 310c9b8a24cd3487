"""The parameters a scenario space varies, in words and with their units, for axes and tables.

A parameter is a dotted name of a case (`controller.speed`, `path.corner.turn_deg`); it is named
by its last part: 'path.corner.turn_deg' is 'turn at the corner (deg)'. Campaign maps and
falsification plots label their axes with `label`.
"""

from __future__ import annotations

#: Units by the last part of the dotted name.
UNITS = {
    "turn_deg": "deg",
    "leg_in": "m",
    "leg_out": "m",
    "leg": "m",
    "speed": "m/s",
    "switch_radius": "m",
    "period": "s",
    "omega_max": "rad/s",
    "k1": "1/m/s\u00b2 at 1 m/s",
    "k2": "1/s at 1 m/s",
    "heading": "rad",
    "x": "m",
    "y": "m",
    "duration": "s",
    "latency": "s",
    "payload": "kg",
    "wheel_lag": "s",
    "wheel_radius_delta": "m",
    "gyro_scale_error": "x the published curve",
    "gyro_bias": "rad/s",
    "gyro_noise": "rad/s",
}

#: Words by the last part of the dotted name (`initial_state.x`/`.y` are the start's).
WORDS = {
    "turn_deg": "turn at the corner",
    "leg_in": "incoming leg",
    "leg_out": "outgoing leg",
    "leg": "leg length",
    "n": "number of legs",
    "speed": "speed",
    "switch_radius": "switch radius",
    "period": "control period",
    "omega_max": "turn-rate limit",
    "k1": "gain k1",
    "k2": "gain k2",
    "heading": "start heading",
    "duration": "run duration",
    "latency": "command latency",
    "payload": "payload",
    "friction": "wheel friction",
    "smoother": "velocity smoother",
    "wheel_lag": "wheel-speed lag",
    "wheel_radius_delta": "wheel radius, right minus left",
    "gyro_scale_error": "gyro scale error",
    "gyro_bias": "gyro bias",
    "gyro_noise": "gyro noise",
    "seed": "noise seed",
    "corner": "corner strategy",
    "rotate_above_deg": "rotate above",
    "rotate_until_deg": "rotate until",
    "rotate_speed": "rotation speed",
    "rotate_accel": "rotation acceleration",
}


def words(name: str) -> str:
    """A dotted parameter in words: 'path.corner.turn_deg' -> 'turn at the corner' (the name itself when unknown)."""
    last = name.rsplit(".", 1)[-1]
    if name.startswith("initial_state.") and last in ("x", "y"):
        return f"start {last}"
    return WORDS.get(last, name)


def unit(name: str) -> str | None:
    return UNITS.get(name.rsplit(".", 1)[-1])


def label(name: str) -> str:
    """'turn at the corner (deg)': the parameter in words, and its unit where it has one."""
    u = unit(name)
    return f"{words(name)} ({u})" if u else words(name)
