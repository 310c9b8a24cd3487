"""The ctypes Structures of the C structs are the C structs: read from the sources by one
parser that refuses what it does not know, byte for byte against the C compiler, and the Python
names beside them (ControllerParams, SupervisorState, the FMU's variable table) held to them.

The structs of fmu/src/tfl_core.h (harness.fmu.core_structs) and tfl_batch.c's TflBatchRun
and TflBatchReduction (harness.sim.batch) are Structures built from the C text; a small C
program built with the batch library's compiler and flags prints every sizeof and offsetof,
compared with ctypes'. A header the Python side does not follow (a field ControllerParams or
the table lacks, a type the table does not give it, a C type the parser does not know) is
caught.
"""

from __future__ import annotations

import ctypes
import dataclasses
import re
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import pytest

from harness.core.controller import CORNER_STRATEGIES, ControllerParams, SupervisorState
from harness.fmu import core_structs
from harness.fmu.build import C_FLAGS
from harness.fmu.core_structs import HeaderError, c_defines, ctypes_spelling, disagreements, parse_structs, structures
from harness.fmu.model import MODELS, struct_parameters
from harness.paths import data_path
from harness.sim import batch

CORE_H = data_path("fmu") / "src" / "tfl_core.h"
BATCH_C = Path(batch.__file__).with_name("tfl_batch.c")
BATCH_MIRRORS = {"TflBatchRun": batch.TflBatchRun, "TflBatchReduction": batch.TflBatchReduction}


def spelled(mirrors: dict[str, type[ctypes.Structure]]) -> dict[str, list[tuple[str, str]]]:
    return {name: [(f, ctypes_spelling(t)) for f, t in struct._fields_] for name, struct in mirrors.items()}


def test_every_struct_of_the_core_header_is_a_structure_field_for_field():
    parsed = parse_structs(CORE_H.read_text(encoding="utf-8"))
    assert {"TflParams", "TflSupervisor", "TflSegment", "TflPath", "TflOutput"} <= parsed.keys()
    assert spelled(core_structs.STRUCTS) == parsed
    assert c_defines(CORE_H.read_text(encoding="utf-8"))["TFL_MAX_WAYPOINTS"] == core_structs.MAX_WAYPOINTS
    # the names the rest of the harness binds are those Structures
    assert core_structs.TflParams is core_structs.STRUCTS["TflParams"]
    assert batch.TflBatchRun._fields_[4] == ("params", ctypes.POINTER(core_structs.TflParams))


def test_the_batch_engines_structs_are_structures_field_for_field():
    parsed = parse_structs(BATCH_C.read_text(encoding="utf-8"), core_structs.DEFINES)
    assert spelled(BATCH_MIRRORS) == parsed


def _renamed(text: str, old: str, new: str) -> str:
    changed = text.replace(old, new, 1)
    assert changed != text, old
    return changed


UNKNOWN_TYPES = {
    "float": ("int corner;", "float corner;"),
    "unsigned": ("int corner;", "unsigned corner;"),
    "an enum's type": ("int corner;", "TflCorner corner;"),
    "char array": ("int corner;", "char corner[8];"),
    "a struct declared after": ("int corner;", "TflSupervisor corner;"),
}


@pytest.mark.parametrize("edit", UNKNOWN_TYPES)
def test_a_c_type_the_parser_does_not_know_is_refused_naming_the_field(edit):
    text = _renamed(CORE_H.read_text(encoding="utf-8"), *UNKNOWN_TYPES[edit])
    with pytest.raises(HeaderError, match=r"TflParams\.corner: C type .* is not one the mirror knows"):
        structures(text)


def test_an_array_size_the_parser_cannot_evaluate_is_refused():
    text = CORE_H.read_text(encoding="utf-8")
    for size in ("TFL_NO_SUCH - 1", "sizeof(double)", "TFL_MAX_WAYPOINTS - 64"):
        with pytest.raises(HeaderError, match=r"TflPath\.seg: "):
            structures(_renamed(text, "seg[TFL_MAX_WAYPOINTS - 1]", f"seg[{size}]"))


