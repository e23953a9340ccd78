"""numba's cache falls back to a temporary folder when the install and home are read-only."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from numba import njit
from numba.core import caching

from iadrc import _jitcache
from iadrc._jitcache import fallback_cache_dir, package_source_hash
from iadrc.control.cascade import quad_step
from iadrc.model import derivatives_kernel, mix_kernel
from iadrc.params import QuadrotorParams


def _classes() -> tuple[list[type], type]:
    classes = caching.CacheImpl._locator_classes
    regular = [c for c in classes if getattr(c, "_iadrc", False)
               and c.__name__.startswith("Package")]
    fallback = [c for c in classes if getattr(c, "_iadrc", False)
                and c.__name__ == "TempDirLocator"]
    assert len(regular) == 2   # NUMBA_CACHE_DIR, then the user cache folder
    assert len(fallback) == 1
    # the fallback is tried after the package's regular locators, before numba's own
    assert classes.index(fallback[0]) == max(classes.index(c) for c in regular) + 1
    return regular, fallback[0]


def _locator(py_func):
    """The cache locator numba picks for a fresh dispatcher of ``py_func``."""
    return njit(cache=True)(py_func)._cache._impl.locator


@pytest.fixture
def read_only_install(monkeypatch, tmp_path):
    """Neither NUMBA_CACHE_DIR nor the user cache folder can be written."""
    regular, fallback = _classes()

    def refuse(self):
        raise PermissionError(13, "Read-only file system", self.get_cache_path())

    for cls in regular:
        monkeypatch.setattr(cls, "ensure_cache_path", refuse)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(_jitcache, "_warned", [])
    return fallback


def test_the_regular_locator_is_used_when_the_install_is_writable(capsys):
    loc = _locator(derivatives_kernel.py_func)
    assert type(loc).__name__.startswith("Package")
    assert "iadrc-numba-cache" not in loc.get_cache_path()
    assert "warning" not in capsys.readouterr().err


def test_read_only_install_and_home_fall_back_to_a_temporary_folder(read_only_install,
                                                                    tmp_path, capsys):
    where = tmp_path / f"iadrc-numba-cache-{os.getuid()}"
    assert fallback_cache_dir() == where
    loc = _locator(derivatives_kernel.py_func)
    assert isinstance(loc, read_only_install)
    assert Path(loc.get_cache_path()).is_relative_to(where)
    assert Path(loc.get_cache_path()).is_dir()
    assert loc.get_source_stamp() == package_source_hash()  # still the package-wide stamp
    # another kernel: same folder, no second warning
    loc2 = _locator(quad_step.py_func)
    assert isinstance(loc2, read_only_install)
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith("iadrc: warning: no writable numba cache")
    assert str(where) in err


def test_a_kernel_compiles_and_caches_into_the_fallback(read_only_install, tmp_path, capsys):
    kernel = njit(cache=True)(mix_kernel.py_func)  # a fresh dispatcher: locator found anew
    p = QuadrotorParams()
    omega = np.full(4, p.hover_rotor_speed)
    out = np.zeros(4)
    kernel(omega, p.to_array(), out)
    assert out[0] == pytest.approx(p.m * p.g, rel=1e-9)
    cached = list((tmp_path / f"iadrc-numba-cache-{os.getuid()}").rglob("*.nbi"))
    assert cached, "nothing was cached in the fallback folder"
    assert "warning" in capsys.readouterr().err


def test_functions_outside_the_package_never_use_the_fallback(read_only_install):
    def outside(x):
        return x + 1

    assert read_only_install.from_function(outside, __file__) is None


def test_a_fallback_folder_made_by_someone_else_is_not_used(read_only_install, tmp_path):
    where = tmp_path / f"iadrc-numba-cache-{os.getuid()}"
    where.mkdir()
    os.chmod(where, 0o777)
    os.chown(where, 65534, 65534)  # nobody (the tests run as root)
    loc = _locator(derivatives_kernel.py_func)
    assert not Path(loc.get_cache_path()).is_relative_to(where)
