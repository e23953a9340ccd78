"""MATLAB files: names, the value conventions, one run per struct, atomic writes."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.io import loadmat

import iadrc.matfile as matfile
from iadrc.errors import ConfigError
from iadrc.matfile import (
    CHANNEL_UNITS,
    MAX_NAME,
    matlab_name,
    matlab_names,
    run_structs,
    save_mat,
)
from iadrc.sim import SimResult
from iadrc.vocab import (
    CHANNELS,
    DISTURBANCE_NAMES,
    DISTURBANCE_UNITS,
    ROTOR_SPEED_NAMES,
    STATE_NAMES,
    STATE_UNITS,
    WRENCH_NAMES,
    WRENCH_UNITS,
)

#: What MATLAB accepts as a variable or field name.
VALID = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def _load(path):
    return loadmat(path, squeeze_me=True, struct_as_record=False)


@pytest.mark.parametrize(("text", "name"), [
    ("disturbance-roll-pitch", "disturbance_roll_pitch"),
    ("vehicle.m", "vehicle_m"),
    ("peak_error_phi", "peak_error_phi"),
    ("iadrc:robust", "iadrc_robust"),
    ("tuned/realistic", "tuned_realistic"),
    ("1st case", "x1st_case"),
    ("_hidden", "hidden"),
    ("", "x"),
    ("ümlaut", "mlaut"),
    ("a" * 80, "a" * MAX_NAME),
])
def test_matlab_name(text, name):
    assert matlab_name(text) == name


@given(st.lists(st.text(max_size=80), max_size=12))
def test_any_names_become_distinct_valid_identifiers(texts):
    names = matlab_names(texts)
    assert len(names) == len(texts)
    assert len(set(names)) == len(names)
    for n in names:
        assert VALID.match(n), n
        assert len(n) <= MAX_NAME


def test_colliding_names_get_suffixes_within_the_limit():
    long = "b" * 70
    assert matlab_names(["a-b", "a_b", "a.b", long, long + "x"]) == [
        "a_b", "a_b_2", "a_b_3", "b" * 63, "b" * 61 + "_2"]


def test_values_round_trip(tmp_path):
    path = save_mat(tmp_path / "v.mat", {
        "disturbance-roll-pitch": {"a-b": 1.5, "a_b": "text", "none": None},
        "disturbance_roll_pitch": [1, None, 2.5],
        "names": ["x", None, "é — ok"],
        "flags": [None, None],
        "ints": [1, 2, 3],
        "empty": [],
        "runs": [{"t": np.arange(3.0), "name": "a"}, {"t": np.arange(5.0), "extra": 7}],
    })
    d = _load(path)
    s = d["disturbance_roll_pitch"]
    assert (s.a_b, s.a_b_2) == (1.5, "text")
    assert np.isnan(s.none)
    v = d["disturbance_roll_pitch_2"]
    assert v[0] == 1
    assert np.isnan(v[1])
    assert v[2] == 2.5
    assert [x if np.size(x) else "" for x in d["names"]] == ["x", "", "é — ok"]  # '' is 0x0
    assert d["flags"].dtype == np.float64
    assert np.isnan(d["flags"]).all()
    assert d["ints"].dtype == np.int64
    assert list(d["ints"]) == [1, 2, 3]
    assert d["empty"].size == 0
    runs = d["runs"]
    assert len(runs) == 2
    assert np.array_equal(runs[1].t, np.arange(5.0))
    assert runs[0].extra.size == 0
    assert runs[1].name.size == 0
    assert runs[1].extra == 7


def test_mappings_without_fields_are_written(tmp_path):
    """A list of empty mappings (a struct array with no fields, which savemat refuses)
    becomes a cell of empty matrices, not a TypeError."""
    d = _load(save_mat(tmp_path / "e.mat", {"v": [{}, {}], "w": {}}))
    assert len(d["v"]) == 2
    assert all(np.size(x) == 0 for x in d["v"])


def test_a_failed_write_leaves_no_file_and_no_temporary(tmp_path, monkeypatch):
    def broken(fh, *a, **k):
        fh.write(b"MATLAB 5.0 MAT-file, half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(matfile, "savemat", broken)
    with pytest.raises(OSError, match="No space"):
        save_mat(tmp_path / "out" / "result.mat", {"a": 1.0})
    assert list((tmp_path / "out").iterdir()) == []


def test_a_failed_rewrite_keeps_the_previous_file(tmp_path, monkeypatch):
    path = save_mat(tmp_path / "result.mat", {"a": 1.0})
    before = path.read_bytes()

    def interrupted(fh, *a, **k):
        fh.write(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(matfile, "savemat", interrupted)
    with pytest.raises(KeyboardInterrupt):
        save_mat(path, {"a": 2.0})
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["result.mat"]


def test_too_large_for_v5_is_a_config_error(tmp_path, monkeypatch):
    def too_large(fh, *a, **k):
        raise ValueError("Matrix too large to save with Matlab 5 format")

    monkeypatch.setattr(matfile, "savemat", too_large)
    with pytest.raises(ConfigError, match="--format"):
        save_mat(tmp_path / "r.mat", {"a": 1.0})
    assert list(tmp_path.iterdir()) == []


def _result(n_valid=(6, 3), world=False) -> SimResult:
    """A synthetic batch of two runs; run 1 stopped after 3 instants (NaN after)."""
    rng = np.random.default_rng(3)
    K1 = 6
    n = len(n_valid)

    def series(m):
        a = rng.normal(size=(n, K1, m))
        for r, v in enumerate(n_valid):
            a[r, v:] = np.nan
        return a

    return SimResult(
        t=np.arange(K1) * 0.01, states=series(12), refs=series(6), commands=series(4),
        disturbances=series(6), signals=series(2), signal_names=("phi.z3", "z.U"),
        status=np.array([0, 2]), n_valid=np.array(n_valid), n_saturated=np.array([0, 4]),
        final_state=rng.normal(size=(n, 12)), stop_time=np.array([0.05, 0.03]),
        meta={"controller": "test"},
        commanded=series(4) if world else None, rotor_speeds=series(4) if world else None,
        measurements=series(12) if world else None)


@pytest.mark.parametrize("world", [False, True])
def test_one_struct_per_run_holds_the_result_bit_for_bit(tmp_path, world):
    res = _result(world=world)
    labels = [{"case": "a-b c", "controller": "iadrc"}, {"case": "second", "controller": "iadrc"}]
    path = save_mat(tmp_path / "r.mat", {"runs": run_structs(res, labels,
                                                             [{"z": {"itae": 1.0}}, {}])})
    runs = _load(path)["runs"]
    assert len(runs) == 2
    for i, r in enumerate(runs):
        n = int(res.n_valid[i])
        assert r.case == labels[i]["case"]
        assert np.array_equal(r.t, res.t[:n])
        assert np.array_equal(r.states, res.states[i, :n])
        assert np.array_equal(r.refs, res.refs[i, :n])
        assert np.array_equal(r.commands, res.commands[i, :n])
        assert np.array_equal(r.disturbances, res.disturbances[i, :n])
        assert np.array_equal(r.signals, res.signals[i, :n])
        assert list(r.signal_names) == ["phi.z3", "z.U"]
        assert np.array_equal(r.final_state, res.final_state[i])
        assert not np.isnan(r.states).any()          # only the valid instants
        # the outputs: z is the altitude (up), the rest the state itself
        assert np.array_equal(r.z, -res.states[i, :n, 2])
        assert np.array_equal(r.x, res.states[i, :n, 0])
        assert np.array_equal(r.psi, res.states[i, :n, 8])
        assert np.array_equal(r.ref_theta, res.refs[i, :n, 4])
        for name in ("commanded", "rotor_speeds", "measurements"):
            a = getattr(res, name)
            got = getattr(r, name)
            if world:
                assert np.array_equal(got, a[i, :n])
            else:
                assert got.size == 0
        # names and units from the vocabulary
        assert tuple(r.state_names) == STATE_NAMES
        assert tuple(r.state_units) == STATE_UNITS
        assert tuple(r.ref_names) == CHANNELS
        assert tuple(r.ref_units) == CHANNEL_UNITS
        assert tuple(r.command_names) == WRENCH_NAMES
        assert tuple(r.command_units) == WRENCH_UNITS
        assert tuple(r.disturbance_names) == DISTURBANCE_NAMES
        assert tuple(r.disturbance_units) == DISTURBANCE_UNITS
        assert tuple(r.rotor_speed_names) == ROTOR_SPEED_NAMES
        assert set(r.rotor_speed_units) == {"rad/s"}
    assert (runs[0].status, runs[1].status) == ("ok", "tilt_limit")
    assert runs[1].status_text == "tilt_limit at 0.03 s"
    assert runs[1].status_code == 2
    assert runs[1].stop_time == 0.03
    assert runs[1].n_saturated == 4
    assert runs[0].metrics.z.itae == 1.0
    assert runs[1].metrics._fieldnames == []


def test_channel_units_are_the_states_units():
    assert CHANNEL_UNITS == ("m", "m", "m", "rad", "rad", "rad")
    assert dict(zip(STATE_NAMES, STATE_UNITS, strict=True))["theta"] == "rad"
