"""A sensitivity analysis's outputs: its table, a bar chart per criterion, its JSON and CSV.

Files in the output folder (besides the campaign's journal `rows.jsonl` and `campaign.json`):
`indices.json` (`Analysis.as_dict`), `indices.csv` (one row per criterion, quantity and
parameter), `design.csv` (every run: its parameters, each criterion's margin), and
`<criterion>.png`: the criterion's indices, its margin left and its verdict right.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
from rich.table import Table

from harness.atomic import atomic_path, write_text
from harness.output.report import value_text
from harness.uncertainty.sensitivity import CONFIDENCE, Analysis, Indices, file_name

METHOD_TEXT = {
    "sobol": "Sobol' indices (Saltelli): S1 first order, ST total",
    "morris": "Morris elementary effects: mu* mean absolute effect, sigma its spread",
}


def _pm(value: float, conf: float) -> str:
    return f"{value:.2f} \u00b1 {conf:.2f}"


def indices_table(analysis: Analysis) -> Table:
    """criterion | holds on | parameter | the indices of its margin | of its verdict."""
    a = analysis
    title = f"{a.case.name} [{a.fidelity}]: {METHOD_TEXT[a.method]}, {len(a.rows)} runs, {CONFIDENCE:.0%} intervals"
    table = Table(title=title)
    if a.method == "sobol":
        columns = ("criterion", "holds on", "parameter", "margin S1", "margin ST", "verdict S1", "verdict ST")
    else:
        columns = ("criterion", "holds on", "parameter", "margin mu*", "margin sigma", "verdict mu*", "verdict sigma")
    for col in columns:
        table.add_column(col)
    for name, per in a.indices.items():
        for i, parameter in enumerate(a.names):
            cells = []
            for quantity in ("margin", "verdict"):
                ind = per[quantity]
                if ind.constant:
                    cells += ["constant", "-"] if i == 0 else ["", ""]
                elif a.method == "sobol":
                    cells += [_pm(ind.first[i], ind.first_conf[i]), _pm(ind.total[i], ind.total_conf[i])]
                else:
                    cells += [f"{ind.mu_star[i]:.3g} \u00b1 {ind.mu_star_conf[i]:.2g}", f"{ind.sigma[i]:.3g}"]
            first = i == 0
            table.add_row(name if first else "", f"{a.holding[name]:.1%}" if first else "", parameter, *cells)
        table.add_section()
    return table


#: Fewer runs than this on either side of a verdict, and its indices say little (an indicator's
#: variance rests on those few runs): the summary says so instead of ranking.
FEW_RUNS = 10
#: A ranking is said only when the top parameter's index exceeds twice its interval's half-width.
RESOLVED = 0.5


def deciding_text(analysis: Analysis) -> str:
    """One line per criterion that does not hold on every run: the parameters that decide it."""
    lines = []
    n = len(analysis.rows)
    for name, per in analysis.indices.items():
        verdict = per["verdict"]
        if verdict.constant:
            continue
        failing = round((1.0 - analysis.holding[name]) * n)
        if min(failing, n - failing) < FEW_RUNS:
            lines.append(
                f"{name} holds on {n - failing} of {n} runs: too few on one side for its verdict's indices "
                f"(see design.csv for those runs; its margin's indices still apply)"
            )
            continue
        ranked = verdict.ranking()
        key = verdict.total if analysis.method == "sobol" else verdict.mu_star
        conf = verdict.total_conf if analysis.method == "sobol" else verdict.mu_star_conf
        top = analysis.names.index(ranked[0])
        if not conf[top] < RESOLVED * key[top]:
            lines.append(
                f"{name} holds on {analysis.holding[name]:.1%} of the runs; its verdict's indices are not resolved "
                f"({ranked[0]}: {key[top]:.2f} \u00b1 {conf[top]:.2f}): more --samples"
            )
            continue
        shown = ", ".join(f"{n} ({key[analysis.names.index(n)]:.2f})" for n in ranked[:3])
        what = "ST" if analysis.method == "sobol" else "mu*"
        lines.append(f"{name} holds on {analysis.holding[name]:.1%} of the runs; its verdict is decided by {shown} ({what})")
    return "\n".join(lines)


def indices_csv(analysis: Analysis) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    sobol = analysis.method == "sobol"
    writer.writerow(
        [
            "criterion",
            "quantity",
            "parameter",
            *(("S1", "S1_conf", "ST", "ST_conf") if sobol else ("mu_star", "mu_star_conf", "sigma")),
        ]
    )
    for name, per in analysis.indices.items():
        for quantity, ind in per.items():
            for i, parameter in enumerate(analysis.names):
                if ind.constant:
                    writer.writerow([name, quantity, parameter, *([""] * (4 if sobol else 3))])
                elif sobol:
                    writer.writerow([name, quantity, parameter, ind.first[i], ind.first_conf[i], ind.total[i], ind.total_conf[i]])
                else:
                    writer.writerow([name, quantity, parameter, ind.mu_star[i], ind.mu_star_conf[i], ind.sigma[i]])
    return buffer.getvalue()


def design_csv(analysis: Analysis) -> str:
    """Every run of the design: its index, noise seed, parameters and each criterion's margin."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    names = list(analysis.indices)
    writer.writerow(["index", "seed", *analysis.names, "directions", *(f"margin.{n}" for n in names)])
    for row in analysis.rows:
        margins = {c["name"]: c["margin"] for c in row["criteria"]}
        params = [value_text(row["params"][f"plant.{p}"]) for p in analysis.names]
        writer.writerow([row["index"], row.get("seed"), *params, row.get("directions"), *(repr(margins[n]) for n in names)])
    return buffer.getvalue()


