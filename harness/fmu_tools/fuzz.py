"""A fuzzer of the project's FMUs: the controller (TFLController), the plant (Unicycle) and the
other path followers (PurePursuit, RegulatedPurePursuit).

Random call sequences, random values and random serialized states against the built FMU (FMI 2.0
or 3.0), in this process, driven by the FMU's model description (its variables, their types,
causalities, value references, array sizes and start values), not by a table of one model.

Each cycle instantiates the FMU, makes 5 to 40 calls drawn at random: setters of every variable
(outputs and the independent time too, and a value reference no variable has) with values from
NaN, infinities, huge, tiny, negative and ordinary numbers, integers from -2**31 to 2**31-1;
now and then a settable variable near its start value, so that steps happen; several value
references in one call, repeated ones among them, and in FMI 3.0 a count of values that does
not match; set-up and initialization with a start time (and a stop time) from the same pools;
steps at the right and the wrong time and of any size; terminate, reset, debug logging with
known and unknown categories; every variable read; FMU states got, set, freed, serialized and
deserialized, the bytes corrupted on the way (random bytes anywhere, doubles and integers from
the pools above written at any offset and, more often, into the state's first and last 64
bytes, where its instance state and the model's last fields lie); then it frees what it holds.

What it checks: every refused call (error status) logs a message (`silent_refusals` counts
those that do not); no value read with status OK is NaN or infinite (`nan_with_ok`: any variable,
FMI 2.0's last successful time, FMI 3.0 doStep's lastSuccessfulTime; each finding with the
cycle's calls up to it), the process survives (run it in a subprocess: a signal kills only
that), and the resident memory, measured after a tenth of the cycles and at the end, does not
grow (`rss_growth`, bytes).

`python -m harness.fmu_tools.fuzz --fmi 2 --cycles 10000 --seed 1 [--model Unicycle] [--fmu PATH]`
prints one JSON object: the counts of calls, of calls refused (error status), states
deserialized and refused, values read, the NaN-with-OK findings and the RSS growth.
The model defaults to the controller; `--fmu` defaults to the one built in the harness's FMU folder.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import random
import struct
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

from harness.backends.fmu import open_slave
from harness.fmu.model import PURSUIT_MODELS

#: The FMUs of the project the fuzzer knows how to build (harness.fmu.model.MODELS).
FUZZED_MODELS = ("TFLController", "Unicycle", "Kobuki") + tuple(PURSUIT_MODELS)

VALUES = (
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    1e300,
    -1e300,
    5e-324,
    -5e-324,
    0.0,
    -0.0,
    1e-300,
    -1.0,
    1.0,
    2.0,
    0.5,
    10.0,
    64.0,
)
INTS = (-(2**31), -1_000_000, -1, 0, 1, 2, 3, 63, 64, 65, 1_000_000, 2**31 - 1)
STEP_SIZES = (0.01, 0.1, 1.0, 1e308, 1e300, 1e-320, -0.01, math.nan, math.inf)
#: Start and stop times: ordinary ones and those at the ends of the range, where the time's
#: arithmetic (start + n * h) overflows or stops moving.
TIMES = (0.0, 1.0, -1.0, 1e15, -1e308, 1e308, -1e300, 1e300, math.nan, math.inf, -math.inf)
#: A value reference no variable of either FMU has.
NO_SUCH_VR = 9999
#: Debug-logging categories: the two the FMUs define, and ones they do not.
CATEGORIES = ("logEvents", "logStatusError", "logAll", "", "%s%n")


@dataclass
class FuzzReport:
    fmi_version: int
    cycles: int
    seed: int
    model: str = "TFLController"
    calls: int = 0
    refused: int = 0
    #: refused calls that logged no message (every refusal should say why)
    silent_refusals: int = 0
    states_deserialized: int = 0
    states_refused: int = 0
    outputs_read: int = 0
    messages: int = 0
    nan_with_ok: list = field(default_factory=list)
    rss_growth: int = 0


def rss_bytes() -> int:
    """Resident set size of this process (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4096
    except OSError:
        return 0


def _value(rng: random.Random) -> float:
    return rng.choice(VALUES) if rng.random() < 0.7 else rng.uniform(-100.0, 100.0)


def _time(rng: random.Random) -> float:
    """A start or stop time: 0 half the time, else one of TIMES."""
    return 0.0 if rng.random() < 0.5 else rng.choice(TIMES)


def corrupt(data: bytes, rng: random.Random) -> bytes:
    """`data` with a few random changes (see the module's docstring)."""
    buf = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        kind = rng.random()
        region = rng.random()
        if region < 0.35:
            lo, hi = 0, min(64, len(buf))
        elif region < 0.7:
            lo, hi = max(0, len(buf) - 64), len(buf)
        else:
            lo, hi = 0, len(buf)
        if kind < 0.4 and hi - lo >= 8:
            at = rng.randrange(lo, hi - 7)
            buf[at : at + 8] = struct.pack("<d", _value(rng))
        elif kind < 0.8 and hi - lo >= 4:
            at = rng.randrange(lo, hi - 3)
            buf[at : at + 4] = struct.pack("<i", rng.choice(INTS))
        else:
            at = rng.randrange(lo, hi)
            buf[at] = rng.randrange(256)
    if rng.random() < 0.05:
        return bytes(rng.randrange(256) for _ in range(len(buf)))
    return bytes(buf)


@dataclass(frozen=True)
class _Var:
    name: str
    vr: int
    kind: str  # "real", "int" or "bool"
    causality: str
    size: int  # values it takes: 1, or an FMI 3.0 array's length
    start: float | int | None


_KINDS = {"Real": "real", "Float64": "real", "Integer": "int", "Int32": "int", "Boolean": "bool"}


def _variables(md) -> list[_Var]:
    """The model description's variables of the types the FMUs use."""
    out = []
    for v in md.modelVariables:
        kind = _KINDS.get(v.type)
        if kind is None:
            continue
        size = 1
        for d in getattr(v, "dimensions", None) or ():
            size *= int(d.start)
        start = None
        if v.start is not None and size == 1:
            text = str(v.start)
            start = (text.lower() == "true") if kind == "bool" else int(text) if kind == "int" else float(text)
        out.append(_Var(v.name, v.valueReference, kind, v.causality, size, start))
    return out


def _brief(arg) -> str:
    if isinstance(arg, (bytes, bytearray)):
        return f"<{len(arg)} bytes>"
    if isinstance(arg, list) and len(arg) > 6:
        return f"[{', '.join(map(repr, arg[:3]))}, ... {len(arg)} values]"
    if hasattr(arg, "value") and not isinstance(arg, (int, float)):
        return "<FMU state>"
    return repr(arg)


class _Driver:
    """One FMU, opened once; `cycle()` runs one random call sequence on a fresh instance."""

    def __init__(self, fmi_version: int, fmu: Path, report: FuzzReport, rng: random.Random) -> None:
        from fmpy import extract, read_model_description

        self.v = fmi_version
        self.report = report
        self.rng = rng
        self.unzipdir = extract(str(fmu))
        md = read_model_description(self.unzipdir)
        self.md = md
        variables = _variables(md)
        self.by_kind = {k: [v for v in variables if v.kind == k] for k in ("real", "int", "bool")}
        self.settable = [v for v in variables if v.causality in ("input", "parameter") and v.size == 1]
        self.slave = open_slave(fmi_version, self.unzipdir, md, self._quiet, instance_name="fuzz")
        from fmpy.fmi1 import FMICallException

        self.Refused = FMICallException
        s, two = self.slave, fmi_version == 2
        self.get = {"real": s.getReal if two else s.getFloat64, "int": s.getInteger if two else s.getInt32, "bool": s.getBoolean}
        self.set = {"real": s.setReal if two else s.setFloat64, "int": s.setInteger if two else s.setInt32, "bool": s.setBoolean}
        self.trace: list = []
        self.cycle_index = 0
        self.serialize = s.serializeFMUstate if fmi_version == 2 else self._serialize_3
        self.deserialize = s.deSerializeFMUstate if fmi_version == 2 else self._deserialize_3

    def _serialize_3(self, state) -> bytes:
        """fmi3SerializeFMUState into a byte array passed as it is. fmpy's serializeFMUState and
        deserializeFMUState cast their buffer, a reference cycle only the cyclic collector frees,
        which counts objects, not bytes: with the Kobuki's 240 KB states, tens of MB piled up
        between its runs and read as a leak."""
        s = self.slave
        size = ctypes.c_size_t()
        s.fmi3SerializedFMUStateSize(s.component, state, ctypes.byref(size))
        buffer = (ctypes.c_uint8 * size.value)()
        s.fmi3SerializeFMUState(s.component, state, buffer, size)
        return bytes(buffer)

    def _deserialize_3(self, data: bytes):
        """fmi3DeserializeFMUState from a byte array passed as it is (see _serialize_3)."""
        from fmpy.fmi3 import fmi3FMUState

        state = fmi3FMUState()
        buffer = (ctypes.c_uint8 * len(data)).from_buffer_copy(data)
        self.slave.fmi3DeserializeFMUState(self.slave.component, buffer, len(data), ctypes.byref(state))
        return state

    def _quiet(self, status: int, message: bytes) -> None:
        self.report.messages += 1

    def call(self, fn, *args):
        self.report.calls += 1
        # the call as text, made now: the trace holds no values array or state object
        self.trace.append(f"{getattr(fn, '__name__', '?')}({', '.join(map(_brief, args))})")
        messages = self.report.messages
        try:
            return True, fn(*args)
        except self.Refused:
            self.report.refused += 1
            if self.report.messages == messages:
                self.report.silent_refusals += 1
            self.trace.append("-> refused")
            return False, None

    def finding(self, what: str, values, **extra) -> None:
        self.report.nan_with_ok.append(
            {"cycle": self.cycle_index, "read": what, "values": [repr(x) for x in values], "calls": list(self.trace), **extra}
        )

    def _values(self, var: _Var, rng: random.Random) -> list:
        n = var.size
        if var.kind == "real":
            return [_value(rng) for _ in range(n)]
        if var.kind == "int":
            return [rng.choice(INTS) for _ in range(n)]
        return [rng.random() < 0.5 for _ in range(n)]

    def _sensible(self, var: _Var, rng: random.Random):
        """A value near the variable's start, the kind a well-behaved importer sets."""
        if var.kind == "int":
            return (var.start or 0) + rng.randint(0, 2)
        if var.kind == "bool":
            return bool(var.start)
        start = var.start or 0.0
        return start * rng.uniform(0.5, 2.0) if start else rng.uniform(-2.0, 2.0)

    def _any_var(self, kind: str, rng: random.Random) -> _Var:
        pool = self.by_kind[kind]
        if not pool or rng.random() < 0.05:
            return _Var("?", NO_SUCH_VR, kind, "none", 1, None)
        return rng.choice(pool)

    def read_all(self) -> None:
        """Every scalar variable, by type; a NaN or infinity read with status OK is a finding."""
        for kind in ("real", "int", "bool"):
            scalars = [v for v in self.by_kind[kind] if v.size == 1]
            if not scalars:
                continue
            ok, values = self.call(self.get[kind], [v.vr for v in scalars])
            if ok and kind == "real":
                self.report.outputs_read += 1
                if not all(math.isfinite(x) for x in values):
                    self.finding(", ".join(v.name for v in scalars), values)

    def cycle(self) -> None:
        rng, s, v = self.rng, self.slave, self.v
        self.trace = []
        s.instantiate_again()
        states: list = []
        t = 0.0
        for _ in range(rng.randint(5, 40)):
            op = rng.random()
            if op < 0.20:
                var = self._any_var("real", rng)
                self.call(self.set["real"], [var.vr], self._values(var, rng))
            elif op < 0.25:
                kind = "int" if rng.random() < 0.7 else "bool"
                var = self._any_var(kind, rng)
                self.call(self.set[kind], [var.vr], self._values(var, rng))
            elif op < 0.31:
                if self.settable:  # a sensible configuration now and then, so that steps happen
                    var = rng.choice(self.settable)
                    self.call(self.set[var.kind], [var.vr], [self._sensible(var, rng)])
            elif op < 0.33:
                kind = rng.choice(("real", "int", "bool"))
                vars_ = [self._any_var(kind, rng) for _ in range(rng.randint(1, 6))]
                values = [x for var in vars_ for x in self._values(var, rng)]
                if v == 3 and rng.random() < 0.5:  # a count of values that does not match
                    values = values[:-1] if rng.random() < 0.5 else values + values[:1]
                vrs = [var.vr for var in vars_]
                if rng.random() < 0.5:
                    self.call(self.set[kind], vrs, values)
                else:
                    self.call(self.get[kind], vrs, *((len(values),) if v == 3 else ()))
            elif op < 0.41:
                start = _time(rng)
                stop = None if rng.random() < 0.7 else _time(rng)
                if v == 2:
                    self.call(s.setupExperiment, None, start, stop)
                    self.call(s.enterInitializationMode)
                else:
                    self.call(s.enterInitializationMode, None, start, stop)
                if self.call(s.exitInitializationMode)[0]:
                    t = start
            elif op < 0.59:
                h = rng.choice(STEP_SIZES)
                at = t if rng.random() < 0.8 else _value(rng)
                ok, result = self.call(s.doStep, at, h)
                if ok:
                    t = at + h
                    if v == 3 and not math.isfinite(result[3]):
                        self.finding("fmi3DoStep lastSuccessfulTime", [result[3]])
            elif op < 0.71:
                self.read_all()
                if v == 2:
                    ok, last = self.call(s.getRealStatus, 2)  # fmi2LastSuccessfulTime
                    if ok and not math.isfinite(last):
                        self.finding("fmi2GetRealStatus(fmi2LastSuccessfulTime)", [last])
            elif op < 0.73:
                self.call(s.terminate)
            elif op < 0.74:
                self.call(s.setDebugLogging, rng.random() < 0.5, rng.sample(CATEGORIES, rng.randint(0, 2)))
            elif op < 0.80:
                ok, st = self.call(s.getFMUstate if v == 2 else s.getFMUState)
                if ok:
                    states.append(st)
            elif op < 0.84 and states:
                self.call(s.setFMUstate if v == 2 else s.setFMUState, rng.choice(states))
            elif op < 0.94 and states:
                st = rng.choice(states)
                ok, data = self.call(self.serialize, st)
                if ok:
                    bad = corrupt(data, rng) if rng.random() < 0.8 else data
                    self.report.states_deserialized += 1
                    ok, new = self.call(self.deserialize, bad)
                    if ok:
                        states.append(new)
                        if self.call(s.setFMUstate if v == 2 else s.setFMUState, new)[0]:
                            before = len(self.report.nan_with_ok)
                            self.read_all()
                            for found in self.report.nan_with_ok[before:]:
                                found["state"] = bad.hex()
                    else:
                        self.report.states_refused += 1
            elif op < 0.97:
                self.call(s.reset)
                t = 0.0
            elif states:
                st = states.pop(rng.randrange(len(states)))
                self.call(s.freeFMUstate if v == 2 else s.freeFMUState, st)
        for st in states:
            self.call(s.freeFMUstate if v == 2 else s.freeFMUState, st)
        # fmpy's freeInstance also unloads the library: free the instance only.
        (s.fmi2FreeInstance if v == 2 else s.fmi3FreeInstance)(s.component)
        self.cycle_index += 1


def fuzz(fmi_version: int, cycles: int, seed: int = 0, fmu: Path | None = None, model: str = "TFLController") -> FuzzReport:
    """Run `cycles` random cycles on the FMU `model` of `fmi_version` (`fmu`, else the built one,
    built if need be)."""
    if fmu is None:
        from harness.fmu.build import ensure_fmu

        fmu = ensure_fmu(fmi_version, model)
    report = FuzzReport(fmi_version, cycles, seed, model)
    driver = _Driver(fmi_version, Path(fmu), report, random.Random(seed))
    warm = max(1, cycles // 10)
    for _ in range(warm):
        driver.cycle()
    before = rss_bytes()
    for _ in range(cycles - warm):
        driver.cycle()
    report.rss_growth = rss_bytes() - before
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m harness.fmu_tools.fuzz", description=__doc__.split("\n")[0])
    parser.add_argument("--fmi", type=int, choices=(2, 3), required=True)
    parser.add_argument("--model", choices=FUZZED_MODELS, default="TFLController", help="the FMU (default: the controller)")
    parser.add_argument("--cycles", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fmu", type=Path, help="the FMU file (default: built in the harness's FMU folder)")
    args = parser.parse_args(argv)
    report = fuzz(args.fmi, args.cycles, args.seed, args.fmu, args.model)
    json.dump(asdict(report), sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
