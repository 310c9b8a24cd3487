"""Every command the README and the tutorial pages show with its output is run, and the page's
output block must be what the command prints: a page that no longer matches fails here.

A command block is a fenced `sh` block directly followed (blank lines between) by a fenced
`text` block, its output. Each line of the `sh` block that starts with `tfl-harness` runs, in
a subprocess as a reader's shell would run it (no terminal: rich's 160 columns), its exit code
the one a trailing comment gives (`# exit 1`, default 0). The README's commands run in the
repository's root; the tutorial's in one fresh folder, page by page in the order of the
navigation, where each `<!-- file: PATH -->` block is written as the reader meets it (so a file
the page rewrites later is run as it stood then).

The output block is compared with standard output line by line (trailing spaces aside), after
both are masked of what changes from run to run (VOLATILE). Its lines must appear in order
and next to each other, except after the last line of a table (`└...┘`): a page may leave out
what the command prints after a table (the segments table after the criteria table) and go on
with a later line. The commands' run time: about 30 s on the 2-core machine (a compare over
the four levels, a 148-run sweep on the batch engine, a short search).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
TFL = str(Path(sys.executable).parent / "tfl-harness")

#: What changes between runs of the same command, masked in the page and in the output alike:
#: (what, pattern, replacement). The folder a command runs in is masked too (see `mask`).
VOLATILE = (
    ("the harness's version", re.compile(r"tfl-harness \d+\.\d+\.\d+\S*"), "tfl-harness VERSION"),
    ("wall-clock durations", re.compile(r"\b\d+(?:\.\d+)? ?s (?:elapsed|wall)\b|\b\d+:\d\d:\d\d\b"), "DURATION"),
    ("dates and times", re.compile(r"\b\d{4}-\d\d-\d\d[T ]\d\d:\d\d(?::\d\d)?\S*"), "TIMESTAMP"),
)
#: A line after which an output block may skip lines of the output: the end of a table.
SKIP_AFTER = "└"

FENCE = re.compile(r"^```(\w*)\s*$")
FILE_MARK = re.compile(r"^<!-- file: (\S+)(?: exit: \d+)? -->\s*$")


@dataclass
class Shown:
    """A command block of a page and its output block."""

    page: str
    line: int  # of the output block's first line, 1-based
    commands: list[tuple[str, int]]  # (command, expected exit code)
    output: list[str]


def blocks(text: str) -> list[tuple[str, int, list[str], str | None]]:
    """The page's fenced blocks in order: (language, first line, lines, the `file:` mark before it)."""
    lines = text.splitlines()
    out, i, mark = [], 0, None
    while i < len(lines):
        m = FENCE.match(lines[i])
        if m is None:
            if lines[i].strip():
                found = FILE_MARK.match(lines[i])
                mark = found.group(1) if found else None
            i += 1
            continue
        start = i + 1
        j = start
        while j < len(lines) and not lines[j].startswith("```"):
            j += 1
        out.append((m.group(1), start + 1, lines[start:j], mark))
        mark = None
        i = j + 1
    return out


def steps(page: Path) -> list[tuple[str, object]]:
    """A page's files to write ('file', (path, text)) and command blocks to run ('run', Shown), in order."""
    text = page.read_text(encoding="utf-8")
    found = blocks(text)
    out: list[tuple[str, object]] = []
    lines = text.splitlines()
    for k, (lang, first, body, mark) in enumerate(found):
        if mark is not None:
            out.append(("file", (mark, "\n".join(body) + "\n")))
        if lang not in ("sh", "bash", "console") or k + 1 == len(found):
            continue
        nxt_lang, nxt_first, nxt_body, nxt_mark = found[k + 1]
        between = lines[first - 1 + len(body) + 1 : nxt_first - 2]
        if nxt_lang != "text" or nxt_mark is not None or any(line.strip() for line in between):
            continue
        commands = []
        for line in body:
            command, _, comment = line.partition("#")
            if command.strip().startswith("tfl-harness"):
                code = re.match(r"\s*exit (\d+)", comment)
                commands.append((command.strip(), int(code.group(1)) if code else 0))
        if commands:
            out.append(("run", Shown(page.name, nxt_first, commands, nxt_body)))
    return out


