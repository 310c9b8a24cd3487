"""The controller contract: the example of docs/reference/controllers.md run from a package outside
the repo through run, suite, sweep, falsify and pytest; the harness's segment tracking against TFL's
supervisor on every shipped case and level; the FMU binding on the TFL FMU; fmu check-controller;
the errors a bad controller gets.

`TFL_CONTRACT_FULL=1` runs the tracking check over every shipped case on the MuJoCo levels too
(about 70 s of CPU, 4.5 min on a busy 2-core machine); without it, the MuJoCo levels run on the five shortest cases.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from harness.backends import make_controller
from harness.backends.contract import ContractController, fmu_contract
from harness.backends.fmu import load_fmu
from harness.cases.loader import SHIPPED_CASES, case_files, load_case, parse_case
from harness.cli.main import main
from harness.core.contract import OutputError, step_output
from harness.core.controller import supervise
from harness.errors import BackendError, CaseError
from harness.fmu.build import ensure_fmu
from harness.fmu.model import WP_MAX
from harness.plants import make_plant
from harness.sim import batch
from harness.sim.runner import run_case

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "reference" / "controllers.md"
PACKAGE = "contract_example"
TARGET = f"{PACKAGE}.follower:Follower"
FULL = os.environ.get("TFL_CONTRACT_FULL") == "1"


def example_source() -> str:
    """The one fenced python block right after `<!-- contract-example -->`."""
    text = DOC.read_text(encoding="utf-8")
    found = re.findall(r"<!-- contract-example -->\n```python\n(.*?)\n```", text, flags=re.S)
    assert len(found) == 1, "docs/reference/controllers.md holds one example block after <!-- contract-example -->"
    return found[0] + "\n"


CASE = f"""name: contract_turn_060
description: a 60 deg corner followed by the documented example controller
path: [[0.0, 0.0], [1.5, 0.0], [2.25, 1.299038]]
initial_state: {{x: 0.0, y: 0.0, heading: 0.0}}
controller: {{python: "{TARGET}", params: {{gain: 2.0}}, speed: 0.2, switch_radius: 0.05}}
duration: 30
fidelity: [kinematic]
expect:
  goal_reached: true
  directions: [forward, forward]
  waypoints: all
  stl:
    reaches_goal: "eventually ((segments_left < 0.5) and (goal_distance <= 0.05))"
"""


@pytest.fixture(scope="module")
def outside(tmp_path_factory):
    """A temporary folder outside the repo: the example as a module of package `contract_example`,
    a case naming it, and the environment whose PYTHONPATH finds both the package and this tree."""
    root = tmp_path_factory.mktemp("contract")
    assert ROOT not in root.parents
    pkg = root / "lib" / PACKAGE
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "follower.py").write_text(example_source())
    # an installed distribution as importlib.metadata finds it on the path: its entry point registers a name
    info = root / "lib" / f"{PACKAGE}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {PACKAGE}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[tfl_harness.controllers]\nexample_follower = {TARGET}\n")
    cases = root / "cases"
    cases.mkdir()
    (cases / "example.yaml").write_text(CASE)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(root / "lib"), str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return root, env


def cli(env, *args, cwd=None):
    exe = shutil.which("tfl-harness") or str(Path(sys.executable).parent / "tfl-harness")
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=300, env=env, cwd=cwd)


def test_example_runs_through_run_and_suite(outside):
    root, env = outside
    case = root / "cases" / "example.yaml"
    run = cli(env, "run", str(case), "--json", str(root / "run.json"))
    assert run.returncode == 0, run.stdout + run.stderr
    assert TARGET in run.stdout
    assert "controller reported" in run.stdout  # the segments table shows the example's own report
    (result,) = json.loads((root / "run.json").read_text())
    assert result["controller"] == TARGET and result["goal_reached"]
    assert [s["predicted_direction"] for s in result["segments"]] == [None, None]  # condition (32) is TFL's
    named = cli(env, "run", str(case), "--controller", "example_follower")  # the entry point's name
    assert named.returncode == 0 and "controller example_follower: PASS" in named.stdout, named.stdout + named.stderr
    unknown = cli(env, "run", str(case), "--controller", "no_such_follower")
    assert unknown.returncode == 2 and "example_follower" in unknown.stderr  # the choices listed, the registered one too
    suite = cli(env, "suite", str(root / "cases"))
    assert suite.returncode == 0, suite.stdout + suite.stderr
    assert "1 passed, 0 failed" in suite.stdout


def test_example_runs_through_sweep_with_a_controller_axis(outside):
    """A campaign whose axis `controller` runs TFL and the example side by side on a corner, from a
    base that gives both TFL's gains and the class: at 120 deg TFL reverses, the example does not."""
    root, env = outside
    campaign = root / "campaign.yaml"
    campaign.write_text(
        "name: contract_sweep\n"
        "base:\n"
        "  name: corner\n"
        "  description: one corner\n"
        "  path: [[0.0, 0.0], [1.5, 0.0], [2.0, 1.0]]\n"
        "  initial_state: {x: 0.0, y: 0.0, heading: 0.0}\n"
        f'  controller: {{k1: 2, k2: 2.84, python: "{TARGET}", speed: 0.2, switch_radius: 0.05}}\n'
        "  duration: 40\n"
        "  fidelity: [kinematic]\n"
        "  expect: {}\n"
        "path:\n"
        "  corner: {leg_in: 1.5, leg_out: 1.5}\n"
        "axes:\n"
        "  path.corner.turn_deg: {values: [60, 120]}\n"
        f'  controller: {{values: [python, "{TARGET}"]}}\n'
        "fidelity: [kinematic]\n"
    )
    out = root / "sweep"
    proc = cli(env, "sweep", str(campaign), "--out", str(out), "--workers", "1")
    assert proc.returncode in (0, 1), proc.stdout + proc.stderr
    rows = list(csv.DictReader((out / "table.csv").open()))
    outcome = {(r["path.corner.turn_deg"], r["controller"]): r["outcome"] for r in rows}
    assert outcome == {("60", "python"): "goal", ("60", TARGET): "goal", ("120", "python"): "reversed@1", ("120", TARGET): "goal"}
    assert {r["predicted"] for r in rows if r["controller"] == TARGET} == {""}  # condition (32) is TFL's


