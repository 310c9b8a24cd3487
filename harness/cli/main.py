"""The `tfl-harness` command: run one case, run the suite, benchmark (and the subcommands
that the MuJoCo and FMU parts add). Exit codes: 0 every expectation holds, 1 one does not,
2 bad input (one line naming the file and the field)."""

from __future__ import annotations

import argparse
import errno
import os
import sys
import warnings
from pathlib import Path

from harness import __version__
from harness.backends import CONTROLLER_BACKENDS
from harness.cases.loader import SHIPPED_CASES, load_case
from harness.errors import HarnessError, one_line
from harness.plants import FIDELITY_LEVELS

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class _ArgumentParser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, as for every other bad input
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def output_path(*suffixes: str, stdout: bool = False):
    """An argparse type for a file the command writes: its folder must exist (and its suffix
    be one of `suffixes`), so that a typo is refused before anything runs."""

    def check(text: str) -> str:
        if stdout and text == "-":
            return text
        path = Path(text)
        if suffixes and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: expected a file ending in {' or '.join(suffixes)}")
        if not path.parent.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: folder {str(path.parent)!r} does not exist")
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: is a folder, not a file")
        return text

    return check


JSON_OUT = output_path(stdout=True)
PLOT_OUT = output_path(".png", ".svg", ".pdf")


def _warn_gains(case, out) -> None:
    problem = case.controller.condition_22_violation()
    if problem:
        out.print(f"warning: {case.source}: controller: {problem}")


def cmd_run(args) -> int:
    from harness.output.plots import plot_runs
    from harness.output.report import console, criteria_table, seeds_table, segments_table, write_json, write_trajectory
    from harness.sim.runner import run_case
    from harness.sim.suite import levels_of

    case = load_case(args.file)
    if args.video:  # refused before anything runs: a wrong suffix or level, or no OpenGL
        from harness.output.video import check_target

        check_target(args.video, args.fidelity, case.fidelity)
    out = console(stderr=args.json == "-")
    _warn_gains(case, out)
    recorder = shown = None
    if args.video:  # the frames are kept during the run the table reports: one simulation
        from harness.output.video import FrameRecorder, video_level

        recorder, shown = FrameRecorder(case), video_level(args.fidelity, case.fidelity)
    results = [
        run_case(case, level, args.controller, observers=[recorder] if level == shown else ())
        for level in levels_of(case, args.fidelity)
    ]
    for result in results:
        out.print(criteria_table(result))
        if result.population:
            out.print(seeds_table(result))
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
    from harness.analysis.compare import compare_results, run_levels
    from harness.output.plots import plot_overlay
    from harness.output.report import comparison_table, console, write_json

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
    from rich.progress import Progress

    from harness.output.report import console, summary_table, write_json
    from harness.sim.suite import load_suite, run_suite, suite_jobs

    suite = load_suite(Path(args.dir) if args.dir else SHIPPED_CASES)
    out = console(stderr=args.json == "-")
    for c in suite.cases:
        _warn_gains(c, out)
    jobs = suite_jobs(suite, args.fidelity)
    with Progress(console=out, transient=not out.is_terminal) as progress:
        task = progress.add_task("running cases", total=len(jobs))

        def show(done: int, case, level: str) -> None:
            progress.update(task, description=f"{case.name}[{level}]", completed=done)

        result = run_suite(suite, backend=args.controller, on_job=show, jobs=jobs)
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


def cmd_bench(args) -> int:
    from dataclasses import asdict

    from rich.table import Table

    from harness.analysis.bench import collect_figures
    from harness.output.report import console, write_json

    out = console(stderr=args.json == "-")
    figures = collect_figures(on_skip=lambda target, exc: out.print(f"skipped {target}: {exc}"))
    table = Table(title="tfl-harness bench")
    for col in ("figure", "value", "unit", "target", "result"):
        table.add_column(col)
    for f in figures:
        result = "-" if f.passed is None else ("pass" if f.passed else "FAIL")
        table.add_row(f.name, f"{f.value:.4g}", f.unit, f.target, result)
    out.print(table)
    if args.json:
        write_json([asdict(f) for f in figures], args.json)
    return EXIT_OK if all(f.passed is not False for f in figures) else EXIT_FAILED


