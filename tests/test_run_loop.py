"""The one run loop (harness.sim.runner.simulate) and its observers."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from harness.cases.loader import load_case
from harness.core.signals import SIGNALS
from harness.errors import SimulationDiverged
from harness.sim import runner
from harness.sim.runner import Observer, run_case

#: The STL signals a --trajectory file carries after the trajectory's own columns, in the order
#: harness.core.signals names them.
STL_SIGNAL_COLUMNS = [n for n in SIGNALS if n not in ("t", "x", "y", "theta", "v", "omega", "xi1", "active_segment")]

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "test_cases"


class Log(Observer):
    """Keeps everything the loop tells its observers."""

    def __init__(self) -> None:
        self.started = self.finished = None
        self.steps: list[tuple] = []

    def start(self, plant, controller) -> None:
        self.started = (plant, controller)

    def step(self, k, pose, measured, command) -> None:
        self.steps.append((k, pose, measured, command))

    def finish(self, trajectory) -> None:
        self.finished = trajectory


def test_an_observer_sees_every_recorded_step():
    case = load_case(CASES / "paper_fig8_kobuki_acute.yaml")
    log = Log()
    result = run_case(case, "kinematic", observers=[log])
    tr = result.trajectory
    assert log.started is not None and log.finished is tr
    assert [s[0] for s in log.steps] == list(range(len(tr)))
    assert [s[1] for s in log.steps] == list(zip(tr.x.tolist(), tr.y.tolist(), tr.theta.tolist()))
    assert [s[3][:2] for s in log.steps] == list(zip(tr.v.tolist(), tr.omega.tolist()))
    assert [s[3][2] for s in log.steps] == tr.active.tolist()
    assert log.steps[-1][3][3] is True and tr.goal_step == len(tr) - 1  # fig. 8 reaches its goal


@pytest.mark.parametrize("level", ["kinematic", "mujoco-field"])
def test_cross_track_equals_the_controllers_own_bit_for_bit(level):
    """Trajectory.cross_track recomputes xi1 from the pose seen: the controller's value exactly."""
    case = load_case(CASES / "paper_fig7_kobuki_obtuse.yaml")
    log = Log()
    tr = run_case(case, level, observers=[log]).trajectory
    told = np.array([s[3][4] for s in log.steps])
    assert np.array_equal(tr.cross_track(case.segments), told)
    if level == "mujoco-field":  # the estimate is recorded, and it is not the true pose
        assert tr.measured is not None
        assert np.array_equal(tr.measured, np.array([s[2] for s in log.steps]))
        assert np.max(np.abs(tr.measured[:, 0] - tr.x)) > 1e-4
    else:
        assert tr.measured is None


def test_a_controller_with_another_period_is_refused():
    from harness.backends import make_controller
    from harness.plants import make_plant

    case = load_case(CASES / "paper_fig7_kobuki_obtuse.yaml")
    plant = make_plant(case, "mujoco-field")  # 50 Hz whatever the case says (0.01 s)
    with pytest.raises(ValueError, match="controller steps by 0.01 s but the plant by 0.02 s"):
        runner.simulate(plant, make_controller(case, "python"), case.duration)


def test_final_pose_in_the_json():
    case = load_case(CASES / "turn_030_left.yaml")
    r = run_case(case)
    pose = r.as_dict()["final_pose"]
    tr = r.trajectory
    assert pose == {"t": float(tr.t[-1]), "x": tr.x[-1], "y": tr.y[-1], "theta": tr.theta[-1]}
    assert np.hypot(pose["x"] - case.path[-1][0], pose["y"] - case.path[-1][1]) <= case.controller.switch_radius


@pytest.fixture(scope="module")
def fmu_directory(tmp_path_factory) -> Path:
    from harness.fmu.build import FMU_DIR_ENV

    return Path(os.environ.get(FMU_DIR_ENV) or tmp_path_factory.getbasetemp() / "fmu")


