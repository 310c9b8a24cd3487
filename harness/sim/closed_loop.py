"""The run loop in C for the built-in TFL controller on the MuJoCo levels (`fmu/src/kobuki_loop.c`).

`runner.simulate` closes the loop in Python for every plant and controller; where the plant is a
`MujocoPlant` and the controller the Python TFL (`backends.python.PythonController`), with no
observer, it hands the rows to `run_rows` here: the same steps in the same order in one C call
(the law of `tfl_core.c`, which the Python law equals bit for bit, then the field model's
period), so the same trajectory, bit for bit (tests/test_closed_loop.py). The stop predicate
stays Python's: the C loop returns at each row that passes its first test, and it is asked
there. What this saves is the Python loop's per-step cost beyond the physics (the controller,
the recording, the foreign call: about 3 us a control period, 2-4 % of a MuJoCo run).
"""

from __future__ import annotations

import ctypes
import re
import sys
from dataclasses import dataclass

import numpy as np

from harness.backends.python import PythonController
from harness.clib import structures
from harness.fmu.core_structs import MAX_WAYPOINTS, TflParams, TflPath, TflSupervisor, tfl_params
from harness.fmu.core_structs import STRUCTS as CORE_STRUCTS
from harness.paths import data_path

HEADER = data_path("fmu") / "src" / "kobuki_loop.h"
_TEXT = HEADER.read_text(encoding="utf-8")
KobukiTflLoop = structures(_TEXT, known=CORE_STRUCTS, module=__name__)["KobukiTflLoop"]
EVENTS = {name: int(value) for name, value in re.findall(r"\b(KOBUKI_LOOP_[A-Z]+)\s*=\s*(\d+)", _TEXT)}
END, GOAL, CANDIDATE, PLANT, PAUSE = (EVENTS[f"KOBUKI_LOOP_{e}"] for e in ("END", "GOAL", "CANDIDATE", "PLANT", "PAUSE"))
#: Rows a call runs at most before it returns (a pause): Ctrl-C waits for a foreign call to end,
#: and 500 rows are at most about 0.1 s of a MuJoCo level (10 000 physics steps at mujoco-field).
ROWS_PER_CALL = 500


@dataclass
class Rows:
    """What a run loop recorded (this one's or `runner.simulate`'s own): rows 0 .. n - 1 of each
    array, the goal's row (or None), and (row, reason) where the stop predicate gave one (or None)."""

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    active: np.ndarray
    seen: np.ndarray | None
    n: int
    goal_step: int | None
    stop: tuple[int, str] | None


def runs_in_c(plant, controller, observers, stop=None) -> bool:
    """Whether `run_rows` runs `runner.simulate`'s loop: a MuJoCo plant, the Python TFL, no
    observer, a path the C core holds, and no stop predicate or one with its first test's
    table (`metrics.unreachable_stop`'s). (MuJoCo is not imported here: a plant of it has been.)"""
    plants = sys.modules.get("harness.plants.mujoco")
    return (
        plants is not None
        and type(plant) is plants.MujocoPlant
        and not observers
        and type(controller) is PythonController
        and len(controller.segments) < MAX_WAYPOINTS
        and (stop is None or getattr(stop, "beyond", None) is not None)
    )


def _path(segments) -> TflPath:
    """The C core's path of `segments`: their own numbers (not rebuilt from the waypoints)."""
    path = TflPath(n_segments=len(segments))
    for i, s in enumerate(segments):
        c = path.seg[i]
        c.ex, c.ey = s.end
        c.length, c.mx, c.my, c.vx, c.vy, c.d, c.n = s.length, s.mx, s.my, s.vx, s.vy, s.d, s.n
    return path


def _supervisor(state) -> TflSupervisor:
    goal, turning = int(state.goal_reached), int(state.turning)
    return TflSupervisor(active=state.active, goal_reached=goal, checked=state.checked, turning=turning, omega=state.omega)


