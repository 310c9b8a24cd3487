"""The calculation verification (`tfl-harness step-study`): a case's MuJoCo verdicts at other
physics steps against the model's 1 ms, and what it writes."""

import json
from pathlib import Path

import pytest

from harness.analysis.step_study import changed_text, nominal, study_case, summary
from harness.cases.loader import load_case
from harness.cli.main import main

ROOT = Path(__file__).resolve().parents[1]


def test_the_reference_step_compares_equal_to_itself_and_another_step_moves_the_run():
    case = load_case(ROOT / "test_cases" / "turn_060_left.yaml")
    rows = study_case(case, (0.001, 0.002), ("mujoco",))
    ref, other = rows
    assert (ref.step, ref.same_verdicts, ref.margin_change, ref.distance) == (0.001, True, 0.0, 0.0)
    # another step is another discretisation: the trajectory moves (a little), the verdicts hold
    assert other.step == 0.002 and other.error is None and 0.0 < other.distance < 0.01
    assert other.same_verdicts and other.margin_change < 0.01
    s = summary(rows)
    assert s[0.002]["runs"] == 1 and s[0.002]["same_verdicts"] == 1 and s[0.002]["changed"] == []


def test_a_population_is_studied_on_its_nominal_robot():
    case = load_case(ROOT / "test_cases" / "paper_fig7_kobuki_obtuse.yaml")
    assert "uncertain" in case.plant and "uncertain" not in nominal(case).plant


def test_changed_criteria_are_named_then_counted():
    assert changed_text(["a", "b"]) == "a, b"
    assert changed_text(["a", "b", "c", "d", "e"]) == "a, b, c and 2 more"


def test_the_command_writes_its_table_and_json(tmp_path, capsys):
    md, js = tmp_path / "step.md", tmp_path / "step.json"
    args = ["step-study", "-k", "turn_060_left", "--fidelity", "mujoco", "--steps", "0.002", "--markdown", str(md)]
    assert main([*args, "--json", str(js)]) == 0
    out = capsys.readouterr().out
    assert "2 ms" in out and "1 ms" in out
    assert md.read_text().startswith("| physics step |") and "| 2 ms |" in md.read_text()
    data = json.loads(js.read_text())
    assert data["steps"] == [0.001, 0.002] and len(data["runs"]) == 2


@pytest.mark.parametrize("args, words", [(["--steps", "0"], "> 0"), (["--steps", "x"], "number of seconds")])
def test_a_bad_step_is_refused_in_one_line(args, words, capsys):
    assert main(["step-study", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err
