"""Hostile use of the commands and their outputs: one rule (bad input is exit 2, one line naming
what the user gave), pipes that close, a MuJoCo that cannot start, outputs that alias each other,
and atomic outputs: every writer, interrupted, leaves nothing behind (SIGINT and SIGTERM included)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from harness.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
FIG8 = ROOT / "test_cases" / "paper_fig8_kobuki_acute.yaml"
TFL = str(Path(sys.executable).parent / "tfl-harness")  # the console script, as a user runs it
CLI = [TFL]


def one_error_line(captured) -> str:
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err + captured.out
    return lines[0]


def kinematic_copy(tmp_path, **changes) -> Path:
    data = yaml.safe_load(FIG8.read_text())
    data.update(fidelity=["kinematic"], **changes)
    data["expect"].pop("per_fidelity", None)
    data.pop("plant", None)  # its population of robots runs on mujoco-field only
    f = tmp_path / f"{data['name']}.yaml"
    f.write_text(yaml.safe_dump(data))
    return f


# --- outputs that alias the input or each other ----------------------------------------------


@pytest.mark.parametrize(
    "argv, words",
    [
        (["run", "{case}", "--json", "{case}"], "is the input case file"),
        (["run", "{case}", "--plot", "{dir}/same.png", "--json", "{dir}/./same.png"], "also the target of"),
        (["run", "{case}", "--plot", "{dir}/link.png", "--json", "{dir}/real.png"], "also the target of"),
        (["compare", "{case}", "--json", "{dir}/../{dirname}/{casename}"], "is the input case file"),
    ],
)
def test_outputs_that_alias_the_input_or_each_other_are_refused(tmp_path, capsys, argv, words):
    case = kinematic_copy(tmp_path)
    before = case.read_bytes()
    (tmp_path / "real.png").write_bytes(b"keep")
    (tmp_path / "link.png").symlink_to(tmp_path / "real.png")
    fields = {"case": case, "dir": tmp_path, "dirname": tmp_path.name, "casename": case.name}
    assert main([a.format(**fields) for a in argv]) == 2
    assert words in one_error_line(capsys.readouterr())
    assert case.read_bytes() == before and (tmp_path / "real.png").read_bytes() == b"keep"


# --- pipes, closed and full standard output ----------------------------------------------------


def test_a_closed_pipe_is_not_an_expectation_failure():
    proc = subprocess.run(
        f"{TFL} suite --fidelity kinematic | head -c 1 > /dev/null; echo ${{PIPESTATUS[0]}}",
        shell=True,
        executable="/bin/bash",
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert proc.stdout.strip() == "141", proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr


def test_started_with_standard_output_closed(tmp_path):
    js = tmp_path / "r.json"
    proc = subprocess.run(
        [*CLI, "run", str(FIG8), "--fidelity", "kinematic", "--json", str(js)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    closed = subprocess.run(
        f"{TFL} run {FIG8} --fidelity kinematic --json {js} >&-",
        shell=True,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == closed.returncode == 0, closed.stderr
    assert "Traceback" not in closed.stderr and js.stat().st_size > 100
    to_closed = subprocess.run(
        f"{TFL} run {FIG8} --fidelity kinematic --json - >&-",
        shell=True,
        capture_output=True,
        text=True,
    )
    assert to_closed.returncode == 2 and "standard output is closed" in to_closed.stderr


@pytest.mark.parametrize("json_target", [None, "/dev/full"])
def test_a_full_device_is_named_in_one_line(json_target):
    argv = [*CLI, "run", str(FIG8), "--fidelity", "kinematic"]
    if json_target:
        argv += ["--json", json_target]
    with open("/dev/null" if json_target else "/dev/full", "w") as stdout:
        proc = subprocess.run(argv, stdout=stdout, stderr=subprocess.PIPE, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "No space left on device" in lines[0], proc.stderr
    assert (json_target or "standard output") in lines[0]


# --- MuJoCo: a GL it rejects, its warnings ------------------------------------------------------


@pytest.mark.parametrize("gl", ["bogus", "osmesa-not-a-backend"])
def test_a_mujoco_gl_that_mujoco_rejects_is_one_line_exit_2(tmp_path, gl):
    proc = subprocess.run(
        [*CLI, "run", str(FIG8), "--fidelity", "mujoco"],
        env={**os.environ, "MUJOCO_GL": gl},
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "MUJOCO_GL" in lines[0] and gl in lines[0], proc.stderr


def test_mujoco_warnings_go_into_the_one_line_and_no_log_file_is_written(tmp_path):
    script = textwrap.dedent(
        f"""
        import yaml
        from harness.cases.loader import parse_case
        from harness.errors import SimulationDiverged
        from harness.plants.mujoco import make_plant
        data = yaml.safe_load(open({str(FIG8)!r}))
        case = parse_case(data, "fig8.yaml")
        plant = make_plant(case, "mujoco-ideal")
        try:
            plant.step(float("nan"), 0.0)
        except SimulationDiverged as exc:
            print("DIVERGED", exc)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("DIVERGED") and "Nan, Inf or huge value" in proc.stdout, proc.stdout
    assert proc.stdout.count("\n") == 1 and proc.stderr == ""
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


