"""The generated C library against the Python kernels: compiled, loaded, flown.

The library is compiled with the system compiler under the issue's flags
(``-std=c99 -Wall -Wextra -Werror -O2``) and loaded with ctypes. In every study
case (and the two position-loop scenarios) the C controller flies the plant
integrated by the project's simulator while a Python
:class:`~iadrc.control.StepController` is stepped on the same measurements and
references; every command of every step must agree to 1e-9 relative. Under the
realistic world (noise, delay, rotor limits) the Python controller flies and
the C library replays what it measured.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from iadrc.cli import main
from iadrc.control import build_controller, make_controller, param_layout, preset_with
from iadrc.control import layout as L
from iadrc.control.builder import controller_plant
from iadrc.control.stepper import INPUT_BOUND
from iadrc.errors import ConfigError
from iadrc.interop.c import (
    CFLAGS,
    E_INPUT,
    FLOAT_BOUND,
    HEADER,
    OK,
    SOURCE,
    CLibrary,
    build_library,
    find_compiler,
    generate,
)
from iadrc.kinds import REGISTRY
from iadrc.model import wrench_to_rotor_speeds
from iadrc.outdir import MANIFEST
from iadrc.presets import as_preset
from iadrc.scenarios import load_scenario
from iadrc.sim import simulate

CC = find_compiler()
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler on this machine (cc, gcc or "
                                "clang); .ci/run installs one")

STUDY = ("tracking", "disturbance", "mass", "decoupling")
POSITION = ("trajectory", "figure-eight")
KINDS = ("iadrc", "lpid", "nlpid")
#: the issue's interface, verbatim (issue 25: reset and rotor_speeds return IADRC_OK or
#: IADRC_E_INPUT)
INTERFACE = """\
size_t iadrc_state_size(void);                 /* bytes of controller state */
int iadrc_reset(void *state, const double x0[12], const double ref0[6]);
void iadrc_step(void *state, double t, const double meas[12],
                const double ref[6], double wrench[4]);   /* [f_t, tau_x, tau_y, tau_z] */
int iadrc_rotor_speeds(const double wrench[4], double omega[4], int *saturated);
"""

_LIBS: dict[tuple, tuple[CLibrary, Path]] = {}


@pytest.fixture(scope="module")
def libdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("clibs")


def _lib(root: Path, kind: str, preset, vehicle: str | None = None,
         position_loop: bool = False, precision: str = "double") -> tuple[CLibrary, Path]:
    key = (kind, getattr(preset, "name", preset), vehicle, position_loop, precision)
    if key not in _LIBS:
        d = root / "_".join(str(k).replace(" ", "-") for k in key)
        d.mkdir()
        for name, text in generate(kind, preset, 0.01, vehicle, position_loop,
                                   precision).items():
            (d / name).write_text(text)
        _LIBS[key] = (CLibrary(build_library(d), precision), d)
    return _LIBS[key]


def _lockstep(lib: CLibrary, ctl, scenario: str, case: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Fly one case with the C library in the loop; return (C, Python) commands and the status."""
    sc = load_scenario(scenario)
    refs = sc.references()[case]
    x0 = sc.initial_states()[case]
    ctl.reset(x0, refs[0])
    lib.reset(x0, refs[0])
    out_c: list[np.ndarray] = []
    out_p: list[np.ndarray] = []

    def controller(t, x, ref):
        w = lib.step(t, x, ref)
        out_c.append(w)
        out_p.append(ctl.step(x, ref))
        return w

    res = simulate(controller, duration=sc.duration, T=sc.T, h=sc.h, x0=x0,
                   schedule=sc.schedules()[case], references=refs, record=False)
    return np.array(out_c), np.array(out_p), int(res.status[0])


def _rel(c: np.ndarray, p: np.ndarray) -> float:
    """Largest |c - p| / |p| (0 where both are 0)."""
    d = np.abs(c - p)
    scale = np.abs(p)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(d == 0.0, 0.0, d / scale)
    return float(np.max(r))


