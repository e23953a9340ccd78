"""One run per output folder: a folder another process holds is refused at once, naming it.

The holder is a small ``python -c`` process that takes the folder (or file)
through :mod:`iadrc.outdir`, writes into it and waits on its stdin; no two
real campaigns are raced. A holder killed with SIGKILL leaves its lock file,
and the next run takes the folder over.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import tomli_w

import iadrc.campaign.run as campaign_run
import iadrc.commands.simulate as simulate_cmd
import iadrc.report as report_pkg
from iadrc import cli
from iadrc.cli import main
from iadrc.outdir import LOCK, MANIFEST, OutputFolder

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="fcntl locks, SIGKILL")

#: the holder: takes the folder (or file) named on its command line, writes into it, waits
HOLDER = """
import sys
from iadrc.outdir import OutputFolder, hold_output_file
kind, target = sys.argv[1], sys.argv[2]
if kind == "folder":
    held = OutputFolder(target).check()
    with open(held.path("result.csv"), "w") as fh:
        fh.write("the holder's data\\n")
    held.commit({"command": "holder"})
elif kind == "empty":
    held = OutputFolder(target).check()
else:
    held = hold_output_file(target, "--checkpoint")
print("held", flush=True)
sys.stdin.readline()
"""

#: a holder that locks the lock file and never writes its name (one that is starting)
NAMELESS = """
import fcntl, os, sys
fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT)
fcntl.flock(fd, fcntl.LOCK_EX)
print("held", flush=True)
sys.stdin.readline()
"""

#: the smallest campaign (one draw, three runs); it is never flown here
TINY = {"name": "tiny", "scenarios": ["disturbance-roll-pitch"], "samples": 1, "vary": {}}


def _start(code: str, *args: str) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline() if proc.stdout else ""
    if line.strip() != "held":  # pragma: no cover - only on failure
        proc.kill()
        raise AssertionError(f"the holder did not start: {proc.communicate()}")
    return proc


@pytest.fixture
def holder() -> Iterator:
    procs: list[subprocess.Popen] = []

    def start(kind: str, target: Path) -> subprocess.Popen:
        procs.append(_start(HOLDER, kind, str(target)))
        return procs[-1]

    yield start
    for p in procs:
        if p.poll() is None:
            p.communicate("\n", timeout=30)


def _snapshot(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def _refusal(option: str, target: Path, pid: int) -> re.Pattern:
    when = r"(\d{4}-\d\d-\d\d )?\d\d:\d\d:\d\d"
    return re.compile(rf"^iadrc [a-z ]+: error: {option} = '{re.escape(str(target))}' is "
                      rf"invalid: a (folder|file) no other iadrc run is using \(pid {pid}, "
                      rf"'python -c [^']*', holds it since {when}\)\n$")


@pytest.fixture
def no_work(monkeypatch) -> list[str]:
    """The computing steps of the commands, replaced by ones that record being called."""
    calls: list[str] = []

    def record(name):
        def fn(*a, **k):
            calls.append(name)
            raise AssertionError(f"{name} ran")
        return fn

    monkeypatch.setattr(simulate_cmd, "_demo", record("simulate"))
    monkeypatch.setattr(simulate_cmd, "_scenario", record("simulate"))
    # the command imports the report stack when it runs: replaced where it is taken from
    monkeypatch.setattr(report_pkg, "reproduce", record("reproduce"))
    monkeypatch.setattr(campaign_run, "run_campaign", record("campaign"))
    return calls


def _commands(tmp_path: Path, out: Path) -> dict[str, list[str]]:
    spec = tmp_path / "tiny.toml"
    spec.write_bytes(tomli_w.dumps(TINY).encode())
    return {
        "simulate": ["simulate", "hover", "--duration", "0.1", "--out", str(out)],
        "simulate-scenario": ["simulate", "disturbance-roll-pitch", "--out", str(out)],
        "reproduce": ["reproduce", "--no-figures", "--out", str(out)],
        "campaign": ["campaign", str(spec), "--out", str(out)],
        "campaign-replay": ["campaign", "replay", str(tmp_path / "any"), "0", "--out", str(out)],
        "export": ["export", "c", "--controller", "iadrc", "--out", str(out)],
    }


@pytest.mark.parametrize("command", ["simulate", "simulate-scenario", "reproduce", "campaign",
                                     "campaign-replay", "export"])
def test_a_folder_another_run_holds_is_refused_at_once_naming_it(command, tmp_path, holder,
                                                                no_work, capsys):
    out = tmp_path / "res"
    proc = holder("folder", out)
    before = _snapshot(out)
    assert set(before) == {LOCK, MANIFEST, "result.csv"}
    assert main(_commands(tmp_path, out)[command]) == 2
    err = capsys.readouterr().err
    assert _refusal("--out", out, proc.pid).match(err), err
    assert no_work == []            # refused before any computing
    assert _snapshot(out) == before  # the holder's files, lock file included, untouched
    proc.communicate("\n", timeout=30)
    assert proc.returncode == 0
    assert not (out / LOCK).exists()  # the holder let go on leaving
    assert (out / "result.csv").read_text() == "the holder's data\n"


def test_the_console_script_is_refused_too(tmp_path, holder):
    out = tmp_path / "res"
    proc = holder("folder", out)
    before = _snapshot(out)
    spec = tmp_path / "tiny.toml"
    spec.write_bytes(tomli_w.dumps(TINY).encode())
    run = subprocess.run([str(Path(sys.executable).parent / "iadrc"), "campaign", str(spec),
                          "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stderr
    assert _refusal("--out", out, proc.pid).match(run.stderr), run.stderr
    assert _snapshot(out) == before
    # the holder's own message, as the refused run reads it
    doc = json.loads((out / LOCK).read_text())
    assert doc["pid"] == proc.pid


def test_a_tune_whose_checkpoint_another_run_writes_is_refused(tmp_path, holder, capsys):
    ckpt = tmp_path / "t.toml.ckpt"            # the default checkpoint of --out t.toml
    proc = holder("file", ckpt)
    lock = tmp_path / f".t.toml.ckpt{LOCK}"
    assert lock.is_file()
    before = _snapshot(tmp_path)
    argv = ["tune", "--controller", "iadrc", "--units", "z",
            "--population", "4", "--generations", "1", "--quiet", "--out",
            str(tmp_path / "t.toml")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert _refusal("--checkpoint", ckpt, proc.pid).match(err), err
    assert _snapshot(tmp_path) == before  # its own lock on t.toml released: nothing left


def test_a_lock_file_whose_holder_has_not_written_its_name_still_refuses(tmp_path, capsys):
    out = tmp_path / "res"
    out.mkdir()
    proc = _start(NAMELESS, str(out / LOCK))
    try:
        assert main(["export", "c", "--controller", "iadrc", "--out", str(out)]) == 2
    finally:
        proc.communicate("\n", timeout=30)
    err = capsys.readouterr().err
    assert err.startswith(f"iadrc export: error: --out = '{out}' is invalid: a folder no other "
                          "iadrc run is using (held by another process")
    assert sorted(p.name for p in out.iterdir()) == [LOCK]


@pytest.mark.parametrize("kind", ["folder", "empty"])
def test_the_folder_of_a_killed_run_is_taken_over(kind, tmp_path, holder, capsys):
    out = tmp_path / "res"
    proc = holder(kind, out)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    stale = json.loads((out / LOCK).read_text())
    assert stale["pid"] == proc.pid         # left behind, naming a process that is gone
    # whatever process now has that pid, the folder is free: the kernel dropped the lock
    assert main(["export", "c", "--controller", "iadrc", "--out", str(out)]) == 0, \
        capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "iadrc.c", "iadrc.h"]
    assert json.loads((out / MANIFEST).read_text())["files"] == ["iadrc.c", "iadrc.h"]


def test_a_refused_run_into_a_new_folder_leaves_no_folder(tmp_path, capsys):
    out = tmp_path / "new" / "deeper" / "out"
    # refused after the folder was checked and held: by the work budget
    assert main(["simulate", "hover", "--duration", "1e9", "--out", str(out)]) == 2
    assert "--max-substeps" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_hard_exit_lets_the_folder_go(tmp_path, monkeypatch, capfd):
    """What cli._exit_now does (an interrupt stuck in a numba callback): no unwinding, yet
    the folder made for the command goes, and so does the lock of one that existed."""
    class Exited(Exception):
        pass

    def fake_exit(code):
        raise Exited(code)

    monkeypatch.setattr(cli.os, "_exit", fake_exit)
    old = tmp_path / "old"
    first = OutputFolder(old).check()
    (old / "result.csv").write_text("x")
    first.path("result.csv")
    new = OutputFolder(tmp_path / "new").check()
    with pytest.raises(Exited):
        cli._exit_now()
    assert "interrupted" in capfd.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old"]
    assert sorted(p.name for p in old.iterdir()) == [MANIFEST, "result.csv"]
    first.release()
    new.release()
    # and the next run takes it
    OutputFolder(old).check().release()
    assert sorted(os.listdir(old)) == [MANIFEST, "result.csv"]


def test_the_cli_lets_go_of_what_a_command_holds_even_if_it_keeps_it(tmp_path, monkeypatch):
    """The hold ends with the command, not when the garbage collector gets to it."""
    import iadrc.commands.export as export_cmd

    kept: list[OutputFolder] = []

    def run(args):
        kept.append(OutputFolder(args.out).check())
        raise KeyboardInterrupt  # however the command ends

    monkeypatch.setattr(export_cmd, "run", run)
    out = tmp_path / "res"
    assert main(["export", "c", "--controller", "iadrc", "--out", str(out)]) == 130
    assert not kept[0].held
    assert not out.exists()
