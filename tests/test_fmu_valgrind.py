"""valgrind finds no leak or invalid access in C drivers of the FMI 2.0 wrapper with each model: the
controller (and the core), the Unicycle plant and the two pursuit path followers, compiled from the FMU's staged sources (those
of the source FMU, the generated variables.h among them)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from harness.fmu.build import stage_sources
from harness.fmu.model import get_model

ROOT = Path(__file__).resolve().parent.parent
HEADERS = Path(__import__("fmpy").__file__).parent / "c-code"
#: Per model: its driver.
DRIVERS = {
    "TFLController": "tests/c/fmu2_driver.c",
    "Unicycle": "tests/c/unicycle_driver.c",
    "PurePursuit": "tests/c/pursuit_driver.c",
    "RegulatedPurePursuit": "tests/c/pursuit_driver.c",
}


@pytest.fixture(scope="module", params=sorted(DRIVERS))
def driver(request, tmp_path_factory) -> Path:
    model = request.param
    cc = shutil.which("gcc") or shutil.which("cc")
    if not cc:
        pytest.skip("no C compiler (gcc/cc) on this machine")
    folder = tmp_path_factory.mktemp("driver")
    stage_sources(get_model(model), 2, folder / "fmu")
    sources = folder / "fmu" / "sources"
    exe = folder / f"{model}_driver"
    subprocess.run(
        [
            cc,
            "-std=c99",
            "-g",
            "-O1",
            "-ffp-contract=off",
            "-Wall",
            "-Wextra",
            "-Werror",
            f"-I{sources}",
            f"-I{HEADERS}",
            *map(str, sorted(sources.glob("*.c")) + [ROOT / DRIVERS[model]]),
            "-o",
            str(exe),
            "-lm",
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    return exe


def test_driver_checks_pass_natively(driver):
    proc = subprocess.run([str(driver)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "all checks passed" in proc.stdout


def test_valgrind_finds_no_leak_or_invalid_access(driver):
    valgrind = shutil.which("valgrind")
    if not valgrind:
        pytest.skip("valgrind is not installed on this machine")
    proc = subprocess.run(
        [
            valgrind,
            "--error-exitcode=1",
            "--leak-check=full",
            "--errors-for-leak-kinds=all",
            "--track-origins=yes",
            "-q",
            str(driver),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "all checks passed" in proc.stdout
