"""One vocabulary: the enum tables of iadrc.vocab drive validation, row codes and kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc.control import param_layout, preset_with, unpack_params
from iadrc.control.builder import pack_params
from iadrc.control.layout import STATE_BLOCKS, signal_names
from iadrc.errors import ConfigError
from iadrc.model import derivatives
from iadrc.params import QuadrotorParams
from iadrc.presets import Options, load_preset
from iadrc.sim import STATUS_NAMES, SimBounds, hover_controller, simulate
from iadrc.sim.engine import check_state
from iadrc.vocab import (
    CHANNELS,
    KINDS,
    OPTION_CHOICES,
    STATE_INDEX,
    STATE_NAMES,
    UNIT_CHANNELS,
    WRENCH_INDEX,
    Status,
    option_code,
)


def test_status_names_follow_the_enum():
    assert STATUS_NAMES == ("ok", "nonfinite_state", "tilt_limit", "altitude_bound",
                            "speed_bound", "nonfinite_command", "ground_impact")
    for s in Status:
        assert STATUS_NAMES[s] == s.name.lower()


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        ({}, Status.OK),
        ({6: math.nan}, Status.NONFINITE_STATE),
        ({7: math.radians(91.0)}, Status.TILT_LIMIT),
        ({2: 5.0}, Status.ALTITUDE_BOUND),          # NED z = +5 m: 5 m below the minimum
        ({3: 100.0}, Status.SPEED_BOUND),
    ],
)
def test_compiled_state_check_returns_the_enum_codes(edit, expected):
    x = np.zeros(12)
    x[2] = -1.0
    for k, v in edit.items():
        x[k] = v
    bounds = np.array([0.0, 100.0, 50.0, math.radians(90.0)])
    assert check_state(x, bounds) == expected


def test_python_and_compiled_loops_report_the_same_named_status():
    def nan_cmd(t, x, ref):
        return [math.nan, 0.0, 0.0, 0.0]

    res = simulate(nan_cmd, duration=0.05, x0=np.r_[0, 0, -1.0, np.zeros(9)])
    assert res.status_name(0).startswith("nonfinite_command")
    # the compiled loop: a hover controller on a vehicle 3 m above a 2 m ceiling
    res = simulate(hover_controller(), duration=0.05, x0=np.r_[0, 0, -3.0, np.zeros(9)],
                   bounds=SimBounds(altitude_min=-10.0, altitude_max=2.0))
    assert res.status[0] == Status.ALTITUDE_BOUND


def test_state_index_matches_the_model():
    """STATE_INDEX is where eq. (2) keeps each channel: x-dot of the model is u at zero attitude."""
    assert STATE_NAMES[:3] == ("x", "y", "z")
    p = QuadrotorParams()
    x = np.zeros(12)
    x[3], x[4], x[5] = 1.0, 2.0, 3.0          # body velocities
    x[9], x[10], x[11] = 0.1, 0.2, 0.3        # body rates
    dx = derivatives(x, [p.m * p.g, 0, 0, 0], p)
    np.testing.assert_allclose(dx[[STATE_INDEX[c] for c in ("x", "y", "z")]], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(dx[[STATE_INDEX[c] for c in ("phi", "theta", "psi")]],
                               [0.1, 0.2, 0.3])
    assert tuple(WRENCH_INDEX) == UNIT_CHANNELS
    assert set(CHANNELS) == set(STATE_BLOCKS)
    assert signal_names()[0].split(".")[0] == UNIT_CHANNELS[0]


@pytest.mark.parametrize("option", sorted(OPTION_CHOICES))
def test_every_option_choice_validates_packs_and_unpacks(option):
    base = load_preset("paper")
    lay = param_layout("iadrc")
    for choice in OPTION_CHOICES[option]:
        pre = preset_with(base, "iadrc", {f"options.{option}": choice})
        assert getattr(pre.options, option) == choice
        if option == "observer" and choice == "euler":
            # forward Euler is refused at the paper's w_o T; check the code with a slow observer
            with pytest.raises(ConfigError, match="omega_o"):
                pack_params("iadrc", pre, T=0.01)
            continue
        row = pack_params("iadrc", pre, T=0.01)
        assert row[lay[f"options.{option}"]] == option_code(option, choice)
        assert getattr(unpack_params("iadrc", row, base=pre).options, option) == choice
    with pytest.raises(ConfigError, match=option):
        Options(**{option: "no-such-choice"})


def test_defaults_are_the_first_choices():
    opts = Options()
    for option, choices in OPTION_CHOICES.items():
        assert getattr(opts, option) == choices[0]


def test_kind_codes_are_the_vocab_indices():
    lay = param_layout("lpid")
    for k in KINDS:
        assert pack_params(k, "paper")[lay["kind"]] == KINDS.index(k)
    with pytest.raises(ConfigError, match="kind"):
        pack_params("pid", "paper")
