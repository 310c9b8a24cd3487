"""`tfl-harness ranges`: a population's shares recomputed with each uncertain range's edges moved
(harness.uncertainty.ranges). The study's runs are a tiny population of a short case (seconds)."""

from __future__ import annotations

import json

import pytest
import yaml

from harness.cases.levels import FIELD_UNCERTAINTY
from harness.cases.loader import load_case
from harness.cases.uncertainty import Uncertainty, parameter
from harness.cli.main import main
from harness.sim.runner import run_case
from harness.uncertainty.ranges import EVERY, study, variants, wilson

TINY = {
    "name": "tiny_ranges",
    "description": "a short straight line",
    "path": [[0.0, 0.0], [0.3, 0.0]],
    "initial_state": {"x": 0.0, "y": 0.0, "heading": 0.0},
    "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
    "duration": 3,
    "fidelity": ["mujoco-field"],
    "plant": {"uncertain": {"latency": [0.1, 0.3], "smoother": ["none", "kobuki_core"]}, "samples": 4},
    # 2 s of a 3 s run: the latest robots arrive after it, so the share is neither 0 nor 1
    "expect": {"goal_reached": True, "time_to_goal_max": 1.8},
}


def default_box() -> Uncertainty:
    return Uncertainty(tuple(parameter(k, v) for k, v in FIELD_UNCERTAINTY.items()), 64)


def test_each_numeric_edge_moves_in_and_out_by_a_quarter_of_its_width_but_not_below_a_physical_floor():
    boxes = {v.label: {p.name: p for p in v.parameters} for v in variants(default_box())}
    assert boxes["latency high +25 %"]["latency"].high == pytest.approx(0.35 + 0.25 * 0.25)
    assert boxes["latency low -25 %"]["latency"].low == pytest.approx(0.1 - 0.25 * 0.25)
    assert boxes["latency high 0.45 s"]["latency"].high == 0.45
    assert boxes["wheel_radius_delta low -25 %"]["wheel_radius_delta"].low == pytest.approx(-0.0003)
    # 0 is no lag, an exact gyro: those edges do not move outward
    assert "wheel_lag low -25 %" not in boxes and "gyro_scale_error low -25 %" not in boxes
    assert boxes["wheel_lag low +25 %"]["wheel_lag"].low == pytest.approx(0.025)
    # one range changes per box; the smoother is never a variant (it is given per value)
    for label, params in boxes.items():
        changed = [n for n, p in params.items() if p != boxes["default"][n]]
        assert len(changed) == (0 if label == "default" else 1), label
        assert params["smoother"] == boxes["default"]["smoother"]
    assert len(boxes) == 1 + 5 + 4 + 3 + 3


def test_wilson_interval():
    assert wilson(0, 10)[0] == 0.0 and wilson(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)
    assert wilson(10, 10)[0] == pytest.approx(0.7225, abs=1e-4)
    low, high = wilson(117, 128)
    assert low < 117 / 128 < high


def test_the_default_box_is_the_cases_own_population_and_every_box_is_split_per_smoother(tmp_path):
    case_file = tmp_path / "tiny.yaml"
    case_file.write_text(yaml.safe_dump(TINY))
    result = study(case_file, tmp_path / "out", samples=4, workers=1)
    labels = [v.label for v in result.variants]
    assert labels == [
        "default",
        "latency low -25 %",
        "latency low +25 %",
        "latency high -25 %",
        "latency high +25 %",
        "latency high 0.45 s",
    ]
    assert len(result.rows) == 4 * len(labels)
    population = run_case(load_case(case_file), "mujoco-field")
    default = result.shares[0]
    for criterion in ("goal_reached", "time_to_goal"):
        name = next(n for n in default if n.startswith(criterion))
        per_robot = [next(c for c in s.criteria if c.name == name).passed for s in population.samples]
        assert default[name].holds == sum(per_robot)
    assert default[EVERY].holds == sum(s.passed for s in population.samples)
    for shares in result.shares:
        for share in shares.values():
            per_value = share.by_value["smoother"]
            assert sum(k for k, _ in per_value.values()) == share.holds
            assert sum(n for _, n in per_value.values()) == share.robots == 4
    # a longer latency never makes a robot arrive sooner: the share cannot grow with the high edge
    by_label = dict(zip(labels, result.shares))
    assert by_label["latency high 0.45 s"][EVERY].holds <= by_label["latency high -25 %"][EVERY].holds


def test_the_command_writes_its_table_and_refuses_bad_input(tmp_path, capsys):
    case_file = tmp_path / "tiny.yaml"
    case_file.write_text(yaml.safe_dump(TINY))
    md, js = tmp_path / "t.md", tmp_path / "t.json"
    args = ["ranges", str(case_file), "--samples", "4", "--workers", "1", "--out", str(tmp_path / "o")]
    assert main([*args, "--markdown", str(md), "--json", str(js)]) == 0
    table = md.read_text()
    assert "| latency high 0.45 s | [0.1, 0.45]" in table and "smoother kobuki_core" in table
    assert json.loads(js.read_text())["variants"][0]["label"] == "default"
    capsys.readouterr()
    assert main([*args, "--criterion", "no_such"]) == 2  # the rerun resumes: no run is made again
    assert "--criterion no_such: not a criterion" in capsys.readouterr().err
    plain = tmp_path / "plain.yaml"
    plain.write_text(yaml.safe_dump({**TINY, "plant": {}}))
    assert main(["ranges", str(plain), "--out", str(tmp_path / "p")]) == 2
    assert "plant.uncertain" in capsys.readouterr().err
    assert main(["ranges", str(case_file), "--edge", "0.5", "--out", str(tmp_path / "e")]) == 2
    assert "--edge 0.5: must be > 0 and < 0.5" in capsys.readouterr().err
    assert not (tmp_path / "p").exists() and not (tmp_path / "e").exists()  # refused before any run
