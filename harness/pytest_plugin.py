"""pytest collection of the YAML test-case library, after pytest's own non-Python example.

Every `test_cases/*.yaml` becomes one item per fidelity level it lists, with the Python
controller (`name[level]`), and one per FMU back-end on the kinematic level
(`name[kinematic-fmu2]`); the paper's cases run with every back-end on every level they
list. A failing item reports its criteria table, not a traceback.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

from harness.cases.loader import load_case
from harness.errors import CaseError, HarnessError
from harness.output.report import criteria_text
from harness.plants import FIDELITY_LEVELS

FMU_BACKENDS = ("fmu2", "fmu3")
PAPER_PREFIX = "paper_"


class CaseFailed(Exception):
    """A run did not meet its case's expectations."""

    def __init__(self, result) -> None:
        super().__init__(result.case.name)
        self.result = result


def pytest_configure(config) -> None:
    for level in FIDELITY_LEVELS:
        config.addinivalue_line("markers", f"{level.replace('-', '_')}: a case run on the {level} level")
    config.addinivalue_line("markers", "fmu: a case run with a controller FMU")
    # FMUs for the FMU back-end items are built once per session, into a temporary folder.
    if "TFL_HARNESS_FMU_DIR" not in os.environ:
        config._tfl_fmu_dir = os.environ["TFL_HARNESS_FMU_DIR"] = tempfile.mkdtemp(prefix="tfl-harness-fmu-")


def pytest_unconfigure(config) -> None:
    made = getattr(config, "_tfl_fmu_dir", None)
    if made and os.environ.get("TFL_HARNESS_FMU_DIR") == made:
        del os.environ["TFL_HARNESS_FMU_DIR"]
        shutil.rmtree(made, ignore_errors=True)


def pytest_collect_file(parent, file_path: Path):
    if file_path.suffix in (".yaml", ".yml") and file_path.parent.name == "test_cases":
        return CaseFile.from_parent(parent, path=file_path)
    return None


def item_ids(case) -> list[tuple[str, str]]:
    """(fidelity, back-end) pairs a case is tested with."""
    pairs = [(level, "python") for level in case.fidelity]
    levels = case.fidelity if case.name.startswith(PAPER_PREFIX) else ("kinematic",)
    pairs += [(level, backend) for backend in FMU_BACKENDS for level in levels]
    return pairs


class CaseFile(pytest.File):
    def collect(self):
        try:
            case = load_case(self.path)
        except CaseError as exc:
            yield BadCaseItem.from_parent(self, name=self.path.stem, error=exc)
            return
        for level, backend in item_ids(case):
            label = level if backend == "python" else f"{level}-{backend}"
            yield CaseItem.from_parent(self, name=f"{case.name}[{label}]", case=case, fidelity=level, backend=backend)


class CaseItem(pytest.Item):
    def __init__(self, *, case, fidelity: str, backend: str, **kwargs) -> None:
        super().__init__(**kwargs)
        self.case = case
        self.fidelity = fidelity
        self.backend = backend
        self.add_marker(getattr(pytest.mark, fidelity.replace("-", "_")))
        if backend != "python":
            self.add_marker(pytest.mark.fmu)
            from harness.fmu.model import WP_MAX

            if len(case.path) > WP_MAX:
                self.add_marker(pytest.mark.skip(reason=f"{len(case.path)} waypoints: the controller FMU holds at most {WP_MAX}"))

    def runtest(self) -> None:
        from harness.sim.runner import run_case

        result = run_case(self.case, self.fidelity, self.backend)
        if not result.passed:
            raise CaseFailed(result)

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, CaseFailed):
            r = excinfo.value.result
            rows = [(c.name, c.expected, c.actual, c.margin, c.passed) for c in r.criteria]
            return f"{self.case.source}: {r.case.name} on {r.fidelity} with controller {r.backend}\n" + criteria_text(rows)
        if isinstance(excinfo.value, HarnessError):
            return f"{self.case.source}: {excinfo.value}"
        return super().repr_failure(excinfo, style)

    def reportinfo(self):
        return self.path, 0, f"case {self.name}"


class BadCaseItem(pytest.Item):
    """A case file that does not load: reported as one failing item with its error line."""

    def __init__(self, *, error: CaseError, **kwargs) -> None:
        super().__init__(**kwargs)
        self.error = error

    def runtest(self) -> None:
        raise self.error

    def repr_failure(self, excinfo, style=None):
        return str(self.error)

    def reportinfo(self):
        return self.path, 0, f"case file {self.path.name}"
