"""The HTML report of `tfl-harness falsify --report DIR` (see `output.html`): the searches, the
convergence (robustness per simulation and least so far, linear, in the requirement's unit,
whole-number simulation ticks), the samples over the space coloured by robustness, and the
falsifying (or least robust) run with its signals, its worst moments and its robustness over time."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from harness.cases.parameters import label as parameter_label
from harness.falsify.problem import param_text
from harness.falsify.report import OPTIMIZER_NAMES, best_run, coordinate, falsify_inputs, robustness_label, robustness_unit
from harness.falsify.search import Outcome
from harness.output.html import Page, ReportFolder, build, run_view
from harness.sim.diagnose import worst_moments

PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")


def convergence_figure(outcomes: Sequence[Outcome]) -> dict:
    p = outcomes[0].problem
    data = []
    for i, o in enumerate(outcomes):
        color = PALETTE[i % len(PALETTE)]
        n = list(range(1, o.evaluations + 1))
        rho = [float(e.robustness) for e in o.history]
        hover = [", ".join(f"{parameter_label(k)} = {param_text(v)}" for k, v in e.params.items()) for e in o.history]
        data.append(
            {
                "type": "scatter",
                "x": n,
                "y": rho,
                "mode": "markers",
                "name": f"seed {o.seed}: each simulation",
                "marker": {"color": color, "size": 6, "opacity": 0.55},
                "text": hover,
                "hovertemplate": "simulation %{x}<br>robustness %{y:.4g}<br>%{text}<extra></extra>",
            }
        )
        label = f"seed {o.seed}: least so far, " + (
            f"falsified at simulation {o.evaluations}" if o.falsified else f"holds ({o.best.robustness:.3g})"
        )
        data.append(
            {
                "type": "scatter",
                "x": n,
                "y": np.minimum.accumulate(rho).tolist(),
                "mode": "lines",
                "name": label,
                "line": {"color": color, "shape": "hv", "width": 2},
            }
        )
    layout = {
        "title": {
            "text": f"{p.name}: robustness per simulation<br><sub>{OPTIMIZER_NAMES[outcomes[0].optimizer]}, "
            f"{p.fidelity}, controller {p.controller}; below 0: falsified</sub>",
            "x": 0.01,
            "xanchor": "left",
        },
        "xaxis": {"title": {"text": "simulation (count)"}, "tickformat": "d", "rangemode": "tozero", "gridcolor": "#e5e5e5"},
        "yaxis": {
            "title": {"text": robustness_label(p)},
            "zeroline": True,
            "zerolinecolor": "#000",
            "zerolinewidth": 1.5,
            "gridcolor": "#e5e5e5",
        },
        "height": 460,
        "legend": {"orientation": "h", "y": -0.2},
        "plot_bgcolor": "#fff",
        "margin": {"l": 80, "r": 20, "t": 70, "b": 60},
    }
    top = max(o.evaluations for o in outcomes)
    layout["xaxis"]["dtick"] = max(1, int(np.ceil(top / 12)))
    return {"data": data, "layout": layout}


def space_figure(outcomes: Sequence[Outcome]) -> dict:
    p = outcomes[0].problem
    names = p.names
    every = [(o, e) for o in outcomes for e in o.history]
    rho = [float(e.robustness) for _, e in every]
    bound = max(1e-9, max(abs(min(rho)), abs(max(rho))))
    # a categorical axis (a smoother's names): each name at the middle of its share, as the PNG draws it
    x = [coordinate(p, names[0], e.params[names[0]]) for _, e in every]
    y = [coordinate(p, names[1], e.params[names[1]]) for _, e in every] if len(names) > 1 else [0.0] * len(every)
    hover = [
        f"seed {o.seed}, simulation {e.index}<br>"
        + "<br>".join(f"{parameter_label(k)} = {param_text(v)}" for k, v in e.params.items())
        for o, e in every
    ]
    data = [
        {
            "type": "scatter",
            "x": x,
            "y": y,
            "mode": "markers",
            "name": "samples (colour: robustness)",
            "marker": {
                "color": rho,
                "colorscale": "RdBu",
                "reversescale": True,
                "cmin": -bound,
                "cmax": bound,
                "size": 9,
                "line": {"width": 0.5, "color": "#444"},
                "colorbar": {"title": {"text": robustness_label(p), "side": "right"}},
            },
            "text": hover,
            "hovertemplate": "%{text}<br>robustness %{marker.color:.4g}<extra></extra>",
        }
    ]
    for o in outcomes:
        b = o.best
        data.append(
            {
                "type": "scatter",
                "x": [coordinate(p, names[0], b.params[names[0]])],
                "y": [coordinate(p, names[1], b.params[names[1]]) if len(names) > 1 else 0.0],
                "mode": "markers",
                "name": ("falsifying run" if o.falsified else "least robust run") + f", seed {o.seed}",
                "marker": {"symbol": "x" if o.falsified else "circle-open", "size": 18, "color": "#000", "line": {"width": 2}},
            }
        )
    more = f" (and {len(names) - 2} more axes, in the hover)" if len(names) > 2 else ""
    layout = {
        "title": {"text": f"{p.name}: the {len(every)} samples over the space{more}", "x": 0.01, "xanchor": "left"},
        "xaxis": {"title": {"text": parameter_label(names[0])}, "range": _padded(p.space[0]), "gridcolor": "#e5e5e5"},
        "yaxis": {
            "title": {"text": parameter_label(names[1]) if len(names) > 1 else ""},
            "range": _padded(p.space[1]) if len(names) > 1 else [-1, 1],
            "gridcolor": "#e5e5e5",
        },
        "height": 520,
        "legend": {"orientation": "h", "y": -0.18},
        "plot_bgcolor": "#fff",
        "margin": {"l": 80, "r": 20, "t": 60, "b": 60},
    }
    for key, name in zip(("xaxis", "yaxis"), names[:2]):
        choices = p.choices.get(name)
        if choices:  # one tick per name, at the middle of its share
            layout[key]["tickvals"] = [(i + 0.5) / len(choices) for i in range(len(choices))]
            layout[key]["ticktext"] = list(choices)
    return {"data": data, "layout": layout}


def _padded(axis) -> list[float]:
    _, lo, hi = axis
    pad = 0.03 * (hi - lo)
    return [lo - pad, hi + pad]


def write_falsify_report(target: str | Path, outcomes: Sequence[Outcome], records: Sequence[dict], command: str) -> Path:
    p = outcomes[0].problem
    chosen = min(outcomes, key=lambda o: o.best.robustness)
    run = best_run(chosen)
    worst = worst_moments(run)

    def fill(folder: ReportFolder) -> None:
        page = Page()
        searches = []
        for o, r in zip(outcomes, records):
            searches.append(
                {
                    "seed": o.seed,
                    "falsified": o.falsified,
                    "result": "FALSIFIED" if o.falsified else "cannot fail" if o.vacuous else "holds",
                    "evaluations": o.evaluations,
                    "robustness": f"{o.best.robustness:.4g}",
                    "scenario": ", ".join(f"{parameter_label(n)} = {param_text(o.best.params[n])}" for n in p.names),
                    "case": r["best"]["case"] or f"none: {o.vacuous}",
                }
            )
        n_false = sum(o.falsified for o in outcomes)
        folder.render(
            "falsify.html",
            "index.html",
            page,
            title=f"falsify {p.name}",
            command=command,
            verdict=n_false == 0,
            headline=f"{p.requirement.key}: falsified in {n_false} of {len(outcomes)} searches; "
            f"least robustness {chosen.best.robustness:.4g}",
            description=p.description,
            requirement=p.requirement.key,
            formula=p.requirement.formula,
            criterion=p.requirement.criterion,
            unit=robustness_unit(p),
            space=", ".join(
                f"{parameter_label(n)} in {{{', '.join(p.choices[n])}}}"
                if n in p.choices
                else f"{parameter_label(n)} in [{lo:g}, {hi:g}]"
                for n, lo, hi in p.space
            ),
            searches=searches,
            convergence_fig=page.add("convergence", convergence_figure(outcomes)),
            space_fig=page.add("space", space_figure(outcomes)),
            run=run_view(run, worst, page),
            falsified=chosen.falsified,
            run_seed=chosen.seed,
            run_index=chosen.best.index,
        )

    return build(target, fill, falsify_inputs(outcomes))
