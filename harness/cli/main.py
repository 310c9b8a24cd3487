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

from harness import __version__
from harness.atomic import terminate_as_exception
from harness.cli import bench, cases, falsify, fmu, sensitivity, sweep
from harness.cli.common import EXIT_BAD_INPUT, ArgumentParser
from harness.errors import HarnessError, one_line

#: The command modules, in the order `--help` lists them; each adds its parsers with `register(sub)`.
COMMANDS = (cases, sweep, sensitivity, falsify, fmu, bench)


def build_parser() -> ArgumentParser:
    parser = ArgumentParser(prog="tfl-harness", description=__doc__.split("\n")[0])
    parser.add_argument("--version", action="version", version=f"tfl-harness {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=ArgumentParser)
    for command in COMMANDS:
        command.register(sub)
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