def test_example_runs_through_falsify(outside):
    root, env = outside
    problem = root / "search.yaml"
    problem.write_text(
        "name: contract_search\n"
        "base: cases/example.yaml\n"
        "space:\n"
        "  initial_state.heading: [-0.5, 0.5]\n"
        "requirement: goal_reached\n"
        "optimizer: random\n"
        "budget: 4\n"
        "seed: 0\n"
        "fidelity: kinematic\n"
    )
    proc = cli(env, "falsify", str(problem), "--out", str(root / "search"), "--json", str(root / "search.json"))
    assert proc.returncode in (0, 1), proc.stdout + proc.stderr
    assert json.loads((root / "search.json").read_text())["controller"] == TARGET
    assert TARGET in (root / "search" / "contract_search_seed0.yaml").read_text()  # the case written names it


def test_example_runs_through_the_pytest_plugin(outside):
    root, env = outside
    (root / "pytest.ini").write_text("[pytest]\ntfl_harness_cases = cases\n")
    args = [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-n", "0", "-q", "-rs", "cases"]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300, env=env, cwd=root)
    assert proc.returncode == 0 and "1 passed" in proc.stdout, proc.stdout + proc.stderr
    named = subprocess.run(
        [*args, "--tfl-controller", TARGET, "--tfl-controller", "python"],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=root,
    )
    # python (TFL) is skipped: the case gives no gains
    assert named.returncode == 0 and "1 passed, 1 skipped" in named.stdout, named.stdout + named.stderr


# ----------------------------------------------------------------------------- segment tracking


def tracked(case, traj) -> tuple[np.ndarray, bool]:
    """The harness's tracking replayed over the poses a run's controller saw: the active segment at
    each step and whether the goal was reached at the last."""
    xs, ys, _ = traj.seen()
    active, goal, out = 0, False, []
    for x, y in zip(xs.tolist(), ys.tolist()):
        if not goal:
            active, goal = supervise(case.segments, active, x, y, case.controller.switch_radius)
        out.append(active)
    return np.array(out), goal


def assert_tracking_agrees(case, result) -> None:
    traj = result.trajectory
    active, goal = tracked(case, traj)
    assert len(traj) > 0
    differ = np.flatnonzero(active != traj.active)
    assert differ.size == 0, f"first steps where they differ: {differ[:5].tolist()}"
    assert goal == (traj.goal_step is not None)


SHIPPED = [load_case(p) for p in case_files(SHIPPED_CASES)]


def _tracking_jobs():
    short = {c.name for c in sorted(SHIPPED, key=lambda c: c.duration * len(c.path))[:5]}
    return [
        pytest.param(case, level, id=f"{case.name}[{level}]")
        for case in SHIPPED
        for level in case.fidelity
        if level == "kinematic" or FULL or case.name in short
    ]


@pytest.mark.parametrize(("case", "level"), _tracking_jobs())
def test_harness_tracking_is_tfls_supervisor(case, level):
    """At every step of TFL's run (the Python back-end, each level), the harness's tracking from the
    pose TFL saw gives TFL's active segment, and the goal where TFL reached it: the directions mean
    the same for every controller."""
    assert_tracking_agrees(case, run_case(case, level, "python"))


@pytest.mark.parametrize("controller", ["fmu2", "fmu3"])
def test_harness_tracking_is_the_tfl_fmus_supervisor(controller):
    """The same on the TFL FMUs (kinematic; the cases they hold; the ten shortest without
    TFL_CONTRACT_FULL: the FMUs' steps equal the Python back-end's, tests/test_fmu_backtoback.py)."""
    cases = sorted(SHIPPED, key=lambda c: c.duration * len(c.path))
    for case in cases if FULL else cases[:10]:
        if len(case.path) <= WP_MAX:
            assert_tracking_agrees(case, run_case(case, "kinematic", controller))


def test_harness_tracking_is_the_batch_engines_supervisor():
    """The same on the batch engine (kinematic, the cases it runs)."""
    cases = [c for c in SHIPPED if batch.supports(c, "kinematic")]
    assert cases
    for case, result in zip(cases, batch.run_batch(cases, keep_diverged=True)):
        assert result.controller == "python" and result.engine == "batch"
        assert_tracking_agrees(case, result)


# ----------------------------------------------------------------------------- the FMU binding


def _fmu_case(tmp_path: Path, version: int, extra: str = "") -> Path:
    fmu = ensure_fmu(version, "TFLController")
    shutil.copy(fmu, tmp_path / f"tfl{version}.fmu")
    text = load_case_text(ROOT / "test_cases" / "turn_060_left.yaml")
    text = text.replace(
        "controller: {k1: 2, k2: 2.84,", f"controller: {{fmu: tfl{version}.fmu, params: {{k1: 2, k2: 2.84}}{extra},"
    )
    path = tmp_path / f"fmu{version}.yaml"
    path.write_text(text)
    return path


def load_case_text(path: Path) -> str:
    return path.read_text(encoding="utf-8")


@pytest.mark.parametrize("version", [2, 3])
def test_the_tfl_fmu_as_a_contract_fmu_runs_as_tfl(tmp_path, version):
    """The shipped TFL FMU meets the FMU form: named by a case (its gains as params), it drives the
    same trajectory as TFL's own back-end, and its reported active segment (0-based) is the
    harness's tracking."""
    case = load_case(_fmu_case(tmp_path, version))
    assert case.contract is not None and case.controller_name == f"tfl{version}.fmu"
    contract = run_case(case, "kinematic")
    tfl = run_case(load_case(ROOT / "test_cases" / "turn_060_left.yaml"), "kinematic", "python")
    assert contract.controller == f"tfl{version}.fmu"
    n = len(tfl.trajectory)
    assert len(contract.trajectory) == n
    np.testing.assert_array_equal(contract.trajectory.x, tfl.trajectory.x)
    np.testing.assert_array_equal(contract.trajectory.active, tfl.trajectory.active)
    # the last step is the harness's goal step (no report); before it, the FMU's report is the tracking
    np.testing.assert_array_equal(contract.trajectory.reported_segment[:-1], tfl.trajectory.active[:-1])
    assert contract.passed == tfl.passed


def theta_renamed(fmu: Path, target: Path) -> Path:
    """A copy of `fmu` whose input theta is named psi (its model description's only change)."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'name="theta"', b'name="psi"')
            dst.writestr(item, data)
    return target


def test_check_controller_table_and_a_missing_input(tmp_path, capsys):
    fmu = ensure_fmu(3, "TFLController")
    assert main(["fmu", "check-controller", str(fmu)]) == 0
    table = capsys.readouterr().out
    for name in ("x", "theta", "omega", "n_waypoints", "wp_x"):
        assert re.search(rf"│ {name}\s+│", table), name
    # the same FMU with its input theta renamed: it lacks an input
    broken = theta_renamed(fmu, tmp_path / "no_theta.fmu")
    assert main(["fmu", "check-controller", str(broken)]) == 2
    assert "theta: missing" in capsys.readouterr().out.replace("\n", " ")
    # a map puts it back
    (tmp_path / "map.yaml").write_text("psi: theta\n")
    assert main(["fmu", "check-controller", str(broken), "--map", str(tmp_path / "map.yaml")]) == 0
    md, _ = load_fmu(broken)
    assert {v.name: v.found_as for v in fmu_contract(md, {"psi": "theta"})}["theta"] == "psi"
    # and the shipped command, as a user runs it, exits 2 on it
    exe = shutil.which("tfl-harness") or str(Path(sys.executable).parent / "tfl-harness")
    assert subprocess.run([exe, "fmu", "check-controller", str(broken)], capture_output=True, timeout=120).returncode == 2


# ----------------------------------------------------------------------------- errors


def _case_data(controller: dict) -> dict:
    return {
        "name": "c",
        "description": "d",
        "path": [[0, 0], [1, 0]],
        "initial_state": {"x": 0, "y": 0, "heading": 0},
        "controller": {"speed": 0.2, "switch_radius": 0.05, **controller},
        "duration": 10,
        "fidelity": ["kinematic"],
        "expect": {"goal_reached": True},
    }


@pytest.mark.parametrize(
    ("controller", "field", "words"),
    [
        ({"python": "no_such_module_xyz.mod:C"}, "controller.python", "cannot import module"),
        ({"python": "math:NoSuchClass"}, "controller.python", "has no attribute"),
        ({"python": "math:pi"}, "controller.python", "not a class"),
        ({"python": "fractions:Fraction"}, "controller.python", "has no step method"),
        ({"python": "math:sqrt", "fmu": "x.fmu"}, "controller", "not both"),
        ({"fmu": "no_such.fmu"}, "controller.fmu", "no such FMU file"),
        ({"params": {"a": 1}, "k1": 2, "k2": 3}, "controller.params", "needs controller.python"),
        ({}, "controller.k1", "is required"),
    ],
)
def test_bad_controller_names_the_field(controller, field, words):
    with pytest.raises(CaseError) as info:
        parse_case(_case_data(controller), "x.yaml")
    assert info.value.field == field and words in info.value.message


class _Returns:
    """A contract class whose step returns what the test sets (module-level, so it is importable)."""

    value: object = (0.1, 0.0)

    def __init__(self, path, params, period):
        self.path = path

    def step(self, t, x, y, theta):
        return _Returns.value


@pytest.mark.parametrize(
    ("value", "words"),
    [((0.1,), "step must return"), ((math.nan, 0.0), "not a finite number"), (("a", 0.0), "not a number"), (5, "got int")],
)
def test_a_step_off_the_contract_is_the_runs_error(monkeypatch, value, words):
    monkeypatch.setattr(_Returns, "value", value)
    case = parse_case(_case_data({"python": f"{__name__}:_Returns"}), "x.yaml")
    with pytest.raises(BackendError) as info:
        run_case(case, "kinematic")
    assert str(info.value).startswith("x.yaml: controller.python:") and words in str(info.value)


def test_step_output_forms():
    assert step_output((1, 2)) == (1.0, 2.0, -1, 0)
    assert step_output([0.5, -0.5, 3]) == (0.5, -0.5, 3, 0)
    assert step_output((0.5, -0.5, np.int64(1), 2)) == (0.5, -0.5, 1, 2)
    with pytest.raises(OutputError):
        step_output((0.5, 0.5, 1.5))


def test_tfl_on_a_case_without_gains_is_refused():
    case = parse_case(_case_data({"python": f"{__name__}:_Returns"}), "x.yaml")
    with pytest.raises(CaseError) as info:
        make_controller(case, "python")
    assert info.value.field == "controller.k1"


def test_a_contract_run_records_its_reports_and_goes_on_without_tfls_stop():
    """A contract controller that stands still: no unreachable stop (TFL's), the run lasts its
    duration, the harness's tracking stays on segment 0, the report is recorded."""
    monkey = _Returns.value
    _Returns.value = (0.0, 0.0, 0, 1)
    try:
        case = parse_case(_case_data({"python": f"{__name__}:_Returns"}), "x.yaml")
        result = run_case(case, "kinematic")
    finally:
        _Returns.value = monkey
    tr = result.trajectory
    assert tr.stop_reason is None and tr.goal_step is None
    assert math.isclose(tr.t[-1], case.duration)
    assert set(tr.active.tolist()) == {0}
    assert set(tr.reported_segment.tolist()) == {0} and set(tr.reason.tolist()) == {1}
    assert not result.passed  # goal_reached expected


def test_the_adapter_is_a_controller_of_the_run_loop():
    case = parse_case(_case_data({"python": f"{__name__}:_Returns"}), "x.yaml")
    controller = make_controller(case, None, 0.01)
    assert isinstance(controller, ContractController)
    plant = make_plant(case, "kinematic")
    controller.reset()
    v, omega, active, goal, xi1 = controller.step(*plant.reset())
    assert (active, goal) == (0, False) and xi1 == 0.0


@pytest.mark.parametrize(
    ("params", "words"),
    [({"nosuch": 1.0}, "has no variable"), ({"k1": "fast"}, "needs a number"), ({"x": 1.0}, "not a parameter")],
)
def test_an_fmus_params_are_checked(tmp_path, params, words):
    shutil.copy(ensure_fmu(2, "TFLController"), tmp_path / "tfl.fmu")
    case = parse_case(_case_data({"fmu": "tfl.fmu", "params": params}), str(tmp_path / "x.yaml"))
    with pytest.raises(CaseError) as info:
        run_case(case, "kinematic")
    (name,) = params
    assert info.value.field == f"controller.params.{name}" and words in info.value.message


def test_an_unknown_class_on_the_command_line_is_named():
    case = parse_case(_case_data({"python": f"{__name__}:_Returns"}), "x.yaml")
    with pytest.raises(BackendError, match="--controller math:Missing: module 'math' has no attribute 'Missing'"):
        run_case(case, "kinematic", "math:Missing")
    with pytest.raises(BackendError, match="unknown controller 'no_such'"):
        run_case(case, "kinematic", "no_such")


def test_a_map_renames_an_fmus_variables(tmp_path):
    """An FMU whose heading input is named `psi` runs through `map: {psi: theta}`, as TFL's own."""
    theta_renamed(ensure_fmu(2, "TFLController"), tmp_path / "renamed.fmu")
    data = _case_data({"fmu": "renamed.fmu", "params": {"k1": 2.0, "k2": 2.84}})
    with pytest.raises(CaseError, match="theta: missing"):
        run_case(parse_case(data, str(tmp_path / "x.yaml")), "kinematic")
    data["controller"]["map"] = {"psi": "theta"}
    mapped = run_case(parse_case(data, str(tmp_path / "x.yaml")), "kinematic")
    tfl = run_case(parse_case(_case_data({"k1": 2.0, "k2": 2.84}), "x.yaml"), "kinematic", "python")
    np.testing.assert_array_equal(mapped.trajectory.theta, tfl.trajectory.theta)
    assert mapped.passed and tfl.passed


def test_a_later_circle_counts_when_entered_not_when_the_robot_starts_in_it():
    """A path that ends where it starts (the closed pentagon; the 179 deg hairpin ends 2.6 cm from
    its start): the goal's circle holds the start, and the harness's tracking counts it only once
    the robot has left it and comes back, so a contract controller's run does not end at its first step."""
    from harness.core.contract import track

    pentagon = load_case(ROOT / "test_cases" / "closed_pentagon.yaml")
    r = pentagon.controller.switch_radius
    x0, y0 = pentagon.path[0]
    assert track(pentagon.segments, 0, x0, y0, r) == (0, False)  # the first step: no previous pose
    assert track(pentagon.segments, 0, x0, y0, r, (x0, y0)) == (0, False)  # still in it: not entered
    assert track(pentagon.segments, 0, x0, y0, r, (x0 + 2 * r, y0)) == (len(pentagon.segments) - 1, True)  # entered
    for name, controller in (("closed_pentagon", "pure_pursuit"), ("closed_pentagon", "rpp"), ("turn_179_left", "rpp")):
        result = run_case(load_case(ROOT / "test_cases" / f"{name}.yaml"), "kinematic", controller)
        assert result.metrics.goal_reached and result.metrics.time_to_goal > 10.0, (name, controller)
        assert float(np.max(result.trajectory.x)) > 0.8, (name, controller)  # it went out along the path


def test_run_names_a_waypoint_cut_past_from_an_earlier_segment(capsys):
    """Pure pursuit on the zig-zag: the tracking moves on from segment 0 to a later circle, past
    segments never active; `run` prints their moment (no traceback) and exits 1 (TFL's findings fail)."""
    case = str(ROOT / "test_cases" / "zigzag_60deg.yaml")
    assert main(["run", case, "--fidelity", "kinematic", "--controller", "pure_pursuit"]) == 1
    out = " ".join(capsys.readouterr().out.split())
    assert "outside its circle" in out and "FAIL zigzag_60deg" in out
