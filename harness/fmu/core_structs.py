"""The C core's structs (`fmu/src/tfl_core.h`) as ctypes Structures read from the header, and the
TflParams of a `ControllerParams`.

The header is the one declaration: `structures` parses each `typedef struct { ... } Name;` of a
C text (its fields, their C types, their order) into a ctypes Structure, so a field added to
TflParams is in `TflParams` here with nothing written in Python. A C type the parser does not
know (anything but double, int, long, a struct declared before it, pointers and arrays of
these) is refused with the struct's and the field's name: the mirror is never guessed.
`tests/test_core_structs.py` holds the Structures' sizes and offsets to the C compiler's.

A TflParams field is the `ControllerParams` field of the same name, converted by `_TO_C`
where C holds it otherwise (the corner strategy's name as its TflCorner code, an unsaturated
omega_max as 0), so that `tfl_params` needs no new line for a new parameter; `disagreements`
lists what the Python names (ControllerParams, SupervisorState, `_TO_C`) and the header's
structs do not share.
"""

from __future__ import annotations

import ast
import ctypes
import dataclasses
import operator
import re
from collections.abc import Callable, Mapping, Sequence
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np

from harness.core.controller import CORNER_STRATEGIES, ControllerParams, SupervisorState
from harness.paths import data_path

#: The C core's header, the one declaration of its structs.
CORE_HEADER = data_path("fmu") / "src" / "tfl_core.h"
#: ctypes' scalar type of each C type the parser knows (LP64: long is 64 bits, as numpy's int64).
C_SCALARS: dict[str, type] = {"double": ctypes.c_double, "int": ctypes.c_int, "long": ctypes.c_long}


class HeaderError(ValueError):
    """A C text the parser cannot mirror: the message names the struct and the field."""


def strip_comments(text: str) -> str:
    return re.sub(r"//[^\n]*", "", re.sub(r"/\*.*?\*/", " ", text, flags=re.DOTALL))


def c_defines(text: str) -> dict[str, int]:
    """The integer `#define NAME value` lines of a C text."""
    return {m[1]: int(m[2]) for m in re.finditer(r"^#define\s+(\w+)\s+(-?\d+)\s*$", strip_comments(text), re.MULTILINE)}


_OPERATORS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.FloorDiv: operator.floordiv}


def _array_size(expression: str, defines: Mapping[str, int], where: str) -> int:
    """An array size: an integer expression of integers, #defined names, + - * and parentheses."""

    def value(node: ast.AST) -> int:
        if isinstance(node, ast.Constant) and type(node.value) is int:
            return node.value
        if isinstance(node, ast.Name) and node.id in defines:
            return defines[node.id]
        if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](value(node.left), value(node.right))
        raise HeaderError(f"{where}: cannot evaluate the array size {expression!r}")

    try:
        tree = ast.parse(expression.replace("/", "//"), mode="eval")
    except SyntaxError:
        raise HeaderError(f"{where}: cannot evaluate the array size {expression!r}") from None
    size = value(tree.body)
    if size <= 0:
        raise HeaderError(f"{where}: array size {expression!r} is {size}")
    return size


def parse_structs(text: str, defines: Mapping[str, int] | None = None) -> dict[str, list[tuple[str, str]]]:
    """Each `typedef struct { ... } Name;` of a C text: its fields in order, (name, C type), the
    type spelled `double`, `long*` (const dropped: it changes no layout), `TflSegment[63]` (the
    size evaluated with the text's integer #defines and `defines`)."""
    text = strip_comments(text)
    names = {**(defines or {}), **c_defines(text)}
    out: dict[str, list[tuple[str, str]]] = {}
    for body, struct in re.findall(r"typedef\s+struct\s*\{([^{}]*)\}\s*(\w+)\s*;", text):
        fields = []
        for declaration in filter(None, (d.strip() for d in body.split(";"))):
            match = re.fullmatch(r"((?:const\s+)?\w+)\s+(.+)", declaration, re.DOTALL)
            if not match:
                raise HeaderError(f"{struct}: cannot read the declaration {declaration!r}")
            base = match[1].replace("const", "").strip()
            for declarator in match[2].split(","):
                part = re.fullmatch(r"\s*(?:const\s+)?(\*?)\s*(?:const\s+)?(\w+)\s*(?:\[([^\]]+)\])?\s*", declarator)
                if not part:
                    raise HeaderError(f"{struct}: cannot read the declarator {declarator.strip()!r}")
                ctype = base + part[1]
                if part[3]:
                    ctype += f"[{_array_size(part[3], names, f'{struct}.{part[2]}')}]"
                fields.append((part[2], ctype))
        if struct in out:
            raise HeaderError(f"{struct}: declared twice")
        out[struct] = fields
    return out


def _ctype(spelling: str, known: Mapping[str, type], where: str) -> type:
    match = re.fullmatch(r"(\w+)(\*?)(?:\[(\d+)\])?", spelling)
    base = match and (C_SCALARS.get(match[1]) or known.get(match[1]))
    if base is None:
        kinds = ", ".join([*C_SCALARS, *known])
        raise HeaderError(f"{where}: C type {spelling!r} is not one the mirror knows ({kinds}, pointers and arrays of them)")
    if match[2]:
        base = ctypes.POINTER(base)
    if match[3]:
        base = base * int(match[3])
    return base


