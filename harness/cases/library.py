"""The shipped library: its cases, campaigns and falsification specs, found by name from any folder.

`resolve(text, kind)` is what a command's FILE argument becomes: the file `text` where it
exists (a file of that name always takes precedence, `text.yaml` too), else the shipped file of that kind
named `text` (`turn_060_left`, `turn_060_left.yaml`, or `test_cases/turn_060_left.yaml` as the
repository lays it out), else `text` unchanged, for the loader to say it is missing.
`entries()` lists the library with each file's one-line description (`tfl-harness list`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from harness.cases.kinds import CAMPAIGN, CASE, FALSIFICATION
from harness.cases.safe_yaml import Limits, read_yaml
from harness.errors import CaseError
from harness.paths import data_path

#: The folder of each kind of shipped file (relative to the data root: the repo or the wheel's `_data`).
FOLDERS = {CASE: "test_cases", CAMPAIGN: "campaigns", FALSIFICATION: "falsification"}
SUFFIXES = (".yaml", ".yml")
#: A full stop that ends a sentence: not after an abbreviation (Fig., Figs., e.g., i.e., vs., et al.).
_SENTENCE_END = re.compile(r"(?<!\bFig)(?<!\bFigs)(?<!\be\.g)(?<!\bi\.e)(?<!\bvs)(?<!\bal)(?<!\bEq)\.\s")


def folder(kind: str) -> Path:
    """The shipped folder of `kind` (`case`, `campaign`, `falsification`)."""
    return data_path(FOLDERS[kind])


def shipped(text: str, kind: str) -> Path | None:
    """The shipped file of `kind` that `text` names (its stem, its file name, or its path in the
    repository: `test_cases/turn_060_left.yaml`), or None."""
    given = Path(text)
    if given.is_absolute() or ".." in given.parts:
        return None
    parts = given.parts
    if len(parts) == 2 and parts[0] == FOLDERS[kind]:
        parts = parts[1:]
    if len(parts) != 1:
        return None
    names = [parts[0]] if given.suffix in SUFFIXES else [parts[0] + s for s in SUFFIXES]
    for name in names:
        candidate = folder(kind) / name
        if candidate.is_file():
            return candidate
    return None


def resolve(text: str, kind: str) -> str:
    """The file a command reads for FILE argument `text`: `text` where it exists, else the shipped
    file of `kind` it names, else `text` (the loader says it is missing)."""
    if not text or Path(text).exists():
        return text
    if not Path(text).suffix:  # `corner_70` for ./corner_70.yaml: the user's own file first
        for suffix in SUFFIXES:
            if Path(text + suffix).is_file():
                return text + suffix
    found = shipped(text, kind)
    return str(found) if found is not None else text


@dataclass(frozen=True)
class Entry:
    """One shipped file: its kind, name (what a command takes), path and one-line description."""

    kind: str
    name: str
    path: Path
    description: str


def first_line(text: str, limit: int = 110) -> str:
    """A description's first sentence, one line, at most `limit` characters."""
    words = " ".join(str(text).split())
    end = _SENTENCE_END.search(words)
    sentence = words if end is None else words[: end.start() + 1]
    return sentence if len(sentence) <= limit else sentence[: limit - 3].rstrip() + "..."


def entries(kinds: tuple[str, ...] = (CASE, CAMPAIGN, FALSIFICATION)) -> list[Entry]:
    """Every shipped file of `kinds`, by kind then name, with its one-line description (a file
    that does not read says so in its description)."""
    out = []
    for kind in kinds:
        where = folder(kind)
        if not where.is_dir():
            continue
        for path in sorted(p for p in where.iterdir() if p.suffix in SUFFIXES and p.is_file()):
            try:
                data = read_yaml(path, Limits(), what="file")
                text = data.get("description", "") if isinstance(data, dict) else ""
            except CaseError as exc:
                text = f"(does not read: {exc})"
            out.append(Entry(kind, path.stem, path, first_line(text) if text else "-"))
    return out
