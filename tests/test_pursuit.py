"""Pure pursuit and Regulated Pure Pursuit (harness/core/pursuit.py): the laws' geometry, their
parameters, the C core (fmu/src/pursuit_core.c) bit for bit against the Python over random poses
and whole runs, and the closed loop on the kinematic plant at a 120 deg corner."""

from __future__ import annotations

import ctypes
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from harness.cases.loader import load_case
from harness.core.geometry import build_segments, tangential
from harness.core.pursuit import (
    REASON_GOAL,
    REASON_NONE,
    REASON_ROTATING,
    PurePursuit,
    PurePursuitParams,
    PursuitState,
    RegulatedPurePursuit,
    RppParams,
    build_polyline,
    closest_point,
    curvature_to,
    goal_point,
    pure_pursuit_step,
    rpp_step,
)
from harness.errors import BackendError
from harness.fmu.build import ensure_library
from harness.fmu.core_structs import structures
from harness.plants.kinematic import unicycle_step

ROOT = Path(__file__).resolve().parent.parent
HEADER = ROOT / "fmu" / "src" / "pursuit_core.h"
SOURCE = ROOT / "fmu" / "src" / "pursuit_core.c"
CORNER_CASE = ROOT / "test_cases" / "turn_120_left.yaml"
SQUARE = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))


def path_of(waypoints, speed=0.2, switch_radius=0.05):
    return SimpleNamespace(waypoints=tuple(waypoints), speed=speed, switch_radius=switch_radius)


# ---------------------------------------------------------------- the geometry


def test_the_goal_point_is_on_the_path_at_the_lookahead_distance():
    line = build_polyline([(0.0, 0.0), (10.0, 0.0)])
    segment, along = closest_point(line, 0, 0.0, 2.0, 0.3, 1.2)
    assert (segment, along) == (0, 2.0)
    gx, gy = goal_point(line, segment, along, 2.0, 0.3, 0.6)
    assert gy == 0.0 and math.isclose(math.hypot(gx - 2.0, gy - 0.3), 0.6, rel_tol=1e-12) and gx > 2.0


def test_the_goal_point_turns_the_corner_and_stops_at_the_last_waypoint():
    square = build_polyline(SQUARE)
    gx, gy = goal_point(square, 0, 0.8, 0.8, 0.0, 0.5)  # 0.2 m before the corner: on the second segment
    assert gx == 1.0 and 0.0 < gy < 0.5 and math.isclose(math.hypot(gx - 0.8, gy), 0.5, rel_tol=1e-12)
    assert goal_point(square, 2, 0.9, 0.1, 1.0, 0.5) == (0.0, 1.0)  # the path's end is nearer than L
    # farther than L from the path: the closest point itself
    assert goal_point(square, 0, 0.5, 0.5, -2.0, 0.5) == (0.5, 0.0)


def test_progress_never_goes_backward_and_a_near_later_segment_beyond_the_window_is_not_taken():
    square = build_polyline(SQUARE)
    assert closest_point(square, 1, 0.5, 0.0, 0.0, 10.0)[0] >= 1  # (0, 0) is nearest segment 0: not looked at
    assert closest_point(square, 0, 0.7, 0.2, 0.0, 10.0) == (0, 0.7)  # behind the previous point: stays
    # (0.5, 0.9) is nearest the last segment, 2.4 m ahead along the path: outside a window of 1 m
    assert closest_point(square, 0, 0.5, 0.5, 0.9, 1.0)[0] == 1
    assert closest_point(square, 0, 0.5, 0.5, 0.9, 3.0)[0] == 2


