"""The one-line notice a compile of the package's kernels prints (iadrc._jitcache)."""

from __future__ import annotations

import io

from numba import njit
from numba.core import event as numba_event

from iadrc._jitcache import NOTICE, CompileNotice


def _kernel(module: str, body: str = "return x + 1.0"):
    """A new (never compiled) kernel whose module is ``module``."""
    ns: dict = {"__name__": module}
    exec(f"def f(x):\n    {body}\n", ns)
    return njit(ns["f"])


def test_the_first_compile_of_a_package_kernel_is_announced_once() -> None:
    out = io.StringIO()
    notice = CompileNotice(stream=out)
    with numba_event.install_listener("numba:compile", notice):
        _kernel("iadrc.probe_a")(1.0)
        _kernel("iadrc.probe_b", "return x * 2.0")(1.0)
    assert out.getvalue() == NOTICE + "\n"       # once, though two kernels compiled
    assert notice.compiles == 2
    assert notice.depth == 0


def test_a_kernel_already_compiled_or_of_another_package_says_nothing() -> None:
    k = _kernel("iadrc.probe_c")
    k(1.0)                                        # compiled before the listener
    out = io.StringIO()
    notice = CompileNotice(stream=out)
    with numba_event.install_listener("numba:compile", notice):
        k(2.0)                                    # the same types: no compile
        _kernel("someone_else.module")(1.0)       # compiled, but not ours
    assert out.getvalue() == ""
    assert notice.compiles == 0


def test_the_notice_is_not_a_terminal_ticker_when_stderr_is_a_file() -> None:
    out = io.StringIO()                           # isatty() is False: no progress thread
    notice = CompileNotice(stream=out)
    with numba_event.install_listener("numba:compile", notice):
        _kernel("iadrc.probe_d")(1.0)
    assert notice._ticker is None
    assert "\r" not in out.getvalue()