# --- fmu commands ------------------------------------------------------------------------------


@pytest.mark.parametrize("tolerance", ["nan", "-1", "inf", "0", "x"])
def test_b2b_tolerance_must_be_a_finite_positive_number(capsys, tolerance):
    assert main(["fmu", "b2b", "--tolerance", tolerance]) == 2
    assert "--tolerance" in one_error_line(capsys.readouterr())


def test_b2b_on_a_folder_with_no_case_is_bad_input(tmp_path, capsys):
    assert main(["fmu", "b2b", str(tmp_path)]) == 2
    assert "no case files" in one_error_line(capsys.readouterr())


@pytest.mark.parametrize("command", [["fmu", "crosscheck"], ["fmu", "ssp"], ["run", "--controller", "fmu3"]])
def test_fmu_commands_refuse_a_case_the_fmu_cannot_hold(tmp_path, capsys, command):
    case = kinematic_copy(tmp_path, path=[[0.1 * i, 0.1 * (i % 2)] for i in range(65)], expect={"goal_reached": False})
    out = tmp_path / "out"
    argv = [*command, str(case)]
    if command[0] == "fmu":
        argv += ["--out", str(out / "x.ssp") if command[1] == "ssp" else str(out)]
    assert main(argv) == 2
    assert "path: 65 waypoints" in one_error_line(capsys.readouterr())
    assert not out.exists() or not any(out.iterdir())


def test_ssp_out_must_be_a_file_and_leaves_nothing_when_refused(tmp_path, capsys):
    folder = tmp_path / "folder"
    folder.mkdir()
    assert main(["fmu", "ssp", str(FIG8), "--out", str(folder)]) == 2
    assert str(folder) in one_error_line(capsys.readouterr())
    assert list(tmp_path.iterdir()) == [folder] and not any(folder.iterdir())


# --- atomic outputs ------------------------------------------------------------------------------


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".tmp-" in p.name or p.name.endswith(".partial"))


class Interrupt(KeyboardInterrupt):
    pass


