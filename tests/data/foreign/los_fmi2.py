"""The line-of-sight law (`los_law.py`) as an FMI 2.0 co-simulation FMU of the controller
contract, built by pythonfmu: `pythonfmu build -f los_fmi2.py los_law.py`."""

import math

from los_law import MAX_WAYPOINTS, los_step
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class LosFollower2(Fmi2Slave):
    author = "tfl-harness tests"
    description = "Line-of-sight guidance, a controller of the tfl-harness contract (FMI 2.0)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = self.y = self.theta = 0.0
        self.v = self.omega = 0.0
        self.active_segment = 0
        self.reason = 0
        self.n_waypoints = 2
        self.wx = [0.0] * MAX_WAYPOINTS
        self.wy = [0.0] * MAX_WAYPOINTS
        self.switch_radius = 0.05
        self.speed = 0.2
        self.lookahead = 0.3
        self.gain = 2.0
        self.omega_max = math.pi
        for name in ("x", "y", "theta"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("v", "omega"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        for name in ("active_segment", "reason"):
            # discrete: pythonfmu's default (continuous) is invalid for an Integer
            self.register_variable(Integer(name, causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        tunable = {"causality": Fmi2Causality.parameter, "variability": Fmi2Variability.tunable}
        self.register_variable(Integer("n_waypoints", **tunable))
        for key, values in (("wp_x", self.wx), ("wp_y", self.wy)):
            for i in range(MAX_WAYPOINTS):
                self.register_variable(
                    Real(
                        f"{key}[{i + 1}]",
                        getter=lambda values=values, i=i: values[i],
                        setter=lambda value, values=values, i=i: values.__setitem__(i, value),
                        **tunable,
                    )
                )
        for name in ("switch_radius", "speed", "lookahead", "gain", "omega_max"):
            self.register_variable(Real(name, **tunable))

    def exit_initialization_mode(self):
        self.active_segment = 0

    def do_step(self, current_time, step_size):
        self.v, self.omega, self.active_segment, self.reason = los_step(
            self.wx, self.wy, self.n_waypoints, self.active_segment, self.x, self.y, self.theta,
            self.speed, self.switch_radius, self.lookahead, self.gain, self.omega_max,
        )  # fmt: skip
        return True
