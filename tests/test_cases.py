"""Loading the case library, and every kind of bad input: one clear line naming file and field."""

import json
import math
from pathlib import Path

import jsonschema
import pytest
import yaml

from harness.cases.loader import case_files, load_case, load_schema
from harness.cli.main import main
from harness.errors import CaseError

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "test_cases"
BASE = {
    "name": "probe",
    "description": "a probe",
    "path": [[0, 0], [1, 0], [1, 1]],
    "initial_state": {"x": 0, "y": 0, "heading": 0},
    "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
    "duration": 5,
    "fidelity": ["kinematic"],
    "expect": {"goal_reached": False, "directions": ["forward", "not_reached"]},
}


def write(tmp_path, data=None, text=None, name="probe.yaml"):
    f = tmp_path / name
    f.write_text(text if text is not None else yaml.safe_dump(data))
    return f


def variant(**changes):
    data = json.loads(json.dumps(BASE))
    for dotted, value in changes.items():
        node = data
        *parents, last = dotted.split("__")
        for p in parents:
            node = node[p]
        if value is ...:
            del node[last]
        else:
            node[last] = value
    return data


def test_every_shipped_case_loads_and_validates_against_the_published_schema():
    schema = load_schema()
    jsonschema.Draft7Validator.check_schema(schema)
    files = case_files(SHIPPED)
    assert len(files) >= 15
    for f in files:
        case = load_case(f)
        assert case.name == f.stem
        jsonschema.validate(yaml.safe_load(f.read_text()), schema)
        assert f.read_text().startswith("# yaml-language-server: $schema=../harness/cases/schema/case.schema.json")


def test_library_has_the_required_scenarios():
    names = {f.stem for f in case_files(SHIPPED)}
    for must in (
        "paper_fig56_simulation_obtuse",
        "paper_fig7_kobuki_obtuse",
        "paper_fig8_kobuki_acute",
        "straight_lateral_offset",
        "zigzag_60deg",
        "closed_pentagon",
        "long_path_60_waypoints",
    ):
        assert must in names
    for deg in (30, 60, 85, 89, 91, 95, 120, 150, 179):
        assert {f"turn_{deg:03d}_left", f"turn_{deg:03d}_right"} <= names
    assert any(n.startswith("turn_090") for n in names)
    long_case = load_case(SHIPPED / "long_path_60_waypoints.yaml")
    assert len(long_case.path) >= 50


def test_defaults_and_null_omega_max(tmp_path):
    case = load_case(write(tmp_path, BASE))
    assert case.controller.period == 0.01 and case.controller.omega_max == pytest.approx(math.pi)
    case = load_case(write(tmp_path, variant(controller__omega_max=None)))
    assert case.controller.omega_max is None


BAD = {
    "unknown top-level key": (variant(durration=5), "durration", "did you mean 'duration'"),
    "misspelled controller key": (variant(controller__k_1=2), "controller.k_1", "unknown key"),
    "missing key": (variant(duration=...), "duration", "required"),
    "wrong type": (variant(controller__speed="fast"), "controller.speed", "number"),
    "wrong type in path": (variant(path=[[0, 0], [1, "a"]]), "path[1][1]", "number"),
    "bool as number": (variant(duration=True), "duration", "number"),
    "one waypoint": (variant(path=[[0, 0]]), "path", "at least 2"),
    "three coordinates": (variant(path=[[0, 0, 0], [1, 0]]), "path[0]", "at most 2"),
    "duplicate waypoints": (variant(path=[[0, 0], [1, 0], [1, 0]]), "path[2]", "consecutive"),
    "zero speed": (variant(controller__speed=0), "controller.speed", ">= 0.001"),
    "negative speed": (variant(controller__speed=-0.2), "controller.speed", ">= 0.001"),
    "zero radius": (variant(controller__switch_radius=0), "controller.switch_radius", "> 0"),
    "negative period": (variant(controller__period=-0.01), "controller.period", ">= 0.0001"),
    "zero duration": (variant(duration=0), "duration", "> 0"),
    "negative duration": (variant(duration=-3), "duration", "> 0"),
    "zero gain": (variant(controller__k1=0), "controller.k1", "> 0"),
    "negative gain": (variant(controller__k2=-1), "controller.k2", "> 0"),
    "zero omega_max": (variant(controller__omega_max=0), "controller.omega_max", "> 0"),
    "unknown direction": (variant(expect__directions=["forward", "backwards"]), "expect.directions[1]", "one of"),
    "wrong number of directions": (variant(expect__directions=["forward"]), "expect.directions", "one entry per segment"),
    "unknown fidelity": (variant(fidelity=["kinematik"]), "fidelity[0]", "one of"),
    "unknown plant key": (variant(plant={"latencyy": 0.1}), "plant.latencyy", "did you mean 'latency'"),
    "not a mapping": (["a", "list"], None, "mapping"),
    "endless duration": (variant(duration=1e9), "duration", "at most 1,000,000"),
    "seed and seeds": (variant(fidelity=["mujoco-field"], plant={"seed": 1, "seeds": 8}), "plant.seeds", "not both"),
    "seeds off the field": (variant(plant={"seeds": 8}), "plant.seeds", "only mujoco-field"),
    "zero seeds": (variant(fidelity=["mujoco-field"], plant={"seeds": 0}), "plant.seeds", ">= 1"),
    "fraction without seeds": (variant(expect__seed_fraction=0.5), "expect.seed_fraction", "plant.seeds"),
    "too many waypoints": (variant(expect__waypoints=3), "expect.waypoints", "2 waypoints"),
    "waypoints word": (variant(expect__waypoints="most"), "expect.waypoints", "all, or their number"),
    "unknown alternative": (
        variant(expect__directions=["forward", ["forward", "backwards"]]),
        "expect.directions[1][1]",
        "one of",
    ),
    "negative path distance": (variant(expect__max_path_distance=-1), "expect.max_path_distance", "> 0"),
}
NON_FINITE = {
    "nan speed": ("speed: 0.2", "speed: .nan", "controller.speed"),
    "inf gain": ("k1: 2", "k1: .inf", "controller.k1"),
    "nan waypoint": ("- [1, 0]", "- [1, .nan]", "path[1][1]"),
    "-inf heading": ("heading: 0", "heading: -.inf", "initial_state.heading"),
}


