"""Bad input and faults: NaN, bad parameters, illegal calls, reset, rollback, two instances, fuzz."""

from __future__ import annotations

import ctypes
import math
import random
from ctypes import c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import numpy as np
import pytest

from harness.cases.loader import load_case
from harness.fmu.build import ensure_fmu

ROOT = Path(__file__).resolve().parent.parent
FIG8 = ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml"


class Slave:
    """An FMI 2.0 or 3.0 instance of the controller FMU with its log captured."""

    def __init__(self, version: int, name: str = "s"):
        from fmpy import extract, read_model_description

        path = ensure_fmu(version)
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.version = version
        self.log: list[str] = []
        kw = dict(guid=self.md.guid, unzipDirectory=extract(str(path)), modelIdentifier="TFLController", instanceName=name)
        if version == 2:
            from fmpy import calloc, free
            from fmpy.fmi2 import (
                FMU2Slave,
                fmi2CallbackAllocateMemoryTYPE,
                fmi2CallbackFreeMemoryTYPE,
                fmi2CallbackFunctions,
                fmi2CallbackLoggerTYPE,
            )

            self.fmu = FMU2Slave(**kw)
            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(lambda e, n, s, c, m: self.log.append(m.decode()))
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._cb = cb
            self.fmu.instantiate(callbacks=cb)
        else:
            from fmpy.fmi3 import FMU3Slave

            self.fmu = FMU3Slave(**kw)
            self.fmu.instantiate(logMessage=lambda e, s, c, m: self.log.append(m.decode()))

    def set(self, name, value):
        if isinstance(value, int) and not isinstance(value, bool):
            (self.fmu.setInteger if self.version == 2 else self.fmu.setInt32)([self.vr[name]], [value])
        else:
            (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)([self.vr[name]], [value])

    def get(self, *names):
        return (self.fmu.getReal if self.version == 2 else self.fmu.getFloat64)([self.vr[n] for n in names])

    def enter(self):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)

    def init(self, case=None, **params):
        self.enter()
        case = case or load_case(FIG8)
        c = case.controller
        values = dict(
            k1=c.k1,
            k2=c.k2,
            speed=c.speed,
            switch_radius=c.switch_radius,
            omega_max=c.omega_max or 0.0,
            n_waypoints=len(case.path),
        )
        values.update(params)
        for name, value in values.items():
            self.set(name, value)
        self.set_path(case.path)
        self.fmu.exitInitializationMode()

    def set_path(self, path):
        if self.version == 2:
            for i, (x, y) in enumerate(path, start=1):
                self.set(f"wp_x[{i}]", x)
                self.set(f"wp_y[{i}]", y)
        else:
            pad = [0.0] * (64 - len(path))
            self.fmu.setFloat64([self.vr["wp_x"], self.vr["wp_y"]], [p[0] for p in path] + pad + [p[1] for p in path] + pad)

    def step(self, t, h, pose):
        for n, v in zip(("x", "y", "theta"), pose):
            self.set(n, v)
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        return self.get("v", "omega", "cross_track_error")

    def close(self):
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()


def error_status(fn, *args, **kwargs) -> bool:
    from fmpy.fmi1 import FMICallException

    try:
        fn(*args, **kwargs)
    except FMICallException as exc:
        return exc.status >= 3
    return False


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def version(request, fmu_dir):
    return request.param


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", ["x", "y", "theta"])
def test_non_finite_input_is_an_error_with_a_message_and_no_nan_output(version, name, bad):
    s = Slave(version)
    try:
        s.init()
        s.step(0.0, 0.01, (0.1, 0.1, 0.1))
        s.log.clear()
        assert error_status(s.set, name, bad)
        assert any(name in m and "finite" in m for m in s.log), s.log
        assert all(math.isfinite(v) for v in s.get("v", "omega", "cross_track_error", name))
        assert error_status(s.fmu.doStep, 0.01, 0.01)  # the instance is in the error state now
        assert any("illegal call sequence" in m for m in s.log), s.log
    finally:
        s.close()


