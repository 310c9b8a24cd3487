"""A case judged over the robots its `plant.uncertain` draws (harness.cases.uncertainty,
harness.sim.population): the design, the population's verdict, one robot re-run alone, and
every kind of bad input of the new keys."""

import json
import math
import os
from pathlib import Path

import pytest
import yaml

from harness.cases import levels
from harness.cases.loader import load_case, load_schema, parse_case
from harness.cases.uncertainty import NUMBER_KEYS, UNCERTAIN_KEYS, robot_value, robots, uncertainty_of
from harness.cli.main import main
from harness.core.metrics import population_criteria
from harness.errors import CaseError
from harness.plants.mujoco import level_params
from harness.sim.runner import run_case

#: The paper's Fig. 7 corner cut short: the reversal shows by 3 s, so a robot costs a tenth of a second.
FIG7 = {
    "name": "robots",
    "description": "Fig. 7's obtuse corner over a few robots",
    "path": [[0.0, 0.0], [0.5, 0.0], [0.45, 1.0]],
    "initial_state": {"x": 0.0, "y": 0.0, "heading": 0.0},
    "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
    "duration": 5,
    "fidelity": ["mujoco", "mujoco-field"],
    "plant": {
        "uncertain": {
            "latency": [0.1, 0.35],
            "smoother": ["none", "kobuki_core", "turtlebot"],
            "wheel_lag": [0.0, 0.1],
        },
        "samples": 4,
    },
    "expect": {"goal_reached": False, "directions": ["forward", "reversed"], "max_deviation": 0.001},
}


def variant(plant=None, expect=None, **top):
    data = json.loads(json.dumps(FIG7))
    if plant is not None:
        data["plant"] = plant
    if expect is not None:
        data["expect"] = {**data["expect"], **expect}
    data.update(top)
    return data


def write(tmp_path, data, name="robots.yaml"):
    f = tmp_path / name
    f.write_text(yaml.safe_dump(data, sort_keys=False))
    return f


@pytest.fixture(scope="module")
def population():
    return run_case(parse_case(variant(), "robots.yaml"), "mujoco-field")


def test_the_design_is_seeded_nested_and_within_its_ranges():
    plant = {"uncertain": FIG7["plant"]["uncertain"], "samples": 8}
    eight = robots(plant)
    assert robots(plant) == eight  # seeded: the same robots every time
    assert robots({**plant, "samples": 4}) == eight[:4]  # the first N points of one sequence
    other = robots({**plant, "sample_seed": 1})
    assert [r.params for r in other] != [r.params for r in eight]
    assert [r.seed for r in eight] == list(range(8))
    for r in eight:
        assert 0.1 <= r.params["latency"] <= 0.35 and 0.0 <= r.params["wheel_lag"] <= 0.1
        assert r.params["latency"] == round(r.params["latency"], 3)  # whole physics steps
        assert r.plant == {**r.params, "seed": r.index}
        level_params("mujoco-field", r.plant)  # a robot is a valid plant mapping
    # eight Sobol' points in [0, 1): one in each eighth of every axis, so each preset is drawn
    assert len({r.params["smoother"] for r in eight}) == 3
    latencies = sorted(r.params["latency"] for r in eight)
    assert all(0.1 + i * 0.03125 - 0.001 <= x <= 0.1 + (i + 1) * 0.03125 + 0.001 for i, x in enumerate(latencies))


