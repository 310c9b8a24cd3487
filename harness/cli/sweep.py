"""`tfl-harness sweep FILE`: run a campaign (see harness.campaign) with a progress bar."""

from __future__ import annotations

from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from harness.campaign.report import write_sweep_report
from harness.campaign.spec import load_campaign
from harness.campaign.sweep import OUTPUTS, sweep
from harness.cases.kinds import CAMPAIGN
from harness.cases.levels import FIDELITY_LEVELS
from harness.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    JSON_OUT,
    MAX_PARALLEL,
    REPORT_HELP,
    REPORT_OUT,
    add_set_option,
    base_settings,
    check_folder_outputs,
    command_line,
    controller_name,
    library_file,
    output_folder,
    scheduler_address,
    varied_without_effect,
    warn_plant_without_effect,
    warn_without_effect,
    whole_number,
    worker_count,
)
from harness.errors import CaseError
from harness.output.report import console, plain, write_json


def register(sub) -> None:
    sweep = sub.add_parser(
        "sweep",
        help="run a campaign: every scenario of a sweep, its table, map and summary",
        description="Run a campaign: every scenario of its sweep on its levels, written into the output folder "
        "as a table (table.csv, table.parquet), a map (map.png) and a summary (summary.txt, summary.json); a rerun "
        "with the same --out resumes. Exit 0 when the campaign's expect holds on every run, 1 when it fails on one "
        "(or a run could not be made; the outputs are written either way), 2 on bad input.",
    )
    sweep.add_argument(
        "file", type=library_file(CAMPAIGN), help="a campaign YAML file, or a shipped campaign's name (tfl-harness list)"
    )
    sweep.add_argument(
        "--fidelity", nargs="+", choices=FIDELITY_LEVELS, metavar="LEVEL", help="levels to run (default: the campaign's)"
    )
    sweep.add_argument(
        "--controller",
        type=controller_name,
        metavar="NAME",
        help="the controller (as run's --controller; default: the campaign's)",
    )
    sweep.add_argument(
        "--out", metavar="DIR", type=output_folder, help="output folder (default: sweep-NAME); rerun with the same to resume"
    )
    sweep.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the rows as JSON to PATH ('-' for standard output)")
    sweep.add_argument(
        "--workers",
        type=worker_count,
        metavar="N",
        help=f"local Dask worker processes for the runs off the batch engine, up to {MAX_PARALLEL} (default: one per core)",
    )
    sweep.add_argument(
        "--threads",
        type=whole_number(1, MAX_PARALLEL),
        metavar="N",
        help=f"the batch engine's C threads, up to {MAX_PARALLEL} (default: one per core)",
    )
    sweep.add_argument(
        "--scheduler", metavar="ADDRESS", type=scheduler_address, help="an existing Dask scheduler, e.g. tcp://host:8786"
    )
    sweep.add_argument("--report", metavar="DIR", type=REPORT_OUT, help=REPORT_HELP)
    add_set_option(sweep, "the base case")
    sweep.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> int:
    campaign = load_campaign(args.file, args.overrides)
    out = Path(args.out) if args.out else Path(f"sweep-{campaign.name}")
    check_folder_outputs(args, out, OUTPUTS, [campaign.base_file] if campaign.base_file else [])
    screen = console(stderr=args.json == "-")
    axes = {axis.name: axis.values or () for axis in campaign.axes}  # a linspace is numbers, never a corner strategy
    warn_without_effect(screen, *base_settings(campaign.base, campaign.base_file, campaign.source, {"axes": axes}))
    levels = tuple(args.fidelity or campaign.fidelity)
    if campaign.base_file is None:  # an inline base is the campaign's own; a base file is a case written for its own levels
        warn_plant_without_effect(screen, campaign.source, campaign.base.get("plant"), levels, field="base.plant")
    for line in varied_without_effect(f"{campaign.source}: axes", campaign.axis_names, levels):
        screen.print(f"warning: {line}", markup=False, highlight=False, soft_wrap=True)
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
    if args.report:
        with screen.status("writing the report"):
            target = write_sweep_report(args.report, campaign, result, out, command=command_line("sweep"))
        screen.print(f"report written to {target}/index.html")
    counts = result.summary["expectation"]
    fails = sum(c["fails"] for c in counts.values())
    errored = sum(c["errors"] for c in counts.values())
    runs = sum(c["runs"] for c in counts.values())
    verdict = "FAIL" if fails or errored else "PASS"
    held = runs - fails - errored
    screen.print(plain(f"{verdict}: the campaign's expect holds on {held} of {runs} runs, fails on {fails}, {errored} errors"))
    # as pytest: 1 when any run fails the campaign's expect (or could not be made), 0 when all hold
    return EXIT_FAILED if fails or errored else EXIT_OK
