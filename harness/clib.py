"""The harness's own small C libraries: compiled on first use, their structs read from their C text.

Two things every layer that calls C through ctypes needs (the field model of the MuJoCo plants,
the batch engine, the FMU stepper, the FMU sources' structs):

- `ensure_library`: a shared library compiled from its sources on first use, one file per
  version of the sources and flags (`library_path`), whole or not at all (`compile_library`),
  with extra include folders, libraries (linked by path, as the wheel's versioned libmujoco) and
  run paths where the library needs them;
- `structures`: the ctypes Structure of each `typedef struct { ... } Name;` of a C text (its
  fields, their C types, their order), so that the header is the one declaration. A C type
  the parser does not know is refused with the struct's and the field's name: the mirror is
  never guessed.
"""

from __future__ import annotations

import ast
import ctypes
import hashlib
import operator
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from harness.errors import BackendError
from harness.paths import build_dir

#: Compiler flags that keep the C code bit-identical to the Python reference: no FMA
#: contraction (a*b + c stays two roundings), no fast-math, SSE doubles (x86-64's default).
C_FLAGS = "-ffp-contract=off -fno-fast-math"
#: Optimisation of the libraries (C_FLAGS keep their arithmetic the FMU's).
LIBRARY_OPT_FLAGS = "-O2"


# ---------------------------------------------------------------- the structs of a C text

#: ctypes' scalar type of each C type the parser knows (LP64: long is 64 bits, as numpy's int64).
C_SCALARS: dict[str, type] = {"double": ctypes.c_double, "int": ctypes.c_int, "long": ctypes.c_long, "uint64_t": ctypes.c_uint64}


class HeaderError(ValueError):
    """A C text the parser cannot mirror: the message names the struct and the field."""


def strip_comments(text: str) -> str:
    return re.sub(r"//[^\n]*", "", re.sub(r"/\*.*?\*/", " ", text, flags=re.DOTALL))


def c_defines(text: str) -> dict[str, int]:
    """The integer `#define NAME value` lines of a C text."""
    return {m[1]: int(m[2]) for m in re.finditer(r"^#define\s+(\w+)\s+(-?\d+)\s*$", strip_comments(text), re.MULTILINE)}


_OPERATORS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.FloorDiv: operator.floordiv}


def _array_size(expression: str, defines: Mapping[str, int], where: str) -> int:
    """An array size: an integer expression of integers, #defined names, + - * and parentheses."""

    def value(node: ast.AST) -> int:
        if isinstance(node, ast.Constant) and type(node.value) is int:
            return node.value
        if isinstance(node, ast.Name) and node.id in defines:
            return defines[node.id]
        if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
            return _OPERATORS[type(node.op)](value(node.left), value(node.right))
        raise HeaderError(f"{where}: cannot evaluate the array size {expression!r}")

    try:
        tree = ast.parse(expression.replace("/", "//"), mode="eval")
    except SyntaxError:
        raise HeaderError(f"{where}: cannot evaluate the array size {expression!r}") from None
    size = value(tree.body)
    if size <= 0:
        raise HeaderError(f"{where}: array size {expression!r} is {size}")
    return size


def parse_structs(text: str, defines: Mapping[str, int] | None = None) -> dict[str, list[tuple[str, str]]]:
    """Each `typedef struct { ... } Name;` of a C text: its fields in order, (name, C type), the
    type spelled `double`, `long*` (const dropped: it changes no layout), `TflSegment[63]` (the
    size evaluated with the text's integer #defines and `defines`)."""
    text = strip_comments(text)
    names = {**(defines or {}), **c_defines(text)}
    out: dict[str, list[tuple[str, str]]] = {}
    for body, struct in re.findall(r"typedef\s+struct\s*\{([^{}]*)\}\s*(\w+)\s*;", text):
        fields = []
        for declaration in filter(None, (d.strip() for d in body.split(";"))):
            match = re.fullmatch(r"((?:const\s+)?\w+)\s+(.+)", declaration, re.DOTALL)
            if not match:
                raise HeaderError(f"{struct}: cannot read the declaration {declaration!r}")
            base = match[1].replace("const", "").strip()
            for declarator in match[2].split(","):
                part = re.fullmatch(r"\s*(?:const\s+)?(\*?)\s*(?:const\s+)?(\w+)\s*(?:\[([^\]]+)\])?\s*", declarator)
                if not part:
                    raise HeaderError(f"{struct}: cannot read the declarator {declarator.strip()!r}")
                ctype = base + part[1]
                if part[3]:
                    ctype += f"[{_array_size(part[3], names, f'{struct}.{part[2]}')}]"
                fields.append((part[2], ctype))
        if struct in out:
            raise HeaderError(f"{struct}: declared twice")
        out[struct] = fields
    return out


def _ctype(spelling: str, known: Mapping[str, type], where: str) -> type:
    match = re.fullmatch(r"(\w+)(\*?)(?:\[(\d+)\])?", spelling)
    base = match and (C_SCALARS.get(match[1]) or known.get(match[1]))
    if base is None:
        kinds = ", ".join([*C_SCALARS, *known])
        raise HeaderError(f"{where}: C type {spelling!r} is not one the mirror knows ({kinds}, pointers and arrays of them)")
    if match[2]:
        base = ctypes.POINTER(base)
    if match[3]:
        base = base * int(match[3])
    return base


