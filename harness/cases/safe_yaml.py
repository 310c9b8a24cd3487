"""A bounded, YAML 1.2 reader for the harness's input files (cases, and any other YAML it reads).

`read_yaml(path)` returns plain data (dict, list, str, int, float, bool, None) or raises a
`CaseError` naming the file and where in it. What it guarantees, whatever the file holds:

- it reads only a regular file (no FIFO, device or socket: those block or never end), of at
  most `Limits.max_bytes`, strictly UTF-8;
- it resolves plain scalars by the YAML 1.2 core schema, the reading the YAML language server
  uses: `010` is 10, `0o10` is 8, `1:30` and `yes` are strings, `.inf`/`.nan` are floats;
  only the core tags (str, int, float, bool, null, seq, map) are accepted, so no timestamps,
  binaries, sets or `<<` merges (PyYAML reads YAML 1.1, which disagrees on all of these);
- it builds the data itself from PyYAML's event stream, without recursion: nesting is bounded
  by `Limits.max_depth` and the node count, aliases expanded, by `Limits.max_nodes` (so an
  alias bomb is refused after that many nodes, not after gigabytes); an alias to a node that
  is still open (a recursive structure) is refused;
- every mapping key is a string, given once; field names in messages quote odd keys.

`field_name(path)` and `show(value)` render a location and a value for a one-line message.
"""

from __future__ import annotations

import copy
import math
import os
import re
import stat
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from harness.errors import CaseError

_CORE = "tag:yaml.org,2002:"
_NULL = re.compile(r"(?:~|null|Null|NULL|)")
_BOOL = {"true": True, "True": True, "TRUE": True, "false": False, "False": False, "FALSE": False}
_INT = re.compile(r"[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+")
_FLOAT = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN)")
#: Longest integer literal read: 10**400 already lies beyond the float range; Python refuses
#: to parse more than 4300 digits anyway.
_MAX_INT_DIGITS = 1000
#: A key shown without quotes in a field name.
_PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_-]{0,63}")


@dataclass(frozen=True)
class Limits:
    """What a harness input file may hold at most."""

    max_bytes: int = 1 << 20  # 1 MiB: the 60-waypoint case is 2 KB; 10 000 waypoints fit in 200 KB
    max_depth: int = 32  # a case nests 5 deep
    max_nodes: int = 200_000  # scalars and collections, aliases expanded


