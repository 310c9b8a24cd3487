"""Hostile use of the newer surfaces, each as a table of variants: addresses and output
targets (refused before anything runs), temporary names, messages that name the field, and a
build interrupted by SIGTERM (`TFL_FMU_SIGTERM=1`, about 10 s: it starts a real compile)."""

from __future__ import annotations

import argparse
import copy
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from harness.atomic import temporary_name, write_text
from harness.cases.loader import ignored_settings, parse_case
from harness.cli.common import not_a_regular_file, output_folder, scheduler_address
from harness.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "test_cases" / "straight_lateral_offset.yaml"


@pytest.mark.parametrize(
    "address",
    [
        "not a url",
        "",
        "tcp://",
        "tcp://host",
        "host:8786",
        "http://host:8786",
        "tcp://host:port",
        "tcp://host:99999",
        "tcp://h:1/path",
        "ftp://h:21",
        "://h:1",
    ],
)
def test_a_bad_scheduler_address_is_refused_in_one_line(address, capsys):
    with pytest.raises(argparse.ArgumentTypeError):
        scheduler_address(address)
    assert main(["sweep", str(ROOT / "campaigns" / "nonexistent.yaml"), "--scheduler", address]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--scheduler" in err and "Traceback" not in err


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "tls://host.example:8786", "ws://h:1", "tcp://[::1]:8786"])
def test_a_scheduler_address_is_accepted(address):
    assert scheduler_address(address) == address


@pytest.mark.parametrize(
    "name",
    [
        "a",
        "a" * 241,
        "a" * 242,
        "a" * 255,
        "b" * 250 + ".json",
        "é" * 125 + ".csv",
        "x." + "c" * 253,
        "." + "q" * 254,
        "no_suffix",
    ],
)
def test_the_temporary_name_fits_wherever_the_target_fits(tmp_path, name):
    target = tmp_path / name
    names = {temporary_name(target).name for _ in range(50)}
    assert len(names) == 50  # unique
    assert all(len(os.fsencode(n)) <= 255 and n.startswith(".") for n in names)
    if Path(name).suffix and len(os.fsencode(Path(name).suffix)) < 200:
        assert all(n.endswith(Path(name).suffix) for n in names)  # writers that go by the suffix still do
    write_text(target, "whole")
    assert target.read_text() == "whole" and [p.name for p in tmp_path.iterdir()] == [name]


def test_a_fifo_is_refused_as_any_output_before_the_run(tmp_path, capsys):
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)
    assert not_a_regular_file(fifo) and not not_a_regular_file(Path(os.devnull)) and not not_a_regular_file(tmp_path / "absent")
    for option, name in (("--trajectory", "out.csv"), ("--json", "out.json"), ("--plot", "out.png")):
        target = tmp_path / name
        if not target.exists():
            os.mkfifo(target)
        assert main(["run", str(CASE), "--fidelity", "kinematic", option, str(target)]) == 2  # would block forever if opened
        err = capsys.readouterr().err
        assert "FIFO" in err and option in err


