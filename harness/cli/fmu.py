"""`tfl-harness fmu ...`: build the FMUs, write the SSP, export FMI Cross-Check files."""

from __future__ import annotations

import sys
from pathlib import Path

from rich.table import Table

from harness.cases.loader import load_case
from harness.cli.common import positive_float
from harness.errors import HarnessError
from harness.fmu.build import build_all, fmu_dir
from harness.fmu_tools.check import back_to_back_all
from harness.fmu_tools.ssp import build_ssp, export_cross_check, simulate_case_ssp, ssp_outcome
from harness.output.report import console


def cmd_fmu_build(args) -> int:
    versions = (2, 3) if args.fmi == "all" else (int(args.fmi),)
    models = ("TFLController", "Unicycle") if args.with_plant else ("TFLController",)
    out = Path(args.out) if args.out else fmu_dir()
    if out.exists() and not out.is_dir():
        raise HarnessError(f"--out {out}: is a file; give a folder")

    def waiting(folder) -> None:
        print(f"note: another build is writing {folder}; waiting for it to finish", file=sys.stderr, flush=True)

    for path in build_all(versions, out, models, on_wait=waiting):
        print(path)
    return 0


def cmd_fmu_ssp(args) -> int:
    case = load_case(args.file)
    out = Path(args.out) if args.out else fmu_dir() / "ssp" / f"{case.name}.ssp"
    if out.is_dir():
        raise HarnessError(f"--out {out}: is a folder; give a file PATH.ssp")
    if out.suffix.lower() != ".ssp":
        raise HarnessError(f"--out {out}: expected a file ending in .ssp")
    path = build_ssp(case, out)
    print(path)
    if args.run:
        outcome = ssp_outcome(case, simulate_case_ssp(case, path))
        print(f"goal reached: {outcome['goal_reached']}; directions: {', '.join(outcome['directions'])}")
    return 0


def cmd_fmu_crosscheck(args) -> int:
    case = load_case(args.file)
    out = Path(args.out) if args.out else fmu_dir() / "cross-check" / case.name
    if out.exists() and not out.is_dir():
        raise HarnessError(f"--out {out}: is a file; give a folder")
    for path in export_cross_check(case, out):
        print(path)
    return 0


def cmd_fmu_b2b(args) -> int:
    versions = (2, 3) if args.fmi == "all" else (int(args.fmi),)
    out = console()
    table = Table(title=f"back-to-back: FMU against the Python controller, kinematic level, tolerance {args.tolerance:g} m")
    for col in ("case", "corner", "FMI", "steps", "max |dp| (m)", "max |dcmd|", "same segments", "same outcome", "result"):
        table.add_column(col)
    results = back_to_back_all(Path(args.dir) if args.dir else None, versions)
    if not results:
        raise HarnessError(f"{args.dir}: holds no case files (*.yaml)")
    for r in results:
        table.add_row(
            r.case,
            r.corner,
            str(r.fmi_version),
            str(r.steps),
            f"{r.max_position_difference:.3g}",
            f"{r.max_command_difference:.3g}",
            "yes" if r.same_active else "NO",
            "yes" if r.same_outcome else "NO",
            "pass" if r.ok(args.tolerance) else "FAIL",
        )
    out.print(table)
    worst = max(results, key=lambda r: r.max_position_difference)
    out.print(
        f"largest difference found: {worst.max_position_difference:.3g} m "
        f"({worst.case}, corner {worst.corner}, FMI {worst.fmi_version}) "
        f"over {sum(r.steps for r in results)} control steps"
    )
    n_ok = sum(r.ok(args.tolerance) for r in results)
    out.print(f"{n_ok} passed, {len(results) - n_ok} failed")
    return 0 if n_ok == len(results) else 1


def register(sub) -> None:
    """Add `fmu build|ssp|crosscheck|b2b` to the CLI's subparsers."""
    fmu = sub.add_parser(
        "fmu",
        help="build the controller FMUs, the SSP, FMI Cross-Check files",
        description="The controller as an FMU: build it (FMI 2 and 3), write an SSP that connects it with the "
        "unicycle FMU, export FMI Cross-Check files, and check it back to back against the Python controller.",
    )
    fsub = fmu.add_subparsers(dest="fmu_command", required=True, parser_class=type(fmu))

    build = fsub.add_parser(
        "build",
        help="build TFLController.fmu (source FMU + binary for this platform)",
        description="Build the controller FMU TFLController.fmu for FMI 2 and FMI 3 (its C sources and a binary "
        "for this platform) and print the paths written.",
    )
    build.add_argument("--fmi", choices=("2", "3", "all"), default="all", help="FMI version (default: all)")
    build.add_argument(
        "--out",
        metavar="DIR",
        help="output folder (default: $TFL_HARNESS_FMU_DIR, else build/fmu in a checkout, "
        "~/.cache/tfl-harness/<version>/fmu for an installed wheel); "
        "writes DIR/fmi2/TFLController.fmu, DIR/fmi3/TFLController.fmu",
    )
    build.add_argument("--with-plant", action="store_true", help="also build the plant FMU Unicycle.fmu")
    build.set_defaults(func=cmd_fmu_build)

    ssp = fsub.add_parser(
        "ssp",
        help="write an SSP connecting the controller FMU and the unicycle FMU for a case",
        description="Write an SSP (System Structure and Parameterization) file that connects the controller FMU "
        "and the unicycle plant FMU, set up for a case; --run simulates it with fmpy and prints the outcome.",
    )
    ssp.add_argument("file", help="a test-case YAML file")
    ssp.add_argument("--out", metavar="PATH.ssp", help="output file (default: <FMU folder>/ssp/<case>.ssp)")
    ssp.add_argument("--run", action="store_true", help="run it with fmpy.ssp.simulate_ssp and print the outcome")
    ssp.set_defaults(func=cmd_fmu_ssp)

    cc = fsub.add_parser(
        "crosscheck",
        help="export a case as FMI Cross-Check style files (_in.csv, _ref.csv, _ref.opt)",
        description="Export a case as FMI Cross-Check style files: the controller FMU's inputs (_in.csv), its "
        "reference outputs (_ref.csv) and the simulation options (_ref.opt).",
    )
    cc.add_argument("file", help="a test-case YAML file")
    cc.add_argument("--out", metavar="DIR", help="output folder (default: <FMU folder>/cross-check/<case>)")
    cc.set_defaults(func=cmd_fmu_crosscheck)

    b2b = fsub.add_parser(
        "b2b",
        help="back-to-back: every case's FMU trajectory against the Python controller's",
        description="Back to back: run every case of DIR with the controller FMU and with the Python controller "
        "and compare their trajectories step by step. Exit 0 when every case agrees within --tolerance, 1 when "
        "one does not, 2 on bad input.",
    )
    b2b.add_argument("dir", nargs="?", help="directory of case files (default: the shipped test_cases/)")
    b2b.add_argument("--fmi", choices=("2", "3", "all"), default="all", help="FMI version (default: all)")
    b2b.add_argument(
        "--tolerance", type=positive_float, default=1e-9, help="largest position difference allowed, m (default 1e-9)"
    )
    b2b.set_defaults(func=cmd_fmu_b2b)