def structures(
    text: str,
    defines: Mapping[str, int] | None = None,
    known: Mapping[str, type[ctypes.Structure]] | None = None,
    module: str = __name__,
) -> dict[str, type[ctypes.Structure]]:
    """The ctypes Structure of each struct of a C text (`parse_structs`), by its C name: a field's
    type a C scalar the parser knows, a struct declared before it in the text or in `known`, a
    pointer to one or an array of them; HeaderError naming the struct and field otherwise.
    `module` is where the caller binds them (the classes' __module__, for pickle and repr)."""
    out: dict[str, type[ctypes.Structure]] = {}
    for name, fields in parse_structs(text, defines).items():
        scope = {**(known or {}), **out}
        members = [(field, _ctype(ctype, scope, f"{name}.{field}")) for field, ctype in fields]
        out[name] = type(name, (ctypes.Structure,), {"_fields_": members, "__module__": module})
    return out


def ctypes_spelling(ctype) -> str:
    """A ctypes type in parse_structs' spelling (the inverse of the mapping `structures` applies)."""
    for name, scalar in C_SCALARS.items():
        if ctype is scalar:
            return name
    if issubclass(ctype, ctypes._Pointer):
        return ctypes_spelling(ctype._type_) + "*"
    if issubclass(ctype, ctypes.Array):
        return f"{ctypes_spelling(ctype._type_)}[{ctype._length_}]"
    if issubclass(ctype, ctypes.Structure):
        return ctype.__name__
    raise TypeError(f"no C spelling for {ctype!r}")


# ---------------------------------------------------------------- libraries compiled on first use


def c_compiler(what: str) -> str:
    """The C compiler ($CC, cc, gcc or clang: the first found); BackendError "cannot build `what`" when none."""
    for cc in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cc and shutil.which(cc):
            return cc
    raise BackendError(f"cannot build {what}: no C compiler found (install gcc or clang, or set CC)")


def _link_arguments(include_dirs: Sequence[Path | str], libraries: Sequence[Path | str], rpath: Sequence[Path | str]) -> list:
    """The compiler's arguments for extra include folders, libraries (a path: linked as that file) and run paths."""
    out = [f"-I{d}" for d in include_dirs]
    out += [str(p) for p in libraries]
    out += [f"-Wl,-rpath,{d}" for d in rpath]
    return out


def library_path(
    name: str,
    sources,
    opt_flags: str = LIBRARY_OPT_FLAGS,
    folder: str | None = None,
    root: Path | None = None,
    include_dirs: Sequence[Path | str] = (),
    libraries: Sequence[Path | str] = (),
    rpath: Sequence[Path | str] = (),
) -> Path:
    """`<root>/<folder or name>/lib<name>-<hash>.so` (root: the build folder): one file per version
    of `sources` (the .c files and the headers they include), of the flags and of what it links."""
    digest = hashlib.sha256()
    for path in sources:
        digest.update(Path(path).read_bytes())
    digest.update(f"{C_FLAGS} {opt_flags} {sys.platform}".encode())
    extra = _link_arguments(include_dirs, libraries, rpath)
    if extra:  # absent, the digest is the one it was before libraries could be linked
        digest.update(" ".join(extra).encode())
    return (root or build_dir()) / (folder or name) / f"lib{name}-{digest.hexdigest()[:16]}.so"


def compile_library(
    target: Path,
    sources,
    what: str,
    opt_flags: str = LIBRARY_OPT_FLAGS,
    include_dirs: Sequence[Path | str] = (),
    libraries: Sequence[Path | str] = (),
    rpath: Sequence[Path | str] = (),
) -> None:
    """Compile the .c files of `sources` (their headers' folders and `include_dirs` on the include
    path, `libraries` linked by path, `rpath` the run paths) into the shared library `target`,
    whole or not at all; BackendError "cannot build `what`" on failure."""
    sources = [Path(p) for p in sources]
    includes = sorted({f"-I{p.parent}" for p in sources if p.suffix == ".h"})
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".so")
    os.close(fd)
    cmd = [c_compiler(what), *opt_flags.split(), *C_FLAGS.split(), "-std=c99", "-fPIC", "-shared", *includes]
    cmd += [f"-I{d}" for d in include_dirs]
    cmd += [str(p) for p in sources if p.suffix == ".c"] + [str(p) for p in libraries]
    cmd += [f"-Wl,-rpath,{d}" for d in rpath] + ["-lm", "-o", tmp]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:
        os.unlink(tmp)
        raise BackendError(f"cannot build {what}: {exc}") from exc
    if proc.returncode != 0:
        os.unlink(tmp)
        first = (proc.stderr.strip().splitlines() or ["(no output)"])[0]
        raise BackendError(f"cannot build {what}: {cmd[0]} failed: {first}")
    os.replace(tmp, target)  # whole or not at all, whoever else builds it at the same time


def ensure_library(
    name: str,
    sources,
    what: str,
    opt_flags: str = LIBRARY_OPT_FLAGS,
    folder: str | None = None,
    root: Path | None = None,
    include_dirs: Sequence[Path | str] = (),
    libraries: Sequence[Path | str] = (),
    rpath: Sequence[Path | str] = (),
) -> Path:
    """The shared library of `sources` (`library_path`), compiled first when missing."""
    path = library_path(name, sources, opt_flags, folder, root, include_dirs, libraries, rpath)
    if not path.is_file():
        compile_library(path, sources, what, opt_flags, include_dirs, libraries, rpath)
    return path
