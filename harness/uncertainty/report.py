"""A sensitivity analysis's outputs: its table, a bar chart per criterion, its JSON and CSV.

Files in the output folder (besides the campaign's journal `rows.jsonl` and `campaign.json`):
`indices.json` (`Analysis.as_dict`), `indices.csv` (one row per criterion, quantity and
parameter), `design.csv` (every run: its parameters, each criterion's margin), and
`conditional.csv` (per criterion, quantity, parameter and bin: the output's mean there),
`convergence.png` (Sobol': the widest total-index interval at each stage of the design), and
`<criterion>.png`: the criterion's indices, its margin left and its verdict right; last
`manifest.json` (`harness.provenance`: every file's SHA-256, the case's, the MJCF model's and the
FMUs', the versions, the time), rewritten whole when a rerun resumes.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
from rich.table import Table

from harness.atomic import atomic_path, write_text
from harness.backends import fmu_files
from harness.campaign.folder import JOURNAL, META
from harness.cases.levels import MUJOCO_LEVELS
from harness.output.report import value_text
from harness.provenance import inputs as provenance_inputs
from harness.provenance import mjcf_model, write_manifest
from harness.uncertainty.sensitivity import CONFIDENCE, FEW_RUNS, Analysis, Indices, file_name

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
                elif not a.given(name, quantity):
                    cells += [_not_given(a, name, quantity), "-"] if i == 0 else ["", ""]
                elif a.method == "sobol":
                    cells += [_pm(ind.first[i], ind.first_conf[i]), _pm(ind.total[i], ind.total_conf[i])]
                else:
                    cells += [f"{ind.mu_star[i]:.3g} \u00b1 {ind.mu_star_conf[i]:.2g}", f"{ind.sigma[i]:.3g}"]
            first = i == 0
            table.add_row(name if first else "", f"{a.holding[name]:.1%}" if first else "", parameter, *cells)
        table.add_section()
    return table


def _not_given(analysis: Analysis, criterion: str, quantity: str) -> str:
    """Why an output's indices are not given, in a table cell."""
    kind = analysis.kinds[criterion][quantity]
    if quantity == "verdict" and kind == "two-valued":
        return "too few runs"
    return kind


#: Ranked parameters a `decided by:` line shows.
SHOWN = 3
_STATUS_TEXT = {
    "resolved": "resolved",
    "tentative": "tentative: the intervals overlap, their order is not known",
    "not resolved": "not resolved: the top interval is wider than its value, more --samples",
}


def _interval(value: float, low: float, high: float) -> str:
    return f"{value:.2f} [{low:.2f}, {high:.2f}]"


def binned_text(table: dict) -> str:
    """The first-order shares from binned means that stand out of their null, and the rest."""
    if not table:
        return "first order from binned means: not given (the design's independent points never change it)"
    above = [(n, t) for n, t in table.items() if t["interval"][0] > t["null"]]
    above.sort(key=lambda kv: -kv[1]["first_order"])
    null = max(t["null"] for t in table.values())
    shown = ", ".join(f"{n} {_interval(t['first_order'], *t['interval'])}" for n, t in above) or "none"
    rest = [n for n in table if n not in dict(above)]
    explained = sum(t["first_order"] for _, t in above)
    text = f"first order from binned means: {shown}"
    if rest:
        text += f"; within the null (below {null:.2f}): {', '.join(rest)}"
    return text + f"; about {max(0.0, 1.0 - explained):.0%} of the variance is interaction or noise"


