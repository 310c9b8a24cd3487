"""`tfl-harness bench`: every part's performance figures, in one table.

BENCHMARKS names each part's benchmark ("module:function"), imported only when the bench
runs; the command line sits above every layer, so it may name them all (the layer test
reads these strings as imports).
"""

from __future__ import annotations

from dataclasses import asdict

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from harness.analysis.bench import collect_figures
from harness.cli.common import EXIT_FAILED, EXIT_OK, JSON_OUT
from harness.output.report import console, plain, write_json

BENCHMARKS = (
    "harness.analysis.bench:bench_kinematic",
    "harness.analysis.bench_mujoco:bench_mujoco",
    "harness.analysis.bench_mujoco:bench_kobuki_fmu",
    "harness.analysis.bench_mujoco:bench_population",
    "harness.uncertainty.bench:bench_design",
    "harness.fmu_tools.check:bench_fmu",
    "harness.falsify.bench:bench_falsify",
    "harness.campaign.bench:bench_batch",
    "harness.campaign.bench:bench_dask",
    "harness.campaign.bench:bench_corner_map",
)


def cmd_bench(args) -> int:
    out = console(stderr=args.json == "-")
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=out, transient=True) as progress:
        task = progress.add_task("bench", total=len(BENCHMARKS))

        def start(i: int, target: str) -> None:
            progress.update(task, completed=i, description=f"bench {target.split(':')[-1]}")

        figures = collect_figures(
            BENCHMARKS, on_skip=lambda target, exc: progress.console.print(f"skipped {target}: {exc}"), on_start=start
        )
        progress.update(task, completed=len(BENCHMARKS))
    table = Table(title="tfl-harness bench")
    for col in ("figure", "value", "unit", "target", "result"):
        table.add_column(col)
    for f in figures:
        result = "-" if f.passed is None else ("pass" if f.passed else "FAIL")
        if f.skipped:
            result = f"skipped: {f.skipped}"
        table.add_row(plain(f.name), f"{f.value:.4g}", f.unit, f.target, plain(result))
    out.print(table)
    if args.json:
        write_json([asdict(f) for f in figures], args.json)
    return EXIT_OK if all(f.passed is not False for f in figures) else EXIT_FAILED


def register(sub) -> None:
    bench = sub.add_parser(
        "bench",
        help="performance figures, each a ratio or rate measured in one run",
        description="Performance figures of every part (the kinematic loop, MuJoCo, the FMU step, the batch engine, "
        "Dask, falsification), each a rate or a ratio measured in this run, against its target. Exit 0 when "
        "every figure meets its target, 1 when one does not.",
    )
    bench.add_argument("--json", metavar="PATH", type=JSON_OUT, help="write the figures as JSON ('-' for standard output)")
    bench.set_defaults(func=cmd_bench)
