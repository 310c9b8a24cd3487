"""Atomic outputs: every file the harness writes appears whole or not at all.

`with atomic_path(target) as tmp:` yields a temporary name in the target's own folder (same
file system, same suffix, so that writers choosing a format by suffix still do); when the
block ends normally the temporary file is renamed onto `target` (os.replace: atomic on POSIX),
on any exception, KeyboardInterrupt included, it is removed. `terminate_as_exception()` turns
SIGTERM into an exception, so that a killed command cleans up as an interrupted one does.
A target that exists and is not a regular file (/dev/null, a FIFO, /dev/full) is written in
place: renaming over a device is not what anyone asked for.

Errors name the path the user gave, never the temporary one: a `HarnessError`.
"""

from __future__ import annotations

import errno
import os
import secrets
import shutil
import signal
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from harness.errors import HarnessError


class Terminated(SystemExit):
    """SIGTERM, raised as an exception so that every `finally` and `atomic_path` cleans up."""


def terminate_as_exception() -> None:
    """Install a SIGTERM handler raising `Terminated` (exit status 143) in the main thread."""

    def handler(signum, frame):
        raise Terminated(128 + signal.SIGTERM)

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave the default
        pass


def _special(target: Path) -> bool:
    try:
        return not stat.S_ISREG(os.stat(target).st_mode) and not stat.S_ISDIR(os.stat(target).st_mode)
    except OSError:
        return False


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        return 255


def temporary_name(target: Path) -> Path:
    """A hidden name beside `target` with the same suffix: `.NAME.tmp-XXXXXXXX.SUFFIX`, the
    NAME cut (in bytes, as the file system counts) so that it fits wherever the target's name
    fits; the random part keeps it unique."""
    token = secrets.token_hex(4)
    limit = _name_max(target.parent if str(target.parent) else Path("."))
    suffix = target.suffix
    stem = target.stem
    fixed = len(os.fsencode(f"..tmp-{token}{suffix}"))
    if fixed > limit:  # a suffix as long as the name allows: keep its end
        suffix, stem = os.fsdecode(os.fsencode(suffix)[-(limit - len(f"..tmp-{token}")) :]), ""
        fixed = len(os.fsencode(f"..tmp-{token}{suffix}"))
    raw = os.fsencode(stem)
    if fixed + len(raw) > limit:
        stem = raw[: max(0, limit - fixed)].decode("utf-8", "ignore") if isinstance(stem, str) else ""
    return target.with_name(f".{stem}.tmp-{token}{suffix}")


@contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """A temporary path to write `target` through (see the module's docstring)."""
    target = Path(target)
    if _special(target):
        try:
            yield target
        except OSError as exc:
            raise HarnessError(f"{target}: cannot write: {exc.strerror or exc}") from None
        return
    tmp = temporary_name(target)
    try:
        yield tmp
        os.replace(tmp, target)
    except OSError as exc:
        raise HarnessError(f"{target}: cannot write: {exc.strerror or exc}") from None
    finally:
        _remove(tmp)


def _remove(path: Path) -> None:
    try:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink()
    except FileNotFoundError:
        pass
    except OSError:
        pass


def write_text(target: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write `text` to `target` atomically."""
    with atomic_path(target) as tmp:
        with open(tmp, "w", encoding=encoding, newline="") as f:
            f.write(text)
            f.flush()
    return Path(target)


def write_bytes(target: str | Path, data: bytes) -> Path:
    """Write `data` to `target` atomically."""
    with atomic_path(target) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)
    return Path(target)


def append_whole(fd: int, data: bytes) -> None:
    """Append `data` to the file open (unbuffered, for appending) as `fd`, whole or not at all:
    when a write fails (a full disk, a quota, an I/O error) the file is cut back to where `data`
    began and the OSError raised, so a journal never ends in half a line."""
    start = os.lseek(fd, 0, os.SEEK_END)
    try:
        view = memoryview(data)
        while view:
            written = os.write(fd, view)  # unbuffered: what os.write took is in the file
            if written <= 0:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            view = view[written:]
    except OSError:
        try:
            os.ftruncate(fd, start)
        except OSError:
            pass  # a cut line is dropped when the journal is read all the same
        raise
