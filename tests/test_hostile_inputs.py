"""Hostile case files: every class of bad input gives exit 2 and one line naming the file and the
field (or the documented outcome), never a traceback, a hang or a silent default.

Generated where possible (hypothesis over the case's fields and over YAML text)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness.cases import safe_yaml
from harness.cases.loader import MAX_WAYPOINTS, load_case, parse_case
from harness.cases.safe_yaml import Limits, parse_yaml, read_yaml
from harness.cli.main import main
from harness.errors import CaseError, SimulationDiverged
from harness.plants.kinematic import KinematicPlant

ROOT = Path(__file__).resolve().parent.parent
BASE = {
    "name": "probe",
    "description": "a probe",
    "path": [[0, 0], [1, 0], [1, 1]],
    "initial_state": {"x": 0, "y": 0, "heading": 0},
    "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
    "duration": 3,
    "fidelity": ["kinematic"],
    "expect": {"goal_reached": False, "directions": ["forward", "not_reached"]},
}
#: Every numeric field of a case (path: [field, ...]).
NUMERIC_FIELDS = [
    ["path", 1, 0],
    ["path", 2, 1],
    ["initial_state", "x"],
    ["initial_state", "y"],
    ["initial_state", "heading"],
    ["controller", "k1"],
    ["controller", "k2"],
    ["controller", "speed"],
    ["controller", "switch_radius"],
    ["controller", "period"],
    ["controller", "omega_max"],
    ["duration"],
    ["plant", "latency"],
    ["plant", "seed"],
    ["plant", "friction"],
    ["plant", "payload"],
    ["expect", "max_deviation"],
    ["expect", "time_to_goal_max"],
]
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def dotted(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else ("." if out else "") + p
    return out


def with_value(path, value, base=BASE):
    data = json.loads(json.dumps(base))
    node = data
    for p in path[:-1]:
        node = node[p] if isinstance(node, list) else node.setdefault(p, {})
    node[path[-1]] = value
    return data


def run_cli(capsys, *argv):
    code = main(list(argv))
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    return code, captured


def assert_bad_input(capsys, f, *words, argv=("run",)):
    """exit 2, one line on stderr naming the file and each of `words`."""
    code, captured = run_cli(capsys, *argv, str(f))
    lines = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert len(lines) == 1, captured.err
    assert str(f) in lines[0]
    for w in words:
        assert w in lines[0], lines[0]
    assert "\x1b" not in captured.err
    return lines[0]


# --- keys ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, words",
    [
        ("[1, 2]: 3\nname: x\n", ["key that is not a string", "[1, 2]"]),
        ("{a: 1}: 3\n", ["key that is not a string", "mapping"]),
        ("controller: {1: 2}\n", ["controller", "key that is not a string"]),
        ("controller: {true: 2}\n", ["controller", "bool"]),
        ("controller: {null: 2}\n", ["controller", "None"]),
        ("expect: {? [a]\n  : 1}\n", ["expect", "sequence"]),
    ],
)
def test_keys_that_are_not_strings_are_refused(tmp_path, capsys, text, words):
    f = tmp_path / "k.yaml"
    f.write_text(text)
    assert_bad_input(capsys, f, *words)


@pytest.mark.parametrize("key", ["", "a\nb", "\x1b[31mred\x1b[0m", "x" * 500, "k 1", "ü"])
def test_odd_keys_are_quoted_in_one_line(tmp_path, capsys, key):
    data = with_value(["controller", key], 1)
    f = tmp_path / "k.yaml"
    f.write_text(yaml.safe_dump(data))
    line = assert_bad_input(capsys, f, "controller[", "unknown key")
    assert repr(key)[:30] in line or "..." in line


@SETTINGS
@given(key=st.one_of(st.text(max_size=20), st.integers(), st.booleans(), st.none(), st.floats(allow_nan=False)))
def test_any_key_anywhere_gives_one_line(tmp_path, key):
    for where in ([], ["controller"], ["expect"], ["initial_state"]):
        data = json.loads(json.dumps(BASE))
        node = data
        for p in where:
            node = node[p]
        if key in node:  # a key the case already has ('x' in initial_state): not an unknown key
            continue
        node[key] = 1
        f = tmp_path / "k.yaml"
        f.write_text(yaml.safe_dump(data))
        with pytest.raises(CaseError) as info:
            load_case(f)
        assert "\n" not in str(info.value) and "\x1b" not in str(info.value)


# --- numbers ---------------------------------------------------------------------------------


@pytest.mark.parametrize("path", NUMERIC_FIELDS, ids=dotted)
@pytest.mark.parametrize("value", ["1" + "0" * 400, "-1" + "0" * 400])
def test_integers_beyond_the_float_range_are_refused_in_every_field(tmp_path, capsys, path, value):
    text = yaml.safe_dump(with_value(path, 12345678912345)).replace("12345678912345", value)
    f = tmp_path / "big.yaml"
    f.write_text(text)
    assert_bad_input(capsys, f, dotted(path))


@SETTINGS
@given(
    path=st.sampled_from(NUMERIC_FIELDS),
    value=st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(10**330), max_value=10**330),
        st.sampled_from([1e308, -1e308, 5e-324, 1e-300, 1e300, 2**63, 2**64]),
    ),
)
def test_any_number_in_any_field_loads_or_is_refused_naming_the_field(tmp_path, path, value):
    """The loader never raises anything but a CaseError, and one naming the field it dislikes
    (or the duration/latency/expect fields its cross-checks name); what it accepts runs."""
    data = with_value(path, value)
    try:
        case = parse_case(data, "probe.yaml")
    except CaseError as exc:
        assert exc.field is not None and "\n" not in str(exc)
        related = {dotted(path), "duration", "plant.latency", "controller.period", "expect", "path[1]", "path[2]"}
        assert exc.field in related or exc.field.startswith("expect"), str(exc)
        return
    from harness.sim.runner import run_case

    try:
        result = run_case(case)
    except SimulationDiverged:
        return
    assert all(c.actual is None or c.actual == c.actual for c in result.criteria)  # no NaN verdict


@pytest.mark.parametrize(
    "path, value, field, words",
    [
        (["path"], [[-1e308, 0], [1e308, 0]], "path[0][0]", ">= -1e+06"),
        (["path"], [[0, 0], [1e-9, 0], [1, 1]], "path[1]", "1e-06 m apart"),
        (["controller", "speed"], 1e300, "controller.speed", "<= 10"),
        (["controller", "period"], 0.5, "duration", "shorter than one control period"),
        (["initial_state", "heading"], 1e20, "initial_state.heading", "<= 100"),
        (["initial_state", "x"], 1e17, "initial_state.x", "<= 1e+06"),
        (["controller", "k1"], 1e308, "controller.k1", "<= 1000"),
        (["controller", "omega_max"], 1e300, "controller.omega_max", "<= 1000"),
    ],
)
def test_finite_but_meaningless_values_are_refused(tmp_path, capsys, path, value, field, words):
    data = with_value(path, value)
    if path == ["controller", "period"]:
        data["duration"] = 0.2
    f = tmp_path / "m.yaml"
    f.write_text(yaml.safe_dump(data))
    assert_bad_input(capsys, f, field, words)


def test_a_latency_no_command_outlives_is_refused(tmp_path, capsys):
    data = with_value(["plant", "latency"], 5.0)
    data["fidelity"] = ["mujoco-field"]
    f = tmp_path / "lat.yaml"
    f.write_text(yaml.safe_dump(data))
    assert_bad_input(capsys, f, "plant.latency", "no command would act")
    data = with_value(["duration"], 0.05)  # the default latency, 0.1 s, on a level given by --fidelity
    f.write_text(yaml.safe_dump(data))
    assert_bad_input(capsys, f, "duration", "no command would act", argv=("run", "--fidelity", "mujoco-field"))


def test_a_diverging_kinematic_run_is_a_simulation_error():
    plant = KinematicPlant(0.0, 0.0, 0.0, 0.01, "probe")
    plant.step(0.2, 1.0)
    for omega in (float("inf"), float("nan"), 1e300, -1e20):
        with pytest.raises(SimulationDiverged, match="omega"):
            plant.step(0.2, omega)


# --- aliases, nesting, YAML 1.2 --------------------------------------------------------------


def bomb(levels: int, width: int = 9) -> str:
    lines = ["a0: &a0 [" + ", ".join(["x"] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    "text, words",
    [
        (bomb(9), "200,000 nodes"),
        (bomb(30, 2), "200,000 nodes"),
        ("a: &a [*a]\n", "contains it"),
        ("a: &a {b: *a}\n", "contains it"),
        ("a: *nope\n", "no anchor"),
        ("[" * 5000 + "]" * 5000 + "\n", "deeper than 32"),
        ("a: " + "{b: " * 3000 + "1" + "}" * 3000 + "\n", "deeper than 32"),
        ("- " * 2000 + "x\n", "deeper than 32"),
        ("name: x\n---\nname: y\n", "second YAML document"),
        ("when: !!timestamp 2001-12-14\n", "not supported"),
        ("blob: !!binary aGk=\n", "not supported"),
        ("s: !!set {a}\n", "not supported"),
        ("x: !python/object:os.system ls\n", "not supported"),
        ("x: !!int 1.5\n", "not a YAML 1.2 int"),
    ],
)
def test_aliases_nesting_and_tags_are_bounded(tmp_path, capsys, text, words):
    f = tmp_path / "a.yaml"
    f.write_text(text)
    assert_bad_input(capsys, f, words)


@pytest.mark.parametrize(
    "text, value",
    [
        ("010", 10),
        ("0o10", 8),
        ("0x1F", 31),
        ("1:30", "1:30"),
        ("yes", "yes"),
        ("on", "on"),
        ("1_000", "1_000"),
        ("2001-12-14", "2001-12-14"),
        ("'010'", "010"),
        ("1e3", 1000.0),
        (".5", 0.5),
        ("-.inf", float("-inf")),
        ("~", None),
        ("True", True),
        ("<<", "<<"),
    ],
)
def test_scalars_are_read_as_yaml_1_2(text, value):
    assert parse_yaml(f"v: {text}\n") == {"v": value}


def test_yaml_1_1_sexagesimal_is_a_string_the_schema_refuses(tmp_path, capsys):
    f = tmp_path / "t.yaml"
    f.write_text(yaml.safe_dump(BASE).replace("duration: 3", "duration: 1:30"))
    assert_bad_input(capsys, f, "duration", "must be of type number")


@SETTINGS
@given(text=st.text(max_size=300))
def test_any_text_parses_or_is_refused(tmp_path, text):
    f = tmp_path / "t.yaml"
    f.write_bytes(text.encode("utf-8", "surrogatepass"))
    try:
        load_case(f)
    except CaseError as exc:
        assert "\n" not in str(exc)


#: Text PyYAML's reader takes as it is: no control characters (it refuses them raw and leaves escaped
#: surrogate pairs split), no NEL or Unicode line separators (line breaks to it).
TEXT = st.text(st.characters(exclude_categories=("Cc", "Cs", "Zl", "Zp"), exclude_characters="\x85"), max_size=5)


@SETTINGS
@given(
    data=st.recursive(
        st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False, allow_infinity=False), TEXT),
        lambda kids: st.one_of(st.lists(kids, max_size=4), st.dictionaries(TEXT, kids, max_size=4)),
        max_leaves=30,
    ),
    indent=st.sampled_from([None, 2]),
)
def test_json_reads_back_as_itself(data, indent):
    """JSON is YAML 1.2: the reader reads any JSON text back to the same data (a YAML 1.1 reader
    does not: it takes 1e3 for a string and needs a dot in a float)."""
    assert parse_yaml(json.dumps(data, indent=indent, ensure_ascii=False)) == data


# --- the two parsers: libyaml's (fast) and PyYAML's own ---------------------------------------

needs_libyaml = pytest.mark.skipif(safe_yaml._FAST_LOADER is None, reason="PyYAML without libyaml: one parser")
#: Every YAML file of the tree (cases, campaigns, falsification specs, test data, the site's config).
TREE_YAML = sorted(
    p for p in ROOT.rglob("*.y*ml") if not any(part.startswith(".") or part == "build" for part in p.relative_to(ROOT).parts)
)
#: What the damaged texts gain: YAML's indicators, blanks, a few letters, a BOM; "" takes one out.
DAMAGE = list(":-[]{},#&*!|>'\"%@` \n\t\\?~.0ae\u00e9\ufeff") + [""]


def _reading(text: str, loader=None):
    """What the reader makes of `text`: with `loader`'s parser alone, or as parse_yaml does."""
    try:
        data = parse_yaml(text) if loader is None else safe_yaml._build(text, Limits(), loader)
    except safe_yaml._Refused as exc:
        return ("refused", exc.field, exc.message)
    except yaml.YAMLError as exc:
        return ("malformed", str(exc))
    return ("data", repr(data))


