"""CPU time of a child process: the work it does after a signal, whatever the machine's load.

A wall-clock limit ("ended within a second of Ctrl-C") fails on a busy machine
and passes a hang on an idle one; the CPU time a process uses after the signal
is the work it did, which load does not stretch. Time-outs stay, as hang
guards only (:data:`HANG_S`).
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
from pathlib import Path

__all__ = ["HANG_S", "children_cpu_s", "interrupt", "process_cpu_s"]

#: A hang guard, never the assertion: the longest a child may take to end, s.
HANG_S = 300.0


def process_cpu_s(pid: int) -> float | None:
    """CPU time (user + system, all threads) a live process has used, s; None without /proc."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:  # pragma: no cover - not Linux
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def children_cpu_s() -> float:
    """CPU time of this process's children that have ended and been waited for, s."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def interrupt(proc: subprocess.Popen, sig: int = signal.SIGINT
              ) -> tuple[str, str, float | None]:
    """Send ``sig`` to a running child and wait for it to end.

    Returns
    -------
    (str, str, float or None)
        Its stdout, its stderr and the CPU time it used after the signal, s
        (None without /proc; within one clock tick, 10 ms).
    """
    before = children_cpu_s()
    at_signal = process_cpu_s(proc.pid)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=HANG_S)
    total = children_cpu_s() - before
    return stdout, stderr, None if at_signal is None else total - at_signal
