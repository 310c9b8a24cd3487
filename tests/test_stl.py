"""STL requirements: the signals by hand, rtamt's robustness by hand, bad formulas, and the library."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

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
    data["expect"].pop("per_fidelity", None)  # the base's own bounds for the levels the probe leaves out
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


def test_a_null_formula_under_per_fidelity_is_not_judged_on_that_level_only():
    data = yaml.safe_load(TURN_060.read_text())
    data["expect"]["per_fidelity"] = {"mujoco": {"stl": {"no_reversal": None}}}
    case = parse_case(data)
    assert "no_reversal" not in dict(case.expectation_for("mujoco").stl)
    assert "no_reversal" in dict(case.expectation_for("kinematic").stl)
    assert dict(case.expectation_for("mujoco").stl)["reaches_goal"] == dict(case.expect.stl)["reaches_goal"]


@pytest.mark.parametrize(
    "where, words",
    [("expect", "only under expect.per_fidelity"), ("per_fidelity", "clears a formula expect.stl does not have")],
)
def test_a_null_formula_is_refused_where_it_clears_nothing(where, words):
    data = yaml.safe_load(TURN_060.read_text())
    if where == "expect":
        data["expect"]["stl"]["no_reversal"] = None
    else:
        data["expect"]["per_fidelity"] = {"mujoco": {"stl": {"no_such_formula": None}}}
    with pytest.raises(CaseError, match=words):
        parse_case(data)


# --- requirements that cannot fail ------------------------------------------------------------
# PROBE: the path [0,0] -> [1,0] -> [1,1] from its start, at 0.2 m/s for 30 s: 6 m of travel
# (path_distance <= 6 m, |xi1| <= 7 m: 1 m from the second segment's line x = 1 at the start).
PROBE = {
    "name": "probe",
    "description": "a probe",
    "path": [[0, 0], [1, 0], [1, 1]],
    "initial_state": {"x": 0, "y": 0, "heading": 0},
    "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
    "duration": 30,
    "fidelity": ["kinematic"],
}


def probe(stl, per_fidelity=None, **changes):
    data = json.loads(json.dumps(PROBE)) | changes
    data["expect"] = {"stl": stl} | ({"per_fidelity": per_fidelity} if per_fidelity else {})
    return data


def write(tmp_path, data):
    f = tmp_path / "probe.yaml"
    f.write_text(yaml.safe_dump(data))
    return f


@pytest.mark.parametrize(
    "formula, words",
    [
        ("always (path_distance <= 1000)", ["at least 994", "path_distance in [0, 6]", "0.2 m/s for 30 s"]),
        ("always (path_distance <= 1000 or xi1 > 3)", ["at least 994", "xi1 in [-6, 7]"]),
        ("not (always (path_distance > 1000))", ["at least 994"]),
        ("always[0:20] (path_distance <= 6.01)", ["at least 0.00999"]),
        ("always (v <= 0.2)", ["at least 0", "v in [0, 0.2]"]),
        # The verdict is robustness >= 0: a strict bound is judged as its closure, and
        # `!==` (robustness |a - b|) never fails.
        ("always (v < 0.2)", ["v in [0, 0.2]"]),
        ("always (x !== 3)", ["at least 0"]),
        ("always (abs(omega) <= 3.2)", ["omega in [-3.14159, 3.14159]"]),
        ("always (heading_error >= -3.1416)", ["heading_error in"]),
        ("always (1 <= 2)", ["reads no signal"]),
        ("(xi1 <= 0) until (always (goal_distance <= 8))", ["goal_distance in [0, 7.41421]"]),
        ("eventually (active_segment <= 1)", ["active_segment in [0, 1]"]),
        ("always (t <= 31)", ["t in [0, 30]"]),
        ("eventually[0:20] (v <= 0.2)", ["v in [0, 0.2]"]),  # [0:b] holds the start's sample
        ("always[1:2] (v <= 0.2)", ["at least 0"]),  # a sample in the window, or +inf
        ("next (v <= 0.2)", ["at least 0"]),
        ("always (path_distance - abs(x) * 0 <= 7) implies always (v >= 0)", ["at least 0"]),
    ],
)
def test_a_requirement_that_cannot_fail_is_refused(tmp_path, capsys, formula, words):
    f = write(tmp_path, probe({"near": formula}))
    assert main(["run", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert f"{f}: expect.stl.near: " in err and "can never fail" in err, err
    for w in words:
        assert w in err, err


@pytest.mark.parametrize(
    "formula",
    [
        "always (path_distance <= 5)",
        # At the reach itself: within the ranges' rounding margin, so not refused.
        "always (path_distance <= 6)",
        "eventually (path_distance <= 0.01)",
        "always (path_distance <= 1000) and always (xi1 <= 3)",
        "always (v <= 0.19)",
        "always (v > 0.1)",  # v is 0 once the goal is reached
        "always (t <= 30)",
        "always (heading_error <= 3.14)",
        "eventually[1:2] (v <= 0.2)",  # the window may hold no sample (-inf) for all the check knows
        "not (eventually (v <= 0.2))",  # can never hold: a claim (that fails), left alone
        # Cannot fail either, but intervals do not see it: pow is not bounded, and x - x is
        # bounded as the difference of two independent values in [-6, 6].
        "always (pow(v, 2) <= 1)",
        "always (x == x + 0)",
    ],
)
def test_a_requirement_that_can_fail_loads(tmp_path, formula):
    load_case(write(tmp_path, probe({"near": formula})))


def test_the_leads_example_exits_2_on_the_command_with_one_line(tmp_path, refused_on_the_command):
    f = write(tmp_path, probe({"near": "always (path_distance <= 1000)"}))
    refused_on_the_command(f, f"{f}: expect.stl.near: 'always (path_distance <= 1000)' can never fail")


BOTH = ["kinematic", "mujoco"]  # mujoco's reach: 2 x the wheels' 0.7 m/s for 30 s = 42 m


@pytest.mark.parametrize(
    "data, field",
    [
        # An override is judged on its own level.
        (
            probe(
                {"near": "always (path_distance <= 1)"},
                {"kinematic": {"stl": {"near": "always (path_distance <= 7)"}}},
                fidelity=BOTH,
            ),
            "expect.per_fidelity.kinematic.stl.near",
        ),
        # The base, where every level it is judged on cannot fail it (mujoco has its own).
        (
            probe(
                {"near": "always (path_distance <= 7)"},
                {"mujoco": {"stl": {"near": "always (path_distance <= 1)"}}},
                fidelity=BOTH,
            ),
            "expect.stl.near",
        ),
        (probe({"near": "always (path_distance <= 43)"}, fidelity=BOTH), "expect.stl.near"),
    ],
)
def test_a_requirement_that_cannot_fail_on_the_levels_it_is_judged_on_is_refused(tmp_path, capsys, data, field):
    f = write(tmp_path, data)
    assert main(["run", str(f)]) == 2
    err = capsys.readouterr().err
    assert f"{f}: {field}: " in err and "can never fail" in err, err


@pytest.mark.parametrize(
    "data",
    [
        # 7 m cannot fail on kinematic (6 m) but can on mujoco (42 m).
        probe({"near": "always (path_distance <= 7)"}, fidelity=BOTH),
        # The base's vacuous formula is judged nowhere: each level replaces it.
        probe(
            {"near": "always (path_distance <= 1000)"},
            {level: {"stl": {"near": "always (path_distance <= 1)"}} for level in BOTH},
            fidelity=BOTH,
        ),
        # mujoco-ideal with an unsaturated turn rate: nothing bounds its travel.
        probe({"near": "always (path_distance <= 1e5)"}, fidelity=["mujoco-ideal"])
        | {"controller": PROBE["controller"] | {"omega_max": None}},
    ],
)
def test_a_requirement_that_can_fail_on_some_level_loads(tmp_path, data):
    load_case(write(tmp_path, data))


def test_every_shipped_stl_requirement_can_fail():
    with_stl = [f for f in case_files(SHIPPED_CASES) if "stl" in f.read_text()]
    assert len(with_stl) >= 5
    for f in with_stl:
        load_case(f)


# Random formulas over x and v, built from every operator rtamt's offline monitor evaluates.
# Time bounds are multiples of PERIOD; traces are short, so that windows pass their ends.
PERIOD = 0.01
TERMS = ["x", "v", "abs(x)", "x + v", "2 * v", "x - v", "x * v", "x / 2", "sqrt(v)", "exp(v)", "pow(v, 2)"]
COMPARE = ["<=", "<", ">=", ">", "==", "!=="]
WINDOWS = ["", "[0:0.02]", "[0:0.1]", "[0.01:0.03]", "[0.03:0.05]"]
UNARY = ["not", "always", "eventually", "historically", "once", "next", "prev", "rise", "fall"]
TIMED = ["always", "eventually", "historically", "once"]
BINARY = ["and", "or", "implies", "iff", "xor"]
TIMED_BINARY = ["until", "since", "unless"]


def formulas(constants):
    atom = st.builds(lambda t, op, c: f"{t} {op} {c}", st.sampled_from(TERMS), st.sampled_from(COMPARE), constants)

    def grow(inner):
        return st.one_of(
            st.builds(lambda op, f: f"{op} ({f})", st.sampled_from(UNARY), inner),
            st.builds(lambda op, w, f: f"{op}{w} ({f})", st.sampled_from(TIMED), st.sampled_from(WINDOWS), inner),
            st.builds(lambda a, op, b: f"({a}) {op} ({b})", inner, st.sampled_from(BINARY), inner),
            st.builds(
                lambda a, op, w, b: f"({a}) {op}{w or '[0:0.05]' if op == 'unless' else w} ({b})",
                inner,
                st.sampled_from(TIMED_BINARY),
                st.sampled_from(WINDOWS),
                inner,
            ),
        )

    return st.recursive(atom, grow, max_leaves=5)


X_RANGE, V_RANGE = (-1.0, 2.0), (0.0, 0.5)


@settings(max_examples=150, deadline=None)
@given(
    formula=formulas(st.sampled_from([-1.0, 0.0, 0.25, 0.5, 1.0, 2.0, 3.0])),
    trace=st.lists(st.tuples(st.floats(*X_RANGE), st.floats(*V_RANGE)), min_size=2, max_size=9),
)
def test_the_robustness_range_holds_rtamts_value_at_every_sample(formula, trace):
    """Against rtamt itself: on traces within the ranges, every sample's robustness (not only
    t = 0's) lies within the interval the check computes, near the trace's ends too."""
    from harness.requirements.stl import _compiled, _evaluate, _period_ns
    from harness.requirements.vacuity import node_range

    try:
        spec = _compiled(formula, _period_ns(PERIOD))
    except FormulaError:
        return  # a value, not a requirement (e.g. `x xor v`)
    lo, hi = node_range(spec.ast.specs[-1], {"x": X_RANGE, "v": V_RANGE})
    n = len(trace)
    data = {name: [0.0] * n for name in SIGNALS} | {"time": [k * PERIOD for k in range(n)]}
    data["x"] = [p[0] for p in trace]
    data["v"] = [p[1] for p in trace]
    try:
        values = [value for _, value in _evaluate(spec, data)]
    except (ValueError, OverflowError, ZeroDivisionError):
        return  # the monitor's own arithmetic failed (no verdict at all)
    # NaN (inf - inf, e.g. iff of two empty windows) is no verdict: the criterion refuses a
    # robustness that is not finite, and min/max pass it on or drop it for the other operand.
    for value in values:
        assert math.isnan(value) or lo <= value <= hi, (formula, trace, (lo, hi), values)


# Formulas over a run's real signals, each constant placed relative to the signal's range on
# the case (below, within, at or beyond it) so that many of them cannot fail.
RUN_SIGNALS = [
    "path_distance",
    "xi1",
    "v",
    "omega",
    "goal_distance",
    "progress",
    "heading_error",
    "t",
    "x",
    "theta",
    "progress_rate",
]


def formula_trees():
    atom = st.tuples(
        st.just("atom"),
        st.sampled_from(RUN_SIGNALS),
        st.sampled_from(COMPARE[:4]),
        st.sampled_from([-0.5, 0.0, 0.3, 0.9, 1.0, 1.2]),
    )

    def grow(inner):
        return st.one_of(
            st.tuples(
                st.just("unary"), st.sampled_from(["not", "always", "eventually", "always[0:1]", "eventually[0.5:2]"]), inner
            ),
            st.tuples(st.just("binary"), st.sampled_from(["and", "or", "implies", "until", "until[0:1]"]), inner, inner),
        )

    return st.recursive(atom, grow, max_leaves=4)


def render(tree, ranges) -> str:
    kind = tree[0]
    if kind == "atom":
        _, name, op, frac = tree
        lo, hi = ranges.get(name, (-10.0, 10.0))
        lo, hi = max(lo, -10.0), min(hi, 10.0)
        return f"{name} {op} {lo + frac * (hi - lo):.6f}" if op in ("<=", "<") else f"{name} {op} {hi - frac * (hi - lo):.6f}"
    if kind == "unary":
        return f"{tree[1]} ({render(tree[2], ranges)})"
    return f"({render(tree[2], ranges)}) {tree[1]} ({render(tree[3], ranges)})"


@settings(max_examples=40, deadline=None)
@given(
    tree=formula_trees(),
    turn=st.floats(-170, 170),
    start=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-3.2, 3.2)),
    speed=st.floats(0.05, 1.0),
    duration=st.floats(0.5, 6.0),
    corner=st.sampled_from(["none", "rotate", "arc"]),
)
def test_no_kinematic_run_breaks_a_requirement_the_check_refuses(tree, turn, start, speed, duration, corner):
    """Soundness on real runs: on random corner cases, the run's robustness lies within the
    interval the check computes, so a formula it refuses (its low end >= 0) holds."""
    from harness.cases.loader import signal_ranges
    from harness.requirements.vacuity import robustness_range

    a = math.radians(turn)
    data = json.loads(json.dumps(PROBE))
    data.update(
        path=[[-1.0, 0.0], [0.0, 0.0], [math.cos(a), math.sin(a)]],
        duration=duration,
        initial_state={"x": start[0], "y": start[1], "heading": start[2]},
        expect={"goal_reached": True},
    )
    data["controller"].update(speed=speed, corner=corner)
    case = parse_case(data, "random.yaml")
    ranges = signal_ranges(case, "kinematic")
    formula = render(tree, ranges)
    lo, hi = robustness_range(formula, ranges, case.controller.period)
    result = run_case(case, "kinematic")
    assume(len(result.trajectory.t) > 1)  # a run that ends where it starts: see the next test
    signals = run_signals(case.segments, result.trajectory)
    for name, (low, high) in ranges.items():
        assert low <= signals[name].min() and signals[name].max() <= high, name
    rho = robustness(formula, signals, case.controller.period)
    assert lo <= rho <= hi, (formula, lo, rho, hi)
    event("refused" if lo >= 0.0 else "loads")
    if lo >= 0.0:
        assert rho >= 0.0


def test_a_run_of_a_single_sample_is_reported_not_a_traceback(tmp_path, capsys):
    # It starts within the goal's switch circle: the run ends at step 0, which rtamt cannot monitor.
    data = probe({"near": "always (path_distance <= 0.5)"}, path=[[0, 0], [1, 0]], initial_state={"x": 1, "y": 0, "heading": 0})
    assert main(["run", str(write(tmp_path, data))]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1 and "single sample" in err, err


# --- the numpy monitor against rtamt ---------------------------------------------------------


def both_monitors(formula: str, signals, period: float):
    """(rtamt's robustness, the numpy monitor's) at t = 0, each as its repr (a float's repr is its
    value exactly, the sign of a zero included) or its exception's type; the numpy one None where
    it leaves the formula or the trace to rtamt."""
    from harness.requirements.stl import _compiled, _NotCovered, _numpy_monitor, _period_ns, rtamt_robustness

    def outcome(f):
        try:
            return repr(f())
        except _NotCovered:
            return None
        except Exception as exc:  # noqa: BLE001 - the monitors must fail alike
            return type(exc).__name__

    spec = _compiled(formula, _period_ns(period))
    monitor = _numpy_monitor(formula, _period_ns(period))
    fast = None if monitor is None else outcome(lambda: monitor.robustness(signals))
    return outcome(lambda: rtamt_robustness(spec, signals)), fast


def shipped_requirements():
    """(where, formula, a run's signals, its period): every shipped case's expect.stl on its
    kinematic run, and every falsification's formula on runs at the centre and corners of its box."""
    from harness.falsify.problem import load_problem
    from harness.falsify.search import Objective

    for f in case_files(SHIPPED_CASES):
        case = load_case(f)
        stl = dict(case.expect.stl or ())
        for level in case.fidelity:
            stl.update(dict(case.expectation_for(level).stl or ()))
        if stl:
            tr = run_case(case).trajectory
            for key, formula in stl.items():
                yield f"{f.name}: {key}", formula, run_signals(case.segments, tr), tr.period
    for f in sorted((ROOT / "falsification").glob("*.yaml")):
        problem = load_problem(f)
        if problem.requirement.formula is None:
            continue
        objective = Objective(problem, 0)
        d = len(problem.space)
        for i, u in enumerate([np.full(d, 0.5), np.zeros(d), np.ones(d), np.linspace(0.1, 0.9, d)]):
            case = objective.scenario(problem.params(u), i).case
            tr = run_case(case, problem.fidelity).trajectory
            yield f"{f.name}[{i}]", problem.requirement.formula, run_signals(case.segments, tr), tr.period


def test_the_numpy_monitor_covers_every_shipped_requirement_with_rtamts_bits():
    seen = set()
    for where, formula, signals, period in shipped_requirements():
        ref, fast = both_monitors(formula, signals, period)
        assert fast is not None, (where, formula)  # covered: the shipped library does not wait for rtamt
        assert fast == ref, (where, formula)
        seen.add(formula)
    assert len(seen) >= 7


VALUES = [0.0, -0.0, 0.0, 0.5, -0.5, 1.0, 2.0, 0.25, math.inf, -math.inf]
ANY_TERMS = TERMS + ["x / v", "-x", "abs(x - v)", "(x + v) / (v - 2)", "0", "1.5"]
ANY_WINDOWS = WINDOWS + ["[0:0]", "[0.02:0.02]", "[0:0.08]", "[0:0.3]"]


def random_formula(rng, depth: int) -> str:
    """A formula over x and v of every operator rtamt's offline monitor evaluates."""
    if depth == 0 or rng.random() < 0.25:
        return f"{rng.choice(ANY_TERMS)} {rng.choice(COMPARE)} {rng.choice(['-1.0', '0.0', '-0.0', '0.5', '1.0', '3'])}"
    kind = rng.random()
    if kind < 0.3:
        return f"{rng.choice(UNARY)} ({random_formula(rng, depth - 1)})"
    if kind < 0.6:
        return f"{rng.choice(TIMED)}{rng.choice(ANY_WINDOWS)} ({random_formula(rng, depth - 1)})"
    if kind < 0.9:
        return f"({random_formula(rng, depth - 1)}) {rng.choice(BINARY)} ({random_formula(rng, depth - 1)})"
    return f"({random_formula(rng, depth - 1)}) {rng.choice(['until', 'since'])} ({random_formula(rng, depth - 1)})"


def random_trace(rng, n: int, nan: bool) -> np.ndarray:
    """Values that tie (0.0 and -0.0 among them), infinities, a NaN now and then, and others."""
    pool = VALUES + ([math.nan] if nan else [])
    return np.array([rng.choice(pool) if rng.random() < 0.6 else round(rng.uniform(-2, 2), 2) for _ in range(n)])


@pytest.mark.parametrize("seed", range(4))
def test_the_numpy_monitor_gives_rtamts_bits_on_random_formulas_and_traces(seed):
    """Either the numpy monitor leaves the formula or the trace to rtamt, or it gives rtamt's
    value bit for bit, or fails as rtamt does; traces are short and long against the windows."""
    import random

    rng = random.Random(seed)
    compared = zeros = 0
    for _ in range(1000):
        formula = random_formula(rng, rng.randint(1, 4))
        try:
            check_formula(formula, PERIOD)
        except Exception:  # noqa: BLE001 - not a requirement, or rtamt fails on the probe trace
            continue
        n = rng.randint(2, 40)
        signals = made_signals(PERIOD, x=random_trace(rng, n, rng.random() < 0.2), v=random_trace(rng, n, rng.random() < 0.2))
        ref, fast = both_monitors(formula, signals, PERIOD)
        if fast is not None:
            assert fast == ref, (formula, signals["x"].tolist(), signals["v"].tolist())
            compared += 1
            zeros += ref in ("0.0", "-0.0")
    assert compared >= 250 and zeros >= 10


@pytest.mark.parametrize(
    "formula, x, expected",
    [
        # Python's min keeps the first of equal values, so the sign of a zero is the first zero's.
        ("always (x >= 0)", [0.0, -0.0], "0.0"),
        ("always (x >= 0)", [-0.0, 0.0], "-0.0"),
        ("always (x >= 0)", [1.0, -0.0, 0.0], "-0.0"),
        ("eventually (x >= 0)", [-1.0, 0.0, -0.0], "0.0"),
        ("eventually (x >= 0)", [-1.0, -0.0, 0.0], "-0.0"),
        ("historically (x >= 0)", [1.0, -0.0, 0.0], "1.0"),
        ("always (historically (x >= 0))", [1.0, -0.0, 0.0], "-0.0"),
        ("always (historically (x >= 0))", [1.0, 0.0, -0.0], "0.0"),
        ("always[0:0.02] (x >= 0)", [3.0, -0.0, 0.0, 1.0], "-0.0"),
        ("eventually[0.01:0.02] (x >= 0)", [5.0, -0.0, 0.0, 1.0, 9.0], "-0.0"),
        ("(x >= 0) and (x >= 0)", [-0.0, 1.0], "-0.0"),
        # min(l, r) is r only when r < l: the left operand's NaN stays, the right one's does not.
        ("(x >= 0) and (v >= 0)", [math.nan, 1.0], "nan"),
        ("(v >= 0) and (x >= 0)", [math.nan, 1.0], "0.0"),
    ],
)
def test_the_numpy_monitor_picks_the_zero_and_the_nan_rtamt_picks(formula, x, expected):
    signals = made_signals(x=x)
    ref, fast = both_monitors(formula, signals, 0.01)
    assert ref == fast == expected


def test_what_the_numpy_monitor_leaves_to_rtamt():
    from harness.requirements.stl import _numpy_monitor, _period_ns

    ns = _period_ns(0.01)
    for formula in ("(x >= 0) until (v >= 1)", "always (next (x >= 0))", "always (sqrt(v) <= 2)", "always[0:1] x"):
        assert _numpy_monitor(formula, ns) is None, formula
    # covered formulas, with traces it gives back: a NaN into a running min, a division by zero
    assert both_monitors("always (x >= 0)", made_signals(x=[1.0, math.nan, 2.0]), 0.01) == ("1.0", None)
    divided = made_signals(x=[1.0, 1.0], v=[1.0, -1.0])
    # rtamt raises ZeroDivisionError there: the harness names it UndefinedRobustness, a failing criterion
    assert both_monitors("always (x / (v + 1) >= 0)", divided, 0.01) == ("UndefinedRobustness", None)
    assert robustness("always (x >= 0)", made_signals(x=[1.0, math.nan, 2.0]), 0.01) == 1.0  # rtamt's, by way of rtamt


def test_a_zero_takes_the_sign_of_the_zero_a_scan_keeps():
    """The running min / max leaves the sign of a zero result to `_zero_signs` (numpy's accumulate
    happens to keep the current operand on a tie, as Python's scan does, but promises nothing)."""
    from harness.requirements.stl import _zero_signs

    values = np.array([2.0, -0.0, 1.0, 0.0, 3.0])
    out = np.array([0.0, 0.0, 0.0, -0.0, 3.0])
    _zero_signs(out, values, np.arange(5), first_after=True)  # the first zero from each sample on
    assert [repr(v) for v in out.tolist()] == ["-0.0", "-0.0", "0.0", "0.0", "3.0"]
    out = np.array([2.0, 0.0, 0.0, -0.0, 0.0])
    _zero_signs(out, values, np.arange(5), first_after=False)  # the last zero up to each sample
    assert [repr(v) for v in out.tolist()] == ["2.0", "-0.0", "-0.0", "0.0", "0.0"]
