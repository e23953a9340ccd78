"""Signal temporal logic: flight requirements and their robustness degree.

A requirement is a formula of discrete-time signal temporal logic (STL) over
the recorded signals of a run, for example::

    always[1, 50] (abs(phi - phi_ref) < 2 deg)
    always (altitude > 0.3)
    eventually[0, 3] always (abs(z - z_ref) < 5 cm)

Its *robustness degree* is a number: positive when the run meets the
requirement, by that margin; negative when it misses it, by that much. The
semantics are the standard quantitative ones (Donzé and Maler, 2010), on the
recorded instants, with the windows of the future operators cut at the end of
the run, as the offline monitors of ``rtamt`` define them (the tests check
this module against ``rtamt`` operator by operator):

==========================  ==============================================
``a < b``, ``a <= b``        ``b - a``
``a > b``, ``a >= b``        ``a - b``
``not f``                    ``-f``
``f and g``, ``f or g``      ``min``, ``max``
``f -> g``                   ``max(-f, g)``
``always[a, b] f``           min of ``f`` over ``[t + a, t + b]``
``eventually[a, b] f``       max of ``f`` over ``[t + a, t + b]``
``f until[a, b] g``          max over ``t'`` in ``[t + a, t + b]`` of
                             ``min(g(t'), min of f over [t, t'))``
==========================  ==============================================

An operator without an interval covers the rest of the run; an empty window
gives ``+inf`` (always) or ``-inf`` (eventually, until). The robustness of a
requirement is its value at the run's first instant.

Grammar (``#`` starts nothing: a formula is one line)::

    formula   := implies
    implies   := or ("->" implies)?
    or        := and (("or" | "|") and)*
    and       := until (("and" | "&") until)*
    until     := unary ("until" interval? unary)?
    unary     := ("not" | "!") unary | ("always" | "eventually") interval? unary
               | comparison | "(" formula ")"
    comparison:= expr ("<" | "<=" | ">" | ">=") expr
    expr      := term (("+" | "-") term)*
    term      := factor (("*" | "/") factor)*
    factor    := "-" factor | number unit? | signal | "abs(" expr ")" | "sqrt(" expr ")"
               | "(" expr ")"
    interval  := "[" time "," (time | "inf") "]"         time := number ("s" | "ms")?

Units after a number convert it to SI: ``deg``, ``rad``, ``m``, ``cm``, ``mm``,
``s``, ``ms``, ``N``, ``deg/s``, ``rad/s``, ``m/s``. Signals are in SI units
(angles in rad); which names exist is decided by the caller
(:mod:`iadrc.requirements`). This module is pure numpy: a batch of runs is
monitored at once, every operator a vectorised pass over the instants
(``until`` costs one pass per sample of its window).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["Formula", "STLSyntaxError", "parse", "robustness", "UNITS"]

#: Units a number may carry, and their factor to SI.
UNITS: Mapping[str, float] = {
    "deg/s": math.pi / 180.0, "rad/s": 1.0, "m/s": 1.0,
    "deg": math.pi / 180.0, "rad": 1.0, "m": 1.0, "cm": 0.01, "mm": 0.001,
    "s": 1.0, "ms": 0.001, "N": 1.0,
}
_TIME_UNITS = ("s", "ms")
_KEYWORDS = ("always", "eventually", "until", "not", "and", "or", "abs", "sqrt", "inf")
_FUNCTIONS = {"abs": np.abs, "sqrt": np.sqrt}

_TOKEN = re.compile(r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<unit>(?<=[\d.\s])(?:deg/s|rad/s|m/s)(?![\w.]))
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_]+)*)
  | (?P<op><=|>=|->|[<>()\[\],+\-*/!&|])
""", re.VERBOSE)


class STLSyntaxError(ValueError):
    """A formula that does not parse, or names an unknown signal.

    Attributes
    ----------
    position : int
        0-based character position in the formula where the problem is.
    """

    def __init__(self, message: str, position: int) -> None:
        super().__init__(f"at character {position + 1}: {message}")
        self.position = position