@pytest.mark.parametrize("alpha", [0.1, 0.5, -0.7, 1.2])
def test_the_curvature_is_coulters_2_sin_alpha_over_l(alpha):
    lookahead = 0.8
    gx, gy = 1.0 + lookahead * math.cos(0.3 + alpha), 2.0 + lookahead * math.sin(0.3 + alpha)
    k, forward, lateral = curvature_to(gx, gy, 1.0, 2.0, 0.3)
    assert math.isclose(k, 2.0 * math.sin(alpha) / lookahead, rel_tol=1e-12)
    assert math.isclose(math.atan2(lateral, forward), alpha, rel_tol=1e-12)
    assert curvature_to(1.01, 2.0, 1.0, 2.0, 0.3)[0] == 0.0  # closer than Nav2's 0.001 m^2


def test_pure_pursuit_steps_toward_the_path_and_stops_at_the_goal():
    pp = PurePursuit(path_of([(0, 0), (3, 0)]), {"lookahead_dist": 0.5}, 0.01)
    v, omega, segment, reason = pp.step(0.0, 0.0, 0.2, 0.0)  # left of the line, heading along it
    assert v == 0.2 and omega < 0.0 and segment == 0 and reason == REASON_NONE
    assert pp.step(0.01, 2.97, 0.0, 0.0) == (0.0, 0.0, 0, REASON_GOAL)  # the last segment is segment 0
    assert pp.step(0.02, 0.0, 0.0, 0.0)[3] == REASON_GOAL  # latched
    pp.reset()
    assert pp.step(0.0, 0.0, 0.0, 0.0) == (0.2, 0.0, 0, REASON_NONE)


def test_rpp_rotates_in_place_within_its_acceleration_and_stopping_limits():
    rpp = RegulatedPurePursuit(path_of([(0, 0), (3, 0)], speed=0.5), {}, 0.05)
    v, omega, _, reason = rpp.step(0.0, 0.0, 0.0, math.pi / 2)  # facing away from the path by 90 deg
    assert (v, reason) == (0.0, REASON_ROTATING)
    assert omega == pytest.approx(-3.2 * 0.05)  # from rest: one step of max_angular_accel
    for _ in range(40):
        v, next_omega, _, reason = rpp.step(0.0, 0.0, 0.0, math.pi / 2)
        assert next_omega >= -1.8 - 1e-12 and abs(next_omega - omega) <= 3.2 * 0.05 + 1e-12
        omega = next_omega
    assert omega == pytest.approx(-1.8)
    # near the threshold the stopping limit sqrt(2 a |angle|) wins
    state = PursuitState(omega=-1.8)
    params = RppParams(speed=0.5, switch_radius=0.05)
    line = build_polyline([(0, 0), (3, 0)])
    _, omega, _, reason = rpp_step(line, params, state, 0.0, 0.0, 0.8, 0.05)
    assert reason == REASON_ROTATING and abs(omega) <= math.sqrt(2 * 3.2 * 0.8) + 1e-12


def test_rpp_regulates_the_speed_by_curvature_and_on_approach():
    line = build_polyline([(0, 0), (3, 0)])
    params = RppParams(speed=0.5, switch_radius=0.01, use_rotate_to_heading=False)
    v_straight = rpp_step(line, params, PursuitState(), 0.0, 0.0, 0.0, 0.05)[0]
    v_curved = rpp_step(line, params, PursuitState(), 0.0, 0.3, 0.0, 0.05)[0]  # off the line: a tight arc
    assert v_straight == 0.5 and 0.25 <= v_curved < 0.5
    near = rpp_step(line, params, PursuitState(), 2.8, 0.0, 0.0, 0.05)[0]  # 0.2 m left of 0.6
    assert near == pytest.approx(0.5 * 0.2 / 0.6)
    assert rpp_step(line, params, PursuitState(), 2.96, 0.0, 0.0, 0.05)[0] == 0.05  # min_approach_linear_velocity


