"""``claims_markdown``: the README's claims table (the verdict grid) from Claim objects."""

from __future__ import annotations

from iadrc.report.markdown import claims_markdown
from iadrc.study import Claim


def claim(cid, held, key, preset="a", name=None):
    return Claim(id=cid, claim=f"claim {cid}", source="Sec. 6", preset=preset,
                 measured=f"figures: {key}", held=held, key=key, name=name or f"short {cid}")


def cells(table):
    """The table's rows as lists of cells (separator line excluded)."""
    return [[c.strip() for c in line.strip("|").split(" | ")]
            for i, line in enumerate(table.splitlines()) if i != 1]


A = [claim("x", True, "IADRC 1.5 %", "a"), claim("y", False, "LPID 3 %", "a"),
     claim("z", None, "not run", "a")]
B = [claim("x", False, "IADRC 2.5 %", "b"), claim("y", True, "IADRC 0.5 % vs LPID 9 %", "b"),
     claim("z", True, "IADRC 0.1°", "b")]


def test_one_row_per_claim_one_column_per_label_marks_and_key_figures():
    table = claims_markdown({"a": A, "b": B})
    assert table.endswith("\n")
    assert len(table.splitlines()) == 2 + 3
    assert table.splitlines()[1] == "|---|---|---|"
    rows = cells(table)
    assert rows[0] == ["claim of the paper", "`a`", "`b`"]
    assert rows[1] == ["short x · *Sec. 6*", "✅ IADRC 1.5 %", "❌ IADRC 2.5 %"]
    assert rows[2] == ["short y · *Sec. 6*", "❌ LPID 3 %", "✅ IADRC 0.5 % vs LPID 9 %"]
    assert rows[3] == ["short z · *Sec. 6*", "➖ not run", "✅ IADRC 0.1°"]


def test_a_mapping_and_the_flat_list_give_the_same_table():
    assert claims_markdown({"a": A, "b": B}) == claims_markdown(A + B)
    # the columns follow the claims, not the mapping's keys
    assert claims_markdown({"whatever": B, "other": A}) == claims_markdown(B + A)
    assert cells(claims_markdown(B + A))[0] == ["claim of the paper", "`b`", "`a`"]


def test_conditions_go_under_the_preset_and_a_missing_claim_shows_a_dash():
    real = [claim("x", True, "IADRC 3 %", "b/realistic")]
    rows = cells(claims_markdown(A + real))
    assert rows[0] == ["claim of the paper", "`a`<br>ideal", "`b`<br>realistic"]
    assert rows[1][2] == "✅ IADRC 3 %"
    assert rows[2][2] == "–"
    assert rows[3][2] == "–"


def test_pipes_are_escaped_and_the_measured_text_is_not_in_the_table():
    table = claims_markdown([claim("x", True, "a | b", name="n | m")])
    assert "| n \\| m · *Sec. 6* | ✅ a \\| b |" in table
    assert "figures:" not in table
