"""The TFL law: finiteness, saturation, and the linear closed loop s^2 + k2 s + v k1 near the path."""

import math
import warnings

import numpy as np
import pytest

from harness.backends.python import PythonController
from harness.core.controller import (
    ControllerParams,
    GainWarning,
    SupervisorState,
    control_step,
    stepper,
    supervise,
    tfl_omega,
)
from harness.core.geometry import build_segments
from harness.plants.kinematic import unicycle_step

AXIS = build_segments([[0, 0], [100, 0]])


def test_omega_on_the_path_heading_along_it_is_zero():
    assert tfl_omega(AXIS[0], 3.0, 0.0, 0.0, 2, 2.84, math.pi) == 0.0


def test_omega_steers_back_toward_the_line():
    assert tfl_omega(AXIS[0], 0, 0.1, 0.0, 2, 2.84, None) < 0  # left of the line: turn right
    assert tfl_omega(AXIS[0], 0, -0.1, 0.0, 2, 2.84, None) > 0


def test_omega_equals_the_law_in_heading_error_form():
    x, y, th, k1, k2 = 0.4, 0.3, 0.5, 2.0, 2.84
    expected = -(k1 * y + k2 * math.sin(th)) / math.cos(th)
    assert tfl_omega(AXIS[0], x, y, th, k1, k2, None) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("theta", [math.pi / 2, -math.pi / 2, math.pi / 2 + 1e-15, 3 * math.pi / 2])
def test_perpendicular_heading_never_gives_inf_or_nan(theta):
    unsat = tfl_omega(AXIS[0], 0, 0.2, theta, 2, 2.84, None)
    sat = tfl_omega(AXIS[0], 0, 0.2, theta, 2, 2.84, math.pi)
    assert math.isfinite(unsat)
    assert abs(sat) == pytest.approx(math.pi)


def test_saturation_bounds_omega():
    for th in np.linspace(-3, 3, 61):
        assert abs(tfl_omega(AXIS[0], 0, 0.5, th, 2, 2.84, 1.0)) <= 1.0


@pytest.mark.parametrize("v", [1.0, 0.2])
def test_small_offset_decays_as_s2_plus_k2_s_plus_v_k1(v):
    """xi1'' + k2 xi1' + v k1 xi1 = 0 near the path: compare a simulated 1 mm offset to its solution."""
    k1, k2, a, h = 2.0, 2.84, 1e-3, 1e-3
    params = ControllerParams(k1=k1, k2=k2, speed=v, switch_radius=0.1, period=h, omega_max=None)
    ctrl = PythonController(AXIS, params)
    s1, s2 = np.roots([1.0, k2, v * k1])  # real and distinct: k2 > 2 sqrt(v k1)
    x, y, th = 0.0, a, 0.0
    worst = 0.0
    horizon = 6.0 / min(abs(s1), abs(s2))  # six time constants of the slow pole
    for k in range(int(horizon / h)):
        t = k * h
        exact = a * (s2 * math.exp(s1 * t) - s1 * math.exp(s2 * t)) / (s2 - s1)  # xi1(0) = a, xi1'(0) = 0
        worst = max(worst, abs(y - exact))
        vv, w, *_ = ctrl.step(x, y, th)
        x, y, th = unicycle_step(x, y, th, vv, w, h)
    assert worst < 0.01 * a  # zero-order hold of h = 1 ms and the nonlinearity at 1 mm
    assert abs(y) < 0.05 * a  # and it has decayed, as the slow pole says


def test_a_slower_robot_decays_slower():
    # v k1 is the stiffness: at 0.2 m/s the offset left after 3 s is larger than at 1 m/s.
    left = {}
    for v in (1.0, 0.2):
        ctrl = PythonController(AXIS, ControllerParams(2.0, 2.84, v, 0.1, 0.01, None))
        x, y, th = 0.0, 0.01, 0.0
        for _ in range(300):
            vv, w, *_ = ctrl.step(x, y, th)
            x, y, th = unicycle_step(x, y, th, vv, w, 0.01)
        left[v] = abs(y)
    assert left[0.2] > 5 * left[1.0]


def test_condition_22_warning():
    with pytest.warns(GainWarning):
        ControllerParams(k1=4, k2=3, speed=1, switch_radius=0.1).warn_if_gains_break_condition_22()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ControllerParams(k1=2, k2=2.84, speed=1, switch_radius=0.1).warn_if_gains_break_condition_22()


