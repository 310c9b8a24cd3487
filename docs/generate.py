"""The parts of the documentation the code decides, written into the pages from the code.

A page holds each generated part between two marker lines:

    <!-- BEGIN GENERATED schema:case -->
    ...
    <!-- END GENERATED schema:case -->

`python docs/generate.py` rewrites every such part of every page under docs/;
`python docs/generate.py --check` only says which are out of date (exit 1), as
`tests/test_docs.py` does. The parts:

- `schema:case`, `schema:campaign`, `schema:falsification`: every key of the file format, from
  its JSON Schema (type, allowed values, default, description);
- `signals`: the STL signals, from `harness.core.signals.SIGNALS`;
- `plant-keys`: which fidelity level honours which `plant:` key, from
  `harness.cases.levels.PLANT_KEY_LEVELS` (the table the warnings come from);
- `cli`: every command's `--help`, from the parser;
- `kobuki-fmu`: the Kobuki FMU's variables, from its table in `harness.fmu.model`;
- `credibility`: the evidence per credibility factor (ASME V&V 40, NASA-STD-7009A), from
  `harness.analysis.credibility`.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import re
import sys
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
if str(ROOT) not in sys.path:  # run as a script from a checkout: the harness beside it
    sys.path.insert(0, str(ROOT))

BEGIN = re.compile(r"^<!-- BEGIN GENERATED (\S+) -->$")
END = "<!-- END GENERATED -->"

SCHEMAS = {
    "case": ("harness.cases", "schema/case.schema.json"),
    "campaign": ("harness.campaign", "schema/campaign.schema.json"),
    "falsification": ("harness.falsify", "schema/falsify.schema.json"),
}


def load_schema(kind: str) -> dict:
    from importlib import resources

    package, name = SCHEMAS[kind]
    return json.loads(resources.files(package).joinpath(name).read_text(encoding="utf-8"))


# ---------------------------------------------------------------- JSON Schema -> table


def _resolve(node: Mapping[str, Any], root: Mapping[str, Any]) -> Mapping[str, Any]:
    """`node` with a `$ref` into the root's definitions replaced by the definition (its own keys kept)."""
    while "$ref" in node:
        name = node["$ref"].rsplit("/", 1)[-1]
        target = root["definitions"][name]
        node = {**target, **{k: v for k, v in node.items() if k != "$ref"}}
    return node


def _number(value: Any) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) >= 1e5:
        return f"{value:.0e}".replace("e+0", "e").replace("e+", "e")
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**6:
        return f"{value:.3g}" if value != 2**63 - 1 else "2^63 - 1"
    return json.dumps(value)


def _type(node: Mapping[str, Any], root: Mapping[str, Any], named: set[str] | None = None) -> str:
    """What a value of `node` is, in words: `number`, `list of *point*`, `a` | `b` ...

    Inside a value (list items, alternatives), a reference to a definition that is a list of
    names or a list is written as the definition's name, in italics, and added to `named`
    (`schema_table` lists them under the table)."""
    if named is not None and "$ref" in node:
        name = node["$ref"].rsplit("/", 1)[-1]
        target = root["definitions"][name]
        if "enum" in target or target.get("type") == "array" and "description" in target and "items" not in node:
            named.add(name)
            return f"*{name.replace('_', ' ')}*"
    node = _resolve(node, root)
    for key in ("anyOf", "oneOf"):
        if key in node:
            parts = []
            for option in node[key]:
                text = _type(option, root, named if named is not None else set())
                if text not in parts:
                    parts.append(text)
            return " or ".join(parts)
    if "const" in node:
        return f"`{node['const']}`"
    if "enum" in node:
        return " \\| ".join(f"`{v}`" for v in node["enum"])
    kinds = node.get("type")
    if isinstance(kinds, list):
        return " or ".join(_simple(k, node, root, named) for k in kinds)
    if kinds is None and "properties" in node:
        kinds = "object"
    return _simple(kinds, node, root, named) if kinds else "any"


