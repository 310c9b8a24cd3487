"""The line-of-sight law (`los_law.py`) as an FMI 3.0 co-simulation FMU of the controller
contract, built by pythonfmu3: `pythonfmu3 build -f los_fmi3.py los_law.py`."""

import math

from los_law import MAX_WAYPOINTS, los_step
from pythonfmu3 import Dimension, Float64, Fmi3Causality, Fmi3Slave, Fmi3Variability, Int32


class LosFollower3(Fmi3Slave):
    author = "tfl-harness tests"
    description = "Line-of-sight guidance, a controller of the tfl-harness contract (FMI 3.0)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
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
        self.register_variable(Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous))
        for name in ("x", "y", "theta"):
            self.register_variable(Float64(name, causality=Fmi3Causality.input, variability=Fmi3Variability.continuous))
        for name in ("v", "omega"):
            self.register_variable(Float64(name, causality=Fmi3Causality.output, variability=Fmi3Variability.continuous))
        for name in ("active_segment", "reason"):
            self.register_variable(Int32(name, causality=Fmi3Causality.output, variability=Fmi3Variability.discrete))
        tunable = {"causality": Fmi3Causality.parameter, "variability": Fmi3Variability.tunable}
        self.register_variable(Int32("n_waypoints", **tunable))
        # its own getter and setter: pythonfmu3 0.3.4's default array setter calls
        # np.reshape(v, newshape=...), which numpy 2.4 no longer takes
        for name, values in (("wp_x", self.wx), ("wp_y", self.wy)):
            self.register_variable(
                Float64(
                    name,
                    dimensions=[Dimension(start=str(MAX_WAYPOINTS))],
                    getter=lambda values=values: list(values),
                    setter=lambda new, values=values: values.__setitem__(slice(None), [float(v) for v in new]),
                    **tunable,
                )
            )
        for name in ("switch_radius", "speed", "lookahead", "gain", "omega_max"):
            self.register_variable(Float64(name, **tunable))

    def exit_initialization_mode(self):
        self.active_segment = 0

    def do_step(self, current_time, step_size):
        self.v, self.omega, self.active_segment, self.reason = los_step(
            self.wx, self.wy, self.n_waypoints, self.active_segment, self.x, self.y, self.theta,
            self.speed, self.switch_radius, self.lookahead, self.gain, self.omega_max,
        )  # fmt: skip
        return True
