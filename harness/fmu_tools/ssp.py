"""Closing the loop with no Python in it: the plant FMU, an SSP file, FMI Cross-Check files.

`build_ssp(case, path)` writes an SSP 1.0 archive: `SystemStructure.ssd` connecting the
controller FMU (`ctrl`) and the kinematic unicycle FMU (`plant`) in a loop, with the case's
parameters bound inline (`ssd:ParameterBindings`), and both FMUs (FMI 2.0) in `resources/`;
`build_ssp(case, path, fidelity=LEVEL)` for a MuJoCo level the Kobuki FMU is the plant, its
parameters the level's and the case's `plant:` keys (`backends.kobuki_fmu.kobuki_parameters`),
the step the level's control period (mujoco-field's 50 Hz).
fmpy's `simulate_ssp` ignores parameter bindings, so `parameter_set(case)` gives the same
values as a ParameterSet (`ctrl.k1`, `plant.x0`, ...) and `simulate_case_ssp` passes it.

`export_cross_check(case, directory)` writes FMI Cross-Check style files for the controller
FMU driven by the Python run's poses: `TFLController_in.csv` (the inputs per step),
`TFLController_ref.csv` (the outputs the FMU must give) and `TFLController_ref.opt`.
"""

from __future__ import annotations

import csv
import io
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING
from xml.sax.saxutils import quoteattr

import numpy as np

from harness.cases.levels import FIELD_PERIOD, MUJOCO_LEVELS
from harness.errors import BackendError, HarnessError
from harness.fmu.build import ensure_fmu
from harness.fmu.model import controller_parameters

if TYPE_CHECKING:
    from harness.cases.loader import Case

CONTROLLER, PLANT = "ctrl", "plant"
#: OMSimulator's annotation namespace (its fixed-step master's step size).
OMS_NAMESPACE = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
#: (start element, connector, end element, connector): the loop of the SSP.
CONNECTIONS = (
    (CONTROLLER, "v", PLANT, "v"),
    (CONTROLLER, "omega", PLANT, "omega"),
    (PLANT, "x", CONTROLLER, "x"),
    (PLANT, "y", CONTROLLER, "y"),
    (PLANT, "theta", CONTROLLER, "theta"),
)
_CONNECTORS = {
    CONTROLLER: (
        ("x", "input", "Real"),
        ("y", "input", "Real"),
        ("theta", "input", "Real"),
        ("v", "output", "Real"),
        ("omega", "output", "Real"),
        ("cross_track_error", "output", "Real"),
        ("active_segment", "output", "Integer"),
        ("goal_reached", "output", "Boolean"),
    ),
    PLANT: (
        ("v", "input", "Real"),
        ("omega", "input", "Real"),
        ("x", "output", "Real"),
        ("y", "output", "Real"),
        ("theta", "output", "Real"),
    ),
}
#: The Kobuki FMU's connectors: the Unicycle's, and the true state for judging.
_KOBUKI_CONNECTORS = _CONNECTORS[PLANT] + tuple(
    (name, "output", "Real") for name in ("x_true", "y_true", "theta_true", "v_true", "omega_true")
)


def plant_model(fidelity: str | None) -> str:
    """The plant FMU of an SSP at `fidelity`: the Unicycle (None or kinematic) or the Kobuki (a MuJoCo level)."""
    if fidelity in (None, "kinematic"):
        return "Unicycle"
    if fidelity in MUJOCO_LEVELS:
        return "Kobuki"
    raise HarnessError(f"no plant FMU for fidelity {fidelity!r}; expected kinematic or one of {', '.join(MUJOCO_LEVELS)}")


def step_size(case: Case, fidelity: str | None = None) -> float:
    """The SSP's communication step: the level's control period (mujoco-field's 50 Hz, else the case's)."""
    return FIELD_PERIOD if fidelity == "mujoco-field" else case.controller.period


def case_parameters(case: Case, fidelity: str | None = None) -> dict[str, dict[str, float | int]]:
    """Per component, the FMU variables (FMI 2.0 names) that configure it for `case` at `fidelity`."""
    s = case.initial_state
    if plant_model(fidelity) == "Kobuki":
        from harness.backends.kobuki_fmu import kobuki_parameters, level_params_of

        plant = kobuki_parameters(level_params_of(case, fidelity), (s.x, s.y, s.heading))
    else:
        plant = {"x0": s.x, "y0": s.y, "theta0": s.heading}
    return {CONTROLLER: controller_parameters(case, 2), PLANT: plant}


