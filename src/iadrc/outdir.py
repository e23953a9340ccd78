"""Output folders and file names: checked before any computing, nothing written outside.

Every command that writes files names them through :func:`safe_name` (names
that come from data, such as a case name in a scenario file, can hold no path
separator and no leading dot) and writes them inside an :class:`OutputFolder`:

* :meth:`OutputFolder.check` (called before the work starts) refuses ``''``,
  an existing regular file, a path under a regular file, a folder that cannot
  be written, and a folder holding files that is not a previous output folder
  of the project (no manifest), each as a :class:`~iadrc.errors.ConfigError`
  naming the option;
* :meth:`OutputFolder.path` gives the path of one output file inside it and
  records it;
* :meth:`OutputFolder.commit` writes the manifest (``.iadrc-manifest.json``:
  the files of this run) and removes the files an earlier run listed that this
  one did not write, so a re-run leaves no stale figures or data behind.

Temporary files (``.NAME.XXXX.part``, see :func:`iadrc.io.atomic_path`) of a
run that was killed are removed by the next :meth:`OutputFolder.check`.

One run at a time: :meth:`OutputFolder.check` holds the folder until the run
ends (:meth:`OutputFolder.release`, the end of a ``with`` block or of
:func:`release_at_end`, which the CLI wraps around every command), and a
second run into a held folder is refused at once, naming the process that
holds it. :func:`hold_output_file` does the same for a single output file.
The hold is an OS lock (``fcntl.flock``) on a lock file in the folder
(:data:`LOCK`) that stays open while the run lasts: the kernel drops it when
its process ends, however it ends, so a folder of a killed run is taken over
by the next run, and no process id is ever compared (a dead run's pid reused
by another program cannot keep a folder held). The pid, command line and
start time written into the lock file serve only the message. The lock file
is removed when the folder is released (after a kill -9 it stays until the
next run takes it over); it is never listed in the manifest and never makes
a folder "one with files". A folder or its parents created only to hold the
lock are removed again when nothing was written into them, so a refused
command leaves nothing behind. One process shares its hold between the
:class:`OutputFolder` objects of one folder (a program running two commands
into one folder one after the other is not refused by itself).
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import socket
import sys
import threading
import time
import warnings
import weakref
from collections.abc import Iterator, Sequence
from pathlib import Path

from .errors import config_error
from .io import at_hard_exit, atomic_write

if sys.platform != "win32":
    import fcntl

__all__ = ["LOCK", "MANIFEST", "Hold", "OutputFolder", "check_output_file", "hold_output_file",
           "release_at_end", "safe_name"]

#: Name of the manifest file an output folder holds.
MANIFEST = ".iadrc-manifest.json"
#: Name of the lock file of an output folder a run holds (``.NAME.iadrc-lock`` beside a
#: single output file NAME).
LOCK = ".iadrc-lock"
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")
_MAX_NAME = 120


def safe_name(text: str) -> str:
    """A file-name stem made from data: safe characters only, no separator, no leading dot.

    Parameters
    ----------
    text : str
        Any text (a case, scenario or preset name from a file).

    Returns
    -------
    str
        ``[A-Za-z0-9._+-]`` only (runs of other characters become ``_``), no
        leading dot or dash, at most 120 characters, never empty (``"_"``),
        never ``.`` or ``..``.
    """
    s = _UNSAFE.sub("_", str(text)).lstrip(".-")[:_MAX_NAME]
    return s if s.strip(".") else "_"


def _writable_dir(path: Path, option: str, shown: str | None = None) -> None:
    """Refuse ``path`` unless it, or the ancestor it would be created in, is a writable folder."""
    value = str(path) if shown is None else shown
    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    if p.exists() and not p.is_dir():
        raise config_error(option, value, f"a path in a folder, but {str(p)!r} is a file")
    if p.exists() and not os.access(p, os.W_OK | os.X_OK):
        raise config_error(option, value, f"a path you can write to ({str(p)!r} is not "
                                          "writable)")


def check_output_file(path: str | Path, option: str) -> Path:
    """Check a single output file path before any computing.

    Parameters
    ----------
    path : str or Path
        The file to write.
    option : str
        The option that named it (``"--out"``, ``"--checkpoint"``), for messages.

    Returns
    -------
    Path

    Raises
    ------
    ConfigError
        For ``''``, a path that is an existing folder, a path under a regular
        file, or a folder that cannot be written.
    """
    s = str(path)
    if not s.strip():
        raise config_error(option, s, "a file path (not empty)")
    p = Path(s)
    if p.is_dir():
        raise config_error(option, s, "a file path, but it is an existing folder")
    if p.exists() and not os.access(p, os.W_OK):
        raise config_error(option, s, "a file you can write (it is read-only)")
    _writable_dir(p.parent if str(p.parent) else Path("."), option, s)
    return p


# ---------------------------------------------------------------------------
# holding a folder or a file for the length of a run
# ---------------------------------------------------------------------------
class _Lock:
    """The OS lock of this process on one lock file, shared by the :class:`Hold` objects on it."""

    def __init__(self, path: Path, fd: int | None, created: list[Path]) -> None:
        self.path = path
        self.fd = fd                  # None: a file system without locks (warned)
        self.created = created        # folders made only to hold the lock, outermost first
        self.shares = 1
        self.closed = False

    def intact(self) -> bool:
        """Whether the lock file on disk is still the one this lock holds."""
        return self.fd is None or _same_file(self.fd, self.path)

    def close(self) -> None:
        self.closed = True
        # removed while still locked: a run that opened it meanwhile finds it gone (see
        # _lock_file) instead of holding a file nobody else sees
        if self.fd is not None:
            if _same_file(self.fd, self.path):
                with contextlib.suppress(OSError):
                    self.path.unlink()
            with contextlib.suppress(OSError):
                os.close(self.fd)
            self.fd = None
        _remove_empty(self.created)
        self.created = []


#: The locks this process holds, by (device, inode of the folder, lock file name).
_LOCKS: dict[tuple[int, int, str], _Lock] = {}
_GUARD = threading.RLock()
_SCOPES = threading.local()


class Hold:
    """A run's hold on an output folder or file, released once.

    Released by :meth:`release`, at the end of a ``with`` block, at the end of
    the :func:`release_at_end` block it was taken in, or when it is garbage;
    the OS lock itself ends with the process whatever happens.

    Attributes
    ----------
    path : Path
        The folder or file held.
    lock_file : Path
        Its lock file.
    """

    def __init__(self, path: Path, lock: _Lock) -> None:
        self.path = path
        self.lock_file = lock.path
        self._finalizer = weakref.finalize(self, _drop, lock)

    @property
    def held(self) -> bool:
        """Whether the hold has not been released yet."""
        return self._finalizer.alive

    def release(self) -> None:
        """Let the folder (file) go: a no-op after the first call."""
        self._finalizer()

    def __enter__(self) -> Hold:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _drop(lock: _Lock) -> None:
    with _GUARD:
        lock.shares -= 1
        if lock.shares > 0:
            return
        for key, held in list(_LOCKS.items()):
            if held is lock:
                del _LOCKS[key]
        lock.close()


def _release_all() -> None:
    """Release every lock of this process (a hard exit, which unwinds no ``with`` block)."""
    with _GUARD:
        for lock in list(_LOCKS.values()):
            lock.close()
        _LOCKS.clear()


at_hard_exit(_release_all)


@contextlib.contextmanager
def release_at_end() -> Iterator[None]:
    """Release, when the block ends (however it ends), every hold taken inside it.

    The CLI runs each command inside one, so the folders and files a command
    holds are let go before it reports, and a folder created only to hold a
    command that was then refused is removed again.
    """
    scopes = _SCOPES.__dict__.setdefault("stack", [])
    scope: list[Hold] = []
    scopes.append(scope)
    try:
        yield
    finally:
        scopes[:] = [s for s in scopes if s is not scope]
        for hold in reversed(scope):
            hold.release()


def _hold(folder: Path, name: str, target: Path, option: str, what: str) -> Hold:
    """Take the lock file ``folder / name`` for ``target`` (a folder or a file)."""
    created: list[Path] = []
    try:
        with _GUARD:
            created += _make_folders(folder, option, str(target))
            st = os.stat(folder)
            key = (st.st_dev, st.st_ino, name)
            lock = _LOCKS.get(key)
            if lock is not None:
                lock.shares += 1         # first: a finalizer running meanwhile cannot close it
                if lock.closed or not lock.intact():
                    lock.shares -= 1     # its file was removed under it: lock afresh
                    lock = None
            if lock is None:
                lock = _lock_file(folder, name, option, str(target), what, created)
                _LOCKS[key] = lock
            hold = Hold(target, lock)
    except BaseException:
        _remove_empty(created)
        raise
    scopes = getattr(_SCOPES, "stack", None)
    if scopes:
        scopes[-1].append(hold)
    return hold


def _lock_file(folder: Path, name: str, option: str, shown: str, what: str,
               created: list[Path]) -> _Lock:
    path = folder / name
    for _ in range(100):
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except FileNotFoundError:
            # a run that held the folder removed it on leaving: make it again
            created += _make_folders(folder, option, shown)
            continue
        except OSError as exc:
            raise config_error(option, shown, f"a {what} iadrc can hold while it writes "
                               f"(cannot open {str(path)!r}: {exc.strerror or exc})") from None
        if sys.platform == "win32":  # pragma: no cover - no fcntl
            return _unlocked(path, fd, created, "this system has no fcntl.flock")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(fd)
            os.close(fd)
            raise config_error(option, shown, f"a {what} no other iadrc run is using "
                               f"({holder})") from None
        except OSError as exc:
            if exc.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                os.close(fd)
                raise
            return _unlocked(path, fd, created, exc.strerror or str(exc))
        if _same_file(fd, path):
            _write_holder(fd)
            return _Lock(path, fd, created)
        os.close(fd)   # locked the file a leaving run had just removed: take the new one
    raise config_error(option, shown, f"a {what} iadrc can hold (its lock file {str(path)!r} "
                       "keeps being replaced)")


def _unlocked(path: Path, fd: int, created: list[Path], why: str) -> _Lock:
    """A file system without locks: go on, saying that a second run would not be noticed."""
    os.close(fd)
    with contextlib.suppress(OSError):
        path.unlink()
    warnings.warn(f"cannot lock {str(path.parent)!r} ({why}): a second iadrc run into it "
                  "would not be refused", RuntimeWarning, stacklevel=4)
    return _Lock(path, None, created)


def _same_file(fd: int, path: Path) -> bool:
    try:
        a, b = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _command_line() -> str:
    argv = list(sys.argv) or ["python"]
    head = argv[0]
    argv[0] = f"python {head}" if head in ("-c", "-m", "") else (Path(head).name or head)
    text = " ".join(argv).replace("\n", " ").replace("\r", " ")
    return text if len(text) <= 160 else text[:157] + "..."


def _write_holder(fd: int) -> None:
    doc = {"pid": os.getpid(), "command": _command_line(), "since": time.time(),
           "host": socket.gethostname()}
    with contextlib.suppress(OSError):
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(doc).encode("utf-8"), 0)


def _holder(fd: int) -> str:
    """Who holds a lock file, for the message: pid, command line, since when (and host)."""
    try:
        doc = json.loads(os.pread(fd, 4096, 0).decode("utf-8"))
        pid, command, since = int(doc["pid"]), str(doc["command"]), float(doc["since"])
        host = str(doc.get("host", ""))
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return "held by another process, which has not written its name yet"
    t = time.localtime(since)
    when = time.strftime("%H:%M:%S" if t[:3] == time.localtime()[:3] else "%Y-%m-%d %H:%M:%S",
                         t)
    on = f" on {host}" if host and host != socket.gethostname() else ""
    return f"pid {pid}{on}, {command!r}, holds it since {when}"


def _make_folders(folder: Path, option: str, shown: str) -> list[Path]:
    """Create ``folder`` and its missing parents; the ones created, outermost first."""
    missing = []
    p = folder
    while not p.exists() and p.parent != p:
        missing.append(p)
        p = p.parent
    created: list[Path] = []
    for d in reversed(missing):
        try:
            d.mkdir()
        except FileExistsError:
            continue               # made by another run meanwhile: not ours to remove
        except OSError as exc:
            _remove_empty(created)
            raise config_error(option, shown, f"a folder that can be created ({str(d)!r}: "
                               f"{exc.strerror or exc})") from None
        created.append(d)
    return created


def _remove_empty(created: list[Path]) -> None:
    """Remove the folders made to hold a lock, innermost first, while they are empty."""
    for d in reversed(created):
        try:
            d.rmdir()
        except OSError:
            break


def hold_output_file(path: str | Path, option: str) -> Hold:
    """Check a single output file (:func:`check_output_file`) and hold it for this run.

    A second run writing the same file is refused while this one holds it. The
    lock file is ``.NAME.iadrc-lock`` beside the file.

    Parameters
    ----------
    path : str or Path
        The file to write.
    option : str
        The option that named it (``"--out"``, ``"--checkpoint"``), for messages.

    Returns
    -------
    Hold
        Its ``path`` is the checked file. Keep it while writing, or take it
        inside :func:`release_at_end`: a hold that is garbage is released.

    Raises
    ------
    ConfigError
        As :func:`check_output_file`, and when another run holds the file.
    """
    p = check_output_file(path, option)
    folder = p.parent if str(p.parent) else Path(".")
    return _hold(folder, f".{p.name}{LOCK}", p, option, "file")


def _is_lock(name: str) -> bool:
    return name.startswith(".") and name.endswith(LOCK)


class OutputFolder:
    """The folder a command writes into, checked and held before the work, committed after it.

    Parameters
    ----------
    path : str or Path
        The folder (created if missing).
    option : str
        The option that named it, for messages (default ``"--out"``).

    Notes
    -----
    :meth:`check` holds the folder (see the module's notes) until
    :meth:`release`, the end of a ``with`` block, or the object being garbage::

        with OutputFolder("results").check() as out:
            ...
            out.commit()
    """

    def __init__(self, path: str | Path, option: str = "--out") -> None:
        s = str(path)
        if not s.strip():
            raise config_error(option, s, "a folder path (not empty)")
        self.root = Path(s)
        self.option = option
        self._written: list[str] = []
        self._previous: list[str] = []
        self._hold: Hold | None = None

    def check(self, expect: Sequence[str] = ()) -> OutputFolder:
        """Validate and hold the folder, clean temporaries of killed runs, read the manifest.

        Parameters
        ----------
        expect : sequence of str
            Files the command will write (relative paths): one that exists as a
            folder is refused now, before any computing.

        Returns
        -------
        OutputFolder
            ``self``, for chaining.

        Raises
        ------
        ConfigError
            If the path is a regular file or under one, not writable, a
            non-empty folder without the project's manifest, or a folder
            another run holds (naming its pid, command line and start time).
        """
        root, option = self.root, self.option
        if root.exists() and not root.is_dir():
            raise config_error(option, str(root), "a folder path, but it is an existing file")
        _writable_dir(root, option)
        for rel in expect:
            if (root / rel).is_dir():
                raise config_error(option, str(root), f"a folder where {rel} can be written, but "
                                   f"{str(root / rel)!r} is a folder")
        if root.exists():
            # sub-folders are left alone (other commands' output folders may live there)
            files = [e for e in root.iterdir() if e.is_file() and not _is_temporary(e.name)
                     and not _is_lock(e.name)]
            if files and not (root / MANIFEST).is_file():
                raise config_error(option, str(root), "an empty folder or a previous output "
                                   f"folder of iadrc (this one has files and no {MANIFEST}); "
                                   f"choose another {option} or empty it")
        if self._hold is None or not self._hold.held:
            self._hold = _hold(root, LOCK, root, option, "folder")
        try:
            self._previous = self._read_manifest()
        except BaseException:
            self.release()
            raise
        # held: a temporary here is a killed run's, never a live one's
        for tmp in _temporaries(root):
            with contextlib.suppress(OSError):
                tmp.unlink()
        return self

    def _read_manifest(self) -> list[str]:
        manifest = self.root / MANIFEST
        if not manifest.is_file():
            return []
        try:
            doc = json.loads(manifest.read_text(encoding="utf-8"))
            return [str(f) for f in doc.get("files", [])]
        except (OSError, ValueError, AttributeError) as exc:
            raise config_error(self.option, str(self.root), f"a folder with a readable "
                               f"{MANIFEST} ({exc})") from None

    @property
    def held(self) -> bool:
        """Whether this run holds the folder (between :meth:`check` and :meth:`release`)."""
        return self._hold is not None and self._hold.held

    def release(self) -> None:
        """Let the folder go (a folder created for a run that wrote nothing is removed)."""
        if self._hold is not None:
            self._hold.release()

    def __enter__(self) -> OutputFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def path(self, *parts: str) -> Path:
        """The path of one output file in the folder; records it for the manifest.

        Parameters
        ----------
        *parts : str
            Sub-folders and file name, each a plain name (use :func:`safe_name`
            for names that come from data).

        Returns
        -------
        Path

        Raises
        ------
        ValueError
            If a part is not a plain name (a separator, ``..`` or empty), or
            the name is the manifest's or a lock file's.
        """
        for part in parts:
            if not part or part in (".", "..") or "/" in part or "\\" in part or "\0" in part:
                raise ValueError(f"output file name part {part!r} is not a plain name")
        if len(parts) == 1 and (parts[0] == MANIFEST or _is_lock(parts[0])):
            raise ValueError(f"output file name {parts[0]!r} is reserved")
        rel = "/".join(parts)
        if rel not in self._written:
            self._written.append(rel)
            # the manifest lists every file before it is written, so an interrupted run
            # leaves a folder the next run recognises as its own
            self._save(sorted(set(self._previous) | set(self._written)), {})
        return self.root.joinpath(*parts)

    @property
    def written(self) -> list[str]:
        """Files recorded by :meth:`path`, relative to the folder."""
        return list(self._written)

    def commit(self, provenance: dict | None = None) -> Path:
        """Write the manifest and remove files of the previous run that this one did not write.

        Only files the folder's previous manifest lists are removed, and only
        inside the folder: never a path outside it (absolute, ``..``, through
        a symbolic link), the manifest or a lock file, nor a file inside a
        sub-folder that is an output folder of its own (one with a manifest
        or a lock file, e.g. ``replay-N/`` of a campaign).

        Parameters
        ----------
        provenance : dict, optional
            JSON-safe facts recorded beside the file list (command, version).

        Returns
        -------
        Path
            The manifest.
        """
        keep = set(self._written)
        for rel in self._previous:
            if rel not in keep and self._removable(rel):
                with contextlib.suppress(OSError):
                    (self.root / rel).unlink()
        path = self._save(sorted(keep), provenance or {})
        self._previous = sorted(keep)
        return path

    def _removable(self, rel: str) -> bool:
        """Whether a file of the previous manifest is this folder's own to remove."""
        parts = Path(rel).parts
        if not parts or Path(rel).is_absolute() or ".." in parts:
            return False
        if len(parts) == 1 and (parts[0] == MANIFEST or _is_lock(parts[0])):
            return False
        root = self.root.resolve()
        sub = self.root
        for part in parts[:-1]:
            sub = sub / part
            if _is_output_folder(sub):
                return False
        try:
            return (self.root / rel).parent.resolve().is_relative_to(root)
        except OSError:
            return False

    def _save(self, files: list[str], provenance: dict) -> Path:
        path = self.root / MANIFEST
        with atomic_write(path, encoding="utf-8") as fh:
            json.dump({"files": files, **provenance}, fh, indent=1)
        return path


def _is_output_folder(path: Path) -> bool:
    """Whether ``path`` is an output folder (a manifest, or a run holding it)."""
    return (path / MANIFEST).is_file() or (path / LOCK).exists()


def _temporaries(root: Path) -> Iterator[Path]:
    """Temporary files under ``root``, but not inside sub-folders that are output folders."""
    for here, dirs, files in os.walk(root):
        dirs[:] = [d for d in dirs if not _is_output_folder(Path(here) / d)]
        for f in files:
            if _is_temporary(f):
                yield Path(here) / f


def _is_temporary(name: str) -> bool:
    return name.startswith(".") and name.endswith(".part")
