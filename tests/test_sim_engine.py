"""`harness.sim.engine`: the one place that picks an engine, and its fallback without a C compiler."""

from __future__ import annotations

import pytest

from harness.cases.loader import SHIPPED_CASES, load_case
from harness.errors import BackendError
from harness.sim import batch, engine


@pytest.fixture
def case():
    return load_case(SHIPPED_CASES / "turn_060_left.yaml")


def test_the_batch_engine_takes_kinematic_python_runs_only(case):
    assert engine.engine_for(case, "kinematic", "python") == "batch"
    assert engine.engine_for(case, "kinematic", "fmu2") == "scalar"
    assert engine.engine_for(case, "mujoco", "python") == "scalar"
    assert engine.engine_for(case, "kinematic", "python", observers=[object()]) == "scalar"


def test_without_the_batch_library_every_run_is_scalar_with_the_same_result(case, monkeypatch):
    expected = engine.run(case)
    monkeypatch.setattr(engine, "_batch_available", None)

    def no_compiler():
        raise BackendError("cannot build the batch engine: no C compiler found")

    monkeypatch.setattr(batch, "load_library", no_compiler)
    assert engine.engine_for(case) == "scalar"
    runs = list(engine.run_cases([engine.Run(case)]))
    assert [(i, name) for i, name, _ in runs] == [(0, "scalar")]
    got = runs[0][2]
    assert got.passed == expected.passed
    assert got.metrics.max_deviation == expected.metrics.max_deviation
    assert [s.direction for s in got.metrics.segments] == [s.direction for s in expected.metrics.segments]