def parameter_set(case: Case, fidelity: str | None = None):
    """The case's parameters as an fmpy ParameterSet with names `<component>.<variable>`."""
    from fmpy.ssp.ssd import Parameter, ParameterSet

    params = []
    for comp, values in case_parameters(case, fidelity).items():
        for name, value in values.items():
            params.append(Parameter(name=f"{comp}.{name}", type="Integer" if isinstance(value, int) else "Real", value=value))
    return ParameterSet(name=case.name, parameters=params)


def _value(value) -> str:
    if isinstance(value, int):
        return f'<ssv:Integer value="{value}"/>'
    return f'<ssv:Real value="{float(value)!r}"/>'


def system_structure(case: Case, fidelity: str | None = None) -> str:
    """SystemStructure.ssd (SSP 1.0) of the loop for `case` at `fidelity` (None: kinematic)."""
    params = case_parameters(case, fidelity)
    model = plant_model(fidelity)
    sources = {CONTROLLER: "resources/TFLController.fmu", PLANT: f"resources/{model}.fmu"}
    connectors = {**_CONNECTORS, PLANT: _KOBUKI_CONNECTORS if model == "Kobuki" else _CONNECTORS[PLANT]}
    what = "the kinematic unicycle FMU" if model == "Unicycle" else f"the Kobuki FMU at {fidelity}"
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"',
        '  xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"',
        '  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"',
        f'  xmlns:oms="{OMS_NAMESPACE}"',
        f'  version="1.0" name={quoteattr(case.name)} generationTool="tfl-harness">',
        f'  <ssd:System name="loop" description="TFL controller FMU driving {what}">',
        "    <ssd:Elements>",
    ]
    for comp in (CONTROLLER, PLANT):
        lines.append(f'      <ssd:Component name="{comp}" type="application/x-fmu-sharedlibrary" source="{sources[comp]}">')
        lines.append("        <ssd:Connectors>")
        for name, kind, typ in connectors[comp]:
            lines.append(f'          <ssd:Connector name="{name}" kind="{kind}"><ssc:{typ}/></ssd:Connector>')
        lines.append("        </ssd:Connectors>")
        lines += [
            "        <ssd:ParameterBindings>",
            "          <ssd:ParameterBinding>",
            "            <ssd:ParameterValues>",
            f'              <ssv:ParameterSet version="1.0" name="{comp}">',
            "                <ssv:Parameters>",
        ]
        for name, value in params[comp].items():
            lines.append(f"                  <ssv:Parameter name={quoteattr(name)}>{_value(value)}</ssv:Parameter>")
        lines += [
            "                </ssv:Parameters>",
            "              </ssv:ParameterSet>",
            "            </ssd:ParameterValues>",
            "          </ssd:ParameterBinding>",
            "        </ssd:ParameterBindings>",
            "      </ssd:Component>",
        ]
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for a, ac, b, bc in CONNECTIONS:
        lines.append(f'      <ssd:Connection startElement="{a}" startConnector="{ac}" endElement="{b}" endConnector="{bc}"/>')
    lines += [
        "    </ssd:Connections>",
        # SSP 1.0 has no step size; OMSimulator reads its fixed-step master's from this annotation.
        "    <ssd:Annotations>",
        '      <ssc:Annotation type="org.openmodelica">',
        "        <oms:Annotations>",
        "          <oms:SimulationInformation>",
        f'            <oms:FixedStepMaster description="oms-ma" stepSize="{step_size(case, fidelity)!r}"/>',
        "          </oms:SimulationInformation>",
        "        </oms:Annotations>",
        "      </ssc:Annotation>",
        "    </ssd:Annotations>",
        "  </ssd:System>",
        f'  <ssd:DefaultExperiment startTime="0" stopTime="{case.duration!r}"/>',
        "</ssd:SystemStructureDescription>",
        "",
    ]
    return "\n".join(lines)


def build_ssp(case: Case, path: Path, fmu_directory: Path | None = None, fidelity: str | None = None) -> Path:
    """Write the SSP of `case` at `fidelity` (None: kinematic, the Unicycle; a MuJoCo level: the
    Kobuki) to `path` (FMI 2.0 FMUs: fmpy's SSP runner takes FMI 1/2)."""
    from harness.fmu.model import check_case_fits

    check_case_fits(case)
    model = plant_model(fidelity)
    text = system_structure(case, fidelity)  # a bad plant: key is refused before anything is built
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ctrl = ensure_fmu(2, "TFLController", fmu_directory)
    plant = ensure_fmu(2, model, fmu_directory)
    from harness.atomic import atomic_path

    with atomic_path(path) as partial, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", text)
        zf.write(ctrl, "resources/TFLController.fmu")
        zf.write(plant, f"resources/{model}.fmu")
    return path