@needs_libyaml
def test_every_yaml_file_of_the_tree_reads_the_same_with_either_parser():
    assert len(TREE_YAML) > 60
    for path in TREE_YAML:
        text = path.read_text(encoding="utf-8")
        fast, python = _reading(text, safe_yaml._FAST_LOADER), _reading(text, yaml.SafeLoader)
        assert fast == python, path
        assert fast[0] == "data", path


@needs_libyaml
@SETTINGS
@given(
    data=st.recursive(
        st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False), st.text(max_size=8)),
        lambda kids: st.one_of(st.lists(kids, max_size=4), st.dictionaries(st.text(max_size=6), kids, max_size=4)),
        max_leaves=30,
    ),
    flow=st.sampled_from([None, True, False]),
    unicode=st.booleans(),
)
def test_what_pyyaml_writes_reads_the_same_with_either_parser(data, flow, unicode):
    text = yaml.safe_dump(data, default_flow_style=flow, allow_unicode=unicode)
    assert _reading(text, safe_yaml._FAST_LOADER) == _reading(text, yaml.SafeLoader)


@needs_libyaml
@SETTINGS
@given(
    source=st.sampled_from(TREE_YAML),
    cut=st.floats(0.0, 1.0),
    edits=st.lists(st.tuples(st.floats(0.0, 1.0), st.sampled_from(DAMAGE)), max_size=4),
)
def test_a_text_the_fast_parser_refuses_gets_the_python_parsers_answer(source, cut, edits):
    """Damaged files (cut short, characters put in or taken out): where libyaml's parser refuses,
    the reader's answer, data or refusal, is exactly PyYAML's own parser's (its messages and lines)."""
    text = source.read_text(encoding="utf-8")
    text = text[: int(len(text) * cut)]
    for where, char in edits:
        at = int(len(text) * where)
        text = text[:at] + char + text[at + (char == "") :]
    if _reading(text, safe_yaml._FAST_LOADER)[0] != "data":
        assert _reading(text) == _reading(text, yaml.SafeLoader)


