"""Campaigns end to end: chunking, resume after an interruption or a kill, replay, Dask.

Every comparison is between two independent executions (different chunking,
a killed and resumed run against an uninterrupted one, a single replayed run
against its batch, a Dask cluster against this process), all required to be
bit-identical.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import iadrc.campaign.plan as plan_mod
from iadrc.campaign import CampaignSpec, make_plan
from iadrc.campaign.replay import replay
from iadrc.campaign.run import read_table, run_campaign, table_meta
from iadrc.errors import ConfigError
from iadrc.outdir import OutputFolder

SPEC = {
    "name": "tiny",
    "seed": 4,
    "scenarios": ["disturbance-roll-pitch"],
    "samples": 3,
    "sampler": "lhs",
    "chunk_runs": 3,
    "vary": {"vehicle.m": {"dist": "uniform", "low": 0.7, "high": 1.3, "relative": True},
             "sensors.noise_scale": {"dist": "lognormal", "median": 1.0, "sigma": 0.3}},
    "grid": {"vehicle.tau": {"values": [0.01, 0.06]}},
}


def _spec(tmp_path: Path, **change) -> Path:
    import tomli_w

    p = tmp_path / f"spec-{len(list(tmp_path.glob('spec-*')))}.toml"
    p.write_bytes(tomli_w.dumps({**SPEC, **change}).encode())
    return p


def same_table(a, b) -> bool:
    """Bit-identical tables: same columns, same bits in every float (NaN included)."""
    if a.column_names != b.column_names or a.num_rows != b.num_rows:
        return False
    for c in a.column_names:
        x = a.column(c).to_numpy(zero_copy_only=False)
        y = b.column(c).to_numpy(zero_copy_only=False)
        if x.dtype == np.float64:
            if not np.array_equal(x.view(np.int64), y.view(np.int64)):
                return False
        elif not np.array_equal(x, y):
            return False
    return True


def _run(spec, out: Path, **kw):
    return run_campaign(spec, OutputFolder(out).check(), progress=False, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ref")
    spec = _spec(tmp)
    res = _run(spec, tmp / "out")
    return spec, tmp / "out", res


def test_runs_statuses_and_provenance(reference):
    spec, out, res = reference
    t = res.table
    assert t.num_rows == res.plan.n_runs == 2 * 3 * 3
    assert sorted(set(t.column("controller").to_pylist())) == ["iadrc", "lpid", "nlpid"]
    assert list(t.column("run").to_pylist()) == list(range(t.num_rows))
    meta = table_meta(pq.read_table(out / "runs.parquet"))
    assert meta["digest"] == res.plan.digest
    assert meta["seed"] == 4
    assert meta["runs"] == 18
    assert "iadrc_version" in meta
    # every controller of a draw met the same noise; the slow-motor cell is a different world
    ids = t.column("run_id").to_numpy().reshape(-1, 3)
    assert np.all(ids == ids[:, :1])
    stop = t.column("stop_time").to_numpy()
    status = np.array(t.column("status").to_pylist())
    assert np.all((status == "ok") == (stop == 50.0))


def test_chunking_does_not_change_a_row(reference, tmp_path):
    _, _, res = reference
    other = _run(_spec(tmp_path, chunk_runs=1000), tmp_path / "one-chunk")
    assert other.plan.n_chunks == 1
    assert res.plan.n_chunks == 6
    assert same_table(other.table, res.table)


def test_interrupted_then_resumed_equals_uninterrupted(reference, tmp_path, monkeypatch):
    spec, _, res = reference
    real = plan_mod.run_chunk
    calls = []

    def stop_at_third(plan, c):
        calls.append(c)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(plan, c)

    monkeypatch.setattr("iadrc.campaign.run.run_chunk", stop_at_third)
    part = _run(spec, tmp_path / "out")
    assert part.interrupted
    assert part.chunks_run == 2
    assert len(list((tmp_path / "out" / "chunks").glob("chunk-*.parquet"))) == 2
    assert not (tmp_path / "out" / "runs.parquet").exists()
    monkeypatch.setattr("iadrc.campaign.run.run_chunk", real)
    again = _run(spec, tmp_path / "out")
    assert (again.chunks_reused, again.chunks_run) == (2, 4)
    assert same_table(again.table, res.table)


def test_killed_process_resumes_to_the_same_table(reference, tmp_path):
    spec, _, res = reference
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    exe = str(Path(sys.executable).parent / "iadrc")
    cmd = [exe, "campaign", str(spec), "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    chunks = out / "chunks"
    deadline = time.monotonic() + 240
    while (time.monotonic() < deadline and proc.poll() is None
           and len(list(chunks.glob("chunk-*.parquet"))) < 2):
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = len(list(chunks.glob("chunk-*.parquet")))
    assert 2 <= kept < 6, "the kill came too late to test a resume"
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert f"({kept} reused)" in done.stdout
    assert same_table(read_table(out / "runs.parquet"), res.table)
    assert not list(out.rglob(".*.part"))


def test_replay_is_bit_identical_and_a_changed_row_is_noticed(reference, tmp_path):
    _, out, res = reference
    for run in (0, 7, 17):
        rep = replay(out, run)
        assert rep.mismatched == [], rep.mismatched
        assert rep.replayed["status"] == res.table.column("status")[run].as_py()
        assert rep.result.n_runs == 1
        assert rep.result.states.shape[1] == 5001
    with pytest.raises(ConfigError, match="RUN"):
        replay(out, 18)
    # a tampered table is noticed column by column
    import pyarrow as pa
    t = pq.read_table(out / "runs.parquet")
    col = t.column("max_tilt_deg").to_numpy().copy()
    col[7] += 1e-12
    t2 = t.set_column(t.column_names.index("max_tilt_deg"), "max_tilt_deg", pa.array(col))
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "campaign.toml").write_bytes((out / "campaign.toml").read_bytes())
    pq.write_table(t2, bad / "runs.parquet")
    assert replay(bad, 7).mismatched == ["max_tilt_deg"]


def test_a_coarse_campaign_step_replays_exactly_and_stays_near_the_fine_one(reference, tmp_path):
    """``h = T``: the runs replay bit for bit from the saved campaign file, and the
    IADRC's runs keep their statuses with peak errors within 1 % of the scenario's
    h = 1 ms (measured: at most 0.17 % over 300 runs). The PIDs amplify any
    rounding-level change and are on the edge here: with 60 ms motors an LPID run
    that hits the ground at h = 1 ms flies at h = T, so they are not pinned."""
    _, _, fine = reference
    res = _run(_spec(tmp_path, h=0.01), tmp_path / "coarse")
    assert res.plan.scenarios[0].h == 0.01
    for run in (0, 13):
        assert replay(tmp_path / "coarse", run).mismatched == []
    status = np.array(res.table.column("status").to_pylist())
    fine_status = np.array(fine.table.column("status").to_pylist())
    kind = np.array(res.table.column("controller").to_pylist())
    assert np.array_equal(status[kind == "iadrc"], fine_status[kind == "iadrc"])
    iadrc = (kind == "iadrc") & (status == "ok")
    assert iadrc.sum() >= 3
    for c in ("peak_error_phi", "peak_error_theta", "peak_error_z"):
        a = res.table.column(c).to_numpy()[iadrc]
        b = fine.table.column(c).to_numpy()[iadrc]
        np.testing.assert_allclose(a, b, rtol=1e-2)
        assert not np.array_equal(a, b)          # a different integration, not the same runs


def test_csv_format_holds_the_same_numbers(reference, tmp_path):
    spec, _, res = reference
    other = _run(spec, tmp_path / "csv", fmt="csv")
    t = read_table(tmp_path / "csv" / "runs.csv")
    assert t.num_rows == res.table.num_rows
    for c in ("stop_time", "max_tilt_deg", "peak_error_phi", "vehicle.m"):
        assert np.array_equal(t.column(c).to_numpy(), res.table.column(c).to_numpy()), c
    assert same_table(other.table, res.table)


def test_a_failed_run_replays_from_a_csv_folder_and_its_digest_is_checked(reference, tmp_path):
    """A CSV holds a stopped run's ITAE as ``nan``: read back as the number NaN (not a
    missing value), the replay of a failed run matches its row; and a CSV folder's
    campaign digest (from its chunks) is checked as a Parquet table's is."""
    import json
    import shutil

    spec, _, res = reference
    _run(spec, tmp_path / "csv", fmt="csv")
    status = np.array(res.table.column("status").to_pylist())
    failed = np.flatnonzero(status != "ok")
    assert failed.size, "the reference campaign has no failed run to replay"
    run = int(res.table.column("run").to_numpy()[failed[0]])
    rep = replay(tmp_path / "csv", run)
    assert rep.mismatched == [], rep.mismatched
    assert rep.replayed["status"] != "ok"
    assert np.isnan(rep.replayed["itae_phi"])
    assert np.isnan(rep.row["itae_phi"])
    # a CSV's provenance is the manifest the finished run wrote after it: another
    # campaign's is refused by digest, an unfinished run's (or none) as no provenance
    from iadrc.outdir import MANIFEST

    shutil.copytree(tmp_path / "csv", tmp_path / "other")
    manifest = tmp_path / "other" / MANIFEST
    doc = json.loads(manifest.read_text())
    assert doc["complete"] is True
    manifest.write_text(json.dumps({**doc, "digest": "0" * 64}))
    with pytest.raises(ConfigError, match="unchanged"):
        replay(tmp_path / "other", run)
    for broken in ({**doc, "complete": False}, [1, 2]):
        manifest.write_text(json.dumps(broken))
        with pytest.raises(ConfigError, match="provenance"):
            replay(tmp_path / "other", run)
    manifest.write_text("{not json")
    with pytest.raises(ConfigError, match="provenance"):
        replay(tmp_path / "other", run)


