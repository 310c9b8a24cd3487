"""The controller contract's adapter: any contract controller, a Python class or an FMI 2.0 / 3.0
co-simulation FMU, closed into the run loop's `Controller` protocol.

The controller reads (t, x, y, theta) each control period and writes (v, omega); the harness
tracks the segments itself from the pose the controller sees (`harness.core.contract.track`:
TFL's own supervisor, and a later waypoint's circle moves it on past the waypoints cut), so the
directions, waypoints and STL signals mean the same for every
controller. What the controller reports (its own active segment, a reason code) is recorded
beside (`ContractController.reports`). At the goal the run ends, as for TFL: the goal step's
command is the harness's (0, 0), the controller is not asked.

`fmu_contract(md, mapping)` checks an FMU's model description against the contract's FMU form
(`tfl-harness fmu check-controller`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from harness.backends.fmu import free_slave, load_fmu, open_slave
from harness.cases.loader import check_python_target
from harness.core.contract import NO_SEGMENT, ContractPath, OutputError, step_output, track
from harness.errors import BackendError, CaseError
from harness.registry import load

if TYPE_CHECKING:
    from harness.cases.loader import Case, ContractSpec


class ContractController:
    """A contract controller (`follower`: reset, step(t, x, y, theta), close) in the run loop:
    the harness's segment tracking around it, each step's report recorded."""

    def __init__(self, follower: Any, case: Case, period: float, name: str) -> None:
        self.follower = follower
        self.name = name
        self.period = period
        self.source = case.source
        self.segments = case.segments
        self.switch_radius = case.controller.switch_radius
        self._table = [(s.vx, s.vy, s.d) for s in self.segments]
        self.active = 0
        self.goal = False
        self._k = 0
        self._previous: tuple[float, float] | None = None  # the pose seen the step before (track's entries)
        self._reported: list[int] = []
        self._reasons: list[int] = []

    def reset(self) -> None:
        self.active, self.goal, self._k, self._previous = 0, False, 0, None
        self._reported, self._reasons = [], []
        self.follower.reset()

    def step(self, x: float, y: float, theta: float) -> tuple[float, float, int, bool, float]:
        if not self.goal:
            self.active, self.goal = track(self.segments, self.active, x, y, self.switch_radius, self._previous)
            self._previous = (x, y)
        vx, vy, d = self._table[self.active]
        xi1 = vx * x + vy * y + d
        if self.goal:
            self._reported.append(NO_SEGMENT)
            self._reasons.append(0)
            return 0.0, 0.0, self.active, True, xi1
        t = self._k * self.period  # time counted in steps, never accumulated
        self._k += 1
        v, omega, reported, reason = self.follower.step(t, x, y, theta)
        self._reported.append(reported)
        self._reasons.append(reason)
        return v, omega, self.active, False, xi1

    def reports(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The active segment the controller reported (-1: none) and its reason code at steps 0 .. n - 1."""
        return np.array(self._reported[:n], dtype=np.int64), np.array(self._reasons[:n], dtype=np.int64)

    def close(self) -> None:
        self.follower.close()


def contract_path(case: Case) -> ContractPath:
    """What a contract controller is given of `case` once: the waypoints, switch radius and speed."""
    return ContractPath(tuple(case.path), case.controller.switch_radius, case.controller.speed)


# ------------------------------------------------------------------------------------------ Python


class PythonFollower:
    """A contract controller's Python class, instantiated once per run loop: errors it raises and
    outputs off the contract are BackendErrors naming the case file and `field`."""

    def __init__(self, cls: type, case: Case, params: Mapping[str, Any], period: float, label: str, field: str) -> None:
        self.label = label
        self.where = f"{case.source}: {field}"
        try:
            self.instance = cls(contract_path(case), dict(params), period)
        except Exception as exc:  # the user's constructor: whatever it raises is this controller's refusal
            raise CaseError(
                case.source, field, f"{label}({', '.join(('path', 'params', 'period'))}) raised {type(exc).__name__}: {exc}"
            ) from None
        self._step = self.instance.step
        self._reset = getattr(self.instance, "reset", None)
        self._close = getattr(self.instance, "close", None)

    def reset(self) -> None:
        if self._reset is not None:
            try:
                self._reset()
            except Exception as exc:
                raise BackendError(f"{self.where}: {self.label}.reset() raised {type(exc).__name__}: {exc}") from None

    def step(self, t: float, x: float, y: float, theta: float) -> tuple[float, float, int, int]:
        try:
            out = self._step(t, x, y, theta)
        except Exception as exc:
            raise BackendError(f"{self.where}: {self.label}.step at t = {t:.6g} s raised {type(exc).__name__}: {exc}") from None
        try:
            return step_output(out)
        except OutputError as exc:
            raise BackendError(f"{self.where}: {self.label}: at t = {t:.6g} s: {exc}") from None

    def close(self) -> None:
        if self._close is not None:
            self._close()


