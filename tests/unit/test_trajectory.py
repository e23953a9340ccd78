"""Trajectories: continuity at waypoints, limits, optimality, closed forms, CSV files, schema."""

from __future__ import annotations

import copy
import math
import re

import numpy as np
import pytest
from scipy.interpolate import make_interp_spline
from scipy.linalg import null_space

from iadrc import ConfigError
from iadrc.scenarios import Scenario, load_scenario
from iadrc.trajectory import (
    Circle,
    FigureEight,
    Helix,
    PolynomialTrajectory,
    read_csv,
    waypoint_trajectory,
)

POINTS = np.array([[0.0, 0.0, 1.0], [2.0, 0.0, 1.5], [2.5, 2.0, 2.0], [0.0, 2.5, 1.0],
                   [-1.0, 0.5, 1.2], [0.0, 0.0, 1.0]])
METHODS = {"min-jerk": 3, "min-snap": 4}
VMAX, AMAX = 2.0, 3.0


@pytest.fixture(scope="module", params=list(METHODS))
def traj(request) -> PolynomialTrajectory:
    return waypoint_trajectory(POINTS, VMAX, AMAX, request.param, start=1.0)


def _scale(tr, order: int) -> float:
    t = np.linspace(tr.knots[0], tr.knots[-1], 20001)
    return max(1.0, float(np.abs(tr.evaluate(t, order)).max()))


# ---------------------------------------------------------------------------
# waypoints: continuity, interpolation, rest, limits
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("order", [0, 1, 2, 3, 4])
def test_derivatives_are_continuous_at_every_interior_waypoint(traj, order):
    # position to snap: C4 for the minimum jerk (quintic), C6 for the minimum snap; the
    # one-sided limits by linear extrapolation from each side (error O(eps^2))
    eps = 1e-6
    scale = _scale(traj, order)
    for tk in traj.knots[1:-1]:
        f = {d: traj.evaluate(tk + d, order)[0] for d in (-2 * eps, -eps, eps, 2 * eps)}
        left, right = 2 * f[-eps] - f[-2 * eps], 2 * f[eps] - f[2 * eps]
        assert np.all(np.abs(left - right) <= 1e-9 * scale), (tk, order, left - right)


def test_the_trajectory_passes_through_every_waypoint_at_its_knot(traj):
    got = traj.evaluate(traj.knots)[:, :3]
    np.testing.assert_allclose(got, POINTS, rtol=1e-9, atol=1e-9)
    assert traj.knots[0] == 1.0
    assert np.all(np.diff(traj.knots) > 0)


def test_rest_at_both_ends_and_held_outside(traj):
    n = traj.n
    for tk in (traj.knots[0], traj.knots[-1]):
        for k in range(1, n):       # velocity, acceleration (and jerk for the snap)
            assert np.abs(traj.evaluate(tk, k)).max() <= 1e-9 * _scale(traj, k), (tk, k)
    before, after = traj.evaluate([0.0, 0.5]), traj.evaluate([traj.end + 1.0, 1e3])
    np.testing.assert_allclose(before[:, :3], [POINTS[0]] * 2, atol=1e-12)
    np.testing.assert_allclose(after[:, :3], [POINTS[-1]] * 2, atol=1e-12)
    for k in range(1, 5):
        assert not np.any(traj.evaluate([0.0, traj.end + 1.0], k))


def test_speed_and_acceleration_limits_hold_on_a_dense_grid_and_one_is_reached(traj):
    t = np.linspace(0.0, traj.end + 1.0, 200001)
    v = np.linalg.norm(traj.evaluate(t, 1)[:, :3], axis=1)
    a = np.linalg.norm(traj.evaluate(t, 2)[:, :3], axis=1)
    assert v.max() <= VMAX * (1 + 1e-9)
    assert a.max() <= AMAX * (1 + 1e-9)
    # the allocation is not needlessly slow: one limit is reached (to the grid)
    assert max(v.max() / VMAX, a.max() / AMAX) > 0.999
    assert traj.peak(1) == pytest.approx(v.max(), rel=1e-6)
    assert traj.peak(2) == pytest.approx(a.max(), rel=1e-6)


def test_a_short_hop_is_limited_by_the_acceleration_and_a_long_leg_by_the_speed():
    hop = waypoint_trajectory([[0, 0, 1], [0.1, 0, 1]], VMAX, AMAX, "min-snap")
    leg = waypoint_trajectory([[0, 0, 1], [50.0, 0, 1]], VMAX, AMAX, "min-snap")
    assert hop.peak(2) == pytest.approx(AMAX, rel=1e-6)
    assert hop.peak(1) < VMAX
    assert leg.peak(1) == pytest.approx(VMAX, rel=1e-6)
    assert leg.peak(2) < AMAX


@pytest.mark.parametrize("method", list(METHODS))
def test_equals_the_interpolating_b_spline_of_degree_2n_minus_1(method):
    """Independent check: scipy's B-spline with the waypoints as knots and rest ends."""
    tr = waypoint_trajectory(POINTS, VMAX, AMAX, method)
    n = METHODS[method]
    bc = [(k, np.zeros(3)) for k in range(1, n)]
    sp = make_interp_spline(tr.knots, POINTS, k=2 * n - 1, bc_type=(bc, bc))
    t = np.linspace(0.0, tr.end, 3001)
    for k in range(5):
        want = sp(t, k)
        np.testing.assert_allclose(tr.evaluate(t, k)[:, :3], want, rtol=0,
                                   atol=1e-9 * max(1.0, np.abs(want).max()))


def _fd_check(tr, t: np.ndarray, orders=(1, 2, 3, 4), rtol=1e-5) -> None:
    """The k-th derivative against central differences of the (k-1)-th."""
    h = 1e-5
    for k in orders:
        fd = (tr.evaluate(t + h, k - 1) - tr.evaluate(t - h, k - 1)) / (2 * h)
        got = tr.evaluate(t, k)
        scale = max(1.0, np.abs(got).max())
        np.testing.assert_allclose(got, fd, rtol=0, atol=rtol * scale, err_msg=f"order {k}")


