"""Model-in-the-loop against software-in-the-loop: the FMU's run equals the Python one.

Each case's largest difference is recorded as a property (`--junitxml`); `tfl-harness fmu b2b`
prints the largest over the library. No test reads another test's results.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from harness.cases.loader import case_files, load_case
from harness.core.controller import CORNER_STRATEGIES

ROOT = Path(__file__).resolve().parent.parent
CASES = case_files(ROOT / "test_cases")


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("corner", CORNER_STRATEGIES)
@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_fmu_trajectory_equals_python_within_1e9_at_every_step(path, corner, version, fmu_dir, record_property):
    """Every shipped case with each corner strategy (the case's own and the others)."""
    from harness.fmu_tools.check import back_to_back

    result = back_to_back(load_case(path).with_controller(corner=corner), version)
    record_property("max_position_difference", result.max_position_difference)
    assert result.steps > 1
    assert result.max_position_difference <= 1e-9, result
    assert result.same_active, result
    assert result.same_outcome, result


def test_the_comparison_can_fail(fmu_dir, monkeypatch):
    """A controller that differs in the 4th digit of k1 is caught."""

    from harness.backends import fmu as fmu_backend
    from harness.fmu_tools.check import back_to_back

    case = load_case(ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml")
    original = fmu_backend.controller_parameters

    def skewed(case, fmi_version):
        params = original(case, fmi_version)
        params["k1"] *= 1.001
        return params

    monkeypatch.setattr(fmu_backend, "controller_parameters", skewed)
    result = back_to_back(case, 2)
    assert result.max_position_difference > 1e-9
