"""Hostile use of the population surfaces (plant.uncertain, samples, sample_fraction), the
robot's campaign axes and search dimensions, the falsifier's journal, the options every command
shares (--workers, output paths) and the HTML report's embedded data: each class as generated
variants, each refused in one line naming the file and the field (or the option), nothing run."""

from __future__ import annotations

import argparse
import copy
import json
import os
import socket
import threading
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness.campaign.spec import parse_campaign, repeated_values
from harness.cases.levels import STOCHASTIC_LEVELS
from harness.cases.loader import parse_case
from harness.cases.space import MAX_MAGNITUDE
from harness.cli import common
from harness.cli.main import build_parser, main
from harness.errors import CaseError
from harness.falsify.problem import parse_problem
from harness.falsify.search import Journal
from harness.output.html import _json

ROOT = Path(__file__).resolve().parents[1]
LEVELS = ("kinematic", "mujoco-ideal", "mujoco", "mujoco-field")

POPULATION = {
    "name": "pop",
    "description": "a line",
    "path": [[0, 0], [0.6, 0]],
    "initial_state": {"x": 0, "y": 0, "heading": 0},
    "controller": {"k1": 2, "k2": 2.84, "speed": 0.3, "switch_radius": 0.05},
    "duration": 3,
    "fidelity": ["mujoco-field"],
    "plant": {"uncertain": {"latency": [0.1, 0.2]}, "samples": 2},
    "expect": {"goal_reached": True, "max_deviation": 0.05},
}


def _with(path: str, value):
    data = copy.deepcopy(POPULATION)
    keys = path.split(".")
    target = data
    for key in keys[:-1]:
        target = target.setdefault(key, {})
    target[keys[-1]] = value
    return data


def _refused(data, field: str) -> str:
    with pytest.raises(CaseError) as info:
        parse_case(data, "pop.yaml")
    text = str(info.value)
    assert text.startswith("pop.yaml: ") and field in text and "\n" not in text, text
    return text


# ---- a population as the loader reads it ---------------------------------------------------------

U = "plant.uncertain"
BAD_POPULATIONS = [
    (_with(f"{U}.latency", [0.1, 1e308]), f"{U}.latency"),
    (_with(f"{U}.latency", [0, 10**20]), f"{U}.latency"),
    (_with(f"{U}.latency", [True, 0.2]), f"{U}.latency"),
    (_with(f"{U}.latency", [0.2, 0.2]), f"{U}.latency"),
    (_with(f"{U}.latency", [0.1, 5]), f"{U}.latency"),  # wider than the run
    (_with(f"{U}.latency", {"values": [0.1, 0.1005]}), f"{U}.latency"),  # off the physics grid
    (_with(f"{U}.latency", {"values": [0.0, -0.0]}), f"{U}.latency"),  # repeated
    (_with(f"{U}.latency", {"values": [1e-320, 0.1]}), f"{U}.latency"),
    (_with(U, {"smoother": ["none", "none"]}), f"{U}.smoother"),
    (_with(U, {"smoother": [1, 2]}), f"{U}.smoother"),
    (_with(U, {"seed": [0, 1]}), U),
    (_with(U, "Default"), U),
    (_with("plant.samples", 2**70), "plant.samples"),
    (_with("plant.samples", True), "plant.samples"),
    (_with("plant.samples", 2.5), "plant.samples"),
    (_with("plant.sample_seed", 2**70), "plant.sample_seed"),
    (_with("plant.sample_seed", True), "plant.sample_seed"),
    (_with("expect.sample_fraction", -0.0), "expect.sample_fraction"),
    (_with("expect.sample_fraction", True), "expect.sample_fraction"),
    (_with("expect.sample_fraction", 1.0000001), "expect.sample_fraction"),
    (_with("expect.per_fidelity", {"mujoco": {"sample_fraction": 0.5}}), "expect.per_fidelity.mujoco"),
    ({**POPULATION, "plant": {"uncertain": {"latency": [0.1, 0.2]}, "samples": 1024}, "duration": 10000}, "duration"),
    (_with("fidelity", ["kinematic"]), U),
]


@pytest.mark.parametrize("data, field", BAD_POPULATIONS, ids=[f"{i}-{f}" for i, (_, f) in enumerate(BAD_POPULATIONS)])
def test_a_hostile_population_is_refused_naming_its_field(data, field):
    _refused(copy.deepcopy(data), field)