@dataclass(frozen=True)
class _Tok:
    kind: str
    text: str
    pos: int


def _tokens(text: str) -> list[_Tok]:
    out: list[_Tok] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise STLSyntaxError(f"unexpected character {text[pos]!r}", pos)
        kind = m.lastgroup or ""
        if kind != "space":
            out.append(_Tok(kind, m.group(), pos))
        pos = m.end()
    out.append(_Tok("end", "", len(text)))
    return out


# -- the syntax tree: expressions (values per instant) and formulas (robustness per instant)

@dataclass(frozen=True)
class _Num:
    value: float
    unit: str | None


@dataclass(frozen=True)
class _Sig:
    name: str
    pos: int


@dataclass(frozen=True)
class _Neg:
    arg: object


@dataclass(frozen=True)
class _Bin:
    op: str
    left: object
    right: object


@dataclass(frozen=True)
class _Fun:
    name: str
    arg: object


@dataclass(frozen=True)
class _Cmp:
    op: str
    left: object
    right: object


@dataclass(frozen=True)
class _Not:
    arg: object


@dataclass(frozen=True)
class _Logic:
    op: str            # "and" | "or" | "->"
    left: object
    right: object


@dataclass(frozen=True)
class _Temporal:
    op: str            # "always" | "eventually"
    lo: float
    hi: float          # inf: to the end of the run
    arg: object


@dataclass(frozen=True)
class _Until:
    lo: float
    hi: float
    left: object
    right: object


@dataclass(frozen=True)
class Formula:
    """A parsed requirement.

    Attributes
    ----------
    text : str
        The formula as written.
    signals : tuple of str
        The signal names it reads, in order of first use.
    unit : str or None
        The unit of its robustness when every number of its comparisons
        carries the same unit (e.g. ``"deg"``), else None (SI units).
    horizon : float
        The latest instant after the start that its value depends on, s
        (``inf`` when an operator runs to the end).
    """

    text: str
    tree: object
    signals: tuple[str, ...]
    unit: str | None
    horizon: float


#: Deepest nesting of a formula (operators and parentheses).
MAX_DEPTH = 64