@pytest.mark.parametrize("controller", ["fmu2", "fmu3"])
def test_fmu_time_equals_plant_time_at_every_step_at_mujoco_field(controller, fmu_dir):
    """mujoco-field runs at 50 Hz whatever the case's period (0.01 s here): the FMU steps with it."""

    class Clocks(Observer):
        def start(self, plant, controller):
            self.plant, self.controller, self.pairs = plant, controller, []

        def step(self, k, pose, measured, command):
            # After its doStep at step k the FMU is at the end of the period the plant now runs.
            self.pairs.append((self.controller.fmu_time(), self.plant.time + self.plant.control_period))

    case = load_case(CASES / "paper_fig8_kobuki_acute.yaml")
    assert case.controller.period == 0.01
    clocks = Clocks()
    result = run_case(case, "mujoco-field", controller, observers=[clocks], fmu_directory=fmu_dir)
    fmu_t, plant_t = np.array(clocks.pairs).T
    assert len(fmu_t) == len(result.trajectory) > 100
    assert fmu_t[-1] == pytest.approx(result.trajectory.t[-1] + 0.02)
    assert np.max(np.abs(fmu_t - plant_t)) <= 1e-12


def test_run_video_simulates_once(monkeypatch, tmp_path):
    from harness.cli.main import main
    from harness.output import video

    if video.gl_unavailable_reason():
        pytest.skip(video.gl_unavailable_reason())
    calls = []
    real = runner.simulate
    monkeypatch.setattr(runner, "simulate", lambda *a, **k: calls.append(1) or real(*a, **k))
    path = tmp_path / "once.yaml"
    path.write_text(
        "name: video_once\ndescription: a short line\npath: [[0, 0], [0.3, 0]]\n"
        "initial_state: {x: 0, y: 0, heading: 0}\n"
        "controller: {k1: 2, k2: 2.84, speed: 0.2, switch_radius: 0.05}\n"
        "duration: 0.4\nfidelity: [mujoco]\nexpect: {goal_reached: false}  # 0.4 s at 0.2 m/s: 0.08 m of 0.3\n",
        encoding="utf-8",
    )
    assert main(["run", str(path), "--video", str(tmp_path / "once.gif")]) == 0
    assert len(calls) == 1
    assert (tmp_path / "once.gif").read_bytes()[:3] == b"GIF"


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_run_trajectory_writes_every_control_step(tmp_path, suffix):
    import csv

    from harness.cli.main import main

    source = CASES / "paper_fig8_kobuki_acute.yaml"
    target = tmp_path / f"traj{suffix}"
    assert main(["run", str(source), "--fidelity", "mujoco-field", "--trajectory", str(target)]) == 0
    if suffix == ".csv":
        with open(target, newline="") as f:
            rows = list(csv.DictReader(f))
        column = {name: [row[name] for row in rows] for name in rows[0]}
    else:
        import pyarrow.parquet as pq

        column = {name: [str(v) for v in values] for name, values in pq.read_table(target).to_pydict().items()}
    tr = run_case(load_case(source), "mujoco-field").trajectory  # seeded: the same run
    assert list(column) == [
        "fidelity", "controller", "phase", "t", "x", "y", "theta", "v", "omega", "active_segment", "xi1",
        "x_measured", "y_measured", "theta_measured", *STL_SIGNAL_COLUMNS,
    ]  # fmt: skip
    # the control steps, then the coast to rest after the stop (its own rows: the true pose alone)
    n = column["phase"].count("run")
    assert column["phase"] == ["run"] * n + ["coast"] * (len(column["phase"]) - n) and n == len(tr)
    assert [float(v) for v in column["x"][n:]] == tr.rest[:, 1].tolist()
    column = {name: values[:n] for name, values in column.items()}
    assert len(column["t"]) == len(tr)
    assert set(column["fidelity"]) == {"mujoco-field"}
    assert [float(v) for v in column["x"]] == tr.x.tolist()
    assert [float(v) for v in column["theta_measured"]] == tr.measured[:, 2].tolist()
    assert [int(v) for v in column["active_segment"]] == tr.active.tolist()
    assert [float(v) for v in column["xi1"]] == tr.cross_track(load_case(source).segments).tolist()


def test_run_trajectory_leaves_the_measured_pose_empty_where_the_level_has_none(tmp_path):
    import csv

    from harness.cli.main import main

    target = tmp_path / "both.csv"
    main(["run", str(CASES / "turn_030_left.yaml"), "--trajectory", str(target)])
    with open(target, newline="") as f:
        rows = list(csv.DictReader(f))
    levels = {row["fidelity"] for row in rows}
    assert levels == {"kinematic", "mujoco-ideal", "mujoco", "mujoco-field"}
    assert {row["x_measured"] for row in rows if row["fidelity"] != "mujoco-field"} == {""}
    assert all(row["x_measured"] != "" for row in rows if row["fidelity"] == "mujoco-field" and row["phase"] == "run")


