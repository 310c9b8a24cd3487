"""The FMU back-ends: the controller as an FMI 2.0 or FMI 3.0 co-simulation FMU, via fmpy.

The FMU is found at `<dir>/fmi<v>/TFLController.fmu`, `<dir>` the folder passed in
(`fmu_directory`), else `$TFL_HARNESS_FMU_DIR`, else `<repo>/build/fmu` in a checkout or the
user's cache for a wheel, and built there when missing (`harness.fmu.build.ensure_fmu`).
The communication step is the run loop's period, passed in (`period`).
Set-up goes through fmpy's FMU2Slave / FMU3Slave. Each control step is five FMI calls (set the
pose, doStep, get the command, the active segment, the goal flag) made in one ctypes call by a
tiny C stepper (`fmu_step.c`, compiled on first use like the batch engine), which calls the
FMU's exported functions and returns the worst status; without a C compiler the same five calls
are made from Python, bare ctypes calls with arrays prepared once (about twice the cost).
"""

from __future__ import annotations

import atexit
import ctypes
import shutil
from ctypes import addressof, byref, c_bool, c_double, c_int, c_int32, c_size_t, c_uint, c_uint32, c_void_p
from pathlib import Path
from typing import TYPE_CHECKING

from harness.errors import BackendError
from harness.fmu.build import ensure_fmu, ensure_library
from harness.fmu.model import check_case_fits, controller_parameters

if TYPE_CHECKING:
    from harness.cases.loader import Case

MODEL = "TFLController"
_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

# One extraction per built FMU and process: (path, mtime) -> (model description, unzip dir).
_EXTRACTED: dict[tuple[str, float], tuple[object, str]] = {}


def _cleanup() -> None:
    for _, unzipdir in _EXTRACTED.values():
        shutil.rmtree(unzipdir, ignore_errors=True)
    _EXTRACTED.clear()


atexit.register(_cleanup)


class FmuStep(ctypes.Structure):
    """The C stepper's FmuStep (fmu_step.c): the FMU's functions, the value references, the step's
    inputs and outputs."""

    _fields_ = [
        ("instance", c_void_p),
        ("set_pose", c_void_p),
        ("do_step", c_void_p),
        ("get_command", c_void_p),
        ("get_active", c_void_p),
        ("get_goal", c_void_p),
        ("pose_vr", c_uint32 * 3),
        ("command_vr", c_uint32 * 3),
        ("active_vr", c_uint32),
        ("goal_vr", c_uint32),
        ("h", c_double),
        ("pose", c_double * 3),
        ("command", c_double * 3),
        ("active", c_int32),
        ("goal", c_int32),
        ("last_successful_time", c_double),
    ]


_STEPPER_SOURCE = Path(__file__).resolve().parent / "fmu_step.c"
_stepper: ctypes.CDLL | BackendError | None = None


def load_stepper() -> ctypes.CDLL:
    """The compiled C stepper, built on first use; BackendError (remembered for the process) when
    it cannot be built, e.g. without a C compiler."""
    global _stepper
    if _stepper is None:
        try:
            lib = ctypes.CDLL(str(ensure_library("tflfmustep", [_STEPPER_SOURCE], "the FMU stepper")))
        except (BackendError, OSError) as exc:
            _stepper = exc if isinstance(exc, BackendError) else BackendError(f"cannot load the FMU stepper: {exc}")
        else:
            layout = (ctypes.c_size_t * 5)()
            lib.fmu_step_layout(layout)
            fields = ("pose", "command", "active", "last_successful_time")
            ours = [ctypes.sizeof(FmuStep)] + [getattr(FmuStep, f).offset for f in fields]
            if list(layout) != ours:  # a bug, not a missing tool: the two definitions differ
                raise BackendError(f"fmu_step.c's FmuStep (layout {list(layout)}) is not FmuStep of {__name__} ({ours})")
            _stepper = lib
    if isinstance(_stepper, BackendError):
        raise _stepper
    return _stepper


