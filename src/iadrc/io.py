"""Crash-safe file writing: write to a temporary name in the same folder, then rename.

An interrupted command therefore leaves either the previous file or the new
one, never a half-written file.
"""

from __future__ import annotations

import contextlib
import functools
import os
import tempfile
import tomllib
from collections.abc import Callable, Iterator
from importlib import resources
from pathlib import Path
from typing import IO, Any

from .errors import config_error

__all__ = ["atomic_write", "atomic_path", "at_hard_exit", "remove_live_temporaries",
           "packaged_files", "resolve_named_file", "read_toml", "file_stamp", "load_named_file",
           "MAX_TOML_DEPTH"]

#: Deepest nesting of arrays and tables a TOML input may have (the project's own files
#: nest 4 deep). Python's parser gives up a few hundred levels down, and deeper
#: documents (dotted keys nest without limit) cannot be printed or copied.
MAX_TOML_DEPTH = 64

#: Temporary files of :func:`atomic_path` blocks still open (for a hard exit to remove).
_LIVE: set[Path] = set()
#: What else a hard exit undoes after the temporaries (see :func:`at_hard_exit`).
_AT_HARD_EXIT: list[Callable[[], None]] = []


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path``.

    On any exception (including ``KeyboardInterrupt``) the temporary file is
    removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    _LIVE.add(tmp_path)
    try:
        yield tmp_path
        # mkstemp creates the file 0600; give it the mode a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)
        os.replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise
    finally:
        _LIVE.discard(tmp_path)


def remove_live_temporaries() -> None:
    """Remove the temporary files of every :func:`atomic_path` block still open.

    For an exit that cannot unwind the stack (:func:`os._exit`): the targets
    keep their previous contents, as after an exception. Then runs what
    :func:`at_hard_exit` registered (the output folders' holds are released).
    """
    for tmp in list(_LIVE):
        with contextlib.suppress(OSError):
            tmp.unlink()
    _LIVE.clear()
    for fn in list(_AT_HARD_EXIT):
        with contextlib.suppress(Exception):
            fn()


def at_hard_exit(fn: Callable[[], None]) -> Callable[[], None]:
    """Register ``fn`` to run in :func:`remove_live_temporaries`, before a hard exit.

    For what a ``with`` block would undo if the stack were unwound; ``fn``
    must not raise (an exception is ignored) and must not block.
    """
    _AT_HARD_EXIT.append(fn)
    return fn


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "w", **kwargs) -> Iterator[IO]:
    """Open a temporary file for writing; it replaces ``path`` only when the block succeeds."""
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh


def packaged_files(package: str) -> dict[str, Any]:
    """The ``*.toml`` data files shipped in ``package``, by stem (e.g. ``"paper"``)."""
    return {
        p.name[: -len(".toml")]: p
        for p in resources.files(package).iterdir()
        if p.name.endswith(".toml")
    }


def resolve_named_file(value: str | Path, what: str, package: str) -> tuple[Any, str]:
    """Resolve a packaged data-file name or a path to ``(file, name)``.

    A :class:`~pathlib.Path`, or a string that ends in ``.toml``, contains a
    ``/`` or names an existing file, is a path; anything else is looked up among
    the files shipped in ``package``.

    Raises
    ------
    ConfigError
        Naming ``what`` (``"preset"``, ``"scenario"``), the value and the choices.
    """
    s = str(value)
    p = Path(s)
    if isinstance(value, Path) or s.endswith(".toml") or "/" in s or p.is_file():
        if not p.is_file():
            raise config_error(what, s, f"an existing {what} file or a packaged {what} name")
        return p, p.stem
    packaged = packaged_files(package)
    if s not in packaged:
        raise config_error(
            what, s, f"a packaged {what} among {sorted(packaged)} or a path to a .toml file"
        )
    return packaged[s], s


def load_named_file(value: str | Path, what: str, package: str,
                    build: Callable[[dict[str, Any], str, str], Any]) -> Any:
    """Load a packaged data file by name, or any file by path, parsed once per content.

    Parameters
    ----------
    value : str or Path
        A packaged name or a path (:func:`resolve_named_file`).
    what : str
        What the file is (``"vehicle"``, ``"conditions"``), for error messages.
    package : str
        Package holding the packaged files.
    build : callable
        ``build(data, name, path)``: validates the parsed TOML into an
        immutable object (a frozen dataclass), so that one object can be shared.

    Returns
    -------
    object
        What ``build`` returns; the same object again while the file's
        modification time and size are unchanged.

    Raises
    ------
    ConfigError
        As :func:`resolve_named_file`, :func:`read_toml` and ``build``.
    """
    res, name = resolve_named_file(value, what, package)
    return _parsed_file(res, name, what, build, *file_stamp(res))


@functools.lru_cache(maxsize=128)
def _parsed_file(path: Any, name: str, what: str, build: Callable[..., Any], mtime_ns: int,
                 size: int) -> Any:
    return build(read_toml(path, what), name, str(path))


def file_stamp(path: Any) -> tuple[int, int]:
    """``(mtime_ns, size)`` of a file, the key under which a parsed input file may be reused.

    ``(-1, -1)`` when it cannot be read (the reader then reports why).
    """
    try:
        st = Path(str(path)).stat()
    except OSError:
        return -1, -1
    return st.st_mtime_ns, st.st_size


def read_toml(path: Any, what: str) -> dict[str, Any]:
    """Parse a TOML input file: the one reader of every TOML file the project reads.

    Parameters
    ----------
    path : str, Path or importlib resource
        The file (a packaged resource has ``open``).
    what : str
        What the file is (``"preset"``, ``"scenario"``, ``"plant"``, ``"weights"``,
        ``"bounds"``), for messages.

    Returns
    -------
    dict
        The parsed document.

    Raises
    ------
    ConfigError
        Naming ``what``, the file and the reason: missing, a folder, unreadable,
        not UTF-8 text, not valid TOML, or nested deeper than :data:`MAX_TOML_DEPTH`.
    """
    where = str(path)
    if isinstance(path, str):
        path = Path(path)
    if isinstance(path, Path):
        if path.is_dir():
            raise config_error(what, where, f"a {what} TOML file (this is a folder)")
        if not path.is_file():
            raise config_error(what, where, f"an existing {what} TOML file")
    try:
        with path.open("rb") as fh:
            data = fh.read()
        doc = tomllib.loads(data.decode("utf-8"))
    except RecursionError:
        doc = None
    except UnicodeDecodeError as exc:
        raise config_error(what, where, f"a UTF-8 text file (byte {exc.start} is not UTF-8: "
                           f"{exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise config_error(what, where, f"a valid TOML file ({exc})") from None
    except OSError as exc:
        raise config_error(what, where, f"a readable {what} file ({exc.strerror or exc})"
                           ) from None
    if doc is None or _nested_deeper(doc, MAX_TOML_DEPTH):
        raise config_error(what, where, f"a {what} TOML file nested at most {MAX_TOML_DEPTH} "
                           "levels deep (arrays and tables)")
    return doc


def _nested_deeper(doc: dict[str, Any], limit: int) -> bool:
    """Whether arrays and tables nest more than ``limit`` levels below the document.

    Iterative, so that the depth it measures cannot exhaust the stack itself.
    """
    stack: list[tuple[Any, int]] = [(doc, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > limit:
            return True
        items = node.values() if isinstance(node, dict) else node
        stack.extend((v, depth + 1) for v in items if isinstance(v, dict | list))
    return False
