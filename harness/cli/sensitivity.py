"""`tfl-harness sensitivity FILE`: which uncertain plant parameter decides each verdict (SALib)."""

from __future__ import annotations

from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from harness.campaign.folder import JOURNAL, META
from harness.cases.kinds import CASE
from harness.cases.levels import MUJOCO_LEVELS
from harness.cases.loader import load_case
from harness.cli.common import (
    CONTROLLER_HELP,
    EXIT_OK,
    JSON_OUT,
    MAX_PARALLEL,
    add_set_option,
    check_folder_outputs,
    controller_name,
    library_file,
    output_folder,
    positive_float,
    same_file,
    warn_plant_without_effect,
    whole_number,
    worker_count,
)
from harness.errors import HarnessError
from harness.output.report import console, write_json
from harness.provenance import MANIFEST
from harness.uncertainty.report import deciding_text, indices_table, write_outputs
from harness.uncertainty.sensitivity import (
    CONFIDENCE,
    DEFAULT_SAMPLES,
    MAX_SAMPLES,
    METHODS,
    START_SAMPLES,
    TARGET_WIDTH,
    check_budget,
    noise_seeds,
    runs_needed,
    sensitivity,
)

#: The files the command writes into --out besides the journal and each criterion's chart.
FIXED_FILES = ("indices.json", "indices.csv", "design.csv", "conditional.csv", "convergence.png", MANIFEST)


def cmd_sensitivity(args) -> int:
    samples = args.samples or DEFAULT_SAMPLES[args.method]
    check_budget(args.method, samples)
    out = Path(args.out) if args.out else Path(f"sensitivity-{Path(args.file).stem}")
    if out.exists() and not out.is_dir():
        raise HarnessError(f"--out {out}: is a file; a folder is needed (it is created if missing)")
    check_folder_outputs(args, out, (*FIXED_FILES, JOURNAL, META))
    if args.json and args.json != "-" and same_file(Path(args.json).parent, out) and args.json.endswith(".png"):
        raise HarnessError(f"--json {args.json}: a chart's name in the --out folder (each criterion's chart is <criterion>.png)")
    screen = console(stderr=args.json == "-")
    plant = load_case(args.file).plant  # its uncertain keys are the design's (refused there); the others warned of here
    fixed = {key: value for key, value in plant.items() if key not in ("uncertain", "samples", "sample_seed")}
    warn_plant_without_effect(screen, args.file, fixed, (args.fidelity,))
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=screen, transient=not screen.is_terminal) as progress:
        task = progress.add_task(f"sensitivity ({args.method})", total=None)
        analysis = sensitivity(
            args.file,
            out,
            fidelity=args.fidelity,
            controller=args.controller,
            method=args.method,
            samples=samples,
            target_width=args.target_width,
            workers=args.workers,
            overrides=args.overrides,
            on_progress=lambda done, total: progress.update(task, total=total, completed=done),
        )
    d = len(analysis.names)
    files = write_outputs(analysis, out)
    screen.print(indices_table(analysis))
    text = deciding_text(analysis)
    if text:
        screen.print(text)
    screen.print(
        f"{len(analysis.rows)} runs ({args.method}: {runs_needed(args.method, analysis.samples, d) // analysis.samples} "
        f"x {analysis.samples}"
        + (f", each on the seeds {seeds[0]}-{seeds[-1]}" if len(seeds := noise_seeds(analysis.case)) > 1 else "")
        + "); "
        f"written to {out}/: {', '.join(p.name for p in files)}"
    )
    if args.json:
        write_json(analysis.as_dict(), args.json)
    return EXIT_OK


def register(sub) -> None:
    p = sub.add_parser(
        "sensitivity",
        help="global sensitivity of each criterion to the case's uncertain plant parameters (plant.uncertain)",
        description="Run a design over the case's uncertain plant parameters (plant.uncertain) on a MuJoCo level and "
        "give, for every criterion's margin and verdict, the global sensitivity index of each parameter (SALib), "
        "with a table and a chart per criterion in --out. The runs are a campaign: a rerun with the same --out "
        "resumes. Exit 0 when the analysis is made, 2 on bad input.",
    )
    p.add_argument(
        "file", type=library_file(CASE), help="a case YAML file with plant.uncertain, or a shipped case's name (tfl-harness list)"
    )
    p.add_argument(
        "--method",
        choices=METHODS,
        default="sobol",
        help="sobol: Sobol' indices by Saltelli's scheme, N (d + 2) runs; morris: elementary effects, r (d + 1) runs, "
        "a screening for a small budget (default: sobol)",
    )
    p.add_argument(
        "--samples",
        type=whole_number(2, MAX_SAMPLES),
        metavar="N",
        help=f"the budget: Sobol' base sample N, a power of two (default {DEFAULT_SAMPLES['sobol']}; the design starts "
        f"at {START_SAMPLES} and doubles until --target-width or N), or Morris trajectories "
        f"(default {DEFAULT_SAMPLES['morris']})",
    )
    p.add_argument(
        "--target-width",
        type=positive_float,
        default=TARGET_WIDTH,
        metavar="W",
        help=f"Sobol': stop growing the design once every total index's {CONFIDENCE * 100:.0f} %% interval is narrower than W "
        f"(default {TARGET_WIDTH})",
    )
    p.add_argument(
        "--fidelity",
        choices=MUJOCO_LEVELS,
        default="mujoco-field",
        help="the level every run is on (default: mujoco-field)",
    )
    p.add_argument("--controller", type=controller_name, metavar="NAME", help=CONTROLLER_HELP)
    p.add_argument(
        "--out",
        metavar="DIR",
        type=output_folder,
        help="output folder (default: sensitivity-NAME); rerun with the same to resume",
    )
    p.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the indices as JSON to PATH ('-' for standard output)")
    p.add_argument(
        "--workers",
        type=worker_count,
        metavar="N",
        help=f"local Dask worker processes, up to {MAX_PARALLEL} (default: one per core)",
    )
    add_set_option(p)
    p.set_defaults(func=cmd_sensitivity)
