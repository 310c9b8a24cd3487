"""Hostile use of the report folder (`--report DIR`) on every command that writes one: the
report touches only the files its manifest lists; a folder holding anything else, a symbolic
link, another output of the same command or its input inside DIR is refused in one line before
any run; the report it wrote last is replaced whole; nothing is left behind."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest
import yaml

from harness.cli import cases as cli_cases
from harness.cli import falsify as cli_falsify
from harness.cli import sweep as cli_sweep
from harness.cli.main import main
from harness.output import html

ROOT = Path(__file__).resolve().parent.parent
TURN = ROOT / "test_cases" / "turn_060_left.yaml"
CAMPAIGN = ROOT / "campaigns" / "corner_map.yaml"
SPEC = ROOT / "falsification" / "corner_reaches_goal.yaml"
#: Each command that writes a report, with its input ({case}, {dir}: a folder holding the case).
COMMANDS = {
    "run": ["run", "{case}", "--fidelity", "kinematic"],
    "compare": ["compare", "{case}"],
    "suite": ["suite", "{dir}", "--fidelity", "kinematic"],
    "sweep": ["sweep", str(CAMPAIGN), "--out", "{tmp}/sweep"],
    "falsify": ["falsify", str(SPEC), "--out", "{tmp}/falsify"],
}


class Ran(AssertionError):
    """A command ran its runs although it should have refused its outputs first."""


@pytest.fixture
def no_runs(monkeypatch):
    """Every command's work replaced by a failure: a refusal must come before it."""

    def ran(*args, **kwargs):
        raise Ran("the command ran before refusing its outputs")

    monkeypatch.setattr(cli_cases, "run_case", ran)
    monkeypatch.setattr(cli_cases, "run_suite", ran)
    monkeypatch.setattr(cli_sweep, "sweep", ran)
    monkeypatch.setattr(cli_falsify, "falsify", ran)


@pytest.fixture
def inputs(tmp_path) -> dict[str, str]:
    folder = tmp_path / "cases"
    folder.mkdir()
    data = yaml.safe_load(TURN.read_text())
    data["fidelity"] = ["kinematic"]
    data["expect"].pop("per_fidelity", None)
    case = folder / "turn.yaml"
    case.write_text(yaml.safe_dump(data))
    return {"case": str(case), "dir": str(folder), "tmp": str(tmp_path)}


def argv(command: str, fields: dict[str, str], *more: str) -> list[str]:
    return [a.format(**fields) for a in COMMANDS[command]] + [m.format(**fields) for m in more]


def one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err + captured.out
    return lines[0]


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def litter(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".tmp-" in p.name or ".old-" in p.name)


def a_report(target: Path) -> Path:
    """A report as the harness writes one (a run's, kinematic)."""
    assert main(["run", str(TURN), "--fidelity", "kinematic", "--report", str(target)]) == 0
    return target


# --- the folder holds what the report did not write -----------------------------------------------


def _foreign_file(report: Path) -> str:
    (report / "notes.txt").write_text("mine")
    return "notes.txt"


def _foreign_in_subfolder(report: Path) -> str:
    (report / "assets" / "mine.js").write_text("mine")
    return "assets/mine.js"


def _foreign_folder(report: Path) -> str:
    (report / "drafts").mkdir()
    return "drafts"


def _edited_page(report: Path) -> str:
    with open(report / "index.html", "a") as f:
        f.write("<!-- my note -->")
    return "index.html"


def _foreign_link(report: Path) -> str:
    (report / "link.html").symlink_to(report / "index.html")
    return "link.html"


def _bad_manifest(report: Path) -> str:
    (report / html.MANIFEST).write_text("not json")
    return html.MANIFEST


def _no_manifest(report: Path) -> str:
    (report / html.MANIFEST).unlink()
    return "not a tfl-harness report"


def _older_report(report: Path) -> str:
    (report / html.MANIFEST).unlink()
    (report / html.OLD_MARKER).write_text("written by tfl-harness --report\n")
    return "older tfl-harness"


