"""Robots x seeds (`plant.seeds_per_robot`, harness.sim.population): the one seed rule, each
robot's share of its seeds, the population's counts with their Clopper-Pearson intervals, one
robot re-run alone over its seeds, and `expect.robot_fraction` (robots passing every criterion)."""

import json
import os
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml
from scipy.stats import beta

from harness.cases.loader import load_case, parse_case
from harness.cases.overrides import parse_override
from harness.cases.uncertainty import robot_data, robots, seed_of
from harness.cli.main import main
from harness.errors import CaseError
from harness.falsify.problem import load_problem, noise_seeds
from harness.sim import population
from harness.sim.runner import run_case
from harness.uncertainty.sensitivity import design_campaign
from tests.test_uncertainty import FIG7, variant

K = 2


def nested(samples=4, k=K, expect=None):
    return variant(plant={**FIG7["plant"], "samples": samples, "seeds_per_robot": k}, expect=expect or {"seed_fraction": 0.5})


@pytest.fixture(scope="module")
def run():
    return run_case(parse_case(nested(), "nested.yaml"), "mujoco-field")


def test_the_seed_rule_keeps_each_robots_first_seed_and_no_two_runs_share_one():
    plant = {"uncertain": FIG7["plant"]["uncertain"], "samples": 4}
    one = robots(plant)
    three = robots({**plant, "seeds_per_robot": 3})
    assert [r.params for r in three] == [r.params for r in one]  # the seeds do not move the robots
    assert [r.seeds for r in three] == [(i, i + 4, i + 8) for i in range(4)]
    assert [r.seeds[0] for r in three] == [r.seed for r in one]  # adding seeds keeps every run made
    every = [s for r in three for s in r.seeds]
    assert len(set(every)) == len(every) == 12
    assert all(seed_of(r.index, j, 4) == s for r in three for j, s in enumerate(r.seeds))
    assert three[1].plant["seeds"] == [1, 5, 9] and "seed" not in three[1].plant
    assert one[1].plant["seed"] == 1 and "seeds" not in one[1].plant


def test_each_robot_runs_on_its_seeds_and_reports_its_share(run):
    assert len(run.samples) == 4
    for s in run.samples:
        assert [seed for seed, _ in s.result.population] == list(s.robot.seeds)
        for j, c in enumerate(s.result.criteria):
            holding = sum(r.criteria[j].passed for _, r in s.result.population)
            assert c.fraction == holding / K
            assert c.passed == (holding >= 1)  # seed_fraction 0.5 of 2 seeds: one


def clopper_pearson(k, n, level=0.95):
    a = 1 - level
    return (0.0 if k == 0 else beta.ppf(a / 2, k, n - k + 1), 1.0 if k == n else beta.ppf(1 - a / 2, k + 1, n - k))


def test_the_population_is_stated_over_robots_and_runs_with_intervals(run):
    data = run.as_dict()
    pop = data["population"]
    passing = sum(s.result.passed for s in run.samples)
    assert pop["robots"] == 4 and pop["seeds_per_robot"] == K and pop["runs"] == 8
    assert pop["passing_every_criterion"] == passing
    assert pop["passing_interval"] == pytest.approx(clopper_pearson(passing, 4))
    assert data["uncertainty"]["seeds_per_robot"] == K
    for c in data["criteria"]:
        info = c["robots"]
        column = [next(x for x in s.result.criteria if x.name == c["name"]) for s in run.samples]
        runs = sum(
            r.criteria[[x.name for x in r.criteria].index(c["name"])].passed for s in run.samples for _, r in s.result.population
        )
        assert info["robots_holding"] == sum(x.passed for x in column)
        assert info["runs_holding"] == runs and info["runs"] == 8
        assert info["robot_shares"] == [x.fraction for x in column]
        assert info["robots_interval"] == pytest.approx(clopper_pearson(info["robots_holding"], 4))
        assert info["runs_interval"] == pytest.approx(clopper_pearson(runs, 8))
        lo, hi = info["runs_interval"]
        assert lo <= info["runs_share"] <= hi
        assert info["rule"] == "holds on >= 1 of 2 seeds (expect.seed_fraction 0.5)"
    assert [s["seeds"] for s in data["samples"]] == [[i, i + 4] for i in range(4)]
    for s in data["samples"]:  # each robot's share of a criterion is the share of its seed runs holding it
        assert [r["seed"] for r in s["seed_runs"]] == s["seeds"]
        for c in s["criteria"]:
            assert c["fraction"] == sum(r["criteria"][c["name"]] for r in s["seed_runs"]) / K


