"""`tfl-harness sweep FILE`: run a campaign (see harness.campaign) with a progress bar."""

from __future__ import annotations

from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from harness.backends import CONTROLLER_BACKENDS
from harness.campaign.spec import load_campaign
from harness.campaign.sweep import OUTPUTS, sweep
from harness.cases.levels import FIDELITY_LEVELS
from harness.cli.common import JSON_OUT, check_folder_outputs, whole_number
from harness.errors import CaseError
from harness.output.report import console, write_json

#: The most worker processes or C threads a sweep starts (each C thread holds a chunk of runs, a few MB).
MAX_PARALLEL = 256


def register(sub) -> None:
    sweep = sub.add_parser("sweep", help="run a campaign: every scenario of a sweep, its table, map and summary")
    sweep.add_argument("file", help="a campaign YAML file (see campaigns/)")
    sweep.add_argument(
        "--fidelity", nargs="+", choices=FIDELITY_LEVELS, metavar="LEVEL", help="levels to run (default: the campaign's)"
    )
    sweep.add_argument("--controller", choices=CONTROLLER_BACKENDS, help="controller back-end (default: the campaign's)")
    sweep.add_argument("--out", metavar="DIR", help="output folder (default: sweep-NAME); rerun with the same to resume")
    sweep.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the rows as JSON to PATH ('-' for standard output)")
    sweep.add_argument(
        "--workers",
        type=whole_number(1, MAX_PARALLEL),
        metavar="N",
        help=f"local Dask worker processes for the runs off the batch engine, up to {MAX_PARALLEL} (default: one per core)",
    )
    sweep.add_argument(
        "--threads",
        type=whole_number(1, MAX_PARALLEL),
        metavar="N",
        help=f"the batch engine's C threads, up to {MAX_PARALLEL} (default: one per core)",
    )
    sweep.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    sweep.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> int:
    campaign = load_campaign(args.file)
    out = Path(args.out) if args.out else Path(f"sweep-{campaign.name}")
    check_folder_outputs(args, out, OUTPUTS, [campaign.base_file] if campaign.base_file else [])
    screen = console(stderr=args.json == "-")
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=screen, transient=not screen.is_terminal) as progress:
        task = progress.add_task(f"sweep {campaign.name}", total=None)

        def on_progress(completed: int, total: int) -> None:
            progress.update(task, total=total, completed=completed)

        result = sweep(
            campaign,
            out,
            fidelity=args.fidelity,
            controller=args.controller,
            workers=args.workers,
            threads=args.threads,
            scheduler=args.scheduler,
            on_progress=on_progress,
        )
    errors = [r for r in result.rows if r.get("error")]
    if result.rows and len(errors) == len(result.rows):
        # nothing ran: the campaign itself is wrong (an axis name mistyped, a value out of range)
        raise CaseError(campaign.source, None, f"every scenario was refused; the first: {errors[0]['error']}")
    screen.print(result.summary_text, end="")
    if errors:
        screen.print(f"{len(errors)} run{'s' if len(errors) > 1 else ''} with an error, the first: {errors[0]['error']}")
    screen.print(f"{len(result.rows)} rows; written to {out}/: {', '.join(p.name for p in result.files)}")
    if args.json:
        write_json(result.rows, args.json)
    return 0