def _cases(names):
    return [(n, i) for n in names for i in range(load_scenario(n).n_cases)]


# ---------------------------------------------------------------------------
# the files
# ---------------------------------------------------------------------------
def test_the_header_declares_exactly_the_interface():
    h = generate("iadrc", "tuned", date="2026-01-02T03:04:05Z")[HEADER]
    assert INTERFACE in h
    declared = re.findall(r"^\s*(?:[\w\s\*]+?)\b(iadrc_\w+)\s*\(", h, flags=re.M)
    assert sorted(declared) == ["iadrc_reset", "iadrc_rotor_speeds", "iadrc_state_size",
                                "iadrc_step"]
    # provenance: preset, version, date
    from iadrc import __version__
    head = h.split("*/", 1)[0]
    assert "preset 'tuned'" in head
    assert f"iadrc {__version__}" in head
    assert "2026-01-02T03:04:05Z" in head


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("kind", tuple(REGISTRY))
def test_the_generated_files_compile_without_warnings(kind, precision, tmp_path):
    # the richest configuration: the robust preset's options (the designed one for a
    # whole-vehicle kind), rotor limits, position loop
    preset = "robust" if REGISTRY[kind].per_channel else "designed-hummingbird"
    for name, text in generate(kind, preset, 0.01, "hummingbird", True, precision).items():
        (tmp_path / name).write_text(text)
    proc = subprocess.run([CC, *CFLAGS, "-c", str(tmp_path / SOURCE), "-o",
                           str(tmp_path / "iadrc.o")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""     # not one warning


def test_a_c_program_uses_the_header_and_the_named_parameters(tmp_path):
    """The named struct fields sit on the row slots param_layout gives them."""
    for name, text in generate("lpid", "tuned", 0.01, "paper", True).items():
        (tmp_path / name).write_text(text)
    lay = param_layout("lpid")
    probes = "\n".join(
        f'    printf("{n} %d\\n", (int)(offsetof(iadrc_params, named.{n.replace(".", "_")}) '
        f'/ sizeof(iadrc_real)));' for n in lay)
    (tmp_path / "main.c").write_text(f"""#include <stdio.h>
#include <stdlib.h>
#include <stddef.h>
#include "iadrc.h"
int main(void) {{
    double x0[12] = {{0}}, ref[6] = {{0}}, w[4], om[4];
    int sat = -1;
    void *s = malloc(iadrc_state_size());
    iadrc_reset(s, x0, ref);
    ref[2] = 1.0;
    iadrc_step(s, 0.0, x0, ref, w);
    iadrc_rotor_speeds(w, om, &sat);
    printf("wrench %.17g %.17g %.17g %.17g sat %d\\n", w[0], w[1], w[2], w[3], sat);
{probes}
    free(s);
    return 0;
}}
""")
    exe = tmp_path / "probe"
    proc = subprocess.run([CC, *CFLAGS, "-o", str(exe), str(tmp_path / "main.c"),
                           str(tmp_path / SOURCE), "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    lines = subprocess.run([str(exe)], capture_output=True, text=True,
                           check=True).stdout.splitlines()
    offsets = dict(line.split() for line in lines[1:])
    assert {k: int(v) for k, v in offsets.items()} == lay
    w = [float(v) for v in lines[0].split()[1:5]]
    ctl = make_controller("lpid", "tuned", position_loop=True, vehicle="paper")
    ctl.reset(np.zeros(12), np.zeros(6))
    expect = ctl.step(np.zeros(12), np.array([0, 0, 1.0, 0, 0, 0]))
    assert w == expect.tolist()
    _, sat = wrench_to_rotor_speeds(expect, controller_plant(vehicle="paper"))
    assert int(lines[0].split()[-1]) == int(sat.sum())


def test_the_readme_c_example_builds_and_prints_the_kernels_commands(tmp_path):
    example = Path(__file__).resolve().parents[2] / "examples" / "c" / "step.c"
    assert main(["export", "c", "--preset", "tuned", "--controller", "iadrc", "--vehicle",
                 "paper", "--out", str(tmp_path / "lib")]) == 0
    exe = tmp_path / "step"
    proc = subprocess.run([CC, *CFLAGS, "-I", str(tmp_path / "lib"), str(example),
                           str(tmp_path / "lib" / SOURCE), "-lm", "-o", str(exe)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    rows = [line.split() for line in subprocess.run(
        [str(exe)], capture_output=True, text=True, check=True).stdout.splitlines()]
    ctl = make_controller("iadrc", "tuned", vehicle="paper")
    ctl.reset(np.zeros(12), np.zeros(6))
    plant = controller_plant(vehicle="paper")
    assert len(rows) == 3
    for k, row in enumerate(rows):
        w = ctl.step(np.zeros(12), np.array([0, 0, 1.0, 0, 0, 0]))
        om, sat = wrench_to_rotor_speeds(w, plant)
        assert int(row[0]) == k
        assert [float(v) for v in row[1:5]] == w.tolist()
        assert [float(v) for v in row[5:9]] == om.tolist()
        assert int(row[9]) == int(sat.sum())
    assert int(rows[-1][9]) == 4    # the paper vehicle's rotors cap the climb


# ---------------------------------------------------------------------------
# closed loop: C flies, Python shadows
# ---------------------------------------------------------------------------
@pytest.mark.parametrize(("preset", "vehicle"), [("tuned", None), ("robust", "paper")])
@pytest.mark.parametrize("kind", KINDS)
def test_the_c_library_flies_every_study_case_as_the_kernels_do(kind, preset, vehicle, libdir):
    lib, _ = _lib(libdir, kind, preset, vehicle)
    worst = 0.0
    for scenario, case in _cases(STUDY):
        ctl = make_controller(kind, preset, vehicle=vehicle)
        c, p, status = _lockstep(lib, ctl, scenario, case)
        assert c.shape[0] >= 5000, (scenario, case, c.shape)
        assert np.all(np.isfinite(c))
        worst = max(worst, _rel(c, p))
        assert status == 0, (scenario, case)
    assert worst <= 1e-9


#: the whole-vehicle kinds (iadrc.kinds.REGISTRY, family "vehicle"), exported like the others
WHOLE = ("se3", "cascade")


@pytest.mark.parametrize("position_loop", [False, True])
@pytest.mark.parametrize("kind", WHOLE)
def test_the_c_whole_vehicle_kinds_fly_as_the_kernels_do(kind, position_loop, libdir):
    # attitude mode: the tracking and torque cases; position mode: the two trajectories;
    # each on the x500 (an X frame: the heading offset and the rotor limits are in the row)
    lib, d = _lib(libdir, kind, "designed-x500", "x500", position_loop)
    head = (d / HEADER).read_text()
    assert f"iadrc_real {'z_kp_pos' if kind == 'se3' else 'z_pos_p'};" in head
    assert f"iadrc_real {kind}_feedforward;" in head
    worst, moved = 0.0, 0.0
    for scenario, case in _cases(POSITION if position_loop else ("tracking", "disturbance")):
        ctl = make_controller(kind, "designed-x500", vehicle="x500", position_loop=position_loop)
        c, p, status = _lockstep(lib, ctl, scenario, case)
        assert c.shape[0] >= 5000, (scenario, case, c.shape)
        worst = max(worst, _rel(c, p))
        moved = max(moved, float(np.ptp(c[:, 1])))
        assert status == 0, (scenario, case)
    assert worst <= 1e-9
    assert moved > 0.0      # the roll torque moves: the law is exercised


def test_the_c_x_y_feedforward_with_the_vehicles_drag_flies_as_the_kernels_do(libdir):
    # the designed IADRC's ADRC x-y with the feedforward and flatness, built for the x500,
    # whose drag the feedforward adds for the reference's velocity
    lib, d = _lib(libdir, "iadrc", "designed-x500", "x500", True)
    assert "iadrc_real position_drag_lin;" in (d / HEADER).read_text()
    ctl = make_controller("iadrc", "designed-x500", vehicle="x500", position_loop=True)
    assert ctl.params[L.POS_DRAGL] > 0.0
    worst = 0.0
    for scenario, case in _cases(POSITION):
        c, p, status = _lockstep(lib, ctl, scenario, case)
        assert status == 0, scenario
        worst = max(worst, _rel(c, p))
    assert worst <= 1e-9


def test_the_float_library_refuses_a_whole_vehicle_kinds_feedforward():
    pre = preset_with("designed-x500", "se3", {"se3.feedforward": True})
    generate("se3", "designed-x500", 0.01, "x500", True, "float")      # off: accepted
    with pytest.raises(ConfigError, match="precision"):
        generate("se3", pre, 0.01, "x500", True, "float")


@pytest.mark.parametrize("kind", KINDS)
def test_the_c_position_loop_flies_the_trajectories_as_the_kernels_do(kind, libdir):
    lib, _ = _lib(libdir, kind, "tuned", None, True)
    for scenario, case in _cases(POSITION):
        ctl = make_controller(kind, "tuned", position_loop=True)
        c, p, _ = _lockstep(lib, ctl, scenario, case)
        assert c.shape[0] >= 5000
        assert _rel(c, p) <= 1e-9, scenario
        assert np.ptp(c[:, 1]) > 0.0   # the roll torque moves: the loop is exercised


#: every option of the position loop and of the x-y feedforward switched on
ALL_OPTIONS = {"position.feedforward": True, "position.tilt_compensation": True,
               "x.k31": 0.5, "y.k31": 0.5, "options.itd_feedforward": "all",
               "options.yaw_error": "shortest"}


@pytest.mark.parametrize("kind", KINDS)
def test_the_c_position_loop_with_every_option_flies_as_the_kernels_do(kind, libdir):
    pre = preset_with("tuned", "lpid", ALL_OPTIONS, name="tuned all options")
    lib, _ = _lib(libdir, kind, pre, None, True)
    for scenario, case in _cases(POSITION):
        ctl = make_controller(kind, pre, position_loop=True)
        c, p, status = _lockstep(lib, ctl, scenario, case)
        assert status == 0
        assert c.shape[0] >= 5000
        assert _rel(c, p) <= 1e-9, scenario


#: the ADRC x-y controller (an ESO per horizontal axis)
ADRC_XY = {"position.controller": "adrc",
           "position.x": {"omega_o": 6.0, "b0": 1.0, "kp": 2.25, "kd": 3.0, "u_min": -3.0,
                          "u_max": 3.0},
           "position.y": {"omega_o": 6.0, "b0": 1.0, "kp": 2.25, "kd": 3.0, "u_min": -3.0,
                          "u_max": 3.0}}


@pytest.mark.parametrize(("kind", "options"), [
    ("iadrc", {**{k: v for k, v in ALL_OPTIONS.items() if k[:2] not in ("x.", "y.")},
               "position.flatness": True}),
    ("lpid", {}),
    ("nlpid", None),                      # robust-path: NLPID x-y with flatness
])
def test_the_c_adrc_xy_flies_as_the_kernels_do(kind, options, libdir):
    pre = (as_preset("robust-path") if options is None else
           preset_with("tuned", "lpid", {**ADRC_XY, **options},
                       name=f"tuned adrc-xy {len(options)}"))
    lib, d = _lib(libdir, kind, pre, None, True)
    field = "x_omega_o" if pre.position.controller == "adrc" else "x_k31"
    assert f"iadrc_real {field};" in (d / HEADER).read_text()
    for scenario, case in _cases(POSITION):
        ctl = make_controller(kind, pre, position_loop=True)
        c, p, status = _lockstep(lib, ctl, scenario, case)
        assert status == 0
        assert c.shape[0] >= 5000
        assert _rel(c, p) <= 1e-9, scenario


def test_the_c_library_replays_a_realistic_flight(libdir):
    """Noise, delay, rotor limits, motor lag: the C step on what the Python controller measured."""
    kind, preset = "iadrc", "robust-campaign"
    lib, _ = _lib(libdir, kind, preset, "paper")
    sc = load_scenario("disturbance-roll-pitch")
    ctrl = build_controller(kind, preset, vehicle="paper")
    res = simulate(ctrl, duration=sc.duration, T=sc.T, h=sc.h, x0=sc.initial_states(),
                   schedule=sc.schedules(), references=sc.references(), vehicle="paper",
                   conditions="realistic", record=("states", "measurements", "commanded"))
    assert res.status_name(0) == "ok"
    meas, cmd, refs = res.measurements[0], res.commanded[0], sc.references()[0]
    lib.reset(sc.initial_states()[0], refs[0])
    n = res.n_valid[0]
    out = np.array([lib.step(k * sc.T, meas[k], refs[k]) for k in range(n)])
    assert n >= 5000
    assert np.std(meas[:n, 6] - res.states[0, :n, 6]) > 1e-4     # the noise is there
    assert _rel(out, cmd[:n]) <= 1e-9


# ---------------------------------------------------------------------------
# float
# ---------------------------------------------------------------------------
def _fly_both(lib: CLibrary, kind: str, scenario: str, case: int, position_loop: bool
              ) -> tuple[np.ndarray, np.ndarray]:
    """The C library and the compiled double kernels, each flying the case's plant."""
    sc = load_scenario(scenario)
    refs, x0 = sc.references()[case], sc.initial_states()[case]
    lib.reset(x0, refs[0])
    out: list[np.ndarray] = []

    def controller(t, x, ref):
        out.append(lib.step(t, x, ref))
        return out[-1]

    kw = {"duration": sc.duration, "T": sc.T, "h": sc.h, "x0": x0,
          "schedule": sc.schedules()[case], "references": refs}
    assert simulate(controller, record=False, **kw).status[0] == 0
    res = simulate(build_controller(kind, "tuned", position_loop=position_loop), **kw)
    assert res.status[0] == 0
    return np.array(out), res.commands[0, :len(out)]


@pytest.mark.parametrize("kind", KINDS)
def test_the_float_library_stays_within_its_documented_bound(kind, libdir):
    errs = []
    for position_loop, names in ((False, STUDY), (True, POSITION)):
        lib, _ = _lib(libdir, kind, "tuned", None, position_loop, precision="float")
        for scenario, case in _cases(names):
            c, p = _fly_both(lib, kind, scenario, case, position_loop)
            peak = np.max(np.abs(p), axis=0)
            errs.append(np.max(np.max(np.abs(c - p), axis=0) / np.where(peak > 0, peak, 1.0)))
    assert max(errs) <= FLOAT_BOUND
    assert max(errs) > 1e-7   # it is float arithmetic, not a copy of the double library


# ---------------------------------------------------------------------------
# the rest of the interface
# ---------------------------------------------------------------------------
def test_rotor_speeds_are_the_inverse_of_eq_1_with_the_vehicles_limits(libdir):
    lib, _ = _lib(libdir, "iadrc", "robust", "paper")
    plant = controller_plant(vehicle="paper")
    rng = np.random.default_rng(3)
    hover = plant.hover_thrust
    for _ in range(200):
        w = np.array([hover, 0, 0, 0]) * rng.uniform(0, 3) + rng.normal(0, [0, .3, .3, .03])
        om, n, code = lib.rotor_speeds(w)
        om_py, sat = wrench_to_rotor_speeds(w, plant)
        np.testing.assert_array_equal(om, om_py)
        assert n == int(sat.sum())
        assert code == OK
    assert np.isfinite(plant.omega_max)


def test_a_non_finite_input_holds_the_last_command_as_the_step_api_does(libdir):
    lib, _ = _lib(libdir, "iadrc", "tuned")
    ctl = make_controller("iadrc", "tuned", on_nonfinite="hold")
    x, ref = np.zeros(12), np.array([0, 0, 1.0, 0.1, 0, 0])
    lib.reset(x, ref)
    ctl.reset(x, ref)
    rng = np.random.default_rng(1)
    for k in range(60):
        meas = rng.normal(0, 0.01, 12)
        r = ref.copy()
        if k in (10, 11, 30):
            meas[rng.integers(12)] = [np.nan, np.inf, -np.inf][k % 3]
        if k in (40, 41, 50):
            r[rng.integers(6)] = [np.nan, np.inf, -np.inf][k % 3]
        np.testing.assert_array_equal(lib.step(k * 0.01, meas, r), ctl.step(meas, r))
    assert ctl.n_held == 6


#: issue 25: finite entries no step may take (beyond INPUT_BOUND, up to the largest double)
HUGE = (1e308, -1e308, -1e200, 2.0 * INPUT_BOUND)


@pytest.mark.parametrize(("kind", "precision"), [*((k, "double") for k in KINDS),
                                                 ("iadrc", "float")])
def test_a_finite_overflowing_input_holds_the_last_command_as_the_step_api_does(
        kind, precision, libdir):
    """1e308 used to give -inf for that step and NaN for every later good step."""
    lib, _ = _lib(libdir, kind, "tuned", precision=precision)
    ctl = make_controller(kind, "tuned", on_nonfinite="hold")
    x, ref = np.zeros(12), np.array([0, 0, 1.0, 0.1, 0, 0])
    assert lib.reset(x, ref) == OK
    ctl.reset(x, ref)
    rng = np.random.default_rng(5)
    bad = {10: 0, 11: 1, 25: 2, 40: 3, 41: 0, 50: 2}      # step: HUGE entry
    last_c = None
    for k in range(80):
        meas, r = rng.normal(0, 0.01, 12), ref.copy()
        if k in bad:
            v = HUGE[bad[k]]
            if k < 30:
                meas[rng.integers(12)] = v
            else:
                r[rng.integers(6)] = v
        c, p = lib.step(k * 0.01, meas, r), ctl.step(meas, r)
        assert np.all(np.isfinite(c)), k
        if k in bad:
            np.testing.assert_array_equal(c, last_c)     # held, as the Python step holds
        if precision == "double":
            np.testing.assert_array_equal(c, p)
        else:
            np.testing.assert_allclose(c, p, rtol=1e-4, atol=1e-4)
        last_c = c
    assert ctl.n_held == len(bad)


def test_a_step_whose_arithmetic_overflows_holds_in_c_and_in_python(libdir):
    """A gain edited to 1e308 and a 10 rad roll error: the torque overflows, both hold."""
    lib, _ = _lib(libdir, "lpid", "tuned")
    ctl = make_controller("lpid", "tuned", on_nonfinite="hold")
    x, ref = np.zeros(12), np.array([0, 0, 1.0, 0.1, 0, 0])
    lib.reset(x, ref)
    ctl.reset(x, ref)
    good = lib.step(0.0, x, ref)
    np.testing.assert_array_equal(good, ctl.step(x, ref))
    slot = param_layout("lpid")["phi.kp"]
    try:
        lib.params[slot] = ctl.params[slot] = 1e308
        far = np.array([0, 0, 1.0, 10.0, 0, 0])
        np.testing.assert_array_equal(lib.step(0.01, x, far), good)
        np.testing.assert_array_equal(ctl.step(x, far), good)
        assert ctl.n_held == 1
    finally:
        lib.params[:] = lib.default_params
    ctl.params[slot] = lib.default_params[slot]
    # the state was kept: both go on as if the overflowing step had not been given
    np.testing.assert_array_equal(lib.step(0.02, x, ref), ctl.step(x, ref))


@pytest.mark.parametrize("precision", ["double", "float"])
def test_reset_refuses_what_the_python_reset_refuses_and_keeps_the_state(precision, libdir):
    lib, d = _lib(libdir, "iadrc", "tuned", precision=precision)
    h = (d / HEADER).read_text()
    assert f"#define IADRC_E_INPUT {E_INPUT}" in h
    assert f"#define IADRC_INPUT_BOUND {INPUT_BOUND!r}" in h
    assert "iadrc_reset returns IADRC_OK, or\n * IADRC_E_INPUT" in h
    ctl = make_controller("iadrc", "tuned")
    x, ref = np.zeros(12), np.array([0, 0, 1.0, 0.1, 0, 0])
    assert lib.reset(x, ref) == OK
    steps = [lib.step(k * 0.01, x, ref) for k in range(3)]
    for which, i, v in [("x0", 2, np.nan), ("x0", 0, np.inf), ("x0", 6, 1e308),
                        ("x0", 11, -np.inf), ("ref0", 2, -1e308), ("ref0", 5, 2 * INPUT_BOUND),
                        ("ref0", 3, np.nan)]:
        xb, rb = x.copy(), ref.copy()
        (xb if which == "x0" else rb)[i] = v
        with pytest.raises(ValueError, match=rf"{which} has"):
            ctl.reset(xb, rb)
        assert lib.reset(xb, rb) == E_INPUT, (which, i, v)
    # nothing was reset: the fourth step continues the first three
    fourth = lib.step(0.03, x, ref)
    assert lib.reset(x, ref) == OK
    again = [lib.step(k * 0.01, x, ref) for k in range(4)]
    np.testing.assert_array_equal(np.array(again), np.array([*steps, fourth]))
    assert not np.array_equal(again[0], again[3])     # the state moves: the check can fail
    # the bound itself is a starting state for both
    edge = x.copy()
    edge[0] = -INPUT_BOUND
    assert lib.reset(edge, ref) == OK
    ctl.reset(edge, ref)
    assert np.all(np.isfinite(lib.step(0.0, edge, ref)))


@pytest.mark.parametrize(("vehicle", "precision"), [(None, "double"), ("paper", "double"),
                                                    ("paper", "float")])
def test_rotor_speeds_never_return_nan(vehicle, precision, libdir):
    lib, _ = _lib(libdir, "iadrc", "tuned", vehicle, precision=precision)
    refused = [[np.nan, 0, 0, 0], [0, np.inf, 0, 0], [0, 0, 0, -np.inf],
               [1e308, 1e308, -1e308, 1e308], [-1e308, 0, 1e308, 0]]
    if vehicle is None or precision == "float":   # no limit to clip to, or beyond FLT_MAX
        refused += [[1e308, 0, 0, 0], [5.0, 1e308, 0, 0]]
    for w in refused:
        om, n, code = lib.rotor_speeds(np.array(w, dtype=float))
        assert code == E_INPUT, w
        np.testing.assert_array_equal(om, 0.0)
        assert n == 4
    for w in ([5.0, 0, 0, 0], [-5.0, 0, 0, 0], [1e30, 1e30, 0, 0], [1e308, 0, 0, 0]):
        om, n, code = lib.rotor_speeds(np.array(w))
        assert not np.any(np.isnan(om)), w
        if code == OK:
            assert np.all(np.isfinite(om))
            assert np.all(om >= 0.0)
            assert 0 <= n <= 4
        else:
            assert w[0] == 1e308
    if vehicle == "paper":     # a huge thrust is clipped to the rotors' limit, all four
        om, n, code = lib.rotor_speeds(np.array([1e30, 0, 0, 0]))
        assert code == OK
        assert n == 4
        np.testing.assert_allclose(om, controller_plant(vehicle="paper").omega_max, rtol=1e-6)


def test_the_parameter_struct_retunes_the_library(libdir):
    lib, _ = _lib(libdir, "lpid", "tuned")
    slot = param_layout("lpid")["phi.kp"]
    ctl = make_controller("lpid", "tuned")
    np.testing.assert_array_equal(lib.params, ctl.params)
    np.testing.assert_array_equal(lib.default_params, ctl.params)
    x, ref = np.zeros(12), np.array([0, 0, 0, 0.2, 0, 0])
    lib.reset(x, ref)
    before = lib.step(0.0, x, ref)
    lib.params[slot] *= 2.0
    ctl.params[slot] *= 2.0
    lib.reset(x, ref)
    ctl.reset(x, ref)
    a, b = lib.step(0.0, x, ref), ctl.step(x, ref)
    lib.params[:] = lib.default_params
    np.testing.assert_array_equal(a, b)
    # tau_x = kp e + ki T e at the first step: doubling kp adds kp e
    assert a[1] - before[1] == pytest.approx(0.2 * lib.default_params[slot], rel=1e-12)
    assert lib.state_size >= 8 * (L.N_STATE + len(L.signal_names()))


# ---------------------------------------------------------------------------
# the command line
# ---------------------------------------------------------------------------
def test_a_huge_itd_r_is_refused_and_the_kernel_caps_its_work():
    from iadrc.control.itd import ITD_MAX_SUBSTEPS, itd_substeps, itd_substeps_float
    from iadrc.errors import ConfigError
    pre = preset_with("tuned", "iadrc", {"phi.R": 1e250}, name="huge R")
    with pytest.raises(ConfigError, match="RK4 sub-steps"):
        generate("iadrc", pre)
    assert itd_substeps_float(0.01, 1e250, 2.0, 16.0) == pytest.approx(0.02 * 1e250)
    assert itd_substeps_float(0.01, float("nan"), 2.0, 16.0) == np.inf
    assert itd_substeps(0.01, 1e250, 2.0, 16.0) == int(ITD_MAX_SUBSTEPS)
    assert itd_substeps(0.01, 26.5, 2.793, 16.772) == 1            # Table 2: one sub-step


def test_the_float_library_refuses_the_reference_feedforwards():
    from iadrc.errors import ConfigError
    for options in ({"position.feedforward": True}, {"options.itd_feedforward": "reference"}):
        pre = preset_with("tuned", "lpid", options, name="feeds")
        with pytest.raises(ConfigError, match="precision = 'float'"):
            generate("iadrc", pre, position_loop=True, precision="float")
        assert SOURCE in generate("iadrc", pre, position_loop=True)   # double is fine
    # without the position loop its feedforward does nothing, so float is allowed
    pre = preset_with("tuned", "lpid", {"position.feedforward": True}, name="feeds")
    assert SOURCE in generate("lpid", pre, precision="float")


def test_headers_of_another_export_refuse_to_compile(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for d, kind in ((a, "iadrc"), (b, "lpid")):
        d.mkdir()
        for name, text in generate(kind, "tuned").items():
            (d / name).write_text(text)
    (a / HEADER).write_text((b / HEADER).read_text())
    proc = subprocess.run([CC, *CFLAGS, "-c", str(a / SOURCE), "-o", str(a / "x.o")],
                          capture_output=True, text=True)
    assert proc.returncode != 0
    assert "different exports" in proc.stderr


def test_export_c_writes_the_library_with_its_manifest(tmp_path, capsys):
    out = tmp_path / "lib"
    assert main(["export", "c", "--preset", "tuned", "--controller", "nlpid", "--vehicle",
                 "hummingbird", "--precision", "float", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted([MANIFEST, HEADER, SOURCE])
    h = (out / HEADER).read_text()
    assert "typedef float iadrc_real;" in h
    assert "controller nlpid" in h
    assert "vehicle 'hummingbird' (sha256 " in h.split("*/", 1)[0].replace("\n * ", " ")
    lib = CLibrary(build_library(out), "float")
    ctl = make_controller("nlpid", "tuned", vehicle="hummingbird")
    np.testing.assert_allclose(lib.params, ctl.params.astype(np.float32))
    assert "wrote" in capsys.readouterr().out
