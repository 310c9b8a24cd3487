"""Test-session set-up for tests/.

MuJoCo picks its OpenGL back-end when it is first imported, so the choice must be made
before any test module imports it: with no display, offscreen rendering goes through EGL
(Mesa renders on the CPU). Set MUJOCO_GL yourself to choose another.
"""

import os

if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")
