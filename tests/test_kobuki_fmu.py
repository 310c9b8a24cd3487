"""The Kobuki plant FMU: its compiled model is Python's, its runs are the Python MuJoCo loop's bit
for bit (the one field model in C), two instances in one process are independent, it refuses bad
parameters and steps by name, finds its resources from every file-URI form, restores its state
bit for bit, and runs where nothing of the harness is loaded (a fresh fmpy process, a C driver)."""

from __future__ import annotations

import ctypes
import json
import math
import shutil
import subprocess
import sys
import textwrap
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from harness.backends import make_controller
from harness.backends.fmu import open_slave
from harness.backends.kobuki_fmu import KobukiFmuPlant
from harness.cases.loader import load_case
from harness.fmu.build import C_FLAGS, ensure_fmu, mujoco_library, mujoco_package
from harness.fmu.model import FMU_SOURCE_DIR, get_model
from harness.plants import make_plant
from harness.sim.runner import case_stop, run_case, simulate

ROOT = Path(__file__).resolve().parent.parent
OBTUSE = ROOT / "test_cases" / "paper_fig7_kobuki_obtuse.yaml"
#: A fixed robot on mujoco-field (the case's own `plant.uncertain` would run a population).
FIELD_ROBOT = {
    "latency": 0.2,
    "seed": 3,
    "smoother": "kobuki_core",
    "wheel_radius_delta": 0.0002,
    "wheel_lag": 0.02,
    "gyro_scale_error": 1.5,
}
HEADERS = Path(__import__("fmpy").__file__).parent / "c-code"


@pytest.fixture(scope="module")
def kobuki(fmu_dir) -> dict[int, Path]:
    return {v: ensure_fmu(v, "Kobuki") for v in (2, 3)}


@pytest.fixture(scope="module")
def obtuse():
    return load_case(OBTUSE)


def _case_at(case, fidelity: str, plant: dict | None = None):
    return replace(case, plant=dict(FIELD_ROBOT if plant is None and fidelity == "mujoco-field" else plant or {}))


def _run(case, plant):
    controller = make_controller(case, "python", plant.control_period)
    try:
        return simulate(plant, controller, case.duration, (), case_stop(case))
    finally:
        plant.close()
        controller.close()


def _same(a, b) -> bool:
    equal = all(np.array_equal(getattr(a, k), getattr(b, k)) for k in ("x", "y", "theta", "v", "omega", "active"))
    if a.measured is not None or b.measured is not None:
        equal = equal and np.array_equal(a.measured, b.measured)
    return equal


# ---------------------------------------------------------------- the model and the runs


_OPTIONS = {
    "file": ({}, {}),
    "ideal": ({"ideal": 1}, {"ideal": True}),
    "friction": ({"friction": 0.45}, {"friction": 0.45}),
    "payload": ({"payload": 2.5}, {"payload": 2.5}),
    "radii": ({"left": 0.0349, "right": 0.0352}, {"wheel_radius": (0.0349, 0.0352)}),
    "lag": ({"lag": 0.05}, {"wheel_lag": 0.05}),
    "all": ({"ideal": 1, "friction": 0.8, "payload": 1.0, "left": 0.034, "right": 0.036, "lag": 0.1},
            {"ideal": True, "friction": 0.8, "payload": 1.0, "wheel_radius": (0.034, 0.036), "wheel_lag": 0.1}),
}  # fmt: skip


@pytest.fixture(scope="module")
def spec_probe(tmp_path_factory) -> ctypes.CDLL:
    """kobuki_spec.c (the FMU's model edits) with a function saving the compiled model as MJB bytes."""
    folder = tmp_path_factory.mktemp("probe")
    probe = folder / "probe.c"
    probe.write_text(
        textwrap.dedent(
            """
            #include "kobuki_spec.h"
            int probe(const char *path, const KobukiModelOptions *o, void *buf, int size, char *err, int errsz) {
                mjModel *m = kobuki_build_model(path, o, err, (size_t)errsz);
                int n;
                if (!m) return -1;
                n = mj_sizeModel(m);
                if (buf && n <= size) mj_saveModel(m, NULL, buf, size);
                mj_deleteModel(m);
                return n;
            }
            """
        )
    )
    library = mujoco_library()
    target = folder / "libprobe.so"
    own = FMU_SOURCE_DIR / "Kobuki"
    cmd = ["cc", "-O2", *C_FLAGS.split(), "-std=c99", "-fPIC", "-shared", f"-I{mujoco_package() / 'include'}", f"-I{own}"]
    cmd += [str(probe), str(own / "kobuki_spec.c"), f"-L{library.parent}", f"-l:{library.name}"]
    cmd += [f"-Wl,-rpath,{library.parent}", "-o", str(target)]
    subprocess.run(cmd, check=True)
    return ctypes.CDLL(str(target))


