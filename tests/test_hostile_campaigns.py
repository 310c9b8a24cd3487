"""Campaign folders, sweeps and falsification budgets under hostile use: each class of the
contract in docs/campaign-folders.md generated from variants (hypothesis, or a table of them).

- a folder proves its rows before they are reused (any other journal or campaign.json: exit 2,
  one line naming the file; a row cut short by an interruption runs again);
- the files a command writes inside its --out folder are outputs like --json's;
- a row depends on its key alone: a resume gives the table of a fresh folder; an error that is
  not the scenario's own is retried;
- a value the campaign accepts is one every output holds;
- sizes and budgets have stated limits, and a sweep is planned lazily (its first row comes after
  a few dozen scenarios planned, whatever its size);
- one run's bad input is that run's error row, on every engine;
- a campaign's claims are checked as `run` checks a case file; a population of seeds is a seed axis.

The default run takes 15-35 s on a busy 2-core machine; `TFL_HOSTILE_EXAMPLES=N` runs N
hypothesis examples per generated test instead of the default (N = 100: about 45 s).
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import harness.campaign.engine as campaign_engine
from harness.campaign.engine import JOURNAL, META, iter_plan, plan, run_campaign, run_job
from harness.campaign.folder import journal_line
from harness.campaign.spec import MAX_RUNS, load_campaign
from harness.campaign.sweep import OUTPUTS
from harness.cases.loader import load_case
from harness.cli.main import main
from harness.errors import BackendError, CaseError, HarnessError, SimulationDiverged
from harness.falsify.search import MAX_BUDGET, MAX_REPEAT
from harness.paths import data_path
from harness.sim import batch
from harness.sim.engine import FIRST_BLOCK, Run, run_cases

EXAMPLES = int(os.environ.get("TFL_HOSTILE_EXAMPLES", "0"))
TURN_CASE = data_path("test_cases") / "turn_085_left.yaml"
FALSIFY = data_path("falsification") / "corner_holds_below_60.yaml"


def examples(default: int) -> settings:
    return settings(
        max_examples=EXAMPLES or default,
        deadline=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    )


def base_case(**changes) -> dict:
    """The shipped 85 deg corner as an inline base: kinematic only, 4 s."""
    data = yaml.safe_load(TURN_CASE.read_text())
    data.update({"fidelity": ["kinematic"], "duration": 4.0, **changes})
    return data


def write_campaign(folder: Path, name: str = "small", **fields) -> Path:
    spec = {
        "name": name,
        "base": base_case(),
        "path": {"corner": {"turn_deg": 0, "leg_in": 0.5, "leg_out": 0.5}},
        "axes": {"path.corner.turn_deg": {"values": [30.0, 120.0]}, "controller.speed": {"values": [0.2, 0.3]}},
    }
    spec.update(fields)
    path = Path(folder) / f"{name}.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def plain(rows):
    """Rows as JSON gives them back (lists for tuples): how a resumed table's rows compare."""
    return json.loads(json.dumps(rows, default=float))


def one_line(capsys) -> str:
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    return lines[0]


