"""The MuJoCo Kobuki's field model in C (`fmu/src/kobuki_field.c`), as the MuJoCo plants call it.

One implementation, shared with the Kobuki FMU: the smoother, the base's kinematics, the
latency queue, the physics sub-steps, the divergence checks and mujoco-field's odometry and
gyro (numpy's SeedSequence, PCG64 and normal variates, bit for bit). It is compiled on first
use (`harness.clib.ensure_library`) against the very `libmujoco` the `mujoco` module loaded
(linked by path, found again at run time through its run path) and numpy's `libnpyrandom`;
its structs are read from `kobuki_field.h`, the one declaration. MuJoCo's model and data are
passed as the Python objects' own pointers (`MjModel._address`, `MjData._address`).
"""

from __future__ import annotations

import ctypes
import re
from pathlib import Path

import numpy as np

from harness.clib import c_defines, ensure_library, structures
from harness.errors import BackendError
from harness.paths import data_path
from harness.plants.mujoco_lib import import_mujoco

mujoco = import_mujoco()

#: The field model's header and source.
HEADER = data_path("fmu") / "src" / "kobuki_field.h"
SOURCE = HEADER.with_suffix(".c")
#: The run loop of the built-in TFL on these plants (harness.sim.closed_loop), in the same library,
#: and the TFL core it includes.
LOOP_SOURCES = tuple(data_path("fmu") / "src" / name for name in ("kobuki_loop.c", "kobuki_loop.h", "tfl_core.c", "tfl_core.h"))
_TEXT = HEADER.read_text(encoding="utf-8")
#: Every struct of kobuki_field.h, by its C name, and its integer #defines.
STRUCTS = structures(_TEXT, module=__name__)
DEFINES = c_defines(_TEXT)
KobukiFieldParams = STRUCTS["KobukiFieldParams"]
KobukiPcg64 = STRUCTS["KobukiPcg64"]
KobukiFieldCommand = STRUCTS["KobukiFieldCommand"]
KobukiFieldState = STRUCTS["KobukiFieldState"]
KobukiFieldOutput = STRUCTS["KobukiFieldOutput"]
#: The header's enumerators (KOBUKI_LEVEL_*, KOBUKI_SMOOTHER_*, KOBUKI_FIELD_* status codes) by name.
CODES = {name: int(value) for name, value in re.findall(r"\b(KOBUKI_[A-Z_]+)\s*=\s*(\d+)", _TEXT)}
LEVEL_CODES = {
    "mujoco-ideal": CODES["KOBUKI_LEVEL_IDEAL"],
    "mujoco": CODES["KOBUKI_LEVEL_MUJOCO"],
    "mujoco-field": CODES["KOBUKI_LEVEL_FIELD"],
}
SMOOTHER_CODES = {
    None: CODES["KOBUKI_SMOOTHER_NONE"],
    "kobuki_core": CODES["KOBUKI_SMOOTHER_KOBUKI_CORE"],
    "turtlebot": CODES["KOBUKI_SMOOTHER_TURTLEBOT"],
}
OK = CODES["KOBUKI_FIELD_OK"]
WARNING = CODES["KOBUKI_FIELD_WARNING"]
FLIPPED = CODES["KOBUKI_FIELD_FLIPPED"]
NOT_FINITE = CODES["KOBUKI_FIELD_NOT_FINITE"]
BEYOND = CODES["KOBUKI_FIELD_BEYOND"]
NOT_SETTLED = CODES["KOBUKI_FIELD_NOT_SETTLED"]
#: The largest seed the C side takes (a uint64_t).
MAX_SEED = 2**64 - 1

_library: ctypes.CDLL | None = None


def mujoco_library() -> Path:
    """The shared library of the `mujoco` module this process imported (the wheel's `libmujoco.so.X.Y.Z`)."""
    folder = Path(mujoco.__file__).resolve().parent
    found = sorted(folder.glob("libmujoco.so.*")) or sorted(folder.glob("libmujoco.*.dylib"))
    if not found:
        raise BackendError(f"cannot build the field model: no libmujoco beside the mujoco module in {folder}")
    return found[0]