def test_derivatives_agree_with_finite_differences_of_the_position(traj):
    t = np.linspace(traj.knots[0] + 0.01, traj.end - 0.01, 777)
    t = t[np.min(np.abs(t[:, None] - traj.knots[None, :]), axis=1) > 1e-3]  # off the knots
    _fd_check(traj, t)


def test_a_heading_column_follows_the_same_segments():
    pts = np.c_[POINTS, np.radians([0, 90, 180, 90, 45, 0])]
    tr = waypoint_trajectory(pts, VMAX, AMAX, "min-snap")
    assert tr.channels == ("x", "y", "z", "psi")
    np.testing.assert_allclose(tr.evaluate(tr.knots), pts, atol=1e-9)
    np.testing.assert_allclose(tr.durations, waypoint_trajectory(POINTS, VMAX, AMAX).durations)


# ---------------------------------------------------------------------------
# optimality
# ---------------------------------------------------------------------------
def test_one_min_jerk_segment_between_rest_states_is_the_classic_quintic():
    L, T = 3.0, 2.5
    tr = PolynomialTrajectory([[0, 0, 1], [L, 0, 1]], [T], "min-jerk")
    t = np.linspace(0, T, 501)
    s = t / T
    np.testing.assert_allclose(tr.evaluate(t)[:, 0], L * (10 * s**3 - 15 * s**4 + 6 * s**5),
                               atol=1e-12)
    np.testing.assert_allclose(tr.evaluate(t, 1)[:, 0], L / T * (30 * s**2 - 60 * s**3
                                                                 + 30 * s**4), atol=1e-12)
    np.testing.assert_allclose(tr.evaluate(t)[:, 2], 1.0, atol=1e-12)


def test_one_min_snap_segment_between_rest_states_is_the_classic_septic():
    L, T = -2.0, 1.5
    tr = PolynomialTrajectory([[0, 0, 0], [0, L, 0]], [T], "min-snap")
    s = np.linspace(0, 1, 301)
    np.testing.assert_allclose(tr.evaluate(s * T)[:, 1],
                               L * (35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7), atol=1e-12)


def _cost_and_constraints(points: np.ndarray, T: np.ndarray, n: int):
    """Independent of the solver: the QP of integral (d^n x/dt^n)^2 over one column."""
    M, m = T.shape[0], 2 * n
    xg, wg = np.polynomial.legendre.leggauss(m)       # exact for degree <= 2m - 1
    sg, wg = 0.5 * (xg + 1.0), 0.5 * wg

    def dpow(k: int, s: np.ndarray) -> np.ndarray:   # d^k/ds^k of s^j, rows s, columns j
        return np.array([[math.perm(j, k) * si ** (j - k) if j >= k else 0.0
                          for j in range(m)] for si in np.atleast_1d(s)])

    D = dpow(n, sg)
    H = np.zeros((M * m, M * m))
    for i in range(M):
        blk = (D.T * wg) @ D / T[i] ** (2 * n - 1)
        H[i * m:(i + 1) * m, i * m:(i + 1) * m] = blk
    rows, rhs = [], []

    def row(entries):
        r = np.zeros(M * m)
        for (i, vec) in entries:
            r[i * m:(i + 1) * m] += vec
        return r

    for i in range(M):
        rows += [row([(i, dpow(0, 0.0)[0])]), row([(i, dpow(0, 1.0)[0])])]
        rhs += [points[i], points[i + 1]]
    for k in range(1, n):
        rows += [row([(0, dpow(k, 0.0)[0])]), row([(M - 1, dpow(k, 1.0)[0])])]
        rhs += [0.0, 0.0]
        for i in range(1, M):
            rows.append(row([(i - 1, dpow(k, 1.0)[0] / T[i - 1] ** k),
                             (i, -dpow(k, 0.0)[0] / T[i] ** k)]))
            rhs.append(0.0)
    return H, np.array(rows), np.array(rhs)


@pytest.mark.parametrize("method", list(METHODS))
def test_no_feasible_perturbation_lowers_the_integral_of_the_squared_derivative(method):
    n = METHODS[method]
    tr = waypoint_trajectory(POINTS, VMAX, AMAX, method)
    H, A, b = _cost_and_constraints(POINTS[:, 0], tr.durations, n)
    c = tr.coefficients[:, :, 0].ravel()
    np.testing.assert_allclose(A @ c, b, atol=1e-9)            # feasible
    N = null_space(A)
    assert N.shape[1] > 0
    cost = c @ H @ c
    grad = 2 * H @ c
    assert np.abs(N.T @ grad).max() <= 1e-7 * max(1.0, np.abs(grad).max())   # stationary
    rng = np.random.default_rng(0)
    for scale in (1e-3, 1e-1, 10.0):
        for _ in range(20):
            d = N @ rng.normal(size=N.shape[1]) * scale
            assert (c + d) @ H @ (c + d) >= cost * (1 - 1e-12)


# ---------------------------------------------------------------------------
# closed-form shapes
# ---------------------------------------------------------------------------
T_GRID = np.linspace(0.0, 30.0, 1201)


def test_circle_matches_its_closed_form_derivatives():
    r, P, cx, cy, h = 2.0, 8.0, 1.0, -0.5, 1.2
    tr = Circle(r, P, centre=(cx, cy), height=h)
    w, t = 2 * math.pi / P, T_GRID
    c, s = np.cos(w * t), np.sin(w * t)
    want = [
        np.c_[cx + r * c, cy + r * s, np.full_like(t, h), 0 * t],
        np.c_[-r * w * s, r * w * c, 0 * t, 0 * t],
        np.c_[-r * w**2 * c, -r * w**2 * s, 0 * t, 0 * t],
        np.c_[r * w**3 * s, -r * w**3 * c, 0 * t, 0 * t],
        np.c_[r * w**4 * c, r * w**4 * s, 0 * t, 0 * t],
    ]
    for k in range(5):
        np.testing.assert_allclose(tr.evaluate(t, k), want[k], atol=1e-12, err_msg=str(k))
    assert tr.channels == ("x", "y", "z")
    assert tr.peak_speed == pytest.approx(r * w)


