"""The `tfl-harness` command as a user runs it: exit codes, JSON, plot, suite."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from harness.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
FIG7 = ROOT / "test_cases" / "paper_fig7_kobuki_obtuse.yaml"
FIG8 = ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml"


def failing_copy(tmp_path, src=FIG8, name="fig8_wrong.yaml"):
    data = yaml.safe_load(src.read_text())
    data["name"] = "fig8_wrong"
    data["expect"]["goal_reached"] = False  # the robot does reach it
    data["expect"].pop("waypoints", None)  # "all" with goal false is refused as impossible, not run
    f = tmp_path / name
    f.write_text(yaml.safe_dump(data))
    return f


def test_run_passing_case_exits_0_and_prints_the_table(capsys):
    assert main(["run", str(FIG8), "--fidelity", "kinematic"]) == 0
    out = capsys.readouterr().out
    for word in ("criterion", "expected", "actual", "goal_reached", "direction[2]", "PASS"):
        assert word in out


def test_run_failing_case_exits_1(tmp_path, capsys):
    assert main(["run", str(failing_copy(tmp_path)), "--fidelity", "kinematic"]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_run_json_to_stdout_has_the_documented_fields(capsys):
    assert main(["run", str(FIG7), "--fidelity", "kinematic", "--json", "-"]) == 0
    runs = json.loads(capsys.readouterr().out)
    assert isinstance(runs, list) and len(runs) == 1
    run = runs[0]
    for key in (
        "scenario",
        "fidelity",
        "controller",
        "passed",
        "goal_reached",
        "time_to_goal",
        "max_deviation",
        "segments",
        "criteria",
    ):
        assert key in run
    assert run["scenario"] == "paper_fig7_kobuki_obtuse" and run["controller"] == "python"
    assert [s["direction"] for s in run["segments"]] == ["forward", "reversed"]
    assert run["segments"][1]["turn_angle_deg"] == pytest.approx(92.862, abs=1e-3)
    assert run["segments"][1]["predicted_direction"] == "reversed"
    for seg in run["segments"]:
        assert set(seg) >= {"index", "direction", "turn_angle_deg", "predicted_direction", "max_deviation"}
    for c in run["criteria"]:
        assert set(c) >= {"name", "expected", "actual", "passed"}


def test_run_json_file_and_plot(tmp_path):
    js, png = tmp_path / "r.json", tmp_path / "r.png"
    assert main(["run", str(FIG8), "--fidelity", "kinematic", "--json", str(js), "--plot", str(png)]) == 0
    assert json.loads(js.read_text())[0]["goal_reached"] is True
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_suite_exits_1_when_a_case_fails_and_0_when_all_pass(tmp_path, capsys):
    good = tmp_path / "good"
    good.mkdir()
    shutil.copy(FIG7, good)
    shutil.copy(FIG8, good)
    assert main(["suite", str(good), "--fidelity", "kinematic"]) == 0
    assert "2 passed, 0 failed" in capsys.readouterr().out
    failing_copy(good)
    assert main(["suite", str(good), "--fidelity", "kinematic"]) == 1
    out = capsys.readouterr().out
    assert "2 passed, 1 failed" in out and "fig8_wrong" in out


def test_suite_reports_a_bad_file_and_still_runs_the_rest(tmp_path, capsys):
    shutil.copy(FIG7, tmp_path)
    (tmp_path / "broken.yaml").write_text("name: [oops\n")
    assert main(["suite", str(tmp_path), "--fidelity", "kinematic"]) == 2
    captured = capsys.readouterr()
    assert "broken.yaml" in captured.err and "paper_fig7_kobuki_obtuse" in captured.out


def test_suite_on_missing_or_empty_directory_exits_2(tmp_path, capsys):
    assert main(["suite", str(tmp_path / "nope")]) == 2
    assert main(["suite", str(tmp_path)]) == 2
    assert "no case files" in capsys.readouterr().err


def test_bad_arguments_exit_2(capsys):
    assert main(["run", str(FIG7), "--fidelity", "wobbly"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_console_script_is_installed(console_script):
    proc = subprocess.run([console_script, "run", str(FIG7), "--fidelity", "kinematic"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "paper_fig7_kobuki_obtuse" in proc.stdout


def test_gains_breaking_condition_22_are_warned_about(tmp_path, capsys):
    data = yaml.safe_load(FIG8.read_text())
    data["controller"].update(k1=4, k2=3)  # 3 < 2 sqrt(4)
    f = tmp_path / "underdamped.yaml"
    f.write_text(yaml.safe_dump(data))
    main(["run", str(f), "--fidelity", "kinematic"])
    out = capsys.readouterr().out
    assert "breaks condition (22)" in out and "k2 = 3" in out


def test_fmu_back_to_back_command_reports_the_largest_difference(tmp_path, capsys):
    shutil.copy(FIG7, tmp_path)
    assert main(["fmu", "b2b", str(tmp_path), "--fmi", "2"]) == 0
    out = capsys.readouterr().out
    import re

    worst = float(re.search(r"largest difference found: (\S+) m", out).group(1))
    assert worst <= 1e-9 and "3 passed, 0 failed" in out  # one case, each of the 3 corner strategies


@pytest.mark.parametrize(
    "flag, target, words",
    [
        ("--plot", "missing-folder/x.png", "does not exist"),
        ("--plot", "x.xyz", "expected a file ending in .png"),
        ("--json", "missing-folder/x.json", "does not exist"),
        ("--video", "x.avi", "expected a file ending in .mp4"),
    ],
)
def test_unwritable_outputs_are_refused_before_running(tmp_path, capsys, flag, target, words):
    assert main(["run", str(FIG7), "--fidelity", "kinematic", flag, str(tmp_path / target)]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1


def test_a_path_longer_than_the_fmu_holds_is_a_clear_error(tmp_path, capsys):
    data = yaml.safe_load(FIG8.read_text())
    data["path"] = [[0.1 * k, 0.0] for k in range(70)]
    data["expect"] = {"goal_reached": True}
    f = tmp_path / "seventy.yaml"
    f.write_text(yaml.safe_dump(data))
    assert main(["run", str(f), "--fidelity", "kinematic", "--controller", "fmu2"]) == 2
    err = capsys.readouterr().err
    assert "70 waypoints" in err and "at most 64" in err and str(f) in err
    assert main(["run", str(f), "--fidelity", "kinematic"]) == 0  # the Python controller has no such limit


def test_suite_json_to_stdout_is_pure_json(tmp_path, capsys):
    shutil.copy(FIG7, tmp_path)
    assert main(["suite", str(tmp_path), "--fidelity", "kinematic", "--json", "-"]) == 0
    captured = capsys.readouterr()
    rows = json.loads(captured.out)
    assert rows[0]["scenario"] == "paper_fig7_kobuki_obtuse" and rows[0]["result"] == "pass"
    assert "1 passed, 0 failed" in captured.err
