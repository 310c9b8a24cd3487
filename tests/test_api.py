"""The Python API as the docs show it: the facade's names, results as DataFrames and as a
notebook prints them, `harness.falsify` both the search and its package."""

from __future__ import annotations

import inspect
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import harness
from harness.core.signals import SIGNALS, run_signals
from harness.errors import CaseError
from harness.sim.frames import MEASURED_COLUMNS, RUN_COLUMNS, SUITE_COLUMNS

ROOT = Path(__file__).resolve().parent.parent
TURN_060 = ROOT / "test_cases" / "turn_060_left.yaml"

CAMPAIGN = """\
name: small
base: {base}
path:
  corner: {{turn_deg: 90, leg_in: 1.0, leg_out: 1.0}}
axes:
  path.corner.turn_deg: {{values: [60, 120]}}
  controller.speed: {{values: [0.2, 0.4]}}
"""


def test_every_public_name_resolves_and_is_listed():
    for name in harness.__all__:
        assert getattr(harness, name) is not None, name
    assert set(harness.__all__) <= set(dir(harness))
    assert harness.run_case is harness.api.run_case  # the runner's, its arguments checked at the door
    with pytest.raises(AttributeError, match="no attribute 'run_cases'"):
        harness.run_cases  # noqa: B018


def test_the_done_when_calls():
    """`harness.run_case(harness.load_case(...), 'kinematic')`: passed, and its frame."""
    result = harness.run_case(harness.load_case(TURN_060), "kinematic")
    frame = result.to_dataframe()
    assert result.passed is True
    assert frame.shape == (len(result.trajectory), len(RUN_COLUMNS))
    assert list(frame.columns) == list(RUN_COLUMNS)
    assert frame.index.name == "step"
    assert frame.attrs == {
        "scenario": "turn_060_left",
        "fidelity": "kinematic",
        "controller": "python",
        "engine": "scalar",
        "passed": True,
    }


def test_a_run_frame_holds_the_trajectory_and_every_stl_signal():
    result = harness.run_case(harness.load_case(TURN_060), "kinematic")
    frame = result.to_dataframe()
    signals = run_signals(result.case.segments, result.trajectory)
    assert set(SIGNALS) <= set(frame.columns)
    for name in SIGNALS:
        np.testing.assert_array_equal(frame[name].to_numpy(dtype=float), signals[name], err_msg=name)
    np.testing.assert_array_equal(frame["x"].to_numpy(), result.trajectory.x)
    assert frame["active_segment"].dtype.kind == "i"
    assert frame["v"].iloc[-1] == 0.0  # stopped at the goal
    assert not set(MEASURED_COLUMNS) & set(frame.columns)  # kinematic: the controller saw the true pose


def test_on_mujoco_field_the_frame_has_the_pose_the_controller_saw():
    result = harness.run_case(harness.load_case(TURN_060), "mujoco-field")
    frame = result.to_dataframe()
    traj = result.trajectory
    assert list(frame.columns) == [*RUN_COLUMNS, *MEASURED_COLUMNS]
    np.testing.assert_array_equal(frame["x_measured"].to_numpy(), traj.measured[:, 0])
    np.testing.assert_array_equal(frame["xi1_measured"].to_numpy(), traj.cross_track(result.case.segments))
    # the estimate is not the truth: the two columns differ
    assert np.abs(frame["x_measured"] - frame["x"]).max() > 1e-4


def test_results_print_as_one_short_line_and_show_a_table_in_a_notebook():
    result = harness.run_case(harness.load_case(TURN_060), "kinematic")
    text = repr(result)
    assert text.startswith("RunResult(turn_060_left on kinematic with python: pass; goal at t = ")
    assert "\n" not in text and len(text) < 300
    page = result._repr_html_()
    assert "<table>" in page and all(c.name in page for c in result.criteria)
    case = harness.load_case(TURN_060)
    assert repr(case) == (
        f"Case('turn_060_left': 3 waypoints, 30 s, on kinematic, mujoco-ideal, mujoco, mujoco-field; from {TURN_060})"
    )


