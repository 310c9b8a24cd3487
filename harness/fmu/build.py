"""Build the FMUs: a source FMU with a binary for this platform, one per FMI version.

`build_fmu(2, out_dir)` writes `out_dir/TFLController.fmu`: the model description generated
from `harness.fmu.model`, the C sources in `sources/` (so any platform can compile it) and
`binaries/<platform>/TFLController.so` compiled by `fmpy.build.build_platform_binary`
(CMake from PATH or from this Python's environment, e.g. PyPI's `cmake`).
`ensure_fmu` is the cached, lock-protected form the back-ends use. The C value references
(`sources/variables.h`) and the controller's parameter code (`sources/parameters.h`: the
TflParams fields' defaults, getters and setters) are generated from the variable table at
staging, never kept in the repo.

The Kobuki plant FMU is a binary FMU (`Model.source_fmu` False): compiled here with the C
compiler straight (`compile_mujoco_binary`), linked against the installed `mujoco` wheel's
`libmujoco.so.<version>` and numpy's `libnpyrandom.a`, the library copied beside the binary
and found through an `$ORIGIN` run path, the MJCF in `resources/` and the licences in
`documentation/licenses/` (`stage_binary_fmu`). Each build stages in a temporary folder of its
own, so that two builds into separate folders never meet.

Also here, for the harness's own small C libraries (the batch engine, the FMU stepper) compiled
on first use: `c_compiler`, `library_path`, `ensure_library`.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import harness.clib as clib
from harness.clib import C_FLAGS, LIBRARY_OPT_FLAGS, c_compiler, compile_library  # noqa: F401  (named through this module)
from harness.errors import BackendError
from harness.fmu.model import Model, build_description_3, generated_sources, get_model, model_description
from harness.paths import build_dir

#: Environment variable naming the folder of built FMUs (`<dir>/fmi2/X.fmu`, `<dir>/fmi3/X.fmu`).
FMU_DIR_ENV = "TFL_HARNESS_FMU_DIR"
DEFAULT_FMU_DIR = build_dir() / "fmu"
FMI_VERSIONS = (2, 3)


def build_time() -> str:
    """The build's time for the model description's generationDateAndTime (ISO 8601, UTC, to the
    second): SOURCE_DATE_EPOCH's when set (reproducible builds), else now."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    moment = datetime.fromtimestamp(int(epoch), UTC) if epoch and epoch.isdigit() else datetime.now(UTC)
    return moment.strftime("%Y-%m-%dT%H:%M:%SZ")


def fmu_dir() -> Path:
    return Path(os.environ.get(FMU_DIR_ENV) or DEFAULT_FMU_DIR)


def fmu_path(fmi_version: int, model: str = "TFLController", directory: Path | None = None) -> Path:
    return (directory or fmu_dir()) / f"fmi{fmi_version}" / f"{model}.fmu"


def _tool_path() -> str:
    """PATH with this interpreter's scripts folder first, where `pip install cmake` puts cmake."""
    return os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])


def check_toolchain() -> None:
    """BackendError naming what is missing (cmake, a C compiler)."""
    path = _tool_path()
    if not shutil.which("cmake", path=path):
        raise BackendError("cannot build the FMU: cmake not found (install it with `pip install cmake`)")
    if not any(shutil.which(cc, path=path) for cc in (os.environ.get("CC", "cc"), "cc", "gcc", "clang")):
        raise BackendError("cannot build the FMU: no C compiler found (install gcc or clang, or set CC)")


def _check_version(fmi_version) -> int:
    if fmi_version not in FMI_VERSIONS:
        raise BackendError(f"FMI version must be 2 or 3, got {fmi_version!r}")
    return int(fmi_version)


def stage_sources(model: Model, fmi_version: int, unzipdir: Path) -> None:
    """Write the unpacked source FMU (model description and sources) into `unzipdir`;
    BackendError when the table and tfl_core.h's parameter struct do not match."""
    try:
        generated = generated_sources(model)
    except ValueError as exc:
        raise BackendError(f"cannot stage {model.identifier}: {exc}") from None
    (unzipdir / "sources").mkdir(parents=True, exist_ok=True)
    (unzipdir / "modelDescription.xml").write_text(model_description(model, fmi_version, build_time()), encoding="utf-8")
    for src, name in model.source_paths(fmi_version):
        if not src.is_file():
            raise BackendError(f"FMU source {src} is missing (is this a source checkout of tfl-harness?)")
        shutil.copyfile(src, unzipdir / "sources" / name)
    # Generated here, so that the table stays the only source (config.h and model.c include them).
    for name, text in generated.items():
        (unzipdir / "sources" / name).write_text(text, encoding="utf-8")
    if fmi_version == 3 and model.source_fmu:
        (unzipdir / "sources" / "buildDescription.xml").write_text(build_description_3(model), encoding="utf-8")
    doc = unzipdir / "documentation"
    doc.mkdir(exist_ok=True)
    (doc / "index.html").write_text(
        f"<html><body><h1>{model.identifier}</h1><p>{model.description}</p>"
        "<p>Built by tfl-harness: <code>tfl-harness fmu build</code>.</p></body></html>\n",
        encoding="utf-8",
    )