def load_fmu(path: Path):
    """(model description, unzip directory) of the FMU at `path`, extracted once per process."""
    from fmpy import extract, read_model_description

    key = (str(path), path.stat().st_mtime)
    if key not in _EXTRACTED:
        try:
            md = read_model_description(str(path), validate=False)
            _EXTRACTED[key] = (md, extract(str(path)))
        except Exception as exc:  # fmpy raises bare Exceptions for broken archives
            raise BackendError(f"cannot read the FMU {path}: {exc}") from exc
    return _EXTRACTED[key]


def open_slave(fmi_version: int, unzipdir: str, md, on_message, instance_name: str):
    """fmpy's FMU2Slave / FMU3Slave of the extracted FMU, every log message passed to
    `on_message(status, message)`. `slave.instantiate_again()` makes an instance, again after the last
    one was freed with the bare fmi2FreeInstance / fmi3FreeInstance: fmpy's freeInstance
    also unloads the library."""
    co = md.coSimulation
    kwargs = dict(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=co.modelIdentifier, instanceName=instance_name)
    if fmi_version == 2:
        from fmpy import calloc, free
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        slave = FMU2Slave(**kwargs)
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: on_message(status, message))
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        slave.instantiate_again = lambda: slave.instantiate(callbacks=cb)  # cb lives as long as the slave
    else:
        from fmpy.fmi3 import FMU3Slave

        slave = FMU3Slave(**kwargs)

        def log_message(env, status, category, message):
            on_message(status, message)

        slave.instantiate_again = lambda: slave.instantiate(logMessage=log_message)
    return slave


