"""The walk of one controller parameter (docs/architecture.md): a new parameter added to the files
that page names, in a copy of the package and the FMU sources, and nowhere else, reaches every
place a parameter goes.

In a copy of `harness/` and `fmu/` under tmp_path, `brake_gain` is added to TflParams in
tfl_core.h, to the FMU's variable table, to ControllerParams and to the case schema; a child
Python on that copy then shows: the ctypes TflParams has the field at the compiler's offset, the
Python side agrees with the header, a case file's `controller.brake_gain` reaches the case, the
TflParams and the FMU's parameters, and both FMUs (their generated sources compiled with cc)
list it in their model description, start with the table's value, and set and read it back.
The files edited are the files the architecture page lists, and no others.

The default run takes about 5 s. TFL_WALK_FULL=1 adds the user's whole path on the copy
(`tfl-harness fmu build` through CMake, then `tfl-harness run` of the case on the Python, FMU 2,
FMU 3 controllers and the batch engine): about 10 s more on the 2-core machine.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ARCHITECTURE = ROOT / "docs" / "architecture.md"
FULL = os.environ.get("TFL_WALK_FULL") == "1"

#: The new parameter: its C field, its FMU variable (a value reference no other variable has), its
#: Python field and its YAML key, with one default.
TEXT_EDITS = {
    "fmu/src/tfl_core.h": [
        (
            "    double rotate_until_deg;   /* (0, 90) and <= rotate_above_deg: the turn ends below it */\n",
            "    double rotate_until_deg;   /* (0, 90) and <= rotate_above_deg: the turn ends below it */\n"
            "    double brake_gain;         /* >= 0, 1/s */\n",
        )
    ],
    "harness/fmu/model.py": [
        (
            '            Variable(\n                "wp_x",\n',
            '            Variable("brake_gain", 31, "Real", description="braking gain", start=0.25, unit="1/s", min=0.0, **P),\n'
            '            Variable(\n                "wp_x",\n',
        )
    ],
    "harness/core/controller.py": [
        ("    rotate_until_deg: float = 22.5\n", "    rotate_until_deg: float = 22.5\n    brake_gain: float = 0.25\n")
    ],
}
SCHEMA = "harness/cases/schema/case.schema.json"
EDITED = {*TEXT_EDITS, SCHEMA}

CASE = """\
name: walk
description: a straight line and a left turn of 56 deg, with the new parameter set
path: [[0, 0], [2, 0], [3, 1.5]]
initial_state: {x: 0, y: 0.1, heading: 0}
controller: {k1: 2, k2: 2.84, speed: 0.5, switch_radius: 0.2, brake_gain: 0.75}
duration: 12
fidelity: [kinematic]
expect: {goal_reached: true}
"""

CHILD = textwrap.dedent(
    r"""
    import ctypes, json, subprocess, sys
    from pathlib import Path

    import fmpy
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    import harness
    from harness.cases.loader import load_case
    from harness.fmu import core_structs
    from harness.fmu.build import C_FLAGS, stage_sources
    from harness.fmu.model import MODELS, controller_parameters
    from harness.sim import batch, engine, runner

    here = Path(sys.argv[1])
    out = {"harness": harness.__file__, "problems": core_structs.disagreements()}
    tfl = core_structs.TflParams
    out["fields"] = [name for name, _ in tfl._fields_]
    # the ctypes layout against the compiler's, for the edited header
    probe = here / "probe.c"
    probe.write_text(
        '#include <stddef.h>\n#include <stdio.h>\n#include "tfl_core.h"\nint main(void) {\n'
        '    printf("%zu %zu\\n", sizeof(TflParams), offsetof(TflParams, brake_gain));\n    return 0;\n}\n'
    )
    src = here / "fmu" / "src"
    subprocess.run(["cc", *C_FLAGS.split(), "-std=c99", f"-I{src}", str(probe), "-o", str(here / "probe")], check=True)
    out["c_layout"] = subprocess.run([str(here / "probe")], capture_output=True, text=True, check=True).stdout.split()
    out["ctypes_layout"] = [str(ctypes.sizeof(tfl)), str(tfl.brake_gain.offset)]

    case = load_case(here / "walk.yaml")
    out["case"] = case.controller.brake_gain
    out["tfl_params"] = core_structs.tfl_params(case.controller).brake_gain
    out["fmu_parameters"] = [controller_parameters(case, v).get("brake_gain") for v in (2, 3)]
    # the batch engine takes it (a TflParams field), compiled against the edited header, and its
    # array holds it; its run is the scalar run
    out["batch_engine"] = engine.engine_for(case)
    out["batch_array"] = float(core_structs.tfl_params_array([case.controller])["brake_gain"][0])
    out["batch_library"] = str(batch.library_path())
    [ran] = batch.run_batch([case])
    scalar = runner.run_case(case, "kinematic", "python")
    out["batch_equals_scalar"] = (ran.passed, ran.final_pose) == (scalar.passed, scalar.final_pose)

    model = MODELS["TFLController"]
    headers = Path(fmpy.__file__).parent / "c-code"
    for version in (2, 3):
        unzip = here / f"fmi{version}"
        stage_sources(model, version, unzip)
        sources = unzip / "sources"
        binary = unzip / "binaries" / "x86_64-linux" if version == 3 else unzip / "binaries" / "linux64"
        binary.mkdir(parents=True)
        cmd = ["cc", *C_FLAGS.split(), "-std=c99", "-fPIC", "-shared", f"-I{sources}", f"-I{headers}", "-Wall", "-Werror"]
        cmd += [str(sources / s) for s in model.sources(version)] + ["-lm", "-o", str(binary / "TFLController.so")]
        subprocess.run(cmd, check=True)
        md = read_model_description(str(unzip))
        var = next(v for v in md.modelVariables if v.name == "brake_gain")
        kwargs = dict(unzipDirectory=str(unzip), modelIdentifier="TFLController", instanceName="walk")
        if version == 2:
            slave = FMU2Slave(guid=md.guid, **kwargs)
            get, put = slave.getReal, slave.setReal
        else:
            slave = FMU3Slave(guid=md.guid, **kwargs)
            get, put = slave.getFloat64, slave.setFloat64
        slave.instantiate()
        if version == 2:
            slave.setupExperiment(startTime=0)
        slave.enterInitializationMode()
        start = get([var.valueReference])[0]
        put([var.valueReference], [0.75])
        slave.exitInitializationMode()
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
        out[f"fmi{version}"] = {
            "vr": var.valueReference,
            "causality": var.causality,
            "start_xml": var.start,
            "start_c": start,
            "read_back": get([var.valueReference])[0],
        }
        slave.terminate()
        slave.freeInstance()
    print(json.dumps(out))
    """
)


def walk_section() -> str:
    text = ARCHITECTURE.read_text(encoding="utf-8")
    return text.split("## The walk of one controller parameter", 1)[1].split("\n## ", 1)[0]


def files_the_walk_names() -> set[str]:
    """The repository files in the first column of the walk's table."""
    cells = [line.split("|")[1] for line in walk_section().splitlines() if line.startswith("| `")]
    return {name for cell in cells for name in re.findall(r"`([^`]+)`", cell) if "/" in name}


