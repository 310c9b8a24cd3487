"""Hostile settings and requirements: settings without effect on the levels a command runs
(warned in one line; refused where the setting is the command's point), a falsification of a
requirement that cannot fail, a base that cannot be read (named after the file and field that
name it), STL whose robustness the run leaves undefined (an error of the requirement with its
time, on every command) and Ctrl-C during a sensitivity analysis (one line, exit 130, the runs
kept)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import harness
from harness.cases.levels import FIDELITY_LEVELS, PLANT_KEY_LEVELS, plant_without_effect, without_effect
from harness.cases.loader import ignored_settings, load_case
from harness.cli import cases as cli_cases
from harness.cli import sensitivity as cli_sensitivity
from harness.cli import sweep as cli_sweep
from harness.cli.main import main
from harness.errors import CaseError, HarnessError
from harness.requirements.stl import UndefinedRobustness, first_undefined_time, stl_criterion

ROOT = Path(__file__).resolve().parent.parent
TURN = ROOT / "test_cases" / "turn_060_left.yaml"
CORNER = ROOT / "falsification" / "corner_reaches_goal.yaml"
ROBOT_SPECS = sorted((ROOT / "falsification").glob("robot_*.yaml"))


def kinematic_case(tmp_path: Path, name: str = "k", **changes) -> Path:
    data = yaml.safe_load(TURN.read_text())
    data.update(fidelity=["kinematic"], name=name)
    data["expect"].pop("per_fidelity", None)
    data.pop("plant", None)
    data.update(changes)
    f = tmp_path / f"{name}.yaml"
    f.write_text(yaml.safe_dump(data, sort_keys=False))
    return f


def spec(tmp_path: Path, source: Path = CORNER, name: str = "spec", **changes) -> Path:
    data = yaml.safe_load(source.read_text())
    data["base"] = str((source.parent / data["base"]).resolve())
    data.update(changes)
    f = tmp_path / f"{name}.yaml"
    f.write_text(yaml.safe_dump(data, sort_keys=False))
    return f


class Stop(HarnessError):
    """Raised in place of a command's runs: what it printed before them is what is checked."""


def stop(*args, **kwargs):
    raise Stop("stopped before the runs")


# --- settings without effect: the table -----------------------------------------------------------


@pytest.mark.parametrize("key", PLANT_KEY_LEVELS)
@pytest.mark.parametrize("level", FIDELITY_LEVELS)
def test_the_table_says_which_level_honours_each_plant_key(key, level):
    honoured = level in PLANT_KEY_LEVELS[key]
    line = without_effect(f"plant.{key}", (level,))
    assert (line is None) == honoured
    if line:
        assert line.startswith(f"plant.{key} has no effect at {level} (only ") and "\n" not in line
    # over several levels, one that honours it is enough
    assert without_effect(f"plant.{key}", FIDELITY_LEVELS) is None


def test_every_plant_key_of_the_schema_is_in_the_table():
    schema = json.loads((ROOT / "harness" / "cases" / "schema" / "case.schema.json").read_text())
    assert set(schema["properties"]["plant"]["properties"]) == set(PLANT_KEY_LEVELS)


def test_the_table_is_the_one_the_plants_keep():
    """A MuJoCo level that leaves a key out sets what it would set to its neutral value."""
    from harness.plants.mujoco import level_params

    plant = {"latency": 0.25, "gyro_scale_error": 2.0, "gyro_bias": 0.001, "gyro_noise": 0.001, "wheel_lag": 0.05}
    field, mujoco = level_params("mujoco-field", plant), level_params("mujoco", plant)
    assert field.latency == 0.25 and mujoco.latency == 0.0  # timing: mujoco-field's alone
    assert mujoco.wheel_lag == field.wheel_lag == 0.05  # the wheels: every MuJoCo level's
    assert not mujoco.field  # the gyro (scale, bias, noise) is read only where the pose is estimated


