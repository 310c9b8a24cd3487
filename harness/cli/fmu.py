"""`tfl-harness fmu ...`: build the FMUs, write the SSP, export FMI Cross-Check files, check an FMU
against the controller contract."""

from __future__ import annotations

from pathlib import Path

from rich.table import Table

from harness.backends.contract import contract_problems, fmu_contract
from harness.backends.fmu import load_fmu
from harness.cases.levels import FIDELITY_LEVELS
from harness.cases.loader import load_case, read_yaml
from harness.cli.common import EXIT_BAD_INPUT, EXIT_OK, positive_float
from harness.errors import CaseError, HarnessError
from harness.fmu.build import build_all, fmu_dir
from harness.fmu.model import PURSUIT_MODELS
from harness.fmu_tools.check import back_to_back_all
from harness.fmu_tools.ssp import build_ssp, export_cross_check, simulate_case_ssp, simulate_case_ssp_libcosim, ssp_outcome
from harness.output.report import console

#: The other path followers' FMUs, built with the TFL controller's.
PATH_FOLLOWERS = tuple(PURSUIT_MODELS)


def cmd_fmu_build(args) -> int:
    versions = (2, 3) if args.fmi == "all" else (int(args.fmi),)
    models = ("TFLController", "Kobuki", "Unicycle") if args.with_plant else ("TFLController", "Kobuki")
    models += PATH_FOLLOWERS
    out = Path(args.out) if args.out else fmu_dir()
    if out.exists() and not out.is_dir():
        raise HarnessError(f"--out {out}: is a file; give a folder")
    for path in build_all(versions, out, models):
        print(path)
    return 0


def cmd_fmu_ssp(args) -> int:
    case = load_case(args.file)
    suffix = "" if args.fidelity in (None, "kinematic") else f"-{args.fidelity}"
    out = Path(args.out) if args.out else fmu_dir() / "ssp" / f"{case.name}{suffix}.ssp"
    if out.is_dir():
        raise HarnessError(f"--out {out}: is a folder; give a file PATH.ssp")
    if out.suffix.lower() != ".ssp":
        raise HarnessError(f"--out {out}: expected a file ending in .ssp")
    path = build_ssp(case, out, fidelity=args.fidelity)
    print(path)
    if args.run:
        simulate = simulate_case_ssp_libcosim if args.runner == "libcosim" else simulate_case_ssp
        outcome = ssp_outcome(case, simulate(case, path, args.fidelity), args.fidelity)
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


def read_map(file: str) -> dict[str, str]:
    """The --map file: a YAML mapping of the FMU's variable names onto the contract's."""
    data = read_yaml(file)
    if not isinstance(data, dict):
        raise CaseError(file, None, f"must hold a mapping their_name: contract_name, got {type(data).__name__}")
    for key, value in data.items():
        if not isinstance(key, str) or not isinstance(value, str):
            raise CaseError(file, str(key), f"must map a variable name to a contract name, got {value!r}")
    return data


def cmd_fmu_check_controller(args) -> int:
    path = Path(args.fmu)
    if not path.is_file():
        raise HarnessError(f"{path}: no such FMU file")
    mapping = read_map(args.map) if args.map else {}
    md, _ = load_fmu(path)
    out = console()
    if md.coSimulation is None:
        out.print(f"{path}: not a co-simulation FMU: the controller contract needs one")
        return EXIT_BAD_INPUT
    variables = fmu_contract(md, mapping)
    table = Table(title=f"{path.name} (FMI {md.fmiVersion}) against the controller contract")
    for column in ("contract name", "causality", "type", "found as", "meets"):
        table.add_column(column)
    for v in variables:
        meets = "yes" if v.found_as is not None and v.ok else ("optional, absent" if v.ok else "NO")
        table.add_row(v.name, v.causality, v.type, v.found_as or "-", meets)
    out.print(table)
    problems = contract_problems(variables)
    if problems:
        out.print(f"{path}: does not meet the controller contract: {'; '.join(problems)}")
        return EXIT_BAD_INPUT
    out.print(f"{path}: meets the controller contract")
    return EXIT_OK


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
        help="build TFLController.fmu, the pursuit FMUs and the Kobuki plant FMU Kobuki.fmu",
        description="Build the controller FMU TFLController.fmu, the other path followers' FMUs PurePursuit.fmu "
        "and RegulatedPurePursuit.fmu (their C sources and a binary for this platform) and the Kobuki plant FMU "
        "Kobuki.fmu (MuJoCo inside: a binary for Linux x86-64) for FMI 2 and FMI 3, and print "
        "the paths written.",
    )
    build.add_argument("--fmi", choices=("2", "3", "all"), default="all", help="FMI version (default: all)")
    build.add_argument(
        "--out",
        metavar="DIR",
        help="output folder (default: $TFL_HARNESS_FMU_DIR, else build/fmu in a checkout, "
        "~/.cache/tfl-harness/<version>/fmu for an installed wheel); "
        "writes DIR/fmi2/TFLController.fmu, DIR/fmi2/Kobuki.fmu, DIR/fmi3/..., and so on",
    )
    build.add_argument("--with-plant", action="store_true", help="also build the kinematic plant FMU Unicycle.fmu")
    build.set_defaults(func=cmd_fmu_build)

    ssp = fsub.add_parser(
        "ssp",
        help="write an SSP connecting the controller FMU and a plant FMU for a case",
        description="Write an SSP (System Structure and Parameterization) file that connects the controller FMU "
        "and a plant FMU (the kinematic unicycle, or the Kobuki at a MuJoCo level: --fidelity), set up for a case; "
        "--run simulates it with fmpy and prints the outcome.",
    )
    ssp.add_argument("file", help="a test-case YAML file")
    ssp.add_argument(
        "--fidelity",
        choices=FIDELITY_LEVELS,
        help="the plant: kinematic (the default: Unicycle.fmu) or a MuJoCo level (Kobuki.fmu with the level's and "
        "the case's plant parameters)",
    )
    ssp.add_argument("--out", metavar="PATH.ssp", help="output file (default: <FMU folder>/ssp/<case>[-<fidelity>].ssp)")
    ssp.add_argument("--run", action="store_true", help="run it (with fmpy.ssp.simulate_ssp: --runner) and print the outcome")
    ssp.add_argument(
        "--runner",
        choices=("fmpy", "libcosim"),
        default="fmpy",
        help="what --run runs it with: fmpy's simulate_ssp (the default) or libcosim (pip install libcosimpy)",
    )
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

    check = fsub.add_parser(
        "check-controller",
        help="check an FMU against the controller contract: its variables, found or missing",
        description="Check a co-simulation FMU (FMI 2.0 or 3.0) against the controller contract: print each "
        "contract variable (inputs x, y, theta; outputs v, omega, optional active_segment, reason; parameters "
        "n_waypoints, wp_x, wp_y, optional switch_radius, speed) with its causality, type and the FMU variable "
        "found for it. Exit 0 when the FMU meets the contract, 2 naming what is missing or wrong.",
    )
    check.add_argument("fmu", metavar="X.fmu", help="the FMU file")
    check.add_argument("--map", metavar="FILE", help="a YAML file mapping the FMU's variable names onto the contract's")
    check.set_defaults(func=cmd_fmu_check_controller)