def test_helix_matches_its_closed_form_derivatives_and_heading():
    r, P, climb = 2.0, 20.0, 0.1
    tr = Helix(r, P, height=1.0, climb_rate=climb, psi=math.radians(30.0))
    w, t = 2 * math.pi / P, T_GRID
    c, s = np.cos(w * t), np.sin(w * t)
    np.testing.assert_allclose(tr.evaluate(t), np.c_[r * c, r * s, 1.0 + climb * t,
                                                     np.full_like(t, math.radians(30.0))],
                               atol=1e-12)
    np.testing.assert_allclose(tr.evaluate(t, 1), np.c_[-r * w * s, r * w * c,
                                                        np.full_like(t, climb), 0 * t],
                               atol=1e-12)
    np.testing.assert_allclose(tr.evaluate(t, 2), np.c_[-r * w**2 * c, -r * w**2 * s,
                                                        0 * t, 0 * t], atol=1e-12)
    np.testing.assert_allclose(tr.evaluate(t, 3), np.c_[r * w**3 * s, -r * w**3 * c,
                                                        0 * t, 0 * t], atol=1e-12)
    assert tr.channels == ("x", "y", "z", "psi")
    assert tr.peak_speed == pytest.approx(math.hypot(r * w, climb))
    assert Circle.period_for(r, tr.peak_speed, climb) == pytest.approx(P)


def test_figure_eight_matches_its_closed_form_derivatives_and_peak_speed():
    a, P = 3.0, 12.0
    tr = FigureEight(a, P, height=1.5)
    w, t = 2 * math.pi / P, T_GRID
    want = [
        np.c_[a * np.sin(w * t), a / 2 * np.sin(2 * w * t)],
        np.c_[a * w * np.cos(w * t), a * w * np.cos(2 * w * t)],
        np.c_[-a * w**2 * np.sin(w * t), -2 * a * w**2 * np.sin(2 * w * t)],
        np.c_[-a * w**3 * np.cos(w * t), -4 * a * w**3 * np.cos(2 * w * t)],
        np.c_[a * w**4 * np.sin(w * t), 8 * a * w**4 * np.sin(2 * w * t)],
    ]
    for k in range(5):
        np.testing.assert_allclose(tr.evaluate(t, k)[:, :2], want[k], atol=1e-12,
                                   err_msg=str(k))
    np.testing.assert_allclose(tr.evaluate(t)[:, 2], 1.5)
    dense = np.linspace(0, P, 100001)
    assert np.linalg.norm(tr.evaluate(dense, 1)[:, :2], axis=1).max() == pytest.approx(
        tr.peak_speed, rel=1e-9)
    assert tr.peak_speed == pytest.approx(math.sqrt(2) * a * w)
    assert FigureEight.period_for(a, tr.peak_speed) == pytest.approx(P)


@pytest.mark.parametrize("shape", [
    FigureEight(3.0, 13.0, height=1.5, start=2.0, ramp_time=4.0),
    Helix(2.0, 10.0, height=1.0, climb_rate=0.2, start=1.0, ramp_time=3.0),
], ids=["figure-eight", "helix"])
def test_a_ramped_shape_starts_at_rest_smoothly_then_is_the_steady_shape_delayed(shape):
    t0, R = shape.start, shape.ramp_time
    steady = type(shape)(**{**shape.__dict__, "start": 0.0, "ramp_time": 0.0})
    for k in range(1, 5):
        assert not np.any(shape.evaluate(np.linspace(0, t0, 50), k))   # at rest before
    eps = 1e-8
    for tk in (t0, t0 + R):                  # position to jerk continuous (the snap jumps)
        for k in range(4):
            jump = shape.evaluate(tk + eps, k) - shape.evaluate(tk - eps, k)
            assert np.abs(jump).max() < 1e-6, (tk, k)
    after = np.linspace(t0 + R, 40.0, 500)
    for k in range(5):
        np.testing.assert_allclose(shape.evaluate(after, k),
                                   steady.evaluate(after - t0 - R / 2, k), atol=1e-9)
    ramp = np.linspace(t0 + 1e-3, t0 + R - 1e-3, 300)
    _fd_check(shape, ramp)
    speed = np.linalg.norm(shape.evaluate(np.linspace(0, 40, 40001), 1)[:, :3], axis=1)
    assert speed.max() <= shape.peak_speed * (1 + 1e-9)


