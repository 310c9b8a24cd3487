"""What every command of `tfl-harness` shares: the exit codes, the parser class, and the
argparse types that check an argument before anything runs (numbers, output files)."""

from __future__ import annotations

import argparse
import math
import stat
from pathlib import Path
from urllib.parse import urlsplit

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class ArgumentParser(argparse.ArgumentParser):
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
        problem = not_a_regular_file(path)
        if problem:
            raise argparse.ArgumentTypeError(f"{text}: {problem}")
        return text

    return check


def not_a_regular_file(path: Path) -> str | None:
    """Why an existing `path` cannot take an output, or None. A FIFO or a socket is refused: it
    blocks without a reader, or cannot be opened. A device (/dev/null, /dev/full) is written in
    place (harness.atomic); a regular file is replaced whole."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return None  # absent (or a dangling link): the new file takes its place
    if stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode):
        kind = "a FIFO" if stat.S_ISFIFO(mode) else "a socket"
        return f"is {kind}, not a file: outputs are written whole to a regular file (or '-' where standard output is offered)"
    return None


def output_folder(text: str) -> str:
    """An argparse type for a folder the command writes into: refused when it is an existing file."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a file; a folder is needed (it is created if missing)")
    return text


#: The address schemes of a Dask scheduler (dask.distributed's comm back-ends).
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")


def scheduler_address(text: str) -> str:
    """An argparse type for a Dask scheduler's address, SCHEME://HOST:PORT (tcp://host:8786)."""
    parts = urlsplit(text.strip())
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in SCHEDULER_SCHEMES or not parts.hostname or port is None or parts.path not in ("", "/"):
        raise argparse.ArgumentTypeError(
            f"{text!r}: not a scheduler address; expected SCHEME://HOST:PORT, e.g. tcp://host:8786"
            f" (SCHEME one of {', '.join(SCHEDULER_SCHEMES)})"
        )
    return text.strip()


JSON_OUT = output_path(stdout=True)
PLOT_OUT = output_path(".png", ".svg", ".pdf")
