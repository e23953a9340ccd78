"""``iadrc reproduce`` on its defaults: the page and the whole output stay within their bounds.

The default study is the session's ``shipped`` fixture (the simulation ``reproduce``
would run, run once for the test session); the files are written by
``reproduce`` itself, whose ``run_study`` is handed that study after its call's
arguments are checked to be the defaults'. What is measured is what a user's
``iadrc reproduce`` writes: report.html at most 5 MB, the folder at most 20 MB,
the terminal summary at most 15 lines.
"""

from __future__ import annotations

import importlib
import json
import re

import pytest

from iadrc.commands.reproduce import SUMMARY_LINES, summary_lines
from iadrc.report.reproduce import DEFAULT_CONDITIONS, DEFAULT_SCENARIOS, default_presets
from iadrc.report.verdict import verdict_rows

MB = 1_000_000
#: The module (``iadrc.report.reproduce`` as an attribute is the function of that name).
rep_mod = importlib.import_module("iadrc.report.reproduce")


@pytest.fixture(scope="module")
def default_output(shipped, tmp_path_factory):
    out = tmp_path_factory.mktemp("default") / "results"
    calls = []

    def the_shipped_study(scs, pres, kinds, **kw):
        calls.append(([s.name for s in scs], [p.name for p in pres],
                      [c.name for c in kw["conditions"]], kw["vehicle"].name))
        return shipped.study

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rep_mod, "run_study", the_shipped_study)
        rep = rep_mod.reproduce(out)
    assert calls == [(list(DEFAULT_SCENARIOS), default_presets(), list(DEFAULT_CONDITIONS),
                      "paper")]
    return rep, out


def test_the_default_page_and_output_are_within_their_bounds(default_output):
    rep, out = default_output
    page = (out / "report.html").stat().st_size
    total = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    assert page <= 5 * MB, f"report.html is {page / MB:.2f} MB"
    assert total <= 20 * MB, f"the output is {total / MB:.2f} MB"
    assert (out / "data" / "series.parquet").is_file()
    assert not list(out.rglob("*.csv")) or [p.name for p in out.rglob("*.csv")] == ["metrics.csv"]


def test_the_default_page_opens_with_the_verdict_of_its_own_metrics(default_output):
    rep, out = default_output
    doc = (out / "report.html").read_text(encoding="utf-8")
    assert doc.index("id='verdict'") < doc.index("id='claims'") < doc.index("id='figures'")
    rows = json.loads((out / "metrics.json").read_text())["rows"]
    verdicts = verdict_rows(rows, ["iadrc", "lpid", "nlpid"])
    table = doc[doc.index("id='verdict'"):doc.index("id='claims'")]
    cells = re.findall(r"<tr><td>([^<]*)</td><td>([^<]*)</td>.*?<td>([^<]*)</td></tr>", table)
    assert len(cells) == len(verdicts) == len({(v.preset, v.scenario, v.case) for v in verdicts})
    for (col, case, best), v in zip(cells, verdicts, strict=True):
        assert (col, case) == (v.preset, f"{v.scenario} / {v.case}")
        assert best.startswith({"iadrc": "IADRC", "lpid": "LPID", "nlpid": "NLPID",
                                None: "none flew"}[v.winner])


def test_the_default_terminal_summary_is_short_and_points_to_the_report(default_output):
    rep, out = default_output
    lines = summary_lines(rep)
    assert len(lines) <= SUMMARY_LINES
    assert lines[-1].startswith(f"report: {out / 'report.html'}")
    n_stop = sum(int((~r.ok).sum()) for r in rep.study.results.values())
    assert any(f"runs that stopped: {n_stop} of " in ln for ln in lines)