def test_the_loader_warns_of_plant_keys_no_level_of_the_case_honours(tmp_path):
    f = kinematic_case(tmp_path, plant={"latency": 0.25, "friction": 0.5})
    warnings = ignored_settings(load_case(f))
    assert "plant.latency has no effect at kinematic (only mujoco-field models it)" in warnings
    assert any(w.startswith("plant.friction has no effect at kinematic") for w in warnings)
    assert plant_without_effect({"uncertain": {"latency": [0.1, 0.2]}}, ("mujoco",)) == [
        "plant.uncertain has no effect at mujoco (only mujoco-field models it)"
    ]


# --- settings without effect: each command ------------------------------------------------------


def test_run_of_a_kinematic_case_with_a_latency_warns_in_one_line(tmp_path, capsys):
    f = kinematic_case(tmp_path, plant={"latency": 0.25})
    assert main(["run", str(f)]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if "no effect" in line]
    assert lines == [f"warning: {f}: plant.latency has no effect at kinematic (only mujoco-field models it)"]


@pytest.mark.parametrize(
    "plant, fidelity, named",
    [
        ({"friction": 0.5}, "kinematic", "plant.friction"),
        ({"payload": 1.0}, "kinematic", "plant.payload"),
        ({"gyro_scale_error": 2.0}, "mujoco", "plant.gyro_scale_error"),
        ({"latency": 0.25}, "mujoco-ideal", "plant.latency"),
        ({"seeds": 2}, "mujoco", "plant.seeds"),
    ],
)
def test_run_with_fidelity_warns_of_what_that_level_ignores(tmp_path, capsys, monkeypatch, plant, fidelity, named):
    data = yaml.safe_load(TURN.read_text())
    data["plant"] = plant
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump(data))
    monkeypatch.setattr(cli_cases, "run_case", stop)
    assert main(["run", str(f), "--fidelity", fidelity]) == 2
    out = capsys.readouterr().out
    assert f"warning: {f}: {named} has no effect at {fidelity} (only " in out


def test_a_control_period_mujoco_field_ignores_is_warned_of_and_not_searched(tmp_path, capsys, monkeypatch):
    data = yaml.safe_load(TURN.read_text())
    data["controller"]["period"] = 0.005
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump(data))
    monkeypatch.setattr(cli_cases, "run_case", stop)
    assert main(["run", str(f), "--fidelity", "mujoco-field"]) == 2
    assert (
        f"warning: {f}: controller.period has no effect at mujoco-field (it runs the controller at 50 Hz)"
        in capsys.readouterr().out
    )
    assert main(["run", str(f), "--fidelity", "mujoco"]) == 2
    assert "no effect" not in capsys.readouterr().out
    searched = spec(tmp_path, ROBOT_SPECS[0], name="period")
    data = yaml.safe_load(searched.read_text())
    data["space"]["controller.period"] = [0.01, 0.02]
    searched.write_text(yaml.safe_dump(data))
    with pytest.raises(CaseError, match=r"space\.controller\.period: has no effect at mujoco-field"):
        harness.load_falsification(searched)


def test_compare_runs_every_level_and_so_warns_of_no_plant_key(tmp_path, capsys, monkeypatch):
    f = kinematic_case(tmp_path, plant={"latency": 0.25})
    monkeypatch.setattr(cli_cases, "run_case", stop)
    assert main(["compare", str(f)]) == 2
    assert "no effect" not in capsys.readouterr().out


def test_suite_warns_of_a_case_whose_own_levels_ignore_a_key(tmp_path, capsys, monkeypatch):
    f = kinematic_case(tmp_path, plant={"latency": 0.25})
    monkeypatch.setattr(cli_cases, "run_suite", stop)
    assert main(["suite", str(tmp_path)]) == 2
    assert f"warning: {f}: plant.latency has no effect at kinematic" in capsys.readouterr().out


