"""``--help`` and ``--version`` answer without the simulator or report stack.

Building the parser imports every command module; none of them may import
numba (whose first import can compile kernels for minutes), scipy,
matplotlib or numpy at module level. Checked in a fresh interpreter per
command, by the modules it has loaded (latency itself is a benchmark figure,
``cli_help_cold_ms`` in benchmarks/run.py, never a timed test).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from iadrc.cli import build_parser

HEAVY = ("numba", "llvmlite", "scipy", "matplotlib", "numpy", "pyarrow", "pymoo", "dask",
         "distributed", "control", "iadrc.sim", "iadrc.report", "iadrc.model")

PROBE = """
import contextlib, io, json, sys
from iadrc.cli import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    try:
        code = main(json.loads(sys.argv[1]))
    except SystemExit as exc:
        code = exc.code
heavy = sorted({m.split('.')[0] if not m.startswith('iadrc.') else '.'.join(m.split('.')[:2])
                for m in sys.modules} & set(json.loads(sys.argv[2])))
print(json.dumps({"code": code, "heavy": heavy, "out": out.getvalue()}))
"""


def _commands() -> list[str]:
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return sorted(sub.choices)


def _probe(argv: list[str]) -> dict:
    proc = subprocess.run([sys.executable, "-c", PROBE, json.dumps(argv), json.dumps(HEAVY)],
                          capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_every_command_is_found() -> None:
    # the probe below is only meaningful if it covers the commands users run
    assert {"simulate", "reproduce", "campaign", "tune", "export", "stability"} <= set(_commands())


#: Every sub-command (checked against the parser below).
COMMANDS = sorted(["campaign", "compare", "conditions", "design", "export", "falsify", "presets",
                   "reproduce", "scenarios", "simulate", "stability", "tune", "vehicles"])


@pytest.mark.parametrize("argv", [["--help"], ["--version"]]
                         + [[c, "--help"] for c in COMMANDS])
def test_help_imports_no_heavy_module(argv: list[str]) -> None:
    res = _probe(argv)
    assert res["code"] == 0
    assert res["out"].strip(), "nothing printed"
    assert res["heavy"] == [], f"{' '.join(argv)} imported {res['heavy']}"


def test_the_list_above_is_every_command() -> None:
    assert _commands() == COMMANDS


def test_a_command_that_runs_does_import_the_simulator() -> None:
    # the probe can see a heavy import: showing a scenario evaluates its references
    res = _probe(["scenarios", "tracking"])
    assert res["code"] == 0
    assert "numpy" in res["heavy"]
