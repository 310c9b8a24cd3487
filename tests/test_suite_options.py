"""`tfl-harness suite -k EXPR` selects runs as `pytest -k` does; `suite --workers N` runs the
scalar runs on Dask workers with the rows an in-process suite gives; `suite` says which
folder it runs."""

from __future__ import annotations

import itertools
import json
import random
import shutil
from pathlib import Path

import pytest

from harness.cases.keywords import Expression, ExpressionError
from harness.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "test_cases"


@pytest.mark.parametrize(
    ("text", "selected"),
    [
        ("", True),
        ("turn", True),
        ("TURN_060", True),  # case is ignored
        ("095", False),
        ("not 095", True),
        ("turn and not 095", True),
        ("095 or kinematic", True),
        ("not (turn or straight)", False),
        ("not not turn", True),
        ("straight or turn and mujoco", False),  # and binds tighter: straight or (turn and mujoco)
        ("(straight or turn) and kinematic", True),
        ("left.yaml", True),  # the file's name
        ("turn_060_left[kinematic]", True),
    ],
)
def test_keyword_expressions(text, selected):
    assert Expression.parse(text).matches(["turn_060_left[kinematic]", "turn_060_left.yaml", "kinematic"]) is selected


@pytest.mark.parametrize("text", ["turn and", "and turn", "(turn", "turn)", "turn 095", "not", "turn & 095", "()"])
def test_a_keyword_expression_that_does_not_parse_is_refused(text):
    with pytest.raises(ExpressionError, match="at column"):
        Expression.parse(text)


def test_keyword_expressions_agree_with_pytests_own():
    """pytest's parser (private, `_pytest.mark.expression`), where this pytest has it, on random
    expressions over a few words: the same selections."""
    try:
        from _pytest.mark.expression import Expression as Pytest
    except ImportError:  # pragma: no cover - a pytest without it
        pytest.skip("this pytest has no _pytest.mark.expression")
    words = ["turn", "060", "left", "mujoco", "095", "kinematic", "yaml"]
    rng = random.Random(0)

    def draw(depth: int) -> str:
        roll = rng.random()
        if depth > 2 or roll < 0.35:
            return rng.choice(words)
        if roll < 0.5:
            return f"not {draw(depth + 1)}"
        if roll < 0.65:
            return f"({draw(depth + 1)})"
        return f"{draw(depth + 1)} {rng.choice(['and', 'or'])} {draw(depth + 1)}"

    runs = [
        ["turn_060_left[kinematic]", "turn_060_left.yaml", "kinematic"],
        ["turn_095_right[mujoco]", "turn_095_right.yaml", "mujoco"],
    ]
    for text, run in itertools.product([draw(0) for _ in range(300)], runs):
        ours = Expression.parse(text).matches(run)
        theirs = Pytest.compile(text).evaluate(lambda word, run=run, **kw: any(word.lower() in n.lower() for n in run))
        assert ours == theirs, text


def test_suite_k_runs_the_selected_runs_only(capsys, tmp_path):
    rows_file = tmp_path / "rows.json"
    code = main(["suite", str(CASES), "-k", "turn_0 and left and not 095 and kinematic", "--json", str(rows_file)])
    out = capsys.readouterr().out
    rows = json.loads(rows_file.read_text())
    assert code == 0
    assert sorted(r["scenario"] for r in rows) == sorted(
        ["turn_030_left", "turn_060_left", "turn_085_left", "turn_089_left", "turn_090_left_exact", "turn_091_left"]
    )
    assert {r["fidelity"] for r in rows} == {"kinematic"}
    assert f"suite {CASES}: " in out and ", 6 selected by -k" in out


def test_suite_k_by_level_marker(capsys, tmp_path):
    rows_file = tmp_path / "rows.json"
    assert main(["suite", str(CASES), "-k", "turn_060_left and mujoco_ideal", "--json", str(rows_file)]) == 0
    capsys.readouterr()
    assert [(r["scenario"], r["fidelity"]) for r in json.loads(rows_file.read_text())] == [("turn_060_left", "mujoco-ideal")]


