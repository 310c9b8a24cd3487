"""Runs to rest: after the stop at the goal the MuJoCo levels simulate the coast (the command still
in flight through the latency, the smoother, the wheels' inertia) until the robot is at rest; the
coast is in the JSON, the segments table and `--trajectory`, and `expect.goal_distance_at_rest`
judges the pose at rest."""

import csv
import dataclasses
import json
from pathlib import Path

import pytest
import yaml

from harness.cases.loader import load_case, parse_case
from harness.cli.main import main
from harness.plants.mujoco import REST_SPEED, REST_TURN
from harness.sim.runner import run_case

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "test_cases" / "turn_060_left.yaml"


def _fixed_robot(case):
    return dataclasses.replace(case, plant={k: v for k, v in case.plant.items() if k not in ("uncertain", "samples")})


@pytest.fixture(scope="module")
def field_run():
    return run_case(_fixed_robot(load_case(CASE)), "mujoco-field")


def test_the_field_robot_coasts_its_latency_on_and_comes_to_rest(field_run):
    tr, m = field_run.trajectory, field_run.metrics
    assert m.goal_reached and tr.rest is not None and tr.at_rest
    # the stop reaches the wheels 0.2 s late (the base's dead time): about 0.2 s x 0.2 m/s on
    assert 0.03 < m.coast_distance < 0.06 and m.coast_duration >= 0.2
    v, omega = tr.rest[-1, 4], tr.rest[-1, 5]
    assert abs(v) < REST_SPEED and abs(omega) < REST_TURN
    assert abs(tr.rest[-2, 4]) >= REST_SPEED or abs(tr.rest[-2, 5]) >= REST_TURN or tr.rest[-2, 0] - tr.t[tr.goal_step] < 0.2
    coast = field_run.as_dict()["coast"]
    assert coast["simulated"] and coast["at_rest"] and coast["distance"] == m.coast_distance
    assert coast["rest_pose"]["t"] == pytest.approx(tr.rest[-1, 0])
    # at rest the robot is nearer the goal than when it switched: it rolled on along the last segment
    assert m.goal_distance_at_rest < m.segments[-1].closest_approach + 1e-12 or m.goal_distance_at_rest < 0.05


def test_the_kinematic_robot_stops_at_once():
    r = run_case(load_case(CASE), "kinematic")
    coast = r.as_dict()["coast"]
    assert r.trajectory.rest is None and not coast["simulated"]
    assert coast["distance"] == 0.0 and coast["duration"] == 0.0


def test_a_run_that_misses_the_goal_has_no_coast():
    r = run_case(load_case(ROOT / "test_cases" / "turn_120_left.yaml"), "mujoco")
    assert not r.metrics.goal_reached and r.as_dict()["coast"] is None and r.trajectory.rest is None


@pytest.mark.parametrize("bound, holds", [(0.05, True), (0.001, False)])
def test_the_goal_distance_at_rest_is_a_criterion(bound, holds):
    data = yaml.safe_load(CASE.read_text())
    data["plant"] = {}
    data["fidelity"] = ["mujoco-field"]
    data["expect"] = {"goal_reached": True, "goal_distance_at_rest": bound}
    r = run_case(parse_case(data, "rest.yaml"), "mujoco-field")
    (c,) = [c for c in r.criteria if c.name == "goal_distance_at_rest"]
    assert c.passed is holds and (c.margin > 0) is holds
    assert c.actual == pytest.approx(r.metrics.goal_distance_at_rest, abs=1e-6)


def test_trajectory_ends_at_rest_and_the_table_says_the_coast(tmp_path, capsys):
    data = yaml.safe_load(CASE.read_text())
    data["plant"] = {}
    f = tmp_path / "rest.yaml"
    f.write_text(yaml.safe_dump(data))
    out = tmp_path / "t.csv"
    assert main(["run", str(f), "--fidelity", "mujoco-field", "--trajectory", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "after the stop:" in printed and "to rest" in printed
    rows = list(csv.DictReader(out.open()))
    phases = [r["phase"] for r in rows]
    assert phases[0] == "run" and phases[-1] == "coast"
    assert phases == sorted(phases, key=lambda p: p != "run")  # the coast after the run
    last = rows[-1]
    assert last["x"] and last["t"] and not last["xi1"]  # the true pose alone
    assert float(last["t"]) > max(float(r["t"]) for r in rows if r["phase"] == "run")


def test_a_bad_bound_is_refused_naming_the_field(tmp_path, capsys):
    data = yaml.safe_load(CASE.read_text())
    data["expect"]["goal_distance_at_rest"] = -1
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    assert main(["run", str(f), "--fidelity", "kinematic"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "goal_distance_at_rest" in err and str(f) in err


def test_the_json_says_the_coast(tmp_path, capsys):
    assert main(["run", str(CASE), "--fidelity", "kinematic", "--json", "-"]) in (0, 1)
    data = json.loads(capsys.readouterr().out)
    run = data["runs"][0] if "runs" in data else data[0]
    assert set(run["coast"]) >= {"distance", "duration", "at_rest", "rest_pose", "goal_distance_at_rest"}
