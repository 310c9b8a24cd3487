"""The three kinds of YAML file the harness reads, told apart by their top-level keys, and
the command that takes each.

A case has a path of waypoints and no `base`; a campaign and a falsification spec both name
a `base` case, a campaign with `axes` (or a `sample`), a falsification spec with a `space`
(or a `requirement`, an `optimizer`, a `budget`). A file that shows none of these is left
to its loader, which says what is wrong with it. Each loader asks `check_kind` first, so a
file given to the wrong command gets one line saying what it is and which command runs it,
rather than the other loader's first unknown key.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from harness.errors import CaseError

CASE, CAMPAIGN, FALSIFICATION = "case", "campaign", "falsification"

#: What each kind is called in a message, and the command that takes it.
KINDS: dict[str, tuple[str, str]] = {
    CASE: ("a case", "tfl-harness run FILE (or compare, suite, pytest)"),
    CAMPAIGN: ("a campaign", "tfl-harness sweep FILE"),
    FALSIFICATION: ("a falsification spec", "tfl-harness falsify FILE"),
}

_CAMPAIGN_KEYS = frozenset({"axes", "sample"})
_FALSIFICATION_KEYS = frozenset({"space", "requirement", "optimizer", "budget", "sigma0", "fixed"})
_CASE_KEYS = frozenset({"initial_state", "duration", "reference", "plant"})


def kind_of(data: Any) -> str | None:
    """`case`, `campaign` or `falsification` for parsed YAML `data` whose top-level keys say
    so, else None (not a mapping, or nothing decisive: its loader will say what is wrong)."""
    if not isinstance(data, Mapping):
        return None
    keys = set(data)
    if "base" in keys:
        campaign, falsification = bool(keys & _CAMPAIGN_KEYS), bool(keys & _FALSIFICATION_KEYS)
        if campaign != falsification:  # both: the loader's unknown key is the clearer message
            return CAMPAIGN if campaign else FALSIFICATION
        return None
    if keys & _CASE_KEYS or isinstance(data.get("path"), list):
        return CASE
    return None


def wrong_kind_message(kind: str, expected: str, source: str) -> str:
    """What a file of `kind` given where `expected` is read says: what it is, and its command."""
    what, command = KINDS[kind]
    hint = f"; {KINDS[expected][0]} names a case as its `base`" if kind == CASE else ""
    return f"is {what}, not {KINDS[expected][0]}: run it with {command.replace('FILE', source)}{hint}"


class WrongKind(CaseError):
    """A file of another kind than the command reads (a campaign given to `run`, say)."""

    def __init__(self, source: str, kind: str, expected: str) -> None:
        self.kind, self.expected = kind, expected
        #: What the file is ("a campaign") and the command that runs it, with the file's name.
        self.what, self.command = KINDS[kind][0], KINDS[kind][1].replace("FILE", source)
        super().__init__(source, None, wrong_kind_message(kind, expected, source))


def check_kind(data: Any, source: str, expected: str) -> None:
    """WrongKind when `data` (the YAML of file `source`) is recognisably another kind than `expected`."""
    kind = kind_of(data)
    if kind is not None and kind != expected:
        raise WrongKind(source, kind, expected)