def test_a_population_is_judged_over_its_robots(population):
    assert len(population.samples) == 4
    per_robot = [s.result.criteria for s in population.samples]
    expected = population_criteria(per_robot, 1.0)
    assert [(c.name, c.passed, c.margin, c.fraction) for c in population.criteria] == [
        (c.name, c.passed, c.margin, c.fraction) for c in expected
    ]
    for c in population.criteria:
        margins = [next(x.margin for x in crit if x.name == c.name) for crit in per_robot]
        assert c.margin == min(margins)  # every robot must hold: the worst robot's margin
        assert c.fraction == sum(m > 0 for m in margins) / 4
    shown = {c.name: c for c in population.criteria}
    deviations = [next(c.actual for c in crit if c.name == "max_deviation") for crit in per_robot]
    assert shown["max_deviation"].actual == f"{min(deviations):.6g} to {max(deviations):.6g}"
    data = population.as_dict()
    assert data["uncertainty"]["design"] == "sobol" and data["uncertainty"]["samples"] == 4
    for c in data["criteria"]:
        margins = [next(x["margin"] for x in s["criteria"] if x["name"] == c["name"]) for s in data["samples"]]
        worst = c["worst_robot"]
        assert worst["margin"] == min(margins) and margins.index(min(margins)) == worst["sample"]
        assert worst["params"] == data["samples"][worst["sample"]]["params"]
    # the robots differ: not one run four times
    assert len({s.result.metrics.max_path_distance for s in population.samples}) == 4


def test_a_fraction_of_the_robots_is_enough_when_the_case_says_so(population):
    # a bound between the robots' own largest distances to the path: two of the four hold it
    reached = sorted(s.result.metrics.max_path_distance for s in population.samples)
    bound = 0.5 * (reached[1] + reached[2])
    strict = run_case(parse_case(variant(expect={"max_path_distance": bound}), "strict.yaml"), "mujoco-field")
    c = next(c for c in strict.criteria if c.name == "max_path_distance")
    assert (c.fraction, c.passed) == (0.5, False) and c.margin == pytest.approx(bound - reached[3])
    half = variant(expect={"max_path_distance": bound, "sample_fraction": 0.5})
    loose = run_case(parse_case(half, "half.yaml"), "mujoco-field")
    c = next(c for c in loose.criteria if c.name == "max_path_distance")
    assert (c.fraction, c.passed) == (0.5, True) and c.margin == pytest.approx(bound - reached[1])
    assert "on >= 2 of 4" in c.expected
    assert next(c for c in loose.criteria if c.name == "goal_reached").expected == "false (on >= 2 of 4)"  # as YAML writes it


def test_other_levels_run_the_case_once_with_its_fixed_values(population):
    case = parse_case(variant(), "robots.yaml")
    once = run_case(case, "mujoco")
    assert once.samples == () and once.as_dict()["samples"] == [] and once.as_dict()["uncertainty"] is None
    nominal = run_case(parse_case(variant(plant={}), "nominal.yaml"), "mujoco")
    assert once.metrics == nominal.metrics


def test_a_robot_re_run_alone_gives_the_same_outcome(tmp_path, capsys):
    f = write(tmp_path, variant())
    out = tmp_path / "population.json"
    assert main(["run", str(f), "--fidelity", "mujoco-field", "--json", str(out)]) in (0, 1)
    printed = capsys.readouterr().out
    assert "robots holding" in printed and "worst robot" in printed and "wheel_lag" in printed
    (run,) = json.loads(out.read_text())
    for sample in (run["samples"][0], run["samples"][-1]):
        alone = variant(plant=sample["plant"])
        g = write(tmp_path, alone, name=f"robot{sample['sample']}.yaml")
        single = tmp_path / f"robot{sample['sample']}.json"
        assert main(["run", str(g), "--fidelity", "mujoco-field", "--json", str(single)]) == (0 if sample["passed"] else 1)
        (again,) = json.loads(single.read_text())
        assert again["criteria"] == sample["criteria"]
        assert again["segments"] == sample["segments"] and again["max_path_distance"] == sample["max_path_distance"]


def test_the_default_uncertainty_is_valid_and_named_in_the_json():
    case = parse_case(variant(plant={"uncertain": "default", "samples": 2}), "default.yaml")
    u = uncertainty_of(case.plant)
    assert u.names == tuple(levels.FIELD_UNCERTAINTY)
    for r in robots(case.plant):
        level_params("mujoco-field", r.plant)