def test_the_velocity_scaled_lookahead_follows_the_previous_speed():
    line = build_polyline([(0, 0), (3, 0)])
    params = RppParams(speed=0.5, switch_radius=0.05, use_velocity_scaled_lookahead_dist=True, use_rotate_to_heading=False)
    slow, fast = PursuitState(v=0.1), PursuitState(v=0.5)
    k_slow = rpp_step(line, params, slow, 0.0, 0.1, 0.0, 0.05)[1]
    k_fast = rpp_step(line, params, fast, 0.0, 0.1, 0.0, 0.05)[1]
    assert k_slow < k_fast < 0.0  # the shorter lookahead (0.3 m) turns harder than 0.75 m


# ---------------------------------------------------------------- the parameters


@pytest.mark.parametrize(
    "cls,params,name",
    [
        (PurePursuit, {"lookahead_dist": 0.0}, "lookahead_dist"),
        (PurePursuit, {"lookahead_dist": math.nan}, "lookahead_dist"),
        (PurePursuit, {"lookahead": 1.0}, "lookahead"),
        (RegulatedPurePursuit, {"min_lookahead_dist": 1.0}, "min_lookahead_dist"),
        (RegulatedPurePursuit, {"rotate_to_heading_min_angle": 4.0}, "rotate_to_heading_min_angle"),
        (RegulatedPurePursuit, {"use_rotate_to_heading": "yes"}, "use_rotate_to_heading"),
        (RegulatedPurePursuit, {"max_angular_accel": -1}, "max_angular_accel"),
        (RegulatedPurePursuit, {"regulated_linear_scaling_min_speed": -0.1}, "regulated_linear_scaling_min_speed"),
        (RegulatedPurePursuit, {"speed": 1.0}, "speed"),
    ],
)
def test_a_bad_parameter_is_an_error_naming_it(cls, params, name):
    with pytest.raises(ValueError, match=f"^{name}"):
        cls(path_of(SQUARE), params, 0.01)


def test_a_bad_path_or_case_value_is_an_error_naming_it():
    with pytest.raises(ValueError, match="waypoints 1 and 2 coincide"):
        PurePursuit(path_of([(0, 0), (1, 0), (1, 0)]), {}, 0.01)
    with pytest.raises(ValueError, match="^switch_radius"):
        RegulatedPurePursuit(path_of(SQUARE, switch_radius=0.0), {}, 0.01)
    with pytest.raises(ValueError, match="^period"):
        PurePursuit(path_of(SQUARE), {}, 0.0)


def test_the_defaults_are_nav2s():
    p = RppParams(speed=0.5, switch_radius=0.25)
    assert (p.lookahead_dist, p.min_lookahead_dist, p.max_lookahead_dist, p.lookahead_time) == (0.6, 0.3, 0.9, 1.5)
    assert (p.use_velocity_scaled_lookahead_dist, p.use_regulated_linear_velocity_scaling, p.use_rotate_to_heading) == (
        False,
        True,
        True,
    )
    assert (p.regulated_linear_scaling_min_radius, p.regulated_linear_scaling_min_speed) == (0.9, 0.25)
    assert (p.min_approach_linear_velocity, p.approach_velocity_scaling_dist) == (0.05, 0.6)
    assert (p.rotate_to_heading_min_angle, p.rotate_to_heading_angular_vel, p.max_angular_accel) == (0.785, 1.8, 3.2)
    assert PurePursuitParams(speed=0.5, switch_radius=0.25).lookahead_dist == 0.6


# ---------------------------------------------------------------- the C core, bit for bit


@pytest.fixture(scope="module")
def core():
    try:
        lib = ctypes.CDLL(str(ensure_library("pursuitcore", [SOURCE, HEADER], "the pursuit core")))
    except BackendError as exc:
        pytest.skip(str(exc))
    s = structures(HEADER.read_text(encoding="utf-8"), module=__name__)
    lib.pursuit_path_build.restype = ctypes.c_int
    lib.pp_params_check.restype = ctypes.c_int
    lib.rpp_params_check.restype = ctypes.c_int
    d = ctypes.c_double
    lib.pp_step.argtypes = [ctypes.POINTER(s["PursuitPath"]), ctypes.POINTER(s["PpParams"]), ctypes.POINTER(s["PursuitState"])]
    lib.pp_step.argtypes += [d, d, d, ctypes.POINTER(s["PursuitOutput"])]
    lib.rpp_step.argtypes = [ctypes.POINTER(s["PursuitPath"]), ctypes.POINTER(s["RppParams"]), ctypes.POINTER(s["PursuitState"])]
    lib.rpp_step.argtypes += [d, d, d, d, ctypes.POINTER(s["PursuitOutput"])]
    return SimpleNamespace(lib=lib, **s)


