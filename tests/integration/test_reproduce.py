"""The study pipeline: every scenario with every controller, metric rows, claims, the report."""

import base64
import csv
import json
import math
import re
import zlib

import numpy as np
import pytest

from iadrc import QuadrotorParams
from iadrc.cli import main
from iadrc.presets import list_presets, load_preset
from iadrc.report import reproduce
from iadrc.report.markdown import CLAIMS_TABLE_END, CLAIMS_TABLE_START, claims_markdown
from iadrc.scenarios import load_scenario, scenario_names
from iadrc.sim import STATUS_NAMES
from iadrc.sim.signals import output, reference, total_disturbance
from iadrc.study import (
    KINDS,
    ROW_KEYS,
    Claim,
    evaluate_claims,
    metric_rows,
    run_study,
)

PRESET = "tuned" if "tuned" in [n for n, _ in list_presets()] else "paper"

MINI_STEPS = """
description = "mini: roll step and a torque step"
duration = 4.0
T = 0.01
h = 0.001
[initial]
z = 1.0
[reference]
z = 1.0
phi = { type = "steps", steps = [[0.5, 10.0]] }
[schedule]
disturbance = [{ channel = "tau_wy", start = 2.0, value = 0.1 }]
[[case]]
name = "one"
[[case]]
name = "two"
reference = { psi = 5.0 }
"""

MINI_HELIX = """
description = "mini: helix through the position loop"
duration = 3.0
T = 0.01
h = 0.001
position_loop = true
[initial]
x = 1.0
z = 1.0
[reference]
x = { type = "sine", amplitude = 1.0, period = 10.0, phase = 90.0 }
y = { type = "sine", amplitude = 1.0, period = 10.0 }
z = { type = "ramp", initial = 1.0, slope = 0.1 }
[[case]]
name = "helix"
"""


#: Runs of PRESET that stop, (scenario, case, kind) -> (status, stop time in s); every
#: other run ends "ok" (the tuned preset runs every case to the end).
EXPECTED_STOPS = {} if PRESET == "tuned" else {
    ("disturbance", "torques", "iadrc"): ("tilt_limit", 28.33),
    ("decoupling", "theta", "iadrc"): ("tilt_limit", 9.21),
    ("trajectory", "helix", "iadrc"): ("tilt_limit", 7.03),
}


@pytest.fixture(scope="module")
def study():
    return run_study(scenario_names(), [PRESET])


@pytest.fixture(scope="module")
def rows(study):
    return metric_rows(study)


def test_every_scenario_runs_with_every_controller(study):
    for name in scenario_names():
        sc = load_scenario(name)
        for kind in KINDS:
            res = study.result(PRESET, name, kind)
            assert res.n_runs == sc.n_cases
            assert res.meta["controller_kind"] == kind
            assert res.meta["scenario"] == name
            for i in range(res.n_runs):
                case = sc.case_names[i]
                want = EXPECTED_STOPS.get((name, case, kind))
                n = int(res.n_valid[i])
                assert np.all(np.isfinite(res.states[i, :n]))
                if want is None:
                    assert res.status_name(i) == "ok", (name, case, kind)
                    assert n == res.t.shape[0]
                else:
                    status, t_stop = want
                    assert STATUS_NAMES[res.status[i]] == status, (name, case, kind)
                    assert res.stop_time[i] == pytest.approx(t_stop, abs=0.05)
                    assert n < res.t.shape[0]
                    assert np.all(np.isnan(res.states[i, n:]))
            # the batch split kept each case's own reference
            np.testing.assert_allclose(reference(res, "z")[:, 0], sc.references()[:, 0, 2])


def test_metric_rows_keys_and_json(study, rows):
    n_expected = sum(load_scenario(s).n_cases * len(load_scenario(s).channels)
                     for s in scenario_names()) * len(KINDS)
    assert len(rows) == n_expected
    for r in rows:
        assert set(ROW_KEYS) <= set(r)
        for k in ("itae", "usqr", "uabs", "opi", "peak_error", "peak_error_pct",
                  "max_coupling", "overshoot_pct", "settling_s"):
            assert r[k] is None or (isinstance(r[k], float) and math.isfinite(r[k]))
    json.dumps(rows, allow_nan=False)


