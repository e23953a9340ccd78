"""The STL monitor (iadrc.stl) against rtamt's offline discrete-time monitor, closed forms
and its error positions."""

import logging
import math

import numpy as np
import pytest

from iadrc.stl import STLSyntaxError, parse, robustness

rtamt = pytest.importorskip("rtamt")  # in the test extra: never skipped in CI

DT = 0.1


def _ours(text, signals, at_all=True):
    f = parse(text)
    n = next(iter(signals.values())).shape[0]
    return robustness(f, lambda s: signals[s][None, :], 1, n, DT, at_all=at_all)[0]


def _rtamt(text, signals):
    logging.disable(logging.WARNING)           # rtamt logs implicit declarations
    try:
        spec = rtamt.StlDiscreteTimeSpecification()
        for name in signals:
            spec.declare_var(name, "float")
        spec.declare_var("out", "float")
        spec.set_sampling_period(int(round(DT * 1000)), "ms", 0.1)
        spec.spec = "out = " + text.replace(", ", ":")
        spec.parse()
        n = next(iter(signals.values())).shape[0]
        data = {"time": [i * DT for i in range(n)], **{k: v.tolist() for k, v in signals.items()}}
        return np.array([v for _, v in spec.evaluate(data)])
    finally:
        logging.disable(logging.NOTSET)


def _interval(rng):
    if rng.random() < 0.3:
        return ""
    a = int(rng.integers(0, 8))
    b = a + int(rng.integers(0, 10))
    return f"[{a * DT:.1f}, {b * DT:.1f}]"


def _atom(rng):
    c = float(np.round(rng.normal(), 2))
    return str(rng.choice([f"x < {c}", f"y > {c}", f"abs(x - y) <= {abs(c)}",
                           f"x + 2 * y >= {c}", f"x * y < {c}"]))


def _formula(rng, depth):
    """A random, fully parenthesised formula (so no precedence rule is at stake)."""
    if depth == 0:
        return _atom(rng)
    k = int(rng.integers(0, 8))
    f = _formula(rng, depth - 1)
    if k == 0:
        return f"not ({f})"
    if k in (1, 2):
        op = ["and", "or", "->"][int(rng.integers(0, 3))]
        return f"({f}) {op} ({_formula(rng, depth - 1)})"
    if k in (3, 4):
        return f"always{_interval(rng)} ({f})"
    if k in (5, 6):
        return f"eventually{_interval(rng)} ({f})"
    return f"({f}) until{_interval(rng)} ({_formula(rng, depth - 1)})"


@pytest.mark.parametrize("seed", range(12))
def test_robustness_at_every_instant_is_rtamts(seed):
    """Random formulas over random signals: the robustness at every instant equals rtamt's
    offline discrete-time monitor's (its windows cut at the end of the trace, empty windows
    +inf for always and -inf for eventually and until)."""
    rng = np.random.default_rng(seed)
    for _ in range(12):
        n = int(rng.integers(5, 40))
        sig = {"x": rng.normal(size=n), "y": rng.normal(size=n)}
        text = _formula(rng, int(rng.integers(1, 4)))
        ours, ref = _ours(text, sig), _rtamt(text, sig)
        assert ours.shape == ref.shape
        assert np.array_equal(np.isinf(ours), np.isinf(ref)), text
        fin = np.isfinite(ref)
        assert np.allclose(ours[fin], ref[fin], rtol=0, atol=1e-12), text
        assert np.array_equal(np.sign(ours[~fin]), np.sign(ref[~fin])), text


def test_each_operator_is_rtamts_on_a_long_signal():
    """Every operator alone, on 600 samples with long windows (the block algorithm of the
    sliding min/max over many blocks)."""
    t = np.arange(600) * DT
    sig = {"x": np.sin(0.7 * t) + 0.3 * np.cos(3.1 * t), "y": np.cos(0.4 * t)}
    for text in ["always[0.5, 7.3] (x < 0.9)", "eventually[2.0, 20.0] (x > 1.1)",
                 "always (x < 1.25)", "eventually (y > 0.99)",
                 "(x < 0.8) until[0.0, 4.0] (y > 0.5)", "(x > -1.0) until (y < -0.9)",
                 "always[0.0, 3.0] (eventually[0.0, 2.0] (x > 0.5))",
                 "(always (x < 2.0)) -> (eventually[1.0, 2.0] (y > 0.0))"]:
        ours, ref = _ours(text, sig), _rtamt(text, sig)
        fin = np.isfinite(ref)
        assert np.array_equal(np.isinf(ours), ~fin), text
        assert np.allclose(ours[fin], ref[fin], rtol=0, atol=1e-12), text


