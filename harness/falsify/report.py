"""What a falsification leaves behind: the scenario as a ready case file, the convergence
plot, the JSON, the terminal table."""

from __future__ import annotations

import os
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rich.table import Table

from harness.atomic import atomic_path
from harness.cases.loader import load_case
from harness.errors import CaseError
from harness.falsify.search import Outcome, summarize

OPTIMIZER_NAMES = {"cma": "CMA-ES (cma package)", "random": "uniform random sampling"}


def _case_schema() -> Path:
    return Path(str(resources.files("harness.cases").joinpath("schema/case.schema.json")))


def _number(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else repr(value)


def _short(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def case_text(outcome: Outcome, out_dir: Path) -> str:
    """The least robust scenario of `outcome` as a case file, with how it was found."""
    p, best = outcome.problem, outcome.best
    data = dict(best.scenario.data)
    key = p.requirement.key
    verdict = "falsified" if outcome.falsified else "NOT falsified: the least robust scenario found"
    data["description"] = f"Found by falsification of requirement {key} ({p.source}, seed {outcome.seed}): " + (
        "the requirement fails here." if outcome.falsified else "the closest call; the requirement holds."
    )
    schema_file, folder = _case_schema().resolve(), out_dir.resolve()
    inside = os.path.commonpath([schema_file, folder]) != os.path.sep
    schema = os.path.relpath(schema_file, folder) if inside else str(schema_file)
    space = p.space_text()
    here = ", ".join(f"{n} = {_number(best.params[n])}" for n in p.names)
    lines = [
        f"# yaml-language-server: $schema={schema}",
        f"# Written by `tfl-harness falsify {p.source} --seed {outcome.seed} --budget {outcome.budget}"
        f" --optimizer {outcome.optimizer}`, not by hand:",
        f"# {OPTIMIZER_NAMES[outcome.optimizer]} on {p.fidelity}, simulation {best.index} of {outcome.evaluations}"
        f" run (budget {outcome.budget}): robustness of {key} = {best.robustness:.6g}, {verdict}.",
        f"# Space searched around {os.path.normpath(p.base_file)}: {space}"
        + (f"; fixed: {dict(p.fixed)}" if p.fixed else "")
        + ".",
        f"# This scenario: {here} (full precision below: it reruns to the same robustness).",
        "# The expectation is the requirement alone, as the base case states it.",
    ]
    body = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110, allow_unicode=True)
    return "\n".join(lines) + "\n" + body


def plot_convergence(outcomes: Sequence[Outcome], target: Path) -> None:
    """Robustness per simulation (dots) and the least so far (line), one colour per seed."""
    import matplotlib  # heavy (0.3-0.5 s): imported only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy (0.3-0.5 s): imported only when a figure is drawn

    fig, ax = plt.subplots(figsize=(8, 4.5))
    palette = plt.get_cmap("tab10" if len(outcomes) <= 10 else "tab20")
    for i, o in enumerate(outcomes):
        color = palette(i % palette.N)
        n = np.arange(1, o.evaluations + 1)
        rho = np.array([e.robustness for e in o.history])
        ax.plot(n, rho, ".", color=color, ms=4, alpha=0.45)
        label = f"seed {o.seed}: " + (f"falsified at {o.evaluations}" if o.falsified else f"min {o.best.robustness:.3g}")
        ax.step(n, np.minimum.accumulate(rho), where="post", color=color, lw=1.5, label=label)
        if o.falsified:
            ax.plot(o.evaluations, rho[-1], "x", color=color, ms=9, mew=2)
    ax.axhline(0.0, color="k", lw=0.8)
    every = np.array([e.robustness for o in outcomes for e in o.history])
    scale = "linear"
    if every.min() < 0.0:
        # Negative robustness can be orders of magnitude beyond the positive: symmetric log,
        # linear within a thousandth of the largest magnitude.
        scale = "symlog"
        ax.set_yscale("symlog", linthresh=max(1e-9, 1e-3 * float(np.max(np.abs(every)))))
    p = outcomes[0].problem
    ax.set_xlabel("simulation")
    ax.set_ylabel(f"robustness of {p.requirement.key}" + (" (symlog)" if scale == "symlog" else ""))
    ax.set_title(f"{p.name}: {OPTIMIZER_NAMES[outcomes[0].optimizer]}, {p.fidelity}; below 0: falsified")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=7, ncol=2 if len(outcomes) > 5 else 1, loc="best")
    fig.tight_layout()
    try:
        with atomic_path(target) as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)