class CLaw:
    """One law of the C core, stepped through ctypes, with its C state."""

    def __init__(self, core, law: str, waypoints, params) -> None:
        self.core, self.law = core, law
        n = len(waypoints)
        xs = (ctypes.c_double * n)(*[p[0] for p in waypoints])
        ys = (ctypes.c_double * n)(*[p[1] for p in waypoints])
        self.path = core.PursuitPath()
        bad = ctypes.c_int()
        assert core.lib.pursuit_path_build(ctypes.byref(self.path), xs, ys, n, ctypes.byref(bad)) == 0
        struct = core.PpParams if law == "pp" else core.RppParams
        self.params = struct(**{name: getattr(params, name) for name, _ in struct._fields_})
        check = core.lib.pp_params_check if law == "pp" else core.lib.rpp_params_check
        assert check(ctypes.byref(self.params)) == 0
        self.state = core.PursuitState()
        self.out = core.PursuitOutput()

    def step(self, x, y, theta, period):
        args = [ctypes.byref(self.path), ctypes.byref(self.params), ctypes.byref(self.state), x, y, theta]
        if self.law == "pp":
            self.core.lib.pp_step(*args, ctypes.byref(self.out))
        else:
            self.core.lib.rpp_step(*args, period, ctypes.byref(self.out))
        o = self.out
        return o.v, o.omega, o.active_segment, o.reason

    def state_tuple(self):
        s = self.state
        return s.segment, s.along, bool(s.goal_reached), s.v, s.omega


def py_state(state: PursuitState):
    return state.segment, state.along, state.goal_reached, state.v, state.omega


RPP_VARIANTS = [
    {},
    {"use_velocity_scaled_lookahead_dist": True},
    {"use_rotate_to_heading": False},
    {"use_regulated_linear_velocity_scaling": False, "rotate_to_heading_min_angle": 0.3},
    {"lookahead_dist": 0.25, "approach_velocity_scaling_dist": 2.0, "regulated_linear_scaling_min_speed": 0.0},
]


def _law(law, waypoints, own, speed=0.3, switch_radius=0.05):
    if law == "pp":
        return PurePursuitParams(speed=speed, switch_radius=switch_radius, **own)
    return RppParams(speed=speed, switch_radius=switch_radius, **own)


def _random_path(rng):
    n = int(rng.integers(2, 9))
    return [tuple(float(v) for v in rng.uniform(-2, 2, 2)) for _ in range(n)]


def _poses(rng, waypoints, n):
    """Poses near the path (on it, off it, around its corners and its end), now and then far or not finite."""
    out = []
    for _ in range(n):
        kind = rng.integers(6)
        cx, cy = waypoints[int(rng.integers(len(waypoints)))]
        if kind < 3:
            x, y = cx + rng.normal(0, 0.3), cy + rng.normal(0, 0.3)
        elif kind == 3:
            x, y = rng.uniform(-3, 3, 2)
        elif kind == 4:
            x, y = rng.uniform(-1e6, 1e6, 2)
        else:
            x, y = rng.choice([math.nan, math.inf, 0.0, 1e300]), rng.uniform(-1, 1)
        theta = rng.choice([rng.uniform(-10, 10), math.pi / 2, -math.pi, 0.0])
        out.append((float(x), float(y), float(theta)))
    return out


