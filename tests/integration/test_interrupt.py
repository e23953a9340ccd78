"""Ctrl-C and closed pipes: a command ends promptly, exit 130, nothing half-written.

The subprocess tests run the installed console script (there is no
``__main__``), or its entry point or the CLI's ``main`` through ``python -c``
where the child counts its own work, with :class:`subprocess.Popen` directly:
a shell's ``&`` would start it with SIGINT ignored. "Promptly" is counted in
work (compiled windows started after the signal, the command's output
reached), never timed: a busy machine stretches any wall-clock figure, and
time-outs here are hang guards only (:data:`HANG_S`).
"""

from __future__ import annotations

import importlib
import json
import os
import select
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
#: A hang guard, never the assertion: the longest a child may take, s.
HANG_S = 300.0


def _communicate(proc: subprocess.Popen) -> tuple[str, str]:
    """Wait for a child (a hang guard only); killed if it hangs or the test fails."""
    try:
        return proc.communicate(timeout=HANG_S)
    finally:
        if proc.poll() is None:  # pragma: no cover - only on failure
            proc.kill()
            proc.communicate()


def _report(fd: int) -> dict:
    """What a child wrote to its report pipe (JSON), once it has ended."""
    with os.fdopen(fd, "rb") as fh:
        return json.loads(fh.read())


#: The child of the long-simulation test: the CLI's own ``main``, with the compiled windows
#: of the simulation loop counted. ``signal.set_wakeup_fd`` makes CPython's C-level signal
#: handler write the signal's number to a pipe the moment the signal arrives, even while a
#: window runs (the Python handler runs only after the window); each window records whether
#: the signal had arrived when it started, and writes one byte of progress.
_SIM_CHILD = r"""
import importlib, json, os, signal, sys
from iadrc.cli import main
simulate = importlib.import_module("iadrc.sim.simulate")   # the module, not the function

report_fd, progress_fd = int(sys.argv[1]), int(sys.argv[2])
wake_r, wake_w = os.pipe()
os.set_blocking(wake_r, False)
os.set_blocking(wake_w, False)
signal.set_wakeup_fd(wake_w)
arrived = []

def sigint_arrived():
    try:
        arrived.extend(os.read(wake_r, 256))
    except BlockingIOError:
        pass
    return signal.SIGINT in arrived

windows = []

def counted(real):
    def window(*args):
        windows.append(sigint_arrived())
        os.write(progress_fd, b".")
        return real(*args)
    return window

simulate.run_batch = counted(simulate.run_batch)
simulate.run_batch_world = counted(simulate.run_batch_world)
try:
    code = main(sys.argv[3:])
finally:
    os.write(report_fd, json.dumps({"windows": windows, "sigint": sigint_arrived()}).encode())
sys.exit(code)
"""


def _read_n(fd: int, n: int, proc: subprocess.Popen) -> None:
    """Read n bytes from ``fd`` (the child's windows); fail if it ends or hangs first."""
    got = 0
    deadline = time.monotonic() + HANG_S
    while got < n:
        ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        assert ready, "hang guard: the child never started computing"
        chunk = os.read(fd, n - got)
        assert chunk, f"the child ended before it could be interrupted: {proc.communicate()}"
        got += len(chunk)


def _windows_until_the_end(fd: int, most: int = 1) -> int:
    """Count the child's windows (bytes on ``fd``) until it ends, or up to ``most + 1``."""
    got = 0
    deadline = time.monotonic() + HANG_S
    while got <= most:
        ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
        assert ready, "hang guard: the child neither ended nor went on"
        chunk = os.read(fd, most + 1 - got)
        if not chunk:
            break
        got += len(chunk)
    return got


