"""The sweep's summary counts each run once: a level without noise once per scenario whatever the
seed axis, the seeded level once per run (one per seed), compared with kinematic seed by seed."""

from __future__ import annotations

from pathlib import Path

import yaml

from harness.campaign.maps import summarize, summary_text
from harness.campaign.spec import load_campaign
from harness.campaign.sweep import sweep
from harness.paths import data_path

BASE = str(data_path("test_cases") / "turn_085_left.yaml")
LEVELS = ["kinematic", "mujoco", "mujoco-field"]
CORNER = {"corner": {"turn_deg": 0, "leg_in": 1.5, "leg_out": 1.5}}


def corner_campaign(folder: Path, seeds=None, fidelity=LEVELS):
    axes = {"path.corner.turn_deg": {"linspace": [0, 180, 7]}, "controller.speed": {"values": [0.2, 0.5]}}
    if seeds is not None:
        axes["plant.seed"] = {"values": seeds}
    spec = {"name": "s", "base": BASE, "path": CORNER, "axes": axes, "fidelity": list(fidelity)}
    file = folder / "s.yaml"
    file.write_text(yaml.safe_dump(spec, sort_keys=False))
    return load_campaign(file)


def fake_rows(campaign, levels, flips=()):
    """Rows as the engine writes them (the fields the summary reads): two segments driven, the
    corner predicted and observed reversed above 90 deg; an (index, level) in `flips` misses the
    corner instead. Only mujoco-field's rows carry a seed (rows.run_row)."""
    rows = []
    for index, params in enumerate(campaign.points()):
        for level in levels:
            corner = "forward" if params["path.corner.turn_deg"] < 90 else "reversed"
            observed = "missed" if (index, level) in flips else corner
            outcome = "goal" if observed == "forward" else f"{observed}@1"
            segments = [
                {"activated_at": 0.0, "predicted_direction": "forward", "direction": "forward"},
                {"activated_at": 5.0, "predicted_direction": corner, "direction": observed},
            ]
            seed = params.get("plant.seed", 7) if level == "mujoco-field" else None
            rows.append(
                {
                    "index": index,
                    "params": params,
                    "fidelity": level,
                    "outcome": outcome,
                    "seed": seed,
                    "segments": segments,
                    "directions": " ".join(s["direction"] for s in segments),
                    "predicted": " ".join(s["predicted_direction"] for s in segments),
                    "error": None,
                }
            )
    return rows


def total(table) -> int:
    return sum(sum(row.values()) for row in table.values())


def index_of(campaign, turn, speed, seed):
    for index, p in enumerate(campaign.points()):
        if (p["path.corner.turn_deg"], p["controller.speed"], p["plant.seed"]) == (turn, speed, seed):
            return index
    raise KeyError((turn, speed, seed))


def test_a_level_without_noise_counts_each_scenario_once_and_the_seeded_level_each_run(tmp_path):
    campaign = corner_campaign(tmp_path, seeds=[0, 1, 2])  # 7 x 2 = 14 scenarios, 42 points
    summary = summarize(fake_rows(campaign, LEVELS), LEVELS)
    assert summary["runs"] == 3 * 42 and summary["scenarios"] == 14 and summary["seed_values"] == [0, 1, 2]
    for level in ("kinematic", "mujoco"):
        counting = summary["counting"][level]
        assert (counting["rows"], counting["counted"], counting["unit"], counting["repeats_differ"]) == (42, 14, "scenario", 0)
        table = summary["condition_32"][level]
        assert total(table) == 2 * 14  # two segments of each scenario, not of each seed value
        assert table["reversed"]["reversed"] == 4 * 2  # 90 (the fake rows reverse there), 120, 150, 180 deg at two speeds
    field = summary["counting"]["mujoco-field"]
    assert (field["counted"], field["scenarios"], field["seeds"], field["unit"]) == (42, 14, [0, 1, 2], "run")
    assert total(summary["condition_32"]["mujoco-field"]) == 2 * 42
    assert summary["versus_kinematic"]["mujoco"]["compared"] == 14
    text = summary_text(summary)
    assert "condition (32) against kinematic (14 scenarios)" in text
    assert "condition (32) against mujoco-field (over seeds 0, 1 and 2: 42 runs of 14 scenarios)" in text
    assert "agreement: 28 of 28 segments" in text and "agreement: 84 of 84 segments" in text
    assert "kinematic and mujoco take no seed" in text and "WARNING" not in text