class _Parser:
    def __init__(self, text: str) -> None:
        self.text = text
        self.toks = _tokens(text)
        self.i = 0
        self.depth = 0
        self.signals: list[str] = []
        self.units: set[str | None] = set()

    # token helpers
    def peek(self, k: int = 0) -> _Tok:
        return self.toks[min(self.i + k, len(self.toks) - 1)]

    def take(self) -> _Tok:
        t = self.toks[self.i]
        self.i = min(self.i + 1, len(self.toks) - 1)
        return t

    def at(self, *texts: str) -> bool:
        t = self.peek()
        return t.kind in ("op", "name") and t.text in texts

    def expect(self, text: str, what: str) -> _Tok:
        if not self.at(text):
            t = self.peek()
            found = "the end of the formula" if t.kind == "end" else repr(t.text)
            raise STLSyntaxError(f"expected {what}, found {found}", t.pos)
        return self.take()

    def fail(self, what: str) -> STLSyntaxError:
        t = self.peek()
        found = "the end of the formula" if t.kind == "end" else repr(t.text)
        return STLSyntaxError(f"expected {what}, found {found}", t.pos)

    # formulas
    def formula(self) -> object:
        left = self.or_()
        if self.at("->"):
            self.take()
            return _Logic("->", left, self.formula())
        return left

    def or_(self) -> object:
        left = self.and_()
        while self.at("or", "|"):
            self.take()
            left = _Logic("or", left, self.and_())
        return left

    def and_(self) -> object:
        left = self.until()
        while self.at("and", "&"):
            self.take()
            left = _Logic("and", left, self.until())
        return left

    def until(self) -> object:
        left = self.unary()
        if self.at("until"):
            self.take()
            lo, hi = self.interval()
            return _Until(lo, hi, left, self.unary())
        return left

    def nest(self) -> None:
        """One level deeper; a formula nested past MAX_DEPTH is refused at that token."""
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise STLSyntaxError(f"nested more than {MAX_DEPTH} levels deep", self.peek().pos)

    def unary(self) -> object:
        self.nest()
        try:
            return self._unary()
        finally:
            self.depth -= 1

    def _unary(self) -> object:
        if self.at("not", "!"):
            self.take()
            return _Not(self.unary())
        if self.at("always", "eventually"):
            op = self.take().text
            lo, hi = self.interval()
            return _Temporal(op, lo, hi, self.unary())
        if self.at("("):
            # a parenthesised formula, or a comparison whose left side starts with "("
            start = self.i
            try:
                return self.comparison()
            except STLSyntaxError:
                self.i = start
            self.take()
            inner = self.formula()
            self.expect(")", "')' closing the formula")
            return inner
        return self.comparison()

    def comparison(self) -> object:
        left = self.expr()
        if not self.at("<", "<=", ">", ">="):
            raise self.fail("a comparison (<, <=, > or >=)")
        op = self.take().text
        return _Cmp(op, left, self.expr())

    def interval(self) -> tuple[float, float]:
        if not self.at("["):
            return 0.0, math.inf
        open_ = self.take()
        lo = self.time(allow_inf=False)
        self.expect(",", "',' between the interval's bounds")
        hi = self.time(allow_inf=True)
        self.expect("]", "']' closing the interval")
        if not hi >= lo:
            raise STLSyntaxError(f"the interval's end {hi:g} s is before its start {lo:g} s",
                                 open_.pos)
        return lo, hi

    def time(self, allow_inf: bool) -> float:
        t = self.peek()
        if allow_inf and t.kind == "name" and t.text == "inf":
            self.take()
            return math.inf
        if t.kind != "number":
            raise self.fail("a time in s (a number, 'ms' or 's' after it)"
                            + (" or inf" if allow_inf else ""))
        self.take()
        value = float(t.text)
        if not math.isfinite(value):
            raise STLSyntaxError(f"a time of {t.text} s is not finite (inf is written inf)",
                                 t.pos)
        u = self.peek()
        if u.kind == "name" and u.text in UNITS:
            if u.text not in _TIME_UNITS:
                raise STLSyntaxError(f"a time takes s or ms, not {u.text!r}", u.pos)
            self.take()
            value *= UNITS[u.text]
        return value

    # expressions
    def expr(self) -> object:
        left = self.term()
        while self.at("+", "-"):
            op = self.take().text
            left = _Bin(op, left, self.term())
        return left

    def term(self) -> object:
        left = self.factor()
        while self.at("*", "/"):
            op = self.take().text
            left = _Bin(op, left, self.factor())
        return left

    def factor(self) -> object:
        self.nest()
        try:
            return self._factor()
        finally:
            self.depth -= 1

    def _factor(self) -> object:
        t = self.peek()
        if self.at("-"):
            self.take()
            return _Neg(self.factor())
        if t.kind == "number":
            self.take()
            if not math.isfinite(float(t.text)):
                raise STLSyntaxError(f"the number {t.text} is not finite", t.pos)
            u = self.peek()
            if u.kind in ("name", "unit") and u.text in UNITS:
                self.take()
                self.units.add(u.text)
                return _Num(float(t.text) * UNITS[u.text], u.text)
            self.units.add(None)
            return _Num(float(t.text), None)
        if t.kind == "name" and t.text in _FUNCTIONS:
            self.take()
            self.expect("(", f"'(' after {t.text}")
            arg = self.expr()
            self.expect(")", f"')' closing {t.text}(")
            return _Fun(t.text, arg)
        if t.kind == "name" and t.text not in _KEYWORDS and self.peek(1).text == "(":
            raise STLSyntaxError(f"unknown function {t.text!r}; the functions are "
                                 f"{', '.join(_FUNCTIONS)}", t.pos)
        if t.kind == "name" and t.text not in _KEYWORDS:
            self.take()
            if t.text not in self.signals:
                self.signals.append(t.text)
            return _Sig(t.text, t.pos)
        if self.at("("):
            self.take()
            inner = self.expr()
            self.expect(")", "')'")
            return inner
        raise self.fail("a number, a signal, abs( or sqrt(")


