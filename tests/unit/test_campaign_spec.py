"""Campaign files, distributions, samplers, parameters and the Wilson interval.

References are independent of the code under test: scipy.stats' own moments,
the Wilson interval as the roots of its defining quadratic, the stratification
property of Sobol and Latin hypercube points, hand-computed vehicle changes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from iadrc.campaign import (
    CampaignSpec,
    Distribution,
    apply_values,
    campaign_names,
    draw_unit,
    load_campaign,
    make_plan,
    wilson_interval,
)
from iadrc.conditions import load_conditions, load_vehicle
from iadrc.errors import ConfigError

# --- distributions ------------------------------------------------------------------


def _draw(entry, n=40000, seed=5):
    d = Distribution.from_value("vary.x", entry)
    return d.ppf(draw_unit("random", n, 1, seed)[:, 0])


def test_uniform_moments():
    x = _draw({"dist": "uniform", "low": 2.0, "high": 5.0})
    assert x.min() >= 2.0
    assert x.max() <= 5.0
    assert x.mean() == pytest.approx(3.5, abs=0.02)
    assert x.var() == pytest.approx(9.0 / 12.0, rel=0.03)


def test_normal_moments():
    x = _draw({"dist": "normal", "mean": -1.0, "std": 0.5})
    assert x.mean() == pytest.approx(-1.0, abs=0.01)
    assert x.std() == pytest.approx(0.5, rel=0.02)
    assert stats.kstest(x, stats.norm(-1.0, 0.5).cdf).pvalue > 1e-3


def test_lognormal_median_and_log_spread():
    x = _draw({"dist": "lognormal", "median": 3.0, "sigma": 0.5})
    assert np.median(x) == pytest.approx(3.0, rel=0.02)
    assert np.log(x).std() == pytest.approx(0.5, rel=0.02)
    # scipy's lognorm with s = sigma, scale = median has mean median exp(sigma^2 / 2)
    assert x.mean() == pytest.approx(stats.lognorm(0.5, scale=3.0).mean(), rel=0.02)


def test_truncnormal_bounds_and_mean_against_scipy():
    x = _draw({"dist": "truncnormal", "mean": 1.0, "std": 1.0, "low": 0.5, "high": 3.0})
    assert x.min() >= 0.5
    assert x.max() <= 3.0
    ref = stats.truncnorm(-0.5, 2.0, loc=1.0, scale=1.0)
    assert x.mean() == pytest.approx(ref.mean(), abs=0.01)
    assert x.std() == pytest.approx(ref.std(), rel=0.03)


def test_choice_frequencies_and_fixed():
    x = _draw({"dist": "choice", "values": [0, 1, 2]}, n=30000)
    freq = np.array([(x == v).mean() for v in (0, 1, 2)])
    assert set(np.unique(x)) == {0.0, 1.0, 2.0}
    assert np.allclose(freq, 1 / 3, atol=0.015)
    d = Distribution.from_value("vary.x", 0.25)
    assert not d.random
    assert np.all(d.ppf(np.array([0.0, 0.7])) == 0.25)


@pytest.mark.parametrize(("entry", "key"), [
    ({"dist": "gamma", "k": 1}, "vary.x.dist"),
    ({"dist": "uniform", "low": 1.0}, "vary.x.high"),
    ({"dist": "uniform", "low": 2.0, "high": 1.0}, "vary.x.high"),
    ({"dist": "normal", "mean": 0.0, "std": 0.0}, "vary.x.std"),
    ({"dist": "normal", "mean": 0.0, "std": 1.0, "low": 0.0}, "vary.x.low"),
    ({"dist": "lognormal", "median": -1.0, "sigma": 1.0}, "vary.x.median"),
    ({"dist": "choice", "values": []}, "vary.x.values"),
    ({"dist": "uniform", "low": 0.0, "high": math.inf}, "vary.x.high"),
    ({"dist": "uniform", "low": 0.0, "high": 1.0, "relative": "yes"}, "vary.x.relative"),
    ("many", "vary.x"),
])
def test_bad_distributions_name_the_key(entry, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        Distribution.from_value("vary.x", entry)


# --- samplers -----------------------------------------------------------------------


def test_sobol_points_are_balanced_in_every_dimension():
    n = 64
    u = draw_unit("sobol", n, 3, seed=11)
    for j in range(3):
        # a (0, m, s)-net in base 2: each of the n intervals [k/n, (k+1)/n) holds one point
        counts = np.bincount((u[:, j] * n).astype(int), minlength=n)
        assert np.all(counts == 1)
    # and in 2-D, each of the 8 x 8 squares holds one point (t = 0 for the first two)
    cells = (u[:, 0] * 8).astype(int) * 8 + (u[:, 1] * 8).astype(int)
    assert np.all(np.bincount(cells, minlength=64) == 1)


def test_latin_hypercube_strata():
    n = 50
    u = draw_unit("lhs", n, 4, seed=2)
    for j in range(4):
        assert np.all(np.bincount((u[:, j] * n).astype(int), minlength=n) == 1)


def test_random_points_are_not_stratified_and_seeds_reproduce():
    u = draw_unit("random", 64, 2, seed=3)
    assert np.bincount((u[:, 0] * 64).astype(int), minlength=64).max() > 1
    for s in ("random", "sobol", "lhs"):
        assert np.array_equal(draw_unit(s, 16, 2, 7), draw_unit(s, 16, 2, 7))
        assert not np.array_equal(draw_unit(s, 16, 2, 7), draw_unit(s, 16, 2, 8))


# --- Wilson ---------------------------------------------------------------------------


@pytest.mark.parametrize(("k", "n"), [(8, 10), (0, 20), (20, 20), (517, 1000), (1, 3)])
def test_wilson_interval_is_the_root_pair_of_its_quadratic(k, n):
    z = stats.norm.ppf(0.975)
    p = k / n
    # |p - q| = z sqrt(q (1 - q) / n)  <=>  (1 + z^2/n) q^2 - (2p + z^2/n) q + p^2 = 0
    roots = np.sort(np.roots([1 + z * z / n, -(2 * p + z * z / n), p * p]).real)
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(max(roots[0], 0.0), abs=1e-12)
    assert hi == pytest.approx(min(roots[1], 1.0), abs=1e-12)


def test_wilson_known_value_and_empty():
    # 8 of 10: 0.4902 .. 0.9433 (Wilson score interval, 95 %)
    lo, hi = wilson_interval(8, 10)
    assert (round(lo, 4), round(hi, 4)) == (0.4902, 0.9433)
    assert wilson_interval(0, 0) == (0.0, 1.0)


# --- parameters -----------------------------------------------------------------------


def test_thrust_to_weight_sizes_the_motors_at_the_nominal_mass():
    v0, c0 = load_vehicle("paper"), load_conditions("realistic")
    v, c = apply_values(v0, c0, {"vehicle.m": (1.5, True), "vehicle.thrust_to_weight": (2.0, False),
                                 "vehicle.tau": (0.03, False)})
    assert v.m == pytest.approx(1.5 * v0.m)
    # 4 b omega_max^2 = 2 m_nominal g: with the payload the vehicle flies at 2 / 1.5
    assert 4 * v.b * v.omega_max ** 2 == pytest.approx(2.0 * v0.m * v.g, rel=1e-12)
    assert v.thrust_to_weight == pytest.approx(2.0 / 1.5, rel=1e-12)
    assert v.tau_up == v.tau_down == 0.03
    assert (v0.m, v0.tau_up) == (load_vehicle("paper").m, load_vehicle("paper").tau_up)
    assert c is c0


def test_sensor_wind_and_fault_changes():
    v0, c0 = load_vehicle("paper"), load_conditions("realistic")
    _, c = apply_values(v0, c0, {"sensors.noise_scale": (2.0, False),
                                 "sensors.delay": (2.0, False),
                                 "wind.w20": (6.0, False),
                                 "wind.gust.amplitude": (4.0, False),
                                 "fault.remaining": (0.5, False)})
    assert np.allclose(c.sensors.noise_std, 2.0 * np.array(c0.sensors.noise_std))
    assert c.sensors.delay == 2
    assert c.wind.dryden.w20 == 6.0
    (g,) = c.wind.gusts
    assert g.amplitude == (4.0, 0.0, 0.0)
    assert (g.start, g.length) == (20.0, 3.0)
    (f,) = c.faults
    assert (f.rotor, f.time, f.remaining) == (1, 20.0, 0.5)
    with pytest.raises(ConfigError, match="whole number"):
        apply_values(v0, c0, {"sensors.delay": (1.5, False)})
    with pytest.raises(ConfigError, match="thrust_to_weight"):
        apply_values(v0, c0, {"vehicle.thrust_to_weight": (0.9, False)})


# --- the campaign file ------------------------------------------------------------------

BASE = {"scenarios": ["disturbance-roll-pitch"], "samples": 4,
        "vary": {"vehicle.m": {"dist": "uniform", "low": 0.8, "high": 1.2, "relative": True}}}


@pytest.mark.parametrize(("change", "key"), [
    ({"colour": "red"}, "colour"),
    ({"sampler": "halton"}, "sampler"),
    ({"controllers": ["pid"]}, r"controllers\[0\]"),
    ({"samples": 0}, "samples"),
    ({"vary": {"vehicle.mass": 1.0}}, r"vary\.vehicle\.mass"),
    ({"grid": {"vehicle.m": {"values": [0.9, 1.0]}}}, r"grid\.vehicle\.m"),
    ({"grid": {"vehicle.tau": {"low": 0.01, "high": 0.02, "n": 1}}}, r"grid\.vehicle\.tau\.n"),
    ({"grid": {"vehicle.tau": {"values": [0.01, 0.01]}}}, r"grid\.vehicle\.tau\.values"),
    ({"grid": {"vehicle.tau": {"values": [0.01]}, "vehicle.l": {"values": [0.2]},
               "vehicle.b": {"values": [1e-4]}}}, "grid"),
    ({"conditions": "ideal", "vary": {"wind.w20": 3.0}}, r"vary\.wind\.w20"),
    ({"conditions": "ideal", "vary": {"fault.time": 3.0}}, r"vary\.fault\.time"),
    ({"presets": ["no-such-preset"]}, "presets"),
    ({"cluster": {"scheduler": ""}}, r"cluster\.scheduler"),
    ({"samples": 10**7}, "samples"),
    ({"h": 0.0}, "h"),
    ({"h": -0.001}, "h"),
    ({"h": "fast"}, "h"),
    ({"h": 0.003}, r"h = 0\.003 .*divides every scenario's T"),
    ({"h": 0.02}, "h"),
    ({"vehicle": ["paper", "hummingbird"]}, "vehicle"),
    ({"conditions": ["ideal", "realistic"]}, "conditions"),
    ({"vehicle": ""}, "vehicle"),
])
def test_bad_campaign_files_name_the_key(change, key):
    with pytest.raises(ConfigError, match=key):
        CampaignSpec.from_dict({**BASE, **change})


def _plan_error(change: dict, tmp_path=None) -> str:
    doc = {**BASE, **change}
    if tmp_path is None:
        spec = CampaignSpec.from_dict(doc)
    else:
        import tomli_w
        path = tmp_path / "mine.toml"
        path.write_text(tomli_w.dumps(doc))
        spec = load_campaign(str(path))
    with pytest.raises(ConfigError) as info:
        make_plan(spec)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def _first_bad(draws: np.ndarray, bad) -> int:
    return int(np.flatnonzero(bad(draws))[0])


def test_a_drawn_value_that_is_not_allowed_names_the_users_key_and_file(tmp_path):
    """A uniform mass going negative: the [vary] key, not the vehicle file's body.m."""
    change = {"vary": {"vehicle.m": {"dist": "uniform", "low": -1.0, "high": 1.0}}}
    draws = make_plan(CampaignSpec.from_dict({**BASE, **change}), check=False).draws[:, 0]
    j = _first_bad(draws, lambda d: d <= 0)
    msg = _plan_error(change, tmp_path)
    assert msg == (f"mine.toml: vary.vehicle.m = {float(draws[j])!r} is invalid: a positive finite "
                   f"number in kg (in draw {j}, runs {3 * j}..{3 * j + 2})")
    assert "body" not in msg


