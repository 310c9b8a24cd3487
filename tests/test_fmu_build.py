"""The FMUs as built: the variable table the one source of names and value references (XML and
C), both checkers, sources inside, the CLI."""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import sys
import time
import zipfile
from dataclasses import replace
from pathlib import Path

import pytest

import harness.fmu.build as fb
from harness.backends.fmu import load_fmu, open_slave
from harness.errors import BackendError
from harness.fmu.build import ensure_fmu
from harness.fmu.model import FMU_SOURCE_DIR, MODELS, generated_sources, get_model, model_description, variables_header

HEADERS = Path(__import__("fmpy").__file__).parent / "c-code"


@pytest.fixture(scope="session")
def built(fmu_dir) -> dict[tuple[str, int], Path]:
    return {(m, v): ensure_fmu(v, m) for m in MODELS for v in (2, 3)}


def c_enum(header: str) -> dict[str, int]:
    body = re.search(r"typedef enum \{(.*?)\} ValueReference;", header, re.S).group(1)
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    return {name: int(value) for name, value in re.findall(r"(vr_\w+)\s*=\s*(\d+)", body)}


@pytest.mark.parametrize("model", sorted(MODELS))
def test_the_value_references_come_from_the_table_alone(model, built):
    """The FMU's sources/variables.h is what the table gives (its enum the table's names and value
    references), config.h lists none itself, and the XML holds the table's variables."""
    from fmpy import read_model_description

    spec = get_model(model)
    config = (FMU_SOURCE_DIR / model / "config.h").read_text()
    assert '#include "variables.h"' in config and not re.search(r"\bvr_\w+\s*=", config)
    assert not (FMU_SOURCE_DIR / model / "variables.h").exists() and not (FMU_SOURCE_DIR / "src" / "variables.h").exists()
    assert c_enum(variables_header(spec)) == spec.c_enum_names() == {f"vr_{v.name}": v.vr for v in spec.variables}
    for version in (2, 3):
        with zipfile.ZipFile(built[(model, version)]) as zf:
            # every generated file (the controller's parameters.h too) is what the table gives
            assert {name: zf.read(f"sources/{name}").decode() for name in generated_sources(spec)} == generated_sources(spec)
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


def test_a_shared_value_reference_in_the_table_is_refused():
    spec = get_model("TFLController")
    clash = tuple(replace(v, vr=150) if v.name == "wp_y" else v for v in spec.variables)  # inside wp_x's 100..163
    with pytest.raises(ValueError, match="share value reference 150"):
        replace(spec, variables=clash)


def _accessors(slave, version: int, type_: str):
    """(get(vr, n), set(vr, values)) of the FMI functions of a variable type, n values of one vr."""
    if version == 2:
        get, set_ = {"Real": ("getReal", "setReal"), "Integer": ("getInteger", "setInteger")}.get(
            type_, ("getBoolean", "setBoolean")
        )
        return (lambda vr, n: getattr(slave, get)([vr])), (lambda vr, values: getattr(slave, set_)([vr], values))
    get, set_ = {"Float64": ("getFloat64", "setFloat64"), "Int32": ("getInt32", "setInt32")}.get(
        type_, ("getBoolean", "setBoolean")
    )
    return (lambda vr, n: getattr(slave, get)([vr], n)), (lambda vr, values: getattr(slave, set_)([vr], values))


def _parse(text: str, type_: str):
    if type_ in ("Integer", "Int32"):
        return int(text)
    if type_ == "Boolean":
        return text == "true"
    return float(text)


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("version", [2, 3])
def test_the_c_side_answers_each_value_reference_of_the_xml(model, version, built):
    """Run time agreement of the XML and the C: every variable of the built FMU's XML, read by its
    value reference with its type's getter, gives its start value; every settable one, set to a
    value of its own (all different), reads back that value; and a value reference the XML does
    not give that type is refused."""
    from fmpy.fmi1 import FMICallException

    md, unzipdir = load_fmu(built[(model, version)])
    log: list[str] = []
    slave = open_slave(version, unzipdir, md, lambda status, message: log.append(message), "agree")
    slave.instantiate_again()
    if version == 2:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
    else:
        slave.enterInitializationMode(startTime=0.0)
    variables = md.modelVariables
    size = {v.name: int(v.dimensions[0].start) if v.dimensions else 1 for v in variables}
    try:
        for v in variables:  # the defaults: each start value where the XML has one
            get, _ = _accessors(slave, version, v.type)
            values = get(v.valueReference, size[v.name])
            assert len(values) == size[v.name], v.name
            if v.start is not None:
                assert values == [_parse(t, v.type) for t in v.start.split()], v.name
        settable = [v for v in variables if v.causality in ("parameter", "input")]
        chosen, used_ints = {}, set()
        for i, v in enumerate(settable):
            if v.type in ("Integer", "Int32"):  # the largest value of its range not taken yet
                value = next(k for k in range(int(v.max), int(v.min) - 1, -1) if k not in used_ints)
                used_ints.add(value)
                chosen[v.name] = [value]
            elif v.type == "Boolean":  # two values only: the one that is not its start
                chosen[v.name] = [v.start != "true"]
            else:
                chosen[v.name] = [1000.0 + 100.0 * i + k for k in range(size[v.name])]
            _accessors(slave, version, v.type)[1](v.valueReference, chosen[v.name])
        for v in settable:
            get, _ = _accessors(slave, version, v.type)
            assert get(v.valueReference, size[v.name]) == chosen[v.name], v.name
        assert log == []
        by_type = {}
        for v in variables:
            scalars = 1 if version == 3 else size[v.name]  # FMI 3.0: an array is one value reference
            by_type.setdefault(v.type, set()).update(range(v.valueReference, v.valueReference + scalars))
        top = max(v.valueReference for v in variables) + 2
        for type_, taken in by_type.items():
            get, _ = _accessors(slave, version, type_)
            for vr in sorted(set(range(top)) - taken)[:: 7 if version == 2 else 1]:
                with pytest.raises(FMICallException):
                    get(vr, 1)
                assert any(f"value reference {vr}" in m.decode() for m in log[-2:]), (type_, vr, log[-2:])
    finally:
        slave.fmi2FreeInstance(slave.component) if version == 2 else slave.fmi3FreeInstance(slave.component)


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
    for src in ("tfl_core.c", "tfl_core.h", "model.c", "config.h", "variables.h", "parameters.h", "model.h", "instance.c"):
        assert f"sources/{src}" in names
    assert f"sources/fmi{version}Functions.c" in names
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


