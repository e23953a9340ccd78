"""``--format mat`` of simulate, reproduce and campaign: the files load back bit for bit.

Each test loads the ``.mat`` with :func:`scipy.io.loadmat` and compares it with
what the command keeps in memory or in its other files (``result.npz``,
``metrics.json``, the run table), on 1 s scenarios and a 6-run campaign.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from scipy.io import loadmat

import iadrc
from iadrc.campaign.replay import replay
from iadrc.campaign.run import run_campaign
from iadrc.campaign.summary import summarise
from iadrc.cli import main
from iadrc.outdir import MANIFEST, OutputFolder
from iadrc.report.reproduce import reproduce
from iadrc.sim import SimResult
from iadrc.study import ROW_KEYS
from iadrc.vocab import STATE_NAMES, STATE_UNITS

#: Two cases of 1 s; the names hold characters MATLAB does not take in a name.
SHORT = {
    "name": "short-one", "description": "two cases of 1 s", "duration": 1.0, "T": 0.01,
    "h": 0.001, "initial": {"z": 1.0}, "reference": {"z": 1.0},
    "case": [{"name": "a-b c", "reference": {"theta": {"type": "steps",
                                                       "steps": [[0.5, 5.0]]}}},
             {"name": "second"}],
}


def _load(path: Path):
    return loadmat(path, squeeze_me=True, struct_as_record=False)


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _text(x) -> str:
    return x if np.size(x) else ""     # loadmat gives '' back as an empty array


def _same(a, b) -> bool:
    return np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)


@pytest.fixture
def short(tmp_path: Path) -> Path:
    p = tmp_path / "short.toml"
    p.write_bytes(tomli_w.dumps(SHORT).encode())
    return p


def test_simulate_mat_holds_each_run_and_its_metrics(tmp_path, short, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = _files(tmp_path)
    out = tmp_path / "out"
    assert main(["simulate", str(short), "--format", "mat", "--out", str(out)]) == 0
    # everything inside --out, result.mat instead of result.csv
    assert _files(tmp_path) - before == {"out"} | {f"out/{n}" for n in
                                                  (MANIFEST, "result.mat", "result.npz",
                                                   "metrics.json")}
    assert "result.mat" in json.loads((out / MANIFEST).read_text())["files"]
    res = SimResult.load_npz(out / "result.npz")
    d = _load(out / "result.mat")
    runs = d["runs"]
    assert len(runs) == 2 == res.n_runs
    rows = json.loads((out / "metrics.json").read_text())["rows"]
    for i, r in enumerate(runs):
        n = res.valid(i).stop
        assert r.case == SHORT["case"][i]["name"]
        assert (r.scenario, r.controller, r.preset, r.conditions) == (
            "short-one", "iadrc", "tuned", "ideal")   # the default preset in the ideal world
        assert np.array_equal(r.t, res.t[:n])
        for name in ("states", "refs", "commands", "disturbances", "signals"):
            assert np.array_equal(getattr(r, name), getattr(res, name)[i, :n]), name
        assert np.array_equal(r.z, -res.states[i, :n, 2])
        assert tuple(r.state_names) == STATE_NAMES
        assert tuple(r.state_units) == STATE_UNITS
        assert list(r.signal_names) == list(res.signal_names)
        assert r.status == "ok"
        assert r.stop_time == res.stop_time[i] == 1.0
        # metrics: one struct per channel, the rows of metrics.json (None is NaN)
        mine = [row for row in rows if row["case"] == r.case]
        assert sorted(r.metrics._fieldnames) == sorted(row["channel"] for row in mine)
        for row in mine:
            m = getattr(r.metrics, row["channel"])
            for k in ("itae", "usqr", "uabs", "opi", "overshoot_pct", "settling_s",
                      "peak_error", "max_coupling", "n_saturated"):
                want = math.nan if row[k] is None else row[k]
                assert _same(getattr(m, k), want), (row["channel"], k)
            assert m.unit == row["unit"]
    prov = d["provenance"]
    assert (prov.tool, prov.iadrc_version, prov.scenario, prov.preset) == (
        "iadrc", iadrc.__version__, "short-one", "tuned")
    assert prov.args.format == "mat"
    assert prov.args.controller == "iadrc"
    # the reading from Python docs/guide/export.md documents: simplify_cells gives dicts and lists
    doc = loadmat(out / "result.mat", simplify_cells=True)
    assert isinstance(doc["runs"], list)
    assert len(doc["runs"]) == 2
    for r, plain in zip(runs, doc["runs"], strict=True):
        assert plain["status"] == r.status
        assert plain["case"] == r.case
        assert plain["metrics"]["phi"]["itae"] == r.metrics.phi.itae
    assert doc["provenance"]["iadrc_version"] == iadrc.__version__
    # the same folder again in CSV: the .mat of the previous run is removed
    assert main(["simulate", str(short), "--out", str(out)]) == 0
    assert (out / "result.csv").is_file()
    assert not (out / "result.mat").exists()
    capsys.readouterr()


def test_simulate_demo_mat_holds_the_realistic_series(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["simulate", "hover", "--duration", "0.5", "--conditions", "realistic",
                 "--format", "mat", "--out", str(out)]) == 0
    res = SimResult.load_npz(out / "result.npz")
    r = _load(out / "result.mat")["runs"]      # one run: squeezed to the struct
    assert (r.case, r.controller, r.conditions) == ("hover", str(res.meta["controller"]),
                                                    "realistic")
    for name in ("states", "commands", "commanded", "rotor_speeds", "measurements"):
        assert np.array_equal(getattr(r, name), getattr(res, name)[0]), name
    assert r.metrics._fieldnames == []
    assert f"wrote {out / 'result.mat'}" in capsys.readouterr().out


def test_reproduce_mat_holds_every_run_the_metrics_and_the_claims(tmp_path, short):
    out = tmp_path / "out"
    rep = reproduce(OutputFolder(out).check(), presets=["paper"], scenarios=[short],
                    conditions=["ideal", "realistic"], figures=False, fmt="mat",
                    command="iadrc reproduce --format mat")
    assert not (out / "data").exists()
    assert (out / "study.mat") in rep.files
    d = _load(out / "study.mat")
    runs = d["runs"]
    jobs = list(rep.study.results.items())
    assert len(runs) == sum(res.n_runs for _, res in jobs) == 2 * 3 * 2
    k = 0
    for (label, scenario, kind), res in jobs:
        for i in range(res.n_runs):
            r = runs[k]
            k += 1
            assert (r.label, r.scenario, r.controller, r.case) == (
                label, scenario, kind, SHORT["case"][i]["name"])
            assert r.conditions == ("realistic" if label.endswith("/realistic") else "ideal")
            n = res.valid(i).stop
            for name in ("states", "refs", "commands", "signals"):
                assert np.array_equal(getattr(r, name), getattr(res, name)[i, :n])
            if res.commanded is None:       # ideal: not recorded, [] in the struct array
                assert r.commanded.size == 0
            else:
                assert np.array_equal(r.commanded, res.commanded[i, :n])
    m = d["metrics"]
    keys = [k for k in ROW_KEYS if k not in ("steps", "events")]
    assert m._fieldnames == keys
    for key in keys:
        col = [math.nan if row[key] is None else row[key] for row in rep.rows]
        got = getattr(m, key)
        if isinstance(col[0], str):
            assert [_text(x) for x in got] == col, key
        else:
            assert _same(np.asarray(got, dtype=float), np.asarray(col, dtype=float)), key
    c = d["claims"]
    assert list(c.id) == [cl.id for cl in rep.claims]
    held = [math.nan if cl.held is None else float(cl.held) for cl in rep.claims]
    assert _same(c.held, held)
    prov = d["provenance"]
    assert prov.tool == "iadrc"
    assert prov.command == "iadrc reproduce --format mat"
    assert prov.conditions_run == "ideal, realistic"


def test_reproduce_command_mat_without_data_keeps_metrics_and_claims(tmp_path, short, capsys,
                                                                    monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = _files(tmp_path)
    assert main(["reproduce", "--scenario", str(short), "--preset", "paper", "--conditions",
                 "ideal", "--no-figures", "--no-data", "--format", "mat", "--out", "out"]) == 0
    assert _files(tmp_path) - before == {"out"} | {f"out/{n}" for n in (
        MANIFEST, "study.mat", "metrics.json", "metrics.csv", "report.html")}
    d = _load(tmp_path / "out" / "study.mat")
    assert "runs" not in d                     # --no-data: no time series
    rows = json.loads((tmp_path / "out" / "metrics.json").read_text())["rows"]
    assert list(d["metrics"].channel) == [r["channel"] for r in rows]
    assert d["provenance"].command.endswith("--no-data --format mat --no-figures")
    capsys.readouterr()


def _campaign(tmp_path: Path, short: Path) -> Path:
    spec = {"name": "tiny-mat", "seed": 2, "scenarios": [str(short.resolve())], "samples": 2,
            "chunk_runs": 3,
            "vary": {"vehicle.m": {"dist": "uniform", "low": 0.9, "high": 1.1,
                                   "relative": True}}}
    p = tmp_path / "camp.toml"
    p.write_bytes(tomli_w.dumps(spec).encode())
    return p


def test_campaign_mat_holds_the_run_table_and_summary_and_resumes(tmp_path, short):
    spec = _campaign(tmp_path, short)
    out = tmp_path / "out"
    res = run_campaign(spec, OutputFolder(out).check(), fmt="mat", progress=False)
    assert (out / "runs.parquet").is_file()   # what replay and the report read
    d = _load(out / "runs.mat")
    table = res.table
    assert list(d["columns"]) == table.column_names
    assert "vehicle.m" in table.column_names
    assert "vehicle_m" in d["runs"]._fieldnames
    assert len(d["runs"]._fieldnames) == len(table.column_names)
    for name, field in zip(table.column_names, d["runs"]._fieldnames, strict=True):
        want = table.column(name).to_numpy(zero_copy_only=False)
        got = getattr(d["runs"], field)
        if want.dtype == object:
            assert list(got) == list(want), name
        elif want.dtype == np.float64:
            assert np.array_equal(got.view(np.int64), want.view(np.int64)), name
        else:
            assert got.dtype == want.dtype, name
            assert np.array_equal(got, want), name
    # the summary: success rates with their Wilson intervals, the quantiles
    ref = summarise(res.plan, table)
    ctl = d["summary"].controllers
    assert [c.label for c in ctl] == list(ref["controllers"])
    for c in ctl:
        r = ref["controllers"][c.label]
        assert (c.runs, c.ok, c.success_rate) == (r["runs"], r["ok"], r["success_rate"])
        assert np.array_equal(c.wilson95, r["wilson95"])
        for metric, qs in r["quantiles"].items():
            for q, v in qs.items():
                got = getattr(getattr(c.quantiles, metric), q)
                assert got == v if v is not None else not math.isfinite(got), (metric, q)
    # again in the same folder: every chunk reused, the same table in runs.mat
    again = run_campaign(spec, OutputFolder(out).check(), fmt="mat", progress=False)
    assert again.chunks_reused == res.plan.n_chunks == 2
    assert again.chunks_run == 0
    d2 = _load(out / "runs.mat")
    assert np.array_equal(d2["runs"].max_tilt_deg.view(np.int64),
                          d["runs"].max_tilt_deg.view(np.int64))
    # and a run replays from the folder, bit-identical to its row
    assert replay(out, 4).mismatched == []


def test_campaign_command_mat_writes_inside_out(tmp_path, short, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = _campaign(tmp_path, short)
    before = _files(tmp_path)
    assert main(["campaign", str(spec), "--format", "mat", "--out", "out", "--quiet"]) == 0
    new = _files(tmp_path) - before
    assert new
    assert all(p == "out" or p.startswith("out/") for p in new)
    assert {"out/runs.mat", "out/runs.parquet", "out/summary.json"} <= new
    assert not any(p.endswith(".part") for p in new)
    assert "wrote out/runs.parquet, out/runs.mat, out/summary.json" in capsys.readouterr().out
