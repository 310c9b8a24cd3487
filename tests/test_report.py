"""The HTML report (`--report DIR`) of run, suite, compare, sweep and falsify: a folder that opens
from the file system with nothing from outside it, checked in headless Chromium where it is
installed (Debian's `chromium`): no JavaScript error, no request outside DIR, not blank, every
case and level named, a failing case's criterion with the time of its worst moment.

`TFL_REPORT_SCREENSHOT=docs/images/report.png pytest tests/test_report.py -k suite_report` saves
the browser's screenshot of the suite report there (the README's picture), and of its failing
case's page beside it (`report_run.png`)."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import pytest
import yaml
from browser import chromium_path, open_page

from harness.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "test_cases"
BROWSER = chromium_path()
needs_browser = pytest.mark.skipif(BROWSER is None, reason="no Chromium installed (Debian: apt-get install chromium)")


def small_suite(tmp_path) -> Path:
    """Two cases: fig. 8 on kinematic and mujoco (holds), fig. 7 expected to go forward (fails)."""
    folder = tmp_path / "cases"
    folder.mkdir()
    fig8 = yaml.safe_load((CASES / "paper_fig8_kobuki_acute.yaml").read_text())
    fig8["fidelity"] = ["kinematic", "mujoco"]
    for data in (fig8, fig7 := yaml.safe_load((CASES / "paper_fig7_kobuki_obtuse.yaml").read_text())):
        data.pop("plant", None)  # their populations of robots belong to mujoco-field
        data["expect"].pop("per_fidelity", None)
    (folder / "fig8.yaml").write_text(yaml.safe_dump(fig8))
    fig7.update(name="fig7_expected_forward", fidelity=["kinematic"])
    fig7["expect"] = {"directions": ["forward", "forward"], "stl": {"no_reversal": "always (progress_rate >= -0.01)"}}
    (folder / "fig7.yaml").write_text(yaml.safe_dump(fig7))
    return folder


def no_remote_references(folder: Path) -> None:
    """No page names a script, style, image or link outside the folder (checked without a browser)."""
    for page in folder.rglob("*.html"):
        text = page.read_text()
        for attr in re.findall(r"""(?:src|href)\s*=\s*["']([^"']+)["']""", text):
            assert not re.match(r"^[a-z]+:", attr) and not attr.startswith("//"), (page, attr)
            if not attr.startswith("#"):
                assert (page.parent / attr.split("#")[0]).resolve().is_file(), (page, attr)


def check_in_browser(page: Path, folder: Path, shot: Path):
    check = open_page(page.resolve().as_uri(), shot)
    assert check.ready, "report.js never finished"
    assert not check.exceptions, check.exceptions
    assert not check.console_errors, check.console_errors
    assert not check.failed_requests, check.failed_requests
    root = folder.resolve().as_uri() + "/"
    outside = [u for u in check.requests if not u.startswith(root)]
    assert not outside, outside
    assert len(check.text) > 500, "blank page"
    assert check.plots == check.figures, (check.plots, check.figures)
    from PIL import Image  # Pillow comes with matplotlib

    with Image.open(shot) as image:
        colours = image.convert("RGB").getcolors(maxcolors=1_000_000)
    assert colours is not None and len(colours) > 50, "the screenshot is blank"
    return check


def test_suite_report(tmp_path, capsys, monkeypatch):
    small_suite(tmp_path)  # into tmp_path / "cases"
    report = tmp_path / "report"
    monkeypatch.chdir(tmp_path)  # relative folders, as a user types them (and as the README's screenshot shows)
    assert main(["suite", "cases", "--report", "report"]) == 1
    index = report / "index.html"
    text = index.read_text()
    assert "tfl-harness suite cases --report report" in text
    for name in ("fig8", "paper_fig8_kobuki_acute", "fig7_expected_forward", "kinematic", "mujoco"):
        assert name in text
    # the failing case's row names its failing criterion and the time of its worst moment
    runs = re.search(r'<table class="sortable" id="runs">.*?</table>', text, re.S).group(0)
    row = re.search(r'<tr class="fail">.*?</tr>', runs, re.S).group(0)
    assert "fig7_expected_forward" in row and "stl.no_reversal" in row and "direction[1]" in row
    assert re.search(r"at <b>t = 2\.\d+ s</b>", row)  # the reversal begins at the corner, t = 2.25 s
    pages = sorted((report / "runs").glob("*.html"))
    assert len(pages) == 3 and (report / "assets" / "plotly.min.js").stat().st_size > 1_000_000
    no_remote_references(report)
    if BROWSER is None:
        pytest.skip("no Chromium installed (Debian: apt-get install chromium): the static checks passed")
    shot = Path(os.environ.get("TFL_REPORT_SCREENSHOT") or tmp_path / "report.png")
    check_in_browser(index, report, shot)
    failing = next(p for p in pages if "fig7_expected_forward" in p.name)
    run_shot = shot.with_name(shot.stem + "_run.png") if os.environ.get("TFL_REPORT_SCREENSHOT") else tmp_path / "run.png"
    check = check_in_browser(failing, report, run_shot)
    assert "stl.no_reversal" in check.text and "fails for" in check.text and check.plots == 2


def test_a_second_report_replaces_the_first_and_another_folder_is_refused(tmp_path, capsys):
    report = tmp_path / "r"
    case = CASES / "paper_fig8_kobuki_acute.yaml"
    assert main(["run", str(case), "--fidelity", "kinematic", "--report", str(report)]) == 0
    first = (report / "index.html").read_text()
    assert main(["run", str(CASES / "paper_fig7_kobuki_obtuse.yaml"), "--fidelity", "kinematic", "--report", str(report)]) == 0
    second = (report / "index.html").read_text()
    assert "paper_fig8" in first and "paper_fig8" not in second and "paper_fig7" in second
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary folder left
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main(["run", str(case), "--fidelity", "kinematic", "--report", str(other)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a tfl-harness report" in err and (other / "notes.txt").read_text() == "mine"


@needs_browser
def test_run_report_of_four_levels(tmp_path):
    report = tmp_path / "r"
    assert main(["run", str(CASES / "paper_fig7_kobuki_obtuse.yaml"), "--report", str(report)]) == 0
    no_remote_references(report)
    check = check_in_browser(report / "index.html", report, tmp_path / "run.png")
    for level in ("kinematic", "mujoco-ideal", "mujoco", "mujoco-field"):
        assert f"fidelity {level}" in check.text
    # every level's path in one figure, each level's signals, and the signals of mujoco-field's
    # failing robot (7 of its 8 robots reverse, as the case records)
    assert check.plots == 6
    assert "mujoco-field / python, robot 7" in (report / "index.html").read_text()


@needs_browser
def test_sweep_report_of_the_corner_map(tmp_path):
    report = tmp_path / "r"
    assert (
        main(["sweep", str(ROOT / "campaigns" / "corner_map.yaml"), "--out", str(tmp_path / "o"), "--report", str(report)]) == 1
    )
    no_remote_references(report)
    check = check_in_browser(report / "index.html", report, tmp_path / "sweep.png")
    assert "holds on 285 of 584 runs" in check.text and "fails on 299" in check.text
    assert "584 of 584 rows shown" in check.text  # the filter counted every row
    assert (report / "map.png").is_file()
    assert check.plots == 1  # the interactive map of the campaign's one level
    page = (report / "index.html").read_text()
    from harness.campaign.report import RUN_PAGES

    links = re.findall(r'<td class="num"><a href="(runs/[^"]+)">(\d+)</a></td>', page)
    assert 0 < len(links) <= RUN_PAGES and f"at most {RUN_PAGES}" in page
    for href, index in links:  # each linked failing run has its page, and the map opens it
        run_page = (report / href).read_text()
        assert f"scenario {index}" in run_page and ">FAIL<" in run_page
        assert f'"{href}"' in page
    rows = page[page.index('id="rows"') :]
    assert "@" not in rows and "missed at segment" in page  # outcomes in words
    assert "<th>seed</th>" not in rows  # no level of the campaign draws a seed
    (script,) = re.findall(r'<script type="application/json" id="map-kinematic-\d+">(.*?)</script>', page)
    cells = [(text, link) for trace in json.loads(script)["data"] for text, link in zip(trace["text"], trace["customdata"])]
    assert len(cells) == 584 and {link for _, link in cells if link} == {href for href, _ in links}
    for text, _ in cells:  # what the map's hover says of each cell
        assert text.startswith("scenario ") and "<br>outcome: " in text and "<br>least margin: " in text


@needs_browser
def test_falsify_report(tmp_path):
    report = tmp_path / "r"
    problem = ROOT / "falsification" / "corner_heads_forward.yaml"
    code = main(["falsify", str(problem), "--budget", "25", "--out", str(tmp_path / "o"), "--report", str(report)])
    assert code == 1
    no_remote_references(report)
    check = check_in_browser(report / "index.html", report, tmp_path / "falsify.png")
    assert "falsified in 1 of 1 searches" in check.text and "The falsifying run" in check.text
    assert check.plots == 4  # convergence, samples over the space, the run's path and signals


def test_falsify_report_over_a_categorical_axis(tmp_path):
    # a list of names as an axis (the corner strategy here, a smoother on a robot's space): the
    # samples' figure puts each name at the middle of its share and ticks it by name; the hover
    # and the page's space show the names
    spec = yaml.safe_load((ROOT / "falsification" / "corner_heads_forward.yaml").read_text())
    spec["base"] = str(CASES / "turn_060_left.yaml")
    spec["space"] = {"controller.corner": ["none", "arc"], "path.corner.turn_deg": [0, 92]}
    spec.update(optimizer="random", budget=4)
    problem = tmp_path / "categorical.yaml"
    problem.write_text(yaml.safe_dump(spec))
    report = tmp_path / "r"
    assert main(["falsify", str(problem), "--out", str(tmp_path / "o"), "--report", str(report)]) in (0, 1)
    page = (report / "index.html").read_text()
    figures = [json.loads(t) for t in re.findall(r'<script type="application/json"[^>]*>(.*?)</script>', page, re.S)]
    space = next(f for f in figures if "the 4 samples over the space" in f["layout"]["title"]["text"])
    assert space["layout"]["xaxis"]["ticktext"] == ["none", "arc"]
    assert set(space["data"][0]["x"]) <= {0.25, 0.75} and any(" = arc" in t or " = none" in t for t in space["data"][0]["text"])
    assert "in {none, arc}" in page
    if BROWSER is not None:
        check = check_in_browser(report / "index.html", report, tmp_path / "falsify.png")
        assert check.plots == 4


@needs_browser
def test_compare_report(tmp_path):
    report = tmp_path / "r"
    assert main(["compare", str(CASES / "turn_030_left.yaml"), "--report", str(report)]) == 0
    check = check_in_browser(report / "index.html", report, tmp_path / "compare.png")
    assert "distance to kinematic" in check.text or check.plots == 6


def test_without_a_browser_the_browser_test_says_why(monkeypatch):
    import browser

    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert browser.chromium_path() is None


def test_a_population_of_robots_is_in_the_report(tmp_path, capsys):
    """On mujoco-field fig. 7 is judged over its robots: the report names them, shows each
    criterion's share and worst robot, and a row per robot with the parameters the JSON gives."""
    report, data = tmp_path / "r", tmp_path / "run.json"
    case = CASES / "paper_fig7_kobuki_obtuse.yaml"
    assert main(["run", str(case), "--fidelity", "mujoco-field", "--report", str(report), "--json", str(data)]) == 0
    (run,) = json.loads(data.read_text())
    page = (report / "index.html").read_text()
    no_remote_references(report)
    n = len(run["samples"])
    assert n == 8 and f"fidelity mujoco-field, {n} robots" in page
    assert "<th>robots holding</th><th>worst robot (its margin)</th>" in page
    held = sum(s["passed"] for s in run["samples"])
    assert run["members"] == f"{held} of {n} robots"
    runs = page[page.index('<table class="sortable" id="runs">') :]
    runs = runs[: runs.index("</table>")]
    assert f"pass ({held} of {n} robots)" in runs
    failing = [s["sample"] for s in run["samples"] if not s["passed"]]
    assert failing, "the case records a failing robot"
    for robot in failing:  # each failing robot's path is drawn, and it is named beside the banner
        assert f'"name":"mujoco-field / python, robot {robot}: FAIL' in page
        assert f'<li class="fail"><b>robot {robot}</b>' in page
    assert "Every criterion holds." not in page
    for c in run["criteria"]:  # one row, one robot: the worst robot's margin and its worst moment
        if c["worst"] is not None:
            assert c["worst"]["sample"] == c["worst_robot"]["sample"]
    robots = page[page.index("<h3>Robots</h3>") : page.index("<h3>Segments</h3>")]
    rows = re.findall(r'<tr class="(pass|fail)"><td class="num">(\d+)</td><td class="num">(\d+)</td>(.*?)</tr>', robots)
    assert [int(index) for _, index, _, _ in rows] == [s["sample"] for s in run["samples"]]
    for (verdict, _, seed, cells), sample in zip(rows, run["samples"]):
        assert int(seed) == sample["seed"] and (verdict == "pass") == sample["passed"]
        shown = re.findall(r'<td class="num">([^<]*)</td>', cells)
        assert shown == [f"{v:.6g}" if isinstance(v, float) else str(v) for v in sample["params"].values()]
    for c in run["criteria"]:
        w = c["worst_robot"]
        assert f"robot {w['sample']} (" in page
    assert f"{held} of {n} robots pass every criterion" in page