def test_the_seeded_level_is_compared_with_kinematic_seed_by_seed(tmp_path):
    campaign = corner_campaign(tmp_path, seeds=[0, 1, 2])
    flips = {
        (index_of(campaign, 60.0, 0.5, 1), "mujoco-field"),  # one seed of one scenario
        *((index_of(campaign, 30.0, 0.2, s), "mujoco-field") for s in (0, 1, 2)),  # every seed of another
    }
    versus = summarize(fake_rows(campaign, LEVELS, flips), LEVELS)["versus_kinematic"]
    field = versus["mujoco-field"]
    assert (field["unit"], field["compared"], field["scenarios"], field["same_outcome"]) == ("run", 42, 14, 42 - 4)
    assert field["per_seed"] == {
        "0": {"compared": 14, "same_outcome": 13},
        "1": {"compared": 14, "same_outcome": 12},
        "2": {"compared": 14, "same_outcome": 13},
    }
    assert field["scenarios_differing"] == {"on_some_seed": 2, "on_every_seed": 1}
    assert field["confusion"]["goal -> missed"] == 4
    assert versus["mujoco"] == {
        "unit": "scenario",
        "compared": 14,
        "scenarios": 14,
        "same_outcome": 14,
        "confusion": {"goal -> goal": 6, "reversed -> reversed": 8},
    }
    text = summary_text(summarize(fake_rows(campaign, LEVELS, flips), LEVELS))
    assert "same outcome on 38 of 42 runs (90.5 %)" in text
    assert "seed 0: 13 of 14; seed 1: 12 of 14; seed 2: 13 of 14" in text
    assert "differs on some seed in 2 of 14 scenarios, on every seed in 1" in text
    assert "mujoco against kinematic: same outcome on 14 of 14 scenarios" in text


def test_repeats_of_a_level_without_noise_that_differ_are_reported(tmp_path):
    campaign = corner_campaign(tmp_path, seeds=[0, 1])
    flips = {(index_of(campaign, 60.0, 0.2, 1), "mujoco")}  # its seed-1 repeat differs: a bug to show
    summary = summarize(fake_rows(campaign, LEVELS, flips), LEVELS)
    assert summary["counting"]["mujoco"]["repeats_differ"] == 1
    assert summary["counting"]["kinematic"]["repeats_differ"] == 0
    assert "WARNING: mujoco's runs differ between seed values on 1 scenario" in summary_text(summary)


def test_without_a_seed_axis_every_run_is_a_scenario(tmp_path):
    campaign = corner_campaign(tmp_path)
    summary = summarize(fake_rows(campaign, LEVELS), LEVELS)
    assert summary["seed_values"] == [] and summary["scenarios"] == 14
    assert all(c["counted"] == 14 for c in summary["counting"].values())
    assert summary["versus_kinematic"]["mujoco-field"]["per_seed"] == {"7": {"compared": 14, "same_outcome": 14}}
    text = summary_text(summary)
    assert "take no seed" not in text and "plant.seed taking" not in text
    assert "condition (32) against mujoco-field (over seed 7: 14 runs of 14 scenarios)" in text


def test_a_real_sweep_with_a_seed_axis_counts_kinematic_once(tmp_path):
    campaign = corner_campaign(tmp_path, seeds=[0, 1], fidelity=["kinematic"])
    result = sweep(campaign, tmp_path / "out", draw=False)
    assert len(result.rows) == 28 and all(r["seed"] is None for r in result.rows)
    counting = result.summary["counting"]["kinematic"]
    assert (counting["rows"], counting["counted"], counting["repeats_differ"]) == (28, 14, 0)
    assert total(result.summary["condition_32"]["kinematic"]) == 2 * 14
    assert "condition (32) against kinematic (14 scenarios)" in (tmp_path / "out" / "summary.txt").read_text()