def test_chunks_of_other_iadrc_code_are_flown_again_and_not_replayed(reference, tmp_path):
    """A fix between two commits may change a chunk's rows, and the version names no
    commit: a resume reuses only chunks of this code (version and source hash), a
    replay of other code's table is refused with both named, and a chunk whose
    provenance is not JSON is flown again, not a crash."""
    import json
    import re
    import shutil

    from iadrc._jitcache import code_stamp

    spec, out, res = reference
    assert table_meta(res.table)["iadrc_code"] == code_stamp()
    shutil.copytree(out, tmp_path / "old")
    other = code_stamp().split("+")[0] + "+" + "0" * 16
    for name in ("chunks/chunk-00002.parquet", "runs.parquet"):
        path = tmp_path / "old" / name
        t = pq.read_table(path)
        meta = {**table_meta(t), "iadrc_code": other}
        pq.write_table(t.replace_schema_metadata({b"iadrc": json.dumps(meta).encode()}), path)
    bad = tmp_path / "old" / "chunks" / "chunk-00004.parquet"
    t = pq.read_table(bad)
    pq.write_table(t.replace_schema_metadata({b"iadrc": b"{bad"}), bad)
    with pytest.raises(ConfigError, match=re.escape(f"this iadrc ({code_stamp()}") + ".*"
                       + re.escape(other)):
        replay(tmp_path / "old", 0)
    again = _run(spec, tmp_path / "old")
    assert (again.chunks_reused, again.chunks_run) == (4, 2)
    assert same_table(again.table, res.table)
    assert replay(tmp_path / "old", 0).mismatched == []