class _Options(ctypes.Structure):
    """kobuki_spec.h's KobukiModelOptions."""

    _fields_ = [("ideal", ctypes.c_int)] + [(n, ctypes.c_double) for n in ("friction", "payload", "left", "right", "lag")]


@pytest.mark.parametrize("name", list(_OPTIONS))
def test_the_fmus_compiled_model_is_pythons_build_model(name, spec_probe):
    """The C edits over mjSpec (kobuki_spec.c) compile the model Python's edit_spec does: the
    same MJB bytes (every array of the model), for each option and all at once."""
    import mujoco

    from harness.plants import kobuki_model as km

    c_options, py_options = _OPTIONS[name]
    values = {"ideal": 0, "friction": 0.0, "payload": 0.0, "left": 0.035, "right": 0.035, "lag": 0.0, **c_options}
    options = _Options(**values)
    error = ctypes.create_string_buffer(1000)
    path = str(km.KOBUKI_XML).encode()
    size = spec_probe.probe(path, ctypes.byref(options), None, 0, error, 1000)
    assert size > 0, error.value
    buffer = ctypes.create_string_buffer(size)
    spec_probe.probe(path, ctypes.byref(options), buffer, size, error, 1000)
    model = km.build_model(km.ModelOptions(**py_options))
    ours = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, ours)
    assert buffer.raw == ours.tobytes()
    if name != "file":  # the option changed the model: the comparison can fail
        plain = km.build_model(km.ModelOptions())
        base = np.zeros(mujoco.mj_sizeModel(plain), np.uint8)
        mujoco.mj_saveModel(plain, None, base)
        assert base.tobytes() != buffer.raw


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("fidelity", ["mujoco-ideal", "mujoco", "mujoco-field"])
def test_the_fmu_plant_runs_as_the_python_loop_bit_for_bit(fidelity, version, obtuse, kobuki):
    """The paper's Fig. 7 case, the Python controller: the Kobuki FMU as the plant gives the Python
    MuJoCo loop's trajectory to the bit (pose, command, active segment; the pose seen on mujoco-field)."""
    case = _case_at(obtuse, fidelity)
    ours = _run(case, make_plant(case, fidelity))
    theirs = _run(case, KobukiFmuPlant(case, fidelity, version, path=kobuki[version]))
    assert len(ours.x) > 100 and _same(ours, theirs)


def test_a_smoother_of_numbers_and_a_payload_run_as_the_python_loop(obtuse, kobuki):
    plant = {"smoother": {"form": "turtlebot", "accel": 0.8, "decel": 1.1, "angular_accel": 1.5, "angular_decel": 2.5,
                          "speed_limit": 0.6}, "payload": 3.0, "friction": 0.7}  # fmt: skip
    case = _case_at(obtuse, "mujoco", plant)
    assert _same(_run(case, make_plant(case, "mujoco")), _run(case, KobukiFmuPlant(case, "mujoco", 2, path=kobuki[2])))


@pytest.mark.parametrize("fidelity", ["mujoco", "mujoco-field"])
def test_fmu2_controller_with_the_fmu_plant_judges_as_the_python_run(fidelity, obtuse, kobuki):
    """The issue's criterion: `--controller fmu2 --plant fmu` against `--controller python`, the
    same directions, goal and (here, bit for bit) trajectory."""
    case = _case_at(obtuse, fidelity)
    python = run_case(case, fidelity, "python")
    fmu = run_case(case, fidelity, "fmu2", plant="fmu")
    assert [s.direction for s in fmu.metrics.segments] == [s.direction for s in python.metrics.segments]
    assert fmu.metrics.goal_reached == python.metrics.goal_reached
    assert fmu.passed == python.passed
    assert np.max(np.abs(fmu.trajectory.x - python.trajectory.x)) == 0.0
    assert _same(fmu.trajectory, python.trajectory)


