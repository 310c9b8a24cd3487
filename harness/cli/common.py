"""What every command of `tfl-harness` shares: the exit codes, the parser class, and the
argparse types that check an argument before anything runs (numbers, output files)."""

from __future__ import annotations

import argparse
import math
import shlex
import stat
import sys
import textwrap
from collections.abc import Iterable, Mapping
from pathlib import Path
from urllib.parse import urlsplit

from harness.backends import check_controller_name
from harness.cases import library
from harness.cases.keywords import Expression, ExpressionError
from harness.cases.levels import plant_without_effect, without_effect
from harness.cases.loader import settings_without_effect
from harness.cases.overrides import parse_override
from harness.cases.safe_yaml import show
from harness.errors import BackendError, HarnessError
from harness.output.html import check_target as check_report_target
from harness.output.html import inside

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class HelpFormatter(argparse.HelpFormatter):
    """argparse's help, wrapped at spaces only: `tfl-harness`, `mujoco-field` stay whole."""

    def _split_lines(self, text: str, width: int) -> list[str]:
        return textwrap.wrap(self._whitespace_matcher.sub(" ", text).strip(), width, break_on_hyphens=False)

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        text = self._whitespace_matcher.sub(" ", text).strip()
        return textwrap.fill(text, width, initial_indent=indent, subsequent_indent=indent, break_on_hyphens=False)


class ArgumentParser(argparse.ArgumentParser):
    def __init__(self, *args, formatter_class=HelpFormatter, **kwargs) -> None:
        super().__init__(*args, formatter_class=formatter_class, **kwargs)

    def error(self, message: str):  # one line, exit 2, as for every other bad input
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


#: The most local processes (--workers) or C threads (--threads) a command starts: a bound so that
#: a mistyped count is refused in one line rather than exhausting the machine.
MAX_PARALLEL = 256


def whole_number(minimum: int, maximum: int | None = None):
    """An argparse type for a whole number >= `minimum` (and <= `maximum`, where given)."""

    def check(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number >= {minimum}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number <= {maximum:,}")
        return value

    return check


def worker_count(text: str) -> int:
    """An argparse type for --workers: a whole number from 1 to MAX_PARALLEL."""
    return whole_number(1, MAX_PARALLEL)(text)


def controller_name(text: str) -> str:
    """A controller name `--controller` takes (harness.backends: TFL's back-ends, the built-in and
    registered contract controllers, or package.module:Class), checked before anything runs."""
    try:
        return check_controller_name(text)
    except BackendError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


#: The help of every command's --controller.
CONTROLLER_HELP = (
    "the controller: python, fmu2, fmu3 (TFL), pure_pursuit, rpp (and their -fmu2, -fmu3), a name an installed "
    "package registers, or package.module:Class (default: the case's own)"
)


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0 (NaN, infinities, zero and negatives refused)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number > 0")
    return value


def output_path(*suffixes: str, stdout: bool = False):
    """An argparse type for a file the command writes: its folder must exist (and its suffix
    be one of `suffixes`), so that a typo is refused before anything runs."""

    def check(text: str) -> str:
        if stdout and text == "-":
            return text
        if not text:
            raise argparse.ArgumentTypeError("'': an empty path; name a file")
        path = Path(text)
        if suffixes and path.suffix.lower() not in suffixes:
            raise argparse.ArgumentTypeError(f"{text}: expected a file ending in {' or '.join(suffixes)}")
        if not path.parent.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: folder {str(path.parent)!r} does not exist")
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text}: is a folder, not a file")
        problem = not_a_regular_file(path)
        if problem:
            raise argparse.ArgumentTypeError(f"{text}: {problem}")
        return text

    return check


def keyword_expression(text: str) -> Expression:
    """An argparse type: a keyword expression as `pytest -k` reads it (harness.cases.keywords)."""
    try:
        return Expression.parse(text)
    except ExpressionError as exc:
        raise argparse.ArgumentTypeError(f"{show(text)}: {exc}") from None