# ---------------------------------------------------------------------------
# CSV time series
# ---------------------------------------------------------------------------
def _write(tmp_path, text: str, name: str = "path.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_csv_round_trip_interpolates_the_samples_and_reproduces_a_cubic(tmp_path):
    t = np.linspace(0.0, 4.0, 41)
    x, y, z, psi = t**3 - 2 * t, np.sin(t), 1.0 + 0.5 * t, 10.0 * t
    lines = ["# a user's path", "psi,t,x,y,z"] + [
        f"{c:.17g},{a:.17g},{b:.17g},{d:.17g},{e:.17g}" for a, b, d, e, c in
        zip(t, x, y, z, psi, strict=True)]
    tr = read_csv(_write(tmp_path, "\n".join(lines) + "\n\n"))
    assert tr.channels == ("x", "y", "z", "psi")
    np.testing.assert_allclose(tr.evaluate(t), np.c_[x, y, z, np.radians(psi)], atol=1e-12)
    # not-a-knot reproduces a cubic exactly, so its derivatives are the cubic's
    tt = np.linspace(0.0, 4.0, 333)
    np.testing.assert_allclose(tr.evaluate(tt, 1)[:, 0], 3 * tt**2 - 2, atol=1e-9)
    np.testing.assert_allclose(tr.evaluate(tt, 2)[:, 0], 6 * tt, atol=1e-9)
    np.testing.assert_allclose(tr.evaluate(tt, 3)[:, 0], 6.0, atol=1e-8)
    np.testing.assert_allclose(tr.evaluate(tt, 1)[:, 2], 0.5, atol=1e-12)
    _fd_check(tr, tt[1:-1], orders=(1, 2))
    np.testing.assert_allclose(tr.evaluate([-1.0, 9.0])[:, 0], [x[0], x[-1]])
    assert not np.any(tr.evaluate([-1.0, 9.0], 1))


def test_csv_without_psi_defines_only_the_position(tmp_path):
    tr = read_csv(_write(tmp_path, "t,x,y,z\n0,0,0,1\n1,1,0,1\n"))
    assert tr.channels == ("x", "y", "z")
    np.testing.assert_allclose(tr.evaluate(0.5), [[0.5, 0, 1, 0]])


@pytest.mark.parametrize(("text", "words"), [
    ("t,x,y,q\n0,0,0,1\n1,1,1,1\n", ["path.csv: row 1 (the header), column 4 = 'q'",
                                     "a column name among"]),
    ("t,x,y\n0,0,0\n1,1,1\n", ["row 1 (the header)", "missing: z"]),
    ("t,x,x,y,z\n0,0,0,0,1\n", ["column 3 = 'x'", "named once"]),
    ("0,0,0,1\n1,1,1,1\n", ["row 1 (the header), column 1 = '0'"]),
    ("", ["row 1 (the header)", "a header"]),
    ("t,x,y,z\n0,0,0,1\n1,1,0,1\n1,2,0,1\n", ["path.csv: row 4, column t = 1.0",
                                              "strictly increasing"]),
    ("t,x,y,z\n0,0,0,1\n1,1,0,1\n0.5,2,0,1\n", ["row 4, column t = 0.5"]),
    ("t,x,y,z\n0,0,0,1\n1,nan,0,1\n", ["path.csv: row 3, column x = 'nan'",
                                       "a finite number"]),
    ("t,x,y,z\n0,0,0,1\n1,1,inf,1\n", ["row 3, column y = 'inf'"]),
    ("t,x,y,z\n0,0,0,1\n1,1,high,1\n", ["row 3, column y = 'high'"]),
    ("t,x,y,z\n0,0,0,1\n1,1,0\n", ["path.csv: row 3", "4 comma-separated values"]),
    ("t,x,y,z\n0,0,0,1\n", ["path.csv: rows = 1", "at least 2 samples"]),
], ids=["unknown-column", "missing-column", "duplicate-column", "no-header", "empty",
        "repeated-time", "decreasing-time", "nan", "inf", "text", "short-row", "one-row"])
def test_a_hostile_csv_names_the_file_row_and_column(tmp_path, text, words):
    with pytest.raises(ConfigError) as exc:
        read_csv(_write(tmp_path, text))
    for w in words:
        assert w in str(exc.value)


def test_a_csv_that_is_not_utf8_is_refused(tmp_path):
    p = tmp_path / "bin.csv"
    p.write_bytes(b"t,x,y,z\n\xff\xfe\n")
    with pytest.raises(ConfigError, match="UTF-8"):
        read_csv(p)


def test_a_byte_order_mark_before_the_header_is_ignored(tmp_path):
    p = tmp_path / "bom.csv"
    p.write_bytes(b"\xef\xbb\xbft,x,y,z\r\n0,0,0,1\r\n2,4,0,1\r\n")
    tr = read_csv(p)
    assert tr.channels == ("x", "y", "z")
    np.testing.assert_allclose(tr.evaluate(0.5), [[1.0, 0, 1, 0]])  # a straight line


def test_a_csv_that_is_not_utf8_names_its_line(tmp_path):
    p = tmp_path / "bin.csv"
    p.write_bytes(b"t,x,y,z\n0,0,0,1\n1,\xff,0,1\n")
    with pytest.raises(ConfigError, match="line 3 is not UTF-8"):
        read_csv(p)


@pytest.mark.parametrize(("col", "value"), [("x", "1e300"), ("y", "-10000.5"), ("z", "2e4")])
def test_a_position_beyond_the_bound_is_refused_naming_row_and_column(tmp_path, col, value):
    from iadrc.defaults import MAX_COORDINATE

    assert MAX_COORDINATE == 1e4
    row = {"t": "1", "x": "0", "y": "0", "z": "1", col: value}
    text = "t,x,y,z\n0,0,0,1\n" + ",".join(row[c] for c in "txyz") + "\n"
    with pytest.raises(ConfigError, match=rf"path.csv: row 3, column {col} = '{value}' is "
                                          r"invalid: a position within \+-10000 m"):
        read_csv(_write(tmp_path, text))
    # on the bound is accepted (psi, in degrees, is not a position)
    ok = "t,x,y,z,psi\n0,0,0,1,0\n1,10000,-10000,10000,1e5\n"
    assert read_csv(_write(tmp_path, ok)).evaluate(1.0)[0, 0] == 1e4


@pytest.mark.parametrize(("data", "lines"), [
    (b"", 0), (b"a", 1), (b"a\n", 1), (b"a\nb", 2), (b"a\r\nb\r\n", 2), (b"a\rb\r", 2),
    (b"\n\n\n", 3), (b"a\r\n\r\nb", 3),
])
def test_count_lines_counts_lf_crlf_and_cr_ends(data, lines):
    import io

    from iadrc.trajectory.series import count_lines

    assert count_lines(io.BytesIO(data)) == (lines, len(data), None)
    assert count_lines(io.BytesIO(data), keep=True)[2] == data


def test_count_lines_counts_a_crlf_split_between_two_blocks_once(monkeypatch):
    import io

    from iadrc.trajectory import series

    monkeypatch.setattr(series, "_BLOCK", 4)
    data = b"abc\r\nde\r\n\r\r\nf"  # blocks abc\r, \nde\r, \n\r\r\n, f
    assert len(data.splitlines()) == 5
    assert series.count_lines(io.BytesIO(data)) == (5, 13, None)


def test_count_lines_stops_one_block_past_the_limit(monkeypatch):
    import io

    from iadrc.trajectory import series

    monkeypatch.setattr(series, "_BLOCK", 100)
    f = io.BytesIO(b"0,0,0,1\n" * 10_000)
    assert series.count_lines(f, stop=50) == (62, 500, None)  # 5 blocks of 800
    assert f.tell() == 500
    f.seek(0)
    assert series.count_lines(f, max_bytes=250)[1:] == (300, None)
    assert f.tell() == 300


def test_the_lines_of_a_csv_are_counted_before_it_is_parsed(tmp_path, monkeypatch):
    from iadrc import budget
    from iadrc.trajectory import series

    # LF, CRLF and CR line ends
    for end in (b"\n", b"\r\n", b"\r"):
        p = tmp_path / "ends.csv"
        p.write_bytes(end.join([b"t,x,y,z", b"0,0,0,1", b"1,1,0,1", b"2,2,0,1"]) + end)
        assert read_csv(p).t.tolist() == [0.0, 1.0, 2.0]
    parsed = []
    real = series._number
    monkeypatch.setattr(series, "_number", lambda *a: parsed.append(a) or real(*a))
    p = _write(tmp_path, "t,x,y,z\n" + "".join(f"{i},0,0,1\n" for i in range(9)))
    with budget.limits(max_trajectory_rows=9), pytest.raises(ConfigError) as exc:
        read_csv(p)
    msg = str(exc.value)
    assert msg.startswith("path.csv: rows = 'more than 9 lines' is invalid: a trajectory file "
                          "of at most 9 lines: use fewer samples, or raise the limit with "
                          "--max-trajectory-rows N"), msg
    assert parsed == []  # refused before one value was parsed
    with budget.limits(max_trajectory_rows=10):  # the header and 9 rows
        assert read_csv(p).t.shape == (9,)
    assert len(parsed) == 36


def test_a_ten_million_row_csv_is_refused_having_read_little_of_it(tmp_path, monkeypatch):
    """The file of the issue (1e7 rows): counted in blocks up to the limit, never parsed."""
    from iadrc.trajectory import series

    p = tmp_path / "big.csv"
    with p.open("wb") as f:
        f.write(b"t,x,y,z\n")
        block = b"1,0,0,1\n" * 100_000
        for _ in range(100):
            f.write(block)
    assert p.stat().st_size > 80e6
    monkeypatch.setattr(series, "_parse", lambda *a: pytest.fail("parsed"))
    reads = []
    real = series.count_lines
    monkeypatch.setattr(series, "count_lines",
                        lambda f, *a, **k: reads.append(real(f, *a, **k)) or reads[-1])
    with pytest.raises(ConfigError, match=r"^big.csv: rows = 'more than 1,000,000 lines' is "
                                          r"invalid: a trajectory file of at most 1,000,000 "
                                          r"lines: .* --max-trajectory-rows N"):
        read_csv(p)
    (n, size, kept), = reads
    assert 1_000_000 < n < 1_200_000
    assert size < 9.5e6  # about a ninth of the file
    assert kept is None


def test_a_csv_over_the_memory_limit_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    from iadrc import budget
    from iadrc.trajectory import series

    p = _write(tmp_path, "t,x,y,z\n" + "".join(f"{i},0,0,1\n" for i in range(1000)))
    monkeypatch.setattr(series, "_parse", lambda *a: pytest.fail("parsed"))
    with budget.limits(max_memory_gib=1e-6), pytest.raises(
            ConfigError, match=r"^trajectory file path.csv of 1,001 lines needs about 0.000298 "
                               r"GiB of memory, above the limit of 1e-06 GiB: use fewer samples, "
                               r"or raise the limit with --max-memory"):
        read_csv(p)


def test_a_csv_from_a_pipe_is_read_once_and_bounded(tmp_path):
    import os
    import threading

    from iadrc import budget

    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)

    def feed(data: bytes) -> None:
        try:
            with fifo.open("wb") as f:
                f.write(data)
        except BrokenPipeError:
            pass  # the reader stopped

    w = threading.Thread(target=feed, args=(b"\xef\xbb\xbft,x,y,z\n0,0,0,1\n2,4,0,1\n",))
    w.start()
    tr = read_csv(fifo)
    w.join()
    np.testing.assert_allclose(tr.evaluate(1.0), [[2.0, 0, 1, 0]])
    # a stream without line ends is refused at the bytes the line limit allows
    w = threading.Thread(target=feed, args=(b"0" * 5_000_000,))
    w.start()
    with budget.limits(max_trajectory_rows=100), pytest.raises(
            ConfigError, match=r"^pipe.csv: size = 'more than 409,800 bytes' is invalid: a "
                               r"trajectory file of at most 409,800 bytes \(a stream read once is "
                               r"held in memory: see also --max-memory\)"):
        read_csv(fifo)
    w.join()


