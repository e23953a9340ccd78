"""The ``iadrc`` command line: parse, call, print.

Each sub-command lives in a module of :mod:`iadrc.commands` that exposes
``register(subparsers)``; this file only discovers and dispatches them.

Exit codes: 0 success, 1 the command ran but its check failed (e.g. an
unstable design, a run that diverged), 2 invalid input, 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import __version__, commands
from .errors import ConfigError

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command found in :mod:`iadrc.commands`."""
    parser = argparse.ArgumentParser(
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
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"iadrc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        print(f"iadrc {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"iadrc {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