# fmpy.build.build_platform_binary, with its settings (the model identifier, the sources) given to
# CMake on the command line too, not only seeded into CMakeCache.txt: CMake drops a cache it
# discards (a cache file emptied or lost under it, a compiler change that makes it re-configure),
# and fmpy's CMakeLists.txt then reads an empty FMI_MODEL_IDENTIFIER ("Cannot specify include
# directories for target "PUBLIC""); -D entries are applied again on every configure. The
# configured cache is then checked: a build that lost them stops, naming what it read.
_BUILD_SCRIPT = """
import subprocess, sys
from pathlib import Path
import fmpy
from fmpy.build import create_cmake_settings
unzipdir, build = Path(sys.argv[1]), Path(sys.argv[2])
create_cmake_settings(unzipdir, build, cmake_options={
    "CMAKE_C_FLAGS:STRING": sys.argv[3],
    "CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm",
})
seeded = [line.strip() for line in (build / "CMakeCache.txt").read_text().splitlines() if line.strip()]
source = (Path(fmpy.__file__).parent / "c-code").as_posix()
subprocess.check_call(["cmake", "-S", source, "-B", build.as_posix(), *("-D" + line for line in seeded)])
lines = (build / "CMakeCache.txt").read_text().splitlines()
cache = dict(line.split("=", 1) for line in lines if "=" in line and not line.startswith(("#", "//")))
want = next(line.split("=", 1)[1] for line in seeded if line.startswith("FMI_MODEL_IDENTIFIER:"))
if cache.get("FMI_MODEL_IDENTIFIER:STRING") != want:
    sys.exit(f"CMake configured FMI_MODEL_IDENTIFIER {cache.get('FMI_MODEL_IDENTIFIER:STRING')!r}, not {want!r}")
subprocess.check_call(["cmake", "--build", build.as_posix(), "--target", "install", "--config", "Release"])
"""


def compile_binary(unzipdir: Path, build_dir: Path) -> None:
    """Compile `unzipdir`'s sources with fmpy.build.build_platform_binary (in a child process,
    so that CMake's chatter is captured and shown only when the build fails)."""
    check_toolchain()
    shutil.rmtree(unzipdir / "binaries", ignore_errors=True)  # CMake's install can keep a stale library
    env = dict(os.environ, PATH=_tool_path())
    # Its own process group, so that cmake, make and cc end with it when the build is
    # interrupted (SIGTERM, Ctrl-C): none is left writing into the folder being removed.
    proc = subprocess.Popen(
        [sys.executable, "-c", _BUILD_SCRIPT, str(unzipdir.resolve()), str(build_dir.resolve()), C_FLAGS],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        start_new_session=True,
    )
    try:
        output, _ = proc.communicate()
    except BaseException:
        _end_group(proc)
        raise
    if proc.returncode != 0:
        tail = "\n".join((output or "").strip().splitlines()[-15:])
        raise BackendError(f"compiling the FMU in {unzipdir} failed:\n{tail}")


def _end_group(proc: subprocess.Popen, grace: float = 3.0) -> None:
    """End `proc`'s process group (SIGTERM, then SIGKILL after `grace` s) and wait until no
    member is left."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except (ProcessLookupError, PermissionError):
        pass
    deadline = time.monotonic() + grace
    killed = False
    while True:
        try:
            proc.wait(timeout=0.05)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(proc.pid, 0)  # any member left?
        except (ProcessLookupError, PermissionError):
            return
        if time.monotonic() > deadline:
            if killed:
                return
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                return
            killed, deadline = True, time.monotonic() + grace
        time.sleep(0.05)


# ---------------------------------------------------------------- a binary FMU linked against MuJoCo

#: The platform folders of binaries/ per FMI version, on the one platform the Kobuki FMU builds for.
_PLATFORM_DIRS = {2: "linux64", 3: "x86_64-linux"}


def mujoco_package() -> Path:
    """The installed `mujoco` wheel's folder (its include/ and libmujoco.so.*), found without importing it."""
    spec = importlib.util.find_spec("mujoco")
    if spec is None or not spec.submodule_search_locations:
        raise BackendError("cannot build the Kobuki FMU: the mujoco package is not installed")
    return Path(list(spec.submodule_search_locations)[0])


