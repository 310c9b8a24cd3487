"""Per-segment directions, deviations and predictions, on synthetic and simulated runs."""

import math

import numpy as np
import pytest

from harness.cases.loader import Expectation
from harness.core.geometry import build_segments
from harness.core.metrics import Trajectory, evaluate, judge, predict_direction

SEGS = build_segments([[0, 0], [1, 0], [1, 1]])  # a left turn of 90 deg


def traj(points, active, goal_step=None, period=0.1):
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    return Trajectory(
        period=period,
        t=np.arange(n) * period,
        x=pts[:, 0],
        y=pts[:, 1],
        theta=pts[:, 2],
        v=np.ones(n),
        omega=np.zeros(n),
        active=np.asarray(active),
        goal_step=goal_step,
    )


def test_left_segment_is_forward_and_reached_goal():
    pts = [(0, 0, 0), (0.5, 0.02, 0), (0.97, 0, 0), (1, 0.5, 1.57), (1.0, 0.97, 1.57)]
    m = evaluate(SEGS, traj(pts, [0, 0, 1, 1, 1], goal_step=4), 0.05)
    assert [s.direction for s in m.segments] == ["forward", "forward"]
    assert m.goal_reached and m.time_to_goal == pytest.approx(0.4)
    assert m.segments[0].max_deviation == pytest.approx(0.02)
    assert m.segments[1].turn_angle_deg == pytest.approx(90.0)
    assert m.segments[0].turn_angle_deg is None
    assert m.distance == pytest.approx(math.hypot(0.5, 0.02) + math.hypot(0.47, 0.02) + math.hypot(0.03, 0.5) + 0.47)


def test_moving_backwards_beyond_the_radius_is_reversed():
    # On segment 1 (upwards along x = 1) the robot moves down, 0.3 m in all.
    pts = [(0.97, 0, math.pi)] + [(1.0, -0.05 * k, -math.pi / 2) for k in range(1, 7)]
    m = evaluate(SEGS, traj(pts, [1] * 7), 0.05)
    assert m.segments[1].direction == "reversed"
    assert m.segments[0].direction == "forward"
    assert not m.goal_reached and m.time_to_goal is None


def test_still_advancing_at_the_end_is_forward():
    pts = [(0.0, 0, 0), (0.1, 0, 0), (0.2, 0, 0)]
    m = evaluate(SEGS, traj(pts, [0, 0, 0]), 0.05)
    assert [s.direction for s in m.segments] == ["forward", "not_reached"]
    assert m.segments[1].max_deviation is None


def test_standing_still_is_not_reached():
    pts = [(0.2, 0, 0)] * 20
    m = evaluate(SEGS, traj(pts, [0] * 20), 0.05)
    assert m.segments[0].direction == "not_reached"


def test_prediction_from_heading_at_switch():
    _, up = SEGS
    assert predict_direction(math.radians(10), up) == "forward"  # 80 deg off
    assert predict_direction(math.radians(-5), up) == "reversed"  # 95 deg off
    assert predict_direction(math.radians(179), up) == "forward"  # 89 deg off, other side


def test_overall_deviation_only_over_forward_segments():
    pts = [(0, 0, 0), (0.97, 0.0, 0)] + [(1.3, 0.0 - 0.1 * k, -math.pi / 2) for k in range(8)]
    m = evaluate(SEGS, traj(pts, [0, 1] + [1] * 8), 0.05)
    assert m.segments[1].direction == "reversed"
    assert m.segments[1].max_deviation == pytest.approx(0.3)
    assert m.max_deviation == pytest.approx(0.0)


def test_judge_builds_one_criterion_per_expectation():
    pts = [(0, 0, 0), (0.5, 0.02, 0), (0.97, 0, 0), (1, 0.5, 1.57), (1.0, 0.97, 1.57)]
    m = evaluate(SEGS, traj(pts, [0, 0, 1, 1, 1], goal_step=4), 0.05)
    crit = judge(Expectation(goal_reached=True, directions=("any", "reversed"), max_deviation=0.01), m)
    by_name = {c.name: c for c in crit}
    assert by_name["goal_reached"].passed
    assert by_name["direction[0]"].passed  # any
    assert not by_name["direction[1]"].passed
    # 0.03: the robot was still 3 cm left of x = 1 when segment 1 became active
    assert not by_name["max_deviation"].passed and by_name["max_deviation"].actual == pytest.approx(0.03)


def test_deviation_bound_holds_vacuously_without_forward_segments_and_time_bound_needs_the_goal():
    pts = [(0.2, 0, math.pi)] + [(0.2 - 0.1 * k, 0.0, math.pi) for k in range(1, 8)]
    m = evaluate(SEGS, traj(pts, [0] * 8), 0.05)
    assert m.segments[0].direction == "reversed" and m.max_deviation is None
    crit = {c.name: c for c in judge(Expectation(max_deviation=0.01, time_to_goal_max=30.0), m)}
    assert crit["max_deviation"].passed and crit["max_deviation"].actual is None
    assert not crit["time_to_goal"].passed
