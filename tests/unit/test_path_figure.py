"""The 3-D path figure of a position-loop case: what it draws is the flight."""

from __future__ import annotations

import numpy as np
import pytest

from iadrc.control import build_controller
from iadrc.report.figures import path_figure
from iadrc.scenarios import Scenario, load_scenario
from iadrc.sim import simulate

HELIX = {
    "description": "a short climbing circle", "duration": 4.0, "T": 0.01, "h": 0.001,
    "position_loop": True, "initial": {"x": 1.0, "z": 1.0},
    "reference": {"x": {"type": "sine", "amplitude": 1.0, "period": 4.0, "phase": 90.0},
                  "y": {"type": "sine", "amplitude": 1.0, "period": 4.0},
                  "z": {"type": "ramp", "initial": 1.0, "slope": 0.25}},
    "case": [{"name": "helix"}],
}


@pytest.fixture(scope="module")
def flown() -> tuple[Scenario, dict]:
    sc = Scenario.from_dict(HELIX, name="mini_helix")
    results = {}
    for kind in ("iadrc", "lpid"):
        ctrl = build_controller(kind, "tuned", position_loop=True)
        results[kind] = simulate(ctrl, duration=sc.duration, T=sc.T, h=sc.h,
                                 x0=sc.initial_states(), references=sc.references(),
                                 schedule=sc.schedules())
    return sc, results


def test_no_path_figure_without_the_position_loop():
    sc = load_scenario("mass")
    assert path_figure(sc, 0, {}) is None


def test_the_path_figure_draws_the_flight(flown):
    sc, results = flown
    fig = path_figure(sc, 0, results, "t")
    assert fig is not None
    ax3, ax_top, ax_err = fig.axes
    assert ax3.name == "3d"
    refs = sc.references()[0]
    for line, kind in zip(ax_err.get_lines(), results, strict=True):
        st = results[kind].states[0]
        # independent: the NED states against the scenario's references (altitude = -z)
        err = np.sqrt((st[:, 0] - refs[:, 0]) ** 2 + (st[:, 1] - refs[:, 1]) ** 2
                      + (-st[:, 2] - refs[:, 2]) ** 2)
        np.testing.assert_allclose(line.get_ydata(), err, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(line.get_xdata(), results[kind].t)
    # the 3-D lines: east, north, altitude up (-z NED), a right-handed frame
    ref3 = ax3.get_lines()[0].get_data_3d()
    np.testing.assert_allclose(ref3[0], refs[:, 1])
    np.testing.assert_allclose(ref3[1], refs[:, 0])
    np.testing.assert_allclose(ref3[2], refs[:, 2])
    st = results["iadrc"].states[0]
    got = ax3.get_lines()[1].get_data_3d()
    np.testing.assert_allclose(got[2], -st[:, 2])
    np.testing.assert_allclose(got[0], st[:, 1])
    top = ax_top.get_lines()
    np.testing.assert_allclose(top[0].get_xdata(), refs[:, 1])   # east across, north up
    np.testing.assert_allclose(top[0].get_ydata(), refs[:, 0])
    np.testing.assert_allclose(top[1].get_xdata(), results["iadrc"].states[0, :, 1])
    # one scale on the three axes of the 3-D view
    spans = [np.ptp(lim) for lim in (ax3.get_xlim(), ax3.get_ylim(), ax3.get_zlim())]
    assert spans == pytest.approx([spans[0]] * 3)
    assert spans[0] >= 2.0   # the circle is 2 m across
