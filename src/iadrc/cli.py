"""The ``iadrc`` command line: parse, call, print.

Each sub-command lives in a module of :mod:`iadrc.commands` that exposes
``register(subparsers)``; this file only discovers and dispatches them.

Exit codes: 0 success, 1 the command ran but its check failed (e.g. an
unstable design, a run that diverged), 2 invalid input, 130 interrupted.

No traceback reaches a user: invalid input (:class:`~iadrc.errors.ConfigError`,
operating-system errors on the files a command was given, and a command line
argparse refuses: an unknown choice, option or command, a missing argument)
is one line on stderr and exit 2; Ctrl-C, at any moment (the heavy imports included, which
happen inside :func:`main`), is "interrupted" and exit 130; a closed output
pipe (``iadrc presets paper | head -1``) ends the command quietly; anything
else is one line naming the error and how to see the traceback
(``IADRC_DEBUG=1``), exit 1.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
import time
import warnings
from types import FrameType
from typing import NoReturn

from . import __version__

__all__ = ["main", "build_parser", "Parser"]


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, like every other input error.

    argparse prints the command's whole usage before the error; here the error
    is ``<prog>: error: <message>; <prog> --help lists the options`` and the
    exit code 2 (the sub-commands' parsers are of this class too). An
    unrecognised argument is reported by the sub-command it was given to.
    """

    #: the sub-commands' parsers by name (set by :func:`build_parser`)
    commands: dict[str, argparse.ArgumentParser]

    def error(self, message: str) -> NoReturn:
        """Print ``message`` as one line on stderr and exit 2 (:class:`SystemExit`)."""
        one_line = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {one_line}; {self.prog} --help lists the options\n")


