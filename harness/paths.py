"""Where the harness's data lives: the MJCF Kobuki, the FMU C sources, the shipped cases and campaigns.

In a wheel they are packaged under `harness/_data/` (the build maps the repo's top-level
`mjcf/`, `fmu/`, `test_cases/`, `campaigns/` and `falsification/` there); in a source checkout or an editable install they
are read from the repo's top level. One function decides, so nothing else knows the layout.
"""

from __future__ import annotations

import os
from pathlib import Path

from harness._version import __version__

_PACKAGE = Path(__file__).resolve().parent
_PACKAGED = _PACKAGE / "_data"
_REPO = _PACKAGE.parent


def data_path(name: str) -> Path:
    """The folder `name` (`mjcf`, `fmu`, `test_cases`, `campaigns` or `falsification`): packaged copy first, else the repo's."""
    packaged = _PACKAGED / name
    return packaged if packaged.exists() else _REPO / name


def is_packaged() -> bool:
    """True when running from an installed wheel (the data was packaged beside the code)."""
    return _PACKAGED.exists()


def build_dir() -> Path:
    """Where built artefacts (the FMUs) go by default: `<repo>/build` in a checkout, the
    user's cache (`$XDG_CACHE_HOME/tfl-harness`, else `~/.cache/tfl-harness`) for a wheel,
    whose own folder may not be writable."""
    if not is_packaged():
        return _REPO / "build"
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache) / "tfl-harness" / __version__
