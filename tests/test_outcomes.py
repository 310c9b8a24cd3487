"""Every shipped case, campaign and falsification gives the outcomes it gave before the
package's layers were redrawn (tests/outcomes.py; the snapshot tests/data/outcomes_before.json.gz),
but mujoco-field's, whose model was recalibrated since (outcomes.RECALIBRATED).

By default the kinematic level of every case, the corner map and two falsifications (about
15 s); `TFL_OUTCOMES_FULL=1` every level, campaign and falsification (about 4 min on 2 cores).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import outcomes  # noqa: E402

BEFORE = HERE / "data" / "outcomes_before.json.gz"


def test_the_outcomes_are_those_before_the_redesign():
    if os.environ.get("TFL_OUTCOMES_FULL"):
        part = {"quick": False}
    else:
        part = {"quick": True, "campaigns": ("corner_map",), "falsifications": ("corner_heads_forward", "corner_missed_below_90")}
    expected = outcomes.select(outcomes.load(BEFORE), **part)
    assert len(expected["cases"]) >= 40 and all(expected.values())
    now = outcomes.select(outcomes.snapshot(**part), **part)
    # files shipped since the snapshot (the robot's campaign and searches) are additions, not changes
    kept = {section: {k: v for k, v in rows.items() if k in expected.get(section, {})} for section, rows in now.items()}
    assert outcomes.differences(expected, kept) == []


def test_the_comparison_sees_a_changed_outcome_and_a_moved_number():
    old = {"cases": {"a[kinematic,python]": {"passed": True, "max_deviation": 0.01, "directions": ["forward"]}}}
    assert outcomes.differences(old, old) == []
    flipped = {"cases": {"a[kinematic,python]": {"passed": False, "max_deviation": 0.01, "directions": ["forward"]}}}
    assert outcomes.differences(old, flipped) == [".cases.a[kinematic,python].passed: True, now False"]
    moved = {"cases": {"a[kinematic,python]": {"passed": True, "max_deviation": 0.0100001, "directions": ["forward"]}}}
    assert len(outcomes.differences(old, moved)) == 1
    missing = {"cases": {}}
    assert outcomes.differences(old, missing) == [".cases.a[kinematic,python]: only in the old snapshot"]