def tutorial_pages() -> list[Path]:
    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))["nav"]
    (section,) = [entry["Tutorial"] for entry in nav if isinstance(entry, dict) and "Tutorial" in entry]
    return [DOCS / next(iter(item.values())) for item in section]


def mask(lines: list[str], folder: Path) -> list[str]:
    out = []
    for line in lines:
        line = line.replace(str(folder) + os.sep, "").replace(str(folder), ".")
        for _, pattern, replacement in VOLATILE:
            line = pattern.sub(replacement, line)
        out.append(line.rstrip())
    return out


def mismatch(shown: list[str], printed: list[str]) -> str | None:
    """None when the block `shown` is in `printed` as the module's docstring says, else where not."""
    shown = list(shown)
    while shown and not shown[-1].strip():
        shown.pop()
    at = 0
    for n, line in enumerate(shown):
        if n == 0 or shown[n - 1].startswith(SKIP_AFTER):
            candidates = [k for k in range(at, len(printed)) if printed[k] == line]
            if not candidates:
                return f"line {n + 1} of the block is not printed (after output line {at}): {line!r}"
            at = candidates[0] + 1
        else:
            if at >= len(printed) or printed[at] != line:
                got = printed[at] if at < len(printed) else "(end of output)"
                return f"line {n + 1} of the block: shown {line!r}, printed {got!r}"
            at += 1
    return None


def run_command(command: str, folder: Path) -> subprocess.CompletedProcess:
    argv = command.split()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    env.pop("COLUMNS", None)
    return subprocess.run([TFL, *argv[1:]], cwd=folder, capture_output=True, text=True, env=env, timeout=600)


@pytest.fixture(scope="module")
def printed(tmp_path_factory) -> list[tuple[Shown, Path, list[tuple[str, subprocess.CompletedProcess]]]]:
    """Every command block of the README and the tutorial, run: (block, its folder, each command's result)."""
    out = []
    for _, shown in steps(ROOT / "README.md"):
        if isinstance(shown, Shown):
            out.append((shown, ROOT, [(c, run_command(c, ROOT)) for c, _ in shown.commands]))
    folder = tmp_path_factory.mktemp("tutorial")
    for page in tutorial_pages():
        for kind, item in steps(page):
            if kind == "file":
                path, text = item
                (folder / path).parent.mkdir(parents=True, exist_ok=True)
                (folder / path).write_text(text, encoding="utf-8")
            else:
                out.append((item, folder, [(c, run_command(c, folder)) for c, _ in item.commands]))
    return out


def test_every_shown_output_is_what_its_command_prints(printed):
    pages = {shown.page for shown, _, _ in printed}
    assert "README.md" in pages and {"first-case.md", "levels.md", "campaign.md"} <= pages
    problems = []
    for shown, folder, results in printed:
        for (command, code), (_, result) in zip(shown.commands, results):
            if result.returncode != code:
                said = f"exit {result.returncode}, the page says {code}: {result.stderr[-300:]}"
                problems.append(f"{shown.page}: {command}: {said}")
        output = mask("".join(r.stdout for _, r in results).splitlines(), folder)
        problem = mismatch(mask(shown.output, folder), output)
        if problem:
            problems.append(f"{shown.page}, the block at line {shown.line}: {problem}")
    assert not problems, "\n".join(problems)


def test_a_block_edited_by_hand_fails(printed):
    """One character changed in a tutorial's output block, or a line dropped from inside a table:
    the comparison names the block's line."""
    shown, folder, results = next(item for item in printed if item[0].page == "first-case.md")
    output = mask("".join(r.stdout for _, r in results).splitlines(), folder)
    block = mask(shown.output, folder)
    assert mismatch(block, output) is None
    row = next(i for i, line in enumerate(block) if "pass" in line and re.search(r"\d", line))
    edited = list(block)
    edited[row] = re.sub(r"\d(?=\D*$)", lambda m: str((int(m.group()) + 1) % 10), edited[row], count=1)
    assert edited != block
    assert f"line {row + 1} of the block" in mismatch(edited, output)
    dropped = block[:row] + block[row + 1 :]
    assert mismatch(dropped, output) is not None