def test_two_instances_in_one_process_give_their_separate_runs(obtuse, kobuki):
    """Latency 0.1 s and 0.3 s, stepped in turn in one process: each gives the trajectory of its
    own run alone (the Python loop's), and the two differ."""
    cases = [_case_at(obtuse, "mujoco-field", {**FIELD_ROBOT, "latency": latency}) for latency in (0.1, 0.3)]
    alone = [_run(c, make_plant(c, "mujoco-field")) for c in cases]
    plants = [KobukiFmuPlant(c, "mujoco-field", 2, path=kobuki[2], instance_name=f"k{i}") for i, c in enumerate(cases)]
    controllers = [make_controller(c, "python", p.control_period) for c, p in zip(cases, plants)]
    try:
        poses = [list(p.reset()) for p in plants]
        for c in controllers:
            c.reset()
        seen = [[], []]
        n = min(len(a.x) for a in alone) - 1
        for _ in range(n):
            for i, (p, c) in enumerate(zip(plants, controllers)):
                v, w, *_ = c.step(*p.measure())
                poses[i] = p.step(v, w)
                seen[i].append(poses[i])
    finally:
        for p in plants:
            p.close()
    for i in range(2):
        got = np.array(seen[i])
        expected = np.column_stack([alone[i].x[1 : n + 1], alone[i].y[1 : n + 1], alone[i].theta[1 : n + 1]])
        assert np.array_equal(got, expected), i
    assert not np.array_equal(np.array(seen[0]), np.array(seen[1]))


# ---------------------------------------------------------------- FMI use: errors, resources, state


def _slave(kobuki, version, log, name="k"):
    from harness.backends.fmu import load_fmu

    md, unzipdir = load_fmu(kobuki[version])
    slave = open_slave(version, unzipdir, md, lambda status, message: log.append(message.decode()), name)
    slave.instantiate_again()
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def _enter(slave, version):
    if version == 2:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
    else:
        slave.enterInitializationMode(startTime=0.0)


def _free(slave, version):
    (slave.fmi2FreeInstance if version == 2 else slave.fmi3FreeInstance)(slave.component)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize(
    "name, value, when",
    [
        ("fidelity", 7, "set"),
        ("smoother", 9, "set"),
        ("latency", -1.0, "exit"),
        ("latency", 0.0005, "exit"),
        ("wheel_radius_left", 0.1, "exit"),
        ("gyro_noise", 2.0, "exit"),
        ("smoother_accel", 0.0, "exit"),
        ("communicationStepSize", 0.0015, "step"),
    ],
)
def test_a_bad_parameter_is_an_error_and_one_log_line_naming_it(name, value, when, version, kobuki):
    from fmpy.fmi1 import FMICallException

    log: list[str] = []
    slave, vr = _slave(kobuki, version, log)
    try:
        _enter(slave, version)
        ints = {"fidelity", "smoother", "seed"}
        if name == "smoother_accel":  # the user's numbers, one of them 0
            (slave.setInteger if version == 2 else slave.setInt32)([vr["smoother"]], [3])
        if name == "latency":
            (slave.setInteger if version == 2 else slave.setInt32)([vr["fidelity"]], [2])
        with pytest.raises(FMICallException):
            if when == "step":
                slave.exitInitializationMode()
                slave.doStep(0.0, value)
            elif name in ints:
                (slave.setInteger if version == 2 else slave.setInt32)([vr[name]], [value])
            else:
                (slave.setReal if version == 2 else slave.setFloat64)([vr[name]], [value])
                slave.exitInitializationMode()
        assert len(log) == 1, log
        assert log[0].split(":")[0].endswith(name) or f" {name}" in log[0] or log[0].startswith(name), log
    finally:
        _free(slave, version)


def _resource_tree(kobuki, tmp_path: Path) -> Path:
    """The FMI 2.0 FMU unpacked into a folder whose path has spaces; its resources folder."""
    folder = tmp_path / "a folder with spaces" / "Kobuki fmu"
    with zipfile.ZipFile(kobuki[2]) as zf:
        zf.extractall(folder)
    return folder


def _instantiate_at(binary: Path, location: str, log: list[str]):
    """fmi2Instantiate of `binary` with `location` as fmuResourceLocation, through ctypes."""
    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    lib = ctypes.CDLL(str(binary))
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p,
                                    ctypes.c_int, ctypes.c_int]  # fmt: skip
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message: log.append(message.decode()))
    token = get_model("Kobuki").token.encode()
    component = lib.fmi2Instantiate(b"uri", 1, token, location.encode(), ctypes.byref(callbacks), 0, 0)
    return lib, component, callbacks