def test_a_csv_that_grows_while_it_is_read_is_refused(tmp_path, monkeypatch):
    from iadrc.trajectory import series

    p = _write(tmp_path, "t,x,y,z\n0,0,0,1\n1,1,0,1\n")
    real = series.count_lines

    def count_then_grow(f, *a, **k):
        out = real(f, *a, **k)
        with p.open("a") as g:
            g.write("2,2,0,1\n")
        return out

    monkeypatch.setattr(series, "count_lines", count_then_grow)
    with pytest.raises(ConfigError, match="does not grow while it is read"):
        read_csv(p)


def test_a_line_too_long_is_refused_naming_its_row(tmp_path):
    from iadrc.trajectory.series import MAX_LINE_CHARS

    text = "t,x,y,z\n0,0,0,1\n" + "1," * MAX_LINE_CHARS + "1\n"
    with pytest.raises(ConfigError, match=f"path.csv: row 3 = .* a line of at most "
                                          f"{MAX_LINE_CHARS} characters"):
        read_csv(_write(tmp_path, text))
    # exactly MAX_LINE_CHARS characters before a CRLF is a line, not too long
    row = "1," + "0" * (MAX_LINE_CHARS - 6) + ",0,1"
    assert len(row) == MAX_LINE_CHARS
    tr = read_csv(_write(tmp_path, "t,x,y,z\r\n0,0,0,1\r\n" + row + "\r\n"))
    assert tr.t.tolist() == [0.0, 1.0]
    # a quoted field spanning lines, beyond the csv module's field limit
    field = '"' + "1\n" * 70_000 + '"'
    with pytest.raises(ConfigError, match=r"path.csv: row \d+ = '' is invalid: a CSV line "
                                          r"\(field larger than field limit"):
        read_csv(_write(tmp_path, "t,x,y,z\n0,0,0,1\n" + field + ",0,0,1\n"))


