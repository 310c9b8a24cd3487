"""`tfl-harness run`, `compare` and `suite`: one case, one case on every level, a folder of cases."""

from __future__ import annotations

import contextlib
import json
import sys
import tempfile
import time
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from harness.analysis.compare import compare_results
from harness.backends import PLANTS
from harness.campaign.workers import SuiteWorkers
from harness.cases.kinds import CASE
from harness.cases.levels import FIDELITY_LEVELS
from harness.cases.loader import SHIPPED_CASES, load_case
from harness.cli.common import (
    CONTROLLER_HELP,
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    JSON_OUT,
    MAX_PARALLEL,
    PLOT_OUT,
    REPORT_HELP,
    REPORT_OUT,
    add_set_option,
    command_line,
    controller_name,
    keyword_expression,
    library_file,
    output_path,
    warn_controller_without_effect,
    warn_plant_without_effect,
    warn_without_effect,
    whole_number,
    worker_count,
)
from harness.errors import CaseError, HarnessError, one_line
from harness.output.html import write_runs_report
from harness.output.junit import write_junit
from harness.output.plots import plot_overlay, plot_runs
from harness.output.report import (
    closing_lines,
    comparison_table,
    console,
    criteria_table,
    fmt,
    plain,
    reported_table,
    samples_table,
    seeds_table,
    segments_table,
    shown_member,
    summary_table,
    write_json,
    write_trajectory,
)
from harness.sim import population
from harness.sim.cluster import DaskRuns
from harness.sim.diagnose import run_dict, worst_moments
from harness.sim.runner import run_case
from harness.sim.suite import BAD_INPUT, failed_runs, levels_of, load_suite, run_suite, skip_note, suite_jobs


def worst_of_row(row) -> dict:
    """The worst moments a suite row carries (its criteria's `worst`), by criterion name."""
    return {c["name"]: c.get("worst") for c in row.get("criteria", [])}


def _warn_gains(case, out, levels) -> None:
    """The case's warnings: gains that break condition (22), settings without effect on the levels it runs on."""
    problem = case.controller.condition_22_violation()
    if problem:
        out.print(f"warning: {case.source}: controller: {problem}")
    warn_without_effect(out, [(case.source, "controller", case.controller_keys)], (case.controller.corner,))
    warn_plant_without_effect(out, case.source, case.plant, levels)
    warn_controller_without_effect(out, case.source, case.controller_keys, levels)


def _progress(out) -> Progress:
    """A progress bar with the count and the time left (kept on a terminal, gone from logs)."""
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn())
    return Progress(*columns, console=out, transient=not out.is_terminal)


def _runs_with_progress(out, case, levels, controller, observers_of=lambda level: (), executor=None, plant="python") -> list:
    """Each level's run of `case`, with a bar over the levels and one over a population's members."""
    with _progress(out) as progress:
        task = progress.add_task(f"{case.name}", total=len(levels))
        results = []
        for level in levels:
            progress.update(task, description=f"{case.name}: fidelity {level}")
            members = None

            def member_done(done: int, total: int, level=level) -> None:
                nonlocal members
                if members is None:
                    kind = "robots" if population.robots_of(case, level) else "seeds"
                    members = progress.add_task(f"  {level}: {kind}", total=total)
                progress.update(members, completed=done)

            results.append(
                run_case(case, level, controller, observers_of(level), executor=executor, on_member=member_done, plant=plant)
            )
            if members is not None:
                progress.remove_task(members)
            progress.advance(task)
    return results


