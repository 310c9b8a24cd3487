"""Videos of a run on a MuJoCo level: `tfl-harness run FILE --fidelity mujoco --video out.mp4`.

The case runs as usual (the run loop, runner.simulate); an observer of the loop
(`FrameRecorder`) keeps the MuJoCo state at each video frame. Afterwards `mujoco.Renderer` draws each frame offscreen
from a camera that follows the robot, with the planned path, the switch circles and the
trail drawn on the floor as scene geoms. `.mp4` goes through imageio-ffmpeg, `.gif` through
imageio. Rendering needs OpenGL: `MUJOCO_GL=egl` (set here when there is no display) renders
on the CPU through Mesa; without any, `RenderingUnavailable` says why.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

# The GL back-end is chosen when mujoco is first imported: with no display, ask for EGL.
if "mujoco" not in sys.modules and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

import harness.plants.kobuki_model as km
from harness.atomic import atomic_path
from harness.cases.levels import MUJOCO_LEVELS
from harness.errors import HarnessError  # noqa: E402
from harness.plants.mujoco_lib import import_mujoco  # noqa: E402
from harness.sim.runner import (
    Observer,  # noqa: E402
    run_case,
)

mujoco = import_mujoco()

VIDEO_SUFFIXES = (".mp4", ".gif")
FPS = 25
#: Longest video, s: a longer run plays faster than real time.
MAX_VIDEO_SECONDS = 40.0
_LINE_Z = 0.0015  # m above the floor: drawn lines must not flicker with the plane
_TRAIL_Z = 0.0025  # the trail above the path, so that it shows where it runs along it


class RenderingUnavailable(HarnessError):
    """No OpenGL context can be made for offscreen rendering."""


def gl_unavailable_reason() -> str | None:
    """None when mujoco.Renderer works here; otherwise one line saying why not."""
    backend = os.environ.get("MUJOCO_GL", "(default: glfw)")
    try:
        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1 1 1' type='plane'/></worldbody></mujoco>")
        with mujoco.Renderer(model, 16, 16) as renderer:
            renderer.update_scene(mujoco.MjData(model))
            renderer.render()
    except Exception as exc:  # any failure to make a context means the same to the user
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return f"offscreen rendering is not available (MUJOCO_GL={backend}): {first}; try MUJOCO_GL=egl or MUJOCO_GL=osmesa"
    return None


class FrameRecorder(Observer):
    """A run-loop observer that keeps the MuJoCo state (qpos) at each video frame time."""

    def __init__(self, case, speed: float | None = None) -> None:
        #: Simulated seconds per video second: real time, faster for runs longer than MAX_VIDEO_SECONDS.
        self.speed = max(1.0, case.duration / MAX_VIDEO_SECONDS) if speed is None else speed
        self.frames: list[np.ndarray] = []
        self.times: list[float] = []
        self.every = 1
        self.plant = None
        self.rendered: list[np.ndarray] = []

    def start(self, plant, controller) -> None:
        if not hasattr(plant, "model"):
            raise HarnessError(f"a video needs a MuJoCo level ({', '.join(MUJOCO_LEVELS)})")
        self.plant = plant
        self.every = max(1, round(self.speed / FPS / plant.control_period))
        self.frames.clear()
        self.times.clear()

    def step(self, k, pose, measured, command) -> None:
        if k % self.every == 0:
            self.frames.append(self.plant.data.qpos.copy())
            self.times.append(self.plant.time)

    @property
    def fps(self) -> float:
        return 1.0 / (self.every * self.plant.control_period) * self.speed

    def write(self, case, target: str | Path, width: int = 1024, height: int = 576, progress=None) -> Path:
        """Render the kept frames and write them to `target` (.mp4 or .gif); `progress(done, total)`
        is told after each frame rendered. The frames stay in `rendered` (for stills)."""
        self.rendered = render_frames(case, self.plant.model, self.frames, self.times, width, height, progress)
        return write_video(self.rendered, target, self.fps)

    def stills(self, times: Sequence[float], folder: str | Path) -> list[tuple[float, Path]]:
        """PNG stills of the rendered frames nearest to `times` (s), written into `folder`."""
        import imageio.v2 as imageio  # with the video: only a video written needs it

        out = []
        for t in times:
            k = int(np.argmin(np.abs(np.asarray(self.times) - t)))
            target = Path(folder) / f"still_{k:05d}.png"
            with atomic_path(target) as tmp:
                imageio.imwrite(tmp, self.rendered[k][::2, ::2])
            out.append((float(self.times[k]), target))
        return out


def _add_segment(scene: mujoco.MjvScene, a, b, width: float, rgba, z: float = _LINE_Z) -> None:
    """A flat strip on the floor from a to b (x, y), `width` m wide."""
    if scene.ngeom >= scene.maxgeom:
        return
    dx, dy = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dy)
    c, s = dx / length, dy / length
    mat = np.array([c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0])
    centre = np.array([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), z])
    size = np.array([0.5 * length + 0.5 * width, 0.5 * width, 0.0005])
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_BOX, size, centre, mat, np.asarray(rgba, np.float32))
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1


def _add_disc(scene: mujoco.MjvScene, centre, radius: float, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        geom,
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        np.array([radius, 0.0006, 0.0]),
        np.array([centre[0], centre[1], _LINE_Z]),
        np.eye(3).ravel(),
        np.asarray(rgba, np.float32),
    )
    geom.category = mujoco.mjtCatBit.mjCAT_DECOR
    scene.ngeom += 1


def _decorate(scene, case, trail: np.ndarray, width: float) -> None:
    """The planned path (black), waypoints and switch circles (blue), the trail so far (red)."""
    for p0, p1 in zip(case.path[:-1], case.path[1:]):
        _add_segment(scene, p0, p1, width, (0.05, 0.05, 0.05, 1.0))
    r = case.controller.switch_radius
    for p in case.path:
        _add_disc(scene, p, max(r, 2.0 * width), (0.15, 0.35, 0.9, 0.35))
        _add_disc(scene, p, 1.5 * width, (0.15, 0.35, 0.9, 1.0))
    # The trail, decimated to fit the scene: at most 400 pieces.
    if len(trail) > 1:
        stride = max(1, math.ceil((len(trail) - 1) / 400))
        pts = trail[::stride]
        if not np.array_equal(pts[-1], trail[-1]):
            pts = np.vstack([pts, trail[-1:]])
        for a, b in zip(pts[:-1], pts[1:]):
            if a[0] != b[0] or a[1] != b[1]:
                _add_segment(scene, a, b, 0.6 * width, (0.85, 0.1, 0.1, 1.0), _TRAIL_Z)


def render_frames(
    case,
    model: mujoco.MjModel,
    qpos_frames: Sequence[np.ndarray],
    times: Sequence[float],
    width: int = 1024,
    height: int = 576,
    progress=None,
) -> list[np.ndarray]:
    """RGB frames of the recorded states, from a camera that follows the base; `progress(done,
    total)` after each frame (rendering takes about 50 ms a frame on a CPU)."""
    reason = gl_unavailable_reason()
    if reason:
        raise RenderingUnavailable(reason)

    data = mujoco.MjData(model)
    base = model.body(km.BASE_BODY).id
    adr = int(model.jnt_qposadr[model.joint(km.BASE_JOINT).id])
    # Scale the camera and the lines with the path: a 1 m path and a 40 m path both readable.
    pts = np.asarray(case.path)
    extent = float(np.max(np.ptp(pts, axis=0)))
    distance = float(np.clip(0.9 * extent, 1.6, 9.0))
    line_width = float(np.clip(distance / 160.0, 0.01, 0.06))
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = distance
    cam.elevation = -38.0 if distance < 4.0 else -50.0
    cam.azimuth = 90.0  # look along +y: x to the right, y away from the viewer
    option = mujoco.MjvOption()
    frames = []
    trail_xy = np.array([[q[adr], q[adr + 1]] for q in qpos_frames])
    with mujoco.Renderer(model, height, width, max_geom=2000) as renderer:
        for i, q in enumerate(qpos_frames):
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            cam.lookat[:] = data.xpos[base]  # follow the robot
            cam.lookat[2] = 0.05
            renderer.update_scene(data, camera=cam, scene_option=option)
            _decorate(renderer.scene, case, trail_xy[: i + 1], line_width)
            frames.append(renderer.render().copy())
            if progress is not None:
                progress(i + 1, len(qpos_frames))
    return frames


def write_video(frames: Sequence[np.ndarray], target: str | Path, fps: float) -> Path:
    import imageio.v2 as imageio  # with its ffmpeg: only a video written needs it

    target = Path(target)
    with atomic_path(target) as tmp:  # an interrupted encoder leaves nothing, not an MP4 without its index
        if target.suffix.lower() == ".gif":
            # GIFs are big: every second frame at half size.
            small = [f[::2, ::2] for f in frames[::2]]
            imageio.mimsave(tmp, small, duration=1000.0 * 2 / fps, loop=0)
        else:
            with imageio.get_writer(
                tmp, fps=fps, codec="libx264", quality=7, macro_block_size=8, ffmpeg_log_level="error", pixelformat="yuv420p"
            ) as writer:
                for f in frames:
                    writer.append_data(f)
    return target


def check_target(target: str | Path, fidelity: str | None, levels: Sequence[str]) -> None:
    """Refuse what cannot make a video before anything runs (a HarnessError, one line)."""
    suffix = Path(target).suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise HarnessError(f"--video {target}: expected a file ending in .mp4 or .gif")
    chosen = [fidelity] if fidelity else list(levels)
    mujoco_levels = [lvl for lvl in chosen if lvl in MUJOCO_LEVELS]
    if not mujoco_levels:
        raise HarnessError(f"--video needs a MuJoCo level (--fidelity {' | '.join(MUJOCO_LEVELS)}); got {', '.join(chosen)}")
    reason = gl_unavailable_reason()
    if reason:
        raise RenderingUnavailable(reason)


def make_video(
    case,
    fidelity: str,
    target: str | Path,
    controller: str | None = None,
    width: int = 1024,
    height: int = 576,
    speed: float | None = None,
) -> Path:
    """Run `case` on MuJoCo level `fidelity` and write its video to `target` (.mp4 or .gif).
    (`run --video` does not call this: it adds a FrameRecorder to the run it makes anyway.)"""
    if fidelity not in MUJOCO_LEVELS:
        raise HarnessError(f"a video needs a MuJoCo level ({', '.join(MUJOCO_LEVELS)}), got {fidelity!r}")
    recorder = FrameRecorder(case, speed)
    run_case(case, fidelity, controller, observers=[recorder])
    return recorder.write(case, target, width, height)


def video_level(fidelity: str | None, levels: Sequence[str]) -> str:
    """The level a video shows: the one asked for, or the case's first MuJoCo level."""
    if fidelity:
        return fidelity
    return next(level for level in levels if level in MUJOCO_LEVELS)
