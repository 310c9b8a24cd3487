"""Plant parameters as campaign axes and falsification dimensions: the robot is part of the
scenario space (categorical values included), swept on Dask with the campaign's resume, and
searched by the falsifier (on Dask workers, with its journal's resume)."""

import json
from pathlib import Path

import pytest
import yaml

from harness.campaign.spec import load_campaign, parse_campaign
from harness.campaign.sweep import sweep
from harness.cases.space import make_scenario
from harness.cli.main import main
from harness.errors import CaseError
from harness.falsify import search
from harness.falsify.problem import load_problem, parse_problem
from harness.falsify.search import Journal, falsify
from harness.plants.mujoco import level_params
from harness.sim.cluster import DaskRuns

ROOT = Path(__file__).resolve().parent.parent
HOLDS = ROOT / "falsification" / "corner_holds_below_60.yaml"

#: Fig. 7's corner cut short, over a population on mujoco-field (which a search drops: one robot a point).
SHORT = {
    "name": "short_corner",
    "description": "Fig. 7's obtuse corner, 5 s",
    "path": [[0.0, 0.0], [0.5, 0.0], [0.45, 1.0]],
    "initial_state": {"x": 0.0, "y": 0.0, "heading": 0.0},
    "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
    "duration": 5,
    "fidelity": ["mujoco-field"],
    "plant": {"uncertain": "default", "samples": 4},
    "expect": {"goal_reached": False, "directions": ["forward", "reversed"], "sample_fraction": 0.5},
}


def test_plant_parameters_are_axes_of_the_scenario_space():
    base = {**SHORT, "plant": {}, "expect": {"goal_reached": False}}
    values = {"plant.latency": 0.15000000000000002, "plant.smoother": "turtlebot", "plant.wheel_radius_delta": 1e-4}
    sc = make_scenario(base, values)
    assert sc.ok, sc.error
    assert sc.case.plant == {"latency": 0.15000000000000002, "smoother": "turtlebot", "wheel_radius_delta": 1e-4}
    params = level_params("mujoco-field", sc.case.plant)
    assert params.latency == pytest.approx(0.15) and params.smoother.form == "turtlebot"
    assert params.wheel_radius == pytest.approx((0.03495, 0.03505))
    bad = make_scenario(base, {"plant.smoother": "fast"}, source="c.yaml[3]")
    assert not bad.ok and bad.error.startswith("c.yaml[3]: plant.smoother: unknown preset 'fast'")
    off_grid = make_scenario(base, {"plant.latency": 0.1234567}, source="c.yaml[4]")
    assert not off_grid.ok and "plant.latency" in off_grid.error and "whole multiple" in off_grid.error


def test_a_sweep_over_the_robot_runs_on_dask_and_resumes(tmp_path):
    data = {
        "name": "robots",
        "base": {**SHORT, "plant": {}, "expect": {"goal_reached": False}},
        "axes": {"plant.latency": {"linspace": [0.1, 0.3, 2]}, "plant.smoother": {"values": ["none", "kobuki_core"]}},
        "fidelity": ["mujoco-field"],
        "expect": {"directions": ["forward", "reversed"]},
    }
    campaign = parse_campaign(data, "robots.yaml", tmp_path)
    out = tmp_path / "out"
    result = sweep(campaign, out, workers=1)
    assert len(result.rows) == 4 and not any(r["error"] for r in result.rows)
    assert [r["params"]["plant.smoother"] for r in result.rows] == ["none", "kobuki_core", "none", "kobuki_core"]
    assert {r["engine"] for r in result.rows} == {"scalar"}
    # the runs differ by their robot: not one run four times
    assert len({r["max_path_distance"] for r in result.rows}) == 4
    assert (out / "map.png").read_bytes()[:4] == b"\x89PNG"
    again = sweep(campaign, out, workers=1, on_row=lambda row: pytest.fail("a resumed sweep ran a job again"))
    assert again.rows == result.rows