@pytest.mark.parametrize("form", ["as_uri", "one slash", "three slashes", "four slashes", "localhost", "raw spaces"])
def test_every_file_uri_form_finds_the_resources(form, kobuki, tmp_path):
    """RFC 8089 file URIs of a resources folder whose path has spaces: percent-encoded (Python's
    as_uri), file:/p, file:///p, the four-slash form, file://localhost/p, and spaces not encoded."""
    folder = _resource_tree(kobuki, tmp_path)
    resources = folder / "resources"
    plain = str(resources)
    location = {
        "as_uri": resources.as_uri(),
        "one slash": "file:" + plain.replace(" ", "%20"),
        "three slashes": "file://" + plain.replace(" ", "%20"),
        "four slashes": "file:///" + plain.replace(" ", "%20"),
        "localhost": "file://localhost" + plain.replace(" ", "%20"),
        "raw spaces": "file://" + plain + "/",
    }[form]
    assert " " in plain and "%20" in resources.as_uri()
    log: list[str] = []
    lib, component, callbacks = _instantiate_at(folder / "binaries" / "linux64" / "Kobuki.so", location, log)
    assert component, log
    lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_int,
                                        ctypes.c_double]  # fmt: skip
    for f in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2FreeInstance"):
        getattr(lib, f).argtypes = [ctypes.c_void_p]
    assert lib.fmi2SetupExperiment(component, 0, 0.0, 0.0, 0, 0.0) == 0
    assert lib.fmi2EnterInitializationMode(component) == 0
    assert lib.fmi2ExitInitializationMode(component) == 0, log  # the MJCF was found and compiled
    lib.fmi2FreeInstance(component)


@pytest.mark.parametrize("location", ["http://example.org/resources", "file://otherhost/resources", "file:relative", ""])
def test_a_resource_location_the_fmu_cannot_use_is_refused_with_a_message(location, kobuki, tmp_path):
    folder = _resource_tree(kobuki, tmp_path)
    log: list[str] = []
    _, component, _ = _instantiate_at(folder / "binaries" / "linux64" / "Kobuki.so", location, log)
    assert not component
    assert len(log) == 1 and "fmuResourceLocation" in log[0], log


def test_fmi3_takes_a_native_resource_path_with_spaces(kobuki, tmp_path):
    from fmpy import read_model_description
    from fmpy.fmi3 import FMU3Slave

    folder = tmp_path / "a folder with spaces"
    with zipfile.ZipFile(kobuki[3]) as zf:
        zf.extractall(folder)
    md = read_model_description(str(folder))
    slave = FMU3Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="Kobuki", instanceName="k")
    slave.instantiate()  # fmpy passes <folder>/resources/ as the native resourcePath
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.01)
    assert all(math.isfinite(x) for x in slave.getFloat64([13, 14, 15], 3))
    slave.terminate()
    slave.freeInstance()


def _drive(slave, version, vr, t0: float, n: int, h: float = 0.02) -> list[list[float]]:
    """n doSteps from t0 with a command that changes every step; the outputs after each."""
    setter = slave.setReal if version == 2 else slave.setFloat64
    getter = (lambda vrs: slave.getReal(vrs)) if version == 2 else (lambda vrs: slave.getFloat64(vrs, len(vrs)))
    outs = [vr[n_] for n_ in ("x", "y", "theta", "x_true", "y_true", "theta_true", "v_true", "omega_true")]
    rows = []
    for k in range(n):
        setter([vr["v"], vr["omega"]], [0.3 + 0.1 * math.sin(k / 7.0), 1.2 * math.cos(k / 5.0)])
        slave.doStep(t0 + k * h, h)
        rows.append(getter(outs))
    return rows


@pytest.mark.parametrize("version", [2, 3])
def test_an_fmu_state_restores_a_bit_identical_continuation(version, kobuki):
    """Get, set and serialize: the continuation after setting a saved state, in the same instance
    and in another one (of other parameters until the state is set), is the original's to the bit."""
    log: list[str] = []
    slave, vr = _slave(kobuki, version, log)
    other, _ = _slave(kobuki, version, log, "other")
    ints = slave.setInteger if version == 2 else slave.setInt32
    try:
        _enter(slave, version)
        ints([vr["fidelity"], vr["smoother"], vr["seed"]], [2, 2, 11])
        slave.exitInitializationMode()
        _drive(slave, version, vr, 0.0, 40)
        state = slave.getFMUstate() if version == 2 else slave.getFMUState()
        first = _drive(slave, version, vr, 0.8, 60)
        (slave.setFMUstate if version == 2 else slave.setFMUState)(state)
        assert _drive(slave, version, vr, 0.8, 60) == first
        data = (slave.serializeFMUstate if version == 2 else slave.serializeFMUState)(state)
        _enter(other, version)  # another instance, at another level, until the state is set
        (other.setInteger if version == 2 else other.setInt32)([vr["fidelity"]], [0])
        other.exitInitializationMode()
        restored = (other.deSerializeFMUstate if version == 2 else other.deserializeFMUState)(data)
        (other.setFMUstate if version == 2 else other.setFMUState)(restored)
        assert _drive(other, version, vr, 0.8, 60) == first
        assert first[0] != first[-1]
    finally:
        _free(slave, version)
        _free(other, version)


