"""What every command of `tfl-harness` shares: the exit codes, the parser class, and the
argparse types that check an argument before anything runs (numbers, output files)."""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import textwrap
from pathlib import Path

from harness.cases.keywords import Expression, ExpressionError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class HelpFormatter(argparse.HelpFormatter):
    """argparse's help, wrapped at spaces only: `tfl-harness`, `mujoco-field` stay whole."""

    def _split_lines(self, text: str, width: int) -> list[str]:
        return textwrap.wrap(self._whitespace_matcher.sub(" ", text).strip(), width, break_on_hyphens=False)

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        text = self._whitespace_matcher.sub(" ", text).strip()
        return textwrap.fill(text, width, initial_indent=indent, subsequent_indent=indent, break_on_hyphens=False)


class ArgumentParser(argparse.ArgumentParser):
    def __init__(self, *args, formatter_class=HelpFormatter, **kwargs) -> None:
        super().__init__(*args, formatter_class=formatter_class, **kwargs)

    def error(self, message: str):  # one line, exit 2, as for every other bad input
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def whole_number(minimum: int):
    """An argparse type for a whole number >= `minimum`."""

    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number >= {minimum}")
        return value

    return check


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0 (NaN, infinities, zero and negatives refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number > 0")
    return value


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


def keyword_expression(text: str) -> Expression:
    """An argparse type: a keyword expression as `pytest -k` reads it (harness.cases.keywords)."""
    try:
        return Expression.parse(text)
    except ExpressionError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None


JSON_OUT = output_path(stdout=True)
PLOT_OUT = output_path(".png", ".svg", ".pdf")


def report_folder(text: str) -> str:
    """An argparse type for `--report DIR`: a folder to write (replaced if it holds an older
    report), whose parent exists; not a file."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a file, not a folder")
    if not path.resolve().parent.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: folder {str(path.parent)!r} does not exist")
    return text


REPORT_OUT = report_folder
REPORT_HELP = "write an HTML report into folder DIR (DIR/index.html; opens offline, no server)"


#: The arguments of the command being run (`main` sets them), for `command_line`.
ARGV: list[str] | None = None


def command_line(command: str) -> str:
    """The command as the user typed it (for a report's header)."""
    args = ARGV if ARGV is not None else sys.argv[1:]
    return "tfl-harness " + (" ".join(shlex.quote(a) for a in args) if args else command)