def edited_copy(tmp_path: Path) -> Path:
    for folder in ("harness", "fmu"):
        shutil.copytree(ROOT / folder, tmp_path / folder, ignore=shutil.ignore_patterns("__pycache__", "_data"))
    for name, edits in TEXT_EDITS.items():
        path = tmp_path / name
        text = path.read_text(encoding="utf-8")
        for old, new in edits:
            assert text.count(old) == 1, (name, old)
            text = text.replace(old, new)
        path.write_text(text, encoding="utf-8")
    schema = json.loads((tmp_path / SCHEMA).read_text(encoding="utf-8"))
    keys = schema["properties"]["controller"]["properties"]
    keys["brake_gain"] = {"type": "number", "minimum": 0, "default": 0.25, "description": "1/s: braking gain"}
    (tmp_path / SCHEMA).write_text(json.dumps(schema, indent=2), encoding="utf-8")
    (tmp_path / "walk.yaml").write_text(CASE, encoding="utf-8")
    return tmp_path


def child_env(root: Path) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(root), TFL_HARNESS_FMU_DIR=str(root / "built"))
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    return env


def test_the_walk_edits_exactly_the_files_the_architecture_page_names():
    assert files_the_walk_names() == EDITED
    for name in EDITED:
        assert (ROOT / name).is_file(), name


