"""Translate the compiled control kernels into C99: one definition, two targets.

The controller's kernels (:mod:`iadrc.control`) are numba ``@njit`` functions
written in a small subset of Python: scalar arithmetic, ``math`` functions,
one-dimensional arrays indexed or sliced with step 1, ``for`` over ``range``,
``if``/``elif``/``else``, tuple returns and module-level constants. This module
reads their source (:mod:`ast`), infers the type of every name (int, real,
bool, real array, int array, tuple of reals) from the entry signatures, and
writes the same arithmetic as C, so the generated library and the simulator
run one definition of each equation (:mod:`iadrc.interop.c` builds the
controller library from it).

The translation keeps Python's semantics where C differs:

* every operation is parenthesised as the syntax tree groups it (the same
  order of evaluation, so with ``-std=c99`` (no floating-point contraction)
  and IEEE arithmetic the double result is the kernel's, up to the last bit
  of the C library's ``exp``/``tanh``/``pow``);
* ``/`` is always true division (an int operand pair is converted first);
* ``min``/``max`` follow Python's (and numba's) choice on ties and NaN:
  ``min(a, b) = b < a ? b : a``;
* ``range`` bounds are evaluated once; a slice ``a[i:j]`` is the pointer
  ``a + i`` (an alias, as a numpy view is), and ``a.shape[0]`` of a parameter
  becomes a hidden length argument.

Anything outside the subset (``while``, ``//``, ``%``, numpy calls, negative
literal indices, ...) raises :class:`UnsupportedKernel` naming the function
and line, so a kernel edit that the C target cannot follow fails at generation
time, never silently.
"""

from __future__ import annotations

import ast
import contextlib
import inspect
import math
import sys
import textwrap
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from numba.core.dispatcher import Dispatcher

__all__ = ["UnsupportedKernel", "Entry", "Translation", "translate", "c_text", "C_REAL",
           "TYPES"]

#: Type codes: int (int64_t), real (double or float), bool (int), real array,
#: int array; tuples of n reals are ``"t<n>"``.
TYPES = ("i", "d", "b", "a", "ia")

#: The C type name used for reals in generated code.
C_REAL = "ik_real"

