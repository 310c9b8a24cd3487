"""`suite --junitxml PATH`: the suite's runs as a JUnit XML file, as `pytest --junitxml` writes one.

One `<testsuite>` (inside `<testsuites>`) with a `<testcase>` per run: `name` the run's id
`name[level]` (the pytest plugin's), `classname` the case file's name without its suffix,
`file` the case file, `time` the seconds from the previous run's end to its own (the batch
engine runs many at once: its runs share the time of their block). A run that fails has a
`<failure>` whose `message` lists the criteria that did not hold; a run that cannot be made
(BAD INPUT) an `<error>` with its one-line message; the runs `--maxfail` left undone are not
listed (the suite's `skipped` counts none). CI tools (GitLab, Jenkins, GitHub's test reporters)
read it as they read pytest's.
"""

from __future__ import annotations

import socket
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from harness.atomic import write_text


def _criteria_text(row: Mapping[str, Any]) -> str:
    """The run's criteria, one per line: name, expected, actual, margin, verdict."""
    lines = []
    for c in row.get("criteria") or []:
        verdict = "pass" if c.get("passed") else "FAIL"
        lines.append(f"{c['name']}: expected {c.get('expected')}, got {c.get('actual')}, margin {c.get('margin')}: {verdict}")
    return "\n".join(lines)


def junit_xml(rows: Sequence[Mapping[str, Any]], times: Sequence[float], name: str = "tfl-harness suite") -> str:
    """The JUnit XML text of suite `rows` (`sim.suite` rows) with each run's seconds `times[i]`."""
    failures = sum(r.get("result") == "FAIL" for r in rows)
    errors = sum(r.get("result") not in ("pass", "FAIL") for r in rows)
    total = sum(times)
    suites = ET.Element("testsuites", name="tfl-harness")
    suite = ET.SubElement(
        suites,
        "testsuite",
        name=name,
        errors=str(errors),
        failures=str(failures),
        skipped="0",
        tests=str(len(rows)),
        time=f"{total:.3f}",
        timestamp=datetime.now(UTC).astimezone().isoformat(timespec="seconds"),
        hostname=socket.gethostname(),
    )
    for row, seconds in zip(rows, times):
        source = str(row.get("source") or "")
        case = ET.SubElement(
            suite,
            "testcase",
            classname=Path(source).stem if source else str(row.get("scenario")),
            name=f"{row.get('scenario')}[{row.get('fidelity', '-')}]",
            file=source,
            time=f"{seconds:.3f}",
        )
        result = row.get("result")
        if result == "FAIL":
            failure = ET.SubElement(case, "failure", message=str(row.get("failed") or "an expectation failed"))
            failure.text = _criteria_text(row)
        elif result != "pass":
            error = ET.SubElement(case, "error", message=str(row.get("failed") or result))
            error.text = str(row.get("failed") or "")
    ET.indent(suites)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(suites, encoding="unicode") + "\n"


def write_junit(target: str | Path, rows: Sequence[Mapping[str, Any]], times: Sequence[float], name: str) -> Path:
    """Write `junit_xml(rows, times, name)` to `target`, whole or not at all."""
    write_text(target, junit_xml(rows, times, name))
    return Path(target)