@pytest.mark.parametrize("level", [lv for lv in LEVELS if lv not in STOCHASTIC_LEVELS])
@pytest.mark.parametrize(
    "key, plant", [("sample_fraction", {"uncertain": {"latency": [0.1, 0.2]}, "samples": 2}), ("seed_fraction", {"seeds": 2})]
)
def test_a_population_share_on_a_one_robot_level_is_refused(level, key, plant):
    data = _with("fidelity", [level, "mujoco-field"])
    data["plant"] = plant
    data["expect"]["per_fidelity"] = {level: {key: 0.5}}
    text = _refused(data, f"expect.per_fidelity.{level}.{key}")
    assert "one robot" in text
    # on the level that runs the population it is the case's own setting
    data["expect"]["per_fidelity"] = {"mujoco-field": {key: 0.5}}
    parse_case(data, "pop.yaml")


# ---- options every command shares ----------------------------------------------------------------


def _subcommands():
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    for name, p in sub.choices.items():
        nested = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
        if nested:
            for sname, sp in nested[0].choices.items():
                yield (name, sname), sp
        else:
            yield (name,), p


def _options(kind):
    out = []
    for command, p in _subcommands():
        for action in p._actions:
            if action.option_strings and kind(action):
                out.append((command, action.option_strings[-1]))
    return out


WORKERS = _options(lambda a: a.option_strings[-1] == "--workers")
OUTPUTS = _options(
    lambda a: (
        a.type in (common.output_folder, common.report_folder, common.JSON_OUT, common.PLOT_OUT)
        or getattr(a.type, "__qualname__", "").startswith("output_path.")
    )
)


def test_the_shared_options_are_found():
    commands = {c[0] for c, _ in WORKERS}
    assert {"run", "suite", "sweep", "falsify", "sensitivity"} <= commands
    assert {("run", "--report"), ("sweep", "--out"), ("sensitivity", "--out"), ("falsify", "--out")} <= {
        (c[0], o) for c, o in OUTPUTS
    }


@pytest.mark.parametrize("command, option", WORKERS, ids=[f"{' '.join(c)} {o}" for c, o in WORKERS])
@pytest.mark.parametrize("value", ["0", "-1", "1e3", "abc", "2.5", str(2**70), str(common.MAX_PARALLEL + 1)])
def test_a_worker_count_is_a_bounded_whole_number_on_every_command(command, option, value, capsys, tmp_path):
    # (a count of 2^70 once started the cluster and was killed by the machine)
    code = main([*command, str(tmp_path / "absent.yaml"), option, value])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.count("\n") == 0 and option in err and "Traceback" not in err, err


@pytest.mark.parametrize("command, option", OUTPUTS, ids=[f"{' '.join(c)} {o}" for c, o in OUTPUTS])
def test_an_empty_output_path_is_refused_on_every_command(command, option, capsys, tmp_path):
    # '' reads as the option not given (--report: no report; --out: the default folder) or as '.'
    code = main([*command, str(tmp_path / "absent.yaml"), option, ""])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.count("\n") == 0 and option in err and "empty path" in err, err


# ---- the robot as campaign axes and search dimensions --------------------------------------------

CAMPAIGN = {
    "name": "axes",
    "description": "x",
    "base": "../test_cases/turn_085_left.yaml",
    "axes": {},
    "sample": "grid",
    "fidelity": ["mujoco-field"],
}
scalars = st.one_of(
    st.integers(-(10**6), 10**6),
    st.floats(-1e6, 1e6, allow_nan=False),
    st.sampled_from(["none", "kobuki_core", "turtlebot"]),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    values=st.lists(scalars, min_size=1, max_size=6),
    axis=st.sampled_from(["plant.latency", "plant.smoother", "plant.wheel_lag"]),
    at=st.integers(0, 6),
)
def test_an_axis_with_a_repeated_value_is_refused(values, axis, at):
    repeat = values[at % len(values)]
    twin = -0.0 if repeat == 0 and not isinstance(repeat, str) else (float(repeat) if isinstance(repeat, int) else repeat)
    data = {**CAMPAIGN, "axes": {axis: {"values": [*values, twin]}}}
    with pytest.raises(CaseError) as info:
        parse_campaign(data, "c.yaml", ROOT / "campaigns")
    assert f"c.yaml: axes.{axis}.values: has repeated values" in str(info.value)


def test_distinct_values_of_an_axis_load_and_true_is_not_one():
    assert repeated_values([0, 0.0]) == [0.0] and repeated_values([1, True]) == [] and repeated_values(["none", None]) == []
    data = {**CAMPAIGN, "axes": {"plant.smoother": {"values": ["none", "kobuki_core"]}, "plant.latency": {"values": [0.0, 0.1]}}}
    assert parse_campaign(data, "c.yaml", ROOT / "campaigns").n_scenarios == 4


