"""The package's compiled kernels are cached under a package-wide source stamp."""

import hashlib
from pathlib import Path

from numba import njit

import iadrc
from iadrc._jitcache import package_source_hash
from iadrc.control.cascade import quad_step
from iadrc.model import derivatives_kernel


def test_package_kernels_use_the_package_hash():
    pkg = Path(iadrc.__file__).parent
    h = hashlib.sha256()
    for path in sorted(pkg.rglob("*.py")):
        h.update(str(path.relative_to(pkg)).encode())
        h.update(path.read_bytes())
    assert package_source_hash() == h.hexdigest()
    for fn in (derivatives_kernel, quad_step):
        locator = fn._cache._impl.locator
        assert type(locator).__name__.startswith("Package")
        assert locator.get_source_stamp() == h.hexdigest()


def test_kernels_are_cached_in_the_user_cache_folder_never_beside_the_sources(monkeypatch,
                                                                             tmp_path):
    from numba.misc.appdirs import AppDirs

    pkg = Path(iadrc.__file__).resolve().parent
    user_cache = Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr("numba.core.config.CACHE_DIR", "")
    where = Path(njit(cache=True)(derivatives_kernel.py_func)._cache._impl.locator
                 .get_cache_path())
    assert not where.is_relative_to(pkg)
    assert where.is_relative_to(user_cache)
    # NUMBA_CACHE_DIR, when set, wins
    monkeypatch.setattr("numba.core.config.CACHE_DIR", str(tmp_path))
    where = Path(njit(cache=True)(derivatives_kernel.py_func)._cache._impl.locator
                 .get_cache_path())
    assert where.is_relative_to(tmp_path)


def test_functions_outside_the_package_keep_numba_stamps(tmp_path):
    @njit(cache=True)
    def outside(x):
        return x + 1

    locator = outside._cache._impl.locator
    assert not type(locator).__name__.startswith("Package")
    assert outside(1) == 2


def test_no_kernel_relaxes_ieee_arithmetic():
    """Reproducible runs: no compiled kernel of the package uses fastmath.

    With FMA contraction a freshly compiled loop and the same loop loaded from the
    cache gave results 1e-13 apart (and a CPU without FMA differs again), so every
    kernel keeps strict IEEE arithmetic.
    """
    import importlib
    import pkgutil

    from numba.core.registry import CPUDispatcher

    import iadrc

    seen = 0
    for info in pkgutil.walk_packages(iadrc.__path__, "iadrc."):
        mod = importlib.import_module(info.name)
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod.__name__:
                seen += 1
                assert not obj.targetoptions.get("fastmath"), f"{info.name}.{name}"
    assert seen > 20