def not_a_regular_file(path: Path) -> str | None:
    """Why an existing `path` cannot take an output, or None. A FIFO or a socket is refused: it
    blocks without a reader, or cannot be opened. A device (/dev/null, /dev/full) is written in
    place (harness.atomic); a regular file is replaced whole."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return None  # absent (or a dangling link): the new file takes its place
    if stat.S_ISFIFO(mode) or stat.S_ISSOCK(mode):
        kind = "a FIFO" if stat.S_ISFIFO(mode) else "a socket"
        return f"is {kind}, not a file: outputs are written whole to a regular file (or '-' where standard output is offered)"
    return None


def output_folder(text: str) -> str:
    """An argparse type for a folder the command writes into: refused when it is an existing file,
    or empty (which would read as the current folder, or as the option not given)."""
    if not text:
        raise argparse.ArgumentTypeError("'': an empty path; name a folder (it is created if missing)")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a file; a folder is needed (it is created if missing)")
    return text


#: The address schemes of a Dask scheduler (dask.distributed's comm back-ends).
SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")


def scheduler_address(text: str) -> str:
    """An argparse type for a Dask scheduler's address, SCHEME://HOST:PORT (tcp://host:8786)."""
    parts = urlsplit(text.strip())
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme not in SCHEDULER_SCHEMES or not parts.hostname or port is None or parts.path not in ("", "/"):
        raise argparse.ArgumentTypeError(
            f"{text!r}: not a scheduler address; expected SCHEME://HOST:PORT, e.g. tcp://host:8786"
            f" (SCHEME one of {', '.join(SCHEDULER_SCHEMES)})"
        )
    return text.strip()


JSON_OUT = output_path(stdout=True)
PLOT_OUT = output_path(".png", ".svg", ".pdf")


def report_folder(text: str) -> str:
    """An argparse type for `--report DIR`: a folder to write, whose parent exists; absent, empty
    or holding exactly the report written there last (its manifest's files, unchanged: it is
    replaced); not a file, not a symbolic link, not empty (read as the option not given).
    Checked when the arguments are read, so before any run."""
    if not text:
        raise argparse.ArgumentTypeError("'': an empty path; name a folder (it is created if missing)")
    try:
        check_report_target(text)
    except HarnessError as exc:
        # argparse says "argument --report:" itself: the message without that prefix
        raise argparse.ArgumentTypeError(f"{text}: {str(exc).removeprefix(f'--report {text}: ')}") from None
    return text


REPORT_OUT = report_folder
REPORT_HELP = "write an HTML report into folder DIR (DIR/index.html; opens offline, no server)"


#: The arguments of the command being run (`main` sets them), for `command_line`.
ARGV: list[str] | None = None


def command_line(command: str) -> str:
    """The command as the user typed it (for a report's header)."""
    args = ARGV if ARGV is not None else sys.argv[1:]
    return "tfl-harness " + (" ".join(shlex.quote(a) for a in args) if args else command)


#: Options that name a file the command writes; checked against the inputs and each other.
OUTPUT_OPTIONS = ("json", "plot", "video", "trajectory", "out", "report", "junitxml")
#: Arguments that name a file the command reads.
INPUT_ARGUMENTS = ("file",)


def same_file(a: Path, b: Path) -> bool:
    """`a` and `b` name one file (after symbolic links; either may not exist yet)."""
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and a.samefile(b))
    except OSError:
        return False


def output_files(args) -> list[tuple[str, Path]]:
    """(option, path) of every file option of `args` the command writes (standard output aside)."""
    return [
        (f"--{name}", Path(value))
        for name in OUTPUT_OPTIONS
        if isinstance(value := getattr(args, name, None), str) and value != "-"
    ]


def check_apart_from_report(args, inputs: Iterable[tuple[str, Path]]) -> None:
    """HarnessError when one of `inputs` ((what, path): the command's input files, its other
    outputs, its --out folder) is the `--report` folder or lies inside it: the report replaces
    that folder whole, so it would be lost (or refused after the runs)."""
    report = getattr(args, "report", None)
    if not isinstance(report, str) or not report:
        return
    for what, path in inputs:
        if inside(path, report):
            raise HarnessError(
                f"{what} {path}: is inside the --report folder {report}, which holds only the report's own files; "
                "choose another place for one of them"
            )


def check_folder_outputs(args, folder: Path, names: Iterable[str], inputs: Iterable[Path] = ()) -> None:
    """HarnessError when another output of the command (`--json`, ...), its input file or one of
    `inputs` is one of the files `names` it writes into its output folder `folder`, or when the
    folder or an input is inside the `--report` folder."""
    inputs = list(inputs)
    check_apart_from_report(args, [("--out", folder), *(("input", Path(p)) for p in inputs)])
    written = [folder / name for name in names]
    others = [(option, path) for option, path in output_files(args) if option != "--out"]
    sources = [(name, Path(value)) for name in INPUT_ARGUMENTS if isinstance(value := getattr(args, name, None), str)]
    sources += [("input", Path(path)) for path in inputs]
    for target in written:
        for option, path in others:
            if same_file(path, target):
                raise HarnessError(
                    f"{option} {path}: is {target}, which the command writes into its --out folder; choose another file"
                )
        for _, source in sources:
            if same_file(source, target):
                raise HarnessError(
                    f"--out {folder}: the command would write {target}, which is its input {source}; choose another folder"
                )


