"""Package conventions: one version, typed, licensed."""

from __future__ import annotations

import importlib.metadata
import tomllib
from importlib import resources
from pathlib import Path

import iadrc

ROOT = Path(__file__).resolve().parents[2]


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_the_version_is_written_once_and_installed_as_written():
    project = _pyproject()["project"]
    assert "version" not in project            # not a second copy beside __init__.py
    assert "version" in project["dynamic"]
    assert _pyproject()["tool"]["setuptools"]["dynamic"]["version"] == {
        "attr": "iadrc.__version__"}
    assert importlib.metadata.version("iadrc") == iadrc.__version__


def test_the_package_is_marked_typed_and_ships_the_marker():
    assert resources.files("iadrc").joinpath("py.typed").is_file()
    assert "py.typed" in _pyproject()["tool"]["setuptools"]["package-data"]["iadrc"]


def test_the_license_file_is_the_declared_license():
    project = _pyproject()["project"]
    assert project["license"] == "MIT"
    assert project["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License")
    assert "WITHOUT WARRANTY OF ANY KIND" in text


def test_numba_and_numpy_have_upper_bounds_that_admit_the_installed_pair():
    from packaging.requirements import Requirement

    deps = {Requirement(d).name: Requirement(d) for d in _pyproject()["project"]["dependencies"]}
    for name in ("numba", "numpy"):
        spec = deps[name].specifier
        assert any(s.operator == "<" for s in spec), f"{name} has no upper bound"
        assert importlib.metadata.version(name) in spec, (name, str(spec))
