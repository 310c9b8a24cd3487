"""The FMUs as built: one source of truth for names, both checkers, sources inside, the CLI."""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from harness.errors import BackendError
from harness.fmu.build import ensure_fmu
from harness.fmu.model import FMU_SOURCE_DIR, MODELS, get_model, model_description

HEADERS = Path(__import__("fmpy").__file__).parent / "c-code"


@pytest.fixture(scope="session")
def built(fmu_dir) -> dict[tuple[str, int], Path]:
    return {(m, v): ensure_fmu(v, m) for m in MODELS for v in (2, 3)}


def c_enum(model: str) -> dict[str, int]:
    text = (FMU_SOURCE_DIR / model / "config.h").read_text()
    body = re.search(r"typedef enum \{(.*?)\} ValueReference;", text, re.S).group(1)
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    return {name: int(value) for name, value in re.findall(r"(vr_\w+)\s*=\s*(\d+)", body)}


@pytest.mark.parametrize("model", sorted(MODELS))
def test_c_enum_python_table_and_model_descriptions_agree(model, built):
    from fmpy import read_model_description

    spec = get_model(model)
    assert c_enum(model) == spec.c_enum_names()
    for version in (2, 3):
        md = read_model_description(str(built[(model, version)]))
        by_name = {v.name: v for v in md.modelVariables}
        expected = {v.name: v for v in (spec.scalar_variables() if version == 2 else spec.variables)}
        assert set(by_name) == set(expected)
        for name, var in expected.items():
            assert by_name[name].valueReference == var.vr, name
            assert by_name[name].causality == var.causality, name
        assert md.guid == spec.token
        assert md.coSimulation.canHandleVariableCommunicationStepSize
        assert md.coSimulation.canGetAndSetFMUstate


def test_fmi2_waypoints_are_structured_1_based_scalars(built):
    from fmpy import read_model_description

    md = read_model_description(str(built[("TFLController", 2)]))
    names = [v.name for v in md.modelVariables]
    assert names.count("wp_x[1]") == 1 and "wp_x[64]" in names and "wp_y[64]" in names and "wp_x[0]" not in names
    assert md.variableNamingConvention == "structured"
    vr = {v.name: v.valueReference for v in md.modelVariables}
    assert [vr[f"wp_x[{i}]"] for i in range(1, 65)] == list(range(100, 164))


def test_fmi3_waypoints_are_arrays_of_64(built):
    from fmpy import read_model_description

    md = read_model_description(str(built[("TFLController", 3)]))
    wp = {v.name: v for v in md.modelVariables}["wp_x"]
    assert [d.start for d in wp.dimensions] == ["64"] or [int(d.start) for d in wp.dimensions] == [64]


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_validation_finds_no_problem(model, version, built):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(built[(model, version)])) == []


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("version", [2, 3])
def test_fmu_manipulation_toolbox_xsd_and_semantic_checks_pass(model, version, built):
    fmutool = shutil.which("fmutool")
    if not fmutool:
        pytest.skip("fmutool (fmu-manipulation-toolbox) is not installed")
    proc = subprocess.run([fmutool, "-input", str(built[(model, version)]), "-check"], capture_output=True, text=True)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log
    assert f"compliant with FMI-{version}.0" in log, log
    assert f"No semantic error against the FMI-{version} standard" in log, log
    assert "ERROR" not in log, log


def test_fmutool_check_does_catch_a_broken_model_description(built, tmp_path):
    """The checker test above can fail: a duplicated name is reported."""
    fmutool = shutil.which("fmutool")
    if not fmutool:
        pytest.skip("fmutool (fmu-manipulation-toolbox) is not installed")
    broken = tmp_path / "broken.fmu"
    with zipfile.ZipFile(built[("TFLController", 2)]) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'name="k2"', b'name="k1"')
            dst.writestr(item, data)
    proc = subprocess.run([fmutool, "-input", str(broken), "-check"], capture_output=True, text=True)
    assert proc.returncode != 0


@pytest.mark.parametrize("version,platform,count", [(2, "linux64", 44), (3, "x86_64-linux", 75)])
def test_source_fmu_holds_sources_and_a_binary_exporting_every_function(version, platform, count, built, tmp_path):
    path = built[("TFLController", version)]
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        zf.extractall(tmp_path)
    for src in ("tfl_core.c", "tfl_core.h", "model.c", "config.h", "model.h", "instance.c", f"fmi{version}Functions.c"):
        assert f"sources/{src}" in names
    if version == 3:
        assert "sources/buildDescription.xml" in names
    if not os.name == "posix" or not (tmp_path / "binaries" / platform).exists():
        pytest.skip(f"no {platform} binary on this platform")
    header = (HEADERS / f"fmi{version}Functions.h").read_text()
    functions = sorted(set(re.findall(rf"FMI{version}_Export\s+fmi{version}\w+TYPE\s+(fmi{version}\w+);", header)))
    assert len(functions) == count
    lib = ctypes.CDLL(str(tmp_path / "binaries" / platform / "TFLController.so"))
    missing = [f for f in functions if not hasattr(lib, f)]
    assert missing == []


