"""`--set KEY=VALUE` on the commands, the shipped library by name from any folder, `tfl-harness list`.

A few kinematic runs of one shipped case (about 2 s in all)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from harness.cases.library import entries, first_line, resolve
from harness.cases.loader import load_case, parse_case
from harness.cases.overrides import parse_override
from harness.cli.main import main
from harness.errors import CaseError
from harness.sim.runner import run_case

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "test_cases" / "turn_060_left.yaml"


@pytest.fixture
def empty(tmp_path, monkeypatch):
    folder = tmp_path / "empty"
    folder.mkdir()
    monkeypatch.chdir(folder)
    return folder


def test_a_shipped_case_by_name_with_a_setting_changed(empty, capsys):
    """The done-when line: from an empty folder, the shipped case runs at the speed --set gives."""
    code = main(["run", "turn_060_left", "--fidelity", "kinematic", "--set", "controller.speed=0.3", "--json", "-"])
    (run,) = json.loads(capsys.readouterr().out)
    assert Path(run["source"]).resolve() == SHIPPED.resolve()
    data = yaml.safe_load(SHIPPED.read_text())
    assert data["controller"]["speed"] != 0.3  # the file's own speed is another
    data["controller"]["speed"] = 0.3
    expected = run_case(parse_case(data, str(SHIPPED)), "kinematic")
    assert code == (0 if expected.passed else 1) and run["passed"] == expected.passed
    assert run["time_to_goal"] == expected.metrics.time_to_goal and run["distance"] == expected.metrics.distance
    assert not list(empty.iterdir())  # nothing written where it ran


def test_a_bad_key_is_refused_in_one_line_naming_it(empty, capsys):
    assert main(["run", "turn_060_left", "--fidelity", "kinematic", "--set", "controller.sped=0.3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--set controller.sped=0.3" in err and "controller.sped: unknown key" in err
    assert "did you mean 'speed'" in err
    assert main(["run", "turn_060_left", "--set", "controller.speed=-1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "controller.speed: must be >= " in err
    assert main(["run", "turn_060_left", "--set", "controller.speed"]) == 2
    assert "expected KEY=VALUE" in capsys.readouterr().err


@pytest.mark.parametrize(
    "text, key, value",
    [
        ("controller.speed=0.3", "controller.speed", 0.3),
        ("expect.directions=[forward, forward]", "expect.directions", ["forward", "forward"]),
        ("controller.corner=arc", "controller.corner", "arc"),
        ("plant.seeds=2", "plant.seeds", 2),
    ],
)
def test_a_value_is_read_as_yaml(text, key, value):
    o = parse_override(text)
    assert (o.key, o.value) == (key, value)


def test_settings_apply_in_order_and_are_validated_as_the_file():
    case = load_case(SHIPPED, [parse_override("controller.speed=0.3"), parse_override("controller.speed=0.25")])
    assert case.controller.speed == 0.25
    with pytest.raises(CaseError) as info:
        load_case(SHIPPED, [parse_override("initial_state.heding=0.1")])
    assert info.value.field == "initial_state.heding" and "--set initial_state.heding=0.1" in str(info.value)


def test_a_file_of_that_name_takes_precedence(empty, capsys):
    data = yaml.safe_load(SHIPPED.read_text())
    data["name"] = "mine"
    (empty / "turn_060_left.yaml").write_text(yaml.safe_dump(data))
    assert resolve("turn_060_left", "case") == "turn_060_left.yaml"
    assert main(["run", "turn_060_left", "--fidelity", "kinematic", "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)[0]["scenario"] == "mine"
    assert Path(resolve("test_cases/turn_060_left.yaml", "case")).resolve() == SHIPPED.resolve()
    assert resolve("no_such_case", "case") == "no_such_case"  # the loader says it is missing
    assert main(["run", "no_such_case"]) == 2


def test_a_campaign_refuses_a_setting_its_axes_sweep(empty, capsys):
    assert main(["sweep", "corner_map", "--set", "controller.speed=0.1", "--out", "x"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--set controller.speed=0.1" in err and "sets controller.speed itself" in err
    assert main(["falsify", "corner_reaches_goal", "--set", "controller.sped=0.1", "--out", "x"]) == 2
    assert "controller.sped: unknown key" in capsys.readouterr().err
    assert not list(empty.iterdir())


def test_list_names_every_shipped_file_with_its_description(capsys):
    assert main(["list"]) == 0
    printed = capsys.readouterr().out
    for folder in ("test_cases", "campaigns", "falsification"):
        for f in sorted((ROOT / folder).glob("*.yaml")):
            description = yaml.safe_load(f.read_text()).get("description", "")
            line = next(line for line in printed.splitlines() if line.split()[:1] == [f.stem])
            assert first_line(description)[:40] in line, f
    assert main(["list", "--kind", "campaigns", "--json", "-"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert {e["name"] for e in listed} == {f.stem for f in (ROOT / "campaigns").glob("*.yaml")}
    assert {e.kind for e in entries()} == {"case", "campaign", "falsification"}
