"""Counter-based RNG: Philox4x64-10 against independent references, distributions, determinism.

References: Random123's known-answer vectors (kat_vectors, as in Random123-Boost's
test_philox.cpp), numpy's Philox bit generator (the same function, another
implementation), Python's exact integers, scipy.stats. Statistical checks use
fixed keys, so they are deterministic; their tolerances are stated as the
number of standard errors (or the p-value) a correct generator meets.
"""

import math

import numba
import numpy as np
import pytest
from numba import njit, prange
from scipy import stats

from iadrc.sim import rng
from iadrc.sim.rng import (
    STREAM_BIAS_WALK,
    STREAM_MOTOR_NOISE,
    STREAM_SENSOR_NOISE,
    STREAM_TURBULENCE,
    STREAMS,
    block,
    derive_seed,
    normal,
    normal4,
    normal_pair,
    normals,
    philox4x64_10,
    u01,
    uniform,
    uniforms,
)

N = 1_000_000
SEED = derive_seed(2024, "test_rng")
U64 = 2**64

# Random123 kat_vectors, philox4x64 with 10 rounds: counter (4 words), key (2 words) -> 4 words
KAT = [
    ("0000000000000000 0000000000000000 0000000000000000 0000000000000000",
     "0000000000000000 0000000000000000",
     "16554d9eca36314c db20fe9d672d0fdc d7e772cee186176b 7e68b68aec7ba23b"),
    ("ffffffffffffffff ffffffffffffffff ffffffffffffffff ffffffffffffffff",
     "ffffffffffffffff ffffffffffffffff",
     "87b092c3013fe90b 438c3c67be8d0224 9cc7d7c69cd777b6 a09caebf594f0ba0"),
    ("243f6a8885a308d3 13198a2e03707344 a4093822299f31d0 082efa98ec4e6c89",
     "452821e638d01377 be5466cf34e90c6c",
     "a528f45403e61d95 38c72dbd566e9788 a5a1610e72fd18b5 57bd43b5e52b7fe6"),
]


def _words(s):
    return [np.uint64(int(w, 16)) for w in s.split()]


# --- compiled helpers (not cached: they live in the tests) ------------------------


@njit
def _mulhi_of(a, b):
    return rng._mulhi(a, b)


@njit
def _u01_of(w):
    return u01(w)


@njit
def _block_of(seed, run, stream, k, sub):
    return block(seed, run, stream, k, sub)


@njit
def _normal4_of(seed, run, stream, k, sub):
    return normal4(seed, run, stream, k, sub)


@njit
def _uniform_series(seed, run, stream, k0, n):
    out = np.empty(n)
    for i in range(n):
        out[i] = uniform(seed, run, stream, k0 + i)
    return out


@njit
def _normal_series(seed, run, stream, k0, n):
    out = np.empty(n)
    for i in range(n):
        out[i] = normal(seed, run, stream, k0 + i)
    return out


@njit
def _normals_table(seed, run, stream, n_steps, n_channels):
    out = np.empty((n_steps, n_channels))
    for k in range(n_steps):
        normals(seed, run, stream, k, out[k])
    return out


@njit
def _normal_over_runs(seed, stream, k, n_runs):
    out = np.empty(n_runs)
    for r in range(n_runs):
        out[r] = normal(seed, r, stream, k)
    return out


@njit(parallel=True)
def _batch_prange(seed, stream, run_ids, n_steps, out):
    """A batch as the engine runs it: prange over runs, each run its own steps."""
    for i in prange(run_ids.shape[0]):
        v = np.empty(6)
        for k in range(n_steps):
            normals(seed, run_ids[i], stream, k, v)
            out[i, k, 0] = v[0]
            out[i, k, 1] = v[5]
            out[i, k, 2] = uniform(seed, run_ids[i], stream, k)


def _autocorr(x, lag):
    x = x - x.mean()
    return float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x))


def _bits(a):
    return np.ascontiguousarray(a).view(np.uint64)


# --- the generator against independent references -----------------------------------