def test_sweep_warns_of_an_axis_no_level_of_the_sweep_honours(tmp_path, capsys, monkeypatch):
    data = yaml.safe_load((ROOT / "campaigns" / "heading_offset.yaml").read_text())
    data["axes"] = {"plant.latency": {"values": [0.1, 0.2]}, "initial_state.y": {"values": [0.0, 1.0]}}
    data["base"]["plant"] = {"friction": 0.5}
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump(data))
    monkeypatch.setattr(cli_sweep, "sweep", stop)
    assert main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    out = capsys.readouterr().out
    assert f"warning: {f}: axes: plant.latency has no effect at kinematic (only mujoco-field models it)" in out
    assert f"warning: {f}: base.plant.friction has no effect at kinematic" in out
    capsys.readouterr()
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--fidelity", "mujoco-field"]) == 2
    assert "no effect" not in capsys.readouterr().out


def test_falsify_warns_of_a_fixed_plant_key_the_level_ignores(tmp_path, capsys, monkeypatch):
    from harness.cli import falsify as cli_falsify

    f = spec(tmp_path, fixed={"plant.latency": 0.2})
    monkeypatch.setattr(cli_falsify, "falsify", stop)
    assert main(["falsify", str(f), "--out", str(tmp_path / "o")]) == 2
    assert f"warning: {f}: fixed: plant.latency has no effect at kinematic" in capsys.readouterr().out


def test_sensitivity_warns_of_a_fixed_plant_key_the_level_ignores(tmp_path, capsys, monkeypatch):
    data = yaml.safe_load(TURN.read_text())
    data["plant"] = {"latency": 0.2, "uncertain": {"wheel_lag": [0.0, 0.1]}, "samples": 2}
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    monkeypatch.setattr(cli_sensitivity, "sensitivity", stop)
    assert main(["sensitivity", str(f), "--fidelity", "mujoco", "--out", str(tmp_path / "o")]) == 2
    assert f"warning: {f}: plant.latency has no effect at mujoco" in capsys.readouterr().out