@pytest.mark.parametrize("field", ["k1", "k2", "speed", "switch_radius", "period"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_params_refuse_non_positive_or_non_finite(field, value):
    kwargs = dict(k1=2, k2=2.84, speed=1, switch_radius=0.1, period=0.01)
    kwargs[field] = value
    with pytest.raises(ValueError, match=field):
        ControllerParams(**kwargs)


# --- supervisor ---------------------------------------------------------------------------

SQUARE = build_segments([[0, 0], [1, 0], [1, 1], [0, 1]])


def test_supervisor_keeps_segment_until_switch_circle():
    assert supervise(SQUARE, 0, 0.94, 0.0, 0.05) == (0, False)
    assert supervise(SQUARE, 0, 0.96, 0.0, 0.05) == (1, False)


def test_supervisor_goal_in_last_circle():
    assert supervise(SQUARE, 2, 0.03, 1.0, 0.05) == (2, True)
    assert supervise(SQUARE, 2, 0.2, 1.0, 0.05) == (2, False)


def test_supervisor_skips_segments_shorter_than_the_radius():
    segs = build_segments([[0, 0], [1, 0], [1.01, 0], [2, 0]])
    assert supervise(segs, 0, 0.99, 0.0, 0.05) == (2, False)


def test_supervisor_never_goes_back():
    # Back near the start of the path, segment 1 stays active.
    assert supervise(SQUARE, 1, 0.0, 0.0, 0.05) == (1, False)


def test_control_step_stops_at_goal_and_latches():
    params = ControllerParams(2, 2.84, 0.3, 0.05)
    state = SupervisorState(active=2)
    v, w, act, goal, _ = control_step(SQUARE, params, state, 0.01, 1.0, math.pi)
    assert (v, w, act, goal) == (0.0, 0.0, 2, True)
    assert (state.active, state.goal_reached) == (2, True)
    # Far from the goal again, it stays reached.
    v, w, act, goal, _ = control_step(SQUARE, params, state, 5.0, 5.0, 0.0)
    assert (v, w, goal) == (0.0, 0.0, True)


def test_control_step_reports_cross_track_error_of_active_segment():
    params = ControllerParams(2, 2.84, 0.3, 0.05)
    *_, xi1 = control_step(SQUARE, params, SupervisorState(active=1), 1.2, 0.5, math.pi / 2)
    assert xi1 == pytest.approx(-0.2)  # right of the upward segment x = 1


def test_control_step_updates_the_state_it_is_given():
    params = ControllerParams(2, 2.84, 0.3, 0.05)
    state = SupervisorState()
    v, w, act, goal, _ = control_step(SQUARE, params, state, 0.97, 0.0, 0.0)  # within segment 0's end circle
    assert (act, goal) == (1, False) and (state.active, state.goal_reached) == (1, False)
    assert v == 0.3 and w == tfl_omega(SQUARE[1], 0.97, 0.0, 0.0, 2, 2.84, math.pi)


def test_the_supervisor_state_is_c_s_tfl_supervisor():
    # fmu/src/tfl_core.h: TflSupervisor's fields, and tfl_supervisor_reset's values
    state = SupervisorState()
    assert list(SupervisorState.__slots__) == ["active", "goal_reached", "checked", "turning", "omega"]
    assert (state.active, state.goal_reached, state.checked, state.turning, state.omega) == (0, False, -1, False, 0.0)
    state.active, state.goal_reached, state.checked, state.turning, state.omega = 3, True, 2, True, 1.5
    state.reset()
    assert state == SupervisorState()
    with pytest.raises(AttributeError):
        state.other = 1  # slots: no field beyond C's


def _poses(rng, n):
    """Poses near and on SQUARE (corners, switch circles, the goal), some extreme or not finite."""
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    out = []
    for _ in range(n):
        kind = rng.integers(4)
        if kind == 0:
            x, y = rng.uniform(-0.5, 1.5, 2)
        elif kind == 1:  # close to a waypoint, around the switch radius
            cx, cy = corners[rng.integers(4)]
            angle, dist = rng.uniform(0, 2 * math.pi), rng.choice([0.0, 0.05, 0.05 * (1 + 1e-16), rng.uniform(0, 0.1)])
            x, y = cx + dist * math.cos(angle), cy + dist * math.sin(angle)
        elif kind == 2:
            x, y = rng.uniform(-1e6, 1e6, 2)
        else:
            x, y = rng.choice([math.nan, math.inf, -math.inf, 0.0, 1e300]), rng.uniform(-1, 1)
        theta = rng.choice([rng.uniform(-10, 10), math.pi / 2, -math.pi / 2, 0.0, math.pi / 2 + 1e-10])
        out.append((float(x), float(y), float(theta)))
    return out


@pytest.mark.parametrize("omega_max", [math.pi, None, 0.3])
def test_the_stepper_is_control_step_bit_for_bit(omega_max):
    """The back-end's step (`stepper`, written out for speed) against `control_step` (supervise +
    tfl_omega): the same command and state, bit for bit, over random sequences of poses."""
    rng = np.random.default_rng(4)
    params = ControllerParams(2, 2.84, 0.3, 0.05, omega_max=omega_max)
    for _ in range(40):
        fast, slow = SupervisorState(), SupervisorState()
        step = stepper(SQUARE, params, fast, 0.01)
        for x, y, theta in _poses(rng, 30):
            a = step(x, y, theta)
            b = control_step(SQUARE, params, slow, x, y, theta)
            assert repr(a) == repr(b)  # a float's repr is its value exactly, the sign of 0 included
            assert fast == slow


@pytest.mark.parametrize("side", [1.0, -1.0])
@pytest.mark.parametrize("noise", [0.0, 1e-12, -1e-12, 5e-10, -5e-10])
def test_perpendicular_heading_steers_into_uplus_whichever_side_noise_puts_it(side, noise):
    # Segment along +x; heading a hair either side of +-90 deg. Inside the floor band the
    # law takes the forward side, so omega turns the heading back toward the segment (U+).
    theta = side * (math.pi / 2 + noise)
    omega = tfl_omega(AXIS[0], 1.0, 0.0, theta, 2, 2.84, math.pi)
    assert abs(omega) == pytest.approx(math.pi)
    assert math.copysign(1.0, omega) == -side  # +90 deg turns right (negative), -90 left


def test_beyond_the_band_the_law_keeps_its_sign():
    # 1e-6 rad into U-: a genuine U- heading is driven on to the backwards direction.
    omega = tfl_omega(AXIS[0], 1.0, 0.0, math.pi / 2 + 1e-6, 2, 2.84, math.pi)
    assert omega == pytest.approx(math.pi)
