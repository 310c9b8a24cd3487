"""`tfl-harness step-study [DIR]`: the MuJoCo levels' verdicts at other physics steps (calculation verification)."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from harness.analysis.step_study import STEPS, StepRow, study_case, summary
from harness.atomic import write_text
from harness.cases.levels import MUJOCO_LEVELS, PHYSICS_STEP
from harness.cases.loader import load_case
from harness.cli.common import EXIT_FAILED, EXIT_OK, JSON_OUT, MAX_PARALLEL, keyword_expression, output_path, worker_count
from harness.errors import CaseError
from harness.output.report import console, plain, write_json
from harness.paths import data_path
from harness.sim.suite import load_suite


def _steps(text: str) -> float:
    """An argparse type: a physics step in s, within (0, 0.01]."""
    import argparse

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not 0.0 < value <= 0.01:
        raise argparse.ArgumentTypeError(f"expected a step > 0 and <= 0.01 s, got {text}")
    return value


def _study(args: tuple[str, tuple[float, ...], tuple[str, ...]]) -> list[StepRow]:
    source, steps, levels = args
    return study_case(load_case(source), steps, levels)


def _change(s: dict) -> str:
    """The largest margin change of a step and where it is."""
    at = s["largest_margin_change_at"]
    return f"{s['largest_margin_change']:.3g}" + (f" ({at})" if at else "")


def markdown(rows: list[StepRow], steps: tuple[float, ...]) -> str:
    """The summary as a Markdown table (docs/field-model.md's step study)."""
    lines = [
        "| physics step | runs | same verdicts as 1 ms | largest margin change (its own unit) | "
        "largest distance at equal times | verdicts changed |",
        "|---|---|---|---|---|---|",
    ]
    for step, s in summary(rows).items():
        changed = "; ".join(s["changed"]) or "none"
        ref = " (the model's)" if step == PHYSICS_STEP else ""
        lines.append(
            f"| {step * 1000:g} ms{ref} | {s['runs'] - s['errors']} | {s['same_verdicts']} | "
            f"{_change(s)} | {s['largest_distance']:.3g} m | {changed} |"
        )
    return "\n".join(lines) + "\n"


def cmd_step_study(args) -> int:
    directory = Path(args.dir) if args.dir else data_path("test_cases")
    suite = load_suite(directory)
    steps = tuple(sorted(set(args.steps or STEPS) | {PHYSICS_STEP}))
    levels = tuple(args.fidelity or MUJOCO_LEVELS)
    cases = [c for c in suite.cases if any(f in levels for f in c.fidelity)]
    if args.keyword is not None:
        cases = [c for c in cases if args.keyword.matches({c.name, *c.fidelity})]
    if not cases:
        raise CaseError(
            str(directory), None, "holds no case on the chosen MuJoCo levels" + (" selected by -k" if args.keyword else "")
        )
    out = console(stderr=args.json == "-")
    rows: list[StepRow] = []
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    jobs = [(c.source, steps, levels) for c in cases]
    with Progress(*columns, console=out, transient=not out.is_terminal) as progress:
        task = progress.add_task("step study", total=len(jobs))
        if (args.workers or 1) > 1:
            with ProcessPoolExecutor(max_workers=args.workers) as pool:
                for done in pool.map(_study, jobs):
                    rows += done
                    progress.advance(task)
        else:
            for job in jobs:
                rows += _study(job)
                progress.advance(task)
    table = Table(
        title=plain(f"step study of {directory}: {len(cases)} cases on {', '.join(levels)}, against {PHYSICS_STEP * 1000:g} ms")
    )
    for col in ("physics step", "runs", "same verdicts", "largest margin change", "largest distance (m)", "verdicts changed"):
        table.add_column(col)
    for step, s in summary(rows).items():
        table.add_row(
            f"{step * 1000:g} ms",
            str(s["runs"] - s["errors"]),
            str(s["same_verdicts"]),
            plain(_change(s)),
            f"{s['largest_distance']:.3g}",
            plain("; ".join(s["changed"]) or "none"),
        )
    out.print(table)
    for r in rows:
        if r.error:
            out.print(plain(f"error: {r.case} [{r.fidelity}] at {r.step * 1000:g} ms: {r.error}"))
    if args.markdown:
        write_text(args.markdown, markdown(rows, steps))
    if args.json:
        write_json(
            {"steps": list(steps), "summary": {str(k): v for k, v in summary(rows).items()}, "runs": [r.as_dict() for r in rows]},
            args.json,
        )
    changed = any(r.changed or r.error for r in rows)
    return EXIT_FAILED if changed else EXIT_OK


def register(sub) -> None:
    p = sub.add_parser(
        "step-study",
        help="calculation verification: every case's MuJoCo verdicts at other physics steps (0.5, 1, 2 ms)",
        description="Run each case of DIR (default: the shipped library) on the MuJoCo levels it lists at each "
        "physics step (its nominal robot: a population's robots are left out) and compare each run with the one "
        "at the model's 1 ms: the same verdicts? how far do the margins and the trajectory move? "
        "Exit 0 when every verdict is the same at every step, 1 when one changes or a run fails, 2 on bad input.",
    )
    p.add_argument("dir", nargs="?", help="a folder of case files (default: the shipped test_cases/)")
    p.add_argument("--steps", nargs="+", type=_steps, metavar="S", help="physics steps in s (default: 0.0005 0.001 0.002)")
    p.add_argument("--fidelity", nargs="+", choices=MUJOCO_LEVELS, help="the MuJoCo levels (default: all three)")
    p.add_argument("-k", dest="keyword", type=keyword_expression, metavar="EXPR", help="only the cases whose name matches EXPR")
    p.add_argument("--workers", type=worker_count, metavar="N", help=f"processes, up to {MAX_PARALLEL} (default 1)")
    p.add_argument("--markdown", type=output_path(".md"), metavar="PATH", help="write the summary as a Markdown table")
    p.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write every run's comparison as JSON ('-' for standard output)")
    p.set_defaults(func=cmd_step_study)