def cmd_run(args) -> int:
    case = load_case(args.file, args.overrides)
    if args.video and args.plant != "python":
        raise CaseError("--video", None, "renders the harness's own MuJoCo plant: give it without --plant")
    if args.video:  # refused before anything runs: a wrong suffix or level, or no OpenGL
        from harness.output.video import check_target  # imports MuJoCo (and fails without OpenGL): only --video needs it

        check_target(args.video, args.fidelity, case.fidelity)
    out = console(stderr=args.json == "-")
    _warn_gains(case, out, levels_of(case, args.fidelity))
    recorder = shown = None
    if args.video:  # the frames are kept during the run the table reports: one simulation
        from harness.output.video import FrameRecorder, video_level  # see check_target above

        recorder, shown = FrameRecorder(case), video_level(args.fidelity, case.fidelity)
    levels = levels_of(case, args.fidelity)
    spread = any(population.robots_of(case, level) for level in levels) and args.workers
    with DaskRuns(args.workers) if spread else contextlib.nullcontext() as executor:  # a population's robots on Dask workers
        results = _runs_with_progress(
            out,
            case,
            levels,
            args.controller,
            lambda level: [recorder] if level == shown else (),
            executor=executor,
            plant=args.plant,
        )
    worst = [worst_moments(r) for r in results]
    for result, w in zip(results, worst):
        out.print(criteria_table(result, w))
        if result.population:
            out.print(seeds_table(result))
        if result.samples:
            out.print(samples_table(result))
        if result.reported:
            out.print(reported_table(result))
        out.print(segments_table(result))
    if args.json:
        write_json([run_dict(r, w) for r, w in zip(results, worst)], args.json)
    if args.trajectory:
        write_trajectory(results, args.trajectory)
        out.print(f"trajectory written to {args.trajectory}")
    if args.plot:
        plot_runs(case, results, args.plot)
        out.print(f"plot written to {args.plot}")
    media = {}
    if recorder is not None:
        with _progress(out) as progress:
            task = progress.add_task(f"rendering the video of fidelity {shown}", total=len(recorder.frames))
            recorder.write(case, args.video, progress=lambda done, total: progress.update(task, completed=done))
        out.print(f"video written to {args.video}")
        if args.report:
            with tempfile.TemporaryDirectory() as tmp:
                j = list(levels).index(shown)
                media[j] = {"video": args.video, "stills": recorder.stills(_still_times(results[j], worst[j]), tmp)}
                _run_report(args, case, results, worst, media)
    elif args.report:
        _run_report(args, case, results, worst, media)
    for line in closing_lines(results):
        out.print(plain(line))
    return EXIT_OK if all(r.passed for r in results) else EXIT_FAILED


def _still_times(result, worst) -> list[float]:
    """Stills of a video: the start, the worst moment of the first failing criterion (or of the
    tightest one), and the end."""
    chosen = sorted(result.criteria, key=lambda c: (c.passed, c.margin))
    middle = next((worst[c.name]["t"] for c in chosen if worst.get(c.name)), 0.5 * float(result.trajectory.t[-1]))
    return [0.0, middle, float(result.trajectory.t[-1])]


def _run_report(args, case, results, worst, media) -> None:
    target = write_runs_report(
        args.report,
        results,
        worst,
        title=f"run {case.name}",
        command=command_line("run"),
        media=media,
        plant=args.plant,
    )
    console(stderr=args.json == "-").print(f"report written to {target}/index.html")


def _first_member(result) -> str:
    """'mujoco-field: robot 0 of 8' (or 'seed 0 of 5'): whose run a population's row shows."""
    return f"{result.fidelity}: {shown_member(result)} of {len(result.samples) or len(result.population)}"