# --- names, files, limits --------------------------------------------------------------------


@pytest.mark.parametrize("name", ["x\n", ".", "..", ".hidden", "-opt", "a/b", "a b", "x" * 101, ""])
def test_names_are_safe_file_names(tmp_path, capsys, name):
    f = tmp_path / "n.yaml"
    f.write_text(yaml.safe_dump(with_value(["name"], name)))
    assert_bad_input(capsys, f, "name")


def test_a_fifo_a_device_and_a_big_file_are_refused_without_blocking(tmp_path, capsys):
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    assert_bad_input(capsys, fifo, "not a regular file")
    assert_bad_input(capsys, "/dev/zero", "not a regular file")
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * (Limits().max_bytes + 10) + "\n")
    assert_bad_input(capsys, big, "at most 1,048,576")
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(b"name: caf\xe9\n")
    assert_bad_input(capsys, bad, "not UTF-8")


def test_dangling_links_and_loops_are_named(tmp_path, capsys):
    (tmp_path / "dangling.yaml").symlink_to(tmp_path / "gone.yaml")
    (tmp_path / "loop.yaml").symlink_to(tmp_path / "loop.yaml")
    assert_bad_input(capsys, tmp_path / "dangling.yaml", "dangling symbolic link")
    assert_bad_input(capsys, tmp_path / "loop.yaml", "cannot be read")