def write_problem(tmp_path, **changes):
    (tmp_path / "short.yaml").write_text(yaml.safe_dump(SHORT, sort_keys=False))
    data = {
        "name": "robot_search",
        "base": "short.yaml",
        "space": {
            "plant.latency": [0.1, 0.35],
            "plant.smoother": ["none", "kobuki_core", "turtlebot"],
            "plant.wheel_lag": [0.0, 0.1],
        },
        "requirement": "direction[1]",
        "optimizer": "random",
        "budget": 3,
        "seed": 4,
        "fidelity": "mujoco-field",
    }
    data.update(changes)
    f = tmp_path / "search.yaml"
    f.write_text(yaml.safe_dump(data, sort_keys=False))
    return f


def test_a_search_over_the_robot_maps_its_box_and_drops_the_population(tmp_path):
    problem = load_problem(write_problem(tmp_path))
    assert problem.choices == {"plant.smoother": ("none", "kobuki_core", "turtlebot")}
    assert "plant.smoother in {none, kobuki_core, turtlebot}" in problem.space_text()
    assert problem.params([0.0, 0.0, 0.0])["plant.smoother"] == "none"
    assert problem.params([0.0, 0.5, 0.0])["plant.smoother"] == "kobuki_core"
    assert problem.params([1.0, 1.0, 1.0]) == {"plant.latency": 0.35, "plant.smoother": "turtlebot", "plant.wheel_lag": 0.1}
    assert problem.params([0.33333, 0.0, 0.0])["plant.latency"] == 0.183  # whole physics steps, as a population's
    assert "uncertain" not in problem.base["plant"] and "sample_fraction" not in problem.base["expect"]
    assert problem.requirement.expect == {"directions": ["any", "reversed"]}
    assert problem.requirement.criterion == "direction[1]"


def test_a_search_on_dask_workers_is_the_search_made_here(tmp_path):
    problem = load_problem(write_problem(tmp_path))
    here = falsify(problem)
    with DaskRuns(1) as executor:
        there = falsify(problem, executor=executor, batch=2)
    assert [(e.index, e.params, e.robustness) for e in there.history] == [(e.index, e.params, e.robustness) for e in here.history]
    assert len(here.history) == 3 and len({e.params["plant.smoother"] for e in here.history} | {"x"}) >= 2


def test_a_rerun_resumes_from_the_journal(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    args = ["falsify", str(HOLDS), "--budget", "6", "--optimizer", "random", "--out", str(out), "--json", "-"]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)
    (journal,) = out.glob("corner_holds_below_60.*.jsonl")
    assert len(journal.read_text().splitlines()) == 6

    def no_run(*a, **k):
        raise AssertionError("a journalled evaluation ran again")

    monkeypatch.setattr(search.engine, "run", no_run)
    assert main(args) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["history"] == first["history"] and again["min_robustness"] == first["min_robustness"]
    # a larger budget runs only the new evaluations
    monkeypatch.undo()
    assert main(args[:3] + ["8"] + args[4:]) == 0
    more = json.loads(capsys.readouterr().out)
    assert more["history"][:6] == first["history"] and len(more["history"]) == 8
    assert len(journal.read_text().splitlines()) == 8
    # another problem is another journal: nothing of this one is taken for it
    problem = load_problem(HOLDS)
    changed = {**yaml.safe_load(HOLDS.read_text()), "budget": 5, "seed": 9, "sigma0": 0.2}
    other = Journal(parse_problem(changed, "x", HOLDS.parent), out)
    assert other.path != Journal(problem, out).path and other.rows == {}


def _journalled(tmp_path, capsys) -> tuple[list[str], Path, dict]:
    out = tmp_path / "out"
    args = ["falsify", str(HOLDS), "--budget", "4", "--optimizer", "random", "--out", str(out), "--json", "-"]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)
    (journal,) = out.glob("corner_holds_below_60.*.jsonl")
    return args, journal, first


def _edit_robustness(line: bytes) -> bytes:
    row = json.loads(line)
    row["robustness"] = -1.0  # a counterexample written in by hand
    return json.dumps(row).encode()


