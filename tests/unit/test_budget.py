"""Work and memory are estimated before a simulation starts, and refused above the limits."""

from __future__ import annotations

import importlib
import math
import tracemalloc

import numpy as np
import pytest

from iadrc import budget
from iadrc.control import build_controller
from iadrc.defaults import MAX_MEMORY_GIB, MAX_SUBSTEPS
from iadrc.errors import ConfigError
from iadrc.presets import load_preset
from iadrc.sim import hover_controller, simulate

GIB = 2**30
#: the module (the package attribute of that name is the function)
simulate_module = importlib.import_module("iadrc.sim.simulate")


# ---------------------------------------------------------------------------
# budget.check and budget.limits
# ---------------------------------------------------------------------------
def test_check_refuses_work_above_the_limit_with_the_estimate_and_the_option():
    budget.check("a small run", substeps=MAX_SUBSTEPS, memory_bytes=MAX_MEMORY_GIB * GIB)
    with pytest.raises(ConfigError) as exc:
        budget.check("a simulation of 3 run(s) of 9 s", substeps=2.5e13)
    msg = str(exc.value)
    assert msg.startswith("a simulation of 3 run(s) of 9 s needs about 2.5e+13 integration")
    assert "above the limit of 1e+10" in msg
    assert "--max-substeps" in msg
    assert "days" in msg  # the time it would take, in words


def test_check_refuses_memory_above_the_limit_with_the_estimate_and_the_option():
    with pytest.raises(ConfigError) as exc:
        budget.check("a big record", memory_bytes=12.5 * GIB, memory_hint="record less")
    msg = str(exc.value)
    assert msg.startswith("a big record needs about 12.5 GiB of memory")
    assert "above the limit of 8 GiB" in msg
    assert "record less" in msg
    assert "--max-memory" in msg


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_check_refuses_non_finite_estimates(bad):
    # an estimate that overflowed or is NaN must not slip through a `>` comparison
    with pytest.raises(ConfigError, match="sub-steps"):
        budget.check("x", substeps=bad)
    with pytest.raises(ConfigError, match="GiB"):
        budget.check("x", memory_bytes=bad)


def test_limits_raise_and_restore_even_on_error():
    assert budget.current().max_substeps == MAX_SUBSTEPS
    with budget.limits(max_substeps=1e12, max_memory_gib=100.0) as lim:
        assert lim is budget.current()
        budget.check("x", substeps=5e11, memory_bytes=50 * GIB)
        with budget.limits(max_memory_gib=1.0):  # nested: only memory changes
            assert budget.current().max_substeps == 1e12
            with pytest.raises(ConfigError, match="limit of 1 GiB"):
                budget.check("x", memory_bytes=2 * GIB)
        assert budget.current().max_memory_gib == 100.0
    assert budget.current() == budget.Limits()
    with pytest.raises(RuntimeError), budget.limits(max_substeps=1.0):
        raise RuntimeError
    assert budget.current() == budget.Limits()
    with budget.limits(max_substeps=math.inf):
        budget.check("x", substeps=1e300)


def test_limits_lower_them_too():
    with budget.limits(max_substeps=10.0), pytest.raises(ConfigError, match="limit of 10"):
        budget.check("x", substeps=11.0)


@pytest.mark.parametrize("bad", [0, -1.0, math.nan, True, "10", None])
def test_invalid_limits_are_refused(bad):
    with pytest.raises(ConfigError, match="max_substeps"):
        budget.Limits(max_substeps=bad)
    with pytest.raises(ConfigError, match="max_memory_gib"):
        budget.Limits(max_memory_gib=bad)


# ---------------------------------------------------------------------------
# simulate() estimates before it allocates or runs
# ---------------------------------------------------------------------------
@pytest.fixture
def no_loop(monkeypatch):
    """Fail if the compiled loop or a big allocation is reached."""
    def run_batch(*a, **k):
        raise AssertionError("the loop ran although the budget should have refused")

    monkeypatch.setattr(simulate_module, "run_batch", run_batch)


def test_simulate_refuses_work_above_the_limit_before_running(no_loop):
    ctrl = hover_controller()
    # 5 runs x 100 steps x 10 sub-steps = 5000 sub-steps
    with budget.limits(max_substeps=4999.0), pytest.raises(ConfigError) as exc:
        simulate(ctrl, duration=1.0, x0=np.zeros((5, 12)))
    assert "a simulation of 5 run(s) of 1 s needs about 5e+03 integration sub-steps" in str(
        exc.value)
    with pytest.raises(ConfigError, match="--max-substeps"):
        simulate(ctrl, duration=50.0, h=1e-9)  # 5e10 sub-steps
    with pytest.raises(ConfigError, match="--max-substeps"):
        simulate(ctrl, duration=1e9)


def test_simulate_at_the_limit_runs():
    with budget.limits(max_substeps=5000.0):
        res = simulate(hover_controller(), duration=1.0, x0=np.zeros((5, 12)))
    assert res.ok.all()


