"""Path-following outputs: normals, offsets, tangential output, turn angles."""

import math

import pytest

from harness.core.geometry import build_segments, tangential, transversal, turn_angle, wrap_angle


def test_fig56_turn_is_minus_102_37_deg():
    a, b = build_segments([[0, 1], [25, 30], [40, 10]])
    assert math.degrees(turn_angle(a, b)) == pytest.approx(-102.366, abs=1e-3)


def test_fig7_turn_is_92_86_deg():
    a, b = build_segments([[0, 0], [0.5, 0], [0.45, 1]])
    assert math.degrees(turn_angle(a, b)) == pytest.approx(92.862, abs=1e-3)


def test_axis_segment_normal_offset_and_outputs():
    (seg,) = build_segments([[0, 0], [2, 0]])
    assert (seg.mx, seg.my) == (1.0, 0.0)
    assert (seg.vx, seg.vy) == (-0.0, 1.0)  # left normal
    assert seg.d == 0.0 and seg.length == 2.0
    assert transversal(seg, 0.7, 0.3) == pytest.approx(0.3)  # left of the line: positive
    assert transversal(seg, 0.7, -0.3) == pytest.approx(-0.3)
    assert tangential(seg, 0.7, 5.0) == pytest.approx(0.7)


def test_diagonal_segment_offset():
    (seg,) = build_segments([[0, 1], [1, 2]])
    s = 1 / math.sqrt(2)
    assert (seg.vx, seg.vy) == pytest.approx((-s, s))
    assert seg.d == pytest.approx(-s)  # d = -V^T p1
    assert transversal(seg, 0, 0) == pytest.approx(-s)  # the origin lies right of the line
    assert transversal(seg, 5, 6) == pytest.approx(0.0, abs=1e-12)  # on the line, beyond p2
    assert tangential(seg, 1, 2) == pytest.approx(seg.length)
    assert seg.heading == pytest.approx(math.pi / 4)


def test_every_point_of_a_segment_has_zero_transversal_output():
    segs = build_segments([[0.3, -1.2], [4.1, 2.2], [-3, 7]])
    for seg in segs:
        for lam in (0.0, 0.25, 0.5, 1.0):
            x = seg.start[0] + lam * (seg.end[0] - seg.start[0])
            y = seg.start[1] + lam * (seg.end[1] - seg.start[1])
            assert transversal(seg, x, y) == pytest.approx(0.0, abs=1e-12)
            assert tangential(seg, x, y) == pytest.approx(lam * seg.length)


def test_turn_sign_left_positive_right_negative():
    left = build_segments([[0, 0], [1, 0], [1, 1]])
    right = build_segments([[0, 0], [1, 0], [1, -1]])
    assert turn_angle(*left) == pytest.approx(math.pi / 2)
    assert turn_angle(*right) == pytest.approx(-math.pi / 2)


def test_wrap_angle_range():
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("waypoints", [[[0, 0]], [], [[0, 0], [0, 0]], [[0, 0], [1, 1], [1, 1]]])
def test_degenerate_paths_are_refused(waypoints):
    with pytest.raises(ValueError):
        build_segments(waypoints)