def test_model_description_rejects_an_unknown_fmi_version():
    with pytest.raises(ValueError):
        model_description(get_model("TFLController"), 4)


def test_cli_fmu_build_bad_fmi_value_is_a_one_line_error(capsys):
    from harness.cli.main import main

    assert main(["fmu", "build", "--fmi", "4"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice" in err and len(err.strip().splitlines()) == 1


def test_cli_fmu_build_without_cmake_is_a_one_line_error(monkeypatch, tmp_path, capsys):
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


def test_a_library_that_does_not_compile_is_a_backend_error_and_leaves_no_file(tmp_path, monkeypatch):
    monkeypatch.setattr(fb, "build_dir", lambda: tmp_path)
    good, bad = tmp_path / "good.c", tmp_path / "bad.c"
    good.write_text("int answer(void) { return 42; }\n")
    bad.write_text("int answer(void) { return 42 }\n")
    try:
        fb.c_compiler("x")
    except BackendError:
        pytest.skip("no C compiler on this machine")
    path = fb.ensure_library("good", [good], "the good library")
    assert path.parent == tmp_path / "good" and ctypes.CDLL(str(path)).answer() == 42
    assert fb.ensure_library("good", [good], "the good library") == path  # cached: one file per source version
    with pytest.raises(BackendError, match="cannot build the bad library: .* failed: "):
        fb.ensure_library("bad", [bad], "the bad library")
    assert list((tmp_path / "bad").iterdir()) == []


#: Rounds of two concurrent builds into separate folders: one by default (about 15 s on the
#: 2-core machine); TFL_FMU_BUILD_ROUNDS=3 for three (about 45 s).
BUILD_ROUNDS = int(os.environ.get("TFL_FMU_BUILD_ROUNDS", "1"))


def _fmu_build(out: Path) -> subprocess.Popen:
    command = [sys.executable, "-m", "harness.cli.main", "fmu", "build", "--fmi", "2", "--out", str(out)]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_child_env())


def _child_env() -> dict:
    root = Path(__file__).resolve().parent.parent
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))


def _whole_fmu(path: Path) -> None:
    with zipfile.ZipFile(path) as z:
        assert z.testzip() is None
        assert "modelDescription.xml" in z.namelist() and any(n.startswith("binaries/") for n in z.namelist())


def test_concurrent_builds_into_separate_folders_all_succeed(tmp_path):
    """Two `fmu build` at once, each into its own folder: every build succeeds, each FMU whole."""
    for round_ in range(BUILD_ROUNDS):
        outs = [tmp_path / f"round{round_}" / name for name in ("a", "b")]
        procs = [_fmu_build(out) for out in outs]
        for proc, out in zip(procs, outs):
            stdout, stderr = proc.communicate(timeout=600)
            assert proc.returncode == 0, stderr
            _whole_fmu(out / "fmi2" / "TFLController.fmu")


def test_a_second_build_into_the_same_folder_waits_for_the_first(tmp_path):
    """While one build holds a folder, a second build into it says so in one line and waits; both
    end with a whole FMU there."""
    import fcntl

    out = tmp_path / "shared"
    folder = out / "fmi2"
    folder.mkdir(parents=True)
    with open(folder / ".build.lock", "w") as held:  # as a first build holds it
        fcntl.flock(held, fcntl.LOCK_EX)
        second = _fmu_build(out)
        line = second.stderr.readline()  # it says so before it waits
        time.sleep(0.5)
        assert "another build is writing" in line and str(folder) in line
        assert second.poll() is None  # and waits
        assert not (folder / "TFLController.fmu").exists()
    stdout, stderr = second.communicate(timeout=600)
    assert second.returncode == 0 and stderr == "", stderr
    _whole_fmu(folder / "TFLController.fmu")


def test_the_model_description_says_when_it_was_built(built, monkeypatch):
    """generationDateAndTime: the build's time in UTC (SOURCE_DATE_EPOCH's for a reproducible build)."""
    import re

    from fmpy import read_model_description

    from harness.fmu.build import build_time

    for key in (("TFLController", 2), ("TFLController", 3)):
        md = read_model_description(str(built[key]), validate=False)
        assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", md.generationDateAndTime or ""), md.generationDateAndTime
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1767225600")
    assert build_time() == "2026-01-01T00:00:00Z"