def cmd_compare(args) -> int:
    """`tfl-harness compare FILE [--plot PATH.png] [--json PATH]`: exit 0 when every level meets its expectation."""
    case = load_case(args.file, args.overrides)
    out = console(stderr=args.json == "-")
    _warn_gains(case, out, FIDELITY_LEVELS)
    results = _runs_with_progress(out, case, FIDELITY_LEVELS, args.controller, plant=args.plant)
    rows = compare_results(results)
    table = comparison_table(case, rows)
    members = [_first_member(r) for r in results if r.samples or r.population]
    if members:  # a population's trajectory is its first member's; its expectation the population's
        table.caption = f"directions, goal and distances of one member ({'; '.join(members)}); expectation: the population's"
    out.print(table)
    for row in rows:
        if row.changes_outcome:
            recorded = row.fidelity in case.expect_per_fidelity
            note = "recorded in the case's expect.per_fidelity" if recorded else "not recorded in the case: a finding"
            out.print(f"{row.fidelity} changes the outcome ({', '.join(row.directions)}; goal {fmt(row.goal_reached)}): {note}")
    if args.json:
        write_json({"scenario": case.name, "source": case.source, "levels": [r.as_dict() for r in rows]}, args.json)
    if args.plot:
        plot_overlay(case, results, args.plot)
        out.print(f"plot written to {args.plot}")
    if args.report:
        worst = [worst_moments(r) for r in results]
        changed = [f"{row.fidelity} changes the outcome against kinematic." for row in rows if row.changes_outcome]
        target = write_runs_report(
            args.report,
            results,
            worst,
            title=f"compare {case.name}",
            command=command_line("compare"),
            fidelity_panels=True,
            notes=changed or ["No level changes the outcome against kinematic."],
            comparison=rows,
            plant=args.plant,
        )
        out.print(f"report written to {target}/index.html")
    for line in closing_lines(results):
        out.print(plain(line))
    return 0 if all(r.passed for r in rows) else 1


def cmd_suite(args) -> int:
    directory = Path(args.dir) if args.dir else SHIPPED_CASES
    suite = load_suite(directory, args.overrides)
    out = console(stderr=args.json == "-")
    for skipped in suite.skipped:
        print(f"note: {one_line(skip_note(skipped))}", file=sys.stderr)
    for c in suite.cases:  # a case's settings against its own levels (--fidelity filters the library's runs)
        _warn_gains(c, out, c.fidelity)
    if args.report and args.workers:
        raise CaseError("--report", None, "draws the runs made in this process: give it without --workers")
    jobs = suite_jobs(suite, args.fidelity, args.keyword)
    total = len(suite_jobs(suite, args.fidelity))
    if args.keyword is not None and not jobs:
        raise CaseError(str(directory), None, f"-k {args.keyword.text!r} selects none of its {total} runs")
    rerun = ""
    if args.failed_from:
        failed = failed_runs(_rows_of(args.failed_from))
        jobs = [(case, level) for case, level in jobs if (case.name, level) in failed]
        rerun = f", {len(jobs)} that failed in {args.failed_from}"
    shipped = " (the shipped library)" if not args.dir else ""
    chosen = f", {len(jobs)} selected by -k" if args.keyword is not None else ""
    out.print(f"suite {directory}{shipped}: {len(suite.cases)} cases, {total} runs{chosen}{rerun}")
    if args.collect_only:  # as pytest --collect-only: the runs' ids, nothing run
        for case, level in jobs:
            out.print(plain(f"{case.name}[{level}]  {case.source}"), soft_wrap=True)
        out.print(f"{len(jobs)} run{'s' if len(jobs) != 1 else ''} selected")
        return EXIT_BAD_INPUT if suite.bad_rows else EXIT_OK
    if args.failed_from and not jobs:
        out.print(f"--failed-from {args.failed_from}: no run of this selection failed there; nothing to run again")
        return EXIT_OK
    workers = SuiteWorkers(jobs, args.controller, args.workers, plant=args.plant) if args.workers else contextlib.nullcontext()
    times: list[float] = []
    with workers as executor, Progress(console=out, transient=not out.is_terminal) as progress:
        task = progress.add_task("running cases", total=len(jobs))
        last = [time.perf_counter()]

        def show(done: int, case, level: str) -> None:
            now = time.perf_counter()
            times.append(now - last[0])
            last[0] = now
            progress.update(task, description=f"{case.name}[{level}]", completed=done)

        result = run_suite(
            suite,
            controller=args.controller,
            on_job=show,
            jobs=jobs,
            scalar=executor,
            keep=bool(args.report),
            maxfail=args.maxfail,
            plant=args.plant,
        )
        progress.update(task, completed=len(jobs))
    out.print(summary_table(result.rows, title=f"suite {suite.directory}"))
    out.print(f"{result.n_passed} passed, {result.n_failed} failed, {len(result.bad)} bad input")
    if result.not_run:
        out.print(f"stopped after {args.maxfail} failing run{'s' if args.maxfail != 1 else ''}: {result.not_run} not run")
    for line in result.bad:
        print(f"error: {one_line(line)}", file=sys.stderr)
    if args.json:
        write_json(result.rows, args.json)
    if args.junitxml:
        loaded = [0.0] * (len(result.rows) - len(times))  # the files that did not load: no run, no time
        write_junit(args.junitxml, result.rows, [*loaded, *times], f"tfl-harness suite {directory}")
        out.print(f"JUnit XML written to {args.junitxml}")
    if args.report:
        with console(stderr=True).status("writing the report"):
            target = write_runs_report(
                args.report,
                result.results,
                [worst_of_row(r) for r in result.rows if r["result"] != BAD_INPUT],
                title=f"suite {args.dir or 'of the shipped cases'}",
                command=command_line("suite"),
                bad=[r for r in result.rows if r["result"] == BAD_INPUT],
                overview=False,
                inline=False,
                plant=args.plant,
            )
        out.print(f"report written to {target}/index.html")
    if result.bad:
        return EXIT_BAD_INPUT
    return EXIT_OK if result.n_failed == 0 else EXIT_FAILED