def test_the_waypoint_count_is_limited_before_the_schema_walks_it(tmp_path, capsys):
    data = with_value(["path"], [[i, i % 2] for i in range(MAX_WAYPOINTS + 1)])
    data["expect"] = {"goal_reached": False}
    f = tmp_path / "long.yaml"
    f.write_text(json.dumps(data))  # JSON is YAML 1.2
    assert_bad_input(capsys, f, "path", "at most 10,000")


@pytest.mark.parametrize(
    "fidelity, period, duration, words",
    [
        ("kinematic", 0.0001, 200, "control steps"),
        ("mujoco", 1.0, 1e6, "physics steps"),
        ("mujoco-ideal", 0.5, 6000, "physics steps"),
        ("mujoco-field", 0.01, 25_000, "control steps on mujoco-field (period 0.02 s)"),
    ],
)
def test_real_work_is_capped_per_level_at_load(tmp_path, capsys, fidelity, period, duration, words):
    data = with_value(["controller", "period"], period)
    data["duration"] = duration
    data["fidelity"] = [fidelity]
    f = tmp_path / "w.yaml"
    f.write_text(yaml.safe_dump(data))
    assert_bad_input(capsys, f, "duration", words)


def test_the_cap_counts_every_seed_of_a_population(tmp_path, capsys):
    data = with_value(["duration"], 100)
    data.update(fidelity=["mujoco-field"], plant={"seeds": 64}, expect={"goal_reached": True})
    f = tmp_path / "seeds.yaml"
    f.write_text(yaml.safe_dump(data))
    assert_bad_input(capsys, f, "duration", "64 seeds x 100")  # 64 x 100 000 steps
    data["plant"]["seeds"] = 40  # 4 000 000: within the cap
    f.write_text(yaml.safe_dump(data))
    assert load_case(f).plant["seeds"] == 40