def parse(text: str, signals: Callable[[str], bool] | None = None,
          known: str = "") -> Formula:
    """Parse a requirement.

    Parameters
    ----------
    text : str
        The formula (grammar in the module docstring).
    signals : callable, optional
        ``signals(name)`` is True for a signal name that exists; an unknown
        one is a syntax error at its position.
    known : str
        The names that exist, for the message of an unknown one.

    Returns
    -------
    Formula

    Raises
    ------
    STLSyntaxError
        Naming the character position of the problem.
    """
    if not isinstance(text, str) or not text.strip():
        raise STLSyntaxError("a requirement is a non-empty formula", 0)
    p = _Parser(text)
    tree = p.formula()
    end = p.peek()
    if end.kind != "end":
        raise STLSyntaxError(f"unexpected {end.text!r} after a complete formula", end.pos)
    if signals is not None:
        for node in _walk(tree):
            if isinstance(node, _Sig) and not signals(node.name):
                raise STLSyntaxError(f"unknown signal {node.name!r}"
                                     + (f"; known: {known}" if known else ""), node.pos)
    units = p.units - {None} if p.units != {None} else set()
    unit = next(iter(units)) if len(units) == 1 and None not in p.units else None
    if unit in ("s", "ms", "m", "rad", "N", "rad/s", "m/s"):
        unit = None          # already SI (ms: a time, shown in s)
    return Formula(text, tree, tuple(p.signals), unit, _horizon(tree))


def _walk(node: object):
    yield node
    for attr in ("arg", "left", "right"):
        child = getattr(node, attr, None)
        if child is not None:
            yield from _walk(child)


def _horizon(node: object) -> float:
    if isinstance(node, _Temporal):
        return node.hi + _horizon(node.arg)
    if isinstance(node, _Until):
        return node.hi + max(_horizon(node.left), _horizon(node.right))
    kids = [getattr(node, a) for a in ("arg", "left", "right") if hasattr(node, a)]
    return max((_horizon(k) for k in kids if not isinstance(k, float | str)), default=0.0)


# -- semantics

def _window(lo: float, hi: float, dt: float, n: int) -> tuple[int, int]:
    """Sample offsets ``[a, b]`` of the instants in ``[t + lo, t + hi]`` (b may be < a)."""
    a = int(math.ceil(lo / dt - 1e-9))
    b = n - 1 if math.isinf(hi) else int(math.floor(hi / dt + 1e-9))
    return a, min(b, n - 1)


def _slide(x: np.ndarray, a: int, b: int, op: str) -> np.ndarray:
    """``out[:, i] = op(x[:, i + a : i + b + 1])`` cut at the end; empty: the op's identity."""
    n = x.shape[1]
    fill = np.inf if op == "min" else -np.inf
    out = np.full_like(x, fill)
    if b < a or a >= n:
        return out
    red = np.minimum if op == "min" else np.maximum
    w = b - a + 1
    # van Herk / Gil-Werman: prefix and suffix reductions over blocks of w samples
    pad = (-(n - a)) % w + w
    y = np.concatenate([x[:, a:], np.full((x.shape[0], pad), fill)], axis=1)
    m = y.shape[1] // w
    blocks = y.reshape(x.shape[0], m, w)
    pre = red.accumulate(blocks, axis=2).reshape(x.shape[0], -1)
    suf = red.accumulate(blocks[:, :, ::-1], axis=2)[:, :, ::-1].reshape(x.shape[0], -1)
    k = n - a                      # instants with a non-empty window
    out[:, :k] = red(suf[:, :k], pre[:, w - 1:w - 1 + k])
    return out


