"""The wheel works outside the repo: built from this tree, installed into a new venv, and run
from a temporary folder with the source tree out of sys.path (no PYTHONPATH, another working
directory, and the new venv's own copy of `harness` and its data).

The new venv takes its dependencies (numpy, MuJoCo, fmpy, pytest ...) from the environment
running these tests, through a .pth line: installing them afresh is a minute of downloads that
tests PyPI, not this package. `TFL_HARNESS_FRESH_WHEEL=1` installs them into a fresh venv
from the index instead (test_fresh_venv_installs_the_wheel_with_its_dependencies).
"""

from __future__ import annotations

import json
import os
import site
import subprocess
import sys
import sysconfig
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

USER_CASE = """\
name: my_corner
description: a user's own case, in a folder of theirs
path: [[0, 0], [0.6, 0], [0.6, 0.4]]
initial_state: {x: 0, y: 0, heading: 0}
controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}
duration: 6
fidelity: [kinematic, mujoco]
expect: {goal_reached: true, directions: [forward, forward], max_deviation: 0.06}
"""


def _pip(*args: str, cwd: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "pip", *args], cwd=cwd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    _pip("wheel", "--quiet", "--no-deps", str(ROOT), "-w", str(out), cwd=out)
    (built,) = out.glob("tfl_harness-*.whl")
    return built


class Installed:
    """A venv with the wheel installed, and a user's folder to run commands from."""

    def __init__(self, venv: Path, home: Path) -> None:
        self.venv, self.home = venv, home
        self.bin = venv / "bin"
        self.env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TFL_HARNESS_FMU_DIR", "VIRTUAL_ENV")}
        self.env.update(XDG_CACHE_HOME=str(home / "cache"), MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
        self.env["PATH"] = os.pathsep.join([str(self.bin), self.env.get("PATH", "")])

    def run(self, *args: str, expect: int = 0, timeout: float = 600) -> subprocess.CompletedProcess:
        proc = subprocess.run(list(args), cwd=self.home, env=self.env, capture_output=True, text=True, timeout=timeout)
        assert proc.returncode == expect, f"{args}: exit {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
        return proc

    def tfl(self, *args: str, expect: int = 0) -> subprocess.CompletedProcess:
        return self.run(str(self.bin / "tfl-harness"), *args, expect=expect)


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Installed:
    base = tmp_path_factory.mktemp("user")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    purelib = Path(sysconfig.get_path("purelib", vars={"base": str(venv), "platbase": str(venv)}))
    # The dependencies: this environment's site-packages as a plain path. Its .pth files (the
    # editable install of this checkout among them) are not processed from there.
    (purelib / "deps.pth").write_text("\n".join(site.getsitepackages()) + "\n", encoding="utf-8")
    _pip("--python", str(venv / "bin" / "python"), "install", "--quiet", "--no-deps", str(wheel), cwd=base)
    home = base / "home"
    (home / "cases").mkdir(parents=True)
    (home / "cases" / "my_corner.yaml").write_text(USER_CASE, encoding="utf-8")
    return Installed(venv, home)


def test_the_package_and_its_data_come_from_the_venv(installed):
    code = (
        "import json, sys, harness, harness.paths as p\n"
        "print(json.dumps({'file': harness.__file__, 'packaged': p.is_packaged(), 'mjcf': str(p.data_path('mjcf')),"
        " 'path': sys.path}))\n"
    )
    info = json.loads(installed.run(str(installed.bin / "python"), "-c", code).stdout)
    assert Path(info["file"]).is_relative_to(installed.venv)
    assert info["packaged"] is True
    assert Path(info["mjcf"]).is_relative_to(installed.venv) and (Path(info["mjcf"]) / "kobuki.xml").is_file()
    assert not any(entry and Path(entry).resolve() == ROOT for entry in info["path"])


def test_suite_runs_the_shipped_library(installed):
    out = installed.tfl("suite", "--fidelity", "kinematic").stdout
    assert "paper_fig7_kobuki_obtuse" in out and " 0 failed" in out


def test_run_and_compare_a_users_case_at_mujoco(installed):
    installed.tfl("run", "cases/my_corner.yaml", "--fidelity", "mujoco", "--json", "run.json", "--trajectory", "run.csv")
    (run,) = json.loads((installed.home / "run.json").read_text())
    assert run["fidelity"] == "mujoco" and run["passed"] and run["goal_reached"]
    assert (installed.home / "run.csv").read_text().splitlines()[0].startswith("fidelity,controller,phase,t,x,y,theta")
    # mujoco-field, which the case does not list, reverses at this corner (its commands act 0.2 s
    # late): compare judges it by the case's expectation, reports the finding and exits 1
    out = installed.tfl("compare", "cases/my_corner.yaml", expect=1).stdout
    assert "mujoco-field changes the outcome" in out


def test_fmu_build_ssp_and_the_fmu_in_the_loop(installed):
    built = installed.tfl("fmu", "build").stdout.split()
    cache = installed.home / "cache" / "tfl-harness"
    assert [Path(p).relative_to(cache).parts[1:] for p in built] == [
        ("fmu", f"fmi{version}", f"{model}.fmu")
        for model in ("TFLController", "Kobuki", "PurePursuit", "RegulatedPurePursuit")
        for version in (2, 3)
    ]
    installed.tfl("run", "cases/my_corner.yaml", "--fidelity", "kinematic", "--controller", "fmu2")
    out = installed.tfl("fmu", "ssp", "cases/my_corner.yaml", "--out", "loop.ssp", "--run").stdout
    assert (installed.home / "loop.ssp").is_file()
    assert "goal reached: True; directions: forward, forward" in out


def test_video(installed):
    from harness.output.video import gl_unavailable_reason

    reason = gl_unavailable_reason()
    if reason:
        pytest.skip(reason)
    installed.tfl("run", "cases/my_corner.yaml", "--fidelity", "mujoco", "--video", "corner.gif")
    assert (installed.home / "corner.gif").read_bytes()[:3] == b"GIF"


def test_pytest_on_a_users_folder_of_cases_with_junit_properties(installed):
    (installed.home / "pytest.ini").write_text("[pytest]\ntfl_harness_cases = cases\n", encoding="utf-8")
    installed.run(str(installed.bin / "python"), "-m", "pytest", "-p", "no:cacheprovider", "--junitxml=report.xml", "-q")
    cases = {tc.get("name"): tc for tc in ET.parse(installed.home / "report.xml").getroot().iter("testcase")}
    assert sorted(cases) == [
        "my_corner[kinematic-fmu2]",
        "my_corner[kinematic-fmu3]",
        "my_corner[kinematic]",
        "my_corner[mujoco]",
    ]
    props = {p.get("name"): p.get("value") for p in cases["my_corner[mujoco]"].iter("property")}
    assert props["passed"] == "True" and float(props["max_deviation.margin"]) > 0


@pytest.mark.skipif(not os.environ.get("TFL_HARNESS_FRESH_WHEEL"), reason="set TFL_HARNESS_FRESH_WHEEL=1 (a minute of installs)")
def test_fresh_venv_installs_the_wheel_with_its_dependencies(wheel, tmp_path):
    venv = tmp_path / "fresh"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    proc = subprocess.run([str(venv / "bin" / "pip"), "install", "--quiet", str(wheel)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run(
        [str(venv / "bin" / "tfl-harness"), "suite", "--fidelity", "kinematic"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