def test_a_file_name_with_braces_is_named_as_it_is(tmp_path):
    p = _write(tmp_path, "t,x,y,z\n0,0,0,1\n1,{0},0,1\n", name="{x}{0}.csv")
    with pytest.raises(ConfigError, match=r"^\{x\}\{0\}.csv: row 3, column x = '\{0\}'"):
        read_csv(p)


# ---------------------------------------------------------------------------
# the scenario schema
# ---------------------------------------------------------------------------
BASE = {
    "description": "trajectory test", "duration": 20.0, "T": 0.01, "h": 0.001,
    "position_loop": True,
    "trajectory": {"type": "waypoints", "points": [[0, 0, 1], [2, 0, 1.5], [2, 2, 1.5]],
                   "max_speed": 2.0, "max_acceleration": 3.0, "method": "min-jerk",
                   "start": 1.0},
    "reference": {"psi": 10.0},
    "case": [{"name": "a"}],
}


def make(path=None, value=None, base=BASE):
    d = copy.deepcopy(base)
    if path is not None:
        node = d
        keys = path.split(".")
        for k in keys[:-1]:
            node = node[int(k)] if isinstance(node, list) else node[k]
        node[keys[-1]] = value
    return d


def test_a_waypoint_trajectory_gives_the_x_y_z_references_and_the_initial_state():
    sc = Scenario.from_dict(make(), "w")
    tr = waypoint_trajectory([[0, 0, 1], [2, 0, 1.5], [2, 2, 1.5]], 2.0, 3.0, "min-jerk", 1.0)
    t = sc.time_grid()
    refs = sc.references()[0]
    np.testing.assert_allclose(refs[:, :3], tr.evaluate(t)[:, :3], atol=1e-12)
    np.testing.assert_allclose(refs[:, 5], math.radians(10.0))       # psi from [reference]
    np.testing.assert_allclose(refs[:, 3:5], 0.0)
    np.testing.assert_allclose(sc.initial_states()[0, :3], [0, 0, -1.0])  # NED, on the path
    d = sc.reference_derivatives()
    assert d.shape == (1, t.shape[0], 5, 4)
    for k in range(5):
        np.testing.assert_allclose(d[0, :, k, :3], tr.evaluate(t, k)[:, :3], atol=1e-12)
    assert not np.any(d[0, :, 1:, 3])
    assert sc.cases[0].steps("x", t) == []


def test_a_given_initial_value_wins_over_the_trajectory_start():
    sc = Scenario.from_dict(make("initial", {"z": 0.5}), "w")
    np.testing.assert_allclose(sc.initial_states()[0, :3], [0, 0, -0.5])


def test_a_shape_with_a_heading_owns_psi_in_degrees():
    d = make("trajectory", {"type": "circle", "radius": 1.0, "peak_speed": 0.5, "height": 2.0,
                            "psi": 30.0})
    del d["reference"]
    sc = Scenario.from_dict(d, "c")
    refs = sc.references()[0]
    np.testing.assert_allclose(refs[:, 5], math.radians(30.0))
    np.testing.assert_allclose(np.hypot(refs[:, 0], refs[:, 1]), 1.0)
    speed = np.linalg.norm(sc.reference_derivatives(1)[0, :, 1, :3], axis=1)
    np.testing.assert_allclose(speed, 0.5)


def test_a_case_may_fly_its_own_trajectory():
    d = make("case", [{"name": "a"}, {"name": "b", "trajectory": {
        "type": "figure-eight", "size": 2.0, "period": 10.0, "height": 1.0}}])
    sc = Scenario.from_dict(d, "two")
    refs = sc.references()
    assert refs[0, -1, 1] == pytest.approx(2.0)      # the waypoints' end
    tr = FigureEight(2.0, 10.0, height=1.0)
    np.testing.assert_allclose(refs[1, :, :3], tr.evaluate(sc.time_grid())[:, :3], atol=1e-12)


def test_reference_derivatives_of_signals_are_their_closed_forms():
    sc = load_scenario("trajectory")        # the helix of sines and a ramp
    t = sc.time_grid()
    d = sc.reference_derivatives()[0]
    w = 2 * math.pi / 20.0
    np.testing.assert_allclose(d[:, 0, 0], 2 * np.cos(w * t), atol=1e-12)
    np.testing.assert_allclose(d[:, 1, 0], -2 * w * np.sin(w * t), atol=1e-12)
    np.testing.assert_allclose(d[:, 2, 1], -2 * w**2 * np.sin(w * t), atol=1e-12)
    np.testing.assert_allclose(d[:-1, 1, 2], 0.1)      # the ramp's slope until its end
    assert not np.any(d[:, 2:, 2])
    assert not np.any(d[:, 1:, 3])


