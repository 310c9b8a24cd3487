"""`tfl-harness falsify FILE`: search a scenario space for a run that violates a requirement.

Exit codes: 0 when no search falsified the requirement within its budget, 1 when one did (a
counterexample: the requirement does not hold everywhere), 2 on bad input.

On a MuJoCo level the runs go to local Dask worker processes (`--workers`, default one per
core), a batch at a time (CMA-ES's population; the random search's points, one per worker).
Every evaluation is journalled in the output folder: a rerun with the same `--out` resumes.
"""

from __future__ import annotations

import os
from contextlib import nullcontext
from pathlib import Path

from rich.progress import Progress

from harness.cases.kinds import FALSIFICATION
from harness.cases.levels import MUJOCO_LEVELS
from harness.cli.common import (
    JSON_OUT,
    MAX_PARALLEL,
    REPORT_HELP,
    REPORT_OUT,
    add_set_option,
    base_settings,
    check_folder_outputs,
    command_line,
    library_file,
    output_folder,
    varied_without_effect,
    warn_without_effect,
    whole_number,
    worker_count,
)
from harness.falsify.html import write_falsify_report
from harness.falsify.problem import load_problem
from harness.falsify.report import output_names, report_dict, results_table, summary_line, write_outputs
from harness.falsify.search import MAX_BUDGET, MAX_REPEAT, OPTIMIZERS, Journal, check_space, falsify
from harness.output.report import console, write_json
from harness.sim.cluster import DaskRuns


def cmd_falsify(args) -> int:
    problem = load_problem(args.file, args.overrides)
    check_space(problem)
    seed0 = problem.seed if args.seed is None else args.seed
    budget = args.budget or problem.budget
    out_dir = Path(args.out)
    names = [*output_names(problem, range(seed0, seed0 + args.repeat)), Journal.file_name(problem)]
    check_folder_outputs(args, out_dir, names, [Path(problem.base_file)])
    out = console(stderr=args.json == "-")
    varied = {"fixed": {k: (v,) for k, v in (problem.fixed or {}).items()}, "space": {name: () for name in problem.names}}
    warn_without_effect(out, *base_settings(problem.base, problem.base_file, problem.source, varied))
    for line in varied_without_effect(f"{problem.source}: fixed", problem.fixed or {}, (problem.fidelity,)):
        out.print(f"warning: {line}", markup=False, highlight=False, soft_wrap=True)
    outcomes = []
    spread = problem.fidelity in MUJOCO_LEVELS
    workers = args.workers or os.cpu_count() or 1
    journal = Journal(problem, out_dir)
    try:
        with DaskRuns(workers) if spread else nullcontext() as executor, Progress(console=out, transient=True) as progress:
            for seed in range(seed0, seed0 + args.repeat):
                task = progress.add_task(f"seed {seed}", total=budget)
                outcomes.append(
                    falsify(
                        problem,
                        seed,
                        budget,
                        args.optimizer,
                        progress=lambda e, task=task: progress.advance(task),
                        executor=executor,
                        journal=journal,
                        batch=workers if spread else 1,
                    )
                )
                progress.remove_task(task)
    finally:
        journal.close()
    records = write_outputs(outcomes, out_dir)
    out.print(results_table(outcomes, records))
    out.print(summary_line(outcomes))
    if args.json:
        write_json(report_dict(outcomes, records, out_dir), args.json)
    if args.report:
        with out.status("writing the report"):
            target = write_falsify_report(args.report, outcomes, records, command_line("falsify"))
        out.print(f"report written to {target}/index.html")
    return 1 if any(o.falsified for o in outcomes) else 0


def register(sub) -> None:
    p = sub.add_parser(
        "falsify",
        help="search a scenario space for a run that violates a requirement (STL robustness)",
        description="Search a falsification spec's scenario space for a run that violates its requirement "
        "(robustness below 0), with CMA-ES or uniform random sampling; the least robust scenario is written as "
        "a ready case file, with a convergence plot, into --out. Exit 1 when the requirement was falsified, 0 "
        "when no search falsified it within its budget, 2 on bad input.",
    )
    p.add_argument(
        "file",
        type=library_file(FALSIFICATION),
        help="a falsification YAML file, or a shipped falsification spec's name (tfl-harness list)",
    )
    p.add_argument(
        "--budget",
        type=whole_number(1, MAX_BUDGET),
        help=f"simulations at most per search, up to {MAX_BUDGET:,} (default: the file's)",
    )
    p.add_argument("--seed", type=whole_number(0), help="seed of the (first) search (default: the file's)")
    p.add_argument(
        "--repeat",
        type=whole_number(1, MAX_REPEAT),
        default=1,
        metavar="R",
        help=f"R searches (up to {MAX_REPEAT:,}), seeds S..S+R-1; ARCH-COMP figures",
    )
    p.add_argument("--optimizer", choices=OPTIMIZERS, help="override the file's optimizer (random: the baseline)")
    p.add_argument(
        "--out",
        default="falsify-out",
        metavar="DIR",
        type=output_folder,
        help="folder for the case files and plots (default: falsify-out)",
    )
    p.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the result as JSON ('-' for standard output)")
    p.add_argument("--report", metavar="DIR", type=REPORT_OUT, help=REPORT_HELP)
    p.add_argument(
        "--workers",
        type=worker_count,
        metavar="N",
        help=f"on a MuJoCo level, local Dask worker processes for the runs, up to {MAX_PARALLEL} (default: one per core)",
    )
    add_set_option(p, "the base case")
    p.set_defaults(func=cmd_falsify)
