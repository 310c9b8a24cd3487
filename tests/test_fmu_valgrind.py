"""valgrind finds no leak or invalid access in C drivers of the FMI 2.0 wrapper with each model: the
controller (and the core) and the Unicycle plant."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
HEADERS = Path(__import__("fmpy").__file__).parent / "c-code"
COMMON = [ROOT / "fmu/src/tfl_core.c", ROOT / "fmu/src/instance.c", ROOT / "fmu/src/fmi2Functions.c"]
#: Per model: its folder (config.h, model.c) and its driver.
DRIVERS = {"TFLController": "tests/c/fmu2_driver.c", "Unicycle": "tests/c/unicycle_driver.c"}


@pytest.fixture(scope="module", params=sorted(DRIVERS))
def driver(request, tmp_path_factory) -> Path:
    model = request.param
    cc = shutil.which("gcc") or shutil.which("cc")
    if not cc:
        pytest.skip("no C compiler (gcc/cc) on this machine")
    exe = tmp_path_factory.mktemp("driver") / f"{model}_driver"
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
            f"-I{ROOT / 'fmu/src'}",
            f"-I{ROOT / 'fmu' / model}",
            f"-I{HEADERS}",
            *map(str, COMMON + [ROOT / "fmu" / model / "model.c", ROOT / DRIVERS[model]]),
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