def structures(
    text: str,
    defines: Mapping[str, int] | None = None,
    known: Mapping[str, type[ctypes.Structure]] | None = None,
    module: str = __name__,
) -> dict[str, type[ctypes.Structure]]:
    """The ctypes Structure of each struct of a C text (`parse_structs`), by its C name: a field's
    type a C scalar the parser knows, a struct declared before it in the text or in `known`, a
    pointer to one or an array of them; HeaderError naming the struct and field otherwise.
    `module` is where the caller binds them (the classes' __module__, for pickle and repr)."""
    out: dict[str, type[ctypes.Structure]] = {}
    for name, fields in parse_structs(text, defines).items():
        scope = {**(known or {}), **out}
        members = [(field, _ctype(ctype, scope, f"{name}.{field}")) for field, ctype in fields]
        out[name] = type(name, (ctypes.Structure,), {"_fields_": members, "__module__": module})
    return out


def ctypes_spelling(ctype) -> str:
    """A ctypes type in parse_structs' spelling (the inverse of the mapping `structures` applies)."""
    for name, scalar in C_SCALARS.items():
        if ctype is scalar:
            return name
    if issubclass(ctype, ctypes._Pointer):
        return ctypes_spelling(ctype._type_) + "*"
    if issubclass(ctype, ctypes.Array):
        return f"{ctypes_spelling(ctype._type_)}[{ctype._length_}]"
    if issubclass(ctype, ctypes.Structure):
        return ctype.__name__
    raise TypeError(f"no C spelling for {ctype!r}")


def read_core(header: Path = CORE_HEADER) -> tuple[dict[str, type[ctypes.Structure]], dict[str, int]]:
    """The Structures and the integer #defines of the core's header."""
    text = header.read_text(encoding="utf-8")
    return structures(text), c_defines(text)


#: Every struct of tfl_core.h, by its C name, and its integer #defines.
STRUCTS, DEFINES = read_core()
TflSegment = STRUCTS["TflSegment"]
TflPath = STRUCTS["TflPath"]
TflParams = STRUCTS["TflParams"]
TflSupervisor = STRUCTS["TflSupervisor"]
TflOutput = STRUCTS["TflOutput"]
#: TFL_MAX_WAYPOINTS: the most waypoints a TflPath holds.
MAX_WAYPOINTS = DEFINES["TFL_MAX_WAYPOINTS"]

#: TflParams fields that C holds otherwise than ControllerParams: how to convert the value.
_TO_C: dict[str, Callable[[Any], Any]] = {
    "corner": CORNER_STRATEGIES.index,  # the TflCorner code
    "omega_max": lambda value: 0.0 if value is None else value,  # 0: unsaturated
}
#: TflParams fields that are not ControllerParams fields (none: each is the field of its name).
NOT_CONTROLLER_FIELDS: tuple[str, ...] = ()
#: ControllerParams fields TflParams does not hold: the period is the step h of every call
#: (tfl_control_step's argument), not a parameter of the law.
NOT_TFL_PARAMS: tuple[str, ...] = ("period",)


def field_names(struct: type[ctypes.Structure]) -> tuple[str, ...]:
    return tuple(name for name, _ in struct._fields_)


def disagreements(
    structs: Mapping[str, type[ctypes.Structure]] | None = None,
    params: type = ControllerParams,
    supervisor: type = SupervisorState,
) -> list[str]:
    """What the Python side names that the header's structs do not hold, and the other way
    round (empty: nothing): ControllerParams against TflParams (by name, beside
    NOT_TFL_PARAMS and NOT_CONTROLLER_FIELDS), SupervisorState against TflSupervisor (by
    name and order), the fields `_TO_C` converts."""
    structs = STRUCTS if structs is None else structs
    problems = [f"tfl_core.h: no struct {name}" for name in ("TflParams", "TflSupervisor") if name not in structs]
    if problems:
        return problems
    c_params = set(field_names(structs["TflParams"]))
    python = {f.name for f in dataclasses.fields(params)}
    problems += [f"TflParams.{n}: no field of {params.__name__}" for n in sorted(c_params - python - set(NOT_CONTROLLER_FIELDS))]
    problems += [f"{params.__name__}.{n}: no field of TflParams" for n in sorted(python - c_params - set(NOT_TFL_PARAMS))]
    problems += [f"_TO_C converts {n}: no field of TflParams" for n in sorted(set(_TO_C) - c_params)]
    c_state = list(field_names(structs["TflSupervisor"]))
    state = [f.name for f in dataclasses.fields(supervisor)]
    if state != c_state:
        problems.append(f"{supervisor.__name__} {state} != TflSupervisor {c_state}")
    return problems


def _to_c(name: str, value: Any) -> Any:
    convert = _TO_C.get(name)
    return value if convert is None else convert(value)


_FIELDS = field_names(TflParams)


def tfl_params(params: ControllerParams) -> TflParams:
    """The TflParams of `params`: each field the ControllerParams field of its name (see `_TO_C`)."""
    return TflParams(**{name: _to_c(name, getattr(params, name)) for name in _FIELDS})


#: An array of TflParams as numpy holds it: the Structure's own layout (its fields, offsets, size).
TFL_PARAMS_DTYPE = np.dtype(TflParams)


def tfl_params_array(params: Sequence[ControllerParams]) -> np.ndarray:
    """The TflParams of each of `params`, in order, as an array of TFL_PARAMS_DTYPE (`tfl_params`
    each, filled a field at a time: a fifth of the time of a ctypes array of Structures)."""
    out = np.zeros(len(params), TFL_PARAMS_DTYPE)
    for name in _FIELDS:
        column = list(map(attrgetter(name), params))
        convert = _TO_C.get(name)
        out[name] = column if convert is None else list(map(convert, column))
    return out
