"""The documentation site: it builds strictly, every page is in the navigation, the parts the
code decides are in step with it (the file formats with their JSON Schemas, the command line
with its parser, the STL signals with the code), the examples of the format pages load, and
the tutorial's files and Python do what its pages say.

The tutorial's pages mark their files: a line `<!-- file: PATH -->` before a fenced block
(`<!-- file: PATH exit: 1 -->`: `tfl-harness run PATH --fidelity kinematic` exits 1), and
`<!-- run -->` before a Python block that runs, in order, in the folder of those files; a
comment line after a `print(...)` is what it prints (up to a final `...`).
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from harness.campaign.spec import load_campaign, parse_campaign
from harness.cases import kinds
from harness.cases.loader import check_claims, load_case, parse_case
from harness.cli.main import main
from harness.falsify.problem import load_problem, parse_problem

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
TUTORIAL = DOCS / "tutorial"


def _generate():
    spec = importlib.util.spec_from_file_location("docs_generate", DOCS / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


generate = _generate()

FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.S | re.M)


def marked_blocks(text: str, marker: str) -> list[tuple[str, str]]:
    """(the marker's argument, the fenced block after it) for every `<!-- MARKER: ARG -->` line."""
    out = []
    for m in re.finditer(rf"^<!-- {marker}(?:: (.*?))? -->\n```\w*\n(.*?)^```$", text, re.M | re.S):
        out.append(((m.group(1) or "").strip(), m.group(2)))
    return out


def test_the_generated_parts_are_in_step_with_the_code():
    """The format tables (from the schemas), the command line (from the parser), the signals."""
    assert [str(p.relative_to(ROOT)) for p in generate.stale()] == [], "run: python docs/generate.py"


@pytest.mark.parametrize("kind", ["case", "campaign", "falsification"])
def test_every_key_of_a_schema_is_in_its_format_page(kind):
    """Independently of the generator: every property name the schema defines is a key of the page's table."""
    schema = generate.load_schema(kind)
    names = set()

    def walk(node):
        if isinstance(node, dict):
            names.update(node.get("properties", {}))
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(schema)
    page = (DOCS / "formats" / f"{kind}.md").read_text(encoding="utf-8")
    keys = set(re.findall(r"^\| `([^`]+)`", page, re.M))
    leaves = {k.rsplit(".", 1)[-1] for k in keys}
    levels = set(generate.load_schema("case")["properties"]["expect"]["properties"]["per_fidelity"]["properties"])
    missing = sorted(n for n in names - leaves if not (kind == "case" and n in levels))  # per_fidelity.LEVEL
    assert missing == []
    assert len(keys) >= 15


def test_the_generator_sees_a_schema_change(monkeypatch):
    """A key added to the schema makes the page out of date: the test above would fail."""
    original = generate.load_schema

    def changed(kind):
        schema = original(kind)
        if kind == "campaign":
            schema["properties"]["new_key"] = {"type": "integer", "description": "a key the page does not have"}
        return schema

    monkeypatch.setattr(generate, "load_schema", changed)
    assert DOCS / "formats" / "campaign.md" in generate.stale()


def test_the_case_schema_names_every_stl_signal():
    from harness.core.signals import SIGNALS

    text = generate.load_schema("case")["definitions"]["stl"]["description"]
    assert [s for s in SIGNALS if not re.search(rf"\b{s}\b", text)] == []


LOADERS = {
    "case": lambda data, where: check_claims(parse_case(data, "example")),
    "campaign": lambda data, where: parse_campaign(data, "example", ROOT / "campaigns"),
    "falsification": lambda data, where: parse_problem(data, "example", ROOT / "falsification"),
}


@pytest.mark.parametrize("kind", ["case", "campaign", "falsification"])
def test_the_example_of_each_format_page_loads(kind):
    page = (DOCS / "formats" / f"{kind}.md").read_text(encoding="utf-8")
    (example,) = [block for arg, block in marked_blocks(page, "example") if arg == kind]
    data = yaml.safe_load(example)
    assert kinds.kind_of(data) == kind
    LOADERS[kind](data, page)


# ---------------------------------------------------------------- the tutorial


def tutorial_pages() -> list[Path]:
    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))["nav"]
    (section,) = [entry["Tutorial"] for entry in nav if isinstance(entry, dict) and "Tutorial" in entry]
    return [DOCS / next(iter(item.values())) for item in section]


def _load_any(path: Path):
    kind = kinds.kind_of(yaml.safe_load(path.read_text(encoding="utf-8")))
    return kind, {"case": load_case, "campaign": load_campaign, "falsification": load_problem}[kind](path)


def test_the_tutorials_files_load_and_its_cases_run_as_it_says(tmp_path, monkeypatch, capsys):
    """Each file of the tutorial, in page order, as the reader writes it: it loads, and a case runs
    on kinematic with the exit code the page gives."""
    monkeypatch.chdir(tmp_path)
    seen = 0
    for page in tutorial_pages():
        for arg, block in marked_blocks(page.read_text(encoding="utf-8"), "file"):
            path, _, expect = arg.partition(" exit: ")
            target = tmp_path / path
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(block, encoding="utf-8")
            kind, _ = _load_any(target)
            if kind == "case":
                code = main(["run", path, "--fidelity", "kinematic"])
                assert code == int(expect or 0), f"{page.name}: {path}"
            seen += 1
    capsys.readouterr()
    assert seen >= 6
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*.yaml")) == [
        "my_campaigns/corner_sweep.yaml",
        "my_cases/corner_110.yaml",
        "my_cases/corner_70.yaml",
        "my_falsification/corner_below_85.yaml",
    ]