@pytest.mark.parametrize("version", [2, 3])
def test_a_state_of_another_model_or_format_is_refused(version, kobuki, fmu_dir):
    from fmpy.fmi1 import FMICallException

    log: list[str] = []
    slave, vr = _slave(kobuki, version, log)
    try:
        _enter(slave, version)
        slave.exitInitializationMode()
        state = slave.getFMUstate() if version == 2 else slave.getFMUState()
        data = bytearray((slave.serializeFMUstate if version == 2 else slave.serializeFMUState)(state))
        unicycle: list[str] = []
        uni, _ = _slave({version: ensure_fmu(version, "Unicycle")}, version, unicycle, "u")
        _enter(uni, version)
        uni.exitInitializationMode()
        foreign = (uni.serializeFMUstate if version == 2 else uni.serializeFMUState)(
            uni.getFMUstate() if version == 2 else uni.getFMUState()
        )
        _free(uni, version)
        newer = bytearray(data)
        newer[4] += 1  # the format byte: a state of another version of this FMU
        for bad, why in ((foreign, "another model"), (bytes(newer), "another version")):
            log.clear()
            with pytest.raises(FMICallException):
                (slave.deSerializeFMUstate if version == 2 else slave.deserializeFMUState)(bad)
            assert len(log) == 1 and why.split()[-1] in log[0], log
    finally:
        _free(slave, version)


# ---------------------------------------------------------------- without the harness

_FRESH = """
import json, math, sys
import fmpy
rows = {}
for fidelity in (0, 1, 2):
    r = fmpy.simulate_fmu(sys.argv[1], stop_time=2.0, output_interval=0.02, start_values={"fidelity": fidelity},
                          output=["x", "y", "theta", "x_true", "y_true", "theta_true", "v_true", "omega_true"])
    rows[fidelity] = [list(map(float, r[-1])), all(math.isfinite(float(v)) for row in r for v in row)]
print(json.dumps({"rows": rows, "harness": any(m.split(".")[0] == "harness" for m in sys.modules),
                  "mujoco": "mujoco" in sys.modules}))
"""


