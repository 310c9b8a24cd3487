"""The harness's exceptions: each says where the problem is and what was expected; and the
checks the Python API's entry points make of their arguments (`check_path`, `check_whole`,
...), which raise `ArgumentError` before anything runs."""

from __future__ import annotations


def one_line(text: str) -> str:
    """`text` with control characters (newlines, terminal escapes) escaped: a message stays one line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class HarnessError(Exception):
    """Base of every error the harness reports to its user (exit code 2 in the CLI)."""


class CaseError(HarnessError, ValueError):
    """A test-case file (or a campaign, a falsification spec) is missing, malformed or invalid;
    names the file and the field. A ValueError, as the file is the value given."""

    def __init__(self, source: str, field: str | None, message: str) -> None:
        self.source = one_line(str(source))
        self.field = field
        self.message = message
        where = f"{self.source}: {field}" if field else self.source
        super().__init__(f"{where}: {message}")


class SimulationDiverged(HarnessError):
    """A plant's simulation blew up (NaN, solver warnings, the robot flipped over)."""

    def __init__(self, case: str, time: float, reason: str, source: str | None = None) -> None:
        self.case = case
        self.time = time
        self.reason = reason
        self.source = None if source is None else one_line(str(source))
        where = f"{self.source}: " if self.source and self.source != "<memory>" else ""
        super().__init__(f"{where}case {case!r} diverged at t = {time:.4f} s: {reason}")


class BackendError(HarnessError):
    """A controller back-end or plant could not be built, loaded or stepped."""


class ArgumentError(CaseError, TypeError):
    """An argument of a public function (`harness.run_case`, ...) of the wrong type or out of its
    bounds, checked before anything runs, as the command line checks its options. It names the
    function and the argument where a CaseError names the file and the field (its `source` and
    `field`): `run_suite: workers: 0: expected a whole number from 1 to 256`. A CaseError, and
    both a TypeError and a ValueError, so code written for any of them catches it."""

    def __init__(self, function: str, argument: str, message: str) -> None:
        self.function = function
        self.argument = argument
        super().__init__(function, argument, one_line(message))


# The checks of the Python API's arguments (each raises ArgumentError, or returns the value
# as the function uses it). Kept here, with the exception, so that every layer's entry point
# (the loader, the runner, the falsifier's facade, harness.api) checks alike.


def _shown(value) -> str:
    text = repr(value)
    return one_line(text if len(text) <= 60 else text[:57] + "...")


def _kind(value) -> str:
    return "None" if value is None else type(value).__name__


def check_path(function: str, argument: str, value, what: str = "file"):
    """`value` as a path (a str or an os.PathLike, not empty, no NUL byte), else ArgumentError."""
    import os  # the module otherwise imports nothing (it is open to every layer)

    if isinstance(value, (bytes, bytearray)) or not isinstance(value, (str, os.PathLike)):
        raise ArgumentError(function, argument, f"expected the path of a {what} (a str or pathlib.Path), got {_kind(value)}")
    text = os.fspath(value)
    if not isinstance(text, str):
        raise ArgumentError(function, argument, f"expected the path of a {what} (a str or pathlib.Path), got bytes")
    if not text:
        raise ArgumentError(function, argument, f"'': an empty path; name a {what}")
    if "\0" in text:
        raise ArgumentError(function, argument, f"{_shown(text)}: a path holds no NUL byte")
    return value


def check_output_folder(function: str, argument: str, value):
    """`value` as a folder to write into: a path that is not an existing file (it is created if missing)."""
    import os

    check_path(function, argument, value, "folder")
    if os.path.exists(value) and not os.path.isdir(value):
        raise ArgumentError(function, argument, f"{os.fspath(value)}: is a file; a folder is needed (it is created if missing)")
    return value


def check_whole(function: str, argument: str, value, minimum: int, maximum: int | None = None, optional: bool = True):
    """`value` as a whole number in [minimum, maximum] (None where `optional`); a bool is refused."""
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, int):
        got = _shown(value) if isinstance(value, (bool, float, str)) else _kind(value)
        raise ArgumentError(function, argument, f"{got}: expected a whole number (an int)")
    if value < minimum or (maximum is not None and value > maximum):
        bound = f"from {minimum} to {maximum:,}" if maximum is not None else f">= {minimum}"
        raise ArgumentError(function, argument, f"{value}: expected a whole number {bound}")
    return value


def check_name(function: str, argument: str, value, choices=None, optional: bool = False):
    """`value` as a name (a non-empty str without NUL or control characters), one of `choices` where given."""
    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise ArgumentError(function, argument, f"expected a name (a str), got {_kind(value)}")
    if not value or not value.isprintable():
        raise ArgumentError(function, argument, f"{_shown(value)}: expected a name")
    if choices is not None and value not in choices:
        raise ArgumentError(function, argument, f"{_shown(value)}: expected one of {', '.join(choices)}")
    return value


def check_callable(function: str, argument: str, value):
    """`value` as a callable, or None."""
    if value is not None and not callable(value):
        raise ArgumentError(function, argument, f"expected a function (or None), got {_kind(value)}")
    return value