@pytest.mark.parametrize(
    "params,path,needle",
    [
        ({"k1": 0.0}, None, "k1"),
        ({"k2": -1.0}, None, "k2"),
        ({"speed": 0.0}, None, "speed"),
        ({"switch_radius": -0.1}, None, "switch_radius"),
        ({"omega_max": -1.0}, None, "omega_max"),
        ({}, [(0.0, 0.0), (1.0, 0.0), (1.0, 0.0)], "coincide"),
    ],
)
def test_invalid_parameters_are_refused_at_initialization_with_a_message(version, params, path, needle):
    s = Slave(version)
    try:
        s.enter()
        for name, value in params.items():
            s.set(name, value)
        if path:
            s.set_path(path)
            s.set("n_waypoints", len(path))
        assert error_status(s.fmu.exitInitializationMode)
        assert any(needle in m for m in s.log), s.log
    finally:
        s.close()


@pytest.mark.parametrize("n", [1, 0, -3, 65, 1000])
def test_n_waypoints_out_of_range_is_refused(version, n):
    s = Slave(version)
    try:
        s.enter()
        assert error_status(s.set, "n_waypoints", n)
        assert any("n_waypoints" in m and str(n) in m for m in s.log), s.log
    finally:
        s.close()


def test_illegal_call_sequences_are_refused_with_the_states_named(version):
    s = Slave(version)
    try:
        assert error_status(s.fmu.doStep, 0.0, 0.01)
        assert any("illegal call sequence" in m and "StepMode" in m and "Instantiated" in m for m in s.log), s.log
        s.fmu.reset()
        s.init()
        s.log.clear()
        assert error_status(s.set, "k1", 3.0)  # a fixed parameter in step mode
        assert any("k1" in m and "StepMode" in m for m in s.log), s.log
        s.fmu.reset()
        s.init()
        assert error_status(s.fmu.doStep, 5.0, 0.01)  # not the instance's time
        assert any("currentCommunicationPoint" in m for m in s.log), s.log
    finally:
        s.close()


def test_unsupported_functions_log_and_return_an_error(version):
    """Each function the FMU does not support returns fmi*Error (3) and logs its own name."""
    s = Slave(version)
    try:
        s.init()
        comp = c_void_p(s.fmu.component)
        if version == 2:
            calls = {
                "fmi2SetTime": (comp, c_double(0.0)),
                "fmi2GetDirectionalDerivative": (comp, None, c_size_t(0), None, c_size_t(0), None, None),
                "fmi2CancelStep": (comp,),
            }
        else:
            calls = {"fmi3EnterEventMode": (comp,), "fmi3EnterContinuousTimeMode": (comp,)}
        for name, args in calls.items():
            s.log.clear()
            assert _raw(s, name)(*args) == 3, name
            assert any(name in m and "not supported" in m for m in s.log), (name, s.log)
    finally:
        s.close()


def run(s, n=400, h=0.01, pose=(0.0, 0.3, 0.2)):
    from harness.plants.kinematic import unicycle_step

    out, pose = [], pose
    for k in range(n):
        v, w, xi = s.step(k * h, h, pose)
        out.append((v, w, xi))
        pose = unicycle_step(*pose, v, w, h)
    return np.array(out)


def test_reset_then_initialization_reproduces_the_first_run_exactly(version):
    s = Slave(version)
    try:
        s.init()
        first = run(s)
        s.fmu.reset()
        s.init()
        second = run(s)
        np.testing.assert_array_equal(first, second)
    finally:
        s.close()


