"""`tfl-harness bench`: a target that needs a free core is skipped, not failed, when the run's own
2-process machine check says the machine is busy (a pure function of the figures)."""

from harness.analysis.bench import BUSY_CEILING, Figure, busy_skip, is_busy


def figures(ceiling: float, dask: float, batch_passed: bool = False):
    return [
        Figure("sweep: batch / scalar (2 C threads)", 12.0, "x", ">= 20", batch_passed, needs_free_core=True),
        Figure("mujoco: harness / bare", 1.2, "x", "<= 1.10", False),
        Figure("sweep: dask 2 workers / 1 worker", dask, "x", ">= 1.6", dask >= 1.6, needs_free_core=True),
        Figure("machine: 2 processes / 1 process", ceiling, "x", machine_ceiling=True),
    ]


def test_busy_machine_skips_the_free_core_targets_only():
    out = busy_skip(figures(1.07, 0.9))
    assert out[0].passed is None and out[0].skipped == "machine busy (2 processes / 1 process 1.07x < 1.6x)"
    assert out[2].passed is None and "machine busy" in out[2].skipped
    assert out[1].passed is False and out[1].skipped is None  # one core's target: still judged
    assert out[3].skipped is None


def test_idle_machine_judges_every_target():
    out = busy_skip(figures(1.95, 0.9))
    assert [f.passed for f in out] == [False, False, False, None] and not any(f.skipped for f in out)


def test_a_target_met_on_a_busy_machine_stays_met():
    out = busy_skip(figures(1.2, 1.7, batch_passed=True))
    assert out[0].passed is True and out[2].passed is True


def test_without_a_machine_check_nothing_is_skipped():
    out = busy_skip(figures(1.0, 0.9)[:3])
    assert [f.passed for f in out] == [False, False, False]
    assert is_busy(None) is False and is_busy(BUSY_CEILING - 0.01) and not is_busy(BUSY_CEILING)


def _busy_benchmark():
    """A stand-in benchmark: a 2-core target missed on a machine whose second core gives 1.07x."""
    return figures(1.07, 0.9)


def test_bench_prints_skipped_and_exits_0_on_a_busy_machine(monkeypatch, capsys):
    from harness.cli import bench
    from harness.cli.main import main

    monkeypatch.setattr(bench, "BENCHMARKS", ("test_bench_busy:_busy_benchmark",))
    assert main(["bench"]) == 1  # the one-core target (harness / bare) still fails
    out = capsys.readouterr().out
    assert out.count("skipped: machine busy (2 processes / 1 process 1.07x < 1.6x)") == 2
    monkeypatch.setattr(bench, "BENCHMARKS", ("test_bench_busy:_busy_benchmark_one_core_ok",))
    assert main(["bench"]) == 0


def _busy_benchmark_one_core_ok():
    return [f for f in figures(1.07, 0.9) if f.name != "mujoco: harness / bare"]
