"""The `tfl-harness` command: the parser made of every command module's `register`, and the
rules every command keeps (exit codes, outputs checked against inputs, standard output that
goes away). Exit codes: 0 every expectation holds, 1 one does not, 2 bad input (one line
naming the file and the field)."""

from __future__ import annotations

import errno
import os
import sys
import warnings
from pathlib import Path

from harness._version import __version__
from harness.atomic import terminate_as_exception
from harness.cli import bench, cases, common, falsify, fmu, listing, ranges, sensitivity, step_study, sweep
from harness.cli.common import EXIT_BAD_INPUT, INPUT_ARGUMENTS, ArgumentParser, check_apart_from_report, output_files, same_file
from harness.errors import HarnessError, one_line

#: The command modules, in the order `--help` lists them; each adds its parsers with `register(sub)`.
COMMANDS = (cases, sweep, sensitivity, ranges, falsify, fmu, step_study, bench, listing)


#: What `tfl-harness --help` says above the commands, and below them.
DESCRIPTION = (
    "Validate the TFL path-following controller of a Kobuki (Cardoso et al. 2021) on YAML test cases: "
    "on a kinematic model and on MuJoCo simulations of the robot, with the controller in Python or as an FMU; "
    "sweep campaigns over scenario spaces and search them for counterexamples."
)
EPILOG = (
    "Exit codes: 0 when every expectation holds, 1 when one does not (falsify: a counterexample was found), "
    "2 on bad input, with one line on standard error naming the file and the field. "
    "`tfl-harness COMMAND --help` describes each command."
)


def build_parser() -> ArgumentParser:
    parser = ArgumentParser(prog="tfl-harness", description=DESCRIPTION, epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"tfl-harness {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=ArgumentParser)
    for command in COMMANDS:
        command.register(sub)
    return parser


#: Exit status when standard output goes away (a closed pipe: `tfl-harness suite | head`), as for SIGPIPE.
EXIT_BROKEN_PIPE = 128 + 13


def check_outputs(args) -> None:
    """HarnessError when an output would overwrite an input case or another output of the same
    command, or when an input or another output is inside the `--report` folder (which the
    report replaces whole). The files a command writes inside its `--out` folder are its own to
    check, once it knows them (`common.check_folder_outputs`: sweep, falsify, sensitivity)."""
    outputs = output_files(args)
    inputs = [(name, Path(value)) for name in INPUT_ARGUMENTS if isinstance(value := getattr(args, name, None), str)]
    directory = getattr(args, "dir", None)
    check_apart_from_report(
        args,
        [(option, path) for option, path in outputs if option != "--report"]
        + [("input", path) for _, path in inputs]
        + ([("input folder", Path(directory))] if isinstance(directory, str) else []),
    )
    for i, (option, path) in enumerate(outputs):
        for _, source in inputs:
            if same_file(path, source):
                raise HarnessError(f"{option} {path}: is the input case file {source}; it would be overwritten")
        for other, other_path in outputs[:i]:
            if same_file(path, other_path):
                raise HarnessError(f"{option} {path}: is also the target of {other}; each output needs its own file")


def main(argv: list[str] | None = None) -> int:
    common.ARGV = list(sys.argv[1:] if argv is None else argv)  # a report's header shows the command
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
        # numpy's RuntimeWarnings (an overflow, NaN in a comparison) are held back: a command that
        # fails says one line; one that completes shows each once, after its output.
        with warnings.catch_warnings(record=True) as held:
            warnings.simplefilter("ignore", category=UserWarning)
            warnings.simplefilter("default", category=RuntimeWarning)
            code = args.func(args)
        _show_held(held)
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
        # no file name: a console write (every file writer names its file: atomic.atomic_path, the journal)
        where = one_line(str(exc.filename)) if exc.filename else "standard output"
        print(f"error: {where}: {one_line(str(exc.strerror or exc))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def _show_held(held: list) -> None:
    seen = set()
    for w in held:
        line = one_line(f"warning: {w.category.__name__}: {w.message}")
        if line not in seen:
            seen.add(line)
            print(line, file=sys.stderr)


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