@pytest.mark.parametrize("version", [2, 3])
def test_a_fresh_fmpy_process_simulates_it_at_rest(version, kobuki, tmp_path):
    """A process that imports fmpy alone (neither the harness nor MuJoCo's Python module) simulates
    the FMU with zero commands on each level: finite outputs, the robot at rest where it started."""
    script = tmp_path / "fresh.py"
    script.write_text(_FRESH)
    proc = subprocess.run([sys.executable, str(script), str(kobuki[version])], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert not report["harness"] and not report["mujoco"]
    for fidelity, (last, finite) in report["rows"].items():
        t, x, y, theta, x_true, y_true, theta_true, v_true, omega_true = last
        assert finite and t == pytest.approx(2.0)
        assert abs(x_true) < 1e-6 and abs(y_true) < 1e-6 and abs(theta_true) < 1e-6, fidelity
        assert abs(v_true) < 1e-6 and abs(omega_true) < 1e-6, fidelity
        assert abs(x) < 1e-3 and abs(y) < 1e-3 and abs(theta) < 1e-3, fidelity  # odometry off by a tick at most


def test_a_c_driver_loads_it_with_dlopen_alone(kobuki, tmp_path):
    """The FMU's binary from a small C program (dlopen, the FMI 2.0 functions, nothing else): at rest
    with zero commands; a constant command moves the robot forward by about v * t."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    driver = tmp_path / "driver"
    source = ROOT / "tests" / "c" / "kobuki_dlopen_driver.c"
    subprocess.run([cc, "-std=c99", f"-I{HEADERS}", str(source), "-ldl", "-o", str(driver)], check=True)
    folder = _resource_tree(kobuki, tmp_path)
    binary = str(folder / "binaries" / "linux64" / "Kobuki.so")
    uri = (folder / "resources").as_uri()

    def run(*args) -> list[float]:
        proc = subprocess.run([str(driver), binary, uri, *map(str, args)], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        return [float(v) for v in proc.stdout.split()]

    rest = run(1, 100, 0.01, 0.0, 0.0)
    assert all(math.isfinite(v) for v in rest) and max(abs(v) for v in rest[3:]) < 1e-6
    moving = run(0, 200, 0.01, 0.2, 0.0)  # mujoco-ideal, 2 s at 0.2 m/s
    assert moving[3] == pytest.approx(0.4, abs=0.02) and abs(moving[4]) < 0.01


def test_the_fmu_carries_the_model_mujoco_and_its_licence(kobuki):
    for version, platform in ((2, "linux64"), (3, "x86_64-linux")):
        with zipfile.ZipFile(kobuki[version]) as zf:
            names = set(zf.namelist())
        assert "resources/kobuki.xml" in names
        assert f"binaries/{platform}/Kobuki.so" in names and f"binaries/{platform}/{mujoco_library().name}" in names
        assert "documentation/licenses/MuJoCo-LICENSE" in names
        assert any(n.startswith("documentation/licenses/numpy-") for n in names)  # libnpyrandom is linked in
    readelf = shutil.which("readelf")
    if readelf:
        with zipfile.ZipFile(kobuki[2]) as zf:
            binary = zf.read("binaries/linux64/Kobuki.so")
        path = Path(kobuki[2]).with_suffix(".so.check")
        path.write_bytes(binary)
        try:
            dynamic = subprocess.run([readelf, "-d", str(path)], capture_output=True, text=True).stdout
        finally:
            path.unlink()
        assert "$ORIGIN" in dynamic and mujoco_library().name in dynamic


def test_the_bench_times_the_fmu_and_the_bare_loop_over_the_same_steps():
    from harness.analysis.bench_mujoco import FMU_STEPS, kobuki_fmu_ratio

    ratio, fmu_s, bare_s, steps = kobuki_fmu_ratio(repeats=1)
    assert steps == FMU_STEPS * 10  # the case's 0.01 s period: 10 physics steps per doStep
    assert fmu_s > 0 and bare_s > 0 and ratio > 0.5  # the figure itself is the bench's, not a timed test


# ---------------------------------------------------------------- the SSP


@pytest.mark.parametrize("fidelity", ["mujoco-ideal", "mujoco", "mujoco-field"])
def test_the_ssp_of_each_mujoco_level_gives_the_harness_verdict(fidelity, obtuse, fmu_dir, tmp_path):
    """The controller FMU and the Kobuki FMU connected in an SSP, run by fmpy's simulate_ssp (no
    Python in the loop): the harness run's goal and directions on the paper's Fig. 7 case."""
    from fmpy.ssp.ssd import read_ssd

    from harness.fmu_tools.ssp import build_ssp, simulate_case_ssp, ssp_outcome

    case = _case_at(obtuse, fidelity)
    ssp = build_ssp(case, tmp_path / f"{fidelity}.ssp", fidelity=fidelity)
    ssd = read_ssd(str(ssp), validate=True)
    assert {e.name for e in ssd.system.elements} == {"ctrl", "plant"}
    with zipfile.ZipFile(ssp) as zf:
        assert "resources/Kobuki.fmu" in zf.namelist()
    outcome = ssp_outcome(case, simulate_case_ssp(case, ssp, fidelity), fidelity)
    python = run_case(case, fidelity, "python").metrics
    assert outcome["goal_reached"] == python.goal_reached
    assert outcome["directions"] == [s.direction for s in python.segments] == ["forward", "reversed"]


def test_the_ssp_binds_the_levels_and_the_cases_plant_parameters(obtuse):
    from harness.fmu_tools.ssp import case_parameters, step_size

    case = _case_at(obtuse, "mujoco-field")
    plant = case_parameters(case, "mujoco-field")["plant"]
    assert plant["fidelity"] == 2 and plant["latency"] == 0.2 and plant["seed"] == 3
    assert plant["smoother"] == 1 and plant["wheel_lag"] == 0.02 and plant["gyro_scale_error"] == 1.5
    assert plant["wheel_radius_right"] - plant["wheel_radius_left"] == pytest.approx(0.0002)
    assert step_size(case, "mujoco-field") == 0.02 and step_size(case, "mujoco") == case.controller.period


_SSP_CASES = ("paper_fig7_kobuki_obtuse", "paper_fig8_kobuki_acute", "turn_060_left", "turn_120_left")
_SSP_DEFAULT = {(name, "mujoco") for name in _SSP_CASES} | {
    ("paper_fig8_kobuki_acute", f) for f in ("mujoco-ideal", "mujoco-field")
}


@pytest.mark.parametrize("fidelity", ["mujoco-ideal", "mujoco", "mujoco-field"])
@pytest.mark.parametrize("name", _SSP_CASES)
def test_libcosim_runs_the_ssp_to_fmpys_verdict(name, fidelity, fmu_dir, tmp_path):
    """libcosim's SSP loader (its own parameter bindings, its own master) against fmpy's
    simulate_ssp and the harness's run: the same goal and directions. Six of the twelve by
    default (about 20 s); all twelve with TFL_KOBUKI_SSP_FULL=1 (about 45 s more)."""
    import os

    pytest.importorskip("libcosimpy")
    if (name, fidelity) not in _SSP_DEFAULT and not os.environ.get("TFL_KOBUKI_SSP_FULL"):
        pytest.skip("set TFL_KOBUKI_SSP_FULL=1 for every case and level")
    from harness.fmu_tools.ssp import build_ssp, simulate_case_ssp, simulate_case_ssp_libcosim, ssp_outcome

    case = _case_at(load_case(ROOT / "test_cases" / f"{name}.yaml"), fidelity)
    ssp = build_ssp(case, tmp_path / "loop.ssp", fidelity=fidelity)
    cosim = ssp_outcome(case, simulate_case_ssp_libcosim(case, ssp, fidelity), fidelity)
    fmpy = ssp_outcome(case, simulate_case_ssp(case, ssp, fidelity), fidelity)
    python = run_case(case, fidelity, "python").metrics
    assert cosim["goal_reached"] == fmpy["goal_reached"] == python.goal_reached
    assert cosim["directions"] == fmpy["directions"] == [s.direction for s in python.segments]


# ---------------------------------------------------------------- the command line


def _columns_from_t(path: Path) -> list[str]:
    """The trajectory CSV's lines without its fidelity and controller columns."""
    return [",".join(line.split(",")[2:]) for line in path.read_text().splitlines()]