@pytest.mark.parametrize(("ctr", "key", "expected"), KAT)
def test_philox_known_answers_of_random123(ctr, key, expected):
    out = philox4x64_10(*_words(ctr), *_words(key))
    assert [int(w) for w in out] == [int(w) for w in _words(expected)]


def test_philox_matches_numpy_philox():
    """numpy.random.Philox is Philox4x64-10; it increments its counter before each block."""
    g = np.random.default_rng(7)
    for _ in range(50):
        ctr = g.integers(1, U64, size=4, dtype=np.uint64, endpoint=False)
        key = g.integers(0, U64, size=2, dtype=np.uint64, endpoint=False)
        before = ctr.copy()
        before[0] -= np.uint64(1)  # ctr[0] >= 1: no borrow
        ref = np.random.Philox(counter=before, key=key).random_raw(4)
        assert [int(w) for w in philox4x64_10(*ctr, *key)] == [int(w) for w in ref]


def test_philox_is_uint64_throughout():
    """Mixed signed/unsigned arithmetic would promote to int64 or float64 in numba."""
    philox4x64_10(1, 2, 3, 4, 5, 6)  # int64 arguments
    sig = philox4x64_10.nopython_signatures[-1]
    assert str(sig.return_type) == "UniTuple(uint64 x 4)"
    for f in (uniform, normal):
        f(1, 2, 3, 4)
        assert str(f.nopython_signatures[-1].return_type) == "float64"


def test_mulhi_against_exact_integers():
    g = np.random.default_rng(3)
    words = [0, 1, 2, 2**32 - 1, 2**32, 2**63, U64 - 1] + [
        int(w) for w in g.integers(0, U64, size=200, dtype=np.uint64)]
    for a in words:
        for b in words[::7]:
            assert int(_mulhi_of(np.uint64(a), np.uint64(b))) == (a * b) >> 64


def test_signed_and_unsigned_arguments_give_the_same_words():
    assert uniform(np.int64(-1), 0, 1, 0) == uniform(np.uint64(U64 - 1), 0, 1, 0)
    assert normal(np.int64(5), np.int64(6), 1, np.int64(7)) == normal(
        np.uint64(5), np.uint64(6), np.uint64(1), np.uint64(7))
    big_k = 2**50
    assert 0.0 < uniform(SEED, 2**40, 3, big_k) < 1.0


# --- key layout ------------------------------------------------------------------------


def test_key_and_counter_layout():
    """key = (seed, stream), counter = (k, run, sub, 0), as documented."""
    seed, run, stream, k, sub = 123456789, 42, STREAM_TURBULENCE, 9876, 2
    got = _block_of(seed, run, stream, k, sub)
    assert [int(w) for w in got] == [int(w) for w in philox4x64_10(k, run, sub, 0, seed, stream)]


def test_vector_fill_layout():
    """Channel c is lane c % 4 of sub-stream c // 4; scalars are channel 0; prefixes agree."""
    seed, run, stream, k = SEED, 3, STREAM_SENSOR_NOISE, 17
    v12 = np.empty(12)
    normals(seed, run, stream, k, v12)
    v5 = np.empty(5)
    normals(seed, run, stream, k, v5)
    assert _bits(v5).tolist() == _bits(v12[:5]).tolist()
    assert v12[0] == normal(seed, run, stream, k)
    assert normal_pair(seed, run, stream, k) == (v12[0], v12[1])
    for sub in range(3):
        assert _normal4_of(seed, run, stream, k, sub) == tuple(v12[4 * sub:4 * sub + 4])
    w = [np.uint64(x) for x in _block_of(seed, run, stream, k, 1)]
    u = np.empty(7)
    uniforms(seed, run, stream, k, u)
    assert u[0] == uniform(seed, run, stream, k)
    assert u[4:7].tolist() == [_u01_of(w[i]) for i in range(3)]
    # Box-Muller of lanes (0, 1) of sub-stream 1, by hand
    u1, u2 = _u01_of(w[0]), _u01_of(w[1])
    r = math.sqrt(-2.0 * math.log(u1))
    assert v12[4] == pytest.approx(r * math.cos(2 * math.pi * u2), rel=1e-14, abs=1e-15)
    assert v12[5] == pytest.approx(r * math.sin(2 * math.pi * u2), rel=1e-14, abs=1e-15)