def test_every_writer_interrupted_leaves_no_file(tmp_path, monkeypatch):
    """Each writer, interrupted while writing, leaves neither its target nor a temporary file."""
    import zipfile

    import matplotlib.figure

    from harness import atomic
    from harness.cases.loader import load_case
    from harness.output.plots import plot_runs
    from harness.output.report import write_json
    from harness.sim.runner import run_case

    case = load_case(FIG8)
    result = run_case(case)
    real_replace = os.replace

    def interrupted_rename(src, dst):
        raise Interrupt

    writers = {
        "json": lambda target: write_json([result.as_dict()], str(target)),
        "plot": lambda target: plot_runs(case, [result], target),
        "text": lambda target: atomic.write_text(target, "x" * 10_000),
    }
    for name, write in writers.items():
        target = tmp_path / f"out-{name}.{'png' if name == 'plot' else 'json'}"
        monkeypatch.setattr(atomic.os, "replace", interrupted_rename)  # interrupted at the last moment
        with pytest.raises(Interrupt):
            write(target)
        monkeypatch.setattr(atomic.os, "replace", real_replace)
        assert not target.exists() and leftovers(tmp_path) == [], name

    # interrupted half-way through the bytes
    def half_png(self, path, **kwargs):
        Path(path).write_bytes(b"\x89PNG")
        raise Interrupt

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", half_png)
    with pytest.raises(Interrupt):
        plot_runs(case, [result], tmp_path / "half.png")
    assert not (tmp_path / "half.png").exists() and leftovers(tmp_path) == []
    monkeypatch.undo()

    class HalfZip(zipfile.ZipFile):
        def write(self, *a, **k):
            raise Interrupt

    from harness.fmu_tools import ssp

    monkeypatch.setattr(ssp.zipfile, "ZipFile", HalfZip)
    monkeypatch.setattr(ssp, "ensure_fmu", lambda *a, **k: FIG8)
    with pytest.raises(Interrupt):
        ssp.build_ssp(case, tmp_path / "x.ssp")
    assert not (tmp_path / "x.ssp").exists() and leftovers(tmp_path) == []


def test_crosscheck_interrupted_leaves_whole_files_only(tmp_path, monkeypatch):
    from harness import atomic
    from harness.cases.loader import load_case
    from harness.fmu_tools import ssp

    calls = []
    real_replace = os.replace

    def second_rename_interrupted(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise Interrupt
        real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", second_rename_interrupted)
    out = tmp_path / "cc"
    with pytest.raises(Interrupt):
        ssp.export_cross_check(load_case(FIG8), out)
    files = sorted(p.name for p in out.iterdir())
    assert files == ["TFLController_in.csv"], files  # the first whole, the second not there, nothing partial
    assert (out / "TFLController_in.csv").read_text().count("\n") > 1000


def test_a_killed_fmu_build_leaves_nothing_in_out(tmp_path, monkeypatch):
    from harness.fmu import build

    def killed(unzipdir, build_dir):
        (Path(build_dir) / "half.o").write_bytes(b"x")
        raise Interrupt

    monkeypatch.setattr(build, "compile_binary", killed)
    with pytest.raises(Interrupt):
        build.build_fmu(2, tmp_path)
    assert list(tmp_path.iterdir()) == []


WRITER = textwrap.dedent(
    """
    import signal, sys, time
    from harness.atomic import atomic_path, terminate_as_exception
    # Ctrl-C's behaviour whatever started pytest: a shell's background job starts with SIGINT
    # ignored, and Python keeps an ignored SIGINT ignored.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    terminate_as_exception()
    with atomic_path(sys.argv[1]) as tmp:
        with open(tmp, "w") as f:
            f.write("half")
            f.flush()
            print("writing", flush=True)
            time.sleep(60)
    """
)


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, -signal.SIGINT), (signal.SIGTERM, 143)])
def test_a_signal_while_writing_leaves_no_file(tmp_path, sig, code):
    target = tmp_path / "out.mp4"
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(target)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert proc.stdout.readline().strip() == "writing"
    assert len(list(tmp_path.iterdir())) == 1  # the temporary file, beside the target
    proc.send_signal(sig)
    proc.wait(timeout=30)
    assert proc.returncode == code
    assert list(tmp_path.iterdir()) == []


def test_the_cli_on_sigterm_cleans_up_and_exits_143(tmp_path):
    """A real command, killed while it writes its plot (SIGTERM arrives inside savefig)."""
    case = kinematic_copy(tmp_path)
    plot = tmp_path / "p.png"
    script = textwrap.dedent(
        f"""
        import os, signal, sys
        import matplotlib.figure
        real = matplotlib.figure.Figure.savefig
        def slow(self, path, **kw):
            open(path, "wb").write(b"half")
            os.kill(os.getpid(), signal.SIGTERM)
            real(self, path, **kw)
        matplotlib.figure.Figure.savefig = slow
        from harness.cli.main import main
        sys.exit(main(["run", {str(case)!r}, "--plot", {str(plot)!r}]))
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 143, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [case.name]
