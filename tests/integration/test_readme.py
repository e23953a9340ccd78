"""The README's Python example runs and does what its comments say."""

import re
from pathlib import Path

import numpy as np

from iadrc.presets import load_preset

README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_python_example_runs():
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has a Python example"
    ns: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), ns)  # noqa: S102 - our own README
    res, p = ns["res"], ns["p"]
    assert res.status_name(0) == "ok"
    assert abs(np.degrees(res.states[0, -1, 6])) < 0.1  # roll back near 0 after the torque
    # z3 estimates f = phi'' - b0 U; at rest b l U = -tau, so f = b0 tau / (b l)
    b0 = load_preset("tuned").iadrc["phi"].b0
    assert np.isclose(res.signal("phi.z3")[0, -1], b0 * 0.5 / (p.b * p.l), rtol=0.02)
    assert ns["wrench"].shape == (4,) and ns["omega"].shape == (4,)


def test_readme_states_exactly_two_setup_commands():
    text = README.read_text()
    section = text.split("## Set-up: two commands", 1)[1].split("\n## ", 1)[0]
    commands = re.findall(r"```bash\n(.*?)```", section, flags=re.S)
    assert len(commands) == 2
    assert commands[0].strip().endswith("iadrc reproduce")
    ci = (README.parent / ".ci" / "run").read_text()
    assert commands[1].strip().split("&& ", 2)[2] in ci  # the same test command as CI
