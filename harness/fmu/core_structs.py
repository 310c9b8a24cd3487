"""The C core's structs (`fmu/src/tfl_core.h`) as ctypes Structures read from the header, and the
TflParams of a `ControllerParams`.

The header is the one declaration: `harness.clib.structures` parses each `typedef struct { ... }
Name;` of a C text (its fields, their C types, their order) into a ctypes Structure, so a field
added to TflParams is in `TflParams` here with nothing written in Python. A C type the parser
does not know is refused with the struct's and the field's name: the mirror is never guessed.
`tests/test_core_structs.py` holds the Structures' sizes and offsets to the C compiler's.

A TflParams field is the `ControllerParams` field of the same name, converted by `_TO_C`
where C holds it otherwise (the corner strategy's name as its TflCorner code, an unsaturated
omega_max as 0), so that `tfl_params` needs no new line for a new parameter; `disagreements`
lists what the Python names (ControllerParams, SupervisorState, `_TO_C`) and the header's
structs do not share.
"""

from __future__ import annotations

import ctypes
import dataclasses
from collections.abc import Callable, Mapping, Sequence
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np

from harness.clib import (  # the parser, here for the callers that name it through this module
    C_SCALARS,  # noqa: F401
    HeaderError,  # noqa: F401
    c_defines,
    ctypes_spelling,  # noqa: F401
    parse_structs,  # noqa: F401
    strip_comments,  # noqa: F401
    structures,
)
from harness.core.controller import CORNER_STRATEGIES, ControllerParams, SupervisorState
from harness.paths import data_path

#: The C core's header, the one declaration of its structs.
CORE_HEADER = data_path("fmu") / "src" / "tfl_core.h"


def read_core(header: Path = CORE_HEADER) -> tuple[dict[str, type[ctypes.Structure]], dict[str, int]]:
    """The Structures and the integer #defines of the core's header."""
    text = header.read_text(encoding="utf-8")
    return structures(text, module=__name__), c_defines(text)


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
