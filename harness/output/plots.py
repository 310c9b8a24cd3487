"""Figures in the manner of the paper's: the path, the switch circles, the trajectories.

`draw_path`, `draw_trajectory` and `finish_path_axes` are the pieces; `plot_runs` is the
figure of `tfl-harness run --plot`, and `plot_overlay` (`tfl-harness compare --plot`) builds on the same pieces.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from harness.analysis.compare import REFERENCE_LEVEL, common_times, distance_at_equal_time
from harness.atomic import atomic_path
from harness.core.diagnosis import events
from harness.output.report import run_lengths


def pyplot():
    """matplotlib.pyplot on the file-only Agg back-end. Imported here, on the first figure:
    matplotlib costs 0.3-0.5 s to import, which no command that draws nothing should pay."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
#: Each level's line (colour, style, width): kinematic thick and solid under the others, so that
#: levels that coincide stay visible.
LEVEL_STYLES = {
    "kinematic": ("tab:blue", "-", 4.0),
    "mujoco-ideal": ("tab:orange", "--", 2.0),
    "mujoco": ("tab:green", ":", 2.2),
    "mujoco-field": ("tab:red", "-.", 1.6),
}


#: How `plot_runs` marks the moments of a run: where a reversal begins, a rotation in place.
EVENT_MARKS = {"reversal": ("v", "tab:orange", "reversal begins"), "rotation": ("D", "tab:purple", "rotation in place")}


def draw_events(ax, run, seen: set[str]) -> None:
    """Where `run` begins a reversal and rotates in place; each kind labelled once (`seen`)."""
    for e in events(run.case.segments, run.trajectory, run.metrics):
        if e.kind in EVENT_MARKS:
            marker, c, name = EVENT_MARKS[e.kind]
            ax.plot(e.at.x, e.at.y, marker, color=c, mec="k", mew=0.7, ms=9, zorder=6, label=None if name in seen else name)
            seen.add(name)


def level_style(fidelity: str, j: int = 0) -> tuple[str, str, float]:
    return LEVEL_STYLES.get(fidelity, (COLORS[(j + 4) % len(COLORS)], "-", 1.6))


def settings_title(case, controllers: Sequence[str] = ()) -> str:
    """'NAME (reference)' over 'controller python, corner strategy arc, 0.2 m/s, r = 0.05 m' (no corner
    strategy named when the case takes none)."""
    p = case.controller
    parts = [f"controller {', '.join(dict.fromkeys(controllers))}"] if controllers else []
    corner = getattr(p, "corner", None) or "none"
    parts += [f"corner strategy {corner}"] if corner != "none" else []
    parts += [f"{p.speed:g} m/s", f"r = {p.switch_radius:g} m"]
    head = case.name + (f" ({case.reference})" if case.reference else "")
    return f"{head}\n{', '.join(parts)}"


def draw_path(ax, case) -> None:
    """The planned path, its waypoints (labelled p1, p2, ...) and their switch circles."""
    px = [p[0] for p in case.path]
    py = [p[1] for p in case.path]
    ax.plot(px, py, "k--", lw=1.2, label="planned path", zorder=2)
    ax.plot(px, py, "ko", ms=4, zorder=3)
    r = case.controller.switch_radius
    # Waypoint k is path[k] (p0 the start), as in the reports ("waypoint 2 unreachable") and geometry.py.
    for i, (x, y) in enumerate(case.path):
        ax.add_patch(pyplot().Circle((x, y), r, fill=False, ec="tab:gray", lw=0.8, ls=":", zorder=2))
        ax.annotate(f"p{i}", (x, y), textcoords="offset points", xytext=(5, 5), fontsize=8, color="0.3")


def draw_trajectory(ax, run, label: str, color: str, ls: str = "-", lw: float = 1.6) -> None:
    """A run's trajectory (a runner.RunResult), with an x where it ends."""
    tr = run.trajectory
    ax.plot(tr.x, tr.y, color=color, ls=ls, lw=lw, label=label, zorder=4)
    ax.plot(tr.x[-1], tr.y[-1], marker="x", color=color, ms=8, zorder=5)


