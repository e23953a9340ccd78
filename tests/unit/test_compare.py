"""``iadrc compare``: the verdict grid first, the targets by hand, a report that escapes names."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from iadrc.cli import main
from iadrc.conditions import load_vehicle
from iadrc.study.tasks import TASKS, TaskResult, targets_met


def _fig(**values: float) -> dict[str, TaskResult]:
    return {t.key: TaskResult(values.get(t.key, 1.0), "ok") for t in TASKS}


def test_the_targets_by_hand() -> None:
    figures = {
        "iadrc": _fig(roll_step=9.9, altitude_step=5.1, position_step=4.0, hover=1.2,
                      helix=6.0, rotor_loss=1.4, disturbance=10.0),
        "se3": _fig(hover=1.0, rotor_loss=1.0),
        "lpid": _fig(disturbance=11.0),
        "nlpid": _fig(disturbance=10.5),
    }
    assert targets_met(figures) == {"roll_step": True, "altitude_step": False,
                                    "position_step": True, "hover": False, "helix": False,
                                    "rotor_loss": True, "disturbance": True}
    figures["nlpid"]["disturbance"] = TaskResult(9.0, "ok")
    assert targets_met(figures)["disturbance"] is False
    # flying beats a reference kind whose run stopped; stopped too, it does not
    figures["se3"]["hover"] = TaskResult(math.nan, "tilt_limit at 3.0 s", 0.2)
    assert targets_met(figures)["hover"] is True
    figures["iadrc"]["hover"] = TaskResult(math.nan, "ground_impact at 4.0 s", 0.3)
    assert targets_met(figures)["hover"] is False
    # a stopped run meets nothing; a target against a kind not flown is unknown
    figures["iadrc"]["roll_step"] = TaskResult(math.nan, "tilt_limit at 2.0 s")
    del figures["se3"]
    met = targets_met(figures)
    assert met["roll_step"] is False
    assert met["hover"] is None
    assert met["rotor_loss"] is None


def test_compare_answers_first_and_writes_the_report(tmp_path: Path, capsys) -> None:
    src = Path(load_vehicle("hummingbird").path).read_text()
    (tmp_path / "v.toml").write_text(src.replace('name = "hummingbird"',
                                                 'name = "<b>my drone</b>"'))
    out = tmp_path / "out"
    assert main(["compare", "--vehicle", str(tmp_path / "v.toml"), "--controller",
                 "iadrc,se3", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("<b>my drone</b> under realistic: best on the most tasks:")
    assert printed[1].startswith("IADRC targets met:")
    assert any("*" in line and "roll step" in line for line in printed)
    data = json.loads((out / "verdict.json").read_text())
    roll = data["figures"]["iadrc"]["roll_step"]
    assert roll["status"] == "ok"
    assert roll["value"] <= 10.0                                 # the designed target holds
    assert data["targets_met"]["roll_step"] is True
    page = (out / "verdict.html").read_text()
    assert "<b>my drone</b>" not in page
    assert "&lt;b&gt;my drone&lt;/b&gt;" in page
    assert str(tmp_path) not in page
    assert str(tmp_path) not in (out / "verdict.json").read_text()
    assert page.count("<tr>") == len(TASKS) + 1


@pytest.mark.parametrize(("argv", "field"), [(["--controller", "iadrc,pd"], "--controller"),
                                             (["--vehicle", "nope"], "vehicle"),
                                             (["--preset", "paper"], "se3"),
                                             (["--conditions", "ideal"], "conditions")])
def test_bad_input_is_exit_2_and_writes_nothing(tmp_path: Path, monkeypatch, capsys, argv,
                                                field) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["compare", *argv]) == 2
    assert field in capsys.readouterr().err
    assert not (tmp_path / "results" / "compare" / "verdict.html").exists()
