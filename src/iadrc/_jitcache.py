"""Invalidate every cached compiled kernel of the package when any of its sources change.

numba's on-disk cache checks only the source file of the cached function, not
the files of the kernels it calls and compiles in: after ``position.py``
changes, the cached ``quad_step`` of ``cascade.py`` would still run the old
position loop (numba documents this limitation). For the package's own files
this module swaps numba's per-file source stamp for a hash of all of the
package's Python sources, so a change anywhere recompiles everything once, and
an upgraded installation never runs a stale kernel.

It must be imported before any ``@njit(cache=True)`` of the package is
decorated; :mod:`iadrc` imports it first. Functions outside the package keep
numba's own behaviour.

A compile of one of the package's kernels (a cache miss: the first run after an
install or an upgrade, or of a controller or world not flown before) is said
once per process on stderr (:class:`CompileNotice`), with the elapsed time on a
terminal, so a first command that is silent for a minute does not look hung.
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
import threading
import time
from functools import lru_cache
from pathlib import Path

from numba.core import caching
from numba.core import event as numba_event

__all__ = ["package_source_hash", "code_stamp", "install", "CompileNotice", "NOTICE"]

_PACKAGE_DIR = Path(__file__).resolve().parent


@lru_cache(maxsize=1)
def package_source_hash() -> str:
    """SHA-256 over the relative paths and contents of every ``.py`` file of the package."""
    h = hashlib.sha256()
    for path in sorted(_PACKAGE_DIR.rglob("*.py")):
        h.update(str(path.relative_to(_PACKAGE_DIR)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def code_stamp() -> str:
    """The running iadrc: its version and a hash of its sources (``"0.1.0+1a2b3c4d5e6f7a8b"``).

    The version alone names no code between releases. A campaign's rows depend
    on the code, so its resume, its replay and a cluster's workers compare this.
    """
    from . import __version__

    return f"{__version__}+{package_source_hash()[:16]}"


def _in_package(py_file: str) -> bool:
    try:
        Path(py_file).resolve().relative_to(_PACKAGE_DIR)
    except (ValueError, OSError):
        return False
    return True


def _locator_class(base: type) -> type:
    class PackageLocator(base):
        _iadrc = True  # marks the package's own locators (install is idempotent)

        def get_source_stamp(self):  # noqa: D401 - numba's API
            return package_source_hash()

        @classmethod
        def from_function(cls, py_func, py_file):
            if not _in_package(py_file):
                return None
            return super().from_function(py_func, py_file)

    PackageLocator.__name__ = f"Package{base.__name__.lstrip('_')}"
    return PackageLocator


_private_dirs: dict[str, Path] = {}


def fallback_cache_dir() -> Path:
    """The cache folder used when neither NUMBA_CACHE_DIR nor the user cache folder is writable.

    ``iadrc-numba-cache-<uid>`` in the temporary folder, made private (0700) by
    this user. A folder of that name that is a link, belongs to someone else or
    can be written by others is never used (numba's cache index is a pickle that
    another user could plant): then a fresh private folder of this process is.
    """
    uid = os.getuid() if hasattr(os, "getuid") else -1
    shared = Path(tempfile.gettempdir()) / f"iadrc-numba-cache-{uid}"
    try:
        shared.mkdir(mode=0o700, exist_ok=True)
        st = shared.lstat()
        safe = (not shared.is_symlink() and shared.is_dir()
                and (uid < 0 or st.st_uid == uid) and not st.st_mode & 0o022)
    except OSError:
        safe = False
    if safe:
        return shared
    key = str(shared)
    if key not in _private_dirs:
        _private_dirs[key] = Path(tempfile.mkdtemp(prefix="iadrc-numba-cache-"))
    return _private_dirs[key]


_warned: list[bool] = []


def _fallback_class(base: type) -> type:
    """A locator in a temporary folder, tried last (one-line warning when used).

    A machine with no writable user cache folder then still runs,
    compiling into the temporary folder.
    """

    class TempDirLocator(base):
        _iadrc = True

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            self._cache_path = str(fallback_cache_dir() / self.get_suitable_cache_subpath(py_file))

        def get_source_stamp(self):  # noqa: D401 - numba's API
            return package_source_hash()

        @classmethod
        def from_function(cls, py_func, py_file):
            if not _in_package(py_file):
                return None
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:
                return None
            if not _warned:
                _warned.append(True)
                print(f"iadrc: warning: no writable numba cache in NUMBA_CACHE_DIR or the "
                      f"user cache folder; caching compiled kernels in {fallback_cache_dir()}",
                      file=sys.stderr)
            return self

    return TempDirLocator


def install() -> None:
    """Put the package-wide locators first in numba's list (idempotent)."""
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    # NUMBA_CACHE_DIR when set, else the platform's user cache folder (numba's
    # user-wide locator: ~/.cache/numba on Linux); never beside the installed sources,
    # which may be read-only, shared by several users, or a site-packages folder
    names = ("UserProvidedCacheLocator", "UserWideCacheLocator")
    found = [getattr(caching, n, None) or getattr(caching, "_" + n, None) for n in names]
    bases = [b for b in found if b is not None]
    if impl is None or len(bases) < len(names):  # pragma: no cover - other numba
        return
    current = impl._locator_classes
    if any(getattr(c, "_iadrc", False) for c in current):
        return
    impl._locator_classes = ([_locator_class(base) for base in bases]
                             + [_fallback_class(bases[0])] + list(current))