def test_the_uncertain_ranges_are_the_plant_keys_own():
    plant = load_schema()["properties"]["plant"]["properties"]
    uncertain = next(form for form in plant["uncertain"]["anyOf"] if "properties" in form)["properties"]
    assert set(uncertain) == set(UNCERTAIN_KEYS)
    for key in NUMBER_KEYS:
        own = {k: v for k, v in plant[key].items() if k in ("minimum", "exclusiveMinimum", "maximum")}
        for form in uncertain[key]["anyOf"]:
            items = form["items"] if "items" in form else form["properties"]["values"]["items"]
            assert {k: v for k, v in items.items() if k != "type"} == own, key
    assert plant["wheel_radius_delta"]["maximum"] == levels.MAX_WHEEL_RADIUS_DELTA == -plant["wheel_radius_delta"]["minimum"]
    assert levels.WHEEL_RADIUS + levels.MAX_WHEEL_RADIUS_DELTA / 2 == pytest.approx(levels.WHEEL_RADIUS_RANGE[1])


def test_wheel_radius_delta_sets_both_wheels_and_widens_the_reach():
    assert level_params("mujoco", {"wheel_radius_delta": 0.0002}).wheel_radius == pytest.approx((0.0349, 0.0351))
    assert levels.largest_wheel_radius({"wheel_radius_delta": -0.002}) == pytest.approx(0.036)
    plant = {"uncertain": {"wheel_radius_delta": [-0.001, 0.004]}, "samples": 4}
    assert levels.largest_wheel_radius(plant) == pytest.approx(0.037)
    assert robot_value("latency", 0.23456) == 0.235 and robot_value("wheel_lag", 1 / 3) == 0.333333


def test_a_short_run_with_an_uncertain_latency_is_judged_by_its_range():
    # 0.15 s: shorter than the default 0.2 s, longer than every latency drawn
    case = parse_case(variant(plant={"uncertain": {"latency": [0.02, 0.1]}, "samples": 2}, duration=0.15), "short.yaml")
    assert all(r.params["latency"] <= 0.1 for r in robots(case.plant))
    with pytest.raises(CaseError, match="not shorter than the duration"):
        parse_case(variant(plant={"uncertain": {"latency": [0.02, 0.2]}, "samples": 2}, duration=0.15), "short.yaml")


def test_the_physics_budget_counts_every_robot():
    data = variant(plant={"uncertain": {"latency": [0.1, 0.2]}, "samples": 1024}, duration=10)
    with pytest.raises(CaseError, match="1024 robots x"):
        parse_case(data, "big.yaml")