def test_u01_is_random123_fixed_point_open_interval():
    two53 = 2.0**53
    assert _u01_of(np.uint64(0)) == 2.0**-53
    assert _u01_of(np.uint64(U64 - 1)) == 1.0 - 2.0**-53
    assert _u01_of(np.uint64(1 << 63)) == 0.5 + 2.0**-53  # never exactly 0.5
    g = np.random.default_rng(11)
    for w in g.integers(0, U64, size=1000, dtype=np.uint64):
        u = _u01_of(w)
        m = u * two53  # exact: an odd integer below 2**53
        assert m == int(m)
        assert int(m) % 2 == 1
        assert 0.0 < u < 1.0
        assert int(m) == (int(w) >> 11) | 1


def test_streams_are_named_and_distinct():
    assert STREAM_SENSOR_NOISE == 1
    assert STREAM_BIAS_WALK == 2
    assert STREAM_TURBULENCE == 3
    assert STREAM_MOTOR_NOISE == 4
    assert len(set(STREAMS)) == len(STREAMS) == len(set(STREAMS.values()))


# --- distributions ---------------------------------------------------------------------------


def test_uniform_moments_chi_square_and_ks():
    u = _uniform_series(SEED, 0, STREAM_SENSOR_NOISE, 0, N)
    assert u.min() > 0.0
    assert u.max() < 1.0
    se_mean = math.sqrt(1 / 12 / N)
    assert abs(u.mean() - 0.5) < 5 * se_mean
    # Var of the sample variance of U(0,1): (1/80 - 1/144) / N
    assert abs(u.var() - 1 / 12) < 5 * math.sqrt((1 / 80 - 1 / 144) / N)
    counts = np.bincount((u * 1000).astype(np.int64), minlength=1000)
    assert stats.chisquare(counts).pvalue > 1e-3
    assert stats.kstest(u, "uniform").pvalue > 1e-3


def test_normal_moments_and_ks():
    x = _normal_series(SEED, 0, STREAM_SENSOR_NOISE, 0, N)
    assert abs(x.mean()) < 5 / math.sqrt(N)
    assert abs(x.std() - 1.0) < 5 * math.sqrt(1 / (2 * N))
    assert abs(stats.skew(x)) < 5 * math.sqrt(6 / N)
    assert abs(stats.kurtosis(x)) < 5 * math.sqrt(24 / N)  # excess kurtosis
    assert stats.kstest(x, "norm").pvalue > 1e-3
    assert np.abs(x).max() < math.sqrt(2 * 53 * math.log(2))  # the documented bound