#: The line a compile of the package's kernels prints once per process (stderr).
NOTICE = ("iadrc: compiling the simulator's kernels for this machine, once (a minute or two; "
          "they are cached and later runs start at once)")


class CompileNotice(numba_event.Listener):
    """Says once per process, on stderr, that the package's kernels are being compiled.

    A listener of numba's ``numba:compile`` event, which fires on a real
    compile only (a kernel loaded from the cache fires none). The first compile
    of a kernel of this package prints :data:`NOTICE`; on a terminal a line
    below it counts the seconds while compiles go on and ends with the total.

    Parameters
    ----------
    stream : file, optional
        Where to write (default ``sys.stderr`` at the time of the compile).
    """

    def __init__(self, stream=None) -> None:
        self.stream = stream
        self.shown = False
        self.depth = 0
        self.compiles = 0          # the package's kernels compiled (outermost compiles)
        self._t0 = 0.0
        self._ticker: threading.Thread | None = None

    def _out(self):
        return self.stream if self.stream is not None else sys.stderr

    def on_start(self, event) -> None:  # noqa: D401 - numba's API
        disp = (event.data or {}).get("dispatcher")
        module = getattr(getattr(disp, "py_func", None), "__module__", "") or ""
        if self.depth == 0 and not module.startswith("iadrc"):
            return                 # another package's kernel: not ours to announce
        if self.depth == 0:
            self.compiles += 1
        self.depth += 1
        if self.shown:
            return
        self.shown = True
        self._t0 = time.monotonic()
        out = self._out()
        try:
            print(NOTICE, file=out, flush=True)
            tty = out.isatty()
        except (OSError, ValueError, AttributeError):
            return
        if tty:
            self._ticker = threading.Thread(target=self._tick, name="iadrc-compile-notice",
                                            daemon=True)
            self._ticker.start()

    def on_end(self, event) -> None:  # noqa: D401 - numba's API
        if self.depth > 0:
            self.depth -= 1

    def _tick(self) -> None:
        """On a terminal: the seconds spent compiling, until a second passes with none."""
        out, idle = self._out(), 0
        while idle < 2:
            time.sleep(0.5)
            idle = idle + 1 if self.depth == 0 else 0
            try:
                out.write(f"\r  compiling ... {time.monotonic() - self._t0:.0f} s")
                out.flush()
            except (OSError, ValueError):
                return
        try:
            out.write(f"\r  compiled in {time.monotonic() - self._t0:.0f} s\n")
            out.flush()
        except (OSError, ValueError):
            return


_notice = CompileNotice()

if os.environ.get("IADRC_NUMBA_FILE_STAMPS") != "1":
    install()
numba_event.register("numba:compile", _notice)