def test_ctrl_c_ends_a_long_simulation_after_the_window_it_lands_in(tmp_path):
    """Ctrl-C during a long simulation: exit 130, nothing written, and no compiled window
    started after the signal arrived: the work after it is the rest of the window it
    landed in (1e6 sub-steps, :data:`iadrc.sim.simulate.WINDOW_SUBSTEPS`) and the exit.

    Counted, not timed. This run is 5e10 sub-steps (5e4 windows): a lost or late
    interrupt shows as windows started after the signal.
    """
    out = tmp_path / "out"
    report_r, report_w = os.pipe()
    progress_r, progress_w = os.pipe()
    proc = subprocess.Popen(
        [sys.executable, "-c", _SIM_CHILD, str(report_w), str(progress_w),
         "simulate", "hover", "--duration", "500000", "--record-every", "1000",
         "--max-substeps", "1e11", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        pass_fds=(report_w, progress_w))
    os.close(report_w)
    os.close(progress_w)
    try:
        _read_n(progress_r, 3, proc)           # three windows in: well inside the loop
        proc.send_signal(signal.SIGINT)
        # windows begun after the signal was sent, until the child closes the pipe; one may
        # have begun before the signal arrived: from the second on, the interrupt is lost
        late = _windows_until_the_end(progress_r)
        assert late <= 1, f"{late} windows after the SIGINT was sent"
        stdout, stderr = _communicate(proc)
    finally:
        if proc.poll() is None:  # pragma: no cover - only on failure
            proc.kill()
            proc.communicate()
        os.close(progress_r)
    report = _report(report_r)
    assert "Traceback" not in stderr
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr
    assert "wrote" not in stdout
    left = list(out.rglob("*")) if out.exists() else []
    assert left == [], f"files left behind: {left}"
    windows = report["windows"]
    assert report["sigint"], "the SIGINT never arrived"
    assert len(windows) >= 3
    started_after = [i for i, after in enumerate(windows) if after]
    assert started_after == [], f"{len(started_after)} of {len(windows)} windows started " \
                                "after the SIGINT"


#: The child of the start-up test: the console script's entry point, which sends itself a
#: SIGINT at a counted moment of its run: the n-th import or file read (audit events,
#: ``sys.addaudithook``; n = 0: none). It reports how many such moments came before its
#: first output, and whether the signal was sent before that output.
_STARTUP_CHILD = r"""
import json, os, signal, sys
import iadrc_launcher

fire_at, report_fd = int(sys.argv[1]), int(sys.argv[2])
seen = [0]
fired = []
before_output = []

class Stdout:
    def __init__(self, f):
        self._f = f
    def write(self, text):
        if text and not before_output:
            before_output.append(seen[0])
        return self._f.write(text)
    def __getattr__(self, name):
        return getattr(self._f, name)

def moment(event, args):
    if event == "import" or (event == "open" and isinstance(args[1], str)
                             and "r" in args[1] and "+" not in args[1]):
        seen[0] += 1
        if seen[0] == fire_at:
            fired.append(not before_output)
            os.kill(os.getpid(), signal.SIGINT)

sys.stdout = Stdout(sys.stdout)
sys.argv = ["iadrc", *sys.argv[3:]]
sys.addaudithook(moment)
try:
    code = iadrc_launcher.main()
finally:
    os.write(report_fd, json.dumps({"moments": seen[0], "before_output": before_output,
                                    "fired_before_output": fired}).encode())
sys.exit(code)
"""


def _start_up(fire_at: int) -> tuple[int, str, str, dict | None]:
    """``iadrc stability --preset tuned``, interrupted at its ``fire_at``-th moment.

    The report is None when the child wrote none: the CLI's hard exit (an interrupt
    still inside numba's llvmlite callbacks after the longest deferral ends the process
    at once, exit 130, without unwinding, so the child's ``finally`` does not run).
    """
    report_r, report_w = os.pipe()
    proc = subprocess.Popen(
        [sys.executable, "-c", _STARTUP_CHILD, str(fire_at), str(report_w),
         "stability", "--preset", "tuned"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, pass_fds=(report_w,))
    os.close(report_w)
    stdout, stderr = _communicate(proc)
    with os.fdopen(report_r, "rb") as fh:
        raw = fh.read()
    return proc.returncode, stdout, stderr, (json.loads(raw) if raw else None)


@pytest.fixture(scope="module")
def start_up_moments() -> int:
    """The imports and file reads of an uninterrupted ``stability`` run before its output."""
    code, stdout, stderr, report = _start_up(0)
    assert code == 0, stderr
    assert report is not None
    assert "all units stable" in stdout
    assert report["before_output"], report
    assert report["before_output"][0] > 500, report    # numpy, scipy, numba, the package
    return report["before_output"][0]


@pytest.mark.parametrize("share", [0.02, 0.25, 0.5, 0.75, 0.9])
def test_ctrl_c_at_any_moment_of_start_up_is_clean(start_up_moments, share):
    """A Ctrl-C anywhere in the start-up (imports, numba loading its compiled kernels,
    where the CLI defers it out of llvmlite's callbacks): exit 130, the one-line
    message, no traceback, and the analysis not done: no output.

    The moment is counted (the n-th import or file read of the run), not a delay,
    so it lands before the command's output however busy the machine is.
    """
    fire_at = max(1, round(share * start_up_moments))
    code, stdout, stderr, report = _start_up(fire_at)
    if report is not None:   # (None: the hard exit, which only an interrupt can cause)
        assert report["fired_before_output"] == [True], report   # sent, before any output
    assert "Traceback" not in stderr
    assert "Exception ignored" not in stderr
    assert code == 130, stderr
    assert stderr.endswith("interrupted\n"), stderr
    assert stdout == ""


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


class _Exited(Exception):
    pass


def test_an_interrupt_inside_an_llvmlite_callback_is_retried_not_lost():
    """numba's cache loading runs Python callbacks from C (llvmlite) that swallow a
    KeyboardInterrupt; the CLI's handler defers it there and raises it at the first retry
    (every millisecond) outside."""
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
    # never deferred for longer than _MAX_DEFER_S: outside the unsafe places it is raised ...
    cli._deferred[:] = [time.monotonic() - 2 * cli._MAX_DEFER_S]
    with pytest.raises(KeyboardInterrupt):
        cli._on_interrupt(signal.SIGALRM, sys._getframe())
    assert cli._deferred == []


def test_an_interrupt_still_inside_an_import_after_the_deferral_ends_the_process(monkeypatch,
                                                                                 capfd):
    """... and still inside an import's callbacks (where CPython prints a raised interrupt
    as "Exception ignored" with a traceback, seen in CI) the process ends at once, exit 130."""
    ns: dict = {}
    exec(compile("import sys\nframe = sys._getframe()", "<frozen importlib._bootstrap>",
                 "exec"), ns)
    codes = []

    def fake_exit(code):
        codes.append(code)
        raise _Exited

    monkeypatch.setattr(cli.os, "_exit", fake_exit)
    cli._deferred[:] = [time.monotonic() - 2 * cli._MAX_DEFER_S]
    with pytest.raises(_Exited):
        cli._on_interrupt(signal.SIGALRM, ns["frame"])
    assert codes == [130]
    assert cli._deferred == []
    assert capfd.readouterr().err.endswith("interrupted\n")


def test_an_interrupt_inside_a_kernels_argument_unboxing_is_deferred_not_turned_into_an_error(
        monkeypatch):
    """A compiled kernel taking a step function (a first-class function argument, as the
    engine's windows do) unboxes it by calling numba's Python code from C; a
    KeyboardInterrupt raised there cuts that call's arguments short and surfaces as a
    ``TypeError`` (seen in CI: "_get_wrapper_address() missing 1 required positional
    argument"). The CLI's handler defers it there; the call completes and the retry
    outside raises the interrupt."""
    import numba
    from numba import types
    from numba.core import serialize

    @numba.njit(types.float64(types.float64))
    def inc(x):
        return x + 1.0

    @numba.njit(types.float64(types.FunctionType(types.float64(types.float64)),
                              types.float64))
    def apply(fn, x):
        return fn(x)

    assert apply(inc, 1.0) == 2.0
    memo = serialize._unpickled_memo

    class RaisingMemo(dict):
        """The signature's memo lookup inside numba's unpickling, where a signal lands."""

        def __getitem__(self, key):
            raise KeyboardInterrupt

    # the mechanism, without the handler: the interrupt becomes a TypeError
    monkeypatch.setattr(serialize, "_unpickled_memo", RaisingMemo(memo))
    with pytest.raises(TypeError, match="missing 1 required positional argument"):
        apply(inc, 1.0)

    class InterruptedMemo(dict):
        """The same lookup, interrupted through the CLI's handler."""

        def __getitem__(self, key):
            assert cli._on_interrupt(signal.SIGINT, sys._getframe()) is None  # deferred
            return dict.__getitem__(self, key)

    monkeypatch.setattr(serialize, "_unpickled_memo", InterruptedMemo(memo))
    old = signal.signal(signal.SIGALRM, signal.SIG_IGN)
    try:
        assert apply(inc, 1.0) == 2.0          # the window completes ...
        assert cli._deferred, "the interrupt was not kept"
        with pytest.raises(KeyboardInterrupt):  # ... and the retry outside raises it
            cli._on_interrupt(signal.SIGALRM, sys._getframe())
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        cli._deferred.clear()


def test_an_error_that_follows_a_ctrl_c_is_reported_as_the_interrupt(capsys):
    """Wherever else C code turns a deferred interrupt into another exception, the user
    pressed Ctrl-C: exit 130 and "interrupted", not an internal error; without a SIGINT
    the same exception is an internal error (exit 1)."""
    import argparse

    ns: dict = {}
    exec(compile("import sys\nframe = sys._getframe()", "/site/llvmlite/binding/fake.py",
                 "exec"), ns)

    def interrupted_then_broken(args):
        assert cli._on_interrupt(signal.SIGINT, ns["frame"]) is None   # deferred
        raise TypeError("f() missing 1 required positional argument: 'sig'")

    def broken(args):
        raise TypeError("f() missing 1 required positional argument: 'sig'")

    old = signal.signal(signal.SIGALRM, signal.SIG_IGN)
    try:
        assert cli._run(argparse.Namespace(func=interrupted_then_broken), "iadrc x") == 130
        assert capsys.readouterr().err == "iadrc x: interrupted\n"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
        cli._deferred.clear()
        cli._sigint_seen.clear()
    assert cli._run(argparse.Namespace(func=broken), "iadrc x") == 1
    assert "internal error: TypeError" in capsys.readouterr().err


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