def directions_label(run) -> str:
    return run_lengths([s.direction for s in run.metrics.segments])


def finish_path_axes(ax, case, title: str | None = None) -> None:
    """Start marker, equal aspect, each segment's whole line, labels, grid, legend."""
    s = case.initial_state
    ax.plot(s.x, s.y, marker="o", color="tab:green", ms=7, zorder=5, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    # Each segment's whole line, faint: TFL attracts to the line, forward or backwards.
    ax.figure.canvas.draw()
    xlim, ylim = ax.get_xlim(), ax.get_ylim()
    span = 2.0 * (abs(xlim[1] - xlim[0]) + abs(ylim[1] - ylim[0]))
    for seg in case.segments:
        (x0, y0), (x1, y1) = seg.start, seg.end
        xs = [x0 - span * seg.mx, x1 + span * seg.mx]
        ys = [y0 - span * seg.my, y1 + span * seg.my]
        ax.plot(xs, ys, color="0.75", lw=0.6, zorder=1, scalex=False, scaley=False)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.set_title(title or case.name + (f"\n{case.reference}" if case.reference else ""), fontsize=10)
    ax.legend(loc="best", fontsize=7)


def save(fig, target: str | Path) -> Path:
    fig.tight_layout()
    target = Path(target)
    try:
        with atomic_path(target) as tmp:
            fig.savefig(tmp)
    finally:
        pyplot().close(fig)
    return target


def plot_runs(case, runs: Sequence, target: str | Path, title: str | None = None) -> Path:
    """Draw `case`'s path and the trajectories of `runs` (runner.RunResult) into `target`: a line
    style per level (coinciding levels stay visible), each run's verdict and directions in the
    legend, where reversals begin and rotations in place happen."""
    fig, ax = pyplot().subplots(figsize=(7.5, 6.5), dpi=120)
    draw_path(ax, case)
    seen: set[str] = set()
    for j, run in enumerate(runs):
        verdict = "PASS" if run.passed else "FAIL"
        label = f"{run.fidelity} / {run.controller}: {verdict} ({directions_label(run)})"
        color, ls, lw = level_style(run.fidelity, j)
        draw_trajectory(ax, run, label, color, ls, lw)
        draw_events(ax, run, seen)
    finish_path_axes(ax, case, title or settings_title(case, [r.controller for r in runs]))
    return save(fig, target)


def plot_overlay(case, results: Sequence, target: str | Path) -> Path:
    """The path and every level's trajectory in one figure (PNG), plus distance to kinematic over time."""
    plt = pyplot()

    fig, (ax, ax_d) = plt.subplots(1, 2, figsize=(12, 5.5), dpi=120, gridspec_kw={"width_ratios": [1.3, 1]})
    draw_path(ax, case)
    ref = next((r for r in results if r.fidelity == REFERENCE_LEVEL), None)
    seen: set[str] = set()
    for j, r in enumerate(results):
        color, ls, lw = level_style(r.fidelity, j)
        verdict = "PASS" if r.passed else "FAIL"
        draw_trajectory(ax, r, f"{r.fidelity}: {verdict} ({directions_label(r)})", color, ls, lw)
        draw_events(ax, r, seen)
        if ref is not None and r is not ref:
            t = common_times(r.trajectory, ref.trajectory)
            ax_d.semilogy(
                t,
                np.maximum(distance_at_equal_time(r.trajectory, ref.trajectory), 1e-6),
                color=color,
                ls=ls,
                label=r.fidelity,
            )
    finish_path_axes(ax, case, settings_title(case, [r.controller for r in results]))
    ax_d.set_title(f"each level's distance to {REFERENCE_LEVEL}'s trajectory at equal time", fontsize=10)
    ax_d.set_xlabel("t (s)")
    ax_d.set_ylabel(f"distance to {REFERENCE_LEVEL} at equal time (m, log scale)")
    ax_d.axhline(0.02, color="0.5", lw=0.8, ls=":", label="2 cm: what mujoco-ideal is held to against kinematic")
    ax_d.grid(True, which="both", lw=0.4, alpha=0.5)
    ax_d.legend(loc="best", fontsize=7)
    return save(fig, target)
