"""Files the suite writes: atomic replacement, and checks that an output can be written at all.

Every result file, checkpoint and record is written to a temporary name in its folder, flushed
to disk and renamed over the target (:func:`atomic_path`), so a killed process leaves the old
file or the new one, never a torn one. :func:`writable_file` and :func:`writable_dir` run before
any work starts, so an output that cannot be written fails at once with one line naming it.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from .spec import SpecError


@contextlib.contextmanager
def atomic_path(path):
    """A temporary path next to ``path``: write it in the block; on success it is synced and
    renamed onto ``path``, on an exception removed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _probe(directory: Path, option: str, target: Path) -> None:
    try:
        tempfile.TemporaryFile(dir=directory).close()
    except OSError as exc:
        raise SpecError(option, f"cannot write {target}: {exc.strerror or exc} in {directory}") from None


def writable_file(path, option: str) -> Path:
    """``path`` as a Path, after checking that a file can be written there (SpecError naming
    ``option`` and the path otherwise). Creates nothing."""
    path = Path(path)
    if path.is_dir():
        raise SpecError(option, f"cannot write {path}: it is a directory")
    parent = path.parent
    if not parent.is_dir():
        what = "is not a directory" if parent.exists() else "does not exist"
        raise SpecError(option, f"cannot write {path}: the directory {parent} {what}")
    _probe(parent, option, path)
    if path.exists() and not os.access(path, os.W_OK):
        raise SpecError(option, f"cannot write {path}: permission denied")
    return path


def writable_dir(path, option: str) -> Path:
    """``path`` as a Path, created if missing, after checking files can be written in it
    (SpecError naming ``option`` and the path otherwise)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise SpecError(option, f"cannot write into {path}: it is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SpecError(option, f"cannot create the directory {path}: {exc.strerror or exc}") from None
    _probe(path, option, path)
    return path
