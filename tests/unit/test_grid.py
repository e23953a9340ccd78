"""The verdict grid of the claims, from hand-made Claim lists (no simulation)."""

from __future__ import annotations

from html.parser import HTMLParser

import pytest

from iadrc.report.grid import (
    claim_grid,
    count_line,
    details_html,
    grid_html,
    grid_markdown,
    split_label,
)
from iadrc.study import Claim


def claim(cid, label, held, key="", measured="what: 1", name=None, source="Sec. 6"):
    return Claim(id=cid, claim=f"claim {cid} as checked", source=source, preset=label,
                 measured=measured, held=held, key=key,
                 name=f"name {cid}" if name is None else name)


class _Cells(HTMLParser):
    """Collect every element's classes and text (text of nested elements included)."""

    def __init__(self):
        super().__init__()
        self.stack: list[dict] = []
        self.found: list[dict] = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        el = {"tag": tag, "cls": set((a.get("class") or "").split()), "text": "", "attrs": a}
        self.stack.append(el)
        self.found.append(el)

    def handle_endtag(self, tag):
        while self.stack:
            if self.stack.pop()["tag"] == tag:
                break

    def handle_data(self, data):
        for el in self.stack:
            el["text"] += data


def parse(doc):
    p = _Cells()
    p.feed(doc)
    p.close()
    return p.found


def by_class(doc, cls, tag=None):
    return [e for e in parse(doc) if cls in e["cls"] and (tag is None or e["tag"] == tag)]


MIXED = [claim("a", "paper", True, "IADRC 0.5 %"), claim("b", "paper", False, "LPID psi 180 %"),
         claim("c", "paper", None, "not run"),
         claim("a", "tuned/realistic", False, "z overshoot 7 %"),
         claim("b", "tuned/realistic", True, "phi: IADRC 12 % vs LPID 175 %"),
         claim("c", "tuned/realistic", True, "IADRC 0.2°")]


# ---------------------------------------------------------------------------
# the grid as data
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(("label", "parts"), [
    ("paper", ("paper", None)), ("tuned/realistic", ("tuned", "realistic")),
    ("my.preset/windy", ("my.preset", "windy")), ("/odd", ("/odd", None))])
def test_split_label(label, parts):
    assert split_label(label) == parts


def test_columns_in_the_order_they_come_rows_in_the_order_of_the_ids():
    claims = [claim("y", "tuned/realistic", True), claim("x", "tuned/realistic", False),
              claim("x", "paper", True), claim("z", "paper", None)]
    g = claim_grid(claims)
    assert [c.label for c in g.columns] == ["tuned/realistic", "paper"]
    assert [(c.preset, c.conditions) for c in g.columns] == [("tuned", "realistic"),
                                                            ("paper", None)]
    assert [r.id for r in g.rows] == ["y", "x", "z"]
    assert g.has_conditions
    y, x, z = g.rows
    assert y.cells[1] is None
    assert z.cells[0] is None
    assert [c.held for c in x.cells] == [False, True]
    assert (x.name, x.claim, x.source) == ("name x", "claim x as checked", "Sec. 6")


def test_cells_carry_mark_class_verdict_and_key():
    g = claim_grid(MIXED)
    cells = [c for r in g.rows for c in r.cells]
    got = [(c.held, c.mark, c.css, c.verdict, c.key) for c in cells]
    assert got[0] == (True, "✓", "g-held", "held", "IADRC 0.5 %")
    assert got[1] == (False, "✗", "g-failed", "did not hold", "z overshoot 7 %")
    assert got[2] == (False, "✗", "g-failed", "did not hold", "LPID psi 180 %")
    assert got[4] == (None, "–", "g-na", "not checked", "not run")
    assert len({c.mark for c in cells}) == 3
    assert len({c.css for c in cells}) == 3