def show(value: Any, limit: int = 60) -> str:
    """`value` for a one-line message: repr (control characters escaped), at most `limit` characters."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**20:
        digits = len(str(abs(value)))
        return f"{'-' if value < 0 else ''}<integer of {digits} digits>"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _key_text(key: Any) -> str:
    return show(key, 40)


def field_name(path) -> str:
    """A location in the data: `controller.k1`, `path[3][0]`, `expect['odd key']`."""
    parts: list[str] = []
    for p in path:
        if isinstance(p, int) and not isinstance(p, bool):
            parts.append(f"[{p}]")
        elif isinstance(p, str) and _PLAIN_KEY.fullmatch(p):
            parts.append(("." if parts else "") + p)
        else:
            parts.append(f"[{_key_text(p)}]")
    return "".join(parts) or "(top level)"


def read_text(path: str | Path, limits: Limits = Limits(), what: str = "file") -> str:
    """The text of a regular file of at most `limits.max_bytes`, strictly UTF-8; CaseError otherwise."""
    source = str(path)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        dangling = os.path.islink(path)
        raise CaseError(source, None, "is a dangling symbolic link" if dangling else "no such file") from None
    except IsADirectoryError:
        raise CaseError(source, None, f"is a directory, not a {what}") from None
    except OSError as exc:
        raise CaseError(source, None, f"cannot be read: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise CaseError(source, None, f"is a directory, not a {what}")
        if not stat.S_ISREG(info.st_mode):
            raise CaseError(source, None, f"is not a regular file (a FIFO, device or socket); a {what} must be one")
        if info.st_size > limits.max_bytes:
            raise CaseError(source, None, f"is {info.st_size:,} bytes; a {what} may hold at most {limits.max_bytes:,}")
        chunks, size = [], 0
        while size <= limits.max_bytes:
            chunk = os.read(fd, limits.max_bytes + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > limits.max_bytes:
            raise CaseError(source, None, f"grew beyond {limits.max_bytes:,} bytes while read")
    except OSError as exc:
        raise CaseError(source, None, f"cannot be read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    raw = b"".join(chunks)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CaseError(source, f"byte {exc.start}", "is not UTF-8 text") from None


def _where(mark) -> str | None:
    return f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else None


class _Refused(Exception):
    def __init__(self, field: str | None, message: str) -> None:
        super().__init__(message)
        self.field = field
        self.message = message


def _scalar(event: yaml.ScalarEvent, at: str | None) -> Any:
    """A scalar by the YAML 1.2 core schema (plain: resolved; quoted: a string; tagged: checked)."""
    value, tag = event.value, event.tag
    if tag in (None, "!"):
        if tag == "!" or not event.implicit[0]:  # quoted, or the non-specific tag: a string
            return value
        if _NULL.fullmatch(value):
            return None
        if value in _BOOL:
            return _BOOL[value]
        if _INT.fullmatch(value):
            return _integer(value, at)
        if _FLOAT.fullmatch(value):
            return _float(value)
        return value
    if not tag.startswith(_CORE):
        raise _Refused(at, f"tag {show(tag)} is not supported (only the YAML 1.2 core tags are)")
    kind = tag[len(_CORE) :]
    if kind not in ("str", "null", "bool", "int", "float"):
        raise _Refused(at, f"tag {show(tag)} is not supported (only the YAML 1.2 core tags are)")
    if kind == "str":
        return value
    if kind == "null" and _NULL.fullmatch(value):
        return None
    if kind == "bool" and value in _BOOL:
        return _BOOL[value]
    if kind == "int" and _INT.fullmatch(value):
        return _integer(value, at)
    if kind == "float" and (_FLOAT.fullmatch(value) or _INT.fullmatch(value)):
        return float(_integer(value, at)) if _INT.fullmatch(value) else _float(value)
    raise _Refused(at, f"{show(value)} is not a YAML 1.2 {kind}")


#: A lone UTF-16 surrogate (YAML's "\\ud800"): no Unicode character, so no UTF-8 text can hold it.
_SURROGATE = re.compile("[\ud800-\udfff]")


def check_text(value: str, at: str | None) -> None:
    """_Refused when `value` holds a lone surrogate: every output (the terminal, JSON, the HTML
    report, a case file written back) is UTF-8, which has none, so it is refused where it is read."""
    found = _SURROGATE.search(value)
    if found:
        raise _Refused(at, f"holds the lone surrogate \\u{ord(found.group()):04x}, which is not a Unicode character; remove it")


def _integer(text: str, at: str | None) -> int:
    if len(text) > _MAX_INT_DIGITS:
        raise _Refused(at, f"integer of {len(text)} digits is beyond any numeric range")
    if text.startswith("0o"):
        return int(text[2:], 8)
    if text.startswith("0x"):
        return int(text[2:], 16)
    return int(text, 10)  # leading zeros are decimal in YAML 1.2: 010 is 10


def _float(text: str) -> float:
    lowered = text.lower()
    if lowered.endswith(".inf"):
        return -math.inf if lowered.startswith("-") else math.inf
    if lowered == ".nan":
        return math.nan
    return float(text)


class _Open:
    """A collection being built: its value, where it sits, and the nodes under it so far."""

    __slots__ = ("value", "anchor", "key", "has_key", "nodes", "path", "mark")

    def __init__(self, value, anchor, path, mark) -> None:
        self.value = value
        self.anchor = anchor
        self.key = None
        self.has_key = False
        self.nodes = 1
        self.path = path
        self.mark = mark


#: libyaml's parser (PyYAML's C extension, in its wheels) emits the same events as PyYAML's own
#: Python one, about 30 times faster. The two disagree on some malformed texts (which line an
#: error names, tabs in flow collections), so a text the C parser refuses is read again by the
#: Python one, whose refusal (or reading) is the one reported.
_FAST_LOADER = getattr(yaml, "CSafeLoader", None)


def parse_yaml(text: str, limits: Limits = Limits()) -> Any:
    """The one YAML document of `text` as plain data; `_Refused` or yaml.YAMLError otherwise."""
    if _FAST_LOADER is not None:
        try:
            return _build(text, limits, _FAST_LOADER)
        except (_Refused, yaml.YAMLError):
            pass
    return _build(text, limits, yaml.SafeLoader)


def _build(text: str, limits: Limits, loader) -> Any:
    """`text`'s one document built from the events of `loader`'s parser (see parse_yaml)."""
    anchors: dict[str, tuple[Any, int]] = {}
    open_anchors: set[str] = set()
    stack: list[_Open] = []
    total = 0
    documents = 0
    result: Any = None

    def place(value: Any, nodes: int, mark) -> None:
        nonlocal result
        if not stack:
            result = value
            return
        top = stack[-1]
        top.nodes += nodes
        if isinstance(top.value, list):
            top.value.append(value)
            return
        if not top.has_key:
            if not isinstance(value, str):
                kind = {dict: "a mapping", list: "a sequence"}.get(type(value), type(value).__name__)
                raise _Refused(field_name(top.path), f"has a key that is not a string: {kind} {show(value)}")
            if value in top.value:
                raise _Refused(field_name(top.path + [value]), f"key appears twice ({_where(mark)})")
            top.key, top.has_key = value, True
            return
        top.value[top.key] = value
        top.has_key = False

    def child_path() -> list:
        if not stack:
            return []
        top = stack[-1]
        if isinstance(top.value, list):
            return top.path + [len(top.value)]
        return top.path + [top.key] if top.has_key else top.path

    for event in yaml.parse(text, Loader=loader):
        if isinstance(event, yaml.DocumentStartEvent):
            documents += 1
            if documents > 1:
                raise _Refused(_where(event.start_mark), "holds a second YAML document; one is allowed")
            continue
        if isinstance(event, (yaml.StreamStartEvent, yaml.StreamEndEvent, yaml.DocumentEndEvent)):
            continue
        if isinstance(event, yaml.AliasEvent):
            name = event.anchor
            if name in open_anchors:
                raise _Refused(field_name(child_path()), f"alias *{show(name)[1:-1]} refers to a node that contains it")
            if name not in anchors:
                raise _Refused(field_name(child_path()), f"alias *{show(name)[1:-1]} has no anchor before it")
            value, nodes = anchors[name]
            total += nodes
            if total > limits.max_nodes:
                raise _Refused(_where(event.start_mark), f"expands to more than {limits.max_nodes:,} nodes (aliases counted)")
            place(copy.deepcopy(value) if nodes > 1 else value, nodes, event.start_mark)
            continue
        if isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            done = stack.pop()
            if done.anchor is not None:
                open_anchors.discard(done.anchor)
                anchors[done.anchor] = (done.value, done.nodes)
            place(done.value, done.nodes, done.mark)
            continue
        total += 1
        if total > limits.max_nodes:
            raise _Refused(_where(event.start_mark), f"expands to more than {limits.max_nodes:,} nodes (aliases counted)")
        anchor = getattr(event, "anchor", None)
        if isinstance(event, yaml.ScalarEvent):
            at = field_name(child_path()) if stack else _where(event.start_mark)
            value = _scalar(event, at)
            if isinstance(value, str):
                check_text(value, at)
            if anchor is not None:
                anchors[anchor] = (value, 1)
            place(value, 1, event.start_mark)
            continue
        # A sequence or mapping starts.
        if len(stack) >= limits.max_depth:
            raise _Refused(_where(event.start_mark), f"nests deeper than {limits.max_depth} levels")
        tag = event.tag
        expected = "seq" if isinstance(event, yaml.SequenceStartEvent) else "map"
        if tag not in (None, "!", _CORE + expected):
            raise _Refused(field_name(child_path()), f"tag {show(tag)} is not supported (only the YAML 1.2 core tags are)")
        opened = _Open([] if expected == "seq" else {}, anchor, child_path(), event.start_mark)
        if anchor is not None:
            open_anchors.add(anchor)
        stack.append(opened)
    return result


def read_yaml(path: str | Path, limits: Limits = Limits(), what: str = "file") -> Any:
    """The plain data of the YAML file `path` (see the module's docstring); CaseError naming the file."""
    source = str(path)
    text = read_text(path, limits, what)
    try:
        return parse_yaml(text, limits)
    except _Refused as exc:
        raise CaseError(source, exc.field, exc.message) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise CaseError(source, _where(mark), f"malformed YAML: {problem}") from None
    except RecursionError:  # PyYAML's scanner recurses on nothing known; a last line of defence
        raise CaseError(source, None, f"nests deeper than {limits.max_depth} levels") from None


def check_numbers(data: Any, source: str, path: list | None = None) -> None:
    """CaseError for the first number that is not finite (NaN, infinity, an integer beyond the
    float range) or string holding a lone surrogate (for data that did not come through
    read_yaml: a mapping given to the API), naming its field. Keys are strings already (read_yaml's guarantee)."""
    stack = [(data, path or [])]
    while stack:
        node, where = stack.pop()
        if isinstance(node, bool):
            continue
        if isinstance(node, str):
            try:
                check_text(node, field_name(where))
            except _Refused as exc:
                raise CaseError(source, exc.field, exc.message) from None
            continue
        if isinstance(node, dict):
            for key in node:
                if isinstance(key, str) and _SURROGATE.search(key):
                    raise CaseError(source, field_name(where), f"has a key holding a lone surrogate ({show(key)}); remove it")
        if isinstance(node, float) and not math.isfinite(node):
            raise CaseError(source, field_name(where), f"must be a finite number, got {show(node)}")
        if isinstance(node, int) and abs(node) > sys.float_info.max:
            raise CaseError(source, field_name(where), f"must be a finite number, got {show(node)} (beyond the float range)")
        if isinstance(node, dict):
            stack.extend((v, where + [k]) for k, v in reversed(list(node.items())))
        elif isinstance(node, list):
            stack.extend((v, where + [i]) for i, v in reversed(list(enumerate(node))))