def _header_problems(text: str, tmp_path: Path) -> list[str]:
    """What the Python side reports of a core header `text`: the Structures' disagreements with
    ControllerParams and SupervisorState, and the FMU table's (staging refuses it)."""
    problems = disagreements(structures(text))
    (tmp_path / "src").mkdir(exist_ok=True)
    (tmp_path / "src" / "tfl_core.h").write_text(text, encoding="utf-8")
    try:
        struct_parameters(replace(MODELS["TFLController"], source_root=tmp_path))
    except ValueError as exc:
        problems.append(str(exc))
    return problems


def test_the_shipped_header_and_the_python_side_agree(tmp_path):
    assert _header_problems(CORE_H.read_text(encoding="utf-8"), tmp_path) == []


HEADER_EDITS = {
    "a field renamed": ("double rotate_speed;", "double rotate_speeds;"),
    "a field's type changed": ("int corner;", "double corner;"),
    "a field added": ("double rotate_until_deg;", "double rotate_until_deg, brake;"),
    "a field removed": ("double rotate_accel;", ""),
    "a supervisor field added": ("double omega;              /* the previous", "double omega, omega_before; /* the previous"),
    "two supervisor fields swapped": ("int active;", "int turning_;"),
}


@pytest.mark.parametrize("edit", HEADER_EDITS)
def test_a_header_the_python_side_does_not_follow_is_caught(edit, tmp_path):
    text = _renamed(CORE_H.read_text(encoding="utf-8"), *HEADER_EDITS[edit])
    assert _header_problems(text, tmp_path) != []


def test_python_naming_a_field_the_header_lacks_is_caught(monkeypatch):
    extra = dataclasses.make_dataclass("ControllerParams", [("brake", float, 0.0)], bases=(ControllerParams,), frozen=True)
    assert disagreements(params=extra) == ["ControllerParams.brake: no field of TflParams"]
    state = dataclasses.make_dataclass("SupervisorState", [("since", float, 0.0)], bases=(SupervisorState,))
    assert disagreements(supervisor=state) != []
    monkeypatch.setitem(core_structs._TO_C, "omega_limit", float)
    assert disagreements() == ["_TO_C converts omega_limit: no field of TflParams"]


def test_a_table_parameter_that_is_no_field_and_not_the_models_own_is_refused():
    spec = MODELS["TFLController"]
    with pytest.raises(ValueError, match="n_waypoints: no field of TflParams"):
        struct_parameters(replace(spec, own_parameters=("wp_x", "wp_y")))
    bad = tuple(replace(v, type="Integer") if v.name == "k1" else v for v in spec.variables)
    with pytest.raises(ValueError, match="TflParams.k1: C type double, but the table's k1 is Integer"):
        struct_parameters(replace(spec, variables=bad))


def test_the_layout_of_a_header_is_the_c_compilers(tmp_path):
    """An edited header (fields added, an array resized) is mirrored as the compiler lays it out:
    the Structures follow the header, not a copy of it."""
    text = CORE_H.read_text(encoding="utf-8")
    text = _renamed(text, "double rotate_until_deg;", "double rotate_until_deg; int flag; long count; double brake;")
    text = _renamed(text, "#define TFL_MAX_WAYPOINTS 64", "#define TFL_MAX_WAYPOINTS 65")
    folder = tmp_path / "src"
    shutil.copytree(CORE_H.parent, folder)
    (folder / "tfl_core.h").write_text(text, encoding="utf-8")
    mirrors = structures(text)
    assert [f for f, _ in mirrors["TflParams"]._fields_][-3:] == ["flag", "count", "brake"]
    assert mirrors["TflPath"].seg.size == 64 * ctypes.sizeof(mirrors["TflSegment"])
    assert compiled_layout(mirrors, '#include "tfl_core.h"\n', folder, tmp_path) == ctypes_layout(mirrors)


def ctypes_layout(mirrors) -> dict[str, str]:
    python = {}
    for name, struct in mirrors.items():
        python[name] = str(ctypes.sizeof(struct))
        python.update({f"{name}.{f}": str(getattr(struct, f).offset) for f, _ in struct._fields_})
    return python