def test_a_worker_without_this_iadrc_code_is_refused_before_any_chunk_is_sent():
    from iadrc._jitcache import code_stamp
    from iadrc.executor import _check_workers

    class Client:                     # the two calls the check makes of a dask Client
        class scheduler:
            address = "tcp://cluster:8786"

        def __init__(self, versions):
            self.versions = versions

        def run(self, fn):
            if isinstance(self.versions, Exception):
                raise self.versions
            return self.versions

    _check_workers(Client({"w1": code_stamp(), "w2": code_stamp()}))
    with pytest.raises(ConfigError, match=r"scheduler.*w2.*0\.0\.1\+abc"):
        _check_workers(Client({"w1": code_stamp(), "w2": "0.0.1+abc"}))
    with pytest.raises(ConfigError, match="import iadrc"):
        _check_workers(Client(ModuleNotFoundError("No module named 'iadrc'")))


def test_dask_local_cluster_equals_local_run(reference):
    distributed = pytest.importorskip("distributed", reason="the dask extra is not installed")
    spec, _, res = reference
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            on_dask = _run(spec, Path(d) / "out", scheduler=client)
            assert on_dask.where == cluster.scheduler_address
            workers = set(client.run(os.getpid).values())
    assert same_table(on_dask.table, res.table)
    assert len(workers) == 2
    assert os.getpid() not in workers


def test_unreachable_scheduler_is_a_config_error(reference, tmp_path):
    pytest.importorskip("distributed", reason="the dask extra is not installed")
    spec, _, _ = reference
    with pytest.raises(ConfigError, match="scheduler"):
        _run(spec, tmp_path / "x", scheduler="tcp://127.0.0.1:1")


def test_plan_is_the_same_from_the_saved_campaign_file(reference):
    from iadrc.io import read_toml
    _, out, res = reference
    saved = CampaignSpec.from_dict(read_toml(out / "campaign.toml", "campaign"),
                                   path=str(out / "campaign.toml"))
    assert make_plan(saved).digest == res.plan.digest