def test_two_instances_in_one_process_do_not_share_state(version):
    a, b = Slave(version, "a"), Slave(version, "b")
    other = load_case(ROOT / "test_cases" / "paper_fig7_kobuki_obtuse.yaml")
    try:
        a.init()
        alone = run(a, 300)
        a.fmu.reset()
        a.init()
        b.init(other, speed=0.5)
        mixed_a, mixed_b = [], []
        from harness.plants.kinematic import unicycle_step

        pa, pb = (0.0, 0.3, 0.2), (0.0, -0.2, 1.0)
        for k in range(300):  # interleaved
            ra = a.step(k * 0.01, 0.01, pa)
            rb = b.step(k * 0.01, 0.01, pb)
            mixed_a.append(ra)
            mixed_b.append(rb)
            pa = unicycle_step(*pa, ra[0], ra[1], 0.01)
            pb = unicycle_step(*pb, rb[0], rb[1], 0.01)
        np.testing.assert_array_equal(alone, np.array(mixed_a))
        assert np.array(mixed_b)[:, 0].max() == 0.5
    finally:
        a.close()
        b.close()


def test_fmu_state_rollback_and_serialization_reproduce_the_run(version):
    s = Slave(version)
    try:
        s.init()
        run(s, 100)
        state = s.fmu.getFMUState() if version == 3 else s.fmu.getFMUstate()
        blob = s.fmu.serializeFMUState(state) if version == 3 else s.fmu.serializeFMUstate(state)
        pose = (1.0, 0.1, 0.0)
        ahead = [s.step((100 + k) * 0.01, 0.01, pose) for k in range(50)]
        (s.fmu.setFMUState if version == 3 else s.fmu.setFMUstate)(state)
        again = [s.step((100 + k) * 0.01, 0.01, pose) for k in range(50)]
        assert ahead == again
        restored = s.fmu.deserializeFMUState(blob) if version == 3 else s.fmu.deSerializeFMUstate(blob)
        (s.fmu.setFMUState if version == 3 else s.fmu.setFMUstate)(restored)
        assert [s.step((100 + k) * 0.01, 0.01, pose) for k in range(50)] == ahead
        (s.fmu.freeFMUState if version == 3 else s.fmu.freeFMUstate)(state)
        (s.fmu.freeFMUState if version == 3 else s.fmu.freeFMUstate)(restored)
    finally:
        s.close()


def test_rollback_recovers_from_an_error(version):
    s = Slave(version)
    try:
        s.init()
        run(s, 10)
        state = s.fmu.getFMUState() if version == 3 else s.fmu.getFMUstate()
        assert error_status(s.set, "x", math.nan)
        (s.fmu.setFMUState if version == 3 else s.fmu.setFMUstate)(state)
        v, w, xi = s.step(0.1, 0.01, (0.5, 0.0, 0.0))
        assert math.isfinite(w)
    finally:
        s.close()


def test_variable_communication_step_size_is_accepted(version):
    s = Slave(version)
    try:
        s.init()
        t = 0.0
        for h in (0.01, 0.003, 0.05, 0.02):
            s.step(t, h, (0.2, 0.1, 0.0))
            t += h
        assert error_status(s.fmu.doStep, t, 0.0)  # but not a step of 0
    finally:
        s.close()


def test_unsaturated_law_when_omega_max_is_0(version):
    s = Slave(version)
    try:
        s.init(omega_max=0.0)
        v, w, xi = s.step(0.0, 0.01, (0.5, 5.0, 0.0))  # far off the line: omega = -k1 * 5 = -10, unsaturated
        assert w == -10.0
    finally:
        s.close()


def _raw(s, name):
    f = s.fmu.dll._FuncPtr((name, s.fmu.dll))
    f.restype = c_int
    return f


