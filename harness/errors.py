"""The harness's exceptions: each says where the problem is and what was expected."""

from __future__ import annotations


class HarnessError(Exception):
    """Base of every error the harness reports to its user (exit code 2 in the CLI)."""


class CaseError(HarnessError):
    """A test-case file is missing, malformed or invalid; names the file and the field."""

    def __init__(self, source: str, field: str | None, message: str) -> None:
        self.source = str(source)
        self.field = field
        self.message = message
        where = f"{self.source}: {field}" if field else self.source
        super().__init__(f"{where}: {message}")


class SimulationDiverged(HarnessError):
    """A plant's simulation blew up (NaN, solver warnings, the robot flipped over)."""

    def __init__(self, case: str, time: float, reason: str) -> None:
        self.case = case
        self.time = time
        self.reason = reason
        super().__init__(f"case {case!r} diverged at t = {time:.4f} s: {reason}")


class BackendError(HarnessError):
    """A controller back-end or plant could not be built, loaded or stepped."""
