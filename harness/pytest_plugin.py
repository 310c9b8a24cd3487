"""pytest collection of YAML test cases, after pytest's own non-Python example; registered
through the `pytest11` entry point, so any repo with tfl-harness installed gets it.

Which YAML files are cases is the user's choice, not a folder's name: a file is a case when
it lies under a folder (or matches a glob) of the ini option `tfl_harness_cases`, relative to
the ini file, or when its first line declares the case schema
(`# yaml-language-server: $schema=.../case.schema.json`). Each case becomes one item per
fidelity level it lists, with the Python controller (`name[level]`), and one per FMU back-end
on the kinematic level (`name[kinematic-fmu2]`); the paper's cases run with every back-end on
every level they list. A case that names its own controller (`controller.python`,
`controller.fmu`) runs it on every level it lists. The ini option `tfl_harness_controllers`, or
`--tfl-controller NAME` (repeated) on the command line, names the controllers instead: one item
per named controller and level (`name[level-controller]`; `name[level]` for the case's own), a
TFL one skipped on a case without TFL's gains. A failing item reports its criteria table, not a traceback; every item
records each criterion's expected and actual values, margin and verdict as JUnit properties
(`pytest --junitxml`). A campaign or a falsification spec among the cases is skipped, with
the command that runs it as the reason. The FMUs are found in (or built into) the ini option
`tfl_harness_fmu_dir`, else the harness's default folder; the plugin sets no environment variable.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from harness.backends import CONTRACT_FMUS, TFL_CONTROLLERS, check_controller_name
from harness.cases.kinds import WrongKind
from harness.cases.levels import FIDELITY_LEVELS
from harness.cases.loader import load_case
from harness.errors import CaseError, HarnessError
from harness.fmu.model import WP_MAX
from harness.output.report import criteria_text, worst_text
from harness.sim.diagnose import worst_moments
from harness.sim.runner import run_case

FMU_BACKENDS = ("fmu2", "fmu3")
PAPER_PREFIX = "paper_"


class CaseFailed(Exception):
    """A run did not meet its case's expectations."""

    def __init__(self, result) -> None:
        super().__init__(result.case.name)
        self.result = result


#: The first line of a case file that declares the case schema (the editor's language server reads it too).
SCHEMA_LINE = re.compile(r"^#\s*yaml-language-server:\s*\$schema=\S*case\.schema\.json\s*$")
CASE_SUFFIXES = (".yaml", ".yml")


def pytest_addoption(parser) -> None:
    parser.addini(
        "tfl_harness_cases",
        type="linelist",
        default=[],
        help="folders or globs (relative to the ini file) whose YAML files are tfl-harness cases",
    )
    parser.addini(
        "tfl_harness_controllers",
        type="linelist",
        default=[],
        help="controllers each case runs with, one item per controller and level (names as --controller takes)",
    )
    parser.getgroup("tfl-harness").addoption(
        "--tfl-controller",
        action="append",
        default=[],
        metavar="NAME",
        help="run each case with controller NAME (repeat for more; names as tfl-harness --controller takes)",
    )
    parser.addini(
        "tfl_harness_fmu_dir",
        default="",
        help="folder of the controller FMUs (built there on first use); default: the harness's build folder",
    )


def pytest_configure(config) -> None:
    for level in FIDELITY_LEVELS:
        config.addinivalue_line("markers", f"{level.replace('-', '_')}: a case run on the {level} level")
    config.addinivalue_line("markers", "fmu: a case run with a controller FMU")
    base = config.inipath.parent if config.inipath else config.rootpath
    config.stash[_CASE_FILES] = case_files_of(base, config.getini("tfl_harness_cases"))
    fmu_dir = config.getini("tfl_harness_fmu_dir")
    config.stash[_FMU_DIR] = (base / fmu_dir).resolve() if fmu_dir else None
    named = config.getoption("tfl_controller") or config.getini("tfl_harness_controllers")
    try:
        config.stash[_CONTROLLERS] = tuple(check_controller_name(n) for n in named)
    except HarnessError as exc:
        raise pytest.UsageError(f"tfl-harness: {exc}") from None


_CASE_FILES = pytest.StashKey[frozenset]()
_CONTROLLERS = pytest.StashKey[tuple]()
_FMU_DIR = pytest.StashKey["Path | None"]()


def case_files_of(base: Path, entries) -> frozenset:
    """The YAML files the `tfl_harness_cases` entries name: a folder's files at any depth, a glob's matches."""
    found = set()
    for entry in entries:
        if any(c in entry for c in "*?["):
            matches = base.glob(entry)
        else:
            folder = (base / entry).resolve()
            matches = (p for suffix in CASE_SUFFIXES for p in folder.rglob(f"*{suffix}"))
        found.update(p.resolve() for p in matches if p.suffix in CASE_SUFFIXES and p.is_file())
    return frozenset(found)


