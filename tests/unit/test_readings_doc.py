"""docs/readings.md stays true to the tree: cited tests exist, cited anchors exist."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "readings.md"


def _test_names() -> set[str]:
    names = set()
    for path in (ROOT / "tests").rglob("test_*.py"):
        names |= set(re.findall(r"^def (test_\w+)", path.read_text(encoding="utf-8"), re.M))
    return names


def test_every_test_the_readings_cite_exists():
    cited = set(re.findall(r"`(test_\w+)`", DOC.read_text(encoding="utf-8")))
    assert len(cited) > 20
    assert sorted(cited - _test_names()) == []


def test_every_reference_to_the_readings_names_an_anchor_of_the_document():
    anchors = set(re.findall(r'<a id="([\w-]+)"></a>', DOC.read_text(encoding="utf-8")))
    assert len(anchors) == 11
    refs = set()
    for path in [*(ROOT / "src").rglob("*.py"), *(ROOT / "src").rglob("*.toml"),
                 *(ROOT / "tests").rglob("*.py"), ROOT / "README.md",
                 *(ROOT / "docs").rglob("*.md")]:
        refs |= set(re.findall(r"readings\.md#([\w-]+)", path.read_text(encoding="utf-8")))
    refs |= set(re.findall(r"to #([\w-]+)", " ".join(
        p.read_text(encoding="utf-8") for p in (ROOT / "src").rglob("*.toml"))))
    assert refs
    assert sorted(refs - anchors) == []
