"""The credibility page's evidence exists: every test it names is a test of the tree, every
page and section it links is there, and the page is what the table in code makes."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from harness.analysis.credibility import FACTORS, NASA_FACTORS, named_pages, named_tests

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
#: ASME V&V 40's credibility factors, and NASA-STD-7009A's beyond verification and validation.
VV40 = (
    "Code verification",
    "Calculation verification",
    "Model form",
    "Model inputs",
    "Test samples and test conditions",
    "Equivalence of inputs and outputs",
    "Output comparison",
    "Applicability",
)
NASA = ("Input pedigree", "Results uncertainty", "Results robustness", "Use history")


def functions_of(path: Path) -> set[str]:
    """The test functions of a test file: module-level `test_*` and `Test*` classes' `test_*` methods."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)}
    for cls in (n for n in tree.body if isinstance(n, ast.ClassDef)):
        names |= {f"{cls.name}::{n.name}" for n in cls.body if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)}
    return {n for n in names if n.split("::")[-1].startswith("test")}


def slug(heading: str) -> str:
    """The anchor Python-Markdown's toc gives a heading (lower case, punctuation dropped, spaces to -)."""
    text = re.sub(r"[^\w\s-]", "", heading.strip().lower())
    return re.sub(r"[-\s]+", "-", text).strip("-")


def anchors(page: Path) -> set[str]:
    text = page.read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # no headings inside code blocks
    return {slug(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.+?)\s*$", text, flags=re.M)}


def test_the_tables_hold_every_factor_of_both_standards_once():
    assert tuple(f.name for f in FACTORS) == VV40
    assert tuple(f.name for f in NASA_FACTORS) == NASA
    for f in (*FACTORS, *NASA_FACTORS):
        assert f.asks and f.evidence and f.tests and f.pages, f.name


@pytest.mark.parametrize("node", named_tests())
def test_every_named_test_exists(node):
    file, _, name = node.partition("::")
    path = ROOT / file
    assert path.is_file() and file.startswith("tests/test_"), f"{node}: no such test file"
    assert "[" not in name, f"{node}: name the test function, without its parameters"
    assert name in functions_of(path), f"{node}: no such test in {file}"


@pytest.mark.parametrize("link", named_pages())
def test_every_linked_page_and_section_exists(link):
    page, _, anchor = link.partition("#")
    path = DOCS / page
    assert path.is_file(), f"{link}: no such page under docs/"
    if anchor:
        assert anchor in anchors(path), f"{link}: no such section in {page}"


def test_a_missing_test_or_section_is_seen(tmp_path):
    (tmp_path / "test_x.py").write_text("def test_here():\n    pass\n\nclass TestGroup:\n    def test_in(self):\n        pass\n")
    assert functions_of(tmp_path / "test_x.py") == {"test_here", "TestGroup::test_in"}
    (tmp_path / "p.md").write_text("# Title\n\n## The field level's default uncertainty\n\n```\n# not a heading\n```\n")
    assert anchors(tmp_path / "p.md") == {"title", "the-field-levels-default-uncertainty"}


def test_the_page_names_every_test_and_is_in_the_navigation():
    text = (DOCS / "credibility.md").read_text(encoding="utf-8")
    for node in named_tests():
        assert f"`{node}`" in text, node
    assert "credibility.md" in (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
