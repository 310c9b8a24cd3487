"""STL requirements: the signals by hand, rtamt's robustness by hand, bad formulas, and the library."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from harness.cases.loader import SHIPPED_CASES, case_files, load_case, parse_case
from harness.cli.main import main
from harness.core.geometry import build_segments
from harness.core.metrics import Trajectory, distance_to_polyline
from harness.core.signals import SIGNALS, run_signals
from harness.errors import CaseError
from harness.requirements.stl import FormulaError, check_formula, robustness
from harness.sim.runner import run_case

ROOT = Path(__file__).resolve().parent.parent
TURN_060 = ROOT / "test_cases" / "turn_060_left.yaml"


def made_signals(period=0.01, **columns):
    """Every signal zero except `columns`, one sample per step."""
    n = len(next(iter(columns.values())))
    out = {name: np.zeros(n) for name in SIGNALS}
    out["t"] = np.arange(n) * period
    out.update({k: np.asarray(v, dtype=float) for k, v in columns.items()})
    return out


X = [0.0, 0.2, 0.5, 1.2, 0.9, 0.4]


def test_rtamt_robustness_equals_the_hand_computed_value():
    s = made_signals(x=X)
    # always over steps 0..2: min(1 - 0, 1 - 0.2, 1 - 0.5) = 0.5; eventually over steps 3..5:
    # max(1.2 - 1, 0.9 - 1, 0.4 - 1) = 0.2; the conjunction takes the least: 0.2.
    assert robustness("always[0:0.02] (x <= 1) and eventually[0.03:0.05] (x >= 1)", s, 0.01) == pytest.approx(0.2)
    assert robustness("always (x <= 1)", s, 0.01) == pytest.approx(-0.2)  # 1 - max x = 1 - 1.2
    assert robustness("not (eventually (x >= 1.5))", s, 0.01) == pytest.approx(0.3)  # -(max x - 1.5)
    # The same bound in seconds covers half the samples at twice the period: steps 0..1 only.
    assert robustness("always[0:0.02] (x <= 0.3)", made_signals(0.02, x=X), 0.02) == pytest.approx(0.1)


def test_a_formula_evaluates_the_same_twice():
    # The parsed monitor is cached: an evaluation must not leave state behind for the next.
    f = "eventually (x >= 1)"
    first = robustness(f, made_signals(x=X), 0.01)
    assert robustness(f, made_signals(x=[0.0, 0.1]), 0.01) == pytest.approx(-0.9)
    assert robustness(f, made_signals(x=X), 0.01) == first == pytest.approx(0.2)


@pytest.mark.parametrize(
    "formula, words",
    [
        ("always (path_dist <= 0.1)", ["unknown signal 'path_dist'", "did you mean 'path_distance'"]),
        ("always (x <=", ["does not parse"]),
        ("eventually[0:0.015] (x >= 1)", ["time bound", "control period"]),
        ("xi1", ["is a value, not a requirement"]),
        ("abs(xi1) + 1", ["is a value, not a requirement"]),
    ],
)
def test_bad_formulas_are_refused(formula, words):
    with pytest.raises(FormulaError) as err:
        check_formula(formula, 0.01)
    for w in words:
        assert w in str(err.value)


def case_with_stl(tmp_path, stl, src=TURN_060):
    data = yaml.safe_load(src.read_text())
    data["name"] = "stl_probe"
    data["fidelity"] = ["kinematic"]
    data["expect"]["stl"] = stl
    f = tmp_path / "probe.yaml"
    f.write_text(yaml.safe_dump(data))
    return f


@pytest.mark.parametrize(
    "stl, field",
    [
        ({"near": "always (path_dist <= 0.1)"}, "expect.stl.near"),
        ({"near": "always (x <= "}, "expect.stl.near"),
        ({"near": 3}, "expect.stl.near"),
        ({"bad-key": "always (x <= 1)"}, "expect.stl"),
    ],
)
def test_a_bad_formula_in_a_case_exits_2_naming_the_file_and_key(tmp_path, capsys, stl, field):
    f = case_with_stl(tmp_path, stl)
    assert main(["run", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"{f}: {field}" in err


def test_a_bound_the_level_period_does_not_divide_is_refused_at_run_time(tmp_path):
    # mujoco-field runs the controller at 50 Hz whatever controller.period says.
    case = load_case(case_with_stl(tmp_path, {"soon": "always[0:0.01] (path_distance <= 1)"}))
    from harness.sim.runner import requirement_criteria

    traj = run_case(case).trajectory
    slow = Trajectory(0.02, traj.t * 2, traj.x, traj.y, traj.theta, traj.v, traj.omega, traj.active, traj.goal_step)
    with pytest.raises(CaseError, match=r"expect\.stl\.soon: at a control period of 0\.02 s"):
        requirement_criteria(case, case.expect.stl, slow)


def test_a_time_window_beyond_the_run_is_refused_not_judged(tmp_path, capsys):
    # turn_060_left reaches its goal at 15.3 s; rtamt's robustness over [40, 50] s is -inf.
    f = case_with_stl(tmp_path, {"late": "eventually[40:50] (x >= 0)"})
    assert main(["run", str(f)]) == 2
    err = capsys.readouterr().err
    assert "expect.stl.late" in err and "before the formula's time window" in err


def test_a_wrong_stl_expectation_fails_the_run(tmp_path, capsys):
    f = case_with_stl(
        tmp_path, {"reaches_goal": "eventually (goal_distance <= 0.05)"}, ROOT / "test_cases" / "turn_120_left.yaml"
    )
    assert main(["run", str(f), "--json", "-"]) == 1
    import json

    (run,) = json.loads(capsys.readouterr().out)
    (c,) = [c for c in run["criteria"] if c["name"] == "stl.reaches_goal"]
    assert not c["passed"] and c["margin"] < 0
    # The robot never comes nearer the goal than 1.299 m - 0.05 m (it reverses away on segment 1).
    assert c["margin"] == pytest.approx(-1.249038, abs=1e-3)


def test_signals_by_hand():
    segs = build_segments([[0, 0], [1, 0], [1, 1]])
    traj = Trajectory(
        period=0.5,
        t=np.array([0.0, 0.5, 1.0, 1.5]),
        x=np.array([0.0, 0.5, 0.98, 1.1]),
        y=np.array([0.1, -0.2, 0.3, 0.5]),
        theta=np.array([0.1, 0.0, math.pi / 2, 2 * math.pi + math.pi / 2 + 0.25]),
        v=np.array([0.2, 0.2, 0.2, 0.2]),
        omega=np.array([0.0, 1.0, 0.0, 0.0]),
        active=np.array([0, 0, 1, 1]),
        goal_step=None,
    )
    s = run_signals(segs, traj)
    assert set(s) == set(SIGNALS)
    np.testing.assert_allclose(s["xi1"], [0.1, -0.2, 0.02, -0.1])  # left of +x is +y; left of +y is -x
    np.testing.assert_allclose(s["heading_error"], [0.1, 0.0, 0.0, 0.25])  # wrapped to (-pi, pi]
    np.testing.assert_allclose(s["progress"], [0.0, 0.5, 0.3, 0.5])
    # Over each step along the segment active at its start; the last repeats (no goal).
    np.testing.assert_allclose(s["progress_rate"], [1.0, 0.96, 0.4, 0.4])
    np.testing.assert_allclose(s["path_distance"], [0.1, 0.2, 0.02, 0.1])
    np.testing.assert_allclose(
        s["goal_distance"], [math.hypot(1, 0.9), math.hypot(0.5, 1.2), math.hypot(0.02, 0.7), math.hypot(0.1, 0.5)]
    )
    np.testing.assert_allclose(s["active_segment"], [0, 0, 1, 1])
    np.testing.assert_allclose(s["segments_left"], [1, 1, 0, 0])
    stopped = run_signals(segs, Trajectory(**{**traj.__dict__, "goal_step": 3}))
    assert stopped["progress_rate"][-1] == 0.0  # at the goal the robot stands


def test_polyline_distance_takes_the_nearest_segment_and_its_ends():
    segs = build_segments([[0, 0], [1, 0], [1, 1]])
    d = distance_to_polyline(segs, np.array([-0.3, 2.0, 0.5, 1.5]), np.array([0.4, 2.0, 0.4, 0.5]))
    np.testing.assert_allclose(d, [0.5, math.hypot(1, 1), 0.4, 0.5])


def library_runs():
    for f in case_files(SHIPPED_CASES):
        case = load_case(f)
        yield case, run_case(case, "kinematic")


def test_every_stl_criterion_of_the_library_has_a_margin_whose_sign_is_its_verdict():
    seen = 0
    for case, result in library_runs():
        for c in result.criteria:
            if c.name.startswith("stl."):
                seen += 1
                assert c.passed == (c.margin >= 0), (case.name, c)
                assert c.passed, (case.name, c)  # the library's cases hold
    assert seen >= 10


REACHES_GOAL = "eventually ((segments_left < 0.5) and (goal_distance <= {r!r}))"


def test_rtamt_agrees_with_the_metrics_over_the_library():
    # Over every shipped case: the goal formula holds exactly when the metrics say the goal was
    # reached, and "always (path_distance <= b)" has robustness b - max.
    for case, result in library_runs():
        r = case.controller.switch_radius
        s = run_signals(case.segments, result.trajectory)
        rho_goal = robustness(REACHES_GOAL.format(r=r), s, result.trajectory.period)
        assert (rho_goal >= 0) == result.metrics.goal_reached, case.name
        rho_path = robustness("always (path_distance <= 0.3)", s, result.trajectory.period)
        assert rho_path == pytest.approx(0.3 - float(np.max(s["path_distance"])), abs=1e-12), case.name


def test_goal_distance_alone_is_fooled_by_a_path_that_ends_near_its_start():
    # turn_179_left ends 0.026 m from where it starts: "eventually (goal_distance <= r)" holds at
    # t = 0 though the robot reverses and never reaches the goal; with segments_left it fails.
    case = load_case(SHIPPED_CASES / "turn_179_left.yaml")
    result = run_case(case)
    s = run_signals(case.segments, result.trajectory)
    assert not result.metrics.goal_reached
    assert robustness("eventually (goal_distance <= 0.05)", s, 0.01) > 0
    assert robustness(REACHES_GOAL.format(r=0.05), s, 0.01) < 0


def test_per_fidelity_stl_replaces_by_key():
    data = yaml.safe_load(TURN_060.read_text())
    data["expect"]["per_fidelity"] = {"mujoco": {"stl": {"no_reversal": "always (progress_rate >= -0.05)"}}}
    case = parse_case(data)
    merged = dict(case.expectation_for("mujoco").stl)
    assert merged["no_reversal"] == "always (progress_rate >= -0.05)"
    assert merged["reaches_goal"] == dict(case.expect.stl)["reaches_goal"]
