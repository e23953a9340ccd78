"""The campaign report: its files, the summary against the run table, the HTML, the maps.

Three tiny campaigns (run once for the module, about 60 runs in all): a 2 x 2
grid with cells that crash (a thrust-to-weight ratio of 1.05, a motor time
constant of 0.2 s), a 1-axis grid, and one without a grid that varies the
sensor noise mildly.
"""

from __future__ import annotations

import base64
import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from iadrc.campaign.plan import make_plan
from iadrc.campaign.report import write_report
from iadrc.campaign.run import run_campaign
from iadrc.campaign.spec import load_campaign
from iadrc.campaign.summary import N_WORST, controller_label, map_arrays
from iadrc.outdir import MANIFEST, OutputFolder
from iadrc.report.figures import LABELS

KINDS = ("iadrc", "lpid", "nlpid")

_COMMON = """
seed = 3
scenarios = ["disturbance-roll-pitch"]
controllers = ["iadrc", "lpid", "nlpid"]
presets = ["robust"]
conditions = "realistic"
samples = 2
sampler = "random"
chunk_runs = 9
"""

SPECS = {
    "grid2": 'name = "grid2"\ndescription = "a <b>2 x 2</b> map & crashes"\n' + _COMMON + """
[vary]
"vehicle.m" = { dist = "uniform", low = 0.9, high = 1.1, relative = true }
[grid]
"vehicle.tau" = { values = [0.01, 0.2] }
"vehicle.thrust_to_weight" = { values = [1.05, 3.0] }
""",
    "grid1": 'name = "grid1"\n' + _COMMON + """
[grid]
"vehicle.thrust_to_weight" = { values = [1.05, 3.0] }
""",
    "nogrid": 'name = "nogrid"\n' + _COMMON.replace("samples = 2", "samples = 4") + """
[vary]
"sensors.noise_scale" = { dist = "uniform", low = 0.8, high = 1.2 }
"vehicle.c_quad" = 0.0075
""",
}


class _Page(HTMLParser):
    """The embedded images and the summary table's rows (cell texts) of a report."""

    def __init__(self) -> None:
        super().__init__()
        self.images: list[bytes] = []
        self.rows: list[list[str]] = []
        self._in_summary = False
        self._row: list[str] | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "img":
            src = a.get("src") or ""
            assert src.startswith("data:image/png;base64,")
            self.images.append(base64.b64decode(src.split(",", 1)[1]))
        elif tag == "table" and a.get("id") == "summary-table":
            self._in_summary = True
        elif tag == "tr" and self._in_summary and a.get("class") == "controller":
            self._row = []
        elif tag == "td" and self._row is not None:
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag == "td" and self._cell is not None and self._row is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None
        elif tag == "table":
            self._in_summary = False

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


