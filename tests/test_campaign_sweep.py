"""Campaign files, the sweep's rows and outputs, resuming, and bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import yaml

from harness.campaign.engine import JOURNAL, run_campaign
from harness.campaign.spec import load_campaign
from harness.campaign.sweep import sweep
from harness.cli.main import main
from harness.errors import CaseError
from harness.paths import data_path

CAMPAIGNS = data_path("campaigns")
BASE = str(data_path("test_cases") / "turn_085_left.yaml")


def write_campaign(folder: Path, **fields) -> Path:
    spec = {
        "name": "small",
        "base": BASE,
        "path": {"corner": {"turn_deg": 0, "leg_in": 1.0, "leg_out": 1.0}},
        "axes": {"path.corner.turn_deg": {"values": [30.0, 120.0]}, "controller.speed": {"values": [0.2, 0.4]}},
    }
    spec.update(fields)
    path = folder / "small.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


@pytest.mark.parametrize("name", sorted(p.name for p in CAMPAIGNS.glob("*.yaml")))
def test_shipped_campaigns_load(name):
    campaign = load_campaign(CAMPAIGNS / name)
    points = campaign.points()
    assert points and all(campaign.scenario(i, p).ok for i, p in enumerate(points[:5]))


def test_grid_random_and_lhs_samples(tmp_path):
    grid = load_campaign(write_campaign(tmp_path)).points()
    assert len(grid) == 4 and {p["controller.speed"] for p in grid} == {0.2, 0.4}
    axes = {"path.corner.turn_deg": {"linspace": [0, 180, 5]}, "controller.speed": {"values": [0.1, 0.3]}}
    rand = load_campaign(write_campaign(tmp_path, axes=axes, sample={"random": 50, "seed": 3})).points()
    assert len(rand) == 50 and all(0 <= p["path.corner.turn_deg"] <= 180 for p in rand)
    assert rand == load_campaign(write_campaign(tmp_path, axes=axes, sample={"random": 50, "seed": 3})).points()
    lhs = load_campaign(write_campaign(tmp_path, axes=axes, sample={"lhs": 10, "seed": 1})).points()
    # one draw in each tenth of the interval
    assert sorted(int(p["path.corner.turn_deg"] // 18) for p in lhs) == list(range(10))


@pytest.mark.parametrize(
    "fields, field",
    [
        ({"axes": {"controller.speed": {"value": [1]}}}, "axes.controller.speed"),
        ({"axes": {"controller.speed": {"linspace": [0, 1]}}}, "axes.controller.speed"),
        ({"axes": {"path.corner.turn": {"values": [1]}}}, "axes.path.corner.turn"),
        ({"axes": {"path.zigzag.n": {"values": [1]}}}, "axes.path.zigzag.n"),
        ({"sample": {"random": 0}}, "sample"),
        ({"sample": "all"}, "sample"),
        ({"fidelity": ["mujoco-real"]}, "fidelity[0]"),
        ({"controler": "python"}, "controler"),
        ({"base": "no_such_case.yaml"}, None),
        ({"axes": {"path.corner.turn_deg": {"linspace": [0, 1, 1001]}, "controller.speed": {"linspace": [0, 1, 1001]}}}, "axes"),
    ],
)
def test_bad_campaign_names_the_field(tmp_path, fields, field):
    with pytest.raises(CaseError) as err:
        load_campaign(write_campaign(tmp_path, **fields))
    assert err.value.field == field or (field is None and "no such file" in str(err.value))


def test_bad_campaign_exits_2_with_one_line(tmp_path, capsys):
    path = write_campaign(tmp_path, sample={"random": -1})
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "small.yaml: sample:" in err


def test_a_campaign_whose_every_scenario_is_refused_exits_2(tmp_path, capsys):
    path = write_campaign(tmp_path, axes={"controller.spede": {"values": [0.1, 0.2]}})
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "every scenario was refused" in err and "controller.spede: unknown key" in err


def test_sweep_rows_outcomes_and_summary(tmp_path):
    campaign = load_campaign(
        write_campaign(
            tmp_path,
            axes={
                "path.corner.turn_deg": {"values": [30.0, 120.0]},
                "controller.speed": {"values": [0.2, -0.1]},  # a negative speed: the loader refuses it
            },
        )
    )
    result = sweep(campaign, tmp_path / "out")
    rows = {(r["params"]["path.corner.turn_deg"], r["params"]["controller.speed"]): r for r in result.rows}
    assert rows[(30.0, 0.2)]["outcome"] == "goal" and rows[(30.0, 0.2)]["passed"] is True
    assert rows[(120.0, 0.2)]["outcome"] == "reversed@1"
    assert rows[(120.0, 0.2)]["first_failure_kind"] == "reversed" and rows[(120.0, 0.2)]["predicted"] == "forward reversed"
    bad = rows[(30.0, -0.1)]
    assert bad["outcome"] == "error" and "controller.speed: must be >= 0.001" in bad["error"]
    table = result.summary["condition_32"]["kinematic"]
    assert table["forward"]["forward"] == 3 and table["reversed"]["reversed"] == 1  # segments driven
    with open(tmp_path / "out" / "table.csv") as handle:
        table_rows = list(csv.DictReader(handle))
    assert [r["outcome"] for r in table_rows] == ["goal", "error", "reversed@1", "error"]
    assert (tmp_path / "out" / "map.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "out" / "table.parquet").is_file()


def test_json_rows_carry_params_and_the_run_fields(tmp_path):
    target = tmp_path / "rows.json"
    # 120 deg reverses: two of the four runs fail the campaign's expect (the goal), so exit 1
    assert main(["sweep", str(write_campaign(tmp_path)), "--out", str(tmp_path / "o"), "--json", str(target)]) == 1
    rows = json.loads(target.read_text())
    assert len(rows) == 4
    assert set(rows[0]["params"]) == {"path.corner.turn_deg", "controller.speed"}
    assert {"scenario", "fidelity", "goal_reached", "segments", "criteria"} <= set(rows[0])


def test_resume_skips_done_runs_and_gives_the_same_table(tmp_path):
    """An interrupted sweep, resumed, writes the table an uninterrupted one writes; the MuJoCo
    level runs on a one-worker Dask LocalCluster, kinematic on the batch engine."""
    path = write_campaign(
        tmp_path,
        axes={"path.corner.turn_deg": {"values": [30.0, 120.0, 60.0]}, "controller.speed": {"values": [0.3]}},
        fidelity=["kinematic", "mujoco-ideal"],
    )
    campaign = load_campaign(path)
    # short runs: 4 s of simulated time
    campaign.base["duration"] = 4.0
    whole = tmp_path / "whole"
    sweep(campaign, whole, workers=1, draw=False)
    part = tmp_path / "part"
    run_campaign(campaign, part, workers=1, stop_after=4)
    journal = part / JOURNAL
    lines = journal.read_text().splitlines(keepends=True)
    assert len(lines) == 4
    journal.write_text("".join(lines[:3]) + lines[3][: len(lines[3]) // 2])  # killed while writing row 4
    seen = []
    sweep(campaign, part, workers=1, on_row=seen.append, draw=False)
    assert len(seen) == 3  # 6 runs, 3 whole rows kept
    assert (part / "table.csv").read_text() == (whole / "table.csv").read_text()
    assert (part / "summary.txt").read_text() == (whole / "summary.txt").read_text()


def test_resume_refuses_another_campaigns_folder(tmp_path):
    out = tmp_path / "out"
    sweep(load_campaign(write_campaign(tmp_path)), out, draw=False)
    other = write_campaign(tmp_path, axes={"controller.speed": {"values": [0.1]}})
    with pytest.raises(CaseError, match="another campaign"):
        sweep(load_campaign(other), out, draw=False)


def test_shipped_corner_map_shows_what_the_readme_says(tmp_path):
    """README, "The shipped campaigns": the 90 deg boundary, and the missed corners at 0.5 m/s, r = 0.05."""
    # 299 of its 584 runs fail the campaign's expect (the goal): exit 1, as pytest with failures
    assert main(["sweep", str(CAMPAIGNS / "corner_map.yaml"), "--out", str(tmp_path / "out")]) == 1
    with open(tmp_path / "out" / "table.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 73 * 4 * 2
    for r in rows:
        turn, speed, radius = (float(r[k]) for k in ("path.corner.turn_deg", "controller.speed", "controller.switch_radius"))
        if turn > 90:
            assert r["outcome"] == "reversed@1", r
        elif speed == 0.5 and radius == 0.05 and turn >= 65:
            assert r["outcome"] == "missed@1", r
        else:
            assert r["outcome"] == "goal", r


def test_maps_of_a_random_sample_and_of_a_value_axis_that_is_not_a_number(tmp_path):
    axes = {"path.corner.turn_deg": {"linspace": [0, 180, 2]}, "controller.omega_max": {"values": [None, 3.14159]}}
    campaign = load_campaign(write_campaign(tmp_path, axes=axes, sample={"lhs": 40, "seed": 2}))
    result = sweep(campaign, tmp_path / "lhs")
    assert (tmp_path / "lhs" / "map.png").stat().st_size > 10_000
    outcomes = {r["outcome"] for r in result.rows}
    assert "goal" in outcomes and "reversed@1" in outcomes
