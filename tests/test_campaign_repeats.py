"""A seed axis does not re-run the levels without noise: their runs at every seed value but the
first are rebuilt from the first's when the table is assembled (engine.plan, rows.repeat_row),
the same rows as running them; resuming, journals that hold them, and refused scenarios."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from harness.campaign.engine import JOURNAL, _rows, plan, read_journal, run_campaign, run_job
from harness.campaign.folder import journal_line
from harness.campaign.rows import dumps, error_row, run_row
from harness.campaign.spec import load_campaign
from harness.campaign.sweep import sweep
from harness.cases.levels import FIDELITY_LEVELS, STOCHASTIC_LEVELS, is_stochastic
from harness.cli.main import main
from harness.paths import data_path
from harness.sim import batch

BASE = str(data_path("test_cases") / "turn_085_left.yaml")
LEVELS = ["kinematic", "mujoco-ideal", "mujoco-field"]


def seed_campaign(folder: Path, speeds=(0.3,), seeds=(0, 1), fidelity=LEVELS, duration=4.0):
    """Two corners (30 and 120 deg) at `speeds`, times the seed axis, `duration` s each."""
    spec = {
        "name": "seeds",
        "base": BASE,
        "path": {"corner": {"turn_deg": 0, "leg_in": 0.5, "leg_out": 0.5}},
        "axes": {
            "path.corner.turn_deg": {"values": [30.0, 120.0]},
            "controller.speed": {"values": list(speeds)},
            "plant.seed": {"values": list(seeds)},
        },
        "fidelity": list(fidelity),
    }
    file = folder / "seeds.yaml"
    file.write_text(yaml.safe_dump(spec, sort_keys=False))
    campaign = load_campaign(file)
    campaign.base["duration"] = duration
    return campaign


def without_same_as(row):
    return {k: v for k, v in row.items() if k != "same_as"}


def test_only_mujoco_field_is_stochastic():
    assert STOCHASTIC_LEVELS == ("mujoco-field",)
    assert [level for level in FIDELITY_LEVELS if is_stochastic(level)] == ["mujoco-field"]


def test_plan_runs_a_level_without_noise_at_the_first_seed_only(tmp_path):
    campaign = seed_campaign(tmp_path, seeds=(0, 1, 2))  # 2 scenarios x 3 seeds = 6 points
    jobs = plan(campaign)
    runs = [(job.index, job.fidelity) for job, _ in jobs.runs]
    first = {0, 3}  # the points at seed 0 (the seed axis varies fastest)
    assert sorted(i for i, level in runs if level != "mujoco-field") == sorted([*first, *first])
    assert sorted(i for i, level in runs if level == "mujoco-field") == list(range(6))
    repeats = {(r.job.index, r.job.fidelity): r.of[0] for r in jobs.repeats}
    assert repeats == {(i, level): 3 * (i // 3) for i in range(6) if i not in first for level in ("kinematic", "mujoco-ideal")}
    assert len(jobs.keys) == 6 * 3  # the table keeps a row per point and level


def test_rebuilt_rows_are_the_rows_running_them_gives(tmp_path):
    campaign = seed_campaign(tmp_path)
    result = sweep(campaign, tmp_path / "out", workers=1, draw=False)
    assert len(result.rows) == 4 * 3
    journal = read_journal(tmp_path / "out", campaign)
    assert len(journal) == 2 * 2 + 4  # kinematic and mujoco-ideal at seed 0, mujoco-field at both
    rows = {(r["index"], r["fidelity"]): r for r in result.rows}
    repeats = {(r.job.index, r.job.fidelity): r for r in plan(campaign).repeats}
    assert set(repeats) == {(1, "kinematic"), (1, "mujoco-ideal"), (3, "kinematic"), (3, "mujoco-ideal")}
    for (index, level), row in rows.items():
        assert row["same_as"] == (index - 1 if (index, level) in repeats else None)
        assert row["params"] == campaign.points()[index] and row["scenario"] == f"seeds.{index}"
    # what running the repeats gives, on the engine that would have run each
    job = repeats[(1, "mujoco-ideal")].job
    assert without_same_as(rows[(1, "mujoco-ideal")]) == json.loads(dumps(run_job(job)))
    case = campaign.scenario(3, campaign.points()[3], tuple(LEVELS)).case
    assert batch.supports(case, "kinematic")
    (ran,) = batch.run_batch([case])
    expected = run_row(3, campaign.points()[3], "kinematic", "python", "batch", ran.as_dict(), case.plant)
    assert without_same_as(rows[(3, "kinematic")]) == json.loads(dumps(expected))
    # the noise seed still decides mujoco-field's runs: each ran with its own seed
    assert [rows[(i, "mujoco-field")]["seed"] for i in range(4)] == [0, 1, 0, 1]
    assert rows[(1, "mujoco-field")]["same_as"] is None
    counting = result.summary["counting"]["mujoco-ideal"]
    assert (counting["rows"], counting["counted"], counting["repeats_differ"]) == (4, 2, 0)


def test_resume_with_a_seed_axis_gives_the_same_table_and_json(tmp_path):
    path = tmp_path / "seeds.yaml"
    seed_campaign(tmp_path, fidelity=["kinematic", "mujoco-ideal"])
    spec = yaml.safe_load(path.read_text())
    spec["base"] = {**yaml.safe_load(Path(BASE).read_text()), "duration": 4.0}
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    whole, part = tmp_path / "whole", tmp_path / "part"
    code = main(["sweep", str(path), "--out", str(whole), "--workers", "1", "--json", str(tmp_path / "whole.json")])
    failing = 1 if any(not r.get("passed") for r in json.loads((tmp_path / "whole.json").read_text())) else 0
    assert code == failing  # exit 1 when a run fails the campaign's expect
    campaign = load_campaign(path)
    run_campaign(campaign, part, workers=1, stop_after=2)  # 4 runs: 2 kinematic, 2 mujoco-ideal
    lines = (part / JOURNAL).read_text().splitlines(keepends=True)
    assert len(lines) == 2
    (part / JOURNAL).write_text(lines[0] + lines[1][:20])  # killed while writing the second row
    seen = []
    rows = run_campaign(campaign, part, workers=1, on_row=seen.append)
    assert len(seen) == 3 and len(rows) == 8
    assert main(["sweep", str(path), "--out", str(part), "--workers", "1", "--json", str(tmp_path / "part.json")]) == failing
    for name in ("table.csv", "summary.txt", "summary.json"):
        assert (part / name).read_text() == (whole / name).read_text()
    assert json.loads((tmp_path / "part.json").read_text()) == json.loads((tmp_path / "whole.json").read_text())
    assert sum(r["same_as"] is not None for r in json.loads((tmp_path / "whole.json").read_text())) == 4


def test_a_journal_that_holds_the_repeats_keeps_its_rows(tmp_path):
    """A journal that holds the repeats' own runs (proved rows, as a sweep that ran every point
    on every level would write): it resumes with nothing to run, and its table has the rows it
    ran (no `same_as`), the same outcomes."""
    campaign = seed_campaign(tmp_path, fidelity=["kinematic", "mujoco-ideal"])
    new = sweep(campaign, tmp_path / "new", workers=1, draw=False).rows
    old = tmp_path / "old"
    old.mkdir()
    (old / "campaign.json").write_text((tmp_path / "new" / "campaign.json").read_text())
    lines = (tmp_path / "new" / JOURNAL).read_text().splitlines(keepends=True)
    ran = [run_job(r.job) for r in plan(campaign).repeats]  # the repeats, really run
    (old / JOURNAL).write_text("".join(lines) + "".join(journal_line(campaign.fingerprint(), row) for row in ran))
    seen = []
    rows = sweep(campaign, old, workers=1, draw=False, on_row=seen.append).rows
    assert seen == [] and len(rows) == len(new) == 8
    assert all(r["same_as"] is None for r in rows)
    assert [r["engine"] for r in rows if r["fidelity"] == "kinematic"] == ["batch", "scalar", "batch", "scalar"]
    fields = ("index", "params", "fidelity", "outcome", "directions", "predicted", "goal_reached", "segments")
    assert [{k: r[k] for k in fields} for r in rows] == [{k: json.loads(dumps(r))[k] for k in fields} for r in new]
    assert (old / "summary.json").read_text() == (tmp_path / "new" / "summary.json").read_text()


def test_a_refused_first_seed_makes_error_rows_at_every_seed(tmp_path):
    campaign = seed_campaign(tmp_path, speeds=(0.3, -0.1), fidelity=["kinematic"], duration=2.0)
    rows = sweep(campaign, tmp_path / "out", draw=False).rows
    refused = [r for r in rows if r["params"]["controller.speed"] < 0]
    assert len(refused) == 4 and all(r["outcome"] == "error" and r["same_as"] is None for r in refused)
    # the same error, each naming its own scenario
    assert {r["error"].replace(f"[{r['index']}]", "[i]") for r in refused} == {
        refused[0]["error"].replace(f"[{refused[0]['index']}]", "[i]")
    }
    assert "controller.speed: must be >= 0.001" in refused[0]["error"]
    assert [r["same_as"] for r in rows if r not in refused] == [None, 0, None, 4]


def test_a_seed_the_loader_refuses_leaves_the_next_seed_to_run(tmp_path):
    campaign = seed_campaign(tmp_path, seeds=(-1, 0, 1), fidelity=["kinematic"], duration=2.0)
    jobs = plan(campaign)
    assert [r.of[0] for r in jobs.repeats] == [1, 4]  # seed 0 is the first seed that runs
    rows = sweep(campaign, tmp_path / "out", draw=False).rows
    assert [r["outcome"] == "error" for r in rows] == [True, False, False] * 2
    assert "plant.seed" in rows[0]["error"] and [r["same_as"] for r in rows] == [None, None, 1, None, None, 4]


@pytest.mark.parametrize("error", ["the simulation diverged at t = 1.2 s", "the FMU refused the scenario"])
def test_a_run_that_failed_at_the_first_seed_fails_at_every_seed(tmp_path, error):
    """A run error (not the loader's) of a level without noise would repeat: the repeat is the
    same error row, with its own index and params."""
    campaign = seed_campaign(tmp_path, fidelity=["mujoco-ideal"])
    points = campaign.points()
    done = {(0, "mujoco-ideal", "python"): error_row(0, points[0], "mujoco-ideal", "python", error)}
    (row,) = _rows(done, plan(campaign))[1:]
    assert (row["index"], row["params"], row["outcome"], row["error"], row["same_as"]) == (1, points[1], "error", error, 0)
