"""Videos of MuJoCo runs (harness/output/video.py); skipped, with the reason, where OpenGL is missing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.cases.loader import parse_case
from harness.cli.main import main

CASES = Path(__file__).resolve().parent.parent / "test_cases"

video = pytest.importorskip("harness.output.video")
REASON = video.gl_unavailable_reason()
needs_gl = pytest.mark.skipif(REASON is not None, reason=REASON or "")


def short_case():
    return parse_case(
        {
            "name": "video_unit",
            "description": "a short corner",
            "path": [[0, 0], [0.4, 0], [0.4, 0.4]],
            "initial_state": {"x": 0, "y": 0, "heading": 0},
            "controller": {"k1": 2, "k2": 2.84, "speed": 0.2, "switch_radius": 0.05},
            "duration": 1.2,
            "fidelity": ["mujoco"],
            "expect": {},
        }
    )


@needs_gl
def test_frames_show_the_robot_and_the_path(tmp_path):
    import imageio.v2 as imageio

    target = video.make_video(short_case(), "mujoco", tmp_path / "run.mp4", width=320, height=240)
    with imageio.get_reader(target) as reader:
        frames = [frame for frame in reader]  # (list() asks for len(), which is inf for ffmpeg)
    assert len(frames) == 31  # 1.2 s at 25 frames per second, and the first
    first = np.asarray(frames[0], float)
    # The dark robot sits in the middle of a light floor.
    centre = first[100:140, 140:180].mean()
    border = first[:, :20].mean()
    assert centre < 0.5 * border


@needs_gl
def test_gif(tmp_path):
    target = video.make_video(short_case(), "mujoco", tmp_path / "run.gif", width=160, height=120)
    assert target.read_bytes()[:3] == b"GIF"


def test_video_needs_a_mujoco_level(tmp_path, capsys):
    rc = main(
        ["run", str(CASES / "paper_fig7_kobuki_obtuse.yaml"), "--fidelity", "kinematic", "--video", str(tmp_path / "x.mp4")]
    )
    assert rc == 2
    assert "needs a MuJoCo level" in capsys.readouterr().err


def test_video_suffix_is_checked(tmp_path, capsys):
    rc = main(["run", str(CASES / "paper_fig7_kobuki_obtuse.yaml"), "--fidelity", "mujoco", "--video", str(tmp_path / "x.avi")])
    assert rc == 2
    assert "expected a file ending in .mp4 or .gif" in capsys.readouterr().err


def test_without_gl_the_command_says_so(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(video, "gl_unavailable_reason", lambda: "offscreen rendering is not available (MUJOCO_GL=none): test")
    rc = main(["run", str(CASES / "paper_fig7_kobuki_obtuse.yaml"), "--fidelity", "mujoco", "--video", str(tmp_path / "x.mp4")])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: offscreen rendering is not available (MUJOCO_GL=none): test"]
