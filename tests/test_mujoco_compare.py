"""Comparing fidelity levels (harness/analysis/compare.py), the compare command, the MuJoCo bench."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from harness.analysis.compare import arc_length, distance_at_equal_arc_length, distance_at_equal_time
from harness.cli.main import main
from harness.core.metrics import Trajectory

CASES = Path(__file__).resolve().parent.parent / "test_cases"


def traj(t, x, y, period):
    t = np.asarray(t, float)
    n = t.size
    z = np.zeros(n)
    return Trajectory(period, t, np.asarray(x, float), np.asarray(y, float), z, z, z, z.astype(int), None)


def test_equal_time_and_equal_arc_length_tell_lag_from_shape():
    t = np.arange(101) * 0.01
    a = traj(t, t, 0 * t, 0.01)  # 1 m/s along x
    lagging = traj(t, np.maximum(t - 0.05, 0.0), 0 * t, 0.01)  # the same line, 50 ms late
    assert distance_at_equal_time(a, lagging).max() == pytest.approx(0.05)
    assert distance_at_equal_arc_length(a, lagging).max() == pytest.approx(0.0, abs=1e-12)
    offset = traj(t, t, 0 * t + 0.01, 0.01)  # 1 cm to the side, on time
    assert distance_at_equal_time(a, offset).max() == pytest.approx(0.01)
    assert distance_at_equal_arc_length(a, offset).max() == pytest.approx(0.01)


def test_equal_time_interpolates_the_finer_run_at_the_coarser_samples():
    fine = traj(np.arange(201) * 0.01, np.arange(201) * 0.01, np.zeros(201), 0.01)
    coarse = traj(np.arange(51) * 0.02, np.arange(51) * 0.02, np.zeros(51), 0.02)  # ends at 1 s
    d = distance_at_equal_time(fine, coarse)
    assert d.size == 51 and d.max() == pytest.approx(0.0, abs=1e-12)


def test_arc_length():
    tr = traj([0, 1, 2], [0, 3, 3], [0, 4, 4], 1.0)
    assert arc_length(tr).tolist() == [0.0, 5.0, 5.0]


def test_compare_command_prints_every_level_and_plots(tmp_path, capsys):
    plot = tmp_path / "overlay.png"
    out_json = tmp_path / "cmp.json"
    rc = main(["compare", str(CASES / "paper_fig8_kobuki_acute.yaml"), "--plot", str(plot), "--json", str(out_json)])
    text = capsys.readouterr().out
    assert rc == 0
    for level in ("kinematic", "mujoco-ideal", "mujoco", "mujoco-field"):
        assert level in text
    # fig. 8 is judged over robots on mujoco-field: the table says whose run its row shows
    assert "one member (mujoco-field: robot 0 of 8)" in " ".join(text.split())
    assert plot.stat().st_size > 10_000
    data = json.loads(out_json.read_text())
    levels = {row["fidelity"]: row for row in data["levels"]}
    assert levels["mujoco-ideal"]["distance_to_kinematic_equal_time"] < 0.02
    assert not levels["mujoco-ideal"]["changes_outcome"]


def test_compare_command_bad_file_is_one_line(capsys):
    assert main(["compare", "no/such/case.yaml"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "error: no/such/case.yaml: no such file"


def test_overhead_ratio_is_measured_against_the_same_steps():
    from harness.analysis.bench_mujoco import overhead_ratio

    ratio, harness_s, bare_s, steps = overhead_ratio(repeats=1)
    assert steps == 30_000  # paper_fig7: 30 s of 1 ms steps
    assert harness_s > 0 and bare_s > 0 and ratio > 0.5  # the figure itself is the bench's, not a timed test