def build_parser() -> argparse.ArgumentParser:
    parser = _ArgumentParser(prog="tfl-harness", description=__doc__.split("\n")[0])
    parser.add_argument("--version", action="version", version=f"tfl-harness {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_ArgumentParser)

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

    from harness.cli.sweep import add_parser as add_sweep

    add_sweep(sub, JSON_OUT)

    suite = sub.add_parser("suite", help="run every case of a directory (default: the shipped test_cases/)")
    suite.add_argument("dir", nargs="?", help="directory of case files")
    suite.add_argument("--fidelity", choices=FIDELITY_LEVELS, help="only this level (default: each case's own)")
    suite.add_argument("--controller", choices=CONTROLLER_BACKENDS, default="python", help="controller back-end")
    suite.add_argument(
        "--json", metavar="PATH", type=JSON_OUT, help="write every run's summary as JSON ('-' for standard output)"
    )
    suite.set_defaults(func=cmd_suite)

    bench = sub.add_parser("bench", help="performance figures, each a ratio or rate measured in one run")
    bench.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the figures as JSON ('-' for standard output)")
    bench.set_defaults(func=cmd_bench)

    from harness.cli.fmu import add_fmu_commands

    add_fmu_commands(sub)

    from harness.cli.falsify import add_falsify_command

    add_falsify_command(sub)
    return parser


#: Options that name a file the command writes; checked against the inputs and each other.
OUTPUT_OPTIONS = ("json", "plot", "video", "trajectory", "out")
#: Arguments that name a file the command reads.
INPUT_ARGUMENTS = ("file",)
#: Exit status when standard output goes away (a closed pipe: `tfl-harness suite | head`), as for SIGPIPE.
EXIT_BROKEN_PIPE = 128 + 13


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and a.samefile(b))
    except OSError:
        return False


def check_outputs(args) -> None:
    """HarnessError when an output would overwrite an input case or another output of the same command."""
    outputs = [
        (f"--{name}", Path(value))
        for name in OUTPUT_OPTIONS
        if isinstance(value := getattr(args, name, None), str) and value != "-"
    ]
    inputs = [(name, Path(value)) for name in INPUT_ARGUMENTS if isinstance(value := getattr(args, name, None), str)]
    for i, (option, path) in enumerate(outputs):
        for _, source in inputs:
            if _same_file(path, source):
                raise HarnessError(f"{option} {path}: is the input case file {source}; it would be overwritten")
        for other, other_path in outputs[:i]:
            if _same_file(path, other_path):
                raise HarnessError(f"{option} {path}: is also the target of {other}; each output needs its own file")


def main(argv: list[str] | None = None) -> int:
    from harness.atomic import terminate_as_exception

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a bad argument (already reported, code 2)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    if sys.stdout is None:  # started with standard output closed (`>&-`)
        if getattr(args, "json", None) == "-":
            print("error: --json -: standard output is closed", file=sys.stderr)
            return EXIT_BAD_INPUT
        sys.stdout = open(os.devnull, "w")  # the tables have nowhere to go; files and the exit code still do
    terminate_as_exception()
    try:
        check_outputs(args)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", category=UserWarning)
            code = args.func(args)
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:  # e.g. > /dev/full
            print(f"error: standard output: {exc.strerror or exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        return code
    except HarnessError as exc:
        print(f"error: {one_line(str(exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:
        return _stdout_gone()
    except OSError as exc:  # a file that could not be read or written
        if exc.errno == errno.EPIPE:
            return _stdout_gone()
        where = one_line(str(exc.filename)) if exc.filename else "standard output"  # no file name: a console write
        print(f"error: {where}: {one_line(str(exc.strerror or exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def _stdout_gone() -> int:
    """Standard output was closed under us: no traceback, no flush error at exit, not exit 1."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass
    return EXIT_BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
