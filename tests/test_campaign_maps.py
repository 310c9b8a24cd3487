"""The campaign map: which panels it draws (one per level, seeds pooled), and where condition (32)'s
boundary lies (the turn angle or start heading where the prediction changes, not between cells)."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest
import yaml

from harness.campaign.maps import condition_boundary, map_figure, plan_map, scenario_margins, settled_margin_deg
from harness.campaign.spec import load_campaign
from harness.core.metrics import predict_direction
from harness.paths import data_path

BASE = str(data_path("test_cases") / "turn_085_left.yaml")
LEVELS = ["kinematic", "mujoco", "mujoco-field"]


def campaign_file(folder: Path, axes: dict, *, path: dict | None = None, base=BASE, fidelity=("kinematic",)) -> Path:
    spec = {"name": "m", "base": base, "axes": axes, "fidelity": list(fidelity)}
    if path is not None:
        spec["path"] = path
    file = folder / "m.yaml"
    file.write_text(yaml.safe_dump(spec, sort_keys=False))
    return file


def corner_campaign(folder: Path, turns: dict, **more_axes):
    axes = {"path.corner.turn_deg": turns, "controller.speed": {"values": [0.2, 0.5]}, **more_axes}
    path = {"corner": {"turn_deg": 0, "leg_in": 1.5, "leg_out": 1.5}}
    return load_campaign(campaign_file(folder, axes, path=path, fidelity=LEVELS))


def fake_rows(campaign, levels, flip=None):
    """Rows as the engine writes them (the fields the map reads): goal below 90 deg, reversed above;
    `flip` = (index, level) gets `missed@1` instead."""
    rows = []
    for index, params in enumerate(campaign.points()):
        for level in levels:
            outcome = "goal" if params["path.corner.turn_deg"] < 90 else "reversed@1"
            if (index, level) == flip:
                outcome = "missed@1"
            seed = params.get("plant.seed", 7) if level == "mujoco-field" else None
            rows.append({"index": index, "params": params, "fidelity": level, "outcome": outcome, "seed": seed})
    return rows


def hatched(ax) -> int:
    return sum(1 for p in ax.patches if p.get_hatch())


def test_a_seeded_level_has_one_panel_and_the_seedless_levels_are_not_repeated(tmp_path):
    import matplotlib.pyplot as plt

    seeds = {"plant.seed": {"values": [0, 1, 2]}, "controller.switch_radius": {"values": [0.05, 0.5]}}
    campaign = corner_campaign(tmp_path, {"linspace": [0, 180, 7]}, **seeds)
    plan = plan_map(campaign, LEVELS)
    # a row per switch radius, not per (seed, radius): 2 x (3 levels + disagreements)
    assert plan.shape == (2, 4) and plan.pooled_axis == "plant.seed"
    assert plan.facet_axes == ("controller.switch_radius",) and plan.reference == "kinematic"
    assert [p.column for p in plan.panels[:4]] == [*LEVELS, "disagreement"]

    points = campaign.points()
    # mujoco-field, seed 2, 60 deg, 0.5 m/s, r = 0.05: the one run whose outcome differs
    flip = next(
        i
        for i, p in enumerate(points)
        if p == {**p, "path.corner.turn_deg": 60.0, "plant.seed": 2, "controller.speed": 0.5, "controller.switch_radius": 0.05}
    )
    fig = map_figure(campaign, fake_rows(campaign, LEVELS, (flip, "mujoco-field")), LEVELS)
    try:
        panels = [ax for ax in fig.axes if ax.get_visible()]
        assert len(panels) == 8
        top = panels[:4]
        assert top[0].get_title().startswith("kinematic") and "seed" not in top[0].get_title()
        assert "seeds 0, 1 and 2" in top[2].get_title()
        assert "seeds disagree on 1 of 14 scenarios" in top[2].get_title()
        # the split cell is hatched on mujoco-field's panel and (some seeds only) on the disagreements'
        assert [hatched(ax) for ax in top] == [0, 0, 1, 1]
        assert [hatched(ax) for ax in panels[4:]] == [0, 0, 0, 0]
        assert "seeds disagree on 0 of 14" in panels[6].get_title()
    finally:
        plt.close(fig)


def test_without_a_seed_axis_every_level_is_one_panel_and_one_level_wraps(tmp_path):
    campaign = corner_campaign(
        tmp_path,
        {"linspace": [0, 180, 7]},
        **{
            "controller.corner": {"values": ["none", "rotate", "arc"]},
            "controller.switch_radius": {"values": [0.05, 0.5]},
            "duration": {"values": [40]},
        },
    )
    plan = plan_map(campaign, LEVELS)
    assert plan.shape == (6, 4) and plan.pooled_axis is None
    assert plan.constants == (("duration", 40),)  # an axis of one value titles the figure
    single = plan_map(campaign, ["kinematic"])
    assert single.shape == (3, 2) and len(single.panels) == 6 and single.reference is None
    assert [p.facet for p in single.panels[:2]] == [("none", 0.05), ("none", 0.5)]


@pytest.mark.parametrize("turns", [{"linspace": [3, 178, 36]}, {"linspace": [0, 180, 73]}])
def test_the_boundary_lies_on_90_deg_between_or_on_cells(tmp_path, turns):
    """88 and 93 deg are neighbours in the first grid (their midpoint 90.5); 90 deg is a cell of
    the second (the old map drew its line at 88.75): the line is at 90 deg in both."""
    campaign = corner_campaign(tmp_path, turns)
    points = campaign.points()
    margins = scenario_margins(campaign, dict(enumerate(points)))
    xs = np.array(sorted({p["path.corner.turn_deg"] for p in points}))
    ys = np.array([0.2, 0.5])
    grid = np.array([[margins[i] for i, p in enumerate(points) if p["controller.speed"] == y] for y in ys])
    lines = condition_boundary(xs, ys, grid)
    assert len(lines) == 1
    line = lines[0]
    assert np.abs(line[:, 0] - 90.0).max() < 1e-9
    assert line[:, 1].min() < 0.2 and line[:, 1].max() > 0.5  # across the whole panel


def test_the_boundary_of_the_start_heading_is_at_plus_and_minus_90_deg(tmp_path):
    base = {
        "name": "line",
        "description": "a straight line along +x",
        "path": [[0.0, 0.0], [10.0, 0.0]],
        "initial_state": {"x": 0.0, "y": 0.0, "heading": 0.0},
        "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
        "duration": 10,
        "fidelity": ["kinematic"],
        "expect": {},
    }
    axes = {"initial_state.heading": {"linspace": [-3.0, 3.0, 25]}, "initial_state.y": {"values": [-1.0, 0.0, 1.0]}}
    campaign = load_campaign(campaign_file(tmp_path, axes, base=base))
    points = campaign.points()
    margins = scenario_margins(campaign, dict(enumerate(points)))
    assert all(math.isfinite(m) for m in margins.values())
    xs = np.linspace(-3.0, 3.0, 25)
    ys = np.array([-1.0, 0.0, 1.0])
    grid = np.array([[margins[i] for i, p in enumerate(points) if p["initial_state.y"] == y] for y in ys])
    lines = sorted(condition_boundary(xs, ys, grid), key=lambda line: line[0, 0])
    assert len(lines) == 2
    assert np.abs(lines[0][:, 0] + math.pi / 2).max() < 1e-9
    assert np.abs(lines[1][:, 0] - math.pi / 2).max() < 1e-9


def test_the_settled_margin_has_the_sign_of_predict_direction(tmp_path):
    """Positive exactly where metrics.predict_direction says forward on every segment, for a robot
    started at its heading and settled on each incoming leg."""
    axes = {"path.zigzag.turn_deg": {"values": [0]}, "controller.speed": {"values": [0.2]}}
    campaign = load_campaign(campaign_file(tmp_path, axes, path={"zigzag": {"n": 4, "leg": 1.0, "turn_deg": 0}}))
    rng = random.Random(5)
    signs = set()
    for k in range(300):
        params = {
            "path.zigzag.turn_deg": rng.uniform(-179, 179),
            "initial_state.heading": rng.uniform(-3.1, 3.1),
            "controller.speed": 0.2,
        }
        case = campaign.scenario(k, params).case
        heading, forward = case.initial_state.heading, True
        for seg in case.segments:
            forward = forward and predict_direction(heading, seg) == "forward"
            heading = seg.heading
        margin = settled_margin_deg(case)
        assert (margin > 0) == forward, (params, margin)
        signs.add(forward)
    assert signs == {True, False}