def test_one_robot_re_run_alone_over_its_seeds_gives_its_share(run, tmp_path):
    robot = run.samples[2]
    data = robot_data(nested())
    data["plant"] = dict(robot.robot.plant)  # its JSON `plant`: the drawn values and its seeds
    data["expect"]["seed_fraction"] = 0.5
    f = tmp_path / "robot2.yaml"
    f.write_text(yaml.safe_dump(data, sort_keys=False))
    out = tmp_path / "robot2.json"
    assert main(["run", str(f), "--fidelity", "mujoco-field", "--json", str(out)]) in (0, 1)
    alone = json.loads(out.read_text())
    alone = alone["runs"][0] if isinstance(alone, dict) and "runs" in alone else alone[0]
    assert [s["seed"] for s in alone["seeds"]] == list(robot.robot.seeds)
    assert [(c["name"], c["fraction"], c["passed"]) for c in alone["criteria"]] == [
        (c.name, c.fraction, c.passed) for c in robot.criteria
    ]


def fake(passed):
    return population.Sample(SimpleNamespace(index=0, seed=0, seeds=()), SimpleNamespace(passed=passed))


@pytest.mark.parametrize(("fraction", "passing", "holds"), [(0.75, 3, True), (0.75, 2, False), (1.0, 4, True), (0.5, 1, False)])
def test_robot_fraction_counts_robots_passing_every_criterion(fraction, passing, holds):
    c = population.all_criteria([fake(i < passing) for i in range(4)], fraction)
    assert c.name == "all_criteria" and c.passed is holds and (c.margin > 0) is holds
    assert c.fraction == passing / 4 and c.actual == f"{passing} of 4 robots"


def test_robot_fraction_is_a_criterion_of_its_own_in_the_run(tmp_path):
    # max_deviation of 0.2 mm fails on some robots: per criterion 0.25 of them may fail it, every criterion all
    data = variant(expect={"max_deviation": 0.0002, "sample_fraction": 0.25, "robot_fraction": 1.0})
    result = run_case(parse_case(data, "robots.yaml"), "mujoco-field")
    names = [c.name for c in result.criteria]
    assert names[-1] == "all_criteria"
    passing = sum(s.passed for s in result.samples)
    last = result.criteria[-1]
    assert last.passed is (passing == 4) and last.fraction == passing / 4
    assert result.passed is all(c.passed for c in result.criteria)
    assert result.as_dict()["population"]["passing_every_criterion"] == passing


@pytest.mark.parametrize(
    ("plant", "expect", "field"),
    [
        ({"seeds_per_robot": 2}, {}, "plant.seeds_per_robot"),
        ({}, {"robot_fraction": 0.5}, "expect.robot_fraction"),
    ],
)
def test_population_keys_need_a_population(plant, expect, field):
    data = variant(plant={"seed": 3, **plant}, expect=expect)
    with pytest.raises(CaseError, match=field.replace(".", r"\.")):
        parse_case(data, "bad.yaml")


def test_seed_fraction_is_allowed_with_seeds_per_robot_and_refused_alone():
    parse_case(nested(), "ok.yaml")
    data = variant(expect={"seed_fraction": 0.5})
    with pytest.raises(CaseError, match="seed_fraction"):
        parse_case(data, "bad.yaml")


def test_the_terminal_table_states_the_rule_and_the_statistics(tmp_path, capsys):
    f = tmp_path / "nested.yaml"
    f.write_text(yaml.safe_dump(nested(samples=2), sort_keys=False))
    main(["run", str(f), "--fidelity", "mujoco-field"])
    printed = " ".join(capsys.readouterr().out.split())
    assert "holds on >= 1 of 2 seeds (expect.seed_fraction 0.5)" in printed
    assert "Clopper-Pearson 95 %" in printed and "robots passing every criterion" in printed
    assert "each robot i of 2 on the 2 seeds i + j x 2" in printed  # the seed rule


@pytest.mark.skipif(
    not os.environ.get("TFL_NESTED_LARGE"), reason="16 robots x 8 seeds of Fig. 7 (128 runs, about 1 min): TFL_NESTED_LARGE=1"
)
def test_a_larger_nested_population_states_intervals_that_hold_the_shares():
    data = variant(
        plant={"uncertain": "default", "samples": 16, "seeds_per_robot": 8}, expect={"seed_fraction": 0.5}, duration=30
    )
    result = run_case(parse_case(data, "large.yaml"), "mujoco-field")
    for c in result.as_dict()["criteria"]:
        info = c["robots"]
        assert info["runs"] == 128 and info["robots_interval"][0] <= info["robots_share"] <= info["robots_interval"][1]


