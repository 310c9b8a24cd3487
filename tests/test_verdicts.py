"""Verdicts that cannot be fooled: margins whose sign is the result, missed waypoints, the stop."""

import math
from dataclasses import replace

import numpy as np
import pytest

from harness.backends import make_controller
from harness.cases.loader import SHIPPED_CASES, Expectation, case_files, load_case, parse_case
from harness.core.metrics import DIRECTIONS, Criterion, evaluate, judge, population_criteria
from harness.plants import make_plant
from harness.sim.runner import run_case, simulate


def zigzag(turn_deg: float, leg: float, n_legs: int) -> list[list[float]]:
    """A zig-zag of `n_legs` legs of `leg` m, turning by +-`turn_deg` at each waypoint."""
    pts = [[0.0, 0.0]]
    for i in range(n_legs):
        h = math.radians(turn_deg / 2 if i % 2 == 0 else -turn_deg / 2)
        x, y = pts[-1]
        pts.append([x + leg * math.cos(h), y + leg * math.sin(h)])
    return pts


def missing_zigzag(**expect):
    """The issue's example: 0.3 m legs, +-70 deg, 0.3 m/s, r = 0.05: waypoint 2 passed 4.6 mm outside."""
    data = {
        "name": "missing_zigzag",
        "description": "probe",
        "path": zigzag(70.0, 0.3, 39),
        "initial_state": {"x": 0.0, "y": 0.0, "heading": math.radians(35.0)},
        "controller": {"k1": 2, "k2": 2.84, "speed": 0.3, "switch_radius": 0.05},
        "duration": 60,
        "fidelity": ["kinematic"],
        "expect": expect,
    }
    return parse_case(data)


def test_the_missed_zigzag_is_reported_missed_and_the_old_verdict_fails():
    old = ["forward", "forward"] + ["not_reached"] * 37  # what the harness used to say
    result = run_case(missing_zigzag(directions=old))
    assert not result.passed
    seg = result.metrics.segments[1]
    assert seg.direction == "missed"
    assert seg.closest_approach == pytest.approx(0.0546, abs=2e-4)
    assert [s.direction for s in result.metrics.segments[2:]] == ["not_reached"] * 37
    assert result.metrics.waypoints_entered == 1 and result.metrics.first_waypoint_not_entered == 2
    assert "waypoint 2 unreachable" in result.metrics.stop_reason
    assert result.trajectory.t[-1] < 3.0  # stopped at once, not after 60 s of driving on


def test_the_stop_is_sound_the_unstopped_run_never_enters_the_circle():
    case = missing_zigzag(directions=["forward", "missed"] + ["not_reached"] * 37)
    plant, controller = make_plant(case, "kinematic"), make_controller(case, "python")
    traj = simulate(plant, controller, case.duration)  # no stop predicate: 60 s
    assert traj.stop_reason is None and traj.active.max() == 1 and traj.goal_step is None
    ex, ey = case.segments[1].end
    assert min(math.hypot(x - ex, y - ey) for x, y in zip(traj.x, traj.y)) > 0.05
    full = evaluate(case.segments, traj, 0.05)
    stopped = run_case(case).metrics
    assert [s.direction for s in full.segments] == [s.direction for s in stopped.segments]
    assert full.segments[1].closest_approach == pytest.approx(stopped.segments[1].closest_approach)
    assert full.max_path_distance > 10.0  # 17 m along the extended line: the path distance shows it


def fooling_expectations(metrics):
    """Expectations that each criterion both holds and fails under, around what the run did."""
    n = len(metrics.segments)
    yield Expectation(goal_reached=True, waypoints="all")
    yield Expectation(goal_reached=False)
    for d in DIRECTIONS:
        yield Expectation(directions=(d,) * n)
    yield Expectation(directions=(("forward", "reversed"),) * n)
    for k in range(n + 1):
        yield Expectation(waypoints=k)
    for scale in (0.5, 2.0):
        yield Expectation(
            max_deviation=(metrics.max_deviation or 0.01) * scale,
            max_path_distance=metrics.max_path_distance * scale,
            time_to_goal_max=(metrics.time_to_goal or 10.0) * scale,
        )


@pytest.mark.parametrize("path", case_files(SHIPPED_CASES), ids=lambda p: p.stem)
def test_every_margin_in_the_library_has_the_sign_of_its_result(path):
    """On kinematic, every shipped case judged against expectations it meets and ones it
    does not: no margin is zero and its sign is the result (Criterion refuses a contradiction;
    the MuJoCo levels go through the same Criterion in their case items)."""
    case = load_case(path)
    result = run_case(case, "kinematic")
    criteria = list(result.criteria)
    for expect in fooling_expectations(result.metrics):
        criteria += judge(expect, result.metrics, case.controller.speed)
    assert {c.passed for c in criteria} == {True, False}
    for c in criteria:
        assert c.margin != 0.0 and (c.margin > 0) == c.passed, c


def crit(name, passed, margin):
    return Criterion(name, "x", "y", passed, margin)