@pytest.mark.parametrize("law,own", [("pp", {}), ("pp", {"lookahead_dist": 0.2})] + [("rpp", v) for v in RPP_VARIANTS])
def test_the_c_core_is_the_python_bit_for_bit_over_random_poses(core, law, own):
    """Random paths, random sequences of poses (the state carried from one to the next): the same
    command and the same state, bit for bit (a float's repr is its value exactly, -0.0 included)."""
    rng = np.random.default_rng(26)
    for _ in range(60):
        waypoints = _random_path(rng)
        try:
            polyline = build_polyline(waypoints)
        except ValueError:
            continue
        params = _law(law, waypoints, own, speed=float(rng.uniform(0.05, 1.0)), switch_radius=float(rng.uniform(0.01, 0.3)))
        c = CLaw(core, law, waypoints, params)
        state = PursuitState()
        for x, y, theta in _poses(rng, waypoints, 40):
            if law == "pp":
                mine = pure_pursuit_step(polyline, params, state, x, y, theta)
            else:
                mine = rpp_step(polyline, params, state, x, y, theta, 0.05)
            theirs = c.step(x, y, theta, 0.05)
            assert repr(mine) == repr(theirs), (waypoints, x, y, theta)
            assert repr(py_state(state)) == repr(c.state_tuple())


def closed_loop(controller, case, steps=None, on_step=None):
    """The kinematic unicycle driven by `controller` from the case's start: (poses, commands),
    up to the goal (reason 1) or the case's duration."""
    h = case.controller.period
    x, y, theta = case.initial_state.x, case.initial_state.y, case.initial_state.heading
    poses, commands = [(x, y, theta)], []
    for i in range(steps or int(round(case.duration / h))):
        command = controller(i * h, x, y, theta)
        commands.append(command)
        if command[3] == REASON_GOAL:
            break
        x, y, theta = unicycle_step(x, y, theta, command[0], command[1], h)
        poses.append((x, y, theta))
    return poses, commands


@pytest.mark.parametrize("law", ["pp", "rpp"])
@pytest.mark.parametrize(
    "name", ["turn_120_left", "zigzag_60deg", "paper_fig8_kobuki_acute", "start_heading_120deg_outside_Uplus"]
)
def test_the_c_core_is_the_python_bit_for_bit_over_whole_runs(core, law, name):
    """Each closing its own loop on the kinematic unicycle from the case's start: the same poses,
    commands and states at every step to the end."""
    case = load_case(ROOT / "test_cases" / f"{name}.yaml")
    path = path_of(case.path, case.controller.speed, case.controller.switch_radius)
    mine = (PurePursuit if law == "pp" else RegulatedPurePursuit)(path, {}, case.controller.period)
    c = CLaw(core, law, case.path, mine.params)
    py_run = closed_loop(mine.step, case)
    c_run = closed_loop(lambda t, x, y, theta: c.step(x, y, theta, case.controller.period), case)
    assert len(py_run[1]) > 100
    assert repr(py_run) == repr(c_run)
    assert repr(py_state(mine.state)) == repr(c.state_tuple())


# ---------------------------------------------------------------- the closed loop at a 120 deg corner


def arc_position(segments, x, y) -> float:
    """The arc length along the whole path of the point nearest (x, y) (over every segment)."""
    best, position, start = math.inf, 0.0, 0.0
    for seg in segments:
        t = min(max(tangential(seg, x, y), 0.0), seg.length)
        d = math.hypot(x - (seg.start[0] + t * seg.mx), y - (seg.start[1] + t * seg.my))
        if d < best:
            best, position = d, start + t
        start += seg.length
    return position


