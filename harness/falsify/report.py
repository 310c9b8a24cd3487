"""What a falsification leaves behind: the scenario as a ready case file, the convergence
plot, the JSON, the terminal table, and the folder's `manifest.json` (`harness.provenance`)."""

from __future__ import annotations

import os
import textwrap
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rich.table import Table

from harness.atomic import atomic_path
from harness.backends import fmu_files
from harness.cases.levels import MUJOCO_LEVELS
from harness.cases.loader import load_case
from harness.cases.parameters import label as parameter_label
from harness.core.signals import UNITS as signal_units
from harness.errors import CaseError
from harness.falsify.problem import param_text
from harness.falsify.search import Journal, Outcome, summarize
from harness.provenance import MANIFEST, mjcf_model, write_manifest
from harness.provenance import inputs as provenance_inputs
from harness.requirements.explain import formula_signals
from harness.sim.runner import run_case

OPTIMIZER_NAMES = {"cma": "CMA-ES (cma package)", "random": "uniform random sampling"}


def _case_schema() -> Path:
    return Path(str(resources.files("harness.cases").joinpath("schema/case.schema.json")))


def _number(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else repr(value)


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


#: The unit of each criterion's margin (its robustness) by name; an STL formula's is its signals'.
CRITERION_UNITS = {
    "goal_reached": "m",
    "max_deviation": "m",
    "max_path_distance": "m",
    "waypoints": "m",
    "time_to_goal": "s",
}
#: Units of the signals a formula compares (physical ones only: counts give no unit).
SIGNAL_UNITS = signal_units


def robustness_unit(problem) -> str:
    """The unit of the requirement's robustness: a criterion's own (m, s), or that of the signals an
    STL formula compares when they share one ("" when they do not, or are counts)."""
    req = problem.requirement
    if req.criterion in CRITERION_UNITS:
        return CRITERION_UNITS[req.criterion]
    if req.criterion.startswith("direction["):
        return "m"
    if req.formula:
        try:
            period = float((problem.base.get("controller") or {}).get("period", 0.01))
            names = formula_signals(req.formula, period)
        except Exception:  # noqa: BLE001 - a label only: the search itself reported a bad formula
            return ""
        units = {SIGNAL_UNITS.get(n, "") for n in names}
        return units.pop() if len(units) == 1 else ""
    return ""


def robustness_label(problem) -> str:
    unit = robustness_unit(problem)
    return f"robustness of {problem.requirement.key}" + (f" ({unit})" if unit else " (the compared signals' units)")


def plot_convergence(outcomes: Sequence[Outcome], target: Path, best_run=None) -> None:
    """Three panels: robustness per simulation (dots) and the least so far (line), one colour per
    seed, on a linear axis in the requirement's unit with whole-number simulation ticks; the
    samples over the space's first two axes, coloured by robustness, the least robust ringed
    (a cross where it falsifies); and the least robust run (`best_run`, a runner.RunResult of the
    first search's best scenario) on its path."""
    import matplotlib  # heavy (0.3-0.5 s): imported only when a figure is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy (0.3-0.5 s): imported only when a figure is drawn
    from matplotlib.colors import TwoSlopeNorm  # heavy (0.3-0.5 s): imported only when a figure is drawn
    from matplotlib.ticker import MaxNLocator  # heavy (0.3-0.5 s): imported only when a figure is drawn

    panels = 3 if best_run is not None else 2
    fig, axes = plt.subplots(1, panels, figsize=(6.2 * panels, 5.0), squeeze=False)
    ax, ax_s = axes[0][0], axes[0][1]
    palette = plt.get_cmap("tab10" if len(outcomes) <= 10 else "tab20")
    p = outcomes[0].problem
    for i, o in enumerate(outcomes):
        color = palette(i % palette.N)
        n = np.arange(1, o.evaluations + 1)
        rho = np.array([e.robustness for e in o.history])
        ax.plot(n, rho, ".", color=color, ms=5, alpha=0.5)
        label = f"seed {o.seed}: " + (
            f"falsified at simulation {o.evaluations}" if o.falsified else f"holds, least {o.best.robustness:.3g}"
        )
        ax.step(n, np.minimum.accumulate(rho), where="post", color=color, lw=1.6, label=label)
        if o.falsified:
            ax.plot(o.evaluations, rho[-1], "x", color=color, ms=10, mew=2.2)
    ax.axhline(0.0, color="k", lw=0.9)
    ax.text(0.01, 0.01, "below 0: falsified", transform=ax.get_yaxis_transform(), fontsize=8, va="bottom", color="0.3")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlim(0.5, max(o.evaluations for o in outcomes) + 0.5)
    ax.set_xlabel("simulation (count)")
    ax.set_ylabel(robustness_label(p))
    ax.set_title(
        f"robustness per simulation (dots) and least so far (line)\n{OPTIMIZER_NAMES[outcomes[0].optimizer]}", fontsize=9
    )
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=7, ncol=2 if len(outcomes) > 5 else 1, loc="best")
    # the samples over the space
    names = p.names
    every = [e for o in outcomes for e in o.history]
    rho_all = np.array([e.robustness for e in every])
    xs = np.array([coordinate(p, names[0], e.params[names[0]]) for e in every], dtype=float)
    ys = np.array([coordinate(p, names[1], e.params[names[1]]) for e in every]) if len(names) > 1 else np.zeros(len(every))
    low, high = float(rho_all.min()), float(rho_all.max())
    norm = TwoSlopeNorm(vcenter=0.0, vmin=min(low, -1e-9), vmax=max(high, 1e-9))
    sc = ax_s.scatter(xs, ys, c=rho_all, cmap="RdBu", norm=norm, s=22, edgecolors="0.3", linewidths=0.3)
    cbar = fig.colorbar(sc, ax=ax_s)
    cbar.set_label(robustness_label(p), fontsize=8)
    for o in outcomes:
        b = o.best
        bx = coordinate(p, names[0], b.params[names[0]])
        by = coordinate(p, names[1], b.params[names[1]]) if len(names) > 1 else 0.0
        marker = "X" if o.falsified else "o"
        ax_s.plot(
            bx,
            by,
            marker,
            ms=13,
            mfc="none" if not o.falsified else "k",
            mec="k",
            mew=1.8,
            label=("falsifying run" if o.falsified else "least robust run") + (f", seed {o.seed}" if len(outcomes) > 1 else ""),
            clip_on=False,
            zorder=5,
        )
    (_, xlo, xhi) = p.space[0]
    ax_s.set_xlim(xlo, xhi)
    ax_s.set_xlabel(_axis_words(p.space[0][0]))
    _category_ticks(p, names[0], ax_s.set_xticks)
    if len(names) > 1:
        ax_s.set_ylim(p.space[1][1], p.space[1][2])
        ax_s.set_ylabel(_axis_words(p.space[1][0]))
        _category_ticks(p, names[1], ax_s.set_yticks)
    else:
        ax_s.set_yticks([])
    more = f" (and {len(names) - 2} more axes)" if len(names) > 2 else ""
    ax_s.set_title(f"the {len(every)} samples over the space{more}, by robustness", fontsize=9)
    ax_s.legend(fontsize=7, loc="best")
    if best_run is not None:
        _draw_best_run(axes[0][2], outcomes[0], best_run)
    verdict = "falsified" if any(o.falsified for o in outcomes) else "not falsified"
    fig.suptitle(f"{p.name}: {p.requirement.key} on {p.fidelity}, controller {p.controller}: {verdict}", fontsize=11)
    fig.tight_layout()
    try:
        with atomic_path(target) as tmp:
            fig.savefig(tmp, dpi=110)
    finally:
        plt.close(fig)