def test_100000_random_steps_with_nan_and_huge_values_never_crash_or_give_nan(version):
    """Random poses (NaN, +-inf, +-1e308 among them) through the raw C calls; after an error the
    instance is rolled back to its last good state. Outputs are finite after every good step."""
    s = Slave(version)
    try:
        s.init()
        p = "fmi2" if version == 2 else "fmi3"
        set_, do, get = (
            _raw(s, p + ("SetReal" if version == 2 else "SetFloat64")),
            _raw(s, p + "DoStep"),
            _raw(s, p + ("GetReal" if version == 2 else "GetFloat64")),
        )
        comp = c_void_p(s.fmu.component)
        ivr, ovr = (
            (c_uint * 3)(s.vr["x"], s.vr["y"], s.vr["theta"]),
            (c_uint * 3)(s.vr["v"], s.vr["omega"], s.vr["cross_track_error"]),
        )
        inp, out, n3 = (c_double * 3)(), (c_double * 3)(), c_size_t(3)
        extra = (n3,) if version == 3 else ()
        t, h = c_double(0.0), c_double(0.01)
        if version == 2:
            do_args = (comp, t, h, c_int(0))
        else:
            flags = [ctypes.c_bool() for _ in range(3)]
            last = c_double()
            do_args = (comp, t, h, ctypes.c_bool(False), *[ctypes.byref(f) for f in flags], ctypes.byref(last))
        state = s.fmu.getFMUState() if version == 3 else s.fmu.getFMUstate()
        setstate = s.fmu._functions[p + ("SetFMUState" if version == 3 else "SetFMUstate")]
        getstate = s.fmu._functions[p + ("GetFMUState" if version == 3 else "GetFMUstate")]
        state_ref = state  # an fmi2FMUstate / fmi3FMUState (c_void_p)
        rng = random.Random(1234)
        specials = (math.nan, math.inf, -math.inf, 1e308, -1e308, 1e300, 5e-324)
        errors = good = 0
        time = 0.0
        for _ in range(100_000):
            for i in range(3):
                inp[i] = rng.choice(specials) if rng.random() < 0.05 else rng.uniform(-50, 50)
            t.value = time
            st = set_(comp, ivr, n3, inp, *extra)
            if st == 0:
                st = do(*do_args)
            if st == 0:
                assert get(comp, ovr, n3, out, *extra) == 0
                assert math.isfinite(out[0]) and math.isfinite(out[1]) and math.isfinite(out[2])
                time += 0.01
                good += 1
                if good % 100 == 0:
                    assert getstate(comp, ctypes.byref(state_ref)) == 0
                    saved_time = time
            else:
                errors += 1
                assert st == 3
                assert setstate(comp, state_ref) == 0
                time = saved_time if good >= 100 else 0.0
        assert errors > 1000 and good > 50_000
        assert s.log and all(isinstance(m, str) for m in s.log)
    finally:
        s.close()


def test_10000_instantiate_free_cycles(version):
    """Instantiate and free through the raw C functions (fmpy's freeInstance also unloads)."""
    s = Slave(version)
    try:
        guid = s.md.guid.encode()
        if version == 2:
            inst = s.fmu._functions["fmi2Instantiate"]
            free = s.fmu._functions["fmi2FreeInstance"]
            for _ in range(10_000):
                c = inst(b"cycle", 1, guid, b"", ctypes.byref(s._cb), 0, 0)
                assert c
                free(c)
        else:
            from fmpy.fmi3 import fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

            inst = s.fmu._functions["fmi3InstantiateCoSimulation"]
            free = s.fmu._functions["fmi3FreeInstance"]
            logger = fmi3LogMessageCallback(lambda e, st, c, m: None)
            no_update = fmi3IntermediateUpdateCallback()
            for _ in range(10_000):
                c = inst(b"cycle", guid, b"", False, False, False, False, None, 0, None, logger, no_update)
                assert c
                free(c)
    finally:
        s.close()


def test_wrong_guid_is_refused_with_a_message(fmu_dir):
    s = Slave(2)
    try:
        inst = s.fmu._functions["fmi2Instantiate"]
        assert not inst(b"x", 1, b"{not-the-guid}", b"", ctypes.byref(s._cb), 0, 0)
        assert any("GUID" in m for m in s.log)
    finally:
        s.close()


# --- FMI 3.0 array getters and setters: a count of values that does not match ----------------------