def test_the_html_report_states_the_rule_and_each_robots_seeds(tmp_path):
    f = tmp_path / "nested.yaml"
    f.write_text(yaml.safe_dump(nested(samples=2), sort_keys=False))
    report = tmp_path / "r"
    main(["run", str(f), "--fidelity", "mujoco-field", "--report", str(report)])
    page = (report / "index.html").read_text()
    assert "Clopper-Pearson 95 %" in page and "holds on &gt;= 1 of 2 seeds" in page
    assert "<th>seeds</th><th>least share of its seeds (criterion)</th>" in page
    assert "<td>0, 2</td>" in page and "<td>1, 3</td>" in page  # robot i of 2: the seeds i and i + 2


ROOT = Path(__file__).resolve().parents[1]
FIG7_CASE = ROOT / "test_cases" / "paper_fig7_kobuki_obtuse.yaml"


def test_the_shipped_fig7_case_runs_its_robots_on_two_seeds_each():
    case = load_case(FIG7_CASE)
    rs = robots(case.plant)
    assert len(rs) == 8 and [r.seeds for r in rs] == [(i, i + 8) for i in range(8)]
    assert case.expectation_for("mujoco-field").seed_fraction == 0.5


def test_a_sensitivity_design_runs_every_point_on_the_same_k_seeds():
    _, _, unit, campaign = design_campaign(FIG7_CASE, "mujoco-field", None, "sobol", 4)
    points = list(campaign.explicit)
    assert len(points) == len(unit) and all(p["plant.seeds"] == [0, 1] for p in points)  # common random numbers
    assert campaign.base["expect"]["seed_fraction"] == 0.5  # judged as a robot of the population is
    assert "seeds_per_robot" not in campaign.base["plant"]
    one = design_campaign(FIG7_CASE, "mujoco-field", None, "sobol", 4, [parse_override("plant.seeds_per_robot=1")])[3]
    assert all(p["plant.seed"] == 0 and "plant.seeds" not in p for p in one.explicit)


def test_a_falsification_over_the_robot_runs_each_candidate_on_the_k_seeds():
    problem = load_problem(ROOT / "falsification" / "robot_fig7_reversal.yaml")
    assert problem.base["plant"]["seeds"] == [0, 1]
    assert "seeds_per_robot" not in problem.base["plant"] and "seed_fraction" not in str(problem.base["expect"])
    assert noise_seeds({"plant": {"seeds_per_robot": 3}}, ["plant.latency"]) == [0, 1, 2]
    assert noise_seeds({"plant": {"seeds_per_robot": 3}}, ["plant.seed"]) == []  # the search names its own seed
    assert noise_seeds({"plant": {}}, []) == []


@pytest.mark.parametrize(
    ("plant", "expect", "field"),
    [
        ({**FIG7["plant"], "seeds_per_robot": 0}, {}, "plant.seeds_per_robot"),
        ({**FIG7["plant"], "seeds_per_robot": 65}, {}, "plant.seeds_per_robot"),
        ({**FIG7["plant"], "seeds_per_robot": 2.5}, {}, "plant.seeds_per_robot"),
        ({**FIG7["plant"], "seeds_per_robot": True}, {}, "plant.seeds_per_robot"),
        ({"seeds": [3, 3]}, {}, "plant.seeds"),
        ({"seeds": []}, {}, "plant.seeds"),
        ({"seeds": [-1]}, {}, "plant.seeds[0]"),
        ({"seeds": [1, 2], "seed": 1}, {}, "plant.seeds"),
        (FIG7["plant"], {"robot_fraction": 0}, "expect.robot_fraction"),
        (FIG7["plant"], {"robot_fraction": 1.5}, "expect.robot_fraction"),
    ],
)
def test_a_hostile_nested_key_exits_2_in_one_line_naming_its_field(plant, expect, field, tmp_path, capsys):
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(variant(plant=plant, expect=expect), sort_keys=False))
    assert main(["run", str(f), "--fidelity", "mujoco-field"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"bad.yaml: {field}" in err and "Traceback" not in err


def test_the_runs_of_robots_x_seeds_count_against_the_physics_budget():
    # 1024 robots x 64 seeds x 30 s is far beyond the budget of physics steps that one robot's 64 seeds are not
    with pytest.raises(CaseError, match="physics steps"):
        run_case(parse_case(nested(samples=1024, k=64), "big.yaml"), "mujoco-field")
    parse_case(nested(samples=1, k=64), "ok.yaml")


def test_the_robots_dataframe_has_each_robots_seeds_and_shares(run):
    frame = run.robots_dataframe()
    assert list(frame["seeds"]) == [list(s.robot.seeds) for s in run.samples]
    for s, (_, row) in zip(run.samples, frame.iterrows()):
        assert all(row[f"share.{c.name}"] == c.fraction for c in s.criteria)
