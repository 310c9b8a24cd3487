"""`tfl-harness ranges FILE`: a population's shares recomputed with each uncertain range's edges moved."""

from __future__ import annotations

from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from harness.atomic import write_text
from harness.campaign.folder import JOURNAL, META
from harness.cases.kinds import CASE
from harness.cases.levels import FIDELITY_LEVELS, STOCHASTIC_LEVELS
from harness.cli.common import (
    CONTROLLER_HELP,
    EXIT_OK,
    JSON_OUT,
    MAX_PARALLEL,
    check_folder_outputs,
    controller_name,
    library_file,
    output_folder,
    output_path,
    positive_float,
    whole_number,
    worker_count,
)
from harness.errors import HarnessError
from harness.output.report import console, plain, write_json
from harness.uncertainty.ranges import DEFAULT_SAMPLES, EDGE, EVERY, LATENCY_HIGH, markdown, study


def cmd_ranges(args) -> int:
    out = Path(args.out) if args.out else Path(f"ranges-{Path(args.file).stem}")
    if out.exists() and not out.is_dir():
        raise HarnessError(f"--out {out}: is a file; a folder is needed (it is created if missing)")
    check_folder_outputs(args, out, (JOURNAL, META))
    screen = console(stderr=args.json == "-")
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=screen, transient=not screen.is_terminal) as progress:
        task = progress.add_task("range study", total=None)
        result = study(
            args.file,
            out,
            fidelity=args.fidelity,
            controller=args.controller,
            samples=args.samples,
            edge=args.edge,
            latency_high=args.latency_high,
            expect_of=args.expect_of,
            workers=args.workers,
            on_progress=lambda done, total: progress.update(task, total=total, completed=done),
        )
    criterion = args.criterion or EVERY
    text = markdown(result, criterion)  # refuses an unknown --criterion before anything is printed
    first = result.shares[0][criterion]
    values = [(name, value) for name, per in first.by_value.items() for value in per]
    table = Table(title=plain(f"{result.case.name} on {result.fidelity}: {criterion}, {result.samples} robots per box"))
    for col in ("box", "ranges", "robots holding", "share (95 %)", *[f"{n} {v}" for n, v in values]):
        table.add_column(plain(col))
    for v, shares in zip(result.variants, result.shares):
        s = shares[criterion]
        low, high = s.interval
        per = [f"{k}/{n}" for k, n in (s.by_value[name][value] for name, value in values)]
        table.add_row(
            plain(v.label),
            plain(v.change),
            f"{s.holds} of {s.robots}",
            f"{100 * s.fraction:.0f} % [{100 * low:.0f}, {100 * high:.0f}]",
            *per,
        )
    screen.print(table)
    screen.print(f"{len(result.rows)} runs ({len(result.variants)} boxes x {result.samples} robots); journal in {out}/")
    if args.markdown:
        write_text(args.markdown, text)
    if args.json:
        write_json(result.as_dict(), args.json)
    return EXIT_OK


def register(sub) -> None:
    p = sub.add_parser(
        "ranges",
        help="what a population's verdict rests on: each criterion's share with each uncertain range's edges moved",
        description="Run the case's population (plant.uncertain) on its own box and on boxes with one edge of one "
        "range moved by --edge of its width (in and out), and the latency's high edge at --latency-high; give each "
        "criterion's share of the robots per box, with a 95 %% Wilson interval, and per value of each categorical "
        "parameter (the smoother). Every box draws the same Sobol' points. The runs are a campaign: a rerun with "
        "the same --out resumes. Exit 0 when the study is made, 2 on bad input.",
    )
    p.add_argument(
        "file", type=library_file(CASE), help="a case YAML file with plant.uncertain, or a shipped case's name (tfl-harness list)"
    )
    p.add_argument(
        "--samples",
        type=whole_number(1, 1024),
        default=DEFAULT_SAMPLES,
        metavar="N",
        help=f"robots per box (default {DEFAULT_SAMPLES}; a power of two keeps the Sobol' points balanced)",
    )
    p.add_argument(
        "--edge",
        type=positive_float,
        default=EDGE,
        metavar="F",
        help=f"how far an edge moves, a share of its range's width (default {EDGE:g})",
    )
    p.add_argument(
        "--latency-high",
        type=positive_float,
        default=LATENCY_HIGH,
        metavar="S",
        help=f"the latency's high edge of one more box, s (default {LATENCY_HIGH:g})",
    )
    p.add_argument("--criterion", metavar="NAME", help=f"the criterion of the table (default: {EVERY}; the JSON has them all)")
    p.add_argument("--fidelity", choices=STOCHASTIC_LEVELS, default=STOCHASTIC_LEVELS[0], help="the level (default: %(default)s)")
    p.add_argument(
        "--expect-of",
        choices=FIDELITY_LEVELS,
        metavar="LEVEL",
        help="judge every robot by this level's expectation (mujoco: the bounds of the robot as it comes) "
        "instead of --fidelity's own (default)",
    )
    p.add_argument("--controller", type=controller_name, help=CONTROLLER_HELP)
    p.add_argument("--out", type=output_folder, metavar="DIR", help="the runs' journal (default: ranges-NAME)")
    p.add_argument(
        "--workers", type=worker_count, metavar="N", help=f"Dask worker processes, up to {MAX_PARALLEL} (default: one per core)"
    )
    p.add_argument("--markdown", type=output_path(".md"), metavar="PATH", help="write the table as Markdown")
    p.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write every box's shares as JSON ('-' for standard output)")
    p.set_defaults(func=cmd_ranges)