def _state_bytes(s) -> bytes:
    """The instance's serialized state without its FMI state field (offset 16: after the header),
    so that a refused call, which moves the instance to Error, compares equal when nothing else changed."""
    st = s.fmu.getFMUState()
    try:
        data = s.fmu.serializeFMUState(st)
    finally:
        s.fmu.freeFMUState(st)
    return data[:16] + data[20:]


#: The FMI 3.0 controller's variables by type: (name, how many values it takes, a value to set).
FLOAT64_SETTABLE = [("x", 1), ("y", 1), ("theta", 1), ("k1", 1), ("speed", 1), ("rotate_speed", 1), ("wp_x", 64), ("wp_y", 64)]
INT32_SETTABLE = [("n_waypoints", 1), ("corner", 1)]


def _raw3(s, name, ctype):
    f = s.fmu.dll[name]
    f.restype = c_int
    f.argtypes = [c_void_p, ctypes.POINTER(c_uint), c_size_t, ctypes.POINTER(ctype), c_size_t]
    return f


def _count_variants(rng: random.Random, n: int):
    """n hostile (vrs, sizes, nValues) draws: 1 to 4 variables, nValues off by -size..+130 (never right)."""
    out = []
    for _ in range(n):
        k = rng.randint(1, 4)
        chosen = [rng.choice(FLOAT64_SETTABLE) for _ in range(k)]
        right = sum(size for _, size in chosen)
        off = 0
        while off == 0 or right + off < 0:
            off = rng.choice([-1, 1, 2, -2, 63, -63, 64, -64, 65, 127, 128, 130, -right])
        out.append((chosen, right, right + off))
    return out


@pytest.mark.parametrize("when", ["Instantiated", "InitializationMode"])
def test_fmi3_setters_with_a_count_that_does_not_match_change_nothing(fmu_dir, when):
    """300 random calls of fmi3SetFloat64 (scalars and the 64-element waypoint arrays, 1 to 4 at a
    time) whose nValues is not the sum of the variables' sizes, too few and too many: each is
    fmi3Error with a message naming both counts, and the instance's state (serialized, every byte
    but its FMI state) is what it was. The same calls with the right count do change it."""
    s = Slave(3)
    rng = random.Random(20)
    set64 = _raw3(s, "fmi3SetFloat64", c_double)
    try:
        for chosen, right, n_values in _count_variants(rng, 300):
            s.fmu.reset()
            if when == "InitializationMode":
                s.enter()
            before = _state_bytes(s)
            vrs = (c_uint * len(chosen))(*[s.vr[name] for name, _ in chosen])
            values = (c_double * max(n_values, right))(*[rng.uniform(0.5, 1.5) for _ in range(max(n_values, right))])
            s.log.clear()
            assert set64(c_void_p(s.fmu.component), vrs, len(chosen), values, n_values) == 3, (chosen, n_values)
            assert any(f"expected nValues = {right}" in m and f"got {n_values}" in m for m in s.log), s.log
            assert _state_bytes(s) == before, (chosen, n_values)
            # the control: the right count is accepted and changes the state
            s.fmu.reset()
            if when == "InitializationMode":
                s.enter()
            before = _state_bytes(s)
            assert set64(c_void_p(s.fmu.component), vrs, len(chosen), values, right) == 0, s.log
            assert _state_bytes(s) != before
    finally:
        s.close()