PLANT_HELP = (
    "the MuJoCo levels' plant: the harness's own MuJoCo loop (python, the default) or the Kobuki FMU, FMI 2.0 (fmu) "
    "or FMI 3.0 (fmu3); the kinematic level keeps its own"
)


def _rows_of(path: str) -> list[dict]:
    """The rows of a `suite --json` (or `run --json`) file, for `--failed-from`; HarnessError naming it."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise HarnessError(f"--failed-from {path}: no such file") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise HarnessError(f"--failed-from {path}: not the JSON of suite --json: {exc}") from None
    if not isinstance(data, list) or not all(isinstance(r, dict) and "scenario" in r and "fidelity" in r for r in data):
        raise HarnessError(f"--failed-from {path}: not the JSON of suite --json (a list of runs with scenario and fidelity)")
    return data


def register(sub) -> None:
    run = sub.add_parser(
        "run",
        help="run one case and print its criteria table",
        description="Run one case on every level it lists (or --fidelity) and print its criteria and segments "
        "tables. Exit 0 when every run meets the case's expectations, 1 when one does not, 2 on bad input.",
    )
    run.add_argument("file", type=library_file(CASE), help="a test-case YAML file, or a shipped case's name (tfl-harness list)")
    run.add_argument("--fidelity", choices=FIDELITY_LEVELS, help="plant model (default: every level the case lists)")
    run.add_argument("--controller", type=controller_name, metavar="NAME", help=CONTROLLER_HELP)
    run.add_argument("--plant", choices=PLANTS, default="python", help=PLANT_HELP)
    run.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the runs as JSON to PATH ('-' for standard output)")
    run.add_argument("--plot", metavar="PATH.png", type=PLOT_OUT, help="draw path, switch circles and trajectory")
    run.add_argument(
        "--trajectory",
        metavar="PATH.csv|PATH.parquet",
        type=output_path(".csv", ".parquet"),
        help="write every control step of each run (t, pose, command, active segment, xi1, the pose seen)",
    )
    run.add_argument(
        "--video",
        metavar="PATH.mp4|PATH.gif",
        type=output_path(".mp4", ".gif"),
        help="render the run on a MuJoCo level (needs OpenGL, e.g. MUJOCO_GL=egl)",
    )
    run.add_argument("--report", metavar="DIR", type=REPORT_OUT, help=REPORT_HELP)
    run.add_argument(
        "--workers",
        type=worker_count,
        metavar="N",
        help=f"run a population's robots (plant.uncertain) on N local Dask worker processes, up to {MAX_PARALLEL} "
        "(default: here, one by one)",
    )
    add_set_option(run)
    run.set_defaults(func=cmd_run)

    compare = sub.add_parser(
        "compare",
        help="run a case on every fidelity level and compare each with kinematic",
        description="Run a case on every fidelity level and compare each with kinematic: directions, goal, time "
        "to goal, deviation, and the distance between the trajectories. Exit 0 when every level meets its "
        "expectation (a level's own is the case's expect.per_fidelity), 1 when one does not, 2 on bad input.",
    )
    compare.add_argument(
        "file", type=library_file(CASE), help="a test-case YAML file, or a shipped case's name (tfl-harness list)"
    )
    compare.add_argument("--controller", type=controller_name, metavar="NAME", help=CONTROLLER_HELP)
    compare.add_argument("--plant", choices=PLANTS, default="python", help=PLANT_HELP)
    compare.add_argument(
        "--plot", metavar="PATH.png", type=PLOT_OUT, help="overlay of every level's trajectory, and distance to kinematic"
    )
    compare.add_argument(
        "--json", metavar="PATH", type=JSON_OUT, help="write the comparison as JSON to PATH ('-' for standard output)"
    )
    compare.add_argument("--report", metavar="DIR", type=REPORT_OUT, help=REPORT_HELP)
    add_set_option(compare)
    compare.set_defaults(func=cmd_compare)

    suite = sub.add_parser(
        "suite",
        help="run every case of a directory (default: the shipped test_cases/)",
        description="Run every case of DIR (default: the shipped test_cases/) on each level it lists, with a "
        "progress bar and a summary table. Campaigns and falsification specs in DIR are skipped with a note "
        "naming their command. Exit 0 when every run passes, 1 when one fails, 2 on bad input.",
    )
    suite.add_argument("dir", nargs="?", help="directory of case files")
    suite.add_argument("--fidelity", choices=FIDELITY_LEVELS, help="only this level (default: each case's own)")
    suite.add_argument("--controller", type=controller_name, metavar="NAME", help=CONTROLLER_HELP)
    suite.add_argument("--plant", choices=PLANTS, default="python", help=PLANT_HELP)
    suite.add_argument(
        "--json", metavar="PATH", type=JSON_OUT, help="write every run's summary as JSON ('-' for standard output)"
    )
    suite.add_argument("--report", metavar="DIR", type=REPORT_OUT, help=REPORT_HELP)
    suite.add_argument(
        "-k",
        dest="keyword",
        metavar="EXPR",
        type=keyword_expression,
        help="only the runs whose id name[level] or file name matches EXPR, as pytest -k: "
        "substrings with and, or, not, parentheses ('turn and not 095', 'kinematic')",
    )
    suite.add_argument(
        "--workers",
        type=worker_count,
        metavar="N",
        help="run the runs off the batch engine (the MuJoCo levels, the FMUs) on N local Dask worker processes, "
        f"up to {MAX_PARALLEL} "
        "(default: in this process)",
    )
    suite.add_argument(
        "--junitxml",
        metavar="PATH.xml",
        type=output_path(".xml"),
        help="write the runs as a JUnit XML file (as pytest --junitxml; CI test reporters read it)",
    )
    suite.add_argument(
        "-x",
        "--exitfirst",
        dest="maxfail",
        action="store_const",
        const=1,
        help="stop at the first run that does not pass (as pytest -x)",
    )
    suite.add_argument(
        "--maxfail",
        type=whole_number(1),
        metavar="N",
        help="stop after N runs that do not pass (as pytest --maxfail)",
    )
    suite.add_argument(
        "--failed-from",
        metavar="REPORT.json",
        help="run again only the runs that failed (FAIL or BAD INPUT) in REPORT.json, a suite --json output",
    )
    suite.add_argument(
        "--collect-only",
        action="store_true",
        help="list the runs the selection makes (name[level] and file), run none (as pytest --collect-only)",
    )
    add_set_option(suite, "every case")
    suite.set_defaults(func=cmd_suite)
