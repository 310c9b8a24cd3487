"""The sensitivity of a case's verdicts to its uncertain plant parameters (harness.uncertainty):
the indices of a model whose answer is known, a whole analysis on a tiny budget, its files,
its resume, and bad input."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from harness.cases.uncertainty import Parameter
from harness.cli.main import main
from harness.provenance import mjcf_model
from harness.uncertainty.report import deciding_text, indices_csv, write_outputs
from harness.uncertainty.sensitivity import (
    KINDS,
    START_SAMPLES,
    analyze,
    conditional,
    independent_rows,
    output_kind,
    ranking_status,
    runs_needed,
    sensitivity,
    stage_sizes,
    unit_design,
)


@pytest.mark.parametrize("method, samples", [("sobol", 256), ("morris", 40)])
def test_a_function_of_one_parameter_is_that_parameter_s_alone(method, samples):
    unit = unit_design(method, 3, samples, seed=1)
    assert unit.shape == (runs_needed(method, samples, 3), 3)
    y = np.sin(5.0 * unit[:, 1]) + unit[:, 1] ** 2  # depends on the second parameter only
    ind = analyze(method, ("a", "b", "c"), unit, y, seed=1)
    assert ind.ranking()[0] == "b"
    if method == "sobol":
        assert ind.total[1] == pytest.approx(1.0, abs=0.15) and ind.first[1] == pytest.approx(1.0, abs=0.15)
        for i in (0, 2):
            assert abs(ind.total[i]) < 0.02 and abs(ind.first[i]) < 0.05
        assert all(c > 0 for c in ind.total_conf[1:2])
    else:
        assert ind.mu_star[1] > 0.5 and ind.mu_star[0] == ind.mu_star[2] == 0.0


def test_an_interaction_shows_in_the_total_index_not_the_first():
    unit = unit_design("sobol", 2, 512, seed=2)
    y = (unit[:, 0] - 0.5) * (unit[:, 1] - 0.5)  # a pure interaction: no first-order effect
    ind = analyze("sobol", ("a", "b"), unit, y, seed=2)
    assert max(abs(s) for s in ind.first) < 0.1
    assert min(ind.total) > 0.8


def test_a_constant_quantity_has_no_indices():
    unit = unit_design("sobol", 2, 8, seed=0)
    ind = analyze("sobol", ("a", "b"), unit, np.full(len(unit), 0.25))
    assert ind.constant and ind.ranking() == [] and ind.as_dict() == {"mean": 0.25, "std": 0.0, "constant": True}


CASE = {
    "name": "lagged",
    "description": "a short corner whose robot's wheels lag",
    "path": [[0.0, 0.0], [0.4, 0.0], [0.4, 0.4]],
    "initial_state": {"x": 0.0, "y": 0.0, "heading": 0.0},
    "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
    "duration": 4,
    "fidelity": ["mujoco", "mujoco-field"],
    # both act on mujoco (latency, which acts on mujoco-field only, is refused there: a test below)
    "plant": {"uncertain": {"friction": [0.8, 1.0], "wheel_lag": [0.0, 0.3]}, "samples": 4},
    "expect": {
        "goal_reached": False,
        "max_path_distance": 0.02,
        # another level's own expectation: the analysis on mujoco judges the runs by mujoco's
        "per_fidelity": {"mujoco-field": {"max_path_distance": 0.03}},
    },
}


@pytest.fixture(scope="module")
def analysed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sensitivity")
    f = folder / "lagged.yaml"
    f.write_text(yaml.safe_dump(CASE, sort_keys=False))
    rows = []
    result = sensitivity(f, folder / "out", fidelity="mujoco", method="sobol", samples=8, workers=1, on_row=rows.append)
    write_outputs(result, folder / "out")
    return f, folder / "out", result, rows


def test_the_parameter_that_acts_most_ranks_first(analysed):
    _, _, a, rows = analysed
    assert len(rows) == len(a.rows) == 8 * (2 + 2)
    assert a.names == ("friction", "wheel_lag")
    path = a.indices["max_path_distance"]["margin"]
    assert not path.constant
    assert {c["expected"] for row in a.rows for c in row["criteria"] if c["name"] == "max_path_distance"} == {"<= 0.02"}
    # the lag moves it most; 8 base points estimate its total share roughly (the toy model above: 256)
    assert path.total[1] > 0.5 and path.ranking()[0] == "wheel_lag"
    # each run is the robot the design names: its parameters in [low, high], one noise seed
    for row in a.rows:
        assert 0.8 <= row["params"]["plant.friction"] <= 1.0 and 0.0 <= row["params"]["plant.wheel_lag"] <= 0.3
        assert row["params"]["plant.seed"] == 0 and row["fidelity"] == "mujoco"


@pytest.mark.parametrize("key, level", [("latency", "mujoco"), ("gyro_noise", "mujoco-ideal"), ("gyro_scale_error", "mujoco")])
def test_a_parameter_the_level_does_not_model_is_refused_before_any_run(tmp_path, capsys, key, level):
    """Its indices would be 0 by construction: the analysis would answer a question it cannot ask."""
    data = {**CASE, "plant": {"uncertain": {key: [0.1, 0.2], "wheel_lag": [0.0, 0.3]}, "samples": 4}}
    f = tmp_path / "unmodelled.yaml"
    f.write_text(yaml.safe_dump(data))
    out = tmp_path / "x"
    assert main(["sensitivity", str(f), "--fidelity", level, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {f}: plant.uncertain.{key}: has no effect at {level} (only mujoco-field models it)"), err
    assert len(err.splitlines()) == 1 and not out.exists()


def test_the_files_and_a_resume(analysed, capsys):
    f, out, a, _ = analysed
    data = json.loads((out / "indices.json").read_text())
    assert data["method"] == "sobol" and data["runs"] == 32 and set(data["criteria"]) == set(a.indices)
    entry = data["criteria"]["max_path_distance"]
    assert set(entry) == {"holding", "margin", "verdict", "decision", "margin_decision"}
    assert entry["margin"]["kind"] in KINDS and isinstance(entry["margin"]["given"], bool)
    # the design's size, not the case's 4 robots
    assert data["uncertainty"]["samples"] == 32 and data["design"]["runs"] == 32 and data["design"]["budget"] == 8
    assert [s["samples"] for s in data["convergence"]] == [8]
    assert set(entry["margin"]["parameters"]["wheel_lag"]) == {"S1", "S1_conf", "ST", "ST_conf"}
    assert (out / "indices.csv").read_text() == indices_csv(a)
    for name in a.indices:
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the same command again runs nothing: every row is in the journal
    lines = (out / "rows.jsonl").read_text().count("\n")
    assert main(["sensitivity", str(f), "--fidelity", "mujoco", "--samples", "8", "--out", str(out), "--json", "-"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert (out / "rows.jsonl").read_text().count("\n") == lines
    assert printed["criteria"]["max_path_distance"]["margin"] == entry["margin"]


def test_the_folder_s_manifest_hashes_every_file_the_case_and_the_model(analysed):
    f, out, a, _ = analysed
    data = json.loads((out / "manifest.json").read_text())
    names = {"indices.json", "indices.csv", "design.csv", "conditional.csv", "convergence.png", "rows.jsonl", "campaign.json"}
    assert names | {f"{name}.png" for name in a.indices} == set(data["files"])
    for name, value in data["files"].items():
        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == value, name
    roles = {e["role"]: e for e in data["inputs"]}
    assert set(roles) == {"case", "mjcf"}  # the Python controller: no FMU
    assert roles["case"]["sha256"] == hashlib.sha256(f.read_bytes()).hexdigest()
    assert roles["mjcf"]["sha256"] == hashlib.sha256(mjcf_model().read_bytes()).hexdigest()
    assert data["versions"]["SALib"] and data["written_at"].endswith("Z")


@pytest.mark.parametrize(
    "args, words",
    [
        (["--samples", "12"], "power of two"),
        (["--method", "morris", "--samples", "1"], ">= 2"),
        (["--fidelity", "kinematic"], "invalid choice"),
        (["--samples", "1000000000000"], "<= 32,768"),
        (["--json", "{out}/indices.csv"], "writes into its --out folder"),
        (["--json", "{out}/rows.jsonl"], "writes into its --out folder"),
        (["--json", "{out}/max_deviation.png"], "a chart's name"),
        (["--out", "{file}"], "is a file"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(analysed, tmp_path, capsys, args, words):
    f, _, _, _ = analysed
    out = tmp_path / "x"
    out.mkdir()  # a folder to resume (--json inside it names a folder that exists)
    args = [a.format(out=out, file=f) for a in args]
    assert main(["sensitivity", str(f), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not any(out.iterdir())  # refused before anything was written


def test_a_case_without_uncertainty_is_bad_input(tmp_path, capsys):
    data = {**CASE, "plant": {}}
    f = tmp_path / "certain.yaml"
    f.write_text(yaml.safe_dump(data))
    assert main(["sensitivity", str(f), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {f}: plant.uncertain: is required: a sensitivity analysis varies the case's uncertain parameters"


def test_a_design_beyond_a_campaigns_runs_is_refused_before_it_is_drawn(tmp_path, capsys):
    fig7 = Path(__file__).resolve().parents[1] / "test_cases" / "paper_fig7_kobuki_obtuse.yaml"
    out = tmp_path / "x"
    assert main(["sensitivity", str(fig7), "--samples", "32768", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: --samples 32768: sobol over 5 parameters makes 229,376 runs; at most 200,000 (a campaign's limit)"
    assert not out.exists()


def test_the_kind_of_an_output_decides_what_is_said_of_it():
    rng = np.random.default_rng(0)
    assert output_kind(np.full(50, 0.3)) == "constant"
    assert output_kind(np.r_[np.zeros(40), np.ones(10)]) == "two-valued"
    assert output_kind(rng.uniform(size=400)) == "continuous"
    assert output_kind(rng.normal(size=400)) == "continuous"
    # most runs near 0, a few far out: a few runs hold the variance
    assert output_kind(np.r_[rng.normal(0, 0.01, 390), [5.0] * 4]) == "heavy-tailed"


@pytest.mark.parametrize(
    "values, halves, status",
    [
        ([0.9, 0.7, 0.7], [0.3, 0.3, 0.3], "tentative"),  # overlapping intervals: the order is not known
        ([0.9, 0.7, 0.7], [0.65, 0.62, 0.64], "not resolved"),  # wider than the value: Fig. 7's at N = 64
        ([3.1, 0.2], [3.37, 0.1], "not resolved"),  # the top interval reaches 0
        ([0.8, 0.1, 0.05], [0.1, 0.05, 0.05], "resolved"),
        ([0.5], [0.2], "resolved"),
    ],
)
def test_a_ranking_is_resolved_only_where_the_intervals_allow(values, halves, status):
    assert ranking_status(values, halves) == status


def test_binned_means_find_a_step_and_leave_a_parameter_that_does_not_act_within_the_null():
    unit = unit_design("sobol", 2, 128, seed=4)
    y = (unit[:, 0] > 0.5).astype(float)  # a verdict decided by the first parameter alone
    params = [Parameter("a", 0.0, 1.0), Parameter("b", 10.0, 20.0)]
    table = conditional(params, unit, y, independent_rows("sobol", len(unit), 2), seed=1)
    a, b = table["a"], table["b"]
    assert a["first_order"] > 0.9 and a["interval"][0] > a["null"]
    assert b["first_order"] < b["null"]
    assert [x["bin"] for x in b["bins"]] == ["10 to 12.5", "12.5 to 15", "15 to 17.5", "17.5 to 20"]
    assert [x["mean"] for x in a["bins"]] == [0.0, 0.0, 1.0, 1.0]
    assert sum(x["runs"] for x in a["bins"]) == 2 * 128  # Saltelli's A and B points only


def test_a_design_grows_by_doubling_up_to_its_budget():
    assert stage_sizes("sobol", 8) == [8]
    assert stage_sizes("sobol", START_SAMPLES) == [START_SAMPLES]
    assert stage_sizes("sobol", 128) == [16, 32, 64, 128]
    assert stage_sizes("morris", 40) == [40]


def test_a_larger_budget_resumes_the_smaller_design_and_a_met_target_stops_it(analysed, tmp_path):
    f, _, _, _ = analysed
    out = tmp_path / "grow"
    first = sensitivity(f, out, fidelity="mujoco", samples=32, target_width=100.0, workers=1)
    assert [s.samples for s in first.stages] == [16] and first.converged  # any interval is narrower than 100
    lines = (out / "rows.jsonl").read_text().count("\n")
    assert lines == 16 * 4
    grown = sensitivity(f, out, fidelity="mujoco", samples=32, target_width=1e-9, workers=1)
    assert [s.samples for s in grown.stages] == [16, 32] and not grown.converged
    assert (out / "rows.jsonl").read_text().count("\n") == 32 * 4  # the first 64 runs were not made again
    assert grown.rows[: 16 * 4] == first.rows
    text = deciding_text(grown)
    assert "against a target of 0.00: not reached" in text


def test_the_summary_never_ranks_what_its_intervals_do_not_support(analysed):
    _, _, a, _ = analysed
    text = deciding_text(a)
    for name in a.indices:
        decision = a.decision(name)
        if decision is None:
            assert f"{name} holds on" not in text
            continue
        assert f"{name} holds on" in text
        if decision["ranking"]:
            assert decision["status"] in ("resolved", "tentative", "not resolved")
            if decision["status"] != "resolved":
                assert decision["status"] in text.split(f"{name} holds on")[1].split(" holds on")[0]
        else:
            assert "too few for its verdict's indices" in text
