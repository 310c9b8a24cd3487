"""A fuzzer of the controller FMU: random call sequences, random values and random serialized
states against the built FMU (FMI 2.0 or 3.0), in this process.

Each cycle instantiates the FMU, makes 5 to 40 calls drawn at random (setters of every variable
with values from NaN, infinities, huge, tiny, negative and ordinary numbers; n_waypoints from
-1e6 to 1e6; set-up, initialization, steps at the right and the wrong time and of any size,
terminate, reset, outputs read; FMU states got, set, freed, serialized and deserialized, the
bytes corrupted on the way: random bytes anywhere, doubles and integers from the pools above
written at any offset and, more often, into the state's first and last 64 bytes, where its
instance state, supervisor and outputs lie), then frees what it holds. What it checks: no
output read with status OK is NaN or infinite (`nan_with_ok`), the process survives (run it
in a subprocess: a signal kills only that), and the resident memory, measured after a tenth
of the cycles and at the end, does not grow (`rss_growth`, bytes).

`python -m harness.fmu.fuzz --fmi 2 --cycles 10000 --seed 1 [--fmu PATH]` prints one JSON
object: the counts of calls, of calls refused (error status), states deserialized and
refused, the NaN-with-OK findings and the RSS growth.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import struct
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

from harness.backends.fmu import open_slave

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


@dataclass
class FuzzReport:
    fmi_version: int
    cycles: int
    seed: int
    calls: int = 0
    refused: int = 0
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
        by_type: dict[str, list] = {}
        for var in md.modelVariables:
            by_type.setdefault(var.type, []).append(var)
        self.reals = [v.valueReference for v in by_type.get("Real", []) + by_type.get("Float64", [])]
        self.ints = [v.valueReference for v in by_type.get("Integer", []) + by_type.get("Int32", [])]
        self.outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type in ("Real", "Float64")]
        self.arrays = {v.valueReference: 64 for v in md.modelVariables if getattr(v, "dimensions", None)}
        self.slave = open_slave(fmi_version, self.unzipdir, md, self._quiet, instance_name="fuzz")
        from fmpy.fmi1 import FMICallException

        self.Refused = FMICallException

    def _quiet(self, status: int, message: bytes) -> None:
        self.report.messages += 1

    def call(self, fn, *args):
        self.report.calls += 1
        try:
            return True, fn(*args)
        except self.Refused:
            self.report.refused += 1
            return False, None

    def cycle(self) -> None:
        rng, s, v = self.rng, self.slave, self.v
        s.instantiate_again()
        states: list = []
        t = 0.0
        get_real = s.getReal if v == 2 else s.getFloat64
        set_real = s.setReal if v == 2 else s.setFloat64
        get_int = s.getInteger if v == 2 else s.getInt32
        set_int = s.setInteger if v == 2 else s.setInt32
        for _ in range(rng.randint(5, 40)):
            op = rng.random()
            if op < 0.25:
                vr = rng.choice(self.reals + [9999])
                n = self.arrays.get(vr, 1)
                self.call(set_real, [vr], [_value(rng) for _ in range(n)])
            elif op < 0.30:
                self.call(set_int, [rng.choice(self.ints + [9999])], [rng.choice(INTS)])
            elif op < 0.34:
                # a sensible configuration now and then, so that steps happen
                self.call(set_int, [self.ints[0]], [rng.randint(2, 4)]) if self.ints else None
            elif op < 0.42:
                if v == 2:
                    self.call(s.setupExperiment)
                    self.call(s.enterInitializationMode)
                else:
                    self.call(s.enterInitializationMode)
                self.call(s.exitInitializationMode)
            elif op < 0.62:
                h = rng.choice((0.01, 0.1, 1.0, 1e308, 1e-320, -0.01, math.nan, math.inf))
                at = t if rng.random() < 0.8 else _value(rng)
                ok, _ = self.call(s.doStep, at, h)
                if ok:
                    t = at + h
            elif op < 0.74:
                vrs = list(self.outputs)
                ok, values = self.call(get_real, vrs)
                if ok:
                    self.report.outputs_read += 1
                    if not all(math.isfinite(x) for x in values):
                        self.report.nan_with_ok.append({"values": [repr(x) for x in values]})
                self.call(get_int, list(self.ints))
            elif op < 0.80:
                ok, st = self.call(s.getFMUstate if v == 2 else s.getFMUState)
                if ok:
                    states.append(st)
            elif op < 0.84 and states:
                self.call(s.setFMUstate if v == 2 else s.setFMUState, rng.choice(states))
            elif op < 0.94 and states:
                st = rng.choice(states)
                ok, data = self.call(s.serializeFMUstate if v == 2 else s.serializeFMUState, st)
                if ok:
                    bad = corrupt(data, rng) if rng.random() < 0.8 else data
                    self.report.states_deserialized += 1
                    ok, new = self.call(s.deSerializeFMUstate if v == 2 else s.deserializeFMUState, bad)
                    if ok:
                        states.append(new)
                        if self.call(s.setFMUstate if v == 2 else s.setFMUState, new)[0]:
                            ok, values = self.call(get_real, list(self.outputs))
                            if ok and not all(math.isfinite(x) for x in values):
                                self.report.nan_with_ok.append({"values": [repr(x) for x in values], "state": bad.hex()})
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


def fuzz(fmi_version: int, cycles: int, seed: int = 0, fmu: Path | None = None) -> FuzzReport:
    """Run `cycles` random cycles on the controller FMU of `fmi_version` (built if need be)."""
    if fmu is None:
        from harness.fmu.build import ensure_fmu

        fmu = ensure_fmu(fmi_version)
    report = FuzzReport(fmi_version, cycles, seed)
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
    parser = argparse.ArgumentParser(prog="python -m harness.fmu.fuzz", description=__doc__.split("\n")[0])
    parser.add_argument("--fmi", type=int, choices=(2, 3), required=True)
    parser.add_argument("--cycles", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--fmu", type=Path, help="the FMU (default: built in the harness's FMU folder)")
    args = parser.parse_args(argv)
    report = fuzz(args.fmi, args.cycles, args.seed, args.fmu)
    json.dump(asdict(report), sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
