"""The C core's structs (`fmu/src/tfl_core.h`) as ctypes Structures, and the TflParams of a
`ControllerParams`.

The same fields, C types and order as the header; `tests/test_core_structs.py` parses the
header and checks each Structure against it, and its sizes and offsets against the C
compiler's. A TflParams field is the `ControllerParams` field of the same name, converted by
`_TO_C` where C holds it otherwise (the corner strategy's name as its TflCorner code, an
unsaturated omega_max as 0), so that `tfl_params` needs no new line for a new parameter.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence
from operator import attrgetter
from typing import Any

import numpy as np

from harness.core.controller import CORNER_STRATEGIES, ControllerParams

#: TFL_MAX_WAYPOINTS: the most waypoints a TflPath holds.
MAX_WAYPOINTS = 64


class TflSegment(ctypes.Structure):
    _fields_ = [
        ("ex", ctypes.c_double),
        ("ey", ctypes.c_double),
        ("length", ctypes.c_double),
        ("mx", ctypes.c_double),
        ("my", ctypes.c_double),
        ("vx", ctypes.c_double),
        ("vy", ctypes.c_double),
        ("d", ctypes.c_double),
        ("n", ctypes.c_double),
    ]


class TflPath(ctypes.Structure):
    _fields_ = [("n_segments", ctypes.c_int), ("seg", TflSegment * (MAX_WAYPOINTS - 1))]


class TflParams(ctypes.Structure):
    _fields_ = [
        ("k1", ctypes.c_double),
        ("k2", ctypes.c_double),
        ("speed", ctypes.c_double),
        ("switch_radius", ctypes.c_double),
        ("omega_max", ctypes.c_double),
        ("corner", ctypes.c_int),
        ("rotate_above_deg", ctypes.c_double),
        ("rotate_speed", ctypes.c_double),
        ("rotate_accel", ctypes.c_double),
        ("rotate_until_deg", ctypes.c_double),
    ]


class TflSupervisor(ctypes.Structure):
    _fields_ = [
        ("active", ctypes.c_int),
        ("goal_reached", ctypes.c_int),
        ("checked", ctypes.c_int),
        ("turning", ctypes.c_int),
        ("omega", ctypes.c_double),
    ]


class TflOutput(ctypes.Structure):
    _fields_ = [
        ("v", ctypes.c_double),
        ("omega", ctypes.c_double),
        ("xi1", ctypes.c_double),
        ("active", ctypes.c_int),
        ("goal_reached", ctypes.c_int),
    ]


#: Every struct of tfl_core.h, by its C name.
STRUCTS: dict[str, type[ctypes.Structure]] = {s.__name__: s for s in (TflSegment, TflPath, TflParams, TflSupervisor, TflOutput)}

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

_FIELDS = tuple(name for name, _ in TflParams._fields_)


def _to_c(name: str, value: Any) -> Any:
    convert = _TO_C.get(name)
    return value if convert is None else convert(value)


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