_C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum
extern float for goto if inline int long register restrict return short signed sizeof static
struct switch typedef union unsigned void volatile while _Bool _Complex _Imaginary""".split())

#: math-module functions and their C names (``f`` suffix for float).
_MATH = {
    "exp": "exp", "sqrt": "sqrt", "tanh": "tanh", "sin": "sin", "cos": "cos", "tan": "tan",
    "atan2": "atan2", "atan": "atan", "asin": "asin", "acos": "acos", "copysign": "copysign",
    "ceil": "ceil", "floor": "floor", "fabs": "fabs", "log": "log", "hypot": "hypot",
    "pow": "pow",
}
_MATH_BOOL = {"isfinite": "isfinite", "isnan": "isnan", "isinf": "isinf"}
_BIN = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.BitAnd: "&",
        ast.BitOr: "|", ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>"}
_CMP = {ast.Lt: "<", ast.LtE: "<=", ast.Gt: ">", ast.GtE: ">=", ast.Eq: "==", ast.NotEq: "!="}


#: The characters :func:`c_text` keeps as they are: printable ASCII but ``*`` (which ends
#: or opens a comment beside a ``/``), ``?`` (trigraphs: ``??/`` is a backslash), ``\``
#: (line splices, escapes) and ``"`` (ends a string literal).
_C_TEXT_SAFE = frozenset(chr(c) for c in range(0x20, 0x7F)) - set('*?\\"')


def c_text(text: str) -> str:
    r"""Arbitrary text as one line that is inert inside a C comment and a C string literal.

    Every character outside :data:`_C_TEXT_SAFE` (``*``, ``?``, ``\``, ``"``,
    newlines, control characters and all non-ASCII, such as a right-to-left
    override) is written as ``<U+XXXX>``, so no text can close or open a
    comment, start a preprocessor line, form a trigraph or a line splice, or
    hide what a compiler sees from a reader. Everything generated C holds of a
    user's text goes through this function.

    Parameters
    ----------
    text : str
        Any text (a name, a description, a date).

    Returns
    -------
    str
        Printable ASCII without ``*``, ``?``, ``\`` or ``"``.
    """
    return "".join(ch if ch in _C_TEXT_SAFE else f"<U+{ord(ch):04X}>" for ch in str(text))


class UnsupportedKernel(ValueError):
    """A kernel uses Python the C translation does not cover (names the function and line)."""


@dataclass(frozen=True)
class Entry:
    """A kernel the generated C calls from outside, with its argument types.

    Parameters
    ----------
    kernel : numba dispatcher
        The ``@njit`` function.
    types : sequence of str
        One type code of :data:`TYPES` per parameter.
    """

    kernel: Any
    types: tuple[str, ...]


def _unify(a: str | None, b: str | None, where: str) -> str | None:
    if a is None:
        return b
    if b is None or a == b:
        return a
    scalars = ("b", "i", "d")
    if a in scalars and b in scalars:
        return max(a, b, key=scalars.index)
    raise UnsupportedKernel(f"{where}: a name holds both {a!r} and {b!r} values")


@dataclass
class _Fn:
    qualname: str
    cname: str
    py: Callable[..., Any]
    node: ast.FunctionDef
    line0: int
    file: str
    inline: bool
    params: list[str]
    ptypes: list[str | None]
    env: dict[str, str] = field(default_factory=dict)
    ret: str | None = None
    needs_len: set[str] = field(default_factory=set)
    calls: set[str] = field(default_factory=set)

    def where(self, node: ast.AST | None = None) -> str:
        line = self.line0 + getattr(node, "lineno", 1) - 1
        return f"{self.qualname} ({self.file}:{line})"


@dataclass
class Translation:
    """The C text of a kernel call graph.

    Attributes
    ----------
    code : str
        Type definitions, constants, prototypes and the functions (all
        ``static``), ready to be included in one translation unit.
    names : dict of str to str
        C name of each entry kernel (by Python qualified name).
    needs_len : dict of str to tuple of str
        For each entry, the array parameters whose length follows them as an
        extra ``int64_t`` argument.
    sources : tuple of str
        The qualified names of every translated kernel.
    """

    code: str
    names: dict[str, str]
    needs_len: dict[str, tuple[str, ...]]
    sources: tuple[str, ...]


def _dispatcher(obj: Any) -> bool:
    return isinstance(obj, Dispatcher)


class _Translator:
    def __init__(self, real: str) -> None:
        if real not in ("double", "float"):
            raise ValueError(f"real must be 'double' or 'float', got {real!r}")
        self.real = real
        self.fns: dict[str, _Fn] = {}
        self.order: list[str] = []
        self.consts: dict[str, tuple[str, str]] = {}   # cname -> (type, literal)
        self.const_of: dict[tuple[int, str], str] = {}
        self.tuples: set[int] = set()
        self.helpers: set[str] = set()
        self._ret: str | None = None
        self._cur: _Fn | None = None
        self.tmp = 0

    # ----------------------------------------------------------- discovery
    def fn(self, kernel: Any) -> _Fn:
        py = kernel.py_func
        q = f"{py.__module__}.{py.__qualname__}"
        if q in self.fns:
            return self.fns[q]
        src = textwrap.dedent(inspect.getsource(py))
        node = ast.parse(src).body[0]
        if not isinstance(node, ast.FunctionDef):  # pragma: no cover - njit of a lambda
            raise UnsupportedKernel(f"{q}: not a plain function")
        a = node.args
        if a.vararg or a.kwarg or a.kwonlyargs or a.defaults or a.posonlyargs:
            raise UnsupportedKernel(f"{q}: only plain positional parameters are supported")
        cname = "ik_" + py.__name__.lstrip("_")
        if any(f.cname == cname for f in self.fns.values()):
            cname = f"{cname}_{len(self.fns)}"
        _, line0 = inspect.getsourcelines(py)
        f = _Fn(q, cname, py, node, line0, inspect.getsourcefile(py) or "?",
                bool(kernel.targetoptions.get("inline") == "always"),
                [p.arg for p in a.args], [None] * len(a.args))
        self.fns[q] = f
        self.order.append(q)
        return f

    def glob(self, f: _Fn, name: str) -> Any:
        g = f.py.__globals__
        if name in g:
            return g[name]
        if f.py.__closure__:
            raise UnsupportedKernel(f"{f.where()}: closures are not supported")
        import builtins
        return getattr(builtins, name, None)

    def const(self, f: _Fn, name: str, value: Any) -> str:
        key = (id(f.py.__globals__), name)
        if key in self.const_of:
            return self.const_of[key]
        # a prefix of their own: no clash with a local, a C keyword or a libc macro
        cname = "IKC_" + (name.lstrip("_") or "K")
        typ = "b" if isinstance(value, bool) else ("i" if isinstance(value, int) else "d")
        lit = self.literal(value)
        base, k = cname, 1
        while cname in self.consts and self.consts[cname] != (typ, lit):
            k += 1
            cname = f"{base}_{k}"
        self.consts[cname] = (typ, lit)
        self.const_of[key] = cname
        return cname

    # ---------------------------------------------------------------- types
    def run(self, entries: Sequence[Entry]) -> None:
        for e in entries:
            f = self.fn(e.kernel)
            if len(e.types) != len(f.params):
                raise ValueError(f"{f.qualname}: {len(f.params)} parameters, "
                                 f"{len(e.types)} types given")
            f.ptypes = list(e.types)
        for _ in range(50):
            changed = False
            for q in list(self.order):
                f = self.fns[q]
                if any(t is None for t in f.ptypes):
                    continue
                changed |= self.infer(f)
            if not changed:
                break
        else:  # pragma: no cover - types would not settle
            raise UnsupportedKernel("type inference did not converge")
        for q in self.order:
            f = self.fns[q]
            if any(t is None for t in f.ptypes):  # pragma: no cover - unreachable kernel
                raise UnsupportedKernel(f"{f.where()}: parameter types unknown")

    def infer(self, f: _Fn) -> bool:
        before = (dict(f.env), f.ret, set(f.needs_len))
        env = {p: t for p, t in zip(f.params, f.ptypes, strict=True) if t is not None}
        env.update({k: v for k, v in f.env.items() if k not in f.params})
        self._ret = f.ret if f.ret != "void" else None
        for _ in range(20):
            snapshot = dict(env)
            self.stmts_types(f, f.node.body, env)
            if env == snapshot:
                break
        f.env = env
        f.ret = self._ret or "void"
        return (dict(f.env), f.ret, set(f.needs_len)) != before

    def stmts_types(self, f: _Fn, body: Iterable[ast.stmt], env: dict[str, str]) -> None:
        for s in body:
            self.stmt_types(f, s, env)

    def bind(self, f: _Fn, env: dict[str, str], name: str, typ: str | None, node: ast.AST
             ) -> None:
        if name in f.params:
            if _unify(env.get(name), typ, f.where(node)) != env.get(name):
                raise UnsupportedKernel(f"{f.where(node)}: parameter {name!r} reassigned "
                                        "with another type")
            return
        env[name] = _unify(env.get(name), typ, f.where(node)) or "d"

    def stmt_types(self, f: _Fn, s: ast.stmt, env: dict[str, str]) -> None:
        if isinstance(s, ast.Assign):
            vt = self.ty(f, s.value, env)
            for t in s.targets:
                self.target_types(f, t, vt, s.value, env)
        elif isinstance(s, ast.AugAssign):
            vt = self.ty(f, ast.BinOp(s.target, s.op, s.value), env)
            if isinstance(s.target, ast.Name):
                self.bind(f, env, s.target.id, vt, s)
            else:
                self.ty(f, s.target, env)
        elif isinstance(s, ast.If):
            self.ty(f, s.test, env)
            self.stmts_types(f, s.body, env)
            self.stmts_types(f, s.orelse, env)
        elif isinstance(s, ast.For):
            if s.orelse:
                raise UnsupportedKernel(f"{f.where(s)}: for ... else is not supported")
            self.for_types(f, s, env)
            self.stmts_types(f, s.body, env)
        elif isinstance(s, ast.Return):
            rt = "void" if s.value is None else self.ty(f, s.value, env)
            self._ret = _unify(self._ret, rt, f.where(s))
        elif isinstance(s, ast.Expr):
            if isinstance(s.value, ast.Constant) and isinstance(s.value.value, str):
                return
            self.ty(f, s.value, env)
        elif isinstance(s, ast.Pass):
            return
        else:
            raise UnsupportedKernel(f"{f.where(s)}: {type(s).__name__} statements are not "
                                    "supported")

    def target_types(self, f: _Fn, t: ast.expr, vt: str, value: ast.expr,
                     env: dict[str, str]) -> None:
        if isinstance(t, ast.Name):
            if vt in ("a", "ia") and isinstance(value, ast.Name) and value.id in f.params:
                f.needs_len.add(value.id)   # an alias carries the parameter's length
            self.bind(f, env, t.id, vt, t)
        elif isinstance(t, ast.Subscript):
            base = self.ty(f, t.value, env)
            if base not in ("a", "ia") or isinstance(t.slice, ast.Slice):
                raise UnsupportedKernel(f"{f.where(t)}: only a[i] = value is supported")
            self.ty(f, t.slice, env)
        elif isinstance(t, ast.Tuple):
            if not vt.startswith("t") and not isinstance(value, ast.Tuple):
                raise UnsupportedKernel(f"{f.where(t)}: unpacking needs a tuple value")
            n = int(vt[1:]) if vt.startswith("t") else len(value.elts)  # type: ignore[attr-defined]
            if n != len(t.elts):
                raise UnsupportedKernel(f"{f.where(t)}: {len(t.elts)} names for {n} values")
            for k, e in enumerate(t.elts):
                if not isinstance(e, ast.Name):
                    raise UnsupportedKernel(f"{f.where(t)}: unpack into names only")
                et = "d" if vt.startswith("t") else self.ty(
                    f, value.elts[k], env)  # type: ignore[attr-defined]
                self.bind(f, env, e.id, et, e)
        else:
            raise UnsupportedKernel(f"{f.where(t)}: assignment target not supported")

    def for_types(self, f: _Fn, s: ast.For, env: dict[str, str]) -> None:
        it = s.iter
        for t in ([s.target] if isinstance(s.target, ast.Name) else
                  [e for e in getattr(s.target, "elts", ()) if isinstance(e, ast.Name)]):
            _check_loop_variable(f, s, t.id)
        if isinstance(it, ast.Call) and isinstance(it.func, ast.Name) and it.func.id == "range":
            if not isinstance(s.target, ast.Name) or not 1 <= len(it.args) <= 3:
                raise UnsupportedKernel(f"{f.where(s)}: for NAME in range(...) only")
            for a in it.args:
                if self.ty(f, a, env) not in ("i", "b"):
                    raise UnsupportedKernel(f"{f.where(s)}: range() of a non-integer")
            if len(it.args) == 3 and not (isinstance(it.args[2], ast.Constant)
                                          and isinstance(it.args[2].value, int)
                                          and it.args[2].value > 0):
                raise UnsupportedKernel(f"{f.where(s)}: range() step must be a positive literal")
            self.bind(f, env, s.target.id, "i", s)
            return
        if (isinstance(it, ast.Call) and isinstance(it.func, ast.Name)
                and it.func.id == "enumerate" and len(it.args) == 1
                and isinstance(it.args[0], ast.Tuple) and isinstance(s.target, ast.Tuple)
                and len(s.target.elts) == 2
                and all(isinstance(e, ast.Name) for e in s.target.elts)):
            et = None
            for e in it.args[0].elts:
                et = _unify(et, self.ty(f, e, env), f.where(s))
            if et not in ("i", "d", "b"):
                raise UnsupportedKernel(f"{f.where(s)}: enumerate over scalars only")
            self.bind(f, env, s.target.elts[0].id, "i", s)  # type: ignore[attr-defined]
            self.bind(f, env, s.target.elts[1].id, et, s)  # type: ignore[attr-defined]
            return
        raise UnsupportedKernel(f"{f.where(s)}: for over range() or enumerate((a, b, ...)) only")

    def callee(self, f: _Fn, node: ast.Call) -> _Fn | None:
        if isinstance(node.func, ast.Name) and node.func.id not in f.env \
                and node.func.id not in f.params:
            obj = self.glob(f, node.func.id)
            if _dispatcher(obj):
                return self.fn(obj)
        return None

    def ty(self, f: _Fn, e: ast.expr, env: dict[str, str]) -> str:
        method = getattr(self, f"_ty_{type(e).__name__}", None)
        if method is None:
            raise UnsupportedKernel(f"{f.where(e)}: expression {ast.unparse(e)!r} is not supported")
        return method(f, e, env)

    def _ty_Constant(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        w = f.where(e)
        v = e.value
        if isinstance(v, bool):
            return "b"
        if isinstance(v, int):
            return "i"
        if isinstance(v, float):
            return "d"
        raise UnsupportedKernel(f"{w}: constant {v!r} is not supported")

    def _ty_Name(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        w = f.where(e)
        if e.id in env:
            return env[e.id]
        obj = self.glob(f, e.id)
        if isinstance(obj, bool):
            return "b"
        if isinstance(obj, int):
            return "i"
        if isinstance(obj, float):
            return "d"
        raise UnsupportedKernel(f"{w}: name {e.id!r} is not a local, a parameter or a "
                                "numeric module constant")

    def _ty_Attribute(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        w = f.where(e)
        if isinstance(e.value, ast.Name) and self.glob(f, e.value.id) is math \
                and e.attr in ("inf", "nan", "pi", "e"):
            return "d"
        raise UnsupportedKernel(f"{w}: attribute {ast.unparse(e)!r} is not supported")

    def _ty_BinOp(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        w = f.where(e)
        lt, rt = self.ty(f, e.left, env), self.ty(f, e.right, env)
        if lt not in ("i", "d", "b") or rt not in ("i", "d", "b"):
            raise UnsupportedKernel(f"{w}: arithmetic on arrays or tuples")
        op = type(e.op)
        if op is ast.Div:
            return "d"
        if op is ast.Pow:
            if rt != "d" or lt == "b":
                raise UnsupportedKernel(f"{w}: ** needs a real exponent (write x * x)")
            return "d"
        if op in (ast.FloorDiv, ast.Mod, ast.MatMult):
            raise UnsupportedKernel(f"{w}: {ast.unparse(e)!r}: // % @ are not supported")
        if op in (ast.BitAnd, ast.BitOr, ast.BitXor, ast.LShift, ast.RShift):
            if "d" in (lt, rt):
                raise UnsupportedKernel(f"{w}: bit operations on reals")
            return "i"
        return "d" if "d" in (lt, rt) else "i"

    def _ty_UnaryOp(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        w = f.where(e)
        t = self.ty(f, e.operand, env)
        if isinstance(e.op, ast.Not):
            return "b"
        if isinstance(e.op, ast.Invert):
            raise UnsupportedKernel(f"{w}: ~ is not supported")
        if t not in ("i", "d", "b"):
            raise UnsupportedKernel(f"{w}: unary operator on an array")
        return "i" if t == "b" else t

    def _ty_BoolOp(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        w = f.where(e)
        for operand in e.values:
            if self.ty(f, operand, env) != "b":
                raise UnsupportedKernel(f"{w}: and/or need boolean operands "
                                        f"({ast.unparse(operand)!r} is not)")
        return "b"

    def _ty_Compare(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        w = f.where(e)
        for cmp in e.ops:
            if type(cmp) not in _CMP:
                raise UnsupportedKernel(f"{w}: comparison {type(cmp).__name__} not supported")
        for operand in [e.left, *e.comparators]:
            if self.ty(f, operand, env) not in ("i", "d", "b"):
                raise UnsupportedKernel(f"{w}: comparison of arrays")
        return "b"

    def _ty_IfExp(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        w = f.where(e)
        self.ty(f, e.test, env)
        ut = _unify(self.ty(f, e.body, env), self.ty(f, e.orelse, env), w)
        if ut not in ("i", "d", "b"):
            raise UnsupportedKernel(f"{w}: a conditional expression of arrays")
        return ut

    def _ty_Tuple(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        w = f.where(e)
        for operand in e.elts:
            if self.ty(f, operand, env) not in ("i", "d", "b"):
                raise UnsupportedKernel(f"{w}: tuples of scalars only")
        self.tuples.add(len(e.elts))
        return f"t{len(e.elts)}"

    def _ty_Subscript(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        w = f.where(e)
        if isinstance(e.value, ast.Attribute) and e.value.attr == "shape":
            arr = e.value.value
            if not (isinstance(e.slice, ast.Constant) and e.slice.value == 0):
                raise UnsupportedKernel(f"{w}: only a.shape[0] is supported")
            self.length(f, arr, env, e)
            return "i"
        base = self.ty(f, e.value, env)
        if base not in ("a", "ia"):
            raise UnsupportedKernel(f"{w}: indexing a non-array")
        if isinstance(e.slice, ast.Slice):
            self.slice_types(f, e, env)
            return base
        if isinstance(e.slice, ast.Constant) and isinstance(e.slice.value, int) \
                and e.slice.value < 0:
            raise UnsupportedKernel(f"{w}: negative indices are not supported")
        if isinstance(e.slice, ast.UnaryOp) and isinstance(e.slice.op, ast.USub):
            raise UnsupportedKernel(f"{w}: negative indices are not supported")
        if self.ty(f, e.slice, env) not in ("i", "b"):
            raise UnsupportedKernel(f"{w}: array index must be an integer")
        return "d" if base == "a" else "i"

    def slice_types(self, f: _Fn, e: Any, env: dict[str, str]) -> None:
        """Check a slice ``a[i:j]``: step 1, integer bounds, none a negative literal."""
        w = f.where(e)
        sl = e.slice
        if sl.step is not None:
            raise UnsupportedKernel(f"{w}: slices with a step are not supported")
        for b in (sl.lower, sl.upper):
            if b is not None and self.ty(f, b, env) not in ("i", "b"):
                raise UnsupportedKernel(f"{w}: slice bounds must be integers")
            if (isinstance(b, ast.Constant) and isinstance(b.value, int) and b.value < 0) or (
                    isinstance(b, ast.UnaryOp) and isinstance(b.op, ast.USub)):
                raise UnsupportedKernel(f"{w}: negative slice bounds are not supported")
        if sl.upper is None:
            self.length(f, e.value, env, e)

    def _ty_Call(self, f: _Fn, e: Any, env: dict[str, str]) -> str:
        return self.call_type(f, e, env)

    def length(self, f: _Fn, arr: ast.expr, env: dict[str, str], node: ast.AST) -> None:
        """Record that the length of array expression ``arr`` is needed."""
        if isinstance(arr, ast.Name) and arr.id in f.params:
            f.needs_len.add(arr.id)
        elif isinstance(arr, ast.Subscript) and isinstance(arr.slice, ast.Slice):
            if arr.slice.upper is None:
                self.length(f, arr.value, env, node)
        elif isinstance(arr, ast.Name):
            # a local array: bound to a slice whose length is tracked at assignment
            return
        else:
            raise UnsupportedKernel(f"{f.where(node)}: the length of {ast.unparse(arr)!r}")

    def call_type(self, f: _Fn, e: ast.Call, env: dict[str, str]) -> str:
        if e.keywords:
            raise UnsupportedKernel(f"{f.where(e)}: keyword arguments are not supported")
        g = self.callee(f, e)
        if g is not None:
            return self.kernel_call_type(f, g, e, env)
        if isinstance(e.func, ast.Attribute) and isinstance(e.func.value, ast.Name) \
                and self.glob(f, e.func.value.id) is math:
            for a in e.args:
                if self.ty(f, a, env) not in ("i", "d", "b"):
                    raise UnsupportedKernel(f"{f.where(e)}: math.{e.func.attr} of an array")
            if e.func.attr in ("ceil", "floor"):
                return "i"   # numba (as Python 3) returns an integer
            if e.func.attr in _MATH:
                return "d"
            if e.func.attr in _MATH_BOOL:
                return "b"
            raise UnsupportedKernel(f"{f.where(e)}: math.{e.func.attr} is not supported")
        if isinstance(e.func, ast.Name):
            return self.builtin_type(f, e, e.func.id, [self.ty(f, a, env) for a in e.args])
        raise UnsupportedKernel(f"{f.where(e)}: call {ast.unparse(e.func)!r} is not supported")

    def kernel_call_type(self, f: _Fn, g: _Fn, e: ast.Call, env: dict[str, str]) -> str:
        w = f.where(e)
        if len(e.args) != len(g.params):
            raise UnsupportedKernel(f"{w}: {g.qualname} takes {len(g.params)} arguments")
        f.calls.add(g.qualname)
        for k, a in enumerate(e.args):
            at = self.ty(f, a, env)
            if at.startswith("t"):
                raise UnsupportedKernel(f"{w}: a tuple as an argument")
            g.ptypes[k] = _unify(g.ptypes[k], at, g.where())
        if g.ret is None and all(t is not None for t in g.ptypes):
            saved = self._ret
            self.infer(g)
            self._ret = saved
        for k, a in enumerate(e.args):
            if g.params[k] in g.needs_len:
                self.length(f, a, env, e)
        return g.ret if g.ret not in (None, "void") else "d"

    def builtin_type(self, f: _Fn, e: ast.Call, name: str, ts: list[str]) -> str:
        w = f.where(e)
        if any(t not in ("i", "d", "b") for t in ts):
            raise UnsupportedKernel(f"{w}: {name}() of an array or tuple")
        if name == "abs" and len(ts) == 1:
            return "i" if ts[0] in ("i", "b") else "d"
        if name in ("min", "max") and len(ts) >= 2:
            t: str | None = None
            for x in ts:
                t = _unify(t, x, w)
            return "i" if t in ("b", "i") else "d"
        simple = {"int": "i", "float": "d", "bool": "b"}
        if name in simple and len(ts) == 1:
            return simple[name]
        raise UnsupportedKernel(f"{w}: call {name!r} is not supported")

    # ------------------------------------------------------------- emission
    def literal(self, v: Any) -> str:
        if isinstance(v, bool):
            return "1" if v else "0"
        if isinstance(v, int):
            return str(v) if -2**31 < v < 2**31 else f"INT64_C({v})"
        v = float(v)
        if math.isnan(v):
            return "NAN"
        if math.isinf(v):
            return "INFINITY" if v > 0 else "(-INFINITY)"
        s = repr(v)
        if "e" not in s and "." not in s:  # pragma: no cover - repr always has one
            s += ".0"
        return s + ("f" if self.real == "float" else "")

    def ctype(self, t: str) -> str:
        return {"i": "int64_t", "d": C_REAL, "b": "int", "a": f"{C_REAL} *",
                "ia": "int *"}[t] if not t.startswith("t") else f"ik_tuple{t[1:]}"

    def local(self, name: str) -> str:
        if name == "_":
            return "ik_unused"
        if name in _C_KEYWORDS or name in _MATH or name in _MATH_BOOL or name.startswith(
                ("ik_", "IK_", "IKC_")):
            return name + "_"
        return name

    @property
    def f(self) -> _Fn:
        assert self._cur is not None
        return self._cur

    def emit(self, f: _Fn) -> str:
        self._cur = f
        self.tmp = 0
        doc = ast.get_docstring(f.node)
        head = doc.strip().splitlines()[0] if doc else ""
        src = f"{f.qualname} ({_package_path(f.file, f.py.__module__)}:{f.line0})"
        lines = [f"/* {c_text(src)}" + (f"\n * {c_text(head)}" if head else "") + " */",
                 self.signature(f) + " {"]
        reads = {n.id for n in ast.walk(f.node) if isinstance(n, ast.Name)
                 and isinstance(n.ctx, ast.Load)}
        decls: list[str] = []
        # an array read only through a.shape[0] is not read in C (its length is)
        voids = [f"    (void){self.local(p)};" for p, t in zip(f.params, f.ptypes, strict=True)
                 if p not in reads or t in ("a", "ia")]
        for name, t in sorted(f.env.items()):
            if name in f.params:
                continue
            cn = self.local(name)
            if t in ("a", "ia"):
                decls += [f"    {self.ctype(t)}{cn} = NULL;", f"    int64_t {cn}_len = 0;"]
                voids += [f"    (void){cn};", f"    (void){cn}_len;"]
            else:
                decls.append(f"    {self.ctype(t)} {cn} = 0;")
                if name not in reads:
                    voids.append(f"    (void){cn};")
        lines += decls + voids
        lines.extend(self.block(f.node.body, 1))
        lines.append("}")
        return "\n".join(lines)

    def signature(self, f: _Fn) -> str:
        ps: list[str] = []
        for p, t in zip(f.params, f.ptypes, strict=True):
            assert t is not None
            ct = self.ctype(t)
            ps.append(f"{ct}{'' if ct.endswith('*') else ' '}{self.local(p)}")
            if p in f.needs_len:
                ps.append(f"int64_t {self.local(p)}_len")
        ret = self.ctype(f.ret) if f.ret not in (None, "void") else "void"
        inline = "static inline " if f.inline else "static "
        return f"{inline}{ret} {f.cname}({', '.join(ps) or 'void'})"

    def block(self, body: Sequence[ast.stmt], depth: int) -> list[str]:
        out: list[str] = []
        for s in body:
            out.extend(self.stmt(s, depth))
        return out

    def stmt(self, s: ast.stmt, depth: int) -> list[str]:
        ind = "    " * depth
        f = self.f
        if isinstance(s, ast.Expr):
            if isinstance(s.value, ast.Constant) and isinstance(s.value.value, str):
                return []
            return [f"{ind}{self.ex(s.value)[0]};"]
        if isinstance(s, ast.Pass):
            return []
        if isinstance(s, ast.Return):
            if s.value is None:
                return [f"{ind}return;"]
            if isinstance(s.value, ast.Tuple):
                vals = ", ".join(self.ex(v)[0] for v in s.value.elts)
                return [f"{ind}return (ik_tuple{len(s.value.elts)}){{{{{vals}}}}};"]
            return [f"{ind}return {self.ex(s.value)[0]};"]
        if isinstance(s, ast.AugAssign):
            return self.assign(s.target, ast.BinOp(s.target, s.op, s.value), depth)
        if isinstance(s, ast.Assign):
            out: list[str] = []
            for t in s.targets:
                out.extend(self.assign(t, s.value, depth))
            return out
        if isinstance(s, ast.If):
            return self.branch(s, depth)
        if isinstance(s, ast.For):
            return self.loop(s, depth)
        raise UnsupportedKernel(f"{f.where(s)}: statement not supported")  # pragma: no cover

    def branch(self, s: ast.If, depth: int) -> list[str]:
        ind = "    " * depth
        out = [f"{ind}if ({self.cond(s.test)}) {{"]
        out.extend(self.block(s.body, depth + 1))
        orelse = s.orelse
        while len(orelse) == 1 and isinstance(orelse[0], ast.If):
            out.append(f"{ind}}} else if ({self.cond(orelse[0].test)}) {{")
            out.extend(self.block(orelse[0].body, depth + 1))
            orelse = orelse[0].orelse
        if orelse:
            out.append(f"{ind}}} else {{")
            out.extend(self.block(orelse, depth + 1))
        out.append(f"{ind}}}")
        return out

    def loop(self, s: ast.For, depth: int) -> list[str]:
        ind = "    " * depth
        it = s.iter
        assert isinstance(it, ast.Call)
        self.tmp += 1
        k = self.tmp
        if isinstance(it.func, ast.Name) and it.func.id == "range":
            assert isinstance(s.target, ast.Name)
            v = self.local(s.target.id)
            args = [self.ex(a)[0] for a in it.args]
            start, stop = ("0", args[0]) if len(args) == 1 else (args[0], args[1])
            step = args[2] if len(args) == 3 else "1"
            out = [f"{ind}{{", f"{ind}    const int64_t ik_stop{k} = {stop};",
                   f"{ind}    for ({v} = {start}; {v} < ik_stop{k}; {v} += {step}) {{"]
        else:
            tup = it.args[0]
            assert isinstance(tup, ast.Tuple)
            assert isinstance(s.target, ast.Tuple)
            iv = self.local(s.target.elts[0].id)  # type: ignore[attr-defined]
            ev = s.target.elts[1].id  # type: ignore[attr-defined]
            et = self.ctype(self.f.env[ev])
            vals = ", ".join(self.ex(e)[0] for e in tup.elts)
            out = [f"{ind}{{", f"{ind}    const {et} ik_items{k}[{len(tup.elts)}] = {{{vals}}};",
                   f"{ind}    for ({iv} = 0; {iv} < {len(tup.elts)}; {iv} += 1) {{",
                   f"{ind}        {self.local(ev)} = ik_items{k}[{iv}];"]
        out.extend(self.block(s.body, depth + 2))
        out.extend([f"{ind}    }}", f"{ind}}}"])
        return out

    def assign(self, t: ast.expr, value: ast.expr, depth: int) -> list[str]:
        ind = "    " * depth
        f = self.f
        if isinstance(t, ast.Name):
            code, typ = self.ex(value)
            name = self.local(t.id)
            if typ in ("a", "ia"):
                if t.id in f.params:
                    raise UnsupportedKernel(f"{f.where(t)}: re-binding an array parameter")
                return [f"{ind}{name} = {code};",
                        f"{ind}{name}_len = {self.len_of(value)};"]
            return [f"{ind}{name} = {code};"]
        if isinstance(t, ast.Subscript):
            return [f"{ind}{self.ex(t)[0]} = {self.ex(value)[0]};"]
        if isinstance(t, ast.Tuple):
            self.tmp += 1
            k = self.tmp
            names = [self.local(e.id) for e in t.elts]  # type: ignore[attr-defined]
            if isinstance(value, ast.Tuple):
                out = [f"{ind}{{"]
                for j, v in enumerate(value.elts):
                    code, typ = self.ex(v)
                    out.append(f"{ind}    const {self.ctype(typ)} ik_v{k}_{j} = {code};")
                out += [f"{ind}    {n} = ik_v{k}_{j};" for j, n in enumerate(names)]
                return out + [f"{ind}}}"]
            code, typ = self.ex(value)
            out = [f"{ind}{{", f"{ind}    const {self.ctype(typ)} ik_t{k} = {code};"]
            out += [f"{ind}    {n} = ik_t{k}.v[{j}];" for j, n in enumerate(names)]
            return out + [f"{ind}}}"]
        raise UnsupportedKernel(f"{f.where(t)}: assignment target")  # pragma: no cover

    def cond(self, e: ast.expr) -> str:
        code = self.ex(e)[0]
        if code.startswith("(") and code.endswith(")") and _balanced(code[1:-1]):
            return code[1:-1]
        return code

    def len_of(self, arr: ast.expr) -> str:
        """C expression of the length of an array expression."""
        f = self.f
        if isinstance(arr, ast.Name):
            if arr.id in f.params:
                if arr.id not in f.needs_len:
                    return "INT64_MAX"
                return f"{self.local(arr.id)}_len"
            return f"{self.local(arr.id)}_len"
        if isinstance(arr, ast.Subscript) and isinstance(arr.slice, ast.Slice):
            lo = self.ex(arr.slice.lower)[0] if arr.slice.lower is not None else "0"
            if arr.slice.upper is not None:
                return f"(({self.ex(arr.slice.upper)[0]}) - ({lo}))"
            return f"({self.len_of(arr.value)} - ({lo}))"
        raise UnsupportedKernel(f"{f.where(arr)}: length of {ast.unparse(arr)!r}")

    def ex(self, e: ast.expr) -> tuple[str, str]:
        typ = self.ty(self.f, e, dict(self.f.env))
        method = getattr(self, f"_ex_{type(e).__name__}", None)
        if method is None:
            raise UnsupportedKernel(f"{self.f.where(e)}: expression")  # pragma: no cover
        return method(e, typ)

    def _ex_Constant(self, e: Any, typ: str) -> tuple[str, str]:
        return self.literal(e.value), typ

    def _ex_Name(self, e: Any, typ: str) -> tuple[str, str]:
        f = self.f
        env = f.env
        if e.id in env:
            return self.local(e.id), typ
        return self.const(f, e.id, self.glob(f, e.id)), typ

    def _ex_Attribute(self, e: Any, typ: str) -> tuple[str, str]:
        val = {"inf": math.inf, "nan": math.nan, "pi": math.pi, "e": math.e}[e.attr]
        return self.literal(val), typ

    def _ex_BinOp(self, e: Any, typ: str) -> tuple[str, str]:
        (lc, lt), (rc, rt) = self.ex(e.left), self.ex(e.right)
        op = type(e.op)
        if op is ast.Pow:
            return f"{self.math('pow')}({lc}, {rc})", typ
        if op is ast.Div and "d" not in (lt, rt):
            return f"(({C_REAL})({lc}) / ({C_REAL})({rc}))", typ
        return f"({lc} {_BIN[op]} {rc})", typ

    def _ex_UnaryOp(self, e: Any, typ: str) -> tuple[str, str]:
        c = self.ex(e.operand)[0]
        if isinstance(e.op, ast.Not):
            return f"(!{c})", typ
        return f"({'-' if isinstance(e.op, ast.USub) else '+'}{c})", typ

    def _ex_BoolOp(self, e: Any, typ: str) -> tuple[str, str]:
        joiner = " && " if isinstance(e.op, ast.And) else " || "
        return "(" + joiner.join(self.ex(v)[0] for v in e.values) + ")", typ

    def _ex_Compare(self, e: Any, typ: str) -> tuple[str, str]:
        parts = []
        left = self.ex(e.left)[0]
        for cmp, comp in zip(e.ops, e.comparators, strict=True):
            right = self.ex(comp)[0]
            parts.append(f"({left} {_CMP[type(cmp)]} {right})")
            left = right
        return (parts[0] if len(parts) == 1 else "(" + " && ".join(parts) + ")"), typ

    def _ex_IfExp(self, e: Any, typ: str) -> tuple[str, str]:
        return (f"({self.cond(e.test)} ? {self.ex(e.body)[0]} : {self.ex(e.orelse)[0]})",
                typ)

    def _ex_Subscript(self, e: Any, typ: str) -> tuple[str, str]:
        if isinstance(e.value, ast.Attribute) and e.value.attr == "shape":
            return self.len_of(e.value.value), typ
        base = self.ex(e.value)[0]
        if isinstance(e.slice, ast.Slice):
            if e.slice.lower is None:
                return base, typ
            return f"({base} + {self.ex(e.slice.lower)[0]})", typ
        return f"{base}[{self.cond(e.slice)}]", typ

    def _ex_Call(self, e: Any, typ: str) -> tuple[str, str]:
        return self.call(e), typ

    def math(self, name: str) -> str:
        return name + ("f" if self.real == "float" else "")

    def call(self, e: ast.Call) -> str:
        f = self.f
        g = self.callee(f, e)
        if g is not None:
            args: list[str] = []
            for p, a in zip(g.params, e.args, strict=True):
                args.append(self.ex(a)[0])
                if p in g.needs_len:
                    args.append(self.len_of(a))
            return f"{g.cname}({', '.join(args)})"
        if isinstance(e.func, ast.Attribute):
            name = e.func.attr
            args = [self.ex(a)[0] for a in e.args]
            if name in _MATH_BOOL:
                return f"({_MATH_BOOL[name]}({args[0]}) != 0)"
            if name in ("ceil", "floor"):
                return f"((int64_t){self.math(_MATH[name])}({args[0]}))"
            return f"{self.math(_MATH[name])}({', '.join(args)})"
        assert isinstance(e.func, ast.Name)
        return self.builtin(e, e.func.id, [self.ex(a) for a in e.args])

    def builtin(self, e: ast.Call, name: str, parts: list[tuple[str, str]]) -> str:
        f = self.f
        if name == "abs":
            c, t = parts[0]
            if t in ("i", "b"):
                self.helpers.add("absi")
                return f"ik_absi({c})"
            return f"{self.math('fabs')}({c})"
        if name in ("min", "max"):
            t = self.ty(f, e, dict(f.env))
            kind = "i" if t == "i" else "d"
            self.helpers.add(name + kind)
            acc = parts[0][0]
            for c, _ in parts[1:]:
                acc = f"ik_{name}{kind}({acc}, {c})"
            return acc
        if name == "int":
            return f"((int64_t)({parts[0][0]}))"
        if name == "float":
            return f"(({C_REAL})({parts[0][0]}))"
        if name == "bool":
            return f"(({parts[0][0]}) != 0)"
        raise UnsupportedKernel(f"{f.where(e)}: call")  # pragma: no cover


def _check_loop_variable(f: _Fn, loop: ast.For, name: str) -> None:
    """Refuse a loop variable the body assigns, or that is read outside its loops.

    C's loop variable is the counter itself and ends at the bound; Python's is
    rebound from the range each turn and keeps its last value: only a variable
    used inside its loops and never assigned there means the same in both.
    """
    inside = {id(n) for n in ast.walk(loop)}
    for n in ast.walk(loop):
        if isinstance(n, ast.Name) and n.id == name and isinstance(n.ctx, ast.Store) \
                and n is not loop.target and not (isinstance(loop.target, ast.Tuple)
                                                  and n in loop.target.elts):
            raise UnsupportedKernel(f"{f.where(n)}: the loop assigns its variable {name!r}")
    loops = [n for n in ast.walk(f.node) if isinstance(n, ast.For) and name in {
        t.id for t in ast.walk(n.target) if isinstance(t, ast.Name)}]
    allowed = {id(n) for lp in loops for n in ast.walk(lp)} | inside
    for n in ast.walk(f.node):
        if isinstance(n, ast.Name) and n.id == name and id(n) not in allowed:
            raise UnsupportedKernel(f"{f.where(n)}: {name!r} is a loop variable used outside "
                                    "its loop")


def _package_path(file: str, module: str) -> str:
    """``file`` relative to the folder holding ``module``'s top package (no machine path)."""
    top = sys.modules.get(module.split(".", 1)[0])
    top_file = getattr(top, "__file__", None)
    if top_file:
        with contextlib.suppress(ValueError):
            return Path(file).resolve().relative_to(
                Path(top_file).resolve().parent.parent).as_posix()
    return Path(file).name


