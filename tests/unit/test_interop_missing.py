"""Without python-control or RotorPy: the core package works, the interop modules name the extra."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from iadrc.errors import ConfigError, MissingExtraError


def test_interop_without_pythoncontrol_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "control", None)  # "import control" raises ImportError
    monkeypatch.delitem(sys.modules, "iadrc.interop.control", raising=False)
    with pytest.raises(MissingExtraError, match=r"pip install 'iadrc\[control\]'") as info:
        importlib.import_module("iadrc.interop.control")
    assert isinstance(info.value, ImportError)
    assert isinstance(info.value, ConfigError)  # the CLI prints it as one line, exit 2
    assert info.value.__cause__ is None
    assert info.value.__suppress_context__


def test_interop_without_rotorpy_names_the_extra(monkeypatch):
    for name in [m for m in sys.modules if m == "rotorpy" or m.startswith("rotorpy.")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "rotorpy", None)   # "import rotorpy..." raises ImportError
    monkeypatch.delitem(sys.modules, "iadrc.interop.rotorpy", raising=False)
    with pytest.raises(MissingExtraError, match=r"pip install 'iadrc\[rotorpy\]'") as info:
        importlib.import_module("iadrc.interop.rotorpy")
    assert isinstance(info.value, ImportError)
    assert info.value.__cause__ is None


def test_core_and_stability_margins_without_pythoncontrol():
    code = (
        "import sys, json, io, contextlib\n"
        "sys.modules['control'] = None\n"
        "from iadrc.cli import main\n"
        "buf = io.StringIO()\n"
        "with contextlib.redirect_stdout(buf):\n"
        "    rc = main(['stability', '--preset', 'tuned', '--json'])\n"
        "out = json.loads(buf.getvalue())\n"
        "assert rc == 0, rc\n"
        "assert all(o['gain_margin_db'] > 0 and o['phase_margin_deg'] > 0 for o in out)\n"
        "assert 'control' not in [m.split('.')[0] for m in sys.modules if sys.modules[m]]\n"
        "print('ok')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().endswith("ok")


def test_tune_without_pymoo_names_the_extra_and_the_rest_runs_without_it(tmp_path):
    # pymoo is the 'tune' extra: `iadrc tune` names it (exit 2, one line, nothing
    # written), and the main job's modules import without it
    code = (
        "import sys\n"
        "sys.modules['pymoo'] = None\n"
        "from iadrc.cli import main\n"
        f"rc = main(['tune', '--controller', 'iadrc', '--out', {str(tmp_path / 'p.toml')!r}])\n"
        "assert rc == 2, rc\n"
        "import iadrc.report.reproduce, iadrc.campaign.run, iadrc.falsify, iadrc.api\n"
        "assert not [m for m in sys.modules if m.startswith('pymoo') and sys.modules[m]]\n"
        "print('ok')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().endswith("ok")
    assert "iadrc tune needs the 'pymoo' package" in res.stderr
    assert "pip install 'iadrc[tune]'" in res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "p.toml").exists()
