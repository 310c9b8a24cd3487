"""`tfl-harness list`: the shipped library (cases, campaigns, falsification specs), each with its
one-line description; every command that takes a FILE also takes these names from any folder."""

from __future__ import annotations

from harness.cases import library
from harness.cases.kinds import CAMPAIGN, CASE, FALSIFICATION
from harness.cli.common import EXIT_OK, JSON_OUT
from harness.output.report import console, plain, write_json

#: `--kind` choices -> the library's kinds, and the heading and command of each.
KINDS = {"cases": CASE, "campaigns": CAMPAIGN, "falsification": FALSIFICATION}
HEADINGS = {
    CASE: "cases (tfl-harness run NAME, compare NAME, sensitivity NAME)",
    CAMPAIGN: "campaigns (tfl-harness sweep NAME)",
    FALSIFICATION: "falsification specs (tfl-harness falsify NAME)",
}


def cmd_list(args) -> int:
    kinds = tuple(KINDS[k] for k in args.kind) if args.kind else tuple(KINDS.values())
    found = library.entries(kinds)
    if args.json:
        data = [{"kind": e.kind, "name": e.name, "path": str(e.path), "description": e.description} for e in found]
        write_json(data, args.json)
        if args.json == "-":
            return EXIT_OK
    out = console()
    width = max((len(e.name) for e in found), default=0)
    for kind in kinds:
        of_kind = [e for e in found if e.kind == kind]
        out.print(plain(f"{HEADINGS[kind]}: {len(of_kind)} in {library.folder(kind)}"))
        for e in of_kind:
            out.print(plain(f"  {e.name.ljust(width)}  {e.description}"), soft_wrap=True)
    return EXIT_OK


def register(sub) -> None:
    p = sub.add_parser(
        "list",
        help="list the shipped cases, campaigns and falsification specs, each with its description",
        description="List the shipped library: its cases, campaigns and falsification specs, each by the name the "
        "commands take from any folder (tfl-harness run turn_060_left; a file of that name in the current folder "
        "takes precedence), with its one-line description. Exit 0.",
    )
    p.add_argument("--kind", nargs="+", choices=tuple(KINDS), help="only these kinds (default: all)")
    p.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the list as JSON to PATH ('-' for standard output)")
    p.set_defaults(func=cmd_list)
