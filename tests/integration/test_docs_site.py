"""The documentation site builds: ``mkdocs build --strict`` over docs/ and the docstrings.

Strict mode turns every warning into a failure: a page missing from the nav, a link
to a page or an ``#anchor`` that does not exist (``validation`` in mkdocs.yml), a
snippet whose file is gone, and a docstring mkdocstrings cannot parse.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

pytest.importorskip("mkdocs", reason="mkdocs is not installed (the 'test' extra)")
pytest.importorskip("mkdocstrings", reason="mkdocstrings is not installed (the 'test' extra)")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return out


def test_every_page_of_the_nav_is_built(site):
    for page in ("index.html", "results/index.html", "reference/index.html",
                 "readings/index.html", "design/index.html", "performance/index.html",
                 "architecture/index.html", "developing/index.html",
                 *(f"guide/{name}/index.html" for name in (
                     "cli", "scenarios", "presets-vehicles-conditions", "tuning", "campaigns",
                     "python", "export", "interop"))):
        assert (site / page).is_file(), page


def test_the_reference_renders_the_docstrings(site):
    html = (site / "reference" / "index.html").read_text(encoding="utf-8")
    assert 'id="iadrc.sim.simulate.simulate"' in html
    assert "Simulate one or many sampled-data closed loops" in html   # simulate's summary
    for name in ("iadrc.control.builder.build_controller", "iadrc.control.stepper.make_controller",
                 "iadrc.sim.result.SimResult", "iadrc.presets.load_preset",
                 "iadrc.conditions.load_vehicle", "iadrc.conditions.load_conditions",
                 "iadrc.design.design"):
        assert f'id="{name}"' in html, name


def test_the_results_page_shows_the_readmes_claims_table(site):
    """docs/results.md includes the README's generated table (a snippet), not a copy."""
    html = (site / "results" / "index.html").read_text(encoding="utf-8")
    assert "claim of the paper" in html
    assert "Lowest OPI in every case" in html


def test_the_pages_find_their_figures(site):
    shown = set()
    for page in site.rglob("*.html"):
        html = page.read_text(encoding="utf-8")
        for src in re.findall(r'<(?:img[^>]+src|a[^>]+href)="([^"#]+\.png)"', html):
            assert (page.parent / src).resolve().is_file(), (page, src)
            shown.add((page.parent / src).resolve().name)
    # every figure kept in docs/ is shown (or linked) from some page
    assert shown == {p.name for p in (ROOT / "docs").glob("*.png")}


def test_the_readmes_relative_links_resolve():
    """The README is read outside the site (a repository's front page): its links to
    files are checked here, its links into the readings by test_readings_doc."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)#\s]+)(?:#[\w-]+)?\)", text)
    local = [x for x in links if "://" not in x]
    assert len(local) > 10
    assert sorted(x for x in local if not (ROOT / x).exists()) == []
