"""The per-step API under faults: strict shapes, non-finite samples raised or held."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from iadrc import QuadrotorParams
from iadrc.control import make_controller
from iadrc.control.stepper import INPUT_BOUND
from iadrc.errors import ConfigError
from iadrc.presets import load_preset
from iadrc.sim import simulate

T = 0.01
HOVER = np.r_[0.0, 0.0, -1.0, np.zeros(9)]          # at rest, 1 m up (NED z = -1)
REF = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])       # hold it


def _clean_inputs(n: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic, varying measurements and references (no plant: the controller alone)."""
    rng = np.random.default_rng(seed)
    x = np.tile(HOVER, (n, 1)) + 0.02 * rng.standard_normal((n, 12))
    r = np.tile(REF, (n, 1))
    r[n // 3:, 3] = math.radians(3.0)
    return x, r


@pytest.mark.parametrize(("bad", "which"), [
    (np.zeros((3, 4)), "measurement"), (np.zeros((12, 1)), "measurement"),
    (np.zeros(13), "measurement"), (np.zeros(0), "measurement"), (0.0, "measurement"),
])
def test_wrong_measurement_shapes_raise(bad, which):
    c = make_controller("iadrc", "tuned", T=T)
    c.reset(HOVER, REF)
    with pytest.raises(ValueError, match=rf"{which} must have shape \(12,\), got"):
        c.step(bad, REF)


@pytest.mark.parametrize("bad", [np.zeros((2, 3)), np.zeros(7), np.zeros((6, 1))])
def test_wrong_reference_shapes_raise(bad):
    c = make_controller("lpid", "paper", T=T)
    with pytest.raises(ValueError, match=r"reference must have shape \(6,\)"):
        c.step(HOVER, bad)
    with pytest.raises(ValueError, match=r"ref0 must have shape \(6,\)"):
        c.reset(HOVER, bad)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_non_finite_input_raises_by_default_and_leaves_the_state(kind, value):
    c = make_controller(kind, "tuned", T=T)
    c.reset(HOVER, REF)
    for _ in range(5):
        c.step(HOVER, REF)
    state = c.state.copy()
    x = HOVER.copy()
    x[7] = value
    with pytest.raises(ValueError, match=r"non-finite input: measurement entries \[7\]"):
        c.step(x, REF)
    r = REF.copy()
    r[2] = value
    with pytest.raises(ValueError, match=r"reference entries \[2\]"):
        c.step(HOVER, r)
    np.testing.assert_array_equal(c.state, state)
    with pytest.raises(ValueError, match="x0 has non-finite entries at indices"):
        c.reset(x, REF)


def test_invalid_on_nonfinite_is_a_config_error():
    with pytest.raises(ConfigError, match=r"on_nonfinite = 'ignore' is invalid: one of"):
        make_controller("iadrc", "tuned", on_nonfinite="ignore")


def test_hold_before_any_good_sample_raises():
    c = make_controller("iadrc", "tuned", T=T, on_nonfinite="hold")
    x = HOVER.copy()
    x[0] = math.nan
    with pytest.raises(ValueError, match="before the first good step"):
        c.step(x, REF)


@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_hold_returns_the_last_command_and_skips_the_sample_exactly(kind):
    xs, rs = _clean_inputs(520)
    held = make_controller(kind, "tuned", T=T, on_nonfinite="hold")
    fresh = make_controller(kind, "tuned", T=T)
    held.reset(xs[0], rs[0])
    fresh.reset(xs[0], rs[0])
    for k in range(10):
        cmd = held.step(xs[k], rs[k])
        fresh.step(xs[k], rs[k])
    state = held.state.copy()
    for bad in (np.nan, np.inf):
        x = xs[10].copy()
        x[[2, 6, 9]] = bad
        again = held.step(x, rs[10])
        np.testing.assert_array_equal(again, cmd)  # the previous command, held
        np.testing.assert_array_equal(held.state, state)  # the observer saw nothing
        r = rs[10].copy()
        r[4] = bad
        np.testing.assert_array_equal(held.step(xs[10], r), cmd)
    assert held.n_held == 4
    assert held.k == 14  # time goes on
    for k in range(10, 520):
        a = held.step(xs[k], rs[k])
        b = fresh.step(xs[k], rs[k])
    # the controller does not depend on absolute time: skipping the bad samples is exactly
    # as if they had never been given (hence no NaN can linger in the observer)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(held.state, fresh.state)
    assert np.all(np.isfinite(held.state))
    assert held.n_held == 4


def test_dropouts_in_closed_loop_are_held_and_the_vehicle_stays_in_hover():
    """A sensor that returns NaN every 25th sample: hold mode keeps hovering."""
    c = make_controller("iadrc", "tuned", T=T, on_nonfinite="hold")
    c.reset(HOVER, REF)
    calls = {"n": 0}

    def controller(t, x, ref):
        calls["n"] += 1
        if calls["n"] % 25 == 0:
            x = np.full(12, np.nan)
        return c.step(x, ref)

    ref = np.tile(REF, (501, 1))
    ref[100:, 3] = math.radians(5.0)  # a roll step at 1 s, then back to level at 3 s
    ref[300:, 3] = 0.0
    res = simulate(controller, duration=5.0, x0=HOVER, references=ref)
    assert res.status_name(0) == "ok"
    assert c.n_held == calls["n"] // 25 > 10
    assert np.all(np.isfinite(res.commands[0]))
    p = QuadrotorParams()
    tail = res.commands[0, -50:]
    assert np.allclose(tail[:, 0], p.m * p.g, rtol=0.01)  # thrust back to hover
    assert np.all(np.abs(tail[:, 1:]) < 1e-3)             # torques back near zero
    x = res.states[0, -1]
    assert abs(-x[2] - 1.0) < 0.02                           # altitude held
    assert np.all(np.abs(x[6:9]) < math.radians(0.5))       # level again


def test_dropouts_without_hold_stop_the_step():
    c = make_controller("iadrc", "tuned", T=T)
    c.reset(HOVER, REF)
    c.step(HOVER, REF)
    with pytest.raises(ValueError, match="non-finite"):
        c.step(np.full(12, np.nan), REF)


def test_a_step_of_unbounded_work_is_refused_up_front():
    huge = load_preset("paper").with_values({"iadrc.z.R": 1e12})
    with pytest.raises(ConfigError, match="ITD R"):
        make_controller("iadrc", huge, T=T)


# ---------------------------------------------------------------------------
# issue 25: finite overflow is non-finite input; numbers only
# ---------------------------------------------------------------------------
#: finite entries no step may take: beyond INPUT_BOUND, up to the largest double
HUGE = (1e308, -1e308, -1e200, 2.0 * INPUT_BOUND)


@pytest.mark.parametrize("value", HUGE)
@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_a_finite_overflowing_input_raises_by_default_and_leaves_the_state(kind, value):
    c = make_controller(kind, "tuned", T=T)
    c.reset(HOVER, REF)
    for _ in range(5):
        c.step(HOVER, REF)
    state, k = c.state.copy(), c.k
    x = HOVER.copy()
    x[2] = value
    with pytest.raises(ValueError, match=r"non-finite input: measurement entries \[2\] above "
                       r"1e\+06 in magnitude"):
        c.step(x, REF)
    r = REF.copy()
    r[0] = value
    with pytest.raises(ValueError, match=r"reference entries \[0\] above 1e\+06"):
        c.step(HOVER, r)
    np.testing.assert_array_equal(c.state, state)
    assert c.k == k
    for name, args in (("x0", (x, REF)), ("ref0", (HOVER, r))):
        with pytest.raises(ValueError, match=rf"{name} has entries at indices \[\d\] above "
                           r"1e\+06 in magnitude"):
            c.reset(*args)
        np.testing.assert_array_equal(c.state, state)
    # the bound itself is a starting state, and its first step is finite
    edge = HOVER.copy()
    edge[:3] = [INPUT_BOUND, -INPUT_BOUND, -INPUT_BOUND]
    c.reset(edge, np.r_[INPUT_BOUND, -INPUT_BOUND, INPUT_BOUND, 0.0, 0.0, 0.0])
    assert np.all(np.isfinite(c.step(edge, REF)))


@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_a_held_1e308_sample_is_as_if_it_had_never_been_given(kind):
    """The issue's case: -inf for that step and NaN for every later good step, before."""
    xs, rs = _clean_inputs(300)
    held = make_controller(kind, "tuned", T=T, on_nonfinite="hold")
    fresh = make_controller(kind, "tuned", T=T)
    held.reset(xs[0], rs[0])
    fresh.reset(xs[0], rs[0])
    bad = {20: ("x", 2, 1e308), 21: ("x", 9, -1e308), 40: ("r", 2, 1e308), 41: ("r", 3, 1e200)}
    last = None
    for k in range(300):
        x, r = xs[k].copy(), rs[k].copy()
        if k in bad:
            which, i, v = bad[k]
            (x if which == "x" else r)[i] = v
            np.testing.assert_array_equal(held.step(x, r), last)
            continue
        last = held.step(x, r)
        np.testing.assert_array_equal(last, fresh.step(x, r))
    assert held.n_held == len(bad)
    np.testing.assert_array_equal(held.state, fresh.state)


def _overflowing_gain(c) -> np.ndarray:
    """Edit the roll gain of an LPID so that a 10 rad roll error overflows the torque."""
    from iadrc.control import param_layout

    c.params[param_layout("lpid")["phi.kp"]] = 1e308
    return np.r_[REF[:3], 10.0, 0.0, 0.0]


def test_a_step_whose_arithmetic_overflows_raises_or_holds_with_the_state_kept():
    c = make_controller("lpid", "tuned", T=T)
    c.reset(HOVER, REF)
    good = c.step(HOVER, REF)
    state, sig = c.state.copy(), c.last_signals
    ref = _overflowing_gain(c)
    with pytest.raises(ValueError, match="non-finite step: the command, state or signals"):
        c.step(HOVER, ref)
    np.testing.assert_array_equal(c.state, state)
    np.testing.assert_array_equal(c.last_signals, sig)
    h = make_controller("lpid", "tuned", T=T, on_nonfinite="hold")
    h.reset(HOVER, REF)
    np.testing.assert_array_equal(h.step(HOVER, REF), good)
    ref = _overflowing_gain(h)
    np.testing.assert_array_equal(h.step(HOVER, ref), good)
    assert h.n_held == 1
    assert np.all(np.isfinite(h.state))


def test_a_first_step_that_overflows_raises_even_in_hold_mode_and_resets_nothing():
    c = make_controller("lpid", "tuned", T=T, on_nonfinite="hold")
    ref = _overflowing_gain(c)
    with pytest.raises(ValueError, match=r"before the first good step"):
        c.step(HOVER, ref)
    assert c.state is None
    x = HOVER.copy()
    x[0] = 1e308
    with pytest.raises(ValueError, match=r"above 1e\+06 in magnitude \(before the first good"):
        c.step(x, REF)


#: values numpy would coerce to float silently (or with a warning only)
NOT_REAL = {
    "complex": lambda n: np.zeros(n) + 1j,
    "complex-list": lambda n: [0.0] * (n - 1) + [1 + 2j],
    "strings": lambda n: ["1e3"] * n,
    "string-array": lambda n: np.array(["0"] * n),
    "mixed-objects": lambda n: [0.0] * (n - 1) + ["1e3"],
    "booleans": lambda n: [True] * n,
    "none": lambda n: [None] * n,
}


@pytest.mark.filterwarnings("error")    # not even a ComplexWarning on the way
@pytest.mark.parametrize("what", list(NOT_REAL))
def test_the_step_api_refuses_complex_and_string_input_naming_the_argument(what):
    make = NOT_REAL[what]
    c = make_controller("iadrc", "tuned", T=T)
    with pytest.raises(ConfigError, match=r"^x0 = .* is invalid: real numbers"):
        c.reset(make(12), REF)
    with pytest.raises(ConfigError, match=r"^ref0 = .* is invalid: real numbers"):
        c.reset(HOVER, make(6))
    c.reset(HOVER, REF)
    state = c.state.copy()
    with pytest.raises(ConfigError, match=r"^measurement = .* is invalid: real numbers"):
        c.step(make(12), REF)
    with pytest.raises(ConfigError, match=r"^reference = .* is invalid: real numbers"):
        c.step(HOVER, make(6))
    np.testing.assert_array_equal(c.state, state)
    assert c.k == 0


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("what", ["complex", "strings", "mixed-objects"])
def test_the_python_api_refuses_complex_and_string_arrays_naming_the_argument(what):
    from iadrc.control import build_controller, init_state
    from iadrc.model import derivatives, wrench_to_rotor_speeds

    make = NOT_REAL[what]
    ctrl = build_controller("lpid", "tuned", T=T)
    calls = [
        ("x0", lambda: simulate(ctrl, duration=0.05, x0=make(12))),
        ("references", lambda: simulate(ctrl, duration=0.05, references=[make(6)] * 6)),
        ("controller(t, x, ref)", lambda: simulate(lambda t, x, r: make(4), duration=0.05)),
        ("x0", lambda: init_state(make(12), REF)),
        ("ref0", lambda: init_state(HOVER, make(6))),
        ("wrench", lambda: wrench_to_rotor_speeds(make(4), QuadrotorParams())),
        ("x", lambda: derivatives(make(12), np.zeros(4), QuadrotorParams())),
    ]
    for name, call in calls:
        with pytest.raises(ConfigError, match=rf"^{re.escape(name)} = .* is invalid: real "):
            call()
