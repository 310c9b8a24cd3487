"""The ctypes mirrors of the C structs are the C structs: field for field against the sources,
byte for byte against the C compiler, and TflParams is ControllerParams by name.

The structs of fmu/src/tfl_core.h (harness.fmu.core_structs) and tfl_batch.c's TflBatchRun
and TflBatchReduction (harness.sim.batch) are parsed from the C text (names, C types, order) and
compared with their Structures; a small C program built with the batch library's compiler and
flags prints every sizeof and offsetof, compared with ctypes'.
"""

from __future__ import annotations

import ctypes
import dataclasses
import re
import subprocess
from pathlib import Path

import pytest

from harness.core.controller import CORNER_STRATEGIES, ControllerParams
from harness.fmu import core_structs
from harness.fmu.build import C_FLAGS
from harness.paths import data_path
from harness.sim import batch

CORE_H = data_path("fmu") / "src" / "tfl_core.h"
BATCH_C = Path(batch.__file__).with_name("tfl_batch.c")
#: ctypes' scalar types by their C names (LP64: long is 64 bits, as the batch engine's int64 arrays).
C_SCALARS = {ctypes.c_double: "double", ctypes.c_int: "int", ctypes.c_long: "long"}


def _strip_comments(text: str) -> str:
    return re.sub(r"//[^\n]*", "", re.sub(r"/\*.*?\*/", " ", text, flags=re.DOTALL))


def c_defines(text: str) -> dict[str, int]:
    """The integer `#define NAME value` lines of a C text."""
    return {m[1]: int(m[2]) for m in re.finditer(r"^#define\s+(\w+)\s+(-?\d+)\s*$", _strip_comments(text), re.MULTILINE)}


def parse_structs(text: str, defines: dict[str, int] | None = None) -> dict[str, list[tuple[str, str]]]:
    """Each `typedef struct { ... } Name;` of a C text: its fields in order, (name, type), the
    type as `double`, `long*` (const dropped: it changes no layout), `TflSegment[63]` (the
    size evaluated with the text's integer #defines and `defines`)."""
    text = _strip_comments(text)
    names = {**(defines or {}), **c_defines(text)}
    out = {}
    for body, struct in re.findall(r"typedef\s+struct\s*\{([^{}]*)\}\s*(\w+)\s*;", text):
        fields = []
        for declaration in filter(None, (d.strip() for d in body.split(";"))):
            match = re.fullmatch(r"((?:const\s+)?\w+)\s+(.+)", declaration, re.DOTALL)
            assert match, f"{struct}: cannot read the declaration {declaration!r}"
            base = match[1].replace("const", "").strip()
            for declarator in match[2].split(","):
                part = re.fullmatch(r"\s*(\*?)\s*(\w+)\s*(?:\[([^\]]+)\])?\s*", declarator)
                assert part, f"{struct}: cannot read the declarator {declarator!r}"
                ctype = base + part[1]
                if part[3]:
                    size = eval(re.sub(r"[A-Za-z_]\w*", lambda m: str(names[m[0]]), part[3]), {"__builtins__": {}})
                    ctype += f"[{size}]"
                fields.append((part[2], ctype))
        out[struct] = fields
    return out


def ctypes_name(ctype) -> str:
    """A ctypes type in parse_structs' spelling."""
    if ctype in C_SCALARS:
        return C_SCALARS[ctype]
    if issubclass(ctype, ctypes._Pointer):
        return ctypes_name(ctype._type_) + "*"
    if issubclass(ctype, ctypes.Array):
        return f"{ctypes_name(ctype._type_)}[{ctype._length_}]"
    if issubclass(ctype, ctypes.Structure):
        return ctype.__name__
    raise TypeError(f"no C spelling for {ctype!r}")


def mismatches(c_structs: dict[str, list[tuple[str, str]]], mirrors: dict[str, type[ctypes.Structure]]) -> list[str]:
    """What differs between the parsed C structs and their ctypes mirrors (empty: nothing)."""
    problems = [f"{name}: no ctypes mirror" for name in c_structs if name not in mirrors]
    problems += [f"{name}: not a struct of the C text" for name in mirrors if name not in c_structs]
    for name in c_structs.keys() & mirrors.keys():
        python = [(f, ctypes_name(t)) for f, t in mirrors[name]._fields_]
        if python != c_structs[name]:
            problems.append(f"{name}: C {c_structs[name]} != ctypes {python}")
    return problems



def batch_structs_of(text: str):
    return parse_structs(text, c_defines(CORE_H.read_text(encoding="utf-8")))


