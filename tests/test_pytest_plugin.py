"""The pytest plugin in a user's repo: no conftest, cases chosen by the ini option or the schema
line, one item per case and level, the criteria table on failure, JUnit properties, no
environment variable set."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import pytest

from harness.pytest_plugin import declares_case_schema

pytest_plugins = ["pytester"]


def case_yaml(name: str, goal: bool, schema_line: bool = False) -> str:
    head = "# yaml-language-server: $schema=https://example.org/case.schema.json\n" if schema_line else ""
    return head + (
        f"name: {name}\n"
        "description: a straight line, 1 m\n"
        "path: [[0, 0], [1, 0]]\n"
        "initial_state: {x: 0, y: 0, heading: 0}\n"
        "controller: {k1: 2, k2: 2.84, speed: 0.5, switch_radius: 0.05}\n"
        "duration: 5\n"
        "fidelity: [kinematic]\n"
        f"expect: {{goal_reached: {'true' if goal else 'false'}, max_deviation: 0.01}}\n"
    )


@pytest.fixture
def user_repo(pytester, fmu_dir, monkeypatch):
    """A repo of a user: cases in `scenarios/`, one loose case with the schema line, a YAML file
    that is no case, and a pytest.ini naming the folder. The child pytest gets no FMU variable."""
    monkeypatch.delenv("TFL_HARNESS_FMU_DIR", raising=False)
    pytester.makefile(".ini", pytest=f"[pytest]\ntfl_harness_cases = scenarios\ntfl_harness_fmu_dir = {fmu_dir}\n")
    scenarios = pytester.mkdir("scenarios")
    (scenarios / "line_ok.yaml").write_text(case_yaml("line_ok", goal=True), encoding="utf-8")
    (scenarios / "nested").mkdir()
    (scenarios / "nested" / "line_wrong.yaml").write_text(case_yaml("line_wrong", goal=False), encoding="utf-8")
    (pytester.path / "loose.yaml").write_text(case_yaml("loose", goal=True, schema_line=True), encoding="utf-8")
    other = pytester.mkdir("config")
    (other / "line_elsewhere.yaml").write_text(case_yaml("elsewhere", goal=True), encoding="utf-8")
    (other / "settings.yaml").write_text("colour: blue\n", encoding="utf-8")
    pytester.makepyfile(test_env="import os\n\ndef test_no_fmu_variable():\n    assert 'TFL_HARNESS_FMU_DIR' not in os.environ\n")
    return pytester


def test_a_users_folder_of_cases_becomes_items_with_junit_properties(user_repo):
    result = user_repo.runpytest_subprocess("--junitxml=report.xml", "-p", "no:cacheprovider", "-rA")
    out = result.stdout.str()
    # line_ok, line_wrong (scenarios/, at any depth) and loose (schema line): each on kinematic
    # with Python, FMI 2 and FMI 3; the file in config/ and settings.yaml are not cases.
    result.assert_outcomes(passed=7, failed=3)
    assert "line_ok[kinematic]" in out and "loose[kinematic-fmu3]" in out and "elsewhere" not in out
    # The failure is the criteria table, with the margin.
    assert "scenarios/nested/line_wrong.yaml: line_wrong on kinematic with controller python" in out
    assert re.search(r"goal_reached +\| false +\| true +\| -0.05 +\| FAIL", out)
    # and where the failing criterion is worst: the goal circle entered, at the run's end
    assert re.search(r"goal_reached is worst at t = [\d.]+ s, segment 0, \([\d.]+, [-\de.]+\) m: entered the goal circle", out)
    cases = {tc.get("name"): tc for tc in ET.parse(user_repo.path / "report.xml").getroot().iter("testcase")}
    props = {p.get("name"): p.get("value") for p in cases["line_wrong[kinematic]"].iter("property")}
    assert props["passed"] == "False"
    assert props["goal_reached.expected"] == "False" and props["goal_reached.actual"] == "True"
    assert float(props["goal_reached.margin"]) < 0 and props["goal_reached.passed"] == "False"
    assert float(props["max_deviation.margin"]) > 0 and props["max_deviation.passed"] == "True"
    ok = {p.get("name"): p.get("value") for p in cases["line_ok[kinematic-fmu2]"].iter("property")}
    assert ok["passed"] == "True" and float(ok["goal_reached.margin"]) > 0


def test_without_the_option_only_files_with_the_schema_line_are_cases(user_repo):
    (user_repo.path / "pytest.ini").write_text("[pytest]\n", encoding="utf-8")
    result = user_repo.runpytest_subprocess("-p", "no:cacheprovider", "--collect-only", "-q")
    collected = [line for line in result.stdout.lines if "::" in line]
    assert sorted(line.split("::")[-1] for line in collected if "yaml" in line) == [
        "loose[kinematic-fmu2]",
        "loose[kinematic-fmu3]",
        "loose[kinematic]",
    ]


def test_a_glob_names_the_cases(user_repo):
    (user_repo.path / "pytest.ini").write_text("[pytest]\ntfl_harness_cases = config/line_*.yaml\n", encoding="utf-8")
    result = user_repo.runpytest_subprocess("-p", "no:cacheprovider", "--collect-only", "-q")
    names = {line.split("::")[-1] for line in result.stdout.lines if "::" in line and "yaml" in line}
    assert "elsewhere[kinematic]" in names and "line_ok[kinematic]" not in names
    assert not any("settings" in line for line in result.stdout.lines)


def test_the_schema_line_is_read_from_the_first_line_only(tmp_path):
    first = tmp_path / "a.yaml"
    first.write_text("# yaml-language-server: $schema=../harness/cases/schema/case.schema.json\nname: a\n", encoding="utf-8")
    second = tmp_path / "b.yaml"
    second.write_text("name: b\n# yaml-language-server: $schema=case.schema.json\n", encoding="utf-8")
    other = tmp_path / "c.yaml"
    other.write_text("# yaml-language-server: $schema=campaign.schema.json\n", encoding="utf-8")
    assert declares_case_schema(first)
    assert not declares_case_schema(second)
    assert not declares_case_schema(other)