def test_a_failing_run_says_so_in_its_line(tmp_path):
    text = TURN_060.read_text(encoding="utf-8").replace("max_deviation: 0.0444", "max_deviation: 0.03")
    case_file = tmp_path / "tight.yaml"
    case_file.write_text(text, encoding="utf-8")
    result = harness.run_case(harness.load_case(case_file), "kinematic")
    assert not result.passed
    assert ": FAIL; " in repr(result) and "least margin -0.01" in repr(result)


def test_a_suite_gives_its_rows_as_a_frame():
    suite = harness.run_suite(ROOT / "test_cases", fidelity="kinematic", keyword="turn_0 and left")
    frame = suite.to_dataframe()
    assert repr(suite) == f"SuiteResult({str(ROOT / 'test_cases')!r}: 9 rows, 9 passed, 0 failed, 0 bad input)"
    assert list(frame.columns[: len(SUITE_COLUMNS)]) == list(SUITE_COLUMNS)
    assert sorted(frame["scenario"]) == sorted(r["scenario"] for r in suite.rows)
    assert all("turn_0" in name and "left" in name for name in frame["scenario"])
    assert set(frame["engine"]) == {"batch"} and set(frame["controller"]) == {"python"}
    row = frame.set_index("scenario").loc["turn_060_left"]
    assert row["directions"] == ["forward", "forward"] and row["margin.max_deviation"] == pytest.approx(0.0444 - 0.0433, abs=2e-4)
    assert row["min_margin"] == min(v for k, v in row.items() if k.startswith("margin.") and not pd.isna(v))
    assert "<table" in suite._repr_html_()


def test_a_suite_refuses_a_keyword_that_selects_nothing_or_does_not_parse():
    with pytest.raises(CaseError, match="keyword 'no_such_case' selects none of its runs"):
        harness.run_suite(ROOT / "test_cases", keyword="no_such_case")
    with pytest.raises(CaseError, match="expected"):
        harness.run_suite(ROOT / "test_cases", keyword="turn and")


def test_a_campaign_gives_its_table_as_a_frame(tmp_path):
    spec = tmp_path / "small.yaml"
    spec.write_text(CAMPAIGN.format(base=TURN_060), encoding="utf-8")
    out = tmp_path / "out"
    result = harness.run_campaign(spec, out)
    frame = result.to_dataframe()
    # the table the sweep writes, exactly
    pd.testing.assert_frame_equal(frame, pd.read_parquet(out / "table.parquet"))
    assert list(frame["outcome"]) == ["goal", "goal", "reversed@1", "reversed@1"]
    assert repr(result) == "SweepResult(small: 4 rows on kinematic)"

    # without a folder: the same rows, in a temporary folder that is gone afterwards
    def folders() -> set[Path]:
        return set(Path(tempfile.gettempdir()).glob("tfl-harness-campaign-*"))

    before, seen = folders(), []
    again = harness.run_campaign(spec, on_row=lambda row: seen.append(folders()))
    assert again.files == () and seen and all(s - before for s in seen)
    assert folders() <= before
    pd.testing.assert_frame_equal(again.to_dataframe(), frame)


def test_a_campaign_none_of_whose_scenarios_runs_is_refused(tmp_path):
    spec = tmp_path / "typo.yaml"
    spec.write_text(CAMPAIGN.format(base=TURN_060).replace("controller.speed", "controller.sped"), encoding="utf-8")
    with pytest.raises(CaseError, match="every scenario was refused; the first: .*controller.sped"):
        harness.run_campaign(spec)


def test_falsify_is_a_search_and_its_package(tmp_path):
    import harness.falsify.search as search
    from harness.falsify import problem

    assert harness.falsify is sys.modules["harness.falsify"]
    assert callable(harness.falsify) and search.falsify is not harness.falsify
    assert problem.load_problem is harness.load_falsification
    assert inspect.signature(harness.falsify) == inspect.signature(harness.falsify.facade.falsify)
    spec = ROOT / "falsification" / "corner_reaches_goal.yaml"
    outcome = harness.falsify(spec, budget=20, seed=1, out=tmp_path)
    assert isinstance(outcome, harness.Outcome) and outcome.falsified
    assert repr(outcome).startswith("Outcome(corner_reaches_goal: reaches_goal on kinematic, cma, seed 1: falsified at ")
    frame = outcome.to_dataframe()
    assert len(frame) == outcome.evaluations
    assert list(frame.columns) == ["evaluation", *outcome.problem.names, "robustness", "vacuous"]
    assert frame["robustness"].min() == outcome.best.robustness < 0
    assert (tmp_path / "corner_reaches_goal_seed1.yaml").is_file()
    # the counterexample runs again as a case, to the same robustness
    again = harness.run_case(outcome.best.scenario.case, "kinematic")
    assert [c.margin for c in again.criteria if c.name == outcome.problem.requirement.criterion] == [outcome.best.robustness]