def test_a_relative_draw_is_named_as_a_factor_of_the_nominal_value():
    change = {"vary": {"vehicle.m": {"dist": "normal", "mean": 1.0, "std": 3.0,
                                     "relative": True}}}
    msg = _plan_error(change)
    assert msg.startswith("campaign: vary.vehicle.m = -")
    assert "is invalid: a factor of the nominal value that makes it a positive finite number " \
           "in kg (in draw " in msg
    assert "body.m" not in msg


def test_a_value_that_breaks_another_quantity_names_the_key_then_the_consequence():
    """A payload the motors cannot lift: the drawn key, and why (the vehicle could not hover)."""
    msg = _plan_error({"vary": {"vehicle.m": {"dist": "uniform", "low": 3.0, "high": 4.0,
                                              "relative": True}}})
    assert msg.startswith("campaign: vary.vehicle.m = 3.")
    assert "is invalid: a factor that makes a valid vehicle and conditions (with it, " in msg
    assert "could not hover" in msg


def test_a_grid_value_names_the_grid_key_and_cell():
    msg = _plan_error({"vary": {}, "grid": {"vehicle.tau": {"values": [0.01, -0.01]}}})
    assert msg == ("campaign: grid.vehicle.tau = -0.01 is invalid: a finite number >= 0 in s "
                   "(in grid cell 1, draw 0, runs 12..14)")


