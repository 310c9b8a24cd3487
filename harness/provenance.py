"""Provenance: what a folder's `manifest.json` says of how its files were made.

Every `--report` folder and every campaign folder (a sweep's, a sensitivity's, a falsification's
`--out`) holds `manifest.json`: the SHA-256 of each file the command wrote there (`files`), of
each input it read (`inputs`: the case, campaign or spec file, its base case, the MJCF model when
a MuJoCo level ran, the FMUs it used, each with its role), the versions of the harness and of the
libraries that decide a result (`versions`), the command line (`command`) and when it was written
(`written_at`, UTC, ISO 8601).
The SHA-256 per resource follows SSP Traceability's Simulation Resource Meta Data (a checksum,
the generating tool, a timestamp).

This module is the shared part (hashing, versions, time, the file itself); each writer says
which files and inputs are its own.
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
from collections.abc import Iterable, Mapping
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

from harness._version import __version__
from harness.atomic import write_text
from harness.paths import data_path

#: The manifest's name in every folder the harness writes.
MANIFEST = "manifest.json"
#: The distributions whose versions a manifest records (besides the harness and Python).
PACKAGES = ("mujoco", "numpy", "SALib", "fmpy")


def digest(path: str | Path) -> str:
    """The SHA-256 of the file at `path`, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def versions() -> dict[str, str | None]:
    """The versions of the harness, Python and `PACKAGES` (None: not installed), read from the
    installed metadata: nothing is imported."""
    out: dict[str, str | None] = {"tfl-harness": __version__, "python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def now() -> str:
    """The time, UTC, ISO 8601 to the second: 2026-01-31T12:00:00Z."""
    return datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def mjcf_model() -> Path:
    """The MJCF Kobuki every MuJoCo level builds its model from."""
    return data_path("mjcf") / "kobuki.xml"


def inputs(entries: Iterable[tuple[str, str | Path | None]]) -> list[dict[str, str]]:
    """The manifest's `inputs` of (role, path) pairs: each file that exists, once (its first
    role), with its SHA-256; a path that is None or names no file (a case built in code) is left out."""
    out, seen = [], set()
    for role, path in entries:
        if path is None:
            continue
        p = Path(path)
        try:
            if not p.is_file():
                continue
            key = p.resolve()
        except OSError:
            continue
        if key in seen:
            continue
        seen.add(key)
        out.append({"role": role, "path": str(path), "sha256": digest(p)})
    return out


def command() -> list[str]:
    """The command line of this process, its program by name (`tfl-harness run ...`; from Python,
    the interpreter's arguments): what ran, with every option that set the result."""
    argv = list(sys.argv) or [""]
    return [Path(argv[0]).name, *argv[1:]]


def manifest(files: Mapping[str, str], inputs: Iterable[Mapping[str, str]] = ()) -> dict[str, Any]:
    """The manifest of a folder: `files` (relative path -> SHA-256), `inputs` (see `inputs`)."""
    return {
        "written_by": f"tfl-harness {__version__}",
        "written_at": now(),
        "command": command(),
        "versions": versions(),
        "inputs": list(inputs),
        "files": dict(sorted(files.items())),
    }


def manifest_text(data: Mapping[str, Any]) -> str:
    return json.dumps(data, indent=1, ensure_ascii=True) + "\n"


def read_manifest(folder: str | Path) -> dict[str, Any] | None:
    """The manifest in `folder` when it is one (a JSON object with `files`); else None."""
    try:
        data = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("files"), dict) else None


def write_manifest(
    folder: str | Path, names: Iterable[str], entries: Iterable[Mapping[str, str]] = (), keep: bool = False
) -> Path:
    """Write `folder/manifest.json` whole (atomically) for the files `names` (relative to `folder`;
    those that do not exist are left out) and the inputs `entries` (`inputs`). With `keep` (a folder
    several commands share, as falsification's), the older manifest's files that are still there,
    unchanged, and not written now, are kept, and its inputs of other paths too."""
    folder = Path(folder)
    files = {name: digest(folder / name) for name in names if name != MANIFEST and (folder / name).is_file()}
    entries = list(entries)
    old = read_manifest(folder) if keep else None
    if old is not None:
        for name, sha in old["files"].items():
            p = folder / str(name)
            if name not in files and name != MANIFEST and isinstance(sha, str) and p.is_file() and digest(p) == sha:
                files[name] = sha
        paths = {e["path"] for e in entries}
        previous = old.get("inputs") if isinstance(old.get("inputs"), list) else []
        entries += [e for e in previous if isinstance(e, dict) and e.get("path") not in paths]
    return write_text(folder / MANIFEST, manifest_text(manifest(files, entries)))
