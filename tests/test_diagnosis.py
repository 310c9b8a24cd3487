"""Where each criterion is worst: the moment in JSON, in the table and in --trajectory's signals;
an STL formula's deciding comparison and failing stretches; titles that keep their words."""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from rich.console import Console

from harness.cases.loader import load_case
from harness.cli.main import main
from harness.core.diagnosis import events, worst_moment
from harness.core.metrics import distance_to_polyline
from harness.core.signals import SIGNALS, run_signals
from harness.output.report import closing_lines, criteria_table, plain
from harness.requirements.explain import explain, robustness_trace
from harness.requirements.stl import robustness
from harness.sim.diagnose import run_dict, worst_moments
from harness.sim.runner import run_case

ROOT = Path(__file__).resolve().parent.parent
FIG7 = ROOT / "test_cases" / "paper_fig7_kobuki_obtuse.yaml"
FIG7_ROTATE = ROOT / "test_cases" / "paper_fig7_kobuki_obtuse_rotate.yaml"
PERIOD = 0.01


def failing_fig7(tmp_path, **expect) -> Path:
    """Fig. 7 expected to go forward with no reversal: it reverses at the corner (t = 2.25 s on kinematic)."""
    data = yaml.safe_load(FIG7.read_text())
    data["name"] = "fig7_expected_forward"
    data["fidelity"] = ["kinematic"]
    data.pop("plant", None)  # its population of robots belongs to mujoco-field
    data["expect"] = {
        "directions": ["forward", "forward"],
        "max_path_distance": 0.1,
        "stl": {"no_reversal": "always[0:30] (progress_rate >= -0.01)"},
        **expect,
    }
    f = tmp_path / "fig7_forward.yaml"
    f.write_text(yaml.safe_dump(data))
    return f


def test_a_failing_case_says_when_and_where_in_json(tmp_path, capsys):
    case_file = failing_fig7(tmp_path)
    assert main(["run", str(case_file), "--json", "-"]) == 1
    (run,) = json.loads(capsys.readouterr().out)
    crit = {c["name"]: c for c in run["criteria"]}
    switch = run["segments"][1]["activated_at"]  # the corner, where the reversal begins
    for name in ("direction[1]", "stl.no_reversal", "max_path_distance"):
        assert not crit[name]["passed"], name
        w = crit[name]["worst"]
        assert set(w) >= {"t", "segment", "x", "y", "what"}, name
    rev = crit["direction[1]"]["worst"]
    assert rev["t"] == pytest.approx(switch, abs=0.011) and rev["segment"] == 1 and "reversing" in rev["what"]
    stl = crit["stl.no_reversal"]["worst"]
    # worst where it backs away fastest (the least progress_rate); the failing stretch starts at the corner
    result = run_case(load_case(case_file), "kinematic")
    rate = run_signals(result.case.segments, result.trajectory)["progress_rate"]
    assert stl["t"] == pytest.approx(int(np.argmin(rate)) * PERIOD) and stl["segment"] == 1
    stretch = stl["stl"]["worst_stretch"]
    assert switch <= stretch[0] <= switch + 0.05 and stretch[0] <= stl["t"] <= stretch[1] and stretch[2] > 100
    assert stl["stl"]["n_violations"] == 1 and "progress_rate >= -0.01 fails" in stl["what"]
    # the farthest point from the path is at the end, 5.5 m down the reversed line
    far = crit["max_path_distance"]["worst"]
    assert far["t"] == pytest.approx(run["final_pose"]["t"]) and far["y"] < -5