def simulate_case_ssp(case: Case, ssp_path: Path, fidelity: str | None = None):
    """Run the SSP with fmpy.ssp.simulate_ssp for the case's duration at the level's period."""
    from fmpy.ssp.simulation import simulate_ssp

    try:
        return simulate_ssp(
            str(ssp_path),
            stop_time=case.duration,
            step_size=step_size(case, fidelity),
            parameter_set=parameter_set(case, fidelity),
        )
    except Exception as exc:  # fmpy raises bare Exceptions
        raise BackendError(f"simulating the SSP {ssp_path} failed: {exc}") from exc


#: The columns an SSP run's records need for its outcome (`ssp_outcome`), per component.
_RECORDED = {
    CONTROLLER: (("v", "real"), ("omega", "real"), ("active_segment", "integer")),
    PLANT: tuple((n, "real") for n in ("x", "y", "theta", "x_true", "y_true", "theta_true")),
}


def simulate_case_ssp_libcosim(case: Case, ssp_path: Path, fidelity: str | None = None):
    """Run the SSP with libcosim (`pip install libcosimpy`; its SSP loader applies the SSD's
    parameter bindings) for the case's duration at the level's period: the records of each step
    as a structured array of columns `<component>.<variable>`, as fmpy's simulate_ssp gives
    them, but for `goal_reached` (libcosim's observer records no Boolean: the outcome then
    finds the goal from the trajectory)."""
    try:
        from libcosimpy.CosimEnums import CosimVariableType  # optional: only this runner needs libcosim
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError as exc:
        raise BackendError(f"libcosim is not installed (pip install libcosimpy): {exc}") from None
    log_output_level(CosimLogLevel.ERROR)
    step = step_size(case, fidelity)
    nanoseconds = round(step * 1e9)
    n = round(case.duration / step)
    execution = CosimExecution.from_ssp_file(ssp_path=str(ssp_path), step_size=nanoseconds)
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    kinds = {"real": CosimVariableType.REAL, "integer": CosimVariableType.INTEGER}
    series = []
    for comp, variables in _RECORDED.items():
        index = execution.slave_index_from_instance_name(comp)
        refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
        for name, kind in variables:
            if name in refs:
                observer.start_time_series(index, refs[name], kinds[kind])
                series.append((f"{comp}.{name}", index, refs[name], kind))
    if not execution.simulate_until(target_time=n * nanoseconds):
        raise BackendError(f"libcosim could not run the SSP {ssp_path} to {case.duration} s")
    columns = {}
    for column, index, ref, kind in series:
        samples = observer.time_series_real_samples if kind == "real" else observer.time_series_integer_samples
        _, _, values = samples(index, ref, 1, n)  # (times, steps, values) after each step
        columns[column] = np.asarray(values, dtype=float)
    size = min(len(v) for v in columns.values())
    out = np.zeros(size, dtype=[(c, float) for c in columns])
    for c, v in columns.items():
        out[c] = v[:size]
    return out


def ssp_outcome(case: Case, result, fidelity: str | None = None) -> dict:
    """Goal reached and, per segment, the direction travelled, from an SSP run's records (the
    Kobuki's true pose; on mujoco-field the controller's switching follows the pose it saw)."""
    from harness.core.metrics import Trajectory, evaluate

    names = result.dtype.names

    def pick(comp, var):
        for n in names:
            if n.endswith(f"{comp}.{var}"):
                return np.asarray(result[n])
        raise BackendError(f"the SSP result has no column {comp}.{var} (columns: {', '.join(names)})")

    true = "_true" if plant_model(fidelity) == "Kobuki" else ""
    x, y, th = pick(PLANT, f"x{true}"), pick(PLANT, f"y{true}"), pick(PLANT, f"theta{true}")
    v, w = pick(CONTROLLER, "v"), pick(CONTROLLER, "omega")
    act = pick(CONTROLLER, "active_segment").astype(np.int64)
    if any(n.endswith(f"{CONTROLLER}.goal_reached") for n in names):
        goal = pick(CONTROLLER, "goal_reached").astype(bool)
    else:  # not recorded (libcosim): the supervisor's goal, the pose seen within the last waypoint's circle
        end = case.path[-1]
        seen_x, seen_y = pick(PLANT, "x"), pick(PLANT, "y")
        goal = np.hypot(seen_x - end[0], seen_y - end[1]) <= case.controller.switch_radius
        goal &= act == len(case.segments) - 1
    goal_step = int(np.argmax(goal)) if goal.any() else None
    n = len(x) if goal_step is None else goal_step + 1
    period = step_size(case, fidelity)
    traj = Trajectory(
        period=period,
        t=np.arange(n) * period,
        x=x[:n],
        y=y[:n],
        theta=th[:n],
        v=v[:n],
        omega=w[:n],
        active=np.maximum(act[:n], 0),
        goal_step=goal_step,
    )
    metrics = evaluate(case.segments, traj, case.controller.switch_radius)
    return {"goal_reached": metrics.goal_reached, "directions": [s.direction for s in metrics.segments], "metrics": metrics}


