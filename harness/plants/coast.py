"""The coast to rest after the stop at the goal, as every MuJoCo plant simulates it (the Python
loop's `plants.mujoco.MujocoPlant` and the Kobuki FMU's adapter): what `Trajectory.rest` holds."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: After the stop at the goal the robot is at rest once its true speed is below these (m/s and
#: rad/s: 5 mm/s and 0.57 deg/s, a hundredth of the Kobuki's nominal speeds) with no command in
#: flight; the coast is cut at COAST_CAP s (at 0.7 m/s, the fastest, kobuki_core's 0.6 m/s^2
#: decelerates in 1.2 s, plus the 0.35 s of the largest plausible latency).
REST_SPEED = 0.005
REST_TURN = 0.01
COAST_CAP = 5.0


def coast_to_rest(
    step: Callable[[float, float], tuple[float, float, float]],
    speeds: Callable[[], tuple[float, float]],
    start: float,
    period: float,
    nstep: int,
    latency_steps: int,
) -> tuple[np.ndarray, bool]:
    """Control periods of (0, 0) after the stop command at time `start` until the robot is at rest
    (its true speed, `speeds()`, below REST_SPEED and REST_TURN, the stop delivered through the
    latency: `nstep` physics steps a period, `latency_steps` of delay) or COAST_CAP s have passed.
    An (m, 6) array of t, x, y, theta, v, omega (true) per period, and whether it came to rest.
    The Python loop's plant and the Kobuki FMU's coast the same way."""
    rows = []
    for k in range(1, int(round(COAST_CAP / period)) + 1):
        x, y, theta = step(0.0, 0.0)
        v, omega = speeds()
        rows.append((start + k * period, x, y, theta, v, omega))
        # in flight after the stop are stops alone once the latency has passed since it
        if k * nstep >= latency_steps and abs(v) < REST_SPEED and abs(omega) < REST_TURN:
            return np.array(rows, dtype=float).reshape(-1, 6), True
    return np.array(rows, dtype=float).reshape(-1, 6), False
