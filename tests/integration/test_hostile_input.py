"""Hostile input, table-driven: every command x every input file type, refused cleanly.

Each row is one command line, the files it needs (created in ``tmp_path``),
the exit code and the words stderr must contain (the field, the value, what is
allowed). Every row also checks that no traceback reaches stderr and that a
refused command wrote nothing (the files in the working folder are the ones the
row created). Rows run in process through :func:`iadrc.cli.main`; a few run the
installed console script in a subprocess. Every row is refused before any
simulation of consequence starts, so the whole table runs in seconds.

Tokens ``@NAME`` in a command line are the path ``tmp_path / NAME``; ``NAME``'s
first component is looked up in :data:`FILES` and created first.
"""

from __future__ import annotations

import copy
import json
import math
import os
import pickle
import subprocess
import sys
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import pymoo
import pytest
import tomli_w

import iadrc
from iadrc.cli import main
from iadrc.outdir import MANIFEST
from iadrc.tune.checkpoint import FORMAT

# ---------------------------------------------------------------------------
# input documents
# ---------------------------------------------------------------------------
PAPER: dict[str, Any] = tomllib.loads(
    resources.files("iadrc.presets").joinpath("paper.toml").read_text(encoding="utf-8"))

#: a valid scenario of one 1 s case (cheap to run)
SHORT: dict[str, Any] = {
    "name": "short", "description": "one case of 1 s", "duration": 1.0, "T": 0.01, "h": 0.001,
    "initial": {"z": 1.0}, "reference": {"z": 1.0},
    "case": [{"name": "a", "reference": {"theta": {"type": "steps", "steps": [[0.5, 5.0]]}}}],
}

#: a valid scenario whose x, y, z come from a [trajectory] (two waypoints)
SHORT_TRAJ: dict[str, Any] = {
    **SHORT, "reference": {}, "position_loop": True, "case": [{"name": "path"}],
    "trajectory": {"type": "waypoints", "points": [[0.0, 0.0, 1.0], [0.2, 0.0, 1.0]],
                   "max_speed": 2.0, "max_acceleration": 4.0},
}

#: the packaged weights (valid)
WEIGHTS: dict[str, Any] = {"opi": {u: {"weight": 0.25, "uabs": 0.2, "usqr": 0.2, "itae": 0.6}
                                   for u in ("z", "phi", "theta", "psi")}}

_DELETE = object()

#: the packaged paper vehicle (valid)
VEHICLE: dict[str, Any] = tomllib.loads(
    resources.files("iadrc.conditions.vehicles").joinpath("paper.toml").read_text(
        encoding="utf-8"))