def _panel(ax, analysis: Analysis, ind: Indices, title: str, verdict: bool = False) -> None:
    names = analysis.names
    x = np.arange(len(names))
    ax.set_title(title, fontsize=10)
    ax.set_xticks(x, names, rotation=20, ha="right", fontsize=8)
    if ind.constant:
        ax.text(
            0.5,
            0.5,
            (f"it {'holds' if ind.mean > 0.5 else 'fails'} on every run" if verdict else f"{ind.mean:.4g} on every run")
            + ":\nno parameter moves it",
            ha="center",
            va="center",
            transform=ax.transAxes,
        )
        ax.set_yticks([])
        return
    if analysis.method == "sobol":
        w = 0.38
        ax.bar(x - w / 2, ind.first, w, yerr=ind.first_conf, capsize=3, label="S1 (first order)", color="#4c72b0")
        ax.bar(x + w / 2, ind.total, w, yerr=ind.total_conf, capsize=3, label="ST (total)", color="#dd8452")
        low, high = -0.25, 1.25  # a share of the variance: an estimate beyond these is noise, marked
        ax.set_ylim(low, high)
        for i, (a, b) in enumerate(zip(ind.first, ind.total)):
            if max(a, b) > high or min(a, b) < low:
                ax.annotate("off scale", (i, high - 0.08), ha="center", fontsize=7, color="#555555")
        ax.axhline(0.0, color="black", lw=0.6)
        ax.set_ylabel("share of the variance")
    else:
        ax.bar(x, ind.mu_star, 0.5, yerr=ind.mu_star_conf, capsize=3, label="mu* (mean |effect|)", color="#4c72b0")
        ax.plot(x, ind.sigma, "D", color="#c44e52", label="sigma (interaction, curvature)")
        ax.set_ylabel("effect on the quantity")
    ax.legend(fontsize=8, loc="best", framealpha=0.8)
    ax.grid(axis="y", alpha=0.3)


def draw_chart(analysis: Analysis, criterion: str, path: Path) -> None:
    """A criterion's chart: the indices of its margin (left) and of its verdict (right)."""
    import matplotlib  # heavy (0.3-0.5 s): imported only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per = analysis.indices[criterion]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    unit = "robustness" if criterion.startswith("stl.") else "margin"
    _panel(axes[0], analysis, per["margin"], f"its {unit} (mean {per['margin'].mean:.3g}, sd {per['margin'].std:.3g})")
    _panel(axes[1], analysis, per["verdict"], f"its verdict (holds on {analysis.holding[criterion]:.1%} of the runs)", True)
    method = "Sobol' (Saltelli)" if analysis.method == "sobol" else "Morris"
    fig.suptitle(
        f"{analysis.case.name} [{analysis.fidelity}]: {criterion}, {method}, {len(analysis.rows)} runs, "
        f"{CONFIDENCE:.0%} intervals",
        fontsize=11,
    )
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def write_outputs(analysis: Analysis, out: Path, charts: bool = True) -> list[Path]:
    """Write the analysis's files into `out`; the paths written."""
    out = Path(out)
    files = [out / "indices.json", out / "indices.csv", out / "design.csv"]
    write_text(files[0], json.dumps(analysis.as_dict(), indent=2) + "\n")
    write_text(files[1], indices_csv(analysis))
    write_text(files[2], design_csv(analysis))
    if charts:
        for name in analysis.indices:
            path = out / f"{file_name(name)}.png"
            draw_chart(analysis, name, path)
            files.append(path)
    return files
