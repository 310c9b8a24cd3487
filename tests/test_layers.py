"""The layers import one way, and no module imports itself round a circle.

A layer is a subpackage of `harness` (docs/architecture.md draws them); each may import its
own layer and the layers below it, never one above, and never a peer (`campaign` and
`falsify` are peers: both stand on `sim` and `cases`, neither on the other). On top, the
public facade: the package's own `__init__` (`import harness`, whose names `harness.api`
and every layer provide), which nothing inside the package imports. An import is
any `import` or `from ... import` anywhere in a file (inside a function too, and under
TYPE_CHECKING), and any "harness.module:attribute" string (the lazy registries name
modules that way).
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

HARNESS = Path(__file__).resolve().parent.parent / "harness"

#: Bottom to top; a tuple is a rank of peers. `facade` is the package's own __init__.
LAYERS = (
    "core",
    "requirements",
    "cases",
    "plants",
    "fmu",
    "backends",
    "sim",
    "analysis",
    "fmu_tools",
    "output",
    ("campaign", "falsify"),
    "uncertainty",
    "cli",
    "pytest_plugin",
    "api",
    "facade",
)
#: Shared helpers, open to every layer.
SHARED = {"errors", "paths", "registry", "atomic", "_version", "clib", "provenance"}
RANK = {name: i for i, rank in enumerate(LAYERS) for name in ((rank,) if isinstance(rank, str) else rank)}
#: A registry entry: "harness.module.path:attribute".
REGISTRY_STRING = re.compile(r"^(harness(?:\.\w+)+):\w+$")


def module_name(path: Path) -> str:
    parts = path.relative_to(HARNESS.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(HARNESS.rglob("*.py"))}


def imported_names(path: Path) -> set[str]:
    """Every dotted name a source file imports of the harness (`harness.x.y`, and for
    `from harness.x import y` also `harness.x.y`), registry strings included."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and (m := REGISTRY_STRING.match(node.value)):
            names.add(m.group(1))
    return {n for n in names if n == "harness" or n.startswith("harness.")}


def imported_modules(path: Path) -> set[str]:
    """The harness modules a file imports: each name resolved to the longest module it names
    (`from harness.a import b` is module harness.a.b where b is one, else harness.a)."""
    out = set()
    for name in imported_names(path):
        while name not in MODULES and "." in name:
            name = name.rsplit(".", 1)[0]
        if name in MODULES:
            out.add(name)
    return out


def layer_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "facade"


@pytest.mark.parametrize("module", sorted(MODULES), ids=sorted(MODULES))
def test_no_module_imports_a_layer_above_its_own_or_a_peer(module):
    layer = layer_of(module)
    if layer in SHARED:
        allowed = {layer} | SHARED
        wrong = {m for m in imported_modules(MODULES[module]) if layer_of(m) not in allowed}
        assert not wrong, f"{module} (a shared helper) imports {sorted(wrong)}"
        return
    assert layer in RANK, f"{module}: layer {layer!r} is not in LAYERS; place it"
    wrong = set()
    for other in imported_modules(MODULES[module]):
        theirs = layer_of(other)
        if theirs == layer or theirs in SHARED:
            continue
        if RANK[theirs] >= RANK[layer]:  # above, or a peer
            wrong.add(other)
    assert not wrong, f"{module} ({layer}) imports {sorted(wrong)}"


def cycles() -> list[list[str]]:
    """The import circles among the harness's modules (Tarjan's strongly connected components)."""
    graph = {m: imported_modules(p) - {m} for m, p in MODULES.items()}
    index, low, stack, on_stack, found = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_circle():
    assert cycles() == []


def test_the_scan_sees_a_wrong_import_a_registry_string_and_a_circle(tmp_path, monkeypatch):
    bad = tmp_path / "x.py"
    bad.write_text(
        'def f():\n    from harness.cli.main import main\n    import harness.output.report\n'
        'X = {"a": "harness.sim.engine:run"}\n',
        encoding="utf-8",
    )
    assert imported_modules(bad) == {"harness.cli.main", "harness.output.report", "harness.sim.engine"}
    facade = tmp_path / "f.py"
    facade.write_text("from harness import run_case\n", encoding="utf-8")
    assert imported_modules(facade) == {"harness"} and layer_of("harness") == "facade"
    fake = dict(MODULES)
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("from harness.fake.b import g\n", encoding="utf-8")
    b.write_text('F = "harness.fake.a:f"\n', encoding="utf-8")
    fake.update({"harness.fake.a": a, "harness.fake.b": b})
    monkeypatch.setattr(sys.modules[__name__], "MODULES", fake)
    assert ["harness.fake.a", "harness.fake.b"] in cycles()


def test_every_layer_is_placed():
    layers = {layer_of(m) for m in MODULES} - SHARED
    assert layers <= set(RANK), sorted(layers - set(RANK))


def test_importing_the_core_loads_nothing_else():
    """At run time too: the core's modules import no other layer and none of the heavy libraries."""
    code = (
        "import sys\n"
        "import harness.core.geometry, harness.core.controller, harness.core.metrics, harness.core.pursuit\n"
        "bad = [m for m in sys.modules if m.startswith('harness.') and not m.startswith(('harness.core', 'harness._version'))]\n"
        "bad += [m for m in ('mujoco', 'fmpy', 'yaml', 'jsonschema', 'rich', 'matplotlib', 'pytest') if m in sys.modules]\n"
        "print(','.join(sorted(bad)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_nothing_inside_the_package_imports_the_facade():
    """`harness/__init__.py` names every layer: a module importing it would import them all."""
    importers = sorted(m for m, p in MODULES.items() if m != "harness" and "harness" in imported_modules(p))
    assert importers == []


def test_importing_the_facade_loads_nothing_else():
    """`import harness` loads the version alone; a public name loads its own module when first used."""
    code = (
        "import sys\n"
        "import harness\n"
        "print(','.join(sorted(m for m in sys.modules if m.startswith('harness'))))\n"
        "print(','.join(m for m in ('numpy', 'yaml', 'mujoco', 'pandas', 'rich', 'pytest') if m in sys.modules))\n"
        "harness.load_case\n"
        "print('harness.sim' in sys.modules, 'harness.cases.loader' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out == ["harness,harness._version", "", "False True"]


def test_importing_the_loader_loads_no_runner_plant_model_or_output():
    code = (
        "import sys\n"
        "import harness.cases.loader\n"
        "above = ('harness.plants', 'harness.backends', 'harness.sim', 'harness.fmu', 'harness.analysis',\n"
        "         'harness.output', 'harness.cli')\n"
        "print(','.join(sorted(m for m in sys.modules if m.startswith(above))))\n"
        "print('mujoco' in sys.modules, 'fmpy' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out == ["", "False False"]


def test_a_sweep_or_a_falsification_never_picks_an_engine():
    """`sim.engine.engine_for` is the one place that chooses batch or scalar: nothing else
    calls the batch engine's `supports`."""
    callers = [m for m, p in MODULES.items() if "supports(" in p.read_text(encoding="utf-8") and m != "harness.sim.batch"]
    assert callers == ["harness.sim.engine"]
