"""Ctrl-C and closed pipes: a command ends within a second, exit 130, nothing half-written.

The subprocess tests run the installed console script (there is no
``__main__``) with :class:`subprocess.Popen` directly: a shell's ``&`` would
start it with SIGINT ignored.
"""

from __future__ import annotations

import importlib
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from iadrc import cli
from iadrc.cli import main
from iadrc.outdir import MANIFEST
from iadrc.sim import SimResult

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

EXE = str(Path(sys.executable).parent / "iadrc")


def _threads(pid: int) -> int:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0
    return next((int(line.split()[1]) for line in text.splitlines()
                 if line.startswith("Threads:")), 0)


def _wait_until_computing(proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until numba's worker threads run the compiled loop (or, without /proc, ~3 s)."""
    t0 = time.monotonic()
    if not Path(f"/proc/{proc.pid}/status").exists():  # pragma: no cover - not Linux
        time.sleep(3.0)
        return
    while time.monotonic() - t0 < timeout:
        assert proc.poll() is None, proc.communicate()
        # main thread + BLAS helper while starting; numba's pool adds its workers
        if _threads(proc.pid) >= 4:
            break
        time.sleep(0.05)
    time.sleep(0.5)  # well inside the loop


def test_ctrl_c_ends_a_long_simulation_within_a_second(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [EXE, "simulate", "hover", "--duration", "500000", "--record-every", "1000",
         "--max-substeps", "1e11", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_until_computing(proc)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=30)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:  # pragma: no cover - only on failure
            proc.kill()
            proc.communicate()
    assert "Traceback" not in stderr
    assert proc.returncode == 130, stderr
    assert took < 1.0, f"took {took:.2f} s after SIGINT"
    assert "interrupted" in stderr
    assert "wrote" not in stdout
    left = list(out.rglob("*")) if out.exists() else []
    assert left == [], f"files left behind: {left}"


@pytest.mark.parametrize("delay", [0.15, 0.3, 0.6, 1.0, 1.5])
def test_ctrl_c_at_any_moment_of_start_up_is_clean(delay):
    proc = subprocess.Popen([EXE, "stability", "--preset", "tuned"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    sent = time.monotonic()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    took = time.monotonic() - sent
    assert "Traceback" not in stderr
    # -SIGINT: the signal came after main() had returned, while the interpreter shut down
    # (the default handler is back then); a shell reports that as 130 as well
    assert proc.returncode in (0, 130, -signal.SIGINT), stderr
    if proc.returncode == 130:
        assert stderr.endswith("interrupted\n"), stderr
    else:
        assert "all units stable" in stdout  # it had finished: complete output
    assert took < 1.5


def test_a_reader_that_closes_early_ends_the_command_quietly():
    for args in (["presets", "paper"],):
        proc = subprocess.Popen([EXE, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        first = proc.stdout.readline()
        proc.stdout.close()
        stderr = proc.stderr.read().decode()
        proc.wait(timeout=30)
        assert first
        assert stderr == "", stderr
        assert proc.returncode == 0
    # a reader gone before anything was written
    proc = subprocess.Popen([EXE, "presets", "paper"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()
    stderr = proc.stderr.read().decode()
    proc.wait(timeout=30)
    assert stderr == "", stderr
    assert proc.returncode == 0
    # and through a shell pipe, as a user types it
    res = subprocess.run(f"'{EXE}' presets paper | head -1", shell=True, capture_output=True,
                         text=True, timeout=60)
    assert res.stdout.startswith("# preset paper")
    assert res.stdout.count("\n") == 1
    assert res.stderr == ""


def test_broken_pipe_inside_main_is_quiet(monkeypatch, capsys):
    """The BrokenPipeError raised by a print (in process): exit 0, nothing on stderr."""
    cmd = importlib.import_module("iadrc.commands.presets")
    monkeypatch.setattr(cmd, "print", lambda *a, **k: (_ for _ in ()).throw(BrokenPipeError),
                        raising=False)
    quiet = []
    monkeypatch.setattr(cli, "_quiet_broken_pipe", lambda: quiet.append(True))
    assert main(["presets"]) == 0
    assert quiet == [True]
    assert capsys.readouterr().err == ""


def test_interrupt_while_building_the_parser_is_130(monkeypatch, capsys):
    def heavy_imports():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "build_parser", heavy_imports)
    assert main(["stability"]) == 130
    assert capsys.readouterr().err == "iadrc: interrupted\n"


def _interrupt_on_npz(monkeypatch):
    def save_npz(self, path):
        raise KeyboardInterrupt

    monkeypatch.setattr(SimResult, "save_npz", save_npz)


def test_interrupt_while_writing_leaves_only_complete_files(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    _interrupt_on_npz(monkeypatch)
    assert main(["simulate", "hover", "--duration", "0.5", "--out", str(out)]) == 130
    assert capsys.readouterr().err == "iadrc simulate: interrupted\n"
    names = sorted(p.name for p in out.iterdir())
    assert not [n for n in names if n.endswith(".part")]
    assert "result.npz" not in names
    # written before the interrupt, and whole; the manifest lists each file before it is
    # written, so the folder stays recognisably the command's own:
    assert names == [MANIFEST, "result.csv"]
    listed = json.loads((out / MANIFEST).read_text())["files"]
    assert set(listed) >= {"result.csv", "result.npz"}
    rows = [ln for ln in (out / "result.csv").read_text().splitlines() if not ln.startswith("#")]
    assert len(rows) == 1 + 51  # header + t = 0 .. 0.5 s
    assert rows[-1].startswith("0,0.5,")


def test_interrupt_while_writing_into_a_previous_output_folder(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    assert main(["simulate", "hover", "--duration", "0.5", "--out", str(out)]) == 0
    before = (out / "result.npz").read_bytes()
    _interrupt_on_npz(monkeypatch)
    assert main(["simulate", "hover", "--duration", "1", "--out", str(out)]) == 130
    assert (out / "result.npz").read_bytes() == before  # the old file, untouched
    assert (out / MANIFEST).is_file()
    monkeypatch.undo()
    assert main(["simulate", "hover", "--duration", "1", "--out", str(out)]) == 0
    assert SimResult.load_npz(out / "result.npz").t[-1] == pytest.approx(1.0)
    assert "Traceback" not in capsys.readouterr().err


def test_the_same_command_runs_again_after_an_interrupted_first_run(tmp_path, monkeypatch,
                                                                     capsys):
    out = tmp_path / "out"
    _interrupt_on_npz(monkeypatch)
    assert main(["simulate", "hover", "--duration", "0.5", "--out", str(out)]) == 130
    monkeypatch.undo()
    assert main(["simulate", "hover", "--duration", "0.5", "--out", str(out)]) == 0, \
        capsys.readouterr().err


def test_interrupt_during_the_study_writes_nothing(tmp_path, monkeypatch, capsys):
    rep = importlib.import_module("iadrc.report.reproduce")

    def run_study(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(rep, "run_study", run_study)
    out = tmp_path / "results"
    assert main(["reproduce", "--out", str(out)]) == 130
    assert capsys.readouterr().err.endswith("iadrc reproduce: interrupted\n")
    assert not out.exists() or list(out.rglob("*")) == []


def test_ctrl_c_while_the_package_is_first_imported_is_clean():
    """The console entry point imports the package inside its own try: on a first run
    Python compiles the package's bytecode, and a Ctrl-C then must not be a traceback."""
    code = (
        "import sys, iadrc_launcher\n"
        "class Interrupt:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name == 'iadrc.cli':\n"
        "            raise KeyboardInterrupt\n"
        "sys.meta_path.insert(0, Interrupt())\n"
        "sys.exit(iadrc_launcher.main())\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert "Traceback" not in proc.stderr
    assert proc.returncode == 130
    assert proc.stderr == "iadrc: interrupted\n"


def test_an_interrupt_inside_an_llvmlite_callback_is_retried_not_lost():
    """numba's cache loading runs Python callbacks from C (llvmlite) that swallow a
    KeyboardInterrupt; the CLI's handler defers it there and raises it 20 ms later."""
    ns: dict = {}
    exec(compile("import sys\nframe = sys._getframe()", "/site/llvmlite/binding/fake.py",
                 "exec"), ns)
    inside = ns["frame"]
    old = signal.signal(signal.SIGALRM, signal.SIG_IGN)
    try:
        assert cli._on_interrupt(signal.SIGINT, inside) is None
        assert signal.getitimer(signal.ITIMER_REAL)[0] > 0  # the retry is scheduled
        # the retry, still inside: deferred again; out of it: raised
        assert cli._on_interrupt(signal.SIGALRM, inside) is None
        with pytest.raises(KeyboardInterrupt):
            cli._on_interrupt(signal.SIGALRM, sys._getframe())
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    with pytest.raises(KeyboardInterrupt):
        cli._on_interrupt(signal.SIGINT, sys._getframe())
    # never deferred for longer than _MAX_DEFER_S: out of an import it is raised ...
    ns = {}
    exec(compile("import sys\nframe = sys._getframe()", "<frozen importlib._bootstrap>",
                 "exec"), ns)
    cli._deferred[:] = [time.monotonic() - 2 * cli._MAX_DEFER_S]
    with pytest.raises(KeyboardInterrupt):
        cli._on_interrupt(signal.SIGINT, ns["frame"])
    assert cli._deferred == []


class _Exited(Exception):
    pass


def test_an_interrupt_still_inside_an_llvmlite_callback_after_the_deferral_exits_130(
        tmp_path, monkeypatch, capfd):
    """... and inside an llvmlite callback, where a raise would be swallowed and printed
    as a traceback (seen in CI: a Ctrl-C 0.15 s into a first run, while numba compiled),
    the process ends at once with exit 130, removing the temporaries it was writing."""
    from iadrc.io import atomic_write

    ns: dict = {}
    exec(compile("import sys\nframe = sys._getframe()", "/site/llvmlite/binding/fake.py",
                 "exec"), ns)
    codes = []

    def fake_exit(code):
        codes.append(code)
        raise _Exited

    monkeypatch.setattr(cli.os, "_exit", fake_exit)
    monkeypatch.setattr(cli, "_command", ["iadrc simulate"])
    target = tmp_path / "table.csv"
    target.write_text("previous\n")

    def interrupted_while_writing():
        with atomic_write(target) as fh:
            fh.write("half of the new")
            fh.flush()
            assert len(list(tmp_path.glob(".*.part"))) == 1
            cli._deferred[:] = [time.monotonic() - 2 * cli._MAX_DEFER_S]
            cli._on_interrupt(signal.SIGALRM, ns["frame"])

    with pytest.raises(_Exited):
        interrupted_while_writing()
    assert codes == [130]
    assert cli._deferred == []
    assert capfd.readouterr().err == "iadrc simulate: interrupted\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]
    assert target.read_text() == "previous\n"
    # a retry that finds the program out of the callback raises as before
    cli._deferred[:] = [time.monotonic()]
    with pytest.raises(KeyboardInterrupt):
        cli._on_interrupt(signal.SIGALRM, sys._getframe())
    assert codes == [130]