def _row(rows, **kw):
    got = [r for r in rows if all(r[k] == v for k, v in kw.items())]
    assert len(got) == 1, kw
    return got[0]


def test_metric_rows_follow_the_definitions(study, rows):
    # tracking z: five eq. (29) steps, LPID settles each one (Table 4 z gains work)
    r = _row(rows, scenario="tracking", case="z", controller="lpid", channel="z")
    assert r["n_steps"] == 5
    assert r["settled"] is True
    assert 0 < r["settling_s"] < 10
    assert [s["after"] for s in r["steps"]] == [1, 6, 16, 9, 1]
    # mass: the peak is measured from the mass change on, in % of the 1 m setpoint
    res = study.result(PRESET, "mass", "lpid")
    t = res.t
    e = reference(res, "z")[0] - output(res, "z")[0]
    peak = float(np.max(np.abs(e[t >= 25.0])))
    r = _row(rows, scenario="mass", controller="lpid", channel="z")
    assert r["peak_error"] == pytest.approx(peak)
    assert r["peak_error_pct"] == pytest.approx(100 * peak / 1.0)
    assert r["events"][0]["time"] == 25.0
    # decoupling: the stepped channel has no coupling value, the held ones do (in deg)
    assert _row(rows, scenario="decoupling", case="phi", controller="lpid",
                channel="phi")["max_coupling"] is None
    c = _row(rows, scenario="decoupling", case="phi", controller="lpid", channel="theta")
    res = study.result(PRESET, "decoupling", "lpid")
    dev = np.degrees(np.abs(output(res, "theta")[0] - reference(res, "theta")[0]))
    assert c["max_coupling"] == pytest.approx(float(dev[res.t >= 5.0].max()))
    # OPI: normalised by the LPID's terms, so the LPID scores 1 where every unit moves
    assert _row(rows, scenario="decoupling", case="phi", controller="lpid",
                channel="z")["opi"] == pytest.approx(1.0)


def test_observer_estimate_matches_true_total_disturbance(study):
    res = study.result(PRESET, "disturbance", "iadrc")
    # a divergence is a failure here, not a reason to skip
    assert res.status_name(0) == "ok", f"IADRC with preset {PRESET} stopped"
    pre = load_preset(PRESET)
    b0 = pre.iadrc["phi"].b0
    f = total_disturbance(res, 0, "phi", b0)
    z3 = res.signal("phi.z3")[0]
    t = res.t
    window = (t > 12.0) & (t < 24.0)  # settled after the 0.5 N m roll torque at 10 s
    jump = np.median(f[window]) - np.median(f[(t > 2) & (t < 9.5)])
    # closed form: at rest phi'' = 0, so f = -b0 U, and the rotors balance the torque,
    # b l U = -tau: the torque raises f by b0 tau / (b l) (rad/s^2)
    p = QuadrotorParams()
    assert jump == pytest.approx(b0 * 0.5 / (p.b * p.l), rel=0.01)
    assert np.max(np.abs(z3[window] - f[window])) < 0.05 * abs(jump)


def test_claims_are_checked(rows):
    claims = evaluate_claims(rows, PRESET)
    ids = {c.id for c in claims}
    assert {"tracking", "disturbance_pid", "disturbance_iadrc", "mass_error",
            "decoupling", "opi"} <= ids
    assert all(c.held in (True, False) for c in claims)
    assert all(c.measured and c.claim and c.source for c in claims)
    # the mass claim follows the measured peak
    mass = {c.id: c for c in claims}["mass_error"]
    p = _row(rows, scenario="mass", controller="iadrc", channel="z")["peak_error_pct"]
    assert mass.held == (p is not None and p < 2.0)


