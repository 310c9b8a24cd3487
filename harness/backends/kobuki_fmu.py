"""The Kobuki FMU as the run loop's plant: a MuJoCo level simulated inside the FMU (FMI 2.0 or
3.0, through fmpy), driven one control period per doStep, in place of the harness's own
MuJoCo loop (`--plant fmu`, `--plant fmu3`).

The FMU is found at `<dir>/fmi<v>/Kobuki.fmu` (`harness.fmu.build.ensure_fmu`, built there when
missing, as the controller's). A case's `plant:` mapping becomes the FMU's parameters through
`kobuki_parameters`, the one mapping from a case to the FMU's variables (the SSP uses it too);
the level's timing is the Python plant's: mujoco-field's 50 Hz, else the case's period.
Per control step: set (v, omega), doStep, get the pose seen and the true pose, as bare ctypes
calls on arrays prepared once.
"""

from __future__ import annotations

from ctypes import byref, c_bool, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path
from typing import TYPE_CHECKING

from harness.backends.fmu import free_slave, load_fmu, open_slave
from harness.cases.levels import FIELD_PERIOD, MUJOCO_LEVELS, PHYSICS_STEP, steps_in
from harness.errors import BackendError, HarnessError, SimulationDiverged
from harness.fmu.build import ensure_fmu
from harness.fmu.model import KOBUKI_FIDELITIES, KOBUKI_SMOOTHERS
from harness.plants.coast import coast_to_rest

if TYPE_CHECKING:
    from harness.cases.loader import Case
    from harness.plants.mujoco import LevelParams

MODEL = "Kobuki"
#: The plant implementations a run may use (`--plant`): the harness's own loop, the Kobuki FMU
#: of FMI 2.0 (`fmu`) or of FMI 3.0 (`fmu3`). The FMU simulates the MuJoCo levels; the
#: kinematic level keeps its own plant whichever is chosen.
PLANTS = ("python", "fmu", "fmu3")
FMI_VERSION_OF = {"fmu": 2, "fmu3": 3}
_OUTPUTS = ("x", "y", "theta", "x_true", "y_true", "theta_true")


def level_params_of(case: Case, fidelity: str) -> LevelParams:
    """The case's MuJoCo level `fidelity` with its `plant:` keys (the Python plant's own reading of them)."""
    from harness.plants.mujoco import level_params  # imports MuJoCo: only a MuJoCo level's plant needs it

    return level_params(fidelity, case.plant, case.source)


def kobuki_parameters(params: LevelParams, initial: tuple[float, float, float]) -> dict[str, float | int]:
    """The Kobuki FMU's parameters for a level's `params` (plants.mujoco.LevelParams) and the
    initial pose (x, y, heading): the one mapping from a case to the FMU's variables, by name.

    A smoother preset becomes its code; a smoother of the user's numbers its form's
    `*_numbers` code and the numbers (an infinite speed limit: 0, none)."""
    from harness.plants import kobuki_model as km  # imports MuJoCo (see above)

    smoother = params.smoother
    out: dict[str, float | int] = {
        "fidelity": KOBUKI_FIDELITIES.index(params.level),
        "x0": float(initial[0]),
        "y0": float(initial[1]),
        "theta0": float(initial[2]),
        "latency": float(params.latency),
        "wheel_lag": float(params.wheel_lag),
        "wheel_radius_left": float(params.wheel_radius[0]),
        "wheel_radius_right": float(params.wheel_radius[1]),
        "gyro_scale_error": float(params.gyro_scale_error),
        "gyro_bias": float(params.gyro_bias),
        "gyro_noise": float(params.gyro_noise),
        "seed": int(params.seed),
        "friction": 0.0 if params.friction is None else float(params.friction),
        "payload": float(params.payload),
        "smoother": 0,
    }
    if smoother is not None:
        preset = next((name for name, s in km.SMOOTHERS.items() if s == smoother), None)
        if preset is not None:
            out["smoother"] = KOBUKI_SMOOTHERS.index(preset)
        else:
            out["smoother"] = KOBUKI_SMOOTHERS.index(f"{smoother.form}_numbers")
            out.update(
                smoother_accel=float(smoother.accel),
                smoother_decel=float(smoother.decel),
                smoother_angular_accel=float(smoother.angular_accel),
                smoother_angular_decel=float(smoother.angular_decel),
                smoother_speed_limit=_limit(smoother.speed_limit),
                smoother_angular_speed_limit=_limit(smoother.angular_speed_limit),
            )
    return out