@pytest.mark.parametrize(
    "damage",
    [
        pytest.param(lambda lines: [lines[0], _edit_robustness(lines[1]), *lines[2:]], id="a robustness edited"),
        pytest.param(lambda lines: [lines[0], b"42", *lines[2:]], id="JSON but not an evaluation"),
        pytest.param(lambda lines: [lines[0], b"{}", *lines[2:]], id="an empty object"),
        pytest.param(lambda lines: [lines[0], b"\xff\xfe not UTF-8", *lines[2:]], id="not UTF-8"),
        pytest.param(lambda lines: [lines[0], b"[" * 5000, *lines[2:]], id="nested deep"),
        pytest.param(lambda lines: [lines[0], lines[1].replace(b'"check": "', b'"check": "0'), *lines[2:]], id="a check changed"),
    ],
)
def test_a_journal_line_that_is_not_this_searchs_is_refused_in_one_line(tmp_path, capsys, damage):
    args, journal, _ = _journalled(tmp_path, capsys)
    before = damage(journal.read_bytes().splitlines())
    journal.write_bytes(b"\n".join(before) + b"\n")
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {journal}: line 2: is not an evaluation of this search (edited, corrupted, or another search's); "
                   "remove the file to search afresh"]
    assert journal.read_bytes() == b"\n".join(before) + b"\n"  # refused, not repaired behind the user's back


def test_a_journal_line_cut_short_is_run_again(tmp_path, capsys):
    args, journal, first = _journalled(tmp_path, capsys)
    lines = journal.read_bytes().splitlines()
    journal.write_bytes(b"\n".join(lines[:3]) + b"\n" + lines[3][:17])  # the last evaluation cut short
    assert main(args) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["history"] == first["history"]
    assert journal.read_bytes().splitlines() == lines


@pytest.mark.parametrize(
    "changes, field, words",
    [
        ({"space": {"plant.smoother": ["none"]}}, "space.plant.smoother", "two or more different names"),
        ({"space": {"plant.smoother": ["none", "none"]}}, "space.plant.smoother", "two or more different names"),
        ({"space": {"plant.smoother": ["none", 3]}}, "space.plant.smoother", "[low, high] or a list of names"),
        ({"space": {"plant.latency": [0.1, 0.2, 0.3]}}, "space.plant.latency", "[low, high] or a list of names"),
        ({"space": {"plant.smoother": "none"}}, "space['plant.smoother']", "must be of type array"),
        ({"space": {"plant.latency": [0.3, 0.1]}}, "space.plant.latency", "low < high"),
        ({"requirement": "direction[5]"}, "requirement", "no direction of segment 5"),
    ],
)
def test_bad_robot_searches_are_refused(tmp_path, changes, field, words):
    f = write_problem(tmp_path, **changes)
    with pytest.raises(CaseError) as info:
        load_problem(f)
    assert info.value.field == field and words in str(info.value), str(info.value)


def test_a_box_the_base_cannot_run_is_refused_before_any_run(tmp_path, capsys):
    f = write_problem(tmp_path, space={"plant.latency": [0.1, 12.0]})
    assert main(["falsify", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "plant.latency" in err and "is not a valid case" in err


@pytest.mark.parametrize("uncertain", ["default", {"latency": [0.1, 0.3]}])
def test_a_campaign_axis_over_a_key_the_base_leaves_uncertain_is_refused_at_load(tmp_path, uncertain):
    base = yaml.safe_load((ROOT / "test_cases" / "paper_fig7_kobuki_obtuse.yaml").read_text())
    base["plant"] = {"uncertain": uncertain, "samples": 4}
    campaign = {
        "name": "latency_over_a_population",
        "base": base,
        "fidelity": ["mujoco-field"],
        "axes": {"plant.latency": {"values": [0.1, 0.2]}},
    }
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump(campaign))
    with pytest.raises(CaseError) as info:
        load_campaign(f)
    assert info.value.field == "axes.plant.latency" and "leaves plant.latency uncertain" in str(info.value)
