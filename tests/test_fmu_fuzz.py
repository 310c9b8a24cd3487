"""The FMUs under hostile use: the controller's deserialized states checked field by field, the
time that would overflow, calls after free, and a fuzzer of random call sequences, values and
serialized states over the FMUs (the controller, the Unicycle and the Kobuki plants) in subprocesses (no
signal, no NaN read with status OK, RSS flat).

The default run fuzzes the controller 10 000 cycles per FMI version (about 3 s each), the
Unicycle and the two pursuit FMUs 2000 each (one to five seconds each), the Kobuki 600 (about 3 s
each); the long run, 100 000 per version and FMU:
`TFL_FUZZ_LONG=1 pytest tests/test_fmu_fuzz.py -k long`.
"""

from __future__ import annotations

import json
import math
import os
import struct
import subprocess
import sys
import textwrap

import pytest

from harness.backends.fmu import open_slave
from harness.fmu.build import ensure_fmu

#: RSS may move by a page or a few between two readings (0.1-0.3 MB here, once 1.3 MB); a leak
#: of one FMU state per cycle (about 6 KB) over the 9000 measured cycles of the controller's run
#: would be 50 MB. The Unicycle's state is 128 bytes: a leak of one per cycle shows in its long
#: run (11 MB over 90 000 cycles), not in its short one (0.2 MB); both FMUs allocate only in the
#: shared instance.c, which the controller's run covers.
RSS_FLAT = 2 << 20
#: The Kobuki allocates MuJoCo's model and data (about 1 MB and 4 MB) per initialization and its
#: states are 240 KB: the heap's fragmentation moves RSS by up to 6 MB over 600 cycles (measured,
#: not growing with the cycles: 2.4 MB over 1500). A leak of one state per cycle over the 540
#: measured cycles would be 130 MB, of MuJoCo's data per initialization more.
KOBUKI_RSS_FLAT = 16 << 20


