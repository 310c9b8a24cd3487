"""docs/findings.md, "Other path followers side by side": its kinematic rows, as the comparison's
script (`docs/compare_controllers.py`) makes them from the library's runs now, and the campaign
it reads. A few seconds (170 kinematic runs); the mujoco-field rows are the script's to rerun."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from harness.campaign.spec import load_campaign

ROOT = Path(__file__).resolve().parent.parent
FINDINGS = (ROOT / "docs" / "findings.md").read_text(encoding="utf-8")


def script():
    spec = importlib.util.spec_from_file_location("compare_controllers", ROOT / "docs" / "compare_controllers.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("compare_controllers", module)
    spec.loader.exec_module(module)
    return module


def test_the_findings_kinematic_rows_are_the_runs():
    compare = script()
    assert len(compare.library()) == 34
    rows = compare.run_all(1, "left", levels=("kinematic",))
    table = compare.summary_table(rows).splitlines()
    kinematic = [line for line in table if line.startswith("| `kinematic`")]
    assert len(kinematic) == len(compare.CONTROLLERS)
    for line in kinematic:
        assert line in FINDINGS, line
    # the runs tell the controllers apart: TFL reverses, RPP reaches every goal and cuts
    by = {label: [r for r in rows if r["controller"] == label] for label, _, _ in compare.CONTROLLERS}
    assert sum(r["reversed"] for r in by["TFL"]) > 0 and all(r["goal"] for r in by["RPP"])
    assert sum(r["missed"] > 0 for r in by["RPP"]) > sum(r["missed"] > 0 for r in by["TFL"])


def test_the_comparison_campaign_has_a_controller_axis():
    campaign = load_campaign(ROOT / "campaigns" / "compare_corner_map.yaml")
    assert "controller" in campaign.axis_names and "controller.corner" in campaign.axis_names
