"""The kernel-to-C translator on small kernels, against numba running the same source.

Each kernel below is compiled by numba and translated to C; a thin non-static
wrapper exposes the translated function to ctypes, and both are evaluated on
the same inputs (ties, NaN, negative numbers and integer divisions included).
"""

from __future__ import annotations

import ctypes
import math
import subprocess

import numpy as np
import pytest
from numba import njit

from iadrc.interop.c import CFLAGS, find_compiler
from iadrc.interop.cgen import Entry, UnsupportedKernel, translate

CC = find_compiler()
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler on this machine")

LIMIT = 3
SCALE = 0.5


@njit(error_model="numpy")
def k_scalar(a, b, n, m):
    """Arithmetic, true division of ints, min/max ties, conditionals, chains."""
    q = n / m                              # true division of two ints
    lo = min(a, b)
    hi = max(a, b, 0.25)
    sgn = 1.0 if a > 0.0 else (-1.0 if a < 0.0 else 0.0)
    inside = 0.0 < a < 1.0 and not b > 2.0
    w = -a * b ** 2.0 + abs(n - m) * SCALE
    k = int(a * 10.0)
    return q + lo * 3.0 + hi + sgn + (2.0 if inside else 0.0) + w + k + LIMIT


@njit(error_model="numpy")
def k_min(a, b):
    return min(a, b)


@njit(error_model="numpy")
def k_max(a, b):
    return max(a, b)


@njit(error_model="numpy")
def _pair(a, b):
    return a + b, a * b


@njit(error_model="numpy")
def _fill(out, v):
    for i in range(out.shape[0]):
        out[i] = v + i


@njit(error_model="numpy")
def k_arrays(x, out):
    """Slices as views, tuple unpacking, loops with a step, enumerate over a tuple."""
    s, p = _pair(x[0], x[1])
    _fill(out[2:6], s)
    tail = out[6:]
    _fill(tail, p)
    acc = 0
    for j in range(1, 9, 3):
        acc += j
    for i, v in enumerate((x[2], x[3], math.sqrt(abs(x[4])))):
        out[i] = v * (i + 1) + acc
    return tail.shape[0]