def run_rows(plant, controller: PythonController, size: int, stop) -> Rows:
    """Rows 0 .. size - 1 of the closed loop from the plant's and the controller's reset state
    (`runner.simulate`'s loop: row k the true pose, the command, the active segment, the pose
    seen; the goal ends it; `stop(active, x, y, theta seen)` asked where it may give a reason).
    The plant's divergence raises as its `step` would; the controller's state is left as the
    Python loop leaves it."""
    from harness.plants import kobuki_field  # MuJoCo's own library: imported with the plant

    lib = kobuki_field.library()
    x, y, theta, v, omega = (np.empty(size) for _ in range(5))
    active = np.empty(size, dtype=np.int64)
    estimates = bool(plant.estimates_pose)
    seen = np.empty((3, size)) if estimates else None
    beyond = getattr(stop, "beyond", None) if stop is not None else None
    if stop is not None and beyond is None:
        raise ValueError("the C run loop asks only a stop predicate with its first test's table (`beyond`)")
    table = np.ascontiguousarray(beyond, dtype=float).reshape(-1) if beyond is not None else None
    double_p = ctypes.POINTER(ctypes.c_double)

    def pointer(a):
        return a.ctypes.data_as(double_p)

    mx, my, mth = plant.measure()
    px, py, pth = plant._pose
    loop = KobukiTflLoop(
        size=size,
        h=controller.period,
        estimates=int(estimates),
        n_beyond=0 if table is None else len(beyond),
        beyond=None if table is None else pointer(table),
        x=pointer(x), y=pointer(y), theta=pointer(theta), v=pointer(v), omega=pointer(omega),
        active=active.ctypes.data_as(ctypes.POINTER(ctypes.c_long)),
        seen_x=pointer(seen[0]) if estimates else None,
        seen_y=pointer(seen[1]) if estimates else None,
        seen_theta=pointer(seen[2]) if estimates else None,
        k=0, advance=0, px=px, py=py, pth=pth, mx=mx, my=my, mth=mth,
    )  # fmt: skip
    path = _path(controller.segments)
    params: TflParams = tfl_params(controller.params)
    sup = _supervisor(controller.state)
    state, model, data = plant._args
    args = (ctypes.byref(loop), ctypes.byref(path), ctypes.byref(params), ctypes.byref(sup), state, model, data, plant._out_ref)
    goal_step = hit = None
    try:
        while True:
            loop.until = loop.k + ROWS_PER_CALL
            event = lib.kobuki_tfl_loop(*args)
            if event == PAUSE:
                continue
            if event == CANDIDATE:
                k = loop.k - 1
                pose = (seen[0, k], seen[1, k], seen[2, k]) if estimates else (x[k], y[k], theta[k])
                reason = stop(int(active[k]), *map(float, pose))
                if reason is None:
                    continue
                hit = (k, reason)
            elif event == GOAL:
                goal_step = loop.k - 1
            elif event == PLANT:
                plant._diverged(loop.status)
            elif event != END:
                raise ValueError(f"the C run loop refused its arguments (event {event})")
            break
    finally:
        _write_back(controller.state, sup)
    plant._pose = (loop.px, loop.py, loop.pth)
    plant._measured = (loop.mx, loop.my, loop.mth) if estimates else plant._pose
    n = loop.k
    seen_rows = None if seen is None else seen[:, :n].T.copy()  # (n, 3), as the Python loop's
    return Rows(x[:n], y[:n], theta[:n], v[:n], omega[:n], active[:n], seen_rows, n, goal_step, hit)


def _write_back(state, sup: TflSupervisor) -> None:
    """The Python supervisor's state from the C one's (as the Python loop would have left it)."""
    state.active, state.goal_reached = int(sup.active), bool(sup.goal_reached)
    state.checked, state.turning, state.omega = int(sup.checked), bool(sup.turning), float(sup.omega)