def test_compare_report_has_the_comparison_table(tmp_path, capsys):
    """compare's report holds the terminal's table: each level's distances to kinematic and outcome."""
    from harness.output.report import fmt

    report, data = tmp_path / "r", tmp_path / "c.json"
    assert main(["compare", str(CASES / "turn_060_left.yaml"), "--report", str(report), "--json", str(data)]) == 0
    page = (report / "index.html").read_text()
    assert "<h2>Each level against kinematic</h2>" in page
    table = page[page.index("<h2>Each level against kinematic</h2>") :]
    table = table[: table.index("</table>")]
    levels = json.loads(data.read_text())["levels"]
    rows = re.findall(r'<tr class="(?:pass|fail)"><td class="nowrap">([^<]+)</td>(.*?)</tr>', table)
    assert [name for name, _ in rows] == [level["fidelity"] for level in levels]
    for (_, cells), level in zip(rows, levels):
        for key in ("time_to_goal", "max_deviation", "distance_to_kinematic_equal_time", "distance_to_kinematic_equal_arc"):
            assert f">{fmt(level[key])}<" in cells, (level["fidelity"], key)
        outcome = "-" if level["fidelity"] == "kinematic" else ("CHANGED" if level["changes_outcome"] else "same")
        assert f">{outcome}<" in cells


def test_a_report_folder_that_would_be_refused_is_refused_before_any_run(tmp_path, capsys, monkeypatch):
    """`sweep ... --report FOLDER` on a folder of the user's: one line, exit 2, and no run made."""
    import harness.cli.sweep as sweep_module

    other = tmp_path / "my_cases"
    other.mkdir()
    (other / "notes.txt").write_text("mine")

    def never(*args, **kwargs):
        raise AssertionError("a run was made")

    monkeypatch.setattr(sweep_module, "sweep", never)
    code = main(["sweep", "corner_map", "--out", str(tmp_path / "o"), "--report", str(other)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "not a tfl-harness report" in err
    assert not (tmp_path / "o").exists() and (other / "notes.txt").read_text() == "mine"
