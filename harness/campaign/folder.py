"""A sweep's output folder, and what it must prove before its rows are reused.

A sweep writes into its folder `campaign.json` (`META`: the campaign's name, source and
fingerprint) before anything else, then `rows.jsonl` (`JOURNAL`: one row per run, appended and
flushed as each arrives), then the outputs made from the rows (`sweep.OUTPUTS`). A resume reuses
the journal's rows only when the folder proves they are this campaign's, as this harness wrote
them:

- `campaign.json` is a JSON object of this journal format whose fingerprint is the campaign's
  (`Campaign.fingerprint`: every field that changes a row, the base case as read, the harness's
  version);
- every line of `rows.jsonl` is UTF-8, a JSON object, carries a checksum of the rest of its line
  and of that fingerprint (`check`, the line's first key), and is a row (an index, params, a level,
  a controller, an outcome); no run has two rows;
- a folder that holds anything but hidden files and has no `campaign.json` is not a sweep's
  folder: it is refused rather than adopted.

Any other state is refused with one line naming the file (`CaseError`: exit 2 in the CLI).
The one exception is the journal's last line when it has no newline: a row cut short by an
interruption (Ctrl-C, SIGKILL), dropped (the file is cut back to its last whole
line) and run again. The checksum tells a row edited by hand, corrupted, or copied from another
campaign's journal; it is no signature: whoever recomputes it can forge a row.

While a sweep runs it holds an advisory lock on the journal (POSIX `flock`): a second sweep into
the same folder at the same time is refused.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from harness.atomic import append_whole, write_text
from harness.campaign.rows import dumps, row_key
from harness.campaign.spec import FOLDER_FORMAT, Campaign
from harness.cases.levels import FIDELITY_LEVELS
from harness.errors import CaseError

try:
    import fcntl
except ImportError:  # not POSIX (Windows): no advisory lock; everything else holds
    fcntl = None

JOURNAL = "rows.jsonl"
META = "campaign.json"
#: A journal line: the checksum first, then the row's own JSON (`rows.dumps`) from its second character.
_LINE = re.compile(r'\{"check": "([0-9a-f]{16})", ')


def checksum(fingerprint: str, text: str) -> str:
    """The checksum of a row's JSON `text` in the journal of the campaign of `fingerprint`."""
    return hashlib.sha256(f"{fingerprint}\n{text}".encode()).hexdigest()[:16]


def journal_line(fingerprint: str, row: Mapping[str, Any]) -> str:
    """The journal's line of `row` (with its newline)."""
    text = dumps(row)
    return f'{{"check": "{checksum(fingerprint, text)}", {text[1:]}\n'


def _row_problem(row: Any) -> str | None:
    """What makes a JSON value other than a row (None: it is one)."""
    if not isinstance(row, dict):
        return f"is {type(row).__name__}, not a row"
    index = row.get("index")
    if isinstance(index, bool) or not isinstance(index, int) or index < 0:
        return f"index: must be a whole number >= 0, got {index!r}"
    if not isinstance(row.get("params"), dict):
        return f"params: must be a mapping, got {row.get('params')!r}"
    if row.get("fidelity") not in FIDELITY_LEVELS:
        return f"fidelity: must be one of {', '.join(FIDELITY_LEVELS)}, got {row.get('fidelity')!r}"
    for name in ("controller", "outcome"):
        if not isinstance(row.get(name), str):
            return f"{name}: must be a string, got {row.get(name)!r}"
    return None


def read_journal(path: Path, fingerprint: str, cut: bool = False) -> dict[tuple[int, str, str], dict[str, Any]]:
    """The rows of journal `path` by run key, each proved (see the module's docstring); a last
    line without its newline is dropped and, with `cut`, cut from the file. CaseError naming
    the file and the line for anything else. Read a line at a time: memory holds the rows only."""
    rows: dict[tuple[int, str, str], dict[str, Any]] = {}
    if not path.is_file():
        return rows
    whole = 0  # the end of the last whole line
    with open(path, "rb") as handle:
        for number, raw in enumerate(handle, start=1):
            if not raw.endswith(b"\n"):
                break  # a row cut short by an interruption: its run is made again
            whole += len(raw)
            row = _proved_row(raw[:-1], fingerprint, lambda message, n=number: _refusal(path, n, message))
            key = row_key(row)
            if key in rows:
                raise _refusal(path, number, f"a second row of run {key}")
            rows[key] = row
    if cut and whole < path.stat().st_size:
        os.truncate(path, whole)
    return rows


def _refusal(path: Path, number: int, message: str) -> CaseError:
    return CaseError(str(path), f"line {number}", f"{message}; not a row this sweep wrote: choose another --out")


