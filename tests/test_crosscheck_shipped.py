"""The FMI Cross-Check files shipped for FMI tool users stay what the harness exports today."""

from pathlib import Path

import pytest

from harness.cases.loader import load_case
from harness.fmu_tools.ssp import export_cross_check

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "fmu" / "cross-check" / "paper_fig8_kobuki_acute"


@pytest.mark.parametrize(
    "name", ["TFLController_in.csv", "TFLController_ref.csv", "TFLController_ref.opt", "TFLController_parameters.csv"]
)
def test_shipped_cross_check_files_match_a_fresh_export(tmp_path, name):
    export_cross_check(load_case(ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml"), tmp_path)
    assert (tmp_path / name).read_text() == (SHIPPED / name).read_text(), (
        f"{SHIPPED / name} is stale: regenerate with `tfl-harness fmu crosscheck "
        f"test_cases/paper_fig8_kobuki_acute.yaml --out fmu/cross-check/paper_fig8_kobuki_acute`"
    )