SPACE = {
    "name": "robot",
    "description": "x",
    "base": "../test_cases/paper_fig7_kobuki_obtuse.yaml",
    "space": {"plant.smoother": ["none", "kobuki_core"]},
    "requirement": "direction[1]",
    "optimizer": "random",
    "budget": 4,
    "seed": 0,
    "fidelity": "mujoco-field",
}
huge = st.one_of(
    st.floats(min_value=MAX_MAGNITUDE * 1.0001, max_value=1e308), st.integers(min_value=int(MAX_MAGNITUDE) + 1, max_value=2**200)
)


@settings(max_examples=40, deadline=None)
@given(
    big=huge,
    sign=st.sampled_from([1, -1]),
    at=st.integers(0, 1),
    key=st.sampled_from(["plant.latency", "plant.wheel_lag", "plant.gyro_scale_error"]),
)
def test_a_search_bound_beyond_what_outputs_hold_is_refused(big, sign, at, key):
    bounds = [0.1, sign * big] if at else [sign * big, 0.1]
    bounds.sort()
    data = {**SPACE, "space": {**SPACE["space"], key: bounds}}
    with pytest.raises(CaseError) as info:
        parse_problem(data, "f.yaml", ROOT / "falsification")
    assert str(info.value).startswith(f"f.yaml: space.{key}[") and "beyond" in str(info.value)


def test_a_search_over_a_latency_of_1e308_exits_2_in_one_line(tmp_path, capsys):
    spec = tmp_path / "f.yaml"
    data = {**SPACE, "base": str(ROOT / "test_cases" / "paper_fig7_kobuki_obtuse.yaml"), "space": {"plant.latency": [0.1, 1e308]}}
    spec.write_text(json.dumps(data), encoding="utf-8")  # JSON is YAML
    assert main(["falsify", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{spec}: space.plant.latency[1]" in err, err


# ---- the falsifier's journal ---------------------------------------------------------------------


def _problem(tmp_path):
    return parse_problem(SPACE, str(tmp_path / "f.yaml"), ROOT / "falsification")


def _fifo(path):
    os.mkfifo(path)


def _socket(path):
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(path))
    return s


@pytest.mark.parametrize(
    "make",
    [
        lambda p: p.mkdir(),
        _fifo,  # a read would block for ever
        lambda p: p.symlink_to(p.parent / "nowhere" / "x"),
        lambda p: p.symlink_to(p.parent),
        _socket,
    ],
    ids=["folder", "fifo", "dangling-link", "link-to-folder", "socket"],
)
def test_a_journal_that_is_not_a_file_is_refused_without_blocking(tmp_path, make):
    problem = _problem(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    path = out / Journal.file_name(problem)
    keep = make(path)
    outcome = []

    def open_it():
        try:
            Journal(problem, out)
            outcome.append(None)
        except CaseError as exc:
            outcome.append(str(exc))

    t = threading.Thread(target=open_it, daemon=True)
    t.start()
    t.join(10)
    if keep is not None:
        keep.close()
    assert outcome and outcome[0] == f"{path}: is not a file (a search's journal goes there); choose another --out"


@pytest.mark.parametrize("text, refused", [(b"", False), (b"\n", True), (b"\n\n", True), (b"{", False), (b" \n", True)])
def test_a_journal_of_empty_lines_is_refused(tmp_path, text, refused):
    problem = _problem(tmp_path)
    (tmp_path / Journal.file_name(problem)).write_bytes(text)
    if refused:
        with pytest.raises(CaseError, match="line 1: is not an evaluation of this search"):
            Journal(problem, tmp_path)
    else:  # empty, or only a line cut short (dropped)
        assert Journal(problem, tmp_path).rows == {}
        assert (tmp_path / Journal.file_name(problem)).read_bytes() == b""


# ---- the HTML report's embedded figures ----------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(text=st.text(alphabet=st.sampled_from(list("<>&/!-'\"sScriptSCRIPT \u2028\u2029")), max_size=40))
def test_figure_data_in_a_page_holds_no_markup(text):
    # inside <script type="application/json"> the HTML parser reacts to "</script", "<!--" and
    # "<script": no "<" may appear there, and the JSON must still read back to the same text
    data = {"name": text, "layout": {"title": {"text": text}}}
    out = _json(data)
    assert "<" not in out and ">" not in out and "&" not in out
    assert json.loads(out) == data
