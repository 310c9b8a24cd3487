"""Criteria a level's `per_fidelity` clears are judged there and reported, never asserted
(`Case.reported_for`, `population.reported_dict`, `RunResult.reported`): Fig. 8's nominal
bounds on its field robots, counted robot by robot, beside a verdict they do not change."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from harness.cases.loader import load_case, parse_case
from harness.cli.main import main
from harness.sim.runner import run_case

ROOT = Path(__file__).resolve().parent.parent
FIG8 = ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml"


def fig8(samples: int = 4, **plant):
    data = yaml.safe_load(FIG8.read_text())
    data["plant"] = {**data["plant"], "samples": samples, **plant}
    return data


@pytest.fixture(scope="module")
def run():
    return run_case(parse_case(fig8(), "fig8.yaml"), "mujoco-field")


def test_the_reported_criteria_are_those_the_level_clears():
    case = load_case(FIG8)
    reported = case.reported_for("mujoco-field")
    assert reported.max_deviation == case.expect.max_deviation == 0.0364
    assert dict(reported.stl) == {k: f for k, f in case.expect.stl if k in ("reaches_goal", "stays_near_path")}
    assert reported.goal_reached is None and reported.directions is None  # still asserted there
    assert case.reported_for("mujoco") is None and case.reported_for("kinematic") is None


def test_each_share_is_the_count_of_robots_whose_own_run_meets_the_bound(run):
    info = run.reported
    assert info["level"] == "mujoco-field" and info["robots"] == len(run.samples) == 4
    by_name = {c["name"]: c for c in info["criteria"]}
    assert set(by_name) == {"max_deviation", "stl.reaches_goal", "stl.stays_near_path"}
    # counted again here, from each robot's own metrics, not from the harness's judgement
    bound = load_case(FIG8).expect.max_deviation
    within = [s.result.metrics.max_deviation <= bound for s in run.samples]
    assert by_name["max_deviation"]["robots_holding"] == sum(within)
    low, high = by_name["max_deviation"]["interval"]
    assert low <= sum(within) / 4 <= high
    # all at once: never more than the least of them
    assert info["robots_holding_all"] <= min(c["robots_holding"] for c in info["criteria"])
    assert set(info["holding_all"]) <= {s.index for s, ok in zip(run.samples, within) if ok}


def test_reported_criteria_do_not_touch_the_verdict(run):
    asserted = {c.name for c in run.criteria}
    assert not asserted & {"max_deviation", "stl.reaches_goal", "stl.stays_near_path"}
    # some robot misses a reported bound, and the run still passes on what the level asserts
    assert run.reported["robots_holding_all"] < len(run.samples)
    assert run.passed and run.passed == all(c.passed for c in run.criteria)


def test_a_level_that_clears_nothing_reports_nothing():
    data = fig8()
    data["expect"].pop("per_fidelity")
    result = run_case(parse_case(data, "plain.yaml"), "mujoco-field")
    assert result.reported is None and result.as_dict()["reported"] is None
    assert {"max_deviation", "stl.reaches_goal"} <= {c.name for c in result.criteria}


def test_run_prints_the_reported_table_and_writes_it_to_the_json(tmp_path, capsys):
    case = tmp_path / "fig8.yaml"
    case.write_text(yaml.safe_dump(fig8()), encoding="utf-8")
    out = tmp_path / "run.json"
    assert main(["run", str(case), "--fidelity", "mujoco-field", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "reported, not asserted" in printed and "all of them at once:" in printed
    data = json.loads(out.read_text())[0]["reported"]
    assert [c["name"] for c in data["criteria"]] == ["max_deviation", "stl.reaches_goal", "stl.stays_near_path"]


def test_the_seed_rule_decides_a_reported_criterion_on_a_robot_of_several_seeds():
    data = fig8(samples=2, seeds_per_robot=2)
    data["expect"]["seed_fraction"] = 0.5
    result = run_case(parse_case(data, "seeds.yaml"), "mujoco-field")
    bound = data["expect"]["max_deviation"]
    held = [any(run.metrics.max_deviation <= bound for _, run in s.result.population) for s in result.samples]
    by_name = {c["name"]: c for c in result.reported["criteria"]}
    assert by_name["max_deviation"]["robots_holding"] == sum(held)
    assert "holds on >= 1 of 2 seeds" in result.reported["criterion_rule"]


def test_a_cleared_formula_the_level_cannot_judge_is_said_not_judged_and_ends_nothing():
    data = fig8(samples=2)
    # 0.01 s is no whole number of mujoco-field's 20 ms periods: the level clears it for that
    data["expect"]["stl"]["early"] = "eventually[0:0.01] (path_distance <= 1)"
    data["expect"]["per_fidelity"]["mujoco-field"]["stl"]["early"] = None
    result = run_case(parse_case(data, "early.yaml"), "mujoco-field")
    info = result.reported
    assert "stl.early" in info["not_judged"] and "0.01" in info["not_judged"]["stl.early"]
    assert "stl.early" not in {c["name"] for c in info["criteria"]}
    assert {c["name"] for c in info["criteria"]} == {"max_deviation", "stl.reaches_goal", "stl.stays_near_path"}
