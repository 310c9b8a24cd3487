"""The loop with no Python in it: plant FMU + controller FMU in an SSP; Cross-Check export."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from harness.cases.loader import load_case
from harness.fmu.build import ensure_fmu

ROOT = Path(__file__).resolve().parent.parent
PAPER = ["paper_fig56_simulation_obtuse", "paper_fig7_kobuki_obtuse", "paper_fig8_kobuki_acute"]


@pytest.mark.parametrize("name", PAPER)
def test_ssp_reproduces_the_kinematic_outcome_of_the_paper_cases(name, fmu_dir, tmp_path):
    from harness.fmu_tools.ssp import build_ssp, simulate_case_ssp, ssp_outcome
    from harness.sim.runner import run_case

    case = load_case(ROOT / "test_cases" / f"{name}.yaml")
    ssp = build_ssp(case, tmp_path / f"{name}.ssp")
    outcome = ssp_outcome(case, simulate_case_ssp(case, ssp))
    python = run_case(case, "kinematic", "python").metrics
    assert outcome["goal_reached"] == python.goal_reached
    assert outcome["directions"] == [s.direction for s in python.segments]
    expect = case.expectation_for("kinematic")
    if expect.directions:
        assert [d for d, e in zip(outcome["directions"], expect.directions) if e != "any"] == [
            e for e in expect.directions if e != "any"
        ]


def test_ssd_validates_against_the_ssp_schema(fmu_dir, tmp_path):
    from fmpy.ssp.ssd import read_ssd

    from harness.fmu_tools.ssp import build_ssp

    case = load_case(ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml")
    ssd = read_ssd(str(build_ssp(case, tmp_path / "x.ssp")), validate=True)
    assert {e.name for e in ssd.system.elements} == {"ctrl", "plant"}
    assert len(ssd.system.connections) == 5


def test_ssd_carries_the_step_size_where_omsimulator_reads_it():
    import xml.etree.ElementTree as ET

    from harness.fmu_tools.ssp import OMS_NAMESPACE, system_structure

    case = load_case(ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml")
    root = ET.fromstring(system_structure(case))
    ssd = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"
    master = root.find(f"{ssd}System/{ssd}Annotations/*/{{{OMS_NAMESPACE}}}Annotations/*/{{{OMS_NAMESPACE}}}FixedStepMaster")
    assert master is not None and float(master.get("stepSize")) == case.controller.period == 0.01


@pytest.mark.parametrize("version", [2, 3])
def test_plant_fmu_equals_the_python_unicycle_bit_for_bit(version, fmu_dir):
    from fmpy import extract, read_model_description

    from harness.plants.kinematic import unicycle_step

    path = ensure_fmu(version, "Unicycle")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    kw = dict(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="Unicycle", instanceName="p")
    if version == 2:
        from fmpy.fmi2 import FMU2Slave

        fmu = FMU2Slave(**kw)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0)
        fmu.enterInitializationMode()
        setr, getr = fmu.setReal, fmu.getReal
    else:
        from fmpy.fmi3 import FMU3Slave

        fmu = FMU3Slave(**kw)
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0)
        setr, getr = fmu.setFloat64, fmu.getFloat64
    setr([vr["x0"], vr["y0"], vr["theta0"]], [0.5, -1.0, 0.3])
    fmu.exitInitializationMode()
    pose = (0.5, -1.0, 0.3)
    rng = np.random.default_rng(7)
    for k in range(2000):
        v, w = rng.uniform(0, 1), rng.choice([0.0, 1e-6, rng.uniform(-3, 3)])
        setr([vr["v"], vr["omega"]], [v, w])
        fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
        pose = unicycle_step(*pose, v, w, 0.01)
        assert tuple(getr([vr["x"], vr["y"], vr["theta"]])) == pose
    fmu.terminate()
    fmu.freeInstance()


def test_cross_check_files_replay_through_the_fmu(fmu_dir, tmp_path):
    """An importer's check: set _parameters.csv, feed _in.csv, compare with _ref.csv."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from harness.fmu_tools.ssp import export_cross_check

    case = load_case(ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml")
    files = export_cross_check(case, tmp_path)
    names = {p.name for p in files}
    assert {"TFLController_in.csv", "TFLController_ref.csv", "TFLController_ref.opt"} <= names
    opt = dict(line.split(", ") for line in (tmp_path / "TFLController_ref.opt").read_text().splitlines())
    h = float(opt["StepSize"])
    path = ensure_fmu(2)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    types = {v.name: v.type for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="TFLController", instanceName="cc")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0)
    fmu.enterInitializationMode()
    with open(tmp_path / "TFLController_parameters.csv") as f:
        for row in csv.DictReader(f):
            if types[row["name"]] == "Integer":  # n_waypoints, corner: typed by the model description
                fmu.setInteger([vr[row["name"]]], [int(row["value"])])
            else:
                fmu.setReal([vr[row["name"]]], [float(row["value"])])
    fmu.exitInitializationMode()
    with open(tmp_path / "TFLController_in.csv") as f:
        inputs = list(csv.DictReader(f))
    with open(tmp_path / "TFLController_ref.csv") as f:
        refs = list(csv.DictReader(f))
    assert len(inputs) == len(refs) > 100
    for row, ref in zip(inputs, refs):
        fmu.setReal([vr["x"], vr["y"], vr["theta"]], [float(row["x"]), float(row["y"]), float(row["theta"])])
        fmu.doStep(currentCommunicationPoint=float(row["time"]), communicationStepSize=h)
        v, w, xi = fmu.getReal([vr["v"], vr["omega"], vr["cross_track_error"]])
        assert (v, w, xi) == (float(ref["v"]), float(ref["omega"]), float(ref["cross_track_error"]))
        assert fmu.getInteger([vr["active_segment"]])[0] == int(ref["active_segment"])
        assert math.isclose(float(ref["time"]), float(row["time"]) + h)
    fmu.terminate()
    fmu.freeInstance()
