"""The field model in C (fmu/src/kobuki_field.c) against its definitions: numpy's random numbers
bit for bit, kobuki_model's pure arithmetic (smoother, saturation, gyro table, quantisation,
encoders) exactly, the schema's bounds, the state struct's layout as the C compiler lays it
out, and the state as an FMU uses it: one flat struct that restores a bit-identical
continuation, instances that do not share anything.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

import harness.plants.kobuki_field as kf
import harness.plants.kobuki_model as km
from harness.cases.levels import MAX_LATENCY, steps_in
from harness.cases.loader import load_case
from harness.clib import C_FLAGS, c_compiler
from harness.errors import CaseError
from harness.plants import mujoco as mp
from harness.plants.mujoco import level_params, make_plant
from harness.plants.mujoco_lib import import_mujoco

mujoco = import_mujoco()
LIB = kf.library()
CASE = Path(__file__).resolve().parent.parent / "test_cases" / "paper_fig7_kobuki_obtuse.yaml"
RNG = np.random.default_rng(20261225)
#: Seeds: small, at the 32-bit boundary (one entropy word or two), large.
SEEDS = [0, 1, 2, 5, 9, 12345, 2**31, 2**32 - 1, 2**32, 2**32 + 1, 2**40 + 3, 2**63, 2**64 - 1, *RNG.integers(0, 2**63, 8)]


def _d():
    return ctypes.c_double()


# ---------------------------------------------------------------- numpy's random numbers


@pytest.mark.parametrize("n_words", [1, 2, 3, 4, 5, 8, 9])
def test_seed_sequence_is_numpys_for_any_entropy_length(n_words):
    for trial in range(20):
        words = RNG.integers(0, 2**32, n_words, dtype=np.uint64).astype(np.uint32)
        expected = np.random.SeedSequence(words).generate_state(10, np.uint32)
        out = (ctypes.c_uint32 * 10)()
        LIB.kobuki_seed_sequence((ctypes.c_uint32 * n_words)(*words.tolist()), n_words, out, 10)
        assert list(out) == expected.tolist(), (trial, words)


@pytest.mark.parametrize("seed", SEEDS)
def test_pcg64_is_numpys_state_and_raw_output(seed):
    rng = kf.KobukiPcg64()
    LIB.kobuki_pcg64_seed(rng, int(seed))
    numpy = np.random.PCG64(int(seed))
    state = numpy.state["state"]
    assert (rng.state_hi << 64 | rng.state_lo, rng.inc_hi << 64 | rng.inc_lo) == (state["state"], state["inc"])
    assert [LIB.kobuki_pcg64_next(rng) for _ in range(200)] == numpy.random_raw(200).tolist()


@pytest.mark.parametrize("seed", SEEDS)
def test_normals_are_numpys_in_the_order_drawn(seed):
    """A bias with one sigma, then samples with another: what the field model draws."""
    rng = kf.KobukiPcg64()
    LIB.kobuki_pcg64_seed(rng, int(seed))
    numpy = np.random.default_rng(int(seed))
    sigmas = [mp.GYRO_BIAS] + [mp.GYRO_NOISE, 0.0, 1.0, 0.37] * 500
    ours = [LIB.kobuki_normal(rng, 0.0, s) for s in sigmas]
    theirs = [float(numpy.normal(0.0, s)) for s in sigmas]
    assert ours == theirs
    assert LIB.kobuki_normal(rng, 2.5, 3.0) == float(numpy.normal(2.5, 3.0))  # loc + scale * z


# ---------------------------------------------------------------- the base's arithmetic


def _smoothed(smoother, last_v, last_omega, v, omega, h):
    p = kf.field_params("mujoco", 0.01, smoother=smoother)
    v_out, w_out = ctypes.c_double(v), ctypes.c_double(omega)
    LIB.kobuki_smooth(p, last_v, last_omega, v_out, w_out, h)
    return v_out.value, w_out.value


SMOOTHERS = [
    *km.SMOOTHERS.values(),
    km.Smoother("kobuki_core", 0.8, 1.1, 1.5, 2.0),
    km.Smoother("turtlebot", 0.8, 1.1, 1.5, 2.0),  # no speed limits
    km.Smoother("turtlebot", 0.3, 0.4, 0.5, 0.6, 0.25, 1.0),
]


@pytest.mark.parametrize("smoother", SMOOTHERS, ids=lambda s: f"{s.form}-{s.accel}-{s.speed_limit}")
def test_the_smoother_is_kobuki_models_exactly(smoother):
    commands = RNG.uniform(-1.5, 1.5, (3000, 4))
    commands[::7, 2:] = commands[::7, :2]  # no change asked
    commands[1::7, 2] = commands[1::7, 0] + smoother.accel * 0.02  # just at the limit
    commands[2::7, 3] = 0.0
    for h in (0.01, 0.02):
        for last_v, last_w, v, w in commands.tolist():
            assert _smoothed(smoother, last_v, last_w, v, w, h) == km.smooth(smoother, last_v, last_w, v, w, h)


def test_the_saturation_and_the_kinematics_are_kobuki_models_exactly():
    commands = RNG.uniform(-2.0, 2.0, (20000, 2)) * RNG.choice([1e-5, 1e-3, 0.1, 1.0, 50.0], (20000, 1))
    special = [(0.2, 0.0), (0.0, 1.0), (0.2, 0.0001), (0.2, -0.0001), (0.00011, 0.1), (0.1, 100.0), (0.1, 0.1001), (40.0, 0.001)]
    left, right = _d(), _d()
    for v, w in [*special, *commands.tolist()]:
        LIB.kobuki_saturated_wheel_speeds(v, w, left, right)
        assert (left.value, right.value) == km.saturated_wheel_speeds(v, w), (v, w)
        LIB.kobuki_wheel_speeds(v, w, left, right)
        assert (left.value, right.value) == km.wheel_speeds(v, w), (v, w)


def test_the_gyro_table_and_its_quantisation_are_kobuki_models_exactly():
    points = [math.radians(rate) for rate, _ in km.GYRO_ERROR_PER_REV]
    rates = [*points, *(p * (1 + 1e-15) for p in points), *RNG.uniform(-4.0, 4.0, 5000).tolist(), -1e3, 1e3, 0.0]
    for rate in rates:
        assert LIB.kobuki_gyro_scale_error(rate) == km.gyro_scale_error(rate), rate
    step = km.GYRO_HEADING_STEP
    angles = [*RNG.uniform(-50.0, 50.0, 5000).tolist(), *(k * step / 2 for k in range(-40, 41))]
    for angle in angles:
        assert LIB.kobuki_gyro_heading(angle) == km.gyro_heading(angle), angle
    assert LIB.kobuki_gyro_heading(2.5 * step) == 2 * step  # half to even, as Python's round
    for angle in [*RNG.uniform(-300.0, 300.0, 5000).tolist(), 0.0, -km.TICK_TO_RAD / 2, 2 * math.pi, 7 * km.TICK_TO_RAD]:
        assert LIB.kobuki_encoder_ticks(angle) == km.encoder_ticks(angle), angle


# ---------------------------------------------------------------- the parameters


def _init(**changes) -> tuple[int, str]:
    model = km.build_model()
    p = kf.field_params("mujoco-field", 0.02, 0.2, km.SMOOTHERS["turtlebot"], 1.0, mp.GYRO_BIAS, mp.GYRO_NOISE, 0)
    for name, value in changes.items():
        setattr(p, name, value)
    message = ctypes.create_string_buffer(kf.DEFINES["KOBUKI_FIELD_MESSAGE_SIZE"])
    status = LIB.kobuki_field_init(kf.KobukiFieldState(), p, model._address, message, len(message))
    return status, message.value.decode()


def test_the_c_side_refuses_what_the_schema_refuses_and_names_the_parameter():
    assert _init() == (kf.OK, "")
    bad = kf.CODES["KOBUKI_FIELD_BAD_PARAMS"]
    at_most = {
        "latency": MAX_LATENCY,
        "accel": mp.MAX_SMOOTHER_LIMIT,
        "angular_decel": mp.MAX_SMOOTHER_LIMIT,
        "speed_limit": mp.MAX_SMOOTHER_SPEED,
        "gyro_scale_error": mp.MAX_GYRO_SCALE_ERROR,
        "gyro_bias": mp.MAX_GYRO_SIGMA,
        "gyro_noise": mp.MAX_GYRO_SIGMA,
    }
    for name, largest in at_most.items():
        assert _init(**{name: largest})[0] == kf.OK, name
        status, message = _init(**{name: largest + 0.5})
        assert status == bad and message.startswith(f"{name} "), (name, message)
    refused = [("latency", -0.1), ("latency", 0.0305), ("control_period", 0.0015), ("control_period", 0.0), ("level", 3)]
    refused += [("smoother", 7), ("decel", 0.0), ("gyro_noise", math.nan), ("gyro_bias", -1e-9)]
    for name, value in refused:
        status, message = _init(**{name: value})
        assert status == bad and message.startswith(f"{name} "), (name, value, message)
    assert "got 0.0305" in _init(latency=0.0305)[1]


def test_the_latency_queue_holds_the_largest_latency_in_one_step_periods():
    model = km.build_model()
    largest = steps_in(MAX_LATENCY, model.opt.timestep, "latency")
    assert kf.DEFINES["KOBUKI_FIELD_MAX_LATENCY_STEPS"] == largest
    assert kf.DEFINES["KOBUKI_FIELD_QUEUE_CAPACITY"] == largest + 1
    assert _init(latency=MAX_LATENCY, control_period=model.opt.timestep)[0] == kf.OK


def test_a_seed_beyond_64_bits_is_a_case_error():
    with pytest.raises(CaseError, match=r"plant\.seed.*2\*\*64"):
        make_plant(dataclasses.replace(load_case(CASE), plant={"seed": 2**64}), "mujoco-field")


# ---------------------------------------------------------------- the library and its state


def test_the_library_uses_the_libmujoco_python_loaded():
    maps = Path("/proc/self/maps")
    if not maps.exists():
        pytest.skip("no /proc/self/maps on this system")
    mapped = {line.split()[-1] for line in maps.read_text().splitlines() if "libmujoco.so" in line}
    assert mapped == {str(kf.mujoco_library())}


def test_the_structs_are_the_c_compilers(tmp_path):
    lines = []
    for name, struct in kf.STRUCTS.items():
        lines.append(f'    printf("{name} %zu\\n", sizeof({name}));')
        lines += [f'    printf("{name}.{f} %zu\\n", offsetof({name}, {f}));' for f, _ in struct._fields_]
    probe = tmp_path / "probe.c"
    probe.write_text(
        '#include <stddef.h>\n#include <stdio.h>\n#include "kobuki_field.h"\nint main(void) {\n' + "\n".join(lines) + "\n}\n",
        encoding="utf-8",
    )
    include = kf.mujoco_library().parent / "include"
    cmd = [c_compiler("the probe"), *C_FLAGS.split(), "-std=c99", f"-I{kf.HEADER.parent}", f"-I{include}", str(probe)]
    subprocess.run([*cmd, "-o", str(tmp_path / "probe")], check=True, capture_output=True, text=True)
    printed = subprocess.run([str(tmp_path / "probe")], check=True, capture_output=True, text=True).stdout
    ours = {}
    for name, struct in kf.STRUCTS.items():
        ours[name] = str(ctypes.sizeof(struct))
        ours.update({f"{name}.{f}": str(getattr(struct, f).offset) for f, _ in struct._fields_})
    assert dict(line.split() for line in printed.splitlines()) == ours
    assert not any(issubclass(t, ctypes._Pointer) for _, t in kf.KobukiFieldState._fields_)  # memcpy-able


def _pose_run(plant, commands):
    out = []
    for v, w in commands:
        out.append((*plant.step(v, w), *plant.measure()))
    return out


def test_a_saved_state_continues_bit_for_bit():
    """What an FMU's get/set state does: the struct by memcpy, MuJoCo's data by mj_copyData."""
    case = dataclasses.replace(load_case(CASE), plant={"smoother": "kobuki_core", "latency": 0.1, "seed": 4})
    plant = make_plant(case, "mujoco-field")
    commands = [(0.2 + 0.1 * math.sin(k / 9), 0.8 * math.cos(k / 13)) for k in range(120)]
    _pose_run(plant, commands[:60])
    saved_state = bytes(plant._state)
    saved_data = mujoco.MjData(plant.model)
    mujoco.mj_copyData(saved_data, plant.model, plant.data)
    first = _pose_run(plant, commands[60:])
    _pose_run(plant, commands[:30])  # elsewhere meanwhile
    ctypes.memmove(ctypes.addressof(plant._state), saved_state, len(saved_state))
    mujoco.mj_copyData(plant.data, plant.model, saved_data)
    assert _pose_run(plant, commands[60:]) == first
    assert LIB.kobuki_field_check_state(plant._state, plant.model._address) == kf.OK
    stranger = kf.KobukiFieldState.from_buffer_copy(plant._state)
    stranger.version += 1
    assert LIB.kobuki_field_check_state(stranger, plant.model._address) == kf.CODES["KOBUKI_FIELD_BAD_MODEL"]


def test_two_instances_share_nothing():
    """Latency 0.1 and 0.3 s, stepped in turn, are the two runs made one after the other."""
    base = load_case(CASE)
    commands = [(0.25, 0.6 * math.sin(k / 11)) for k in range(100)]

    def plant(latency):
        return make_plant(dataclasses.replace(base, plant={"latency": latency, "seed": 1}), "mujoco-field")

    alone = [_pose_run(plant(latency), commands) for latency in (0.1, 0.3)]
    a, b = plant(0.1), plant(0.3)
    together = ([], [])
    for command in commands:
        together[0].extend(_pose_run(a, [command]))
        together[1].extend(_pose_run(b, [command]))
    assert list(together) == alone
    assert alone[0] != alone[1]


def test_the_level_codes_are_the_levels():
    assert set(kf.LEVEL_CODES) == set(mp.LEVELS)
    assert set(kf.SMOOTHER_CODES) - {None} == set(km.SMOOTHER_FORMS)
    assert level_params("mujoco").seed <= kf.MAX_SEED


# ---------------------------------------------------------------- the loop against the Python one it replaced


class PythonLoop:
    """The MuJoCo plant's control period as Python ran it (its own MjData): the definition the C loop keeps."""

    def __init__(self, model, initial, period, params):
        self.m, self.d, self.p, self.period = model, mujoco.MjData(model), params, period
        self.nstep = steps_in(period, model.opt.timestep, "period")
        self.latency = steps_in(params.latency, model.opt.timestep, "latency") if params.latency > 0 else 0
        self.adr = int(model.jnt_qposadr[model.joint(km.BASE_JOINT).id])
        self.wheels = [int(model.jnt_qposadr[model.joint(n).id]) for n in km.WHEEL_JOINTS]
        self.ctrl = [int(model.actuator(n).id) for n in km.WHEEL_MOTORS]
        mujoco.mj_resetData(model, self.d)
        mujoco.mj_step(model, self.d, round(0.5 / model.opt.timestep))
        settled = self.d.qpos[self.adr : self.adr + 7].copy()
        mujoco.mj_resetData(model, self.d)
        x0, y0, th0 = self.initial = initial
        half = 0.5 * (th0 - mp.heading_of(settled[3:7]))
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, np.array([math.cos(half), 0.0, 0.0, math.sin(half)]), settled[3:7])
        self.d.qpos[self.adr : self.adr + 7] = [x0, y0, settled[2], *quat]
        mujoco.mj_forward(model, self.d)
        self.steps, self.heading, self.command, self.pending = 0, th0, (0.0, 0.0), []
        self.rng = np.random.default_rng(params.seed)
        self.bias = float(self.rng.normal(0.0, params.gyro_bias))
        self.angle, self.ticks, self.estimate = 0.0, [0, 0], initial

    def step(self, v, omega):
        if self.p.smoother is not None:
            self.command = v, omega = km.smooth(self.p.smoother, *self.command, v, omega, self.period)
        left, right = km.saturated_wheel_speeds(v, omega) if self.p.saturated else km.wheel_speeds(v, omega)
        self.pending.append((self.steps + self.latency, left, right))
        end = self.steps + self.nstep
        while self.steps < end:
            while self.pending and self.pending[0][0] <= self.steps:
                _, self.d.ctrl[self.ctrl[0]], self.d.ctrl[self.ctrl[1]] = self.pending.pop(0)
            stop = min(self.pending[0][0], end) if self.pending else end
            mujoco.mj_step(self.m, self.d, stop - self.steps)
            self.steps = stop
        x, y, _, qw, qx, qy, qz = self.d.qpos[self.adr : self.adr + 7].tolist()
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        previous = self.heading
        self.heading = previous + math.remainder(yaw - previous, math.tau)
        if self.p.field:
            ticks = [km.encoder_ticks(self.d.qpos[a]) for a in self.wheels]
            dl, dr = ((t - t0) * km.TICK_TO_RAD * km.WHEEL_RADIUS for t, t0 in zip(ticks, self.ticks))
            self.ticks = ticks
            true_rate = (self.heading - previous) / self.period
            rate = true_rate * (1.0 + self.p.gyro_scale_error * km.gyro_scale_error(true_rate))
            rate += self.bias + float(self.rng.normal(0.0, self.p.gyro_noise))
            ex, ey, eth = self.estimate
            self.angle += rate * self.period
            th_new = self.initial[2] + km.gyro_heading(self.angle)
            ds, mid = 0.5 * (dl + dr), 0.5 * (eth + th_new)
            self.estimate = (ex + ds * math.cos(mid), ey + ds * math.sin(mid), th_new)
        return (x, y, self.heading), (self.estimate if self.p.field else (x, y, self.heading))


@pytest.mark.parametrize(
    "level, plant",
    [
        ("mujoco-ideal", {}),
        ("mujoco", {"smoother": "kobuki_core"}),
        ("mujoco-field", {}),
        ("mujoco-field", {"smoother": "turtlebot", "latency": 0.07, "seed": 2**33 + 5, "gyro_noise": 0.02, "gyro_bias": 0.01}),
        ("mujoco-field", {"latency": 0.0, "gyro_scale_error": -3.0, "seed": 11}),
    ],
)
def test_the_c_loop_is_the_python_loop_bit_for_bit(level, plant):
    case = dataclasses.replace(load_case(CASE), plant=plant)
    c_plant = make_plant(case, level)
    s = case.initial_state
    python = PythonLoop(c_plant.model, (s.x, s.y, s.heading), c_plant.control_period, c_plant.params)
    for k in range(250):
        v, omega = 0.3 * math.sin(k / 17) + 0.1, 1.2 * math.sin(k / 7)
        assert (c_plant.step(v, omega), c_plant.measure()) == python.step(v, omega), k
