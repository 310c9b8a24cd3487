"""The scenario space: base case + path family + dotted parameters -> a case validated by the loader."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.cases.loader import SHIPPED_CASES, load_case
from harness.cases.space import family_waypoints, make_scenario, read_base

BASE = SHIPPED_CASES / "turn_085_left.yaml"


def test_no_parameters_gives_the_base_case():
    scenario = make_scenario(BASE, {})
    assert scenario.ok
    assert scenario.case.path == load_case(BASE).path
    assert scenario.case.controller == load_case(BASE).controller


def test_relative_base_is_read_from_base_dir():
    scenario = make_scenario("turn_085_left.yaml", {"controller.speed": 0.3}, base_dir=SHIPPED_CASES)
    assert scenario.ok and scenario.case.controller.speed == 0.3


def test_dotted_names_set_nested_values_and_list_elements():
    scenario = make_scenario(
        BASE, {"controller.k1": np.float64(3.0), "initial_state.heading": 0.25, "plant.seed": np.int64(4), "path.2.1": 2.0}
    )
    assert scenario.ok, scenario.error
    case = scenario.case
    assert case.controller.k1 == 3.0 and type(scenario.data["controller"]["k1"]) is float
    assert case.initial_state.heading == 0.25
    assert case.plant == {"seed": 4}
    assert case.path[2] == (1.630734, 2.0)


def test_base_mapping_is_not_changed():
    base = read_base(BASE)
    before = repr(base)
    make_scenario(base, {"controller.speed": 0.5, "path.corner.turn_deg": 30, "path.corner.leg_in": 1, "path.corner.leg_out": 1})
    assert repr(base) == before


def test_corner_family_turns_left_for_positive_angles():
    scenario = make_scenario(BASE, {"path.corner.turn_deg": 120.0}, path={"corner": {"turn_deg": 0, "leg_in": 1.5, "leg_out": 2}})
    assert scenario.ok, scenario.error
    (x0, y0), (x1, y1), (x2, y2) = scenario.case.path
    assert (x0, y0, x1, y1) == (0.0, 0.0, 1.5, 0.0)
    assert math.isclose(math.degrees(math.atan2(y2 - y1, x2 - x1)), 120.0)
    assert math.isclose(math.hypot(x2 - x1, y2 - y1), 2.0)
    assert scenario.case.segments[1].heading > 0  # left


def test_corner_family_selected_by_its_axes_alone():
    scenario = make_scenario(BASE, {"path.corner.turn_deg": -45, "path.corner.leg_in": 1, "path.corner.leg_out": 1})
    assert scenario.ok
    assert scenario.case.path[2][1] < 0  # right


def test_zigzag_turns_left_first_then_alternates():
    points = family_waypoints("zigzag", {"n": 4, "leg": 1.0, "turn_deg": 60})
    assert len(points) == 5
    headings = [math.degrees(math.atan2(b[1] - a[1], b[0] - a[0])) for a, b in zip(points, points[1:])]
    assert np.allclose(headings, [0, 60, 0, 60])


def test_zigzag_segment_count_follows_n_and_expect_can_be_replaced():
    # The base's expect has two directions; a zigzag of 5 legs needs five, so a campaign replaces it.
    bad = make_scenario(BASE, {}, path={"zigzag": {"n": 5, "leg": 0.5, "turn_deg": 30}})
    assert not bad.ok and "expect.directions" in bad.error
    good = make_scenario(BASE, {}, path={"zigzag": {"n": 5, "leg": 0.5, "turn_deg": 30}}, expect={})
    assert good.ok and len(good.case.segments) == 5


@pytest.mark.parametrize(
    "params, path, fragment",
    [
        ({"controller.speed": -0.1}, None, "controller.speed: must be >= 0.001"),
        ({"controller.spede": 0.1}, None, "unknown key (did you mean 'speed'?)"),
        ({"controller.speed.x": 0.1}, None, "controller.speed is a float, not a mapping"),
        ({"path.7.0": 1.0}, None, "path.7: no such element"),
        ({"duration": float("nan")}, None, "duration: must be a finite number"),
        ({"path.corner.turn_deg": 30}, None, "path.corner.leg_in: is required but missing"),
        ({}, {"corner": {"turn_deg": 30, "leg_in": 0, "leg_out": 1}}, "path.corner.leg_in: must be > 0"),
        ({}, {"corner": {"turn_deg": 30, "leg_in": 1, "leg_out": 1, "x": 1}}, "path.corner.x: unknown key"),
        ({}, {"spiral": {}}, "unknown path family 'spiral'"),
        ({"path.zigzag.n": 2.5}, {"zigzag": {"n": 2, "leg": 1, "turn_deg": 30}}, "path.zigzag.n: must be a whole number"),
        ({"path.zigzag.n": 2}, {"corner": {"turn_deg": 30, "leg_in": 1, "leg_out": 1}}, "the path family is corner"),
        ({}, None, None),
    ],
)
def test_bad_scenario_is_an_error_value_naming_the_field(params, path, fragment):
    scenario = make_scenario(BASE, params, path=path, expect={}, source="camp.yaml[3]")
    if fragment is None:
        assert scenario.ok
        return
    assert not scenario.ok and scenario.case is None
    assert scenario.error.startswith("camp.yaml[3]: ")
    assert fragment in scenario.error
    assert "\n" not in scenario.error


def test_unreadable_base_is_an_error_value():
    scenario = make_scenario("no_such_case.yaml", {}, base_dir=SHIPPED_CASES)
    assert not scenario.ok and "no such file" in scenario.error


def test_inline_base_and_string_values_pass_to_the_loader():
    base = read_base(BASE)
    # A key the schema does not know (yet) is refused by the loader, not silently dropped.
    scenario = make_scenario(base, {"controller.no_such_strategy_key": "x"})
    assert not scenario.ok and "controller.no_such_strategy_key: unknown key" in scenario.error
    named = make_scenario(base, {}, name="corner_17", fidelity=["mujoco"], expect={})
    assert named.ok and named.case.name == "corner_17" and named.case.fidelity == ("mujoco",)
