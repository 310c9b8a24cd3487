"""Test-session set-up for tests/.

MuJoCo picks its OpenGL back-end when it is first imported, so the choice must be made
before any test module imports it: with no display, offscreen rendering goes through EGL
(Mesa renders on the CPU). Set MUJOCO_GL yourself to choose another.
"""

import os
import shutil
import tempfile
from pathlib import Path

import pytest

if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")


def pytest_configure(config) -> None:
    """This repo's test session builds the FMUs once, into a temporary folder that every test
    and the case items share (the harness's default, build/fmu, stays untouched)."""
    from harness.fmu.build import FMU_DIR_ENV

    if not os.environ.get(FMU_DIR_ENV):
        config._tfl_fmu_dir = os.environ[FMU_DIR_ENV] = tempfile.mkdtemp(prefix="tfl-harness-fmu-")


def pytest_unconfigure(config) -> None:
    from harness.fmu.build import FMU_DIR_ENV

    made = getattr(config, "_tfl_fmu_dir", None)
    if made and os.environ.get(FMU_DIR_ENV) == made:
        del os.environ[FMU_DIR_ENV]
        shutil.rmtree(made, ignore_errors=True)


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """The session's folder of built FMUs."""
    from harness.fmu.build import fmu_dir as configured

    return configured()


def _console_script() -> str:
    import sys

    return shutil.which("tfl-harness") or str(Path(sys.executable).parent / "tfl-harness")


@pytest.fixture
def console_script() -> str:
    """The installed `tfl-harness` command (the venv's, when the venv is not on PATH)."""
    return _console_script()


@pytest.fixture
def refused_on_the_command():
    """run(path, expected): `tfl-harness run path` must exit 2 with one line on stderr that
    contains `expected`, and no traceback; returns that line."""
    import subprocess

    def run(path: Path, expected: str) -> str:
        proc = subprocess.run([_console_script(), "run", str(path)], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr + proc.stdout
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and expected in lines[0], lines
        return lines[0]

    return run