def test_the_cap_also_holds_for_a_level_given_on_the_command_line(tmp_path, capsys):
    data = with_value(["duration"], 6000)
    data["controller"]["period"] = 0.01
    f = tmp_path / "w.yaml"
    f.write_text(yaml.safe_dump(data))
    assert_bad_input(capsys, f, "physics steps", argv=("run", "--fidelity", "mujoco"))


# --- expectations ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "expect, field, words",
    [
        ({}, "expect", "no criterion"),
        ({"directions": ["any", "any"]}, "expect", "no criterion"),
        ({"goal_reached": False, "time_to_goal_max": 3}, "expect.time_to_goal_max", "never hold"),
        ({"goal_reached": True, "directions": ["forward", "reversed"]}, "expect.directions[1]", "never hold"),
        ({"goal_reached": True, "directions": ["not_reached", "any"]}, "expect.directions[0]", "never hold"),
        ({"time_to_goal_max": 3, "directions": ["forward", "reversed"]}, "expect.directions[1]", "never hold"),
        (
            {"goal_reached": True, "per_fidelity": {"kinematic": {"directions": ["forward", "reversed"]}}},
            "expect.per_fidelity.kinematic.directions[1]",
            "never hold",
        ),
    ],
)
def test_vacuous_and_impossible_expectations_are_refused(tmp_path, capsys, expect, field, words):
    data = with_value(["expect"], expect)
    f = tmp_path / "e.yaml"
    f.write_text(yaml.safe_dump(data))
    assert_bad_input(capsys, f, field, words)


# --- bounds that cannot fail ----------------------------------------------------------------
# BASE's path [0,0] -> [1,0] -> [1,1]; LONG starts on it, at 0.2 m/s for 30 s: 6 m of travel
# (the kinematic reach has a relative 1e-9 for rounding: 6.000000006 m).
LONG = with_value(["duration"], 30)


def bounded(expect, **changes):
    data = with_value(["expect"], expect, base=LONG)
    data.update(changes)
    return data


OFF = {"x": 0, "y": 0.5, "heading": 0}
BOTH = ["kinematic", "mujoco"]  # 0.5 m from the path, 1 m from the second segment's line x = 1