def _edit(base: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A deep copy of ``base`` with ``value`` at the dotted ``path`` (``_DELETE`` removes)."""
    d = copy.deepcopy(base)
    node: Any = d
    parts = path.split(".")
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    if value is _DELETE:
        del node[parts[-1]]
    elif isinstance(node, list):
        node[int(parts[-1])] = value
    else:
        node[parts[-1]] = value
    return d


#: a valid campaign of 3 runs
CAMPAIGN: dict[str, Any] = {"name": "c", "scenarios": ["disturbance-roll-pitch"], "samples": 1,
                            "vary": {}}


def campaign(key: str, value: Any) -> str:
    return tomli_w.dumps({**CAMPAIGN, key: value})


def preset(path: str, value: Any) -> str:
    return tomli_w.dumps(_edit(PAPER, path, value))


def scenario(path: str, value: Any) -> str:
    return tomli_w.dumps(_edit(SHORT, path, value))


def weights(path: str, value: Any) -> str:
    return tomli_w.dumps(_edit(WEIGHTS, path, value))


def toml(doc: dict[str, Any]) -> str:
    return tomli_w.dumps(doc)


class Dir:
    """A folder in :data:`FILES` (with the files it holds)."""

    def __init__(self, **files: str | bytes) -> None:
        self.files = files


def _checkpoint(**entries: Any) -> bytes:
    payload = {"format": FORMAT, "iadrc": iadrc.__version__, "pymoo": pymoo.__version__,
               **entries}
    return pickle.dumps(payload)


BINARY = b"\xff\xfe\x00\x81garbage\xc3\x28 = 1\n"
MALFORMED = "[iadrc.z\nomega_o = = 300\n"
ONLY_LPID = toml({k: v for k, v in PAPER.items() if k not in ("iadrc", "nlpid")})
ONLY_IADRC = toml({k: v for k, v in PAPER.items() if k in ("meta", "options", "iadrc")})
R_HUGE = toml({**PAPER, "iadrc": {u: {**t, "R": 1e12} for u, t in PAPER["iadrc"].items()}})

#: every input file a row may name, by the first component of its ``@`` token
FILES: dict[str, str | bytes | Dir] = {
    # campaigns
    "camp_ok.toml": toml(CAMPAIGN),
    "camp_bad_dist.toml": campaign("vary", {"vehicle.m": {"dist": "gamma", "k": 2.0}}),
    "camp_low_high.toml": campaign("vary", {"vehicle.m": {"dist": "uniform", "low": 2.0,
                                                          "high": 1.0}}),
    "camp_unknown_param.toml": campaign("vary", {"vehicle.mass": 1.0}),
    "camp_sampler.toml": campaign("sampler", "halton"),
    "camp_step.toml": campaign("h", 0.003),
    "camp_key.toml": campaign("colour", "red"),
    "camp_grid3.toml": campaign("grid", {k: {"values": [1.0]} for k in
                                         ("vehicle.m", "vehicle.l", "vehicle.b")}),
    "camp_no_turbulence.toml": toml({**CAMPAIGN, "conditions": "ideal",
                                     "vary": {"wind.w20": 3.0}}),
    "camp_samples.toml": campaign("samples", 10**8),
    "camp_runs.toml": toml({**CAMPAIGN, "samples": 100000,
                            "grid": {"vehicle.tau": {"low": 0.01, "high": 0.03, "n": 200}}}),
    "camp_work.toml": campaign("samples", 100000),
    "camp_bad_draw.toml": campaign("vary", {"vehicle.m": {"dist": "normal", "mean": 1.0,
                                                          "std": 5.0, "relative": True}}),
    # any file type
    "binary.toml": BINARY,
    "malformed.toml": MALFORMED,
    "empty.toml": "",
    "folder.toml": Dir(),
    "deep.toml": "a = " + "[" * 5000 + "]" * 5000 + "\n",
    "afile": "a user's file\n",
    # presets
    "paper_ok.toml": toml(PAPER),
    "p_unknown_table.toml": toml({**PAPER, "gains": {"k": 1.0}}),
    "p_omega_str.toml": preset("iadrc.z.omega_o", "fast"),
    "p_omega_nan.toml": preset("iadrc.z.omega_o", math.nan),
    "p_omega_inf.toml": preset("iadrc.phi.omega_o", math.inf),
    "p_omega_neg.toml": preset("iadrc.theta.omega_o", -300.0),
    "p_b0_zero.toml": preset("iadrc.psi.b0", 0.0),
    "p_kp_neg.toml": preset("lpid.phi.kp", -1.0),
    "p_law.toml": preset("options.law", "weird"),
    "p_ff_type.toml": preset("options.hover_feedforward", "yes"),
    "p_name_int.toml": preset("meta.name", 5),
    "p_no_k11.toml": preset("iadrc.z.k11", _DELETE),
    "p_unknown_key.toml": preset("iadrc.z.gain", 1.0),
    "p_tilt95.toml": preset("position.tilt_max_deg", 95.0),
    "p_xy_pid.toml": preset("position.controller", "pid"),
    "p_xy_adrc_nlpid_keys.toml": preset("position.controller", "adrc"),
    "p_unit_number.toml": preset("iadrc.z", 3.0),
    "p_no_psi.toml": preset("iadrc.psi", _DELETE),
    "p_intlim_zero.toml": preset("lpid.z.int_limit", 0.0),
    "p_umin_umax.toml": toml(_edit(_edit(PAPER, "lpid.z.u_min", 5.0), "lpid.z.u_max", 1.0)),
    "p_bool_gain.toml": preset("nlpid.z.k11", True),
    "only_lpid.toml": ONLY_LPID,
    "only_iadrc.toml": ONLY_IADRC,
    "r_huge.toml": R_HUGE,
    # scenarios
    "short.toml": toml(SHORT),
    "s_unknown.toml": scenario("durration", 5.0),
    "s_dur_str.toml": scenario("duration", "long"),
    "s_dur_nan.toml": scenario("duration", math.nan),
    "s_dur_neg.toml": scenario("duration", -1.0),
    "s_T_zero.toml": scenario("T", 0.0),
    "s_dur_multiple.toml": scenario("duration", 1.005),
    "s_step_late.toml": scenario("case.0.reference.theta.steps", [[5.0, 1.0]]),
    "s_step_neg.toml": scenario("case.0.reference.theta.steps", [[-0.5, 1.0]]),
    "s_dist_late.toml": scenario("schedule", {"disturbance": [
        {"channel": "tau_wx", "start": 2.0, "value": 0.5}]}),
    "s_dist_channel.toml": scenario("schedule", {"disturbance": [
        {"channel": "tau_foo", "start": 0.5, "value": 0.5}]}),
    "s_param_neg_time.toml": scenario("schedule", {"param_change": [
        {"time": -1.0, "param": "m", "value": 2.0}]}),
    "s_param_value_neg.toml": scenario("schedule", {"param_change": [
        {"time": 0.5, "param": "m", "value": -2.0}]}),
    "s_dup_case.toml": scenario("case", [{"name": "a"}, {"name": "a"}]),
    "s_no_cases.toml": scenario("case", []),
    "s_case_no_name.toml": scenario("case", [{"description": "x"}]),
    "s_ref_channel.toml": scenario("reference", {"zz": 1.0}),
    "s_ref_str.toml": scenario("reference", {"z": "high"}),
    "s_ref_inf.toml": scenario("reference", {"z": math.inf}),
    "s_signal_type.toml": scenario("reference", {"z": {"type": "square"}}),
    "s_signal_type_list.toml": scenario("reference", {"z": {"type": [], "value": 1.0}}),
    "s_sine_period.toml": scenario("reference", {"z": {"type": "sine", "amplitude": 1.0,
                                                       "period": 0.0}}),
    "s_channels.toml": scenario("channels", ["z", "yaw"]),
    "s_plant_mass.toml": scenario("plant", {"m": -1.0}),
    "s_bounds_tilt.toml": scenario("bounds", {"tilt_max_deg": 120.0}),
    "s_pos_loop_str.toml": scenario("position_loop", "yes"),
    "s_initial_nan.toml": scenario("initial", {"z": math.nan}),
    "s_huge.toml": scenario("duration", 1e9),
    "s_long_tiny_h.toml": toml({**SHORT, "duration": 50.0, "h": 1e-9,
                                "case": [{"name": "a"}]}),
    # scenarios with a [trajectory]
    "s_traj_type.toml": scenario("trajectory", {"type": "spiral"}),
    "s_traj_speed_neg.toml": toml(_edit(SHORT_TRAJ, "trajectory.max_speed", -1.0)),
    "s_traj_one_point.toml": toml(_edit(SHORT_TRAJ, "trajectory.points", [[0.0, 0.0, 1.0]])),
    "s_traj_and_ref.toml": toml({**SHORT_TRAJ, "reference": {"x": 1.0}}),
    "s_traj_csv_missing.toml": toml(_edit(SHORT_TRAJ, "trajectory",
                                          {"type": "csv", "file": "nope.csv"})),
    "s_traj_csv_nan.toml": toml(_edit(SHORT_TRAJ, "trajectory",
                                      {"type": "csv", "file": "traj_nan.csv"})),
    "traj_nan.csv": "t,x,y,z\n0,0,0,1\n1,nan,0,1\n",
    # plant
    "plant_unknown.toml": toml({"plant": {"mass": 1.0}}),
    "plant_m_neg.toml": toml({"plant": {"m": -1.0}}),
    "plant_m_str.toml": toml({"plant": {"m": "heavy"}}),
    "plant_m_nan.toml": toml({"plant": {"m": math.nan}}),
    "plant_Ix_inf.toml": toml({"plant": {"Ix": math.inf}}),
    "plant_table_number.toml": toml({"plant": 3.0}),
    # weights
    "w_unknown.toml": weights("opi.z.effort", 0.1),
    "w_neg.toml": weights("opi.phi.weight", -0.25),
    "w_nan.toml": weights("opi.theta.itae", math.nan),
    "w_str.toml": weights("opi.psi.weight", "big"),
    "w_unit.toml": toml({"opi": {"roll": {"weight": 1.0}}}),
    # bounds
    "b_inverted.toml": toml({"iadrc": {"theta": {"b0": [0.01, 0.001, "log"]}}}),
    "b_nan.toml": toml({"iadrc": {"theta": {"k11": [math.nan, 10.0]}}}),
    "b_kind.toml": toml({"adrc": {"theta": {"k11": [0.1, 10.0]}}}),
    "b_scale.toml": toml({"iadrc": {"theta": {"k11": [0.1, 10.0, "exp"]}}}),
    "b_limits.toml": toml({"limits": {"tilt": 10.0}}),
    # checkpoints (pickles of the tuner's checkpoint layout)
    "ck_garbage.ckpt": BINARY,
    "ck_empty.ckpt": b"",
    "ck_list.ckpt": pickle.dumps([1, 2, 3]),
    "ck_no_algorithm.ckpt": _checkpoint(fingerprint={}, generation=1, history=[],
                                        penalties=[], n_eval=6),
    "ck_bad_generation.ckpt": _checkpoint(algorithm=object(), fingerprint={},
                                          generation="one", history=[], penalties=[],
                                          n_eval=6),
    "ck_old_version.ckpt": pickle.dumps({"format": FORMAT, "iadrc": "0.0.1",
                                         "pymoo": pymoo.__version__}),
    "ck_folder.ckpt": Dir(),
    # output folders
    "foreign": Dir(**{"thesis.tex": "my own work\n"}),
    "bad_manifest": Dir(**{MANIFEST: "{not json", "result.csv": "x\n"}),
    "list_manifest": Dir(**{MANIFEST: "[1, 2]", "result.csv": "x\n"}),
    "csv_is_dir": Dir(**{MANIFEST: '{"files": ["result.csv"]}', "result.csv/keep": "x\n"}),
    "mat_is_dir": Dir(**{MANIFEST: '{"files": ["result.mat"]}', "result.mat/keep": "x\n"}),
    "report_is_dir": Dir(**{MANIFEST: '{"files": []}', "report.html/keep": "x\n"}),
    "json_is_dir.json": Dir(),
    # ---- issue 25: vehicle, conditions and trajectory files -----------------------------
    "v_iz_above_ix_iy.toml": toml(_edit(VEHICLE, "body.Iz", 0.02)),
    "c_fault_late.toml": toml({"name": "late", "description": "a fault after the end",
                               "actuators": {"model": "limited"},
                               "fault": [{"kind": "loss_of_effectiveness", "rotor": 1,
                                          "time": 5.0, "remaining": 0.5}]}),
    "c_gust_late.toml": toml({"name": "late-gust", "description": "a gust after the end",
                              "wind": {"gust": [{"start": 50.0, "length": 1.0,
                                                 "amplitude": [1.0, 0.0, 0.0]}]}}),
    "c_delay_1000.toml": toml({"name": "slow", "description": "1000 periods of delay",
                               "sensors": {"delay": 1000}}),
    "camp_fault_late.toml": toml({**CAMPAIGN, "conditions": "realistic", "samples": 8,
                                  "vary": {"fault.time": {"dist": "uniform", "low": 10.0,
                                                          "high": 90.0}}}),
    "s_traj_csv_bom.toml": toml(_edit(SHORT_TRAJ, "trajectory",
                                      {"type": "csv", "file": "traj_bom.csv"})),
    "traj_bom.csv": b"\xef\xbb\xbft,x,y,z\r\n0,0,0,1\r\n1,nan,0,1\r\n",
    "s_traj_csv_long.toml": toml(_edit(SHORT_TRAJ, "trajectory",
                                       {"type": "csv", "file": "traj_long.csv"})),
    "traj_long.csv": "t,x,y,z\n" + "".join(f"{i / 10:g},0,0,1\n" for i in range(11)),
    "s_traj_csv_far.toml": toml(_edit(SHORT_TRAJ, "trajectory",
                                      {"type": "csv", "file": "traj_far.csv"})),
    "traj_far.csv": "t,x,y,z\n0,0,0,1\n1,1e300,0,1\n",
    "s_traj_csv_binary.toml": toml(_edit(SHORT_TRAJ, "trajectory",
                                         {"type": "csv", "file": "traj_binary.csv"})),
    "traj_binary.csv": b"t,x,y,z\n0,0,0,1\n1,\xff\xfe,0,1\n",
    "s_traj_csv_long_line.toml": toml(_edit(SHORT_TRAJ, "trajectory",
                                            {"type": "csv", "file": "traj_long_line.csv"})),
    "traj_long_line.csv": "t,x,y,z\n0,0,0,1\n1," + "0" * 100_000 + ",0,1\n",
    "s_traj_circle_far.toml": toml(_edit(SHORT_TRAJ, "trajectory", {
        "type": "circle", "radius": 1.0, "height": 1.0, "period": 10.0, "centre": [1e300, 0.0]})),
    "s_traj_helix_out.toml": toml(_edit(SHORT_TRAJ, "trajectory", {
        "type": "helix", "radius": 1.0, "height": 1.0, "period": 10.0, "climb_rate": 2e4})),
}


def _create(root: Path, name: str) -> None:
    spec = FILES[name]
    path = root / name
    if path.exists():
        return
    if isinstance(spec, Dir):
        path.mkdir(parents=True)
        for rel, content in spec.files.items():
            f = path / rel
            f.parent.mkdir(parents=True, exist_ok=True)
            f.write_bytes(content if isinstance(content, bytes) else content.encode())
    else:
        path.write_bytes(spec if isinstance(spec, bytes) else spec.encode())


def _argv(root: Path, argv: tuple[str, ...], extra: tuple[str, ...]) -> list[str]:
    out = []
    for a in argv:
        if a.startswith("@"):
            name = a[1:]
            first = name.split("/", 1)[0]
            if first in FILES:
                _create(root, first)
            out.append(str(root / name))
        else:
            out.append(a)
    for name in extra:
        _create(root, name)
    return out


# ---------------------------------------------------------------------------
# the table
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Row:
    id: str
    argv: tuple[str, ...]
    words: tuple[str, ...]
    code: int = 2
    kind: str = "-"             # the input file type the row attacks
    extra: tuple[str, ...] = ()  # FILES to create beyond the @ tokens
    subprocess: bool = False
    marks: tuple[Any, ...] = field(default=())


def R(id: str, argv: str | list[str], *words: str, kind: str = "-", code: int = 2,
      extra: tuple[str, ...] = (), sub: bool = False, xfail: str | None = None) -> Row:
    args = tuple(argv.split()) if isinstance(argv, str) else tuple(argv)
    marks = (pytest.mark.xfail(strict=True, reason=xfail),) if xfail else ()
    return Row(id, args, words, code, kind, extra, sub, marks)


SIM = "simulate @short.toml --out @out"
TUNE = ("tune --controller iadrc --scenario @short.toml --units theta --population 6 "
        "--generations 2 --quiet")
TUNE_OUT = TUNE + " --out @t.toml"

ROWS: list[Row] = [
    # ---- presets: the preset file type -------------------------------------------------
    R("presets-binary", "presets @binary.toml", "preset", "binary.toml", "UTF-8", kind="preset"),
    R("presets-malformed", "presets @malformed.toml", "preset", "malformed.toml",
      "valid TOML", kind="preset"),
    R("presets-nested-5000-deep", "presets @deep.toml", "preset", "deep.toml",
      "nested at most 64 levels deep", kind="preset"),
    R("presets-empty", "presets @empty.toml", "preset", "at least one controller section",
      kind="preset"),
    R("presets-folder", "presets @folder.toml", "preset = ", "folder.toml",
      "an existing preset file", kind="preset"),
    R("presets-unknown-name", "presets nosuch", "preset = 'nosuch'", "packaged preset",
      kind="preset"),
    R("presets-missing-file", "presets @missing.toml", "missing.toml", "an existing preset file",
      kind="preset"),
    R("presets-unknown-table", "presets @p_unknown_table.toml", "gains", "top-level table",
      kind="preset"),
    R("presets-wrong-type", "presets @p_omega_str.toml", "iadrc.z.omega_o = 'fast'",
      "positive", kind="preset"),
    R("presets-nan", "presets @p_omega_nan.toml", "iadrc.z.omega_o = nan", "positive finite",
      kind="preset"),
    R("presets-inf", "presets @p_omega_inf.toml", "iadrc.phi.omega_o = inf", "finite",
      kind="preset"),
    R("presets-negative", "presets @p_omega_neg.toml", "iadrc.theta.omega_o = -300",
      "positive", kind="preset"),
    R("presets-zero-b0", "presets @p_b0_zero.toml", "iadrc.psi.b0 = 0", "positive",
      kind="preset"),
    R("presets-negative-gain", "presets @p_kp_neg.toml", "lpid.phi.kp = -1", ">= 0",
      kind="preset"),
    R("presets-bad-option", "presets @p_law.toml", "options.law = 'weird'", "one of",
      kind="preset"),
    R("presets-option-type", "presets @p_ff_type.toml", "options.hover_feedforward = 'yes'",
      "true or false", kind="preset"),
    R("presets-name-type", "presets @p_name_int.toml", "meta.name = 5", "string",
      kind="preset"),
    R("presets-missing-key", "presets @p_no_k11.toml", "iadrc.z.k11", "missing",
      kind="preset"),
    R("presets-unknown-key", "presets @p_unknown_key.toml", "iadrc.z.gain", "a key among",
      kind="preset"),
    R("presets-tilt-95", "presets @p_tilt95.toml", "position.tilt_max_deg = 95", "(0, 90)",
      kind="preset"),
    R("presets-xy-controller-unknown", "presets @p_xy_pid.toml", "position.controller = 'pid'",
      "['nlpid', 'adrc']", kind="preset"),
    R("presets-xy-adrc-with-nlpid-keys", "presets @p_xy_adrc_nlpid_keys.toml",
      "position.x.k11", "a key among ['omega_o', 'b0', 'kp', 'kd', 'u_min', 'u_max']",
      kind="preset"),
    R("tune-units-xy-without-position-loop", TUNE.replace("--units theta", "--units x,y"),
      "units = 'x,y'", "position_loop = true"),
    R("presets-unit-not-table", "presets @p_unit_number.toml", "iadrc.z = 3.0", "table",
      kind="preset"),
    R("presets-missing-unit", "presets @p_no_psi.toml", "iadrc.psi", kind="preset"),
    R("presets-int-limit-zero", "presets @p_intlim_zero.toml", "lpid.z.int_limit = 0",
      "positive", kind="preset"),
    R("presets-umin-above-umax", "presets @p_umin_umax.toml", "lpid.z.u_max = 1", "u_min",
      kind="preset"),
    R("presets-bool-gain", "presets @p_bool_gain.toml", "nlpid.z.k11 = True", kind="preset"),
    R("presets-binary-subprocess", "presets @binary.toml", "preset", "UTF-8", kind="preset",
      sub=True),
    # ---- scenarios: the scenario file type ---------------------------------------------
    R("scenarios-binary", "scenarios @binary.toml", "scenario", "binary.toml", "UTF-8",
      kind="scenario"),
    R("scenarios-malformed", "scenarios @malformed.toml", "scenario", "valid TOML",
      kind="scenario"),
    R("scenarios-empty", "scenarios @empty.toml", "empty.toml", "description",
      "a required key", kind="scenario"),
    R("scenarios-folder", "scenarios @folder.toml", "scenario = ", "folder.toml",
      "an existing scenario file", kind="scenario"),
    R("scenarios-unknown-name", "scenarios nosuch", "scenario = 'nosuch'",
      "packaged scenario", kind="scenario"),
    R("scenarios-unknown-key", "scenarios @s_unknown.toml", "durration = 5.0", "a key among",
      kind="scenario"),
    R("scenarios-wrong-type", "scenarios @s_dur_str.toml", "duration = 'long'", "positive",
      kind="scenario"),
    R("scenarios-nan", "scenarios @s_dur_nan.toml", "duration = nan", "positive",
      kind="scenario"),
    R("scenarios-negative", "scenarios @s_dur_neg.toml", "duration = -1.0", "positive",
      kind="scenario"),
    R("scenarios-T-zero", "scenarios @s_T_zero.toml", "T = 0.0", "positive", kind="scenario"),
    R("scenarios-not-multiple", "scenarios @s_dur_multiple.toml", "duration = 1.005",
      "integer multiple of T", kind="scenario"),
    R("scenarios-step-after-run", "scenarios @s_step_late.toml",
      "case[0].reference.theta.steps[0] = 5.0", "[0, 1] s", kind="scenario"),
    R("scenarios-step-before-run", "scenarios @s_step_neg.toml",
      "case[0].reference.theta.steps[0] = -0.5", "[0, 1] s", kind="scenario"),
    R("scenarios-disturbance-after-run", "scenarios @s_dist_late.toml",
      "schedule.disturbance[0].start = 2.0", "the run", kind="scenario"),
    R("scenarios-disturbance-channel", "scenarios @s_dist_channel.toml",
      "schedule.disturbance[0].channel = 'tau_foo'", "tau_wx", kind="scenario"),
    R("scenarios-param-before-run", "scenarios @s_param_neg_time.toml",
      "schedule.param_change[0].time = -1.0", "the run", kind="scenario"),
    R("scenarios-param-negative", "scenarios @s_param_value_neg.toml",
      "schedule.param_change[0].value = -2.0", "positive", kind="scenario"),
    R("scenarios-duplicate-case", "scenarios @s_dup_case.toml", "case[1].name = 'a'",
      "not used by another case", kind="scenario"),
    R("scenarios-no-cases", "scenarios @s_no_cases.toml", "case = []", "non-empty",
      kind="scenario"),
    R("scenarios-case-without-name", "scenarios @s_case_no_name.toml", "case[0].name",
      "required", kind="scenario"),
    R("scenarios-unknown-channel", "scenarios @s_ref_channel.toml", "reference.zz = 1.0",
      "a channel among", kind="scenario"),
    R("scenarios-reference-type", "scenarios @s_ref_str.toml", "reference.z = 'high'",
      "a number", kind="scenario"),
    R("scenarios-reference-inf", "scenarios @s_ref_inf.toml", "reference.z = inf",
      "a number", kind="scenario"),
    R("scenarios-signal-type", "scenarios @s_signal_type.toml", "reference.z.type = 'square'",
      "a signal type among", kind="scenario"),
    R("scenarios-signal-type-list", "scenarios @s_signal_type_list.toml",
      "reference.z.type = []", "a signal type among", kind="scenario"),
    R("scenarios-sine-period", "scenarios @s_sine_period.toml", "reference.z.period = 0.0",
      "positive", kind="scenario"),
    R("scenarios-scored-channel", "scenarios @s_channels.toml", "channels[1] = 'yaw'",
      "a channel among", kind="scenario"),
    R("scenarios-plant", "scenarios @s_plant_mass.toml", "plant.m", "-1.0", kind="scenario"),
    R("scenarios-bounds", "scenarios @s_bounds_tilt.toml", "bounds.tilt_max_deg = 120.0",
      "(0, 90]", kind="scenario"),
    R("scenarios-bool-type", "scenarios @s_pos_loop_str.toml", "position_loop = 'yes'",
      "true or false", kind="scenario"),
    R("scenarios-initial-nan", "scenarios @s_initial_nan.toml", "initial.z = nan",
      kind="scenario"),
    R("scenarios-huge-duration", "scenarios @s_huge.toml", "time grid of scenario 'short'",
      "1e+09 s", "GiB", "--max-memory", kind="scenario"),
    R("scenarios-memory-limit", "scenarios @short.toml --max-memory 1e-9", "time grid",
      "above the limit of 1e-09 GiB", kind="scenario"),
    R("scenarios-malformed-subprocess", "scenarios @malformed.toml", "valid TOML",
      kind="scenario", sub=True),
    R("scenarios-trajectory-type", "scenarios @s_traj_type.toml", "trajectory.type = 'spiral'",
      "a trajectory type among", kind="scenario"),
    R("scenarios-trajectory-negative-speed", "scenarios @s_traj_speed_neg.toml",
      "trajectory.max_speed = -1.0", "positive", kind="scenario"),
    R("scenarios-trajectory-one-waypoint", "scenarios @s_traj_one_point.toml",
      "trajectory.points = [[0.0, 0.0, 1.0]]", "at least 2 waypoints", kind="scenario"),
    R("scenarios-trajectory-and-reference", "scenarios @s_traj_and_ref.toml",
      "reference.x = 1.0", "left out: the trajectory (trajectory) defines x, y, z",
      kind="scenario"),
    R("scenarios-trajectory-csv-missing", "scenarios @s_traj_csv_missing.toml",
      "trajectory.file = 'nope.csv'", "an existing CSV file", kind="scenario"),
    R("simulate-trajectory-csv-nan", "simulate @s_traj_csv_nan.toml --out @out",
      "s_traj_csv_nan.toml: trajectory.file: traj_nan.csv: row 3, column x = 'nan'",
      "a finite number", kind="scenario", extra=("traj_nan.csv",)),
    # ---- simulate ----------------------------------------------------------------------
    R("simulate-binary-scenario", "simulate @binary.toml --out @out", "scenario", "UTF-8",
      kind="scenario"),
    R("simulate-folder-scenario", "simulate @folder.toml --out @out", "scenario = ",
      "an existing scenario file",
      kind="scenario"),
    R("simulate-binary-preset", SIM + " --preset @binary.toml", "preset", "UTF-8",
      kind="preset"),
    R("simulate-empty-preset", SIM + " --preset @empty.toml", "preset",
      "at least one controller section", kind="preset"),
    R("simulate-preset-without-kind", SIM + " --controller lpid --preset @only_iadrc.toml",
      "lpid", "[lpid] section", kind="preset"),
    R("simulate-itd-R-1e12", SIM + " --preset @r_huge.toml", "integration sub-steps",
      "ITD R", "--max-substeps", kind="preset"),
    R("simulate-scenario-h-1e-9", "simulate @s_long_tiny_h.toml --out @out",
      "integration sub-steps", "--max-substeps", kind="scenario"),
    R("simulate-scenario-huge-duration", "simulate @s_huge.toml --out @out", "GiB",
      "--max-memory", kind="scenario"),
    R("simulate-scenario-nan-initial", "simulate @s_initial_nan.toml --out @out",
      "initial.z = nan", kind="scenario"),
    R("simulate-demo-h-1e-9", "simulate hover --duration 50 --h 1e-9 --out @out",
      "5e+10 integration sub-steps", "--max-substeps"),
    R("simulate-demo-duration-1e9", "simulate hover --duration 1e9 --out @out",
      "integration sub-steps", "--max-substeps"),
    R("simulate-demo-memory", "simulate open-loop --duration 1e6 --max-substeps inf --out @out",
      "GiB", "--max-memory", "--record-every"),
    R("simulate-demo-nan", "simulate hover --duration nan --out @out", "duration = nan",
      "positive finite"),
    R("simulate-demo-inf", "simulate hover --duration inf --out @out", "duration = inf",
      "positive finite"),
    R("simulate-demo-negative", "simulate hover --duration -1 --out @out", "duration = -1",
      "positive"),
    R("simulate-demo-T-not-multiple", "simulate hover --T 0.0015 --duration 1.5 --out @out",
      "T = 0.0015", "integer multiple of h"),
    R("simulate-demo-h-zero", "simulate hover --h 0 --out @out", "h = 0", "positive"),
    R("simulate-record-every-zero", "simulate hover --record-every 0 --out @out",
      "record_every = 0", "an integer >= 1"),
    R("simulate-max-substeps-zero", "simulate hover --max-substeps 0 --out @out",
      "--max-substeps", "not a positive number"),
    R("simulate-max-memory-text", "simulate hover --max-memory lots --out @out",
      "--max-memory", "not a number"),
    R("simulate-bad-controller", "simulate hover --controller pid --out @out", "--controller",
      "invalid choice"),
    R("simulate-demo-option-for-scenario", SIM + " --T 0.02", "--T = 0.02", "left out"),
    R("simulate-out-empty", ["simulate", "hover", "--out", ""], "--out = ''", "not empty"),
    R("simulate-out-is-file", "simulate hover --out @afile", "--out", "afile",
      "an existing file"),
    R("simulate-out-under-file", "simulate hover --out @afile/sub", "--out", "afile/sub",
      "is a file"),
    R("simulate-out-foreign-folder", "simulate hover --out @foreign", "--out", "foreign",
      MANIFEST),
    R("simulate-out-unreadable-manifest", "simulate hover --out @bad_manifest", "--out",
      "bad_manifest", f"a readable {MANIFEST}"),
    R("simulate-out-list-manifest", "simulate hover --out @list_manifest", "--out",
      "list_manifest", MANIFEST),
    R("simulate-output-name-is-folder", "simulate hover --duration 0.1 --out @csv_is_dir",
      "--out", "result.csv", "folder"),
    R("simulate-out-is-file-subprocess", "simulate hover --out @afile", "--out",
      "an existing file", sub=True),
    R("simulate-format", "simulate hover --format xls --out @out", "--format",
      "invalid choice", "'csv', 'mat'"),
    R("simulate-mat-out-foreign-folder", "simulate hover --format mat --out @foreign", "--out",
      "foreign", MANIFEST),
    R("simulate-mat-name-is-folder", "simulate hover --format mat --duration 0.1 "
      "--out @mat_is_dir", "--out", "result.mat", "folder"),
    R("simulate-refused-after-holding-a-new-folder", "simulate hover --duration 1e9 "
      "--out @out/a/b", "integration sub-steps", "--max-substeps"),
    # ---- stability: period, plant file, preset ------------------------------------------
    R("stability-T-1e-12", "stability --T 1e-12", "T = 1e-12", "not meaningful"),
    R("stability-T-nan", "stability --T nan", "T = nan", "a positive sampling period"),
    R("stability-T-negative", "stability --T -0.01", "T = -0.01", "a positive sampling period"),
    R("stability-T-zero", "stability --T 0", "T = 0.0", "a positive sampling period"),
    R("stability-T-inf", "stability --T inf", "T = inf", "a positive sampling period"),
    R("stability-T-text", "stability --T fast", "--T", "invalid float value"),
    R("stability-plant-binary", "stability --plant @binary.toml", "plant", "UTF-8",
      kind="plant"),
    R("stability-plant-malformed", "stability --plant @malformed.toml", "plant",
      "valid TOML", kind="plant"),
    R("stability-plant-folder", "stability --plant @folder.toml", "plant = ",
      "(this is a folder)",
      kind="plant"),
    R("stability-plant-missing", "stability --plant @missing.toml", "plant", "missing.toml",
      "an existing plant TOML file", kind="plant"),
    R("stability-plant-unknown-key", "stability --plant @plant_unknown.toml",
      "plant.mass = 1.0", "a key among", kind="plant"),
    R("stability-plant-negative", "stability --plant @plant_m_neg.toml", "plant.m", "-1.0",
      kind="plant"),
    R("stability-plant-wrong-type", "stability --plant @plant_m_str.toml", "plant.m",
      "'heavy'", kind="plant"),
    R("stability-plant-nan", "stability --plant @plant_m_nan.toml", "plant.m", "nan",
      kind="plant"),
    R("stability-plant-inf", "stability --plant @plant_Ix_inf.toml", "plant.Ix", "inf",
      kind="plant"),
    R("stability-plant-not-table", "stability --plant @plant_table_number.toml", "plant",
      "3.0", "a table of plant parameters", kind="plant"),
    R("stability-preset-binary", "stability --preset @binary.toml", "preset", "UTF-8",
      kind="preset"),
    R("stability-preset-without-iadrc", "stability --preset @only_lpid.toml", "iadrc",
      "[iadrc] section", kind="preset"),
    R("stability-preset-unknown", "stability --preset nosuch", "preset = 'nosuch'",
      kind="preset"),
    R("stability-T-1e-12-subprocess", "stability --T 1e-12", "T = 1e-12", "not meaningful",
      sub=True),
    # ---- tune: weights, bounds, checkpoint, scenario, preset, outputs -------------------
    R("tune-campaign-with-scenario", "tune --controller lpid --campaign @camp_ok.toml "
      "--scenario tracking --out @t.toml", "--scenario", "unset with --campaign"),
    R("tune-campaign-with-conditions", "tune --controller lpid --campaign @camp_ok.toml "
      "--conditions ideal --vehicle crazyflie --out @t.toml", "--vehicle", "crazyflie",
      "unset with --campaign"),
    R("tune-campaign-alpha-1", "tune --controller lpid --campaign @camp_ok.toml --risk cvar "
      "--alpha 1 --out @t.toml", "alpha", "strictly between 0 and 1"),
    R("tune-risk-without-campaign", TUNE_OUT + " --risk worst", "--risk", "worst",
      "unless --campaign"),
    R("tune-alpha-without-cvar", "tune --controller lpid --campaign @camp_ok.toml --alpha 0.5 "
      "--out @t.toml", "--alpha", "0.5", "only with --risk cvar"),
    R("tune-campaign-risk", "tune --controller lpid --campaign @camp_ok.toml --risk var "
      "--out @t.toml", "invalid choice"),
    R("tune-campaign-pareto", "tune --controller lpid --campaign @camp_ok.toml --pareto "
      "--out @t.toml", "pareto", "weighted-sum GA"),
    R("tune-campaign-bad-spec", "tune --controller lpid --campaign @camp_bad_dist.toml "
      "--out @t.toml", "vary.vehicle.m.dist", "gamma", kind="campaign"),
    R("tune-campaign-unknown", "tune --controller lpid --campaign nosuch --out @t.toml",
      "campaign", "nosuch"),
    R("tune-population-100000", TUNE_OUT.replace("--population 6", "--population 100000"),
      "population of 100000", "GiB", "--population", "--max-memory"),
    R("tune-population-1", TUNE_OUT.replace("--population 6", "--population 1"),
      "population = 1", "an integer in [4, 100000]"),
    R("tune-population-text", TUNE_OUT.replace("--population 6", "--population many"),
      "--population", "invalid int value"),
    R("tune-generations-0", TUNE_OUT.replace("--generations 2", "--generations 0"),
      "generations = 0", "an integer >= 1"),
    R("tune-generations-1e9", TUNE_OUT.replace("--generations 2", "--generations 1000000000"),
      "integration sub-steps", "--max-substeps"),
    R("tune-seed-negative", TUNE_OUT + " --seed -1", "seed = -1", "an integer in"),
    R("tune-units", TUNE_OUT.replace("--units theta", "--units yaw"), "units = 'yaw'",
      "units among"),
    R("tune-normalise", TUNE_OUT + " --normalise adrc", "normalise = 'adrc'", "KIND[:PRESET]"),
    R("tune-scenario-binary", TUNE_OUT.replace("@short.toml", "@binary.toml"), "scenario",
      "UTF-8", kind="scenario"),
    R("tune-scenario-step-late", TUNE_OUT.replace("@short.toml", "@s_step_late.toml"),
      "steps[0] = 5.0", "[0, 1] s", kind="scenario"),
    R("tune-preset-malformed", TUNE_OUT + " --preset @malformed.toml", "preset", "valid TOML",
      kind="preset"),
    R("tune-preset-itd-R-1e12", TUNE_OUT + " --preset @r_huge.toml", "integration sub-steps",
      "--max-substeps", kind="preset"),
    R("tune-weights-binary", TUNE_OUT + " --weights @binary.toml", "weights", "UTF-8",
      kind="weights"),
    R("tune-weights-malformed", TUNE_OUT + " --weights @malformed.toml", "weights",
      "valid TOML", kind="weights"),
    R("tune-weights-empty", TUNE_OUT + " --weights @empty.toml", "opi = {}",
      "a table per unit", kind="weights"),
    R("tune-weights-folder", TUNE_OUT + " --weights @folder.toml", "weights = ",
      "folder.toml", "an existing TOML file",
      kind="weights"),
    R("tune-weights-missing", TUNE_OUT + " --weights @missing.toml", "weights", "missing.toml",
      kind="weights"),
    R("tune-weights-unknown-key", TUNE_OUT + " --weights @w_unknown.toml",
      "opi.z.effort = 0.1", "a key among", kind="weights"),
    R("tune-weights-negative", TUNE_OUT + " --weights @w_neg.toml", "phi", "-0.25",
      kind="weights"),
    R("tune-weights-nan", TUNE_OUT + " --weights @w_nan.toml", "theta", "nan", kind="weights"),
    R("tune-weights-wrong-type", TUNE_OUT + " --weights @w_str.toml", "psi", "'big'",
      kind="weights"),
    R("tune-weights-unknown-unit", TUNE_OUT + " --weights @w_unit.toml", "roll",
      kind="weights"),
    R("tune-bounds-binary", TUNE_OUT + " --bounds @binary.toml", "bounds", "UTF-8",
      kind="bounds"),
    R("tune-bounds-malformed", TUNE_OUT + " --bounds @malformed.toml", "bounds", "valid TOML",
      kind="bounds"),
    R("tune-bounds-empty", TUNE_OUT + " --bounds @empty.toml", "bounds", "theta",
      kind="bounds"),
    R("tune-bounds-folder", TUNE_OUT + " --bounds @folder.toml", "bounds = ",
      "(this is a folder)",
      kind="bounds"),
    R("tune-bounds-inverted", TUNE_OUT + " --bounds @b_inverted.toml",
      "bounds.iadrc.theta.b0.upper = 0.001", "above lower", kind="bounds"),
    R("tune-bounds-nan", TUNE_OUT + " --bounds @b_nan.toml", "bounds.iadrc.theta.k11",
      "nan", kind="bounds"),
    R("tune-bounds-unknown-kind", TUNE_OUT + " --bounds @b_kind.toml", "bounds.adrc",
      "a table among", kind="bounds"),
    R("tune-bounds-scale", TUNE_OUT + " --bounds @b_scale.toml",
      "bounds.iadrc.theta.k11.scale = 'exp'", "one of", kind="bounds"),
    R("tune-bounds-limits-key", TUNE_OUT + " --bounds @b_limits.toml",
      "bounds.limits.tilt = 10.0", "a key among", kind="bounds"),
    R("tune-resume-without-checkpoint", TUNE_OUT + " --resume", "resume", "t.toml.ckpt",
      "an existing checkpoint file", kind="checkpoint"),
    R("tune-resume-garbage", TUNE_OUT + " --resume --checkpoint @ck_garbage.ckpt", "resume",
      "ck_garbage.ckpt", "a readable tuning checkpoint", kind="checkpoint"),
    R("tune-resume-empty", TUNE_OUT + " --resume --checkpoint @ck_empty.ckpt", "resume",
      "a readable tuning checkpoint", kind="checkpoint"),
    R("tune-resume-not-a-dict", TUNE_OUT + " --resume --checkpoint @ck_list.ckpt", "resume",
      "a tuning checkpoint of format", kind="checkpoint"),
    R("tune-resume-missing-entry", TUNE_OUT + " --resume --checkpoint @ck_no_algorithm.ckpt",
      "resume.algorithm", "damaged", kind="checkpoint"),
    R("tune-resume-mistyped-entry",
      TUNE_OUT + " --resume --checkpoint @ck_bad_generation.ckpt", "resume.generation",
      "'str'", kind="checkpoint"),
    R("tune-resume-other-version", TUNE_OUT + " --resume --checkpoint @ck_old_version.ckpt",
      "resume.iadrc = '0.0.1'", f"iadrc {iadrc.__version__}", kind="checkpoint"),
    R("tune-checkpoint-folder", TUNE_OUT + " --resume --checkpoint @ck_folder.ckpt",
      "--checkpoint", "existing folder", kind="checkpoint"),
    R("tune-checkpoint-under-file", TUNE_OUT + " --checkpoint @afile/x.ckpt", "--checkpoint",
      "is a file", kind="checkpoint"),
    R("tune-checkpoint-empty", TUNE_OUT.split() + ["--checkpoint", ""], "--checkpoint = ''",
      "not empty", kind="checkpoint"),
    R("tune-out-empty", TUNE.split() + ["--out", ""], "--out = ''", "not empty"),
    R("tune-out-folder", TUNE + " --out @folder.toml", "--out", "folder.toml",
      "existing folder"),
    R("tune-out-under-file", TUNE + " --out @afile/t.toml", "--out", "is a file"),
    R("tune-report-name-is-folder", TUNE + " --out @json_is_dir.toml", "--out",
      "json_is_dir.json", "existing folder", extra=("json_is_dir.json",)),
    R("tune-refused-after-holding-a-new-folder",
      TUNE.replace("--generations 2", "--generations 1000000000") + " --out @out/a/t.toml",
      "integration sub-steps", "--max-substeps"),
    R("tune-population-100000-subprocess",
      TUNE_OUT.replace("--population 6", "--population 100000"), "--max-memory", sub=True),
    # ---- reproduce ---------------------------------------------------------------------
    R("reproduce-scenario-binary", "reproduce --scenario @binary.toml --out @out", "scenario",
      "UTF-8", kind="scenario"),
    R("reproduce-scenario-unknown-key", "reproduce --scenario @s_unknown.toml --out @out",
      "durration", kind="scenario"),
    R("reproduce-scenario-huge", "reproduce --scenario @s_huge.toml --out @out", "GiB",
      "--max-memory", kind="scenario"),
    R("reproduce-scenario-unknown", "reproduce --scenario nosuch --out @out",
      "scenario = 'nosuch'", kind="scenario"),
    R("reproduce-preset-malformed", "reproduce --preset @malformed.toml --out @out",
      "preset", "valid TOML", kind="preset"),
    R("reproduce-preset-nan", "reproduce --preset @p_omega_nan.toml --out @out",
      "iadrc.z.omega_o = nan", kind="preset"),
    R("reproduce-preset-twice", "reproduce --preset paper paper --out @out",
      "presets with distinct names", kind="preset"),
    R("reproduce-itd-R-1e12", "reproduce --preset @r_huge.toml --scenario @short.toml "
      "--out @out", "integration sub-steps", "--max-substeps", kind="preset"),
    R("reproduce-max-memory-negative", "reproduce --max-memory -1 --out @out",
      "--max-memory", "not a positive number"),
    R("reproduce-out-empty", ["reproduce", "--out", ""], "--out = ''", "not empty"),
    R("reproduce-format", "reproduce --format xlsx --out @out", "--format",
      "invalid choice", "'parquet', 'csv', 'mat'"),
    R("reproduce-out-is-file", "reproduce --out @afile", "--out", "an existing file"),
    R("reproduce-out-under-file", "reproduce --out @afile/results", "--out", "is a file"),
    R("reproduce-out-foreign-folder", "reproduce --out @foreign", "--out", MANIFEST),
    R("reproduce-refused-after-holding-a-new-folder", "reproduce --scenario @s_huge.toml "
      "--out @out/a/b", "GiB", "--max-memory", kind="scenario"),
    R("reproduce-report-name-is-folder",
      "reproduce --preset paper --scenario @short.toml --no-figures --no-data "
      "--out @report_is_dir", "--out", "report.html", "folder"),
    # ---- campaign ------------------------------------------------------------------------
    R("campaign-bad-dist", "campaign @camp_bad_dist.toml --out @out", "camp_bad_dist.toml",
      "vary.vehicle.m.dist", "gamma", "uniform", kind="campaign"),
    R("campaign-low-above-high", "campaign @camp_low_high.toml --out @out",
      "vary.vehicle.m.high", "above low", kind="campaign"),
    R("campaign-unknown-parameter", "campaign @camp_unknown_param.toml --out @out",
      "vary.vehicle.mass", "a parameter among", kind="campaign"),
    R("campaign-sampler", "campaign @camp_sampler.toml --out @out", "sampler", "halton",
      "sobol", kind="campaign"),
    R("campaign-unknown-key", "campaign @camp_key.toml --out @out", "colour",
      kind="campaign"),
    R("campaign-step-not-dividing-T", "campaign @camp_step.toml --out @out", "h = 0.003",
      "divides every scenario's T", kind="campaign"),
    R("campaign-three-grid-axes", "campaign @camp_grid3.toml --out @out", "grid",
      "at most 2", kind="campaign"),
    R("campaign-w20-without-turbulence", "campaign @camp_no_turbulence.toml --out @out",
      "vary.wind.w20", "no [wind.dryden]", kind="campaign"),
    R("campaign-too-many-samples", "campaign @camp_samples.toml --out @out", "samples",
      "[1, 10000000]", kind="campaign"),
    R("campaign-too-many-runs", "campaign @camp_runs.toml --out @out", "samples",
      "at most 10,000,000 runs", kind="campaign"),
    R("campaign-over-the-work-budget", "campaign @camp_work.toml --out @out",
      "campaign 'c'", "--max-substeps", kind="campaign"),
    R("campaign-drawn-mass-cannot-hover", "campaign @camp_bad_draw.toml --out @out",
      "camp_bad_draw.toml: vary.vehicle.m = ", "could not hover", "(in draw 0, runs 0..2)",
      kind="campaign"),
    R("campaign-malformed", "campaign @malformed.toml --out @out", "malformed.toml",
      kind="campaign"),
    R("campaign-nested-5000-deep", "campaign @deep.toml --out @out", "deep.toml",
      "nested at most 64 levels deep", kind="campaign"),
    R("campaign-missing-file", "campaign @missing.toml --out @out", "missing.toml",
      kind="campaign"),
    R("campaign-unknown-name", "campaign nosuch --out @out", "campaign", "nosuch",
      "payload-and-motors", kind="campaign"),
    R("campaign-two-specs", "campaign a b --out @out", "SPEC", "one campaign"),
    R("campaign-format", "campaign @camp_ok.toml --format xls", "invalid choice",
      "'parquet', 'csv', 'mat'"),
    R("campaign-out-is-file", "campaign @camp_ok.toml --out @afile", "--out", "existing file"),
    R("campaign-out-foreign-folder", "campaign @camp_ok.toml --out @foreign", "--out", MANIFEST),
    R("campaign-refused-after-holding-a-new-folder", "campaign @camp_work.toml --out @out/a/b",
      "campaign 'c'", "--max-substeps", kind="campaign"),
    R("campaign-seed-negative", "campaign @camp_ok.toml --seed -1 --out @out", "seed", "-1"),
    R("campaign-presets-missing", "campaign @camp_ok.toml --presets nosuch.toml --out @out",
      "presets", "nosuch.toml"),
    R("campaign-replay-not-a-campaign", "campaign replay @foreign 0", "DIR",
      "finished campaign"),
    R("campaign-replay-run-not-a-number", "campaign replay @foreign first", "RUN", "integer"),
    R("campaign-replay-missing-args", "campaign replay @foreign", "replay", "DIR RUN"),
    R("campaign-replay-refused-after-holding-a-new-folder",
      "campaign replay @foreign 0 --out @out/a", "DIR", "finished campaign"),
    R("campaign-bad-dist-console", "campaign @camp_bad_dist.toml --out @out",
      "vary.vehicle.m.dist", kind="campaign", sub=True),
    # ---- export: the C library --------------------------------------------------------
    R("export-unknown-target", "export py --controller iadrc --out @out", "target",
      "invalid choice", "'c'"),
    R("export-unknown-controller", "export c --controller pid --out @out", "--controller",
      "invalid choice", "'iadrc', 'lpid', 'nlpid'"),
    R("export-missing-out", "export c --controller iadrc", "--out", "required"),
    R("export-precision", "export c --controller iadrc --precision half --out @out",
      "--precision", "invalid choice", "'double', 'float'"),
    R("export-period-negative", "export c --controller iadrc --T -0.01 --out @out", "--T",
      "-0.01", "a positive control period"),
    R("export-period-tiny", "export c --controller iadrc --T 1e-300 --out @out", "T = 1e-300",
      "[1e-05, 1] s"),
    R("export-preset-unknown", "export c --controller iadrc --preset nosuch --out @out",
      "preset = 'nosuch'", "packaged preset", kind="preset"),
    R("export-preset-malformed", "export c --controller iadrc --preset @malformed.toml "
      "--out @out", "preset", "valid TOML", kind="preset"),
    R("export-preset-itd-R-1e12", "export c --controller iadrc --preset @r_huge.toml "
      "--out @out", ".R", "RK4 sub-steps", "a smaller R or T", kind="preset"),
    R("export-vehicle-unknown", "export c --controller lpid --vehicle nosuch --out @out",
      "vehicle", "nosuch", kind="vehicle"),
    R("export-out-is-file", "export c --controller iadrc --out @afile", "--out",
      "existing file"),
    R("export-out-foreign-folder", "export c --controller iadrc --out @foreign", "--out",
      MANIFEST),
    R("export-refused-after-holding-a-new-folder", "export c --controller iadrc "
      "--preset @r_huge.toml --out @out/a/b", "RK4 sub-steps", kind="preset"),
    # ---- issue 25: vehicle, conditions and trajectory files; argparse in one line -------
    R("simulate-vehicle-iz-above-ix-iy", SIM + " --vehicle @v_iz_above_ix_iy.toml",
      "v_iz_above_ix_iy.toml: body.Iz = 0.02", "at most Ix + Iy", "no rigid body",
      kind="vehicle"),
    R("vehicles-iz-above-ix-iy", "vehicles @v_iz_above_ix_iy.toml", "body.Iz = 0.02",
      "no rigid body", kind="vehicle"),
    R("export-vehicle-iz-above-ix-iy", "export c --controller lpid --vehicle "
      "@v_iz_above_ix_iy.toml --out @out", "body.Iz = 0.02", "no rigid body", kind="vehicle"),
    R("simulate-conditions-fault-after-the-run", SIM + " --conditions @c_fault_late.toml",
      "c_fault_late.toml: fault[0].time = 5.0", "a time within the run, at most its 1 s",
      kind="conditions"),
    R("simulate-conditions-gust-after-the-run",
      "simulate hover --duration 20 --conditions @c_gust_late.toml --out @out",
      "c_gust_late.toml: wind.gust[0].start = 50.0", "at most its 20 s", kind="conditions"),
    R("simulate-conditions-delay-of-the-whole-run", SIM + " --conditions @c_delay_1000.toml",
      "c_delay_1000.toml: sensors.delay = 1000", "fewer control periods than the run's 100",
      kind="conditions"),
    R("simulate-conditions-delay-of-10-s",
      "simulate hover --duration 20 --conditions @c_delay_1000.toml --out @out",
      "sensors.delay = 1000", "a delay of at most 1 s, 100 control periods at T = 0.01 s",
      kind="conditions"),
    R("tune-conditions-delay-of-the-whole-run", TUNE_OUT + " --conditions @c_delay_1000.toml",
      "sensors.delay = 1000", "fewer control periods", kind="conditions"),
    R("campaign-drawn-fault-after-the-run", "campaign @camp_fault_late.toml --out @out",
      "fault[0].time", "at most its 50 s", "scenario 'disturbance-roll-pitch'",
      "sample fault.time = ", kind="campaign"),
    R("scenarios-trajectory-csv-bom", "scenarios @s_traj_csv_bom.toml",
      "traj_bom.csv: row 3, column x = 'nan'", kind="scenario", extra=("traj_bom.csv",)),
    R("scenarios-trajectory-csv-rows", "scenarios @s_traj_csv_long.toml "
      "--max-trajectory-rows 10", "trajectory.file: traj_long.csv: rows = 'more than 10 lines'",
      "--max-trajectory-rows N", kind="scenario", extra=("traj_long.csv",)),
    R("simulate-trajectory-csv-rows", "simulate @s_traj_csv_long.toml --max-trajectory-rows 5 "
      "--out @out", "traj_long.csv: rows = 'more than 5 lines'", "--max-trajectory-rows N",
      kind="scenario", extra=("traj_long.csv",)),
    R("simulate-trajectory-csv-rows-subprocess", "simulate @s_traj_csv_long.toml "
      "--max-trajectory-rows 5 --out @out", "more than 5 lines", kind="scenario",
      extra=("traj_long.csv",), sub=True),
    R("scenarios-trajectory-csv-memory", "scenarios @s_traj_csv_long.toml --max-memory 1e-9",
      "trajectory file traj_long.csv of 12 lines", "--max-memory", kind="scenario",
      extra=("traj_long.csv",)),
    R("scenarios-max-trajectory-rows-zero", "scenarios @short.toml --max-trajectory-rows 0",
      "--max-trajectory-rows", "not a positive number"),
    R("scenarios-trajectory-csv-1e300-m", "scenarios @s_traj_csv_far.toml",
      "traj_far.csv: row 3, column x = '1e300'", "a position within +-10000 m",
      kind="scenario", extra=("traj_far.csv",)),
    R("scenarios-trajectory-csv-not-utf8", "scenarios @s_traj_csv_binary.toml",
      "traj_binary.csv", "line 3 is not UTF-8", kind="scenario", extra=("traj_binary.csv",)),
    R("scenarios-trajectory-csv-long-line", "scenarios @s_traj_csv_long_line.toml",
      "traj_long_line.csv: row 3", "a line of at most 4096 characters", kind="scenario",
      extra=("traj_long_line.csv",)),
    R("scenarios-trajectory-circle-1e300-m", "scenarios @s_traj_circle_far.toml",
      "trajectory.centre[0] = 1e+300", "a shape within +-10000 m", kind="scenario"),
    R("scenarios-trajectory-helix-climbs-out", "scenarios @s_traj_helix_out.toml",
      "trajectory.climb_rate = 20000.0", "= 20001 m", kind="scenario"),
    R("tune-bad-controller", TUNE_OUT.replace("--controller iadrc", "--controller pid"),
      "iadrc tune: error: argument --controller: invalid choice: 'pid'",
      "iadrc tune --help lists the options"),
    R("simulate-bad-controller-subprocess", "simulate hover --controller pid --out @out",
      "iadrc simulate: error: argument --controller: invalid choice", sub=True),
    R("presets-unknown-option-names-the-command", "presets --colour",
      "iadrc presets: error: unrecognized arguments: --colour"),
    # ---- the command line itself -------------------------------------------------------
    R("cli-unknown-command", "fly", "invalid choice"),
    R("cli-unknown-option", "presets --colour", "unrecognized arguments"),
]


# ---- issue 25: --scheduler, campaign plans, replayed run tables, chunk files -------------
# (one block, to ease merging with the other rows of the issue)
class CampaignDir(Dir):
    """The output folder of a finished campaign of :data:`CAMPAIGN`, made without flying it.

    Its files are the ones a campaign writes (``campaign.toml``, the run table
    with its provenance, the manifest), its rows those of the plan with
    made-up metrics; ``damage`` changes the table before it is written,
    ``cut`` the file's bytes. Built when a row first needs it (planning reads
    the packaged files).
    """

    def __init__(self, fmt: str = "parquet", damage: Any = None, cut: Any = None):
        self.fmt, self.damage, self.cut = fmt, damage, cut

    @property
    def files(self) -> dict[str, str | bytes]:  # type: ignore[override]
        import io

        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq

        from iadrc.campaign.run import SPEC_FILE, campaign_provenance, spec_document, to_table

        plan, cols = _finished_campaign()
        table = to_table(cols, campaign_provenance(plan, command="iadrc campaign c.toml",
                                                   where="local"))
        if self.damage is not None:
            table = self.damage(table)
        buf = io.BytesIO()
        (pacsv.write_csv if self.fmt == "csv" else pq.write_table)(table, buf)
        name = "runs.csv" if self.fmt == "csv" else "runs.parquet"
        manifest = {"files": sorted([SPEC_FILE, name]),
                    **campaign_provenance(plan, complete=True, where="local")}
        return {SPEC_FILE: tomli_w.dumps(spec_document(plan.spec)),
                name: buf.getvalue() if self.cut is None else self.cut(buf.getvalue()),
                MANIFEST: json.dumps(manifest)}


_FINISHED: list[Any] = []


def _finished_campaign() -> tuple[Any, dict[str, Any]]:
    """The plan of :data:`CAMPAIGN` and run-table columns as its chunks would hold them."""
    if not _FINISHED:
        import numpy as np

        from iadrc.campaign import CampaignSpec, make_plan
        from iadrc.campaign.plan import metric_names

        plan = make_plan(CampaignSpec.from_dict(CAMPAIGN, "c"))
        jobs = list(plan.jobs())
        draws = range(plan.n_draws)
        cols: dict[str, Any] = {
            "run": np.arange(plan.n_runs, dtype=np.int64),
            "cell": np.array([g // plan.spec.samples for g in draws for _ in jobs]),
            "draw": np.array([g % plan.spec.samples for g in draws for _ in jobs]),
            "scenario": np.array([sc.name for _ in draws for _, sc, *_ in jobs], dtype=object),
            "case": np.array([sc.cases[i].name for _ in draws for _, sc, _, _, i in jobs],
                             dtype=object),
            "preset": np.array([p.name for _ in draws for _, _, p, _, _ in jobs], dtype=object),
            "controller": np.array([k for _ in draws for *_, k, _ in jobs], dtype=object),
            "run_id": np.array([plan.run_id(g, sc.name, sc.cases[i].name)
                                for g in draws for _, sc, _, _, i in jobs], dtype=np.int64),
            "status": np.array(["ok"] * plan.n_runs, dtype=object),
            "stop_time": np.full(plan.n_runs, plan.scenarios[0].duration),
            **{m: np.full(plan.n_runs, 0.5) for m in metric_names(plan.scenarios)},
        }
        _FINISHED.append((plan, cols))
    return _FINISHED[0]


def _string_runs(t: Any) -> Any:
    import pyarrow as pa

    return t.set_column(0, "run", pa.array([f"run{r}" for r in range(t.num_rows)]))


FILES.update({
    # campaigns whose [cluster] scheduler, size or files are hostile
    "camp_cluster_http.toml": campaign("cluster", {"scheduler": "http://10.0.0.1:8786"}),
    "camp_cluster_empty.toml": campaign("cluster", {"scheduler": ""}),
    "camp_10m_runs.toml": campaign("samples", 3_333_333),
    # campaign output folders with a folder (or a file) where the campaign writes a file
    "chunk_is_dir": Dir(**{MANIFEST: '{"files": []}', "chunks/chunk-00000.parquet/keep": "x\n"}),
    "chunks_is_file": Dir(**{MANIFEST: '{"files": []}', "chunks": "x\n"}),
    "spec_is_dir": Dir(**{MANIFEST: '{"files": []}', "campaign.toml/keep": "x\n"}),
    # finished campaigns whose run table was damaged since
    "rp_truncated": CampaignDir(cut=lambda b: b[:len(b) // 2]),   # a copy interrupted
    "rp_garbage": CampaignDir(cut=lambda b: BINARY),
    "rp_empty": CampaignDir(cut=lambda b: b""),
    "rp_row_dropped": CampaignDir(damage=lambda t: t.slice(0, t.num_rows - 1)),
    "rp_row_added": CampaignDir(damage=lambda t: __import__("pyarrow").concat_tables(
        [t, t.slice(0, 1)])),
    "rp_shuffled": CampaignDir(damage=lambda t: t.take([2, 0, 1])),
    "rp_run_strings": CampaignDir(damage=_string_runs),
    "rp_no_run": CampaignDir(damage=lambda t: t.drop_columns(["run"])),
    "rp_no_metric": CampaignDir(damage=lambda t: t.drop_columns(["itae_phi"])),
    "rp_csv_empty": CampaignDir("csv", cut=lambda b: b""),
    "rp_csv_garbage": CampaignDir("csv", cut=lambda b: BINARY),
    "rp_csv_row_dropped": CampaignDir("csv", damage=lambda t: t.slice(1)),
    "rp_csv_run_strings": CampaignDir("csv", damage=_string_runs),
    "rp_csv_truncated": CampaignDir("csv", cut=lambda b: b[:len(b) // 2]),
})

_REFUSED_ADDRESS = "tcp://HOST:PORT or HOST:PORT"
_CAMP = "campaign @camp_ok.toml --out @out"
_TABLE = "the output folder of a finished campaign, but its run table"

ROWS.extend([
    # ---- campaign --scheduler: the form, before anything is read or written ------------
    *(R(f"campaign-scheduler-{i}", [*_CAMP.split(), "--scheduler", addr], "--scheduler",
        repr(addr), _REFUSED_ADDRESS)
      for i, addr in enumerate(["garbage", "tcp://", "tcp://127.0.0.1", "", "http://10.0.0.1:80",
                                "inproc://x", "ucx://10.0.0.1:8786", "tcp://10.0.0.1:0",
                                "tls://10.0.0.1:8786"])),
    R("campaign-scheduler-refused-connection", _CAMP + " --scheduler tcp://127.0.0.1:1 "
      "--connect-timeout 0.2", "--scheduler = 'tcp://127.0.0.1:1'", "no connection within "
      "0.2 s", "ConnectionRefusedError", "see --connect-timeout"),
    R("campaign-scheduler-unknown-host", _CAMP + " --scheduler no-such-host.invalid:8786",
      "--scheduler", "the host 'no-such-host.invalid' is unknown"),
    R("campaign-connect-timeout-inf", _CAMP + " --scheduler 10.0.0.1:8786 --connect-timeout inf",
      "--connect-timeout = inf", "at most 86400"),
    R("campaign-connect-timeout-zero", _CAMP + " --connect-timeout 0", "--connect-timeout",
      "not a positive number"),
    R("campaign-cluster-scheduler-http", "campaign @camp_cluster_http.toml --out @out",
      "camp_cluster_http.toml", "cluster.scheduler = 'http://10.0.0.1:8786'", _REFUSED_ADDRESS,
      kind="campaign"),
    R("campaign-cluster-scheduler-empty", "campaign @camp_cluster_empty.toml --out @out",
      "camp_cluster_empty.toml", "cluster.scheduler = ''", kind="campaign"),
    # ---- a plan of ten million runs: budgeted from the file, before it is planned ------
    R("campaign-ten-million-runs-work", "campaign @camp_10m_runs.toml --out @out",
      "campaign 'c' (9,999,999 runs", "--max-substeps", kind="campaign"),
    R("campaign-ten-million-runs-memory", "campaign @camp_10m_runs.toml --max-substeps inf "
      "--max-memory 1 --out @out", "campaign 'c' (9,999,999 runs", "GiB of memory",
      "--max-memory", kind="campaign"),
    # ---- a folder where a campaign file goes: refused before any chunk is flown --------
    R("campaign-chunk-is-a-folder", "campaign @camp_ok.toml --out @chunk_is_dir", "--out",
      "a folder where chunks/chunk-00000.parquet can be written",
      "chunk-00000.parquet' is a folder"),
    R("campaign-chunks-is-a-file", "campaign @camp_ok.toml --out @chunks_is_file", "--out",
      "a folder where chunks/chunk-00000.parquet can be written", "chunks' is a file"),
    R("campaign-spec-is-a-folder", "campaign @camp_ok.toml --out @spec_is_dir", "--out",
      "campaign.toml", "is a folder"),
    # ---- campaign replay of a damaged run table: exit 2 naming the file ----------------
    R("replay-truncated-table", "campaign replay @rp_truncated 0", "rp_truncated/runs.parquet",
      _TABLE, "does not read as a Parquet table"),
    R("replay-garbage-table", "campaign replay @rp_garbage 0", "rp_garbage/runs.parquet",
      "does not read as a Parquet table"),
    R("replay-empty-table", "campaign replay @rp_empty 0", "rp_empty/runs.parquet",
      "does not read as a Parquet table", "0 bytes"),
    R("replay-row-dropped", "campaign replay @rp_row_dropped 0", "rp_row_dropped/runs.parquet",
      "has 2 rows, not the campaign's 3 runs"),
    R("replay-row-added", "campaign replay @rp_row_added 0", "has 4 rows, not the campaign's 3"),
    R("replay-rows-out-of-order", "campaign replay @rp_shuffled 0", "rp_shuffled/runs.parquet",
      "runs out of order (row 0 holds run 2"),
    R("replay-run-column-of-strings", "campaign replay @rp_run_strings 1",
      "rp_run_strings/runs.parquet", "values of type string in column 'run'", "integers"),
    R("replay-no-run-column", "campaign replay @rp_no_run 0", "rp_no_run/runs.parquet",
      "has no column 'run'"),
    R("replay-no-metric-column", "campaign replay @rp_no_metric 0", "has no column 'itae_phi'"),
    R("replay-csv-empty", "campaign replay @rp_csv_empty 0", "rp_csv_empty/runs.csv",
      "does not read as a CSV table"),
    R("replay-csv-garbage", "campaign replay @rp_csv_garbage 0", "rp_csv_garbage/runs.csv",
      "does not read as a CSV table", "UnicodeDecodeError"),
    R("replay-csv-row-dropped", "campaign replay @rp_csv_row_dropped 0",
      "rp_csv_row_dropped/runs.csv", "has 2 rows, not the campaign's 3 runs"),
    R("replay-csv-run-column-of-strings", "campaign replay @rp_csv_run_strings 0",
      "rp_csv_run_strings/runs.csv", "values of type string in column 'run'"),
    R("replay-csv-truncated", "campaign replay @rp_csv_truncated 0",
      "rp_csv_truncated/runs.csv"),
])


def test_the_made_campaign_folders_replay_when_whole(tmp_path):
    """The damaged folders above differ from a replayable one by their damage only."""
    from iadrc.campaign.replay import load_folder

    for fmt in ("parquet", "csv"):
        FILES[f"whole_{fmt}"] = CampaignDir(fmt)
        _create(tmp_path, f"whole_{fmt}")
        plan, table = load_folder(tmp_path / f"whole_{fmt}")
        assert table.num_rows == plan.n_runs == 3
        del FILES[f"whole_{fmt}"]


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _console_script() -> str:
    script = Path(sys.executable).parent / "iadrc"
    assert script.is_file(), f"no console script beside {sys.executable}"
    return str(script)


@pytest.mark.parametrize("row", [pytest.param(r, id=r.id, marks=r.marks) for r in ROWS])
def test_hostile_input_is_refused(row: Row, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # default outputs (results/...) land here too
    argv = _argv(tmp_path, row.argv, row.extra)
    before = _files(tmp_path)
    if row.subprocess:
        proc = subprocess.run([_console_script(), *argv], capture_output=True, text=True,
                              timeout=120, cwd=tmp_path)
        code, err = proc.returncode, proc.stderr
    else:
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse usage errors
            code = exc.code
        err = capsys.readouterr().err
    assert "Traceback" not in err
    assert code == row.code, err
    for w in row.words:
        assert w in err, f"{w!r} not in {err!r}"
    assert "internal error" not in err
    assert _files(tmp_path) == before, "a refused command wrote files"


#: words of argparse's own refusals (one line each, :class:`iadrc.cli.Parser`)
_ARGPARSE = ("invalid choice", "unrecognized arguments", "are required", "invalid float value",
             "invalid int value", "not a positive number", "not a number")


@pytest.mark.parametrize("row", [pytest.param(r, id=r.id) for r in ROWS
                                 if any(w in " ".join(r.words) for w in _ARGPARSE)])
def test_a_command_line_argparse_refuses_is_one_line(row: Row, tmp_path, monkeypatch, capsys):
    """Like every other input error: one line naming the option, no usage block."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(_argv(tmp_path, row.argv, row.extra))
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert err.count("\n") == 1, err
    assert "usage:" not in err
    assert err.startswith(("iadrc: error: ", f"iadrc {row.argv[0]}: error: ")), err
    assert err.endswith(" --help lists the options\n"), err


