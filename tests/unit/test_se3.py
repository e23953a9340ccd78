"""The ``se3`` kind against RotorPy's ``SE3Control`` on the same states and references.

RotorPy (Folk, Paulos, Kumar 2023) implements Lee, Leok and McClamroch (2010)
in a z-up world with FLU body axes; :mod:`iadrc.interop.rotorpy`'s frame maps
carry a state and a reference there, and its wrench back. Independent
reference: RotorPy's own code, at random states, references and gains.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from iadrc.conditions import load_conditions, load_vehicle
from iadrc.control import build_controller, pack_params
from iadrc.control.se3 import se3_law
from iadrc.errors import ConfigError
from iadrc.presets import load_preset
from iadrc.presets.schema import Preset, SE3Gains

rp = pytest.importorskip("iadrc.interop.rotorpy")
SE3Control = pytest.importorskip("rotorpy.controllers.quadrotor_control").SE3Control

OFFSET = {"plus": 0.0, "x": math.pi / 4}


def _rotorpy(vehicle: str, x: np.ndarray, pd, vd, ad, yaw, yaw_dot, kp, kd, katt, kw):
    v = load_vehicle(vehicle)
    ctrl = SE3Control(rp.to_rotorpy_params(v))
    ctrl.kp_pos, ctrl.kd_pos = np.array(kp), np.array(kd)
    ctrl.kp_att, ctrl.kd_att = katt, kw
    W = rp.WORLD_MAP
    flat = {"x": W @ pd, "x_dot": W @ vd, "x_ddot": W @ ad, "x_dddot": np.zeros(3),
            "x_ddddot": np.zeros(3), "yaw": yaw, "yaw_dot": yaw_dot}
    out = ctrl.update(0.0, rp.state_to_rotorpy(x, v.frame), flat)
    B = rp.body_map(v.frame)
    return out["cmd_thrust"], B.T @ out["cmd_moment"]     # FLU moment -> FRD


@pytest.mark.parametrize("vehicle", ["paper", "hummingbird", "x500"])
def test_position_mode_is_rotorpys_se3control(vehicle: str) -> None:
    rng = np.random.default_rng(7)
    v = load_vehicle(vehicle)
    frame = v.frame
    for _ in range(25):
        x = np.concatenate([rng.normal(0, 2, 3), rng.normal(0, 1, 3),
                            rng.uniform(-0.6, 0.6, 2), rng.uniform(-3, 3, 1), rng.normal(0, 1, 3)])
        pd, vd, ad = rng.normal(0, 2, 3), rng.normal(0, 1, 3), rng.normal(0, 1, 3)
        yaw, yaw_dot = rng.uniform(-3, 3), rng.normal()
        kp, kd = rng.uniform(1, 20, 3), rng.uniform(1, 10, 3)
        katt, kw = rng.uniform(50, 600), rng.uniform(5, 60)
        f_rp, tau_rp = _rotorpy(vehicle, x, pd, vd, ad, yaw, yaw_dot, kp, kd, katt, kw)
        cmd = np.zeros(4)
        psi_d = float(rp.psi_from_yaw(yaw, frame))
        se3_law(x, True, *pd, *vd, *ad, psi_d, -yaw_dot, 0.0, 0.0, kp, kd,
                np.full(3, katt), np.full(3, kw), v.m, 9.81, v.Ix, v.Iy, v.Iz,
                OFFSET[frame], cmd)
        scale = max(1.0, abs(f_rp))
        assert cmd[0] == pytest.approx(f_rp, abs=1e-9 * scale)
        tscale = max(1e-3, float(np.max(np.abs(tau_rp))))
        np.testing.assert_allclose(cmd[1:], tau_rp, rtol=0, atol=1e-9 * tscale)


def test_attitude_mode_holds_altitude_and_turns_to_the_reference_angles() -> None:
    v = load_vehicle("paper")
    x = np.zeros(12)
    x[2] = -2.0                     # 2 m up, at the reference: thrust m g, no torque
    cmd = np.zeros(4)
    kp, kd, kr, kw = np.full(3, 4.0), np.full(3, 3.0), np.full(3, 100.0), np.full(3, 20.0)
    se3_law(x, False, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, kp, kd, kr, kw, v.m, v.g, v.Ix, v.Iy, v.Iz, 0.0, cmd)
    assert cmd == pytest.approx([v.m * v.g, 0.0, 0.0, 0.0], abs=1e-12)
    # a roll reference of 0.1 rad from level: e_R = -0.1 about x, so tau_x = Ix kr 0.1
    se3_law(x, False, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.1, 0.0, kp, kd, kr, kw, v.m, v.g, v.Ix, v.Iy, v.Iz, 0.0, cmd)
    assert cmd[1] == pytest.approx(v.Ix * 100.0 * math.sin(0.1), rel=1e-12)
    assert cmd[2:] == pytest.approx([0.0, 0.0], abs=1e-15)
    # tilted by 0.3 rad at the reference altitude: the thrust holds the weight's share
    x[6] = 0.3
    se3_law(x, False, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.3, 0.0, kp, kd, kr, kw, v.m, v.g, v.Ix, v.Iy, v.Iz, 0.0, cmd)
    assert cmd[0] == pytest.approx(v.m * v.g / math.cos(0.3), rel=1e-12)


SE3 = {"kp_pos": [6.5, 6.5, 15.0], "kd_pos": [4.0, 4.0, 9.0], "kp_att": [310.0] * 3,
       "kd_att": [57.0] * 3}


def _se3_preset(**kw) -> Preset:
    d = load_preset("paper").to_dict()
    d["se3"] = {**SE3, **kw}
    return Preset.from_dict(d, name="with-se3")


def test_the_se3_section_is_validated_and_round_trips() -> None:
    pr = _se3_preset()
    assert isinstance(pr.se3, SE3Gains)
    assert Preset.from_dict(pr.to_dict(), name="again").se3 == pr.se3
    with pytest.raises(ConfigError, match=r"se3\.kp_att"):
        _se3_preset(kp_att=[1.0, -2.0, 3.0])
    with pytest.raises(ConfigError, match=r"se3\.kd_pos"):
        _se3_preset(kd_pos=[1.0, 2.0])
    with pytest.raises(ConfigError, match=r"se3\.gain"):
        _se3_preset(gain=1.0)
    with pytest.raises(ConfigError, match="se3"):
        pack_params("se3", "paper")            # no [se3] section


def test_the_row_holds_the_gains_and_the_heading_offset() -> None:
    from iadrc.control.se3 import SE3_KP, SE3_KR, SE3_OFFSET

    row = pack_params("se3", _se3_preset(), vehicle="hummingbird")
    assert list(row[SE3_KP:SE3_KP + 3]) == SE3["kp_pos"]
    assert list(row[SE3_KR:SE3_KR + 3]) == SE3["kp_att"]
    assert row[SE3_OFFSET] == pytest.approx(math.pi / 4)
    assert pack_params("se3", _se3_preset(), vehicle="paper")[SE3_OFFSET] == 0.0


def test_se3_flies_a_position_step_in_the_simulator(tmp_path: Path) -> None:
    from iadrc.study.run import run_study

    (tmp_path / "s.toml").write_text("""