def deciding_text(analysis: Analysis) -> str:
    """Per criterion that does not hold on every run: how often it holds, what decides it as far as
    the design can tell (`resolved`, `tentative`, `not resolved`), the first-order shares from
    binned means, and what is not given of its margin."""
    lines = []
    n = len(analysis.rows)
    what = "total Sobol' index ST" if analysis.method == "sobol" else "Morris mu*"
    for name in analysis.indices:
        decision = analysis.decision(name)
        if decision is None:
            continue
        holds = round(analysis.holding[name] * n)
        lines.append(f"{name} holds on {holds} of {n} runs ({analysis.holding[name]:.1%})")
        if not decision["ranking"]:
            lines.append(
                f"  decided by: not resolved: {min(holds, n - holds)} runs on one side, too few for its verdict's "
                f"indices (at least {FEW_RUNS}); see design.csv for those runs"
            )
        else:
            ranked = ", ".join(f"{r['parameter']} {_interval(r['value'], *r['interval'])}" for r in decision["ranking"][:SHOWN])
            status = _STATUS_TEXT[decision["status"]]
            lines.append(f"  decided by ({what} of its verdict, {CONFIDENCE:.0%} intervals): {ranked}: {status}")
        if "verdict" in analysis.conditional.get(name, {}):
            lines.append(f"  {binned_text(analysis.conditional[name]['verdict'])}")
        margin = analysis.margin_decision(name)
        if margin is not None:
            ranked = ", ".join(f"{r['parameter']} {_interval(r['value'], *r['interval'])}" for r in margin["ranking"][:SHOWN])
            lines.append(f"  its margin's indices ({what}): {ranked}: {_STATUS_TEXT[margin['status']]}")
        kind = analysis.kinds[name]["margin"]
        if kind != "continuous" and kind != "constant":
            lines.append(f"  its margin is {kind}: no indices of it are given (its conditional table: conditional.csv)")
    if analysis.method == "sobol" and analysis.stages:
        last = analysis.stages[-1]
        state = "reached" if analysis.converged else "not reached: the budget (--samples) ended the design"
        lines.append(
            f"design: base sample {last.samples} ({last.runs} runs), widest total-index interval {last.width:.2f} "
            f"against a target of {analysis.target_width:.2f}: {state}"
        )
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


def conditional_csv(analysis: Analysis) -> str:
    """Per criterion, quantity, parameter and bin: the runs there and the output's mean (a verdict's:
    the share it holds on), with the parameter's first-order share from the binned means."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["criterion", "quantity", "parameter", "bin", "runs", "mean", "first_order", "low", "high", "null"])
    for name, per in analysis.conditional.items():
        for quantity, table in per.items():
            for parameter, t in table.items():
                for b in t["bins"]:
                    writer.writerow(
                        [name, quantity, parameter, b["bin"], b["runs"], b["mean"], t["first_order"], *t["interval"], t["null"]]
                    )
    return buffer.getvalue()


def draw_convergence(analysis: Analysis, path: Path) -> None:
    """The widest total-index interval of each criterion's given outputs at each stage of the design."""
    import matplotlib  # heavy (0.3-0.5 s): imported only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.4))
    sizes = [s.samples for s in analysis.stages]
    series: dict[str, list[float]] = {}
    for i, stage in enumerate(analysis.stages):
        for name, per in stage.widest.items():
            for quantity, half in per.items():
                series.setdefault(f"{name} ({quantity})", [float("nan")] * len(sizes))[i] = 2.0 * half
    for label, widths in series.items():
        ax.plot(sizes, widths, "o-", label=label)
    ax.axhline(analysis.target_width, color="black", lw=0.8, ls="--", label=f"target {analysis.target_width:.2f}")
    ax.set_xscale("log", base=2)
    ax.set_xticks(sizes, [str(n) for n in sizes])
    ax.set_xlabel("base sample N (runs: N (d + 2))")
    ax.set_ylabel(f"widest {CONFIDENCE:.0%} interval of a total index")
    if not series:
        ax.text(0.5, 0.5, "no output's indices are given", ha="center", va="center", transform=ax.transAxes)
    else:
        ax.legend(fontsize=7, loc="upper right", framealpha=0.8)
    ax.grid(alpha=0.3)
    state = "reached" if analysis.converged else "not reached"
    ax.set_title(f"{analysis.case.name} [{analysis.fidelity}]: convergence of the Sobol' design (target {state})", fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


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
    files = [out / "indices.json", out / "indices.csv", out / "design.csv", out / "conditional.csv"]
    write_text(files[0], json.dumps(analysis.as_dict(), indent=2) + "\n")
    write_text(files[1], indices_csv(analysis))
    write_text(files[2], design_csv(analysis))
    write_text(files[3], conditional_csv(analysis))
    if charts and analysis.method == "sobol":
        files.append(out / "convergence.png")
        draw_convergence(analysis, files[-1])
    if charts:
        for name in analysis.indices:
            path = out / f"{file_name(name)}.png"
            draw_chart(analysis, name, path)
            files.append(path)
    a = analysis
    entries = [("case", a.case.source), ("mjcf", mjcf_model() if a.fidelity in MUJOCO_LEVELS else None)]
    entries += [("fmu", f) for f in fmu_files(a.case, a.controller)]
    names = [JOURNAL, META, *(p.name for p in files)]
    files.append(write_manifest(out, names, provenance_inputs(entries)))
    return files