BATCH_MIRRORS = {"TflBatchRun": batch.TflBatchRun, "TflBatchReduction": batch.TflBatchReduction}


def test_every_struct_of_the_core_header_is_mirrored_field_for_field():
    parsed = parse_structs(CORE_H.read_text(encoding="utf-8"))
    assert {"TflParams", "TflSupervisor", "TflSegment"} <= parsed.keys()
    assert mismatches(parsed, core_structs.STRUCTS) == []
    assert c_defines(CORE_H.read_text(encoding="utf-8"))["TFL_MAX_WAYPOINTS"] == core_structs.MAX_WAYPOINTS


def test_the_batch_engines_structs_are_mirrored_field_for_field():
    parsed = batch_structs_of(BATCH_C.read_text(encoding="utf-8"))
    assert mismatches(parsed, BATCH_MIRRORS) == []


def _renamed(text: str, old: str, new: str) -> str:
    changed = text.replace(old, new, 1)
    assert changed != text, old
    return changed


HEADER_EDITS = {
    "a field renamed": ("double rotate_speed;", "double rotate_speeds;"),
    "a field's type changed": ("int corner;", "double corner;"),
    "two fields swapped": ("double k1, k2, speed", "double k2, k1, speed"),
    "a field added": ("double omega;              /* the previous", "double omega, omega_before; /* the previous"),
    "an array resized": ("#define TFL_MAX_WAYPOINTS 64", "#define TFL_MAX_WAYPOINTS 65"),
    "a struct added": ("#endif /* TFL_CORE_H */", "typedef struct { int x; } TflMore;\n#endif"),
}


@pytest.mark.parametrize("edit", HEADER_EDITS)
def test_a_header_the_structures_do_not_mirror_is_caught(edit):
    old, new = HEADER_EDITS[edit]
    text = _renamed(CORE_H.read_text(encoding="utf-8"), old, new)
    assert mismatches(parse_structs(text), core_structs.STRUCTS) != []


def test_a_batch_struct_the_structure_does_not_mirror_is_caught():
    text = _renamed(BATCH_C.read_text(encoding="utf-8"), "long *first, *count, *after;", "long *first, *after, *count;")
    assert mismatches(batch_structs_of(text), BATCH_MIRRORS) != []
    text = _renamed(BATCH_C.read_text(encoding="utf-8"), "const long *window;", "const int *window;")
    assert mismatches(batch_structs_of(text), BATCH_MIRRORS) != []
    text = _renamed(BATCH_C.read_text(encoding="utf-8"), "const TflParams *params;", "const double *params;")
    assert mismatches(batch_structs_of(text), BATCH_MIRRORS) != []


def test_sizes_and_offsets_are_the_c_compilers(tmp_path):
    """sizeof and every offsetof, as the batch library's compiler and flags lay them out."""
    mirrors = {**core_structs.STRUCTS, **BATCH_MIRRORS}
    lines = []
    for name, struct in mirrors.items():
        lines.append(f'    printf("{name} %zu\\n", sizeof({name}));')
        lines += [f'    printf("{name}.{f} %zu\\n", offsetof({name}, {f}));' for f, _ in struct._fields_]
    probe = tmp_path / "probe.c"
    probe.write_text(
        "#include <stddef.h>\n#include <stdio.h>\n"
        f'#include "{BATCH_C}"\n'  # the batch structs are declared there; it includes the core
        "int main(void) {\n" + "\n".join(lines) + "\n    return 0;\n}\n",
        encoding="utf-8",
    )
    exe = tmp_path / "probe"
    cmd = [batch._compiler(), *batch._EXTRA_FLAGS.split(), *C_FLAGS.split(), "-std=c99", f"-I{CORE_H.parent}"]
    subprocess.run([*cmd, str(probe), "-lm", "-o", str(exe)], check=True, capture_output=True, text=True)
    printed = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    c_layout = dict(line.split() for line in printed.splitlines())
    python = {}
    for name, struct in mirrors.items():
        python[name] = str(ctypes.sizeof(struct))
        python.update({f"{name}.{f}": str(getattr(struct, f).offset) for f, _ in struct._fields_})
    assert python == c_layout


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
    text = _strip_comments(CORE_H.read_text(encoding="utf-8"))
    codes = {m[1].lower(): int(m[2]) for m in re.finditer(r"TFL_CORNER_(\w+)\s*=\s*(\d+)", text)}
    assert {name: codes[name] for name in CORNER_STRATEGIES} == {name: i for i, name in enumerate(CORNER_STRATEGIES)}
    assert codes["count"] == len(CORNER_STRATEGIES)