def build_parser() -> Parser:
    """The argument parser with every sub-command found in :mod:`iadrc.commands`."""
    import importlib
    import pkgutil

    from . import commands

    parser = Parser(
        prog="iadrc",
        description="Improved ADRC for a nonlinear 6-DoF quadrotor: simulate, analyse, "
        "tune and reproduce Ibraheem's study cases.",
    )
    parser.add_argument("--version", action="version", version=f"iadrc {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        importlib.import_module(f"{commands.__name__}.{info.name}").register(sub)
    parser.commands = dict(sub.choices)
    return parser


def _quiet_broken_pipe() -> None:
    """Point stdout at devnull so the interpreter's final flush raises nothing more."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover - no real stdout
        pass


#: Longest an interrupt is deferred (s): then it is raised, or the process ends (below).
_MAX_DEFER_S = 0.5
_deferred: list[float] = []
#: Period of the retries of a deferred interrupt (s).
_RETRY_S = 0.001
#: The running command's name, for the message of a hard exit.
_command = ["iadrc"]
#: When the last SIGINT arrived during the running command (monotonic s; empty: none).
_sigint_seen: list[float] = []
#: An error this soon after a SIGINT is taken for the interrupt surfacing (s).
_SIGINT_ERROR_S = 1.0


def _in_unsafe_place(frame: FrameType | None) -> bool:
    """Whether the interrupted frame is inside numba's or llvmlite's code or an import.

    All three run Python code called from C that does not survive a
    KeyboardInterrupt: llvmlite's callbacks (numba loading or compiling a
    kernel) print it as a traceback and break the kernel; an extension
    module's initialisation breaks the module; and a compiled kernel's
    argument unboxing calls numba's Python code (the step function's address,
    its pickled signature), where the interrupt cuts the argument list short
    and surfaces as a ``TypeError`` (seen in CI: a Ctrl-C between two windows
    of a long simulation).
    """
    while frame is not None:
        name = frame.f_code.co_filename
        module = frame.f_globals.get("__name__") or ""
        if "llvmlite" in name or name.startswith("<frozen importlib") or \
                module in _UNBOXING_MODULES:
            return True
        frame = frame.f_back
    return False


#: numba's modules whose Python code a compiled kernel calls from C to unbox a
#: first-class function argument (its address, its memoised pickled signature).
_UNBOXING_MODULES = frozenset({"numba.core.serialize", "numba.experimental.function_type"})


def _exit_now() -> None:
    """End the process at once, exit 130: for an interrupt that cannot be raised.

    A KeyboardInterrupt raised inside an llvmlite callback (or an import's
    callbacks, or numba's argument unboxing) is swallowed by its C caller and
    printed as a traceback, so when the program is still inside one after
    :data:`_MAX_DEFER_S` the half-written temporaries are removed (the
    files they were to replace keep their previous contents), stdout is
    flushed and the process exits without unwinding (so ``atexit`` handlers
    and open ``with`` blocks, e.g. a temporary folder of the tuner's
    benchmark, do not run: a rare leftover in the system's temp folder).
    """
    from .io import remove_live_temporaries

    remove_live_temporaries()
    with contextlib.suppress(Exception):
        sys.stdout.flush()          # what was printed stays printed
    os.write(2, f"{_command[0]}: interrupted\n".encode())
    os._exit(130)


def _on_interrupt(signum: int, frame: FrameType | None) -> None:
    """Raise KeyboardInterrupt, unless inside llvmlite's callbacks or an import.

    There the interrupt is retried every :data:`_RETRY_S` (SIGALRM) until the
    program is out of them, for at most :data:`_MAX_DEFER_S`: often enough that
    the first retry outside lands before the few milliseconds of work that may
    follow the last import and print the command's output.
    """
    now = time.monotonic()
    if signum == signal.SIGINT:
        _sigint_seen[:] = [now]
    if signum == signal.SIGALRM and not _deferred:
        return  # a stale retry timer
    if _in_unsafe_place(frame) and (not _deferred or now - _deferred[0] < _MAX_DEFER_S):
        if not _deferred:
            _deferred.append(now)
        signal.setitimer(signal.ITIMER_REAL, _RETRY_S)
        return
    expired = bool(_deferred)
    _deferred.clear()
    if expired and _in_unsafe_place(frame):
        _exit_now()     # still where a raise would be swallowed or mangled: end at once
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    handlers = {}
    if threading.current_thread() is threading.main_thread() and \
            signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        handlers = {sig: signal.signal(sig, _on_interrupt) for sig in (signal.SIGINT,
                                                                       signal.SIGALRM)}
    try:
        code = _main(argv)
        if _deferred:
            # an interrupt still deferred when the command ended (it finished inside the
            # retry period): it counts, as if it had been raised at once
            print(f"{_command[0]}: interrupted", file=sys.stderr)
            return 130
        return code
    finally:
        _command[0] = "iadrc"
        _sigint_seen.clear()
        if handlers:
            signal.setitimer(signal.ITIMER_REAL, 0)  # no retry may outlive main()
            _deferred.clear()
        for sig, old in handlers.items():
            signal.signal(sig, old)


def _main(argv: list[str] | None) -> int:
    name = "iadrc"
    try:
        parser = build_parser()
        args, extra = parser.parse_known_args(argv)
        if extra:
            command = getattr(args, "command", None)
            (parser.commands.get(command, parser) if command else parser).error(
                f"unrecognized arguments: {' '.join(extra)}")
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        name = _command[0] = f"iadrc {args.command}"
        return _run(args, name)
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _quiet_broken_pipe()
        return 0


def _run(args: argparse.Namespace, name: str) -> int:
    from .errors import ConfigError
    from .outdir import release_at_end

    said: set[str] = set()

    def one_line(message, category, filename, lineno, file=None, line=None) -> None:
        # a warning is one line naming the command, like an error, and said once
        text = " ".join(str(message).split())
        if text not in said:
            said.add(text)
            print(f"{name}: warning: {text}", file=sys.stderr if file is None else file)

    try:
        # the output folders a command holds are let go before it reports
        with release_at_end(), warnings.catch_warnings():
            warnings.showwarning = one_line
            return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, BrokenPipeError):
        raise
    except OSError as exc:
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"{name}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{name}: error: out of memory; see --max-memory and the size of the run",
              file=sys.stderr)
        return 2
    except Exception as exc:
        if os.environ.get("IADRC_DEBUG") == "1":
            raise
        if _sigint_seen and time.monotonic() - _sigint_seen[0] < _SIGINT_ERROR_S:
            # an interrupt that C code turned into another error on its way up (the
            # deferral above covers the places known): the user's Ctrl-C, not a defect (a
            # command that caught a Ctrl-C and went on long enough reports its own errors)
            print(f"{name}: interrupted", file=sys.stderr)
            return 130
        print(f"{name}: internal error: {type(exc).__name__}: {exc} (please report it; "
              "IADRC_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
