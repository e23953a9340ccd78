"""``iadrc simulate`` (demos and scenarios) and ``iadrc scenarios``."""

import json

import numpy as np
import pytest

from iadrc.cli import main
from iadrc.sim import SimResult
from iadrc.study import ROW_KEYS


@pytest.mark.parametrize("demo", ["hover", "open-loop"])
def test_demo_writes_its_files(tmp_path, capsys, demo):
    assert main(["simulate", demo, "--duration", "2", "--out", str(tmp_path)]) == 0
    res = SimResult.load_npz(tmp_path / "result.npz")
    assert res.n_runs == 1
    assert res.status_name(0) == "ok"
    assert res.t[-1] == pytest.approx(2.0)
    assert (tmp_path / "result.csv").read_text().startswith("# ")
    assert f"case {demo}: status ok" in capsys.readouterr().out


def test_scenario_run_prints_metrics_and_writes_files(tmp_path, capsys):
    rc = main(["simulate", "mass", "--controller", "lpid", "--preset", "paper",
               "--out", str(tmp_path), "--plot"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "scenario mass, controller lpid, preset paper: mass_x2 ok" in out
    assert "ITAE" in out
    assert "mass_x2" in out
    res = SimResult.load_npz(tmp_path / "result.npz")
    assert res.n_runs == 1
    assert res.meta["scenario"] == "mass"
    # the mass doubled at 25 s: the LPID's hover thrust settles near 2 m g afterwards
    assert np.nanmean(res.commands[0, -100:, 0]) == pytest.approx(2 * 0.964 * 9.81, rel=0.02)
    rows = json.loads((tmp_path / "metrics.json").read_text())["rows"]
    assert len(rows) == 4
    assert all(set(ROW_KEYS) <= set(r) for r in rows)
    # peak altitude error from the mass change (25 s) on, against the 1 m setpoint
    t, alt = res.t, -res.states[0, :, 2]
    peak = float(np.max(np.abs(1.0 - alt[t >= 25.0])))
    assert rows[0]["channel"] == "z"
    assert rows[0]["peak_error"] == pytest.approx(peak, rel=1e-9)
    assert rows[0]["peak_error_pct"] == pytest.approx(100.0 * peak, rel=1e-9)
    assert 0.05 < peak < 0.3  # the LPID sags by some 14 cm before its integral catches up
    assert rows[0]["opi"] is None  # the OPI needs the LPID and another controller
    assert (tmp_path / "mass_x2.png").stat().st_size > 1000
    assert not (tmp_path / "mass_x2_path.png").exists()   # no position loop, no 3-D path


def test_scenario_iadrc_plot_has_observer_figure(tmp_path, capsys):
    rc = main(["simulate", "disturbance", "--controller", "iadrc", "--preset", "paper",
               "--out", str(tmp_path), "--plot"])
    # the paper's under-damped attitude gains tip the vehicle over after the pitch torque
    # (25 s): the run stops with an explicit status, and the command exits 1
    assert rc == 1
    assert "torques tilt_limit at 28.33 s" in capsys.readouterr().out
    res = SimResult.load_npz(tmp_path / "result.npz")
    assert res.status_name(0) == "tilt_limit at 28.33 s"
    assert (tmp_path / "torques.png").is_file()
    assert (tmp_path / "torques_observer.png").is_file()


def test_simulate_bad_input_exits_2(tmp_path, capsys):
    assert main(["simulate", "no_such_scenario", "--out", str(tmp_path)]) == 2
    assert main(["simulate", "mass", "--duration", "3", "--out", str(tmp_path)]) == 2
    assert main(["simulate", "mass", "--preset", "no_such", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "no_such_scenario" in err
    assert "--duration" in err


def test_scenarios_lists_and_validates(tmp_path, capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in ("tracking", "disturbance", "mass", "decoupling", "trajectory", "figure-eight"):
        assert name in out
    assert main(["scenarios", "decoupling"]) == 0
    assert "steps at 5 s" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text('description = "x"\nduration = 2.0\nT = 0.01\nh = 0.001\n'
                   '[[case]]\nname = "a"\nreference = { zz = 1.0 }\n')
    assert main(["scenarios", str(bad)]) == 2
    assert "bad.toml: case[0].reference.zz" in capsys.readouterr().err


def test_a_position_loop_scenario_plot_has_its_3d_path(tmp_path, capsys):
    sc = tmp_path / "circle.toml"
    sc.write_text("""
description = "a short circle, from a [trajectory] table"
duration = 2.0
T = 0.01
h = 0.001
position_loop = true
[trajectory]
type = "circle"
radius = 1.0
period = 4.0
height = 1.0
[[case]]
name = "circle"
""")
    assert main(["simulate", str(sc), "--controller", "lpid", "--preset", "tuned",
                 "--out", str(tmp_path / "out"), "--plot"]) == 0
    assert (tmp_path / "out" / "circle_path.png").stat().st_size > 1000
    assert "circle_path.png" in capsys.readouterr().out


@pytest.mark.parametrize(("args", "preset"), [
    (["disturbance"], "tuned"),
    (["disturbance", "--conditions", "realistic"], "robust"),
    (["figure-eight"], "tuned-path"),
    (["figure-eight", "--conditions", "realistic"], "robust-path"),
    (["disturbance", "--vehicle", "x500", "--conditions", "realistic"], "robust-x500"),
    (["disturbance", "--vehicle", "x500", "--controller", "se3"], "designed-x500"),
    # the IADRC of robust-V only: the PIDs there would fly the x-y loop tuned for it
    (["disturbance", "--vehicle", "x500", "--conditions", "realistic", "--controller", "lpid"],
     "designed-x500"),
    # robust-crazyflie was tuned at the Crazyflie's 2 ms; the scenario flies at 10 ms
    (["disturbance", "--vehicle", "crazyflie", "--conditions", "realistic"], "designed-crazyflie"),
    (["disturbance", "--controller", "se3"], "designed-paper"),
])
def test_the_default_preset_is_the_one_made_for_the_vehicle_and_world(args, preset):
    """Without --preset, simulate flies the packaged preset made for what it flies (the
    paper's literal gains are one option away), and the preset has the kind's section."""
    import argparse

    from iadrc.commands.simulate import _choose
    from iadrc.presets import as_preset

    ns = argparse.Namespace(case=args[0], controller="iadrc", preset=None, out=None,
                            vehicle="paper", conditions="ideal")
    for opt, val in zip(args[1::2], args[2::2], strict=True):
        setattr(ns, opt.removeprefix("--"), val)
    _choose(ns)
    assert ns.preset == preset
    as_preset(ns.preset).require(ns.controller)
    assert ns.out.startswith("results/simulate/")
    assert preset in ns.out


def test_a_second_run_goes_to_its_own_folder_or_says_it_replaces(tmp_path, capsys,
                                                                  monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "hover", "--duration", "0.5"]) == 0
    assert main(["simulate", "open-loop", "--duration", "0.5"]) == 0
    assert sorted(p.name for p in (tmp_path / "results" / "simulate").iterdir()) == [
        "hover", "open-loop"]
    capsys.readouterr()
    out = str(tmp_path / "mine")
    assert main(["simulate", "hover", "--duration", "0.5", "--out", out]) == 0
    assert "holds the results" not in capsys.readouterr().err
    assert main(["simulate", "hover", "--duration", "0.5", "--out", out]) == 0   # the same run
    assert "holds the results" not in capsys.readouterr().err
    assert main(["simulate", "open-loop", "--duration", "0.5", "--out", out]) == 0
    err = capsys.readouterr().err
    assert "holds the results of another run (hover iadrc paper ideal)" in err
    assert "replaced by this one's (open-loop iadrc paper ideal)" in err


def test_two_files_of_one_name_are_two_runs(tmp_path):
    """The default folder names a scenario or preset file by its stem and content, so two
    different files called step.toml do not share (and silently replace) one folder."""
    import argparse

    from iadrc.commands.simulate import _choose

    outs = []
    for sub, dur in (("a", 1.0), ("b", 2.0)):
        (tmp_path / sub).mkdir()
        f = tmp_path / sub / "step.toml"
        f.write_text(f'description = "d"\nduration = {dur}\nT = 0.01\nh = 0.001\n'
                     '[[case]]\nname = "c"\n')
        ns = argparse.Namespace(case=str(f), controller="iadrc", preset=None, out=None,
                                vehicle="paper", conditions="ideal")
        _choose(ns)
        outs.append((ns.out, ns.run_label))
    assert outs[0][0] != outs[1][0]
    assert outs[0][1] != outs[1][1]
    assert all(o.startswith("results/simulate/step.") for o, _ in outs)