def test_fmi3_setters_refused_midway_change_nothing(fmu_dir):
    """A call whose count matches but one of whose variables is refused (NaN, a fixed parameter
    in step mode, an output, an unknown value reference, an Int32 out of range), wherever it
    comes in the list, changes none of the others either."""
    s = Slave(3)
    rng = random.Random(7)
    set64 = _raw3(s, "fmi3SetFloat64", c_double)
    set32 = _raw3(s, "fmi3SetInt32", ctypes.c_int32)
    bad_float = [("x", math.nan), ("wp_y", math.inf), ("v", 1.0), (999_999, 1.0)]
    try:
        for trial in range(120):
            s.fmu.reset()
            s.enter()
            if trial % 2:
                s.set_path([(0, 0), (5, 0)])
                s.fmu.exitInitializationMode()  # step mode: the parameters are fixed
            before = _state_bytes(s)
            good = [rng.choice(FLOAT64_SETTABLE[:3] if trial % 2 else FLOAT64_SETTABLE) for _ in range(rng.randint(1, 3))]
            bad_name, bad_value = rng.choice(bad_float + ([("k1", 1.0)] if trial % 2 else []))
            items = [(name, size, 0.75) for name, size in good]
            items.insert(rng.randint(0, len(items)), (bad_name, 64 if bad_name in ("wp_x", "wp_y") else 1, bad_value))
            vrs = (c_uint * len(items))(*[s.vr.get(name, name) if isinstance(name, str) else name for name, _, _ in items])
            flat = [value for _, size, value in items for _ in range(size)]
            values = (c_double * len(flat))(*flat)
            assert set64(c_void_p(s.fmu.component), vrs, len(items), values, len(flat)) == 3, items
            assert _state_bytes(s) == before, items
        for bad in ([1, 70], [70, 3], [3, -1]):  # n_waypoints, corner: one of the two out of range
            s.fmu.reset()
            before = _state_bytes(s)
            vrs = (c_uint * 2)(s.vr["n_waypoints"], s.vr["corner"])
            assert set32(c_void_p(s.fmu.component), vrs, 2, (ctypes.c_int32 * 2)(*bad), 2) == 3
            assert _state_bytes(s) == before, bad
    finally:
        s.close()


@pytest.mark.parametrize(
    "function, ctype, names",
    [
        ("fmi3GetFloat64", c_double, ["x", "wp_x", "k1", "wp_y"]),
        ("fmi3GetInt32", ctypes.c_int32, ["n_waypoints", "corner"]),
        ("fmi3GetBoolean", ctypes.c_bool, ["goal_reached"]),
        ("fmi3SetInt32", ctypes.c_int32, ["n_waypoints", "corner"]),
        ("fmi3SetBoolean", ctypes.c_bool, ["goal_reached"]),
    ],
)
def test_fmi3_every_typed_call_refuses_a_count_that_does_not_match_before_touching_anything(fmu_dir, function, ctype, names):
    """Getters write nothing into the caller's array, setters change nothing, for every count
    from 0 to the right one + 70 but the right one."""
    s = Slave(3)
    call = _raw3(s, function, ctype)
    sizes = {"wp_x": 64, "wp_y": 64}
    right = sum(sizes.get(n, 1) for n in names)
    sentinel = True if ctype is ctypes.c_bool else 12345
    try:
        for n_values in range(right + 71):
            if n_values == right:
                continue
            s.fmu.reset()
            s.enter()
            before = _state_bytes(s)
            vrs = (c_uint * len(names))(*[s.vr[n] for n in names])
            # a setter's values are valid ones (n_waypoints 3, corner 1): only the count is wrong
            fill = (
                [sentinel] * (right + 71) if function.startswith("fmi3Get") or ctype is ctypes.c_bool else [3, 1] * (right + 71)
            )
            values = (ctype * (right + 71))(*fill[: right + 71])
            s.log.clear()
            assert call(c_void_p(s.fmu.component), vrs, len(names), values, n_values) == 3, n_values
            assert any(f"expected nValues = {right}" in m for m in s.log), s.log
            assert list(values) == fill[: right + 71], n_values
            assert _state_bytes(s) == before
        s.fmu.reset()
        s.enter()
        values = (ctype * right)(*([sentinel] * right))
        expected = 0 if function.startswith("fmi3Get") else 3  # the setters' variables here: goal_reached is an output
        if function == "fmi3SetInt32":
            values = (ctype * right)(3, 1)
            expected = 0
        assert (
            call(c_void_p(s.fmu.component), (c_uint * len(names))(*[s.vr[n] for n in names]), len(names), values, right)
            == expected
        )
    finally:
        s.close()


