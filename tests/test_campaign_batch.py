"""The batch kinematic engine equals the scalar engine, step by step, over random scenarios."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.cases.loader import SHIPPED_CASES, load_case
from harness.cases.space import make_scenario, read_base
from harness.core.controller import CORNER_STRATEGIES
from harness.errors import BackendError, SimulationDiverged
from harness.sim.batch import MAX_THREADS, MAX_WAYPOINTS, run_batch, supports
from harness.sim.runner import run_case

BASE = read_base(SHIPPED_CASES / "turn_085_left.yaml")


def random_scenarios(n: int, seed: int):
    """Corners and zig-zags with random gains, speeds, radii, saturation, periods, starts and
    corner strategies."""
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(n):
        if rng.random() < 0.5:
            path = {"corner": {"turn_deg": rng.uniform(-180, 180), "leg_in": rng.uniform(0.3, 2), "leg_out": rng.uniform(0.3, 2)}}
        else:
            path = {"zigzag": {"n": int(rng.integers(1, 7)), "leg": rng.uniform(0.2, 1.5), "turn_deg": rng.uniform(0, 150)}}
        k1 = rng.uniform(0.2, 6)
        params = {
            "controller.k1": k1,
            # both sides of condition (22), k2 > 2 sqrt(k1)
            "controller.k2": 2 * math.sqrt(k1) * rng.uniform(0.5, 2),
            "controller.speed": rng.uniform(0.05, 1.5),
            "controller.switch_radius": rng.uniform(0.02, 0.6),
            "controller.omega_max": None if rng.random() < 0.15 else rng.uniform(0.5, 6),
            "controller.period": float(rng.choice([0.005, 0.01, 0.02, 0.05])),
            "initial_state.x": rng.uniform(-0.5, 0.5),
            "initial_state.y": rng.uniform(-1, 1),
            "initial_state.heading": rng.uniform(-math.pi, math.pi),
            "duration": rng.uniform(2, 15),
            "controller.corner": str(rng.choice(CORNER_STRATEGIES)),
        }
        if rng.random() < 0.3:  # the corner strategies' own settings too
            above = rng.uniform(10, 170)
            params.update(
                {
                    "controller.rotate_above_deg": above,
                    "controller.rotate_until_deg": rng.uniform(1, min(above, 89)),
                    "controller.rotate_speed": rng.uniform(0.3, 4),
                    "controller.rotate_accel": rng.uniform(0.5, 10),
                }
            )
        scenario = make_scenario(BASE, params, path=path, expect={}, name=f"random_{i}")
        assert scenario.ok, scenario.error
        cases.append(scenario.case)
    return cases


def test_batch_equals_scalar_at_every_step_over_random_scenarios():
    cases = random_scenarios(300, seed=20261214)
    batch = run_batch(cases)
    outcomes = set()
    for case, b in zip(cases, batch):
        s = run_case(case, "kinematic", "python")
        assert len(b.trajectory) == len(s.trajectory), case.name
        for name in ("x", "y"):
            assert np.max(np.abs(getattr(b.trajectory, name) - getattr(s.trajectory, name))) <= 1e-9, (case.name, name)
        assert np.max(np.abs(b.trajectory.theta - s.trajectory.theta)) <= 1e-9
        assert np.array_equal(b.trajectory.active, s.trajectory.active), case.name
        assert b.trajectory.goal_step == s.trajectory.goal_step
        assert b.metrics == s.metrics, case.name
        assert [c.passed for c in b.criteria] == [c.passed for c in s.criteria]
        outcomes.add(tuple(seg.direction for seg in s.metrics.segments[:2]))
    # the sample covers the outcomes a campaign maps, not only goals, and every strategy
    assert {("forward", "forward"), ("forward", "reversed")} <= outcomes
    assert {c.controller.corner for c in cases} == set(CORNER_STRATEGIES)


def test_runs_that_start_alike_share_their_first_leg_and_equal_the_scalar_runs():
    """A corner map's scenarios share their steps up to the corner (the C loop copies them from
    the first run with the same start): every run still equals its scalar run bit for bit,
    those that end before the corner, on the way to it, and after it."""
    from harness.sim import batch

    cases = []
    for corner in CORNER_STRATEGIES:
        for speed in (0.2, 0.5):
            for turn in (10.0, 95.0, 170.0):
                for duration in (2.0, 30.0):  # at 0.2 m/s the corner is 7.5 s away
                    params = {"path.corner.turn_deg": turn, "controller.speed": speed, "controller.corner": corner}
                    path = {"corner": {"turn_deg": 0.0, "leg_in": 1.5, "leg_out": 1.5}}
                    cases.append(make_scenario(BASE, {**params, "duration": duration}, path=path, expect={}).case)
    assert len(list(batch._chunks(cases))) == 1  # one chunk: the runs of each start after the first copy its leg
    for case, b in zip(cases, run_batch(cases, threads=1)):
        s = run_case(case)
        for name in ("x", "y", "theta", "v", "omega", "active"):
            assert np.array_equal(getattr(b.trajectory, name), getattr(s.trajectory, name)), (case.name, name)
        assert b.metrics == s.metrics and b.trajectory.goal_step == s.trajectory.goal_step, case.name


def test_batch_runs_the_shipped_kinematic_cases_as_the_scalar_engine():
    cases = [load_case(SHIPPED_CASES / f"{n}.yaml") for n in ("paper_fig7_kobuki_obtuse", "turn_090_left_exact", "zigzag_60deg")]
    for case, b in zip(cases, run_batch(cases)):
        s = run_case(case)
        assert np.array_equal(b.trajectory.x, s.trajectory.x) and b.passed == s.passed


def test_batch_refuses_what_it_cannot_run_exactly():
    case = load_case(SHIPPED_CASES / "turn_085_left.yaml")
    assert supports(case) and not supports(case, "mujoco")
    long_path = make_scenario(
        BASE, {}, path={"zigzag": {"n": MAX_WAYPOINTS, "leg": 0.5, "turn_deg": 10}}, expect={}
    ).case  # 65 waypoints: beyond the C core's capacity
    assert not supports(long_path)
    with pytest.raises(BackendError, match="not a batch-engine case"):
        run_batch([case, long_path])


def test_a_run_the_scalar_engine_refuses_as_diverged_is_refused_alike():
    # unsaturated, started exactly perpendicular 1 km off: the first omega is -1e14 rad/s
    params = {
        "initial_state.heading": math.pi / 2,
        "initial_state.y": 1000.0,
        "controller.k1": 100.0,
        "controller.k2": 30.0,
        "controller.omega_max": None,
    }
    case = make_scenario(BASE, params).case
    with pytest.raises(SimulationDiverged) as scalar:
        run_case(case)
    with pytest.raises(SimulationDiverged) as batch:
        run_batch([case])
    assert str(batch.value) == str(scalar.value)
    fine = load_case(SHIPPED_CASES / "turn_085_left.yaml")
    kept = run_batch([case, fine], keep_diverged=True)
    assert isinstance(kept[0], SimulationDiverged) and kept[1].passed


def _trajectory(chunk, i: int, m: int):
    from harness.core.metrics import Trajectory

    h = chunk.cases[i].controller.period
    return Trajectory(
        period=h,
        t=np.arange(m) * h,
        x=chunk.xs[i, :m],
        y=chunk.ys[i, :m],
        theta=chunk.ths[i, :m],
        v=chunk.vs[i, :m],
        omega=chunk.ws[i, :m],
        active=chunk.act[i, :m],
        goal_step=None if chunk.goal[i] < 0 else int(chunk.goal[i]),
    )


def test_the_c_reductions_are_reduce_runs_bit_for_bit():
    from harness.core.metrics import reduce_run
    from harness.sim import batch

    # and long zigzags, whose many segments the distance to the path searches among
    long_paths = [
        make_scenario(BASE, {"duration": 30.0}, path={"zigzag": {"n": n, "leg": 0.3, "turn_deg": turn}}, expect={}).case
        for n, turn in ((20, 60.0), (40, 100.0), (62, 150.0))
    ]
    cases = random_scenarios(200, seed=7) + long_paths
    checked = 0
    for part in batch._chunks(cases):
        chunk = batch._simulate(part)
        for i, case in enumerate(part):
            m = int(chunk.length[i])
            # over the whole run (tfl_batch_chunk) and over a prefix (what a stop keeps: tfl_batch_reduce)
            assert chunk.run_steps(i) == reduce_run(case.segments, _trajectory(chunk, i, m)), case.name
            keep = max(1, m // 3)
            lengths = chunk.length.copy()
            lengths[i] = keep
            chunk.reduce(batch.load_library(), lengths, [i])
            steps = chunk.run_steps(i)
            assert steps is not None, case.name
            assert steps == reduce_run(case.segments, _trajectory(chunk, i, keep)), (case.name, keep)
            checked += 1
    assert checked == 203


def test_the_c_sum_is_numpys_bit_for_bit():
    from harness.sim import batch

    lib = batch.load_library()
    rng = np.random.default_rng(3)
    for n in [*range(300), *rng.integers(300, 20000, 40).tolist()]:
        steps = rng.random(n) * 10.0 ** rng.uniform(-6, 1, n)  # step lengths of many magnitudes
        assert lib.tfl_batch_sum(steps.ctypes.data_as(batch._DOUBLES), n) == steps.sum(), n


def test_a_run_the_c_reduction_cannot_stand_for_is_reduced_in_python():
    from harness.core.metrics import evaluate
    from harness.sim import batch

    case = load_case(SHIPPED_CASES / "turn_085_left.yaml")
    chunk = batch._simulate([case])
    assert chunk.run_steps(0) is not None
    m = int(chunk.length[0])
    chunk.act[0, m // 2] = 0 if chunk.act[0, m - 1] > 0 else 1  # not non-decreasing: not a supervisor's
    chunk.reduce(batch.load_library(), chunk.length, [0])
    assert chunk.run_steps(0) is None
    chunk.act[0, m // 2] = chunk.act[0, m // 2 - 1]
    chunk.xs[0, m // 2] = np.nan
    chunk.reduce(batch.load_library(), chunk.length, [0])
    assert chunk.run_steps(0) is None
    # the judging then reduces it itself (evaluate without steps), as the scalar engine does
    assert math.isnan(evaluate(case.segments, _trajectory(chunk, 0, m), case.controller.switch_radius).max_path_distance)


def test_the_c_threads_change_nothing_and_an_abandoned_sweep_stops():
    from harness.sim.batch import iter_batch

    cases = random_scenarios(120, seed=11)
    one = run_batch(cases, threads=1)
    three = run_batch(cases, threads=3)
    assert [r.metrics for r in one] == [r.metrics for r in three]
    assert all(np.array_equal(a.trajectory.x, b.trajectory.x) for a, b in zip(one, three))
    results = iter_batch(cases, threads=2)
    assert next(results).metrics == one[0].metrics
    results.close()  # the consumer stops early (an interrupted sweep): the pool winds down
    with pytest.raises(ValueError, match="threads"):
        run_batch(cases[:1], threads=0)
    with pytest.raises(ValueError, match="threads"):
        run_batch(cases[:1], threads=MAX_THREADS + 1)


def test_the_memory_of_runs_still_alive_is_never_written_over():
    cases = random_scenarios(200, seed=5)
    first = run_batch(cases, threads=2)
    kept = [r.trajectory.x.copy() for r in first]
    for _ in range(2):  # these recycle every block they may
        run_batch(cases[::-1], threads=2)
    assert all(np.array_equal(r.trajectory.x, x) for r, x in zip(first, kept))


def test_a_block_is_recycled_once_no_run_uses_it():
    from harness.sim.batch import _Blocks

    blocks = _Blocks(limit=64 * 2**20)
    a = blocks.planes(20, 3000)  # 2.9 MB
    b = blocks.planes(20, 3000)
    assert not np.shares_memory(a, b)
    row, where = a[0, 3], a.ctypes.data  # a view keeps the block in use
    del a
    assert not np.shares_memory(blocks.planes(20, 3000), row)
    del row
    assert blocks.planes(20, 3000).ctypes.data == where


EDGES = {
    "on the path all along (distance 0: all candidates)": ({}, {"corner": {"turn_deg": 0.0, "leg_in": 1.5, "leg_out": 1.5}}),
    "past the first circle at the start (one step, stopped)": (
        {"initial_state.x": 3.0},
        {"corner": {"turn_deg": 0.0, "leg_in": 1.5, "leg_out": 1.5}},
    ),
    "two steps": ({"duration": 0.01}, {"corner": {"turn_deg": 45.0, "leg_in": 1.5, "leg_out": 1.5}}),
    "legs shorter than a step": ({"initial_state.heading": math.pi}, {"zigzag": {"n": 8, "leg": 0.04, "turn_deg": 120}}),
}


@pytest.mark.parametrize("name", EDGES)
def test_the_batch_engine_equals_the_scalar_one_on_edge_runs(name):
    params, path = EDGES[name]
    base = {**BASE, "fidelity": ["kinematic"]}
    case = make_scenario(base, params, path=path, expect={}).case
    (batch,) = run_batch([case])
    scalar = run_case(case)
    assert np.array_equal(batch.trajectory.x, scalar.trajectory.x)
    assert batch.metrics == scalar.metrics
