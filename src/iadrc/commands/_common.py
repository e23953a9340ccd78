"""Options and steps shared by the sub-commands: the work budget and the output folder."""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Iterator
from pathlib import Path

from .. import __version__, budget
from ..defaults import MAX_MEMORY_GIB, MAX_SUBSTEPS, MAX_TRAJECTORY_ROWS, VEHICLE
from ..errors import config_error
from ..outdir import OutputFolder

__all__ = ["add_budget_options", "add_world_options", "budget_limits", "output_folder",
           "positive_float"]


def positive_float(text: str) -> float:
    """Argparse type: a positive number (``inf`` allowed), else a usage error (exit 2)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number")
    return v


def add_budget_options(p: argparse.ArgumentParser) -> None:
    """Add ``--max-substeps``, ``--max-memory``, ``--max-trajectory-rows`` (iadrc.budget)."""
    p.add_argument("--max-substeps", type=positive_float, default=None, metavar="N",
                   help="refuse a simulation estimated above N integration sub-steps "
                   f"(default {MAX_SUBSTEPS:g}, about 8 minutes on 2 cores; inf: no limit)")
    p.add_argument("--max-memory", type=positive_float, default=None, metavar="GIB",
                   help="refuse a simulation whose arrays are estimated above GIB GiB "
                   f"(default {MAX_MEMORY_GIB:g})")
    p.add_argument("--max-trajectory-rows", type=positive_float, default=None, metavar="N",
                   help="refuse a trajectory CSV file of more than N lines, counted before it "
                   f"is read (default {MAX_TRAJECTORY_ROWS:,})")


def add_world_options(p: argparse.ArgumentParser, conditions: str = "ideal",
                      many: bool = False) -> None:
    """Add ``--vehicle`` and ``--conditions`` (names of packaged files, or .toml paths).

    ``many``: ``--conditions`` takes several (repeatable), each a column of a comparison.
    """
    p.add_argument("--vehicle", default=VEHICLE, metavar="NAME",
                   help="vehicle name or .toml path, flown outside the ideal world "
                   "(default paper; packaged: crazyflie, hummingbird, paper, x500)")
    if many:
        p.add_argument("--conditions", action="extend", nargs="+", default=None, metavar="NAME",
                       help="conditions names or .toml paths, each a column (repeatable; "
                       f"default {conditions}; packaged: ideal, realistic)")
    else:
        p.add_argument("--conditions", default=conditions, metavar="NAME",
                       help=f"conditions name or .toml path (default {conditions}: "
                       + ("the paper's world" if conditions == "ideal" else conditions)
                       + "; packaged: ideal, realistic)")


@contextlib.contextmanager
def budget_limits(args: argparse.Namespace) -> Iterator[budget.Limits]:
    """The limits of ``--max-substeps`` / ``--max-memory`` / ``--max-trajectory-rows``."""
    with budget.limits(getattr(args, "max_substeps", None),
                       getattr(args, "max_memory", None),
                       getattr(args, "max_trajectory_rows", None)) as lim:
        yield lim


def output_folder(path: Path | str, option: str = "--out",
                  expect: tuple[str, ...] = ()) -> OutputFolder:
    """The checked output folder of a command (before any computing), held while it runs.

    ``expect`` names the files the command writes, so one that exists as a
    folder is refused before the work starts. A folder another run holds is
    refused naming that run; the CLI releases the hold when the command ends
    (:func:`iadrc.outdir.release_at_end`).
    """
    if path is None:
        raise config_error(option, path, "a folder path")
    return OutputFolder(path, option).check(expect)


def provenance(command: str) -> dict[str, str]:
    """What a command's manifest records beside the file list."""
    return {"command": command, "iadrc_version": __version__}