@pytest.mark.parametrize("command", ["falsify", "sweep"])
def test_out_naming_a_file_says_a_folder_is_needed(tmp_path, command, capsys):
    file = tmp_path / "taken"
    file.write_text("")
    with pytest.raises(argparse.ArgumentTypeError):
        output_folder(str(file))
    spec = ROOT / ("falsification/corner_reaches_goal.yaml" if command == "falsify" else "campaigns/nonexistent.yaml")
    assert main([command, str(spec), "--out", str(file)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "folder is needed" in err


BASE = yaml.safe_load(CASE.read_text())


@pytest.mark.parametrize(
    "controller, warned",
    [
        ({"rotate_speed": 2.0}, ["rotate_speed"]),
        ({"rotate_accel": 3.0, "rotate_until_deg": 10}, ["rotate_accel", "rotate_until_deg"]),
        ({"corner": "none", "rotate_above_deg": 60}, ["rotate_above_deg"]),
        ({"corner": "rotate", "rotate_speed": 2.0}, []),
        ({"corner": "arc", "rotate_above_deg": 60}, []),
        ({}, []),
    ],
)
def test_settings_without_effect_are_warned_about(controller, warned):
    data = copy.deepcopy(BASE)
    data["controller"].update(controller)
    warnings = ignored_settings(parse_case(data, "c.yaml"))
    assert bool(warnings) == bool(warned)
    for key in warned:
        assert f"controller.{key}" in warnings[0] and "corner: none" in warnings[0]


@pytest.mark.parametrize("base", ["", "   ", ".", "..", "../test_cases"])
def test_a_falsification_base_that_is_no_file_names_the_field(tmp_path, base, capsys):
    spec = yaml.safe_load((ROOT / "falsification" / "corner_reaches_goal.yaml").read_text())
    spec["base"] = base
    folder = tmp_path / "f"
    folder.mkdir()
    (tmp_path / "test_cases").mkdir()
    file = folder / "spec.yaml"
    file.write_text(yaml.safe_dump(spec))
    assert main(["falsify", str(file), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{file}: base:" in err, err


@pytest.mark.skipif(not os.environ.get("TFL_FMU_SIGTERM"), reason="TFL_FMU_SIGTERM=1: a real compile, about 10 s")
def test_sigterm_during_fmu_build_ends_the_compiler_and_removes_the_build_folder(tmp_path):
    if not shutil.which("cmake"):
        pytest.skip("no cmake")
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    env = dict(os.environ, TMPDIR=str(tmpdir), PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli.main", "fmu", "build", "--fmi", "2", "--out", str(tmp_path / "fmu")], env=env
    )

    def descendants() -> list[tuple[int, str]]:
        rows = [
            line.split(None, 2)
            for line in subprocess.run(["ps", "-eo", "pid=,ppid=,comm="], capture_output=True, text=True).stdout.splitlines()
        ]
        found, frontier = [], {proc.pid}
        while frontier:
            kids = [(int(p), c) for p, pp, c in rows if int(pp) in frontier]
            found += kids
            frontier = {p for p, _ in kids}
        return found

    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(c in ("cmake", "make", "gmake", "cc1", "cc") for _, c in descendants()):
        time.sleep(0.05)
    children = descendants()
    assert children, "the build ended before it could be interrupted"
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 143
    time.sleep(0.3)
    alive = [(p, c) for p, c in children if Path(f"/proc/{p}").exists() and "zombie" not in Path(f"/proc/{p}/status").read_text()]
    assert alive == []
    assert list(tmpdir.iterdir()) == []
    assert not list((tmp_path / "fmu").rglob("*.fmu"))


# --- settings without effect: run, sweep and falsify warn alike --------------------------------------

#: Where the corner strategy of the runs comes from: (its place, its value(s)); None: the default.
CORNER_SOURCES = [None, ("base", "none"), ("base", "rotate"), ("varied", ["none"]), ("varied", ["none", "arc"])]
#: The corner strategy's keys, given alone or together.
ROTATE_KEYS = [{"rotate_speed": 2.0}, {"rotate_above_deg": 60.0}, {"rotate_accel": 3.0, "rotate_until_deg": 10.0}]
NO_EFFECT = (
    "no effect with corner: none (they set the rotate and arc corner strategies; set corner: rotate or arc, or remove them)"
)


def _surface_base(tmp_path, controller: dict) -> Path:
    data = yaml.safe_load((ROOT / "test_cases" / "turn_060_left.yaml").read_text())
    data.update(fidelity=["kinematic"], duration=2.0)
    data["expect"] = {"goal_reached": True}
    data["controller"].update(controller)
    path = tmp_path / "base.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _warnings(captured) -> list[str]:
    return [line for line in (captured.out + captured.err).splitlines() if line.startswith("warning:")]


def _no_effect_variants(command: str):
    places = ["base", "axes"] if command == "sweep" else ["base", "fixed", "space"]
    for i, (place, corner) in enumerate((p, c) for p in places for c in CORNER_SOURCES):
        if command == "falsify" and corner and corner[0] == "varied" and len(corner[1]) > 1:
            corner = ("varied", ["arc"])  # a search has one fixed corner strategy
        yield place, corner, ROTATE_KEYS[i % len(ROTATE_KEYS)]


@pytest.mark.parametrize(
    "command, place, corner, keys",
    [(c, *v) for c in ("sweep", "falsify") for v in _no_effect_variants(c)],
)
def test_sweep_and_falsify_warn_of_settings_without_effect_as_run_does(tmp_path, capsys, command, place, corner, keys):
    """The corner strategy's keys in the base case, on an axis, fixed or searched, with the corner
    strategy by default, set in the base, or varied: a warning exactly when no run takes a strategy
    other than none, naming the file and the field where the keys are; the base's the very line
    `run` prints for that base."""
    base_controller = dict(keys) if place == "base" else {}
    if corner and corner[0] == "base":
        base_controller["corner"] = corner[1]
    base = _surface_base(tmp_path, base_controller)
    varied = {} if place == "base" else {f"controller.{k}": v for k, v in keys.items()}
    corners = corner[1] if corner and corner[0] == "varied" else None
    spec_file = tmp_path / f"{command}.yaml"
    if command == "sweep":
        axes = {"controller.speed": {"values": [0.2]}} | {k: {"values": [v]} for k, v in varied.items()}
        if corners:
            axes["controller.corner"] = {"values": corners}
        spec_file.write_text(yaml.safe_dump({"name": "w", "base": "base.yaml", "axes": axes}))
        argv = ["sweep", str(spec_file), "--out", str(tmp_path / "out")]
    else:
        spec = yaml.safe_load((ROOT / "falsification" / "corner_holds_below_60.yaml").read_text())
        spec.update(base="base.yaml", fidelity="kinematic", budget=2, optimizer="random")
        spec["fixed"] = {}
        if place == "space":
            spec["space"].update({k: [v / 2, v] for k, v in varied.items()})
        elif place == "fixed":
            spec["fixed"].update(varied)
        if corners:
            spec["fixed"]["controller.corner"] = corners[0]
        spec_file.write_text(yaml.safe_dump(spec))
        argv = ["falsify", str(spec_file), "--out", str(tmp_path / "out")]
    assert main(argv) in (0, 1)
    got = _warnings(capsys.readouterr())
    every = corners or [corner[1] if corner else "none"]
    if any(c != "none" for c in every):
        assert got == []
        return
    names = ", ".join(
        f"{'controller' if place == 'base' else place + '.controller'}.{k}"
        for k in sorted(keys, key=list(["rotate_above_deg", "rotate_speed", "rotate_accel", "rotate_until_deg"]).index)
    )
    where = str(base) if place == "base" else str(spec_file)
    assert got == [f"warning: {where}: {names}: {NO_EFFECT}"]
    if place == "base":  # the line `run` prints for the same base
        assert main(["run", str(base)]) in (0, 1)
        assert _warnings(capsys.readouterr()) == got