def test_a_population_holds_on_the_share_it_asks_for_with_the_margin_of_the_deciding_seed():
    margins = [0.3, -0.1, 0.2, -0.4]  # seeds 0..3: two hold
    per_seed = [[crit("c", m > 0, m)] for m in margins]
    (all_of,) = population_criteria(per_seed)
    assert not all_of.passed and all_of.fraction == 0.5 and all_of.margin == -0.4  # the worst seed
    (half,) = population_criteria(per_seed, 0.5)
    assert half.passed and half.margin == 0.2  # the 2nd best: one seed fewer holding and it fails
    (three,) = population_criteria(per_seed, 0.75)
    assert not three.passed and three.margin == -0.1
    assert "on >= 3 of 4" in three.expected


def test_a_population_writes_yes_and_no_as_a_case_file_does():
    runs = [[Criterion("goal_reached", True, actual, actual, 0.1 if actual else -0.1)] for actual in (True, False, True)]
    (goal,) = population_criteria(runs, 0.6)
    assert goal.actual == "false | true" and goal.expected == "true (on >= 2 of 3)"


def test_a_population_refuses_runs_with_different_criteria():
    with pytest.raises(ValueError, match="different criteria"):
        population_criteria([[crit("a", True, 1.0)], [crit("b", True, 1.0)]])


FIELD_90 = [SHIPPED_CASES / "turn_090_left_exact.yaml", SHIPPED_CASES / "turn_090_right_exact.yaml"]


def with_seed(case, seed):
    plant = {k: v for k, v in case.plant.items() if k != "seeds"}
    return replace(case, plant={**plant, "seed": seed})


@pytest.mark.parametrize("path", FIELD_90, ids=lambda p: p.stem)
def test_each_seed_of_a_population_is_the_run_plant_seed_gives(path):
    """Seeds 0 and 1 (one of each outcome at 90 deg): the population's per-seed runs are the
    runs `plant.seed` gives, to the bit; so the population of 0-7 passing is seeds 0-7 passing."""
    case = load_case(path)
    assert case.plant["seeds"] == 8
    population = run_case(case, "mujoco-field")
    assert [seed for seed, _ in population.population] == list(range(8))
    outcomes = {r.metrics.goal_reached for _, r in population.population}
    assert outcomes == {True, False}  # a coin toss, as measured: both sides occur
    for _, r in population.population:
        # Condition (32) on the heading the controller saw decides the boundary, seed by seed. The
        # gyro reports the heading in 0.01 deg steps, so a robot still on its first line sees a
        # heading of 0.00 deg and an error of exactly 90 deg (margin 0): the boundary itself, where
        # the condition decides nothing and both outcomes occur (measured); it decides every other seed.
        second = r.metrics.segments[1]
        if second.heading_margin_deg != 0.0:
            assert (second.heading_margin_deg > 0) == (second.direction == "forward") == (second.predicted_direction == "forward")
    for seed in (0, 1):
        single = run_case(with_seed(case, seed), "mujoco-field")
        member = population.population[seed][1]
        assert single.passed and not single.population
        assert np.array_equal(single.trajectory.x, member.trajectory.x)
        assert [c.as_dict() for c in single.criteria] == [c.as_dict() for c in member.criteria]


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("path", FIELD_90, ids=lambda p: p.stem)
def test_the_90_degree_cases_pass_for_every_seed_set_through_plant_seed(path, seed):
    # 16 runs of 15-30 simulated s: about 8 s in all (0.5 s a run, measured on a loaded machine).
    assert run_case(with_seed(load_case(path), seed), "mujoco-field").passed


def test_an_overshoot_to_the_other_side_fails_the_lateral_offset_case():
    case = load_case(SHIPPED_CASES / "straight_lateral_offset.yaml")
    assert run_case(case).passed
    # k2 = 1 < 2 sqrt(k1): underdamped, so the robot crosses the line before settling.
    swinging = replace(case, controller=replace(case.controller, k2=1.0))
    result = run_case(swinging)
    by_name = {c.name: c for c in result.criteria}
    assert not by_name["stl.no_overshoot"].passed and by_name["stl.no_overshoot"].margin < 0
    assert by_name["max_deviation"].passed  # the old bound alone was fooled: the start is the largest offset


def corner_case(turn_deg: float, leg_out: float, speed: float):
    h = math.radians(turn_deg)
    data = {
        "name": "corner",
        "description": "probe",
        "path": [[0.0, 0.0], [1.5, 0.0], [1.5 + leg_out * math.cos(h), leg_out * math.sin(h)]],
        "initial_state": {"x": 0.0, "y": 0.0, "heading": 0.0},
        "controller": {"k1": 2, "k2": 2.84, "speed": speed, "switch_radius": 0.05},
        "duration": 30,
        "fidelity": ["kinematic"],
        "expect": {},
    }
    return parse_case(data)


def test_the_frontier_in_the_readme_at_half_a_metre_per_second():
    """README's frontier (campaigns/missed_frontier.yaml): with a 0.5 m outgoing leg at 0.5 m/s,
    29 deg is the smallest whole-degree turn that misses; at 0.2 m/s nothing below 90 deg does."""
    below, at = run_case(corner_case(28, 0.5, 0.5)).metrics, run_case(corner_case(29, 0.5, 0.5)).metrics
    assert below.goal_reached and [s.direction for s in at.segments] == ["forward", "missed"]
    assert at.segments[1].closest_approach > 0.05 > below.segments[1].closest_approach
    assert run_case(corner_case(89, 0.5, 0.2)).metrics.goal_reached