def test_claim_verdicts_can_fail():
    base = {k: None for k in ROW_KEYS}
    base.update(preset="p", scenario="mass", case="mass_x2", channel="z", status="ok")
    ok = [dict(base, controller="iadrc", peak_error_pct=1.0),
          dict(base, controller="lpid", peak_error_pct=14.0),
          dict(base, controller="nlpid", peak_error_pct=15.0)]
    verdict = {c.id: c.held for c in evaluate_claims(ok, "p")}
    assert verdict["mass_error"] is True
    assert verdict["mass_pid"] is True
    assert verdict["tracking"] is None  # scenario not run
    bad = [dict(r, peak_error_pct=3.0) if r["controller"] == "iadrc" else r for r in ok]
    assert {c.id: c.held for c in evaluate_claims(bad, "p")}["mass_error"] is False


@pytest.fixture(scope="module")
def mini_report(tmp_path_factory):
    d = tmp_path_factory.mktemp("mini")
    (d / "mini_steps.toml").write_text(MINI_STEPS)
    (d / "mini_helix.toml").write_text(MINI_HELIX)
    out = d / "out"
    rep = reproduce(out, presets=[PRESET], scenarios=[d / "mini_steps.toml", d / "mini_helix.toml"],
                    conditions=["ideal"])
    return rep, out


def _page_charts(doc: str) -> list[dict]:
    """The chart specifications the page's script draws."""
    m = re.search(r"<script type='application/json' id='iadrc-charts'>(.*?)</script>", doc, re.S)
    assert m is not None
    return json.loads(m.group(1).replace("<\\/", "</"))


def _series(spec: dict, label: str) -> np.ndarray:
    """One series of a chart, decoded here (zlib, cumulative sum mod 2**16): (3, m) lo/mid/hi."""
    u = np.frombuffer(zlib.decompress(base64.b64decode(spec["v"])), dtype="<u2").astype(np.int64)
    pos = 0
    for s in spec["s"]:
        rows = []
        for _ in range(3):
            rows.append(s["o"] + s["q"] * (np.cumsum(u[pos:pos + s["m"]]) % 65536 - 32768))
            pos += s["m"]
        if s["l"] == label:
            return np.array(rows)
    raise AssertionError(f"no series {label!r} in {[s['l'] for s in spec['s']]}")


def test_report_names_every_scenario_and_controller(mini_report):
    rep, out = mini_report
    doc = (out / "report.html").read_text()
    for name in ("mini_steps", "mini_helix", PRESET, "IADRC", "LPID", "NLPID"):
        assert name in doc
    # embedded: the verdict's comparison figure and the helix's 3-D path; the rest are charts
    assert doc.count('<p><img alt="') == 2
    assert doc.index('alt="the OPI of every case per controller"') < doc.index("id='claims'")
    assert doc.count("alt='static figure'") == 6
    assert "Claims of the paper" in doc
    assert "not checked" in doc
    assert sorted(p.name for p in (out / "figures").iterdir()) == sorted(
        [f"{PRESET}__{s}__{c}{x}.png" for s, c in (("mini_steps", "one"), ("mini_steps", "two"),
                                                    ("mini_helix", "helix"))
         for x in ("", "_observer")] + [f"{PRESET}__mini_helix__helix_path.png", "verdict.png"])
    # every case and observer PNG is the static fallback of its charts, and linked
    for p in (out / "figures").iterdir():
        if not p.name.endswith("_path.png") and p.name != "verdict.png":
            assert (f"<p class='fb'><img alt='static figure' loading='lazy' "
                    f"src='figures/{p.name}'>") in doc
    # the fallback is hidden only where the script can draw the charts
    assert "html.js .fb{display:none}" in doc
    assert "typeof DecompressionStream !== 'function'" in doc
    assert not list(out.rglob("*.part"))