SPOILERS = [
    _foreign_file,
    _foreign_in_subfolder,
    _foreign_folder,
    _edited_page,
    _foreign_link,
    _bad_manifest,
    _no_manifest,
    _older_report,
]


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("spoil", SPOILERS, ids=lambda f: f.__name__.strip("_"))
def test_a_folder_holding_what_the_report_did_not_write_is_refused_before_any_run(
    tmp_path, capsys, inputs, command, spoil, request
):
    report = a_report(tmp_path / "R")
    named = spoil(report)
    before = snapshot(report)
    request.getfixturevalue("no_runs")
    capsys.readouterr()
    assert main(argv(command, inputs, "--report", str(report))) == 2
    line = one_error_line(capsys)
    assert str(report) in line and named in line, line
    assert snapshot(report) == before and not litter(tmp_path)


@pytest.mark.parametrize("command", COMMANDS)
def test_a_folder_of_the_users_is_kept_whole(tmp_path, capsys, inputs, command, no_runs):
    mine = tmp_path / "mine"
    (mine / "sub").mkdir(parents=True)
    (mine / "sub" / "data.csv").write_text("1,2")
    assert main(argv(command, inputs, "--report", str(mine))) == 2
    assert "sub" in one_error_line(capsys)
    assert snapshot(mine) == {"sub/data.csv": b"1,2"}


# --- symbolic links ----------------------------------------------------------------------------


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("link_to", ["nowhere", "a-report", "a-file"])
def test_a_symbolic_link_as_the_report_is_refused_and_leaves_no_litter(tmp_path, capsys, inputs, command, link_to, request):
    if link_to == "a-report":
        target = a_report(tmp_path / "real")
    elif link_to == "a-file":
        target = tmp_path / "file.txt"
        target.write_text("mine")
    else:
        target = tmp_path / "nowhere"
    link = tmp_path / "R"
    link.symlink_to(target)
    request.getfixturevalue("no_runs")
    before = sorted(p.name for p in tmp_path.iterdir())
    capsys.readouterr()
    assert main(argv(command, inputs, "--report", str(link))) == 2
    assert "symbolic link" in one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == before and link.is_symlink()


# --- another output of the command, or its input, inside the report folder ------------------------

#: (command, the options naming an output or input inside R ({r}: the report folder)).
INSIDE = [
    ("run", ["--json", "{r}/runs.json"]),
    ("run", ["--plot", "{r}/p.png"]),
    ("run", ["--trajectory", "{r}/t.csv"]),
    ("run", ["--video", "{r}/v.mp4"]),
    ("compare", ["--json", "{r}/cmp.json"]),
    ("compare", ["--plot", "{r}/cmp.png"]),
    ("suite", ["--json", "{r}/rows.json"]),
    ("sweep", ["--json", "{r}/rows.json"]),
    ("sweep", ["--out", "{r}/sweep"]),
    ("sweep", ["--out", "{r}"]),
    ("falsify", ["--json", "{r}/f.json"]),
    ("falsify", ["--out", "{r}/falsify"]),
    ("falsify", ["--out", "{r}"]),
]


@pytest.mark.parametrize("command, options", INSIDE, ids=lambda x: "-".join(x) if isinstance(x, list) else x)
@pytest.mark.parametrize("existing", [False, True], ids=["no-report-yet", "over-its-report"])
def test_another_output_inside_the_report_folder_is_refused_naming_both(tmp_path, capsys, inputs, command, options, existing):
    report = tmp_path / "R"
    if existing:
        a_report(report)
    else:
        report.mkdir()
    before = snapshot(report)
    capsys.readouterr()
    with pytest.MonkeyPatch.context() as mp:
        for module, name in ((cli_cases, "run_case"), (cli_cases, "run_suite"), (cli_sweep, "sweep"), (cli_falsify, "falsify")):
            mp.setattr(module, name, lambda *a, **k: (_ for _ in ()).throw(Ran("ran")))
        code = main(_with(command, inputs, options, report))
    assert code == 2
    line = one_error_line(capsys)
    assert options[0] in line and str(report) in line, line
    assert snapshot(report) == before and not litter(tmp_path)