def digest(folder: Path) -> dict[str, str]:
    """Every file of `folder` (recursively) by name -> a hash of its bytes."""
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()
    }


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A small campaign swept once: its file, its folder and its rows."""
    root = tmp_path_factory.mktemp("clean")
    path = write_campaign(root)
    campaign = load_campaign(path)
    rows = run_campaign(campaign, root / "out")
    return path, root / "out", rows


def copy_folder(source: Path, where: Path) -> Path:
    target = where / "out"
    shutil.copytree(source, target)
    return target


# --- 2. a folder proves its rows -----------------------------------------------------------------

JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
ROW_FIELDS = st.fixed_dictionaries(
    {},
    optional={
        "index": st.one_of(st.integers(-3, 10**30), st.text(max_size=3), st.floats()),
        "params": JSON_VALUES,
        "fidelity": st.sampled_from(["kinematic", "mujoco", "level"]),
        "controller": st.sampled_from(["python", 3]),
        "outcome": st.sampled_from(["goal", "error", None]),
        "check": st.text("0123456789abcdef", min_size=16, max_size=16),
    },
)


@st.composite
def hostile_lines(draw, lines: list[bytes]) -> bytes:
    """A journal line this sweep did not write: any JSON, a row-like object, bytes, or a real
    line of the journal with one byte changed, or duplicated."""
    kind = draw(st.sampled_from(["json", "row", "bytes", "mutated", "duplicate"]))
    if kind == "json":
        return json.dumps(draw(JSON_VALUES)).encode()
    if kind == "row":
        return json.dumps(draw(ROW_FIELDS)).encode()
    if kind == "bytes":
        return draw(st.binary(max_size=40))
    line = bytearray(draw(st.sampled_from(lines)))
    if kind == "duplicate":
        return bytes(line)
    at = draw(st.integers(0, len(line) - 1))
    line[at] = draw(st.integers(0, 255).filter(lambda b: b not in (line[at], 10)))
    return bytes(line)


@given(data=st.data())
@examples(40)
def test_a_journal_line_the_sweep_did_not_write_is_refused_naming_the_line(clean, data):
    path, folder, _ = clean
    lines = (folder / JOURNAL).read_bytes().splitlines()
    hostile = data.draw(hostile_lines(lines))
    at = data.draw(st.integers(0, len(lines)))
    with tempfile.TemporaryDirectory() as tmp:
        out = copy_folder(folder, Path(tmp))
        (out / JOURNAL).write_bytes(b"".join(line + b"\n" for line in lines[:at] + [hostile] + lines[at:]))
        before = digest(out)
        with pytest.raises(CaseError) as refused:
            run_campaign(load_campaign(path), out)
        assert refused.value.source == str(out / JOURNAL) and refused.value.field.startswith("line ")
        assert digest(out) == before  # nothing written


@given(cut=st.integers(0, 10**6))
@examples(15)
def test_a_journal_cut_anywhere_resumes_to_the_clean_table(clean, cut):
    """An interruption cuts the journal anywhere: the rows whole before the cut are kept, the
    rest run again, and the table is the clean one."""
    path, folder, rows = clean
    journal = (folder / JOURNAL).read_bytes()
    with tempfile.TemporaryDirectory() as tmp:
        out = copy_folder(folder, Path(tmp))
        (out / JOURNAL).write_bytes(journal[: cut % (len(journal) + 1)])
        assert plain(run_campaign(load_campaign(path), out)) == plain(rows)
        assert (out / JOURNAL).read_bytes().count(b"\n") == len(rows)


@given(meta=st.one_of(JSON_VALUES.map(lambda v: json.dumps(v).encode()), st.binary(max_size=30)))
@examples(25)
def test_a_campaign_json_the_sweep_did_not_write_is_refused(clean, meta):
    path, folder, _ = clean
    with tempfile.TemporaryDirectory() as tmp:
        out = copy_folder(folder, Path(tmp))
        (out / META).write_bytes(meta)
        with pytest.raises(CaseError) as refused:
            run_campaign(load_campaign(path), out)
        assert refused.value.source == str(out / META)


EDITS = {
    "name": {"name": "other"},
    "base": {"base": base_case(duration=5.0)},
    "axes": {"axes": {"path.corner.turn_deg": {"values": [30.0, 120.0]}, "controller.speed": {"values": [0.2, 0.31]}}},
    "sample": {"sample": {"random": 4, "seed": 0}},
    "path": {"path": {"corner": {"turn_deg": 0, "leg_in": 0.6, "leg_out": 0.5}}},
    "fidelity": {"fidelity": ["kinematic", "mujoco"]},
    "expect": {"expect": {"goal_reached": True, "max_deviation": 0.3}},
}


@pytest.mark.parametrize("field", sorted(EDITS))
def test_a_campaign_changed_in_any_field_that_changes_a_row_does_not_adopt_the_folder(clean, tmp_path, field):
    path, folder, _ = clean
    out = copy_folder(folder, tmp_path)
    spec = yaml.safe_load(path.read_text())
    spec.update(EDITS[field])
    other = tmp_path / "edited.yaml"
    other.write_text(yaml.safe_dump(spec, sort_keys=False))
    with pytest.raises(CaseError, match="another campaign") as refused:
        run_campaign(load_campaign(other), out)
    assert refused.value.source == str(out / META)


def test_a_description_may_change_and_the_rows_are_reused(clean, tmp_path):
    path, folder, rows = clean
    out = copy_folder(folder, tmp_path)
    spec = yaml.safe_load(path.read_text())
    spec["description"] = "another description"
    edited = tmp_path / "small.yaml"
    edited.write_text(yaml.safe_dump(spec, sort_keys=False))
    seen = []
    assert plain(run_campaign(load_campaign(edited), out, on_row=seen.append)) == plain(rows) and seen == []


@pytest.mark.parametrize(
    "damage, file",
    [
        (lambda out: (out / JOURNAL).open("a").write("42\n"), JOURNAL),
        (lambda out: (out / JOURNAL).open("a").write("{}\n"), JOURNAL),
        (lambda out: (out / JOURNAL).open("ab").write(b"\xff\xfe\n"), JOURNAL),
        (lambda out: (out / META).write_text("[]"), META),
        (lambda out: (out / META).unlink(), META),  # the rows can no longer be proved
        (lambda out: ((out / META).unlink(), (out / JOURNAL).unlink(), (out / "notes.txt").write_text("mine")), META),
        (lambda out: (out / META).unlink() or (out / META).mkdir(), META),
        (lambda out: (out / JOURNAL).unlink() or os.mkfifo(out / JOURNAL), JOURNAL),  # would block a reader
        (lambda out: (out / JOURNAL).unlink() or (out / JOURNAL).mkdir(), JOURNAL),
    ],
)
def test_a_damaged_folder_is_one_line_of_error_naming_the_file(clean, tmp_path, capsys, damage, file):
    path, folder, _ = clean
    out = copy_folder(folder, tmp_path)
    damage(out)
    before = digest(out)
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    assert f"{out / file}:" in one_line(capsys)
    assert digest(out) == before


def test_a_folder_in_use_by_another_sweep_is_refused(clean, tmp_path):
    path, folder, _ = clean
    out = copy_folder(folder, tmp_path)
    campaign = load_campaign(path)
    with campaign_engine.Folder(campaign, out):
        with pytest.raises(CaseError, match="another sweep") as refused:
            run_campaign(campaign, out)
    assert refused.value.source == str(out / JOURNAL)


# --- 3. the files inside --out are outputs -----------------------------------------------------


def test_every_file_a_sweep_writes_is_refused_as_another_output(tmp_path, capsys, monkeypatch):
    """Whatever a sweep wrote into its folder, --json naming it (directly, through `.`, a
    symbolic link or the default folder) exits 2 and changes nothing."""
    monkeypatch.chdir(tmp_path)
    path = write_campaign(tmp_path)
    assert main(["sweep", str(path)]) in (0, 1)  # into the default folder, sweep-small (1: some runs fail its expect)
    capsys.readouterr()
    folder = tmp_path / "sweep-small"
    written = sorted(p.name for p in folder.iterdir())
    assert set(written) <= set(OUTPUTS) and len(written) >= 6
    (tmp_path / "elsewhere").mkdir()
    before = digest(folder)
    for name in written:
        (tmp_path / "elsewhere" / name).symlink_to(folder / name)
        for target, out in [
            (folder / name, ["--out", str(folder)]),
            (Path("sweep-small") / "." / name, ["--out", "sweep-small"]),
            (tmp_path / "elsewhere" / name, ["--out", str(folder)]),
            (Path("sweep-small") / name, []),
        ]:
            assert main(["sweep", str(path), *out, "--json", str(target)]) == 2, (name, target)
            assert "--json" in one_line(capsys)
            assert digest(folder) == before


def test_a_sweep_whose_folder_holds_its_input_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text(TURN_CASE.read_text())  # a YAML case named as an output
    path = write_campaign(tmp_path, base=str(out / "summary.json"))
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    assert "its input" in one_line(capsys)
    assert (out / "summary.json").read_text() == TURN_CASE.read_text()


def test_every_file_falsify_writes_is_refused_as_another_output(tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["falsify", str(FALSIFY), "--budget", "2", "--repeat", "2", "--optimizer", "random", "--out", str(out)]
    assert main(argv) in (0, 1)
    capsys.readouterr()
    written = sorted(p.name for p in out.iterdir())
    assert len(written) >= 3  # a plot per seed and of both, a case per seed where the requirement can fail
    before = digest(out)
    for name in written:
        assert main([*argv, "--json", str(out / name)]) == 2, name
        assert "--json" in one_line(capsys)
        assert digest(out) == before
    # its base case where it would write a case of its own
    base = yaml.safe_load(FALSIFY.read_text())
    spec = {**base, "base": str((FALSIFY.parent / base["base"]).resolve())}
    problem = tmp_path / "p.yaml"
    problem.write_text(yaml.safe_dump(spec))
    shutil.copy(spec["base"], out / f"{spec['name']}_seed{spec['seed']}.yaml")
    spec["base"] = str(out / f"{spec['name']}_seed{spec['seed']}.yaml")
    problem.write_text(yaml.safe_dump(spec))
    kept = (out / f"{spec['name']}_seed{spec['seed']}.yaml").read_bytes()
    assert main(["falsify", str(problem), "--budget", "2", "--out", str(out)]) == 2
    assert "its input" in one_line(capsys)
    assert (out / f"{spec['name']}_seed{spec['seed']}.yaml").read_bytes() == kept


# --- 4. a row depends on its key alone -------------------------------------------------------------


PERIODS = {"controller.period": {"values": [0.0125, 0.0135]}}  # not whole physics steps
SHORT = {"duration": {"values": [0.015, 0.019]}}  # shorter than mujoco-field's 50 Hz period


@pytest.mark.parametrize(
    "axis, level, order",
    [
        (PERIODS, "mujoco", "kinematic first"),
        (PERIODS, "mujoco", "level first"),
        (PERIODS, "mujoco-ideal", "kinematic first"),
        (SHORT, "mujoco-field", "level first"),
    ],
)
def test_a_level_that_refuses_a_scenario_leaves_the_other_levels_rows_alone(tmp_path, capsys, axis, level, order):
    """A sweep with a level that refuses every scenario, resumed without it, has the table of a
    fresh folder: the other level's rows ran, whatever else the sweep ran."""
    path = write_campaign(tmp_path, axes={"path.corner.turn_deg": {"values": [30.0, 120.0]}, **axis})
    levels = ["kinematic", level] if order == "kinematic first" else [level, "kinematic"]
    assert main(["sweep", str(path), "--out", str(tmp_path / "both"), "--fidelity", *levels]) in (
        0,
        1,
    )  # 1: some runs fail the campaign's expect
    rows = json.loads(json.dumps(run_campaign(load_campaign(path), tmp_path / "both", fidelity=levels)))
    assert all(r["outcome"] == "error" and level in r["error"] for r in rows if r["fidelity"] == level)
    assert main(["sweep", str(path), "--out", str(tmp_path / "both")]) in (0, 1)  # 1: some runs fail the campaign's expect
    assert main(["sweep", str(path), "--out", str(tmp_path / "fresh")]) in (0, 1)  # 1: some runs fail the campaign's expect
    capsys.readouterr()
    assert (tmp_path / "both" / "table.csv").read_text() == (tmp_path / "fresh" / "table.csv").read_text()
    fresh = json.loads(json.dumps(run_campaign(load_campaign(path), tmp_path / "fresh")))
    assert [r for r in rows if r["fidelity"] == "kinematic"] == fresh and all(r["error"] is None for r in fresh)