def test_report_charts_show_the_runs(mini_report):
    rep, out = mini_report
    doc = (out / "report.html").read_text()
    specs = _page_charts(doc)
    assert "new Dygraph(" in doc
    assert "DecompressionStream('deflate')" in doc
    assert doc.count("class='dg' data-chart=") == len(specs)
    titles = [s["title"] for s in specs]
    # case "one" steps roll: its roll output and effort, the four observer units
    assert "phi: output and reference" in titles
    assert "phi: control effort" in titles
    assert "z: total disturbance, true and LESO estimate z3" in titles
    # the roll chart of case "one" holds the run's roll angle: bin means of the IADRC's
    # roll in degrees, recomputed here by a loop, within the quantisation step
    spec = next(s for s in specs if s["title"] == "phi: output and reference")
    res = rep.study.result(PRESET, "mini_steps", "iadrc")
    n = int(res.n_valid[0])
    t, phi = res.t[:n], np.degrees(res.states[0, :n, 6])
    lo, mid, hi = _series(spec, "IADRC")
    step = next(s for s in spec["s"] if s["l"] == "IADRC")["q"]
    for b in (0, spec["n"] // 3, spec["n"] - 1):
        inside = phi[np.minimum((t / spec["dx"]).astype(int), spec["n"] - 1) == b]
        assert inside.size >= 1
        assert mid[b] == pytest.approx(inside.mean(), abs=step)
        assert lo[b] == pytest.approx(inside.min(), abs=step)
        assert hi[b] == pytest.approx(inside.max(), abs=step)
    assert max(hi) == pytest.approx(phi.max(), abs=step)
    # the case's controllers can be shown one at a time
    for k in KINDS:
        assert f"data-kind='{k}'" in doc


def test_report_files_hold_every_row_and_sample(mini_report):
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    rep, out = mini_report
    meta = json.loads((out / "metrics.json").read_text())
    assert meta["provenance"]["iadrc_version"]
    assert meta["provenance"]["date_utc"]
    assert meta["provenance"]["presets_run"] == PRESET
    assert len(meta["rows"]) == 3 * (2 * 4 + 1 * 6)
    with open(out / "metrics.csv", newline="") as fh:
        assert fh.readline().startswith("# {")
        table = list(csv.DictReader(fh))
    assert len(table) == len(meta["rows"])
    assert {"preset", "scenario", "case", "controller", "channel", "itae"} <= set(table[0])
    assert sorted(p.name for p in (out / "data").iterdir()) == ["series.parquet"]
    data = pq.read_table(out / "data" / "series.parquet")
    head = json.loads(data.schema.metadata[b"iadrc"])
    assert head["iadrc_version"] == meta["provenance"]["iadrc_version"]
    for kind in KINDS:
        res = rep.study.result(PRESET, "mini_steps", kind)
        assert head["status"][PRESET]["ideal"]["mini_steps"][kind] == {
            "one": res.status_name(0), "two": res.status_name(1)}
        assert head["scenarios"]["mini_steps"] == {"T": 0.01, "h": 0.001, "duration": 4.0}
        mine = data.filter(pc.and_(pc.equal(data["scenario"], "mini_steps"),
                                   pc.equal(data["controller"], kind)))
        assert mine.num_rows == int(res.n_valid.sum())
        one = mine.filter(pc.equal(mine["case"], "one"))
        n0 = int(res.n_valid[0])
        np.testing.assert_array_equal(one["t"].to_numpy(), res.t[:n0])
        # phi in degrees equals the simulated roll angle to the stored 18 mantissa bits
        np.testing.assert_allclose(one["phi"].to_numpy(), np.degrees(res.states[0, :n0, 6]),
                                   rtol=2.0 ** -19 + 2.0 ** -24, atol=1e-30)


def test_interrupted_write_leaves_no_file(tmp_path, monkeypatch):
    import iadrc.report.data as data_mod

    def boom(obj, fh, **kw):
        fh.write('{"half": ')
        raise KeyboardInterrupt

    monkeypatch.setattr(data_mod.json, "dump", boom)
    with pytest.raises(KeyboardInterrupt):
        data_mod.write_json(tmp_path / "metrics.json", {"a": 1})
    assert list(tmp_path.iterdir()) == []


def test_cli_reproduce_and_bad_input(tmp_path, capsys):
    (tmp_path / "mini_steps.toml").write_text(MINI_STEPS)
    out = tmp_path / "res"
    rc = main(["reproduce", "--preset", PRESET, "--scenario", str(tmp_path / "mini_steps.toml"),
               "--out", str(out), "--no-data", "--no-figures"])
    assert rc == 0
    assert (out / "report.html").is_file()
    assert not (out / "data").exists()
    cap = capsys.readouterr()
    assert "[reproduce]" in cap.err
    assert "report:" in cap.out
    lines = cap.out.splitlines()
    assert len(lines) <= 15
    assert lines[-1].startswith("report: ")
    assert lines[0].startswith("cases won")
    assert "iadrc reproduce --preset" in json.loads(
        (out / "metrics.json").read_text())["provenance"]["command"]
    assert main(["reproduce", "--preset", "no_such_preset", "--out", str(out)]) == 2
    assert main(["reproduce", "--scenario", "no_such_scenario", "--out", str(out)]) == 2


def test_cli_reproduce_markdown_prints_the_claims_table_of_the_results(tmp_path, capsys):
    (tmp_path / "mini_steps.toml").write_text(MINI_STEPS)
    out = tmp_path / "res"
    rc = main(["reproduce", "--preset", PRESET, "--scenario", str(tmp_path / "mini_steps.toml"),
               "--out", str(out), "--no-data", "--no-figures", "--markdown",
               "--conditions", "ideal"])
    assert rc == 0
    printed = capsys.readouterr().out
    meta = json.loads((out / "metrics.json").read_text())
    assert meta["provenance"]["command"].endswith("--markdown")
    claims = [Claim(**c) for c in meta["claims"]]
    table = claims_markdown({PRESET: claims})
    # after the usual output, between the README's markers
    assert printed.index("report:") < printed.index(CLAIMS_TABLE_START)
    assert printed.endswith(f"{CLAIMS_TABLE_START}\n{table}{CLAIMS_TABLE_END}\n")
    assert table.startswith(f"| claim of the paper | `{PRESET}` |")
    assert len(table.splitlines()) == 2 + len(claims)


ROLL_ONLY = """
description = "a roll step and nothing else"
duration = 2.0
T = 0.01
h = 0.001
[initial]
z = 1.0
[reference]
z = 1.0
phi = { type = "steps", steps = [[0.5, 10.0]] }
[[case]]
name = "roll"
[[case]]
name = "roll_and_yaw"
reference = { psi = 5.0 }
"""


def test_observer_units_a_case_does_not_excite_are_left_out(mini_report, tmp_path):
    from iadrc.presets import as_preset
    from iadrc.report.interactive import observer_charts

    rep, out = mini_report
    (tmp_path / "roll_only.toml").write_text(ROLL_ONLY)
    study = run_study([tmp_path / "roll_only.toml"], [PRESET], kinds=("iadrc",),
                      conditions=["ideal"])
    sc = study.scenarios["roll_only"]
    res = study.result(PRESET, "roll_only", "iadrc")
    pre = as_preset(PRESET)
    # a roll step alone leaves pitch and yaw exactly at rest in the ideal world: their
    # observers see nothing; holding a yaw angle as well excites the yaw unit
    one, left_one = observer_charts(sc, 0, res, pre)
    two, left_two = observer_charts(sc, 1, res, pre)
    assert np.abs(res.states[0, :, 7:9]).max() == 0.0
    assert left_one == ["theta", "psi"]
    assert [c.title.split(":")[0] for c in one] == ["z", "phi"]
    assert "psi" not in left_two
    assert len(two) + len(left_two) == 4
    # the page names the units it left out, for every case that has some
    doc = (out / "report.html").read_text()
    with_left_out = sum(
        1 for name, scn in rep.study.scenarios.items() for i in range(scn.n_cases)
        if observer_charts(scn, i, rep.study.result(PRESET, name, "iadrc"), pre)[1])
    assert doc.count("the estimate are zero throughout") == with_left_out