# --- serialized FMU states carry their model, FMI version and format ----------------------------------


def _open(version: int, model: str):
    from fmpy import extract, read_model_description

    from harness.backends.fmu import open_slave

    path = ensure_fmu(version, model)
    md = read_model_description(str(path))
    log: list[str] = []
    slave = open_slave(version, extract(str(path)), md, lambda status, message: log.append(message.decode()), "tag")
    slave.instantiate_again()
    slave.log = log
    return slave


def _serialized(slave, version: int) -> bytes:
    if version == 2:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        st = slave.getFMUstate()
        data = slave.serializeFMUstate(st)
        slave.freeFMUstate(st)
    else:
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
        st = slave.getFMUState()
        data = slave.serializeFMUState(st)
        slave.freeFMUState(st)
    return data


def _refuses(slave, version: int, data: bytes, needle: str) -> None:
    """`slave` refuses `data` with a log line holding `needle`, and a state it already holds,
    deserialized into again, stays what it was (it still serializes to the same bytes)."""
    from fmpy.fmi1 import FMICallException

    deserialize = slave.deSerializeFMUstate if version == 2 else slave.deserializeFMUState
    serialize = slave.serializeFMUstate if version == 2 else slave.serializeFMUState
    own = serialize(held := deserialize(_own[(version, slave._model)]))
    slave.log.clear()
    with pytest.raises(FMICallException):
        deserialize(data, held)
    assert any(needle in m for m in slave.log), (needle, slave.log)
    assert serialize(held) == own


_own: dict = {}


def test_a_serialized_state_is_refused_by_another_model_another_fmi_version_and_another_format(fmu_dir):
    """States of the controller, the Unicycle and the Kobuki, of FMI 2.0 and 3.0, each fed to the
    five FMUs that did not write it; every one of its 16 header bytes changed (256 variants: each byte
    xor each of 16 masks); cut short or made longer (every length from 0 to 40 and the last 40
    below the size, and one byte more): each is an error with a log line, and a state deserialized
    into stays what it was. Each FMU still takes its own state."""
    blobs = {}
    for version in (2, 3):
        for model in ("TFLController", "Unicycle", "Kobuki"):
            slave = _open(version, model)
            blobs[(version, model)] = _serialized(slave, version)
            (slave.fmi2FreeInstance if version == 2 else slave.fmi3FreeInstance)(slave.component)
    _own.update(blobs)
    assert len({b[:16] for b in blobs.values()}) == 6  # six headers: three models x two FMI versions
    rng = random.Random(4)
    for (version, model), mine in blobs.items():
        slave = _open(version, model)
        slave._model = model
        try:
            for (other_version, other_model), theirs in blobs.items():
                if (other_version, other_model) == (version, model):
                    continue
                needle = "another model" if other_model != model else f"written by the FMI {other_version}.0 FMU"
                _refuses(slave, version, theirs, needle)
            for at in range(16):
                for mask in [1, 2, 4, 8, 16, 32, 64, 128, 255] + rng.sample(range(1, 255), 7):
                    bad = bytearray(mine)
                    bad[at] ^= mask
                    _refuses(slave, version, bytes(bad), "serialized state")
            for length in [*range(0, 41), *range(len(mine) - 40, len(mine))]:
                _refuses(slave, version, mine[:length], "serialized state")
            _refuses(slave, version, mine + b"\0", "bytes of a serialized state")
            version_changed = bytearray(mine)
            version_changed[4] += 1
            _refuses(slave, version, bytes(version_changed), "written by another version of this FMU")
            # its own state still goes in
            (slave.deSerializeFMUstate if version == 2 else slave.deserializeFMUState)(mine)
        finally:
            (slave.fmi2FreeInstance if version == 2 else slave.fmi3FreeInstance)(slave.component)
