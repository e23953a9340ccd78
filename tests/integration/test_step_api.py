"""The per-step API runs the same quad_step as the batched loop: identical commands."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc.control import N_STATE, build_controller, make_controller, signal_names
from iadrc.sim import simulate

T = 0.01


def _refs(dur, position):
    t = np.arange(int(round(dur / T)) + 1) * T
    ref = np.zeros((t.size, 6))
    ref[:, 2] = 1.0
    ref[t >= 0.3, 2] = 1.5
    ref[t >= 0.5, 3] = math.radians(4)
    ref[t >= 0.8, 5] = math.radians(-6)
    if position:
        ref[t >= 0.2, 0] = 0.5
        ref[t >= 0.4, 1] = -0.3
    else:
        ref[t >= 0.6, 4] = math.radians(3)
    return ref


@pytest.mark.parametrize(("kind", "preset", "position"),
                         [("iadrc", "tuned", False), ("lpid", "paper", False),
                          ("nlpid", "paper", False), ("iadrc", "tuned", True),
                          ("lpid", "tuned", True)])
def test_step_api_reproduces_the_batched_loop(kind, preset, position):
    dur = 2.0
    ref = _refs(dur, position)
    x0 = np.zeros(12)
    x0[2] = -1.0
    x0[6] = 0.02  # start slightly rolled
    res = simulate(build_controller(kind, preset, T=T, position_loop=position), duration=dur,
                   T=T, x0=x0, references=ref)
    assert res.status[0] == 0
    ctl = make_controller(kind, preset=preset, T=T, position_loop=position)
    assert ctl.signal_names == res.signal_names
    ctl.reset(x0, ref[0])
    cmds = np.empty_like(res.commands[0])
    sigs = np.empty_like(res.signals[0])
    refs_out = np.empty_like(ref)
    for k in range(ref.shape[0]):
        cmds[k] = ctl.step(res.states[0, k], ref[k])
        sigs[k] = ctl.last_signals
        refs_out[k] = ctl.last_reference
    np.testing.assert_array_equal(cmds, res.commands[0])
    np.testing.assert_array_equal(sigs, res.signals[0])
    np.testing.assert_array_equal(refs_out, res.refs[0])
    if position:
        assert np.any(refs_out[:, 4] != ref[:, 4])  # the position loop wrote theta_d


def test_reset_lazy_reset_signals_and_shape_checks():
    ctl = make_controller("iadrc", "tuned")
    x = np.zeros(12)
    r = np.array([0.0, 0.0, 0.2, 0.0, 0.0, 0.0])
    a = [ctl.step(x, r) for _ in range(5)]  # lazy reset from the first inputs
    ctl.reset(x, r)
    b = [ctl.step(x, r) for _ in range(5)]
    np.testing.assert_array_equal(np.array(a), np.array(b))
    assert ctl.state.shape == (N_STATE,)
    sig = ctl.signals
    assert set(sig) == set(signal_names(False))
    assert sig["z.r1"] > 0.0 and sig["z.U"] == pytest.approx(b[-1][0])
    assert all(math.isfinite(v) for v in sig.values())
    with pytest.raises(ValueError, match="measurement"):
        ctl.step(np.zeros(11), r)
    with pytest.raises(ValueError, match="reference"):
        ctl.step(x, np.zeros(7))


def test_pid_signals_are_zeros_not_nan():
    ctl = make_controller("lpid", "paper")
    ctl.reset()
    ctl.step(np.zeros(12), np.array([0, 0, 1.0, 0, 0, 0]))
    s = ctl.signals
    assert s["z.r1"] == 1.0 and s["z.z3"] == 0.0 and s["phi.z1"] == 0.0
    assert s["z.u0"] == pytest.approx(67.599 * 1.0 + 76.339 * T * 1.0)