def test_run_trajectory_refuses_another_suffix(tmp_path, capsys):
    from harness.cli.main import main

    assert main(["run", str(CASES / "turn_030_left.yaml"), "--trajectory", str(tmp_path / "t.txt")]) == 2
    assert "expected a file ending in .csv or .parquet" in capsys.readouterr().err


@pytest.mark.parametrize("controller", ["fmu2", "fmu3"])
def test_fmu_time_is_counted_in_steps_not_accumulated(controller, fmu_dir):
    """After k steps of h from 0 the FMU says k * h exactly; adding h k times would drift."""

    class Clock(Observer):
        def start(self, plant, controller):
            self.controller, self.times = controller, []

        def step(self, k, pose, measured, command):
            self.times.append(self.controller.fmu_time())

    case = load_case(CASES / "paper_fig56_simulation_obtuse.yaml")  # 8000 steps of 0.01 s
    clock = Clock()
    run_case(case, "kinematic", controller, observers=[clock], fmu_directory=fmu_dir)
    h = case.controller.period
    counted = [(k + 1) * h for k in range(len(clock.times))]
    assert clock.times == counted
    summed, t = [], 0.0
    for _ in counted:
        t += h
        summed.append(t)
    assert summed != counted  # the test tells the two apart


# --- the stop predicate asked about blocks of steps ------------------------------------------


class Line:
    """A plant that moves 1 m along x a step (x = the step's number), raising at step `fail_at`."""

    control_period = 0.01
    estimates_pose = False

    def __init__(self, fail_at: int | None = None) -> None:
        self.fail_at = fail_at

    def reset(self):
        self.pose = (0.0, 0.0, 0.0)
        return self.pose

    def measure(self):
        return self.pose

    def step(self, v, omega):
        if self.pose[0] + 1 == self.fail_at:
            raise SimulationDiverged("line", self.fail_at * 0.01, "told to")
        self.pose = (self.pose[0] + 1.0, 0.0, 0.0)
        return self.pose


class Ahead:
    """A controller that reaches its goal at step `goal_at` (never: None)."""

    period = 0.01

    def __init__(self, goal_at: int | None = None) -> None:
        self.goal_at = goal_at

    def reset(self):
        pass

    def step(self, x, y, theta):
        return 1.0, 0.0, int(x) // 7, x == self.goal_at, 0.0


def beyond(at: float, every_step_a_candidate: bool = False):
    """A stop predicate that gives a reason from x >= `at` on; its candidates are those steps
    (or every step: the predicate still decides)."""

    def stop(active, x, y, theta):
        return f"beyond {at:g} on segment {active}" if x >= at else None

    def candidates(active, x, y):
        return np.arange(len(x)) if every_step_a_candidate else np.flatnonzero(x >= at)

    stop.candidates = candidates
    return stop


def same_run(a, b) -> bool:
    fields = ("t", "x", "y", "theta", "v", "omega", "active")
    same = all(getattr(a, f).dtype == getattr(b, f).dtype and getattr(a, f).tobytes() == getattr(b, f).tobytes() for f in fields)
    return same and (a.goal_step, a.stop_reason, a.period) == (b.goal_step, b.stop_reason, b.period)


@pytest.mark.parametrize("block", [2, 3, 8, 50, 1024])
@pytest.mark.parametrize("loose", [False, True])
def test_a_stop_asked_in_blocks_ends_the_run_where_asked_at_every_step(block, loose):
    """Stops at the first step, at and around block edges, at the last step, with a goal before,
    at or after it: the same trajectory, goal, stop and reason as asking at every step."""
    steps = 100  # duration 1 s at 0.01 s: steps 0 .. 100
    stopped = 0
    for at in sorted({0, 1, block - 2, block - 1, block, block + 1, 2 * block - 1, 2 * block, 57, steps - 1, steps, steps + 5}):
        for goal_at in (None, at - 1, at, at + 1, steps):
            if at < 0 or (goal_at is not None and goal_at < 0):
                continue
            every = runner.simulate(Line(), Ahead(goal_at), 1.0, stop=beyond(at, loose))
            blocks = runner.simulate(Line(), Ahead(goal_at), 1.0, stop=beyond(at, loose), stop_block=block)
            assert same_run(every, blocks), (at, goal_at)
            stopped += every.stop_reason is not None
            if every.stop_reason is not None:
                assert len(every) == at + 1 and every.goal_step is None
                assert every.stop_reason.startswith(f"stopped at t = {at * 0.01:.6g} s: beyond")
    assert stopped >= 10  # the sample holds stops, not only goals and ends