def test_an_error_that_is_not_the_scenarios_own_is_retried(tmp_path, monkeypatch):
    """A run that ended in an error of its surroundings (an FMU that could not be loaded, a lost
    worker) is a row of this sweep's table, not of the journal: the resume runs it again."""
    path = write_campaign(tmp_path)
    fresh = run_campaign(load_campaign(path), tmp_path / "fresh")
    real = campaign_engine.run_cases

    def flaky(runs, **options):
        for i, engine, outcome in real(runs, **options):
            yield i, engine, BackendError("cannot load the FMU: the disk is gone") if i == 1 else outcome

    monkeypatch.setattr(campaign_engine, "run_cases", flaky)
    rows = run_campaign(load_campaign(path), tmp_path / "out")
    assert [r["outcome"] for r in rows].count("error") == 1
    assert (tmp_path / "out" / JOURNAL).read_text().count("\n") == len(rows) - 1
    monkeypatch.setattr(campaign_engine, "run_cases", real)
    seen = []
    assert plain(run_campaign(load_campaign(path), tmp_path / "out", on_row=seen.append)) == plain(fresh) and len(seen) == 1


@pytest.mark.parametrize(
    "error, kept",
    [
        (CaseError("c.yaml[1]", "expect.stl.late", "robustness -inf"), True),
        (SimulationDiverged("c.1", 1.5, "the robot flipped over"), True),
        (BackendError("cannot load the FMU"), False),
        (HarnessError("a harness error of no known kind"), False),
        (KeyError("a Dask worker's bug"), False),
        (OSError(5, "a lost worker's disk"), False),
    ],
)
def test_only_the_scenarios_own_errors_are_journaled(error, kept):
    """What a Dask worker's future or the batch engine hands back as a run's outcome: the
    scenario's own errors are rows the journal keeps, any other is retried."""
    job = campaign_engine.Job(1, {"duration": 4.0}, "mujoco", "python", {}, None, "c.yaml[1]")
    row, keep = campaign_engine._outcome_row(job, "scalar", error, None)
    assert keep is kept and row["outcome"] == "error" and row["engine"] == "scalar"
    assert "\n" not in row["error"] and str(error).splitlines()[0] in row["error"]