def test_the_figure_eight_scenario_starts_at_rest_on_its_path_at_2_m_per_s_peak():
    sc = load_scenario("figure-eight")
    assert sc.position_loop
    d = sc.reference_derivatives()[0]
    np.testing.assert_allclose(d[0, 1:, :], 0.0, atol=1e-12)         # at rest at t = 0
    x0 = sc.initial_states()[0]
    np.testing.assert_allclose([x0[0], x0[1], -x0[2]], d[0, 0, :3])
    speed = np.linalg.norm(d[:, 1, :3], axis=1)
    assert speed.max() == pytest.approx(2.0, rel=1e-3)
    assert speed.max() <= 2.0 * (1 + 1e-9)


def test_a_pickled_trajectory_scenario_gives_the_same_references_bit_for_bit():
    """What a Dask worker or a campaign replay receives is the same scenario."""
    import pickle

    sc = Scenario.from_dict(make(), "w")
    back = pickle.loads(pickle.dumps(sc))
    assert back == sc
    np.testing.assert_array_equal(back.references(), sc.references())
    np.testing.assert_array_equal(back.reference_derivatives(), sc.reference_derivatives())


def test_a_long_evaluation_is_the_same_in_chunks_and_at_once():
    tr = waypoint_trajectory(POINTS, VMAX, AMAX)
    t = np.linspace(0.0, tr.end, 40000)
    whole = tr.evaluate(t, 2)
    np.testing.assert_array_equal(np.concatenate([tr.evaluate(t[:12345], 2),
                                                  tr.evaluate(t[12345:], 2)]), whole)


def test_a_csv_trajectory_is_read_relative_to_the_scenario_file(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "p.csv").write_text("t,x,y,z,psi\n0,0,0,1,0\n10,5,0,2,90\n")
    toml = tmp_path / "s.toml"
    toml.write_text('description = "csv"\nduration = 5.0\nT = 0.01\nh = 0.001\n'
                    'position_loop = true\n[trajectory]\ntype = "csv"\nfile = "data/p.csv"\n'
                    '[[case]]\nname = "a"\n')
    sc = load_scenario(toml)
    refs = sc.references()[0]
    np.testing.assert_allclose(refs[-1, [0, 2, 5]], [2.5, 1.5, math.radians(45.0)])
    (tmp_path / "data" / "p.csv").write_text("t,x,y,z\n0,0,0,1\n10,nan,0,2\n")
    with pytest.raises(ConfigError, match=r"^s.toml: trajectory.file: p.csv: row 3, column x"):
        load_scenario(toml)


@pytest.mark.parametrize(("path", "value", "message"), [
    ("trajectory.type", "spiral", "trajectory.type = 'spiral' is invalid: a trajectory type"),
    ("trajectory.max_speed", -1.0, "trajectory.max_speed = -1.0 is invalid: a positive"),
    ("trajectory.max_acceleration", 0, "trajectory.max_acceleration = 0 is invalid"),
    ("trajectory.points", [[0, 0, 1]], "trajectory.points = [[0, 0, 1]] is invalid: a list "
                                       "of at least 2"),
    ("trajectory.points", [[0, 0, 1], [1, 1]], "trajectory.points[1] = [1, 1] is invalid"),
    ("trajectory.points", [[0, 0, 1], [0, 0, 1]], "trajectory.points[1] = [0, 0, 1] is "
                                                  "invalid: a position at least 0.001 m from"),
    ("trajectory.points", [[0, 0, 1], [1, "a", 1]], "trajectory.points[1][1] = 'a'"),
    ("trajectory.method", "min-crackle", "trajectory.method = 'min-crackle' is invalid: one of"),
    ("trajectory.start", 25.0, "trajectory.start = 25.0 is invalid: a time in [0, 20] s"),
    ("trajectory.speed", 1.0, "trajectory.speed = 1.0 is invalid: a key among"),
    ("trajectory", 3.0, "trajectory = 3.0 is invalid: a table"),
    ("reference", {"x": 1.0}, "reference.x = 1.0 is invalid: left out: the trajectory "
                              "(trajectory) defines x, y, z"),
    ("case", [{"name": "a", "reference": {"z": 2.0}}],
     "case[0].reference.z = 2.0 is invalid: left out: the trajectory"),
    ("case", [{"name": "a", "trajectory": {"type": "csv", "file": "nope.csv"}}],
     "case[0].trajectory.file = 'nope.csv' is invalid: an existing CSV file"),
])
def test_invalid_trajectory_tables_name_the_key(path, value, message):
    with pytest.raises(ConfigError) as exc:
        Scenario.from_dict(make(path, value), "bad", source="bad.toml")
    assert str(exc.value).startswith("bad.toml: ")
    assert message in str(exc.value)


@pytest.mark.parametrize(("table", "message"), [
    ({"type": "circle", "radius": 1.0, "height": 1.0}, "trajectory.period = None is invalid: "
                                                       "given, or else peak_speed"),
    ({"type": "circle", "radius": 1.0, "height": 1.0, "period": 5.0, "peak_speed": 1.0},
     "but not both"),
    ({"type": "helix", "radius": 1.0, "height": 1.0, "climb_rate": 0.5, "peak_speed": 0.4},
     "trajectory.peak_speed = 0.4 is invalid: a speed above |climb_rate| = 0.5 m/s"),
    ({"type": "figure-eight", "size": 0.0, "height": 1.0, "period": 5.0},
     "trajectory.size = 0.0 is invalid: a positive length"),
    ({"type": "circle", "radius": 1.0, "height": 1.0, "period": 5.0, "centre": [1.0]},
     "trajectory.centre = [1.0] is invalid: a pair"),
    ({"type": "circle", "radius": 1.0, "height": 1.0, "period": 5.0, "ramp_time": -1.0},
     "trajectory.ramp_time = -1.0 is invalid"),
    ({"type": "helix", "radius": 1.0, "height": 1.0, "period": 5.0},
     "trajectory.climb_rate = None is invalid: a required key"),
    ({"type": "csv", "file": 3}, "trajectory.file = 3 is invalid: the path of a CSV file"),
])
def test_invalid_shape_tables_name_the_key(table, message):
    with pytest.raises(ConfigError, match=None) as exc:
        Scenario.from_dict(make("trajectory", table), "bad")
    assert message in str(exc.value)