def _build(tmp_path, entries, wrappers: str, name: str):
    tr = translate(entries)
    src = tmp_path / f"{name}.c"
    src.write_text("#include <math.h>\n#include <stdint.h>\n#include <stddef.h>\n"
                   "typedef double ik_real;\n" + tr.code + wrappers)
    lib = tmp_path / f"lib{name}.so"
    proc = subprocess.run([CC, *CFLAGS, "-shared", "-fPIC", "-o", str(lib), str(src), "-lm"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return ctypes.CDLL(str(lib)), tr


@needs_cc
def test_scalar_kernel_matches_numba_bit_for_bit(tmp_path):
    lib, tr = _build(tmp_path, [Entry(k_scalar, ("d", "d", "i", "i"))],
                     "double t_scalar(double a, double b, int64_t n, int64_t m) {\n"
                     "    return ik_k_scalar(a, b, n, m);\n}\n", "scalar")
    f = lib.t_scalar
    f.restype = ctypes.c_double
    f.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_int64, ctypes.c_int64]
    rng = np.random.default_rng(0)
    cases = [(0.5, 0.5, 3, 2), (-0.5, 0.25, -7, 2), (0.0, -0.0, 1, 3), (0.3, 2.5, 5, 5),
             (1.0, 0.999, 0, 4), (-2.0, -2.0, 9, -4)]
    cases += [(float(a), float(b), int(n), int(m)) for a, b, n, m in zip(
        rng.normal(0, 2, 300), rng.normal(0, 2, 300), rng.integers(-20, 20, 300),
        rng.integers(1, 9, 300), strict=True)]
    for a, b, n, m in cases:
        assert repr(f(a, b, n, m)) == repr(k_scalar(a, b, n, m)), (a, b, n, m)
    # NaN follows Python's min/max: min(nan, 1) is nan, min(1, nan) is 1
    assert math.isnan(f(math.nan, 1.0, 1, 1)) == math.isnan(k_scalar(math.nan, 1.0, 1, 1))
    assert "k_scalar" in tr.sources[0]


@needs_cc
def test_min_and_max_keep_pythons_choice_on_ties_and_nan(tmp_path):
    lib, _ = _build(tmp_path, [Entry(k_min, ("d", "d")), Entry(k_max, ("d", "d"))],
                    "double t_min(double a, double b) { return ik_k_min(a, b); }\n"
                    "double t_max(double a, double b) { return ik_k_max(a, b); }\n", "minmax")
    for name, kernel in (("t_min", k_min), ("t_max", k_max)):
        f = getattr(lib, name)
        f.restype = ctypes.c_double
        f.argtypes = [ctypes.c_double, ctypes.c_double]
        for a, b in ((0.0, -0.0), (-0.0, 0.0), (math.nan, 1.0), (1.0, math.nan), (2.0, 2.0),
                     (-1.0, 3.0)):
            assert repr(f(a, b)) == repr(kernel(a, b)) == repr(
                (min if name == "t_min" else max)(a, b)), (name, a, b)


@njit(error_model="numpy")
def _len_of(b):
    return b.shape[0]


@njit(error_model="numpy")
def k_names(a, n):
    """A local named like a module constant, an alias of a parameter array, ceil."""
    LIMIT = 100   # noqa: N806 - shadows the module constant on purpose
    b = a
    return LIMIT + SCALE + _len_of(b) + n + math.ceil(a[0]) + math.floor(-a[0])


@needs_cc
def test_names_aliases_and_integer_ceil_match_numba(tmp_path):
    lib, _ = _build(tmp_path, [Entry(k_names, ("a", "i"))],
                    "double t_names(double *a, int64_t len, int64_t n) {\n"
                    "    return ik_k_names(a, len, n);\n}\n", "names")
    f = lib.t_names
    f.restype = ctypes.c_double
    dp = ctypes.POINTER(ctypes.c_double)
    f.argtypes = [dp, ctypes.c_int64, ctypes.c_int64]
    for a0 in (0.5, -0.5, 2.0, -3.7):
        a = np.array([a0, 1.0, 2.0])
        assert f(a.ctypes.data_as(dp), 3, 4) == k_names(a, 4)


@needs_cc
def test_array_kernel_matches_numba(tmp_path):
    lib, tr = _build(tmp_path, [Entry(k_arrays, ("a", "a"))],
                     "int64_t t_arrays(double *x, double *out, int64_t n) {\n"
                     "    return ik_k_arrays(x, out, n);\n}\n", "arrays")
    assert tr.needs_len[f"{__name__}.k_arrays"] == ("out",)
    f = lib.t_arrays
    f.restype = ctypes.c_int64
    dp = ctypes.POINTER(ctypes.c_double)
    f.argtypes = [dp, dp, ctypes.c_int64]
    rng = np.random.default_rng(1)
    for n in (6, 9, 12):
        x = rng.normal(size=5)
        out_c = np.zeros(n)
        out_py = np.zeros(n)
        r = f(x.ctypes.data_as(dp), out_c.ctypes.data_as(dp), n)
        assert r == k_arrays(x, out_py)
        np.testing.assert_array_equal(out_c, out_py)


@njit
def bad_while(x):
    while x > 1.0:
        x = x / 2.0
    return x


@njit
def bad_floordiv(n):
    return n // 2


@njit
def bad_numpy(x):
    y = np.zeros(3)
    return y[0] + x


@njit
def bad_negative_index(a):
    return a[-1]


@njit
def bad_invert(n):
    return ~n


@njit
def bad_loop_assign(n):
    acc = 0
    for i in range(n):
        i = i + 1  # noqa: PLW2901 - the construct under test
        acc += i
    return acc


@njit
def bad_loop_after(n):
    for i in range(n):  # noqa: B007 - the construct under test
        pass
    return i


@njit
def bad_negative_slice(a):
    b = a[-2:]
    return b[0]


@pytest.mark.parametrize(("kernel", "types", "words"), [
    (bad_invert, ("i",), "~"),
    (bad_loop_assign, ("i",), "assigns its variable"),
    (bad_loop_after, ("i",), "outside its loop"),
    (bad_negative_slice, ("a",), "negative slice"),
    (bad_while, ("d",), "While"),
    (bad_floordiv, ("i",), "//"),
    (bad_numpy, ("d",), "np.zeros"),
    (bad_negative_index, ("a",), "negative indices"),
])
def test_python_outside_the_subset_is_refused_naming_the_kernel(kernel, types, words):
    with pytest.raises(UnsupportedKernel) as exc:
        translate([Entry(kernel, types)])
    msg = str(exc.value)
    assert kernel.py_func.__name__ in msg
    assert words in msg
    assert "test_cgen.py:" in msg        # and the line


def test_the_float_translation_uses_float_literals_and_functions():
    code = translate([Entry(k_arrays, ("a", "a"))], real="float").code
    assert "sqrtf(" in code
    assert "sqrt(" not in code.replace("sqrtf(", "")
    assert translate([Entry(k_scalar, ("d", "d", "i", "i"))], real="float").code.count(
        "0.25f") >= 1