def test_values_refused_only_together_are_named_together():
    msg = _plan_error({"vary": {"vehicle.m": {"dist": "uniform", "low": 1.5, "high": 1.6,
                                              "relative": True}},
                       "grid": {"vehicle.thrust_to_weight": {"values": [1.3]}}})
    assert msg.startswith("campaign: vary.vehicle.m = 1.5")
    assert ", grid.vehicle.thrust_to_weight = 1.3 (together in grid cell 0, draw 0, runs 0..2) " \
           "are invalid: values that together make a valid vehicle and conditions" in msg
    assert "could not hover" in msg


@pytest.mark.parametrize(("name", "low", "high", "allowed"), [
    ("vehicle.tau", -1.0, -0.5, "a finite number >= 0 in s"),
    ("vehicle.motor_noise_std", -2.0, -1.0, "a finite number >= 0 in rad/s"),
    ("sensors.noise_std.phi", -1.0, -0.5, "a finite number >= 0 in rad"),
    ("wind.gust.length", -1.0, -0.5, "a positive duration in s"),
    ("sensors.delay", 0.2, 0.8, "a whole number of control periods"),
    ("fault.remaining", 1.5, 2.0, "a fraction in (0, 1]"),
])
def test_every_group_of_parameters_names_its_key(name, low, high, allowed):
    msg = _plan_error({"vary": {name: {"dist": "uniform", "low": low, "high": high}}})
    assert msg.startswith(f"campaign: vary.{name} = ")
    assert f"is invalid: {allowed}" in msg
    assert "(in draw 0, runs 0..2)" in msg