def _axis_words(name: str) -> str:
    return parameter_label(name)


def coordinate(problem, name: str, value) -> float:
    """Where `value` of axis `name` sits on the samples' plot: a number as it is, a category at
    the middle of its share of the unit axis (`Problem.params`)."""
    choices = problem.choices.get(name)
    if choices is None:
        return float(value)
    return (choices.index(value) + 0.5) / len(choices)


def _category_ticks(problem, name: str, set_ticks) -> None:
    """A categorical axis's ticks: one per name, at the middle of its share."""
    choices = problem.choices.get(name)
    if choices:
        set_ticks([(i + 0.5) / len(choices) for i in range(len(choices))], list(choices))


def _draw_best_run(ax, outcome: Outcome, run) -> None:
    """The least robust scenario's run on its path: planned path, switch circles, trajectory."""
    import matplotlib.pyplot as plt  # heavy (0.3-0.5 s): imported only when a figure is drawn

    case = run.case
    px, py = [q[0] for q in case.path], [q[1] for q in case.path]
    ax.plot(px, py, "k--", lw=1.2, label="planned path")
    r = case.controller.switch_radius
    for i, (x, y) in enumerate(case.path):
        ax.add_patch(plt.Circle((x, y), r, fill=False, ec="0.5", lw=0.8, ls=":"))
        ax.annotate(f"p{i}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7, color="0.3")
    tr = run.trajectory
    ax.plot(
        tr.x,
        tr.y,
        color="tab:red" if outcome.falsified else "tab:blue",
        lw=1.8,
        label=f"{'falsifying' if outcome.falsified else 'least robust'} run: "
        + ", ".join(s.direction for s in run.metrics.segments),
    )
    ax.plot(tr.x[0], tr.y[0], "o", color="tab:green", ms=7, label="start")
    ax.plot(tr.x[-1], tr.y[-1], "x", color="k", ms=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.4, alpha=0.6)
    here = ", ".join(f"{_axis_words(n).split(' (')[0]} {param_text(outcome.best.params[n], 3)}" for n in outcome.problem.names)
    here = "\n".join(textwrap.wrap(here, 70))  # a robot's five parameters do not fit on one line over the panel
    ax.set_title(f"simulation {outcome.best.index}: robustness {outcome.best.robustness:.3g}\n{here}", fontsize=8)
    ax.legend(fontsize=7, loc="best")


def best_run(outcome: Outcome):
    """The least robust scenario of `outcome` run again (the scalar engine: the same run as the search's)."""
    p = outcome.problem
    return run_case(outcome.best.scenario.case, p.fidelity, p.controller)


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


def output_names(problem, seeds: Sequence[int]) -> list[str]:
    """The files `write_outputs` may write into its folder for searches of `problem` at `seeds`."""
    names = [f"{problem.name}_seed{seed}{suffix}" for seed in seeds for suffix in (".yaml", ".png")]
    return names + ([f"{problem.name}_convergence.png"] if len(seeds) > 1 else []) + [MANIFEST]


def falsify_inputs(outcomes: Sequence[Outcome]) -> list[tuple[str, Any]]:
    """The (role, path) inputs of the searches for a manifest: the spec, its base case, the MJCF
    model on a MuJoCo level, the FMUs the runs loaded."""
    out: list[tuple[str, Any]] = []
    for o in outcomes:
        p = o.problem
        out += [("falsification spec", p.source), ("base case", p.base_file)]
        if p.fidelity in MUJOCO_LEVELS:
            out.append(("mjcf", mjcf_model()))
        if o.best.scenario.case is not None:
            out += [("fmu", f) for f in fmu_files(o.best.scenario.case, p.controller)]
    return out


def write_outputs(outcomes: Sequence[Outcome], out_dir: Path) -> list[dict[str, Any]]:
    """Each search's case file and plot into `out_dir` (and one plot of all seeds for several),
    then the folder's manifest (the files of other searches there kept, as they are shared
    folders); the JSON objects of the searches, with the paths written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    records = []
    for o in outcomes:
        stem = f"{o.problem.name}_seed{o.seed}"
        case_file = out_dir / f"{stem}.yaml"
        plot_file = out_dir / f"{stem}.png"
        vacuous = write_case(o, case_file, out_dir)
        plot_convergence([o], plot_file, best_run(o))
        records.append(outcome_dict(o, None if vacuous else case_file, plot_file))
    if len(outcomes) > 1:
        plot_convergence(outcomes, out_dir / f"{outcomes[0].problem.name}_convergence.png")
    if outcomes:
        problem = outcomes[0].problem
        names = [*output_names(problem, [o.seed for o in outcomes]), Journal.file_name(problem)]
        write_manifest(out_dir, names, provenance_inputs(falsify_inputs(outcomes)), keep=True)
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
        here = ", ".join(f"{n.rsplit('.', 1)[-1]}={param_text(o.best.params[n])}" for n in p.names)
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
