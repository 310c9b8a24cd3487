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

from harness.cases.levels import MUJOCO_LEVELS
from harness.cli.common import JSON_OUT, whole_number
from harness.errors import CaseError
from harness.falsify.problem import load_problem
from harness.falsify.report import report_dict, results_table, summary_line, write_outputs
from harness.falsify.search import OPTIMIZERS, Journal, check_space, falsify
from harness.output.report import console, write_json
from harness.sim.cluster import DaskRuns


def cmd_falsify(args) -> int:
    problem = load_problem(args.file)
    check_space(problem)
    seed0 = problem.seed if args.seed is None else args.seed
    budget = args.budget or problem.budget
    out = console(stderr=args.json == "-")
    out_dir = Path(args.out)
    if out_dir.exists() and not out_dir.is_dir():
        raise CaseError(str(out_dir), None, "is a file, not an output folder")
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
    return 1 if any(o.falsified for o in outcomes) else 0


def register(sub) -> None:
    p = sub.add_parser("falsify", help="search a scenario space for a run that violates a requirement (STL robustness)")
    p.add_argument("file", help="a falsification YAML file")
    p.add_argument("--budget", type=whole_number(1), help="simulations at most per search (default: the file's)")
    p.add_argument("--seed", type=whole_number(0), help="seed of the (first) search (default: the file's)")
    p.add_argument("--repeat", type=whole_number(1), default=1, metavar="R", help="R searches, seeds S..S+R-1; ARCH-COMP figures")
    p.add_argument("--optimizer", choices=OPTIMIZERS, help="override the file's optimizer (random: the baseline)")
    p.add_argument(
        "--out", default="falsify-out", metavar="DIR", help="folder for the case files and plots (default: falsify-out)"
    )
    p.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the result as JSON ('-' for standard output)")
    p.add_argument(
        "--workers",
        type=whole_number(1),
        metavar="N",
        help="on a MuJoCo level, local Dask worker processes for the runs (default: one per core)",
    )
    p.set_defaults(func=cmd_falsify)
