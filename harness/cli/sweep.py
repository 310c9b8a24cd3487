"""`tfl-harness sweep FILE`: run a campaign (see harness.campaign) with a progress bar."""

from __future__ import annotations

from pathlib import Path

from harness.backends import CONTROLLER_BACKENDS
from harness.cases.levels import FIDELITY_LEVELS
from harness.cli.common import JSON_OUT, output_folder, scheduler_address, whole_number


def register(sub) -> None:
    sweep = sub.add_parser("sweep", help="run a campaign: every scenario of a sweep, its table, map and summary")
    sweep.add_argument("file", help="a campaign YAML file (see campaigns/)")
    sweep.add_argument(
        "--fidelity", nargs="+", choices=FIDELITY_LEVELS, metavar="LEVEL", help="levels to run (default: the campaign's)"
    )
    sweep.add_argument("--controller", choices=CONTROLLER_BACKENDS, help="controller back-end (default: the campaign's)")
    sweep.add_argument(
        "--out", metavar="DIR", type=output_folder, help="output folder (default: sweep-NAME); rerun with the same to resume"
    )
    sweep.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the rows as JSON to PATH ('-' for standard output)")
    sweep.add_argument(
        "--workers",
        type=whole_number(1),
        metavar="N",
        help="local Dask worker processes for the runs off the batch engine (default: one per core)",
    )
    sweep.add_argument(
        "--threads", type=whole_number(1), metavar="N", help="the batch engine's C threads (default: one per core)"
    )
    sweep.add_argument(
        "--scheduler", metavar="ADDRESS", type=scheduler_address, help="an existing Dask scheduler, e.g. tcp://host:8786"
    )
    sweep.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from harness.campaign.spec import load_campaign
    from harness.campaign.sweep import sweep
    from harness.errors import CaseError
    from harness.output.report import console, write_json

    campaign = load_campaign(args.file)
    out = Path(args.out) if args.out else Path(f"sweep-{campaign.name}")
    if out.exists() and not out.is_dir():
        raise CaseError(str(out), None, "is a file, not an output folder")
    screen = console(stderr=args.json == "-")
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=screen, transient=not screen.is_terminal) as progress:
        task = progress.add_task(f"sweep {campaign.name}", total=None)

        def on_plan(total: int, done: int) -> None:
            progress.update(task, total=total, completed=done)

        result = sweep(
            campaign,
            out,
            fidelity=args.fidelity,
            controller=args.controller,
            workers=args.workers,
            threads=args.threads,
            scheduler=args.scheduler,
            on_row=lambda row: progress.advance(task),
            on_plan=on_plan,
        )
    errors = [r for r in result.rows if r.get("error")]
    if result.rows and len(errors) == len(result.rows):
        # nothing ran: the campaign itself is wrong (an axis name mistyped, a value out of range)
        raise CaseError(campaign.source, None, f"every scenario was refused; the first: {errors[0]['error']}")
    screen.print(result.summary_text, end="")
    if errors:
        screen.print(f"{len(errors)} runs with an error, the first: {errors[0]['error']}")
    screen.print(f"{len(result.rows)} rows; written to {out}/: {', '.join(p.name for p in result.files)}")
    if args.json:
        write_json(result.rows, args.json)
    return 0
