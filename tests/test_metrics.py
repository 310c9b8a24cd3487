"""Per-segment directions, deviations and predictions, on synthetic and simulated runs."""

import math

import numpy as np
import pytest

from harness.cases.loader import Expectation
from harness.core.geometry import build_segments
from harness.core.metrics import Criterion, Trajectory, evaluate, judge, predict_direction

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
    assert "direction[0]" not in by_name  # any: asserts nothing, so no criterion
    assert not by_name["direction[1]"].passed
    # 0.03: the robot was still 3 cm left of x = 1 when segment 1 became active
    assert not by_name["max_deviation"].passed and by_name["max_deviation"].actual == pytest.approx(0.03)


def test_deviation_bound_holds_vacuously_without_forward_segments_and_time_bound_needs_the_goal():
    pts = [(0.2, 0, math.pi)] + [(0.2 - 0.1 * k, 0.0, math.pi) for k in range(1, 8)]
    m = evaluate(SEGS, traj(pts, [0] * 8), 0.05)
    assert m.segments[0].direction == "reversed" and m.max_deviation is None
    crit = {c.name: c for c in judge(Expectation(max_deviation=0.01, time_to_goal_max=30.0), m, speed=0.2)}
    assert crit["max_deviation"].passed and crit["max_deviation"].actual is None
    assert not crit["time_to_goal"].passed
    # Not reached: minus the path left at the controller's speed: from its closest approach
    # (0.8 m, at the start) to waypoint 1's circle, then the second segment's 1 m.
    assert crit["time_to_goal"].margin == pytest.approx(-((0.8 - 0.05) + 1.0) / 0.2)


def test_passing_beside_the_circle_is_missed_with_its_closest_approach():
    # Along y = 0.06, beyond the end of segment 0: never within 0.05 of (1, 0).
    pts = [(0.1 * k, 0.06, 0.0) for k in range(16)]
    m = evaluate(SEGS, traj(pts, [0] * 16), 0.05)
    assert [s.direction for s in m.segments] == ["missed", "not_reached"]
    s0 = m.segments[0]
    assert s0.closest_approach == pytest.approx(0.06) and s0.closest_at == pytest.approx(1.0)
    assert s0.as_dict()["closest_approach_radii"] == pytest.approx(1.2)
    # Not stopped: the margin is the smaller of the circle's (0.01) and the overshoot's (0.45).
    assert s0.direction_margin == pytest.approx(0.01)
    assert m.waypoints_entered == 0 and m.first_waypoint_not_entered == 1
    crit = {c.name: c for c in judge(Expectation(directions=("forward", "not_reached"), waypoints="all"), m)}
    assert not crit["direction[0]"].passed and crit["direction[0]"].margin == pytest.approx(-0.01)
    assert crit["direction[1]"].passed and crit["direction[1]"].margin == pytest.approx(0.01)
    assert not crit["waypoints"].passed and crit["waypoints"].margin == pytest.approx(-0.01)
    # The same run, recorded exactly as it is, passes.
    crit = judge(Expectation(directions=("missed", "not_reached"), waypoints=0), m)
    assert all(c.passed and c.margin > 0 for c in crit)


def test_still_advancing_but_not_yet_past_the_circle_is_forward_and_just_past_it_is_missed():
    ahead = [(0.1 * k, 0.06, 0.0) for k in range(11)]  # ends at x = 1.0 <= 1.05
    assert evaluate(SEGS, traj(ahead, [0] * 11), 0.05).segments[0].direction == "forward"
    past = ahead + [(1.06, 0.06, 0.0)]
    assert evaluate(SEGS, traj(past, [0] * 12), 0.05).segments[0].direction == "missed"


def test_max_path_distance_counts_every_direction():
    # Reversing on segment 1 down to y = -0.3 beside x = 1.3: 0.3 m off the path's corner...
    pts = [(0, 0, 0), (0.97, 0.0, 0)] + [(1.3, 0.0 - 0.1 * k, -math.pi / 2) for k in range(8)]
    m = evaluate(SEGS, traj(pts, [0, 1] + [1] * 8), 0.05)
    # ...the last point (1.3, -0.7) is hypot(0.3, 0.7) from the corner (1, 0), its nearest point.
    assert m.max_path_distance == pytest.approx(math.hypot(0.3, 0.7))
    assert m.max_deviation == pytest.approx(0.0)  # no forward segment deviates: the old measure sees nothing
    crit = judge(Expectation(max_path_distance=0.5), m)[0]
    assert not crit.passed and crit.margin == pytest.approx(0.5 - math.hypot(0.3, 0.7))


