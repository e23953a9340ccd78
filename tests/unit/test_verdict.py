"""The reproduce report's verdict table (iadrc.report.verdict) from metric rows."""

import pytest

from iadrc.report.verdict import verdict_html, verdict_rows, wins


def _row(preset, case, kind, opi, status="ok", channel="phi"):
    return {"preset": preset, "scenario": "s", "case": case, "controller": kind,
            "channel": channel, "status": status, "opi": opi}


KINDS = ("iadrc", "lpid", "nlpid")
ROWS = [
    # case a: the IADRC best (0.5 against the next 1.0: 100 % higher); two channel rows each
    *[_row("robust", "a", k, v, channel=ch) for k, v in (("iadrc", 0.5), ("lpid", 1.0),
                                                          ("nlpid", 1.2)) for ch in ("z", "phi")],
    # case b: the IADRC stopped: the NLPID wins over the LPID by 25 %
    _row("robust", "b", "iadrc", None, "tilt_limit at 3.00 s"),
    _row("robust", "b", "lpid", 1.0), _row("robust", "b", "nlpid", 0.8),
    # case c: nobody flew
    *[_row("robust", "c", k, None, "ground_impact at 1.00 s") for k in KINDS],
    # another column: the LPID alone flew
    _row("paper", "a", "iadrc", None, "tilt_limit at 9.00 s"), _row("paper", "a", "lpid", 1.0),
]


def test_the_winner_is_the_least_opi_among_the_runs_that_flew():
    v = verdict_rows(ROWS, KINDS)
    assert [(x.preset, x.case) for x in v] == [("robust", "a"), ("robust", "b"),
                                                ("robust", "c"), ("paper", "a")]
    a, b, c, p = v
    assert a.winner == "iadrc"
    assert a.margin_pct == pytest.approx(100.0)
    assert b.winner == "nlpid"
    assert b.margin_pct == pytest.approx(25.0)
    assert b.opi["iadrc"] is None
    assert b.status["iadrc"] == "tilt_limit at 3.00 s"
    assert c.winner is None
    assert p.winner == "lpid"
    assert p.margin_pct is None                 # one run flew: no runner-up
    assert p.status["nlpid"] == "not run"
    assert wins(v, KINDS) == {"robust": {"iadrc": 1, "lpid": 0, "nlpid": 1},
                              "paper": {"iadrc": 0, "lpid": 1, "nlpid": 0}}


def test_the_html_names_the_winner_and_the_stops():
    page = verdict_html(verdict_rows(ROWS, KINDS), KINDS,
                        {"iadrc": "IADRC", "lpid": "LPID", "nlpid": "NLPID"})
    assert "IADRC, next 100 % higher" in page
    assert "NLPID, next 25 % higher" in page
    assert "none flew" in page
    assert "<td class='bad'>tilt_limit at 3.00 s</td>" in page
    assert "<b>robust</b>: IADRC best on 1 of 3, NLPID best on 1 of 3, LPID best on 0 of 3" \
        in page