def numpy_random() -> tuple[Path, Path]:
    """(include folder, libnpyrandom.a) of numpy's random C API, as numpy's wheel ships them."""
    include = Path(np.get_include())
    archive = Path(np.__file__).resolve().parent / "random" / "lib" / "libnpyrandom.a"
    if not (include / "numpy" / "random" / "bitgen.h").is_file() or not archive.is_file():
        raise BackendError(f"cannot build the field model: numpy's random C library is missing ({archive})")
    return include, archive


def library() -> ctypes.CDLL:
    """The compiled field model (built on first use), its functions' signatures declared."""
    global _library
    if _library is None:
        libmujoco = mujoco_library()
        include, archive = numpy_random()
        path = ensure_library(
            "kobukifield",
            [SOURCE, HEADER, *LOOP_SOURCES],
            "the field model",
            include_dirs=[libmujoco.parent / "include", include],
            libraries=[archive, libmujoco],
            rpath=[libmujoco.parent],
        )
        _library = _declare(ctypes.CDLL(str(path)))
    return _library


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    state, params, output = (ctypes.POINTER(s) for s in (KobukiFieldState, KobukiFieldParams, KobukiFieldOutput))
    pcg = ctypes.POINTER(KobukiPcg64)
    d, p = ctypes.c_double, ctypes.c_void_p
    signatures = {
        "kobuki_field_init": (ctypes.c_int, [state, params, p, ctypes.c_char_p, ctypes.c_int]),
        "kobuki_field_reset": (ctypes.c_int, [state, p, p, d, d, d]),
        "kobuki_field_period": (ctypes.c_int, [state, p, p, d, d, output]),
        "kobuki_field_output": (None, [state, p, p, output]),
        "kobuki_field_check_state": (ctypes.c_int, [state, p]),
        "kobuki_field_status_text": (ctypes.c_char_p, [ctypes.c_int]),
        "kobuki_smooth": (None, [params, d, d, ctypes.POINTER(d), ctypes.POINTER(d), d]),
        "kobuki_saturated_wheel_speeds": (None, [d, d, ctypes.POINTER(d), ctypes.POINTER(d)]),
        "kobuki_wheel_speeds": (None, [d, d, ctypes.POINTER(d), ctypes.POINTER(d)]),
        "kobuki_gyro_scale_error": (d, [d]),
        "kobuki_gyro_heading": (d, [d]),
        "kobuki_encoder_ticks": (ctypes.c_long, [d]),
        "kobuki_seed_sequence": (
            None,
            [ctypes.POINTER(ctypes.c_uint32), ctypes.c_int, ctypes.POINTER(ctypes.c_uint32), ctypes.c_int],
        ),
        "kobuki_pcg64_seed": (None, [pcg, ctypes.c_uint64]),
        "kobuki_pcg64_next": (ctypes.c_uint64, [pcg]),
        "kobuki_normal": (d, [pcg, d, d]),
        # (loop, path, params, supervisor, state, model, data, output): harness.sim.closed_loop's structs
        "kobuki_tfl_loop": (ctypes.c_int, [p, p, p, p, state, p, p, output]),
    }
    for name, (restype, argtypes) in signatures.items():
        function = getattr(lib, name)
        function.restype, function.argtypes = restype, argtypes
    return lib


def field_params(
    level: str,
    control_period: float,
    latency: float = 0.0,
    smoother=None,
    gyro_scale_error: float = 1.0,
    gyro_bias: float = 0.0,
    gyro_noise: float = 0.0,
    seed: int = 0,
) -> KobukiFieldParams:
    """The KobukiFieldParams of a level's numbers (`smoother`: a kobuki_model.Smoother or None)."""
    p = KobukiFieldParams(
        level=LEVEL_CODES[level],
        smoother=SMOOTHER_CODES[None if smoother is None else smoother.form],
        control_period=control_period,
        latency=latency,
        gyro_scale_error=gyro_scale_error,
        gyro_bias=gyro_bias,
        gyro_noise=gyro_noise,
        seed=seed,
    )
    if smoother is not None:
        for name in ("accel", "decel", "angular_accel", "angular_decel", "speed_limit", "angular_speed_limit"):
            setattr(p, name, getattr(smoother, name))
    return p
