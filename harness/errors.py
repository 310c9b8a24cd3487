"""The harness's exceptions: each says where the problem is and what was expected."""

from __future__ import annotations


def one_line(text: str) -> str:
    """`text` with control characters (newlines, terminal escapes) escaped: a message stays one line."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class HarnessError(Exception):
    """Base of every error the harness reports to its user (exit code 2 in the CLI)."""


class CaseError(HarnessError):
    """A test-case file is missing, malformed or invalid; names the file and the field."""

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