@pytest.mark.parametrize("source", ROBOT_SPECS, ids=lambda p: p.stem)
@pytest.mark.parametrize("level", ["kinematic", "mujoco", "mujoco-ideal"])
def test_a_search_over_a_robot_the_level_does_not_model_is_refused(tmp_path, capsys, source, level):
    f = spec(tmp_path, source, fidelity=level)
    assert main(["falsify", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"error: {f}: space.plant.") and f"no effect at {level}" in err
    with pytest.raises(CaseError, match="the search would vary nothing"):
        harness.load_falsification(f)
    assert not (tmp_path / "o").exists()


def test_a_robot_both_fixed_and_searched_is_refused(tmp_path, capsys):
    f = spec(tmp_path, ROBOT_SPECS[0], fixed={"plant.latency": 0.2})
    assert main(["falsify", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"error: {f}: fixed.plant.latency: is also searched (space.plant.latency); give it in one of them"


# --- falsifying what cannot fail ------------------------------------------------------------------


def test_the_api_refuses_a_search_whose_every_scenario_cannot_fail(tmp_path):
    f = spec(tmp_path, requirement="always (path_distance <= 20)", budget=3)
    with pytest.raises(CaseError, match="cannot fail on any of the 3 scenarios tried"):
        harness.falsify(f)


# --- errors that name the file and field that point to what is wrong -----------------------------

BASES = {
    "missing": ("no-such.yaml", "no such file"),
    "device": ("/dev/zero", "not a regular file"),
    "campaign": (str(ROOT / "campaigns" / "corner_map.yaml"), "is a campaign, not a case"),
    "falsification": (str(CORNER), "is a falsification"),
    "empty": ("", "is empty"),
    "blank": ("  ", "is empty"),
    "folder": (str(ROOT / "test_cases"), "is a folder"),
}


@pytest.mark.parametrize("kind", BASES)
@pytest.mark.parametrize("command", ["sweep", "falsify"])
def test_a_base_that_cannot_be_read_is_named_after_the_file_and_field_that_name_it(tmp_path, capsys, kind, command):
    base, words = BASES[kind]
    source = ROOT / "campaigns" / "corner_map.yaml" if command == "sweep" else CORNER
    data = yaml.safe_load(source.read_text())
    data["base"] = base
    f = tmp_path / "referring.yaml"
    f.write_text(yaml.safe_dump(data, sort_keys=False))
    assert main([command, str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"error: {f}: base: "), err
    assert words in err
    load = harness.load_campaign if command == "sweep" else harness.load_falsification
    with pytest.raises(CaseError) as info:
        load(f)
    assert str(info.value).startswith(f"{f}: base: ")


def test_a_base_that_is_not_a_valid_case_is_named_after_the_spec(tmp_path, capsys):
    bad = yaml.safe_load(TURN.read_text())
    bad["controller"]["k_1"] = 2
    base = tmp_path / "bad_base.yaml"
    base.write_text(yaml.safe_dump(bad))
    f = spec(tmp_path, base=str(base))
    assert main(["falsify", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {f}: ") and "k_1" in err and len(err.splitlines()) == 1


# --- STL robustness the run leaves undefined ------------------------------------------------------

PERIOD = 0.01
#: (formula, the time of the first sample without a value on the trace below, the words of why).
UNDEFINED = [
    ("always (1 / (t - 0.5) <= 1e12)", 0.5, "division by zero"),
    ("always (sqrt(x) >= -1)", 0.3, "domain"),
    ("always (exp(t * 1000) >= 0)", 0.71, "overflow"),
    ("always (x / x <= 2)", 0.0, "division by zero"),
]


def trace(n: int = 101) -> dict[str, np.ndarray]:
    from harness.core.signals import SIGNALS

    t = np.arange(n) * PERIOD
    signals = {name: np.ones(n) for name in SIGNALS}
    signals["t"] = t
    signals["x"] = np.where(t < 0.3 - 1e-9, 1.0, -1.0)  # negative from 0.3 s on
    signals["x"][0] = 0.0  # and zero at the start
    return signals


@pytest.mark.parametrize("formula, at, words", UNDEFINED)
def test_undefined_robustness_is_an_error_with_the_time_of_the_first_undefined_sample(formula, at, words):
    signals = trace()
    if formula.startswith("always (sqrt"):
        signals["x"][0] = 1.0  # sqrt(0) has a value
    with pytest.raises(UndefinedRobustness) as info:
        stl_criterion("r", formula, signals, PERIOD)
    assert info.value.time == pytest.approx(at) and words in str(info.value)
    assert f"undefined at t = {at:g} s" in str(info.value)
    assert first_undefined_time(formula, signals, PERIOD) == pytest.approx(at)


def test_a_defined_robustness_has_no_undefined_time():
    signals = trace()
    assert first_undefined_time("always (x <= 2)", signals, PERIOD) is None
    assert math.isfinite(stl_criterion("r", "always (x <= 2)", signals, PERIOD).margin)


#: A requirement no load-time proof refuses, undefined on every run of the kinematic corner: at t = 1 s.
AT_ONE_SECOND = "always (1 / (t - 1) <= 1e15)"


def test_run_and_the_api_report_undefined_robustness_as_an_error_of_the_requirement(tmp_path, capsys):
    f = kinematic_case(tmp_path, expect={"goal_reached": True, "stl": {"r": AT_ONE_SECOND}})
    for command in (["run", str(f)], ["run", str(f), "--report", str(tmp_path / "R")], ["compare", str(f)]):
        assert main(command) == 2
        err = capsys.readouterr().err.strip()
        assert err == (
            f"error: {f}: expect.stl.r: its robustness is undefined at t = 1 s: the formula's arithmetic meets a division by zero"
        )
    assert not (tmp_path / "R").exists()
    with pytest.raises(CaseError, match="expect.stl.r: its robustness is undefined at t = 1 s"):
        harness.run_case(f)


def test_suite_gives_the_run_a_bad_input_row(tmp_path, capsys):
    f = kinematic_case(tmp_path, expect={"goal_reached": True, "stl": {"r": AT_ONE_SECOND}})
    kinematic_case(tmp_path, name="fine")
    assert main(["suite", str(tmp_path), "--json", str(tmp_path / "rows.json")]) == 2
    err = capsys.readouterr().err
    assert f"{f}: expect.stl.r: its robustness is undefined at t = 1 s" in err and "Traceback" not in err
    rows = json.loads((tmp_path / "rows.json").read_text())
    assert sorted(r["result"] for r in rows) == ["BAD INPUT", "pass"]


def test_sweep_makes_it_each_scenario_s_error(tmp_path, capsys):
    data = yaml.safe_load((ROOT / "campaigns" / "heading_offset.yaml").read_text())
    data["axes"] = {"initial_state.y": {"values": [0.0, 0.5]}}
    data["base"]["duration"] = 3
    data["expect"] = {"stl": {"r": AT_ONE_SECOND}}
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump(data))
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--json", str(tmp_path / "rows.json")]) == 2
    err = capsys.readouterr().err
    assert "every scenario was refused" in err and "expect.stl.r: its robustness is undefined at t = 1 s" in err
    assert len(err.strip().splitlines()) == 1


def test_falsify_stops_with_the_error_naming_the_scenario(tmp_path, capsys):
    f = spec(tmp_path, requirement=AT_ONE_SECOND, budget=5)
    assert main(["falsify", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {f}[1]: expect.stl.requirement: its robustness is undefined at t = 1 s"), err
    with pytest.raises(CaseError, match="undefined at t = 1 s"):
        harness.falsify(f)


# --- Ctrl-C during a sensitivity analysis -------------------------------------------------------

CTRL_C = textwrap.dedent(
    """
    import signal, sys
    if __name__ == "__main__":
        # Ctrl-C's behaviour whatever started pytest (a background job starts with SIGINT ignored)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        from harness.cli.main import main
        sys.exit(main(sys.argv[1:]))
    """
)


@pytest.mark.parametrize("command_name", ["sensitivity", "sweep"])
def test_ctrl_c_on_dask_workers_is_one_line_exit_130_and_the_runs_are_kept(tmp_path, command_name):
    """Ctrl-C reaches the whole process group (the command and its Dask workers), as from a terminal."""
    data = yaml.safe_load(TURN.read_text())
    data.update(duration=12, fidelity=["mujoco", "mujoco-field"])
    data["expect"].pop("per_fidelity", None)
    data["plant"] = {"uncertain": {"wheel_lag": [0.0, 0.2], "friction": [0.8, 1.0]}, "samples": 2}
    case = tmp_path / "s.yaml"
    case.write_text(yaml.safe_dump(data))
    script = tmp_path / "ctrl_c.py"
    script.write_text(CTRL_C)
    out = tmp_path / "out"
    journal = out / "rows.jsonl"
    if command_name == "sensitivity":
        command = [sys.executable, str(script), "sensitivity", str(case), "--fidelity", "mujoco", "--method", "morris"]
        command += ["--samples", "20", "--out", str(out), "--workers", "1"]
    else:
        data.pop("plant")
        campaign = {
            "name": "lags",
            "base": data,
            "axes": {"plant.wheel_lag": {"linspace": [0.0, 0.2, 60]}},
            "fidelity": ["mujoco"],
        }
        (tmp_path / "c.yaml").write_text(yaml.safe_dump(campaign))
        command = [sys.executable, str(script), "sweep", str(tmp_path / "c.yaml"), "--out", str(out), "--workers", "1"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.exists() and journal.read_text().count("\n") >= 2:
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and err == "interrupted\n", err
    kept = journal.read_text()
    assert kept.endswith("\n") and kept.count("\n") >= 2
    rows = [json.loads(line) for line in kept.splitlines()]
    assert all("params" in r for r in rows)
    assert not list(out.glob("indices.*")) and not list(out.glob("table.*"))  # no analysis of a part of the runs
    assert not [p for p in tmp_path.rglob("*") if ".tmp-" in p.name]