def base_text():
    return yaml.safe_dump(BASE, default_flow_style=False, sort_keys=False).replace("- - 1\n  - 0\n", "- [1, 0]\n")


@pytest.mark.parametrize("label", sorted(BAD))
def test_bad_case_raises_case_error_naming_file_and_field(tmp_path, label):
    data, field, words = BAD[label]
    f = write(tmp_path, data)
    with pytest.raises(CaseError) as info:
        load_case(f)
    assert info.value.source == str(f)
    assert info.value.field == field
    assert words in str(info.value)


@pytest.mark.parametrize("label", sorted(NON_FINITE))
def test_non_finite_numbers_are_refused(tmp_path, label):
    old, new, field = NON_FINITE[label]
    text = base_text()
    assert old in text
    f = write(tmp_path, text=text.replace(old, new, 1))
    with pytest.raises(CaseError) as info:
        load_case(f)
    assert info.value.field == field and "finite" in str(info.value)


@pytest.mark.parametrize(
    "text, words",
    [
        ("name: [unclosed\n", "malformed YAML"),
        ("name: a\nname: b\n", "appears twice"),
        ("key: value\n  bad indent: 1\n", "malformed YAML"),
        ("", "mapping"),
    ],
)
def test_malformed_yaml(tmp_path, text, words):
    f = write(tmp_path, text=text)
    with pytest.raises(CaseError, match=words):
        load_case(f)


def test_missing_file(tmp_path):
    with pytest.raises(CaseError, match="no such file"):
        load_case(tmp_path / "nope.yaml")


def cli_bad_inputs():
    for label, (data, field, _) in sorted(BAD.items()):
        yield pytest.param(yaml.safe_dump(data), field, id=label)
    for label, (old, new, field) in sorted(NON_FINITE.items()):
        yield pytest.param(base_text().replace(old, new, 1), field, id=label)
    yield pytest.param("name: [unclosed\n", "malformed YAML", id="malformed")


@pytest.mark.parametrize("text, field", list(cli_bad_inputs()))
def test_cli_bad_input_exits_2_with_one_line(tmp_path, capsys, text, field):
    f = write(tmp_path, text=text)
    assert main(["run", str(f)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert str(f) in lines[0]
    if field:
        assert field in lines[0]
    assert "Traceback" not in captured.err + captured.out


def test_cli_missing_file_exits_2(tmp_path, capsys):
    assert main(["run", str(tmp_path / "missing.yaml")]) == 2
    err = capsys.readouterr().err
    assert "missing.yaml" in err and "no such file" in err and len(err.strip().splitlines()) == 1


def test_bad_file_does_not_change_the_file(tmp_path):
    text = "name: x\ncontroller: {k1: -1}\n"
    f = write(tmp_path, text=text)
    main(["run", str(f)])
    assert f.read_text() == text