def _proved_row(raw: bytes, fingerprint: str, refuse) -> dict[str, Any]:
    """The row of journal line `raw` (without its newline), proved; `refuse(message)` makes the error."""
    try:
        line = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise refuse(f"is not UTF-8 (byte {exc.start + 1})") from None
    try:
        row = json.loads(line)
    except json.JSONDecodeError as exc:
        raise refuse(f"is not JSON ({exc.msg})") from None
    except RecursionError:
        raise refuse("is not JSON (nested too deeply)") from None
    match = _LINE.match(line)
    if match is None or not isinstance(row, dict):
        raise refuse("has no checksum")
    if checksum(fingerprint, "{" + line[match.end() :]) != match.group(1):
        raise refuse("its checksum does not match (edited, corrupted, or another campaign's row)")
    del row["check"]
    problem = _row_problem(row)
    if problem:
        raise refuse(problem)
    return row


def _read_meta(path: Path) -> dict[str, Any]:
    def refuse(message: str) -> CaseError:
        return CaseError(str(path), None, f"{message}; choose another --out")

    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise refuse("is not UTF-8") from None
    except json.JSONDecodeError as exc:
        raise refuse(f"is not JSON ({exc.msg})") from None
    except RecursionError:
        raise refuse("is not JSON (nested too deeply)") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("fingerprint"), str):
        raise refuse("is not a sweep's campaign.json (a JSON object with a fingerprint)")
    if meta.get("format") != FOLDER_FORMAT:
        raise refuse(f"was written by another version of the harness (journal format {meta.get('format', 1)!r})")
    return meta


class Folder:
    """A sweep's folder, opened: proved (or made new), its journal read and locked for appending."""

    def __init__(self, campaign: Campaign, out: Path) -> None:
        self.out = out = Path(out)
        self.fingerprint = campaign.fingerprint()
        if out.exists() and not out.is_dir():
            raise CaseError(str(out), None, "is a file, not an output folder")
        out.mkdir(parents=True, exist_ok=True)
        journal = out / JOURNAL
        if (journal.exists() or journal.is_symlink()) and not journal.is_file():
            raise CaseError(str(journal), None, "is not a file; choose another --out")
        made = not journal.exists()
        self._handle = open(journal, "ab", buffering=0)  # the lock first: two sweeps starting at once, one proves the folder
        try:
            if fcntl is not None:
                try:
                    fcntl.flock(self._handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    raise CaseError(
                        str(journal), None, "another sweep is writing this folder right now; wait for it or choose another --out"
                    ) from None
            self._prove_meta(campaign)
            self.rows = read_journal(journal, self.fingerprint, cut=True)
        except BaseException:
            self._handle.close()
            if made:
                journal.unlink(missing_ok=True)  # refused: the folder is left as it was
            raise

    def _prove_meta(self, campaign: Campaign) -> None:
        """Check `campaign.json` against the campaign; write it in a folder new to sweeps."""
        meta_path, journal = self.out / META, self.out / JOURNAL
        if meta_path.is_file():
            meta = _read_meta(meta_path)
            if meta["fingerprint"] != self.fingerprint:
                raise CaseError(
                    str(meta_path),
                    None,
                    f"holds the rows of another campaign ({meta.get('name')!r} from {meta.get('source')}), or of this one "
                    "before an edit that changes its rows; choose another --out",
                )
            return
        if meta_path.exists() or meta_path.is_symlink():
            raise CaseError(str(meta_path), None, "is not a file; choose another --out")
        if journal.stat().st_size:
            missing = f"is missing, so the rows of {JOURNAL} beside it cannot be proved; choose another --out"
            raise CaseError(str(meta_path), None, missing)
        held = sorted(p.name for p in self.out.iterdir() if not p.name.startswith(".") and p.name != JOURNAL)
        if held:
            not_ours = f"is missing, and the folder holds {held[0]!r}: not a sweep's folder; choose a new or empty --out"
            raise CaseError(str(meta_path), None, not_ours)
        meta = {"format": FOLDER_FORMAT, "name": campaign.name, "source": campaign.source, "fingerprint": self.fingerprint}
        write_text(meta_path, json.dumps(meta, indent=2) + "\n")

    def append(self, row: Mapping[str, Any]) -> None:
        """Write `row` to the journal: a row written is a row kept, or, when the write fails (a
        full disk, a quota, an I/O error), the journal is cut back to its rows before this one and
        a CaseError names it (a resume once there is room runs this row again)."""
        try:
            append_whole(self._handle.fileno(), journal_line(self.fingerprint, row).encode("utf-8"))
        except OSError as exc:
            journal = self.out / JOURNAL
            raise CaseError(
                str(journal), None, f"cannot write: {exc.strerror or exc}; the rows before are kept: rerun to resume"
            ) from None

    def close(self) -> None:
        self._handle.close()  # closing releases the lock

    def __enter__(self) -> Folder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
