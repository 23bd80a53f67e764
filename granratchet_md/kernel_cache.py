"""Where numba keeps the compiled kernels: a per-user cache directory, never the package.

Every ``@njit(cache=True)`` kernel of ``granratchet_md``, ``dsmc`` and ``theory`` is cached in

    <root>/numba/<key>/        root = $GRANRATCHET_CACHE_DIR, else $XDG_CACHE_HOME/granratchet,
                               else ~/.cache/granratchet (a temporary folder if none is writable)

with ``key`` a hash of the package version, the Python and numba versions, the machine and
the contents of every source file of the three packages. Numba on its own writes its cache
into each package's ``__pycache__`` and checks only the kernel's own file: an installed package
then holds files pip does not know (a reinstall leaves the folders behind, where they shadow
the next install as namespace packages), and an edit of a module that a cached kernel calls
keeps the old machine code. Keyed on every source, a changed install or a changed file gets a
fresh folder and nothing stale is ever loaded. Folders of other keys unused for
``STALE_DAYS`` days are removed.

:func:`configure` runs when ``granratchet_md`` is imported, before any kernel is defined. A
user's own ``NUMBA_CACHE_DIR`` is respected as it is.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

#: the packages whose kernels are cached (top-level folders next to granratchet_md)
PACKAGES = ("granratchet_md", "dsmc", "theory")
#: key folders not used for this long are removed
STALE_DAYS = 30


def cache_root() -> Path:
    """The per-user cache root (see the module docstring)."""
    if os.environ.get("GRANRATCHET_CACHE_DIR"):
        return Path(os.environ["GRANRATCHET_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "granratchet"


def source_key(version: str) -> str:
    """Hash of the version, the interpreter, numba, the machine and every package source file."""
    import importlib.metadata

    try:
        numba_version = importlib.metadata.version("numba")
    except importlib.metadata.PackageNotFoundError:
        numba_version = "?"
    digest = hashlib.sha256()
    for part in (version, sys.version, numba_version, platform.machine()):
        digest.update(part.encode())
    top = Path(__file__).resolve().parent.parent
    for package in PACKAGES:
        for path in sorted((top / package).rglob("*.py")):
            digest.update(str(path.relative_to(top)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
        return True
    except OSError:
        return False


def _remove_stale(folder: Path, keep: Path) -> None:
    cutoff = time.time() - STALE_DAYS * 86400.0
    try:
        entries = list(folder.iterdir())
    except OSError:
        return
    for entry in entries:
        try:
            if entry != keep and entry.is_dir() and entry.stat().st_mtime < cutoff:
                shutil.rmtree(entry, ignore_errors=True)
        except OSError:
            continue


def configure(version: str) -> Path | None:
    """Point numba's cache at ``<root>/numba/<key>`` (created); returns it (None: the user's own
    ``NUMBA_CACHE_DIR`` is kept)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    key = source_key(version)
    user = getattr(os, "getuid", lambda: "user")()
    for root in (cache_root(), Path(tempfile.gettempdir()) / f"granratchet-{user}"):
        directory = root / "numba" / key
        if _writable(directory):
            break
    else:
        return None   # nothing writable: numba's own default applies
    os.utime(directory)
    _remove_stale(directory.parent, directory)
    os.environ["NUMBA_CACHE_DIR"] = str(directory)   # inherited by worker processes
    if "numba" in sys.modules:                      # numba already read its configuration
        sys.modules["numba"].config.CACHE_DIR = str(directory)
    return directory