def _with(command: str, inputs: dict[str, str], options: list[str], report: Path) -> list[str]:
    base = argv(command, inputs)
    if options[0] == "--out":  # the command's own --out replaced
        i = base.index("--out")
        base = base[:i] + base[i + 2 :]
    return base + [o.format(r=report) for o in options] + ["--report", str(report)]


@pytest.mark.parametrize("command", ["run", "compare", "suite"])
def test_the_input_inside_the_report_folder_is_refused(tmp_path, capsys, command, no_runs):
    report = tmp_path / "R"
    report.mkdir()  # empty: the report may go there, but not over the cases it reads
    case = report / "turn.yaml"
    shutil.copy(TURN, case)
    fields = {"case": str(case), "dir": str(report), "tmp": str(tmp_path)}
    assert main(argv(command, fields, "--report", str(report))) == 2
    line = one_error_line(capsys)
    assert str(report) in line and "input" in line, line
    assert case.read_bytes() == TURN.read_bytes()


@pytest.mark.parametrize("command", ["sweep", "falsify"])
def test_a_base_case_inside_the_report_folder_is_refused(tmp_path, capsys, command, no_runs):
    report = tmp_path / "R"
    report.mkdir()
    source = CAMPAIGN if command == "sweep" else SPEC
    data = yaml.safe_load(source.read_text())
    base = (source.parent / data["base"]).resolve()
    shutil.copy(base, report / base.name)
    data["base"] = str(report / base.name)
    spec = tmp_path / source.name
    spec.write_text(yaml.safe_dump(data, sort_keys=False))
    assert main([command, str(spec), "--out", str(tmp_path / "out"), "--report", str(report)]) == 2
    line = one_error_line(capsys)
    assert str(report) in line and base.name in line, line


# --- the report it wrote last is replaced; what it writes is listed ---------------------------------


def test_the_report_written_last_is_replaced_and_its_manifest_lists_every_file(tmp_path):
    report = a_report(tmp_path / "R")
    manifest = json.loads((report / html.MANIFEST).read_text())
    on_disk = {p.relative_to(report).as_posix() for p in report.rglob("*") if p.is_file()} - {html.MANIFEST}
    assert set(manifest["files"]) == on_disk and "index.html" in on_disk
    for name, digest in manifest["files"].items():
        assert hashlib.sha256((report / name).read_bytes()).hexdigest() == digest
    first = (report / "index.html").read_text()
    fig7 = ROOT / "test_cases" / "paper_fig7_kobuki_obtuse.yaml"
    assert main(["run", str(fig7), "--fidelity", "kinematic", "--report", str(report)]) == 0
    second = (report / "index.html").read_text()
    assert "turn_060_left" in first and "turn_060_left" not in second and "paper_fig7" in second
    assert not litter(tmp_path)


def test_an_empty_folder_takes_a_report(tmp_path):
    (tmp_path / "R").mkdir()
    assert (a_report(tmp_path / "R") / "index.html").is_file()


def test_a_report_that_fails_while_written_leaves_the_older_one_and_no_litter(tmp_path, monkeypatch):
    report = a_report(tmp_path / "R")
    before = snapshot(report)

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(html.ReportFolder, "render", broken)
    assert main(["run", str(TURN), "--fidelity", "kinematic", "--report", str(report)]) == 2
    assert snapshot(report) == before and not litter(tmp_path)


def test_a_file_dropped_into_the_folder_during_the_run_is_kept(tmp_path, monkeypatch, capsys):
    report = a_report(tmp_path / "R")
    real = html.ReportFolder.render

    def drop_then_render(self, *args, **kwargs):
        (report / "dropped.txt").write_text("mine")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(html.ReportFolder, "render", drop_then_render)
    capsys.readouterr()
    assert main(["run", str(TURN), "--fidelity", "kinematic", "--report", str(report)]) == 2
    assert "dropped.txt" in one_error_line(capsys)
    assert (report / "dropped.txt").read_text() == "mine" and (report / "index.html").is_file() and not litter(tmp_path)
