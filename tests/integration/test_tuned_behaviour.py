"""The shipped tuned IADRC does what the paper claims of it, with margin.

These check behaviour no single-unit linear analysis sees: at a 45 degree roll
the pitch and yaw inputs are cross-coupled through the Euler kinematics, and a
tuning that ignored that case oscillated there for the rest of the run.
"""

import numpy as np
import pytest

from iadrc.control import build_controller
from iadrc.scenarios import load_scenario
from iadrc.sim import simulate


@pytest.fixture(scope="module")
def decoupling():
    sc = load_scenario("decoupling")
    ctrl = build_controller("iadrc", preset="tuned", T=sc.T)
    res = simulate(ctrl, duration=sc.duration, T=sc.T, h=sc.h, x0=sc.initial_states(),
                   schedule=sc.schedules(), references=sc.references(), bounds=sc.bounds)
    return sc, res


def test_decoupling_cases_run_and_settle_without_a_limit_cycle(decoupling):
    sc, res = decoupling
    assert res.ok.all(), [res.status_name(r) for r in range(res.n_runs)]
    late = res.t >= sc.duration - 10.0
    for r in range(res.n_runs):
        torques = res.commands[r, late, 1:]
        # a settled vehicle at constant attitude needs (almost) constant torques
        assert torques.std(axis=0).max() < 1e-3, sc.case_names[r]
        err = np.degrees(np.abs(res.refs[r, late, 3:] - res.states[r, late, 6:9]))
        assert err.max() < 0.05, sc.case_names[r]


def test_held_channels_move_less_than_one_degree(decoupling):
    sc, res = decoupling
    for r, name in enumerate(sc.case_names):
        held = [i for i, ch in enumerate(("phi", "theta", "psi")) if ch != name]
        after = res.t >= 5.0
        dev = np.degrees(np.abs(res.refs[r, after][:, [3 + i for i in held]]
                                - res.states[r, after][:, [6 + i for i in held]]))
        assert dev.max() < 1.0, name
