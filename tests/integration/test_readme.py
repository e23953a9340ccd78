"""The README's and the documentation's Python examples run and do what their comments say.

The README keeps one short example (a copy of one in docs/guide/python.md, which is run
here); the others live in docs/guide/python.md and docs/guide/interop.md.
"""

import re
from pathlib import Path

import numpy as np

from iadrc.presets import load_preset
from iadrc.report.markdown import CLAIMS_TABLE_END, CLAIMS_TABLE_START, claims_markdown

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
PYTHON_GUIDE = ROOT / "docs" / "guide" / "python.md"
INTEROP_GUIDE = ROOT / "docs" / "guide" / "interop.md"
HOME = ROOT / "docs" / "index.md"


def _python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_python_example_runs():
    """docs/guide/python.md's first example (the paper's vehicle)."""
    text = PYTHON_GUIDE.read_text()
    blocks = _python_blocks(text)
    assert blocks, "docs/guide/python.md has a Python example"
    ns: dict = {}
    exec(compile(blocks[0], "docs/guide/python.md", "exec"), ns)  # noqa: S102 - our own docs
    res, p = ns["res"], ns["p"]
    assert res.status_name(0) == "ok"
    assert abs(np.degrees(res.states[0, -1, 6])) < 0.1  # roll back near 0 after the torque
    # z3 estimates f = phi'' - b0 U; at rest b l U = -tau, so f = b0 tau / (b l)
    b0 = load_preset("tuned").iadrc["phi"].b0
    assert np.isclose(res.signal("phi.z3")[0, -1], b0 * 0.5 / (p.b * p.l), rtol=0.02)
    assert ns["wrench"].shape == (4,)
    assert ns["omega"].shape == (4,)


def test_readme_realistic_example_runs():
    """docs/guide/python.md's second example (the realistic world)."""
    text = PYTHON_GUIDE.read_text()
    blocks = _python_blocks(text)
    assert len(blocks) >= 2, "docs/guide/python.md has a realistic-world example"
    ns: dict = {}
    exec(compile(blocks[1], "docs/guide/python.md", "exec"), ns)  # noqa: S102 - our own docs
    res = ns["res"]
    assert res.status_name(0) == "ok"
    assert abs(np.degrees(res.states[0, -1, 6]) - 10.0) < 2.0      # "about 10 deg"
    assert res.rotor_speeds[0].max() <= 277.7785102978447 + 1e-9   # the paper vehicle's limit
    assert 0.002 < np.std(ns["noise"]) < 0.009                      # onboard: 0.3 deg = 0.0052 rad


def test_the_readmes_python_example_is_one_the_guide_runs():
    """The README's one example is a verbatim copy of a docs/guide/python.md example (run
    above), so it cannot drift from a tested one."""
    readme = _python_blocks(README.read_text())
    assert len(readme) == 1, "the README keeps one short Python example"
    assert readme[0] in _python_blocks(PYTHON_GUIDE.read_text())


def test_the_docs_home_mirrors_the_readmes_entrance():
    """docs/index.md (the site's first page) has the README's set-up and quick start."""
    readme, home = README.read_text(), HOME.read_text()
    for heading in ("## Set-up: two commands", "## Quick start"):
        def code(text: str, heading: str = heading) -> list[str]:
            section = text.split(heading, 1)[1].split("\n## ", 1)[0]
            return re.findall(r"```(?:bash|python)\n(.*?)```", section, flags=re.S)
        assert heading in home, heading
        assert code(home) == code(readme), heading
        assert code(readme), heading


def test_readme_states_exactly_two_setup_commands():
    text = README.read_text()
    section = text.split("## Set-up: two commands", 1)[1].split("\n## ", 1)[0]
    commands = re.findall(r"```bash\n(.*?)```", section, flags=re.S)
    assert len(commands) == 2
    assert commands[0].strip().endswith("iadrc reproduce")
    ci = (README.parent / ".ci" / "run").read_text()
    assert commands[1].strip().split("&& ", 2)[2] in ci  # the same test command as CI


def test_readme_claims_table_is_what_the_shipped_presets_measure(shipped):
    """The README's results table is the generated one, figure for figure."""
    text = README.read_text()
    assert text.count(CLAIMS_TABLE_START) == 1
    assert text.count(CLAIMS_TABLE_END) == 1
    section = text.split("## Results", 1)[1].split("\n## ", 1)[0]
    assert CLAIMS_TABLE_START in section, "the claims table belongs to the Results section"
    readme = text.split(CLAIMS_TABLE_START, 1)[1].split(CLAIMS_TABLE_END, 1)[0].strip()
    generated = claims_markdown(shipped.claims).strip()
    assert readme == generated, (
        "README.md's claims table differs from what the shipped presets measure: run "
        "`iadrc reproduce --markdown` (add --no-figures --no-data for speed) and paste the "
        f"printed block over the one between {CLAIMS_TABLE_START} and {CLAIMS_TABLE_END}.\n"
        f"generated:\n{generated}"
    )


def _run_interop_example(module: str, package: str, what: str) -> tuple[str, dict]:
    """Run docs/guide/interop.md's one example importing ``iadrc.interop.<module>``
    (skip without it)."""
    import pytest

    pytest.importorskip(package, reason=f"{what} is not installed (the '{module}' extra: "
                        f"pip install 'iadrc[{module}]')")
    text = INTEROP_GUIDE.read_text()
    blocks = [b for b in _python_blocks(text) if f"from iadrc.interop import {module}" in b]
    assert len(blocks) == 1, f"docs/guide/interop.md has one {what} example"
    ns: dict = {}
    exec(compile(blocks[0], "docs/guide/interop.md", "exec"), ns)  # noqa: S102 - our own docs
    return text, ns


def test_readme_python_control_example_runs():
    text, ns = _run_interop_example("control", "control", "python-control")
    p = __import__("iadrc").QuadrotorParams()
    assert np.isclose(ns["lin"].B[9, 1], 1.0 / p.Ix)   # d(p)/dt = tau_x / Ix
    assert ns["ctrl"].dt == 0.01
    assert list(ns["ctrl"].input_labels) == ["phi_r", "phi_y"]
    assert round(20 * np.log10(ns["gm"]), 2) == 6.09
    assert round(ns["wg"], 1) == 202.6
    assert round(ns["pm"], 1) == 40.0
    assert round(ns["wp"], 1) == 98.9
    from iadrc.analysis import check_preset

    table = text.split("\n## python-control", 1)[1].split("\n## ", 1)[0]
    for preset in ("paper", "tuned"):
        for r in check_preset(preset):
            assert f"{r.gain_margin_db:.3g} dB at {r.gain_margin_omega:.4g} rad/s".replace(
                "-", "\u2212") in table, (preset, r.unit)
            assert f"{r.phase_margin_deg:.1f}\u00b0 at {r.phase_margin_omega:.4g} rad/s".replace(
                "-", "\u2212") in table, (preset, r.unit)


def test_readme_rotorpy_example_runs():
    _, ns = _run_interop_example("rotorpy", "rotorpy", "RotorPy")
    x = ns["x"]
    assert x.shape == (302, 12)
    np.testing.assert_allclose(np.degrees(x[-1, 6:9]), [10, 10, 10], atol=0.5)  # "about"
    assert ns["ctl"].n_saturated == 0
