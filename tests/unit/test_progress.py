"""The tuner's progress line: redrawn in place on a terminal, plain lines in logs."""

from __future__ import annotations

import io
import itertools
import re
import time

import pytest

from iadrc.progress import ProgressBar


class Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def _clock():
    """A clock that advances 1 s at every reading (the bar reads it once per update)."""
    ticks = itertools.count()
    return lambda: float(next(ticks))


def test_log_gets_a_plain_line_every_tenth_of_the_run_and_at_the_end():
    log = io.StringIO()
    bar = ProgressBar(1000, label="tune iadrc", stream=log, clock=_clock())
    for g in range(1, 1001):
        bar.update(g, 1.0 / g, 50)
    bar.close()
    text = log.getvalue()
    assert "\r" not in text
    assert "\x1b" not in text
    lines = text.splitlines()
    # the first generation, then each new tenth (100, 200, ..., 1000): not 1000 lines
    assert [re.search(r"gen (\d+)/1000", ln).group(1) for ln in lines] == [
        "1", "100", "200", "300", "400", "500", "600", "700", "800", "900", "1000"]
    # 500 generations in 500 s, 50 candidates each: 50 eval/s, 500 s left
    assert lines[5] == ("tune iadrc |############------------| gen 500/1000 | best OPI 0.002 | "
                        "50 eval/s | left 08:20")
    assert lines[-1].endswith("| gen 1000/1000 | best OPI 0.001 | 50 eval/s | left 00:00")


def test_resumed_run_rates_and_time_left_count_this_session_only():
    log = io.StringIO()
    bar = ProgressBar(50, start=40, label="tune lpid", stream=log, clock=_clock())
    line = bar.update(41, float("inf"), 20)  # 1 s for this session's first generation
    assert line.endswith("| gen 41/50 | best OPI inf | 20 eval/s | left 00:09")
    # 5 generations in 2 s: 2 s left; NaN (no feasible candidate yet) shows as "-"
    assert bar.update(45, float("nan"), 20).endswith("| best OPI - | 20 eval/s | left 00:02")
    assert log.getvalue().count("\n") == 2  # 41 and 45 are in different tenths


def test_terminal_line_is_redrawn_in_place_and_ended_by_close():
    term = Terminal()
    bar = ProgressBar(5, label="tune iadrc", stream=term)
    for g in range(1, 6):
        time.sleep(0.11)  # the terminal line is redrawn at most every 0.1 s
        line = bar.update(g, 0.5, 10)
    drawn = term.getvalue()
    assert "\n" not in drawn  # every frame overwrites the previous one
    frames = drawn.split("\r")[1:]
    assert drawn.startswith("\r")
    assert len(frames) == 6
    assert "gen 0/5 | best OPI - | ? eval/s | left ?" in frames[0]
    bar.close()
    done = term.getvalue()
    assert done.endswith("\n")
    assert done.count("\n") == 1
    last = done.split("\r")[-1]
    assert "gen 5/5 | best OPI 0.5 |" in last
    assert "eval/s | left 00:00" in last
    stats = line.split("| gen ")[1].split(" | left")[0]  # "5/5 | best OPI 0.5 | N eval/s"
    assert stats in last  # the same content as the plain line
    bar.close()  # idempotent
    assert term.getvalue() == done


@pytest.mark.parametrize("stream", [io.StringIO, Terminal])
def test_disabled_draws_nothing(stream):
    s = stream()
    bar = ProgressBar(3, stream=s, enabled=False)
    for g in range(1, 4):
        assert "gen" in bar.update(g, 1.0, 4)
    bar.close()
    assert s.getvalue() == ""
