"""`tfl-harness falsify FILE`: search a scenario space for a run that violates a requirement.

Exit codes: 0 when no search falsified the requirement within its budget, 1 when one did (a
counterexample: the requirement does not hold everywhere), 2 on bad input.
"""

from __future__ import annotations

from pathlib import Path

from harness.cli.common import JSON_OUT, output_folder, whole_number


def cmd_falsify(args) -> int:
    from rich.progress import Progress

    from harness.falsify.problem import load_problem
    from harness.falsify.report import report_dict, results_table, summary_line, write_outputs
    from harness.falsify.search import check_space, falsify
    from harness.output.report import console, write_json

    problem = load_problem(args.file)
    check_space(problem)
    seed0 = problem.seed if args.seed is None else args.seed
    budget = args.budget or problem.budget
    out = console(stderr=args.json == "-")
    outcomes = []
    with Progress(console=out, transient=True) as progress:
        for seed in range(seed0, seed0 + args.repeat):
            task = progress.add_task(f"seed {seed}", total=budget)
            outcomes.append(falsify(problem, seed, budget, args.optimizer, progress=lambda e, task=task: progress.advance(task)))
            progress.remove_task(task)
    out_dir = Path(args.out)
    records = write_outputs(outcomes, out_dir)
    out.print(results_table(outcomes, records))
    out.print(summary_line(outcomes))
    if args.json:
        write_json(report_dict(outcomes, records, out_dir), args.json)
    return 1 if any(o.falsified for o in outcomes) else 0


def register(sub) -> None:
    from harness.falsify.search import OPTIMIZERS

    p = sub.add_parser("falsify", help="search a scenario space for a run that violates a requirement (STL robustness)")
    p.add_argument("file", help="a falsification YAML file")
    p.add_argument("--budget", type=whole_number(1), help="simulations at most per search (default: the file's)")
    p.add_argument("--seed", type=whole_number(0), help="seed of the (first) search (default: the file's)")
    p.add_argument("--repeat", type=whole_number(1), default=1, metavar="R", help="R searches, seeds S..S+R-1; ARCH-COMP figures")
    p.add_argument("--optimizer", choices=OPTIMIZERS, help="override the file's optimizer (random: the baseline)")
    p.add_argument(
        "--out",
        default="falsify-out",
        metavar="DIR",
        type=output_folder,
        help="folder for the case files and plots (default: falsify-out)",
    )
    p.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the result as JSON ('-' for standard output)")
    p.set_defaults(func=cmd_falsify)