UNCERTAIN = {"latency": [0.1, 0.35]}
BAD = {
    "unknown uncertain key": (
        {"uncertain": {"latencyy": [0.1, 0.2]}, "samples": 4},
        "plant.uncertain.latencyy",
        "did you mean 'latency'",
    ),
    "seed is not uncertain": ({"uncertain": {"seed": [0, 3]}, "samples": 4}, "plant.uncertain.seed", "unknown key"),
    "unknown default": ({"uncertain": "defaults", "samples": 4}, "plant.uncertain", "got 'defaults'"),
    "range of a word": ({"uncertain": {"latency": "high"}, "samples": 4}, "plant.uncertain.latency", "got 'high'"),
    "three numbers": (
        {"uncertain": {"latency": [0.1, 0.2, 0.3]}, "samples": 4},
        "plant.uncertain.latency",
        "at most 2",
    ),
    "a word in a range": (
        {"uncertain": {"wheel_lag": [0, "x"]}, "samples": 4},
        "plant.uncertain.wheel_lag[1]",
        "number",
    ),
    "out of range": ({"uncertain": {"latency": [0.1, 12]}, "samples": 4}, "plant.uncertain.latency[1]", "<= 10"),
    "out of range below": (
        {"uncertain": {"wheel_lag": [-0.1, 0.1]}, "samples": 4},
        "plant.uncertain.wheel_lag[0]",
        ">= 0",
    ),
    "delta out of range": (
        {"uncertain": {"wheel_radius_delta": [0, 0.05]}, "samples": 4},
        "plant.uncertain.wheel_radius_delta[1]",
        "<= 0.03",
    ),
    "value out of range": (
        {"uncertain": {"gyro_noise": {"values": [0.1, 2]}}, "samples": 4},
        "plant.uncertain.gyro_noise.values[1]",
        "<= 1",
    ),
    "unknown preset": (
        {"uncertain": {"smoother": ["none", "fast"]}, "samples": 4},
        "plant.uncertain.smoother[1]",
        "one of none, kobuki_core, turtlebot",
    ),
    "min above max": ({"uncertain": {"latency": [0.3, 0.1]}, "samples": 4}, "plant.uncertain.latency", "low < high"),
    "min equal to max": (
        {"uncertain": {"wheel_lag": [0.1, 0.1]}, "samples": 4},
        "plant.uncertain.wheel_lag",
        "low < high",
    ),
    "latency beyond the run": (
        {"uncertain": {"latency": [0.1, 6]}, "samples": 4},
        "plant.uncertain.latency",
        "not shorter",
    ),
    "latency between steps": (
        {"uncertain": {"latency": {"values": [0.1, 0.1005]}}, "samples": 4},
        "plant.uncertain.latency.values[1]",
        "whole multiple",
    ),
    "samples without uncertain": ({"samples": 4}, "plant.samples", "needs plant.uncertain"),
    "uncertain without samples": ({"uncertain": UNCERTAIN}, "plant.uncertain", "needs plant.samples"),
    "zero samples": ({"uncertain": UNCERTAIN, "samples": 0}, "plant.samples", ">= 1"),
    "samples a word": ({"uncertain": UNCERTAIN, "samples": "many"}, "plant.samples", "integer"),
    "samples a fraction": ({"uncertain": UNCERTAIN, "samples": 3.5}, "plant.samples", "integer"),
    "samples and seeds": ({"uncertain": UNCERTAIN, "samples": 4, "seeds": 4}, "plant.samples", "not both"),
    "samples and seed": ({"uncertain": UNCERTAIN, "samples": 4, "seed": 2}, "plant.seed", "noise seed i"),
    "negative sample seed": ({"uncertain": UNCERTAIN, "samples": 4, "sample_seed": -1}, "plant.sample_seed", ">= 0"),
    "sample seed alone": ({"sample_seed": 3}, "plant.sample_seed", "needs plant.samples"),
    "fixed and uncertain": ({"uncertain": UNCERTAIN, "samples": 4, "latency": 0.2}, "plant.latency", "not both"),
    "fixed and the default": ({"uncertain": "default", "samples": 4, "wheel_lag": 0.0}, "plant.wheel_lag", "not both"),
    "delta and radius": (
        {"wheel_radius_delta": 0.0001, "wheel_radius": {"left": 0.035}},
        "plant.wheel_radius_delta",
        "not with plant.wheel_radius",
    ),
    "uncertain delta and radius": (
        {"uncertain": {"wheel_radius_delta": [0, 0.001]}, "samples": 4, "wheel_radius": {"left": 0.035}},
        "plant.wheel_radius",
        "not with an uncertain",
    ),
    "delta a word": ({"wheel_radius_delta": "wide"}, "plant.wheel_radius_delta", "number"),
}


@pytest.mark.parametrize("label", sorted(BAD))
def test_bad_population_input_names_the_file_and_the_field(tmp_path, label):
    plant, field, words = BAD[label]
    f = write(tmp_path, variant(plant=plant))
    with pytest.raises(CaseError) as info:
        load_case(f)
    assert (info.value.source, info.value.field) == (str(f), field), str(info.value)
    assert words in str(info.value)


@pytest.mark.parametrize(
    "data, field, words",
    [
        (variant(expect={"sample_fraction": 0.5}, plant={}), "expect.sample_fraction", "needs a population"),
        (variant(expect={"sample_fraction": 1.5}), "expect.sample_fraction", "<= 1"),
        (variant(expect={"sample_fraction": 0}), "expect.sample_fraction", "> 0"),
        (variant(expect={"sample_fraction": "most"}), "expect.sample_fraction", "number"),
        (variant(fidelity=["mujoco"]), "plant.uncertain", "mujoco-field only"),
    ],
)
def test_bad_fraction_or_level(tmp_path, data, field, words):
    f = write(tmp_path, data)
    with pytest.raises(CaseError) as info:
        load_case(f)
    assert info.value.field == field and words in str(info.value), str(info.value)