@pytest.mark.parametrize(
    "data, field, words",
    [
        # The lead's example: on the path, 0.2 m/s x 30 s, a bound of 1000 m.
        (bounded({"max_path_distance": 1000}), "expect.max_path_distance", ["can never fail", "6 m on kinematic"]),
        (bounded({"max_path_distance": 6.501}, initial_state=OFF), "expect.max_path_distance", ["6.5 m on kinematic"]),
        (bounded({"max_deviation": 7.001}, initial_state=OFF), "expect.max_deviation", ["7 m on kinematic", "line"]),
        (bounded({"goal_reached": True, "time_to_goal_max": 30}), "expect.time_to_goal_max", ["30 s on kinematic"]),
        (bounded({"waypoints": "all", "time_to_goal_max": 31}), "expect.time_to_goal_max", ["waypoints: all"]),
        # mujoco-field samples at 50 Hz: 30.01 s ends at 30 s.
        (
            bounded({"goal_reached": True, "time_to_goal_max": 30}, duration=30.01, fidelity=["mujoco-field"]),
            "expect.time_to_goal_max",
            ["30 s on mujoco-field"],
        ),
        # An override is judged on its own level.
        (
            bounded({"max_path_distance": 1, "per_fidelity": {"kinematic": {"max_path_distance": 6.01}}}, fidelity=BOTH),
            "expect.per_fidelity.kinematic.max_path_distance",
            ["6 m on kinematic"],
        ),
        # The base, where every level it is judged on cannot exceed it (mujoco has its own).
        (
            bounded({"max_path_distance": 6.01, "per_fidelity": {"mujoco": {"max_path_distance": 1}}}, fidelity=BOTH),
            "expect.max_path_distance",
            ["6 m on kinematic"],
        ),
        # On MuJoCo: 2 x the wheels' 0.7 m/s for 30 s = 42 m.
        (bounded({"max_path_distance": 42.01}, fidelity=["kinematic", "mujoco"]), "expect.max_path_distance", ["42 m on mujoco"]),
    ],
)
def test_a_bound_that_cannot_fail_is_refused_naming_the_field_and_the_reach(tmp_path, capsys, data, field, words):
    f = tmp_path / "b.yaml"
    f.write_text(yaml.safe_dump(data))
    assert_bad_input(capsys, f, field, "at or above the largest value the run can reach", *words)


@pytest.mark.parametrize(
    "data",
    [
        bounded({"max_path_distance": 5.99}),
        bounded({"max_path_distance": 6.49}, initial_state=OFF),
        bounded({"max_deviation": 6.99}, initial_state=OFF),
        bounded({"goal_reached": True, "time_to_goal_max": 29.99}),
        # Without the goal asserted elsewhere, a time bound at the duration asserts the goal: a claim.
        bounded({"time_to_goal_max": 30}),
        bounded({"directions": ["forward", "forward"], "time_to_goal_max": 30}),
        # Beyond kinematic's 6 m but within mujoco's 42 m: a claim on mujoco.
        bounded({"max_path_distance": 10}, fidelity=["kinematic", "mujoco"]),
        bounded({"max_path_distance": 41.9}, fidelity=["mujoco-field"]),
        # The base's 7 m is only judged on mujoco (kinematic clears it).
        bounded(
            {"max_path_distance": 7, "per_fidelity": {"kinematic": {"max_path_distance": None, "goal_reached": True}}},
            fidelity=["kinematic", "mujoco"],
        ),
        # mujoco-ideal with an unsaturated turn rate: its wheels have no bound.
        with_value(["controller", "omega_max"], None, base=bounded({"max_path_distance": 1e5}, fidelity=["mujoco-ideal"])),
    ],
)
def test_a_bound_just_below_the_reach_loads(tmp_path, data):
    f = tmp_path / "b.yaml"
    f.write_text(yaml.safe_dump(data))
    load_case(f)


def test_the_command_refuses_the_leads_vacuous_case_with_exit_2_and_no_traceback(tmp_path, refused_on_the_command):
    f = tmp_path / "vacuous.yaml"
    f.write_text(yaml.safe_dump(bounded({"max_path_distance": 1000})))
    refused_on_the_command(f, f"{f}: expect.max_path_distance: 1000 m can never fail")