def test_suite_k_that_selects_nothing_or_does_not_parse_exits_2_with_one_line(capsys):
    assert main(["suite", str(CASES), "-k", "no_such_case"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"error: {CASES}: -k 'no_such_case' selects none of its ") and line.endswith(" runs")
    assert main(["suite", str(CASES), "-k", "turn and"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == (
        "tfl-harness suite: error: argument -k: 'turn and': at column 9: expected 'not', '(' or a word; got end of input"
    )


def test_suite_says_which_folder_it_runs(capsys, monkeypatch, tmp_path):
    shutil.copy(CASES / "turn_060_left.yaml", tmp_path)
    assert main(["suite", str(tmp_path), "--fidelity", "kinematic"]) == 0
    assert f"suite {tmp_path}: 1 cases, 1 runs" in capsys.readouterr().out
    assert main(["suite", "-k", "turn_060_left and kinematic"]) == 0  # no folder: the shipped library, named
    assert "(the shipped library): " in capsys.readouterr().out


def test_suite_workers_give_the_rows_of_an_in_process_suite(tmp_path, capsys):
    """Two short MuJoCo runs on one Dask worker process, and the kinematic ones on the batch
    engine here: the same rows as without workers (a few seconds: the cluster's start)."""
    for name in ("turn_060_left", "turn_095_left"):
        shutil.copy(CASES / f"{name}.yaml", tmp_path)
    argv = ["suite", str(tmp_path), "-k", "kinematic or mujoco_ideal"]
    assert main([*argv, "--json", str(tmp_path / "here.json")]) == 0
    assert main([*argv, "--workers", "1", "--json", str(tmp_path / "workers.json")]) == 0
    capsys.readouterr()
    here, workers = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("here", "workers"))
    assert workers == here
    assert [(r["scenario"], r["fidelity"], r["engine"]) for r in workers] == [
        ("turn_060_left", "kinematic", "batch"),
        ("turn_060_left", "mujoco-ideal", "scalar"),
        ("turn_095_left", "kinematic", "batch"),
        ("turn_095_left", "mujoco-ideal", "scalar"),
    ]


def test_suite_workers_is_a_whole_number_of_at_least_one(capsys):
    assert main(["suite", str(CASES), "--workers", "0"]) == 2
    assert "--workers: '0': expected a whole number >= 1" in capsys.readouterr().err


def _three_cases(tmp_path) -> Path:
    """turn_030_left as it is (passes), and two copies that expect it within 0.1 mm of its path (fail), on kinematic."""
    import yaml

    folder = tmp_path / "cases"
    folder.mkdir()
    data = yaml.safe_load((CASES / "turn_030_left.yaml").read_text())
    data["fidelity"] = ["kinematic"]
    (folder / "a_pass.yaml").write_text(yaml.safe_dump({**data, "name": "a_pass"}))
    wrong = {**data["expect"], "max_deviation": 0.0001}
    for name in ("b_fail", "c_fail"):
        (folder / f"{name}.yaml").write_text(yaml.safe_dump({**data, "name": name, "expect": wrong}))
    return folder


def test_suite_junitxml_is_read_by_junit_readers(tmp_path, capsys):
    """`suite --junitxml` writes what junitparser (the JUnit reader of pytest's ecosystem) reads: one
    testcase per run, named as the pytest plugin names it, a failure for each failing run."""
    from junitparser import Failure, JUnitXml

    target = tmp_path / "J.xml"
    assert main(["suite", "--junitxml", str(target), "-k", "turn_060", "--fidelity", "kinematic"]) == 0
    xml = JUnitXml.fromfile(str(target))
    (suite,) = list(xml)
    names = sorted(case.name for case in suite)
    assert names == ["turn_060_left[kinematic]", "turn_060_right[kinematic]"]
    assert suite.tests == 2 and suite.failures == 0 and suite.errors == 0
    assert all(case.is_passed for case in suite)
    folder = _three_cases(tmp_path)
    assert main(["suite", str(folder), "--junitxml", str(target)]) == 1
    (suite,) = list(JUnitXml.fromfile(str(target)))
    assert suite.tests == 3 and suite.failures == 2
    failing = {case.name: case.result for case in suite}
    assert failing["a_pass[kinematic]"] == []
    for name in ("b_fail[kinematic]", "c_fail[kinematic]"):
        (failure,) = failing[name]
        assert isinstance(failure, Failure) and "max_deviation" in failure.message


def test_suite_stops_after_maxfail_and_reruns_what_failed(tmp_path, capsys):
    folder = _three_cases(tmp_path)
    first = tmp_path / "first.json"
    assert main(["suite", str(folder), "-x", "--json", str(first)]) == 1
    rows = json.loads(first.read_text())
    assert [r["scenario"] for r in rows] == ["a_pass", "b_fail"]  # stopped at the first failure
    assert "stopped after 1 failing run: 1 not run" in capsys.readouterr().out
    assert main(["suite", str(folder), "--maxfail", "2", "--json", str(first)]) == 1
    assert [r["scenario"] for r in json.loads(first.read_text())] == ["a_pass", "b_fail", "c_fail"]
    again = tmp_path / "again.json"
    assert main(["suite", str(folder), "--failed-from", str(first), "--json", str(again)]) == 1
    assert [r["scenario"] for r in json.loads(again.read_text())] == ["b_fail", "c_fail"]
    assert "2 that failed in" in capsys.readouterr().out
    (tmp_path / "bad.json").write_text('{"not": "rows"}')
    assert main(["suite", str(folder), "--failed-from", str(tmp_path / "bad.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--failed-from" in err


def test_suite_collect_only_lists_the_runs_and_runs_none(tmp_path, capsys):
    folder = _three_cases(tmp_path)
    assert main(["suite", str(folder), "--collect-only", "-k", "fail", "--json", str(tmp_path / "x.json")]) == 0
    printed = capsys.readouterr().out
    assert "b_fail[kinematic]" in printed and "c_fail[kinematic]" in printed and "a_pass[kinematic]" not in printed
    assert "2 runs selected" in printed and not (tmp_path / "x.json").exists()