def _limit(value: float) -> float:
    return 0.0 if value == float("inf") else float(value)


class KobukiFmuPlant:
    """The Kobuki FMU, one instance, as a Plant (harness.plants.Plant)."""

    def __init__(
        self,
        case: Case,
        fidelity: str,
        fmi_version: int = 2,
        path: Path | None = None,
        fmu_directory: Path | None = None,
        instance_name: str = "kobuki",
    ) -> None:
        if fidelity not in MUJOCO_LEVELS:
            raise HarnessError(f"the Kobuki FMU simulates the MuJoCo levels ({', '.join(MUJOCO_LEVELS)}), not {fidelity!r}")
        self.case = case
        self.level = fidelity
        self.params = level_params_of(case, fidelity)
        s = case.initial_state
        self.initial = (float(s.x), float(s.y), float(s.heading))
        self.parameters = kobuki_parameters(self.params, self.initial)
        self.control_period = FIELD_PERIOD if self.params.field else case.controller.period
        self.estimates_pose = self.params.field
        # The FMU refuses a step or latency of no whole number of physics steps: the case hears it first, as from Python.
        what, field = ("mujoco-field's control period", None) if self.params.field else ("control period", "controller.period")
        steps_in(self.control_period, PHYSICS_STEP, what, case.source, field)
        if self.params.latency > 0:
            steps_in(self.params.latency, PHYSICS_STEP, "latency", case.source, "plant.latency")
        self.fmi_version = fmi_version
        self.path = Path(path) if path else ensure_fmu(fmi_version, MODEL, fmu_directory)
        self.md, self.unzipdir = load_fmu(self.path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[str] = []
        self._slave = None
        self._fresh = False
        self._k = 0
        self._open(instance_name)

    # ---------------------------------------------------------------- set-up through fmpy

    def _log(self, status: int, message: bytes | str) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        if len(self.messages) < 1000:
            self.messages.append(text)

    def _failure(self, what: str) -> str:
        detail = "; ".join(self.messages[-2:])
        return f"{what}: {detail}" if detail else what

    def _open(self, instance_name: str) -> None:
        try:
            slave = open_slave(self.fmi_version, self.unzipdir, self.md, self._log, instance_name)
            slave.instantiate_again()
        except Exception as exc:  # fmpy raises bare Exceptions (and FMICallException) here
            raise BackendError(self._failure(f"cannot instantiate the FMI {self.fmi_version} FMU {self.path}")) from exc
        self._slave = slave
        self._bind()
        self._initialize()

    def _initialize(self) -> None:
        from fmpy.fmi1 import FMICallException  # fmpy: only an FMU back-end or tool imports it

        slave, vr = self._slave, self.vr
        reals = {n: v for n, v in self.parameters.items() if isinstance(v, float)}
        ints = {n: v for n, v in self.parameters.items() if isinstance(v, int)}
        try:
            if self.fmi_version == 2:
                slave.setupExperiment(startTime=0.0)
                slave.enterInitializationMode()
                slave.setReal([vr[n] for n in reals], list(reals.values()))
                slave.setInteger([vr[n] for n in ints], list(ints.values()))
            else:
                slave.enterInitializationMode(startTime=0.0)
                slave.setFloat64([vr[n] for n in reals], list(reals.values()))
                slave.setInt32([vr[n] for n in ints], list(ints.values()))
            slave.exitInitializationMode()
        except FMICallException as exc:
            raise BackendError(self._failure(f"the Kobuki FMU refused the case {self.case.name!r}")) from exc
        self._k = 0
        self._fresh = True
        self._read()

    def _bind(self) -> None:
        """The per-step calls: bare function pointers fed with ctypes objects built once."""
        dll, vr = self._slave.dll, self.vr
        prefix = "fmi2" if self.fmi_version == 2 else "fmi3"

        def raw(name):
            f = dll._FuncPtr((f"{prefix}{name}", dll))
            f.restype = c_int
            return f

        comp = c_void_p(self._slave.component)
        self._t, self._h = c_double(0.0), c_double(self.control_period)
        self._in_vr = (c_uint * 2)(vr["v"], vr["omega"])
        self._in = (c_double * 2)()
        self._out_vr = (c_uint * 6)(*(vr[n] for n in _OUTPUTS))
        self._out = (c_double * 6)()
        n2, n6 = c_size_t(2), c_size_t(6)
        set_ = raw("SetFloat64" if prefix == "fmi3" else "SetReal")
        do = raw("DoStep")
        get = raw("GetFloat64" if prefix == "fmi3" else "GetReal")
        if self.fmi_version == 2:
            set_args = (comp, self._in_vr, n2, self._in)
            get_args = (comp, self._out_vr, n6, self._out)
            do_args = (comp, self._t, self._h, c_int(0))
        else:
            self._flags = [c_bool(False) for _ in range(3)]
            self._last = c_double(0.0)
            set_args = (comp, self._in_vr, n2, self._in, n2)
            get_args = (comp, self._out_vr, n6, self._out, n6)
            do_args = (comp, self._t, self._h, c_bool(False), *(byref(f) for f in self._flags), byref(self._last))
        self._calls = ((set_, set_args), (do, do_args), (get, get_args))
        self._get = (get, get_args)

    def _read(self) -> None:
        get, args = self._get
        if get(*args) > 1:
            raise BackendError(self._failure("the Kobuki FMU's outputs cannot be read"))
        o = self._out
        self._measured = (o[0], o[1], o[2])
        self._pose = (o[3], o[4], o[5])

    # ---------------------------------------------------------------- the Plant protocol

    @property
    def time(self) -> float:
        return self._k * self.control_period

    def reset(self) -> tuple[float, float, float]:
        if not self._fresh:
            from fmpy.fmi1 import FMICallException  # see _initialize

            try:
                self._slave.reset()
            except FMICallException as exc:
                raise BackendError(self._failure("fmiReset failed")) from exc
            self._initialize()
        return self._pose

    def measure(self) -> tuple[float, float, float]:
        return self._measured if self.estimates_pose else self._pose

    def step(self, v: float, omega: float) -> tuple[float, float, float]:
        self._fresh = False
        self._in[0] = v
        self._in[1] = omega
        self._t.value = self._k * self.control_period  # time counted in steps, never accumulated
        for call, args in self._calls:
            if call(*args) > 1:
                message = self.messages[-1] if self.messages else "an error status"
                if "diverged" in message:  # the run's outcome, as the Python plant's; the time at the period's end
                    reason = message.split(" s: ", 1)[-1]
                    raise SimulationDiverged(self.case.name, (self._k + 1) * self.control_period, reason, self.case.source)
                raise BackendError(self._failure(f"the Kobuki FMU failed at step {self._k} (command {v!r}, {omega!r})"))
        self._k += 1
        o = self._out
        self._measured = (o[0], o[1], o[2])
        self._pose = pose = (o[3], o[4], o[5])
        return pose

    def coast(self, start: float):
        """After the stop command at time `start`: the coast to rest, as the Python loop's plant
        coasts (`plants.mujoco.coast_to_rest`), its true speeds read from the FMU."""
        vrs = [self.vr["v_true"], self.vr["omega_true"]]
        read = self._slave.getFloat64 if self.fmi_version == 3 else self._slave.getReal
        nstep = round(self.control_period / PHYSICS_STEP)
        latency_steps = round(self.params.latency / PHYSICS_STEP) if self.params.field else 0
        return coast_to_rest(self.step, lambda: tuple(read(vrs)), start, self.control_period, nstep, latency_steps)

    def close(self) -> None:
        slave, self._slave = self._slave, None
        free_slave(slave)

    def __del__(self):  # a plant dropped without close() does not leak its instance
        try:
            self.close()
        except Exception:
            pass


def make_plant(case: Case, fidelity: str, plant: str = "fmu", fmu_directory: Path | None = None) -> KobukiFmuPlant:
    """The Kobuki FMU of plant implementation `plant` (`fmu`: FMI 2.0, `fmu3`: FMI 3.0) at MuJoCo level `fidelity`."""
    if plant not in FMI_VERSION_OF:
        raise HarnessError(f"unknown plant {plant!r}; expected one of {', '.join(PLANTS)}")
    return KobukiFmuPlant(case, fidelity, FMI_VERSION_OF[plant], fmu_directory=fmu_directory)