def warn_without_effect(out, settings: Iterable[tuple[str, str, Iterable[str]]], corners: Iterable[object]) -> None:
    """Print on `out` (a console) the settings that have no effect on the command's runs
    (`loader.settings_without_effect`), one warning per place that gives them: `settings` holds
    (where: the file, field: the mapping the keys sit in, keys: the controller keys given there),
    `corners` every corner strategy the runs take. `run`, `sweep` and `falsify` warn alike."""
    corners = tuple(corners)
    for where, field, keys in settings:
        for warning in settings_without_effect(keys, corners, field):
            out.print(f"warning: {where}: {warning}", markup=False, highlight=False, soft_wrap=True)


def warn_plant_without_effect(out, where: str, plant, levels: Iterable[str], field: str = "plant") -> None:
    """Print on `out` one warning per `plant:` key (of the mapping `plant`, named under `field` in
    `where`) that no level of `levels` honours (`levels.PLANT_KEY_LEVELS`)."""
    for line in plant_without_effect(plant, tuple(levels), field):
        out.print(f"warning: {where}: {line}", markup=False, highlight=False, soft_wrap=True)


def warn_controller_without_effect(out, where: str, keys: Iterable[str], levels: Iterable[str]) -> None:
    """Print on `out` one warning per controller key of `keys` that no level of `levels` honours
    (`levels.CONTROLLER_KEY_LEVELS`: `controller.period` on mujoco-field alone)."""
    for line in varied_without_effect(where, [f"controller.{key}" for key in keys], levels):
        out.print(f"warning: {line}", markup=False, highlight=False, soft_wrap=True)


def varied_without_effect(where: str, names: Iterable[str], levels: Iterable[str]) -> list[str]:
    """'where: plant.latency has no effect at kinematic (...)' for each dotted name of `names`
    (a sweep's axes, a search's dimensions, a sensitivity's parameters) that no level of `levels` honours."""
    levels = tuple(levels)
    return [f"{where}: {line}" for name in names if (line := without_effect(name, levels))]


def base_settings(base: Mapping, base_file, source: str, varied: Mapping[str, Mapping[str, Iterable]]):
    """(settings, corners) for `warn_without_effect` of the runs around a base case: the base's
    controller keys (named by its file, or `source` for an inline base), and those `varied` sets
    (field -> dotted names -> the values each takes: a sweep's `axes`, a search's `fixed` and
    `space`), named under their field in `source`; the corner strategies those runs take."""
    controller = base.get("controller") if isinstance(base.get("controller"), Mapping) else {}
    settings = [(str(base_file) if base_file else f"{source}: base", "controller", tuple(controller))]
    corners: tuple = (controller.get("corner", "none"),)
    for field, names in varied.items():
        settings.append((source, f"{field}.controller", [n.partition(".")[2] for n in names if n.startswith("controller.")]))
        if "controller.corner" in names:
            corners = tuple(names["controller.corner"])
    return settings, corners


def override(text: str):
    """An argparse type for `--set KEY=VALUE` (`harness.cases.overrides`)."""
    try:
        return parse_override(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_set_option(parser, what: str = "the case") -> None:
    """`--set KEY=VALUE`, repeatable, into `args.overrides` (a list, empty when not given)."""
    parser.add_argument(
        "--set",
        dest="overrides",
        metavar="KEY=VALUE",
        type=override,
        action="append",
        default=[],
        help=f"change one setting of {what} without editing the file: a dotted key of the case format and a YAML "
        "value (controller.speed=0.3, initial_state.heading=0.2, plant.latency=0.2); repeatable; checked as the "
        "file's own value would be",
    )


def library_file(kind: str):
    """An argparse type for a FILE argument: the file where it exists, else the shipped file of
    `kind` it names (`turn_060_left`: `harness.cases.library`), else the text (the loader says it is missing)."""

    def resolve(text: str) -> str:
        return library.resolve(text, kind)

    return resolve