def test_an_error_past_a_stop_is_not_the_runs_and_one_before_it_is():
    """In blocks the plant may be stepped past the stop: an error there is dropped, the stop ends
    the run as when asked at every step; an error before the stop is raised as then."""
    ref = runner.simulate(Line(), Ahead(), 1.0, stop=beyond(30))
    past = runner.simulate(Line(fail_at=40), Ahead(), 1.0, stop=beyond(30), stop_block=64)
    assert same_run(ref, past) and len(past) == 31
    right_after = runner.simulate(Line(fail_at=31), Ahead(), 1.0, stop=beyond(30), stop_block=64)
    assert same_run(ref, right_after)
    for block in (1, 64):
        with pytest.raises(SimulationDiverged, match="told to"):
            runner.simulate(Line(fail_at=30), Ahead(), 1.0, stop=beyond(30), stop_block=block)


def test_observers_and_plain_predicates_are_asked_at_every_step():
    """An observer sees no step past the stop, so with one the predicate is asked at every step; so is
    a predicate without candidates."""
    log = Log()
    tr = runner.simulate(Line(), Ahead(), 1.0, [log], stop=beyond(30), stop_block=64)
    assert len(tr) == len(log.steps) == 31

    asked = []

    def plain(active, x, y, theta):
        asked.append(x)
        return "enough" if x >= 30 else None

    tr = runner.simulate(Line(), Ahead(), 1.0, stop=plain, stop_block=64)
    assert len(tr) == 31 and asked == [float(k) for k in range(31)]


def _stopping_scenarios(n: int):
    """Random corners after a short leg, start headings and corner strategies: goals, ends, stops."""
    from harness.cases.space import make_scenario, read_base

    base = read_base(CASES / "turn_045_short_leg_missed.yaml")
    base.pop("plant")
    rng = np.random.default_rng(11)
    for i in range(n):
        params = {
            "path.corner.turn_deg": float(rng.uniform(-170, 170)),
            "controller.speed": float(rng.choice([0.2, 0.5, 1.0])),
            "controller.switch_radius": float(rng.choice([0.02, 0.05, 0.2])),
            "controller.corner": str(rng.choice(["none", "none", "rotate", "arc"])),
            "initial_state.heading": float(rng.uniform(-3, 3)),
        }
        path = {"corner": {"turn_deg": 0.0, "leg_in": float(rng.uniform(0.3, 3)), "leg_out": float(rng.uniform(0.2, 2))}}
        yield make_scenario(base, params, path=path, expect={"goal_reached": True}, name=f"stops.{i}").case


def test_kinematic_runs_stop_in_blocks_as_step_by_step():
    """run_case asks the kinematic level's stop predicate in blocks (runner.STOP_BLOCK): the same
    runs as asking at every step, over corners that reach the goal, end, or stop unreachable
    (also in blocks of 64: stops at and past block edges)."""
    from harness.backends import make_controller
    from harness.plants import make_plant

    assert runner.stop_block_of("kinematic") == runner.STOP_BLOCK > 1
    assert all(runner.stop_block_of(level) == 1 for level in ("mujoco-ideal", "mujoco", "mujoco-field"))

    def run(case, block):
        plant, controller = make_plant(case, "kinematic"), make_controller(case, "python")
        return runner.simulate(plant, controller, case.duration, (), runner.case_stop(case), block)

    stops = 0
    for case in _stopping_scenarios(60):
        every = run(case, 1)
        assert same_run(every, run_case(case).trajectory)
        assert same_run(every, run(case, 64))
        stops += every.stop_reason is not None
    assert stops >= 10
