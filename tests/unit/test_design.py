"""``iadrc design``: gains that follow the vehicle, by stated rules, checked independently.

References: the design forms against gains typed by hand from the vehicle files;
the lagged plant against scipy's ZOH of the transfer function; the margins
against python-control's ``margin`` on the same discrete loop; the PID's
feedback path against a hand-written discrete PID; the designed presets flown
in the simulator on each shipped vehicle under the realistic conditions.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from iadrc.analysis.lagged import check_loop, iadrc_feedback, lagged_plant, pid_feedback
from iadrc.analysis.loop import _w_of, w_to_z
from iadrc.cli import main
from iadrc.conditions import load_conditions, load_vehicle
from iadrc.control import build_controller
from iadrc.design import (
    _CHANNEL,
    _RATE_CHANNEL,
    OMEGA_STEP,
    Rules,
    _Loop,
    _RateLoop,
    design,
    itd_speed,
)
from iadrc.errors import ConfigError, VehicleMismatchWarning
from iadrc.presets import load_preset

#: Typed from conditions/vehicles/*.toml: m, Ix, Iy, Iz, b, d, l.
HAND = {
    "hummingbird": (0.5, 3.665e-3, 3.665e-3, 7.03e-3, 5.57e-6, 1.36e-7, 0.17),
    "crazyflie": (0.03, 1.43e-5, 1.43e-5, 2.89e-5, 2.3e-8, 7.8e-10, 0.043),
    "x500": (2.0, 0.0216667, 0.0216667, 0.04, 8.54858e-6, 0.016 * 8.54858e-6, 0.2475),
}


@pytest.fixture(scope="module")
def designs() -> dict:
    real = load_conditions("realistic")
    return {name: design(load_vehicle(name), real) for name in ("paper", "hummingbird",
                                                                 "crazyflie", "x500")}


def _vehicle_numbers(name: str) -> tuple[float, ...]:
    v = load_vehicle(name)
    return (v.m, v.Ix, v.Iy, v.Iz, v.b, v.d, v.l)


@pytest.mark.parametrize("name", sorted(HAND))
def test_the_hand_numbers_are_the_vehicle_files(name: str) -> None:
    assert _vehicle_numbers(name) == pytest.approx(HAND[name], rel=2e-5)


@pytest.mark.parametrize("name", sorted(HAND))
def test_the_forms_map_onto_the_vehicle_as_computed_by_hand(name: str, designs) -> None:
    m, ix, iy, iz, b, d, l = HAND[name]
    des = designs[name]
    pr = des.preset
    wc = {(u.kind, u.unit): u.omega_c for u in des.units}
    b_true = {"z": 1 / m, "phi": b * l / ix, "theta": b * l / iy, "psi": d / iz}
    inertia = {"z": m, "phi": ix, "theta": iy, "psi": iz}
    for unit in ("z", "phi", "theta", "psi"):
        w = wc[("iadrc", unit)]
        u = pr.iadrc[unit]
        assert u.b0 == pytest.approx(b_true[unit], rel=1e-4), unit
        assert u.omega_o == pytest.approx(4 * w, rel=1e-12)
        assert (u.k11, u.k21, u.k12, u.k22) == pytest.approx((w * w, 2 * w, 0.0, 0.0))
        w = wc[("lpid", unit)]
        p = pr.lpid[unit]
        assert (p.kp, p.kd, p.ki) == pytest.approx(
            (3 * w * w * inertia[unit], 3 * w * inertia[unit], w**3 * inertia[unit]), rel=1e-4)
        n = pr.nlpid[unit]
        assert (n.k11, n.k21, n.k31) == pytest.approx((p.kp, p.kd, p.ki), rel=1e-12)
    # limits from the rotors: the thrust range, and the torque room about hover in U's units
    v = load_vehicle(name)
    assert (pr.iadrc.z.u_min, pr.iadrc.z.u_max) == pytest.approx((v.min_thrust, v.max_thrust))
    room = min(v.omega_max**2 - v.hover_rotor_speed**2, v.hover_rotor_speed**2
               - v.omega_min**2)
    assert pr.iadrc.phi.u_max == pytest.approx(2 * room, rel=1e-12)  # 2 b l dS / (b l)
    assert pr.iadrc.psi.u_max == pytest.approx(4 * room, rel=1e-12)  # 4 d dS / d
    assert pr.vehicle == name


def test_the_lagged_plant_is_scipys_zoh_of_the_transfer_function() -> None:
    b, T, tau = 2.6e-4, 0.01, 0.072
    num, den = lagged_plant(b, T, tau, delay=2)
    nz, dz, _ = signal.cont2discrete(([b], [tau, 1.0, 0.0, 0.0]), T, method="zoh")
    theta = np.array([0.01, 0.1, 0.5, 1.0, 2.0, 3.0])
    z = np.exp(1j * theta)
    want = np.polyval(np.ravel(nz), z) / np.polyval(dz, z) * z**-2
    got = np.polyval(num, _w_of(theta)) / np.polyval(den, _w_of(theta))
    # (the transfer-function path is the ill-conditioned one: a triple pole at z = 1)
    np.testing.assert_allclose(got, want, rtol=1e-5)
    # and without the lag the paper's double integrator b T^2 (z + 1) / (2 (z - 1)^2)
    num0, den0 = lagged_plant(b, T)
    got0 = np.polyval(num0, _w_of(theta)) / np.polyval(den0, _w_of(theta))
    np.testing.assert_allclose(got0, b * T * T * (z + 1) / (2 * (z - 1) ** 2), rtol=1e-9)


def test_the_pid_feedback_path_is_a_hand_written_discrete_pid() -> None:
    kp, kd, ki, T = 2.0, 0.3, 1.5, 0.01
    theta = np.array([0.003, 0.05, 0.4, 1.7, 3.0])
    z = np.exp(1j * theta)
    # U = kp e - kd (y - y_prev)/T + ki e_i, e_i = e_i_prev + T e, e = -y:  U = -C y
    hand = kp + kd * (1 - 1 / z) / T + ki * T / (1 - 1 / z)
    num, den = pid_feedback(kp, kd, ki, T)
    got = np.polyval(num, _w_of(theta)) / np.polyval(den, _w_of(theta))
    np.testing.assert_allclose(got, hand, rtol=1e-10)


@pytest.mark.filterwarnings("ignore:stability_margins:UserWarning")
@pytest.mark.parametrize(("kind", "unit", "tau", "delay"), [("iadrc", "phi", 0.02, 1),
                                                 ("lpid", "z", 0.072, 2),
                                                 ("iadrc", "z", 0.0, 0)])
def test_the_margins_agree_with_python_control(kind, unit, tau, delay) -> None:
    control = pytest.importorskip("control")
    T, b, w = 0.01, (1.0 if unit == "z" else 2e-3), 3.0
    ctrl = (iadrc_feedback(4 * w, b, w * w, 2 * w, T) if kind == "iadrc"
            else pid_feedback(3 * w * w / b, 3 * w / b, w**3 / b, T))
    plant = lagged_plant(b, T, tau, delay)
    chk = check_loop(ctrl, plant, T)
    num = w_to_z(np.polymul(ctrl[0], plant[0]))
    den = w_to_z(np.polymul(ctrl[1], plant[1]))
    gm, pm, _, _ = control.margin(control.tf(num, den, T))
    assert chk.phase_margin_deg == pytest.approx(pm, abs=0.05)
    assert 20 * math.log10(gm) == pytest.approx(chk.gain_margin_db, abs=0.05)
    cl = control.feedback(control.tf(num, den, T), 1)
    assert chk.radius == pytest.approx(max(abs(control.poles(cl))), abs=1e-6)


def _loop_of(u, des, vehicle):
    """The loop the design scanned for a unit (per-channel kinds, or se3/cascade's axis)."""
    noise = load_conditions("realistic").sensors.noise_std
    if u.kind in ("se3", "cascade"):
        return _RateLoop(u.unit, 1.0 / u.b, des.T, des.tau, des.delay,
                         float(noise[_CHANNEL[u.unit]]), float(noise[_RATE_CHANNEL[u.unit]]))
    return _Loop(u.kind, u.unit, u.b, des.T, des.tau, des.delay, float(noise[_CHANNEL[u.unit]]))


@pytest.mark.parametrize("name", ["paper", "hummingbird", "crazyflie", "x500"])
def test_each_unit_is_the_largest_bandwidth_that_meets_the_rules(name: str, designs) -> None:
    des = designs[name]
    r = des.rules
    assert (r.phase_margin_deg, r.gain_margin_db, r.noise_fraction) == (30.0, 6.0, 0.1)
    assert {u.kind for u in des.units} == {"iadrc", "lpid", "nlpid", "se3", "cascade"}
    for u in des.units:
        c = u.check
        assert c.radius < 1, u
        assert c.phase_margin_deg >= 30, u
        assert abs(c.gain_margin_db) >= 6, u
        assert u.noise_rms <= 0.1 * u.headroom, u
        loop = _loop_of(u, des, load_vehicle(name))
        again = loop(u.omega_c)
        assert again.phase_margin_deg == pytest.approx(c.phase_margin_deg, rel=1e-9)
        assert loop.effort_noise(u.omega_c, again) == pytest.approx(u.noise_rms, rel=1e-9)
        # one grid step up breaks the rule the design names as its limit
        w = u.omega_c * OMEGA_STEP
        nxt = loop(w)
        broken = {"stability": nxt.radius >= 1, "phase margin": nxt.phase_margin_deg < 30,
                  "gain margin": abs(nxt.gain_margin_db) < 6,
                  "sensor noise": loop.effort_noise(w, nxt) > 0.1 * u.headroom}
        assert broken[u.limit], (u.kind, u.unit, u.limit, nxt)


def test_the_cascade_is_the_se3_pd_split_into_p_loops(designs) -> None:
    # a P attitude loop into a P rate loop is the PD on the measured rate: kd = rate_p,
    # kp = rate_p att_p; each integral's zero at a tenth of the bandwidth kd / 2
    pr = designs["hummingbird"].preset
    se3, cc = pr.se3, pr.cascade
    for kp, kd, outer, inner, integ in ((se3.kp_att, se3.kd_att, cc.att_p, cc.rate_p, cc.rate_i),
                                        (se3.kp_pos, se3.kd_pos, cc.pos_p, cc.vel_p, cc.vel_i)):
        assert inner == pytest.approx(kd, rel=1e-12)
        assert [i * o for i, o in zip(inner, outer, strict=True)] == pytest.approx(kp, rel=1e-12)
        assert integ == pytest.approx([d * 0.1 * d / 2 for d in kd], rel=1e-12)
    assert cc.rate_max == pytest.approx((math.radians(220), math.radians(220), math.radians(200)))


def test_the_rules_follow_the_motor_lag_and_the_delay() -> None:
    v = load_vehicle("hummingbird")
    slow = dataclasses.replace(v, tau_up=0.06, tau_down=0.06)
    real = load_conditions("realistic")
    fast = design(v, real, kinds=("iadrc",))
    lagged = design(slow, real, kinds=("iadrc",))
    assert lagged.units[1].omega_c < 0.7 * fast.units[1].omega_c  # phi
    assert lagged.units[1].limit == "phase margin"
    ideal = design(v, load_conditions("ideal"), kinds=("iadrc",))
    assert ideal.tau == 0.0
    assert ideal.delay == 0
    assert ideal.units[1].omega_c > fast.units[1].omega_c


def test_the_itd_speed_rule() -> None:
    # the loop's bandwidth when the rotors allow it, else the acceleration of the step
    assert itd_speed(2.0, 1e9, 1.0) == pytest.approx(2.0 * math.sqrt(16.772 / 2.793))
    r = itd_speed(50.0, 10.0, 1.0)
    assert r * r * math.tanh(2.793 / 16.772) == pytest.approx(0.5 * 10.0)


def test_bad_requests_name_the_field() -> None:
    real = load_conditions("realistic")
    with pytest.raises(ConfigError, match="controller"):
        design(load_vehicle("paper"), real, kinds=("pd",))
    with pytest.raises(ConfigError, match="T = 5"):
        design(load_vehicle("paper"), real, T=5.0)
    with pytest.raises(ConfigError, match="rules"):
        design(load_vehicle("paper"), real, rules=Rules(phase_margin_deg=89.0))


def test_a_designed_preset_flies_its_vehicle_without_a_mismatch_warning(designs) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", VehicleMismatchWarning)
        build_controller("iadrc", designs["hummingbird"].preset, vehicle="hummingbird")
    with pytest.warns(VehicleMismatchWarning):
        build_controller("iadrc", designs["hummingbird"].preset, vehicle="paper")


def test_the_command_writes_the_preset_and_its_table(tmp_path: Path, capsys) -> None:
    out = tmp_path / "h.toml"
    assert main(["design", "--vehicle", "hummingbird", "--controller", "iadrc",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "phase margin" in printed
    assert "iadrc  phi" in printed
    text = out.read_text()
    assert str(tmp_path) not in text
    assert "/home" not in text
    pr = load_preset(out)
    assert pr.vehicle == "hummingbird"
    assert pr.lpid is None
    assert pr.iadrc is not None
    assert tomllib.loads(text)["meta"]["name"] == "designed-hummingbird"


def test_a_hostile_vehicle_name_stays_in_its_comment(tmp_path: Path) -> None:
    src = Path(load_vehicle("hummingbird").path).read_text()
    bad = 'x\\" */ #error [meta] \\\\'
    (tmp_path / "v.toml").write_text(src.replace('name = "hummingbird"', f'name = "{bad}"'))
    out = tmp_path / "p.toml"
    assert main(["design", "--vehicle", str(tmp_path / "v.toml"), "--controller", "iadrc",
                 "--out", str(out)]) == 0
    name = load_vehicle(tmp_path / "v.toml").name
    data = tomllib.loads(out.read_text())
    assert data["meta"]["vehicle"] == name
    header = [ln for ln in out.read_text().splitlines() if ln.startswith("# iadrc ")]
    assert header
    assert json.dumps(name) in header[0]


@pytest.mark.parametrize(("argv", "field"), [(["--controller", "iadrc,pd"], "--controller"),
                                        (["--vehicle", "nope"], "vehicle"),
                                        (["--out", "x.txt"], "--out")])
def test_bad_input_is_exit_2_and_writes_nothing(tmp_path: Path, monkeypatch, capsys, argv,
                                                field) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["design", *argv]) == 2
    assert field in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_stability_with_the_vehicle_and_conditions_checks_the_lagged_loop(tmp_path: Path,
                                                                         capsys) -> None:
    # robust (made for the paper vehicle) on the Hummingbird: the roll loop has next to no
    # phase margin once the motor lag and the delay are in it (its limit cycle), yaw diverges
    assert main(["stability", "--preset", "robust", "--vehicle", "hummingbird",
                 "--conditions", "realistic", "--json"]) == 1
    rows = json.loads(capsys.readouterr().out)
    by = {r["unit"]: r for r in rows}
    assert abs(by["phi"]["lagged"]["phase_margin_deg"]) < 5.0
    assert by["psi"]["lagged"]["closed_loop_radius"] > 1.0
    assert by["psi"]["stable"] is False
    # without --conditions the same preset passes the bare double-integrator check
    assert main(["stability", "--preset", "robust", "--vehicle", "hummingbird"]) == 0
    capsys.readouterr()
    out = tmp_path / "h.toml"
    assert main(["design", "--vehicle", "hummingbird", "--controller", "iadrc",
                 "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["stability", "--preset", str(out), "--vehicle", "hummingbird",
                 "--conditions", "realistic"]) == 0
    text = capsys.readouterr().out
    assert text.count("design rule 30 deg / 6 dB: met") == 4


@pytest.mark.parametrize(("argv", "field"), [(["--conditions", "realistic"], "--conditions"),
                                        (["--vehicle", "paper", "--plant", "p.toml"],
                                         "--plant")])
def test_stability_refuses_a_world_without_its_vehicle(argv, field, capsys) -> None:
    assert main(["stability", *argv]) == 2
    assert field in capsys.readouterr().err


@pytest.mark.parametrize("name", ["paper", "hummingbird", "crazyflie", "x500"])
def test_the_packaged_designed_preset_is_what_the_design_gives_today(name: str, designs) -> None:
    # presets/designed-V.toml were written by `iadrc design --vehicle V`: not edited by hand,
    # and still what the rules give (regenerate them when the rules change)
    def flat(d: dict, prefix: str = "") -> dict:
        out = {}
        for k, v in d.items():
            out |= flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v}
        return out

    shipped = flat(load_preset(f"designed-{name}").to_dict())
    fresh = flat(designs[name].preset.to_dict())
    assert shipped.keys() == fresh.keys()
    for key, v in fresh.items():
        if isinstance(v, float):
            assert shipped[key] == pytest.approx(v, rel=1e-9, abs=1e-12), key
        else:
            assert shipped[key] == v, key


def test_the_packaged_tuning_boxes_follow_the_vehicle() -> None:
    # b0 by the true gain, the PID gains by the inertia, the rest kept (by hand, Table A:
    # m 0.964, Ix 0.0075, b 2.98e-6 ... docs/readings.md; Hummingbird from HAND above)
    from iadrc.tune.space import default_bounds

    base = default_bounds()
    moved = base.for_vehicle(load_vehicle("hummingbird"))
    m, ix, iy, iz, b, d, l = HAND["hummingbird"]
    paper = load_vehicle("paper")
    def box(bounds, kind, name):
        return next((x.lower, x.upper) for x in bounds.params[kind] if x.name == name)
    f_phi = (b * l / ix) / (paper.b * paper.l / paper.Ix)
    assert box(moved, "iadrc", "phi.b0") == pytest.approx(
        tuple(v * f_phi for v in box(base, "iadrc", "phi.b0")), rel=1e-12)
    f_z = (1 / m) / (1 / paper.m)
    assert box(moved, "iadrc", "z.b0") == pytest.approx(
        tuple(v * f_z for v in box(base, "iadrc", "z.b0")), rel=1e-12)
    assert box(moved, "lpid", "psi.kp") == pytest.approx(
        tuple(v * iz / paper.Iz for v in box(base, "lpid", "psi.kp")), rel=1e-12)
    assert box(moved, "iadrc", "phi.omega_o") == box(base, "iadrc", "phi.omega_o")
    assert box(moved, "iadrc", "phi.k11") == box(base, "iadrc", "phi.k11")
    assert "scaled for hummingbird" in moved.source
    # the designed preset's b0 now lies inside its box (it did not, 15x, with the paper's)
    lo, hi = box(moved, "iadrc", "phi.b0")
    assert lo < load_preset("designed-hummingbird").iadrc.phi.b0 < hi
    lo, hi = box(base, "iadrc", "phi.b0")
    assert not lo < load_preset("designed-hummingbird").iadrc.phi.b0 < hi


def test_tuning_on_another_vehicle_searches_its_boxes_and_checks_its_loops(tmp_path) -> None:
    from iadrc.tune import TuneConfig, prepare

    scen = tmp_path / "short.toml"
    scen.write_text("""
name = "short"
description = "a roll step"
duration = 0.2
T = 0.01
h = 0.001
[initial]
z = 1.0
[reference]
z = 1.0
[[case]]
name = "phi"
reference = { phi = { type = "steps", initial = 0.0, steps = [[0.05, 5.0]] } }
""")
    cfg = dict(controller="iadrc", scenario=scen, units=("phi",), population=4, generations=1,
               seed=3, preset="designed-hummingbird")
    setup = prepare(TuneConfig(**cfg, conditions="realistic", vehicle="hummingbird"))
    m, ix, iy, iz, b, d, l = HAND["hummingbird"]
    # the per-candidate stability check uses the Hummingbird's true gain, not Table A's
    assert setup.objective._gain["phi"] == pytest.approx(b * l / ix, rel=1e-12)
    assert "scaled for hummingbird" in setup.bounds.source
    # the start (designed for it) is stable there and keeps its b0 inside the box
    ev = setup.objective.evaluate_rows(setup.objective.base_row[None, :])
    assert np.isfinite(ev.opi[0])
    # the ideal world flies the scenario's plant (Table A): its boxes and gains
    ideal = prepare(TuneConfig(**{**cfg, "preset": "robust"}))
    assert ideal.objective._gain["phi"] == pytest.approx(
        load_vehicle("paper").b * load_vehicle("paper").l / load_vehicle("paper").Ix, rel=1e-9)
    assert "scaled" not in ideal.bounds.source


def test_the_vehicles_control_period_is_the_commands_default(tmp_path, capsys) -> None:
    assert load_vehicle("crazyflie").period() == 0.002
    assert load_vehicle("paper").period() == 0.01
    assert load_vehicle("crazyflie").period(0.005) == 0.005
    out = tmp_path / "cf.toml"
    assert main(["design", "--vehicle", "crazyflie", "--controller", "iadrc,lpid,se3",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "T = 0.002 s" in out.read_text().splitlines()[1]
    # at 500 Hz the PIDs' altitude loop differences the noisy altitude over 2 ms: no
    # bandwidth meets the noise rule, so they are left out and named, the rest written
    assert "lpid: no design by the rules" in printed
    assert "sensor noise" in printed
    made = load_preset(out)
    assert made.lpid is None
    assert made.iadrc is not None
    assert made.se3 is not None


def test_design_what_can_be_leaves_out_only_what_fails() -> None:
    from iadrc.design import design_what_can_be

    cf, real = load_vehicle("crazyflie"), load_conditions("realistic")
    d, left_out = design_what_can_be(cf, real, 0.002, ("iadrc", "lpid"))
    assert set(left_out) == {"lpid"}
    assert {u.kind for u in d.units} == {"iadrc"}
    d, left_out = design_what_can_be(cf, real, 0.01, ("iadrc", "lpid"))
    assert left_out == {}
    assert {u.kind for u in d.units} == {"iadrc", "lpid"}
    with pytest.raises(ConfigError, match="lpid"):
        design_what_can_be(cf, real, 0.002, ("lpid",))      # nothing designable: its error


def test_a_task_retimed_to_the_firmware_rate_runs_its_controller_at_it() -> None:
    from iadrc.study.run import run_study
    from iadrc.study.tasks import retimed, task_scenario

    sc = task_scenario("steps")
    fast = retimed(sc, 0.002)
    assert (fast.T, fast.h, fast.duration) == (0.002, 0.001, sc.duration)
    assert retimed(sc, None) is sc
    assert retimed(sc, 0.004).h == pytest.approx(0.001)
    assert retimed(sc, 0.0025).h == pytest.approx(0.0025 / 3)   # the largest step <= 1 ms
    with pytest.raises(ConfigError, match="divides"):
        retimed(sc, 0.003)                                     # 8 s is not whole periods
    d = design(load_vehicle("crazyflie"), load_conditions("realistic"), T=0.002,
               kinds=("iadrc",))
    st = run_study([fast], [d.preset], ["iadrc"], conditions=["realistic"],
                   vehicle="crazyflie")
    res = st.result(next(iter(st.presets)), "steps", "iadrc")
    assert res.t[1] - res.t[0] == pytest.approx(0.002)
    assert res.status.tolist() == [0, 0]