def mujoco_library() -> Path:
    """The wheel's versioned libmujoco.so.<version> (the wheel has no unversioned name)."""
    found = sorted(mujoco_package().glob("libmujoco.so.*"))
    if not found:
        raise BackendError(f"cannot build the Kobuki FMU: no libmujoco.so.* in {mujoco_package()}")
    return found[0]


def numpy_random_c() -> tuple[Path, Path]:
    """(include folder, libnpyrandom.a) of numpy's random C API as its wheel ships them, found
    without importing numpy: the field model draws its noise with numpy's own normal variate."""
    spec = importlib.util.find_spec("numpy")
    folder = Path(list(spec.submodule_search_locations)[0]) if spec and spec.submodule_search_locations else Path()
    include = folder / "_core" / "include"
    archive = folder / "random" / "lib" / "libnpyrandom.a"
    if not (include / "numpy" / "random" / "bitgen.h").is_file() or not archive.is_file():
        raise BackendError(f"cannot build the Kobuki FMU: numpy's random C library is missing ({archive})")
    return include, archive


def _licence_files() -> list[tuple[Path, str]]:
    """(file, name under documentation/licenses/) of what travels with the MuJoCo library."""
    out = []
    for dist, prefix in (("mujoco", "MuJoCo"), ("numpy", "numpy")):
        try:
            files = importlib.metadata.distribution(dist).files or []
        except importlib.metadata.PackageNotFoundError:
            continue
        for f in files:
            name = Path(str(f)).name
            if ".dist-info" in str(f) and (name.startswith("LICENSE") or name.startswith("NOTICE")):
                out.append((Path(f.locate()), f"{prefix}-{name}"))
    return out


def stage_binary_fmu(model: Model, fmi_version: int, unzipdir: Path) -> None:
    """A binary FMU's resources/ and documentation/licenses/ (after stage_sources): the model's
    resource files, and the licences of the libraries it carries (MuJoCo's, numpy's)."""
    resources = unzipdir / "resources"
    resources.mkdir(parents=True, exist_ok=True)
    for path in model.resource_files:
        if not path.is_file():
            raise BackendError(f"FMU resource {path} is missing (is this a source checkout of tfl-harness?)")
        shutil.copyfile(path, resources / path.name)
    licences = unzipdir / "documentation" / "licenses"
    licences.mkdir(parents=True, exist_ok=True)
    for path, name in _licence_files():
        shutil.copyfile(path, licences / name)