def test_a_claim_without_name_or_key_falls_back():
    g = claim_grid([claim("a", "p", True, key="", name=""), claim("b", "p", None, key="")])
    assert g.rows[0].name == "claim a as checked"
    assert g.rows[1].cells[0].key == "not run"


@pytest.mark.parametrize(("claims", "line"), [
    (MIXED, "1 of 3 held under paper (1 not checked), 2 of 3 under tuned/realistic."),
    ([claim(c, "one", True) for c in "abcde"] + [claim("f", "one", False)],
     "5 of 6 held under one."),
    ([claim("a", "p", None), claim("b", "p", None)], "0 of 2 held under p (2 not checked)."),
    ([], ""),
])
def test_count_line(claims, line):
    assert count_line(claim_grid(claims)) == line


def test_counts_skip_missing_cells():
    g = claim_grid([claim("a", "p", True), claim("b", "p", False), claim("a", "q", True)])
    assert g.counts(0) == (1, 1, 0)
    assert g.counts(1) == (1, 0, 0)
    assert count_line(g) == "1 of 2 held under p, 1 of 1 under q."


# ---------------------------------------------------------------------------
# HTML
# ---------------------------------------------------------------------------
def test_html_cells_classes_marks_and_keys_in_row_and_column_order():
    doc = grid_html(claim_grid(MIXED))
    tds = by_class(doc, "g-cell", "td")
    assert len(tds) == 6
    want = [("g-held", "✓", "IADRC 0.5 %"), ("g-failed", "✗", "z overshoot 7 %"),
            ("g-failed", "✗", "LPID psi 180 %"), ("g-held", "✓", "phi: IADRC 12 % vs LPID 175 %"),
            ("g-na", "–", "not run"), ("g-held", "✓", "IADRC 0.2°")]
    for td, (cls, mark, key) in zip(tds, want, strict=True):
        assert cls in td["cls"]
        assert td["text"].split(None, 1) == [mark, key]
    marks = by_class(doc, "g-mark")
    assert {m["attrs"].get("aria-label") for m in marks if "aria-label" in m["attrs"]} == {
        "held", "did not hold", "not checked"}


def test_html_headers_show_preset_and_conditions_on_two_lines():
    doc = grid_html(claim_grid(MIXED))
    presets = [e["text"] for e in by_class(doc, "g-preset")]
    conds = [e["text"] for e in by_class(doc, "g-cond")]
    assert presets == ["paper", "tuned"]
    assert conds == ["ideal", "realistic"]  # the bare preset is the ideal world
    # without any conditions the bare presets stand alone
    doc = grid_html(claim_grid([claim("a", "paper", True), claim("a", "tuned", True)]))
    assert [e["text"] for e in by_class(doc, "g-preset")] == ["paper", "tuned"]
    assert by_class(doc, "g-cond") == []


def test_html_row_headers_legend_count_and_missing_cells():
    claims = [claim("a", "p", True, name="Short a", source="Sec. 6.1"),
              claim("b", "p", False, source="Sec. 6.2"), claim("a", "q", None)]
    doc = grid_html(claim_grid(claims))
    assert [e["text"] for e in by_class(doc, "g-name")] == ["Short a", "name b"]
    assert [e["text"] for e in by_class(doc, "g-src")] == ["Sec. 6.1", "Sec. 6.2"]
    rows = [e for e in parse(doc) if e["tag"] == "th" and e["attrs"].get("scope") == "row"]
    assert [r["attrs"]["title"] for r in rows] == ["claim a as checked", "claim b as checked"]
    legend = by_class(doc, "g-legend")[0]["text"]
    for word in ("held", "did not hold", "not checked"):
        assert word in legend
    assert by_class(doc, "g-count")[0]["text"] == "1 of 2 held under p, 0 of 1 under q (1 " \
        "not checked)."
    missing = by_class(doc, "g-missing", "td")
    assert len(missing) == 1
    assert "no such claim" in missing[0]["text"]