def test_simulate_refuses_memory_above_the_limit_before_allocating(no_loop):
    # the memory taken, not the time (a busy machine stretches the clock): numpy's arrays
    # are traced, and the refused run's arrays are 1e9 samples (a record of 224 GB,
    # references of 48 GB); the refusal itself needs a few small arrays
    ctrl = hover_controller()
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError, match=r"GiB of memory.*--max-memory"):
            with budget.limits(max_substeps=math.inf):
                simulate(ctrl, duration=1e7)  # 1e9 samples of 28 numbers
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 16 * 2**20, f"{peak / 2**20:.0f} MiB allocated before the refusal"
    # a record that is not kept costs nothing: then only the references count
    with budget.limits(max_memory_gib=1e-4), pytest.raises(ConfigError, match="GiB"):
        simulate(hover_controller(), duration=10.0)


def test_the_memory_estimate_covers_what_simulate_allocates():
    ctrl = build_controller("iadrc", "paper", T=0.01)
    ctrl.params = np.repeat(ctrl.params, 3, axis=0)
    refs = np.zeros((3, 201, 6))
    refs[:, :, 2] = 1.0
    res = simulate(ctrl, duration=2.0, references=refs)
    used = sum(a.nbytes for a in (res.states, res.refs, res.commands, res.disturbances,
                                  res.signals)) + refs.nbytes
    with budget.limits(max_memory_gib=0.99 * used / GIB), pytest.raises(ConfigError,
                                                                          match="GiB"):
        simulate(ctrl, duration=2.0, references=refs)
    with budget.limits(max_memory_gib=1.5 * used / GIB):
        simulate(ctrl, duration=2.0, references=refs)  # the estimate is not wildly high


def test_record_every_makes_a_long_run_fit(no_loop):
    with budget.limits(max_memory_gib=1e-3), pytest.raises(ConfigError):
        simulate(hover_controller(), duration=100.0)
    with budget.limits(max_memory_gib=1e-3), pytest.raises(AssertionError, match="loop ran"):
        simulate(hover_controller(), duration=100.0, record_every=1000)  # passes the budget


def test_the_itd_work_of_a_huge_R_is_counted(no_loop):
    pre = load_preset("paper")
    huge = pre.with_values({f"iadrc.{u}.R": 1e12 for u in ("z", "phi", "theta", "psi")})
    ctrl = build_controller("iadrc", huge, T=0.01)
    with pytest.raises(ConfigError) as exc:
        simulate(ctrl, duration=1.0)
    msg = str(exc.value)
    assert "integration sub-steps" in msg
    assert "ITD R" in msg
    assert "--max-substeps" in msg


# ---------------------------------------------------------------------------
# simulate() refuses empty batches and non-finite inputs
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(("kw", "words"), [
    ({"x0": np.zeros((0, 12))}, "x0 = 'an array of shape (0, 12)'"),
    ({"x0": np.zeros((2, 11))}, "x0 = 'an array of shape (2, 11)'"),
    ({"x0": np.full(12, np.nan)}, "x0 = 'non-finite entries'"),
    ({"x0": np.r_[np.inf, np.zeros(11)]}, "x0 = 'non-finite entries'"),
    ({"references": np.zeros((0, 101, 6))}, "references = '0 rows' is invalid: at least one"),
    ({"references": np.zeros((100, 6))}, "references = 'an array of shape (1, 100, 6)'"),
    ({"references": np.full((101, 6), np.nan)}, "references = 'non-finite entries'"),
    ({"references": lambda t: np.full((t.size, 6), np.inf)}, "references = 'non-finite"),
    ({"schedule": []}, "schedule = '0 entries' is invalid: at least one entry"),
    ({"params": []}, "params = '0 entries' is invalid: at least one entry"),
    # a list of vehicles (or conditions) is named as the argument, with its length
    ({"x0": np.zeros((3, 12)), "vehicle": ["paper", "paper"]},
     "vehicle = ['paper', 'paper'] is invalid: 1 entry or a number of entries that divides 3, "
     "the number of runs of the batch (x0 has 3 rows; run r takes entry r mod 2); 2 given"),
    ({"x0": np.zeros((2, 12)), "conditions": ["ideal"] * 3},
     "x0 = '2 rows' is invalid: 1 row or a number of rows that divides 3, the number of runs of "
     "the batch (conditions has 3 entries; run r takes row r mod 2); 2 given"),
    ({"x0": np.zeros((2, 12)), "vehicle": ["paper"] * 3, "conditions": ["ideal"] * 3},
     "x0 = '2 rows' is invalid: 1 row or a number of rows that divides 3, the number of runs of "
     "the batch (vehicle and conditions has 3 entries"),
    ({"vehicle": ["paper"] * 2, "conditions": ["ideal"] * 3},
     "conditions = ['ideal', 'ideal', 'ideal'] is invalid: 1 entry or as many as the vehicles "
     "(2); 3 given"),
    ({"record_every": 0}, "record_every = 0"),
    ({"record": ("states", "wind")}, "record = 'wind'"),
    ({"duration": math.nan}, "duration = nan"),
    ({"T": 0.0}, "T = 0.0"),
    ({"h": 0.003}, "T = 0.01 is invalid: an integer multiple of h"),
])
def test_simulate_refuses_bad_batches_with_config_error(kw, words, no_loop):
    args = {"duration": 1.0} | kw
    ctrl = build_controller("lpid", "paper", T=args.get("T", 0.01) or 0.01)
    with pytest.raises(ConfigError) as exc:
        simulate(ctrl, **args)
    assert words in str(exc.value)
