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
