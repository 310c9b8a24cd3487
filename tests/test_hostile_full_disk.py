"""A full disk under every writer: the error is one line, exit 2, naming the file (or standard
output for `--json -`); nothing is written half; a sweep's journal keeps its rows before the one
that could not be written, and a resume once there is room gives the table of a clean run.

Three kinds of full disk:
- `os.write` made to fail on the journal (in this process): at the first, a middle or the last
  row; at its first byte, after a part of the line, or returning 0; ENOSPC, EDQUOT, EFBIG, EIO
  (12 variants, about 10 s);
- standard output on /dev/full under `run`, `sweep` and `falsify` with `--json -`;
- a real file system too small (a tmpfs mounted in a user namespace with `unshare -rm`; skipped
  where that is not allowed), sized from a clean sweep's files so that each output in turn is the
  one that finds the disk full. The default run fills it at the journal and at the map (about
  15 s); `TFL_FULL_DISK_ALL=1` at each of the seven files of the folder (about 45 s).
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import harness.campaign.folder as folder_module
from harness.campaign.engine import JOURNAL, read_journal
from harness.campaign.spec import load_campaign
from harness.campaign.sweep import OUTPUTS
from harness.cli.main import main
from harness.paths import data_path

TFL = str(Path(sys.executable).parent / "tfl-harness")  # the console script, as a user runs it
TURN_CASE = data_path("test_cases") / "turn_085_left.yaml"
FALSIFY = data_path("falsification") / "corner_holds_below_60.yaml"
ROOT = Path(__file__).resolve().parent.parent


def write_campaign(folder: Path, turns: list[float]) -> Path:
    base = yaml.safe_load(TURN_CASE.read_text())
    base.update({"fidelity": ["kinematic"], "duration": 4.0})
    spec = {
        "name": "full",
        "base": base,
        "path": {"corner": {"turn_deg": 0, "leg_in": 0.5, "leg_out": 0.5}},
        "axes": {"path.corner.turn_deg": {"values": turns}, "controller.speed": {"values": [0.2, 0.3]}},
    }
    path = folder / "full.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def one_error_line(captured) -> str:
    assert "Traceback" not in captured.err + captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    return lines[0]


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


# --- the journal, os.write failing ------------------------------------------------------------


class FailingJournal:
    """os.write, failing on the journal's file from its `row`-th line (1-based) as `mode` says;
    every other file descriptor is written as usual."""

    ERRORS = {"enospc": errno.ENOSPC, "edquot": errno.EDQUOT, "efbig": errno.EFBIG, "eio": errno.EIO}

    def __init__(self, journal: Path, row: int, mode: str, code: str) -> None:
        self.journal, self.row, self.mode, self.code = journal, row, mode, self.ERRORS[code]
        self.real = os.write
        self.lines = 0
        self.failed = False

    def _is_journal(self, fd: int) -> bool:
        try:
            st, target = os.fstat(fd), os.stat(self.journal)
        except OSError:
            return False
        return (st.st_dev, st.st_ino) == (target.st_dev, target.st_ino)

    def __call__(self, fd, data):
        if not self._is_journal(fd):
            return self.real(fd, data)
        if self.failed:  # the disk stays full
            raise OSError(self.code, os.strerror(self.code))
        self.lines += 1
        if self.lines < self.row:
            return self.real(fd, data)
        self.failed = True
        if self.mode == "first byte":
            raise OSError(self.code, os.strerror(self.code))
        if self.mode == "returns 0":
            return 0
        return self.real(fd, bytes(data)[: len(data) // 2])  # "a part": half the line, then the error


@pytest.fixture(scope="module")
def clean_table(tmp_path_factory):
    root = tmp_path_factory.mktemp("clean")
    path = write_campaign(root, [30.0, 120.0])
    assert main(["sweep", str(path), "--out", str(root / "out")]) in (0, 1)
    return (root / "out" / "table.csv").read_text()


#: (row, mode, error): every row position with every way of failing on ENOSPC, and the other errors once.
JOURNAL_FAULTS = [(row, mode, "enospc") for row in (1, 2, 4) for mode in ("first byte", "a part", "returns 0")] + [
    (2, "a part", code) for code in ("edquot", "efbig", "eio")
]


@pytest.mark.parametrize("row, mode, code", JOURNAL_FAULTS)
def test_a_journal_that_cannot_be_written_keeps_its_rows_and_resumes(tmp_path, capsys, monkeypatch, clean_table, row, mode, code):
    path = write_campaign(tmp_path, [30.0, 120.0])
    out = tmp_path / "out"
    fault = FailingJournal(out / JOURNAL, row, mode, code)
    monkeypatch.setattr(folder_module.os, "write", fault)
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    monkeypatch.undo()
    line = one_error_line(capsys.readouterr())
    strerror = os.strerror(errno.ENOSPC if mode == "returns 0" else FailingJournal.ERRORS[code])
    assert line == f"error: {out / JOURNAL}: cannot write: {strerror}; the rows before are kept: rerun to resume"
    assert "standard output" not in line
    data = (out / JOURNAL).read_bytes()
    assert data.count(b"\n") == row - 1 and (not data or data.endswith(b"\n"))  # no half row
    assert len(read_journal(out, load_campaign(path))) == row - 1  # each kept row proves
    assert hidden(out) == [] and not (out / "table.csv").exists()
    # room again: the resume runs the rest and gives the clean table
    assert main(["sweep", str(path), "--out", str(out)]) in (0, 1)
    assert (out / "table.csv").read_text() == clean_table
    assert (out / JOURNAL).read_bytes().count(b"\n") == 4


# --- standard output on a full device -----------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["run", str(TURN_CASE), "--fidelity", "kinematic", "--json", "-"],
        ["sweep", "{campaign}", "--out", "{dir}/out", "--json", "-"],
        ["falsify", str(FALSIFY), "--budget", "3", "--out", "{dir}/f", "--json", "-"],
    ],
    ids=["run", "sweep", "falsify"],
)
def test_json_to_a_full_standard_output_says_standard_output(tmp_path, argv):
    campaign = write_campaign(tmp_path, [30.0])
    args = [a.format(campaign=campaign, dir=tmp_path) for a in argv]
    with open("/dev/full", "w") as full:
        proc = subprocess.run([TFL, *args], stdout=full, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[-1] == "error: --json -: standard output: cannot write: No space left on device", proc.stderr
    assert not [line for line in lines[:-1] if line.startswith("error")]


# --- a real file system that fills up ----------------------------------------------------------


def _can_mount() -> bool:
    if not shutil.which("unshare") or not sys.platform.startswith("linux"):
        return False
    probe = subprocess.run(
        [
            "unshare",
            "-rm",
            "sh",
            "-c",
            "d=$(mktemp -d) && mount -t tmpfs -o size=8k tmpfs $d && umount $d; rc=$?; rmdir $d; exit $rc",
        ],
        capture_output=True,
    )
    return probe.returncode == 0


PAGE = 4096
#: The order a sweep writes its folder's files in (campaign.json first, the manifest last).
ORDER = ("campaign.json", "rows.jsonl", "table.csv", "table.parquet", "summary.txt", "summary.json", "map.png", "manifest.json")
ALL = bool(os.environ.get("TFL_FULL_DISK_ALL"))


def _pages(size: int) -> int:
    return -(-size // PAGE)


@pytest.fixture(scope="module")
def clean_folder(tmp_path_factory):
    root = tmp_path_factory.mktemp("disk")
    path = write_campaign(root, [20.0, 60.0, 100.0, 140.0, 170.0])
    proc = subprocess.run([TFL, "sweep", str(path), "--out", str(root / "clean")], capture_output=True, text=True)
    assert proc.returncode in (0, 1), proc.stderr
    return path, root / "clean", proc.returncode


@pytest.mark.skipif(not _can_mount(), reason="needs `unshare -rm` and a tmpfs mount in a user namespace")
@pytest.mark.parametrize("victim", ORDER[1:] if ALL else ("rows.jsonl", "map.png"))
def test_a_real_full_disk_names_the_file_that_did_not_fit_and_the_resume_completes(tmp_path, clean_folder, victim):
    """The tmpfs holds the files written before `victim` and not `victim` (half of the journal's
    pages; one page short for the others): the sweep fails naming `victim`; every file present is
    the clean run's, whole (the journal: its first lines); then the disk grows and the resume
    gives the clean folder's table, summary and exit code."""
    assert set(ORDER) == set(OUTPUTS)
    campaign, clean, clean_rc = clean_folder
    sizes = {name: (clean / name).stat().st_size for name in ORDER}
    before = sum(_pages(sizes[name]) for name in ORDER[: ORDER.index(victim)])
    room = before + (_pages(sizes[victim]) // 2 if victim == "rows.jsonl" else _pages(sizes[victim]) - 1)
    mnt, results = tmp_path / "mnt", tmp_path / "results"
    mnt.mkdir()
    results.mkdir()
    script = f"""
        mount -t tmpfs -o size={room * PAGE} tmpfs {mnt} || exit 99
        {TFL} sweep {campaign} --out {mnt}/out > /dev/null 2> {results}/err1; echo $? > {results}/rc1
        ls -A {mnt}/out > {results}/ls1; cp -r {mnt}/out {results}/full
        mount -o remount,size=16m {mnt}
        {TFL} sweep {campaign} --out {mnt}/out > /dev/null 2> {results}/err2; echo $? > {results}/rc2
        cp -r {mnt}/out {results}/resumed
    """
    proc = subprocess.run(["unshare", "-rm", "sh", "-c", script], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    err = (results / "err1").read_text()
    assert (results / "rc1").read_text().strip() == "2", err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"error: {mnt}/out/{victim}: cannot write: ") and "No space left on device" in err, err
    present = (results / "ls1").read_text().split()
    assert not [name for name in present if name.startswith(".")]  # no temporary file left behind
    assert present == sorted(ORDER[: ORDER.index(victim) + (victim == "rows.jsonl")])
    for name in present:
        got, want = (results / "full" / name).read_bytes(), (clean / name).read_bytes()
        if name == "rows.jsonl":  # the rows that fitted, each whole (rows arrive in any order)
            kept, rows = set(got.splitlines()), set(want.splitlines())
            assert got.endswith(b"\n") and (kept < rows if victim == "rows.jsonl" else kept == rows)
        elif name != "table.parquet":  # Parquet's metadata may name the writer's run
            assert got == want, name
    assert (results / "rc2").read_text().strip() == str(clean_rc), (results / "err2").read_text()
    for name in ("table.csv", "summary.txt", "summary.json"):
        assert (results / "resumed" / name).read_bytes() == (clean / name).read_bytes(), name
