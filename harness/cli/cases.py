"""`tfl-harness run`, `compare` and `suite`: one case, one case on every level, a folder of cases."""

from __future__ import annotations

import sys
from contextlib import nullcontext
from pathlib import Path

from rich.progress import Progress

from harness.analysis.compare import compare_results, run_levels
from harness.backends import CONTROLLER_BACKENDS
from harness.cases.levels import FIDELITY_LEVELS
from harness.cases.loader import SHIPPED_CASES, load_case
from harness.cli.common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, JSON_OUT, PLOT_OUT, output_path, whole_number
from harness.errors import one_line
from harness.output.plots import plot_overlay, plot_runs
from harness.output.report import (
    comparison_table,
    console,
    criteria_table,
    samples_table,
    seeds_table,
    segments_table,
    summary_table,
    write_json,
    write_trajectory,
)
from harness.sim import population
from harness.sim.cluster import DaskRuns
from harness.sim.runner import run_case
from harness.sim.suite import levels_of, load_suite, run_suite, suite_jobs


def _warn_gains(case, out) -> None:
    problem = case.controller.condition_22_violation()
    if problem:
        out.print(f"warning: {case.source}: controller: {problem}")


def cmd_run(args) -> int:
    case = load_case(args.file)
    if args.video:  # refused before anything runs: a wrong suffix or level, or no OpenGL
        from harness.output.video import check_target  # imports MuJoCo (and fails without OpenGL): only --video needs it

        check_target(args.video, args.fidelity, case.fidelity)
    out = console(stderr=args.json == "-")
    _warn_gains(case, out)
    recorder = shown = None
    if args.video:  # the frames are kept during the run the table reports: one simulation
        from harness.output.video import FrameRecorder, video_level  # see check_target above

        recorder, shown = FrameRecorder(case), video_level(args.fidelity, case.fidelity)
    spread = any(population.robots_of(case, level) for level in levels_of(case, args.fidelity)) and args.workers
    with DaskRuns(args.workers) if spread else nullcontext() as executor:  # a population's robots on Dask workers
        results = [
            run_case(case, level, args.controller, observers=[recorder] if level == shown else (), executor=executor)
            for level in levels_of(case, args.fidelity)
        ]
    for result in results:
        out.print(criteria_table(result))
        if result.population:
            out.print(seeds_table(result))
        if result.samples:
            out.print(samples_table(result))
        out.print(segments_table(result))
    if args.json:
        write_json([r.as_dict() for r in results], args.json)
    if args.trajectory:
        write_trajectory(results, args.trajectory)
        out.print(f"trajectory written to {args.trajectory}")
    if args.plot:
        plot_runs(case, results, args.plot)
        out.print(f"plot written to {args.plot}")
    if recorder is not None:
        recorder.write(case, args.video)
        out.print(f"video written to {args.video}")
    return EXIT_OK if all(r.passed for r in results) else EXIT_FAILED


def cmd_compare(args) -> int:
    """`tfl-harness compare FILE [--plot PATH.png] [--json PATH]`: exit 0 when every level meets its expectation."""
    case = load_case(args.file)
    out = console(stderr=args.json == "-")
    results = run_levels(case, FIDELITY_LEVELS, args.controller)
    rows = compare_results(results)
    out.print(comparison_table(case, rows))
    for row in rows:
        if row.changes_outcome:
            recorded = row.fidelity in case.expect_per_fidelity
            note = "recorded in the case's expect.per_fidelity" if recorded else "not recorded in the case: a finding"
            out.print(f"{row.fidelity} changes the outcome ({', '.join(row.directions)}; goal {row.goal_reached}): {note}")
    if args.json:
        write_json({"scenario": case.name, "source": case.source, "levels": [r.as_dict() for r in rows]}, args.json)
    if args.plot:
        plot_overlay(case, results, args.plot)
        out.print(f"plot written to {args.plot}")
    return 0 if all(r.passed for r in rows) else 1


def cmd_suite(args) -> int:
    suite = load_suite(Path(args.dir) if args.dir else SHIPPED_CASES)
    out = console(stderr=args.json == "-")
    for c in suite.cases:
        _warn_gains(c, out)
    jobs = suite_jobs(suite, args.fidelity)
    with Progress(console=out, transient=not out.is_terminal) as progress:
        task = progress.add_task("running cases", total=len(jobs))

        def show(done: int, case, level: str) -> None:
            progress.update(task, description=f"{case.name}[{level}]", completed=done)

        result = run_suite(suite, controller=args.controller, on_job=show, jobs=jobs)
        progress.update(task, completed=len(jobs))
    out.print(summary_table(result.rows, title=f"suite {suite.directory}"))
    out.print(f"{result.n_passed} passed, {result.n_failed} failed, {len(result.bad)} bad input")
    for line in result.bad:
        print(f"error: {one_line(line)}", file=sys.stderr)
    if args.json:
        write_json(result.rows, args.json)
    if result.bad:
        return EXIT_BAD_INPUT
    return EXIT_OK if result.n_failed == 0 else EXIT_FAILED


def register(sub) -> None:
    run = sub.add_parser("run", help="run one case and print its criteria table")
    run.add_argument("file", help="a test-case YAML file")
    run.add_argument("--fidelity", choices=FIDELITY_LEVELS, help="plant model (default: every level the case lists)")
    run.add_argument("--controller", choices=CONTROLLER_BACKENDS, default="python", help="controller back-end")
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
    run.add_argument(
        "--workers",
        type=whole_number(1),
        metavar="N",
        help="run a population's robots (plant.uncertain) on N local Dask worker processes (default: here, one by one)",
    )
    run.set_defaults(func=cmd_run)

    compare = sub.add_parser("compare", help="run a case on every fidelity level and compare each with kinematic")
    compare.add_argument("file", help="a test-case YAML file")
    compare.add_argument("--controller", choices=CONTROLLER_BACKENDS, default="python", help="controller back-end")
    compare.add_argument(
        "--plot", metavar="PATH.png", type=PLOT_OUT, help="overlay of every level's trajectory, and distance to kinematic"
    )
    compare.add_argument(
        "--json", metavar="PATH", type=JSON_OUT, help="write the comparison as JSON to PATH ('-' for standard output)"
    )
    compare.set_defaults(func=cmd_compare)

    suite = sub.add_parser("suite", help="run every case of a directory (default: the shipped test_cases/)")
    suite.add_argument("dir", nargs="?", help="directory of case files")
    suite.add_argument("--fidelity", choices=FIDELITY_LEVELS, help="only this level (default: each case's own)")
    suite.add_argument("--controller", choices=CONTROLLER_BACKENDS, default="python", help="controller back-end")
    suite.add_argument(
        "--json", metavar="PATH", type=JSON_OUT, help="write every run's summary as JSON ('-' for standard output)"
    )
    suite.set_defaults(func=cmd_suite)
