"""The source archive is whole: built from this tree (`python -m build --sdist`), it holds
every file the tests read (falsification/, docs/, tests/data/, ...) and the project's
metadata, and tests pass when it is unpacked and run from there, with this tree off the path.

Which tests run from the archive, by default (about 45 s with the build): the kinds of file
(test_kinds.py, which reads test_cases/, campaigns/ and falsification/), the layers
(test_layers.py), two of test_falsify.py's (the shipped falsification specs) and the shipped
cases as pytest items on the kinematic level. `TFL_HARNESS_SDIST_ALL=1` runs every test of the
archive instead (the whole suite: minutes of every core); the other files are checked to be in
the archive, file by file, against git.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import tarfile
from email.parser import Parser
from pathlib import Path

import pytest

from harness._version import __version__
from harness.cases.levels import MUJOCO_LEVELS

ROOT = Path(__file__).resolve().parent.parent
SUBSET = [
    "tests/test_layers.py",
    "tests/test_kinds.py",
    "tests/test_falsify.py::test_cma_falsifies_the_corner_space_and_the_case_it_writes_fails",
    "tests/test_falsify.py::test_the_shipped_requirements_can_fail_on_every_scenario_tried_and_their_cases_load",
    # the searches over the robot (20 mujoco-field runs each, 11 s) read no file the others do not
    "-k",
    "not robot_",
    # the shipped cases as pytest items on the kinematic level, in the same session (one start-up):
    # the other levels' markers and the FMU one are left out (the tests above carry none)
    "test_cases",
    "-m",
    "not (" + " or ".join([level.replace("-", "_") for level in MUJOCO_LEVELS] + ["fmu"]) + ")",
]


@pytest.fixture(scope="module")
def sdist(tmp_path_factory) -> Path:
    if importlib.util.find_spec("build") is None:
        pytest.skip("the build package is not installed (pip install -e '.[test]')")
    out = tmp_path_factory.mktemp("sdist")
    # with hatchling here, no download; else build fetches it into an isolated environment
    isolation = [] if importlib.util.find_spec("hatchling") is None else ["--no-isolation"]
    proc = subprocess.run(
        [sys.executable, "-m", "build", "--sdist", *isolation, "--outdir", str(out), str(ROOT)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    (archive,) = out.glob("tfl_harness-*.tar.gz")
    return archive


@pytest.fixture(scope="module")
def unpacked(sdist, tmp_path_factory) -> Path:
    where = tmp_path_factory.mktemp("unpacked")
    with tarfile.open(sdist) as tar:
        if hasattr(tarfile, "data_filter"):
            tar.extractall(where, filter="data")
        else:  # Python 3.11 before 3.11.4 (Debian 12's) has no extraction filters; the archive is this tree's
            tar.extractall(where)
    (top,) = where.iterdir()
    return top


def tracked(folder: str) -> set[str]:
    proc = subprocess.run(["git", "ls-files", folder], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip("not a git checkout: the tracked files are unknown")
    return set(proc.stdout.split())


def test_the_archive_holds_every_file_the_tests_read_and_no_stray_one(unpacked):
    names = {str(p.relative_to(unpacked)) for p in unpacked.rglob("*") if p.is_file()}
    for name in ("LICENSE", "CHANGELOG.md", "README.md", "mkdocs.yml", "pyproject.toml", "docs/generate.py", "tests/conftest.py"):
        assert name in names
    assert "conftest.py" not in names  # the tree has none at its top
    for folder in ("harness", "test_cases", "campaigns", "falsification", "docs", "tests", "mjcf", "fmu"):
        missing = sorted(tracked(folder) - names)
        assert missing == [], f"{folder}: not in the archive"
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]


def test_the_archive_carries_the_projects_metadata(unpacked):
    info = Parser().parsestr((unpacked / "PKG-INFO").read_text(encoding="utf-8"))
    assert info["Version"] == __version__
    assert info["License-Expression"] == "MIT" and "LICENSE" in info.get_all("License-File")
    assert info["Author"] == "tfl-harness contributors"
    assert "Framework :: Pytest" in info.get_all("Classifier")
    extras = set(info.get_all("Provides-Extra"))
    assert {"test", "docs"} <= extras
    requires = " ".join(info.get_all("Requires-Dist"))
    for package in ("pandas", "mkdocs-material", "mkdocstrings", "pytest-xdist", "build"):
        assert package in requires


def _env(unpacked: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PYTHONPATH"] = str(unpacked)
    return env


def test_the_unpacked_tree_is_the_harness_that_runs(unpacked):
    code = "import harness, harness.cases.loader as l; print(harness.__file__); print(l.SHIPPED_CASES)"
    out = subprocess.run([sys.executable, "-c", code], cwd=unpacked, env=_env(unpacked), capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    module, cases = out.stdout.split()
    assert Path(module).is_relative_to(unpacked) and Path(cases) == unpacked / "test_cases"


def test_the_tests_pass_from_the_unpacked_archive(unpacked):
    every = bool(os.environ.get("TFL_HARNESS_SDIST_ALL"))
    selection = [] if every else SUBSET
    proc = subprocess.run(
        # one process: this test already runs beside the other workers of the outer run
        [sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider", *selection],
        cwd=unpacked,
        env=_env(unpacked),
        capture_output=True,
        text=True,
        timeout=3600,
    )
    tail = proc.stdout[-4000:] + proc.stderr[-2000:]
    assert proc.returncode == 0, tail
    assert " passed" in proc.stdout.splitlines()[-1], tail
    shutil.rmtree(unpacked / "build", ignore_errors=True)