def test_the_tutorials_python_runs_and_prints_what_it_shows(tmp_path, monkeypatch):
    """The Python page's blocks, run in order in the folder of the tutorial's files (kinematic
    runs, a 148-run campaign on the batch engine and a short search: a few seconds)."""
    for page in tutorial_pages():
        for arg, block in marked_blocks(page.read_text(encoding="utf-8"), "file"):
            target = tmp_path / arg.partition(" exit: ")[0]
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(block, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    text = (TUTORIAL / "python.md").read_text(encoding="utf-8")
    blocks = [block for _, block in marked_blocks(text, "run")]
    assert len(blocks) >= 4
    namespace: dict = {}
    checked = 0
    for block in blocks:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(block, "python.md", "exec"), namespace)
        lines = block.splitlines()
        for line, after in zip(lines, lines[1:]):
            if line.startswith("print(") and after.startswith("# "):
                shown = after[2:].split("...", 1)[0]
                assert shown in out.getvalue(), f"{line}: shown {after!r}, printed {out.getvalue()!r}"
                checked += 1
    assert checked >= 4


# ---------------------------------------------------------------- the site


def pages() -> set[str]:
    return {str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md")}


def nav_pages() -> set[str]:
    found = set()

    def walk(node):
        if isinstance(node, str):
            found.add(node)
        elif isinstance(node, list):
            for item in node:
                walk(item)
        elif isinstance(node, dict):
            for value in node.values():
                walk(value)

    walk(yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))["nav"])
    return found


def test_every_page_is_in_the_navigation_and_every_entry_is_a_page():
    assert sorted(pages() - nav_pages()) == [], "add the page to nav in mkdocs.yml"
    assert sorted(nav_pages() - pages()) == []


#: What a page for users does not speak of: issue numbers, the project's history, folders outside the repo.
FORBIDDEN = re.compile(r"(?i)\bissues?\b|(?<![\w/])#\d+\b|\bsessions?\b|\.\./\.\./|/work/|shared/notes")
#: A citation of another project's tracker as a source ("nickovic/rtamt issues #179 and #201") is
#: not this project's history: it names the project, so it is taken out of the line before the check.
CITATION = re.compile(r"\b[\w.-]+/[\w.-]+ issues? #\d+(?:(?:,| and) #\d+)*")


def test_no_page_speaks_of_issues_sessions_or_folders_outside_the_repo():
    found = []
    for path in sorted(DOCS.rglob("*.md")) + [ROOT / "mkdocs.yml", ROOT / "CHANGELOG.md", ROOT / "README.md"]:
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if FORBIDDEN.search(CITATION.sub("", line)):
                found.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert found == []


def test_a_citation_of_another_tracker_is_allowed_and_this_projects_issues_are_not():
    assert not FORBIDDEN.search(CITATION.sub("", "rtamt's tracker, nickovic/rtamt issues #179 and #201"))
    assert not FORBIDDEN.search(CITATION.sub("", "yujinrobot/kobuki issue #389 gives the value"))
    for line in ("issue 7's margin", "fixed in #12", "the issue's corner space", "see rtamt issue #179"):
        assert FORBIDDEN.search(CITATION.sub("", line)), line


def _slug(heading: str) -> str:
    """A heading's anchor as Python-Markdown's toc (and GitHub) make it:
    `The monitor and Python 3.13` -> `the-monitor-and-python-313`."""
    text = re.sub(r"[^\w\s-]", "", heading.replace("`", "")).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def test_the_readmes_links_are_files_of_the_repo_and_their_anchors_headings():
    """The strict build does not see README.md: its relative links (to docs/*.md and their
    sections) must work on GitHub, so each names a file of the checkout and, with #anchor, a
    heading of that file."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    links = [t for t in re.findall(r"\]\(([^)\s]+)\)", text) if not re.match(r"[a-z]+://", t)]
    assert len(links) >= 20
    broken = []
    for link in links:
        target, _, anchor = link.partition("#")
        path = ROOT / target
        if not path.exists():
            broken.append(link)
        elif anchor:
            headings = re.findall(r"^#+ (.+)$", path.read_text(encoding="utf-8"), re.M)
            if anchor not in {_slug(h) for h in headings}:
                broken.append(link)
    assert broken == []
    assert _slug("Falsification: what the searches find") == "falsification-what-the-searches-find"


def test_the_site_builds_strictly(tmp_path):
    """`mkdocs build --strict` (the `docs` extra): a warning (a broken link or anchor, a page
    out of the navigation, a docstring mkdocstrings cannot read) fails it. About 5 s."""
    if importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings") is None:
        pytest.skip("mkdocs is not installed (pip install -e '.[docs]')")
    site = tmp_path / "site"
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    api = (site / "reference" / "api" / "index.html").read_text(encoding="utf-8")
    for name in ("load_case", "run_case", "run_suite", "run_campaign", "falsify", "to_dataframe"):
        assert name in api
    assert "pytest -k" in api  # a docstring, rendered
    case = (site / "formats" / "case" / "index.html").read_text(encoding="utf-8")
    assert "controller.rotate_until_deg" in case
    for page in ("first-case", "levels", "campaign", "falsification", "own-repo", "python"):
        assert (site / "tutorial" / page / "index.html").is_file()