def python_class(target: str, source: str, field: str) -> type:
    """The class "package.module:Class" names; CaseError naming `field` when it is not one with a step."""
    check_python_target(target, source, field)
    return load(target, target)


def make_python_contract(case: Case, target: str, params: Mapping[str, Any], period: float, field: str = "controller.python"):
    """The run loop's controller of Python class `target` on `case`."""
    follower = PythonFollower(python_class(target, case.source, field), case, params, period, target.rpartition(":")[2], field)
    return ContractController(follower, case, period, target)


def make_class_contract(case: Case, cls: type, name: str, params: Mapping[str, Any], period: float):
    """The run loop's controller of class `cls` (registered as `name`) on `case`."""
    follower = PythonFollower(cls, case, params, period, name, "--controller")
    return ContractController(follower, case, period, name)


# ------------------------------------------------------------------------------------------ FMU

#: The FMU form: contract name -> (causality, FMI 2.0 type, FMI 3.0 type, required).
FMU_FORM: dict[str, tuple[str, str, str, bool]] = {
    "x": ("input", "Real", "Float64", True),
    "y": ("input", "Real", "Float64", True),
    "theta": ("input", "Real", "Float64", True),
    "v": ("output", "Real", "Float64", True),
    "omega": ("output", "Real", "Float64", True),
    "active_segment": ("output", "Integer", "Int32", False),
    "reason": ("output", "Integer", "Int32", False),
    "n_waypoints": ("parameter", "Integer", "Int32", True),
    "wp_x": ("parameter", "Real", "Float64", True),
    "wp_y": ("parameter", "Real", "Float64", True),
    "switch_radius": ("parameter", "Real", "Float64", False),
    "speed": ("parameter", "Real", "Float64", False),
}


@dataclass(frozen=True)
class ContractVariable:
    """One variable of the FMU form and what an FMU has for it."""

    name: str
    causality: str
    type: str
    required: bool
    #: The FMU's variable(s) found for it (`wp_x[1..64]` for FMI 2.0's structured scalars), or None.
    found_as: str | None
    #: What is wrong with what was found (None: it meets the form, or an optional one is absent).
    problem: str | None = None
    #: value references: one, or one per element (FMI 2.0 arrays); `size` elements (arrays).
    refs: tuple[int, ...] = ()
    size: int = 1

    @property
    def ok(self) -> bool:
        return self.problem is None and (self.found_as is not None or not self.required)


def fmu_contract(md: Any, mapping: Mapping[str, str] | None = None) -> list[ContractVariable]:
    """The FMU form's variables (FMU_FORM) as the FMU of model description `md` has them, its
    variables renamed by `mapping` (their name -> the contract's)."""
    mapping = dict(mapping or {})
    problem = map_problem(mapping)
    if problem:
        raise BackendError(problem)
    ours = {contract: theirs for theirs, contract in mapping.items()}
    version = 2 if str(md.fmiVersion).startswith("2") else 3
    by_name = {v.name: v for v in md.modelVariables}
    out = []
    for name, (causality, type2, type3, required) in FMU_FORM.items():
        wanted = type2 if version == 2 else type3
        theirs = ours.get(name, name)
        var = by_name.get(theirs)
        is_array = name in ("wp_x", "wp_y")
        if var is None and is_array and version == 2:
            elements = []
            while (element := by_name.get(f"{theirs}[{len(elements) + 1}]")) is not None:
                elements.append(element)
            if elements:
                problems = [_problem(e, causality, wanted) for e in elements]
                problem = next((p for p in problems if p), None)
                found = f"{theirs}[1..{len(elements)}]"
                out.append(
                    ContractVariable(
                        name,
                        causality,
                        wanted,
                        required,
                        found,
                        problem,
                        tuple(e.valueReference for e in elements),
                        len(elements),
                    )
                )
                continue
        if var is None:
            missing = "missing" if required else None
            out.append(ContractVariable(name, causality, wanted, required, None, missing))
            continue
        problem = _problem(var, causality, wanted)
        size = 1
        dims = list(getattr(var, "dimensions", None) or [])
        if is_array:
            if version == 2:
                problem = problem or f"{theirs} is a scalar: FMI 2.0 arrays are structured scalars {theirs}[1] .. {theirs}[N]"
            elif not dims:
                problem = problem or f"{theirs} has no <Dimension>: an array of the waypoints is needed"
            else:
                size = _dimension_size(dims[0], md)
                if size is None:
                    problem = problem or f"{theirs}'s <Dimension> has no fixed size"
                    size = 0
        elif dims:
            problem = problem or f"{theirs} is an array; a scalar is needed"
        out.append(ContractVariable(name, causality, wanted, required, theirs, problem, (var.valueReference,), size))
    return out


