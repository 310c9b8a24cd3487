"""The `manifest.json` of every report and campaign folder: each output's and each input's
SHA-256, the versions, the time; an edited input shows as a changed hash."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import yaml

from harness.backends import fmu_files
from harness.cases.loader import load_case
from harness.cli.main import main
from harness.fmu.build import fmu_path
from harness.paths import data_path
from harness.provenance import MANIFEST, PACKAGES, digest, inputs, mjcf_model, versions, write_manifest

CASES = data_path("test_cases")
FALSIFICATION = data_path("falsification")


def sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def manifest(folder: Path) -> dict:
    return json.loads((Path(folder) / MANIFEST).read_text(encoding="ascii"))


def input_of(data: dict, role: str) -> dict:
    found = [e for e in data["inputs"] if e["role"] == role]
    assert len(found) == 1, (role, data["inputs"])
    return found[0]


def check_common(data: dict, folder: Path) -> None:
    """What every manifest holds: versions, the time, and its files' hashes as they are."""
    assert set(versions()) == {"tfl-harness", "python", *PACKAGES} == set(data["versions"])
    assert data["versions"]["numpy"] and data["versions"]["mujoco"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", data["written_at"])
    assert data["files"] and MANIFEST not in data["files"]
    for name, value in data["files"].items():
        assert sha(folder / name) == value, name
    for entry in data["inputs"]:
        assert sha(entry["path"]) == entry["sha256"], entry


def test_inputs_are_hashed_once_and_a_missing_file_is_left_out(tmp_path):
    a = tmp_path / "a.yaml"
    a.write_text("x: 1\n")
    entries = inputs([("case", a), ("base case", tmp_path / "." / "a.yaml"), ("case", "<memory>"), ("fmu", None)])
    assert entries == [{"role": "case", "path": str(a), "sha256": digest(a)}]
    write_manifest(tmp_path, ["a.yaml", "absent.csv"], entries)
    data = manifest(tmp_path)
    assert data["files"] == {"a.yaml": sha(a)}
    # a shared folder keeps the older manifest's files that are still there, unchanged
    b = tmp_path / "b.png"
    b.write_bytes(b"png")
    write_manifest(tmp_path, ["b.png"], [], keep=True)
    assert manifest(tmp_path)["files"] == {"a.yaml": sha(a), "b.png": sha(b)}
    assert manifest(tmp_path)["inputs"] == entries
    a.write_text("x: 2\n")  # changed since: no longer the manifest's
    write_manifest(tmp_path, ["b.png"], [], keep=True)
    assert manifest(tmp_path)["files"] == {"b.png": sha(b)}


def test_the_fmus_a_run_loads_are_the_ones_named():
    case = load_case(CASES / "turn_085_left.yaml")
    assert fmu_files(case, "python") == ()
    assert fmu_files(case, "pure_pursuit") == ()
    assert fmu_files(case, "fmu2") == (fmu_path(2, "TFLController"),)
    assert fmu_files(case, "rpp-fmu3", plant="fmu") == (fmu_path(3, "RegulatedPurePursuit"), fmu_path(2, "Kobuki"))


def test_a_run_report_hashes_its_case_and_an_edit_changes_the_hash(tmp_path, capsys):
    case = tmp_path / "turn.yaml"
    case.write_text((CASES / "turn_085_left.yaml").read_text())
    report = tmp_path / "report"
    main(["run", str(case), "--fidelity", "kinematic", "--report", str(report)])
    data = manifest(report)
    check_common(data, report)
    assert "index.html" in data["files"]
    assert input_of(data, "case")["sha256"] == sha(case)
    assert not [e for e in data["inputs"] if e["role"] in ("mjcf", "fmu")]  # kinematic: no MuJoCo model, no FMU
    before = input_of(data, "case")["sha256"]

    case.write_text(case.read_text() + "# edited\n")
    main(["run", str(case), "--fidelity", "mujoco-ideal", "--report", str(report)])  # the older report is replaced
    data = manifest(report)
    check_common(data, report)
    assert input_of(data, "case")["sha256"] == sha(case) != before
    assert input_of(data, "mjcf")["sha256"] == sha(mjcf_model())
    capsys.readouterr()


def test_a_sweep_folder_and_its_report_hold_manifests_and_a_resume_rewrites_it(tmp_path, capsys):
    spec = {
        "name": "small",
        "description": "two corners",
        "base": str(CASES / "turn_085_left.yaml"),
        "path": {"corner": {"turn_deg": 0, "leg_in": 1.0, "leg_out": 1.0}},
        "axes": {"path.corner.turn_deg": {"values": [30.0, 60.0]}},
    }
    campaign = tmp_path / "small.yaml"
    campaign.write_text(yaml.safe_dump(spec, sort_keys=False))
    out, report = tmp_path / "out", tmp_path / "report"
    assert main(["sweep", str(campaign), "--fidelity", "kinematic", "--out", str(out), "--report", str(report)]) == 0
    data = manifest(out)
    check_common(data, out)
    assert {"campaign.json", "rows.jsonl", "table.csv", "summary.json", "summary.txt"} <= set(data["files"])
    assert input_of(data, "campaign")["sha256"] == sha(campaign)
    assert input_of(data, "base case")["sha256"] == sha(CASES / "turn_085_left.yaml")
    check_common(manifest(report), report)
    assert input_of(manifest(report), "campaign")["sha256"] == sha(campaign)
    before = input_of(data, "campaign")["sha256"]

    spec["description"] = "two corners, edited"  # not a field that changes a row: the sweep resumes
    campaign.write_text(yaml.safe_dump(spec, sort_keys=False))
    assert main(["sweep", str(campaign), "--fidelity", "kinematic", "--out", str(out)]) == 0
    data = manifest(out)
    check_common(data, out)
    assert input_of(data, "campaign")["sha256"] == sha(campaign) != before
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary file left
    capsys.readouterr()


def test_a_falsification_folder_holds_a_manifest_that_keeps_other_searches_files(tmp_path, capsys):
    base = tmp_path / "base.yaml"
    base.write_text((CASES / "turn_060_left.yaml").read_text())
    spec = yaml.safe_load((FALSIFICATION / "corner_holds_below_60.yaml").read_text())
    spec["base"] = str(base)
    f = tmp_path / "holds.yaml"
    f.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = tmp_path / "out"
    assert main(["falsify", str(f), "--budget", "6", "--out", str(out)]) == 0
    data = manifest(out)
    check_common(data, out)
    assert input_of(data, "falsification spec")["sha256"] == sha(f)
    assert input_of(data, "base case")["sha256"] == sha(base)
    first = set(data["files"])
    assert any(name.endswith(".yaml") for name in first) and any(name.endswith(".jsonl") for name in first)

    spec["name"] = "holds_again"
    f2 = tmp_path / "again.yaml"
    f2.write_text(yaml.safe_dump(spec, sort_keys=False))
    assert main(["falsify", str(f2), "--budget", "6", "--out", str(out)]) == 0
    data = manifest(out)
    check_common(data, out)
    assert first < set(data["files"])
    assert {e["path"] for e in data["inputs"]} >= {str(f), str(f2), str(base)}
    capsys.readouterr()


def test_the_manifest_names_the_command_that_wrote_it(tmp_path, monkeypatch):
    from harness import provenance

    monkeypatch.setattr(provenance.sys, "argv", ["/usr/local/bin/tfl-harness", "run", "x.yaml", "--set", "plant.latency=0.3"])
    data = provenance.manifest({})
    assert data["command"] == ["tfl-harness", "run", "x.yaml", "--set", "plant.latency=0.3"]