def test_html_escapes_every_text():
    evil = "a < b & c > d \"q\""
    claims = [Claim(id="x", claim=evil, source=evil, preset="p<&>/c<&>", measured=evil,
                    held=True, key=evil, name=evil)]
    g = claim_grid(claims)
    for doc in (grid_html(g), details_html(g)):
        assert "a < b" not in doc
        assert "& c" not in doc
        assert "<&>" not in doc
        assert "a &lt; b &amp; c &gt; d" in doc
    doc = grid_html(g)
    assert by_class(doc, "g-name")[0]["text"] == evil  # the parser unescapes: text intact
    assert by_class(doc, "g-cell", "td")[0]["text"].split(None, 1)[1] == evil
    assert by_class(doc, "g-preset")[0]["text"] == "p<&>"
    assert by_class(doc, "g-cond")[0]["text"] == "c<&>"


def test_details_one_item_per_part_stops_and_unchecked_cases_apart():
    m = ("IADRC peak: torques/phi 12 % (PIDs 175 %; 210 %); torques/psi n/a; "
         "stopped: iadrc disturbance/torques (tilt_limit at 28.33 s)")
    m2 = "OPI: s/a: iadrc 0.4, lpid 1 (not one of the paper's cases, not checked: t/h: iadrc 6)"
    g = claim_grid([claim("i", "p", False, measured=m), claim("o", "p", True, measured=m2),
                    claim("n", "p", None, measured="mass scenario not run with the IADRC")])
    doc = details_html(g)
    assert [e["text"] for e in by_class(doc, "d-what")] == ["IADRC peak:", "OPI:"]
    items = [e for e in parse(doc) if e["tag"] == "li"]
    assert [e["text"] for e in items] == [
        "torques/phi 12 % (PIDs 175 %; 210 %)", "torques/psi n/a",
        "stopped: iadrc disturbance/torques (tilt_limit at 28.33 s)",
        "s/a: iadrc 0.4, lpid 1",
        "not one of the paper's cases, not checked: t/h: iadrc 6",
        "mass scenario not run with the IADRC"]
    assert [("d-stop" in e["cls"], "d-note" in e["cls"]) for e in items] == [
        (False, False), (False, False), (True, False), (False, False), (False, True),
        (False, False)]
    verdicts = [e["text"] for e in by_class(doc, "d-verdict")]
    assert verdicts == ["✗ did not hold", "✓ held", "– not checked"]


# ---------------------------------------------------------------------------
# Markdown
# ---------------------------------------------------------------------------
def md_cells(table):
    return [[c.strip() for c in line.strip("|").split(" | ")] for line in table.splitlines()]


def test_markdown_grid_marks_keys_and_headers():
    table = grid_markdown(claim_grid(MIXED))
    assert table.endswith("\n")
    rows = md_cells(table)
    assert rows[0] == ["claim of the paper", "`paper`<br>ideal", "`tuned`<br>realistic"]
    assert table.splitlines()[1] == "|---|---|---|"
    assert rows[2] == ["name a · *Sec. 6*", "✅ IADRC 0.5 %", "❌ z overshoot 7 %"]
    assert rows[3] == ["name b · *Sec. 6*", "❌ LPID psi 180 %",
                       "✅ phi: IADRC 12 % vs LPID 175 %"]
    assert rows[4] == ["name c · *Sec. 6*", "➖ not run", "✅ IADRC 0.2°"]
    assert len(rows) == 5


def test_markdown_bare_presets_missing_cells_and_pipes():
    table = grid_markdown(claim_grid([claim("a", "p", True, key="x | y"), claim("b", "q", True)]))
    rows = table.splitlines()
    assert rows[0] == "| claim of the paper | `p` | `q` |"
    assert rows[2] == "| name a · *Sec. 6* | ✅ x \\| y | – |"
    assert rows[3] == "| name b · *Sec. 6* | – | ✅ |"
