"""A sweep's verdict: the runs that hold and fail the campaign's expect, counted per level; exit 1
when any fails (as pytest), 0 when all hold; condition (32)'s tables say what they compare."""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from harness.campaign.maps import summarize, summary_text
from harness.cli.main import main
from harness.paths import data_path

BASE = str(data_path("test_cases") / "turn_085_left.yaml")


def campaign(folder: Path, turns, **fields) -> Path:
    spec = {
        "name": "verdicts",
        "base": BASE,
        "path": {"corner": {"turn_deg": 0, "leg_in": 1.0, "leg_out": 1.0}},
        "axes": {"path.corner.turn_deg": {"values": list(turns)}, "controller.speed": {"values": [0.2]}},
    }
    spec.update(fields)
    path = folder / "c.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def test_failing_expectations_exit_1_and_are_counted(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["sweep", str(campaign(tmp_path, [30.0, 60.0, 120.0, 150.0])), "--out", str(out)]) == 1
    text = capsys.readouterr().out
    assert "kinematic: holds on 2 of 4 runs, fails on 2, 0 errors: FAILS" in text
    assert text.strip().splitlines()[-1] == "FAIL: the campaign's expect holds on 2 of 4 runs, fails on 2, 0 errors"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["expectation"]["kinematic"] == {"runs": 4, "holds": 2, "fails": 2, "errors": 0}
    assert summary["expect"] == {"goal_reached": True}


def test_holding_expectations_exit_0(tmp_path, capsys):
    assert main(["sweep", str(campaign(tmp_path, [30.0, 60.0])), "--out", str(tmp_path / "o")]) == 0
    assert "PASS: the campaign's expect holds on 2 of 2 runs, fails on 0, 0 errors" in capsys.readouterr().out


def test_an_expect_of_reversal_holds_where_the_corner_reverses(tmp_path, capsys):
    path = campaign(tmp_path, [120.0, 150.0], expect={"goal_reached": False, "directions": ["forward", "reversed"]})
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 0


def test_condition_32_tables_per_corner_strategy_say_what_they_compare():
    """A strategy that turns before driving makes 'predicted reversed, went forward' its success."""

    def row(corner, predicted, observed, passed=True):
        return {
            "index": 0,
            "params": {"controller.corner": corner},
            "fidelity": "kinematic",
            "outcome": "goal",
            "passed": passed,
            "segments": [{"activated_at": 1.0, "predicted_direction": predicted, "direction": observed}],
            "error": None,
        }

    rows = [row("none", "reversed", "reversed", False), row("rotate", "reversed", "forward"), row("arc", "forward", "forward")]
    for i, r in enumerate(rows):
        r["index"] = i
        r["params"]["path.corner.turn_deg"] = float(i)
    summary = summarize(rows, ["kinematic"], {"goal_reached": True})
    text = summary_text(summary)
    assert "corner strategy none" in text and "corner strategy rotate" in text and "corner strategy arc" in text
    assert "with rotate: 1 segments predicted reversed went forward (the strategy turned the robot first)" in text
    assert "is the strategy working, not a disagreement" in text
    assert summary["condition_32_by_corner"]["kinematic"]["none"]["reversed"]["reversed"] == 1
    assert summary["expectation"]["kinematic"] == {"runs": 3, "holds": 2, "fails": 1, "errors": 0}
    plain = summary_text(summarize(rows[:1], ["kinematic"]))
    assert "agreement: 1 of 1 segments (100.0 %)" in plain and "corner strategy none" not in plain