def declares_case_schema(path: Path) -> bool:
    """True when the file's first line names the case schema."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            return bool(SCHEMA_LINE.match(f.readline().strip()))
    except OSError:
        return False


def pytest_collect_file(parent, file_path: Path):
    if file_path.suffix not in CASE_SUFFIXES:
        return None
    if file_path.resolve() in parent.config.stash[_CASE_FILES] or declares_case_schema(file_path):
        return CaseFile.from_parent(parent, path=file_path)
    return None


def item_ids(case, controllers: tuple[str, ...] = ()) -> list[tuple[str, str]]:
    """(fidelity, controller) pairs a case is tested with: each of `controllers` on each level,
    or without them the case's own controller (TFL's: and its FMUs, see the module)."""
    if controllers:
        return [(level, controller) for controller in controllers for level in case.fidelity]
    if case.contract is not None:
        return [(level, case.controller_name) for level in case.fidelity]
    pairs = [(level, "python") for level in case.fidelity]
    levels = case.fidelity if case.name.startswith(PAPER_PREFIX) else ("kinematic",)
    pairs += [(level, controller) for controller in FMU_BACKENDS for level in levels]
    return pairs


def junit_properties(result) -> list[tuple[str, object]]:
    """(name, value) pairs for `pytest --junitxml`: the run's verdict and, per criterion, its
    expected and actual values, margin and verdict (`<criterion>.margin`, ...)."""
    props: list[tuple[str, object]] = [("passed", result.passed)]
    for c in result.criteria:
        props += [
            (f"{c.name}.expected", c.expected),
            (f"{c.name}.actual", c.actual),
            (f"{c.name}.margin", c.margin),
            (f"{c.name}.passed", c.passed),
        ]
        if c.fraction is not None:
            props.append((f"{c.name}.fraction", c.fraction))
    return props


class CaseFile(pytest.File):
    def collect(self):
        try:
            case = load_case(self.path)
        except WrongKind as exc:  # a campaign or a falsification spec among the cases: not a test
            yield OtherKindItem.from_parent(self, name=self.path.stem, error=exc)
            return
        except CaseError as exc:
            yield BadCaseItem.from_parent(self, name=self.path.stem, error=exc)
            return
        for level, controller in item_ids(case, self.config.stash[_CONTROLLERS]):
            label = level if controller == case.controller_name else f"{level}-{controller}"
            yield CaseItem.from_parent(self, name=f"{case.name}[{label}]", case=case, fidelity=level, controller=controller)


class CaseItem(pytest.Item):
    def __init__(self, *, case, fidelity: str, controller: str, **kwargs) -> None:
        super().__init__(**kwargs)
        self.case = case
        self.fidelity = fidelity
        self.controller = controller
        self.add_marker(getattr(pytest.mark, fidelity.replace("-", "_")))
        if controller in TFL_CONTROLLERS and not case.tfl_gains:
            self.add_marker(
                pytest.mark.skip(reason=f"{controller} runs TFL: the case gives no TFL gains (it names {case.controller_name})")
            )
        own_fmu = case.contract is not None and case.contract.kind == "fmu" and controller == case.controller_name
        if controller in CONTRACT_FMUS or own_fmu:
            self.add_marker(pytest.mark.fmu)
        if controller in FMU_BACKENDS:
            self.add_marker(pytest.mark.fmu)

            if len(case.path) > WP_MAX:
                self.add_marker(pytest.mark.skip(reason=f"{len(case.path)} waypoints: the controller FMU holds at most {WP_MAX}"))

    def runtest(self) -> None:
        result = run_case(self.case, self.fidelity, self.controller, fmu_directory=self.config.stash[_FMU_DIR])
        self.user_properties.extend(junit_properties(result))
        if not result.passed:
            raise CaseFailed(result)

    def repr_failure(self, excinfo, style=None):
        if isinstance(excinfo.value, CaseFailed):
            r = excinfo.value.result
            rows = [(c.name, c.expected, c.actual, c.margin, c.passed) for c in r.criteria]
            worst = worst_moments(r)
            where = [f"{c.name} is worst at {worst_text(worst.get(c.name))}" for c in r.criteria if not c.passed]
            head = f"{self.case.source}: {r.case.name} on {r.fidelity} with controller {r.controller}\n"
            return head + criteria_text(rows) + "".join(f"\n{line}" for line in where)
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


class OtherKindItem(pytest.Item):
    """A campaign or a falsification spec where cases are collected: skipped, the reason naming
    what it is and the command that runs it."""

    def __init__(self, *, error: WrongKind, **kwargs) -> None:
        super().__init__(**kwargs)
        self.add_marker(pytest.mark.skip(reason=f"{error.what}, not a case (run it with {error.command})"))

    def runtest(self) -> None:  # never called: the skip marker skips it
        pass

    def reportinfo(self):
        return self.path, 0, f"file {self.path.name}"