def test_a_scenario_digest_counts_its_trajectory_by_value_not_by_path(tmp_path, monkeypatch):
    """Editing the CSV a scenario's trajectory reads changes the digest (resume and replay
    notice it); naming the same file by a relative or an absolute path does not."""
    from iadrc.scenarios import load_scenario

    (tmp_path / "p.csv").write_text("t,x,y,z\n0,0,0,1\n1,1,0,1\n2,2,1,1\n")
    (tmp_path / "s.toml").write_text(
        'description = "csv"\nduration = 2.0\nT = 0.01\nh = 0.001\nposition_loop = true\n'
        '[trajectory]\ntype = "csv"\nfile = "p.csv"\n[reference]\npsi = 0.0\n'
        '[[case]]\nname = "c"\n')
    monkeypatch.chdir(tmp_path)
    d1 = load_scenario(str(tmp_path / "s.toml")).digest()
    assert load_scenario("s.toml").digest() == d1
    (tmp_path / "p.csv").write_text("t,x,y,z\n0,0,0,1\n1,1,0,1\n2,2,1.5,1\n")
    assert load_scenario("s.toml").digest() != d1


@pytest.mark.parametrize(("change", "message"), [
    ({"position_loop": False}, "trajectory = 'PolynomialTrajectory' is invalid: a scenario with "
                               "position_loop = true"),
    ({"trajectory": {"points": [[0, 0, 1], [1e308, 1e308, 1]]}}, "coordinates within"),
    ({"trajectory": {"points": [[0, 0, 1], [1e-300, 0, 1]]}}, "at least 0.001 m from"),
    ({"trajectory": {"points": [[0, 0, 1], [0.002, 0, 1], [9000, 0, 1]]}},
     "a path that ends within the run"),
])
def test_extreme_waypoints_are_refused_naming_the_key(change, message):
    """Values that pass each key's own check but break the path together are refused with
    the key (they used to reach the user as an internal error)."""
    d = copy.deepcopy(BASE)
    for k, v in change.items():
        if isinstance(v, dict):
            d[k].update(v)
        else:
            d[k] = v
    with pytest.raises(ConfigError, match=re.escape(message)):
        Scenario.from_dict(d, "bad")


@pytest.mark.parametrize(("shape", "message"), [
    ({"type": "figure-eight", "size": 3.0, "height": 1.0, "peak_speed": 1e-310},
     "trajectory.peak_speed"),
    ({"type": "circle", "radius": 1.0, "height": 1.0, "period": 10.0, "ramp_time": 1e308},
     "trajectory.ramp_time"),
])
def test_extreme_shapes_are_refused_naming_the_key(shape, message):
    d = copy.deepcopy(BASE)
    d["trajectory"] = shape
    with pytest.raises(ConfigError, match=re.escape(message)):
        Scenario.from_dict(d, "bad")


_CIRCLE = {"type": "circle", "radius": 1.0, "height": 1.0, "period": 10.0}


@pytest.mark.parametrize(("change", "message"), [
    ({"centre": [1e300, 0.0]}, "trajectory.centre[0] = 1e+300 is invalid: a shape within "
                               "+-10000 m of the origin on each axis"),
    ({"centre": [0.0, -2e4]}, "trajectory.centre[1] = -20000.0 is invalid"),
    ({"height": 1e300}, "trajectory.height = 1e+300 is invalid: a shape within +-10000 m"),
    ({"radius": 1e300}, "trajectory.radius = 1e+300 is invalid: a shape within +-10000 m of "
                        "the origin on each axis (the centre 0, 0 m plus the radius 1e+300 m)"),
    ({"centre": [0.0, 9999.5]}, "trajectory.radius = 1.0 is invalid"),
    ({"type": "figure-eight", "size": 1e300, "radius": None}, "trajectory.size = 1e+300"),
    ({"type": "helix", "climb_rate": 1000.0},
     "trajectory.climb_rate = 1000.0 is invalid: a shape within +-10000 m of the origin on "
     "each axis (height 1 m + climb_rate x 20 s of the run = 20001 m)"),
    ({"type": "helix", "climb_rate": -700.0, "start": 5.0},
     "(height 1 m + climb_rate x 15 s of the run = -10499 m)"),
], ids=["centre-x-1e300", "centre-y", "height", "radius", "centre-plus-radius",
        "figure-eight", "helix-climbs-out", "helix-descends"])
def test_a_shape_far_from_the_origin_is_refused_naming_the_key(change, message):
    d = copy.deepcopy(BASE)
    shape = {**_CIRCLE, **change}
    d["trajectory"] = {k: v for k, v in shape.items() if v is not None}
    with pytest.raises(ConfigError, match=re.escape(message)):
        Scenario.from_dict(d, "bad")


@pytest.mark.parametrize("change", [
    {"centre": [9999.0, -9999.0], "height": 10000.0},
    {"type": "helix", "climb_rate": -600.0, "start": 5.0},  # down to -8999 m at the end
], ids=["circle", "helix"])
def test_a_shape_on_the_bound_is_accepted(change):
    d = copy.deepcopy(BASE)
    d["trajectory"] = {**_CIRCLE, **change}
    assert Scenario.from_dict(d, "ok").cases