class _WorstRows(HTMLParser):
    """The body rows (cell texts) of the report's "Worst runs" table."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[list[str]] = []
        self._after_heading = False
        self._in_table = False
        self._row: list[str] | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "h2":
            self._after_heading = dict(attrs).get("id") == "worst"
        elif tag == "tbody" and self._after_heading:
            self._in_table = True
        elif tag == "tr" and self._in_table:
            self._row = []
        elif tag == "td" and self._row is not None:
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag == "td" and self._cell is not None and self._row is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None
        elif tag == "table" and self._in_table:
            self._in_table = self._after_heading = False

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)


@pytest.fixture(scope="module")
def campaigns(tmp_path_factory):
    root = tmp_path_factory.mktemp("campaign-report")
    out = {}
    for name, text in SPECS.items():
        spec = root / f"{name}.toml"
        spec.write_text(text)
        folder = OutputFolder(root / f"out-{name}").check()
        res = run_campaign(spec, folder, progress=False, report=write_report)
        assert not res.interrupted
        out[name] = (res, folder.root)
    return out


def _share_ok(table, kind: str) -> tuple[int, int]:
    rows = [r for r in table.select(["controller", "status"]).to_pylist()
            if r["controller"] == kind]
    return sum(r["status"] == "ok" for r in rows), len(rows)


@pytest.mark.parametrize("name", list(SPECS))
def test_files_written_and_in_the_manifest(campaigns, name):
    res, root = campaigns[name]
    manifest = json.loads((root / MANIFEST).read_text())["files"]
    rel = {str(Path(f).relative_to(root)) for f in res.files}
    expected = {"summary.json", "report.html", "figures/success.png", "figures/ecdf.png"}
    if name.startswith("grid"):
        expected |= {"figures/map-success.png", "figures/map-p90.png"}
    # the effect of each parameter drawn at random, with a grid too (grid2 draws the mass)
    drawn = name in ("grid2", "nogrid")
    if drawn:
        expected.add("figures/parameters.png")
    assert expected <= rel
    assert ("figures/parameters.png" in rel) == drawn
    assert {p for p in rel if p.startswith("figures/")} == {
        str(p.relative_to(root)) for p in (root / "figures").glob("*.png")}
    for f in rel:
        assert (root / f).is_file(), f
        assert (root / f).stat().st_size > 0, f
        assert f in manifest, f


@pytest.mark.parametrize("name", list(SPECS))
def test_summary_success_rates_match_the_table(campaigns, name):
    res, root = campaigns[name]
    summary = json.loads((root / "summary.json").read_text())
    assert summary["runs"] == res.table.num_rows == res.plan.n_runs
    assert set(summary["controllers"]) == {controller_label(k, "robust") for k in KINDS}
    for k in KINDS:
        ok, n = _share_ok(res.table, k)
        c = summary["controllers"][controller_label(k, "robust")]
        assert (c["ok"], c["runs"]) == (ok, n)
        assert c["success_rate"] == pytest.approx(ok / n)
        lo, hi = c["wilson95"]
        assert lo <= ok / n <= hi


@pytest.mark.parametrize("name", list(SPECS))
def test_html_rows_images_and_escaping(campaigns, name):
    res, root = campaigns[name]
    text = (root / "report.html").read_text(encoding="utf-8")
    page = _Page()
    page.feed(text)
    # one summary row per controller, in the campaign's order, with its counts
    assert [r[0] for r in page.rows] == [LABELS[k] for k in KINDS]
    for row, k in zip(page.rows, KINDS, strict=True):
        ok, n = _share_ok(res.table, k)
        assert row[1:3] == [str(n), str(ok)]
    # every PNG written is embedded once, byte for byte
    pngs = sorted((root / "figures").glob("*.png"))
    assert len(page.images) == len(pngs) >= 3
    assert sorted(page.images) == sorted(p.read_bytes() for p in pngs)
    # the replay command of a worst run names the output folder
    summary = json.loads((root / "summary.json").read_text())
    worst = summary["controllers"]["iadrc:robust"]["worst"][0]["run"]
    assert f"iadrc campaign replay {root} {worst}" in text
    if name == "grid2":   # the description is escaped, not markup
        assert "a &lt;b&gt;2 x 2&lt;/b&gt; map &amp; crashes" in text
        assert "<b>2 x 2</b>" not in text


@pytest.mark.parametrize("name", list(SPECS))
def test_worst_runs_listed_worst_first_in_the_summary_and_the_report(campaigns, name):
    """Per controller, the first N_WORST runs of the run table by the documented key
    (failed first, earliest stop first, then the largest tilt), in that order, in
    ``summary.json`` and in the report's table; checked against Python's sort."""
    res, root = campaigns[name]
    summary = json.loads((root / "summary.json").read_text())
    page = _WorstRows()
    page.feed((root / "report.html").read_text(encoding="utf-8"))
    rows = res.table.select(["run", "controller", "status", "stop_time",
                             "max_tilt_deg"]).to_pylist()
    failed_first = 0
    listed = []
    for k in KINDS:
        mine = [r for r in rows if r["controller"] == k]
        want = sorted(mine, key=lambda r: (r["status"] == "ok", r["stop_time"],
                                           -r["max_tilt_deg"]))[:N_WORST]
        got = summary["controllers"][controller_label(k, "robust")]["worst"]
        assert [w["run"] for w in got] == [r["run"] for r in want], k
        listed += [[LABELS[k], str(r["run"]), r["status"]] for r in want]
        failed_first += want[0]["status"] != "ok"
        # worst first: the key never decreases down the list
        keys = [(w["status"] == "ok", w["stop_time"], -w["max_tilt_deg"]) for w in got]
        assert keys == sorted(keys), k
    assert [r[:3] for r in page.rows] == listed
    if name.startswith("grid"):       # its crashing cells: the list starts with a failure
        assert failed_first == len(KINDS)
    else:                             # it flies: ordered by tilt alone, which differs
        assert len({r["max_tilt_deg"] for r in rows}) == len(rows)


def test_failed_quantiles_shown_when_a_controller_fails_often(campaigns):
    seen_failing = 0
    for name in SPECS:
        res, root = campaigns[name]
        page = _Page()
        page.feed((root / "report.html").read_text(encoding="utf-8"))
        for row, k in zip(page.rows, KINDS, strict=True):
            ok, n = _share_ok(res.table, k)
            p90_attitude = row[5]   # controller, runs, ok, success, then p50 p90 p99 of attitude
            if (n - ok) / n > 0.1 + 1 / n:
                seen_failing += 1
                assert p90_attitude == "failed", (name, k)
            if ok == n:
                assert "failed" not in row, (name, k)
                assert float(p90_attitude) > 0
    assert seen_failing >= 3        # the crashing cells make every controller fail often


@pytest.mark.parametrize("name", list(SPECS))
def test_map_arrays_have_the_grid_shape(campaigns, name):
    res, _ = campaigns[name]
    plan = make_plan(load_campaign(res.plan.spec))
    with np.errstate(invalid="ignore"):
        maps = map_arrays(plan, res.table)
    if not plan.spec.grid:
        assert maps == {}
        return
    shape = tuple(len(a.values) for a in plan.spec.grid)
    cols = res.table.select(["controller", "cell", "status"]).to_pylist()
    for k in KINDS:
        m = maps[controller_label(k, "robust")]
        assert m["success"].shape == m["p90"].shape == shape
        for c in range(int(np.prod(shape))):
            mine = [r["status"] == "ok" for r in cols if r["controller"] == k and r["cell"] == c]
            assert m["success"].flat[c] == pytest.approx(np.mean(mine))
            if np.mean(mine) < 0.9:      # more than 10 % failed: no finite p90
                assert not np.isfinite(m["p90"].flat[c])
    # the crashing cells exist: some cell fails, some cell flies
    succ = np.stack([m["success"] for m in maps.values()])
    assert succ.min() < 0.5 < succ.max()
