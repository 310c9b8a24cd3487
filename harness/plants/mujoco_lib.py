"""MuJoCo itself: imported once for every MuJoCo level, its warnings captured rather than printed."""

from __future__ import annotations

import os

from harness.errors import BackendError

#: MuJoCo's warnings of this process, newest last (a few kept): captured by the handler
#: `import_mujoco` installs, so that none is printed and no MUJOCO_LOG.TXT is written in the
#: user's folder; a diverged run quotes the last one in its one line.
MUJOCO_WARNINGS: list[str] = []


def _on_mujoco_warning(message: str) -> None:
    MUJOCO_WARNINGS.append(" ".join(str(message).split()))
    del MUJOCO_WARNINGS[:-8]


def import_mujoco():
    """The `mujoco` module with its warnings captured (MUJOCO_WARNINGS); BackendError in one
    line when MuJoCo cannot start: MUJOCO_GL set to a value it rejects, or to osmesa or egl
    where that library is missing."""
    try:
        import mujoco  # heavy, and it may fail to start (MUJOCO_GL): imported when a MuJoCo level first runs
    except Exception as exc:  # RuntimeError (a bad value), AttributeError/ImportError (a missing GL library)
        gl = os.environ.get("MUJOCO_GL")
        where = f"with MUJOCO_GL={gl!r}" if gl is not None else "here"
        first = (str(exc).strip().splitlines() or [""])[0]
        raise BackendError(
            f"MuJoCo cannot start {where}: {type(exc).__name__}: {first} (MUJOCO_GL: egl, osmesa, glfw or unset)"
        ) from None
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_on_mujoco_warning)
    return mujoco
