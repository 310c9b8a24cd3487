"""Foreign-built contract FMUs: a line-of-sight follower (`tests/data/foreign/los_law.py`, written
without the harness) built by pythonfmu (FMI 2.0) and pythonfmu3 (FMI 3.0) into a temporary
folder, checked with `fmu check-controller`, and run through `controller: {fmu: ...}` on every
shipped case at kinematic, where it gives the verdicts (and the trajectory, bit for bit) of its
Python twin, the same law as a contract class. The shipped pure pursuit FMUs give the verdicts of
their Python twin on the whole library too.

Skipped, saying so, where pythonfmu or pythonfmu3 is not installed (`pip install -e .[test]`
installs both). 20 s in one process for the whole file (33-39 s on a loaded 2-core machine);
every FMU instance is a fresh one per run (pythonfmu 0.7.0 and pythonfmu3 0.3.4 instantiate, free
and instantiate again in one process without trouble here: 61 runs each, the FMI 2.0 and the
FMI 3.0 one in the same process, their slave modules named apart).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from harness.cases.loader import SHIPPED_CASES, ContractSpec, case_files, load_case
from harness.cli.main import main
from harness.sim.runner import run_case

FOREIGN = Path(__file__).resolve().parent / "data" / "foreign"
#: FMI version -> (the PyPI package that builds it, its slave's script, the FMU it writes).
BUILDERS = {2: ("pythonfmu", "los_fmi2.py", "LosFollower2.fmu"), 3: ("pythonfmu3", "los_fmi3.py", "LosFollower3.fmu")}
#: The twin's module: a copy of the law under another name, so that the FMU runs its own bundled copy.
TWIN = "los_twin:LosFollower"
LIBRARY = [load_case(f) for f in case_files(SHIPPED_CASES)]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """FMI version -> the foreign FMU built into a temporary folder (skipped where its builder is missing)."""
    out = tmp_path_factory.mktemp("foreign")
    twin = out / "twin"
    twin.mkdir()
    shutil.copy(FOREIGN / "los_law.py", twin / "los_twin.py")
    sys.path.insert(0, str(twin))
    fmus = {}
    for version, (tool, script, name) in BUILDERS.items():
        if importlib.util.find_spec(tool) is None:
            continue
        # the command line a user runs: `pythonfmu build -f SCRIPT PROJECT_FILES -d DEST`
        subprocess.run(
            [sys.executable, "-m", tool, "build", "-f", str(FOREIGN / script), str(FOREIGN / "los_law.py"), "-d", str(out)],
            check=True,
            capture_output=True,
            timeout=120,
            cwd=out,
        )
        fmus[version] = out / name
    yield fmus
    sys.path.remove(str(twin))


def foreign(built, version: int) -> Path:
    tool = BUILDERS[version][0]
    if version not in built:
        pytest.skip(f"{tool} is not installed (pip install {tool}): the FMI {version}.0 foreign FMU cannot be built")
    return built[version]


def verdicts(result) -> list[tuple[str, bool]]:
    return [(c.name, c.passed) for c in result.criteria]


@pytest.mark.parametrize("version", [2, 3])
def test_the_foreign_fmu_is_foreign_and_meets_the_contract(built, version, capsys):
    fmu = foreign(built, version)
    md = read_model_description(str(fmu))
    assert md.generationTool.startswith("PythonFMU") and md.fmiVersion.startswith(str(version))
    assert main(["fmu", "check-controller", str(fmu)]) == 0
    table = capsys.readouterr().out
    for name in ("x", "y", "theta", "v", "omega", "active_segment", "reason", "n_waypoints", "wp_x", "speed"):
        assert re.search(rf"│ {name}\s+│.*│ yes\s+│", table), name


@pytest.mark.parametrize("version", [2, 3])
def test_the_foreign_fmu_gives_its_python_twins_verdicts_on_the_whole_library(built, version):
    """Every shipped case at kinematic, its controller replaced by the FMU (`controller: {fmu:
    ...}`, a fresh instance per run) and by the twin (`controller: {python: ...}`), with the same
    params: the same criteria verdicts, and the same trajectory to the bit."""
    fmu = foreign(built, version)
    params = {"lookahead": 0.4, "gain": 2.5}  # set by name on both, as a case's params are
    outcomes = []
    for case in LIBRARY:
        theirs = run_case(dataclasses.replace(case, contract=ContractSpec("fmu", str(fmu), params)), "kinematic")
        mine = run_case(dataclasses.replace(case, contract=ContractSpec("python", TWIN, params)), "kinematic")
        assert theirs.controller == fmu.name and mine.controller == TWIN
        assert verdicts(theirs) == verdicts(mine), case.name
        np.testing.assert_array_equal(theirs.trajectory.x, mine.trajectory.x, err_msg=case.name)
        np.testing.assert_array_equal(theirs.trajectory.reported_segment, mine.trajectory.reported_segment, err_msg=case.name)
        outcomes.append(mine.passed)
    # the library tells them apart: TFL's findings hold for some of the law's runs and not for others
    assert any(outcomes) and not all(outcomes)


@pytest.mark.parametrize("fmu", ["pure_pursuit-fmu2", "pure_pursuit-fmu3"])
def test_the_shipped_pure_pursuit_fmu_gives_its_python_twins_verdicts_on_the_whole_library(fmu):
    outcomes = []
    for case in LIBRARY:
        theirs, mine = run_case(case, "kinematic", fmu), run_case(case, "kinematic", "pure_pursuit")
        assert verdicts(theirs) == verdicts(mine), case.name
        np.testing.assert_array_equal(theirs.trajectory.x, mine.trajectory.x, err_msg=case.name)
        outcomes.append(mine.passed)
    assert any(outcomes) and not all(outcomes)


@pytest.mark.parametrize("version", [2, 3])
def test_a_case_file_names_the_foreign_fmu(built, version, tmp_path, capsys):
    """`controller: {fmu: ..., params: ...}` in a case file, relative to it, through `tfl-harness run`."""
    fmu = foreign(built, version)
    shutil.copy(fmu, tmp_path / fmu.name)
    (tmp_path / "los.yaml").write_text(
        f"""name: los_turn_060
description: a 60 deg corner followed by the pythonfmu-built line-of-sight FMU
path: [[0.0, 0.0], [1.5, 0.0], [2.25, 1.299038]]
initial_state: {{x: 0.0, y: 0.0, heading: 0.0}}
controller: {{fmu: {fmu.name}, params: {{lookahead: 0.3, gain: 2.0}}, speed: 0.2, switch_radius: 0.05}}
duration: 30
fidelity: [kinematic]
expect: {{goal_reached: true, directions: [forward, forward]}}
"""
    )
    assert main(["run", str(tmp_path / "los.yaml")]) == 0
    assert f"controller {fmu.name}: PASS" in " ".join(capsys.readouterr().out.split())
