"""Falsification: the search finds the failing scenario, writes it as a case that fails, and
reports what the issue asks; bad falsification files are refused with one line."""

import json
import os
from pathlib import Path

import pytest
import yaml

from harness.cases.loader import load_case
from harness.cli.main import main
from harness.falsify.problem import load_problem
from harness.falsify.search import falsify, summarize
from harness.sim.runner import run_case

ROOT = Path(__file__).resolve().parent.parent
CORNER = ROOT / "falsification" / "corner_reaches_goal.yaml"
HOLDS = ROOT / "falsification" / "corner_holds_below_60.yaml"


def test_cma_falsifies_the_corner_space_and_the_case_it_writes_fails(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["falsify", str(CORNER), "--budget", "40", "--seed", "3", "--out", str(out), "--json", "-"]) == 1
    report = json.loads(capsys.readouterr().out)
    for key in ("falsified", "min_robustness", "evaluations", "best", "history"):
        assert key in report
    assert report["falsified"] and report["min_robustness"] < 0
    assert report["evaluations"] == len(report["history"]) <= 40
    assert report["history"][-1]["robustness"] == report["min_robustness"]  # it stops at the first negative
    assert all(h["robustness"] >= 0 for h in report["history"][:-1])
    case_file = Path(report["best"]["case"])
    assert case_file.exists() and Path(report["best"]["plot"]).stat().st_size > 10_000
    # A ready case: loads, fails with exit 1, and reruns to the robustness the search saw.
    assert main(["run", str(case_file)]) == 1
    case = load_case(case_file)
    (c,) = [c for c in run_case(case).criteria if c.name == "stl.reaches_goal"]
    assert c.margin == report["min_robustness"]
    text = case_file.read_text()
    assert "tfl-harness falsify" in text and "--seed 3" in text  # how it was found
    assert set(report["best"]["params"]) == {"path.corner.turn_deg", "initial_state.heading", "controller.speed"}