def export_cross_check(case: Case, directory: Path, model: str = "TFLController") -> list[Path]:
    """FMI Cross-Check style files for `case` (inputs from the Python controller's kinematic run).

    `_in.csv` holds the pose per communication point, `_ref.csv` the outputs the Python
    reference gives at each point (after the doStep that samples that pose), `_ref.opt`
    the experiment. The Cross-Check rules have no place for parameters, so the case's are
    written to `<model>_parameters.csv` and the procedure to `README.txt`.
    """
    from harness.backends.python import PythonController
    from harness.fmu.model import check_case_fits
    from harness.plants.kinematic import KinematicPlant
    from harness.sim.runner import simulate

    check_case_fits(case)
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    s, period = case.initial_state, case.controller.period
    plant = KinematicPlant(s.x, s.y, s.heading, period)
    traj = simulate(plant, PythonController(case.segments, case.controller), case.duration)
    xi1 = traj.cross_track(case.segments).tolist()
    rows_in, rows_ref = [], []
    for k, (x, y, th, v, w, act) in enumerate(
        zip(traj.x.tolist(), traj.y.tolist(), traj.theta.tolist(), traj.v.tolist(), traj.omega.tolist(), traj.active.tolist())
    ):
        t = k * period
        rows_in.append((t, x, y, th))
        rows_ref.append((t + period, v, w, xi1[k], act, int(k == traj.goal_step)))
    stop = rows_ref[-1][0]
    paths = [
        directory / f"{model}_in.csv",
        directory / f"{model}_ref.csv",
        directory / f"{model}_ref.opt",
        directory / f"{model}_parameters.csv",
        directory / "README.txt",
    ]
    from harness.atomic import write_text

    def csv_text(header, rows) -> str:
        buffer = io.StringIO()
        w_ = csv.writer(buffer)
        w_.writerow(header)
        w_.writerows(rows)
        return buffer.getvalue()

    params = [
        [name, value if isinstance(value, int) else repr(value)] for name, value in case_parameters(case)[CONTROLLER].items()
    ]
    # Every text is made before the first file is written; each file is then written whole (atomic_path).
    texts = [
        csv_text(["time", "x", "y", "theta"], [[repr(c) for c in r] for r in rows_in]),
        csv_text(
            ["time", "v", "omega", "cross_track_error", "active_segment", "goal_reached"],
            [[repr(r[0]), repr(r[1]), repr(r[2]), repr(r[3]), str(r[4]), str(r[5])] for r in rows_ref],
        ),
        f"StartTime, 0.0\nStopTime, {stop!r}\nStepSize, {period!r}\nRelTol, 1e-9\n",
        csv_text(["name", "value"], params),
    ]
    for path, text in zip(paths, texts):
        write_text(path, text)
    write_text(
        paths[4],
        f"FMI Cross-Check style files for {model}.fmu, case {case.name!r} ({case.source}).\n"
        f"Set the parameters of {model}_parameters.csv (FMI 2.0 names; FMI 3.0: wp_x/wp_y are arrays\n"
        "of 64, zero-padded), then co-simulate with the step size of _ref.opt, setting the inputs of\n"
        "_in.csv at each communication point t before doStep(t, StepSize). The outputs read after\n"
        "that doStep, at t + StepSize, must equal the row of _ref.csv with that time (within\n"
        "RelTol; this FMU reproduces them bit for bit on x86-64). The inputs are the poses of the\n"
        "kinematic unicycle driven by the Python reference controller (harness.core.controller).\n",
        encoding="utf-8",
    )
    return paths