def _simple(kind: str, node: Mapping[str, Any], root: Mapping[str, Any], named: set[str] | None = None) -> str:
    inner = set() if named is None else named
    if kind == "array":
        items = node.get("items")
        if isinstance(items, list):  # a tuple
            return "[" + ", ".join(_type(i, root, inner) for i in items) + "]"
        if items is None:
            return "list"
        text = _type(items, root, inner)
        return f"list of ({text})" if " or " in text else f"list of {text}"
    if kind == "object":
        return "mapping"
    return {"null": "`null`", "boolean": "`true` \\| `false`"}.get(kind, kind)


def _limits(node: Mapping[str, Any], root: Mapping[str, Any]) -> str:
    """The bounds of a value of `node`: `> 0`, `<= 1000`, `2 to 10000 items`, `pattern ...`."""
    node = _resolve(node, root)
    alternatives = [o for o in node.get("anyOf", node.get("oneOf", ())) if _resolve(o, root).get("type") != "null"]
    if alternatives and not any(k in node for k in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum")):
        return "; ".join(t for t in (_limits(o, root) for o in alternatives) if t)
    out = []
    low = ("> " + _number(node["exclusiveMinimum"])) if "exclusiveMinimum" in node else None
    low = low or (">= " + _number(node["minimum"]) if "minimum" in node else None)
    high = ("< " + _number(node["exclusiveMaximum"])) if "exclusiveMaximum" in node else None
    high = high or ("<= " + _number(node["maximum"]) if "maximum" in node else None)
    if low and high and low.startswith(">= ") and high.startswith("<= "):
        out.append(f"{low[3:]} to {high[3:]}")
    else:
        out += [b for b in (low, high) if b]
    if "minItems" in node or "maxItems" in node:
        lo, hi = node.get("minItems"), node.get("maxItems")
        plural = "item" if (hi if lo is None else lo) == 1 else "items"
        if lo is not None and lo == hi:
            out.append(f"exactly {lo} {plural}")
        elif lo is not None and hi is not None:
            out.append(f"{lo} to {_number(hi)} items")
        elif lo is not None:
            out.append(f"at least {lo} {plural}")
        else:
            out.append(f"at most {_number(hi)} {plural}")
    if node.get("uniqueItems"):
        out.append("no repeats")
    if "minProperties" in node or "maxProperties" in node:
        lo, hi = node.get("minProperties"), node.get("maxProperties")
        out.append(f"exactly {lo} key" if lo is not None and lo == hi else f"at least {lo} key" if lo else f"at most {hi} keys")
    if node.get("minLength"):
        out.append("not empty")
    if "pattern" in node:
        out.append(f"matches `{node['pattern']}`")
    if "propertyNames" in node and "pattern" in node["propertyNames"]:
        out.append(f"keys match `{node['propertyNames']['pattern']}`")
    items = node.get("items")
    if isinstance(items, Mapping) and "$ref" not in items and "enum" not in items:
        inner = _limits(items, root)
        if inner:
            out.append(f"each {inner}")
    return ", ".join(out)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ") if text else ""


Row = tuple[str, str, str, str, str, str]


def _description(node: Mapping[str, Any], root: Mapping[str, Any]) -> str:
    """A node's description, else that of its first alternative (`{anyOf: [{$ref}, {type: null}]}`)."""
    node = _resolve(node, root)
    if "description" in node:
        return node["description"]
    for option in node.get("anyOf", ()):
        text = _resolve(option, root).get("description")
        if text:
            return text
    return ""


def _rows(
    node: Mapping[str, Any], root: Mapping[str, Any], named: set[str], prefix: str = "", option: bool = False
) -> Iterator[Row]:
    """(key, required, type, limits, default, description) for every key under `node`, depth
    first; `option`: the keys of one form of a value with several (required only in that form)."""
    node = _resolve(node, root)
    required = set(node.get("required", ()))
    properties = node.get("properties", {})
    shared = _shared_definition(properties)
    if shared is not None:  # every key the same kind of value (per_fidelity's levels): one row for all
        names = " | ".join(f"`{k}`" for k in properties)
        key = f"{prefix}LEVEL"
        yield (key, "", "mapping", "", "", f"LEVEL is one of {names}. {_description(shared, root)}")
        yield from _rows(shared, root, named, key + ".")
        return
    for name, sub in properties.items():
        key = f"{prefix}{name}"
        resolved = _resolve(sub, root)
        default = _number(resolved["default"]) if "default" in resolved else ""
        needed = "yes" if name in required and not option else "in this form" if name in required else ""
        yield (key, needed, _type(resolved, root, named), _limits(sub, root), default, _description(sub, root))
        yield from _children(resolved, root, named, key)


def _children(node: Mapping[str, Any], root: Mapping[str, Any], named: set[str], key: str) -> Iterator[Row]:
    """The rows under the value of `key`: an object's keys, a mapping's KEY entries, each option of a oneOf."""
    if "properties" in node and "oneOf" not in node and "anyOf" not in node:
        yield from _rows(node, root, named, key + ".")
    extra = node.get("additionalProperties")
    if isinstance(extra, Mapping) and extra:
        name = f"{key}.KEY"
        yield (name, "", _type(_resolve(extra, root), root, named), _limits(extra, root), "", _description(extra, root))
        yield from _options(_resolve(extra, root), root, named, name)
    yield from _options(node, root, named, key)


def _options(node: Mapping[str, Any], root: Mapping[str, Any], named: set[str], key: str) -> Iterator[Row]:
    for option in (*node.get("oneOf", ()), *node.get("anyOf", ())):
        option = _resolve(option, root)
        if "properties" in option:
            yield from _rows(option, root, named, key + ".", option=True)


def _shared_definition(properties: Mapping[str, Any]) -> Mapping[str, Any] | None:
    values = list(properties.values())
    if len(values) > 1 and all("$ref" in v and v == values[0] for v in values):
        return values[0]
    return None


def schema_table(kind: str) -> str:
    """Every key of the `kind` file format as a Markdown table, from its JSON Schema."""
    schema = load_schema(kind)
    named: set[str] = set()
    lines = [
        f"*{schema['description']}*",
        "",
        "| key | value | description |",
        "|---|---|---|",
    ]
    seen = set()
    for key, required, kind_text, limits, default, description in _rows(schema, schema, named):
        if key in seen:  # a key of several forms of one value (sample's seed)
            continue
        seen.add(key)
        needed = {"yes": " **required**", "in this form": " *required in this form*"}.get(required, "")
        value = "; ".join(t for t in (kind_text, _cell(limits), f"default {_cell(default)}" if default else "") if t)
        lines.append(f"| `{key}`{needed} | {value} | {_cell(description)} |")
    if named:
        lines.append("")
        for name in sorted(named):
            target = schema["definitions"][name]
            what = _type(target, schema)
            note = f": {target['description']}" if "description" in target and "enum" not in target else ""
            lines.append(f"- *{name.replace('_', ' ')}*: {what}{note}")
    lines += ["", "A key not in this table is refused (`unknown key`), with the nearest known key suggested."]
    return "\n".join(lines)


# ---------------------------------------------------------------- signals, command line


def signals_table() -> str:
    """The STL signals, from the code that computes them."""
    from harness.core.signals import SIGNALS

    lines = ["| signal | unit | meaning |", "|---|---|---|"]
    for name, text in SIGNALS.items():
        unit, sep, meaning = text.partition(": ")
        if not sep or " " in unit:  # no unit (an index)
            unit, meaning = "", text
        lines.append(f"| `{name}` | {_cell(unit)} | {_cell(meaning)} |")
    return "\n".join(lines)


def plant_keys_table() -> str:
    """Which level honours which `plant:` key, from the table the loader and the commands warn from."""
    from harness.cases.levels import FIDELITY_LEVELS, PLANT_KEY_LEVELS

    lines = ["| key | " + " | ".join(f"`{level}`" for level in FIDELITY_LEVELS) + " |"]
    lines.append("|---|" + "---|" * len(FIDELITY_LEVELS))
    for key, levels in PLANT_KEY_LEVELS.items():
        lines.append(f"| `{key}` | " + " | ".join("yes" if level in levels else "-" for level in FIDELITY_LEVELS) + " |")
    return "\n".join(lines)


def kobuki_fmu_table() -> str:
    """The Kobuki FMU's variables, from the table its model description is generated from."""
    from harness.fmu.model import get_model

    def number(value) -> str:
        if value is None:
            return ""
        return str(value) if isinstance(value, int) else f"{value:g}"

    lines = ["| name | causality | type | unit | range | default | description |", "|---|---|---|---|---|---|---|"]
    for v in get_model("Kobuki").variables:
        if v.min is None and v.max is None:
            span = ""
        else:
            span = f"{number(v.min) or '-inf'} .. {number(v.max) or 'inf'}"
        start = number(v.start) if v.causality in ("parameter", "input") else ""
        lines.append(f"| `{v.name}` | {v.causality} | {v.type} | {v.unit or ''} | {span} | {start} | {_cell(v.description)} |")
    return "\n".join(lines)


def credibility_tables() -> str:
    """Per credibility factor: what it asks, the evidence, its tests and pages, what is missing."""
    from harness.analysis.credibility import FACTORS, NASA_FACTORS

    def table(factors) -> list[str]:
        lines = ["| factor | what the harness shows | tests | tables | what is missing |", "|---|---|---|---|---|"]
        for f in factors:
            tests = "<br>".join(f"`{t}`" for t in f.tests) or "-"
            pages = "<br>".join(f"[{p}]({p})" for p in f.pages) or "-"
            shows = " ".join(f.evidence)
            missing = " ".join(f.missing) or "-"
            lines.append(f"| **{f.name}**: {_cell(f.asks)} | {_cell(shows)} | {tests} | {pages} | {_cell(missing)} |")
        return lines

    out = ["### ASME V&V 40", "", *table(FACTORS), "", "### NASA-STD-7009A", "", *table(NASA_FACTORS)]
    return "\n".join(out)


def _parsers(parser: argparse.ArgumentParser, name: str) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _parsers(sub, f"{name} {sub_name}")


def cli_reference() -> str:
    """Every command's `--help`, as the parser prints it at 100 columns."""
    from harness.cli.main import build_parser

    out = []
    with _columns(100):
        for name, parser in _parsers(build_parser(), "tfl-harness"):
            level = "##" if name.count(" ") <= 1 else "###"
            out += [f"{level} `{name}`" if name != "tfl-harness" else "## `tfl-harness`", "", "```text"]
            out += [parser.format_help().rstrip(), "```", ""]
    return "\n".join(out).rstrip()


@contextlib.contextmanager
def _columns(n: int):
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(n)
    try:
        yield
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


GENERATORS: dict[str, Callable[[], str]] = {
    "schema:case": lambda: schema_table("case"),
    "schema:campaign": lambda: schema_table("campaign"),
    "schema:falsification": lambda: schema_table("falsification"),
    "signals": signals_table,
    "plant-keys": plant_keys_table,
    "cli": cli_reference,
    "kobuki-fmu": kobuki_fmu_table,
    "credibility": credibility_tables,
}


# ---------------------------------------------------------------- pages


def render(text: str, source: str = "page") -> str:
    """`text` with each generated part replaced by what its generator makes now."""
    lines, out, i = text.split("\n"), [], 0
    while i < len(lines):
        line = lines[i]
        out.append(line)
        match = BEGIN.match(line)
        i += 1
        if not match:
            continue
        name = match.group(1)
        if name not in GENERATORS:
            raise SystemExit(f"{source}: unknown generated part {name!r}; known: {', '.join(GENERATORS)}")
        while i < len(lines) and lines[i] != END:
            i += 1
        if i == len(lines):
            raise SystemExit(f"{source}: {line} has no {END}")
        out += [GENERATORS[name](), END]
        i += 1
    return "\n".join(out)


def pages() -> list[Path]:
    return sorted(DOCS.rglob("*.md"))


def stale() -> list[Path]:
    """The pages whose generated parts are not what the code makes now."""
    return [p for p in pages() if render(p.read_text(encoding="utf-8"), str(p)) != p.read_text(encoding="utf-8")]


def main(argv: list[str] | None = None) -> int:
    args = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    args.add_argument("--check", action="store_true", help="only list the pages out of date (exit 1 if any)")
    check = args.parse_args(argv).check
    with contextlib.redirect_stdout(io.StringIO()):
        out_of_date = stale()
    for page in out_of_date:
        rel = page.relative_to(ROOT)
        if check:
            print(f"{rel}: out of date; run python docs/generate.py")
        else:
            page.write_text(render(page.read_text(encoding="utf-8"), str(page)), encoding="utf-8")
            print(f"{rel}: rewritten")
    return 1 if check and out_of_date else 0


if __name__ == "__main__":
    sys.exit(main())