name = "pstep"
description = "1 m north and 1 m up"
duration = 6.0
T = 0.01
h = 0.001
position_loop = true
[initial]
z = 1.0
[reference]
x = { type = "steps", initial = 0.0, steps = [[1.0, 1.0]] }
y = 0.0
z = { type = "steps", initial = 1.0, steps = [[1.0, 1.0]] }
psi = 0.0
[[case]]
name = "step"
""")
    st = run_study([tmp_path / "s.toml"], [_se3_preset()], ["se3"], conditions=["ideal"])
    res = st.result(next(iter(st.presets)), "pstep", "se3")
    assert res.status[0] == 0
    late = res.t >= 4.0
    north, alt = res.states[0, late, 0], -res.states[0, late, 2]
    assert np.max(np.abs(north - 1.0)) < 0.05
    assert np.max(np.abs(alt - 2.0)) < 0.05
    # the mixer's limits reach se3 too: the realistic vehicle flies the same step
    st = run_study([tmp_path / "s.toml"], [_se3_preset()], ["se3"], conditions=["realistic"],
                   vehicle="paper")
    assert st.result(next(iter(st.presets)), "pstep", "se3").status[0] == 0


def test_build_controller_makes_an_se3_controller() -> None:
    ctrl = build_controller("se3", _se3_preset(), position_loop=True,
                            vehicle=load_vehicle("hummingbird"))
    assert ctrl.meta["controller_kind"] == "se3"
    assert load_conditions("realistic").sensors.delay == 1