def test_the_command_line_says_one_line_and_exits_2(tmp_path, capsys):
    f = write(tmp_path, variant(plant={"uncertain": {"latency": [0.3, 0.1]}, "samples": 4}))
    assert main(["run", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"error: {f}: plant.uncertain.latency:") and math.isfinite(len(err))


FULL = pytest.mark.skipif(
    not os.environ.get("TFL_UNCERTAINTY_FULL"),
    reason="the README's populations (about 1 min of CPU): set TFL_UNCERTAINTY_FULL=1",
)
SHIPPED_CASES = Path(__file__).resolve().parent.parent / "test_cases"


def _population(name, samples):
    data = yaml.safe_load((SHIPPED_CASES / f"{name}.yaml").read_text())
    data["plant"]["samples"] = samples
    data["fidelity"] = ["mujoco-field"]
    return run_case(parse_case(data, f"{name}.yaml"), "mujoco-field")


@FULL
def test_readme_fig7_reverses_on_117_of_128_plausible_kobukis_and_never_without_a_smoother():
    result = _population("paper_fig7_kobuki_obtuse", 128)
    reversal = next(c for c in result.criteria if c.name == "direction[1]")
    assert round(reversal.fraction * 128) == 117 and reversal.passed  # sample_fraction 0.75
    for s in result.samples:
        if s.result.metrics.segments[1].direction != "reversed":
            assert s.robot.params["smoother"] != "none" and s.robot.params["latency"] >= 0.29


@FULL
def test_readme_fig8_reaches_the_goal_on_64_of_64_within_its_widened_bounds():
    result = _population("paper_fig8_kobuki_acute", 64)
    assert result.passed and all(c.fraction == 1.0 for c in result.criteria)
    deviation = max(s.result.metrics.max_deviation for s in result.samples)
    assert 0.0364 < deviation < 0.12  # beyond the nominal robot's bound, within the field's


def test_a_population_in_the_api_is_one_entry_per_robot(population):
    """`result.robots`: each robot with its parameters, seed, verdict and criteria; a per-robot
    frame; the run frame holds every robot's steps; "N of M robots" in the summary and the JSON."""
    robots_ = population.robots
    assert len(robots_) == 4 and [r.index for r in robots_] == [0, 1, 2, 3]
    for r in robots_:
        assert r.params == population.samples[r.index].robot.params and r.seed == r.index
        assert r.passed == all(c.passed for c in r.criteria)
    held = sum(r.passed for r in robots_)
    assert population.members == f"{held} of 4 robots" == population.as_dict()["members"]
    assert f"{held} of 4 robots" in repr(population)
    table = population.robots_dataframe()
    assert list(table["robot"]) == [0, 1, 2, 3] and list(table["passed"]) == [r.passed for r in robots_]
    for name in robots_[0].params:
        assert list(table[name]) == [r.params[name] for r in robots_]
    for c in robots_[2].criteria:
        assert table.loc[2, f"margin.{c.name}"] == c.margin
    assert table.loc[1, "directions"] == [s.direction for s in robots_[1].result.metrics.segments]
    steps = population.to_dataframe()
    assert steps.index.names == ["robot", "step"]
    for r in robots_:
        assert len(steps.loc[r.index]) == len(r.result.trajectory)
        assert steps.loc[r.index]["x"].tolist() == r.result.trajectory.x.tolist()


def test_a_population_row_names_one_robot(tmp_path, capsys):
    """In the criteria table a population's row names one robot for its worst robot, that robot's
    margin and its worst moment (the robot of least margin)."""
    f = write(tmp_path, variant())
    out = tmp_path / "population.json"
    main(["run", str(f), "--fidelity", "mujoco-field", "--json", str(out)])
    printed = capsys.readouterr().out
    (run,) = json.loads(out.read_text())
    assert f"({run['members']} pass every criterion)" in printed
    for c in run["criteria"]:
        margins = {s["sample"]: next(x["margin"] for x in s["criteria"] if x["name"] == c["name"]) for s in run["samples"]}
        worst = min(margins, key=lambda k: (margins[k], k))
        assert c["worst_robot"]["sample"] == worst
        if c["worst"] is not None:
            assert c["worst"]["sample"] == worst