def test_ctrl_c_ends_a_campaign_promptly_and_keeps_its_chunks(tmp_path):
    spec = _spec(tmp_path, samples=20)      # 40 chunks: the interrupt lands among them
    out = tmp_path / "sigint"
    exe = str(Path(sys.executable).parent / "iadrc")
    cmd = [exe, "campaign", str(spec), "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    chunks = out / "chunks"
    deadline = time.monotonic() + 240
    while (time.monotonic() < deadline and proc.poll() is None
           and not list(chunks.glob("chunk-*.parquet"))):
        time.sleep(0.02)
    assert proc.poll() is None, "the campaign ended before it could be interrupted"
    at_signal = len(list(chunks.glob("chunk-*.parquet")))
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=600)     # a hang guard, not the limit
    finally:
        if proc.poll() is None:  # pragma: no cover - only on failure
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert "run the same command again" in err
    assert not (out / "runs.parquet").exists()
    assert not list(out.rglob(".*.part"))
    kept = len(list(chunks.glob("chunk-*.parquet")))
    # the work after the signal, counted (not timed): chunks run one after the other, and
    # the one in flight is abandoned when its compiled window ends; only a chunk being
    # written as the signal was sent (after the count above) may still be kept
    assert 1 <= at_signal <= kept <= at_signal + 1 < 40, (at_signal, kept)
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"({kept} reused)" in again.stdout
    whole = _run(spec, tmp_path / "whole")
    assert same_table(read_table(out / "runs.parquet"), whole.table)


def test_replay_command_with_a_relative_scenario_path_plots_and_notices_edits(tmp_path,
                                                                              monkeypatch):
    """A campaign naming its scenario by a path relative to the file replays from the CLI
    (figure written), and an in-place edit of that scenario is noticed (its text counts)."""
    from iadrc.cli import main

    text = (Path(plan_mod.__file__).parents[1] / "scenarios/disturbance-roll-pitch.toml"
            ).read_text()
    short = text.replace("duration = 50.0", "duration = 1.0").replace(
        "start = 10.0", "start = 0.3").replace("start = 25.0", "start = 0.6")
    assert short != text
    (tmp_path / "short.toml").write_text(short)
    spec = _spec(tmp_path, scenarios=["short.toml"], grid={}, samples=2, controllers=["iadrc"])
    monkeypatch.chdir(tmp_path)
    assert main(["campaign", str(spec), "--out", "out", "--quiet"]) == 0
    assert main(["campaign", "replay", "out", "1"]) == 0
    assert (tmp_path / "out/replay-1/run.png").stat().st_size > 10_000
    (tmp_path / "short.toml").write_text(short.replace("value = 0.5", "value = 0.4"))
    assert main(["campaign", "replay", "out", "1", "--out", "again"]) == 2


def test_a_campaign_that_scores_no_angle_has_no_attitude_figures_and_aligned_tables(tmp_path,
                                                                                    capsys):
    """A scenario scoring z only: no attitude CDF or p90 map (they would be empty or all
    "failed"), no attitude column in the summary, and the summary table's header
    has one column per cell of its rows."""
    import re

    from iadrc.campaign.report import write_report
    from iadrc.io import packaged_files

    src = packaged_files("iadrc.scenarios")["disturbance-roll-pitch"].read_text()
    (tmp_path / "z.toml").write_text(
        src.replace('name = "disturbance-roll-pitch"', 'name = "z-only"').replace(
            "position_loop = false", 'position_loop = false\nchannels = ["z"]'))
    spec = _spec(tmp_path, scenarios=[str(tmp_path / "z.toml")], h=0.01, samples=2,
                 controllers=["iadrc", "lpid"])
    res = run_campaign(spec, OutputFolder(tmp_path / "out").check(), progress=False,
                       report=write_report)
    figs = sorted(p.name for p in (tmp_path / "out" / "figures").glob("*.png"))
    # no attitude figures (ecdf, p90 map); the effect of the drawn mass and noise is plotted
    assert figs == ["map-success.png", "parameters.png", "success.png"]
    assert not [c for c in res.table.column_names if c.endswith(("_phi", "_theta", "_psi"))]
    html = (tmp_path / "out" / "report.html").read_text()
    table = re.search(r"<table class='summary' id='summary-table'>(.*?)</table>", html, re.S)
    assert table is not None
    head, body = table.group(1).split("</thead>")
    assert "roll/pitch" not in head
    assert "heading" not in head
    assert "max tilt (deg)" in head
    assert "z (m)" in head
    sub = head.split("<tr>")[-1]
    row = body.split("<tr class='controller'>")[1]
    assert 4 + sub.count("<th>") == row.count("<td")
    assert "roll/pitch error" not in html.split("How to read")[1].split("</p>")[0]
    # the command's summary lines: no attitude quantile to print (its chunks are reused)
    from iadrc.cli import main

    assert main(["campaign", str(spec), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert f"({res.plan.n_chunks} reused)" in printed
    assert "iadrc:robust: ok " in printed
    assert "attitude" not in printed