def test_waypoints_counts_the_circles_entered_in_order():
    pts = [(0, 0, 0), (0.5, 0.02, 0), (0.97, 0.03, 0), (1, 0.5, 1.57), (1.01, 0.97, 1.57)]
    m = evaluate(SEGS, traj(pts, [0, 0, 1, 1, 1], goal_step=4), 0.05)
    assert m.waypoints_entered == 2 and m.first_waypoint_not_entered is None
    ok = {c.name: c for c in judge(Expectation(waypoints="all"), m)}["waypoints"]
    # Entered at |xi1| = 0.03 (waypoint 1) and 0.01 (the goal): the tighter one is 0.05 - 0.03.
    assert ok.passed and ok.margin == pytest.approx(0.02)
    wrong = judge(Expectation(waypoints=1), m)[0]
    assert not wrong.passed and wrong.margin == pytest.approx(-0.02)


@pytest.mark.parametrize("margin, passed", [(0.1, False), (-0.1, True), (math.nan, True), (math.inf, True)])
def test_a_criterion_refuses_a_margin_that_contradicts_it(margin, passed):
    with pytest.raises(ValueError, match="margin"):
        Criterion("probe", 1, 2, passed, margin)


def test_zero_margin_is_the_boundary_either_way():
    assert Criterion("probe", 1, 1, True, 0.0).margin == 0.0
    assert Criterion("probe", 1, 1, False, 0.0).margin == 0.0


def _random_walks(seed, n_cases=300):
    """Paths and walks over many scales, some rounded (ties: equal distances at many points)."""
    rng = np.random.default_rng(seed)
    for k in range(n_cases):
        pts = rng.normal(size=(int(rng.integers(2, 8)), 2)) * rng.choice([1e-3, 1.0, 1e5])
        n = int(rng.integers(1, 400))
        scale = rng.choice([1e-4, 0.01, 1.0, 1e5])
        x, y = (np.cumsum(rng.normal(size=n)) * scale for _ in range(2))
        if k % 4 == 0:
            x, y = np.round(x, 2), np.round(y, 2)
        yield build_segments(pts.tolist()), x, y


def test_max_distance_to_polyline_is_the_largest_distance_bit_for_bit():
    from harness.core.metrics import distance_to_polyline, max_distance_to_polyline

    for segs, x, y in _random_walks(1):
        assert max_distance_to_polyline(segs, x, y) == float(np.max(distance_to_polyline(segs, x, y)))
    segs = build_segments([[0, 0], [1, 0]])  # on the path everywhere: the squares are 0, every point counts
    assert max_distance_to_polyline(segs, np.linspace(0, 1, 50), np.zeros(50)) == 0.0
    assert math.isnan(max_distance_to_polyline(segs, np.array([0.0, np.nan]), np.zeros(2)))


def test_closest_is_np_argmin_of_np_hypot_bit_for_bit():
    from harness.core.metrics import _closest

    for _, x, y in _random_walks(2):
        dx, dy = x - 0.3, y + 0.1
        gap = np.hypot(dx, dy)
        j = int(np.argmin(gap))  # the first of equal smallest ones, as np.argmin
        assert _closest(dx, dy) == (j, float(gap[j]))
    assert _closest(np.zeros(3), np.zeros(3)) == (0, 0.0)


def test_steps_per_segment_are_the_steps_each_segment_was_active_at():
    from harness.core.metrics import steps_per_segment

    rng = np.random.default_rng(3)
    steps = np.arange(40)
    for k in range(200):
        active = rng.integers(0, 4, size=40)
        if k % 2:
            active = np.sort(active)  # the runs' case: views of the arrays
        for i, (where, numbers) in enumerate(steps_per_segment(active, 4)):
            assert list(steps[where]) == list(numbers) == list(np.flatnonzero(active == i))