def test_the_table_covers_every_command_and_file_type():
    commands = {r.argv[0] for r in ROWS}
    assert {"simulate", "reproduce", "stability", "tune", "presets", "scenarios",
            "campaign", "export"} <= commands
    kinds = {r.kind for r in ROWS}
    assert {"preset", "scenario", "weights", "bounds", "plant", "checkpoint", "campaign",
            "vehicle", "conditions"} <= kinds
    assert len(ROWS) >= 60
    assert len({r.id for r in ROWS}) == len(ROWS)
    assert sum(r.subprocess for r in ROWS) >= 3
    # every file a row names exists in the registry or is meant to be missing
    for r in ROWS:
        for a in r.argv:
            if a.startswith("@"):
                first = a[1:].split("/", 1)[0]
                meant_missing = {"out", "missing.toml", "t.toml", "json_is_dir.toml"}
                assert first in FILES or first in meant_missing, a


def _rows_by(attr: str) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in ROWS:
        key = r.argv[0] if attr == "command" else r.kind
        out[key] = out.get(key, 0) + 1
    return out


if __name__ == "__main__":  # pragma: no cover - prints the table's counts
    print("rows:", len(ROWS))
    print("per command:", _rows_by("command"))
    print("per file type:", _rows_by("kind"))


# ---------------------------------------------------------------------------
# cases a table row cannot express
# ---------------------------------------------------------------------------
@pytest.fixture
def read_only(tmp_path, monkeypatch) -> Path:
    """A folder that os.access says cannot be written (the tests run as root)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access

    def access(path, mode, *a, **kw):
        if Path(path) == ro and mode & os.W_OK:
            return False
        return real(path, mode, *a, **kw)

    monkeypatch.setattr(os, "access", access)
    return ro


@pytest.mark.parametrize("argv", [
    ["simulate", "hover", "--out", "{ro}"],
    ["simulate", "hover", "--out", "{ro}/new"],
    ["reproduce", "--out", "{ro}/results"],
    [*TUNE.split(), "--scenario", "tracking", "--out", "{ro}/t.toml"],
], ids=["simulate-out", "simulate-out-inside", "reproduce-out", "tune-out"])
def test_an_unwritable_output_folder_is_refused_naming_the_option(read_only, argv, capsys):
    code = main([a.replace("{ro}", str(read_only)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "--out = " in err
    assert "not writable" in err
    assert "Traceback" not in err
    assert list(read_only.iterdir()) == []


def test_an_unwritable_checkpoint_folder_is_refused_naming_the_option(read_only, tmp_path,
                                                                      capsys):
    short = tmp_path / "short.toml"
    short.write_text(toml(SHORT))
    argv = [a.replace("@short.toml", str(short)) for a in TUNE.split()]
    code = main([*argv, "--out", str(tmp_path / "t.toml"), "--checkpoint",
                 str(read_only / "t.ckpt")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "--checkpoint = " in err
    assert "not writable" in err
    assert not (tmp_path / "t.toml").exists()


def test_stability_at_an_absurdly_long_period_finishes_quickly(capsys, monkeypatch):
    """T = 1e9 s: a verdict per unit, and no work that grows with T (counted, not timed).

    The analysis probes the compiled step (:func:`iadrc.control.iadrc.iadrc_step`), whose
    ITD takes ``T R max(1, sqrt(beta/gamma)) / 0.5`` RK4 sub-steps a period (up to 1e9):
    with the preset's ITD that would be 1e9 sub-steps per probe. The probes must use
    an ITD of one sub-step (two, allowing the rounding of ``R = 0.5 / T``), and their
    number must not depend on T. A probe over that is counted and not run (it would be
    up to 1e9 sub-steps): the command then fails, and so does the test, at once.
    """
    from iadrc.analysis import stability
    from iadrc.control.itd import itd_substeps_float
    from iadrc.control.layout import I_BETA, I_GAMMA, I_R

    class TooMuchWork(Exception):
        pass

    def probes_at(T: str) -> list[float]:
        substeps: list[float] = []
        real = stability.iadrc_step

        def counted(r, y, s, p, T, *rest):
            substeps.append(itd_substeps_float(T, p[I_R], p[I_BETA], p[I_GAMMA]))
            if substeps[-1] > 2.0:
                raise TooMuchWork(substeps[-1])
            return real(r, y, s, p, T, *rest)

        monkeypatch.setattr(stability, "iadrc_step", counted)
        code = main(["stability", "--preset", "tuned", "--T", T, "--json"])
        monkeypatch.undo()
        assert code in (0, 1), capsys.readouterr().err
        return substeps

    usual = probes_at("0.01")
    capsys.readouterr()
    absurd = probes_at("1e9")
    cap = capsys.readouterr()
    assert absurd
    assert max(absurd) <= 2.0, max(absurd)
    assert len(absurd) == len(usual)
    units = json.loads(cap.out)
    assert [u["unit"] for u in units] == ["z", "phi", "theta", "psi"]
    assert all(isinstance(u["stable"], bool) for u in units)


def test_a_checkpoint_missing_entries_is_a_config_error(tmp_path):
    from iadrc.errors import ConfigError
    from iadrc.tune.checkpoint import TUNING_ENTRIES, load_checkpoint

    for entry in TUNING_ENTRIES:
        state = {k: (object() if t is object else t()) for k, t in TUNING_ENTRIES.items()}
        del state[entry]
        path = tmp_path / f"no-{entry}.ckpt"
        path.write_bytes(_checkpoint(**state))
        with pytest.raises(ConfigError, match=rf"^resume\.{entry} = 'NoneType' is invalid: "
                                              "a checkpoint holding"):
            load_checkpoint(path, TUNING_ENTRIES)
        load_checkpoint(path)  # without requirements the layout alone is checked


def test_a_write_that_fails_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    """Disk full while writing the results: one line naming the file, no traceback."""
    import errno

    from iadrc import io as iadrc_io

    def mkstemp(*a, **kw):
        raise OSError(errno.ENOSPC, "No space left on device", kw.get("dir"))

    monkeypatch.setattr(iadrc_io.tempfile, "mkstemp", mkstemp)
    out = tmp_path / "out"
    assert main(["simulate", "hover", "--duration", "0.1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"iadrc simulate: error: No space left on device ({out})\n"
    assert not out.exists() or list(out.rglob("*.part")) == []


@pytest.mark.parametrize(("exc", "code", "line"), [
    (RuntimeError("boom"), 1, "iadrc presets: internal error: RuntimeError: boom (please report "
                              "it; IADRC_DEBUG=1 shows the traceback)\n"),
    (MemoryError(), 2, "iadrc presets: error: out of memory; see --max-memory and the size of "
                       "the run\n"),
])
def test_an_unexpected_error_is_one_line_without_traceback(exc, code, line, monkeypatch,
                                                           capsys):
    from iadrc.commands import presets

    def run(args):
        raise exc

    monkeypatch.setattr(presets, "run", run)
    monkeypatch.delenv("IADRC_DEBUG", raising=False)
    assert main(["presets"]) == code
    assert capsys.readouterr().err == line
    if code == 1:  # the traceback is there for who asks for it
        monkeypatch.setenv("IADRC_DEBUG", "1")
        with pytest.raises(RuntimeError, match="boom"):
            main(["presets"])


# ---- issue 25: a scheduler address where something else listens; work counted ------------
def _serve(kind: str):
    """A local peer that is not a Dask scheduler, as a context manager yielding HOST:PORT."""
    import contextlib
    import http.server
    import socket
    import threading

    @contextlib.contextmanager
    def listener():
        if kind == "http":
            class Quiet(http.server.BaseHTTPRequestHandler):
                def log_message(self, *a: Any) -> None:    # not on the command's stderr
                    pass

            srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
            threading.Thread(target=srv.serve_forever, daemon=True).start()
            try:
                yield f"127.0.0.1:{srv.server_address[1]}"
            finally:
                srv.shutdown()
                srv.server_close()
            return
        sock = socket.create_server(("127.0.0.1", 0))
        held: list[socket.socket] = []

        def loop() -> None:
            while True:
                try:
                    conn, _ = sock.accept()
                except OSError:
                    return
                held.append(conn)                   # "silent": never a byte back
                if kind == "garbage":
                    conn.sendall(b"HTTP/1.0 \xff\xff\xff\xff\xff garbage")
        threading.Thread(target=loop, daemon=True).start()
        try:
            yield f"127.0.0.1:{sock.getsockname()[1]}"
        finally:
            sock.close()
            for c in held:
                c.close()

    return listener()


@pytest.mark.parametrize(("kind", "why"), [
    ("silent", "(no Dask answer within 0.5 s; see --connect-timeout)"),
    ("http", "(it is a web server, perhaps a Dask dashboard"),
    ("garbage", "(it is a web server)"),
])
def test_a_scheduler_address_where_no_dask_scheduler_listens_is_exit_2_writing_nothing(
        kind, why, tmp_path, monkeypatch, capsys):
    pytest.importorskip("distributed", reason="the dask extra is not installed")
    import iadrc.campaign.run as run_mod

    monkeypatch.setattr(run_mod, "make_plan", _never("planned"))
    spec = tmp_path / "c.toml"
    spec.write_text(toml(CAMPAIGN))
    out = tmp_path / "out"
    with _serve(kind) as address:
        code = main(["campaign", str(spec), "--out", str(out), "--scheduler", address,
                     "--connect-timeout", "0.5"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1
    assert err.startswith(f"iadrc campaign: error: --scheduler = 'tcp://{address}' is invalid: "
                          "the address of a Dask scheduler, but what listens there does not "
                          "answer as one ")
    assert why in err
    assert "memory" not in err
    assert not out.exists()


def test_the_files_cluster_scheduler_is_named_with_the_file_when_it_does_not_answer(
        tmp_path, monkeypatch, capsys):
    pytest.importorskip("distributed", reason="the dask extra is not installed")
    out = tmp_path / "out"
    with _serve("silent") as address:
        spec = tmp_path / "mine.toml"
        spec.write_text(toml({**CAMPAIGN, "cluster": {"scheduler": address}}))
        code = main(["campaign", str(spec), "--out", str(out), "--connect-timeout", "0.3"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith(f"iadrc campaign: error: mine.toml: cluster.scheduler = "
                          f"'tcp://{address}' is invalid: ")
    assert "(no Dask answer within 0.3 s; see --connect-timeout)" in err
    assert not out.exists()


def _never(what: str):
    def fail(*a, **kw):
        raise AssertionError(f"{what} before the refusal")

    return fail


def test_a_ten_million_run_campaign_is_refused_before_it_is_planned(tmp_path, monkeypatch,
                                                                    capsys):
    import iadrc.campaign.run as run_mod

    monkeypatch.setattr(run_mod, "make_plan", _never("planned"))
    spec = tmp_path / "c.toml"
    spec.write_text(toml({**CAMPAIGN, "samples": 3_333_333}))
    for extra, words in (([], "--max-substeps"),
                         (["--max-substeps", "inf", "--max-memory", "1"], "--max-memory")):
        assert main(["campaign", str(spec), "--out", str(tmp_path / "out"), *extra]) == 2
        err = capsys.readouterr().err
        assert "the campaign 'c' (9,999,999 runs of " in err
        assert words in err
    assert not (tmp_path / "out").exists()


def test_a_large_campaign_within_the_budget_shows_its_planning(tmp_path, monkeypatch, capsys):
    """The progress of planning, counted in draws (the flying itself is not started)."""
    import iadrc.campaign.plan as plan_mod
    import iadrc.campaign.run as run_mod

    monkeypatch.setattr(plan_mod, "PLAN_PROGRESS_DRAWS", 20)
    monkeypatch.setattr(run_mod, "run_chunks", _never("flown"))
    spec = tmp_path / "c.toml"
    spec.write_text(toml({**CAMPAIGN, "samples": 20}))
    out = tmp_path / "out"
    (out / "chunks" / "chunk-00000.parquet").mkdir(parents=True)   # refused after planning
    (out / MANIFEST).write_text('{"files": []}')
    assert main(["campaign", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "planning c" in err
    assert "draw 20/20" in err
    assert "chunks/chunk-00000.parquet' is a folder" in err


@pytest.mark.parametrize("blocker", ["chunks/chunk-00001.parquet/keep", "chunks"])
def test_a_folder_where_a_chunk_goes_is_refused_before_any_chunk_is_flown(blocker, tmp_path,
                                                                         monkeypatch, capsys):
    import iadrc.campaign.run as run_mod

    flown: list[int] = []
    monkeypatch.setattr(run_mod, "run_chunks", lambda fn, plan, todo, *a, **kw:
                        flown.extend(todo))
    spec = tmp_path / "c.toml"
    spec.write_text(toml({**CAMPAIGN, "samples": 2, "chunk_runs": 3}))   # two chunks
    out = tmp_path / "out"
    out.mkdir()
    (out / MANIFEST).write_text('{"files": []}')
    path = out / blocker
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("x\n")
    before = _files(tmp_path)
    assert main(["campaign", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert flown == []
    assert "--out = " in err
    assert "a folder where chunks/chunk-0000" in err
    assert ".part" not in err                      # the output file is named, not a temporary
    assert _files(tmp_path) == before