def test_a_large_plan_shows_its_progress_a_small_one_does_not(monkeypatch, capsys):
    from iadrc.campaign import plan as plan_mod

    spec = CampaignSpec.from_dict({**BASE, "samples": 40})
    monkeypatch.setattr(plan_mod, "PLAN_PROGRESS_DRAWS", 40)
    checked = []
    world = plan_mod.Plan.world
    monkeypatch.setattr(plan_mod.Plan, "world", lambda self, g: checked.append(g)
                        or world(self, g))
    make_plan(spec, progress=True)
    err = capsys.readouterr().err
    assert "planning campaign" in err
    assert "draw 40/40" in err
    assert checked == list(range(40))               # every draw checked, once
    make_plan(spec, progress=False)
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(plan_mod, "PLAN_PROGRESS_DRAWS", 41)
    make_plan(spec, progress=True)
    assert capsys.readouterr().err == ""
    checked.clear()
    make_plan(spec, check=False)                    # a replay's: its draws were checked
    assert checked == []


@pytest.mark.parametrize(("vary", "message"), [
    ({"fault.time": {"dist": "uniform", "low": 10.0, "high": 90.0}},
     r"^realistic.toml: fault\[0\]\.time = \d+\.\d+ is invalid: a time within the run, at most "
     r"its 50 s .*\(scenario 'disturbance-roll-pitch', sample fault\.time = \d+\.?\d*\)$"),
    ({"sensors.delay": {"dist": "choice", "values": [1, 150]}},
     r"^realistic.toml: sensors\.delay = 150 is invalid: a delay of at most 1 s, 100 control "
     r"periods .*\(scenario 'disturbance-roll-pitch', sample sensors\.delay = 150\)$"),
], ids=["fault-after-the-run", "delay-above-a-second"])
def test_a_draw_that_does_not_fit_the_run_is_refused_before_any_run(vary, message):
    """A drawn fault after the end or a drawn delay of 1.5 s: refused by the plan, not
    half-way through the campaign by the first chunk that flies it."""
    spec = CampaignSpec.from_dict({**BASE, "conditions": "realistic", "samples": 16,
                                   "vary": vary})
    with pytest.raises(ConfigError, match=message):
        make_plan(spec)
    ok = {k: ({**d, "high": 50.0} if "high" in d else {**d, "values": [1, 100]})
          for k, d in vary.items()}
    make_plan(CampaignSpec.from_dict({**BASE, "conditions": "realistic", "samples": 16,
                                      "vary": ok}))


def test_packaged_campaigns_load_and_round_trip():
    assert set(campaign_names()) >= {"payload-and-motors", "gusty-day"}
    for name in campaign_names():
        spec = load_campaign(name)
        again = CampaignSpec.from_dict(spec.to_dict(), name=spec.name)
        assert again == spec
        assert again.digest() == spec.digest()
    pm = load_campaign("payload-and-motors")
    assert [a.name for a in pm.grid] == ["vehicle.thrust_to_weight", "vehicle.tau"]
    assert min(pm.grid[0].values) == 1.8
    assert max(pm.grid[0].values) == 4.0
    assert min(pm.grid[1].values) == 0.005
    assert max(pm.grid[1].values) == 0.04
    assert pm.vary["vehicle.m"].support() == (0.5, 1.5)
    assert pm.vary["vehicle.m"].relative