class FMUController:
    """The supervised TFL controller of the FMU, one instance per controller."""

    def __init__(
        self,
        case: Case,
        fmi_version: int,
        path: Path | None = None,
        instance_name: str = "controller",
        period: float | None = None,
        fmu_directory: Path | None = None,
        c_stepper: bool = True,
    ):
        """`c_stepper=False`: the five calls of a step from Python, as without a C compiler (the
        bench and the tests compare the two)."""
        check_case_fits(case)
        self.case = case
        self.fmi_version = fmi_version
        self._use_c_stepper = c_stepper
        self.path = Path(path) if path else ensure_fmu(fmi_version, MODEL, fmu_directory)
        self.md, self.unzipdir = load_fmu(self.path)
        self.messages: list[str] = []
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        #: The communication step: the run loop's period (mujoco-field's 50 Hz), else the case's.
        self.period = case.controller.period if period is None else float(period)
        self._slave = None
        self._k = 0
        self._open(instance_name)

    # ---------------------------------------------------------------- set-up through fmpy

    def _log(self, status: int, message: bytes | str) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        if len(self.messages) < 1000:
            self.messages.append(f"[{_STATUS[status] if 0 <= status < len(_STATUS) else status}] {text}")

    def _open(self, instance_name: str) -> None:
        from fmpy.fmi1 import FMICallException

        try:
            slave = open_slave(self.fmi_version, self.unzipdir, self.md, self._log, instance_name)
            slave.instantiate_again()
        except (FMICallException, Exception) as exc:
            raise BackendError(self._failure(f"cannot instantiate the FMI {self.fmi_version} FMU {self.path}", exc)) from exc
        self._slave = slave
        self._bind()
        self._initialize()

    def _failure(self, what: str, exc: BaseException | None = None) -> str:
        detail = "; ".join(self.messages[-3:]) or (str(exc) if exc else "")
        return f"{what}: {detail}" if detail else what

    def _initialize(self) -> None:
        """Set the case's parameters (and the inputs' start values: the initial pose) and leave
        initialization mode (after instantiate or reset)."""
        from fmpy.fmi1 import FMICallException

        slave = self._slave
        params = controller_parameters(self.case, self.fmi_version)
        s = self.case.initial_state
        reals = {n: v for n, v in params.items() if isinstance(v, float)}
        reals.update(x=s.x, y=s.y, theta=s.heading)
        ints = {n: v for n, v in params.items() if isinstance(v, int)}
        arrays = {n: v for n, v in params.items() if isinstance(v, list)}
        try:
            if self.fmi_version == 2:
                slave.setupExperiment(startTime=0.0)
                slave.enterInitializationMode()
                slave.setReal([self.vr[n] for n in reals], list(reals.values()))
                slave.setInteger([self.vr[n] for n in ints], list(ints.values()))
                slave.exitInitializationMode()
            else:
                slave.enterInitializationMode(startTime=0.0)
                slave.setFloat64([self.vr[n] for n in reals], list(reals.values()))
                slave.setFloat64([self.vr[n] for n in arrays], [v for values in arrays.values() for v in values])
                slave.setInt32([self.vr[n] for n in ints], list(ints.values()))
                slave.exitInitializationMode()
        except FMICallException as exc:
            raise BackendError(self._failure(f"the FMU refused the case {self.case.name!r}", exc)) from exc
        self._k = 0
        self._fresh = True

    def _bind(self) -> None:
        """Prepare the per-step calls: fresh function pointers without argtypes (no conversion
        per call) fed with ctypes objects built once, and the C stepper making them when it can
        be built."""
        slave, v = self._slave, self.vr
        dll = slave.dll
        prefix = "fmi2" if self.fmi_version == 2 else "fmi3"

        def raw(name):
            f = dll._FuncPtr((f"{prefix}{name}", dll))
            f.restype = c_int
            return f

        self._comp = c_void_p(slave.component)
        self._in_vr = (c_uint * 3)(v["x"], v["y"], v["theta"])
        self._in = (c_double * 3)()
        self._out_vr = (c_uint * 3)(v["v"], v["omega"], v["cross_track_error"])
        self._out = (c_double * 3)()
        self._act_vr = (c_uint * 1)(v["active_segment"])
        self._act = (c_int * 1)()
        self._goal_vr = (c_uint * 1)(v["goal_reached"])
        self._n1, self._n3 = c_size_t(1), c_size_t(3)
        self._t, self._h = c_double(0.0), c_double(self.period)
        self._set, self._do, self._get = (
            raw("SetFloat64" if prefix == "fmi3" else "SetReal"),
            raw("DoStep"),
            raw("GetFloat64" if prefix == "fmi3" else "GetReal"),
        )
        self._get_int = raw("GetInt32" if prefix == "fmi3" else "GetInteger")
        self._get_bool = raw("GetBoolean")
        if self.fmi_version == 2:
            self._goal = (c_int * 1)()
            self._no_rollback = c_int(0)
            self._do_args = (self._comp, self._t, self._h, self._no_rollback)
        else:
            self._goal = (c_bool * 1)()
            self._flags = [c_bool(False) for _ in range(3)]
            self._last = c_double(0.0)
            self._do_args = (
                self._comp,
                self._t,
                self._h,
                c_bool(False),
                byref(self._flags[0]),
                byref(self._flags[1]),
                byref(self._flags[2]),
                byref(self._last),
            )
        if self.fmi_version == 2:
            self._set_args = (self._comp, self._in_vr, self._n3, self._in)
            self._get_args = (self._comp, self._out_vr, self._n3, self._out)
            self._act_args = (self._comp, self._act_vr, self._n1, self._act)
            self._goal_args = (self._comp, self._goal_vr, self._n1, self._goal)
        else:  # FMI 3.0 adds nValues
            self._set_args = (self._comp, self._in_vr, self._n3, self._in, self._n3)
            self._get_args = (self._comp, self._out_vr, self._n3, self._out, self._n3)
            self._act_args = (self._comp, self._act_vr, self._n1, self._act, self._n1)
            self._goal_args = (self._comp, self._goal_vr, self._n1, self._goal, self._n1)
        self._stepper = None
        if self._use_c_stepper:
            try:
                self._bind_stepper()
            except BackendError:
                pass  # no C compiler: the five calls from Python (the arrays above)

    def _bind_stepper(self) -> None:
        """The C stepper's FmuStep for this instance, the FMU's functions of `_bind` in it, and
        `_in`, `_out`, `_last` as views of its inputs and outputs."""
        lib = load_stepper()
        v = self.vr
        s = FmuStep()
        s.instance = self._slave.component
        s.set_pose, s.do_step, s.get_command, s.get_active, s.get_goal = (
            ctypes.cast(f, c_void_p).value for f in (self._set, self._do, self._get, self._get_int, self._get_bool)
        )
        s.pose_vr[:] = (v["x"], v["y"], v["theta"])
        s.command_vr[:] = (v["v"], v["omega"], v["cross_track_error"])
        s.active_vr, s.goal_vr = v["active_segment"], v["goal_reached"]
        s.h = self.period
        self._step_struct = s  # owns the memory of the views below
        self._stepper = lib._FuncPtr((f"fmu_step_fmi{self.fmi_version}", lib))
        self._stepper.restype = c_int
        self._stepper_args = (c_void_p(addressof(s)), self._t)
        self._in = (c_double * 3).from_buffer(s, FmuStep.pose.offset)
        self._out = (c_double * 3).from_buffer(s, FmuStep.command.offset)
        self._active_goal = (c_int32 * 2).from_buffer(s, FmuStep.active.offset)
        self._last = c_double.from_buffer(s, FmuStep.last_successful_time.offset)

    # ---------------------------------------------------------------- the Controller protocol

    def reset(self) -> None:
        if self._fresh:
            return
        from fmpy.fmi1 import FMICallException

        try:
            self._slave.reset()
        except FMICallException as exc:
            raise BackendError(self._failure("fmiReset failed", exc)) from exc
        self._initialize()

    def step(self, x: float, y: float, theta: float) -> tuple[float, float, int, bool, float]:
        self._fresh = False
        i = self._in
        i[0] = x
        i[1] = y
        i[2] = theta
        self._t.value = self._k * self.period  # time counted in steps, never accumulated
        if self._stepper is not None:  # the five calls in one, the worst status returned
            if self._stepper(*self._stepper_args) > 1:
                raise BackendError(self._failure(f"the FMU failed at step {self._k} (pose {x!r}, {y!r}, {theta!r})"))
            self._k += 1
            o, ag = self._out, self._active_goal
            return o[0], o[1], ag[0], ag[1] == 1, o[2]
        if (
            self._set(*self._set_args) > 1
            or self._do(*self._do_args) > 1
            or self._get(*self._get_args) > 1
            or self._get_int(*self._act_args) > 1
            or self._get_bool(*self._goal_args) > 1
        ):
            raise BackendError(self._failure(f"the FMU failed at step {self._k} (pose {x!r}, {y!r}, {theta!r})"))
        self._k += 1
        o = self._out
        return o[0], o[1], self._act[0], bool(self._goal[0]), o[2]

    def fmu_time(self) -> float:
        """The FMU's own time (its last successful communication point), read from the FMU:
        FMI 2.0's fmi2GetRealStatus(fmi2LastSuccessfulTime), FMI 3.0's doStep output."""
        if self.fmi_version == 3:
            return self._last.value
        value = c_double()
        get = self._slave.dll._FuncPtr(("fmi2GetRealStatus", self._slave.dll))
        get.restype = c_int
        if get(self._comp, c_int(2), byref(value)) > 1:  # 2: fmi2LastSuccessfulTime
            raise BackendError(self._failure("fmi2GetRealStatus failed"))
        return value.value

    def close(self) -> None:
        slave, self._slave = self._slave, None
        free_slave(slave)

    def __del__(self):  # a controller dropped without close() does not leak its instance
        try:
            self.close()
        except Exception:
            pass


def free_slave(slave) -> None:
    """Terminate and free an fmpy slave (None: nothing to free): an instance in the error state
    cannot terminate, and is freed anyway."""
    if slave is None:
        return
    try:
        slave.terminate()
    except Exception:
        pass
    slave.freeInstance()


def make_fmu2_controller(case: Case, period: float | None = None, fmu_directory: Path | None = None) -> FMUController:
    return FMUController(case, 2, period=period, fmu_directory=fmu_directory)


def make_fmu3_controller(case: Case, period: float | None = None, fmu_directory: Path | None = None) -> FMUController:
    return FMUController(case, 3, period=period, fmu_directory=fmu_directory)