# --- 5. what a campaign accepts, every output holds ----------------------------------------------

NUMBERS = st.one_of(
    st.floats(-400.0, 400.0),
    st.floats(allow_nan=False, allow_infinity=False),
    st.integers(-(2**70), 2**70),
    st.sampled_from([1e15, -1e15, 1e15 + 2, 2**63, -(2**63) - 1, 1e308, 5e-324]),
)
AXES = ["initial_state.heading", "initial_state.y", "path.corner.turn_deg", "controller.speed", "plant.seed", "duration"]


@given(name=st.sampled_from(AXES), a=NUMBERS, b=NUMBERS, linspace=st.booleans())
@examples(10)
def test_a_value_the_campaign_accepts_is_one_every_output_holds(name, a, b, linspace):
    """Any number on an axis: refused at load (nothing written, one line naming the axis), or
    every output written whole (each scenario a row, an error row where the loader refuses it)."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        axes = {"path.corner.turn_deg": {"values": [30.0, 100.0]}, "controller.speed": {"values": [0.2]}}
        axes[name] = {"linspace": [a, b, 3]} if linspace else {"values": [a, b]}
        n = len(next(iter(axes[name].values()))) if not linspace else 3
        n *= 1 if name == "path.corner.turn_deg" else 2
        path = write_campaign(tmp, axes=axes)
        out = tmp / "out"
        code = main(["sweep", str(path), "--out", str(out), "--json", str(tmp / "rows.json")])
        if code == 2 and not out.exists():
            return  # refused at load
        assert code in (0, 1, 2)  # 1: a run fails the expect; 2: every scenario refused, its rows written all the same
        assert {p.name for p in out.iterdir()} == set(OUTPUTS)
        import pyarrow.parquet as pq  # the test's own reading of the Parquet table

        assert pq.read_table(out / "table.parquet").num_rows == n
        assert (out / "table.csv").read_text().count("\n") == n + 1
        assert (out / "map.png").read_bytes()[:4] == b"\x89PNG"


# --- 6. sizes and budgets ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "fields, argv, field",
    [
        (
            {"axes": {"controller.speed": {"values": [0.1, 0.2, 0.3]}, "duration": {"linspace": [2, 4, MAX_RUNS // 3 + 1]}}},
            [],
            "axes",
        ),
        ({"sample": {"random": MAX_RUNS + 1}}, [], "sample"),
        ({"sample": {"lhs": 10**12}}, [], "sample"),
        ({"axes": {"duration": {"linspace": [2, 4, MAX_RUNS // 2 + 1]}}, "fidelity": ["kinematic", "mujoco"]}, [], "axes"),
        ({"axes": {"duration": {"linspace": [2, 4, MAX_RUNS // 2 + 1]}}}, ["--fidelity", "kinematic", "mujoco"], None),
        ({"axes": {"duration": {"linspace": [2, 4, 10**18]}}}, [], "axes"),
    ],
)
def test_a_campaign_beyond_the_size_limit_is_refused_before_it_runs(tmp_path, capsys, fields, argv, field):
    path = write_campaign(tmp_path, **fields)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), *argv]) == 2
    line = one_line(capsys)
    assert f"at most {MAX_RUNS:,} runs" in line
    assert f"small.yaml: {field}:" in line if field else "--fidelity:" in line
    assert not (tmp_path / "out").exists()


def test_a_sweep_is_planned_lazily_and_knows_its_total(tmp_path, monkeypatch):
    """A campaign of the largest size allowed gives its first row after a few dozen scenarios
    planned, with its total known from the start."""
    path = write_campaign(
        tmp_path, axes={"controller.speed": {"linspace": [0.1, 0.5, 400]}, "duration": {"linspace": [2, 4, MAX_RUNS // 400]}}
    )
    built = []
    real = campaign_engine.job_scenario
    monkeypatch.setattr(campaign_engine, "job_scenario", lambda *a: built.append(a[1]) or real(*a))
    progress = []
    rows = run_campaign(
        load_campaign(path), tmp_path / "out", stop_after=1, on_progress=lambda done, total: progress.append((done, total))
    )
    assert len(rows) == 1 and len(built) <= FIRST_BLOCK
    assert progress[0] == (0, MAX_RUNS) and progress[-1] == (1, MAX_RUNS)


@pytest.mark.parametrize(
    "budget, argv",
    [
        (MAX_BUDGET + 1, []),
        (1e12, []),
        (10**12, []),
        (2**64, []),
        (10, ["--budget", str(MAX_BUDGET + 1)]),
        (10, ["--budget", "1000000000000"]),
        (10, ["--budget", "1e12"]),
        (10, ["--repeat", str(MAX_REPEAT + 1)]),
        (10, ["--repeat", str(10**9)]),
    ],
)
def test_a_falsification_budget_beyond_the_limit_is_refused(tmp_path, capsys, budget, argv):
    spec = yaml.safe_load(FALSIFY.read_text())
    spec.update(budget=budget, base=str((FALSIFY.parent / spec["base"]).resolve()))
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(spec))
    assert main(["falsify", str(path), "--out", str(tmp_path / "out"), *argv]) == 2
    line = one_line(capsys)
    assert ("budget" in line and "p.yaml" in line) if not argv else argv[0] in line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("option, value", [("--threads", "257"), ("--workers", "257"), ("--threads", str(10**9))])
def test_parallelism_beyond_the_limit_is_refused(tmp_path, capsys, option, value):
    assert main(["sweep", str(write_campaign(tmp_path)), "--out", str(tmp_path / "out"), option, value]) == 2
    assert option in one_line(capsys)


# --- 7. one run's bad input is that run's row ------------------------------------------------------

#: An STL window beyond the end of a 1 s run: its robustness is -inf, which no run can judge.
LATE = "eventually[2:3] (goal_distance < 10)"


def stl_case(duration: float):
    from harness.cases.loader import parse_case

    data = base_case(duration=duration)
    data["expect"] = {"goal_reached": True, "stl": {"late": LATE}}
    return parse_case(data, f"<{duration}>")


@given(bad=st.lists(st.booleans(), min_size=1, max_size=2 * FIRST_BLOCK + 9))
@examples(12)
def test_a_run_the_batch_engine_cannot_judge_is_its_own_outcome(bad):
    """Any pattern of bad runs among good ones, across the engine's blocks: each bad run's
    outcome is its error, each good run's the result of running it alone."""
    good_case, bad_case = stl_case(4.0), stl_case(1.0)
    cases = [bad_case if b else good_case for b in bad]
    (alone,) = batch.run_batch([good_case])
    outcomes = list(run_cases([Run(case) for case in cases], threads=2))
    assert [i for i, _, _ in outcomes] == list(range(len(cases)))
    for (_, engine, outcome), b in zip(outcomes, bad):
        assert engine == "batch"
        if b:
            assert isinstance(outcome, HarnessError) and "robustness -inf" in str(outcome)
        else:
            assert outcome.as_dict() == alone.as_dict()