def map_problem(mapping: Mapping[str, str]) -> str | None:
    """What is wrong with a map {their_name: contract_name} (None: nothing): a name not of the
    contract, or two of the FMU's names mapped onto one."""
    for theirs, contract in mapping.items():
        if contract not in FMU_FORM:
            return f"map: {theirs}: {contract!r} is not a contract name; expected one of {', '.join(FMU_FORM)}"
    targets = list(mapping.values())
    twice = sorted({t for t in targets if targets.count(t) > 1})
    if twice:
        return f"map: {', '.join(twice)}: named by more than one of the FMU's variables"
    return None


def _problem(var: Any, causality: str, wanted: str) -> str | None:
    if var.causality != causality:
        return f"{var.name} has causality {var.causality}, the contract needs {causality}"
    if var.type != wanted:
        return f"{var.name} is {var.type}, the contract needs {wanted}"
    return None


def _dimension_size(dim: Any, md: Any) -> int | None:
    if getattr(dim, "start", None) not in (None, ""):
        return int(dim.start)
    ref = getattr(dim, "valueReference", None)
    for v in md.modelVariables:
        if ref is not None and v.valueReference == ref and v.start not in (None, ""):
            return int(v.start)
    return None


def contract_problems(variables: list[ContractVariable]) -> list[str]:
    """What keeps an FMU off the contract, one line each (empty: it meets it)."""
    out = []
    for v in variables:
        if v.ok:
            continue
        out.append(f"{v.name}: {v.problem}" if v.problem != "missing" else f"{v.name}: missing ({v.causality} {v.type})")
    return out


def _param_problem(fmi_type: str, value: Any) -> str | None:
    """Why `value` cannot be set as an FMU parameter of type `fmi_type` (None: it can)."""
    if fmi_type == "Boolean":
        return None if isinstance(value, bool) else f"needs true or false, got {value!r}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"needs a number, got {value!r}"
    if fmi_type in ("Real", "Float64"):
        return None if math.isfinite(value) else f"needs a finite number, got {value!r}"
    if fmi_type in ("Integer", "Int32"):
        return None if float(value).is_integer() else f"needs a whole number, got {value!r}"
    return f"the contract sets Real / Float64, Integer / Int32 and Boolean parameters, not {fmi_type}"