def test_closed_forms():
    """Hand results: a first-order rise to 1 m, and a settling requirement on it."""
    t = np.arange(0, 10.0 + DT / 2, DT)
    z = 1.0 - np.exp(-t)
    sig = {"z": z, "z_ref": np.ones_like(t)}
    # always (z < 1.2): 1.2 - max z
    assert _ours("always (z < 1.2)", sig, at_all=False) == pytest.approx(1.2 - z.max(), abs=1e-15)
    # within 5 cm by 3 s and staying there: the error exp(-s) falls through 0.05 at 3.0 s,
    # so the best t' in [0, 3] is 3 s and the margin is 0.05 - exp(-3)
    got = _ours("eventually[0, 3] always (abs(z - z_ref) < 5 cm)", sig, at_all=False)
    assert got == pytest.approx(0.05 - math.exp(-3.0), abs=1e-12)
    assert got > 0
    # by 2 s: missed, by exp(-2) - 0.05
    got = _ours("eventually[0, 2] always (abs(z - z_ref) < 5 cm)", sig, at_all=False)
    assert got == pytest.approx(0.05 - math.exp(-2.0), abs=1e-12)
    # units: 2 deg is 2 pi / 180 rad; the formula's unit is named
    f = parse("always (abs(phi) < 2 deg)")
    assert f.unit == "deg"
    assert parse("always (z > 0.3)").unit is None
    assert parse("eventually[0, 500 ms] (z > 30 cm)").horizon == pytest.approx(0.5)
    rho = robustness(f, lambda s: np.zeros((1, 5)), 1, 5, DT)
    assert rho[0] == pytest.approx(math.radians(2.0), rel=1e-15)


def test_a_batch_is_its_runs_alone():
    """Runs are monitored independently: a batch gives each run's own robustness."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=(5, 50))
    f = parse("eventually[0.2, 1.5] (always[0, 0.4] (x < 0.5))")
    batch = robustness(f, lambda s: x, 5, 50, DT)
    alone = [robustness(f, lambda s, i=i: x[i:i + 1], 1, 50, DT)[0] for i in range(5)]
    assert np.array_equal(batch, alone)


@pytest.mark.parametrize(("text", "position", "words"), [
    ("always[1, 50] (abs(phi - phi_ref) < 2 deg", 42, "')' closing the formula"),
    ("phi < ", 7, "a number, a signal"),
    ("always[2, 1] (phi < 1)", 7, "before its start"),
    ("phi << 1", 6, "a number, a signal"),
    ("foo(phi) < 1", 1, "unknown function 'foo'"),
    ("phi $ 1", 5, "unexpected character '$'"),
    ("always[1 deg, 2] (phi < 1)", 10, "s or ms, not 'deg'"),
    ("phi < 1 phi", 9, "after a complete formula"),
    ("always (rol < 1)", 9, "unknown signal 'rol'"),
])
def test_a_bad_formula_names_the_position(text, position, words):
    with pytest.raises(STLSyntaxError, match=f"at character {position}: ") as info:
        parse(text, signals=lambda s: s in ("phi", "phi_ref"))
    assert words in str(info.value)
    assert info.value.position == position - 1


def test_parenthesised_expressions_units_and_limits():
    """A comparison may start with a parenthesised expression; rates take their units; a
    formula nested too deep or with a non-finite bound is a syntax error, not a crash."""
    sig = {"x": np.array([0.2, 0.4, 0.9]), "y": np.array([0.1, 0.1, 0.1])}
    assert _ours("(x + y) < 1", sig, at_all=False) == pytest.approx(1 - 0.3)
    assert _ours("((x + y) < 1) and (y > 0)", sig, at_all=False) == pytest.approx(0.1)
    f = parse("always (abs(p) < 30 deg/s)")
    assert f.unit == "deg/s"
    rho = robustness(f, lambda s: np.zeros((1, 3)), 1, 3, DT)
    assert rho[0] == pytest.approx(math.radians(30.0))
    assert parse("always (abs(z - z_ref) < 5 cm)").unit == "cm"
    with pytest.raises(STLSyntaxError, match="nested more than 64 levels"):
        parse("-" * 600 + "x < 1")
    with pytest.raises(STLSyntaxError, match="nested more than 64 levels"):
        parse("not " * 400 + "(x < 1)")
    with pytest.raises(STLSyntaxError, match="not finite"):
        parse("always[1e400, inf] (x < 1)")
    with pytest.raises(STLSyntaxError, match="not finite"):
        parse("x < 1e999")