def test_a_holding_space_is_not_falsified_and_its_closest_call_passes(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["falsify", str(HOLDS), "--budget", "8", "--out", str(out), "--json", "-"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert not report["falsified"] and report["evaluations"] == 8 and report["min_robustness"] > 0
    assert main(["run", report["best"]["case"]]) == 0


def test_the_search_is_reproducible_by_seed_and_differs_between_seeds():
    problem = load_problem(HOLDS)
    a, b, c = (falsify(problem, seed, 6, "random") for seed in (5, 5, 6))
    assert [e.params for e in a.history] == [e.params for e in b.history]
    assert [e.robustness for e in a.history] == [e.robustness for e in b.history]
    assert [e.params for e in a.history] != [e.params for e in c.history]
    for e in a.history:  # inside the box
        assert 0 <= e.params["path.corner.turn_deg"] <= 60 and 0.1 <= e.params["controller.speed"] <= 0.2
        assert e.params["controller.switch_radius"] == 0.5  # the fixed value


def test_repeat_reports_the_arch_comp_figures(tmp_path, capsys):
    args = ["falsify", str(CORNER), "--budget", "15", "--repeat", "3", "--optimizer", "random", "--out", str(tmp_path)]
    assert main(args + ["--json", "-"]) == 1
    report = json.loads(capsys.readouterr().out)
    runs = report["runs"]
    assert [r["seed"] for r in runs] == [0, 1, 2] and report["searches"] == 3
    sims = sorted(r["evaluations"] for r in runs if r["falsified"])
    assert report["falsified_searches"] == len(sims) and report["falsification_rate"] == len(sims) / 3
    assert report["mean_simulations"] == pytest.approx(sum(sims) / len(sims))
    assert report["median_simulations"] == sims[len(sims) // 2]
    assert (tmp_path / "corner_reaches_goal_convergence.png").exists()
    for seed in (0, 1, 2):
        assert (tmp_path / f"corner_reaches_goal_seed{seed}.yaml").exists()


def test_summary_of_searches():
    problem = load_problem(CORNER)
    outcomes = [falsify(problem, seed, 10, "random") for seed in (0, 1)]
    s = summarize(outcomes)
    assert s.runs == 2 and s.falsified == sum(o.falsified for o in outcomes)
    assert s.min_robustness == min(e.robustness for o in outcomes for e in o.history)


def write(tmp_path, **changes):
    data = yaml.safe_load(CORNER.read_text())
    data["base"] = str(ROOT / "test_cases" / "turn_060_left.yaml")
    for key, value in changes.items():
        if value is None:
            data.pop(key)
        else:
            data[key] = value
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    return f


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"requirement": "reaches_gaol"}, "requirement"),
        ({"requirement": "always (path_dist <= 1)"}, "requirement"),
        ({"requirement": {"near": "always (x <="}}, "requirement"),
        ({"space": {"controller.speed": [0.6, 0.1], "path.corner.turn_deg": [0, 1]}}, "space.controller.speed"),
        ({"space": {"path.corner.angle": [0, 1], "controller.speed": [0.1, 0.2]}}, "space.path.corner.angle"),
        ({"space": {"controller.speed": [-1.0, 0.2], "path.corner.turn_deg": [0, 1]}}, "space"),
        ({"budget": 0}, "budget"),
        ({"optimizer": "nelder"}, "optimizer"),
        ({"seed": None}, "seed"),
        ({"budgte": 3}, "budgte"),
        ({"base": "no_such_case.yaml"}, None),
    ],
)
def test_a_bad_falsification_file_exits_2_with_one_line_naming_the_field(tmp_path, capsys, changes, field):
    f = write(tmp_path, **changes)
    assert main(["falsify", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("error: ")
    if field:
        assert f"{f}: {field}" in err


MISSED = ROOT / "falsification" / "corner_missed_below_90.yaml"


def assert_missed_waypoint(case_file):
    """The written case is the missed-waypoint mode: below 90 deg, nothing reverses, no goal."""
    case = load_case(case_file)
    result = run_case(case)
    assert not result.metrics.goal_reached
    assert [s.direction for s in result.metrics.segments] == ["forward", "missed"]
    assert 0 < result.metrics.segments[1].turn_angle_deg < 90


def test_cma_finds_the_missed_waypoint_mode_below_90_deg(tmp_path, capsys):
    assert main(["falsify", str(MISSED), "--seed", "5", "--budget", "20", "--out", str(tmp_path), "--json", "-"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["falsified"]
    assert_missed_waypoint(report["best"]["case"])


FULL = pytest.mark.skipif(
    os.environ.get("TFL_FALSIFY_FULL") != "1", reason="the README's falsification results (minutes): set TFL_FALSIFY_FULL=1"
)


def repeat10(file, tmp_path, capsys, optimizer="cma"):
    main(["falsify", str(file), "--repeat", "10", "--optimizer", optimizer, "--out", str(tmp_path / optimizer), "--json", "-"])
    return json.loads(capsys.readouterr().out)


@FULL
def test_readme_corner_space_cma_and_random_falsify_every_seed(tmp_path, capsys):
    cma, rnd = repeat10(CORNER, tmp_path, capsys), repeat10(CORNER, tmp_path, capsys, "random")
    assert cma["falsification_rate"] == 1.0 and rnd["falsification_rate"] == 1.0
    for r in cma["runs"]:
        assert main(["run", r["best"]["case"]]) == 1


@FULL
def test_readme_holding_space_is_never_falsified(tmp_path, capsys):
    report = repeat10(HOLDS, tmp_path, capsys)
    assert report["falsified_searches"] == 0 and report["min_robustness"] > 0
    assert all(r["min_robustness"] > 0 for r in report["runs"])


@FULL
def test_readme_missed_waypoint_mode_is_found_unaided(tmp_path, capsys):
    report = repeat10(MISSED, tmp_path, capsys)
    assert report["falsified_searches"] >= 9
    for r in report["runs"]:
        if r["falsified"]:
            assert_missed_waypoint(r["best"]["case"])


def test_an_inline_formula_is_the_requirement_and_the_written_case_states_it(tmp_path, capsys):
    # 2 m: it can fail (0.6 m/s for 30 s reaches 18 m); 20 m cannot (CANNOT_FAIL below).
    f = write(tmp_path, requirement="always (path_distance <= 2)", budget=2, optimizer="random")
    assert main(["falsify", str(f), "--out", str(tmp_path / "o"), "--json", "-"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["requirement"]["criterion"] == "stl.requirement" and not report["falsified"]
    case = load_case(report["best"]["case"])
    assert dict(case.expect.stl) == {"requirement": "always (path_distance <= 2)"}
    assert case.expect.goal_reached is None  # the requirement alone


# The colleague's example: 0.6 m/s for 30 s travels 18 m at most, so no scenario of the corner
# space can take the robot 20 m from the path (the loader refuses such a case: check_stl).
CANNOT_FAIL = "always (path_distance <= 20)"


def test_a_requirement_that_cannot_fail_anywhere_stops_after_the_probe_with_one_line(tmp_path, console_script):
    import subprocess

    from harness.errors import CaseError
    from harness.falsify.search import VACUITY_PROBE

    f = write(tmp_path, requirement=CANNOT_FAIL, budget=200)
    proc = subprocess.run(
        [console_script, "falsify", str(f), "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(f"error: {f}: requirement: cannot fail on any of the {VACUITY_PROBE} scenarios tried")
    assert "expect.stl.requirement" in line and "can never fail" in line  # the loader's reason for the first
    assert not list((tmp_path / "o").glob("*.yaml"))  # no case written
    seen = []
    with pytest.raises(CaseError):
        falsify(load_problem(f), progress=seen.append)
    assert len(seen) == VACUITY_PROBE  # not the budget of 200
    assert all(e.vacuous for e in seen)


def test_a_budget_below_the_probe_whose_every_scenario_cannot_fail_is_refused_as_the_probe(tmp_path, capsys):
    """Fewer scenarios than the probe, all of them unable to fail: exit 2 as at the probe (and as
    a sweep whose every scenario is refused), not a search reported as holding."""
    f = write(tmp_path, requirement=CANNOT_FAIL, budget=5)
    out = tmp_path / "o"
    (out / "corner_reaches_goal_seed0.yaml").parent.mkdir()
    (out / "corner_reaches_goal_seed0.yaml").write_text("an older run's case")
    assert main(["falsify", str(f), "--out", str(out), "--json", str(tmp_path / "r.json")]) == 2
    captured = capsys.readouterr()
    (line,) = captured.err.strip().splitlines()
    assert line.startswith(f"error: {f}: requirement: cannot fail on any of the 5 scenarios tried (seed 0)")
    assert "expect.stl.requirement" in line and "can never fail" in line and "Traceback" not in captured.err
    assert not (tmp_path / "r.json").exists()
    assert (out / "corner_reaches_goal_seed0.yaml").read_text() == "an older run's case"  # the folder as it was


def test_a_requirement_vacuous_in_part_of_the_space_is_searched_and_what_it_writes_loads(tmp_path, capsys):
    # Below 90 deg nothing reverses and the robot stays within a few cm of the path: 6 m holds
    # everywhere, and cannot fail below 0.2 m/s (30 s x 0.2 m/s = 6 m of travel), a fifth of the speeds.
    space = {"path.corner.turn_deg": [0, 60], "initial_state.heading": [-0.5, 0.5], "controller.speed": [0.1, 0.6]}
    f = write(tmp_path, requirement="always (path_distance <= 6)", space=space, budget=40, optimizer="random")
    for seed in (0, 1):
        assert main(["falsify", str(f), "--seed", str(seed), "--out", str(tmp_path / "o"), "--json", "-"]) == 0
        report = json.loads(capsys.readouterr().out)
        assert report["evaluations"] == 40 and 0 < report["vacuous_evaluations"] < 40
        vacuous = {h["evaluation"] for h in report["history"] if h["params"]["controller.speed"] < 0.2}
        assert report["vacuous_evaluations"] == len(vacuous)
        if report["vacuous"] is None:
            case = load_case(report["best"]["case"])
            assert case.controller.speed == report["best"]["params"]["controller.speed"]
        else:
            assert report["best"]["case"] is None and report["best"]["params"]["controller.speed"] < 0.2


@pytest.mark.parametrize("spec", sorted((ROOT / "falsification").glob("*.yaml")), ids=lambda p: p.stem)
def test_the_shipped_requirements_can_fail_on_every_scenario_tried_and_their_cases_load(spec, tmp_path, capsys):
    main(["falsify", str(spec), "--budget", "6", "--out", str(tmp_path), "--json", "-"])
    report = json.loads(capsys.readouterr().out)
    assert report["vacuous"] is None and report["vacuous_evaluations"] == 0
    load_case(report["best"]["case"])


def test_a_written_case_the_loader_refuses_for_another_reason_is_a_bug_that_surfaces(tmp_path, monkeypatch):
    import harness.falsify.search as search

    # Blind the search to vacuity: the loader's refusal of the written case is then unexplained.
    monkeypatch.setattr(search, "vacuity", lambda case: None)
    f = write(tmp_path, requirement=CANNOT_FAIL, budget=3)
    with pytest.raises(RuntimeError, match="a case the loader refuses: .*can never fail"):
        main(["falsify", str(f), "--out", str(tmp_path / "o")])
    assert not list((tmp_path / "o").glob("*.yaml"))


def test_the_falsification_bench_runs_and_measures_something():
    from harness.falsify.bench import bench_falsify

    rate, share = bench_falsify()
    assert rate.value > 0 and rate.unit == "1/s"
    assert share.value < 1.0  # the bare runs take some of the loop's time
