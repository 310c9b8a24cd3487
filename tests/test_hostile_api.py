"""Hostile use of the Python API (`import harness`), of text no output can encode and of deep
keyword expressions: every public function checks its arguments at the door and raises the
documented errors (ArgumentError, CaseError: HarnessErrors, ValueErrors) with the command line's
one-line message; a lone surrogate is refused where it is read, naming the field; `-k` and
`keyword=` bound how deep an expression nests."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

import harness
from harness.cases import keywords
from harness.cases.keywords import Expression, ExpressionError
from harness.cli.main import main
from harness.errors import ArgumentError, CaseError, HarnessError

ROOT = Path(__file__).resolve().parent.parent
TURN = ROOT / "test_cases" / "turn_060_left.yaml"
CAMPAIGN = ROOT / "campaigns" / "corner_map.yaml"
SPEC = ROOT / "falsification" / "corner_reaches_goal.yaml"


def one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err + captured.out
    return lines[0]


# --- the Python API's arguments -------------------------------------------------------------------

#: Every public function with an argument of the wrong type or value: (call, words of its message).
WRONG = {
    "load_case(None)": (lambda: harness.load_case(None), "load_case: path: expected the path"),
    "load_case({})": (lambda: harness.load_case({"name": "x"}), "got dict"),
    "load_case(3)": (lambda: harness.load_case(3), "got int"),
    "load_case(b'')": (lambda: harness.load_case(b"test_cases/turn_060_left.yaml"), "got bytes"),
    "load_case('')": (lambda: harness.load_case(""), "an empty path"),
    "load_case(NUL)": (lambda: harness.load_case("test_cases/a\0.yaml"), "NUL byte"),
    "run_case(3)": (lambda: harness.run_case(3), "run_case: case: expected a Case"),
    "run_case(None)": (lambda: harness.run_case(None), "run_case: case"),
    "run_case(NUL)": (lambda: harness.run_case("a\0b.yaml"), "NUL byte"),
    "run_case(level)": (lambda: harness.run_case(TURN, "warp"), "run_case: fidelity: 'warp': expected one of kinematic"),
    "run_case(level=None)": (lambda: harness.run_case(TURN, None), "run_case: fidelity"),
    "run_case(controller)": (lambda: harness.run_case(TURN, controller=3), "run_case: controller"),
    "run_case(controller='')": (lambda: harness.run_case(TURN, controller=""), "run_case: controller"),
    "run_case(observers)": (lambda: harness.run_case(TURN, observers=3), "run_case: observers"),
    "run_case(fmu_directory)": (lambda: harness.run_case(TURN, fmu_directory="/no/such/folder"), "fmu_directory"),
    "run_case(executor)": (lambda: harness.run_case(TURN, executor=3), "run_case: executor"),
    "run_suite(3)": (lambda: harness.run_suite(3), "run_suite: directory"),
    "run_suite(level)": (lambda: harness.run_suite(fidelity="warp"), "run_suite: fidelity"),
    "run_suite(keyword=3)": (lambda: harness.run_suite(keyword=3), "run_suite: keyword"),
    "run_suite(keyword bad)": (lambda: harness.run_suite(keyword="turn and"), "run_suite: keyword"),
    "run_suite(workers=0)": (lambda: harness.run_suite(workers=0), "run_suite: workers: 0"),
    "run_suite(workers=True)": (lambda: harness.run_suite(workers=True), "run_suite: workers: True"),
    "run_suite(workers=1.5)": (lambda: harness.run_suite(workers=1.5), "run_suite: workers"),
    "run_suite(workers=10**6)": (lambda: harness.run_suite(workers=10**6), "from 1 to 256"),
    "run_suite(threads=0)": (lambda: harness.run_suite(threads=0), "run_suite: threads: 0"),
    "run_campaign({})": (lambda: harness.run_campaign({"name": "x"}), "run_campaign: campaign"),
    "run_campaign(None)": (lambda: harness.run_campaign(None), "run_campaign: campaign"),
    "run_campaign(out=file)": (lambda: harness.run_campaign(CAMPAIGN, out=TURN), "run_campaign: out"),
    "run_campaign(out=NUL)": (lambda: harness.run_campaign(CAMPAIGN, out="a\0"), "NUL byte"),
    "run_campaign(fidelity)": (lambda: harness.run_campaign(CAMPAIGN, fidelity=["warp"]), "run_campaign: fidelity"),
    "run_campaign(fidelity=[])": (lambda: harness.run_campaign(CAMPAIGN, fidelity=[]), "an empty sequence"),
    "run_campaign(fidelity=3)": (lambda: harness.run_campaign(CAMPAIGN, fidelity=3), "run_campaign: fidelity"),
    "run_campaign(threads=0)": (lambda: harness.run_campaign(CAMPAIGN, threads=0), "run_campaign: threads: 0"),
    "run_campaign(workers=0)": (lambda: harness.run_campaign(CAMPAIGN, workers=0), "run_campaign: workers: 0"),
    "run_campaign(scheduler=3)": (lambda: harness.run_campaign(CAMPAIGN, scheduler=3), "run_campaign: scheduler"),
    "run_campaign(on_row=3)": (lambda: harness.run_campaign(CAMPAIGN, on_row=3), "run_campaign: on_row"),
    "falsify({})": (lambda: harness.falsify({"name": "x"}), "falsify: spec"),
    "falsify(None)": (lambda: harness.falsify(None), "falsify: spec"),
    "falsify(seed=-1)": (lambda: harness.falsify(SPEC, seed=-1), "falsify: seed: -1"),
    "falsify(seed=1.0)": (lambda: harness.falsify(SPEC, seed=1.0), "falsify: seed"),
    "falsify(budget=True)": (lambda: harness.falsify(SPEC, budget=True), "falsify: budget: True"),
    "falsify(budget=0)": (lambda: harness.falsify(SPEC, budget=0), "falsify: budget: 0"),
    "falsify(budget=10**9)": (lambda: harness.falsify(SPEC, budget=10**9), "falsify: budget"),
    "falsify(optimizer)": (lambda: harness.falsify(SPEC, optimizer="sgd"), "falsify: optimizer: 'sgd'"),
    "falsify(out=file)": (lambda: harness.falsify(SPEC, out=TURN), "falsify: out"),
    "falsify(progress=3)": (lambda: harness.falsify(SPEC, progress=3), "falsify: progress"),
    "load_campaign(None)": (lambda: harness.load_campaign(None), "load_campaign: path"),
    "load_campaign(NUL)": (lambda: harness.load_campaign("a\0"), "NUL byte"),
    "load_falsification(None)": (lambda: harness.load_falsification(None), "load_falsification: path"),
    "load_falsification(b'')": (lambda: harness.load_falsification(b"x"), "got bytes"),
}


@pytest.mark.parametrize("name", WRONG)
def test_every_public_function_checks_its_arguments_at_the_door(name, monkeypatch):
    call, words = WRONG[name]
    for module, attribute in (("harness.sim.runner", "simulate"), ("harness.campaign.sweep", "run_campaign")):
        monkeypatch.setattr(f"{module}.{attribute}", lambda *a, **k: pytest.fail("ran before checking its arguments"))
    with pytest.raises(ArgumentError) as info:
        call()
    error = info.value
    assert isinstance(error, HarnessError) and isinstance(error, ValueError) and isinstance(error, TypeError)
    assert words in str(error) and "\n" not in str(error)
    assert str(error).startswith(name.split("(")[0] + ": ")


#: Files that are missing or not what the function reads: CaseError naming the file.
MISSING = {
    "load_case": lambda p: harness.load_case(p),
    "run_case": lambda p: harness.run_case(p),
    "run_suite": lambda p: harness.run_suite(p),
    "run_campaign": lambda p: harness.run_campaign(p),
    "falsify": lambda p: harness.falsify(p),
    "load_campaign": lambda p: harness.load_campaign(p),
    "load_falsification": lambda p: harness.load_falsification(p),
}


@pytest.mark.parametrize("name", MISSING)
@pytest.mark.parametrize("what", ["missing", "a-folder-or-file", "a-device"])
def test_a_missing_or_wrong_file_raises_case_error_naming_it(tmp_path, name, what):
    if what == "missing":
        path = tmp_path / "nope.yaml"
    elif what == "a-device":
        path = Path("/dev/zero")
    else:  # a folder where a file is read; a file where a folder is
        path = tmp_path / "x.yaml"
        path.write_text("a: 1\n") if name == "run_suite" else path.mkdir()
    with pytest.raises(CaseError) as info:
        MISSING[name](path)
    assert isinstance(info.value, ValueError) and str(path) in str(info.value) and "\n" not in str(info.value)


def test_run_case_takes_a_path_or_a_case():
    by_path = harness.run_case("test_cases/turn_060_left.yaml" if Path("test_cases").is_dir() else str(TURN))
    by_path_object = harness.run_case(TURN, "kinematic")
    by_case = harness.run_case(harness.load_case(TURN))
    assert by_path.passed == by_case.passed == by_path_object.passed
    assert by_path.trajectory.t[-1] == by_case.trajectory.t[-1]
    assert by_path.case.source.endswith("turn_060_left.yaml")


def test_the_error_types_are_public_names():
    assert harness.ArgumentError is ArgumentError and harness.CaseError is CaseError
    assert issubclass(CaseError, ValueError) and issubclass(ArgumentError, CaseError) and issubclass(ArgumentError, HarnessError)


# --- text no output can encode: a lone surrogate ------------------------------------------------


def _with_surrogate(source: Path, tmp_path: Path, key: str, in_key: bool = False) -> Path:
    text = source.read_text()
    data = yaml.safe_load(text)
    if in_key:
        data["\ud800odd"] = 1
    else:
        data[key] = "before \ud800 after"
    out = tmp_path / source.name
    # YAML's own escape, as a user writes it: "\ud800" in a double-quoted string
    out.write_text(yaml.safe_dump(data, allow_unicode=False, sort_keys=False))
    assert "\\uD800" in out.read_text() or "\\ud800" in out.read_text()
    return out


@pytest.mark.parametrize(
    "command, source, field",
    [
        ("run", TURN, "description"),
        ("compare", TURN, "description"),
        ("run", TURN, "name"),
        ("sweep", CAMPAIGN, "description"),
        ("falsify", SPEC, "description"),
    ],
)
def test_a_lone_surrogate_is_refused_at_load_naming_the_field(tmp_path, capsys, command, source, field):
    path = _with_surrogate(source, tmp_path, field)
    args = [command, str(path)] + (["--out", str(tmp_path / "o")] if command in ("sweep", "falsify") else [])
    if source != TURN:  # its base stays where it was
        data = yaml.safe_load(path.read_text())
        data["base"] = str((source.parent / data["base"]).resolve())
        path.write_text(yaml.safe_dump(data, allow_unicode=False, sort_keys=False))
    assert main(args + ["--report", str(tmp_path / "R")]) == 2
    line = one_error_line(capsys)
    assert str(path) in line and field in line and "surrogate" in line, line
    assert not (tmp_path / "R").exists()


def test_a_lone_surrogate_in_a_key_or_in_a_suite_is_refused(tmp_path, capsys):
    path = _with_surrogate(TURN, tmp_path, "", in_key=True)
    with pytest.raises(CaseError, match="surrogate"):
        harness.load_case(path)
    assert main(["suite", str(tmp_path), "--fidelity", "kinematic"]) == 2
    err = capsys.readouterr().err
    assert "surrogate" in err and str(path) in err and "Traceback" not in err


@pytest.mark.parametrize("load", [harness.load_case, harness.load_campaign, harness.load_falsification])
def test_the_loaders_refuse_a_lone_surrogate(tmp_path, load):
    source = {harness.load_case: TURN, harness.load_campaign: CAMPAIGN, harness.load_falsification: SPEC}[load]
    path = _with_surrogate(source, tmp_path, "description")
    with pytest.raises(CaseError, match="description: holds the lone surrogate"):
        load(path)


def test_a_mapping_parsed_in_code_with_a_surrogate_is_refused():
    from harness.cases.loader import parse_case

    data = yaml.safe_load(TURN.read_text())
    data["description"] = "x\udfff"
    with pytest.raises(CaseError, match="description"):
        parse_case(data, "<memory>")


def test_the_report_writes_any_string_a_case_can_hold(tmp_path):
    """A Case made in code may hold what no file does: the report escapes it rather than fail."""
    from harness.output.html import write_runs_report
    from harness.sim.diagnose import worst_moments

    result = harness.run_case(TURN)
    odd = dataclasses.replace(result.case, description="lone \ud800 and \x00 and </script>")
    result = dataclasses.replace(result, case=odd)
    target = write_runs_report(tmp_path / "R", [result], [worst_moments(result)], title="t \udfff", command="c")
    text = (target / "index.html").read_bytes().decode("utf-8")  # strict: valid UTF-8 throughout
    assert "lone &#55296; and" in text and "&#57343;" in text  # each surrogate a character reference


# --- deep keyword expressions -------------------------------------------------------------------

DEPTH = keywords.MAX_DEPTH


@pytest.mark.parametrize(
    "text",
    [
        "not " * (DEPTH + 1) + "turn",
        "(" * (DEPTH + 1) + "turn" + ")" * (DEPTH + 1),
        "not (" * (DEPTH // 2 + 1) + "turn" + ")" * (DEPTH // 2 + 1),
        "not " * 100_000 + "turn",
        "(" * 100_000,
    ],
    ids=["not", "parentheses", "mixed", "very-deep-not", "very-deep-open"],
)
def test_deep_keyword_expressions_are_refused_in_one_line(capsys, text):
    with pytest.raises(ExpressionError, match=f"deeper than {DEPTH}"):
        Expression.parse(text)
    assert main(["suite", "-k", text]) == 2
    line = one_error_line(capsys)
    assert "-k" in line and f"deeper than {DEPTH}" in line and len(line) < 300
    with pytest.raises(ArgumentError, match="run_suite: keyword"):
        harness.run_suite(keyword=text)


def test_an_expression_at_the_depth_bound_still_parses():
    deep = Expression.parse("not " * DEPTH + "turn")
    nested = Expression.parse("(" * DEPTH + "turn" + ")" * DEPTH)
    assert deep.matches(["turn_060"]) == (DEPTH % 2 == 0) and nested.matches(["turn_060"])
    wide = Expression.parse(" or ".join(f"w{i}" for i in range(20_000)))  # long, not deep: no bound
    assert wide.matches(["w19999"]) and not wide.matches(["x"])
