"""The FMU controller's step: the C stepper (five FMI calls in one ctypes call) and the pure-ctypes
path it falls back to without a C compiler give the same runs, the same errors, the same FMU time."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import harness.backends.fmu as backend
import harness.fmu.build as fb
from harness.backends.fmu import FMUController
from harness.cases.loader import load_case
from harness.errors import BackendError
from harness.fmu.build import ensure_fmu
from harness.plants import make_plant
from harness.sim.runner import simulate

ROOT = Path(__file__).resolve().parent.parent
FIG8 = ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml"


def _run(case, version: int, c_stepper: bool):
    ctl = FMUController(case, version, c_stepper=c_stepper)
    assert (ctl._stepper is not None) == c_stepper
    try:
        trajectory = simulate(make_plant(case, "kinematic"), ctl, case.duration)
        return trajectory, ctl.fmu_time()
    finally:
        ctl.close()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("corner", ["none", "arc"])
def test_the_c_stepper_and_the_ctypes_calls_give_the_same_run(version, corner, fmu_dir):
    case = load_case(FIG8).with_controller(corner=corner)
    (a, time_a), (b, time_b) = _run(case, version, True), _run(case, version, False)
    assert len(a) == len(b) > 100 and a.goal_step == b.goal_step
    for field in ("x", "y", "theta", "v", "omega", "active"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert time_a == time_b == len(a) * case.controller.period


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize(
    "pose,needle",
    [
        ((math.nan, 0.0, 0.0), "x: expected a finite number but got nan"),  # refused by SetReal: no doStep
        ((-1.7e308, 1.7e308, 0.3), "cross_track_error = inf"),  # refused by doStep: the cross-track error overflows
    ],
)
def test_a_failing_step_is_the_same_backend_error_with_the_fmus_message(version, pose, needle, fmu_dir):
    case = dataclasses.replace(load_case(FIG8), path=((0.0, 0.0), (1.0, 1.0), (2.0, 1.0)))  # a diagonal first segment
    errors = []
    for c_stepper in (True, False):
        ctl = FMUController(case, version, c_stepper=c_stepper)
        try:
            ctl.step(0.0, 0.0, 0.0)
            with pytest.raises(BackendError) as info:
                ctl.step(*pose)
            errors.append(str(info.value))
            with pytest.raises(BackendError, match="illegal call sequence"):  # the instance is in the error state
                ctl.step(0.0, 0.0, 0.0)
        finally:
            ctl.close()
    assert errors[0] == errors[1]
    assert errors[0].startswith("the FMU failed at step 1 (pose ") and needle in errors[0], errors[0]


def test_without_a_c_compiler_the_controller_makes_the_calls_from_python(monkeypatch, tmp_path, fmu_dir):
    case = load_case(FIG8)
    ensure_fmu(2)  # built while the tools are there
    monkeypatch.setattr(backend, "_stepper", None)  # forget the library loaded
    monkeypatch.setattr(fb, "build_dir", lambda: tmp_path)  # and the one built
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(BackendError, match="cannot build the FMU stepper: no C compiler found"):
        backend.load_stepper()
    ctl = FMUController(case, 2)
    try:
        assert ctl._stepper is None
        first = ctl.step(0.1, 0.2, 0.3)
    finally:
        ctl.close()
    monkeypatch.undo()
    ctl = FMUController(case, 2)
    try:
        assert ctl._stepper is not None and ctl.step(0.1, 0.2, 0.3) == first
    finally:
        ctl.close()


def test_the_python_mirror_of_the_stepper_struct_is_checked_against_the_c(monkeypatch):
    class Other(backend.FmuStep):
        _fields_ = [("extra", backend.c_double)]

    lib = backend.load_stepper()  # the real mirror passes
    assert lib is backend.load_stepper()
    monkeypatch.setattr(backend, "_stepper", None)
    monkeypatch.setattr(backend, "FmuStep", Other)
    with pytest.raises(BackendError, match="is not FmuStep"):
        backend.load_stepper()