def test_a_parameter_added_to_the_header_table_controller_params_and_schema_reaches_everything(tmp_path):
    root = edited_copy(tmp_path)
    proc = subprocess.run([sys.executable, "-c", CHILD, str(root)], cwd=root, env=child_env(root), capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.splitlines()[-1])
    assert out["harness"].startswith(str(root))  # the copy ran, not this checkout
    assert out["problems"] == []
    assert out["fields"][-1] == "brake_gain"
    assert out["c_layout"] == out["ctypes_layout"]
    assert out["case"] == out["tfl_params"] == 0.75
    assert out["fmu_parameters"] == [0.75, 0.75]
    assert out["batch_engine"] == "batch" and out["batch_array"] == 0.75
    assert out["batch_library"].startswith(str(root)) and out["batch_equals_scalar"]
    for version in (2, 3):
        fmu = out[f"fmi{version}"]
        assert (fmu["vr"], fmu["causality"]) == (31, "parameter")
        assert float(fmu["start_xml"]) == fmu["start_c"] == 0.25  # the table's start, in the XML and in C
        assert fmu["read_back"] == 0.75


def test_the_same_parameter_without_controller_params_is_caught(tmp_path):
    """Leave out the Python dataclass's field: the copy's own check names it."""
    root = edited_copy(tmp_path)
    controller = root / "harness/core/controller.py"
    controller.write_text(controller.read_text(encoding="utf-8").replace("    brake_gain: float = 0.25\n", ""), encoding="utf-8")
    code = "from harness.fmu import core_structs; print(core_structs.disagreements())"
    proc = subprocess.run([sys.executable, "-c", code], cwd=root, env=child_env(root), capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "TflParams.brake_gain: no field of ControllerParams" in proc.stdout


def test_the_same_parameter_without_its_table_variable_is_refused_at_staging(tmp_path):
    root = edited_copy(tmp_path)
    model = root / "harness/fmu/model.py"
    text = model.read_text(encoding="utf-8")
    model.write_text(re.sub(r'            Variable\("brake_gain".*\n', "", text), encoding="utf-8")
    code = "from harness.fmu.build import build_fmu; build_fmu(2, 'out')"
    proc = subprocess.run([sys.executable, "-c", code], cwd=root, env=child_env(root), capture_output=True, text=True)
    assert proc.returncode != 0
    assert "TflParams.brake_gain: no parameter brake_gain in TFLController's variable table" in proc.stderr


@pytest.mark.skipif(not FULL, reason="the whole user path on the copy (about 10 s): set TFL_WALK_FULL=1")
def test_the_user_builds_and_runs_the_new_parameter_on_every_controller(tmp_path):
    root = edited_copy(tmp_path)
    env = child_env(root)
    cli = [sys.executable, "-m", "harness.cli.main"]
    built = subprocess.run(
        [*cli, "fmu", "build", "--out", str(root / "built")], cwd=root, env=env, capture_output=True, text=True
    )
    assert built.returncode == 0, built.stderr[-3000:]
    results = {}
    for controller in ("python", "fmu2", "fmu3"):
        out = root / f"{controller}.json"
        run = [*cli, "run", "walk.yaml", "--controller", controller, "--json", str(out)]
        proc = subprocess.run(run, cwd=root, env=env, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        results[controller] = json.loads(out.read_text(encoding="utf-8"))
    for version in (2, 3):
        with zipfile.ZipFile(root / "built" / f"fmi{version}" / "TFLController.fmu") as fmu:
            assert 'name="brake_gain" valueReference="31"' in fmu.read("modelDescription.xml").decode()
            assert "p->brake_gain = 0.25;" in fmu.read("sources/parameters.h").decode()
    [python], [fmu2], [fmu3] = results.values()
    assert python["passed"] and fmu2["passed"] and fmu3["passed"]
    for other in (fmu2, fmu3):  # the FMUs took the new parameter and run the case as the Python core does
        assert other["final_pose"] == pytest.approx(python["final_pose"], abs=1e-9)
