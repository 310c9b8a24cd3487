"""`--set KEY=VALUE`: one setting of a case changed from the command line, without editing its file.

KEY is a dotted key of the case format (`controller.speed`, `initial_state.heading`,
`plant.latency`, `expect.max_deviation`, `path.1.0` for a list's element), VALUE is read as
YAML 1.2 (`0.3` a number, `true`, `[forward, forward]`, `none` a string). `apply` sets each on
a case's parsed YAML, in order, before the case is validated, so a value is checked as the
file's own would be; `relabel` turns the loader's error about an overridden key into one that
names the `--set` that gave it. Campaigns, falsification specs and sensitivity designs apply
them to their base case, under their own axes.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from harness.cases.safe_yaml import Limits, parse_yaml
from harness.errors import CaseError

_KEY_PART = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-[]"


def set_dotted(data: dict[str, Any], name: str, value: Any) -> None:
    """Set `data[a][b][c] = value` for name 'a.b.c' (integer parts index lists); ValueError if it cannot."""
    parts = name.split(".")
    if not name or any(not p for p in parts):
        raise ValueError(f"{name!r}: not a dotted parameter name")
    node: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        here = ".".join(parts[: depth + 1])
        if isinstance(node, list):
            if not part.lstrip("-").isdigit() or not -len(node) <= int(part) < len(node):
                raise ValueError(f"{here}: no such element (the list has {len(node)})")
            if last:
                node[int(part)] = value
            else:
                node = node[int(part)]
        elif isinstance(node, dict):
            if last:
                node[part] = value
            else:
                node = node.setdefault(part, {})
        else:
            parent = ".".join(parts[:depth])
            raise ValueError(f"{here}: {parent} is a {type(node).__name__}, not a mapping or a list")


@dataclass(frozen=True)
class Override:
    """One `--set KEY=VALUE`: the dotted key, the value as YAML reads it, and the text given."""

    key: str
    value: Any
    text: str

    def option(self) -> str:
        return f"--set {self.text}"


def parse_override(text: str) -> Override:
    """`KEY=VALUE` as an Override; ValueError with the reason (an argparse type's message)."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ValueError(f"{text!r}: expected KEY=VALUE, a dotted key of the case format (controller.speed=0.3)")
    parts = key.split(".")
    if any(not p or any(ch not in _KEY_PART for ch in p) for p in parts):
        raise ValueError(f"{key!r}: not a dotted key of the case format (letters, digits, _ between dots)")
    try:
        value = parse_yaml(raw, Limits(max_bytes=1 << 16, max_depth=8, max_nodes=10_000)) if raw.strip() else None
    except Exception as exc:  # noqa: BLE001 - the YAML reader's refusal, in one line
        raise ValueError(f"{text!r}: the value is not YAML: {str(exc).splitlines()[0]}") from None
    if value is None and raw.strip() not in ("null", "~"):
        raise ValueError(f"{text!r}: no value after '='")
    return Override(key, value, f"{key}={raw}")


def apply(data: Any, overrides: Sequence[Override], source: str) -> Any:
    """A copy of the case's parsed YAML `data` with each override set, in order; CaseError
    naming the `--set` when its key cannot be set (an element beyond a list, a number's field)."""
    if not overrides:
        return data
    if not isinstance(data, dict):
        return data  # the loader says what is wrong with it
    out = copy.deepcopy(data)
    for o in overrides:
        try:
            set_dotted(out, o.key, o.value)
        except ValueError as exc:
            raise CaseError(f"{o.option()} ({source})", o.key, str(exc).partition(": ")[2] or str(exc)) from None
    return out


def touches(override: Override, field: str | None) -> bool:
    """True when the loader's error at `field` (`controller.speed`, `path[1]`) is about the key
    `override` set: the same field, inside it, or a mapping it sits in."""
    if not field:
        return False
    dotted = field.replace("[", ".").replace("]", "")
    key = override.key
    return dotted == key or dotted.startswith(key + ".") or key.startswith(dotted + ".")


def relabel(exc: CaseError, overrides: Iterable[Override]) -> CaseError:
    """The loader's error `exc`, naming the `--set` that gave its field when one did (the last)."""
    chosen = [o for o in overrides if touches(o, exc.field)]
    if not chosen:
        return exc
    return CaseError(f"{chosen[-1].option()} ({exc.source})", exc.field, exc.message)


def check_not_varied(overrides: Sequence[Override], varied: Mapping[str, Any] | Iterable[str], source: str) -> None:
    """CaseError when an override sets a key the campaign or search varies itself (its axes,
    its space, its fixed values): the file's own value would win, so the `--set` would do nothing."""
    names = list(varied)
    for o in overrides:
        for name in names:
            if name == o.key or name.startswith(o.key + ".") or o.key.startswith(name + "."):
                raise CaseError(
                    o.option(), None, f"{source} sets {name} itself (an axis, its space or a fixed value); edit it there"
                )