def test_plan_layout_common_random_numbers_and_chunks():
    spec = CampaignSpec.from_dict({**BASE, "chunk_runs": 7,
                                   "grid": {"vehicle.tau": {"values": [0.01, 0.02, 0.03]}}})
    plan = make_plan(spec)
    assert plan.runs_per_draw == 3
    assert plan.n_draws == 12
    assert plan.n_runs == 36
    assert plan.draws_per_chunk == 2
    assert plan.n_chunks == 6
    covered = [g for c in range(plan.n_chunks) for g in plan.chunk_draws(c)]
    assert covered == list(range(12))
    # the same draw in every cell: same mass, same noise; the cell changes tau only
    a, b = plan.values(1), plan.values(1 + 4)
    assert a["vehicle.m"] == b["vehicle.m"]
    assert a["vehicle.tau"] != b["vehicle.tau"]
    assert plan.run_id(1, "s", "c") == plan.run_id(5, "s", "c") != plan.run_id(2, "s", "c")
    # a different seed changes the draws
    other = make_plan(CampaignSpec.from_dict({**BASE, "seed": 9}))
    assert other.draws[0, 0] != make_plan(CampaignSpec.from_dict(BASE)).draws[0, 0]


def test_a_campaign_step_replaces_every_scenarios_and_counts_in_the_digest():
    own = CampaignSpec.from_dict(BASE)
    coarse = CampaignSpec.from_dict({**BASE, "h": 0.005})
    assert [sc.h for sc in own.load_scenarios()] == [0.001]
    assert [sc.h for sc in coarse.load_scenarios()] == [0.005]
    assert coarse.to_dict()["h"] == 0.005
    assert "h" not in own.to_dict()
    assert CampaignSpec.from_dict(coarse.to_dict()) == coarse     # the saved file keeps it
    assert coarse.digest() != own.digest()                         # a resume notices it


def test_the_order_of_vary_and_grid_decides_the_runs_and_the_digest():
    """Swapping two varied parameters (or the two grid axes) gives other runs: a draw's
    columns of the unit cube, the cells' order; the digest, which a resume and a
    replay trust, must see it although the file's tables are otherwise the same."""
    vary = {"vehicle.m": {"dist": "uniform", "low": 0.8, "high": 1.2, "relative": True},
            "vehicle.l": {"dist": "uniform", "low": 0.9, "high": 1.1, "relative": True}}
    grid = {"vehicle.tau": {"values": [0.01, 0.02]},
            "vehicle.thrust_to_weight": {"values": [2.0, 3.0]}}
    a = CampaignSpec.from_dict({**BASE, "vary": vary, "grid": grid})
    b = CampaignSpec.from_dict({**BASE, "vary": dict(reversed(vary.items())), "grid": grid})
    c = CampaignSpec.from_dict({**BASE, "vary": vary, "grid": dict(reversed(grid.items()))})
    pa_, pb = make_plan(a), make_plan(b)
    assert pa_.values(0)["vehicle.m"] != pb.values(0)["vehicle.m"]    # other runs ...
    assert len({a.digest(), b.digest(), c.digest()}) == 3            # ... other digests
    assert CampaignSpec.from_dict(b.to_dict()).digest() == b.digest()  # the saved file's


def test_two_presets_of_one_name_are_refused(tmp_path):
    """Runs and summaries are labelled by the preset's name: two files both named
    "tuned" (iadrc tune's default) would fly one preset's gains under both."""
    from dataclasses import replace

    from iadrc.presets import load_preset

    for stem in ("r", "c"):
        replace(load_preset("robust"), name="tuned").to_toml(tmp_path / f"{stem}.toml")
    with pytest.raises(ConfigError, match=r"presets\[1\].*named 'tuned'"):
        CampaignSpec.from_dict({**BASE, "presets": [str(tmp_path / "r.toml"),
                                                    str(tmp_path / "c.toml")]})
    CampaignSpec.from_dict({**BASE, "presets": ["robust", str(tmp_path / "c.toml")]})


def test_sobol_with_a_sample_count_that_is_not_a_power_of_two_warns_nothing(recwarn):
    pts = draw_unit("sobol", 6, 2, 3)
    assert pts.shape == (6, 2)
    assert not [w for w in recwarn if "Sobol" in str(w.message)]