@pytest.mark.parametrize("cls", [PurePursuit, RegulatedPurePursuit])
def test_at_a_120_deg_corner_both_reach_the_goal_without_reversing(cls):
    """turn_120_left at the kinematic level, where TFL reverses along the second segment: each
    reaches the goal circle; it never drives backward (v >= 0) and its progress along the path
    (the arc length of the nearest point of the whole path, found afresh at each step) never
    falls back faster than the case's reversal threshold (0.1 m/s). It cuts the corner."""
    case = load_case(CORNER_CASE)
    controller = cls(path_of(case.path, case.controller.speed, case.controller.switch_radius), {}, case.controller.period)
    controller.reset()
    poses, commands = closed_loop(controller.step, case)
    assert commands[-1][3] == REASON_GOAL, f"the goal is not reached in {case.duration} s"
    gx, gy = case.path[-1]
    assert math.hypot(poses[-1][0] - gx, poses[-1][1] - gy) <= case.controller.switch_radius
    assert all(v >= 0.0 for v, *_ in commands)
    segments = build_segments(case.path)
    h = case.controller.period
    s = [arc_position(segments, x, y) for x, y, _ in poses]
    assert min(b - a for a, b in zip(s, s[1:])) / h > -0.1, "progress falls back along the path"
    corner = case.path[1]
    assert min(math.hypot(x - corner[0], y - corner[1]) for x, y, _ in poses) > 0.1  # L = 0.6 m: it cuts the corner
    if cls is RegulatedPurePursuit:
        assert any(reason == REASON_ROTATING for *_, reason in commands)  # 120 deg: it turns in place


def test_a_path_ending_near_its_start_is_followed_before_the_goal_counts():
    """turn_179_left ends 2.6 cm from its start, within switch_radius: the goal counts only once the
    closest point is on the last segment. RPP turns in place at the hairpin and comes back; pure
    pursuit, its goal point then behind it (alpha near 180 deg, curvature near 0), drives on past
    the corner and does not come back within the case's 30 s."""
    case = load_case(ROOT / "test_cases" / "turn_179_left.yaml")
    path = path_of(case.path, case.controller.speed, case.controller.switch_radius)
    poses, commands = closed_loop(RegulatedPurePursuit(path, {}, case.controller.period).step, case)
    assert commands[0][3] == REASON_NONE and commands[-1][3] == REASON_GOAL
    assert max(x for x, _, _ in poses) > 0.8  # it went out along the first segment and came back
    poses, commands = closed_loop(PurePursuit(path, {}, case.controller.period).step, case)
    assert commands[0][3] == REASON_NONE and commands[-1][3] == REASON_NONE and max(x for x, _, _ in poses) > 3.0


def test_the_corner_figures_of_the_reference_page():
    """docs/reference/path-followers.md, "How they take the shipped corners": its numbers, as
    these runs give them."""
    page = " ".join((ROOT / "docs" / "reference" / "path-followers.md").read_text(encoding="utf-8").split())

    def run(cls, name):
        case = load_case(ROOT / "test_cases" / f"{name}.yaml")
        controller = cls(path_of(case.path, case.controller.speed, case.controller.switch_radius), {}, case.controller.period)
        poses, commands = closed_loop(controller.step, case)
        h = case.controller.period
        misses = [min(math.hypot(x - wx, y - wy) for x, y, _ in poses) for wx, wy in case.path[1:-1]]
        turning = sum(1 for *_, reason in commands if reason == REASON_ROTATING) * h
        return commands[-1][3] == REASON_GOAL, misses, turning, len(commands) * h

    reached, (pp_miss,), _, _ = run(PurePursuit, "turn_120_left")
    assert reached and f"pure pursuit passes {pp_miss:.2f} m from the corner" in page
    reached, (rpp_miss,), turning, _ = run(RegulatedPurePursuit, "turn_120_left")
    assert reached and f"RPP {rpp_miss:.2f} m" in page and f"{turning:.2f} s on `turn_120_left`" in page
    reached, _, turning, total = run(RegulatedPurePursuit, "turn_150_left")
    assert reached and f"{turning:.1f} s of its {total:.1f} s turning" in page
    for name in ("turn_179_left", "start_2m_off_heading_away_rotate"):
        assert not run(PurePursuit, name)[0] and run(RegulatedPurePursuit, name)[0], name