def test_falsify_is_callable_whichever_is_imported_first():
    code = (
        "import harness, inspect\n"
        "f = harness.falsify\n"
        "import harness.falsify.search\n"
        "assert f is harness.falsify and callable(f)\n"
        "print(sorted(inspect.signature(f).parameters))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['budget', 'optimizer', 'out', 'progress', 'seed', 'spec']"


def test_falsify_refuses_a_file_of_another_kind():
    with pytest.raises(CaseError, match="is a campaign, not a falsification spec: run it with tfl-harness sweep"):
        harness.falsify(ROOT / "campaigns" / "corner_map.yaml")


def test_write_report_draws_runs_and_a_kept_suite(tmp_path):
    """`harness.write_report`: the HTML report of a RunResult, or of a suite run with `keep=True`."""
    result = harness.run_case(harness.load_case(TURN_060), "kinematic")
    target = harness.write_report(tmp_path / "one", result)
    page = (target / "index.html").read_text()
    assert "turn_060_left" in page and "fidelity kinematic" in page and "engine scalar" in page
    suite = harness.run_suite(fidelity="kinematic", keyword="turn_060", keep=True)
    assert len(suite.results) == len(suite.rows) == 2
    page = (harness.write_report(tmp_path / "suite", suite) / "index.html").read_text()
    for r in suite.results:
        assert r.case.name in page and r.engine == "batch" and r.controller == "python"
    assert "<td>batch</td>" in page  # the engine has its own column; the controller stays python
    with pytest.raises(CaseError, match="its runs were made elsewhere"):
        harness.write_report(tmp_path / "rows", harness.run_suite(fidelity="kinematic", keyword="turn_060"))


def test_sensitivity_in_the_api(tmp_path):
    """`harness.sensitivity`: the design's runs and indices, as the command's (a 4 s corner on mujoco)."""
    import yaml
    from test_sensitivity import CASE

    from harness.uncertainty.sensitivity import runs_needed

    f = tmp_path / "lagged.yaml"
    f.write_text(yaml.safe_dump(CASE, sort_keys=False))
    analysis = harness.sensitivity(f, fidelity="mujoco", method="morris", samples=2, workers=1)
    assert analysis.names == tuple(CASE["plant"]["uncertain"])
    assert len(analysis.rows) == runs_needed("morris", 2, 2)
    assert set(analysis.indices) == set(analysis.holding) == {"goal_reached", "max_path_distance"}


def test_margin_columns_are_named_alike_in_natural_order(tmp_path):
    """`margin.<criterion>` in the suite's frame, the robots' frame and a campaign's table, the
    indices in natural order (`direction[2]` before `direction[10]`), directions as lists."""
    from harness.campaign.rows import margin_names, table_columns

    suite = harness.run_suite(fidelity="kinematic", keyword="long_path_60")
    frame = suite.to_dataframe()
    directions = [c for c in frame.columns if c.startswith("margin.direction[")]
    assert len(directions) == 59
    assert directions == [f"margin.direction[{k}]" for k in range(59)]
    assert frame.loc[0, "directions"] == ["forward"] * 59
    rows = [{"index": 0, "params": {}, "margins": {"direction[10]": 1.0, "direction[2]": 2.0, "goal_reached": 3.0}}]
    assert margin_names(rows) == ["direction[2]", "direction[10]", "goal_reached"]
    wanted = ["margin.direction[2]", "margin.direction[10]", "margin.goal_reached"]
    assert table_columns(rows, ["controller.speed"])[-3:] == wanted
