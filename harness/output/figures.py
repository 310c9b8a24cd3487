"""The report's interactive figures as Plotly figure objects (plain dicts: data and layout).

Built here as data, drawn in the browser by plotly.js (one copy of it in the report's folder),
so a report of a hundred runs costs no figure rendering in Python. Every figure names its
units, carries in its title the settings that matter (case, level, controller, corner
strategy) and the verdict in its legend; levels that coincide stay visible (a thick solid line
under dashed and dotted ones). Long runs are thinned to at most `MAX_POINTS` samples a trace,
keeping every sample a marker points at.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from harness.analysis.compare import REFERENCE_LEVEL, common_times, distance_at_equal_time
from harness.core.diagnosis import events
from harness.core.signals import UNITS as SIGNAL_UNITS
from harness.core.signals import run_signals
from harness.requirements.stl import _compiled, _period_ns

MAX_POINTS = 1500
#: Each level's line: colour, dash, width (kinematic thick and solid, under the others).
LEVEL_STYLES = {
    "kinematic": ("#1f77b4", "solid", 5.0),
    "mujoco-ideal": ("#ff7f0e", "dash", 2.6),
    "mujoco": ("#2ca02c", "dot", 2.6),
    "mujoco-field": ("#d62728", "dashdot", 2.0),
}
PASS_COLOUR, FAIL_COLOUR = "#2ca02c", "#d62728"
#: The members of a population drawn beside its first (a run of the same level).
MEMBER_COLOURS = ("#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#9467bd")
FONT = {"family": "system-ui, -apple-system, Segoe UI, Roboto, sans-serif", "size": 12}


def level_style(fidelity: str, j: int = 0) -> tuple[str, str, float]:
    return LEVEL_STYLES.get(fidelity, (("#9467bd", "#8c564b", "#e377c2")[j % 3], "solid", 2.0))


def _r(values, digits: int = 6) -> list:
    """Floats rounded to `digits` significant digits (the JSON stays small), None for non-finite."""
    out = []
    for v in np.asarray(values, dtype=float).tolist():
        out.append(float(f"{v:.{digits}g}") if math.isfinite(v) else None)
    return out


def thin(n: int, keep: Sequence[int] = ()) -> np.ndarray:
    """Indices of at most about MAX_POINTS of n samples, evenly, with the last and every `keep`."""
    if n <= MAX_POINTS:
        return np.arange(n)
    stride = math.ceil(n / MAX_POINTS)
    idx = np.concatenate([np.arange(0, n, stride), [n - 1], np.asarray(list(keep), dtype=int)])
    return np.unique(np.clip(idx, 0, n - 1))


def settings_text(case, fidelity: str | None = None, controller: str | None = None) -> str:
    """'fidelity mujoco, controller python, corner strategy arc, 0.2 m/s, r = 0.05 m' (no corner
    strategy named when the case takes none)."""
    p = case.controller
    parts = []
    if fidelity:
        parts.append(f"fidelity {fidelity}")
    if controller:
        parts.append(f"controller {controller}")
    corner = getattr(p, "corner", "none") or "none"
    if corner != "none":  # the default law: nothing to say
        parts.append(f"corner strategy {corner}")
    parts.append(f"{p.speed:g} m/s, r = {p.switch_radius:g} m")
    return ", ".join(parts)


def verdict(result) -> str:
    return "PASS" if result.passed else "FAIL"


def directions_text(result) -> str:
    return ", ".join(s.direction for s in result.metrics.segments)


def _layout(title: str, **extra) -> dict[str, Any]:
    layout = {
        "title": {"text": title, "font": {"size": 14}, "x": 0.01, "xanchor": "left"},
        "font": FONT,
        "margin": {"l": 70, "r": 20, "t": 70, "b": 50},
        "legend": {"orientation": "h", "y": -0.12, "yanchor": "top", "font": {"size": 11}},
        "hovermode": "closest",
        "plot_bgcolor": "#ffffff",
        "paper_bgcolor": "#ffffff",
    }
    layout.update(extra)
    return layout


def _axis(title: str, **extra) -> dict[str, Any]:
    axis = {"title": {"text": title}, "gridcolor": "#e5e5e5", "zerolinecolor": "#bbbbbb", "showline": True, "linecolor": "#888"}
    axis.update(extra)
    return axis


def path_figure(
    case,
    results: Sequence,
    worst: Mapping[int, Mapping[str, Any]] | None = None,
    title: str | None = None,
    labels: Sequence[str] | None = None,
):
    """The planned path, waypoints p0.. with their switch circles, each run's trajectory (its
    verdict and directions in the legend), the start, each end, where reversals begin and
    rotations in place happen, and the worst moment of each failing criterion (`worst`: per
    run's position in `results`, criterion name -> worst moment). `labels`: what names each run
    in the legend and on hover (default: its level and controller; a population's members: 'robot 7')."""
    data: list[dict[str, Any]] = []
    shapes: list[dict[str, Any]] = []
    px = [float(p[0]) for p in case.path]
    py = [float(p[1]) for p in case.path]
    data.append(
        {
            "type": "scatter",
            "x": px,
            "y": py,
            "mode": "lines+markers+text",
            "name": "planned path, waypoints p0..",
            "line": {"color": "#222", "dash": "dash", "width": 1.4},
            "marker": {"color": "#222", "size": 6},
            "text": [f"p{i}" for i in range(len(px))],
            "textposition": "top right",
            "hovertemplate": "p%{pointNumber}: (%{x:.3f}, %{y:.3f}) m<extra></extra>",
        }
    )
    r = case.controller.switch_radius
    for x, y in zip(px, py):
        shapes.append(
            {
                "type": "circle",
                "x0": x - r,
                "x1": x + r,
                "y0": y - r,
                "y1": y + r,
                "line": {"color": "#888", "dash": "dot", "width": 1},
            }
        )
    data.append(
        {
            "type": "scatter",
            "x": [None],
            "y": [None],
            "mode": "lines",
            "name": f"switch circles (r = {r:g} m)",
            "line": {"color": "#888", "dash": "dot", "width": 1},
        }
    )
    s = case.initial_state
    data.append(
        {
            "type": "scatter",
            "x": [s.x],
            "y": [s.y],
            "mode": "markers",
            "name": "start",
            "marker": {"color": "#2ca02c", "size": 11, "symbol": "circle-open", "line": {"width": 2.5}},
        }
    )
    marks: dict[str, dict[str, list]] = {}
    for j, res in enumerate(results):
        tr = res.trajectory
        color, dash, width = level_style(res.fidelity, j)
        if labels and any(r.fidelity == res.fidelity for r in results[:j]):  # a member beside its first: its own colour
            color, dash, width = MEMBER_COLOURS[j % len(MEMBER_COLOURS)], "solid", 1.8
        idx = thin(len(tr))
        who = labels[j] if labels else f"{res.fidelity} / {res.controller}"
        label = f"{who}: {verdict(res)} ({directions_text(res)})"
        data.append(
            {
                "type": "scatter",
                "x": _r(tr.x[idx]),
                "y": _r(tr.y[idx]),
                "mode": "lines",
                "name": label,
                "line": {"color": color, "dash": dash, "width": width},
                "customdata": _r(tr.t[idx], 5),
                "hovertemplate": f"{who}<br>t = %{{customdata}} s<br>(%{{x:.3f}}, %{{y:.3f}}) m<extra></extra>",
            }
        )
        data.append(
            {
                "type": "scatter",
                "x": [float(tr.x[-1])],
                "y": [float(tr.y[-1])],
                "mode": "markers",
                "showlegend": False,
                "marker": {"color": color, "symbol": "x-thin", "size": 12, "line": {"width": 2.5, "color": color}},
                "hovertemplate": f"{who}: end at t = {float(tr.t[-1]):.4g} s<extra></extra>",
            }
        )
        for e in events(case.segments, tr, res.metrics):
            if e.kind not in ("reversal", "rotation"):
                continue
            m = marks.setdefault(e.kind, {"x": [], "y": [], "text": []})
            m["x"].append(e.at.x)
            m["y"].append(e.at.y)
            m["text"].append(f"{who}: {e.at.what} at t = {e.at.t:.4g} s")
        for c in res.criteria:
            w = (worst or {}).get(j, {}).get(c.name)
            if c.passed or not w:
                continue
            m = marks.setdefault("worst", {"x": [], "y": [], "text": []})
            m["x"].append(w["x"])
            m["y"].append(w["y"])
            m["text"].append(f"{who}: {c.name} FAILS (margin {c.margin:.3g})<br>worst at t = {w['t']:.4g} s: {w['what']}")
    styles = {
        "reversal": (
            "reversal begins",
            {"symbol": "triangle-down", "size": 13, "color": "#ff7f0e", "line": {"width": 1, "color": "#222"}},
        ),
        "rotation": (
            "rotation in place",
            {"symbol": "diamond", "size": 11, "color": "#9467bd", "line": {"width": 1, "color": "#222"}},
        ),
        "worst": ("worst moment of a failing criterion", {"symbol": "x", "size": 13, "color": FAIL_COLOUR, "line": {"width": 1}}),
    }
    for kind, m in marks.items():
        name, marker = styles[kind]
        data.append(
            {
                "type": "scatter",
                "x": m["x"],
                "y": m["y"],
                "mode": "markers",
                "name": name,
                "marker": marker,
                "text": m["text"],
                "hovertemplate": "%{text}<extra></extra>",
            }
        )
    if title is None:
        title = f"{case.name}: path and trajectories<br><sub>{settings_text(case)}</sub>"
    layout = _layout(
        title,
        shapes=shapes,
        xaxis=_axis("x (m)", constrain="domain"),
        yaxis=_axis("y (m)", scaleanchor="x", scaleratio=1),
        height=560,
    )
    return {"data": data, "layout": layout}


def _stl_thresholds(formula: str, period: float) -> list[tuple[str, float]]:
    """(signal, constant) of each comparison 'signal op constant' in `formula` (lines to draw)."""
    out: list[tuple[str, float]] = []

    def walk(node) -> None:
        if type(node).__name__ == "Predicate":
            kids = node.children
            names = [type(k).__name__ for k in kids]
            if names == ["Variable", "Constant"]:
                out.append((kids[0].var, float(kids[1].val)))
            elif names == ["Constant", "Variable"]:
                out.append((kids[1].var, float(kids[0].val)))
        for child in node.children:
            walk(child)

    walk(_compiled(formula, _period_ns(period)).ast.specs[-1])
    return out


#: The panels of the signals figure: signal, label with its unit, scale (rad -> deg where read in deg).
SIGNAL_PANELS = (
    ("xi1", "xi1: signed distance to the active segment's line", "m", 1.0),
    (
        "abs_heading_error",
        "|heading error| to the active segment: below 90 deg heads forward (U+), above it backwards (U-)",
        "deg",
        180.0 / math.pi,
    ),
    ("path_distance", "distance to the planned path", "m", 1.0),
    ("v", "commanded speed v", "m/s", 1.0),
    ("omega", "commanded turn rate omega", "rad/s", 1.0),
)
#: Units of the signals STL formulas name (core.signals.UNITS), and the counts'.
UNITS = {**SIGNAL_UNITS, "active_segment": "index", "segments_left": "count"}


def _time_line(t: float, top: float, line: Mapping[str, Any]) -> dict[str, Any]:
    """A vertical plotly line shape at time `t`, from the bottom of the plot to `top` (paper coordinates)."""
    return {"type": "line", "xref": "x", "x0": t, "x1": t, "yref": "paper", "y0": 0, "y1": top, "line": dict(line)}


def signals_figure(
    result, worst: Mapping[str, Any] | None = None, robustness: Mapping[str, np.ndarray] | None = None, who: str = ""
):
    """The signals of one run over time, a panel each (xi1, heading error, path distance, v,
    omega, then each STL requirement's signals with its thresholds, and its robustness over time
    where `robustness` has it), a top row with the worst moment of every criterion (red: failing),
    dashed lines through every panel at the failing ones, reversals and rotations shaded. `who`:
    the member of a population the run is ('robot 7'), in the title."""
    case, tr = result.case, result.trajectory
    signals = run_signals(case.segments, tr)
    formulas = dict(case.expectation_for(result.fidelity).stl or ())
    panels: list[tuple[str, str, list[tuple[str, np.ndarray, float]], list[float]]] = []
    signals = {**signals, "abs_heading_error": np.abs(signals["heading_error"])}
    for name, label, unit, scale in SIGNAL_PANELS:
        panels.append((label, unit, [(name, signals[name], scale)], [90.0] if name == "abs_heading_error" else []))
    for key, formula in formulas.items():
        try:
            lines = _stl_thresholds(formula, tr.period)
        except Exception:  # noqa: BLE001 - a formula the criterion refused: no panel
            continue
        names = list(dict.fromkeys(n for n, _ in lines)) or []
        series = [(n, signals[n], 1.0) for n in names if n in signals]
        if robustness and key in robustness:
            series.append((f"robustness of stl.{key} from t on", robustness[key], 1.0))
        units = sorted({UNITS.get(n, "") for n, _, _ in series[: len(names)]} - {""})
        if series:
            panels.append((f"stl.{key}: {formula}", ", ".join(units), series, [v for _, v in lines]))
    keep: list[int] = []
    crit_rows = []
    for c in result.criteria:
        w = (worst or {}).get(c.name)
        if w:
            step = int(round(w["t"] / tr.period))
            keep.append(step)
            crit_rows.append((c, w))
    idx = thin(len(tr), keep)
    t = _r(tr.t[idx], 6)
    n = len(panels) + 1
    gap = 0.035
    top_h = 0.10 if crit_rows else 0.0
    body = 1.0 - top_h - gap * (n - 1)
    each = body / len(panels)
    layout = _layout(
        f"{case.name}: signals over time{f' of {who}' if who else ''}"
        f"<br><sub>{settings_text(case, result.fidelity, result.controller)}: "
        f"{verdict(result)}</sub>",
        height=170 * len(panels) + (150 if crit_rows else 60) + 90,
        showlegend=True,
        hovermode="x unified",
    )
    data: list[dict[str, Any]] = []
    y0 = 0.0
    domains = []
    for _ in panels:
        domains.append((y0, y0 + each))
        y0 += each + gap
    domains.reverse()  # first panel on top
    axis_n = 0
    for k, (label, unit, series, thresholds) in enumerate(panels):
        axis_n += 1
        yname = "yaxis" if axis_n == 1 else f"yaxis{axis_n}"
        yref = "y" if axis_n == 1 else f"y{axis_n}"
        layout[yname] = _axis(unit, domain=list(domains[k]), title_font={"size": 11})
        stl_panel = label.startswith("stl.")
        names = ", ".join(n for n, _, _ in series) if stl_panel else ""
        layout.setdefault("annotations", []).append(
            {
                "text": f"<b>{label}</b>" + (f"  <span style='color:#666'>({names})</span>" if stl_panel else f" ({unit})"),
                "xref": "paper",
                "yref": "paper",
                "x": 0,
                "y": domains[k][1],
                "xanchor": "left",
                "yanchor": "bottom",
                "showarrow": False,
                "font": {"size": 11},
            }
        )
        for j, (name, values, scale) in enumerate(series):
            data.append(
                {
                    "type": "scattergl" if len(idx) > 4000 else "scatter",
                    "x": t,
                    "y": _r(np.asarray(values, dtype=float)[idx] * scale),
                    "mode": "lines",
                    "name": f"stl.{label[4:].split(':')[0]}: {name}" if stl_panel else name,
                    "legendgroup": label,
                    "showlegend": stl_panel,
                    "xaxis": "x",
                    "yaxis": yref,
                    "line": {"width": 1.6, "color": ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")[j % 4]},
                    "hovertemplate": f"{name} = %{{y:.4g}}<extra></extra>",
                }
            )
        for v in thresholds:
            layout.setdefault("shapes", []).append(
                {
                    "type": "line",
                    "xref": "paper",
                    "x0": 0,
                    "x1": 1,
                    "yref": yref,
                    "y0": v,
                    "y1": v,
                    "line": {"color": "#555", "dash": "dash", "width": 1},
                }
            )
    layout["xaxis"] = _axis("t (s)", anchor="y" if axis_n == 1 else f"y{len(panels)}", matches=None)
    # the criteria row: when each criterion is worst
    if crit_rows:
        axis_n += 1
        yname, yref = f"yaxis{axis_n}", f"y{axis_n}"
        layout[yname] = _axis(
            "", domain=[1.0 - top_h, 1.0], type="category", tickfont={"size": 9}, showgrid=False, automargin=True, showline=False
        )
        names = [c.name for c, _ in crit_rows]
        data.append(
            {
                "type": "scatter",
                "x": [w["t"] for _, w in crit_rows],
                "y": names,
                "mode": "markers",
                "name": "worst moment of each criterion (red: fails)",
                "xaxis": "x",
                "yaxis": yref,
                "marker": {
                    "symbol": ["x" if not c.passed else "circle" for c, _ in crit_rows],
                    "size": [13 if not c.passed else 9 for c, _ in crit_rows],
                    "color": [FAIL_COLOUR if not c.passed else PASS_COLOUR for c, _ in crit_rows],
                },
                "text": [
                    f"{c.name}: {'pass' if c.passed else 'FAIL'}, margin {c.margin:.3g}<br>{w['what']}" for c, w in crit_rows
                ],
                "hovertemplate": "t = %{x:.4g} s<br>%{text}<extra></extra>",
            }
        )
        for c, w in crit_rows:
            if not c.passed:
                layout.setdefault("shapes", []).append(
                    _time_line(w["t"], 1, {"color": FAIL_COLOUR, "dash": "dash", "width": 1.2})
                )
    for e in events(case.segments, tr, result.metrics):
        if e.kind == "reversal":
            layout.setdefault("shapes", []).append(_time_line(e.at.t, 1 - top_h, {"color": "#ff7f0e", "width": 2}))
            layout.setdefault("annotations", []).append(
                {
                    "x": e.at.t,
                    "y": 1 - top_h,
                    "xref": "x",
                    "yref": "paper",
                    "text": "reversal begins",
                    "showarrow": False,
                    "font": {"size": 10, "color": "#c55a00"},
                    "yanchor": "bottom",
                }
            )
        elif e.kind == "rotation":
            layout.setdefault("shapes", []).append(
                {
                    "type": "rect",
                    "xref": "x",
                    "x0": e.at.t,
                    "x1": e.until,
                    "yref": "paper",
                    "y0": 0,
                    "y1": 1 - top_h,
                    "fillcolor": "#9467bd",
                    "opacity": 0.15,
                    "line": {"width": 0},
                }
            )
        elif e.kind == "switch":
            layout.setdefault("shapes", []).append(_time_line(e.at.t, 1 - top_h, {"color": "#999", "dash": "dot", "width": 1}))
            layout.setdefault("annotations", []).append(
                {
                    "x": e.at.t,
                    "y": 0,
                    "xref": "x",
                    "yref": "paper",
                    "text": f"to seg {e.at.segment}",
                    "showarrow": False,
                    "font": {"size": 9, "color": "#777"},
                    "yanchor": "top",
                    "textangle": 0,
                }
            )
    legend = [
        ("reversal begins", {"color": "#ff7f0e", "width": 2}, None),
        ("rotation in place (shaded)", None, "#c9b3e0"),
        ("switch to the next segment", {"color": "#999", "dash": "dot", "width": 1}, None),
        ("threshold: an STL comparison's constant, or 90 deg", {"color": "#555", "dash": "dash", "width": 1}, None),
    ]
    for name, line, fill in legend:
        trace = {"type": "scatter", "x": [None], "y": [None], "name": name, "xaxis": "x", "yaxis": "y"}
        if line:
            trace.update(mode="lines", line=line)
        else:
            trace.update(mode="markers", marker={"symbol": "square", "size": 12, "color": fill})
        data.append(trace)
    layout["legend"] = {"orientation": "h", "y": -0.04, "yanchor": "top", "font": {"size": 11}}
    layout["margin"] = {"l": 110, "r": 20, "t": 80, "b": 70}
    return {"data": data, "layout": layout}


def fidelity_figure(case, results: Sequence):
    """compare's panels: each level's distance to kinematic's trajectory at equal time (log scale,
    mm to m), with mujoco-ideal's 2 cm tolerance against kinematic drawn and named."""
    ref = next((r for r in results if r.fidelity == REFERENCE_LEVEL), None)
    data = []
    for j, r in enumerate(results):
        if ref is None or r is ref:
            continue
        color, dash, _ = level_style(r.fidelity, j)
        t = common_times(r.trajectory, ref.trajectory)
        d = np.maximum(distance_at_equal_time(r.trajectory, ref.trajectory), 1e-6)
        idx = thin(len(t))
        data.append(
            {
                "type": "scatter",
                "x": _r(t[idx]),
                "y": _r(d[idx]),
                "mode": "lines",
                "name": f"{r.fidelity}: {verdict(r)}, largest {float(d.max()):.3g} m",
                "line": {"color": color, "dash": dash, "width": 2},
                "hovertemplate": f"{r.fidelity}<br>t = %{{x:.4g}} s<br>%{{y:.3g}} m<extra></extra>",
            }
        )
    shapes = [
        {
            "type": "line",
            "xref": "paper",
            "x0": 0,
            "x1": 1,
            "yref": "y",
            "y0": 0.02,
            "y1": 0.02,
            "line": {"color": "#555", "dash": "dot", "width": 1.2},
        }
    ]
    data.append(
        {
            "type": "scatter",
            "x": [None],
            "y": [None],
            "mode": "lines",
            "name": "2 cm: what mujoco-ideal is held to against kinematic",
            "line": {"color": "#555", "dash": "dot", "width": 1.2},
        }
    )
    layout = _layout(
        f"{case.name}: distance to {REFERENCE_LEVEL}'s trajectory at equal time<br><sub>{settings_text(case)}</sub>",
        xaxis=_axis("t (s)"),
        yaxis=_axis(f"distance to {REFERENCE_LEVEL} (m, log scale)", type="log", exponentformat="power"),
        shapes=shapes,
        height=440,
    )
    layout["legend"] = {"orientation": "h", "y": -0.25, "yanchor": "top", "font": {"size": 11}}
    layout["margin"] = {"l": 80, "r": 20, "t": 70, "b": 90}
    return {"data": data, "layout": layout}