def _balanced(s: str) -> bool:
    depth = 0
    for ch in s:
        depth += ch == "("
        depth -= ch == ")"
        if depth < 0:
            return False
    return depth == 0


_HELPERS = {
    "absi": "static inline int64_t ik_absi(int64_t a) { return a < 0 ? -a : a; }",
    "mind": f"static inline {C_REAL} ik_mind({C_REAL} a, {C_REAL} b) {{ return b < a ? b : a; }}",
    "maxd": f"static inline {C_REAL} ik_maxd({C_REAL} a, {C_REAL} b) {{ return b > a ? b : a; }}",
    "mini": "static inline int64_t ik_mini(int64_t a, int64_t b) { return b < a ? b : a; }",
    "maxi": "static inline int64_t ik_maxi(int64_t a, int64_t b) { return b > a ? b : a; }",
}


def translate(entries: Sequence[Entry], real: str = "double") -> Translation:
    """Translate entry kernels and everything they call into C99.

    Parameters
    ----------
    entries : sequence of Entry
        The kernels called from outside, with their argument type codes.
    real : {"double", "float"}
        The C type of every real (the :data:`C_REAL` typedef is left to the
        including file; literals get an ``f`` suffix and ``math`` calls the
        ``f`` functions for ``"float"``).

    Returns
    -------
    Translation

    Raises
    ------
    UnsupportedKernel
        If a kernel uses Python outside the translated subset.
    """
    tr = _Translator(real)
    tr.run(entries)
    funcs = [tr.emit(tr.fns[q]) for q in tr.order]
    protos = [tr.signature(tr.fns[q]) + ";" for q in tr.order]
    parts: list[str] = []
    for n in sorted(tr.tuples):
        parts.append(f"typedef struct {{ {C_REAL} v[{n}]; }} ik_tuple{n};")
    ctype = {"i": "int64_t", "b": "int", "d": C_REAL}
    for name, (t, lit) in tr.consts.items():
        parts.append(f"static const {ctype[t]} {name} = {lit};")
    parts.extend(_HELPERS[h] for h in sorted(tr.helpers))
    parts.extend(protos)
    code = "\n".join(parts) + "\n\n" + "\n\n".join(funcs) + "\n"
    entry_q = [f"{e.kernel.py_func.__module__}.{e.kernel.py_func.__qualname__}" for e in entries]
    return Translation(
        code=code,
        names={q: tr.fns[q].cname for q in entry_q},
        needs_len={q: tuple(p for p in tr.fns[q].params if p in tr.fns[q].needs_len)
                   for q in entry_q},
        sources=tuple(tr.order),
    )