@settings(max_examples=40, deadline=None)
@given(
    turn=st.floats(-179, 179),
    legs=st.tuples(st.floats(0.2, 2.0), st.floats(0.2, 2.0)),
    straight=st.booleans(),
    start=st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(-3.2, 3.2)),
    speed=st.floats(0.05, 1.0),
    duration=st.floats(0.5, 12.0),
    corner=st.sampled_from(["none", "rotate", "arc"]),
    above=st.floats(0.0, 1.0),
)
def test_no_kinematic_run_exceeds_the_reach_so_a_bound_at_or_above_it_never_fails(
    turn, legs, straight, start, speed, duration, corner, above
):
    """The reach is an upper bound: on random straight and corner cases the kinematic run's
    path distance, deviation and time to goal never exceed it, and bounds at or above it hold
    (the time bound whenever the goal, which the case asserts, is reached)."""
    import math

    from harness.cases.loader import Expectation, bound_ceiling
    from harness.core.metrics import judge
    from harness.sim.runner import run_case

    a = math.radians(turn)
    path = [[-legs[0], 0.0], [0.0, 0.0]] + ([] if straight else [[legs[1] * math.cos(a), legs[1] * math.sin(a)]])
    data = with_value(["expect"], {"goal_reached": True}, base=BASE)
    data.update(path=path, duration=duration, initial_state={"x": start[0], "y": start[1], "heading": start[2]})
    data["controller"].update(speed=speed, corner=corner)
    case = parse_case(data, "random.yaml")
    result = run_case(case, "kinematic")
    m = result.metrics
    ceil = {name: bound_ceiling(case, "kinematic", name) for name in ("max_path_distance", "max_deviation", "time_to_goal_max")}
    assert m.max_path_distance <= ceil["max_path_distance"][0]
    assert max(s.max_deviation or 0.0 for s in m.segments) <= ceil["max_deviation"][0]
    assert m.time_to_goal is None or m.time_to_goal <= ceil["time_to_goal_max"][0]
    bounds = {name: c[0] * (1.0 + above) for name, c in ceil.items()}
    criteria = {c.name: c for c in judge(Expectation(**bounds), m, speed)}
    assert criteria["max_path_distance"].passed and criteria["max_deviation"].passed, criteria
    # The time bound fails only with the goal, which the case asserts (so it adds nothing).
    assert criteria["time_to_goal"].passed == m.goal_reached, criteria


# --- the suite: one rule ---------------------------------------------------------------------


def test_suite_names_each_bad_file_and_exits_2(tmp_path, capsys):
    good = yaml.safe_dump(BASE)
    (tmp_path / "a.yaml").write_text(good)
    (tmp_path / "b.yaml").write_text(good)  # the same name twice
    (tmp_path / "c.yaml").symlink_to(tmp_path / "gone.yaml")
    diverging = with_value(["controller", "omega_max"], None)
    diverging.update(name="spin", path=[[0, 0], [1000, 0]], initial_state={"x": 0, "y": 999, "heading": 1.5707963267948966})
    diverging["controller"].update(k1=1000, k2=1000)
    diverging["expect"] = {"goal_reached": False}
    (tmp_path / "d.yaml").write_text(yaml.safe_dump(diverging))
    code, captured = run_cli(capsys, "suite", str(tmp_path))
    assert code == 2
    errors = [line for line in captured.err.splitlines() if line.startswith("error:")]
    assert len(errors) == 3, captured.err
    assert any("b.yaml: name" in e and "a.yaml" in e for e in errors)
    assert any("c.yaml" in e and "dangling" in e for e in errors)
    assert any("d.yaml" in e and "diverged" in e for e in errors)
    assert "1 passed, 0 failed, 3 bad input" in captured.out


def test_an_error_line_stays_one_line_whatever_the_path(tmp_path, capsys):
    odd = tmp_path / "a\nb\x1b[2J.yaml"
    odd.write_text("name: [oops\n")
    code, captured = run_cli(capsys, "run", str(odd))
    assert code == 2 and len(captured.err.strip().splitlines()) == 1 and "\x1b" not in captured.err


def test_the_reader_is_usable_for_other_yaml_files(tmp_path):
    f = tmp_path / "campaign.yaml"
    f.write_text("cases: [a, b]\nrepeat: 010\n")
    assert read_yaml(f, what="campaign file") == {"cases": ["a", "b"], "repeat": 10}
    f.write_text("[" * 10 + "]" * 10)
    with pytest.raises(CaseError, match="deeper than 4"):
        read_yaml(f, Limits(max_depth=4))