@pytest.mark.parametrize("fidelity", ["mujoco", "mujoco-field"])
def test_run_with_the_fmu_plant_writes_the_python_runs_trajectory(fidelity, kobuki, tmp_path, capsys):
    """`tfl-harness run CASE --fidelity LEVEL --controller fmu2 --plant fmu` against `--controller
    python`: exit codes equal, the same trajectory file to the bit (but for the controller's name)."""
    from harness.cli.main import main

    # mujoco-field: a plain field case (the Fig. 7 case's own robot there is a population)
    source = OBTUSE if fidelity == "mujoco" else ROOT / "test_cases" / "paper_fig7_kobuki_obtuse_rotate.yaml"
    codes = []
    for name, extra in (("fmu", ["--controller", "fmu2", "--plant", "fmu"]), ("python", [])):
        codes.append(main(["run", str(source), "--fidelity", fidelity, *extra, "--trajectory", str(tmp_path / f"{name}.csv")]))
    capsys.readouterr()
    assert codes[0] == codes[1]
    fmu, python = _columns_from_t(tmp_path / "fmu.csv"), _columns_from_t(tmp_path / "python.csv")
    assert len(fmu) > 100 and fmu == python


def test_the_fmu_plant_is_refused_with_video(capsys):
    from harness.cli.main import main

    assert main(["run", str(OBTUSE), "--fidelity", "mujoco", "--plant", "fmu", "--video", "x.mp4"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--video" in err[0] and "--plant" in err[0]


def test_the_tables_defaults_and_bounds_are_the_python_plants():
    """The FMU's table states mujoco-field's gyro and the `plant:` bounds as numbers (its module
    does not import MuJoCo): they are harness.plants.mujoco's."""
    import harness.fmu.model as fm
    import harness.plants.mujoco as pm

    assert (fm.KOBUKI_GYRO_BIAS, fm.KOBUKI_GYRO_NOISE) == (pm.GYRO_BIAS, pm.GYRO_NOISE)
    assert (fm.KOBUKI_MAX_GYRO_SIGMA, fm.KOBUKI_MAX_GYRO_SCALE_ERROR) == (pm.MAX_GYRO_SIGMA, pm.MAX_GYRO_SCALE_ERROR)
    assert (fm.KOBUKI_MAX_SMOOTHER_LIMIT, fm.KOBUKI_MAX_SMOOTHER_SPEED) == (pm.MAX_SMOOTHER_LIMIT, pm.MAX_SMOOTHER_SPEED)
    assert fm.KOBUKI_FIDELITIES == pm.LEVELS
    from harness.plants import kobuki_model as km

    assert {n for n in fm.KOBUKI_SMOOTHERS if not n.endswith("_numbers")} == {"none", *km.SMOOTHERS}


@pytest.mark.parametrize("version", [2, 3])
def test_each_real_parameters_range_is_the_tables_in_the_c_code(version, kobuki):
    """Every bounded Real parameter of the table: its bound itself is taken, a value beyond it
    refused at exitInitializationMode with one line naming it (the C checks are the table's)."""
    from fmpy.fmi1 import FMICallException

    bounded = [v for v in get_model("Kobuki").variables if v.type == "Real" and v.causality == "parameter"]
    bounded = [v for v in bounded if v.min is not None or v.max is not None]
    assert len(bounded) >= 12
    for v in bounded:
        for value, ok in (
            ((v.max, True), (v.max + 1.0, False), (v.min - 1.0, False)) if v.max is not None else ((v.min - 1.0, False),)
        ):
            if v.name.startswith("smoother_") and value == v.max:
                continue  # a limit of the user's numbers is taken only with such a smoother (its own test)
            log: list[str] = []
            slave, vr = _slave(kobuki, version, log)
            try:
                _enter(slave, version)
                (slave.setReal if version == 2 else slave.setFloat64)([vr[v.name]], [value])
                if v.name == "latency":
                    (slave.setInteger if version == 2 else slave.setInt32)([vr["fidelity"]], [2])
                if ok:
                    slave.exitInitializationMode()
                    assert log == [], (v.name, value, log)
                else:
                    with pytest.raises(FMICallException):
                        slave.exitInitializationMode()
                    assert len(log) == 1 and log[0].split(": ")[1] == v.name, (v.name, value, log)
            finally:
                _free(slave, version)


def test_a_diverged_run_is_the_runs_outcome_as_on_the_python_plant(kobuki):
    """A command that makes MuJoCo's physics unstable: SimulationDiverged from either plant, at the
    same time, naming MuJoCo's warning."""
    from harness.errors import SimulationDiverged

    case = replace(load_case(ROOT / "test_cases" / "turn_060_left.yaml"), plant={})
    errors = []
    for plant in (make_plant(case, "mujoco-ideal"), KobukiFmuPlant(case, "mujoco-ideal", 2, path=kobuki[2])):
        plant.reset()
        with pytest.raises(SimulationDiverged) as caught:
            for _ in range(10):
                plant.step(1e4, 1e4)
        plant.close()
        errors.append(str(caught.value))
    assert errors[0].split("MuJoCo warning")[0] == errors[1].split("MuJoCo warning")[0]  # the case and the time
    assert "BADQACC" in errors[0] and "QACC" in errors[1]


def test_a_reset_plant_runs_its_run_again_to_the_bit(obtuse, kobuki):
    """fmi2Reset and a new initialization (the model kept, the robot settled again): the same run."""
    case = _case_at(obtuse, "mujoco-field")
    plant = KobukiFmuPlant(case, "mujoco-field", 2, path=kobuki[2])
    controller = make_controller(case, "python", plant.control_period)
    try:
        runs = [simulate(plant, controller, 4.0) for _ in range(2)]
    finally:
        plant.close()
    assert len(runs[0].x) == 201 and _same(runs[0], runs[1])


def test_a_period_of_no_whole_physics_steps_is_the_cases_error_as_on_the_python_plant(obtuse):
    from harness.errors import CaseError

    case = replace(obtuse, plant={}, controller=replace(obtuse.controller, period=0.0125))
    messages = []
    for make in (lambda: make_plant(case, "mujoco"), lambda: KobukiFmuPlant(case, "mujoco", 2)):
        with pytest.raises(CaseError) as caught:
            make()
        messages.append(str(caught.value))
    assert messages[0] == messages[1] and "controller.period" in messages[0]


@pytest.mark.parametrize("runner", ["fmpy", "libcosim"])
def test_fmu_ssp_writes_and_runs_the_kobuki_loop_from_the_command_line(runner, fmu_dir, tmp_path, capsys):
    from harness.cli.main import main

    if runner == "libcosim":
        pytest.importorskip("libcosimpy")
    out = tmp_path / "loop.ssp"
    case = ROOT / "test_cases" / "turn_120_left.yaml"
    assert main(["fmu", "ssp", str(case), "--fidelity", "mujoco", "--out", str(out), "--run", "--runner", runner]) == 0
    printed = capsys.readouterr().out
    assert out.is_file() and "goal reached: False; directions: forward, reversed" in printed


def test_two_builds_at_once_into_separate_folders_both_give_whole_fmus(tmp_path):
    """Each build stages and compiles in a temporary folder of its own: two at once, into two
    folders, give two whole FMUs, each the same files."""
    from concurrent.futures import ThreadPoolExecutor

    from harness.fmu.build import build_fmu

    with ThreadPoolExecutor(2) as pool:
        paths = list(pool.map(lambda d: build_fmu(2, tmp_path / d, "Kobuki"), ["a", "b"]))
    listings = []
    for path in paths:
        with zipfile.ZipFile(path) as zf:
            assert zf.testzip() is None
            listings.append(sorted((i.filename, i.file_size) for i in zf.infolist() if not i.filename.endswith("Kobuki.so")))
    assert listings[0] == listings[1] and any(name == "resources/kobuki.xml" for name, _ in listings[0])