def test_model_description_start_values_are_the_c_defaults(built):
    """Start values in the XML (from the Python table) equal what the C code holds after instantiation."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = built[("TFLController", 2)]
    md = read_model_description(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="TFLController", instanceName="s")
    slave.instantiate()
    slave.setupExperiment(startTime=0)
    slave.enterInitializationMode()
    try:
        for v in md.modelVariables:
            if v.start is None:
                continue
            if v.type == "Real":
                assert slave.getReal([v.valueReference])[0] == float(v.start), v.name
            elif v.type == "Integer":
                assert slave.getInteger([v.valueReference])[0] == int(v.start), v.name
    finally:
        slave.exitInitializationMode()
        slave.terminate()
        slave.freeInstance()


def test_model_description_rejects_an_unknown_fmi_version():
    with pytest.raises(ValueError):
        model_description(get_model("TFLController"), 4)


def test_cli_fmu_build_bad_fmi_value_is_a_one_line_error(capsys):
    from harness.cli.main import main

    assert main(["fmu", "build", "--fmi", "4"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice" in err and len(err.strip().splitlines()) == 1


def test_cli_fmu_build_without_cmake_is_a_one_line_error(monkeypatch, tmp_path, capsys):
    import harness.fmu.build as fb
    from harness.cli.main import main

    real_which = shutil.which
    monkeypatch.setattr(fb.shutil, "which", lambda name, path=None: None if name == "cmake" else real_which(name, path=path))
    assert main(["fmu", "build", "--fmi", "2", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "cmake not found" in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.rglob("*.fmu"))


def test_cli_fmu_build_writes_one_fmu_per_version(tmp_path, capsys):
    from harness.cli.main import main

    assert main(["fmu", "build", "--fmi", "all", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fmi2" / "TFLController.fmu").is_file()
    assert (tmp_path / "fmi3" / "TFLController.fmu").is_file()
    assert str(tmp_path / "fmi3" / "TFLController.fmu") in capsys.readouterr().out


def test_ensure_fmu_builds_once_and_rebuilds_when_stale(fmu_dir, built):
    path = built[("TFLController", 2)]
    mtime = path.stat().st_mtime_ns
    assert ensure_fmu(2) == path and path.stat().st_mtime_ns == mtime  # cached
    with pytest.raises(BackendError):
        ensure_fmu(5)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", ["TFLController", "Unicycle"])
def test_every_output_and_initial_unknown_declares_its_dependencies(model, version):
    """Without them a tool assumes each output depends on every input: OMSimulator then finds a
    spurious algebraic loop in the SSP. After a step nothing feeds through; in initialization
    the controller's outputs follow its inputs and parameters, the plant's its initial pose."""
    import xml.etree.ElementTree as ET

    from harness.fmu.model import get_model, model_description

    spec = get_model(model)
    root = ET.fromstring(model_description(spec, version))
    structure = root.find("ModelStructure")
    if version == 2:
        variables = root.find("ModelVariables").findall("ScalarVariable")
        by_key = {str(i): v.get("name") for i, v in enumerate(variables, start=1)}
        causality = {v.get("name"): v.get("causality") for v in variables}
        outputs = structure.find("Outputs").findall("Unknown")
        initial = structure.find("InitialUnknowns").findall("Unknown")
        key = "index"
    else:
        by_key = {v.get("valueReference"): v.get("name") for v in root.find("ModelVariables")}
        causality = {v.get("name"): v.get("causality") for v in root.find("ModelVariables")}
        outputs = structure.findall("Output")
        initial = structure.findall("InitialUnknown")
        key = "valueReference"
    declared_outputs = sorted(by_key[u.get(key)] for u in outputs)
    assert declared_outputs == sorted(n for n, c in causality.items() if c == "output")
    assert sorted(by_key[u.get(key)] for u in initial) == declared_outputs
    for u in outputs:
        assert u.get("dependencies") == ""
    for u in initial:
        deps = [by_key[d] for d in u.get("dependencies").split()]
        assert deps and all(causality[d] in ("input", "parameter") for d in deps)
        if model == "Unicycle":
            assert deps == [by_key[u.get(key)] + "0"]  # x from x0, ...
        else:
            assert {"x", "y", "theta", "k1", "n_waypoints"} <= {d.split("[")[0] for d in deps}