def compile_mujoco_binary(model: Model, fmi_version: int, unzipdir: Path) -> Path:
    """Compile a binary FMU's sources (staged in unzipdir/sources) into binaries/<platform>/<id>.so,
    linked against the mujoco wheel's library, which is copied beside it and found through an
    $ORIGIN rpath; the path of the binary."""
    if sys.platform != "linux" or os.uname().machine != "x86_64":
        raise BackendError(f"the {model.identifier} FMU builds on Linux x86-64 only (the mujoco wheel's libmujoco.so)")
    library = mujoco_library()
    numpy_include, npyrandom = numpy_random_c()
    sources = unzipdir / "sources"
    binaries = unzipdir / "binaries" / _PLATFORM_DIRS[fmi_version]
    binaries.mkdir(parents=True, exist_ok=True)
    target = binaries / f"{model.identifier}.so"
    headers = Path(__import__("fmpy").__file__).parent / "c-code"
    cmd = [c_compiler(f"the {model.identifier} FMU"), *LIBRARY_OPT_FLAGS.split(), *C_FLAGS.split(), "-std=c99"]
    cmd += ["-Wl,--no-undefined"]  # every symbol resolved at build time: a missing one fails here, not when loaded
    cmd += ["-fPIC", "-shared", "-fvisibility=hidden", f"-I{sources}", f"-I{headers}", f"-I{mujoco_package() / 'include'}"]
    cmd += [f"-I{numpy_include}"]
    cmd += [str(sources / name) for name in model.sources(fmi_version)]
    cmd += [str(npyrandom), f"-L{library.parent}", f"-l:{library.name}", "-lm", "-Wl,-rpath,$ORIGIN", "-o", str(target)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:
        raise BackendError(f"cannot build the {model.identifier} FMU: {exc}") from exc
    if proc.returncode != 0:
        tail = "\n".join(proc.stderr.strip().splitlines()[-15:])
        raise BackendError(f"compiling the {model.identifier} FMU failed:\n{tail}")
    shutil.copyfile(library, binaries / library.name)
    return target


def build_fmu(fmi_version: int, out_dir: Path, model: str = "TFLController") -> Path:
    """Build `out_dir/<model>.fmu` for FMI `fmi_version` (2 or 3) and return its path."""
    from fmpy.util import create_zip_archive

    fmi_version = _check_version(fmi_version)
    try:
        spec = get_model(model)
    except ValueError as exc:
        raise BackendError(str(exc)) from None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{spec.identifier}.fmu"
    from harness.atomic import atomic_path

    # The build folder lives in the system's temporary folder, not in `out_dir`: a killed build
    # leaves nothing there; the FMU itself reaches `out_dir` through atomic_path.
    with tempfile.TemporaryDirectory(prefix=f"tfl-{spec.identifier}-fmi{fmi_version}-", ignore_cleanup_errors=True) as tmp:
        tmp = Path(tmp)
        unzipdir = tmp / "fmu"
        stage_sources(spec, fmi_version, unzipdir)
        if spec.source_fmu:
            build_dir = tmp / "build"
            build_dir.mkdir()
            compile_binary(unzipdir, build_dir)
        else:  # a binary FMU: MuJoCo's library and the model's resources inside
            stage_binary_fmu(spec, fmi_version, unzipdir)
            compile_mujoco_binary(spec, fmi_version, unzipdir)
        binaries = list((unzipdir / "binaries").glob(f"*/{spec.identifier}.*"))
        if not binaries:
            raise BackendError(f"building {spec.identifier} (FMI {fmi_version}) produced no binary")
        with atomic_path(target) as partial:  # a reader never sees half an FMU
            create_zip_archive(str(partial), str(unzipdir))
    return target


def _inputs_of(model: str) -> list[Path]:
    spec = get_model(model)
    here = Path(__file__).resolve().parent
    own = [here / "model.py", here / "build.py", here / "core_structs.py", *spec.resource_files]
    return [p for p, _ in spec.source_paths()] + own


def is_stale(path: Path, model: str = "TFLController") -> bool:
    """True when `path` is missing or older than any of the files it is built from."""
    if not path.is_file():
        return True
    built = path.stat().st_mtime
    return any(p.stat().st_mtime > built for p in _inputs_of(model) if p.exists())


@contextlib.contextmanager
def _lock(directory: Path, on_wait=None):
    """An exclusive lock on `directory` across processes (pytest-xdist workers, two CLIs);
    `on_wait(directory)` is called once when another process holds it (then this one waits)."""
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / ".build.lock", "w") as handle:
        try:
            import fcntl
        except ImportError:  # Windows: no lock; os.replace keeps each FMU whole anyway
            yield
            return
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if on_wait is not None:
                on_wait(directory)
            fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def ensure_fmu(fmi_version: int, model: str = "TFLController", directory: Path | None = None) -> Path:
    """The built FMU at `<dir>/fmi<v>/<model>.fmu`, built first when missing or stale."""
    fmi_version = _check_version(fmi_version)
    path = fmu_path(fmi_version, model, directory)
    if not is_stale(path, model):
        return path
    with _lock(path.parent):
        if is_stale(path, model):  # another process may have built it while we waited
            build_fmu(fmi_version, path.parent, model)
    return path


def build_all(versions=FMI_VERSIONS, out: Path | None = None, models=("TFLController",), on_wait=None) -> list[Path]:
    """Build the FMUs of `models` for each FMI version into `<out>/fmi<v>/`, each folder locked
    while it is built (a second build into it waits: `on_wait(folder)` is told first)."""
    out = Path(out) if out else fmu_dir()
    paths = []
    for m in models:
        for v in versions:
            with _lock(out / f"fmi{v}", on_wait):
                paths.append(build_fmu(v, out / f"fmi{v}", m))
    return paths


# ---------------------------------------------------------------- small C libraries compiled on first use
# (harness.clib's, built in this module's build folder)


def library_path(name: str, sources, opt_flags: str = LIBRARY_OPT_FLAGS, folder: str | None = None, **link) -> Path:
    """`<build>/<folder or name>/lib<name>-<hash>.so`: harness.clib.library_path in the build folder."""
    return clib.library_path(name, sources, opt_flags, folder, build_dir(), **link)


def ensure_library(name: str, sources, what: str, opt_flags: str = LIBRARY_OPT_FLAGS, folder: str | None = None, **link) -> Path:
    """The shared library of `sources` (`library_path`), compiled first when missing: harness.clib.ensure_library,
    `link` its include_dirs, libraries and rpath."""
    return clib.ensure_library(name, sources, what, opt_flags, folder, build_dir(), **link)