def _value(node: object, env: Callable[[str], np.ndarray], shape: tuple[int, int]
           ) -> np.ndarray:
    if isinstance(node, _Num):
        return np.full(shape, node.value)
    if isinstance(node, _Sig):
        return np.broadcast_to(np.asarray(env(node.name), dtype=np.float64), shape)
    if isinstance(node, _Neg):
        return -_value(node.arg, env, shape)
    if isinstance(node, _Fun):
        with np.errstate(invalid="ignore"):
            return _FUNCTIONS[node.name](_value(node.arg, env, shape))
    assert isinstance(node, _Bin)
    a, b = _value(node.left, env, shape), _value(node.right, env, shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        return {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide}[node.op](a, b)


def _rob(node: object, env: Callable[[str], np.ndarray], shape: tuple[int, int],
         dt: float) -> np.ndarray:
    if isinstance(node, _Cmp):
        a, b = _value(node.left, env, shape), _value(node.right, env, shape)
        return b - a if node.op in ("<", "<=") else a - b
    if isinstance(node, _Not):
        return -_rob(node.arg, env, shape, dt)
    if isinstance(node, _Logic):
        f, g = _rob(node.left, env, shape, dt), _rob(node.right, env, shape, dt)
        if node.op == "and":
            return np.minimum(f, g)
        if node.op == "or":
            return np.maximum(f, g)
        return np.maximum(-f, g)
    if isinstance(node, _Temporal):
        wa, wb = _window(node.lo, node.hi, dt, shape[1])
        return _slide(_rob(node.arg, env, shape, dt), wa, wb,
                      "min" if node.op == "always" else "max")
    assert isinstance(node, _Until)
    return _until(_rob(node.left, env, shape, dt), _rob(node.right, env, shape, dt),
                  *_window(node.lo, node.hi, dt, shape[1]))


def _until(f: np.ndarray, g: np.ndarray, a: int, b: int) -> np.ndarray:
    """``f until g`` over sample offsets ``[a, b]`` (rtamt's: f held on ``[t, t')``)."""
    shape = f.shape
    n = shape[1]
    if b == n - 1 and a < n:
        # to the end of the run: the backward recursion U[i] = max(g[i], min(f[i], U[i+1]))
        # (one pass), shifted by a with f held over the first a samples
        u = np.full(shape, -np.inf)
        nxt = np.full(shape[0], -np.inf)
        for i in range(n - 1, -1, -1):
            nxt = np.maximum(g[:, i], np.minimum(f[:, i], nxt))
            u[:, i] = nxt
        if a == 0:
            return u
        out = np.full(shape, -np.inf)
        out[:, :n - a] = np.minimum(_slide(f, 0, a - 1, "min")[:, :n - a], u[:, a:])
        return out
    out = np.full(shape, -np.inf)
    held = np.full(shape, np.inf)           # min of f over [i, i + d)
    for d in range(0, max(b, -1) + 1):
        if d >= n:
            break
        if d >= a:
            cand = np.full(shape, -np.inf)
            cand[:, :n - d] = np.minimum(g[:, d:], held[:, :n - d])
            out = np.maximum(out, cand)
        held[:, :n - d] = np.minimum(held[:, :n - d], f[:, d:])
    return out


def robustness(formula: Formula, env: Callable[[str], np.ndarray], n_runs: int,
               n_instants: int, dt: float, at_all: bool = False) -> np.ndarray:
    """Robustness degree of a formula on a batch of runs.

    Parameters
    ----------
    formula : Formula
        From :func:`parse`.
    env : callable
        ``env(name)`` gives the signal ``name``, shape (n_runs, n_instants)
        (or broadcastable to it), SI units, sampled every ``dt``.
    n_runs, n_instants : int
        The batch's shape.
    dt : float
        The sample period of the signals, s (> 0).
    at_all : bool
        False: the robustness at the first instant, shape (n_runs,); True: at
        every instant, shape (n_runs, n_instants).

    Returns
    -------
    numpy.ndarray
        Positive where the formula holds (by that margin), negative where it
        fails; in the formula's SI units.
    """
    if not dt > 0:
        raise ValueError(f"dt = {dt!r}: the sample period must be positive")
    r = _rob(formula.tree, env, (n_runs, n_instants), float(dt))
    return r if at_all else r[:, 0].copy()
