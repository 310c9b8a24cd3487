"""Line-of-sight guidance (T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion
Control, 2011, sec. 10.3.2: lookahead-based steering), written without the harness: the law of
the foreign-built contract FMUs (`los_fmi2.py`, `los_fmi3.py`, built by pythonfmu and
pythonfmu3) and their Python twin `LosFollower`, a contract class.

The robot steers toward the point `lookahead` m ahead of its projection on the active segment:
desired heading chi = segment direction + atan(-e / lookahead), e the cross-track error (left
positive); omega = gain * (chi - theta), wrapped and saturated at omega_max; v = speed *
max(0, cos(chi - theta)): it turns in place (reason 2) while facing more than 90 deg away. It
moves on to the next segment inside the end waypoint's switch circle or once past the end
along the segment, and stops (reason 1) inside the last waypoint's circle.
"""

import math

#: Most waypoints the FMUs hold (as the shipped FMUs: 64).
MAX_WAYPOINTS = 64


def los_step(wx, wy, n, segment, x, y, theta, speed, switch_radius, lookahead, gain, omega_max):
    """(v, omega, segment, reason) for the pose (x, y, theta) on the path of the first `n`
    waypoints (wx, wy), `segment` (from 0) the one active before."""
    while True:
        ax, ay, bx, by = wx[segment], wy[segment], wx[segment + 1], wy[segment + 1]
        dx, dy = bx - ax, by - ay
        length = math.sqrt(dx * dx + dy * dy)
        ux, uy = dx / length, dy / length
        ex, ey = x - bx, y - by
        inside = ex * ex + ey * ey <= switch_radius * switch_radius
        if segment == n - 2:
            if inside:
                return 0.0, 0.0, segment, 1
            break
        along = (x - ax) * ux + (y - ay) * uy
        if not (inside or along >= length):
            break
        segment += 1
    e = (y - ay) * ux - (x - ax) * uy
    chi = math.atan2(uy, ux) + math.atan(-e / lookahead)
    error = chi - theta
    error = math.atan2(math.sin(error), math.cos(error))
    omega = max(-omega_max, min(omega_max, gain * error))
    v = speed * max(0.0, math.cos(error))
    return v, omega, segment, 2 if v == 0.0 else 0


class LosFollower:
    """The law as a contract class (the FMUs' Python twin): params lookahead (m), gain (1/s), omega_max (rad/s)."""

    def __init__(self, path, params, period):
        self.wx = [float(p[0]) for p in path.waypoints]
        self.wy = [float(p[1]) for p in path.waypoints]
        self.speed = float(path.speed)
        self.switch_radius = float(path.switch_radius)
        self.lookahead = float(params.get("lookahead", 0.3))
        self.gain = float(params.get("gain", 2.0))
        self.omega_max = float(params.get("omega_max", math.pi))
        self.segment = 0

    def reset(self):
        self.segment = 0

    def step(self, t, x, y, theta):
        v, omega, self.segment, reason = los_step(
            self.wx, self.wy, len(self.wx), self.segment, x, y, theta,
            self.speed, self.switch_radius, self.lookahead, self.gain, self.omega_max,
        )  # fmt: skip
        return v, omega, self.segment, reason
