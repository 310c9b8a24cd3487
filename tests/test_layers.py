"""The layers import one way: core imports nothing else of the harness, the loader no
runner or output, the output no command line (harness/__init__.py lists the layers)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

HARNESS = Path(__file__).resolve().parent.parent / "harness"

#: The plant models (the `harness.plants` package itself only names the levels and their constants).
PLANT_MODELS = {"plants.kinematic", "plants.mujoco", "plants.kobuki_model"}
#: Per layer, the layers (or modules, `layer.module`) it must not import, at module level or
#: inside a function. Shared helpers (errors, paths, registry) are open to every layer.
_ABOVE_CASES = PLANT_MODELS | {"backends", "sim", "fmu", "analysis", "output", "cli", "campaign", "falsify", "pytest_plugin"}
ABOVE = {
    "cases": _ABOVE_CASES,
    "requirements": _ABOVE_CASES,
    "plants": {"backends", "sim", "fmu", "analysis", "output", "cli", "campaign", "falsify", "pytest_plugin"},
    "backends": PLANT_MODELS | {"sim", "analysis", "output", "cli", "campaign", "falsify", "pytest_plugin"},
    "sim": {"analysis", "output", "cli", "campaign", "falsify", "pytest_plugin"},
    "fmu": {"output", "cli", "campaign", "falsify", "pytest_plugin"},
    "analysis": {"output", "cli", "campaign", "falsify", "pytest_plugin"},
    "output": {"cli", "campaign", "falsify", "pytest_plugin"},
    "campaign": {"cli", "falsify", "pytest_plugin"},
    "falsify": {"cli", "pytest_plugin"},
    "cli": {"pytest_plugin"},
}


def harness_imports(path: Path) -> set[str]:
    """What a source file imports of the harness, anywhere in it: each layer (first name below
    `harness.`) and each `layer.module`."""
    layers = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "harness" and len(parts) > 1:
                layers.add(parts[1])
                if len(parts) > 2:
                    layers.add(f"{parts[1]}.{parts[2]}")
    return layers


def layer_of(path: Path) -> str:
    return path.relative_to(HARNESS).parts[0].removesuffix(".py")


SOURCES = sorted(HARNESS.rglob("*.py"))


@pytest.mark.parametrize("path", SOURCES, ids=[str(p.relative_to(HARNESS)) for p in SOURCES])
def test_no_module_imports_a_layer_above_its_own(path):
    layer = layer_of(path)
    imported = {name for name in harness_imports(path) if name.split(".")[0] != layer}
    if layer == "core":
        assert imported == set(), f"{path.relative_to(HARNESS)}: the core imports {sorted(imported)}"
    else:
        wrong = imported & ABOVE.get(layer, set())
        assert not wrong, f"{path.relative_to(HARNESS)} ({layer}) imports {sorted(wrong)}"


def test_the_scan_sees_a_wrong_import(tmp_path):
    bad = tmp_path / "x.py"
    bad.write_text("def f():\n    from harness.cli.main import main\n    import harness.output.report\n", encoding="utf-8")
    assert harness_imports(bad) == {"cli", "cli.main", "output", "output.report"}


def test_importing_the_core_loads_nothing_else():
    """At run time too: the core's modules import no other layer and none of the heavy libraries."""
    code = (
        "import sys\n"
        "import harness.core.geometry, harness.core.controller, harness.core.metrics\n"
        "bad = [m for m in sys.modules if m.startswith('harness.') and not m.startswith('harness.core')]\n"
        "bad += [m for m in ('mujoco', 'fmpy', 'yaml', 'jsonschema', 'rich', 'matplotlib', 'pytest') if m in sys.modules]\n"
        "print(','.join(sorted(bad)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_importing_the_loader_loads_no_runner_plant_model_or_output():
    code = (
        "import sys\n"
        "import harness.cases.loader\n"
        "above = ('harness.plants.', 'harness.backends', 'harness.sim', 'harness.fmu', 'harness.analysis',\n"
        "         'harness.output', 'harness.cli')\n"
        "print(','.join(sorted(m for m in sys.modules if m.startswith(above))))\n"
        "print('mujoco' in sys.modules, 'fmpy' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out == ["", "False False"]