def test_every_lane_of_the_vector_fill_is_standard_normal_and_uncorrelated():
    """Both Box-Muller branches (cos and sin) of both pairs, pooled over 12 channels."""
    t = _normals_table(SEED, 5, STREAM_BIAS_WALK, N // 12, 12)
    n = t.shape[0]
    for c in range(12):
        assert stats.kstest(t[:, c], "norm").pvalue > 1e-4, c
    corr = np.corrcoef(t.T)[np.triu_indices(12, 1)]
    assert np.abs(corr).max() < 5 / math.sqrt(n)
    # r**2 = n0**2 + n1**2 of one pair is chi-square(2) = exponential(2) if the pair is right
    r2 = t[:, 0] ** 2 + t[:, 1] ** 2
    assert stats.kstest(r2, "expon", args=(0, 2)).pvalue > 1e-3


def test_the_box_muller_pairs_of_a_fill_are_independent_of_each_other():
    """Each pair (channels 2i, 2i + 1) has its own radius and angle, from its own words.

    Lanes that are N(0, 1) and uncorrelated can still share a word: two pairs
    built on one radius word have the same ``z0**2 + z1**2`` (their lanes stay
    normal and uncorrelated), two on one angle word the same direction. So, for
    every two of the four pairs of an 8-channel fill (both pairs of a block and
    pairs of two sub-streams), over n steps:

    * the squared radii ``r**2`` (exponential(2) each) are uncorrelated: the
      sample correlation of independent ones has standard error 1/sqrt(n);
      5 sigma (one shared word gives 1);
    * the radius uniforms ``exp(-r**2 / 2)`` of the two pairs fall uniformly on a
      10 x 10 grid: chi-square with 99 degrees of freedom (mean 99, sd 14.1),
      p > 1e-4 (a shared word puts everything on the diagonal);
    * the angles agree no more than independent ones: the correlation of
      ``cos`` of the difference of the angles, mean 0 and sd 1/sqrt(2 n); 5 sigma.
    """
    n = 50_000
    t = _normals_table(SEED, 11, STREAM_MOTOR_NOISE, n, 8)
    pairs = [(t[:, 2 * i], t[:, 2 * i + 1]) for i in range(4)]
    r2 = [a**2 + b**2 for a, b in pairs]
    angle = [np.arctan2(b, a) for a, b in pairs]
    for i in range(4):
        assert stats.kstest(r2[i], "expon", args=(0, 2)).pvalue > 1e-4, i
        for j in range(i + 1, 4):
            assert abs(_corr(r2[i], r2[j])) < 5 / math.sqrt(n), (i, j)
            ui, uj = np.exp(-r2[i] / 2), np.exp(-r2[j] / 2)
            counts, _, _ = np.histogram2d(ui, uj, bins=10, range=[[0, 1], [0, 1]])
            assert stats.chisquare(counts.ravel()).pvalue > 1e-4, (i, j)
            assert abs(np.cos(angle[i] - angle[j]).mean()) < 5 / math.sqrt(2 * n), (i, j)


@pytest.mark.parametrize("series", ["uniform", "normal"])
def test_whiteness_autocorrelation_lags_1_to_20(series):
    f = _uniform_series if series == "uniform" else _normal_series
    x = f(SEED, 1, STREAM_TURBULENCE, 0, N)
    band = 1.96 / math.sqrt(N)
    r = np.array([_autocorr(x, lag) for lag in range(1, 21)])
    # 20 lags of a white series: ~1 outside the 95 % band by chance; P(> 3 outside) = 1.6 %
    assert np.sum(np.abs(r) > band) <= 3, r
    assert np.abs(r).max() < 4.4 / math.sqrt(N), r  # Bonferroni 1e-5 over the 20 lags
    q = N * (N + 2) * np.sum(r**2 / (N - np.arange(1, 21)))  # Ljung-Box
    assert stats.chi2.sf(q, 20) > 1e-3


# --- independence of streams, runs, seeds -------------------------------------------------


def _corr(a, b):
    return float(np.corrcoef(a, b)[0, 1])


def test_streams_runs_and_seeds_are_independent():
    n = 200_000
    limit = 5 / math.sqrt(n)
    base = _normal_series(SEED, 7, STREAM_SENSOR_NOISE, 0, n)
    others = {
        "stream": _normal_series(SEED, 7, STREAM_BIAS_WALK, 0, n),
        "run": _normal_series(SEED, 8, STREAM_SENSOR_NOISE, 0, n),
        "seed": _normal_series(SEED + 1, 7, STREAM_SENSOR_NOISE, 0, n),
        "shifted k": _normal_series(SEED, 7, STREAM_SENSOR_NOISE, 1, n),
    }
    for name, other in others.items():
        assert abs(_corr(base, other)) < limit, name
        assert not np.any(base == other), name


def test_across_runs_at_one_step_is_white_and_normal():
    """The batch dimension: run r's value at step k, over 1e6 runs."""
    x = _normal_over_runs(SEED, STREAM_SENSOR_NOISE, 123, N)
    assert stats.kstest(x, "norm").pvalue > 1e-3
    assert abs(_autocorr(x, 1)) < 5 / math.sqrt(N)


# --- determinism: alone, in any order, in any batch, on any thread ----------------------


def _reference_table(run_ids, n_steps, stream):
    """Each value computed alone, one Python-level call at a time."""
    out = np.empty((run_ids.shape[0], n_steps, 3))
    v = np.empty(6)
    for i, r in enumerate(run_ids):
        for k in range(n_steps):
            normals(SEED, int(r), stream, k, v)
            out[i, k] = (v[0], v[5], uniform(SEED, int(r), stream, k))
    return out


def test_a_run_is_bit_identical_alone_in_any_batch_chunk_and_thread_count():
    n_runs, n_steps, stream = 1000, 8, STREAM_MOTOR_NOISE
    run_ids = np.arange(n_runs, dtype=np.int64)
    ref = _reference_table(run_ids, n_steps, stream)
    assert np.unique(ref[:, :, 0]).size == ref[:, :, 0].size  # every run its own numbers
    threads0 = numba.get_num_threads()
    try:
        for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
            numba.set_num_threads(threads)
            for chunk in (0, 1, 7, 64):
                old = numba.set_parallel_chunksize(chunk)
                try:
                    out = np.empty((n_runs, n_steps, 3))
                    _batch_prange(SEED, stream, run_ids, n_steps, out)
                finally:
                    numba.set_parallel_chunksize(old)
                assert _bits(out).tolist() == _bits(ref).tolist(), (threads, chunk)
    finally:
        numba.set_num_threads(threads0)
    # another batch composition: reversed, a random subset, run 37 alone
    perm = np.random.default_rng(5).permutation(n_runs)[:100]
    for ids in (run_ids[::-1].copy(), perm.astype(np.int64), np.array([37], dtype=np.int64)):
        out = np.empty((ids.shape[0], n_steps, 3))
        _batch_prange(SEED, stream, ids, n_steps, out)
        assert _bits(out).tolist() == _bits(ref[ids]).tolist()


def test_the_batch_harness_detects_a_generator_drawn_in_batch_order():
    """Negative control: a sequential generator gives run r different numbers in another order."""
    def sequential(ids):
        g = np.random.default_rng(1)
        vals = g.standard_normal(len(ids))
        return dict(zip(ids.tolist(), vals.tolist(), strict=True))
    ids = np.arange(1000)
    assert sequential(ids)[37] != sequential(ids[::-1])[37]


def test_pinned_values_reproduce_across_versions_and_machines():
    """Golden values: uniforms are exact integer arithmetic; normals allow a few ulps of libm."""
    assert derive_seed(2024) == 291911953353316592
    assert derive_seed(2024, "monte-carlo", "onboard") == 4901138763227728762
    cases = [
        ((0, 0, 1, 0), "0x1.38d64e120be17p-1", "0x1.5d909fb0b5c48p-1"),
        ((291911953353316592, 37, 1, 4999), "0x1.c1c24a11cd3c7p-1", "0x1.d24916c8328fap-2"),
        ((2**62, 2**40, 3, 2**50), "0x1.953867df2ffafp-1", "-0x1.6205d754d3ef6p-2"),
    ]
    for key, u_hex, n_hex in cases:
        assert uniform(*key) == float.fromhex(u_hex)
        assert normal(*key) == pytest.approx(float.fromhex(n_hex), rel=4 * 2.0**-52)


# --- seeds --------------------------------------------------------------------------------


def test_derive_seed_is_stable_unambiguous_and_fits_int64():
    seeds = {
        derive_seed(1, 23), derive_seed(12, 3), derive_seed(123), derive_seed("1"),
        derive_seed(1), derive_seed("a", "b"), derive_seed("ab"), derive_seed(0),
        derive_seed(np.int64(7)), derive_seed(2**80),
    }
    assert len(seeds) == 10
    assert all(0 <= s < 2**63 for s in seeds)
    assert derive_seed(np.int64(7)) == derive_seed(7)
    assert uniform(derive_seed(2**80), 0, 1, 0) > 0.0  # a Python int the kernels accept


@pytest.mark.parametrize("bad", [(), (True,), (1.0,), (-1,), (None,)])
def test_derive_seed_refuses_bad_parts(bad):
    with pytest.raises((TypeError, ValueError)):
        derive_seed(*bad)