def test_worst_moments_are_the_moments_the_margins_come_from():
    """Each metric criterion's worst step holds the number its margin is made of."""
    case = load_case(ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml")
    result = run_case(case, "mujoco")
    tr, m, r = result.trajectory, result.metrics, case.controller.switch_radius
    w = worst_moment("max_deviation", case.segments, tr, m, r)
    k = round(w.t / tr.period)
    forward = [s.index for s in m.segments if s.direction == "forward"]
    seg = case.segments[tr.active[k]]
    assert tr.active[k] in forward  # max_deviation is over the forward segments, on the true pose
    assert math.isclose(abs(seg.vx * tr.x[k] + seg.vy * tr.y[k] + seg.d), m.max_deviation, rel_tol=0, abs_tol=1e-15)
    w = worst_moment("max_path_distance", case.segments, tr, m, r)
    k = round(w.t / tr.period)
    assert distance_to_polyline(case.segments, tr.x[k : k + 1], tr.y[k : k + 1])[0] == m.max_path_distance
    w = worst_moment("goal_reached", case.segments, tr, m, r)
    assert round(w.t / tr.period) == tr.goal_step and "goal" in w.what
    # the tightest waypoint entry: its |xi1| at entry is r minus the criterion's margin
    (crit,) = [c for c in result.criteria if c.name == "waypoints"]
    w = worst_moment("waypoints", case.segments, tr, m, r)
    k = round(w.t / tr.period)
    seg = case.segments[tr.active[k] - 1]
    assert r - abs(seg.vx * tr.x[k] + seg.vy * tr.y[k] + seg.d) == pytest.approx(crit.margin, abs=1e-12)


def test_a_rotation_in_place_and_a_reversal_are_events():
    rot = run_case(load_case(FIG7_ROTATE), "kinematic")
    kinds = [e.kind for e in events(rot.case.segments, rot.trajectory, rot.metrics)]
    assert "rotation" in kinds and "reversal" not in kinds and kinds[-1] == "goal"
    (turn,) = [e for e in events(rot.case.segments, rot.trajectory, rot.metrics) if e.kind == "rotation"]
    k0, k1 = round(turn.at.t / PERIOD), round(turn.until / PERIOD)
    assert (rot.trajectory.v[k0 : k1 + 1] == 0).all() and (rot.trajectory.omega[k0 : k1 + 1] != 0).all()
    rev = run_case(load_case(FIG7), "kinematic")
    kinds = [e.kind for e in events(rev.case.segments, rev.trajectory, rev.metrics)]
    assert "reversal" in kinds and "rotation" not in kinds


def _signals(n: int, **values) -> dict[str, np.ndarray]:
    out = {name: np.zeros(n) for name in SIGNALS}
    out["t"] = np.arange(n) * PERIOD
    out.update({k: np.asarray(v, dtype=float) for k, v in values.items()})
    return out


def test_explain_finds_the_deciding_comparison_time_and_stretches():
    x = np.zeros(100)
    x[20:22] = 2.0  # fails for two steps at t = 0.2 s
    x[60] = 3.0  # and worst for one step at t = 0.6 s
    s = _signals(100, x=x)
    e = explain("always (x <= 1)", s, PERIOD)
    assert e.step == 60 and e.robustness == pytest.approx(-2.0)
    assert e.violations == [(0.2, 0.21, 2), (0.6, 0.6, 1)] and e.n_violations == 2 and e.worst_stretch == (0.6, 0.6, 1)
    assert e.robustness == pytest.approx(robustness("always (x <= 1)", s, PERIOD))
    # eventually: the closest call is the greatest sample; it never holds in its window
    e = explain("eventually[0:0.5] (x >= 5)", s, PERIOD)
    assert e.step == 20 and e.window == (0.0, 0.5) and "never holds" in e.text()
    # and: the operand that is least decides; not: the same moment, the comparison negated
    y = np.full(100, 10.0)
    y[70] = -4.0
    e = explain("always ((x <= 1) and (y >= 0))", _signals(100, x=x, y=y), PERIOD)
    assert e.step == 70 and e.predicate == "y >= 0.0" and e.robustness == pytest.approx(-4.0)
    e = explain("always (not (x > 1))", s, PERIOD)
    assert e.step == 60 and e.predicate == "not x > 1.0" and e.robustness == pytest.approx(-2.0)
    # a holding formula: the closest call, no stretches
    e = explain("always (x <= 5)", s, PERIOD)
    assert e.step == 60 and e.violations == [] and e.robustness == pytest.approx(2.0) and "closest call" in e.text()


def test_robustness_trace_starts_at_the_criterion_margin():
    result = run_case(load_case(FIG7), "kinematic")
    signals = run_signals(result.case.segments, result.trajectory)
    formula = "eventually ((active_segment > 0.5) and (progress_rate <= -0.1))"
    trace = robustness_trace(formula, signals, PERIOD)
    assert trace.shape == signals["t"].shape and trace[0] == robustness(formula, signals, PERIOD)


def test_tables_name_level_and_controller_and_keep_bracketed_words():
    """rich reads '[kinematic, controller python]' as markup and drops it: every title is plain text."""
    case = load_case(FIG7)
    results = [run_case(case, level) for level in ("kinematic", "mujoco")]
    for r in results:
        console = Console(record=True, width=250)
        console.print(criteria_table(r, worst_moments(r)))
        text = console.export_text()
        title = text.splitlines()[0]
        assert f"fidelity {r.fidelity}" in title and "controller python" in title and "PASS" in title
        assert "worst moment" in text and "began reversing" in text
    console = Console(record=True, width=200)
    console.print(plain("[kinematic, controller python] [bold]x[/bold]"))
    assert "[kinematic, controller python] [bold]x[/bold]" in console.export_text()
    lines = closing_lines(results)
    assert lines[-1] == "2 runs, 2 passed, 0 failed" and lines[0].startswith("PASS") and "fidelity kinematic" in lines[0]


def test_run_names_each_level_and_ends_with_one_line_per_run(capsys):
    assert main(["run", str(FIG7)]) == 0
    out = capsys.readouterr().out
    for level in ("kinematic", "mujoco-ideal", "mujoco"):
        assert f"paper_fig7_kobuki_obtuse, fidelity {level}, controller python: PASS" in out
    # mujoco-field judges the case over its population of robots (plant.uncertain)
    assert re.search(r"paper_fig7_kobuki_obtuse, fidelity mujoco-field, \d+ robots, controller python: PASS", out)
    tail = out.strip().splitlines()[-5:]
    assert [line.split("fidelity ")[1].split(",")[0] for line in tail[:4]] == [
        "kinematic",
        "mujoco-ideal",
        "mujoco",
        "mujoco-field",
    ]
    assert tail[-1] == "4 runs, 4 passed, 0 failed"


def test_trajectory_carries_every_stl_signal(tmp_path):
    target = tmp_path / "t.csv"
    assert main(["run", str(FIG7), "--fidelity", "kinematic", "--trajectory", str(target)]) == 0
    with open(target) as f:
        rows = list(csv.DictReader(f))
    assert set(SIGNALS) <= set(rows[0])
    result = run_case(load_case(FIG7), "kinematic")
    signals = run_signals(result.case.segments, result.trajectory)
    for name in ("heading_error", "path_distance", "goal_distance", "progress", "progress_rate", "segments_left"):
        assert [float(r[name]) for r in rows] == signals[name].tolist(), name


def test_population_worst_is_the_deciding_seeds(tmp_path):
    data = yaml.safe_load((ROOT / "test_cases" / "turn_090_left_exact.yaml").read_text())
    data["fidelity"] = ["mujoco-field"]
    data["plant"] = {"seeds": 2}
    data["duration"] = 12
    f = tmp_path / "seeds.yaml"
    f.write_text(yaml.safe_dump(data))
    result = run_case(load_case(f), "mujoco-field")
    d = run_dict(result)
    for c in d["criteria"]:
        if c["worst"] is None:
            continue
        seed = c["worst"]["seed"]
        (own,) = [x for x in dict(result.population)[seed].criteria if x.name == c["name"]]
        assert own.margin == c["margin"]