def compiled_layout(mirrors, include: str, include_dir: Path, tmp_path: Path) -> dict[str, str]:
    """sizeof and every offsetof of `mirrors`' structs, as the batch library's compiler and flags lay them out."""
    lines = []
    for name, struct in mirrors.items():
        lines.append(f'    printf("{name} %zu\\n", sizeof({name}));')
        lines += [f'    printf("{name}.{f} %zu\\n", offsetof({name}, {f}));' for f, _ in struct._fields_]
    probe = tmp_path / "probe.c"
    probe.write_text(
        "#include <stddef.h>\n#include <stdio.h>\n" + include + "int main(void) {\n" + "\n".join(lines) + "\n    return 0;\n}\n",
        encoding="utf-8",
    )
    exe = tmp_path / "probe"
    cmd = [batch._compiler(), *batch._EXTRA_FLAGS.split(), *C_FLAGS.split(), "-std=c99", f"-I{include_dir}"]
    subprocess.run([*cmd, str(probe), "-lm", "-o", str(exe)], check=True, capture_output=True, text=True)
    printed = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    return dict(line.split() for line in printed.splitlines())


def test_sizes_and_offsets_are_the_c_compilers(tmp_path):
    """sizeof and every offsetof, as the batch library's compiler and flags lay them out."""
    mirrors = {**core_structs.STRUCTS, **BATCH_MIRRORS}
    # the batch structs are declared in tfl_batch.c; it includes the core
    assert compiled_layout(mirrors, f'#include "{BATCH_C}"\n', CORE_H.parent, tmp_path) == ctypes_layout(mirrors)


def test_tfl_params_fields_are_controller_params_fields_by_name():
    tfl = {name for name, _ in core_structs.TflParams._fields_}
    controller = {f.name for f in dataclasses.fields(ControllerParams)}
    assert tfl - controller == set(core_structs.NOT_CONTROLLER_FIELDS)
    assert controller - tfl == set(core_structs.NOT_TFL_PARAMS)


def test_tfl_params_takes_each_field_by_name_and_converts_corner_and_omega_max():
    params = ControllerParams(
        k1=1.5,
        k2=3.25,
        speed=0.4,
        switch_radius=0.2,
        period=0.02,
        omega_max=None,
        corner="arc",
        rotate_above_deg=60.0,
        rotate_speed=1.1,
        rotate_accel=2.5,
        rotate_until_deg=12.5,
    )
    got = core_structs.tfl_params(params)
    assert got.omega_max == 0.0 and got.corner == 2
    for name, _ in core_structs.TflParams._fields_:
        if name not in ("omega_max", "corner"):
            assert getattr(got, name) == getattr(params, name), name
    assert core_structs.tfl_params(dataclasses.replace(params, omega_max=2.0)).omega_max == 2.0
    others = [params, dataclasses.replace(params, corner="rotate", omega_max=1.25, k1=0.5)]
    many = core_structs.tfl_params_array(others)
    assert many.dtype.itemsize == ctypes.sizeof(core_structs.TflParams)
    for row, one in zip(many, others):  # the array holds tfl_params of each, field for field
        single = core_structs.tfl_params(one)
        assert {name: row[name] for name in many.dtype.names} == {name: getattr(single, name) for name in many.dtype.names}
    # and in the Structure's layout: C reads it as an array of TflParams
    as_c = ctypes.cast(many.ctypes.data, ctypes.POINTER(core_structs.TflParams))
    assert (as_c[1].corner, as_c[1].omega_max, as_c[1].k1) == (1, 1.25, 0.5)


def test_the_corner_codes_are_the_strategies_indices():
    text = core_structs.strip_comments(CORE_H.read_text(encoding="utf-8"))
    codes = {m[1].lower(): int(m[2]) for m in re.finditer(r"TFL_CORNER_(\w+)\s*=\s*(\d+)", text)}
    assert {name: codes[name] for name in CORNER_STRATEGIES} == {name: i for i, name in enumerate(CORNER_STRATEGIES)}
    assert codes["count"] == len(CORNER_STRATEGIES)
