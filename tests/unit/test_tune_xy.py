"""``iadrc tune --units x,y``: the x-y loop's gains tuned by the GA (issue 11, item 1).

A 6 s scenario with the position loop (a 1 m step in x, 0.5 m in y), the
``tuned`` preset with the ADRC x-y of :mod:`iadrc.control.position` (and, for
one test, its NLPID x-y), populations of 6 for 3 generations. The x-y effort
is checked against the rotation of eq. (2) written out here.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from iadrc import ConfigError
from iadrc.control import build_controller, pack_params, param_layout, preset_with
from iadrc.metrics import OPIWeights, opi_terms
from iadrc.presets import load_preset
from iadrc.scenarios import load_scenario
from iadrc.sim import simulate
from iadrc.sim.signals import effort, output, reference
from iadrc.tune import TuneConfig, default_bounds, prepare, tune
from iadrc.tune.objective import restrict_weights

XY = """
name = "xy-step"
description = "a 1 m step in x and 0.5 m in y with the position loop, for the tuner's tests"
duration = 6.0
T = 0.01
h = 0.001
position_loop = true
[initial]
z = 1.0
[reference]
z = 1.0
[[case]]
name = "step"
[case.reference]
x = { type = "steps", initial = 0.0, steps = [[0.5, 1.0]] }
y = { type = "steps", initial = 0.0, steps = [[1.0, 0.5]] }
"""
AXIS = {"omega_o": 6.0, "b0": 1.0, "kp": 2.25, "kd": 3.0, "u_min": -3.0, "u_max": 3.0}


@pytest.fixture(scope="module")
def xy(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("scen") / "xy-step.toml"
    p.write_text(XY)
    return p


def _adrc_xy():
    return preset_with("tuned", "lpid", {"position.controller": "adrc",
                                         "position.x": dict(AXIS), "position.y": dict(AXIS)},
                       name="tuned-adrc-xy")


def test_the_xy_effort_is_the_horizontal_thrust_of_eq_2(xy):
    sc = load_scenario(xy)
    res = simulate(build_controller("lpid", "tuned", position_loop=True), duration=sc.duration,
                   T=sc.T, x0=sc.initial_states()[0], references=sc.references()[0])
    f = res.commands[0, :, 0]
    ph, th, ps = (res.states[0, :, i] for i in (6, 7, 8))
    # R(phi, theta, psi) e_z, Z-Y-X, times -f_t
    fx = -f * (np.cos(ps) * np.sin(th) * np.cos(ph) + np.sin(ps) * np.sin(ph))
    fy = -f * (np.sin(ps) * np.sin(th) * np.cos(ph) - np.cos(ps) * np.sin(ph))
    np.testing.assert_allclose(effort(res, "x")[0], fx, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(effort(res, "y")[0], fy, rtol=1e-12, atol=1e-14)
    assert np.abs(fx).max() > 0.1          # the step asked for a horizontal force


def test_position_axes_get_default_weights_and_named_weights_are_kept():
    w = restrict_weights(OPIWeights(), ("x", "y"))
    assert w.unit == {"x": 0.5, "y": 0.5}
    assert w.terms["x"] == {"uabs": 0.2, "usqr": 0.2, "itae": 0.6}
    mine = OPIWeights.from_dict({"x": {"weight": 0.75, "uabs": 0.0, "usqr": 0.0, "itae": 1.0},
                                 "z": {"weight": 0.25, "uabs": 0.2, "usqr": 0.2, "itae": 0.6}})
    w = restrict_weights(mine, ("x", "y"))
    assert w.unit == pytest.approx({"x": 0.75, "y": 0.25})
    assert w.terms["x"]["itae"] == 1.0
    with pytest.raises(ConfigError, match=r"opi\.w"):
        OPIWeights.from_dict({"w": {"weight": 1.0, "uabs": 0.2, "usqr": 0.2, "itae": 0.6}})


def test_the_search_space_writes_the_xy_gains_of_the_presets_controller(xy):
    setup = prepare(TuneConfig("iadrc", scenario=xy, units=("x", "y"), population=6,
                               generations=1, preset=_adrc_xy()))
    sp = setup.space
    assert sp.position == "adrc"
    assert sp.units == ("x", "y")
    assert sp.names == ("x.omega_o", "x.b0", "x.kp", "x.kd", "y.omega_o", "y.b0", "y.kp",
                        "y.kd")
    lay = param_layout("iadrc", "adrc")
    assert sp.slots.tolist() == [lay[n] for n in sp.names]
    base = pack_params("iadrc", _adrc_xy(), position_loop=True)
    rows = sp.rows(base, sp.encode(np.array([[7.0, 1.1, 3.0, 2.0, 5.0, 0.9, 1.5, 2.5]])))
    assert rows[0, lay["x.omega_o"]] == pytest.approx(7.0)
    assert rows[0, lay["y.kd"]] == pytest.approx(2.5)
    changed = np.flatnonzero(rows[0] != base)
    assert set(changed.tolist()) <= set(sp.slots.tolist())   # nothing else touched
    # the NLPID x-y has its own boxes
    nl = prepare(TuneConfig("iadrc", scenario=xy, units=("x",), population=6, generations=1,
                            preset="tuned")).space
    assert nl.position == "nlpid"
    assert nl.names == tuple(b.name for b in default_bounds().params["position.nlpid"]
                             if b.unit == "x")


def test_units_x_y_need_the_position_loop_and_a_position_section(xy, tmp_path):
    with pytest.raises(ConfigError, match="units"):
        prepare(TuneConfig("iadrc", scenario="tracking", units=("x", "y"), population=6,
                           generations=1, preset="tuned"))
    d = load_preset("tuned").to_dict()
    d.pop("position")
    import tomli_w

    p = tmp_path / "no-position.toml"
    p.write_bytes(tomli_w.dumps(d).encode())
    with pytest.raises(ConfigError, match="position"):
        prepare(TuneConfig("iadrc", scenario=xy, units=("x",), population=6, generations=1,
                           preset=p))
    with pytest.raises(ConfigError, match="units"):
        prepare(TuneConfig("iadrc", scenario=xy, units=("x", "w"), population=6,
                           generations=1, preset="tuned"))


def test_the_ga_tunes_the_adrc_xy_and_scores_what_the_study_measures(xy, tmp_path):
    start = _adrc_xy()
    out = tmp_path / "xy.toml"
    res = tune(TuneConfig("lpid", scenario=xy, units=("x", "y"), population=6, generations=3,
                          seed=5, preset=start), out=out, progress=False)
    # the start's terms are the integrals of the study's own signals (independent path)
    sc = load_scenario(xy)
    run = simulate(build_controller("lpid", start, position_loop=True), duration=sc.duration,
                   T=sc.T, x0=sc.initial_states()[0], references=sc.references()[0])
    for u in ("x", "y"):
        t = opi_terms(run.t, reference(run, u) - output(run, u), effort(run, u))
        for term, v in res.start_terms["xy-step"][u].items():
            assert v == pytest.approx(float(np.asarray(t[term])[0]), rel=1e-9)
    assert res.feasible
    assert res.start_opi == pytest.approx(1.0)       # normalised by the start itself
    assert res.best_opi <= res.start_opi
    tuned = load_preset(out)
    assert tuned.position.controller == "adrc"
    # only the x-y gains moved, each inside its box
    boxes = {b.name: b for b in default_bounds().params["position.adrc"]}
    for axis in ("x", "y"):
        got = getattr(tuned.position, axis)
        for f in ("omega_o", "b0", "kp", "kd"):
            b = boxes[f"{axis}.{f}"]
            assert b.lower <= getattr(got, f) <= b.upper
        assert (got.u_min, got.u_max) == (AXIS["u_min"], AXIS["u_max"])
    assert tuned.lpid == start.lpid
    assert tuned.iadrc == start.iadrc
    for name, v in res.values.items():
        axis, fld = name.split(".")
        assert getattr(getattr(tuned.position, axis), fld) == v
    if res.best_opi < res.start_opi:
        assert tuned.position != start.position
    # re-scoring the written preset reproduces the OPI
    obj = prepare(TuneConfig("lpid", scenario=xy, units=("x", "y"), population=6,
                             generations=1, preset=start)).objective
    ev = obj.evaluate_rows(pack_params("lpid", tuned, position_loop=True)[None, :])
    assert ev.opi[0] == res.best_opi
    assert not math.isnan(res.best_opi)