class FMUFollower:
    """A contract FMU, stepped through fmpy: set x, y, theta; doStep; get v, omega (and
    active_segment, reason where it has them)."""

    def __init__(
        self, path: Path, case: Case, params: Mapping[str, Any], mapping: Mapping[str, str], period: float, field: str
    ) -> None:
        self.path = Path(path)
        self.case = case
        self.field = field
        self.where = f"{case.source}: {field}"
        md, unzipdir = load_fmu(self.path)
        if md.coSimulation is None:
            raise CaseError(case.source, field, f"{self.path} is not a co-simulation FMU")
        self.version = 2 if str(md.fmiVersion).startswith("2") else 3
        self.vars = {v.name: v for v in fmu_contract(md, mapping)}
        problems = contract_problems(list(self.vars.values()))
        if problems:
            raise CaseError(case.source, field, f"{self.path.name} does not meet the controller contract: {'; '.join(problems)}")
        self.md = md
        self.by_name = {v.name: v for v in md.modelVariables}
        self.params = dict(params)
        for name, value in self.params.items():
            var = self.by_name.get(name)
            if var is None:
                raise CaseError(case.source, f"controller.params.{name}", f"{self.path.name} has no variable {name!r}")
            if var.causality != "parameter":
                raise CaseError(
                    case.source, f"controller.params.{name}", f"{name} is an {var.causality} of {self.path.name}, not a parameter"
                )
            problem = _param_problem(var.type, value)
            if problem:
                raise CaseError(case.source, f"controller.params.{name}", f"{name} is {var.type} in {self.path.name}: {problem}")
        n = len(case.path)
        capacity = self.vars["wp_x"].size
        if n > capacity:
            raise CaseError(case.source, "path", f"{n} waypoints: the FMU {self.path.name} holds at most {capacity}")
        self.period = period
        self.messages: list[str] = []
        try:
            self.slave = open_slave(self.version, unzipdir, md, self._log, "controller")
            self.slave.instantiate_again()
        except Exception as exc:  # fmpy raises bare Exceptions
            raise BackendError(f"{self.where}: cannot instantiate {self.path}: {self._detail(exc)}") from exc
        self._in = [self.vars[k].refs[0] for k in ("x", "y", "theta")]
        self._out = [self.vars[k].refs[0] for k in ("v", "omega")]
        self._ints = [self.vars[k].refs[0] for k in ("active_segment", "reason") if self.vars[k].found_as is not None]
        self._has = [self.vars[k].found_as is not None for k in ("active_segment", "reason")]
        if self.version == 2:
            self._set_real, self._get_real, self._get_int = self.slave.setReal, self.slave.getReal, self.slave.getInteger
        else:
            self._set_real, self._get_real, self._get_int = self.slave.setFloat64, self.slave.getFloat64, self.slave.getInt32
        self._fresh = False
        self._initialize()

    def _log(self, status: int, message: bytes | str) -> None:
        text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(message)
        if len(self.messages) < 1000:
            self.messages.append(text)

    def _detail(self, exc: BaseException | None = None) -> str:
        return "; ".join(self.messages[-3:]) or (str(exc) if exc else "")

    def _initialize(self) -> None:
        """Set the path, the shared settings and the params, the start pose as the inputs' start values."""
        s, ctrl, case = self.slave, self.case.controller, self.case
        v = self.vars
        n = len(case.path)
        reals: dict[int, float] = {}
        ints: dict[int, int] = {v["n_waypoints"].refs[0]: n}
        bools: dict[int, bool] = {}
        arrays: list[tuple[int, list[float]]] = []
        for key, column in (("wp_x", 0), ("wp_y", 1)):
            values = [float(p[column]) for p in case.path]
            if self.version == 2:
                reals.update(zip(v[key].refs, values))
            else:
                arrays.append((v[key].refs[0], values + [values[-1]] * (v[key].size - n)))
        for key, value in (("switch_radius", ctrl.switch_radius), ("speed", ctrl.speed)):
            if v[key].found_as is not None:
                reals[v[key].refs[0]] = float(value)
        for name, value in self.params.items():
            var = self.by_name[name]
            if var.type in ("Real", "Float64"):
                reals[var.valueReference] = float(value)
            elif var.type == "Boolean":
                bools[var.valueReference] = bool(value)
            else:
                ints[var.valueReference] = int(value)
        init = case.initial_state
        reals.update(zip(self._in, (init.x, init.y, init.heading)))
        try:
            if self.version == 2:
                s.setupExperiment(startTime=0.0)
                s.enterInitializationMode()
                s.setReal(list(reals), list(reals.values()))
                s.setInteger(list(ints), list(ints.values()))
                if bools:
                    s.setBoolean(list(bools), list(bools.values()))
                s.exitInitializationMode()
            else:
                s.enterInitializationMode(startTime=0.0)
                s.setFloat64(list(reals), list(reals.values()))
                for ref, values in arrays:
                    s.setFloat64([ref], values)
                s.setInt32(list(ints), list(ints.values()))
                if bools:
                    s.setBoolean(list(bools), list(bools.values()))
                s.exitInitializationMode()
        except Exception as exc:
            raise BackendError(f"{self.where}: {self.path.name} refused the case {case.name!r}: {self._detail(exc)}") from exc
        self._fresh = True

    def reset(self) -> None:
        if self._fresh:
            return
        try:
            self.slave.reset()
        except Exception as exc:
            raise BackendError(f"{self.where}: {self.path.name}: reset failed: {self._detail(exc)}") from exc
        self._initialize()

    def step(self, t: float, x: float, y: float, theta: float) -> tuple[float, float, int, int]:
        self._fresh = False
        try:
            self._set_real(self._in, [x, y, theta])
            self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=self.period)
            v, omega = self._get_real(self._out)
            ints = self._get_int(self._ints) if self._ints else []
        except Exception as exc:
            raise BackendError(f"{self.where}: {self.path.name} failed at t = {t:.6g} s: {self._detail(exc)}") from exc
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise BackendError(
                f"{self.where}: {self.path.name} at t = {t:.6g} s: returned v = {v!r}, omega = {omega!r}: not finite"
            )
        it = iter(ints)
        reported = next(it) if self._has[0] else NO_SEGMENT
        reason = next(it) if self._has[1] else 0
        return v, omega, int(reported), int(reason)

    def close(self) -> None:
        slave, self.slave = getattr(self, "slave", None), None
        free_slave(slave)


def make_fmu_contract(
    case: Case,
    path: Path,
    params: Mapping[str, Any],
    mapping: Mapping[str, str],
    period: float,
    name: str,
    field: str = "controller.fmu",
) -> ContractController:
    """The run loop's controller of the contract FMU at `path` on `case`."""
    return ContractController(FMUFollower(path, case, params, mapping, period, field), case, period, name)


def make_spec_controller(case: Case, spec: ContractSpec, period: float) -> ContractController:
    """The run loop's controller of the contract controller a case names (`case.contract`)."""
    if spec.kind == "python":
        return make_python_contract(case, spec.target, spec.params, period)
    return make_fmu_contract(case, Path(spec.target), spec.params, spec.map, period, spec.name)
