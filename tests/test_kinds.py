"""Commands recognise their files: a case, a campaign or a falsification spec given to the
wrong command gets one line saying what it is and which command runs it; `suite` skips the
files of another kind in its folder with a note; the pytest plugin skips them with that reason."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from harness.campaign.spec import load_campaign
from harness.cases.kinds import CAMPAIGN, CASE, FALSIFICATION, WrongKind, kind_of
from harness.cases.loader import load_case
from harness.cli.main import main
from harness.falsify.problem import load_problem

pytest_plugins = ["pytester"]

ROOT = Path(__file__).resolve().parent.parent
FILES = {
    CASE: ROOT / "test_cases" / "turn_060_left.yaml",
    CAMPAIGN: ROOT / "campaigns" / "corner_map.yaml",
    FALSIFICATION: ROOT / "falsification" / "corner_reaches_goal.yaml",
}
COMMAND_OF = {CASE: "tfl-harness run", CAMPAIGN: "tfl-harness sweep", FALSIFICATION: "tfl-harness falsify"}
#: Each command that reads one file, the kind it reads, and its arguments.
COMMANDS = {
    "run": (CASE, ["run", "{file}", "--fidelity", "kinematic"]),
    "compare": (CASE, ["compare", "{file}"]),
    "fmu ssp": (CASE, ["fmu", "ssp", "{file}", "--out", "{tmp}/x.ssp"]),
    "fmu crosscheck": (CASE, ["fmu", "crosscheck", "{file}", "--out", "{tmp}/cc"]),
    "sweep": (CAMPAIGN, ["sweep", "{file}", "--out", "{tmp}/sweep"]),
    "falsify": (FALSIFICATION, ["falsify", "{file}", "--out", "{tmp}/falsify"]),
}
WHAT = {CASE: "a case", CAMPAIGN: "a campaign", FALSIFICATION: "a falsification spec"}


def yaml_of(path: Path):
    return yaml.safe_load(path.read_text(encoding="utf-8"))


@pytest.mark.parametrize(
    ("folder", "kind"), [("test_cases", CASE), ("campaigns", CAMPAIGN), ("falsification", FALSIFICATION)]
)
def test_every_shipped_file_is_recognised(folder, kind):
    files = sorted((ROOT / folder).glob("*.yaml"))
    assert files and {f.name: kind_of(yaml_of(f)) for f in files} == {f.name: kind for f in files}


@pytest.mark.parametrize(
    ("command", "kind"),
    [(c, k) for c in COMMANDS for k in (CASE, CAMPAIGN, FALSIFICATION) if k != COMMANDS[c][0]],
)
def test_a_file_given_to_the_wrong_command_is_named_with_its_command(command, kind, tmp_path, capsys):
    expected, argv = COMMANDS[command]
    file = FILES[kind]
    code = main([a.format(file=file, tmp=tmp_path) for a in argv])
    err = capsys.readouterr().err
    assert code == 2
    (line,) = err.strip().splitlines()
    assert line == (
        f"error: {file}: is {WHAT[kind]}, not {WHAT[expected]}: run it with {COMMAND_OF[kind]} {file}"
        + (" (or compare, suite, pytest)" if kind == CASE else "")
        + (f"; {WHAT[expected]} names a case as its `base`" if kind == CASE else "")
    )
    assert not list(tmp_path.iterdir())  # refused before anything was written


def test_suite_on_the_campaigns_and_sweep_on_a_case_say_what_the_files_are_for(capsys):
    """`suite campaigns/` and `sweep test_cases/turn_060_left.yaml` each say in one line what the file is for."""
    assert main(["suite", str(ROOT / "campaigns")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    n = len(list((ROOT / "campaigns").glob("*.yaml")))
    assert line == f"error: {ROOT / 'campaigns'}: holds no case files, only {n} campaigns (run each with tfl-harness sweep FILE)"
    assert main(["sweep", str(FILES[CASE])]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "is a case, not a campaign: run it with tfl-harness run" in line


def test_suite_skips_the_files_of_another_kind_with_a_note(tmp_path, capsys):
    for file in FILES.values():
        shutil.copy(file, tmp_path)
    assert main(["suite", str(tmp_path), "--fidelity", "kinematic", "--json", str(tmp_path / "rows.json")]) == 0
    captured = capsys.readouterr()
    notes = captured.err.strip().splitlines()
    assert notes == [
        f"note: {tmp_path / 'corner_map.yaml'}: skipped: a campaign, not a case "
        f"(run it with tfl-harness sweep {tmp_path / 'corner_map.yaml'})",
        f"note: {tmp_path / 'corner_reaches_goal.yaml'}: skipped: a falsification spec, not a case "
        f"(run it with tfl-harness falsify {tmp_path / 'corner_reaches_goal.yaml'})",
    ]
    assert f"suite {tmp_path}: 1 cases, 1 runs" in captured.out
    rows = yaml.safe_load((tmp_path / "rows.json").read_text())
    assert [r["scenario"] for r in rows] == ["turn_060_left"]


def test_a_folder_of_falsification_specs_and_campaigns_names_both_commands(tmp_path, capsys):
    shutil.copy(FILES[CAMPAIGN], tmp_path)
    for f in sorted((ROOT / "falsification").glob("*.yaml"))[:2]:
        shutil.copy(f, tmp_path)
    assert main(["suite", str(tmp_path)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.endswith(
        "holds no case files, only 1 campaign (run each with tfl-harness sweep FILE) "
        "and 2 falsification specs (run each with tfl-harness falsify FILE)"
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        # a case with a key a campaign has: still the case loader's error, not "a campaign"
        (lambda d: d.update(axes={"controller.speed": {"values": [0.1]}}), "axes: unknown key"),
        # a case with a stray `base`: nothing decides, the case loader says what is wrong
        (lambda d: d.update(base="x.yaml"), "base: unknown key"),
    ],
)
def test_a_broken_case_gets_its_own_error_not_another_kind(tmp_path, change, message):
    data = yaml_of(FILES[CASE])
    change(data)
    target = tmp_path / "broken.yaml"
    target.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(Exception, match=message) as info:
        load_case(target)
    assert not isinstance(info.value, WrongKind)


def test_a_broken_campaign_or_spec_gets_its_loaders_error(tmp_path):
    campaign = yaml_of(FILES[CAMPAIGN])
    campaign["axis"] = campaign.pop("axes")  # typo: nothing says campaign any more but its loader
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(campaign), encoding="utf-8")
    with pytest.raises(Exception, match="axis: unknown key") as info:
        load_campaign(tmp_path / "c.yaml")
    assert not isinstance(info.value, WrongKind)
    both = yaml_of(FILES[FALSIFICATION])
    both["axes"] = {"controller.speed": {"values": [0.1]}}  # a campaign's and a spec's keys: undecided
    assert kind_of(both) is None
    (tmp_path / "f.yaml").write_text(yaml.safe_dump(both), encoding="utf-8")
    with pytest.raises(Exception, match="axes: unknown key"):
        load_problem(tmp_path / "f.yaml")


def test_a_campaign_whose_base_is_a_campaign_says_so(tmp_path):
    campaign = yaml_of(FILES[CAMPAIGN])
    campaign["base"] = str(FILES[CAMPAIGN])
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(campaign), encoding="utf-8")
    with pytest.raises(WrongKind, match="corner_map.yaml: is a campaign, not a case"):
        load_campaign(tmp_path / "c.yaml")


def test_the_pytest_plugin_skips_a_campaign_among_the_cases_with_its_command(pytester, fmu_dir):
    pytester.makefile(".ini", pytest=f"[pytest]\ntfl_harness_cases = scenarios\ntfl_harness_fmu_dir = {fmu_dir}\n")
    scenarios = pytester.mkdir("scenarios")
    text = FILES[CAMPAIGN].read_text(encoding="utf-8").replace("../test_cases/", f"{ROOT / 'test_cases'}/")
    (scenarios / "corner_map.yaml").write_text(text, encoding="utf-8")
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", "-rs")
    result.assert_outcomes(skipped=1)
    result.stdout.fnmatch_lines(
        ["SKIPPED [[]1[]] scenarios/corner_map.yaml: a campaign, not a case (run it with tfl-harness sweep *corner_map.yaml)"]
    )


@pytest.mark.parametrize("kind", [CASE, CAMPAIGN, FALSIFICATION])
def test_suite_given_a_file_says_what_it_is_and_what_runs_it(kind, capsys):
    file = FILES[kind]
    assert main(["suite", str(file)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"error: {file}: is {WHAT[kind]}, not a folder of cases: run it with {COMMAND_OF[kind]} {file}")


def test_suite_given_a_file_of_no_kind_says_it_is_a_file(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("colour: blue\n", encoding="utf-8")
    assert main(["suite", str(tmp_path / "notes.txt")]) == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'notes.txt'}: is a file, not a folder of cases"