def test_a_sweep_with_a_run_no_engine_can_judge_goes_on_and_resumes(tmp_path, capsys):
    axes = {"path.corner.turn_deg": {"values": [30.0, 120.0]}, "duration": {"values": [4.0, 1.0, 5.0]}}
    path = write_campaign(tmp_path, axes=axes, expect={"goal_reached": True, "stl": {"late": LATE}})
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) in (0, 1)  # 1: some runs fail the campaign's expect
    capsys.readouterr()
    campaign = load_campaign(path)
    rows = run_campaign(campaign, tmp_path / "out")
    short = [r for r in rows if r["params"]["duration"] == 1.0]
    assert len(short) == 2 and all(r["outcome"] == "error" and "robustness -inf" in r["error"] for r in short)
    assert all(r["error"] is None for r in rows if r not in short)
    # the same scenario on the scalar engine (what a Dask worker runs) is the same error row
    (job, _), *_ = [item for item in iter_plan(campaign, ["mujoco-ideal"]) if item[0].params["duration"] == 1.0]
    row = run_job(job)
    assert row["outcome"] == "error" and "robustness -inf" in row["error"]


# --- 10. claims and seed axes --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "expect",
    [
        {"max_deviation": 50.0},
        {"max_path_distance": 50.0},
        {"goal_reached": True, "time_to_goal_max": 4.0},
        {"stl": {"slow": "always (v <= 100)"}},
        {"goal_reached": True, "max_deviation": 0.55},  # can fail at 0.3 m/s, not at 0.01
    ],
)
def test_a_campaigns_claim_is_checked_as_run_checks_a_case_file(tmp_path, expect):
    """Each scenario's row is an error exactly when `run` refuses the scenario written as a case
    file, with the loader's message."""
    path = write_campaign(
        tmp_path,
        axes={"path.corner.turn_deg": {"values": [30.0, 120.0]}, "controller.speed": {"values": [0.01, 0.3]}},
        expect=expect,
    )
    campaign = load_campaign(path)
    rows = run_campaign(campaign, tmp_path / "out")
    refused = 0
    for row in rows:
        case_file = tmp_path / f"case{row['index']}.yaml"
        data = campaign.scenario(row["index"], row["params"]).data
        case_file.write_text(yaml.safe_dump(copy.deepcopy(dict(data))))
        try:
            load_case(case_file)
        except CaseError as exc:
            refused += 1
            assert row["outcome"] == "error" and row["error"].endswith(f"{exc.field}: {exc.message}")
        else:
            assert row["error"] is None
    assert refused >= 2


def test_a_population_of_seeds_is_a_seed_axis(tmp_path):
    """plant.seeds, as plant.seed: a level without noise runs the scenario once."""
    path = write_campaign(
        tmp_path,
        axes={"path.corner.turn_deg": {"values": [30.0]}, "plant.seeds": {"values": [1, 2, 3]}},
        fidelity=["kinematic", "mujoco-field"],
    )
    jobs = plan(load_campaign(path))
    assert sorted(job.key[:2] for job, _ in jobs.runs if job.fidelity == "kinematic") == [(0, "kinematic")]
    assert {(r.job.index, r.of[0]) for r in jobs.repeats} == {(1, 0), (2, 0)}
    assert len([job for job, _ in jobs.runs if job.fidelity == "mujoco-field"]) == 3


def test_journal_lines_round_trip(clean):
    """What the proof rests on: a line written for a row reads back as that row."""
    _, folder, rows = clean
    fingerprint = json.loads((folder / META).read_text())["fingerprint"]
    for row in rows:
        row = {k: v for k, v in row.items() if k != "same_as"}
        line = journal_line(fingerprint, row)
        assert json.loads(line) == {**json.loads(json.dumps(row)), "check": json.loads(line)["check"]}