def run_fuzz(version: int, cycles: int, seed: int, model: str = "TFLController") -> dict:
    fmu = ensure_fmu(version, model)
    argv = [sys.executable, "-m", "harness.fmu_tools.fuzz", "--fmi", str(version), "--model", model]
    argv += ["--cycles", str(cycles), "--seed", str(seed)]
    proc = subprocess.run([*argv, "--fmu", str(fmu)], capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, f"the fuzzed FMU died (status {proc.returncode}): {proc.stderr[-2000:]}"
    return json.loads(proc.stdout)


def check_report(report: dict, cycles: int, rss_flat: int = RSS_FLAT) -> None:
    assert report["nan_with_ok"] == [], report["nan_with_ok"][:3]
    assert report["rss_growth"] < rss_flat, report
    # the fuzzer reached what it is meant to reach: steps, outputs read, states both refused and accepted
    assert report["outputs_read"] > cycles
    assert 0 < report["states_refused"] < report["states_deserialized"]
    assert report["refused"] > 0 and report["messages"] >= report["refused"]
    assert report["silent_refusals"] == 0, "a call was refused without a log message"


@pytest.mark.parametrize("version", [2, 3])
def test_fuzz_10000_cycles(version):
    check_report(run_fuzz(version, 10_000, seed=version), 10_000)


@pytest.mark.parametrize("version", [2, 3])
def test_fuzz_unicycle_2000_cycles(version):
    report = run_fuzz(version, 2000, seed=version, model="Unicycle")
    assert report["model"] == "Unicycle"
    check_report(report, 2000)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("model", ["PurePursuit", "RegulatedPurePursuit"])
def test_fuzz_pursuit_followers_2000_cycles(version, model):
    """The pursuit FMUs share instance.c with the controller (its run covers the allocations);
    their own adapter, pursuit_fmu.c, and saved states are what these runs reach."""
    report = run_fuzz(version, 2000, seed=10 + version, model=model)
    assert report["model"] == model
    check_report(report, 2000)


def test_fuzz_kobuki_600_cycles(version):
    """The Kobuki plant FMU (MuJoCo inside, its model compiled at each initialization: about 3 s
    per FMI version): its state a quarter of a megabyte, deserialized from corrupted bytes."""
    report = run_fuzz(version, 600, seed=version, model="Kobuki")
    assert report["model"] == "Kobuki"
    check_report(report, 600, KOBUKI_RSS_FLAT)


@pytest.mark.skipif(not os.environ.get("TFL_FUZZ_LONG"), reason="the long fuzz run (minutes): set TFL_FUZZ_LONG=1")
@pytest.mark.parametrize("model", ["TFLController", "Unicycle", "Kobuki", "PurePursuit", "RegulatedPurePursuit"])
@pytest.mark.parametrize("version", [2, 3])
def test_fuzz_long_100000_cycles(version, model):
    flat = KOBUKI_RSS_FLAT if model == "Kobuki" else RSS_FLAT
    check_report(run_fuzz(version, 100_000, seed=100 + version, model=model), 100_000, flat)


# --- findings of the fuzzer, one call sequence each ------------------------------------------------


def opened(version: int, model: str):
    """(slave, log) of a fresh instance of `model`, every log message kept."""
    from fmpy import extract, read_model_description

    unzipdir = extract(str(ensure_fmu(version, model)))
    md = read_model_description(unzipdir)
    log: list[str] = []
    slave = open_slave(version, unzipdir, md, lambda status, message: log.append(message.decode()), "finding")
    slave.instantiate_again()
    return slave, log


def initialized(slave, version: int, start: float) -> None:
    if version == 2:
        slave.setupExperiment(startTime=start)
        slave.enterInitializationMode()
    else:
        slave.enterInitializationMode(startTime=start)
    slave.exitInitializationMode()


@pytest.mark.parametrize("model", ["TFLController", "Unicycle"])
@pytest.mark.parametrize("version", [2, 3])
def test_the_step_count_does_not_overflow_the_time(version, model):
    """Found by the fuzzer on the Unicycle (FMI 3, 10^5 cycles; also FMI 2): start at -1e308,
    doStep(-1e308, 1e308) to time 0, doStep(0, 1e308). The time was counted as
    stepStart + 2 * h = -1e308 + 2e308 = inf, with status OK: time, FMI 2's last successful
    time and FMI 3's lastSuccessfulTime read inf. Now the count restarts where its arithmetic
    would overflow: time 1e308, the next step refused as an overflow."""
    from fmpy.fmi1 import FMICallException

    slave, log = opened(version, model)
    initialized(slave, version, -1e308)
    slave.doStep(-1e308, 1e308)
    result = slave.doStep(0.0, 1e308)
    time = (slave.getReal if version == 2 else slave.getFloat64)([0])[0]
    last = slave.getRealStatus(2) if version == 2 else result[3]  # fmi2LastSuccessfulTime
    assert time == last == 1e308
    # the restarted count is one a saved state may hold: it is serialized and read back
    get_state = slave.getFMUstate if version == 2 else slave.getFMUState
    serialize = slave.serializeFMUstate if version == 2 else slave.serializeFMUState
    deserialize = slave.deSerializeFMUstate if version == 2 else slave.deserializeFMUState
    (slave.setFMUstate if version == 2 else slave.setFMUState)(deserialize(serialize(get_state())))
    with pytest.raises(FMICallException):
        slave.doStep(1e308, 1e308)
    assert any("overflow" in line for line in log), log[-3:]


@pytest.mark.parametrize("version", [2, 3])
def test_the_step_count_keeps_counting_on_an_ordinary_grid(version):
    """The restart above is only where the count overflows: 1000 steps of 1 ms from -1 end at
    exactly -1 + 1000 * 0.001, not at a sum of 1000 roundings."""
    slave, _ = opened(version, "Unicycle")
    initialized(slave, version, -1.0)
    t = -1.0
    for _ in range(1000):
        slave.doStep(t, 0.001)
        t = (slave.getReal if version == 2 else slave.getFloat64)([0])[0]
    assert t == -1.0 + 1000 * 0.001


# --- serialized states, field by field -----------------------------------------------------------

PARAMS = {"k1": 1.125, "k2": 3.375, "speed": 0.3125, "switch_radius": 0.4375, "omega_max": 3.25}
#: The corner strategy's reals, distinct values too (the strategy stays none: the layout is the point).
CORNER_PARAMS = {"rotate_above_deg": 44.5, "rotate_speed": 1.875, "rotate_accel": 3.125, "rotate_until_deg": 21.5}


class Slave:
    """The FMI 2.0 or 3.0 controller FMU through fmpy, with its log kept."""

    def __init__(self, version: int) -> None:
        from fmpy import extract, read_model_description

        self.version = version
        self.unzipdir = extract(str(ensure_fmu(version)))
        md = read_model_description(self.unzipdir)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log: list[str] = []
        self.s = open_slave(version, self.unzipdir, md, lambda status, message: self.log.append(message.decode()), "fuzz")
        self.s.instantiate_again()

    def set_real(self, names_values: dict) -> None:
        setter = self.s.setReal if self.version == 2 else self.s.setFloat64
        setter([self.vr[n] for n in names_values], list(names_values.values()))

    def stepping(self) -> None:
        """Parameters, a 3-waypoint path, initialization and two steps."""
        self.set_real(PARAMS | CORNER_PARAMS)
        xs, ys = [0.0, 2.0, 2.0], [0.0, 0.0, 2.0]
        if self.version == 2:
            self.s.setInteger([self.vr["n_waypoints"]], [3])
            self.set_real({f"wp_x[{i + 1}]": x for i, x in enumerate(xs)} | {f"wp_y[{i + 1}]": y for i, y in enumerate(ys)})
            self.s.setupExperiment()
            self.s.enterInitializationMode()
        else:
            self.s.setInt32([self.vr["n_waypoints"]], [3])
            self.s.setFloat64([self.vr["wp_x"], self.vr["wp_y"]], xs + [0.0] * 61 + ys + [0.0] * 61)
            self.s.enterInitializationMode()
        self.s.exitInitializationMode()
        self.set_real({"x": 0.1, "y": 0.2, "theta": 0.3})
        self.s.doStep(0.0, 0.01)
        self.s.doStep(0.01, 0.01)

    def serialized(self) -> bytes:
        st = self.s.getFMUstate() if self.version == 2 else self.s.getFMUState()
        data = self.s.serializeFMUstate(st) if self.version == 2 else self.s.serializeFMUState(st)
        (self.s.freeFMUstate if self.version == 2 else self.s.freeFMUState)(st)
        return data

    def deserialize(self, data: bytes):
        return (self.s.deSerializeFMUstate if self.version == 2 else self.s.deserializeFMUState)(data)

    def outputs(self) -> list[float]:
        getter = self.s.getReal if self.version == 2 else self.s.getFloat64
        return getter([self.vr["v"], self.vr["omega"], self.vr["cross_track_error"]])


def offsets(data: bytes) -> dict[str, int]:
    """Where the fields lie in a serialized state (found by the parameters' distinct values; the
    layout of model.h / config.h: params (the law's, corner and its padding, the corner reals),
    n_waypoints, wp_x[64], wp_y[64], path, supervisor (active, goal_reached, checked, turning,
    omega), out)."""
    at = {name: data.index(struct.pack("<d", value)) for name, value in (PARAMS | CORNER_PARAMS).items()}
    n_segments = at["rotate_until_deg"] + 8 + 8 + 2 * 64 * 8
    out = len(data) - 32  # v, omega, xi1, active, goal_reached
    return at | {
        "corner": at["omega_max"] + 8,
        "n_segments": n_segments,
        "supervisor.active": out - 24,
        "supervisor.checked": out - 16,
        "supervisor.turning": out - 12,
        "supervisor.omega": out - 8,
        "out.v": out,
        "out.omega": out + 8,
        "out.active": out + 24,
        "state": 16,  # after the magic number and the size
        "time": 32,
    }


def patch(data: bytes, at: int, fmt: str, value) -> bytes:
    return data[:at] + struct.pack(fmt, value) + data[at + struct.calcsize(fmt) :]


BAD_STATES = {
    "active +1e6": [("supervisor.active", "<i", 10**6), ("out.active", "<i", 10**6)],
    "active -1e6": [("supervisor.active", "<i", -(10**6)), ("out.active", "<i", -(10**6))],
    "no segments, huge radius": [("n_segments", "<i", 0), ("switch_radius", "<d", 1e300)],
    "active past the last": [("supervisor.active", "<i", 2), ("out.active", "<i", 2)],
    "NaN output": [("out.omega", "<d", math.nan)],
    "negative omega_max": [("omega_max", "<d", -1.0)],
    "infinite switch radius": [("switch_radius", "<d", math.inf)],
    "omega beyond omega_max": [("out.omega", "<d", 100.0)],
    "v neither 0 nor speed": [("out.v", "<d", 7.0)],
    "no such instance state": [("state", "<i", 12345)],
    "infinite time": [("time", "<d", math.inf)],
    "one segment bit": [("n_segments", "<i", 1)],
    "no such corner strategy": [("corner", "<i", 7)],
    "turn ends above where it starts": [("rotate_until_deg", "<d", 60.0)],
    "turn flag 2": [("supervisor.turning", "<i", 2)],
    "checked past the active segment": [("supervisor.checked", "<i", 1)],
    "checked -2": [("supervisor.checked", "<i", -2)],
    "NaN last omega": [("supervisor.omega", "<d", math.nan)],
    "last omega beyond omega_max": [("supervisor.omega", "<d", 50.0)],
}


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("label", sorted(BAD_STATES))
def test_a_bad_deserialized_state_is_an_error_with_a_log_line(version, label):
    from fmpy.fmi1 import FMICallException

    fmu = Slave(version)
    fmu.stepping()
    good = fmu.serialized()
    where = offsets(good)
    bad = good
    for name, fmt, value in BAD_STATES[label]:
        bad = patch(bad, where[name], fmt, value)
    assert bad != good
    fmu.log.clear()
    with pytest.raises(FMICallException):
        fmu.deserialize(bad)
    assert any("FMU state" in line for line in fmu.log), fmu.log
    # the untouched state still goes in, and gives finite outputs
    state = fmu.deserialize(good)
    (fmu.s.setFMUstate if version == 2 else fmu.s.setFMUState)(state)
    assert all(math.isfinite(v) for v in fmu.outputs())


@pytest.mark.parametrize("version", [2, 3])
def test_time_that_would_overflow_is_an_error(version):
    from fmpy.fmi1 import FMICallException

    fmu = Slave(version)
    fmu.stepping()
    fmu.s.doStep(0.02, 1e308)
    with pytest.raises(FMICallException):
        fmu.s.doStep(0.02 + 1e308, 1e308)
    assert any("overflow" in line for line in fmu.log), fmu.log[-3:]
    fmu = Slave(version)
    fmu.stepping()
    with pytest.raises(FMICallException):
        fmu.s.doStep(0.02, 1e-320)  # the time would not move
    assert any("resolution" in line for line in fmu.log), fmu.log[-3:]


AFTER_FREE = textwrap.dedent(
    """
    import sys
    from tests.test_fmu_fuzz import Slave
    version = int(sys.argv[1])
    fmu = Slave(version)
    fmu.stepping()
    s = fmu.s
    free = s.fmi2FreeInstance if version == 2 else s.fmi3FreeInstance
    st = s.getFMUstate() if version == 2 else s.getFMUState()
    import ctypes
    copy = ctypes.c_void_p(st.value)
    (s.fmi2FreeFMUstate if version == 2 else s.fmi3FreeFMUState)(s.component, ctypes.byref(st))
    try:  # a second free of the same state, through a copy of the pointer
        (s.fmi2FreeFMUstate if version == 2 else s.fmi3FreeFMUState)(s.component, ctypes.byref(copy))
        print("second free of the state accepted")
    except Exception:
        print("second free of the state refused")
    free(s.component)
    free(s.component)  # a second free of the instance: ignored
    try:
        s.doStep(0.02, 0.01)
        print("doStep after free accepted")
    except Exception:
        print("doStep after free refused")
    """
)


@pytest.mark.parametrize("version", [2, 3])
def test_a_second_free_and_a_step_after_free_are_refused(version):
    """The magic numbers cleared on free catch these while the memory is not reused (README)."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    proc = subprocess.run([sys.executable, "-c", AFTER_FREE, str(version)], capture_output=True, text=True, cwd=root, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split("\n")[:2] == ["second free of the state refused", "doStep after free refused"], proc.stdout