def write_case(outcome: Outcome, case_file: Path, out_dir: Path) -> str | None:
    """Write the least robust scenario of `outcome` to `case_file` if `load_case` accepts it;
    else, when the loader refuses it because its requirement cannot fail there, write nothing
    (and remove an older file of that name) and return the loader's reason. Any other refusal
    is the falsifier's bug: RuntimeError."""
    with atomic_path(case_file) as tmp:
        tmp.write_text(case_text(outcome, out_dir), encoding="utf-8")
        try:
            load_case(tmp)
            return None
        except CaseError as exc:
            reason = f"{exc.field}: {exc.message}"
            if reason != outcome.vacuous:
                raise RuntimeError(f"the falsifier wrote {case_file}, a case the loader refuses: {exc}") from exc
    case_file.unlink(missing_ok=True)  # atomic_path left the target alone: not an older run's case
    return reason


def write_outputs(outcomes: Sequence[Outcome], out_dir: Path) -> list[dict[str, Any]]:
    """Each search's case file and plot into `out_dir` (and one plot of all seeds for several);
    the JSON objects of the searches, with the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    records = []
    for o in outcomes:
        stem = f"{o.problem.name}_seed{o.seed}"
        case_file = out_dir / f"{stem}.yaml"
        plot_file = out_dir / f"{stem}.png"
        vacuous = write_case(o, case_file, out_dir)
        plot_convergence([o], plot_file)
        records.append(outcome_dict(o, None if vacuous else case_file, plot_file))
    if len(outcomes) > 1:
        plot_convergence(outcomes, out_dir / f"{outcomes[0].problem.name}_convergence.png")
    return records


def outcome_dict(o: Outcome, case_file: Path | None = None, plot_file: Path | None = None) -> dict[str, Any]:
    p, best = o.problem, o.best
    return {
        "name": p.name,
        "source": p.source,
        "optimizer": o.optimizer,
        "seed": o.seed,
        "budget": o.budget,
        "fidelity": p.fidelity,
        "controller": p.controller,
        "requirement": p.requirement.as_dict(),
        "falsified": o.falsified,
        "min_robustness": best.robustness,
        "evaluations": o.evaluations,
        "restarts": o.restarts,
        # The loader's reason the requirement cannot fail on the least robust scenario (no case
        # written), or None; and on how many of the scenarios evaluated it cannot.
        "vacuous": o.vacuous,
        "vacuous_evaluations": o.vacuous_evaluations,
        "best": {
            "evaluation": best.index,
            "params": best.params,
            "robustness": best.robustness,
            "case": None if case_file is None else str(case_file),
            "plot": None if plot_file is None else str(plot_file),
        },
        "history": [e.as_dict() for e in o.history],
    }


def report_dict(outcomes: Sequence[Outcome], records: list[dict[str, Any]], out_dir: Path) -> dict[str, Any]:
    """One search: its object. Several: the ARCH-COMP figures, and every search."""
    if len(outcomes) == 1:
        return records[0]
    return {
        "name": outcomes[0].problem.name,
        "optimizer": outcomes[0].optimizer,
        "seeds": [o.seed for o in outcomes],
        **summarize(list(outcomes)).as_dict(),
        "plot": str(out_dir / f"{outcomes[0].problem.name}_convergence.png"),
        "runs": records,
    }


def results_table(outcomes: Sequence[Outcome], records: list[dict[str, Any]]):
    p = outcomes[0].problem
    table = Table(title=f"falsify {p.name}: {p.requirement.key} by {OPTIMIZER_NAMES[outcomes[0].optimizer]} on {p.fidelity}")
    for col in ("seed", "result", "simulations", "min robustness", "scenario", "case written"):
        table.add_column(col)
    for o, r in zip(outcomes, records):
        here = ", ".join(f"{n.rsplit('.', 1)[-1]}={_short(o.best.params[n])}" for n in p.names)
        table.add_row(
            str(o.seed),
            "FALSIFIED" if o.falsified else "cannot fail" if o.vacuous else "holds",
            str(o.evaluations),
            f"{o.best.robustness:.4g}",
            here,
            f"none: vacuous: {o.vacuous}" if o.vacuous else str(r["best"]["case"]),
        )
    return table


def summary_line(outcomes: Sequence[Outcome]) -> str:
    s = summarize(list(outcomes))
    sims = "-" if s.median_simulations is None else f"mean {s.mean_simulations:.1f}, median {s.median_simulations:g}"
    line = (
        f"falsified in {s.falsified} of {s.runs} searches (rate {s.rate:.2f}); simulations to falsify: {sims}; "
        f"least robustness {s.min_robustness:.4g}"
    )
    vacuous = [o for o in outcomes if o.vacuous]
    if vacuous:
        seeds = ("seed " if len(vacuous) == 1 else "seeds ") + ", ".join(str(o.seed) for o in vacuous)
        line += f"; the requirement cannot fail on the closest-call scenario of {seeds} (no case written): {vacuous[0].vacuous}"
    return line
