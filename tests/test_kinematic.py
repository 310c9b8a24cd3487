"""The exact integration of eq. (1)."""

import math

import numpy as np
import pytest

from harness.errors import SimulationDiverged
from harness.plants.kinematic import KinematicPlant, unicycle_step


def test_constant_command_traces_the_exact_circle():
    v, w, h = 1.0, 0.5, 0.01  # radius 2, centre (0, 2)
    x, y, th = 0.0, 0.0, 0.0
    n = int(round(2 * math.pi / w / h))
    for k in range(1, n + 1):
        x, y, th = unicycle_step(x, y, th, v, w, h)
        assert math.hypot(x, y - 2.0) == pytest.approx(2.0, abs=1e-12)
        phase = w * k * h
        assert (x, y) == pytest.approx((2 * math.sin(phase), 2 - 2 * math.cos(phase)), abs=1e-11)


def test_one_long_step_equals_many_short_ones():
    a = unicycle_step(0.3, -0.2, 1.0, 0.7, -1.3, 2.0)
    b = (0.3, -0.2, 1.0)
    for _ in range(1000):
        b = unicycle_step(*b, 0.7, -1.3, 0.002)
    assert a == pytest.approx(b, abs=1e-12)


def test_zero_omega_is_a_straight_line():
    assert unicycle_step(1.0, 2.0, math.pi / 2, 0.5, 0.0, 2.0) == pytest.approx((1.0, 3.0, math.pi / 2))


@pytest.mark.parametrize("w", [1e-3, 1e-5, 1e-7, 1e-9])
def test_small_omega_is_continuous_with_the_arc(w):
    x, y, th = unicycle_step(0, 0, 0, 1.0, w, 1.0)
    # arc: (sin(w)/w, (1 - cos w)/w), by series for small w
    assert x == pytest.approx(1 - w**2 / 6 + w**4 / 120, abs=1e-15)
    assert y == pytest.approx(w / 2 - w**3 / 24, abs=1e-15)
    assert th == w


def test_plant_reset_restores_initial_state():
    plant = KinematicPlant(1.0, 2.0, 0.3, 0.01)
    plant.step(1.0, 1.0)
    assert plant.measure() != (1.0, 2.0, 0.3)
    assert plant.reset() == (1.0, 2.0, 0.3)


def test_the_plant_steps_as_unicycle_step_bit_for_bit():
    """KinematicPlant.step writes unicycle_step out (a call less in the run loop): the same
    pose, bit for bit, over random commands (the series branch, the arc, large turns, signed 0)."""
    rng = np.random.default_rng(5)
    for h in (0.01, 0.02, 1e-3, 0.3):
        plant = KinematicPlant(0.0, 0.0, 0.0, h)
        pose = plant.reset()
        for _ in range(2000):
            v = float(rng.choice([rng.uniform(-2, 2), 0.0, -0.0, 1e-300]))
            omega = float(rng.choice([rng.uniform(-4, 4), rng.uniform(-1e-2, 1e-2) / h, 0.0, -0.0, 2e-4 / h, 1e3]))
            expected = unicycle_step(*pose, v, omega, h)
            pose = plant.step(v, omega)
            assert repr(pose) == repr(expected)  # a float's repr is its value exactly, the sign of 0 included
            assert plant.measure() is pose


def test_a_diverging_step_is_refused_before_it_counts():
    plant = KinematicPlant(0.0, 0.0, 0.0, 0.01, "probe")
    plant.step(0.2, 1.0)
    with pytest.raises(SimulationDiverged, match=r"t = 0\.0100 s: omega = inf"):
        plant.step(0.2, math.inf)
    with pytest.raises(SimulationDiverged, match=r"t = 0\.0100 s: the pose left the range"):
        plant.step(1e20, 0.0)
