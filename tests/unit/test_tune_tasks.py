"""``iadrc tune --tasks``: candidates scored on the tasks ``iadrc compare`` flies."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from iadrc.cli import main
from iadrc.conditions import load_conditions, load_vehicle
from iadrc.control import param_layout
from iadrc.errors import ConfigError
from iadrc.presets import as_preset, load_preset
from iadrc.study.tasks import TASKS, TaskResult, fly_tasks
from iadrc.tune import TuneConfig
from iadrc.tune.runner import prepare
from iadrc.tune.tasks import STOPPED_RATIO, TASK_FLOOR, task_scales, task_score


def _figs(**values: float) -> dict[str, TaskResult]:
    return {t.key: TaskResult(values.get(t.key, 1.0), "ok") for t in TASKS}


def test_the_scales_are_the_targets_by_hand() -> None:
    own = _figs(hover=7.0, rotor_loss=9.0, disturbance=30.0)
    others = {"se3": _figs(hover=4.0, rotor_loss=6.0),
              "lpid": _figs(disturbance=20.0), "nlpid": _figs(disturbance=25.0)}
    s = task_scales(own, others)
    assert s == {"roll_step": 10.0, "altitude_step": 5.0, "position_step": 5.0, "helix": 5.0,
                 "hover": 4.0, "rotor_loss": 9.0, "disturbance": 20.0}
    # a PID that stopped does not scale; without se3 the start's own figures do
    others["lpid"]["disturbance"] = TaskResult(math.nan, "tilt_limit at 10.2 s", 0.2)
    s = task_scales(own, {"lpid": others["lpid"], "nlpid": others["nlpid"]})
    assert (s["hover"], s["rotor_loss"], s["disturbance"]) == (7.0, 9.0, 25.0)
    # where neither flies it, a stated figure
    own["hover"] = TaskResult(math.nan, "ground at 3.0 s", 0.25)
    assert task_scales(own, {"se3": _figs(hover=math.nan)})["hover"] == 5.0


def test_the_score_by_hand() -> None:
    scales = {"roll_step": 10.0, "altitude_step": 5.0, "position_step": 5.0, "helix": 5.0,
              "hover": 4.0, "rotor_loss": 9.0, "disturbance": 20.0}
    figs = _figs(roll_step=20.0, altitude_step=1.0, position_step=5.0, helix=15.0, hover=2.0,
                 rotor_loss=18.0, disturbance=10.0)
    assert [t.key for t in TASKS] == ["roll_step", "altitude_step", "position_step", "hover",
                                      "helix", "rotor_loss", "disturbance"]
    ratios = [2.0, 0.2, 1.0, 0.5, 3.0, 2.0, 0.5]
    assert task_score(figs, scales) == pytest.approx(
        sum(max(r, TASK_FLOOR) for r in ratios) / 7, rel=1e-15)
    # a task without a figure counts 10 (2 - its progress): 10 to 20
    figs["disturbance"] = TaskResult(math.nan, "tilt_limit at 10.2 s", 0.204)
    ratios[-1] = STOPPED_RATIO * (2.0 - 0.204)
    assert task_score(figs, scales) == pytest.approx(
        sum(max(r, TASK_FLOOR) for r in ratios) / 7, rel=1e-15)
    assert task_score(_figs(), {k: 1e9 for k in scales}) == TASK_FLOOR


def _config(**kw) -> TuneConfig:
    base = dict(controller="iadrc", tasks=True, preset="designed-hummingbird",
                vehicle="hummingbird", conditions="realistic", population=6, generations=2,
                units="z,phi,theta,psi,x,y")
    return TuneConfig(**{**base, **kw})


def test_the_start_scores_the_figures_compare_shows() -> None:
    setup = prepare(_config())
    obj = setup.objective
    veh, pre = load_vehicle("hummingbird"), load_preset("designed-hummingbird")
    ref = fly_tasks(veh, pre, ("iadrc", "se3", "lpid"), load_conditions("realistic"))
    ev = obj.evaluate_rows(obj.base_row[None, :], check_stability=False)
    for j, t in enumerate(TASKS):
        a, b = ev.terms[0, j], ref["iadrc"][t.key].value
        assert (a == b) or (math.isnan(a) and math.isnan(b)), t.key
    assert obj.normalisers["hover"] == ref["se3"]["hover"].value
    assert obj.normalisers["rotor_loss"] == 1.5 * ref["se3"]["rotor_loss"].value
    assert ev.opi[0] == task_score(ref["iadrc"], obj.normalisers)
    # a candidate must fly what the start flies
    assert obj.required == tuple(t.key for t in TASKS if ref["iadrc"][t.key].flew)
    assert "helix" in obj.required
    # a candidate whose thrust is capped at half the hover thrust loses the tasks the start
    # flies (it passes the stability check, which does not see the cap)
    row = obj.base_row.copy()
    row[param_layout("iadrc", "nlpid")["z.u_max"]] = 0.5 * veh.hover_thrust
    bad = obj.evaluate_rows(row[None, :])
    assert bad.reasons[0].startswith("diverged: task ")
    assert 1.0e6 < bad.F[0] <= 2.0e6


def test_tuning_on_the_tasks_writes_a_preset_compare_scores_as_the_ga_did(tmp_path: Path,
                                                                          capsys) -> None:
    out = tmp_path / "robust-hb.toml"
    assert main(["tune", "--controller", "iadrc", "--tasks", "--preset",
                 "designed-hummingbird", "--vehicle", "hummingbird", "--conditions",
                 "realistic", "--population", "6", "--generations", "2", "--quiet",
                 "--units", "phi,theta", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "task score" in printed
    rep = json.loads(out.with_suffix(".json").read_text())["provenance"]
    assert rep["tasks"] is True
    assert rep["T"] == 0.01
    assert rep["final_opi"] <= rep["start_opi"]
    tuned = as_preset(out)
    assert tuned.vehicle == "hummingbird"
    again = fly_tasks(load_vehicle("hummingbird"), tuned, ("iadrc",), "realistic")["iadrc"]
    for t in TASKS:
        v = again[t.key].value
        assert rep["final_terms"][t.key] == (v if math.isfinite(v) else None), t.key


@pytest.mark.parametrize(("argv", "field"), [
    (["--scenario", "tracking"], "scenario"),
    (["--pareto"], "pareto"),
    (["--conditions", "ideal"], "conditions"),
])
def test_what_does_not_go_with_tasks_is_exit_2(tmp_path: Path, capsys, argv, field) -> None:
    out = tmp_path / "x.toml"
    assert main(["tune", "--controller", "iadrc", "--tasks", "--preset", "designed-hummingbird",
                 "--vehicle", "hummingbird", "--conditions", "realistic", *argv,
                 "--out", str(out)]) == 2
    assert field in capsys.readouterr().err
    assert not out.exists()


def test_T_goes_only_with_tasks(tmp_path: Path, capsys) -> None:
    assert main(["tune", "--controller", "iadrc", "--T", "0.005",
                 "--out", str(tmp_path / "x.toml")]) == 2
    assert "T" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="control.period|T"):
        prepare(_config(T=5.0))
